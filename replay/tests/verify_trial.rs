//! verify on the golden logs, each changed in one value: the change fails exactly the check
//! that recomputes that value, at the tick or candidate where it was made, and every other
//! check passes. One case per check (and per field family within a check): the cues of every
//! law (HG-2, HG-1, none), P7's `q_d`, HG-1's online cost, the offline costs, `/tf`, the
//! cloud, the URDF, and the ranking's evaluation, class and re-ranking values. (LoCoMo's own
//! values are `verify_plan.rs`; the CLI's text, JSON, exit codes and directories are the root
//! `tests/verify_trial.rs`.)

use graspcue_log::dump::format_time;
use graspcue_log::mcap_read::{read_file, write_contents, LogContents};
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::{
    Cost, Cue, GraspRanking, JointState, PointCloud2, RosMessage, StringMsg, TFMessage,
};
use graspcue_replay::verify::{verify_grasp_log, Check};
use std::path::{Path, PathBuf};

const HG2: &str = "task1-p7-seed18.mcap";
const HG1: &str = "task2-p2-seed6.mcap";
const NONE: &str = "task2-p1-seed2.mcap";
const GRASPS: &str = "task2-grasps.mcap";

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../datasets/golden")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_trial");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Rewrite the first message of `topic` that `select` (message count on the topic, message)
/// picks; returns its log time.
fn tamper<M: RosMessage>(
    contents: &mut LogContents,
    topic: &str,
    select: impl Fn(usize, &M) -> bool,
    change: impl FnOnce(&mut M),
) -> u64 {
    contents
        .rewrite_first(topic, select, change)
        .unwrap()
        .unwrap_or_else(|| panic!("no message of {topic} was selected"))
}

/// Remove the first message of `topic` that `select` picks; returns its log time.
fn remove<M: RosMessage>(
    contents: &mut LogContents,
    topic: &str,
    select: impl Fn(usize, &M) -> bool,
) -> u64 {
    let channels = contents.channel_ids(topic);
    let mut k = 0;
    for (i, m) in contents.messages.iter().enumerate() {
        if !channels.contains(&m.channel_id) {
            continue;
        }
        if select(k, &M::decode(&m.data).unwrap()) {
            let t = m.log_time;
            contents.messages.remove(i);
            return t;
        }
        k += 1;
    }
    panic!("no message of {topic} was selected")
}

/// `check(name, file, edit, failing, expect)`: the golden `file` changed by `edit` (which
/// returns the text a first mismatch must contain) fails verify in exactly the `failing`
/// checks, one of which names the change first; every other check passes. (The intact logs
/// pass every check: the first test.)
fn check(
    name: &str,
    file: &str,
    edit: &dyn Fn(&mut LogContents) -> String,
    failing: &[&str],
    expect_suffix: &str,
) {
    let mut contents = read_file(golden(file)).unwrap();
    let expect = format!("{}{expect_suffix}", edit(&mut contents));
    let dst = scratch(&format!("{name}.mcap"));
    write_contents(&contents, &dst, &WriterOptions::default()).unwrap();
    let report = verify_grasp_log(&dst).unwrap();
    assert!(!report.passed(), "{name}: passed\n{}", report.to_text());
    let failed: Vec<&str> = report
        .checks
        .iter()
        .filter(|c| !c.passed())
        .map(|c| c.name)
        .collect();
    assert_eq!(failed, failing, "{name}:\n{}", report.to_text());
    // One of the failing checks names the change first.
    let firsts: Vec<&str> = report
        .checks
        .iter()
        .filter_map(|c: &Check| c.first_mismatch.as_deref())
        .collect();
    assert!(
        firsts.iter().any(|m| m.contains(&expect)),
        "{name}: first mismatches {firsts:?}, expected one containing {expect:?}"
    );
}

fn at(t: u64, field: &str) -> String {
    format!("/cue at {}: {field}", format_time(t))
}

/// The checks of every log with a grasp plan, in report order.
const PLAN_CHECKS: [&str; 11] = [
    "decode",
    "robot_description",
    "robot_tf",
    "camera_cloud",
    "locomo_pool",
    "pose_base",
    "cost_h",
    "reachable",
    "collides",
    "class",
    "score_r_prime",
];

/// A trial log's checks after the plan's: its costs, then the cues of every law.
const TRIAL_CHECKS: [&str; 7] = [
    "cost_offline",
    "cost_grasp",
    "cue_raw",
    "cue_shaped",
    "informative_torques",
    "cue_scalars",
    "cue_zone_target",
];

#[test]
fn every_golden_log_verifies_with_every_check_comparing_values() {
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        PLAN_CHECKS.iter().chain(extra).copied().collect()
    };
    let trial = |law: &'static str| {
        let mut v = with(&TRIAL_CHECKS);
        v.push(law);
        v
    };
    for (file, expected) in [
        (HG2, trial("cue_q_desired")),
        (HG1, trial("cost_online")),
        (NONE, with(&TRIAL_CHECKS)),
        (GRASPS, with(&[])),
    ] {
        let report = verify_grasp_log(&golden(file)).unwrap();
        assert!(report.passed(), "{file}:\n{}", report.to_text());
        assert!(report.damage.is_empty());
        let names: Vec<&str> = report.checks.iter().map(|c| c.name).collect();
        assert_eq!(names, expected, "{file}");
        for c in &report.checks {
            assert!(c.count > 0, "{file}: {} compared nothing", c.name);
            assert!(c.max_error <= c.tolerance, "{file}: {c:?}");
        }
    }
}

#[test]
fn a_cue_changed_on_one_tick_fails_at_that_tick_for_every_law() {
    for (file, index) in [(HG2, 2500), (HG1, 3001), (NONE, 17)] {
        check(
            &format!("shaped-{file}"),
            file,
            &|c| {
                let t = tamper::<Cue>(c, "/cue", |k, _| k == index, |c| c.cue_shaped[1] += 1e-3);
                at(t, "cue_shaped[1]")
            },
            &["cue_shaped"],
            " logged",
        );
    }
    check(
        "raw",
        HG2,
        &|c| {
            let t = tamper::<Cue>(c, "/cue", |k, _| k == 1800, |c| c.cue_raw[5] -= 1e-4);
            at(t, "cue_raw[5]")
        },
        &["cue_raw"],
        " logged",
    );
}

#[test]
fn an_informative_torque_target_or_zone_changed_on_one_tick_is_caught() {
    check(
        "torque",
        HG2,
        &|c| {
            let t = tamper::<Cue>(
                c,
                "/cue",
                // The first tick after 1234 with a torque to change.
                |k, c| k >= 1234 && c.informative_torques_nm[3].abs() > 0.1,
                |c| c.informative_torques_nm[3] *= 1.0 + 1e-6,
            );
            at(t, "informative_torques_nm[3]")
        },
        &["informative_torques"],
        " logged",
    );
    check(
        "target",
        HG2,
        &|c| {
            let t = tamper::<Cue>(c, "/cue", |k, _| k == 4000, |c| c.target_grasp += 1);
            at(t, "target_grasp")
        },
        &["cue_zone_target"],
        " logged",
    );
    check(
        "zone",
        HG2,
        &|c| {
            let t = tamper::<Cue>(
                c,
                "/cue",
                |_, c| c.zone == Cue::ZONE_GUIDED,
                |c| c.zone = Cue::ZONE_TRANSITION,
            );
            at(t, "zone")
        },
        &["cue_zone_target"],
        &format!(" logged {}", Cue::ZONE_TRANSITION),
    );
}

#[test]
fn each_cue_scalar_changed_on_one_tick_is_caught() {
    type Field = fn(&mut Cue) -> &mut f64;
    let fields: [(&str, Field); 5] = [
        ("f", |c| &mut c.f),
        ("alpha", |c| &mut c.alpha),
        ("d_e_m", |c| &mut c.d_e_m),
        ("d_u_m", |c| &mut c.d_u_m),
        ("saturation", |c| &mut c.saturation),
    ];
    for (name, field) in fields {
        check(
            &format!("scalar-{name}"),
            HG2,
            &|c| {
                let t = tamper::<Cue>(
                    c,
                    "/cue",
                    |k, _| k == 2200,
                    |c| *field(c) = *field(c) * 1.001 + 1e-3,
                );
                at(t, name)
            },
            &["cue_scalars"],
            " logged",
        );
    }
}

#[test]
fn p7s_q_d_changed_or_dropped_on_one_tick_is_caught() {
    check(
        "q-desired",
        HG2,
        &|c| {
            let t = tamper::<Cue>(
                c,
                "/cue",
                |_, c| c.q_desired_rad.len() == 7,
                |c| c.q_desired_rad[6] += 1e-6,
            );
            at(t, "q_desired_rad[6]")
        },
        &["cue_q_desired"],
        " logged",
    );
    check(
        "q-desired-dropped",
        HG2,
        &|c| {
            let t = tamper::<Cue>(
                c,
                "/cue",
                |_, c| c.q_desired_rad.len() == 7,
                |c| c.q_desired_rad.clear(),
            );
            at(t, "q_desired_rad logged 0 joints recomputed 7")
        },
        &["cue_q_desired"],
        "",
    );
}

#[test]
fn hg1s_online_cost_changed_missing_or_invented_is_caught() {
    check(
        "online-gradient",
        HG1,
        &|c| {
            let t = tamper::<Cost>(
                c,
                "/cost",
                |_, c| c.grasp_index == -1,
                |c| c.gradient_base[4] += 1e-3,
            );
            format!("/cost at {}: gradient_base[4]", format_time(t))
        },
        &["cost_online"],
        " logged",
    );
    check(
        "online-gradient-object",
        HG1,
        &|c| {
            let t = tamper::<Cost>(
                c,
                "/cost",
                |_, c| c.grasp_index == -1,
                |c| c.gradient_object[0] -= 1e-3,
            );
            format!("/cost at {}: gradient_object[0]", format_time(t))
        },
        &["cost_online"],
        " logged",
    );
    check(
        "online-h",
        HG1,
        &|c| {
            let t = tamper::<Cost>(c, "/cost", |_, c| c.grasp_index == -1, |c| c.cost_h += 1e-3);
            format!("/cost at {}: cost_h", format_time(t))
        },
        &["cost_online"],
        " logged",
    );
    check(
        "online-missing",
        HG1,
        &|c| {
            let t = remove::<Cost>(c, "/cost", |k, c| c.grasp_index == -1 && k > 40);
            format!("/cost at {}: the update", format_time(t))
        },
        &["cost_online"],
        " (H ",
    );
    // An update logged at a tick where the law (HG-1 at 5 Hz) made none.
    check(
        "online-invented",
        HG1,
        &|c| {
            let cost = c
                .channels
                .values()
                .find(|ch| ch.topic == "/cost")
                .unwrap()
                .id;
            let online = c
                .messages
                .iter()
                .find(|m| m.channel_id == cost && Cost::decode(&m.data).unwrap().grasp_index == -1)
                .unwrap()
                .clone();
            // The next /cue time strictly between this update and the next one.
            let cue = c
                .channels
                .values()
                .find(|ch| ch.topic == "/cue")
                .unwrap()
                .id;
            let t = c
                .messages
                .iter()
                .find(|m| m.channel_id == cue && m.log_time > online.log_time)
                .unwrap()
                .log_time;
            let mut invented = online;
            invented.log_time = t;
            invented.publish_time = t;
            let at = c
                .messages
                .iter()
                .position(|m| m.log_time > t)
                .unwrap_or(c.messages.len());
            c.messages.insert(at, invented);
            format!("/cost at {}: an update", format_time(t))
        },
        &["cost_online"],
        " (H ",
    );
}

#[test]
fn a_cue_without_the_state_it_was_computed_from_is_reported() {
    check(
        "no-master",
        HG2,
        &|c| {
            let t = remove::<JointState>(c, "/master/joint_states", |k, _| k == 900);
            at(t, "no /master/joint_states at the same log time")
        },
        &["robot_tf", "cue_zone_target"],
        "",
    );
}

#[test]
fn a_state_without_velocities_is_reported_not_used() {
    check(
        "no-velocity",
        HG2,
        &|c| {
            let t = tamper::<JointState>(
                c,
                "/master/joint_states",
                |k, _| k == 900,
                |m| m.velocity.clear(),
            );
            at(
                t,
                "the /master/joint_states at the same log time has 7 positions and 0 velocities",
            )
        },
        &["cue_zone_target"],
        "",
    );
    // Too few positions: reported the same way, never read past the end (the master's /tf is
    // then not checked at that time either: FK needs the 7 joints).
    check(
        "few-positions",
        HG2,
        &|c| {
            let t = tamper::<JointState>(
                c,
                "/master/joint_states",
                |k, _| k == 900,
                |m| m.position.truncate(5),
            );
            at(
                t,
                "the /master/joint_states at the same log time has 5 positions and 7 velocities",
            )
        },
        &["robot_tf", "cue_zone_target"],
        "",
    );
}

/// Costs and cues are compared relatively, with a floor of 1: HG-1's largest online gradient
/// value changed by 1e-10 of itself (more than the 1e-9 tolerance in absolute terms) passes;
/// changed by 1e-8 of itself it fails.
#[test]
fn costs_compare_relative_to_the_recomputed_value() {
    let largest = |c: &Cost| {
        (0..6)
            .max_by(|&a, &b| {
                c.gradient_object[a]
                    .abs()
                    .total_cmp(&c.gradient_object[b].abs())
            })
            .unwrap()
    };
    let scaled = |name: &str, factor: f64| {
        let mut contents = read_file(golden(HG1)).unwrap();
        let mut changed = (0, 0.0);
        tamper::<Cost>(
            &mut contents,
            "/cost",
            |_, c| c.grasp_index == -1,
            |c| {
                let k = largest(c);
                changed = (k, c.gradient_object[k]);
                c.gradient_object[k] *= factor;
            },
        );
        let dst = scratch(&format!("{name}.mcap"));
        write_contents(&contents, &dst, &WriterOptions::default()).unwrap();
        (changed, verify_grasp_log(&dst).unwrap())
    };
    let ((k, value), report) = scaled("relative-within", 1.0 + 1e-10);
    assert!(
        value.abs() * 1e-10 > 1e-9,
        "gradient_object[{k}] = {value} is too small to tell relative from absolute"
    );
    assert!(report.passed(), "{}", report.to_text());
    let (_, report) = scaled("relative-beyond", 1.0 + 1e-8);
    let failed: Vec<&str> = report
        .checks
        .iter()
        .filter(|c| !c.passed())
        .map(|c| c.name)
        .collect();
    assert_eq!(failed, ["cost_online"], "{}", report.to_text());
    // The ranking's H likewise (a candidate's H of about 80).
    for (factor, passes) in [(1.0 + 1e-10, true), (1.0 + 1e-8, false)] {
        let mut contents = read_file(golden(GRASPS)).unwrap();
        tamper::<GraspRanking>(
            &mut contents,
            "/grasps/ranking",
            |_, _| true,
            |r| {
                let c = evaluated(r);
                assert!(c.cost_h.abs() > 10.0, "{}", c.cost_h);
                c.cost_h *= factor;
            },
        );
        let dst = scratch(&format!("relative-h-{passes}.mcap"));
        write_contents(&contents, &dst, &WriterOptions::default()).unwrap();
        let report = verify_grasp_log(&dst).unwrap();
        assert_eq!(report.passed(), passes, "{}", report.to_text());
    }
}

/// A message that does not decode fails `decode` with the number of such messages as its
/// measure, and nothing else (here, two `/cue/wrench` messages, which no other check reads).
#[test]
fn messages_that_do_not_decode_are_counted() {
    let mut contents = read_file(golden(HG2)).unwrap();
    let wrench = contents
        .channels
        .values()
        .find(|c| c.topic == "/cue/wrench")
        .unwrap()
        .id;
    let mut bad = contents
        .messages
        .iter_mut()
        .filter(|m| m.channel_id == wrench);
    for m in bad.by_ref().take(2) {
        m.data.truncate(6);
    }
    let dst = scratch("undecodable.mcap");
    write_contents(&contents, &dst, &WriterOptions::default()).unwrap();
    let report = verify_grasp_log(&dst).unwrap();
    let failed: Vec<&Check> = report.checks.iter().filter(|c| !c.passed()).collect();
    assert_eq!(failed.len(), 1, "{}", report.to_text());
    assert_eq!(failed[0].name, "decode");
    assert_eq!(failed[0].max_error, 2.0, "{:?}", failed[0]);
}

/// The JSON report holds what the text does: the path, the verdict, and every check with its
/// count, error, tolerance and first mismatch.
#[test]
fn the_json_report_carries_every_check() {
    let mut contents = read_file(golden(HG1)).unwrap();
    let t = tamper::<Cue>(
        &mut contents,
        "/cue",
        |k, _| k == 3001,
        |c| c.cue_shaped[1] += 1e-3,
    );
    let dst = scratch("json.mcap");
    write_contents(&contents, &dst, &WriterOptions::default()).unwrap();
    let report = verify_grasp_log(&dst).unwrap();
    let json = report.to_json();
    assert_eq!(json["passed"], false);
    assert_eq!(json["path"], dst.display().to_string());
    assert!(json["damage"].is_null());
    let checks = json["checks"].as_array().unwrap();
    assert_eq!(checks.len(), report.checks.len());
    for (j, c) in checks.iter().zip(&report.checks) {
        assert_eq!(j["name"], c.name);
        assert_eq!(j["count"].as_u64().unwrap() as usize, c.count);
        assert_eq!(j["tolerance"].as_f64().unwrap(), c.tolerance);
        assert_eq!(j["passed"], c.passed());
        assert_eq!(j["first_mismatch"].as_str(), c.first_mismatch.as_deref());
        if c.max_error.is_finite() {
            assert_eq!(j["max_error"].as_f64().unwrap(), c.max_error);
        }
    }
    let shaped = checks.iter().find(|c| c["name"] == "cue_shaped").unwrap();
    assert!(shaped["first_mismatch"]
        .as_str()
        .unwrap()
        .starts_with(&at(t, "cue_shaped[1]")));
}

/// The `/cost` the recorder logs when the fingers close (the grasp as made, `grasp_index` -1
/// at a time without a cue) is recomputed from the slave state logged at that time.
#[test]
fn the_grasps_cost_changed_is_caught() {
    /// The log time of the grasp's /cost: the online /cost at a time with no /cue.
    fn grasp_time(c: &LogContents) -> u64 {
        let id = |topic: &str| c.channels.values().find(|ch| ch.topic == topic).unwrap().id;
        let (cost, cue) = (id("/cost"), id("/cue"));
        c.messages
            .iter()
            .filter(|m| m.channel_id == cost && Cost::decode(&m.data).unwrap().grasp_index == -1)
            .map(|m| m.log_time)
            .find(|&t| {
                !c.messages
                    .iter()
                    .any(|m| m.channel_id == cue && m.log_time == t)
            })
            .expect("the trial reached a grasp")
    }
    for (file, k) in [(HG2, 0), (HG1, 3), (NONE, 5)] {
        check(
            &format!("grasp-cost-{file}"),
            file,
            &|c| {
                let t = grasp_time(c);
                tamper::<Cost>(
                    c,
                    "/cost",
                    |_, m| m.grasp_index == -1 && m.header.stamp.nanos() == t as i64,
                    |m| m.gradient_base[k] += 1e-6,
                );
                format!(
                    "/cost at {}: the grasp's gradient_base[{k}]",
                    format_time(t)
                )
            },
            &["cost_grasp"],
            " logged",
        );
    }
    // The slave's configuration at the grasp, which the cost was evaluated from (no /tf is
    // logged at that time).
    check(
        "grasp-configuration",
        HG2,
        &|c| {
            let t = grasp_time(c);
            tamper::<JointState>(
                c,
                "/slave/joint_states",
                |_, m| m.header.stamp.nanos() == t as i64,
                |m| m.position[3] += 1e-6,
            );
            format!("/cost at {}: the grasp's cost_h", format_time(t))
        },
        &["cost_grasp"],
        " logged",
    );
}

/// The H of a candidate whose post-grasp path is unreachable, changed by +1.0, fails in the
/// ranking and on its offline /cost; an offline gradient too.
#[test]
fn an_unreachable_candidates_cost_changed_is_caught() {
    let ranking = read_file(golden(NONE))
        .unwrap()
        .typed(&graspcue_log::topics::GRASP_RANKING)
        .into_iter()
        .find_map(|(_, m)| m.ok())
        .unwrap();
    let victim = ranking
        .candidates
        .iter()
        .find(|c| !c.reachable && c.cost_h.is_finite())
        .expect("Task II's pool has an unreachable candidate")
        .index;
    check(
        "unreachable-h",
        NONE,
        &|c| {
            tamper::<GraspRanking>(
                c,
                "/grasps/ranking",
                |_, _| true,
                |r| r.candidates[victim as usize].cost_h += 1.0,
            );
            format!("candidate {victim}: logged H")
        },
        &["cost_h"],
        "",
    );
    check(
        "unreachable-cost",
        NONE,
        &|c| {
            tamper::<Cost>(
                c,
                "/cost",
                |_, c| c.grasp_index == victim as i32,
                |c| c.cost_h += 1.0,
            );
            format!("/cost candidate {victim}: cost_h")
        },
        &["cost_offline"],
        " logged",
    );
    check(
        "offline-gradient",
        NONE,
        &|c| {
            tamper::<Cost>(
                c,
                "/cost",
                |_, c| c.grasp_index == victim as i32,
                |c| c.gradient_object[2] += 1e-6,
            );
            format!("/cost candidate {victim}: gradient_object[2]")
        },
        &["cost_offline"],
        " logged",
    );
    check(
        "offline-not-a-candidate",
        NONE,
        &|c| {
            let t = tamper::<Cost>(
                c,
                "/cost",
                |_, c| c.grasp_index == victim as i32,
                |c| c.grasp_index = 100_000,
            );
            format!(
                "/cost at {}: candidate 100000 is not an evaluated pool candidate",
                format_time(t)
            )
        },
        &["cost_offline"],
        "",
    );
}

/// The last candidate of the pool on the object the task carries (so it was evaluated).
fn evaluated(r: &mut GraspRanking) -> &mut graspcue_log::msgs::GraspCandidate {
    r.candidates
        .iter_mut()
        .rev()
        .find(|c| !c.cost_h.is_nan())
        .unwrap()
}

#[test]
fn a_rankings_evaluation_class_or_re_ranking_changed_is_caught() {
    type Edit = fn(&mut GraspRanking) -> String;
    let cases: [(&str, Edit, &[&str]); 6] = [
        (
            "reachable",
            |r| {
                let c = evaluated(r);
                c.reachable = !c.reachable;
                format!("candidate {}: logged reachable=", c.index)
            },
            &["reachable"],
        ),
        (
            "collides",
            |r| {
                let c = evaluated(r);
                c.collides = !c.collides;
                format!("candidate {}: logged collides=", c.index)
            },
            &["collides"],
        ),
        (
            "class",
            |r| {
                let c = &mut r.candidates[2];
                c.grasp_class = (c.grasp_class + 1) % 3;
                "candidate 2: logged class".into()
            },
            &["class"],
        ),
        (
            "r-prime",
            |r| {
                r.candidates[4].score_r_prime += 1e-6;
                "candidate 4: logged R'".into()
            },
            &["score_r_prime"],
        ),
        (
            "selected",
            |r| {
                let c = r.candidates.iter_mut().find(|c| !c.selected).unwrap();
                c.selected = true;
                format!("candidate {}: selected flag", c.index)
            },
            &["score_r_prime"],
        ),
        (
            // The base pose moved with the plan's: it no longer equals ^r x_c · ^c x_g.
            "pose-base",
            |r| {
                r.candidates[1].pose_base.position.z += 1e-3;
                "candidate 1".into()
            },
            &["locomo_pool", "pose_base"],
        ),
    ];
    for (name, edit, failing) in cases {
        check(
            name,
            GRASPS,
            &|c| {
                let mut out = String::new();
                tamper::<GraspRanking>(c, "/grasps/ranking", |_, _| true, |r| out = edit(r));
                out
            },
            failing,
            "",
        );
    }
}

#[test]
fn a_frame_cloud_or_urdf_changed_is_caught() {
    check(
        "tf-slave",
        HG2,
        &|c| {
            let t = tamper::<TFMessage>(
                c,
                "/tf",
                |k, m| {
                    k == 200
                        && m.transforms
                            .iter()
                            .any(|t| t.child_frame_id == "panda_link4")
                },
                |m| {
                    let f = m
                        .transforms
                        .iter_mut()
                        .find(|t| t.child_frame_id == "panda_link4")
                        .unwrap();
                    f.transform.translation.y += 1e-9;
                },
            );
            format!("/tf at {}: frame panda_link4", format_time(t))
        },
        &["robot_tf"],
        "",
    );
    // Each of a frame's seven numbers, alone.
    type Component = fn(&mut graspcue_log::msgs::Transform) -> &mut f64;
    let components: [(&str, Component); 7] = [
        ("tx", |t| &mut t.translation.x),
        ("ty", |t| &mut t.translation.y),
        ("tz", |t| &mut t.translation.z),
        ("qx", |t| &mut t.rotation.x),
        ("qy", |t| &mut t.rotation.y),
        ("qz", |t| &mut t.rotation.z),
        ("qw", |t| &mut t.rotation.w),
    ];
    for (name, component) in components {
        check(
            &format!("tf-{name}"),
            NONE,
            &|c| {
                let t = tamper::<TFMessage>(
                    c,
                    "/tf",
                    |k, _| k == 100,
                    |m| {
                        let f = m
                            .transforms
                            .iter_mut()
                            .find(|t| t.child_frame_id == "panda_link7")
                            .unwrap();
                        *component(&mut f.transform) += 1e-9;
                    },
                );
                format!("/tf at {}: frame panda_link7", format_time(t))
            },
            &["robot_tf"],
            "",
        );
    }
    check(
        "tf-master",
        HG2,
        &|c| {
            let t = tamper::<TFMessage>(
                c,
                "/tf",
                |_, m| {
                    m.transforms
                        .iter()
                        .any(|t| t.child_frame_id == "master/panda_link6")
                },
                |m| {
                    let f = m
                        .transforms
                        .iter_mut()
                        .find(|t| t.child_frame_id == "master/panda_link6")
                        .unwrap();
                    f.transform.rotation.w -= 1e-9;
                },
            );
            format!("/tf at {}: frame master/panda_link6", format_time(t))
        },
        &["robot_tf"],
        "",
    );
    check(
        "cloud",
        GRASPS,
        &|c| {
            tamper::<PointCloud2>(
                c,
                "/camera/points",
                |_, _| true,
                |m| {
                    let step = m.point_step as usize;
                    let off = m.fields.iter().find(|f| f.name == "z").unwrap().offset as usize;
                    let at = 7 * step + off;
                    let z = f32::from_le_bytes(m.data[at..at + 4].try_into().unwrap());
                    m.data[at..at + 4].copy_from_slice(&(z + 1e-3).to_le_bytes());
                },
            );
            "point 7".into()
        },
        &["camera_cloud"],
        "",
    );
    check(
        "urdf",
        GRASPS,
        &|c| {
            tamper::<StringMsg>(
                c,
                "/robot_description",
                |_, _| true,
                |m| m.data = m.data.replacen("panda_link3", "panda_linkX", 1),
            );
            "the URDF differs".into()
        },
        &["robot_description"],
        "",
    );
}
