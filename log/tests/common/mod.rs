//! Sample messages of every type, shared by the tests.
#![allow(dead_code)]

use graspcue_log::msgs::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn f(r: &mut ChaCha8Rng) -> f64 {
    r.random_range(-10.0..10.0)
}

fn f32v(r: &mut ChaCha8Rng) -> f32 {
    r.random_range(0.0f32..1.0)
}

pub fn header(r: &mut ChaCha8Rng, frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: r.random_range(0..100_000),
            nanosec: r.random_range(0..1_000_000_000),
        },
        frame_id: frame.to_owned(),
    }
}

pub fn point(r: &mut ChaCha8Rng) -> Point {
    Point::new(f(r), f(r), f(r))
}

pub fn vector3(r: &mut ChaCha8Rng) -> Vector3 {
    Vector3::new(f(r), f(r), f(r))
}

pub fn quaternion(r: &mut ChaCha8Rng) -> Quaternion {
    let (x, y, z, w) = (f(r), f(r), f(r), f(r));
    let n = (x * x + y * y + z * z + w * w).sqrt();
    Quaternion::new(x / n, y / n, z / n, w / n)
}

pub fn pose(r: &mut ChaCha8Rng) -> Pose {
    Pose {
        position: point(r),
        orientation: quaternion(r),
    }
}

pub fn color(r: &mut ChaCha8Rng) -> ColorRGBA {
    ColorRGBA {
        r: f32v(r),
        g: f32v(r),
        b: f32v(r),
        a: f32v(r),
    }
}

pub fn transform_stamped(r: &mut ChaCha8Rng, parent: &str, child: &str) -> TransformStamped {
    TransformStamped {
        header: header(r, parent),
        child_frame_id: child.to_owned(),
        transform: Transform {
            translation: vector3(r),
            rotation: quaternion(r),
        },
    }
}

pub fn joint_state(r: &mut ChaCha8Rng, n: usize) -> JointState {
    JointState {
        header: header(r, ""),
        name: (1..=n).map(|i| format!("panda_joint{i}")).collect(),
        position: (0..n).map(|_| f(r)).collect(),
        velocity: (0..n).map(|_| f(r)).collect(),
        effort: (0..n).map(|_| f(r)).collect(),
    }
}

pub fn cloud(r: &mut ChaCha8Rng, n: usize) -> PointCloud2 {
    let pts: Vec<[f32; 3]> = (0..n).map(|_| [f32v(r), f32v(r), f32v(r)]).collect();
    let nrm: Vec<[f32; 3]> = (0..n).map(|_| [f32v(r), f32v(r), f32v(r)]).collect();
    PointCloud2::from_points_normals(header(r, "camera"), &pts, &nrm).expect("same lengths")
}

pub fn marker(r: &mut ChaCha8Rng, id: i32) -> Marker {
    Marker {
        header: header(r, "world"),
        ns: "obstacles".into(),
        id,
        r#type: Marker::CUBE,
        action: Marker::ADD,
        pose: pose(r),
        scale: vector3(r),
        color: color(r),
        lifetime: Duration { sec: 0, nanosec: 5 },
        frame_locked: id % 2 == 0,
        points: (0..3).map(|_| point(r)).collect(),
        colors: (0..3).map(|_| color(r)).collect(),
        texture_resource: String::new(),
        texture: CompressedImage {
            header: header(r, "tex"),
            format: "png".into(),
            data: vec![1, 2, 3, 255],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "bar — ü".into(),
        mesh_resource: "package://x/y.stl".into(),
        mesh_file: MeshFile {
            filename: "y.stl".into(),
            data: vec![0; 7],
        },
        mesh_use_embedded_materials: true,
    }
}

pub fn candidate(r: &mut ChaCha8Rng, index: u32) -> GraspCandidate {
    GraspCandidate {
        index,
        object: "h_object".into(),
        pose_base: pose(r),
        pose_object: pose(r),
        pre_grasp: pose(r),
        contacts: [point(r), point(r)],
        normals: [vector3(r), vector3(r)],
        opening_m: r.random_range(0.0..0.08),
        contact_moments: [f(r), f(r)],
        score_r: f(r),
        score_r_prime: f(r),
        cost_h: f(r),
        grasp_class: [
            GraspCandidate::CLASS_DESIRED,
            GraspCandidate::CLASS_UNDESIRED,
            GraspCandidate::CLASS_UNKNOWN,
        ][index as usize % 3],
        collides: index % 2 == 1,
        reachable: index % 3 != 1,
        selected: index == 0,
    }
}

pub fn cue(r: &mut ChaCha8Rng) -> Cue {
    Cue {
        header: header(r, "panda_link0"),
        policy: "P7".into(),
        cue_raw: std::array::from_fn(|_| f(r)),
        cue_shaped: std::array::from_fn(|_| f(r)),
        informative_torques_nm: std::array::from_fn(|_| f(r)),
        zone: Cue::ZONE_TRANSITION,
        f: 0.5,
        alpha: f(r),
        d_e_m: 0.25,
        d_u_m: f(r).abs(),
        target_grasp: -1,
        q_desired_rad: (0..7).map(|_| f(r)).collect(),
        saturation: 0.75,
    }
}

/// One or more samples of every message type, with edge cases (empty strings and sequences,
/// extreme integers, a u8 or bool followed by a f64).
pub fn samples(seed: u64) -> Vec<Decoded> {
    let r = &mut rng(seed);
    let mut v: Vec<Decoded> = vec![
        Time {
            sec: i32::MIN,
            nanosec: 999_999_999,
        }
        .into(),
        Duration {
            sec: -5,
            nanosec: 1,
        }
        .into(),
        header(r, "world").into(),
        Header::default().into(),
        color(r).into(),
        StringMsg {
            data: "<robot name=\"panda\"/>\n".into(),
        }
        .into(),
        StringMsg::default().into(),
        MultiArrayDimension {
            label: "x".into(),
            size: 3,
            stride: 3,
        }
        .into(),
        MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "rows".into(),
                    size: 2,
                    stride: 6,
                },
                MultiArrayDimension {
                    label: "cols".into(),
                    size: 3,
                    stride: 3,
                },
            ],
            data_offset: 1,
        }
        .into(),
        Float64MultiArray::series("cost_h", vec![1.5, -2.25, 1e-300]).into(),
        Float64MultiArray::default().into(),
        vector3(r).into(),
        point(r).into(),
        quaternion(r).into(),
        pose(r).into(),
        Transform {
            translation: vector3(r),
            rotation: quaternion(r),
        }
        .into(),
        transform_stamped(r, "world", "panda_link0").into(),
        PoseArray {
            header: header(r, "panda_link0"),
            poses: (0..4).map(|_| pose(r)).collect(),
        }
        .into(),
        PoseArray::default().into(),
        Wrench {
            force: vector3(r),
            torque: vector3(r),
        }
        .into(),
        WrenchStamped {
            header: header(r, "panda_hand"),
            wrench: Wrench {
                force: vector3(r),
                torque: vector3(r),
            },
        }
        .into(),
        joint_state(r, 7).into(),
        joint_state(r, 0).into(),
        PointField {
            name: "x".into(),
            offset: 0,
            datatype: PointField::FLOAT32,
            count: 1,
        }
        .into(),
        cloud(r, 5).into(),
        CompressedImage {
            header: header(r, "cam"),
            format: "jpeg".into(),
            data: vec![0xff, 0xd8],
        }
        .into(),
        TFMessage {
            transforms: vec![
                transform_stamped(r, "world", "a"),
                transform_stamped(r, "a", "b"),
            ],
        }
        .into(),
        UVCoordinate { u: 0.5, v: 1.0 }.into(),
        MeshFile {
            filename: "m.obj".into(),
            data: b"v 0 0 0\n".to_vec(),
        }
        .into(),
        marker(r, 1).into(),
        Marker::default().into(),
        MarkerArray {
            markers: vec![marker(r, 2), marker(r, 3)],
        }
        .into(),
        cue(r).into(),
        Cost {
            header: header(r, "world"),
            cost_h: 12.5,
            gradient_object: std::array::from_fn(|_| f(r)),
            gradient_base: std::array::from_fn(|_| f(r)),
            nearest_distances_m: vec![0.1, 0.0, 3.0],
            grasp_index: 7,
        }
        .into(),
        candidate(r, 0).into(),
        GraspRanking {
            header: header(r, "panda_link0"),
            candidates: (0..3).map(|i| candidate(r, i)).collect(),
            raw_candidate_count: 122_604,
        }
        .into(),
        OperatorIntent {
            header: header(r, "panda_link0"),
            target_index: 2,
            phase: "reach".into(),
            hand_reference: pose(r),
            retarget_count: 1,
        }
        .into(),
        TrialEvent {
            header: header(r, ""),
            kind: TrialEvent::KIND_GRASP.into(),
            detail: "candidate 2".into(),
            value: 3.25,
        }
        .into(),
    ];
    // Extreme values.
    v.push(
        Cost {
            header: Header {
                stamp: Time {
                    sec: i32::MAX,
                    nanosec: 0,
                },
                frame_id: "ü".into(),
            },
            cost_h: f64::MAX,
            gradient_object: [f64::MIN_POSITIVE, -0.0, 0.0, 1e308, -1e-308, 5e-324],
            gradient_base: [0.0; 6],
            nearest_distances_m: vec![],
            grasp_index: i32::MIN,
        }
        .into(),
    );
    v.push(
        GraspRanking {
            header: Header::default(),
            candidates: vec![],
            raw_candidate_count: u64::MAX,
        }
        .into(),
    );
    v
}

/// A topic for a sample: the table's topic when the type has one, else `/test/<type>`.
pub fn topic_for(d: &Decoded) -> String {
    match graspcue_log::topics::TOPICS
        .iter()
        .find(|t| t.type_name == d.type_name() && !t.name.ends_with('/'))
    {
        Some(t) => t.name.to_owned(),
        None => format!("/test/{}", d.type_name().replace('/', "_")),
    }
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("graspcue-log-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Reads `bytes` with the `mcap` crate's strict readers (CRC validation on): every message and
/// the summary. Panics on any error.
pub fn strict_read(bytes: &[u8]) -> (Vec<mcap::Message<'static>>, mcap::Summary) {
    use mcap::read::Options;
    let stream = mcap::MessageStream::new_with_options(bytes, Options::ValidateChunkCrcs.into())
        .expect("strict reader: header");
    let msgs: Vec<_> = stream.map(|m| m.expect("strict reader: message")).collect();
    for r in mcap::read::LinearReader::new(bytes).expect("linear reader") {
        r.expect("strict reader: record");
    }
    let summary = mcap::Summary::read(bytes)
        .expect("strict reader: summary")
        .expect("a summary section");
    (msgs, summary)
}
