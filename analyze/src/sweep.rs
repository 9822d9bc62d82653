//! A sensitivity sweep (`graspcue study --sweep`) analysed: every claim at every point, and
//! how much of the swept range each claim survives.
//!
//! The points are read from the logs' run metadata (`sweep.point`, `sweep.varied`,
//! `sweep.value.<key>`, written by `graspcue-record`'s sweep), so shards merged in any layout
//! analyse the same. At each point the claims are evaluated as for a study
//! ([`crate::claims::evaluate`]). A claim *holds* at a point when, for a claim of a size, the
//! simulated effect has the claimed direction and lies within the claimed size's neighbourhood
//! (the point estimate: the interval's share is reported beside it), and otherwise when its
//! verdict there is `reproduced`. Over a set of points (all of them, and for a one-at-a-time
//! sweep each parameter's points with the baseline) the robustness row gives the shares of the
//! testable points where the direction holds, where the interval excludes no effect, where the
//! size is within the neighbourhood and where the claim holds, and the summary: *holds across
//! the range* (every testable point), *holds in part of the range* (some), *holds nowhere*
//! (none), or *not testable*.

use crate::claims::{self, Claim, ClaimedSize, Verdict};
use crate::figures::{self, EffectSeries, Figure};
use crate::tables;
use crate::trial_data::TrialData;
use crate::AnalyzeError;
use graspcue_log::run_meta::SweepMeta;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A point as its logs' run metadata describes it.
pub type PointInfo = SweepMeta;

/// The sweep point of a log (`None` outside a sweep).
pub fn point_info(t: &TrialData) -> Option<PointInfo> {
    SweepMeta::from_entries(&t.sweep)
}

/// One point analysed.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub info: PointInfo,
    pub trials: usize,
    pub claims: Vec<Claim>,
}

/// One robustness row: a claim over a set of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Robustness {
    pub claim_id: String,
    pub source: String,
    pub claim: String,
    /// `all points`, or the parameter whose points (with the baseline) the row covers.
    pub scope: String,
    pub points: usize,
    pub testable: usize,
    pub direction_share: Option<f64>,
    /// Share where the 95 % interval excludes no effect (claims of a size).
    pub significant_share: Option<f64>,
    /// Share where the estimate is within the claimed neighbourhood (claims of a size).
    pub size_share: Option<f64>,
    pub holds_share: Option<f64>,
    pub summary: &'static str,
}

/// A sweep analysed.
#[derive(Clone, Debug)]
pub struct SweepAnalysis {
    pub design: String,
    pub axes: Vec<String>,
    pub points: Vec<SweepPoint>,
    pub robustness: Vec<Robustness>,
    pub tables: Vec<PathBuf>,
    pub figures: Vec<Figure>,
}

/// Whether the claim holds at a point (see the module's rule).
pub fn holds(c: &Claim) -> bool {
    match &c.effect {
        Some(e) => e.direction_holds() && e.size_holds() && c.parts_hold,
        None => c.verdict == Verdict::Reproduced,
    }
}

fn direction(c: &Claim) -> bool {
    match &c.effect {
        Some(e) => e.direction_holds(),
        None => matches!(c.verdict, Verdict::Reproduced | Verdict::Partly),
    }
}

fn share(n: usize, of: usize) -> Option<f64> {
    (of > 0).then(|| n as f64 / of as f64)
}

/// The summary of a robustness row from its share of holding points.
pub fn summary(holds_share: Option<f64>) -> &'static str {
    match holds_share {
        None => "not testable",
        Some(s) if s >= 1.0 => "holds across the range",
        Some(s) if s > 0.0 => "holds in part of the range",
        Some(_) => "holds nowhere",
    }
}

/// Every claim the points have (the first of each id that passes `keep`), in the order of
/// first appearance: a claim per task appears only at points whose task has trials, so no one
/// point's list is the sweep's. Each point's own claim is then found by its id.
fn claim_order<'a>(
    points: impl Iterator<Item = &'a SweepPoint>,
    keep: impl Fn(&Claim) -> bool,
) -> Vec<&'a Claim> {
    let mut firsts: Vec<&Claim> = Vec::new();
    for c in points.flat_map(|p| &p.claims) {
        if keep(c) && !firsts.iter().any(|f| f.id == c.id) {
            firsts.push(c);
        }
    }
    firsts
}

fn robustness_rows(points: &[&SweepPoint], scope: &str) -> Vec<Robustness> {
    let mut out = Vec::new();
    for c0 in claim_order(points.iter().copied(), |_| true) {
        let at: Vec<&Claim> = points
            .iter()
            .filter_map(|p| p.claims.iter().find(|c| c.id == c0.id))
            .filter(|c| c.verdict != Verdict::NotTestable)
            .collect();
        let n = at.len();
        let sized: Vec<&claims::Effect> = at.iter().filter_map(|c| c.effect.as_ref()).collect();
        let holds_share = share(at.iter().filter(|c| holds(c)).count(), n);
        out.push(Robustness {
            claim_id: c0.id.clone(),
            source: c0.source.to_string(),
            claim: c0.claim.clone(),
            scope: scope.to_string(),
            points: points.len(),
            testable: n,
            direction_share: share(at.iter().filter(|c| direction(c)).count(), n),
            significant_share: (!sized.is_empty())
                .then(|| {
                    share(
                        sized.iter().filter(|e| e.significant()).count(),
                        sized.len(),
                    )
                })
                .flatten(),
            size_share: (!sized.is_empty())
                .then(|| share(sized.iter().filter(|e| e.size_holds()).count(), sized.len()))
                .flatten(),
            holds_share,
            summary: summary(holds_share),
        });
    }
    out
}

/// The sweep point of a log from its run metadata alone (the scan; no message is decoded):
/// the streaming analysis groups files by it before reading them. `None` outside a sweep, or
/// for a file that cannot be opened (its full read reports why).
pub fn point_of_file(path: &Path) -> Option<usize> {
    let reader = graspcue_log::mcap_read::LogReader::open(path).ok()?;
    let run = reader.index().log_meta().run?;
    SweepMeta::from_entries(&run.extra).map(|m| m.index)
}

/// The claims at one point, from its trials (all of one `sweep.point`); `None` for no trial.
/// An axis the point leaves at the baseline may have different values in different scenarios
/// (the clutter scene's own `depth_bias_ratio`): such a value is `baseline` (unknown) for the
/// point as a whole, and the point is left out of that parameter's figure.
pub fn evaluate_point(trials: &[&TrialData]) -> Result<Option<SweepPoint>, AnalyzeError> {
    let infos: Vec<PointInfo> = trials.iter().filter_map(|t| point_info(t)).collect();
    let Some(mut info) = infos.first().cloned() else {
        return Ok(None);
    };
    for (k, v) in info.values.iter_mut() {
        if infos.iter().any(|i| i.values.get(k) != Some(v)) {
            *v = "baseline".into();
        }
    }
    let df = tables::trials_frame(trials)?;
    let groups = tables::group_rows(&tables::policies_frame(&df)?)?;
    Ok(Some(SweepPoint {
        info,
        trials: trials.len(),
        claims: claims::evaluate(&groups, trials),
    }))
}

/// Analyse the swept logs (each with its `sweep.point`): claims per point, robustness rows,
/// tables `sweep_effects` and `robustness` (CSV, Parquet) in `tables_dir`, one figure per
/// swept parameter in `figures_dir`. `None` when no log is of a sweep.
pub fn analyze_sweep(
    swept: &[&TrialData],
    tables_dir: &Path,
    figures_dir: &Path,
) -> Result<Option<SweepAnalysis>, AnalyzeError> {
    let mut by_point: BTreeMap<usize, Vec<&TrialData>> = BTreeMap::new();
    for t in swept {
        if let Some(info) = point_info(t) {
            by_point.entry(info.index).or_default().push(t);
        }
    }
    let mut points = Vec::new();
    for trials in by_point.values() {
        points.extend(evaluate_point(trials)?);
    }
    summarize(points, tables_dir, figures_dir)
}

/// The sweep from its points' claims (in point order): robustness rows, tables and figures.
/// `None` for no point.
pub fn summarize(
    mut points: Vec<SweepPoint>,
    tables_dir: &Path,
    figures_dir: &Path,
) -> Result<Option<SweepAnalysis>, AnalyzeError> {
    points.sort_by_key(|p| p.info.index);
    let Some(first) = points.first() else {
        return Ok(None);
    };
    let (design, axes) = (first.info.design.clone(), first.info.axes.clone());
    // Robustness: all points; each parameter of a one-at-a-time sweep with the baseline.
    let all: Vec<&SweepPoint> = points.iter().collect();
    let mut robustness = robustness_rows(&all, "all points");
    let one_at_a_time = design == "one_at_a_time";
    if one_at_a_time {
        for key in &axes {
            let of_key: Vec<&SweepPoint> = points
                .iter()
                .filter(|p| p.info.varied.is_empty() || p.info.varied == [key.clone()])
                .collect();
            robustness.extend(robustness_rows(&of_key, key));
        }
    }

    // Tables.
    let mut table_files = Vec::new();
    let mut effects = effects_frame(&points, &axes)?;
    tables::write_both(&mut effects, tables_dir, "sweep_effects")?;
    table_files.extend(["sweep_effects.csv", "sweep_effects.parquet"].map(|f| tables_dir.join(f)));
    let mut rob = robustness_frame(&robustness)?;
    tables::write_both(&mut rob, tables_dir, "robustness")?;
    table_files.extend(["robustness.csv", "robustness.parquet"].map(|f| tables_dir.join(f)));

    // A figure per swept parameter: every claim of a size against the parameter.
    let mut figs = Vec::new();
    for key in &axes {
        let on_axis: Vec<&SweepPoint> = points
            .iter()
            .filter(|p| {
                !one_at_a_time || p.info.varied.is_empty() || p.info.varied == [key.clone()]
            })
            .collect();
        let mut series: Vec<EffectSeries> = Vec::new();
        for c0 in claim_order(points.iter(), |c| c.effect.is_some()) {
            let mut pts: Vec<(f64, f64, Option<(f64, f64)>)> = on_axis
                .iter()
                .filter_map(|p| {
                    let x = p.info.value(key)?;
                    let e = p.claims.iter().find(|c| c.id == c0.id)?.effect.as_ref()?;
                    Some((x, e.estimate, e.ci95))
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let claimed: ClaimedSize = c0.effect.as_ref().map(|e| e.claimed).expect("filtered");
            series.push(EffectSeries {
                claim_id: c0.id.clone(),
                title: c0.claim.clone(),
                points: pts,
                claimed,
            });
        }
        if series.iter().any(|s| !s.points.is_empty()) {
            figs.push(figures::sweep_parameter(figures_dir, key, &series)?);
        }
    }
    Ok(Some(SweepAnalysis {
        design,
        axes,
        points,
        robustness,
        tables: table_files,
        figures: figs,
    }))
}

fn effects_frame(points: &[SweepPoint], axes: &[String]) -> Result<DataFrame, AnalyzeError> {
    let mut point = Vec::new();
    let mut varied = Vec::new();
    let mut axis_values: Vec<Vec<Option<f64>>> = vec![Vec::new(); axes.len()];
    let mut trials = Vec::new();
    let mut id = Vec::new();
    let mut source = Vec::new();
    let mut verdict = Vec::new();
    let mut estimate = Vec::new();
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    let mut claimed_lo = Vec::new();
    let mut claimed_hi = Vec::new();
    let mut direction_holds = Vec::new();
    let mut size_holds = Vec::new();
    let mut holds_v = Vec::new();
    for p in points {
        for c in &p.claims {
            point.push(p.info.index as u32);
            varied.push(p.info.varied.join(","));
            for (k, col) in axes.iter().zip(axis_values.iter_mut()) {
                col.push(p.info.value(k));
            }
            trials.push(p.trials as u32);
            id.push(c.id.clone());
            source.push(c.source.to_string());
            verdict.push(c.verdict.as_str().to_string());
            let e = c.effect.as_ref();
            estimate.push(e.map(|e| e.estimate));
            lo.push(e.and_then(|e| e.ci95).map(|c| c.0));
            hi.push(e.and_then(|e| e.ci95).map(|c| c.1));
            claimed_lo.push(e.map(|e| e.claimed.neighbourhood().0));
            claimed_hi.push(
                e.map(|e| e.claimed.neighbourhood().1)
                    .filter(|v| v.is_finite()),
            );
            direction_holds.push((c.verdict != Verdict::NotTestable).then(|| direction(c)));
            size_holds.push(e.map(|e| e.size_holds()));
            holds_v.push((c.verdict != Verdict::NotTestable).then(|| holds(c)));
        }
    }
    let n = point.len();
    let mut cols = vec![
        Column::new("point".into(), point),
        Column::new("varied".into(), varied),
    ];
    for (k, col) in axes.iter().zip(axis_values) {
        cols.push(Column::new(k.as_str().into(), col));
    }
    cols.extend([
        Column::new("trials".into(), trials),
        Column::new("claim".into(), id),
        Column::new("source".into(), source),
        Column::new("verdict".into(), verdict),
        Column::new("effect".into(), estimate),
        Column::new("effect_ci95_lo".into(), lo),
        Column::new("effect_ci95_hi".into(), hi),
        Column::new("claimed_lo".into(), claimed_lo),
        Column::new("claimed_hi".into(), claimed_hi),
        Column::new("direction_holds".into(), direction_holds),
        Column::new("size_holds".into(), size_holds),
        Column::new("holds".into(), holds_v),
    ]);
    Ok(DataFrame::new(n, cols)?)
}

fn robustness_frame(rows: &[Robustness]) -> Result<DataFrame, AnalyzeError> {
    let n = rows.len();
    let col_s = |name: &str, f: &dyn Fn(&Robustness) -> String| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<String>>())
    };
    let col_f = |name: &str, f: &dyn Fn(&Robustness) -> Option<f64>| {
        Column::new(
            name.into(),
            rows.iter().map(f).collect::<Vec<Option<f64>>>(),
        )
    };
    let col_u = |name: &str, f: &dyn Fn(&Robustness) -> u32| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<u32>>())
    };
    Ok(DataFrame::new(
        n,
        vec![
            col_s("claim", &|r| r.claim_id.clone()),
            col_s("source", &|r| r.source.clone()),
            col_s("scope", &|r| r.scope.clone()),
            col_u("points", &|r| r.points as u32),
            col_u("testable", &|r| r.testable as u32),
            col_f("direction_share", &|r| r.direction_share),
            col_f("significant_share", &|r| r.significant_share),
            col_f("size_share", &|r| r.size_share),
            col_f("holds_share", &|r| r.holds_share),
            col_s("summary", &|r| r.summary.to_string()),
            col_s("claim_text", &|r| r.claim.clone()),
        ],
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(id: &str, verdict: Verdict, effect: Option<(f64, (f64, f64))>) -> Claim {
        Claim {
            id: id.into(),
            source: "seed 000",
            claim: id.into(),
            result: String::new(),
            verdict,
            caveat: String::new(),
            effect: effect.map(|(estimate, ci)| claims::Effect {
                measure: String::new(),
                estimate,
                ci95: Some(ci),
                claimed: ClaimedSize::About(0.28),
            }),
            by_construction: false,
            parts_hold: true,
        }
    }

    fn point(index: usize, varied: &[&str], claims: Vec<Claim>) -> SweepPoint {
        SweepPoint {
            info: PointInfo {
                index,
                design: "one_at_a_time".into(),
                varied: varied.iter().map(|s| s.to_string()).collect(),
                values: BTreeMap::new(),
                axes: vec!["a".into(), "b".into()],
            },
            trials: 10,
            claims,
        }
    }

    #[test]
    fn robustness_shares_and_summaries() {
        // Claim x: effect 0.3 (in [0.14, 0.42]) at p0 and p1, 0.6 (too big) at p2, −0.1 at p3.
        // Claim y: reproduced at every testable point; not testable at p3.
        let pts = [
            point(
                0,
                &[],
                vec![
                    claim("x", Verdict::Reproduced, Some((0.3, (0.1, 0.5)))),
                    claim("y", Verdict::Reproduced, None),
                ],
            ),
            point(
                1,
                &["a"],
                vec![
                    claim("x", Verdict::Partly, Some((0.3, (-0.1, 0.7)))),
                    claim("y", Verdict::Reproduced, None),
                ],
            ),
            point(
                2,
                &["a"],
                vec![
                    claim("x", Verdict::Partly, Some((0.6, (0.4, 0.8)))),
                    claim("y", Verdict::Reproduced, None),
                ],
            ),
            point(
                3,
                &["b"],
                vec![
                    claim("x", Verdict::NotReproduced, Some((-0.1, (-0.3, 0.1)))),
                    claim("y", Verdict::NotTestable, None),
                ],
            ),
        ];
        let all: Vec<&SweepPoint> = pts.iter().collect();
        let rows = robustness_rows(&all, "all points");
        let x = &rows[0];
        assert_eq!((x.points, x.testable), (4, 4));
        assert_eq!(x.direction_share, Some(0.75));
        assert_eq!(x.significant_share, Some(0.5));
        assert_eq!(x.size_share, Some(0.5));
        assert_eq!(x.holds_share, Some(0.5));
        assert_eq!(x.summary, "holds in part of the range");
        let y = &rows[1];
        assert_eq!(
            (y.testable, y.holds_share, y.size_share),
            (3, Some(1.0), None)
        );
        assert_eq!(y.summary, "holds across the range");
        // Parameter b's points with the baseline: x holds at p0 only.
        let b: Vec<&SweepPoint> = [&pts[0], &pts[3]].into();
        let rows = robustness_rows(&b, "b");
        assert_eq!(rows[0].holds_share, Some(0.5));
        assert_eq!(summary(Some(0.0)), "holds nowhere");
        // A claim only some points have (a task with trials there) gets its row, over them.
        let late = [
            point(
                0,
                &[],
                vec![claim("x", Verdict::Reproduced, Some((0.3, (0.1, 0.5))))],
            ),
            point(
                1,
                &["a"],
                vec![
                    claim("z", Verdict::Reproduced, None),
                    claim("x", Verdict::Partly, Some((0.6, (0.4, 0.8)))),
                ],
            ),
        ];
        let rows = robustness_rows(&late.iter().collect::<Vec<_>>(), "all points");
        let ids: Vec<&str> = rows.iter().map(|r| r.claim_id.as_str()).collect();
        assert_eq!(ids, ["x", "z"]);
        assert_eq!((rows[0].testable, rows[0].holds_share), (2, Some(0.5)));
        assert_eq!((rows[1].testable, rows[1].holds_share), (1, Some(1.0)));
        assert_eq!(summary(None), "not testable");
    }
}
