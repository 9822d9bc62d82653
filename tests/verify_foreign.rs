//! `verify`, `info` and `dump` on a log from another recorder: a franka_ros2-style rosbag2
//! (`/joint_states` with the arm and finger joints in its own order, `/tf` from a
//! robot_state_publisher, an unknown topic, wall-clock times, no graspcue metadata), made from
//! the slave motion of a golden trial. Verify checks what it can and says what it cannot.

mod common;
use common::*;
use graspcue_log::grasp_report::robot_transforms;
use graspcue_log::mcap_read::read_file;
use graspcue_log::mcap_write::{LogWriter, RawChannel, WriterOptions};
use graspcue_log::msgs::{JointState, RosMessage, StringMsg, TFMessage};
use graspcue_model::panda::{JointVector, Model};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_foreign");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// What to break in the bag.
#[derive(Clone, Copy, PartialEq)]
enum Break {
    Nothing,
    /// Move one /tf frame by 1 mm.
    Tf,
    /// Put joint 4 beyond its upper limit on one message.
    Limit,
    /// Make one joint-state header stamp go back in time.
    Stamp,
    /// Put joint 2's velocity beyond its limit on one message.
    Speed,
}

/// A franka_ros2-style bag of the golden Task I trial's slave motion (every 10th tick, 100 Hz).
/// Returns the log time of the message that `what` broke.
fn write_bag(path: &Path, what: Break) -> u64 {
    let golden = read_file("datasets/golden/task1-p7-seed18.mcap").unwrap();
    let states: Vec<(u64, JointState)> = golden
        .typed(&graspcue_log::topics::SLAVE_JOINT_STATES)
        .into_iter()
        .map(|(t, m)| (t, m.unwrap()))
        .step_by(10)
        .collect();
    let model = Model::panda_with_hand();
    let mut w = LogWriter::create(
        path,
        &WriterOptions {
            library: "rosbag2_storage_mcap 0.15.9".into(),
            ..WriterOptions::default()
        },
    )
    .unwrap();
    let channel = |topic: &str, name: &str, def: &str| RawChannel {
        topic: topic.into(),
        schema_name: name.into(),
        schema_encoding: "ros2msg".into(),
        schema_data: def.as_bytes().to_vec(),
        message_encoding: "cdr".into(),
        metadata: BTreeMap::new(),
    };
    let js_ch = w
        .add_raw_channel(&channel(
            "/joint_states",
            JointState::TYPE_NAME,
            JointState::DEFINITION,
        ))
        .unwrap();
    let tf_ch = w
        .add_raw_channel(&channel("/tf", TFMessage::TYPE_NAME, TFMessage::DEFINITION))
        .unwrap();
    let other = w
        .add_raw_channel(&channel(
            "/franka/robot_mode",
            StringMsg::TYPE_NAME,
            StringMsg::DEFINITION,
        ))
        .unwrap();
    let t0: u64 = 1_734_000_000_000_000_000;
    let victim = states.len() / 2;
    let mut broken_at = 0;
    for (k, (t, js)) in states.iter().enumerate() {
        let t = t0 + t;
        // franka_ros2 order: fingers first, the arm joints reversed.
        let order = [8usize, 7, 6, 5, 4, 3, 2, 1, 0];
        let mut m = JointState {
            name: order.iter().map(|&i| js.name[i].clone()).collect(),
            position: order.iter().map(|&i| js.position[i]).collect(),
            // The simulated slave briefly exceeds the Panda's velocity limits in this trial
            // (joint 3 at 2.36 rad/s against 2.175 at t = 1.03 s: verify found it); a real
            // arm stops first, so the bag holds velocities within the limits.
            velocity: order
                .iter()
                .map(|&i| {
                    let limit = if i < 7 {
                        0.99 * model.dq_max_rad_per_s[i]
                    } else {
                        f64::INFINITY
                    };
                    js.velocity[i].clamp(-limit, limit)
                })
                .collect(),
            effort: vec![],
            ..JointState::default()
        };
        m.header.stamp = graspcue_log::msgs::Time::from_nanos(t);
        if k == victim {
            broken_at = t;
            match what {
                // position 5 is panda_joint4 in this order.
                Break::Limit => m.position[5] = model.q_max_rad[3] + 0.05,
                Break::Stamp => {
                    m.header.stamp = graspcue_log::msgs::Time::from_nanos(t - 50_000_000)
                }
                // position 7 is panda_joint2 in this order.
                Break::Speed => m.velocity[7] = 1.2 * model.dq_max_rad_per_s[1],
                _ => {}
            }
        }
        w.write_raw(js_ch, t, t, &m.encode().unwrap()).unwrap();
        // The robot_state_publisher's /tf, from the joint state as published.
        let q = JointVector::from_fn(|j, _| {
            let k = m
                .name
                .iter()
                .position(|n| *n == format!("panda_joint{}", j + 1))
                .unwrap();
            m.position[k]
        });
        let mut tf = robot_transforms(&model, &q, js.position[7] + js.position[8], t);
        if k == victim && what == Break::Tf {
            tf.transforms[3].transform.translation.y += 1e-3;
        }
        w.write_raw(tf_ch, t, t, &tf.encode().unwrap()).unwrap();
        if k % 50 == 0 {
            let s = StringMsg {
                data: "move".into(),
            };
            w.write_raw(other, t, t, &s.encode().unwrap()).unwrap();
        }
    }
    w.finish().unwrap();
    broken_at
}

#[test]
fn a_foreign_bag_gets_an_honest_verify() {
    let bag = scratch("franka.mcap");
    write_bag(&bag, Break::Nothing);
    let (code, out, err) = graspcue(&["verify", bag.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    // What it checked, with counts.
    for (check, min) in [
        ("robot_tf", 1000),
        ("joint_limits", 1000),
        ("time_order", 100),
        ("decode", 100),
    ] {
        let line = out
            .lines()
            .find(|l| l.trim_start().starts_with(check))
            .unwrap_or_else(|| panic!("no {check}:\n{out}"));
        let n: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(n >= min, "{line}");
    }
    // What it could not, and why; the rates.
    assert!(out.contains("no graspcue metadata"), "{out}");
    assert!(out.contains("cues"), "{out}");
    assert!(out.contains("rate /joint_states"), "{out}");
    assert!(out.contains("arm joint states from /joint_states"), "{out}");
    // info and dump work on it.
    let (code, info, err) = graspcue(&["info", bag.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(info.contains("/franka/robot_mode"), "{info}");
    let (code, dump, err) = graspcue(&["dump", bag.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        dump.lines().any(|l| l.starts_with("/joint_states ")),
        "{dump}"
    );
}

#[test]
fn a_foreign_bag_with_a_wrong_frame_a_joint_beyond_its_limit_or_a_stamp_going_back_fails() {
    for (what, check) in [
        (Break::Tf, "robot_tf"),
        (Break::Limit, "joint_limits"),
        (Break::Speed, "joint_limits"),
        (Break::Stamp, "time_order"),
    ] {
        let bag = scratch(&format!("franka-{check}-{}.mcap", what as u8));
        let t = write_bag(&bag, what);
        let (code, out, _) = graspcue(&["verify", bag.to_str().unwrap()]);
        assert_eq!(code, 3, "{check}: {out}");
        let line = out
            .lines()
            .find(|l| l.trim_start().starts_with(check))
            .unwrap();
        assert!(line.contains("FIRST MISMATCH"), "{line}");
        assert!(
            line.contains(&graspcue_log::dump::format_time(t)),
            "{check}: wanted time {t} in {line}"
        );
        let failing = out.lines().filter(|l| l.contains("FIRST MISMATCH")).count();
        assert_eq!(failing, 1, "{out}");
    }
}
