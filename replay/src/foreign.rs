//! `verify` on a log from another recorder (a real Panda's rosbag2 from franka_ros2, say):
//! no graspcue metadata, `/joint_states` with the seven arm joints (`panda_joint1..7`, any
//! order, fingers and other joints alongside), `/tf`, and topics we do not know.
//!
//! What can be checked without a scenario:
//! - `decode`: every message of a schema this crate knows decodes;
//! - `robot_tf`: each `/tf` transform between two Panda frames (`panda_link0..8`,
//!   `panda_hand`, `panda_hand_tcp`) against this model's forward kinematics of the arm's joint
//!   state at or just before the transform's log time (tolerance 1e-4 m and rad: another
//!   recorder's URDF rounds its joint origins, and its `/tf` may lag its joint states);
//! - `joint_limits`: every arm joint position within the Panda's limits (+ 1e-3 rad), every
//!   velocity within its limit (+ 5 %);
//! - `time_order`: per topic, header stamps that never go back, for the messages that carry
//!   a header.
//!
//! Message rates are reported (mean and largest gap per topic). What cannot be checked is said
//! plainly: without the scenario there is no pool, no costs, no classes and no cues to
//! recompute (`graspcue cues --scenario FILE` computes a policy's cues on such a log).

use crate::verify::{Check, VerifyReport};
use graspcue_log::grasp_report::robot_transforms;
use graspcue_log::mcap_read::LogContents;
use graspcue_log::msgs::{JointState, RosMessage, TFMessage};
use graspcue_log::robot_state::panda_arm;
use graspcue_model::panda::{JointVector, Model, NQ};
use nalgebra::{Quaternion, UnitQuaternion};
use std::collections::BTreeMap;
use std::path::Path;

/// The arm joints of a joint-state message, by name: positions, and velocities when every
/// name has one (`graspcue_log::robot_state::panda_arm`). `None` without all seven.
fn arm_joints(js: &JointState) -> Option<(JointVector, Option<JointVector>)> {
    panda_arm(js).map(|a| (a.q, a.qd))
}

fn finger_opening(js: &JointState, model: &Model) -> f64 {
    panda_arm(js)
        .and_then(|a| a.finger_opening_m)
        .unwrap_or(model.finger_opening_m)
}

/// The header stamp (ns) of a message whose first field is a `std_msgs/Header`: in CDR the
/// encapsulation header (4 bytes) is followed by `stamp.sec` (int32) and `stamp.nanosec`
/// (uint32), little- or big-endian as the encapsulation says.
fn header_stamp_nanos(schema: &str, data: &[u8]) -> Option<i64> {
    const STAMPED: [&str; 8] = [
        "sensor_msgs/msg/JointState",
        "sensor_msgs/msg/PointCloud2",
        "sensor_msgs/msg/Imu",
        "sensor_msgs/msg/Image",
        "sensor_msgs/msg/CompressedImage",
        "geometry_msgs/msg/WrenchStamped",
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/TwistStamped",
    ];
    if !STAMPED.contains(&schema) || data.len() < 12 {
        return None;
    }
    let word = |b: &[u8]| -> [u8; 4] { [b[0], b[1], b[2], b[3]] };
    let (sec, nsec) = match (data[0], data[1]) {
        (0, 1) => (
            i32::from_le_bytes(word(&data[4..8])),
            u32::from_le_bytes(word(&data[8..12])),
        ),
        (0, 0) => (
            i32::from_be_bytes(word(&data[4..8])),
            u32::from_be_bytes(word(&data[8..12])),
        ),
        _ => return None,
    };
    Some(sec as i64 * 1_000_000_000 + nsec as i64)
}

/// Verify a log without graspcue metadata.
pub(crate) fn verify_foreign(path: &Path, log: &LogContents, damage: String) -> VerifyReport {
    let model = Model::panda_with_hand();
    let mut checks = Vec::new();
    let mut notes = Vec::new();

    let mut decode = Check::new("decode", 0.0);
    let (_, errors) = log.decode_all();
    let known = log
        .messages
        .iter()
        .filter(|m| {
            log.schema_of(m)
                .is_some_and(|s| graspcue_log::msgs::definition_of(&s.name).is_some())
        })
        .count();
    decode.count = known;
    if let Some(e) = errors.first() {
        decode.max_error = errors.len() as f64;
        decode.first_mismatch = Some(e.to_string());
    }
    checks.push(decode);

    // The arm's joint states: every JointState topic that names the seven arm joints.
    let mut states: BTreeMap<u64, JointState> = BTreeMap::new();
    let mut state_topics = Vec::new();
    for c in log.channels.values() {
        let Some(s) = log.schemas.get(&c.schema_id) else {
            continue;
        };
        if s.name != JointState::TYPE_NAME {
            continue;
        }
        let mut any = false;
        for m in log.messages.iter().filter(|m| m.channel_id == c.id) {
            if let Ok(js) = JointState::decode(&m.data) {
                if arm_joints(&js).is_some() {
                    states.insert(m.log_time, js);
                    any = true;
                }
            }
        }
        if any {
            state_topics.push(c.topic.clone());
        }
    }
    state_topics.sort();

    let mut limits = Check::new("joint_limits", 0.0);
    for (t, js) in &states {
        let Some((q, qd)) = arm_joints(js) else {
            continue;
        };
        for j in 0..NQ {
            let over = (model.q_min_rad[j] - 1e-3 - q[j]).max(q[j] - model.q_max_rad[j] - 1e-3);
            limits.compare(over.max(0.0), || {
                format!(
                    "joint states at {}: panda_joint{} at {:.4} rad, limits [{}, {}]",
                    graspcue_log::dump::format_time(*t),
                    j + 1,
                    q[j],
                    model.q_min_rad[j],
                    model.q_max_rad[j]
                )
            });
            if let Some(qd) = qd {
                let over = qd[j].abs() - 1.05 * model.dq_max_rad_per_s[j];
                limits.compare(over.max(0.0), || {
                    format!(
                        "joint states at {}: panda_joint{} at {:.4} rad/s, limit {}",
                        graspcue_log::dump::format_time(*t),
                        j + 1,
                        qd[j],
                        model.dq_max_rad_per_s[j]
                    )
                });
            }
        }
    }

    let mut tf = Check::new("robot_tf", 1e-4);
    let tf_channels: Vec<u16> = log
        .channels
        .values()
        .filter(|c| c.topic == "/tf")
        .map(|c| c.id)
        .collect();
    let mut unmatched_frames: BTreeMap<String, usize> = BTreeMap::new();
    for m in log
        .messages
        .iter()
        .filter(|m| tf_channels.contains(&m.channel_id))
    {
        let Ok(msg) = TFMessage::decode(&m.data) else {
            continue;
        };
        let Some((_, js)) = states.range(..=m.log_time).next_back() else {
            continue;
        };
        let Some((q, _)) = arm_joints(js) else {
            continue;
        };
        let want = robot_transforms(&model, &q, finger_opening(js, &model), m.log_time);
        for t in &msg.transforms {
            let Some(w) = want.transforms.iter().find(|w| {
                w.child_frame_id == t.child_frame_id && w.header.frame_id == t.header.frame_id
            }) else {
                *unmatched_frames
                    .entry(format!("{} -> {}", t.header.frame_id, t.child_frame_id))
                    .or_default() += 1;
                continue;
            };
            let (a, b) = (&t.transform, &w.transform);
            let dp = ((a.translation.x - b.translation.x).powi(2)
                + (a.translation.y - b.translation.y).powi(2)
                + (a.translation.z - b.translation.z).powi(2))
            .sqrt();
            let qa = UnitQuaternion::from_quaternion(Quaternion::new(
                a.rotation.w,
                a.rotation.x,
                a.rotation.y,
                a.rotation.z,
            ));
            let qb = UnitQuaternion::from_quaternion(Quaternion::new(
                b.rotation.w,
                b.rotation.x,
                b.rotation.y,
                b.rotation.z,
            ));
            let dr = qa.angle_to(&qb);
            tf.compare(dp.max(dr), || {
                format!(
                    "/tf at {}: {} -> {} is {dp:.2e} m, {dr:.2e} rad from FK of the joint state at or before it",
                    graspcue_log::dump::format_time(m.log_time),
                    t.header.frame_id,
                    t.child_frame_id
                )
            });
        }
    }

    let mut order = Check::new("time_order", 0.0);
    let mut rates = Vec::new();
    for c in log.channels.values() {
        let schema = log
            .schemas
            .get(&c.schema_id)
            .map(|s| s.name.as_str())
            .unwrap_or("");
        let times: Vec<u64> = log
            .messages
            .iter()
            .filter(|m| m.channel_id == c.id)
            .map(|m| m.log_time)
            .collect();
        let mut last: Option<i64> = None;
        for m in log.messages.iter().filter(|m| m.channel_id == c.id) {
            if let Some(stamp) = header_stamp_nanos(schema, &m.data) {
                if let Some(l) = last {
                    order.compare(
                        if stamp < l {
                            (l - stamp) as f64 * 1e-9
                        } else {
                            0.0
                        },
                        || {
                            format!(
                                "{} at {}: header stamp goes back {} ns",
                                c.topic,
                                graspcue_log::dump::format_time(m.log_time),
                                l - stamp
                            )
                        },
                    );
                }
                last = Some(stamp);
            }
        }
        if times.len() >= 2 {
            let span = (times[times.len() - 1] - times[0]) as f64 * 1e-9;
            let gap = times.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0) as f64 * 1e-9;
            rates.push(format!(
                "{}: {} messages, {:.1} Hz, largest gap {:.3} s",
                c.topic,
                times.len(),
                if span > 0.0 {
                    (times.len() - 1) as f64 / span
                } else {
                    0.0
                },
                gap
            ));
        }
    }
    rates.sort();
    checks.extend([tf, limits, order]);

    notes.push(
        "no graspcue metadata (another recorder's log): no scenario, so the pool, costs, classes, \
         re-ranking, cues and trial events cannot be recomputed; `graspcue cues --scenario FILE` \
         computes a policy's cues along this motion"
            .into(),
    );
    if state_topics.is_empty() {
        notes.push(
            "no JointState topic names the seven Panda arm joints (panda_joint1..7): the robot's /tf and joint limits cannot be checked"
                .into(),
        );
    } else {
        notes.push(format!("arm joint states from {}", state_topics.join(", ")));
    }
    if !unmatched_frames.is_empty() {
        notes.push(format!(
            "/tf transforms not between Panda frames of this model, not checked: {}",
            unmatched_frames
                .iter()
                .map(|(k, n)| format!("{k} ({n})"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    notes.extend(rates.into_iter().map(|r| format!("rate {r}")));
    VerifyReport {
        path: path.to_path_buf(),
        damage,
        checks,
        notes,
    }
}
