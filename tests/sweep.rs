//! `graspcue study --sweep` and the analysis of a sweep: each point runs with its overrides
//! (logged in the scenario text and the run metadata), reruns and shard splits give the same
//! bytes, bad keys and ranges are usage errors that name them; the analysis' effects and
//! robustness shares match a computation from the recorder's own `trials.csv`; one torque jump
//! edited into a P7 log turns the HG-2 shape verdict to not reproduced.

mod common;
use common::*;
use graspcue_log::mcap_read::{read_file, write_contents};
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::{Cue, RosMessage};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("sweep")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

const AXES: [&str; 2] = [
    "--sweep=operator.cue_compliance=0.25:0.75:2",
    "--sweep=policy.p7.kp_nm_per_rad=2:6:2",
];

fn sweep(out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec![
        "study",
        "--scenarios",
        "task1",
        "--policies",
        "P1,P7",
        "--reps",
        "2",
        "--seed0",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(&AXES);
    args.extend_from_slice(extra);
    graspcue(&args)
}

/// The sweep every test reads (run once).
fn the_sweep() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = dir("whole");
        let (code, out, err) = sweep(&d, &["--jobs", "2"]);
        assert_eq!(code, 0, "{out}{err}");
        d
    })
}

/// Every file under `d` (relative path → bytes), the CSV tables without the directory in
/// their log paths.
fn files(d: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut dirs = vec![d.to_path_buf()];
    while let Some(x) = dirs.pop() {
        for e in std::fs::read_dir(&x).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
                continue;
            }
            let rel = p.strip_prefix(d).unwrap().to_string_lossy().into_owned();
            let mut bytes = std::fs::read(&p).unwrap();
            if rel.ends_with(".csv") {
                bytes = String::from_utf8(bytes)
                    .unwrap()
                    .replace(d.to_str().unwrap(), "")
                    .into_bytes();
            }
            out.insert(rel, bytes);
        }
    }
    out
}

#[test]
fn each_point_runs_with_its_overrides_and_says_so_in_its_logs() {
    let d = the_sweep();
    let manifest = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = manifest.lines().collect();
    assert_eq!(
        lines,
        [
            "point,dir,design,varied,operator.cue_compliance,policy.p7.kp_nm_per_rad",
            // The baseline: task1.toml sets neither, so the trial sections' defaults.
            "0,point-000,one_at_a_time,\"\",0.5,4.0",
            "1,point-001,one_at_a_time,\"operator.cue_compliance\",0.25,4.0",
            "2,point-002,one_at_a_time,\"operator.cue_compliance\",0.75,4.0",
            "3,point-003,one_at_a_time,\"policy.p7.kp_nm_per_rad\",0.5,2.0",
            "4,point-004,one_at_a_time,\"policy.p7.kp_nm_per_rad\",0.5,6.0",
        ]
    );
    for p in 0..5 {
        let table = std::fs::read_to_string(d.join(format!("point-{p:03}/trials.csv"))).unwrap();
        assert_eq!(table.lines().count(), 1 + 4, "point {p}: {table}");
    }
    // The logged scenario text carries the override; the run metadata the point.
    let log = read_file(d.join("point-001/task1-P7-seed2.mcap")).unwrap();
    let meta = log.log_meta();
    let text = meta.scenario.unwrap().text.unwrap();
    let file: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(file["operator"]["cue_compliance"].as_float(), Some(0.25));
    let run = meta.run.unwrap();
    assert_eq!(run.extra["sweep.point"], "1");
    assert_eq!(run.extra["sweep.varied"], "operator.cue_compliance");
    assert_eq!(run.extra["sweep.value.operator.cue_compliance"], "0.25");
    assert_eq!(run.extra["sweep.value.policy.p7.kp_nm_per_rad"], "4.0");
    let log = read_file(d.join("point-003/task1-P7-seed1.mcap")).unwrap();
    let text = log.log_meta().scenario.unwrap().text.unwrap();
    let file: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(file["policy"]["p7"]["kp_nm_per_rad"].as_float(), Some(2.0));
    // The gain reaches the trial: P7's cue differs from the baseline's, P1's does not.
    let same = |a: &str, b: &str| {
        let (x, y) = (read_file(d.join(a)).unwrap(), read_file(d.join(b)).unwrap());
        let cues = |l: &graspcue_log::mcap_read::LogContents| {
            l.typed(&graspcue_log::topics::CUE)
                .into_iter()
                .map(|(_, m)| m.unwrap().informative_torques_nm)
                .collect::<Vec<_>>()
        };
        cues(&x) == cues(&y)
    };
    assert!(!same(
        "point-000/task1-P7-seed1.mcap",
        "point-003/task1-P7-seed1.mcap"
    ));
    assert!(same(
        "point-000/task1-P1-seed1.mcap",
        "point-003/task1-P1-seed1.mcap"
    ));
    // A point's plan is shared with the others (only trial sections differ): its logs' messages
    // are those of `graspcue record` of the point's own scenario text, planned on its own.
    let swept = d.join("point-003/task1-P7-seed1.mcap");
    let own = dir("own-record");
    std::fs::create_dir_all(&own).unwrap();
    std::fs::write(own.join("task1.toml"), &text).unwrap();
    let alone = own.join("alone.mcap");
    let (code, out, err) = graspcue(&[
        "record",
        "--scenario",
        own.join("task1.toml").to_str().unwrap(),
        "--policy",
        "P7",
        "--seed",
        "1",
        "--out",
        alone.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let messages = |p: &Path| {
        let l = read_file(p).unwrap();
        l.messages
            .iter()
            .map(|m| (l.topic_of(m).to_string(), m.log_time, m.data.clone()))
            .collect::<Vec<_>>()
    };
    let (a, b) = (messages(&swept), messages(&alone));
    assert_eq!(a.len(), b.len());
    assert!(
        a == b,
        "a swept log's messages differ from the same trial recorded alone"
    );
    // A swept log verifies from what it carries.
    let (code, out, err) = graspcue(&["verify", d.join("point-003").to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn reruns_and_shards_give_the_same_bytes() {
    let whole = files(the_sweep());
    let again = dir("again");
    let (code, out, err) = sweep(&again, &["--jobs", "1"]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        files(&again),
        whole,
        "a rerun (another thread count) differs"
    );
    let sharded = dir("sharded");
    for s in ["1/2", "2/2"] {
        let (code, out, err) = sweep(&sharded, &["--shard", s]);
        assert_eq!(code, 0, "{out}{err}");
    }
    let shards = files(&sharded);
    let logs = |m: &BTreeMap<String, Vec<u8>>| -> BTreeMap<String, Vec<u8>> {
        m.iter()
            .filter(|(k, _)| k.ends_with(".mcap") || k.as_str() == "sweep.csv")
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    };
    assert_eq!(
        logs(&shards),
        logs(&whole),
        "the shards' logs are not the whole's"
    );
    // Each point's two shard tables hold the whole table's rows.
    for p in 0..5 {
        let rows = |name: &str| -> Vec<String> {
            let mut r: Vec<String> = String::from_utf8(
                shards
                    .get(&format!("point-{p:03}/{name}"))
                    .or(whole.get(&format!("point-{p:03}/{name}")))
                    .unwrap()
                    .clone(),
            )
            .unwrap()
            .lines()
            .skip(1)
            .map(String::from)
            .collect();
            r.sort();
            r
        };
        let mut both = rows("trials-shard-1-of-2.csv");
        both.extend(rows("trials-shard-2-of-2.csv"));
        both.sort();
        assert_eq!(both, rows("trials.csv"), "point {p}");
    }
}

#[test]
fn bad_sweeps_are_usage_errors_that_name_the_problem() {
    let out = dir("bad");
    for (spec, want) in [
        ("operator.complianc=0.1:0.9:3", "unknown field `complianc`"),
        (
            "operator.cue_compliance=0.5:2.0:3",
            "operator.cue_compliance: must be between 0 and 1",
        ),
        ("operator.cue_compliance=0.9:0.1:3", "LO is above HI"),
        ("operator.cue_compliance=0.1:0.9:0", "N must be at least 1"),
        ("operator.cue_compliance", "expected KEY=LO:HI:N"),
        ("name=1:2:2", "`name`: is a string, not a number"),
        ("objects[4].position_m[0]=0.1:0.2:2", "index 4 is past"),
    ] {
        let (code, stdout, err) = graspcue(&[
            "study",
            "--scenarios",
            "task1",
            "--policies",
            "P1",
            "--reps",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--sweep",
            spec,
        ]);
        assert_eq!(code, 2, "{spec}: {stdout}{err}");
        assert!(err.contains(want), "{spec}: {err}");
        assert!(!out.join("point-000").exists(), "{spec}: a trial ran");
    }
    // --grid and --samples need --sweep, and exclude each other.
    let base = [
        "study",
        "--scenarios",
        "task1",
        "--out",
        out.to_str().unwrap(),
    ];
    for extra in [
        vec!["--grid"],
        vec!["--samples", "4"],
        vec![
            "--sweep",
            "operator.cue_compliance=0.1:0.9:2",
            "--grid",
            "--samples",
            "3",
        ],
    ] {
        let mut args = base.to_vec();
        args.extend(extra.iter().copied());
        let (code, _, err) = graspcue(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
    }
    // A Latin hypercube takes LO:HI; the other designs need N.
    let (code, _, err) = graspcue(&[
        "study",
        "--scenarios",
        "task1",
        "--out",
        out.to_str().unwrap(),
        "--sweep",
        "operator.cue_compliance=0.1:0.9",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("give N"), "{err}");
}

/// A CSV line's cells (double-quoted cells may hold commas; no escaped quotes in our tables).
fn cells(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            c => out.last_mut().unwrap().push(c),
        }
    }
    out
}

/// A CSV file as rows of named cells.
fn csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = cells(lines.next().unwrap());
    lines
        .map(|l| header.iter().cloned().zip(cells(l)).collect())
        .collect()
}

#[test]
fn the_analysis_of_a_sweep_matches_a_computation_from_the_recorders_tables() {
    let d = the_sweep();
    let report = dir("report");
    let (code, out, err) = graspcue(&[
        "analyze",
        d.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("sweep: 5 points (one_at_a_time)"), "{out}");
    let tau = graspcue_scenario::Scenario::load(Path::new(&scenario_path("task1.toml")))
        .unwrap()
        .trial
        .params
        .timeout_secs;
    // The effect of "P7 28 % faster than P1 in Task I" at each point, from the recorder's
    // trials.csv: the restricted mean of min(T, τ), a trial without a grasp at τ.
    let mut holds = 0;
    let effects = csv(&report.join("tables/sweep_effects.csv"));
    for p in 0..5 {
        let rows = csv(&d.join(format!("point-{p:03}/trials.csv")));
        let rmst = |policy: &str| {
            let t: Vec<f64> = rows
                .iter()
                .filter(|r| r["policy"] == policy)
                .map(|r| {
                    r["time_to_grasp_secs"]
                        .parse::<f64>()
                        .map_or(tau, |t| t.min(tau))
                })
                .collect();
            assert_eq!(t.len(), 2);
            t.iter().sum::<f64>() / t.len() as f64
        };
        let want = 1.0 - rmst("P7") / rmst("P1");
        let row = effects
            .iter()
            .find(|r| r["point"] == p.to_string() && r["claim"] == "hg2_faster_task1")
            .unwrap_or_else(|| panic!("no row for point {p}"));
        let got: f64 = row["effect"].parse().unwrap();
        assert!((got - want).abs() < 1e-9, "point {p}: {got} vs {want}");
        let in_size = want > 0.0 && (0.14..=0.42).contains(&want);
        assert_eq!(row["size_holds"], in_size.to_string(), "point {p}");
        assert_eq!(row["holds"], in_size.to_string(), "point {p}");
        holds += in_size as usize;
    }
    let rob = csv(&report.join("tables/robustness.csv"));
    let row = rob
        .iter()
        .find(|r| r["claim"] == "hg2_faster_task1" && r["scope"] == "all points")
        .unwrap();
    assert_eq!(row["testable"], "5");
    let share: f64 = row["holds_share"].parse().unwrap();
    assert!(
        (share - holds as f64 / 5.0).abs() < 1e-12,
        "{share} vs {holds}/5"
    );
    let summary = match holds {
        5 => "holds across the range",
        0 => "holds nowhere",
        _ => "holds in part of the range",
    };
    assert_eq!(row["summary"], summary);
    // The report has the robustness table and a figure per swept parameter.
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("### Robustness"), "no robustness table");
    for key in ["operator_cue_compliance", "policy_p7_kp_nm_per_rad"] {
        assert!(
            report.join(format!("figures/sweep_{key}.png")).exists(),
            "{key}"
        );
        assert!(md.contains(&format!("figures/sweep_{key}.png")), "{key}");
    }
    assert!(md.contains("How the verdicts are reached"));
}

fn hg2_verdict(log: &Path, out: &Path) -> String {
    let (code, stdout, err) = graspcue(&[
        "analyze",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    stdout
        .lines()
        .find(|l| l.contains("With HG-2, informative torques"))
        .and_then(|l| l.split(" -> ").nth(1))
        .unwrap_or_else(|| panic!("no HG-2 shape claim in {stdout}"))
        .to_string()
}

#[test]
fn one_torque_jump_turns_the_hg2_shape_verdict_to_not_reproduced() {
    let golden = PathBuf::from("datasets/golden/task1-p7-seed18.mcap");
    let d = dir("jump");
    std::fs::create_dir_all(&d).unwrap();
    assert_eq!(hg2_verdict(&golden, &d.join("as-recorded")), "reproduced");
    // The tick of the largest |τ_inf|: its torques raised by 10 %, a jump of 10 % of the old
    // peak (9 % of the new) on one tick, where the law's own steps stay below 1 %.
    let mut contents = read_file(&golden).unwrap();
    let channel = contents
        .channels
        .values()
        .find(|c| c.topic == "/cue")
        .unwrap()
        .id;
    let norm = |c: &Cue| c.informative_torques_nm.iter().map(|v| v * v).sum::<f64>();
    let peak = contents
        .messages
        .iter()
        .enumerate()
        .filter(|(_, m)| m.channel_id == channel)
        .map(|(i, m)| (i, norm(&Cue::decode(&m.data).unwrap())))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
        .0;
    let m = &mut contents.messages[peak];
    let mut cue = Cue::decode(&m.data).unwrap();
    for v in cue.informative_torques_nm.iter_mut() {
        *v *= 1.1;
    }
    m.data = cue.encode().unwrap();
    let edited = d.join("edited.mcap");
    write_contents(&contents, &edited, &WriterOptions::default()).unwrap();
    assert_eq!(hg2_verdict(&edited, &d.join("edited")), "not reproduced");
}

#[test]
fn a_grid_and_a_latin_hypercube_from_the_command_line() {
    let run = |name: &str, extra: &[&str]| -> Vec<BTreeMap<String, String>> {
        let d = dir(name);
        let mut args = vec![
            "study",
            "--scenarios",
            "task1",
            "--policies",
            "P1",
            "--reps",
            "1",
            "--seed0",
            "3",
            "--out",
            d.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = graspcue(&args);
        assert_eq!(code, 0, "{out}{err}");
        let rows = csv(&d.join("sweep.csv"));
        for r in &rows {
            let log = d.join(&r["dir"]).join("task1-P1-seed3.mcap");
            assert!(log.exists(), "{}", log.display());
        }
        rows
    };
    let grid = run(
        "grid",
        &[
            "--sweep",
            "operator.cue_compliance=0.2:0.8:2,operator.stall_secs=1.0:3.0:2",
            "--grid",
        ],
    );
    let cells: Vec<(String, String)> = grid
        .iter()
        .map(|r| {
            assert_eq!(r["design"], "grid");
            (
                r["operator.cue_compliance"].clone(),
                r["operator.stall_secs"].clone(),
            )
        })
        .collect();
    assert_eq!(
        cells,
        [
            ("0.2", "1.0"),
            ("0.2", "3.0"),
            ("0.8", "1.0"),
            ("0.8", "3.0")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    let n = 4;
    let lhs = run(
        "lhs",
        &[
            "--sweep",
            "operator.cue_compliance=0.2:0.6,operator.reaction_delay_secs=0.1:0.3",
            "--samples",
            "4",
        ],
    );
    assert_eq!(lhs.len(), n);
    // One point in each quarter of each range.
    for (key, lo, hi) in [
        ("operator.cue_compliance", 0.2, 0.6),
        ("operator.reaction_delay_secs", 0.1, 0.3),
    ] {
        let mut strata: Vec<usize> = lhs
            .iter()
            .map(|r| {
                assert_eq!(r["design"], "latin_hypercube");
                let x: f64 = r[key].parse().unwrap();
                assert!((lo..=hi).contains(&x), "{key} {x}");
                (((x - lo) / (hi - lo)) * n as f64).floor() as usize
            })
            .collect();
        strata.sort();
        assert_eq!(strata, [0, 1, 2, 3], "{key}");
    }
}
