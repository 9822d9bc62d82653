//! A sensitivity sweep (`graspcue study --sweep`): a study repeated at points of a parameter
//! space, each point a set of scenario overrides by TOML path
//! ([`graspcue_scenario::overrides`]).
//!
//! Designs:
//! - one at a time ([`Design::OneAtATime`], the default): point 0 is the baseline (the
//!   scenarios as written), then each axis in the order given at its `N` evenly spaced values
//!   from `LO` to `HI`, the other axes at the baseline;
//! - full grid ([`Design::Grid`]): every combination, the last axis varying fastest;
//! - Latin hypercube ([`Design::LatinHypercube`]): `N` points; each axis's range cut into `N`
//!   equal strata, one point in each, the strata paired at random across axes (McKay, Beckman &
//!   Conover 1979), from the study's `seed0` on RNG stream
//!   [`graspcue_scenario::rng::Stream::Sweep`].
//!
//! Every point is a directory `point-NNN` of the study's output; the same seeds run at every
//! point (common random numbers: the difference between points is the parameters', not the
//! noise's). An axis is an integer when its key holds an integer (in the file or the trial
//! sections' defaults) or, for a key whose value is unknown, when `LO` and `HI` are written as
//! integers; the integer values are rounded.

use crate::study::StudyScenario;
use graspcue_log::run_meta::SweepMeta;
use graspcue_scenario::overrides::{self, current_number, Number, OverrideError};
use graspcue_scenario::Scenario;
use rand::seq::SliceRandom;
use rand::Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The manifest written at the top of a sweep's output.
pub const MANIFEST: &str = "sweep.csv";

/// One swept parameter: `KEY=LO:HI:N`.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub key: String,
    pub lo: f64,
    pub hi: f64,
    /// Points along the axis (`None` when the spec gave only `LO:HI`, for a Latin hypercube).
    pub n: Option<usize>,
    pub integer: bool,
}

/// How the points are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Design {
    OneAtATime,
    Grid,
    LatinHypercube(usize),
}

impl Design {
    pub fn as_str(self) -> &'static str {
        match self {
            Design::OneAtATime => "one_at_a_time",
            Design::Grid => "grid",
            Design::LatinHypercube(_) => "latin_hypercube",
        }
    }
}

/// A point of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub index: usize,
    /// The keys this point moves from the baseline (every axis for a grid or hypercube).
    pub varied: Vec<String>,
    /// The overrides, in axis order.
    pub values: Vec<(String, Number)>,
}

impl Point {
    /// The point's directory under the study's output.
    pub fn dir_name(&self) -> String {
        format!("point-{:03}", self.index)
    }

    /// The scenario text with this point's overrides.
    pub fn apply(&self, text: &str) -> Result<String, OverrideError> {
        let mut t = text.to_string();
        for (k, v) in &self.values {
            t = overrides::set_number(&t, k, *v)?;
        }
        Ok(t)
    }

    /// The run-metadata entries of a trial at this point: the design, the point, what it
    /// varies and every axis's value (`baseline` for an axis it leaves at the scenario's
    /// value, which is then given when known).
    pub fn metadata(
        &self,
        design: Design,
        axes: &[Axis],
        baseline: &BTreeMap<String, Option<Number>>,
    ) -> BTreeMap<String, String> {
        self.sweep_meta(design, axes, baseline).to_entries()
    }

    /// The point as its logs' run metadata describes it ([`SweepMeta`]).
    pub fn sweep_meta(
        &self,
        design: Design,
        axes: &[Axis],
        baseline: &BTreeMap<String, Option<Number>>,
    ) -> SweepMeta {
        SweepMeta {
            index: self.index,
            design: design.as_str().into(),
            varied: self.varied.clone(),
            axes: axes.iter().map(|a| a.key.clone()).collect(),
            values: axes
                .iter()
                .map(|a| {
                    let v = match self.values.iter().find(|(k, _)| *k == a.key) {
                        Some((_, v)) => v.to_string(),
                        None => baseline
                            .get(&a.key)
                            .copied()
                            .flatten()
                            .map_or("baseline".to_string(), |v| v.to_string()),
                    };
                    (a.key.clone(), v)
                })
                .collect(),
        }
    }
}

/// A bad `--sweep` or design (a usage error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("--sweep {spec:?}: {problem}")]
    Spec { spec: String, problem: String },
    #[error("--samples: {0}")]
    Samples(String),
    #[error("--sweep: {0}")]
    Key(#[from] OverrideError),
    /// A point's overrides make a scenario invalid (an unknown key, a value out of range).
    #[error(
        "--sweep point {point} ({values}): the scenario with these values is not valid: {message}"
    )]
    Scenario {
        point: usize,
        values: String,
        message: String,
    },
}

/// A sweep ready to run: its points and, for each point and scenario, the scenario with the
/// point's overrides (validated), its output directory and its logs' run metadata.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub design: Design,
    pub axes: Vec<Axis>,
    pub points: Vec<Point>,
    /// The scenarios' values of the swept keys where they agree (the manifest's baseline).
    pub baseline: BTreeMap<String, Option<Number>>,
    /// Point-major: point 0 with every scenario, then point 1, ...
    pub scenarios: Vec<StudyScenario>,
}

/// Build a sweep of `specs` (`KEY=LO:HI[:N]`, [`parse_axes`]) over the scenarios `loaded`,
/// writing into `out/point-NNN`. Every point's overrides are applied and validated here,
/// before any trial runs.
pub fn build(
    specs: &[String],
    design: Design,
    seed0: u64,
    loaded: &[(Scenario, PathBuf)],
    out: &Path,
) -> Result<Sweep, SweepError> {
    let mut axes = parse_axes(specs)?;
    // Each scenario's own values of the swept keys (its baseline); the first decides types.
    let mut baselines = Vec::new();
    for (scenario, _) in loaded {
        let mut b: BTreeMap<String, Option<Number>> = BTreeMap::new();
        for a in &axes {
            b.insert(a.key.clone(), current_number(&scenario.text, &a.key)?);
        }
        baselines.push(b);
    }
    let mut baseline = baselines.first().cloned().unwrap_or_default();
    settle_types(&mut axes, &baseline);
    // The manifest's baseline of a key the scenarios set differently is unknown (each log still
    // carries its own scenario's value).
    for (k, v) in baseline.iter_mut() {
        if baselines.iter().any(|b| b.get(k) != Some(v)) {
            *v = None;
        }
    }
    let points = points(&axes, design, seed0)?;
    let mut scenarios = Vec::new();
    for point in &points {
        for ((scenario, path), b) in loaded.iter().zip(&baselines) {
            let invalid = |message: String| SweepError::Scenario {
                point: point.index,
                values: point
                    .values
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                message,
            };
            let text = point.apply(&scenario.text)?;
            let swept = Scenario::from_text(path, &text).map_err(|e| invalid(e.to_string()))?;
            scenarios.push(StudyScenario {
                scenario: swept,
                path: path.clone(),
                out: out.join(point.dir_name()),
                run_extra: point.metadata(design, &axes, b),
            });
        }
    }
    Ok(Sweep {
        design,
        axes,
        points,
        baseline,
        scenarios,
    })
}

impl Sweep {
    /// The manifest [`MANIFEST`].
    pub fn manifest_csv(&self) -> String {
        manifest_csv(&self.points, self.design, &self.axes, &self.baseline)
    }
}

fn literal_integer(s: &str) -> bool {
    let s = s.trim();
    !s.is_empty()
        && s.trim_start_matches(['-', '+'])
            .chars()
            .all(|c| c.is_ascii_digit())
}

/// Parse one `KEY=LO:HI[:N]`.
pub fn parse_axis(spec: &str) -> Result<Axis, SweepError> {
    let err = |p: &str| SweepError::Spec {
        spec: spec.to_string(),
        problem: p.to_string(),
    };
    let (key, range) = spec
        .split_once('=')
        .ok_or_else(|| err("expected KEY=LO:HI:N"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(err("no key before `=`"));
    }
    let parts: Vec<&str> = range.split(':').collect();
    if parts.len() != 2 && parts.len() != 3 {
        return Err(err("expected the range as LO:HI:N"));
    }
    let num = |s: &str, what: &str| -> Result<f64, SweepError> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| err(&format!("{what} {s:?} is not a number")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(err(&format!("{what} {s:?} is not finite")))
        }
    };
    let (lo, hi) = (num(parts[0], "LO")?, num(parts[1], "HI")?);
    if lo > hi {
        return Err(err("LO is above HI"));
    }
    let n = match parts.get(2) {
        Some(s) => {
            let n: usize = s
                .trim()
                .parse()
                .map_err(|_| err(&format!("N {s:?} is not a count")))?;
            if n == 0 {
                return Err(err("N must be at least 1"));
            }
            if n > 1 && lo == hi {
                return Err(err("LO equals HI: N must be 1"));
            }
            Some(n)
        }
        None => None,
    };
    Ok(Axis {
        key: key.to_string(),
        lo,
        hi,
        n,
        integer: literal_integer(parts[0]) && literal_integer(parts[1]),
    })
}

/// Parse the `--sweep` arguments (each may hold several comma-separated axes); a key given
/// twice is an error.
pub fn parse_axes(specs: &[String]) -> Result<Vec<Axis>, SweepError> {
    let mut out: Vec<Axis> = Vec::new();
    for spec in specs.iter().flat_map(|s| s.split(',')) {
        let a = parse_axis(spec)?;
        if out.iter().any(|b| b.key == a.key) {
            return Err(SweepError::Spec {
                spec: spec.to_string(),
                problem: format!("`{}` is swept twice", a.key),
            });
        }
        out.push(a);
    }
    Ok(out)
}

/// The axis's type from the value it replaces: an integer key sweeps integers, a float key
/// floats; a key with no known value keeps the spec's literal form.
pub fn settle_types(axes: &mut [Axis], baseline: &BTreeMap<String, Option<Number>>) {
    for a in axes {
        match baseline.get(&a.key).copied().flatten() {
            Some(Number::Integer(_)) => a.integer = true,
            Some(Number::Float(_)) => a.integer = false,
            None => {}
        }
    }
}

fn number(axis: &Axis, x: f64) -> Number {
    if axis.integer {
        Number::Integer(x.round() as i64)
    } else {
        Number::Float(x)
    }
}

/// `N` evenly spaced values from `LO` to `HI` (`LO` alone when `N` is 1).
fn along(axis: &Axis, n: usize) -> Vec<Number> {
    (0..n)
        .map(|i| {
            let x = if n == 1 {
                axis.lo
            } else if i == n - 1 {
                axis.hi
            } else {
                axis.lo + (axis.hi - axis.lo) * i as f64 / (n - 1) as f64
            };
            number(axis, x)
        })
        .collect()
}

/// The points of a design.
pub fn points(axes: &[Axis], design: Design, seed0: u64) -> Result<Vec<Point>, SweepError> {
    let need_n = |a: &Axis| {
        a.n.ok_or_else(|| SweepError::Spec {
            spec: a.key.clone(),
            problem: "give N (KEY=LO:HI:N); only --samples takes LO:HI".into(),
        })
    };
    let keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    let mut out = Vec::new();
    match design {
        Design::OneAtATime => {
            out.push(Point {
                index: 0,
                varied: Vec::new(),
                values: Vec::new(),
            });
            for a in axes {
                for v in along(a, need_n(a)?) {
                    out.push(Point {
                        index: out.len(),
                        varied: vec![a.key.clone()],
                        values: vec![(a.key.clone(), v)],
                    });
                }
            }
        }
        Design::Grid => {
            let values: Vec<Vec<Number>> = axes
                .iter()
                .map(|a| Ok(along(a, need_n(a)?)))
                .collect::<Result<_, SweepError>>()?;
            let total: usize = values.iter().map(Vec::len).product();
            for i in 0..total {
                let mut rest = i;
                let mut vals = vec![Number::Integer(0); axes.len()];
                for (d, vs) in values.iter().enumerate().rev() {
                    vals[d] = vs[rest % vs.len()];
                    rest /= vs.len();
                }
                out.push(Point {
                    index: i,
                    varied: keys.clone(),
                    values: keys.iter().cloned().zip(vals).collect(),
                });
            }
        }
        Design::LatinHypercube(n) => {
            if n == 0 {
                return Err(SweepError::Samples("at least 1 sample".into()));
            }
            let mut rng = graspcue_scenario::rng::rng(seed0, graspcue_scenario::rng::Stream::Sweep);
            let mut columns = Vec::new();
            for a in axes {
                let mut strata: Vec<usize> = (0..n).collect();
                strata.shuffle(&mut rng);
                let col: Vec<Number> = strata
                    .iter()
                    .map(|&s| {
                        let u: f64 = rng.random();
                        number(a, a.lo + (a.hi - a.lo) * (s as f64 + u) / n as f64)
                    })
                    .collect();
                columns.push(col);
            }
            for i in 0..n {
                out.push(Point {
                    index: i,
                    varied: keys.clone(),
                    values: keys
                        .iter()
                        .cloned()
                        .zip(columns.iter().map(|c| c[i]))
                        .collect(),
                });
            }
        }
    }
    Ok(out)
}

/// The manifest `sweep.csv`: one row per point, its directory, what it varies and every axis's
/// value (empty where the point leaves the axis at the baseline and its value is unknown).
pub fn manifest_csv(
    points: &[Point],
    design: Design,
    axes: &[Axis],
    baseline: &BTreeMap<String, Option<Number>>,
) -> String {
    let mut s = String::from("point,dir,design,varied");
    for a in axes {
        s.push(',');
        s.push_str(&a.key);
    }
    s.push('\n');
    for p in points {
        let m = p.sweep_meta(design, axes, baseline);
        s.push_str(&format!(
            "{},{},{},\"{}\"",
            p.index,
            p.dir_name(),
            design.as_str(),
            p.varied.join(",")
        ));
        for a in axes {
            let v = &m.values[&a.key];
            s.push(',');
            if v != "baseline" {
                s.push_str(v);
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(spec: &str) -> Axis {
        parse_axis(spec).unwrap()
    }

    #[test]
    fn specs_parse_and_bad_ones_name_the_problem() {
        assert_eq!(
            axis("operator.cue_compliance=0.25:0.75:3"),
            Axis {
                key: "operator.cue_compliance".into(),
                lo: 0.25,
                hi: 0.75,
                n: Some(3),
                integer: false
            }
        );
        assert!(axis("policy.hg1.ik_iterations=1:5:5").integer);
        assert_eq!(axis("a=0:1").n, None);
        for (spec, want) in [
            ("a", "expected KEY=LO:HI:N"),
            ("=0:1:2", "no key"),
            ("a=0:1:2:3", "LO:HI:N"),
            ("a=x:1:2", "LO \"x\" is not a number"),
            ("a=0:inf:2", "not finite"),
            ("a=1:0:2", "LO is above HI"),
            ("a=0:1:0", "at least 1"),
            ("a=0:1:-2", "not a count"),
            ("a=1:1:3", "N must be 1"),
        ] {
            let e = parse_axis(spec).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(spec), "{spec}: {e}");
        }
        let twice = parse_axes(&["a=0:1:2,b=0:1:2".into(), "a=1:2:2".into()]).unwrap_err();
        assert!(twice.to_string().contains("`a` is swept twice"), "{twice}");
    }

    fn values(p: &Point) -> Vec<f64> {
        p.values.iter().map(|(_, v)| v.as_f64()).collect()
    }

    #[test]
    fn one_at_a_time_has_the_baseline_then_each_axis_alone() {
        let axes = vec![axis("a=0.0:1.0:3"), axis("b=10.0:20.0:2")];
        assert!(
            axis("a=0:1:3").integer,
            "integers as written, for a key of unknown type"
        );
        let p = points(&axes, Design::OneAtATime, 1).unwrap();
        assert_eq!(p.len(), 1 + 3 + 2);
        assert!(p[0].values.is_empty() && p[0].varied.is_empty());
        assert_eq!(values(&p[1]), [0.0]);
        assert_eq!(values(&p[2]), [0.5]);
        assert_eq!(values(&p[3]), [1.0]);
        assert_eq!(p[4].varied, ["b"]);
        assert_eq!(values(&p[5]), [20.0]);
        assert!(p.iter().enumerate().all(|(i, q)| q.index == i));
    }

    #[test]
    fn a_grid_has_every_combination_last_axis_fastest() {
        let axes = vec![axis("a=0.0:1.0:2"), axis("b=0.0:2.0:3")];
        let p = points(&axes, Design::Grid, 1).unwrap();
        let got: Vec<Vec<f64>> = p.iter().map(values).collect();
        let mut want = Vec::new();
        for a in [0.0, 1.0] {
            for b in [0.0, 1.0, 2.0] {
                want.push(vec![a, b]);
            }
        }
        assert_eq!(got, want);
        assert!(points(&[axis("a=0:1")], Design::Grid, 1).is_err());
    }

    #[test]
    fn a_latin_hypercube_has_one_point_per_stratum_on_every_axis() {
        let axes = vec![axis("a=0.0:1.0"), axis("b=-2.0:2.0"), axis("c=5.0:6.0:9")];
        let n = 16;
        let p = points(&axes, Design::LatinHypercube(n), 7).unwrap();
        assert_eq!(p.len(), n);
        for (d, a) in axes.iter().enumerate() {
            let mut strata: Vec<usize> = p
                .iter()
                .map(|q| {
                    let x = q.values[d].1.as_f64();
                    assert!(x >= a.lo && x <= a.hi);
                    (((x - a.lo) / (a.hi - a.lo)) * n as f64).floor() as usize
                })
                .collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "axis {}", a.key);
        }
        // Seeded: the same seed gives the same points, another seed others.
        assert_eq!(p, points(&axes, Design::LatinHypercube(n), 7).unwrap());
        assert_ne!(p, points(&axes, Design::LatinHypercube(n), 8).unwrap());
    }

    #[test]
    fn integer_axes_round_and_follow_the_replaced_value() {
        let mut axes = vec![axis("k=1:4:3"), axis("f=1:4:2")];
        let base = BTreeMap::from([
            ("k".to_string(), Some(Number::Integer(2))),
            ("f".to_string(), Some(Number::Float(2.0))),
        ]);
        settle_types(&mut axes, &base);
        let p = points(&axes, Design::OneAtATime, 1).unwrap();
        assert_eq!(p[2].values[0].1, Number::Integer(3)); // 2.5 rounds to 3
        assert_eq!(p[4].values[0].1, Number::Float(1.0));
        let m = p[1].metadata(Design::OneAtATime, &axes, &base);
        assert_eq!(m[graspcue_log::run_meta::SWEEP_VARIED], "k");
        assert_eq!(m["sweep.value.k"], "1");
        assert_eq!(m["sweep.value.f"], "2.0");
        let csv = manifest_csv(&p, Design::OneAtATime, &axes, &base);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "point,dir,design,varied,k,f");
        assert_eq!(lines[1], "0,point-000,one_at_a_time,\"\",2,2.0");
        assert_eq!(lines[5], "4,point-004,one_at_a_time,\"f\",2,1.0");
    }
}
