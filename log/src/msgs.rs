//! ROS 2 message types (Humble layouts) and the project's `graspcue_msgs`.
//!
//! Every type implements [`RosMessage`]: its schema name (`pkg/msg/Type`), its full ros2msg
//! definition ([`crate::schema`]), and CDR encode/decode ([`crate::cdr`]). Field names are the
//! ROS field names, so the text dump and other ROS tools show the same names. Types live in one
//! module per ROS package and are re-exported here; `std_msgs/msg/String` is [`StringMsg`] to
//! avoid shadowing Rust's `String`.
//!
//! [`Decoded`] is the sum of all types, selected by schema name when reading a log.

use crate::cdr::{CdrCodec, CdrError};
use crate::fields::{visit_field, FieldValue, Fields};
use crate::schema::full_definition;

/// A ROS 2 message type with its schema and CDR encoding.
pub trait RosMessage: CdrCodec + Fields + Clone + PartialEq + std::fmt::Debug {
    /// Schema name as written in MCAP, e.g. `geometry_msgs/msg/Pose`.
    const TYPE_NAME: &'static str;
    /// Full ros2msg definition, dependencies included (see [`crate::schema`]).
    const DEFINITION: &'static str;

    /// The complete CDR payload (encapsulation header included).
    fn encode(&self) -> Result<Vec<u8>, CdrError> {
        crate::cdr::encode(self)
    }

    /// [`RosMessage::encode`] into `buf` (cleared first; its capacity reused): the same bytes.
    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), CdrError> {
        crate::cdr::encode_into(self, buf)
    }

    /// Decodes a complete CDR payload (encapsulation header included).
    fn decode(payload: &[u8]) -> Result<Self, CdrError> {
        crate::cdr::decode(payload)
    }
}

macro_rules! ros_message {
    (
        $(#[$meta:meta])*
        pub struct $name:ident = $type_name:literal; deps [$($dep:ident),* $(,)?] {
            $( $(#[$fmeta:meta])* pub $field:ident : $fty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $fty, )*
        }

        impl $crate::cdr::CdrCodec for $name {
            fn write_cdr(&self, w: &mut $crate::cdr::CdrWriter) {
                $( w.field(stringify!($field), |w| self.$field.write_cdr(w)); )*
            }
            fn read_cdr(r: &mut $crate::cdr::CdrReader<'_>) -> Result<Self, $crate::cdr::CdrError> {
                Ok(Self {
                    $( $field: r.field(stringify!($field), <$fty as $crate::cdr::CdrCodec>::read_cdr)?, )*
                })
            }
        }

        impl $crate::fields::Fields for $name {
            fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, $crate::fields::FieldValue<'a>)) {
                $( visit_field(&self.$field, stringify!($field), path, f); )*
            }
        }

        impl RosMessage for $name {
            const TYPE_NAME: &'static str = $type_name;
            const DEFINITION: &'static str = full_definition!($name; $($dep),*);
        }
    };
}

/// `builtin_interfaces`.
pub mod builtin_interfaces {
    use super::*;

    ros_message! {
        /// `builtin_interfaces/msg/Time`: seconds and nanoseconds. In graspcue logs this is sim
        /// time, never the wall clock.
        #[derive(Default, Copy, Eq, PartialOrd, Ord, Hash)]
        pub struct Time = "builtin_interfaces/msg/Time"; deps [] {
            /// Seconds.
            pub sec: i32,
            /// Nanoseconds, 0 ... 999 999 999.
            pub nanosec: u32,
        }
    }

    impl Time {
        /// Time from nanoseconds (saturating at `i32::MAX` seconds).
        pub fn from_nanos(nanos: u64) -> Self {
            let sec = nanos / 1_000_000_000;
            Time {
                sec: i32::try_from(sec).unwrap_or(i32::MAX),
                nanosec: (nanos % 1_000_000_000) as u32,
            }
        }
        /// Nanoseconds (negative for times before zero).
        pub fn nanos(&self) -> i64 {
            i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
        }
        /// Seconds as `f64`.
        pub fn as_secs_f64(&self) -> f64 {
            f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
        }
    }

    ros_message! {
        /// `builtin_interfaces/msg/Duration`.
        #[derive(Default, Copy, Eq, PartialOrd, Ord, Hash)]
        pub struct Duration = "builtin_interfaces/msg/Duration"; deps [] {
            /// Seconds.
            pub sec: i32,
            /// Nanoseconds, 0 ... 999 999 999.
            pub nanosec: u32,
        }
    }
}

/// `std_msgs`.
pub mod std_msgs {
    use super::builtin_interfaces::Time;
    use super::*;

    ros_message! {
        /// `std_msgs/msg/Header`.
        #[derive(Default)]
        pub struct Header = "std_msgs/msg/Header"; deps [Time] {
            /// Sim time of the data.
            pub stamp: Time,
            /// Frame of the data (e.g. `world`, `panda_link0`).
            pub frame_id: String,
        }
    }

    impl Header {
        /// A header at `stamp_nanos` sim time in `frame_id`.
        pub fn new(stamp_nanos: u64, frame_id: impl Into<String>) -> Self {
            Header {
                stamp: Time::from_nanos(stamp_nanos),
                frame_id: frame_id.into(),
            }
        }
    }

    ros_message! {
        /// `std_msgs/msg/ColorRGBA`, components 0 ... 1.
        #[derive(Default, Copy)]
        pub struct ColorRGBA = "std_msgs/msg/ColorRGBA"; deps [] {
            /// Red.
            pub r: f32,
            /// Green.
            pub g: f32,
            /// Blue.
            pub b: f32,
            /// Alpha.
            pub a: f32,
        }
    }

    ros_message! {
        /// `std_msgs/msg/String` (named `StringMsg` in Rust).
        #[derive(Default)]
        pub struct StringMsg = "std_msgs/msg/String"; deps [] {
            /// The text.
            pub data: String,
        }
    }

    ros_message! {
        /// `std_msgs/msg/MultiArrayDimension`.
        #[derive(Default)]
        pub struct MultiArrayDimension = "std_msgs/msg/MultiArrayDimension"; deps [] {
            /// Label of the dimension.
            pub label: String,
            /// Number of elements.
            pub size: u32,
            /// Stride.
            pub stride: u32,
        }
    }

    ros_message! {
        /// `std_msgs/msg/MultiArrayLayout`.
        #[derive(Default)]
        pub struct MultiArrayLayout = "std_msgs/msg/MultiArrayLayout"; deps [MultiArrayDimension] {
            /// Dimensions.
            pub dim: Vec<MultiArrayDimension>,
            /// Padding elements at the front of `data`.
            pub data_offset: u32,
        }
    }

    ros_message! {
        /// `std_msgs/msg/Float64MultiArray`: the scalar series of `/series/*`.
        #[derive(Default)]
        pub struct Float64MultiArray = "std_msgs/msg/Float64MultiArray"; deps [MultiArrayLayout, MultiArrayDimension] {
            /// Layout.
            pub layout: MultiArrayLayout,
            /// Values.
            pub data: Vec<f64>,
        }
    }

    impl Float64MultiArray {
        /// A one-dimensional array labelled `label` holding `values`.
        pub fn series(label: impl Into<String>, values: Vec<f64>) -> Self {
            let n = u32::try_from(values.len()).unwrap_or(u32::MAX);
            Float64MultiArray {
                layout: MultiArrayLayout {
                    dim: vec![MultiArrayDimension {
                        label: label.into(),
                        size: n,
                        stride: n,
                    }],
                    data_offset: 0,
                },
                data: values,
            }
        }
    }
}

/// `geometry_msgs`.
pub mod geometry_msgs {
    use super::std_msgs::Header;
    use super::*;

    ros_message! {
        /// `geometry_msgs/msg/Vector3`.
        #[derive(Default, Copy)]
        pub struct Vector3 = "geometry_msgs/msg/Vector3"; deps [] {
            /// x.
            pub x: f64,
            /// y.
            pub y: f64,
            /// z.
            pub z: f64,
        }
    }

    impl Vector3 {
        /// From components.
        pub const fn new(x: f64, y: f64, z: f64) -> Self {
            Vector3 { x, y, z }
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/Point`, m.
        #[derive(Default, Copy)]
        pub struct Point = "geometry_msgs/msg/Point"; deps [] {
            /// x, m.
            pub x: f64,
            /// y, m.
            pub y: f64,
            /// z, m.
            pub z: f64,
        }
    }

    impl Point {
        /// From coordinates.
        pub const fn new(x: f64, y: f64, z: f64) -> Self {
            Point { x, y, z }
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/Quaternion` (x, y, z, w); the default is the identity.
        #[derive(Copy)]
        pub struct Quaternion = "geometry_msgs/msg/Quaternion"; deps [] {
            /// x.
            pub x: f64,
            /// y.
            pub y: f64,
            /// z.
            pub z: f64,
            /// w.
            pub w: f64,
        }
    }

    impl Default for Quaternion {
        fn default() -> Self {
            Quaternion::IDENTITY
        }
    }

    impl Quaternion {
        /// The identity rotation.
        pub const IDENTITY: Quaternion = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        };
        /// From components (x, y, z, w).
        pub const fn new(x: f64, y: f64, z: f64, w: f64) -> Self {
            Quaternion { x, y, z, w }
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/Pose`.
        #[derive(Default, Copy)]
        pub struct Pose = "geometry_msgs/msg/Pose"; deps [Point, Quaternion] {
            /// Position, m.
            pub position: Point,
            /// Orientation.
            pub orientation: Quaternion,
        }
    }

    /// The one conversion between a logged pose and an isometry.
    impl Pose {
        /// The message of an isometry (its unit quaternion as `x y z w`).
        pub fn from_isometry(p: &nalgebra::Isometry3<f64>) -> Pose {
            let q = p.rotation.quaternion();
            Pose {
                position: Point {
                    x: p.translation.x,
                    y: p.translation.y,
                    z: p.translation.z,
                },
                orientation: Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                },
            }
        }

        fn quaternion(&self) -> nalgebra::Quaternion<f64> {
            let o = &self.orientation;
            nalgebra::Quaternion::new(o.w, o.x, o.y, o.z)
        }

        fn translation(&self) -> nalgebra::Translation3<f64> {
            nalgebra::Translation3::new(self.position.x, self.position.y, self.position.z)
        }

        /// The pose as an isometry, its quaternion normalised (another recorder's, or one
        /// rounded on the way); a zero quaternion is the identity rotation.
        pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
            let q = self.quaternion();
            let rotation = if q.norm() > 1e-9 {
                nalgebra::UnitQuaternion::from_quaternion(q)
            } else {
                nalgebra::UnitQuaternion::identity()
            };
            nalgebra::Isometry3::from_parts(self.translation(), rotation)
        }

        /// The pose as the recorder held it: its quaternion taken as written (graspcue's
        /// own logs store a unit quaternion exactly), so values recomputed from it are
        /// bit-identical to the recorder's.
        pub fn to_isometry_exact(&self) -> nalgebra::Isometry3<f64> {
            nalgebra::Isometry3::from_parts(
                self.translation(),
                nalgebra::UnitQuaternion::new_unchecked(self.quaternion()),
            )
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/Transform`.
        #[derive(Default, Copy)]
        pub struct Transform = "geometry_msgs/msg/Transform"; deps [Vector3, Quaternion] {
            /// Translation, m.
            pub translation: Vector3,
            /// Rotation.
            pub rotation: Quaternion,
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/TransformStamped`: `header.frame_id` is the parent frame.
        #[derive(Default)]
        pub struct TransformStamped = "geometry_msgs/msg/TransformStamped"; deps [Header, Time, Transform, Vector3, Quaternion] {
            /// Stamp and parent frame.
            pub header: Header,
            /// Child frame.
            pub child_frame_id: String,
            /// Pose of the child in the parent.
            pub transform: Transform,
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/PoseArray`.
        #[derive(Default)]
        pub struct PoseArray = "geometry_msgs/msg/PoseArray"; deps [Header, Time, Pose, Point, Quaternion] {
            /// Stamp and frame.
            pub header: Header,
            /// Poses.
            pub poses: Vec<Pose>,
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/Wrench`.
        #[derive(Default, Copy)]
        pub struct Wrench = "geometry_msgs/msg/Wrench"; deps [Vector3] {
            /// Force, N.
            pub force: Vector3,
            /// Torque, N m.
            pub torque: Vector3,
        }
    }

    ros_message! {
        /// `geometry_msgs/msg/WrenchStamped`.
        #[derive(Default)]
        pub struct WrenchStamped = "geometry_msgs/msg/WrenchStamped"; deps [Header, Time, Wrench, Vector3] {
            /// Stamp and frame.
            pub header: Header,
            /// The wrench.
            pub wrench: Wrench,
        }
    }
}

/// `sensor_msgs`.
pub mod sensor_msgs {
    use super::std_msgs::Header;
    use super::*;
    use crate::error::LogError;

    ros_message! {
        /// `sensor_msgs/msg/JointState`. On `/master/joint_states` the `effort` field carries the
        /// informative torques, N m.
        #[derive(Default)]
        pub struct JointState = "sensor_msgs/msg/JointState"; deps [Header, Time] {
            /// Stamp and frame.
            pub header: Header,
            /// Joint names.
            pub name: Vec<String>,
            /// Positions, rad (or m for prismatic joints).
            pub position: Vec<f64>,
            /// Velocities, rad/s.
            pub velocity: Vec<f64>,
            /// Efforts, N m.
            pub effort: Vec<f64>,
        }
    }

    ros_message! {
        /// `sensor_msgs/msg/PointField`.
        #[derive(Default)]
        pub struct PointField = "sensor_msgs/msg/PointField"; deps [] {
            /// Field name, e.g. `x`, `normal_x`.
            pub name: String,
            /// Byte offset in the point.
            pub offset: u32,
            /// One of the datatype constants.
            pub datatype: u8,
            /// Number of elements.
            pub count: u32,
        }
    }

    impl PointField {
        /// `int8`.
        pub const INT8: u8 = 1;
        /// `uint8`.
        pub const UINT8: u8 = 2;
        /// `int16`.
        pub const INT16: u8 = 3;
        /// `uint16`.
        pub const UINT16: u8 = 4;
        /// `int32`.
        pub const INT32: u8 = 5;
        /// `uint32`.
        pub const UINT32: u8 = 6;
        /// `float32`.
        pub const FLOAT32: u8 = 7;
        /// `float64`.
        pub const FLOAT64: u8 = 8;
    }

    ros_message! {
        /// `sensor_msgs/msg/PointCloud2`.
        #[derive(Default)]
        pub struct PointCloud2 = "sensor_msgs/msg/PointCloud2"; deps [Header, Time, PointField] {
            /// Stamp and frame.
            pub header: Header,
            /// Rows (1 for an unordered cloud).
            pub height: u32,
            /// Points per row.
            pub width: u32,
            /// Point layout.
            pub fields: Vec<PointField>,
            /// Byte order of `data`.
            pub is_bigendian: bool,
            /// Bytes per point.
            pub point_step: u32,
            /// Bytes per row.
            pub row_step: u32,
            /// Point data.
            pub data: Vec<u8>,
            /// Whether every point is finite.
            pub is_dense: bool,
        }
    }

    /// Positions and normals of a cloud, as returned by [`PointCloud2::points_normals`].
    pub type PointsNormals = (Vec<[f32; 3]>, Vec<[f32; 3]>);

    /// The field names of [`PointCloud2::from_points_normals`], in order, all `float32`.
    pub const XYZ_NORMAL_FIELDS: [&str; 6] = ["x", "y", "z", "normal_x", "normal_y", "normal_z"];

    impl PointCloud2 {
        /// An unordered cloud (height 1) of `float32` fields `x, y, z, normal_x, normal_y,
        /// normal_z`, 24 bytes per point, little endian. `is_dense` is true when every value is
        /// finite. Positions and normals must have the same length.
        pub fn from_points_normals(
            header: Header,
            points: &[[f32; 3]],
            normals: &[[f32; 3]],
        ) -> crate::error::Result<Self> {
            if points.len() != normals.len() {
                return Err(LogError::InvalidInput {
                    what: "sensor_msgs/msg/PointCloud2 from points and normals".into(),
                    problem: format!("{} points but {} normals", points.len(), normals.len()),
                });
            }
            let too_big = || LogError::InvalidInput {
                what: "sensor_msgs/msg/PointCloud2 from points and normals".into(),
                problem: format!("{} points do not fit a u32 row", points.len()),
            };
            let width = u32::try_from(points.len()).map_err(|_| too_big())?;
            let row_step = width.checked_mul(24).ok_or_else(too_big)?;
            let mut data = Vec::with_capacity(points.len() * 24);
            let mut dense = true;
            for (p, n) in points.iter().zip(normals) {
                for v in p.iter().chain(n) {
                    dense &= v.is_finite();
                    data.extend_from_slice(&v.to_le_bytes());
                }
            }
            Ok(PointCloud2 {
                header,
                height: 1,
                width,
                fields: XYZ_NORMAL_FIELDS
                    .iter()
                    .zip(0u32..)
                    .map(|(name, i)| PointField {
                        name: (*name).to_owned(),
                        offset: 4 * i,
                        datatype: PointField::FLOAT32,
                        count: 1,
                    })
                    .collect(),
                is_bigendian: false,
                point_step: 24,
                row_step,
                data,
                is_dense: dense,
            })
        }

        /// Reads the `float32` fields `x, y, z, normal_x, normal_y, normal_z` of every point,
        /// whatever their offsets and point step (as long as they are `float32`, count 1).
        pub fn points_normals(&self) -> crate::error::Result<PointsNormals> {
            let bad = |problem: String| LogError::InvalidInput {
                what: "sensor_msgs/msg/PointCloud2".into(),
                problem,
            };
            let mut offsets = [0usize; 6];
            for (k, name) in XYZ_NORMAL_FIELDS.iter().enumerate() {
                let f = self
                    .fields
                    .iter()
                    .find(|f| f.name == *name)
                    .ok_or_else(|| bad(format!("no field {name}")))?;
                if f.datatype != PointField::FLOAT32 || f.count != 1 {
                    return Err(bad(format!(
                        "field {name} has datatype {} count {}, expected FLOAT32 (7) count 1",
                        f.datatype, f.count
                    )));
                }
                offsets[k] = f.offset as usize;
            }
            let step = self.point_step as usize;
            let n = (self.width as usize).saturating_mul(self.height as usize);
            let row_step = self.row_step as usize;
            if offsets.iter().any(|&o| o + 4 > step) {
                return Err(bad(format!("a field lies beyond the point step {step}")));
            }
            let mut points = Vec::with_capacity(n.min(1 << 20));
            let mut normals = Vec::with_capacity(n.min(1 << 20));
            let width = self.width as usize;
            for row in 0..self.height as usize {
                for col in 0..width {
                    let base = row
                        .checked_mul(row_step)
                        .and_then(|r| r.checked_add(col.checked_mul(step)?))
                        .ok_or_else(|| bad("point offset overflows".into()))?;
                    let get = |k: usize| -> crate::error::Result<f32> {
                        let at = base + offsets[k];
                        let b = self.data.get(at..at + 4).ok_or_else(|| {
                            bad(format!(
                                "data of {} bytes ends inside point ({row}, {col})",
                                self.data.len()
                            ))
                        })?;
                        let a = [b[0], b[1], b[2], b[3]];
                        Ok(if self.is_bigendian {
                            f32::from_be_bytes(a)
                        } else {
                            f32::from_le_bytes(a)
                        })
                    };
                    points.push([get(0)?, get(1)?, get(2)?]);
                    normals.push([get(3)?, get(4)?, get(5)?]);
                }
            }
            Ok((points, normals))
        }
    }

    ros_message! {
        /// `sensor_msgs/msg/CompressedImage` (a dependency of `Marker`).
        #[derive(Default)]
        pub struct CompressedImage = "sensor_msgs/msg/CompressedImage"; deps [Header, Time] {
            /// Stamp and frame.
            pub header: Header,
            /// `jpeg`, `png`, ...
            pub format: String,
            /// Compressed image bytes.
            pub data: Vec<u8>,
        }
    }
}

/// `tf2_msgs`.
pub mod tf2_msgs {
    use super::geometry_msgs::TransformStamped;
    use super::*;

    ros_message! {
        /// `tf2_msgs/msg/TFMessage` (`/tf`, `/tf_static`).
        #[derive(Default)]
        pub struct TFMessage = "tf2_msgs/msg/TFMessage"; deps [TransformStamped, Header, Time, Transform, Vector3, Quaternion] {
            /// Transforms.
            pub transforms: Vec<TransformStamped>,
        }
    }
}

/// `visualization_msgs` (Humble).
pub mod visualization_msgs {
    use super::builtin_interfaces::Duration;
    use super::geometry_msgs::{Point, Pose, Vector3};
    use super::sensor_msgs::CompressedImage;
    use super::std_msgs::{ColorRGBA, Header};
    use super::*;

    ros_message! {
        /// `visualization_msgs/msg/UVCoordinate`.
        #[derive(Default, Copy)]
        pub struct UVCoordinate = "visualization_msgs/msg/UVCoordinate"; deps [] {
            /// u, 0 ... 1.
            pub u: f32,
            /// v, 0 ... 1.
            pub v: f32,
        }
    }

    ros_message! {
        /// `visualization_msgs/msg/MeshFile`.
        #[derive(Default)]
        pub struct MeshFile = "visualization_msgs/msg/MeshFile"; deps [] {
            /// File name (the extension gives the format).
            pub filename: String,
            /// File bytes.
            pub data: Vec<u8>,
        }
    }

    ros_message! {
        /// `visualization_msgs/msg/Marker`, Humble layout (with texture and embedded-mesh fields).
        #[derive(Default)]
        pub struct Marker = "visualization_msgs/msg/Marker"; deps [Header, Time, Pose, Point, Quaternion, Vector3, ColorRGBA, Duration, CompressedImage, UVCoordinate, MeshFile] {
            /// Stamp and frame.
            pub header: Header,
            /// Namespace.
            pub ns: String,
            /// Id within the namespace.
            pub id: i32,
            /// Shape, one of the type constants.
            pub r#type: i32,
            /// Action, one of the action constants.
            pub action: i32,
            /// Pose in `header.frame_id`.
            pub pose: Pose,
            /// Scale, m.
            pub scale: Vector3,
            /// Colour.
            pub color: ColorRGBA,
            /// Lifetime, zero for forever.
            pub lifetime: Duration,
            /// Whether the marker is re-transformed every frame.
            pub frame_locked: bool,
            /// Points (POINTS, LINE_STRIP, LINE_LIST, TRIANGLE_LIST, ...), m.
            pub points: Vec<Point>,
            /// Per-point colours (empty or one per point).
            pub colors: Vec<ColorRGBA>,
            /// Texture URI.
            pub texture_resource: String,
            /// Embedded texture.
            pub texture: CompressedImage,
            /// Texture coordinates per vertex.
            pub uv_coordinates: Vec<UVCoordinate>,
            /// Text (TEXT_VIEW_FACING).
            pub text: String,
            /// Mesh URI (MESH_RESOURCE).
            pub mesh_resource: String,
            /// Embedded mesh.
            pub mesh_file: MeshFile,
            /// Whether to use the mesh's own materials.
            pub mesh_use_embedded_materials: bool,
        }
    }

    impl Marker {
        /// Arrow.
        pub const ARROW: i32 = 0;
        /// Cube.
        pub const CUBE: i32 = 1;
        /// Sphere.
        pub const SPHERE: i32 = 2;
        /// Cylinder.
        pub const CYLINDER: i32 = 3;
        /// Line strip.
        pub const LINE_STRIP: i32 = 4;
        /// Line list.
        pub const LINE_LIST: i32 = 5;
        /// Cube list.
        pub const CUBE_LIST: i32 = 6;
        /// Sphere list.
        pub const SPHERE_LIST: i32 = 7;
        /// Points.
        pub const POINTS: i32 = 8;
        /// Text facing the view.
        pub const TEXT_VIEW_FACING: i32 = 9;
        /// Mesh resource.
        pub const MESH_RESOURCE: i32 = 10;
        /// Triangle list.
        pub const TRIANGLE_LIST: i32 = 11;
        /// Add (or modify).
        pub const ADD: i32 = 0;
        /// Modify (same as add).
        pub const MODIFY: i32 = 0;
        /// Delete (ns, id).
        pub const DELETE: i32 = 2;
        /// Delete all.
        pub const DELETEALL: i32 = 3;
    }

    ros_message! {
        /// `visualization_msgs/msg/MarkerArray` (`/scene/markers`).
        #[derive(Default)]
        pub struct MarkerArray = "visualization_msgs/msg/MarkerArray"; deps [Marker, Header, Time, Pose, Point, Quaternion, Vector3, ColorRGBA, Duration, CompressedImage, UVCoordinate, MeshFile] {
            /// Markers.
            pub markers: Vec<Marker>,
        }
    }
}

/// `graspcue_msgs`: the project's messages.
pub mod graspcue_msgs {
    use super::geometry_msgs::{Point, Pose, Vector3};
    use super::std_msgs::Header;
    use super::*;

    ros_message! {
        /// `graspcue_msgs/msg/Cue`: the haptic cue of one control tick.
        #[derive(Default)]
        pub struct Cue = "graspcue_msgs/msg/Cue"; deps [Header, Time] {
            /// Stamp and frame of the cue vectors (robot base).
            pub header: Header,
            /// Policy id, `P1` ... `P9`.
            pub policy: String,
            /// Cue before shaping: force N (x, y, z), torque N m (x, y, z).
            pub cue_raw: [f64; 6],
            /// The cue the master renders: after shaping (eq. 12 for P3–P6, zone scaling for
            /// P7) and saturation, same units.
            pub cue_shaped: [f64; 6],
            /// Informative joint torques the master renders, N m, joints 1–7.
            pub informative_torques_nm: [f64; 7],
            /// Zone of seed 000 eq. (11): one of the `ZONE_*` constants.
            pub zone: u8,
            /// Zone function `f(d_e)`, 0 ... 1.
            pub f: f64,
            /// Repulsion shaping `alpha(d_u)` of eq. (10).
            pub alpha: f64,
            /// P7: distance to the initial nearest desired grasp (eq. 11); P8/P9: to the
            /// target, m; -1 when there is none (a log holds no NaN or infinity).
            pub d_e_m: f64,
            /// Distance to the nearest undesired grasp, m; -1 when there is none.
            pub d_u_m: f64,
            /// Target grasp candidate index, -1 when none.
            pub target_grasp: i32,
            /// P7's `q_d` of eq. (9) this tick, rad (empty when none).
            pub q_desired_rad: Vec<f64>,
            /// The factor the cue was scaled by to stay within the master's limits.
            pub saturation: f64,
        }
    }

    impl Cue {
        /// `d_e > d_2`: no haptic force.
        pub const ZONE_OUTSIDE: u8 = 0;
        /// `d_1 < d_e < d_2`: transition.
        pub const ZONE_TRANSITION: u8 = 1;
        /// `d_e < d_1`: haptic-guided.
        pub const ZONE_GUIDED: u8 = 2;
        /// The policy has no zones.
        pub const ZONE_NOT_APPLICABLE: u8 = 255;
    }

    ros_message! {
        /// `graspcue_msgs/msg/Cost`: post-grasp collision cost of one candidate.
        #[derive(Default)]
        pub struct Cost = "graspcue_msgs/msg/Cost"; deps [Header, Time] {
            /// Stamp and frame.
            pub header: Header,
            /// `H`.
            pub cost_h: f64,
            /// `dH/d(c x_g)`, translation then small-angle rotation, object frame.
            pub gradient_object: [f64; 6],
            /// The gradient in the robot base frame.
            pub gradient_base: [f64; 6],
            /// Nearest distance to each obstacle, m.
            pub nearest_distances_m: Vec<f64>,
            /// Candidate index, -1 for the current hand pose.
            pub grasp_index: i32,
        }
    }

    ros_message! {
        /// `graspcue_msgs/msg/GraspCandidate`.
        #[derive(Default)]
        pub struct GraspCandidate = "graspcue_msgs/msg/GraspCandidate"; deps [Pose, Point, Quaternion, Vector3] {
            /// Index in the pool.
            pub index: u32,
            /// Object name.
            pub object: String,
            /// `r x_g`, base frame.
            pub pose_base: Pose,
            /// `c x_g`, object frame.
            pub pose_object: Pose,
            /// Pre-grasp pose, base frame.
            pub pre_grasp: Pose,
            /// Finger contacts, base frame, m.
            pub contacts: [Point; 2],
            /// Normals at the contacts, base frame.
            pub normals: [Vector3; 2],
            /// Gripper opening, m.
            pub opening_m: f64,
            /// The two fingers' contact moments `C_i` (seed 001 eq. (10), or the per-point
            /// value), in contact order: the factors of `R`.
            pub contact_moments: [f64; 2],
            /// LoCoMo score `R` (seed 001 eq. (11)).
            pub score_r: f64,
            /// Re-ranked score `R'`.
            pub score_r_prime: f64,
            /// Post-grasp cost `H`.
            pub cost_h: f64,
            /// One of the `CLASS_*` constants.
            pub grasp_class: u8,
            /// Whether its post-grasp motion collides.
            pub collides: bool,
            /// Whether its whole post-grasp path has IK solutions without branch jumps.
            pub reachable: bool,
            /// Whether it is the current target.
            pub selected: bool,
        }
    }

    impl GraspCandidate {
        /// The one conversion of a class to its code on the wire.
        pub fn class_code(class: graspcue_model::evaluate::GraspClass) -> u8 {
            use graspcue_model::evaluate::GraspClass;
            match class {
                GraspClass::Desired => Self::CLASS_DESIRED,
                GraspClass::Undesired => Self::CLASS_UNDESIRED,
                GraspClass::Unknown => Self::CLASS_UNKNOWN,
            }
        }

        /// This candidate's class (an unknown code is not classified).
        pub fn class(&self) -> graspcue_model::evaluate::GraspClass {
            use graspcue_model::evaluate::GraspClass;
            match self.grasp_class {
                Self::CLASS_DESIRED => GraspClass::Desired,
                Self::CLASS_UNDESIRED => GraspClass::Undesired,
                _ => GraspClass::Unknown,
            }
        }

        /// `H` below the median.
        pub const CLASS_DESIRED: u8 = 0;
        /// `H` at or above the median.
        pub const CLASS_UNDESIRED: u8 = 1;
        /// Not classified.
        pub const CLASS_UNKNOWN: u8 = 255;
    }

    ros_message! {
        /// `graspcue_msgs/msg/GraspRanking`: the ranked pool.
        #[derive(Default)]
        pub struct GraspRanking = "graspcue_msgs/msg/GraspRanking"; deps [Header, Time, GraspCandidate, Pose, Point, Quaternion, Vector3] {
            /// Stamp and frame.
            pub header: Header,
            /// Candidates.
            pub candidates: Vec<GraspCandidate>,
            /// Raw LoCoMo candidate count.
            pub raw_candidate_count: u64,
        }
    }

    ros_message! {
        /// `graspcue_msgs/msg/OperatorIntent`.
        #[derive(Default)]
        pub struct OperatorIntent = "graspcue_msgs/msg/OperatorIntent"; deps [Header, Time, Pose, Point, Quaternion] {
            /// Stamp and frame.
            pub header: Header,
            /// Target candidate, -1 when none.
            pub target_index: i32,
            /// `reach`, `approach`, `grasp`, `post_grasp`, `done`.
            pub phase: String,
            /// Hand reference pose, base frame.
            pub hand_reference: Pose,
            /// Number of re-targetings so far.
            pub retarget_count: u32,
        }
    }

    ros_message! {
        /// `graspcue_msgs/msg/TrialEvent`.
        #[derive(Default)]
        pub struct TrialEvent = "graspcue_msgs/msg/TrialEvent"; deps [Header, Time] {
            /// Stamp.
            pub header: Header,
            /// One of the `KIND_*` constants.
            pub kind: String,
            /// Free text.
            pub detail: String,
            /// A value that goes with the event, else 0.
            pub value: f64,
        }
    }

    impl TrialEvent {
        /// The trial started.
        pub const KIND_START: &'static str = "start";
        /// The operator changed target.
        pub const KIND_RETARGET: &'static str = "retarget";
        /// The gripper closed on a candidate.
        pub const KIND_GRASP: &'static str = "grasp";
        /// The post-grasp motion collided.
        pub const KIND_COLLISION: &'static str = "collision";
        /// The post-grasp path was not reachable.
        pub const KIND_IK_FAILURE: &'static str = "ik_failure";
        /// The trial ran out of time.
        pub const KIND_TIMEOUT: &'static str = "timeout";
        /// The trial succeeded.
        pub const KIND_SUCCESS: &'static str = "success";
        /// The trial ended.
        pub const KIND_END: &'static str = "end";
    }
}

pub use builtin_interfaces::{Duration, Time};
pub use geometry_msgs::{
    Point, Pose, PoseArray, Quaternion, Transform, TransformStamped, Vector3, Wrench, WrenchStamped,
};
pub use graspcue_msgs::{Cost, Cue, GraspCandidate, GraspRanking, OperatorIntent, TrialEvent};
pub use sensor_msgs::{CompressedImage, JointState, PointCloud2, PointField};
pub use std_msgs::{
    ColorRGBA, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, StringMsg,
};
pub use tf2_msgs::TFMessage;
pub use visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};

macro_rules! decoded {
    ($($t:ident),* $(,)?) => {
        /// A decoded message of any type this crate knows, selected by schema name.
        #[derive(Debug, Clone, PartialEq)]
        #[allow(missing_docs)]
        pub enum Decoded {
            $($t($t),)*
        }

        /// Schema names of every type of [`Decoded`], in declaration order.
        pub const ALL_TYPE_NAMES: &[&str] = &[$(<$t as RosMessage>::TYPE_NAME,)*];

        /// `(schema name, full definition)` of every type of [`Decoded`].
        pub const ALL_DEFINITIONS: &[(&str, &str)] = &[$((<$t as RosMessage>::TYPE_NAME, <$t as RosMessage>::DEFINITION),)*];

        impl Decoded {
            /// Decodes `payload` as the type whose schema name is `schema_name`. `None` when the
            /// schema name is not known; `Some(Err(..))` when the payload is not valid.
            pub fn decode(schema_name: &str, payload: &[u8]) -> Option<Result<Decoded, CdrError>> {
                match schema_name {
                    $(<$t as RosMessage>::TYPE_NAME => Some(<$t as RosMessage>::decode(payload).map(Decoded::$t)),)*
                    _ => None,
                }
            }

            /// Schema name of the value.
            pub fn type_name(&self) -> &'static str {
                match self {
                    $(Decoded::$t(_) => <$t as RosMessage>::TYPE_NAME,)*
                }
            }

            /// Full definition of the value's type.
            pub fn definition(&self) -> &'static str {
                match self {
                    $(Decoded::$t(_) => <$t as RosMessage>::DEFINITION,)*
                }
            }

            /// CDR payload of the value.
            pub fn encode(&self) -> Result<Vec<u8>, CdrError> {
                match self {
                    $(Decoded::$t(m) => m.encode(),)*
                }
            }
        }

        impl Fields for Decoded {
            fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
                match self {
                    $(Decoded::$t(m) => m.visit(path, f),)*
                }
            }
        }

        $(
            impl From<$t> for Decoded {
                fn from(m: $t) -> Self {
                    Decoded::$t(m)
                }
            }
        )*
    };
}

decoded!(
    Time,
    Duration,
    Header,
    ColorRGBA,
    StringMsg,
    MultiArrayDimension,
    MultiArrayLayout,
    Float64MultiArray,
    Vector3,
    Point,
    Quaternion,
    Pose,
    Transform,
    TransformStamped,
    PoseArray,
    Wrench,
    WrenchStamped,
    JointState,
    PointField,
    PointCloud2,
    CompressedImage,
    TFMessage,
    UVCoordinate,
    MeshFile,
    Marker,
    MarkerArray,
    Cue,
    Cost,
    GraspCandidate,
    GraspRanking,
    OperatorIntent,
    TrialEvent,
);

/// Looks up the full definition of a known schema name.
pub fn definition_of(schema_name: &str) -> Option<&'static str> {
    ALL_DEFINITIONS
        .iter()
        .find(|(n, _)| *n == schema_name)
        .map(|(_, d)| *d)
}
