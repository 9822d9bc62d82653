//! graspcue log: every file format, the contract between the tools.
//!
//! - [`urdf`]: the URDF of the Panda + Franka Hand, generated from `graspcue_model::panda::Model`
//!   (primitive visuals, or franka_description's meshes).
//! - [`collada`], [`meshes`]: a Collada triangle-mesh reader and the Panda's visual meshes
//!   (installed by `scripts/fetch-meshes`, never committed).
//! - [`robot_state`]: the `graspcue robot` report (stable JSON and text).
//!
//! MCAP / ROS 2 layer (profile `ros2`, schemas `ros2msg`, messages `cdr`; sim time is the only
//! clock):
//! - [`cdr`]: XCDR1 little-endian encoding with the ROS 2 alignment rules ([`cdr::CdrWriter`],
//!   [`cdr::CdrReader`], typed [`cdr::CdrError`]).
//! - [`msgs`]: the message structs (ROS 2 Humble layouts and `graspcue_msgs`), the
//!   [`msgs::RosMessage`] trait and the [`msgs::Decoded`] sum type.
//! - [`schema`]: full ros2msg definitions (dependencies after 80 `=` and `MSG: pkg/Type`).
//! - [`fields`]: the field visitor behind the dump and the cross-language tests.
//! - [`topics`]: the typed topic table (see there, and below).
//! - [`mcap_write`]: [`mcap_write::LogWriter`], streaming chunked writer (zstd, lz4, none),
//!   QoS metadata, run/scenario metadata, attachments, finish on drop.
//! - [`run_meta`]: the run and scenario metadata records of a log, read back typed.
//! - [`mcap_read`]: robust reader ([`mcap_read::read_file`]) returning what survived and a
//!   [`mcap_read::DamageReport`]; [`mcap_read::recover`] rewrites a damaged file.
//! - [`dump`]: canonical one-line-per-message text dump.
//! - [`grasp_log`]: writes a complete grasp-candidate log in one call.
//! - [`study_table`]: a study's `trials.csv`.
//! - [`trial_log`]: the trial log (the grasp log's header, then the teleop loop tick by tick).
//! - [`error`]: [`LogError`] and [`Result`].
//!
//! Topics:
//!
//! | topic | type | nominal rate | QoS | meaning |
//! |---|---|---|---|---|
//! | `/robot_description` | `std_msgs/msg/String` | once | latched | URDF of the slave Panda + Franka Hand |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | once | latched | fixed frames: world → robot bases, camera, table |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | 50 Hz | volatile | moving frames: slave and Panda-master links, hand, carried object, target grasp (`[log] tf_period_secs`) |
//! | `/slave/joint_states` | `sensor_msgs/msg/JointState` | every tick | volatile | slave joint positions, velocities, applied torques |
//! | `/master/joint_states` | `sensor_msgs/msg/JointState` | every tick | volatile | master joint positions, velocities; `effort` = informative torques, N m (until the grasp; the master then stands still) |
//! | `/camera/points` | `sensor_msgs/msg/PointCloud2` | once per view | latched | RGB-D cloud, fields `x y z normal_x normal_y normal_z` (float32) |
//! | `/grasps/candidates` | `geometry_msgs/msg/PoseArray` | on change | latched | teleop pool poses `r x_g` (same order as the ranking) |
//! | `/grasps/ranking` | `graspcue_msgs/msg/GraspRanking` | on change | latched | pool with `R`, `R'`, `H`, class, collides, selected; raw count |
//! | `/scene/markers` | `visualization_msgs/msg/MarkerArray` | on change | latched | table, obstacles, objects as markers |
//! | `/cue` | `graspcue_msgs/msg/Cue` | every tick | volatile | raw and rendered cue, informative torques (rendered), zone, `f`, `alpha`, `d_e`, `d_u`, target, P7's `q_d`, saturation (during the reach) |
//! | `/cue/wrench` | `geometry_msgs/msg/WrenchStamped` | 100 Hz | volatile | shaped cue as a wrench at the hand, TCP frame (plots, arrows; during the reach, `[log] series_period_secs`) |
//! | `/cost` | `graspcue_msgs/msg/Cost` | each policy update | volatile | `H`, gradient, nearest distances: every pool candidate at the start (offline), the grasp as made |
//! | `/operator/intent` | `graspcue_msgs/msg/OperatorIntent` | 100 Hz | volatile | operator target, phase, hand reference, re-target count (during the reach, `[log] series_period_secs`) |
//! | `/trial/events` | `graspcue_msgs/msg/TrialEvent` | per event | volatile | start, retarget, grasp, collision, ik_failure, timeout, success, end |
//! | `/series/<name>` | `std_msgs/msg/Float64MultiArray` | 100 Hz | volatile | one scalar series per topic for plots: `cue_force_n`, `informative_torque_nm`, `f`, `alpha`, `d_e_m`, `d_u_m` (during the reach, `[log] series_period_secs`) |
pub mod cdr;
pub mod collada;
pub mod cost_report;
pub mod dump;
pub mod error;
pub mod fields;
pub mod grasp_log;
pub mod grasp_report;
pub mod mcap_read;
pub mod mcap_write;
pub mod meshes;
pub mod msgs;
pub mod robot_state;
pub mod run_meta;
pub mod schema;
pub mod study_table;
pub mod topics;
pub mod trial_log;
pub mod trial_report;
pub mod urdf;

pub use error::{LogError, Result};
