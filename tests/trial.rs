//! The simulated teleop loop, end to end: behaviour over seeds (seed 000 §III), the shape of
//! HG-2's informative torques (Fig. 7a/7c), determinism, and verify on every log it writes.

mod common;
use common::*;
use graspcue_log::mcap_read::read_file;
use graspcue_log::msgs::Cue as CueMsg;
use graspcue_log::topics;
use graspcue_model::evaluate::GraspClass;
use graspcue_model::teleop::cue::{zone_function, PolicyId};
use graspcue_record::trial::{record_trial, Outcome, TrialResult};
use graspcue_scenario::Scenario;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

const SEEDS: std::ops::RangeInclusive<u64> = 1..=10;

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trial");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(scenario: &Scenario, policy: PolicyId, seed: u64, out: &Path) -> TrialResult {
    let policy = scenario.trial.policy(policy).unwrap();
    record_trial(
        scenario,
        &scenario.path,
        policy,
        seed,
        out,
        &AtomicBool::new(false),
    )
    .unwrap()
    .0
}

fn load(name: &str) -> Scenario {
    Scenario::load(Path::new(&scenario_path(name))).unwrap()
}

/// Task II's bars in the object's CoM frame: the vertical bar's centre line is at x = -0.0232,
/// the horizontal bar spans x from -0.008 to 0.092 (task2.toml).
fn on_vertical_bar(r: &TrialResult) -> bool {
    r.grasp
        .as_ref()
        .is_some_and(|g| g.com_from_grasp.translation.x < 0.0)
}

#[test]
fn task2_without_cues_the_operator_grasps_the_horizontal_bar_and_collides() {
    let scenario = load("task2.toml");
    let mut collisions = 0;
    let mut horizontal = 0;
    for seed in SEEDS {
        let out = out_dir().join(format!("t2-p1-{seed}.mcap"));
        let r = run(&scenario, PolicyId::P1, seed, &out);
        // No cue, no re-targeting by a cue (only after a stall).
        let log = read_file(&out).unwrap();
        let retargets: Vec<String> = log
            .typed(&topics::TRIAL_EVENTS)
            .into_iter()
            .map(|(_, e)| e.unwrap())
            .filter(|e| e.kind == "retarget")
            .map(|e| e.detail)
            .collect();
        assert_eq!(retargets.len() as u32, r.retargets);
        assert!(
            retargets.iter().all(|d| d.ends_with("(Stalled)")),
            "{retargets:?}"
        );
        if matches!(r.outcome, Outcome::Collision(_)) {
            collisions += 1;
        }
        if r.grasp.is_some() && !on_vertical_bar(&r) {
            horizontal += 1;
        }
    }
    assert!(collisions >= 7, "{collisions} of 10 collide");
    assert!(horizontal >= 7, "{horizontal} of 10 on the horizontal bar");
}

/// Checks on every `/cue` of a P7 log; returns (peak |tau|, |tau| at the grasp) when the trial
/// grasped the cue's own target.
fn check_hg2_cues(path: &Path, scenario: &Scenario) -> Option<(f64, f64)> {
    let p = scenario.trial.hg2;
    let log = read_file(path).unwrap();
    assert!(log.damage.is_empty(), "{}", log.damage);
    let cues: Vec<CueMsg> = log
        .typed(&topics::CUE)
        .into_iter()
        .map(|(_, m)| m.unwrap())
        .collect();
    assert!(!cues.is_empty());
    let norm = |c: &CueMsg| {
        c.informative_torques_nm
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
    };
    let mut peak: f64 = 0.0;
    let mut peak_joint: f64 = 0.0;
    let mut largest_step: f64 = 0.0;
    for (k, c) in cues.iter().enumerate() {
        assert_eq!(c.policy, "P7");
        // Eq. (11), recomputed from the logged d_e.
        let (f, _) = zone_function(c.d_e_m, p.d1_m, p.d2_m, p.sigma_per_m2);
        assert!((c.f - f).abs() < 1e-12, "tick {k}: f {} vs {f}", c.f);
        match c.zone {
            CueMsg::ZONE_OUTSIDE => {
                assert!(c.d_e_m >= p.d2_m);
                assert!(
                    c.informative_torques_nm.iter().all(|t| *t == 0.0),
                    "tick {k}: torque outside the zones"
                );
            }
            CueMsg::ZONE_TRANSITION => assert!(c.d_e_m > p.d1_m && c.d_e_m < p.d2_m),
            CueMsg::ZONE_GUIDED => assert!(c.d_e_m <= p.d1_m),
            z => panic!("tick {k}: zone {z}"),
        }
        // The rendered cue is the raw one scaled by f and by the saturation, within the
        // display's force limit and the master's joint torque limits.
        assert!(c.saturation > 0.0 && c.saturation <= 1.0, "tick {k}");
        for i in 0..6 {
            let want = c.f * c.saturation * c.cue_raw[i];
            assert!((c.cue_shaped[i] - want).abs() <= 1e-9 * (1.0 + c.cue_raw[i].abs()));
        }
        let force = (0..3).map(|i| c.cue_shaped[i].powi(2)).sum::<f64>().sqrt();
        assert!(
            force <= scenario.trial.render.max_force_n * (1.0 + 1e-9),
            "tick {k}: {force} N at the hand"
        );
        let model = graspcue_model::panda::Model::panda_with_hand();
        for i in 0..7 {
            assert!(c.informative_torques_nm[i].abs() <= model.tau_max_nm[i] * (1.0 + 1e-9));
        }
        // q_d of eq. (9) is logged whenever there is a target.
        assert_eq!(
            c.q_desired_rad.len(),
            if c.target_grasp >= 0 { 7 } else { 0 }
        );
        peak_joint = peak_joint.max(
            c.informative_torques_nm
                .iter()
                .fold(0.0, |m, t| m.max(t.abs())),
        );
        peak = peak.max(norm(c));
        if k > 0 {
            for i in 0..7 {
                let jump =
                    (c.informative_torques_nm[i] - cues[k - 1].informative_torques_nm[i]).abs();
                largest_step = largest_step.max(jump);
            }
        }
    }
    // No jolt (issue: a change of target never jolts the hand): over the whole trial, the
    // largest one-tick change of any informative torque is within 5 % of the trial's peak.
    assert!(
        largest_step <= 0.05 * peak_joint,
        "{}: a one-tick step of {largest_step} N m against a peak of {peak_joint} N m",
        path.display()
    );
    // The grasp event names the candidate; compare with the cue's target at that tick.
    let grasp = log
        .typed(&topics::TRIAL_EVENTS)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .find(|(_, e)| e.kind == "grasp")?;
    let last = cues.last()?;
    (last.target_grasp as f64 == grasp.1.value).then(|| (peak, norm(last)))
}

fn p7_trials(name: &str, prefix: &str) -> (Scenario, Vec<TrialResult>, Vec<PathBuf>) {
    let scenario = load(name);
    let mut results = Vec::new();
    let mut paths = Vec::new();
    for seed in SEEDS {
        let out = out_dir().join(format!("{prefix}-p7-{seed}.mcap"));
        results.push(run(&scenario, PolicyId::P7, seed, &out));
        paths.push(out);
    }
    (scenario, results, paths)
}

#[test]
fn task2_with_hg2_the_operator_grasps_the_vertical_bar_and_succeeds() {
    let (scenario, results, paths) = p7_trials("task2.toml", "t2");
    let success = results
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count();
    let vertical = results.iter().filter(|r| on_vertical_bar(r)).count();
    assert!(success >= 6, "{success} of 10 succeed");
    assert!(vertical >= 6, "{vertical} of 10 on the vertical bar");
    // Fig. 7c: torques zero outside the zones, continuous, and falling toward zero as the hand
    // reaches the desired grasp.
    let mut ratios = Vec::new();
    for p in &paths {
        if let Some((peak, at_grasp)) = check_hg2_cues(p, &scenario) {
            ratios.push(at_grasp / peak);
        }
    }
    assert!(
        ratios.len() >= 3,
        "{} trials grasped the cue's target",
        ratios.len()
    );
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    assert!(
        median < 0.5,
        "at the grasp the torque is {median} of its peak (median)"
    );
}

#[test]
fn task1_with_hg2_succeeds_in_most_trials() {
    let (scenario, results, paths) = p7_trials("task1.toml", "t1");
    let success = results
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count();
    assert!(success >= 6, "{success} of 10 succeed");
    for r in &results {
        if let Some(g) = &r.grasp {
            assert_ne!(g.class, GraspClass::Unknown);
        }
    }
    for p in &paths {
        check_hg2_cues(p, &scenario);
    }
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let scenario = load("task2.toml");
    let a = out_dir().join("det-a.mcap");
    let b = out_dir().join("det-b.mcap");
    let c = out_dir().join("det-c.mcap");
    let ra = run(&scenario, PolicyId::P7, 3, &a);
    let rb = run(&scenario, PolicyId::P7, 3, &b);
    let rc = run(&scenario, PolicyId::P7, 4, &c);
    assert_eq!(ra, rb);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    assert_ne!(ra.time_to_grasp_secs, rc.time_to_grasp_secs);
}

#[test]
fn every_trial_log_verifies_for_both_masters_and_policies() {
    let text = std::fs::read_to_string(scenario_path("task2.toml")).unwrap();
    let impedance = text.replace("[operator]", "[master]\nkind = \"impedance\"\n\n[operator]");
    let imp_path = out_dir().join("task2-impedance.toml");
    std::fs::write(&imp_path, impedance).unwrap();
    for (scenario, tag) in [
        (scenario_path("task2.toml"), "panda"),
        (imp_path.display().to_string(), "impedance"),
    ] {
        for policy in ["P1", "P2", "P7", "P8", "P9"] {
            let out = out_dir().join(format!("verify-{tag}-{policy}.mcap"));
            let (code, stdout, err) = graspcue(&[
                "record",
                "--scenario",
                &scenario,
                "--policy",
                policy,
                "--seed",
                "5",
                "--out",
                out.to_str().unwrap(),
                "--json",
            ]);
            assert_eq!(code, 0, "{err}");
            let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
            assert_eq!(v["master"], tag);
            let (code, report, err) = graspcue(&["verify", out.to_str().unwrap()]);
            assert_eq!(code, 0, "{tag} {policy}:\n{report}{err}");
            // The frames were checked against the logged joint states, tick by tick.
            let tf = report.lines().find(|l| l.contains("robot_tf")).unwrap();
            let count: usize = tf.split_whitespace().nth(1).unwrap().parse().unwrap();
            assert!(count > 1000, "{tf}");
        }
    }
}

/// A trial log decodes in Python (`mcap` + `mcap-ros2-support`) from its own schemas, every
/// message, and the per-topic counts equal our reader's.
#[test]
fn a_trial_log_decodes_in_python() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/golden/task2-p1-seed2.mcap");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("log/tests/python/decode_mcap.py");
    let python = std::env::var("GRASPCUE_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(&path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "python decode failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut python_counts = std::collections::BTreeMap::<String, usize>::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        if v["kind"] == "message" {
            assert!(v["fields"].is_object());
            *python_counts
                .entry(v["topic"].as_str().unwrap().to_string())
                .or_default() += 1;
        }
    }
    let log = read_file(&path).unwrap();
    let mut ours = std::collections::BTreeMap::<String, usize>::new();
    for m in &log.messages {
        let topic = log.channels[&m.channel_id].topic.clone();
        *ours.entry(topic).or_default() += 1;
    }
    assert_eq!(python_counts, ours);
    for topic in [
        "/slave/joint_states",
        "/master/joint_states",
        "/tf",
        "/trial/events",
        "/cost",
    ] {
        assert!(ours.get(topic).copied().unwrap_or(0) > 0, "{topic}");
    }
}

/// Rerun's own MCAP importer reads a trial log (URDF, joint states, tf) and the recording
/// verifies. Needs the `rerun` CLI of `rerun-sdk` (scripts/test installs it).
#[test]
fn a_trial_log_opens_in_rerun() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/golden/task2-p1-seed2.mcap");
    let rrd = out_dir().join("task2-p1.rrd");
    rerun_imports(&path, &rrd, &[], &["/slave/joint_states", "/tf", "/cue"]);
}

#[test]
fn task2_hg1_updates_at_5_hz_and_its_cue_is_felt_during_the_reach() {
    // Seed 000 §III.B: HG-1's gradient cue, updated at 5 Hz, informs the operator of the
    // post-grasp collision cost.
    let scenario = load("task2.toml");
    let mut vertical = std::collections::BTreeMap::new();
    let mut felt_n = std::collections::BTreeMap::new();
    for policy in [
        PolicyId::P1,
        PolicyId::P2,
        PolicyId::P3,
        PolicyId::P4,
        PolicyId::P5,
        PolicyId::P6,
    ] {
        let mut n = 0;
        for seed in 1..=6 {
            let out = out_dir().join(format!("t2-hg1-{policy}-{seed}.mcap"));
            if on_vertical_bar(&run(&scenario, policy, seed, &out)) {
                n += 1;
            }
            if policy != PolicyId::P1 {
                // HG-1 logs its online cost at every update: the seed's 5 Hz over the reach.
                let log = read_file(&out).unwrap();
                let online: Vec<u64> = log
                    .typed(&topics::COST)
                    .into_iter()
                    .filter(|(_, c)| c.as_ref().unwrap().grasp_index == -1)
                    .map(|(t, _)| t)
                    .collect();
                let cues = log.typed(&topics::CUE);
                // (The grasp as made is evaluated once more when the fingers close, after the
                // last cue: not an update.)
                let last_cue = cues.last().unwrap().0;
                let online: Vec<u64> = online.into_iter().filter(|t| *t <= last_cue).collect();
                let reach_nanos = last_cue - cues[0].0;
                let want = reach_nanos / 200_000_000 + 1;
                assert_eq!(
                    online.len() as u64,
                    want,
                    "{policy}: {} updates",
                    online.len()
                );
                assert!(online.windows(2).all(|w| w[1] - w[0] == 200_000_000));
                let forces: Vec<f64> = cues
                    .iter()
                    .map(|(_, c)| {
                        let c = c.as_ref().unwrap();
                        (0..3).map(|i| c.cue_shaped[i].powi(2)).sum::<f64>().sqrt()
                    })
                    .collect();
                *felt_n.entry(policy).or_insert(0.0) +=
                    forces.iter().sum::<f64>() / forces.len() as f64 / 6.0;
            }
        }
        vertical.insert(policy, n);
    }
    // What the model gives (docs/study-20-seeds.md): with the seed's 5 Hz updates and no
    // fade-in, HG-1 does not lead the operator off the intuitive horizontal bar more often than
    // no cue; the counts are reported, and the cue must at least be felt during the reach.
    eprintln!("on the vertical bar, of 6: {vertical:?}");
    for (p, felt) in &felt_n {
        assert!(
            *felt > 0.5,
            "{p}: mean rendered cue force {felt} N during the reach"
        );
    }
}

#[test]
fn p8_and_p9_guide_to_the_reranked_best_with_hysteresis() {
    // The cue's target is the pool's best by eq. (13) (P9: weighted by H) when the guidance
    // starts, and switches rarely (hysteresis) while the hand approaches.
    let scenario = load("task2.toml");
    for policy in [PolicyId::P8, PolicyId::P9] {
        let out = out_dir().join(format!("t2-{policy}.mcap"));
        let r = run(&scenario, policy, 2, &out);
        assert!(r.time_to_grasp_secs.is_some(), "{policy}: {r:?}");
        let log = read_file(&out).unwrap();
        let cues: Vec<CueMsg> = log
            .typed(&topics::CUE)
            .into_iter()
            .map(|(_, m)| m.unwrap())
            .collect();
        assert!(cues
            .iter()
            .all(|c| c.target_grasp >= 0 && c.policy == policy.as_str()));
        let switches = cues
            .windows(2)
            .filter(|w| w[0].target_grasp != w[1].target_grasp)
            .count();
        assert!(
            switches < 20,
            "{policy}: {switches} target switches in {} ticks",
            cues.len()
        );
        // The guidance acts (a force is felt) and no force is NaN.
        assert!(cues
            .iter()
            .any(|c| c.cue_shaped[..3].iter().map(|x| x * x).sum::<f64>() > 0.25));
        assert!(cues
            .iter()
            .all(|c| c.cue_shaped.iter().all(|x| x.is_finite())));
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Seed 001: guidance "diminishes problems associated with the spatial awareness caused due to
/// lack of direct depth perception" and reduces task time against unassisted teleoperation.
/// In the clutter scene the operator watches through a camera and misjudges depth
/// (`[operator] depth_bias_ratio`); without cues they reach for the can from the top (the
/// intuitive grasp), with P8 the guidance toward the re-ranked best pulls the hand onto its
/// path. Over 20 seeds, among the trials that reach a grasp, P8's median hand path and median
/// time to grasp are both below P1's.
#[test]
fn clutter_p8_reaches_a_grasp_with_a_shorter_hand_path_than_p1() {
    let scenario = load("clutter.toml");
    assert!(scenario.trial.operator.depth_bias_ratio < 0.0);
    let mut paths = std::collections::BTreeMap::new();
    let mut times = std::collections::BTreeMap::new();
    // One thread per policy (each trial is serial and seeded, so the order does not matter).
    let results: Vec<(PolicyId, Vec<TrialResult>)> = std::thread::scope(|s| {
        let handles: Vec<_> = [PolicyId::P1, PolicyId::P8]
            .into_iter()
            .map(|policy| {
                let scenario = &scenario;
                s.spawn(move || {
                    let runs = (1..=20)
                        .map(|seed| {
                            let out = out_dir().join(format!("clutter-{policy}-{seed}.mcap"));
                            run(scenario, policy, seed, &out)
                        })
                        .collect();
                    (policy, runs)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (policy, runs) in results {
        let (mut path, mut time) = (Vec::new(), Vec::new());
        for r in runs {
            if let (Some(_), Some(t)) = (&r.grasp, r.time_to_grasp_secs) {
                assert!(r.hand_path_m.is_finite() && r.hand_path_m > 0.3, "{r:?}");
                path.push(r.hand_path_m);
                time.push(t);
            }
        }
        assert!(path.len() >= 15, "{policy}: {} grasps in 20", path.len());
        paths.insert(policy, median(path));
        times.insert(policy, median(time));
    }
    assert!(
        paths[&PolicyId::P8] < paths[&PolicyId::P1],
        "median hand path to a grasp, m: {paths:?}"
    );
    assert!(
        times[&PolicyId::P8] < times[&PolicyId::P1],
        "median time to grasp, s: {times:?}"
    );
}

#[test]
fn task2_p9_collides_less_often_than_p8() {
    // P9 weights seed 001's re-ranking by the post-grasp cost, so its guidance leads to grasps
    // that are both well scored and collision-free.
    let scenario = load("task2.toml");
    let mut collisions = std::collections::BTreeMap::new();
    for policy in [PolicyId::P8, PolicyId::P9] {
        let mut n = 0;
        for seed in SEEDS {
            let out = out_dir().join(format!("t2-guide-{policy}-{seed}.mcap"));
            if matches!(
                run(&scenario, policy, seed, &out).outcome,
                Outcome::Collision(_)
            ) {
                n += 1;
            }
        }
        collisions.insert(policy, n);
    }
    assert!(
        collisions[&PolicyId::P9] < collisions[&PolicyId::P8],
        "collisions out of 10: {collisions:?}"
    );
}

/// Foxglove's own decoders (`@mcap/core`, `@foxglove/rosmsg2-serialization`) read every message
/// of a trial log from its schemas, and the count is ours. Needs node and
/// `npm ci --prefix tests/foxglove` (scripts/test does it).
#[test]
fn a_trial_log_decodes_with_foxglove_libraries() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/golden/task2-p1-seed2.mcap");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/foxglove/decode.mjs");
    let out = std::process::Command::new("node")
        .arg(&script)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("node must be installed: {e}"));
    assert!(
        out.status.success(),
        "Foxglove's decoders failed (run `npm ci --prefix tests/foxglove`): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let log = read_file(&path).unwrap();
    assert_eq!(
        lines.last().unwrap()["summary"]["messages"]
            .as_u64()
            .unwrap() as usize,
        log.messages.len()
    );
    let cue = lines
        .iter()
        .find(|l| l["schema"] == "graspcue_msgs/msg/Cue")
        .unwrap();
    let keys: Vec<&str> = cue["keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    for k in [
        "cue_raw",
        "cue_shaped",
        "informative_torques_nm",
        "zone",
        "f",
        "alpha",
        "d_e_m",
        "d_u_m",
        "target_grasp",
    ] {
        assert!(keys.contains(&k), "{k} in {keys:?}");
    }
    assert!(lines
        .iter()
        .any(|l| l["schema"] == "sensor_msgs/msg/JointState"));
}
