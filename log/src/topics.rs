//! The topics of a graspcue log: a typed constant per topic and the table [`TOPICS`].
//!
//! A [`Topic<M>`] ties a topic name to its message type `M`, so
//! `writer.write(&topics::CUE, t, &cue)` only compiles with a [`crate::msgs::Cue`]. Latched
//! topics are written with `durability: transient_local` in their `offered_qos_profiles`, as a
//! latched ROS 2 publisher (e.g. `robot_state_publisher`) offers, so `ros2 bag play` re-publishes
//! them to late subscribers. The scalar series `/series/<name>` are built with [`series`].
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
//!
//! "Every tick" is the simulation's control tick (the scenario's `dt`); "each policy update"
//! is the policy's own rate (HG-1 at 5 Hz in seed 000, every tick for HG-2 and P8/P9). The
//! rates in Hz are the defaults of the scenario's `[log]` section: derived topics are written at
//! the rate a viewer needs, while joint states and cues at the loop rate carry everything
//! replay needs.

use std::borrow::Cow;
use std::fmt;
use std::marker::PhantomData;

use crate::msgs::{
    Cost, Cue, Float64MultiArray, GraspRanking, JointState, MarkerArray, OperatorIntent,
    PointCloud2, PoseArray, RosMessage, StringMsg, TFMessage, TrialEvent, WrenchStamped,
};

/// Nominal publication rate of a topic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rate {
    /// Written once, at the start.
    Once,
    /// Once per camera view.
    OncePerView,
    /// Every simulation control tick (the scenario's `dt`).
    EveryTick,
    /// At the policy's update rate.
    PolicyUpdate,
    /// When the content changes.
    OnChange,
    /// When an event happens.
    PerEvent,
    /// A fixed rate, Hz.
    Hz(f64),
}

impl fmt::Display for Rate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rate::Once => f.write_str("once"),
            Rate::OncePerView => f.write_str("once per view"),
            Rate::EveryTick => f.write_str("every tick"),
            Rate::PolicyUpdate => f.write_str("each policy update"),
            Rate::OnChange => f.write_str("on change"),
            Rate::PerEvent => f.write_str("per event"),
            Rate::Hz(hz) => write!(f, "{hz} Hz"),
        }
    }
}

/// QoS durability written in `offered_qos_profiles`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// `volatile` (rmw value 2).
    Volatile,
    /// `transient_local` (rmw value 1): latched.
    TransientLocal,
}

/// One row of the topic table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopicInfo {
    /// Topic name (for the series, the prefix `/series/`).
    pub name: &'static str,
    /// Schema name of its message type.
    pub type_name: &'static str,
    /// Nominal rate.
    pub rate: Rate,
    /// Durability (latched or not).
    pub durability: Durability,
    /// What it carries.
    pub meaning: &'static str,
}

/// A topic name bound to its message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic<M> {
    name: Cow<'static, str>,
    durability: Durability,
    _msg: PhantomData<fn() -> M>,
}

impl<M: RosMessage> Topic<M> {
    /// A volatile topic.
    pub const fn new(name: &'static str) -> Self {
        Topic {
            name: Cow::Borrowed(name),
            durability: Durability::Volatile,
            _msg: PhantomData,
        }
    }

    /// A latched (transient-local) topic.
    pub const fn latched(name: &'static str) -> Self {
        Topic {
            name: Cow::Borrowed(name),
            durability: Durability::TransientLocal,
            _msg: PhantomData,
        }
    }

    /// A topic with a name built at run time.
    pub fn owned(name: String, durability: Durability) -> Self {
        Topic {
            name: Cow::Owned(name),
            durability,
            _msg: PhantomData,
        }
    }

    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The durability.
    pub fn durability(&self) -> Durability {
        self.durability
    }

    /// The message type's schema name.
    pub fn type_name(&self) -> &'static str {
        M::TYPE_NAME
    }

    /// The `offered_qos_profiles` channel metadata value.
    pub fn qos_yaml(&self) -> String {
        offered_qos_profiles(self.durability)
    }
}

/// The `offered_qos_profiles` YAML as rosbag2 (Humble) writes it: one profile, reliable,
/// keep-last (depth 1 when latched, 10 otherwise), infinite deadline, lifespan and lease,
/// automatic liveliness; durability `transient_local` (1) for latched topics, `volatile` (2)
/// otherwise.
pub fn offered_qos_profiles(durability: Durability) -> String {
    let (depth, durability) = match durability {
        Durability::TransientLocal => (1, 1),
        Durability::Volatile => (10, 2),
    };
    let inf = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: {depth}\n  reliability: 1\n  durability: {durability}\n  deadline:{inf}\n  lifespan:{inf}\n  liveliness: 1\n  liveliness_lease_duration:{inf}\n  avoid_ros_namespace_conventions: false"
    )
}

macro_rules! topics {
    ($( $(#[$m:meta])* $konst:ident : $ty:ident = $kind:ident($name:literal), $rate:expr, $meaning:literal; )*) => {
        $(
            $(#[$m])*
            pub const $konst: Topic<$ty> = Topic::$kind($name);
        )*

        /// The topic table (see the module documentation), the series last.
        pub const TOPICS: &[TopicInfo] = &[
            $(
                TopicInfo {
                    name: $name,
                    type_name: <$ty as RosMessage>::TYPE_NAME,
                    rate: $rate,
                    durability: topics!(@dur $kind),
                    meaning: $meaning,
                },
            )*
            TopicInfo {
                name: SERIES_PREFIX,
                type_name: <Float64MultiArray as RosMessage>::TYPE_NAME,
                rate: Rate::Hz(100.0),
                durability: Durability::Volatile,
                meaning: "one scalar series per topic for plots: `cue_force_n`, `informative_torque_nm`, `f`, `alpha`, `d_e_m`, `d_u_m` (during the reach, `[log] series_period_secs`)",
            },
        ];
    };
    (@dur new) => { Durability::Volatile };
    (@dur latched) => { Durability::TransientLocal };
}

topics! {
    /// `/robot_description`: the URDF, latched.
    ROBOT_DESCRIPTION: StringMsg = latched("/robot_description"), Rate::Once,
        "URDF of the slave Panda + Franka Hand";
    /// `/tf_static`: fixed frames, latched.
    TF_STATIC: TFMessage = latched("/tf_static"), Rate::Once,
        "fixed frames: world → robot bases, camera, table";
    /// `/tf`: moving frames.
    TF: TFMessage = new("/tf"), Rate::Hz(50.0),
        "moving frames: slave and Panda-master links, hand, carried object, target grasp (`[log] tf_period_secs`)";
    /// `/slave/joint_states`.
    SLAVE_JOINT_STATES: JointState = new("/slave/joint_states"), Rate::EveryTick,
        "slave joint positions, velocities, applied torques";
    /// `/master/joint_states`: informative torques in `effort`.
    MASTER_JOINT_STATES: JointState = new("/master/joint_states"), Rate::EveryTick,
        "master joint positions, velocities; `effort` = informative torques, N m (until the grasp; the master then stands still)";
    /// `/camera/points`.
    CAMERA_POINTS: PointCloud2 = latched("/camera/points"), Rate::OncePerView,
        "RGB-D cloud, fields `x y z normal_x normal_y normal_z` (float32)";
    /// `/grasps/candidates`.
    GRASP_CANDIDATES: PoseArray = latched("/grasps/candidates"), Rate::OnChange,
        "teleop pool poses `r x_g` (same order as the ranking)";
    /// `/grasps/ranking`.
    GRASP_RANKING: GraspRanking = latched("/grasps/ranking"), Rate::OnChange,
        "pool with `R`, `R'`, `H`, class, collides, selected; raw count";
    /// `/scene/markers`.
    SCENE_MARKERS: MarkerArray = latched("/scene/markers"), Rate::OnChange,
        "table, obstacles, objects as markers";
    /// `/cue`.
    CUE: Cue = new("/cue"), Rate::EveryTick,
        "raw and rendered cue, informative torques (rendered), zone, `f`, `alpha`, `d_e`, `d_u`, target, P7's `q_d`, saturation (during the reach)";
    /// `/cue/wrench`.
    CUE_WRENCH: WrenchStamped = new("/cue/wrench"), Rate::Hz(100.0),
        "shaped cue as a wrench at the hand, TCP frame (plots, arrows; during the reach, `[log] series_period_secs`)";
    /// `/cost`.
    COST: Cost = new("/cost"), Rate::PolicyUpdate,
        "`H`, gradient, nearest distances: every pool candidate at the start (offline), the grasp as made";
    /// `/operator/intent`.
    OPERATOR_INTENT: OperatorIntent = new("/operator/intent"), Rate::Hz(100.0),
        "operator target, phase, hand reference, re-target count (during the reach, `[log] series_period_secs`)";
    /// `/trial/events`.
    TRIAL_EVENTS: TrialEvent = new("/trial/events"), Rate::PerEvent,
        "start, retarget, grasp, collision, ik_failure, timeout, success, end";
}

/// Prefix of the scalar series topics.
pub const SERIES_PREFIX: &str = "/series/";

/// The series topic `/series/<name>` (`name` without leading `/`).
pub fn series(name: &str) -> Topic<Float64MultiArray> {
    Topic::owned(
        format!("{SERIES_PREFIX}{}", name.trim_start_matches('/')),
        Durability::Volatile,
    )
}

/// The table row of a topic name (`/series/<x>` maps to the series row).
pub fn topic_info(name: &str) -> Option<&'static TopicInfo> {
    TOPICS.iter().find(|t| {
        if t.name == SERIES_PREFIX {
            name.starts_with(SERIES_PREFIX) && name.len() > SERIES_PREFIX.len()
        } else {
            t.name == name
        }
    })
}

/// The topic table as Markdown (the table of the module documentation, generated from
/// [`TOPICS`]).
pub fn topic_table_markdown() -> String {
    let mut s =
        String::from("| topic | type | nominal rate | QoS | meaning |\n|---|---|---|---|---|\n");
    for t in TOPICS {
        let name = if t.name == SERIES_PREFIX {
            "/series/<name>".to_owned()
        } else {
            t.name.to_owned()
        };
        let qos = match t.durability {
            Durability::TransientLocal => "latched",
            Durability::Volatile => "volatile",
        };
        s.push_str(&format!(
            "| `{name}` | `{}` | {} | {qos} | {} |\n",
            t.type_name, t.rate, t.meaning
        ));
    }
    s
}
