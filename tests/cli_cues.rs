//! `graspcue cues`: a policy's cues along a motion recorded by another recorder (a real
//! Panda's rosbag2 from franka_ros2), end to end through the binary.
//!
//! The foreign log is built from the golden Task I trial with P7 (seed 18, Panda master, its
//! `/cue` computed from `/master/joint_states`): the master's joint states renamed to
//! `panda_joint1..7`, shuffled in every message, with two finger joints, an unknown topic and
//! no graspcue metadata. Computed offline along that motion, every cue equals the recorded one.

mod common;
use common::*;
use graspcue_log::mcap_read::{read_file, LogContents};
use graspcue_log::mcap_write::{LogWriter, RawChannel, WriterOptions};
use graspcue_log::msgs::{Cue, JointState, RosMessage, TFMessage, TransformStamped};
use graspcue_log::topics;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const GOLDEN: &str = "datasets/golden/task1-p7-seed18.mcap";

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_cues");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A fresh empty directory.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// How the foreign log is written.
#[derive(Clone, Copy)]
struct Foreign {
    /// Added to every log time, ns (a wall-clock recorder).
    t0_nanos: u64,
    /// Whether the joint states carry velocities.
    velocity: bool,
    /// Arm joint names (`panda_joint` for the real thing).
    prefix: &'static str,
}

const FRANKA: Foreign = Foreign {
    t0_nanos: 0,
    velocity: true,
    prefix: "panda_joint",
};

/// The order of the seven arm joints in message `k`: rotated by `k` and reversed on odd `k`.
fn permutation(k: usize) -> [usize; 7] {
    let mut p = [0; 7];
    for (i, slot) in p.iter_mut().enumerate() {
        *slot = (i + k) % 7;
    }
    if k % 2 == 1 {
        p.reverse();
    }
    p
}

/// A rosbag2-style log of the golden trial's master motion (see the module documentation);
/// returns the golden log's contents.
fn write_foreign(path: &Path, how: Foreign) -> LogContents {
    let golden = read_file(GOLDEN).unwrap();
    assert!(golden.damage.is_empty());
    let options = WriterOptions {
        library: "rosbag2_storage_mcap 0.15.9; mcap 1.1.0".into(),
        ..WriterOptions::default()
    };
    let mut w = LogWriter::create(path, &options).unwrap();
    let channel = |topic: &str, name: &str, def: &str| RawChannel {
        topic: topic.into(),
        schema_name: name.into(),
        schema_encoding: "ros2msg".into(),
        schema_data: def.as_bytes().to_vec(),
        message_encoding: "cdr".into(),
        metadata: BTreeMap::new(),
    };
    let js_channel = w
        .add_raw_channel(&channel(
            "/joint_states",
            JointState::TYPE_NAME,
            JointState::DEFINITION,
        ))
        .unwrap();
    let tf_channel = w
        .add_raw_channel(&channel("/tf", TFMessage::TYPE_NAME, TFMessage::DEFINITION))
        .unwrap();
    let unknown = w
        .add_raw_channel(&channel(
            "/franka_robot_state_broadcaster/robot_state",
            "franka_msgs/msg/FrankaRobotState",
            "float64[7] tau_ext_hat_filtered\n",
        ))
        .unwrap();
    for (k, (t, m)) in golden
        .typed(&topics::MASTER_JOINT_STATES)
        .into_iter()
        .enumerate()
    {
        let m = m.unwrap();
        let t = t + how.t0_nanos;
        let mut js = JointState::default();
        js.header.stamp = graspcue_log::msgs::Time::from_nanos(t);
        for j in permutation(k) {
            js.name.push(format!("{}{}", how.prefix, j + 1));
            js.position.push(m.position[j]);
            js.velocity.push(m.velocity[j]);
        }
        // The fingers, somewhere in the list.
        for (f, name) in ["panda_finger_joint1", "panda_finger_joint2"]
            .iter()
            .enumerate()
        {
            let at = (k + 3 * f) % (js.name.len() + 1);
            js.name.insert(at, name.to_string());
            js.position.insert(at, 0.035);
            js.velocity.insert(at, 0.0);
        }
        if !how.velocity {
            js.velocity.clear();
        }
        w.write_raw(js_channel, t, t, &js.encode().unwrap())
            .unwrap();
        if k % 5 == 0 {
            w.write_raw(unknown, t, t, &[0u8; 60]).unwrap();
        }
        if k % 20 == 0 {
            let mut frame = TransformStamped::default();
            frame.header.frame_id = "world".into();
            frame.child_frame_id = "panda_link0".into();
            frame.transform.rotation.w = 1.0;
            let tf = TFMessage {
                transforms: vec![frame],
            };
            w.write_raw(tf_channel, t, t, &tf.encode().unwrap())
                .unwrap();
        }
    }
    w.finish().unwrap();
    golden
}

fn cues_of(log: &LogContents) -> BTreeMap<u64, Cue> {
    log.typed(&topics::CUE)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .collect()
}

fn close(what: &str, t: u64, logged: f64, offline: f64) {
    let same = logged == offline || (logged - offline).abs() <= 1e-9 * logged.abs().max(1.0);
    assert!(
        same,
        "/cue at {t} ns: {what}: golden {logged}, offline {offline}"
    );
}

fn run_cues(foreign: &Path, policy: &str, out: &Path) -> String {
    let (code, stdout, stderr) = graspcue(&[
        "cues",
        "--scenario",
        &scenario_path("task1.toml"),
        &s(foreign),
        "--policy",
        policy,
        "--seed",
        "18",
        "--out",
        &s(out),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    stdout
}

/// The offline cues of the foreign log (P7, seed 18), written once per test binary.
fn p7_log() -> (PathBuf, LogContents) {
    static ONCE: std::sync::OnceLock<(PathBuf, LogContents)> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        let foreign = scratch("franka-p7.mcap");
        let golden = write_foreign(&foreign, FRANKA);
        let out = scratch("franka-p7-cues.mcap");
        let report = run_cues(&foreign, "P7", &out);
        let masters = golden.typed(&topics::MASTER_JOINT_STATES).len();
        assert!(
            report.contains(&format!("messages read   {masters}")),
            "{report}"
        );
        assert!(report.contains("skipped         0"), "{report}");
        assert!(
            report.contains(&format!("cues written    {masters}")),
            "{report}"
        );
        assert!(report.contains("P7"), "{report}");
        assert!(report.contains(&s(&out)), "{report}");
        (out, golden)
    })
    .clone()
}

#[test]
fn offline_cues_equal_the_recorded_ones_along_the_reach() {
    let (out, golden) = p7_log();
    let x = read_file(&out).unwrap();
    assert!(x.damage.is_empty());
    let recorded = cues_of(&golden);
    let offline = cues_of(&x);
    assert!(recorded.len() > 4000, "{}", recorded.len());
    // One cue per joint state; the golden's stop at the grasp, the offline ones go on.
    assert_eq!(
        offline.len(),
        golden.typed(&topics::MASTER_JOINT_STATES).len()
    );
    for (t, g) in &recorded {
        let c = offline
            .get(t)
            .unwrap_or_else(|| panic!("no offline /cue at {t} ns"));
        assert_eq!(c.header, g.header, "{t}");
        assert_eq!(c.policy, g.policy, "{t}");
        for k in 0..6 {
            close(&format!("cue_raw[{k}]"), *t, g.cue_raw[k], c.cue_raw[k]);
            close(
                &format!("cue_shaped[{k}]"),
                *t,
                g.cue_shaped[k],
                c.cue_shaped[k],
            );
        }
        for k in 0..7 {
            close(
                &format!("informative_torques_nm[{k}]"),
                *t,
                g.informative_torques_nm[k],
                c.informative_torques_nm[k],
            );
        }
        close("f", *t, g.f, c.f);
        close("alpha", *t, g.alpha, c.alpha);
        close("d_e_m", *t, g.d_e_m, c.d_e_m);
        close("d_u_m", *t, g.d_u_m, c.d_u_m);
        assert_eq!(c.zone, g.zone, "zone at {t}");
        assert_eq!(c.target_grasp, g.target_grasp, "target_grasp at {t}");
    }
    // The guidance did something along the reach (not all zero).
    assert!(recorded
        .values()
        .any(|c| c.informative_torques_nm.iter().any(|x| *x != 0.0)));

    // The slave is the recorded motion, mapped by name; no master in the log.
    let masters: BTreeMap<u64, JointState> = golden
        .typed(&topics::MASTER_JOINT_STATES)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .collect();
    let slaves = x.typed(&topics::SLAVE_JOINT_STATES);
    assert_eq!(slaves.len(), masters.len());
    for (t, js) in &slaves {
        let js = js.as_ref().unwrap();
        let m = &masters[t];
        assert_eq!(js.position[..7], m.position[..7], "{t}");
        assert_eq!(js.velocity[..7], m.velocity[..7], "{t}");
        assert!(
            (js.position[7] + js.position[8] - 0.07).abs() < 1e-12,
            "{t}"
        );
    }
    assert!(x.typed(&topics::MASTER_JOINT_STATES).is_empty());

    // The series at the recorder's ticks during the reach.
    let reach_end = *recorded.keys().last().unwrap();
    let series = |log: &LogContents| -> Vec<u64> {
        log.typed(&topics::CUE_WRENCH)
            .into_iter()
            .map(|(t, _)| t)
            .filter(|t| *t <= reach_end)
            .collect()
    };
    assert_eq!(series(&x), series(&golden));

    // The header says what this log is.
    let run = &x.metadata_named("graspcue").unwrap().entries;
    assert_eq!(run["command"], "cues");
    assert_eq!(run["source"], "franka-p7.mcap");
    assert_eq!(run["joint_states_topic"], "/joint_states");
    assert_eq!(run["policy"], "P7");
    assert_eq!(run["seed"], "18");
}

#[test]
fn the_offline_log_verifies_analyzes_and_describes() {
    let (out, _) = p7_log();
    let (code, stdout, stderr) = graspcue(&["verify", &s(&out)]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.lines().next().unwrap().ends_with(": ok"), "{stdout}");
    let tf = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("robot_tf "))
        .unwrap_or_else(|| panic!("no robot_tf check:\n{stdout}"));
    assert!(!tf.contains(" 0 values"), "{tf}");
    // Verify recomputes every offline cue from the logged (slave) motion.
    for check in ["cue_raw ", "cue_shaped ", "informative_torques "] {
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(check))
            .unwrap_or_else(|| panic!("no {check}check:\n{stdout}"));
        let n: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(n > 10_000, "{line}");
    }

    let dir = scratch_dir("analyze-p7");
    let (code, stdout, stderr) = graspcue(&["analyze", &s(&out), "--out", &s(&dir)]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let csv = std::fs::read_to_string(dir.join("tables/trials.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 1, "{csv}");
    let col = head.iter().position(|h| *h == "policy").unwrap();
    assert_eq!(rows[0][col], "P7", "{csv}");

    let (code, stdout, stderr) = graspcue(&["info", &s(&out)]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("command=\"cues\""), "{stdout}");
}

#[test]
fn hg1_logs_its_online_cost_with_the_cues_on_wall_clock_times() {
    let t0 = 1_700_000_000_000_000_000;
    let foreign = scratch("franka-wallclock.mcap");
    write_foreign(
        &foreign,
        Foreign {
            t0_nanos: t0,
            ..FRANKA
        },
    );
    let out = scratch("franka-p2-cues.mcap");
    let report = run_cues(&foreign, "P2", &out);
    assert!(report.contains("P2"), "{report}");
    let x = read_file(&out).unwrap();
    let cues = cues_of(&x);
    let online: Vec<(u64, f64)> = x
        .typed(&topics::COST)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .filter(|(_, m)| m.grasp_index == -1)
        .map(|(t, m)| (t, m.cost_h))
        .collect();
    assert!(!online.is_empty());
    assert!(
        report.contains(&format!("cost updates    {}", online.len())),
        "{report}"
    );
    // HG-1 updates at the seed's 5 Hz: at the first cue, then at the first cue at least 0.2 s
    // (less half a microsecond of rounding slack) after the previous update, at the cue's
    // (wall-clock) log time.
    let mut want = Vec::new();
    for t in cues.keys() {
        if want
            .last()
            .is_none_or(|last: &u64| t - last >= 200_000_000 - 500)
        {
            want.push(*t);
        }
    }
    assert!(want.len() > 1 && want.len() < cues.len());
    assert_eq!(online.iter().map(|(t, _)| *t).collect::<Vec<_>>(), want);
    for (t, h) in &online {
        assert!(*t >= t0 && cues.contains_key(t), "{t}");
        assert!(!h.is_nan(), "{t}: {h}");
    }
    assert!(cues.values().all(|c| c.policy == "P2"));
    let (code, stdout, stderr) = graspcue(&["verify", &s(&out)]);
    assert_eq!(code, 0, "{stdout}{stderr}");
}

#[test]
fn without_velocities_they_are_central_differences_of_the_positions() {
    let foreign = scratch("franka-no-velocity.mcap");
    write_foreign(
        &foreign,
        Foreign {
            velocity: false,
            ..FRANKA
        },
    );
    let out = scratch("franka-no-velocity-cues.mcap");
    let report = run_cues(&foreign, "P1", &out);
    let x = read_file(&out).unwrap();
    let js: Vec<(u64, JointState)> = x
        .typed(&topics::SLAVE_JOINT_STATES)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .collect();
    assert!(
        report.contains(&format!(
            "0 from the messages, {} by finite differences",
            js.len()
        )),
        "{report}"
    );
    let n = js.len();
    for i in [0, 1, n / 2, n - 1] {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dt = (js[b].0 - js[a].0) as f64 * 1e-9;
        for j in 0..7 {
            let want = (js[b].1.position[j] - js[a].1.position[j]) / dt;
            assert!((js[i].1.velocity[j] - want).abs() < 1e-9, "{i} {j}");
        }
    }
}

#[test]
fn bad_input_exits_with_one_line_and_writes_nothing() {
    let dir = scratch_dir("bad-input");
    let out = dir.join("x.mcap");
    let missing = dir.join("no-such-log.mcap");
    let scenario = scenario_path("task1.toml");
    let args = |log: &Path, policy: &str| {
        vec![
            "cues".to_string(),
            "--scenario".into(),
            scenario.clone(),
            s(log),
            "--policy".into(),
            policy.into(),
            "--out".into(),
            s(&out),
        ]
    };
    let run = |a: Vec<String>| graspcue(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let nothing_written = || {
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != "joints-without-names.mcap")
            .collect();
        assert!(left.is_empty(), "{left:?}");
    };

    // A missing log.
    let (code, stdout, stderr) = run(args(&missing, "P7"));
    assert_eq!(code, 1, "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&s(&missing)), "{stderr}");
    nothing_written();

    // A missing scenario.
    let mut a = args(&missing, "P7");
    let no_scenario = s(&dir.join("no-such-scenario.toml"));
    a[2] = no_scenario.clone();
    let (code, _, stderr) = run(a);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&no_scenario), "{stderr}");
    nothing_written();

    // An unknown policy.
    let (code, _, stderr) = run(args(Path::new(GOLDEN), "P10"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("P10"), "{stderr}");
    nothing_written();

    // Joint states without the seven arm joints (another robot's names).
    let foreign = dir.join("joints-without-names.mcap");
    write_foreign(
        &foreign,
        Foreign {
            prefix: "fr3_joint",
            ..FRANKA
        },
    );
    let (code, stdout, stderr) = run(args(&foreign, "P7"));
    assert_eq!(code, 1, "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("/joint_states"), "{stderr}");
    assert!(stderr.contains("joints-without-names.mcap"), "{stderr}");
    nothing_written();

    // A topic that is not there.
    let mut a = args(&foreign, "P7");
    a.extend(["--joint-states".to_string(), "/arm/joint_states".into()]);
    let (code, _, stderr) = run(a);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("/arm/joint_states"), "{stderr}");
    nothing_written();
}
