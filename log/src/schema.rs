//! ros2msg schema texts.
//!
//! Every message type carries its **full** definition in the form rosbag2 and the MCAP ROS 2
//! tooling use (schema encoding `ros2msg`): the type's own `.msg` text, then for each
//! dependency (transitively, each once) a line of 80 `=`, a line `MSG: pkg/Type` and that
//! type's text. Dependencies are named `pkg/Type` (no `/msg/`); the MCAP schema name of the
//! top-level type is `pkg/msg/Type`. Field types are always package-qualified, so a reader needs
//! no ROS installation and no package context to resolve them.
//!
//! Standard types follow ROS 2 **Humble** (the field layout is what matters for CDR). In
//! particular `visualization_msgs/Marker` is Humble's, which already has the texture and
//! embedded-mesh fields (`texture_resource`, `texture`, `uv_coordinates`, `mesh_file`); it does
//! not have the `ARROW_STRIP` constant added in later distributions. Comments of the upstream
//! `.msg` files are left out; the project's own `graspcue_msgs` keep theirs (units, meaning).
//!
//! [`parse_definition`] splits and parses such a text; the tests use it to check that every
//! definition is complete (every referenced type has its section, no section is extra).

/// The separator line between sections of a full definition (80 `=`).
pub const SEPARATOR: &str =
    "================================================================================";

/// The own `.msg` text of each type, by Rust type name.
macro_rules! msg_text {
    (Time) => {
        "int32 sec\nuint32 nanosec\n"
    };
    (Duration) => {
        "int32 sec\nuint32 nanosec\n"
    };
    (Header) => {
        "builtin_interfaces/Time stamp\nstring frame_id\n"
    };
    (ColorRGBA) => {
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"
    };
    (StringMsg) => {
        "string data\n"
    };
    (MultiArrayDimension) => {
        "string label\nuint32 size\nuint32 stride\n"
    };
    (MultiArrayLayout) => {
        "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n"
    };
    (Float64MultiArray) => {
        "std_msgs/MultiArrayLayout layout\nfloat64[] data\n"
    };
    (Vector3) => {
        "float64 x\nfloat64 y\nfloat64 z\n"
    };
    (Point) => {
        "float64 x\nfloat64 y\nfloat64 z\n"
    };
    (Quaternion) => {
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    };
    (Pose) => {
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
    };
    (Transform) => {
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    };
    (TransformStamped) => {
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
    };
    (PoseArray) => {
        "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n"
    };
    (Wrench) => {
        "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n"
    };
    (WrenchStamped) => {
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n"
    };
    (JointState) => {
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    };
    (PointField) => {
        concat!(
            "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\n",
            "uint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\n",
            "string name\nuint32 offset\nuint8 datatype\nuint32 count\n"
        )
    };
    (PointCloud2) => {
        concat!(
            "std_msgs/Header header\nuint32 height\nuint32 width\n",
            "sensor_msgs/PointField[] fields\nbool is_bigendian\nuint32 point_step\n",
            "uint32 row_step\nuint8[] data\nbool is_dense\n"
        )
    };
    (CompressedImage) => {
        "std_msgs/Header header\nstring format\nuint8[] data\n"
    };
    (TFMessage) => {
        "geometry_msgs/TransformStamped[] transforms\n"
    };
    (UVCoordinate) => {
        "float32 u\nfloat32 v\n"
    };
    (MeshFile) => {
        "string filename\nuint8[] data\n"
    };
    (Marker) => {
        concat!(
            "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\n",
            "int32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\n",
            "int32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n",
            "int32 TRIANGLE_LIST=11\n",
            "int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n",
            "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n",
            "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n",
            "builtin_interfaces/Duration lifetime\nbool frame_locked\n",
            "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\n",
            "string texture_resource\nsensor_msgs/CompressedImage texture\n",
            "visualization_msgs/UVCoordinate[] uv_coordinates\n",
            "string text\nstring mesh_resource\nvisualization_msgs/MeshFile mesh_file\n",
            "bool mesh_use_embedded_materials\n"
        )
    };
    (MarkerArray) => {
        "visualization_msgs/Marker[] markers\n"
    };
    (Cue) => {
        concat!(
            "# A haptic cue of one control tick (seed 000 HG-1 / HG-2, seed 001 guidance).\n",
            "uint8 ZONE_OUTSIDE=0\n",
            "uint8 ZONE_TRANSITION=1\n",
            "uint8 ZONE_GUIDED=2\n",
            "uint8 ZONE_NOT_APPLICABLE=255\n",
            "std_msgs/Header header\n",
            "# Policy id, P1 ... P9.\n",
            "string policy\n",
            "# Cue before shaping: force N (x, y, z) then torque N m (x, y, z), robot base frame.\n",
            "float64[6] cue_raw\n",
            "# Cue the master renders: after shaping (seed 000 eq. 12 for P3-P6, zone scaling for\n",
            "# P7) and saturation (joint torque limits, the display's force limit), same units.\n",
            "float64[6] cue_shaped\n",
            "# Informative joint torques the master renders, N m, joints 1-7 (no dynamics\n",
            "# compensation).\n",
            "float64[7] informative_torques_nm\n",
            "# Zone of seed 000 eq. 11, one of the ZONE_ constants.\n",
            "uint8 zone\n",
            "# Zone function f(d_e) of eq. 11, 0 ... 1.\n",
            "float64 f\n",
            "# Repulsion shaping alpha(d_u) of eq. 10.\n",
            "float64 alpha\n",
            "# P7: distance from the hand to its initial nearest desired grasp (eq. 11), m; P8/P9:\n",
            "# to the target; -1 when none.\n",
            "float64 d_e_m\n",
            "# Distance from the hand to the nearest undesired grasp, m.\n",
            "float64 d_u_m\n",
            "# Index of the target grasp candidate, -1 when none.\n",
            "int32 target_grasp\n",
            "# P7: the desired configuration q_d of eq. 9 this tick (blended toward a new target),\n",
            "# rad, joints 1-7; empty for the other policies or without a target.\n",
            "float64[] q_desired_rad\n",
            "# Factor the cue was scaled by to stay within the master's limits (1: not scaled).\n",
            "float64 saturation\n"
        )
    };
    (Cost) => {
        concat!(
            "# Post-grasp collision cost of one candidate (seed 000 eqs. 1-2).\n",
            "std_msgs/Header header\n",
            "# H = sum over post-grasp samples of h dt, s / m.\n",
            "float64 cost_h\n",
            "# dH/d(c x_g): translation (x, y, z) then small-angle rotation, object frame.\n",
            "float64[6] gradient_object\n",
            "# The same gradient expressed in the robot base frame.\n",
            "float64[6] gradient_base\n",
            "# Nearest distance d_i from the body points to each obstacle, m, in scene order.\n",
            "float64[] nearest_distances_m\n",
            "# Index of the grasp candidate this cost belongs to, -1 for the current hand pose.\n",
            "int32 grasp_index\n"
        )
    };
    (GraspCandidate) => {
        concat!(
            "# One grasp candidate of the teleoperation pool.\n",
            "uint8 CLASS_DESIRED=0\n",
            "uint8 CLASS_UNDESIRED=1\n",
            "uint8 CLASS_UNKNOWN=255\n",
            "# Index in the pool.\n",
            "uint32 index\n",
            "# Name of the object grasped.\n",
            "string object\n",
            "# Grasp pose r x_g in the robot base frame, m.\n",
            "geometry_msgs/Pose pose_base\n",
            "# Grasp pose c x_g in the object (centre-of-mass) frame, m.\n",
            "geometry_msgs/Pose pose_object\n",
            "# Pre-grasp pose in the robot base frame, m.\n",
            "geometry_msgs/Pose pre_grasp\n",
            "# Finger contact points in the robot base frame, m.\n",
            "geometry_msgs/Point[2] contacts\n",
            "# Surface normals at the contacts (unit vectors), base frame.\n",
            "geometry_msgs/Vector3[2] normals\n",
            "# Gripper opening, m.\n",
            "float64 opening_m\n",
            "# The two fingers' contact moments C_i (seed 001 eq. 10), in contact order.\n",
            "float64[2] contact_moments\n",
            "# LoCoMo score R (seed 001 eq. 11).\n",
            "float64 score_r\n",
            "# Re-ranked score R' (seed 001 eq. 13).\n",
            "float64 score_r_prime\n",
            "# Post-grasp collision cost H.\n",
            "float64 cost_h\n",
            "# One of the CLASS_ constants (seed 000 II.C).\n",
            "uint8 grasp_class\n",
            "# Whether the executed post-grasp motion of this grasp collides.\n",
            "bool collides\n",
            "# Whether the whole post-grasp path has IK solutions without branch jumps.\n",
            "bool reachable\n",
            "# Whether this candidate is the current target.\n",
            "bool selected\n"
        )
    };
    (GraspRanking) => {
        concat!(
            "# The ranked teleoperation pool of grasp candidates.\n",
            "std_msgs/Header header\n",
            "graspcue_msgs/GraspCandidate[] candidates\n",
            "# Number of raw LoCoMo candidates before suppression and the top-K cap.\n",
            "uint64 raw_candidate_count\n"
        )
    };
    (OperatorIntent) => {
        concat!(
            "# What the simulated operator is doing.\n",
            "std_msgs/Header header\n",
            "# Index of the grasp candidate the operator aims at, -1 when none.\n",
            "int32 target_index\n",
            "# Phase: reach, approach, grasp, post_grasp, done.\n",
            "string phase\n",
            "# Reference pose of the operator's hand (robot base frame), m.\n",
            "geometry_msgs/Pose hand_reference\n",
            "# How many times the operator changed target so far.\n",
            "uint32 retarget_count\n"
        )
    };
    (TrialEvent) => {
        concat!(
            "# A discrete event of a trial.\n",
            "string KIND_START=\"start\"\n",
            "string KIND_RETARGET=\"retarget\"\n",
            "string KIND_GRASP=\"grasp\"\n",
            "string KIND_COLLISION=\"collision\"\n",
            "string KIND_IK_FAILURE=\"ik_failure\"\n",
            "string KIND_TIMEOUT=\"timeout\"\n",
            "string KIND_SUCCESS=\"success\"\n",
            "string KIND_END=\"end\"\n",
            "std_msgs/Header header\n",
            "# One of the KIND_ constants.\n",
            "string kind\n",
            "# Free text, e.g. the grasp index or the colliding link.\n",
            "string detail\n",
            "# A value that goes with the event (e.g. time to completion, s), else 0.\n",
            "float64 value\n"
        )
    };
}
pub(crate) use msg_text;

/// The `pkg/Type` name of each type, by Rust type name (used in `MSG:` lines).
macro_rules! msg_short_name {
    (Time) => {
        "builtin_interfaces/Time"
    };
    (Duration) => {
        "builtin_interfaces/Duration"
    };
    (Header) => {
        "std_msgs/Header"
    };
    (ColorRGBA) => {
        "std_msgs/ColorRGBA"
    };
    (StringMsg) => {
        "std_msgs/String"
    };
    (MultiArrayDimension) => {
        "std_msgs/MultiArrayDimension"
    };
    (MultiArrayLayout) => {
        "std_msgs/MultiArrayLayout"
    };
    (Float64MultiArray) => {
        "std_msgs/Float64MultiArray"
    };
    (Vector3) => {
        "geometry_msgs/Vector3"
    };
    (Point) => {
        "geometry_msgs/Point"
    };
    (Quaternion) => {
        "geometry_msgs/Quaternion"
    };
    (Pose) => {
        "geometry_msgs/Pose"
    };
    (Transform) => {
        "geometry_msgs/Transform"
    };
    (TransformStamped) => {
        "geometry_msgs/TransformStamped"
    };
    (PoseArray) => {
        "geometry_msgs/PoseArray"
    };
    (Wrench) => {
        "geometry_msgs/Wrench"
    };
    (WrenchStamped) => {
        "geometry_msgs/WrenchStamped"
    };
    (JointState) => {
        "sensor_msgs/JointState"
    };
    (PointField) => {
        "sensor_msgs/PointField"
    };
    (PointCloud2) => {
        "sensor_msgs/PointCloud2"
    };
    (CompressedImage) => {
        "sensor_msgs/CompressedImage"
    };
    (TFMessage) => {
        "tf2_msgs/TFMessage"
    };
    (UVCoordinate) => {
        "visualization_msgs/UVCoordinate"
    };
    (MeshFile) => {
        "visualization_msgs/MeshFile"
    };
    (Marker) => {
        "visualization_msgs/Marker"
    };
    (MarkerArray) => {
        "visualization_msgs/MarkerArray"
    };
    (Cue) => {
        "graspcue_msgs/Cue"
    };
    (Cost) => {
        "graspcue_msgs/Cost"
    };
    (GraspCandidate) => {
        "graspcue_msgs/GraspCandidate"
    };
    (GraspRanking) => {
        "graspcue_msgs/GraspRanking"
    };
    (OperatorIntent) => {
        "graspcue_msgs/OperatorIntent"
    };
    (TrialEvent) => {
        "graspcue_msgs/TrialEvent"
    };
}
pub(crate) use msg_short_name;

/// The full definition of `$main` with the sections of `$dep`s (all transitive dependencies,
/// each once), as a `&'static str` literal.
macro_rules! full_definition {
    ($main:ident $(; $($dep:ident),* $(,)?)?) => {
        concat!(
            $crate::schema::msg_text!($main)
            $($(,
                "================================================================================\nMSG: ",
                $crate::schema::msg_short_name!($dep),
                "\n",
                $crate::schema::msg_text!($dep)
            )*)?
        )
    };
}
pub(crate) use full_definition;

/// How a field's type repeats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ArrayKind {
    /// A single value.
    Single,
    /// `T[N]`.
    Fixed(usize),
    /// `T[]`.
    Unbounded,
    /// `T[<=N]`.
    Bounded(usize),
}

/// One field of a parsed `.msg` section.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldSpec {
    /// Element type: a primitive (`float64`, `string`, ...) or `pkg/Type`.
    pub type_name: String,
    /// Array kind.
    pub array: ArrayKind,
    /// Field name.
    pub name: String,
}

/// One constant of a parsed `.msg` section.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstantSpec {
    /// Primitive type.
    pub type_name: String,
    /// Constant name.
    pub name: String,
    /// Value text.
    pub value: String,
}

/// One section (a message type) of a full definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgSpec {
    /// `pkg/Type` (for the top section, the schema name with `/msg/` removed).
    pub name: String,
    /// Fields in order.
    pub fields: Vec<FieldSpec>,
    /// Constants in order.
    pub constants: Vec<ConstantSpec>,
}

/// The primitive type names of ros2msg.
pub const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// `pkg/msg/Type` → `pkg/Type`.
pub fn short_name(schema_name: &str) -> String {
    let parts: Vec<&str> = schema_name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => schema_name.to_owned(),
    }
}

/// Splits a full ros2msg definition into its sections and parses each. `schema_name` names the
/// first section. Relative field types (`Point`) are qualified with the section's package;
/// `Header` alone means `std_msgs/Header` as in ROS.
pub fn parse_definition(schema_name: &str, text: &str) -> Result<Vec<MsgSpec>, String> {
    let mut sections = Vec::new();
    let mut current_name = short_name(schema_name);
    let mut current: Vec<&str> = Vec::new();
    let mut first = true;
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i <= lines.len() {
        let line = lines.get(i).copied();
        let is_sep = line.is_some_and(|l| {
            let t = l.trim();
            t.len() >= 3 && t.bytes().all(|b| b == b'=')
        });
        if line.is_none() || is_sep {
            if !(first && current.is_empty() && line.is_none()) {
                sections.push(parse_section(&current_name, &current)?);
            }
            first = false;
            current.clear();
            if line.is_none() {
                break;
            }
            // The next non-empty line must be `MSG: pkg/Type`.
            i += 1;
            while lines.get(i).is_some_and(|l| l.trim().is_empty()) {
                i += 1;
            }
            match lines.get(i).map(|l| l.trim()) {
                Some(l) if l.starts_with("MSG:") => {
                    current_name = l["MSG:".len()..].trim().to_owned();
                }
                other => {
                    return Err(format!(
                        "line {}: expected `MSG: pkg/Type` after a separator, found {:?}",
                        i + 1,
                        other.unwrap_or("end of text")
                    ))
                }
            }
        } else if let Some(l) = line {
            current.push(l);
        }
        i += 1;
    }
    Ok(sections)
}

fn parse_section(name: &str, lines: &[&str]) -> Result<MsgSpec, String> {
    let pkg = name.split('/').next().unwrap_or("").to_owned();
    let mut spec = MsgSpec {
        name: name.to_owned(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    for raw in lines {
        let line = match raw.find('#') {
            // A `#` inside a string constant value is kept; good enough for our texts, which
            // have none.
            Some(p) if !raw[..p].contains('=') || !raw[..p].contains('"') => &raw[..p],
            _ => raw,
        };
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.splitn(2, char::is_whitespace);
        let ty = parts.next().unwrap_or("");
        let rest = parts.next().unwrap_or("").trim();
        if rest.is_empty() {
            return Err(format!("{name}: line {line:?} has a type but no name"));
        }
        if let Some(eq) = rest.find('=') {
            let cname = rest[..eq].trim();
            if !cname.is_empty()
                && cname
                    .chars()
                    .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
            {
                spec.constants.push(ConstantSpec {
                    type_name: ty.to_owned(),
                    name: cname.to_owned(),
                    value: rest[eq + 1..].trim().to_owned(),
                });
                continue;
            }
        }
        let fname = rest.split_whitespace().next().unwrap_or("").to_owned();
        let (base, array) = match ty.find('[') {
            None => (ty, ArrayKind::Single),
            Some(b) => {
                let inner = ty[b + 1..]
                    .strip_suffix(']')
                    .ok_or_else(|| format!("{name}: bad array type {ty:?}"))?;
                let kind = if inner.is_empty() {
                    ArrayKind::Unbounded
                } else if let Some(n) = inner.strip_prefix("<=") {
                    ArrayKind::Bounded(
                        n.parse()
                            .map_err(|_| format!("{name}: bad bound in {ty:?}"))?,
                    )
                } else {
                    ArrayKind::Fixed(
                        inner
                            .parse()
                            .map_err(|_| format!("{name}: bad size in {ty:?}"))?,
                    )
                };
                (&ty[..b], kind)
            }
        };
        let base = if PRIMITIVES.contains(&base) || base.starts_with("string<=") {
            base.to_owned()
        } else if base.contains('/') {
            let p: Vec<&str> = base.split('/').collect();
            match p.as_slice() {
                [pk, "msg", t] => format!("{pk}/{t}"),
                _ => base.to_owned(),
            }
        } else if base == "Header" {
            "std_msgs/Header".to_owned()
        } else {
            format!("{pkg}/{base}")
        };
        spec.fields.push(FieldSpec {
            type_name: base,
            array,
            name: fname,
        });
    }
    Ok(spec)
}
