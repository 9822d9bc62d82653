//! The `graspcue grasps` report (JSON, text) and its MCAP log: the scene as markers, the robot
//! and camera frames, the cloud, and the ranked candidates.
//!
//! JSON fields (stable):
//! - `scenario`, `raw_count` (the reference code's collision-free hypotheses), `pool_size`,
//!   `off_object` (pool candidates dropped: contacts not on one object), `cloud_points`,
//!   `generation_secs` (camera + LoCoMo + evaluation, wall clock);
//! - `candidates`, in rank order, each with `rank`, `object`, `pose_object` and `pose_base`
//!   (`{position, quaternion_xyzw}`; `pose_object` is `^c x_g` in the object's CoM frame),
//!   `pre_grasp` (base), `contacts` (two `{point, normal}`, base frame), `opening` (m),
//!   `locomo` (the two finger values), `score` (`R`, eq. (11)), `score_reranked` (`R'`,
//!   eq. (13), from the hand's pose at the start configuration), `hand_distance` (m),
//!   `selected` (the best `R'`), `H` (null without a
//!   post-grasp motion), `class` (`desired`, `undesired` or `unknown`), `collides` (null
//!   without a motion), `collision` (null or `{time_secs, link, obstacle, depth}`) and
//!   `reachable`.

use crate::msgs::{
    ColorRGBA, GraspCandidate as GraspCandidateMsg, GraspRanking, Header, Marker, MarkerArray,
    Point, PointCloud2, Pose, PoseArray, Quaternion, TFMessage, Transform, TransformStamped,
    Vector3 as Vector3Msg,
};
use graspcue_model::camera::DepthCamera;
use graspcue_model::evaluate::{CandidateEvaluation, GraspClass};
use graspcue_model::locomo::{GraspCandidate, PointCloud, Rerank};
use graspcue_model::panda::{fk, Data, JointVector, Model};
use graspcue_model::scene::{Part, Scene};
use nalgebra::{Isometry3, Point3, Vector3};
use serde_json::{json, Value};
use std::fmt::Write;

/// The base frame of every message.
pub const BASE_FRAME: &str = "panda_link0";

/// Everything the report shows.
pub struct GraspReport<'a> {
    pub scenario: &'a str,
    pub scene: &'a Scene,
    pub candidates: &'a [GraspCandidate],
    pub evaluations: &'a [Option<CandidateEvaluation>],
    pub classes: &'a [GraspClass],
    pub raw_count: usize,
    pub off_object: usize,
    /// Seed 001 eq. (13) from the hand's pose at planning time.
    pub reranked: &'a Rerank,
    pub cloud_points: usize,
    pub generation_secs: f64,
}

fn pose_json(p: &Isometry3<f64>) -> Value {
    let q = p.rotation.quaternion();
    json!({"position": [p.translation.x, p.translation.y, p.translation.z], "quaternion_xyzw": [q.i, q.j, q.k, q.w]})
}

impl GraspReport<'_> {
    /// The JSON report; `top` limits the candidates listed.
    pub fn to_json(&self, top: Option<usize>) -> Value {
        let n = top.unwrap_or(usize::MAX).min(self.candidates.len());
        let candidates: Vec<Value> = (0..n)
            .map(|i| {
                let c = &self.candidates[i];
                let eval = self.evaluations.get(i).and_then(|e| e.as_ref());
                let object = c.object.and_then(|o| self.scene.objects.get(o)).map(|o| o.name.clone());
                json!({
                    "rank": i,
                    "object": object,
                    "pose_object": c.object_from_grasp.as_ref().map(pose_json),
                    "pose_base": pose_json(&c.world_from_grasp),
                    "pre_grasp": pose_json(&c.world_from_pregrasp),
                    "contacts": c.contacts.iter().map(|k| json!({
                        "point": [k.point.x, k.point.y, k.point.z],
                        "normal": [k.normal.x, k.normal.y, k.normal.z],
                    })).collect::<Vec<_>>(),
                    "opening": c.opening_m,
                    "locomo": c.locomo,
                    "score": c.score,
                    "score_reranked": self.reranked.scores.get(i),
                    "hand_distance": self.reranked.distances.get(i),
                    "selected": self.reranked.best == Some(i),
                    "H": eval.map(|e| e.cost_h),
                    "class": self.classes.get(i).copied().unwrap_or(GraspClass::Unknown).as_str(),
                    "collides": eval.map(|e| e.collision.is_some()),
                    "collision": eval.and_then(|e| e.collision.as_ref()).map(|k| json!({
                        "time_secs": k.time_secs, "link": k.link, "obstacle": k.obstacle, "depth": k.depth_m,
                    })),
                    "reachable": eval.map(|e| e.reachable),
                })
            })
            .collect();
        json!({
            "scenario": self.scenario,
            "raw_count": self.raw_count,
            "pool_size": self.candidates.len(),
            "off_object": self.off_object,
            "cloud_points": self.cloud_points,
            "generation_secs": self.generation_secs,
            "candidates": candidates,
        })
    }

    /// A table, one line per candidate.
    pub fn to_text(&self, top: Option<usize>) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scenario {}: {} cloud points, {} raw candidates, pool of {} ({} off-object dropped), {:.3} s",
            self.scenario,
            self.cloud_points,
            self.raw_count,
            self.candidates.len(),
            self.off_object,
            self.generation_secs
        );
        let _ = writeln!(
            s,
            "{:>4} {:<10} {:>7} {:>7} {:>7} {:>9} {:>10} {:<9} {:<8}  pose_object (x y z | qx qy qz qw)",
            "rank", "object", "score", "R'", "open", "H", "collides", "class", "reach"
        );
        let n = top.unwrap_or(usize::MAX).min(self.candidates.len());
        for i in 0..n {
            let c = &self.candidates[i];
            let eval = self.evaluations.get(i).and_then(|e| e.as_ref());
            let object = c
                .object
                .and_then(|o| self.scene.objects.get(o))
                .map(|o| o.name.as_str())
                .unwrap_or("-");
            let pose = c
                .object_from_grasp
                .map(|p| {
                    let q = p.rotation.quaternion();
                    format!(
                        "{:.3} {:.3} {:.3} | {:.3} {:.3} {:.3} {:.3}",
                        p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "{:>4} {:<10} {:>7.4} {:>7} {:>7.4} {:>9} {:>10} {:<9} {:<8}  {}",
                i,
                object,
                c.score,
                self.reranked
                    .scores
                    .get(i)
                    .map(|r| format!(
                        "{r:.4}{}",
                        if self.reranked.best == Some(i) {
                            "*"
                        } else {
                            ""
                        }
                    ))
                    .unwrap_or_default(),
                c.opening_m,
                eval.map(|e| format!("{:.3}", e.cost_h))
                    .unwrap_or_else(|| "-".into()),
                eval.map(|e| if e.collision.is_some() { "yes" } else { "no" })
                    .unwrap_or("-"),
                self.classes
                    .get(i)
                    .copied()
                    .unwrap_or(GraspClass::Unknown)
                    .as_str(),
                eval.map(|e| if e.reachable { "yes" } else { "no" })
                    .unwrap_or("-"),
                pose
            );
        }
        s
    }

    /// `/grasps/candidates` and `/grasps/ranking` messages.
    pub fn ranking(&self, stamp_nanos: u64) -> (PoseArray, GraspRanking) {
        let header = Header::new(stamp_nanos, BASE_FRAME);
        let poses = self
            .candidates
            .iter()
            .map(|c| pose_msg(&c.world_from_grasp))
            .collect();
        let candidates = self
            .candidates
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let eval = self.evaluations.get(i).and_then(|e| e.as_ref());
                let class = GraspCandidateMsg::class_code(
                    self.classes.get(i).copied().unwrap_or(GraspClass::Unknown),
                );
                GraspCandidateMsg {
                    index: i as u32,
                    object: c
                        .object
                        .and_then(|o| self.scene.objects.get(o))
                        .map(|o| o.name.clone())
                        .unwrap_or_default(),
                    pose_base: pose_msg(&c.world_from_grasp),
                    pose_object: c
                        .object_from_grasp
                        .as_ref()
                        .map(pose_msg)
                        .unwrap_or_default(),
                    pre_grasp: pose_msg(&c.world_from_pregrasp),
                    contacts: c.contacts.map(|k| point_msg(&k.point)),
                    normals: c.contacts.map(|k| vector_msg(&k.normal)),
                    opening_m: c.opening_m,
                    contact_moments: c.locomo,
                    score_r: c.score,
                    score_r_prime: self.reranked.scores.get(i).copied().unwrap_or(f64::NAN),
                    cost_h: eval.map(|e| e.cost_h).unwrap_or(f64::NAN),
                    grasp_class: class,
                    collides: eval.is_some_and(|e| e.collision.is_some()),
                    reachable: eval.is_some_and(|e| e.reachable),
                    selected: self.reranked.best == Some(i),
                }
            })
            .collect();
        (
            PoseArray {
                header: header.clone(),
                poses,
            },
            GraspRanking {
                header,
                candidates,
                raw_candidate_count: self.raw_count as u64,
            },
        )
    }
}

pub fn pose_msg(p: &Isometry3<f64>) -> Pose {
    Pose::from_isometry(p)
}

fn point_msg(p: &Point3<f64>) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn vector_msg(v: &Vector3<f64>) -> Vector3Msg {
    Vector3Msg {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

pub fn transform_stamped(
    stamp_nanos: u64,
    parent: &str,
    child: &str,
    p: &Isometry3<f64>,
) -> TransformStamped {
    let q = p.rotation.quaternion();
    TransformStamped {
        header: Header::new(stamp_nanos, parent),
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Vector3Msg {
                x: p.translation.x,
                y: p.translation.y,
                z: p.translation.z,
            },
            rotation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
    }
}

/// The robot's frames at `q` as the URDF's parent → child transforms (so a URDF viewer places
/// every link), plus the fingers at half the opening each.
pub fn robot_transforms(
    model: &Model,
    q: &JointVector,
    opening_m: f64,
    stamp_nanos: u64,
) -> TFMessage {
    let poses = robot_transform_poses(model, &mut Data::new(model), q, opening_m);
    let transforms = ROBOT_TF_FRAMES
        .iter()
        .zip(&poses)
        .map(|((parent, child), p)| transform_stamped(stamp_nanos, parent, child, p))
        .collect();
    TFMessage { transforms }
}

/// The (parent, child) frames of [`robot_transforms`], in its order.
pub const ROBOT_TF_FRAMES: [(&str, &str); 12] = [
    ("panda_link0", "panda_link1"),
    ("panda_link1", "panda_link2"),
    ("panda_link2", "panda_link3"),
    ("panda_link3", "panda_link4"),
    ("panda_link4", "panda_link5"),
    ("panda_link5", "panda_link6"),
    ("panda_link6", "panda_link7"),
    ("panda_link7", "panda_link8"),
    ("panda_link8", "panda_hand"),
    ("panda_hand", "panda_hand_tcp"),
    ("panda_hand", "panda_leftfinger"),
    ("panda_hand", "panda_rightfinger"),
];

/// The poses of [`robot_transforms`] (each child in its parent, in [`ROBOT_TF_FRAMES`]'
/// order), [`fk`] at `q` run into `data`.
pub fn robot_transform_poses(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    opening_m: f64,
) -> [Isometry3<f64>; 12] {
    fk(model, data, q);
    let mut poses = [Isometry3::identity(); 12];
    let mut parent = *data.world_from_link(0);
    for i in 1..=7 {
        let child = *data.world_from_link(i);
        poses[i - 1] = parent.inverse().compose(&child).to_isometry();
        parent = child;
    }
    poses[7] = model.link7_from_flange.to_isometry();
    poses[8] = model.flange_from_hand.to_isometry();
    poses[9] = model.hand_from_tcp.to_isometry();
    let z = graspcue_model::panda::FINGER_JOINT_Z_M;
    poses[10] = Isometry3::translation(0.0, opening_m / 2.0, z);
    poses[11] = Isometry3::translation(0.0, -opening_m / 2.0, z);
    poses
}

/// `t` at `stamp_nanos` with pose `p`, its frames kept: the fields
/// [`transform_stamped`] fills from them.
pub fn set_transform_stamped(t: &mut TransformStamped, stamp_nanos: u64, p: &Isometry3<f64>) {
    let fresh = transform_stamped(stamp_nanos, "", "", p);
    t.header.stamp = fresh.header.stamp;
    t.transform = fresh.transform;
}

/// The cameras' optical frames `camera_<k>_optical` in the base frame.
pub fn camera_transforms(cameras: &[DepthCamera], stamp_nanos: u64) -> Vec<TransformStamped> {
    cameras
        .iter()
        .enumerate()
        .map(|(k, c)| {
            transform_stamped(
                stamp_nanos,
                BASE_FRAME,
                &format!("camera_{k}_optical"),
                &c.world_from_camera,
            )
        })
        .collect()
}

fn color(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// The scene as markers: the table, each obstacle (triangles of its hull) and each object
/// part (cube or cylinder) at its rest pose.
pub fn scene_markers(scene: &Scene, stamp_nanos: u64) -> MarkerArray {
    let header = Header::new(stamp_nanos, BASE_FRAME);
    let mut markers = Vec::new();
    let t = &scene.table;
    markers.push(Marker {
        header: header.clone(),
        ns: "table".into(),
        id: 0,
        r#type: Marker::CUBE,
        action: Marker::ADD,
        pose: pose_msg(&Isometry3::translation(
            t.center_xy_m[0],
            t.center_xy_m[1],
            t.height_m - 0.01,
        )),
        scale: Vector3Msg {
            x: t.size_xy_m[0],
            y: t.size_xy_m[1],
            z: 0.02,
        },
        color: color(0.6, 0.5, 0.4, 1.0),
        ..Default::default()
    });
    for (i, ob) in scene.obstacles.iter().enumerate() {
        let mut points = Vec::new();
        if let Some(poly) = ob.polytope.parry_shape() {
            let (verts, tris) = poly.to_trimesh();
            for tri in tris {
                for k in tri {
                    points.push(point_msg(&verts[k as usize]));
                }
            }
        }
        markers.push(Marker {
            header: header.clone(),
            ns: format!("obstacle/{}", ob.name),
            id: i as i32,
            r#type: Marker::TRIANGLE_LIST,
            action: Marker::ADD,
            pose: pose_msg(&Isometry3::identity()),
            scale: Vector3Msg {
                x: 1.0,
                y: 1.0,
                z: 1.0,
            },
            color: color(0.85, 0.2, 0.2, 0.8),
            points,
            ..Default::default()
        });
    }
    for (i, o) in scene.objects.iter().enumerate() {
        for (k, part) in o.parts.iter().enumerate() {
            let pose = o.world_from_com * part.com_from_part();
            let (kind, scale) = match part {
                Part::Box { half_extents_m, .. } => (
                    Marker::CUBE,
                    Vector3Msg {
                        x: 2.0 * half_extents_m.x,
                        y: 2.0 * half_extents_m.y,
                        z: 2.0 * half_extents_m.z,
                    },
                ),
                Part::Cylinder {
                    radius_m,
                    half_height_m,
                    ..
                } => (
                    Marker::CYLINDER,
                    Vector3Msg {
                        x: 2.0 * radius_m,
                        y: 2.0 * radius_m,
                        z: 2.0 * half_height_m,
                    },
                ),
            };
            markers.push(Marker {
                header: header.clone(),
                ns: format!("object/{}", o.name),
                id: (i * 100 + k) as i32,
                r#type: kind,
                action: Marker::ADD,
                pose: pose_msg(&pose),
                scale,
                color: color(0.2, 0.45, 0.85, 1.0),
                ..Default::default()
            });
        }
    }
    MarkerArray { markers }
}

/// The cloud as PointCloud2 (`x y z normal_x normal_y normal_z`, float32) in the base frame.
pub fn cloud_msg(cloud: &PointCloud, stamp_nanos: u64) -> crate::Result<PointCloud2> {
    let pts: Vec<[f32; 3]> = cloud
        .points
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    let nrm: Vec<[f32; 3]> = cloud
        .normals
        .iter()
        .map(|n| [n.x as f32, n.y as f32, n.z as f32])
        .collect();
    PointCloud2::from_points_normals(Header::new(stamp_nanos, BASE_FRAME), &pts, &nrm)
}
