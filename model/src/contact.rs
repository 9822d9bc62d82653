//! Ground truth: does the executed post-grasp motion really touch an obstacle?
//!
//! At every sample of a solved post-grasp path, the arm's link capsules, the Franka Hand's
//! boxes (fingers at the grasp opening) and the carried object's parts are tested with parry3d
//! against the obstacle polytopes and the table. This is what "the trial collided" means.
//! The table is tested against links 2..7, the hand and nothing else: the base and link 1 are
//! mounted on it and the carried object rests on it at pick and place.

use crate::panda::{fk, Data, JointVector, Model};
use crate::scene::{Object, Scene};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, ConvexPolyhedron, Cuboid, Shape, SharedShape};

/// One contact between a robot or object volume and an obstacle or the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    pub sample: usize,
    pub time_secs: f64,
    /// `panda_link3`, `panda_hand/palm`, `object/part0`, ...
    pub link: String,
    /// The obstacle's name, or `table`.
    pub obstacle: String,
    /// Penetration depth, m (0 when just touching).
    pub depth_m: f64,
}

/// The ground-truth check of one path.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactReport {
    /// The first sample with a contact: its deepest contact.
    pub first: Option<Contact>,
    /// The deepest contact over the whole path.
    pub deepest: Option<Contact>,
    /// Number of samples in contact.
    pub samples_in_contact: usize,
    /// Smallest distance (0 when in contact) between any volume and each obstacle, in
    /// `Scene::obstacles` order, m.
    pub nearest_m: Vec<f64>,
}

impl ContactReport {
    pub fn collides(&self) -> bool {
        self.first.is_some()
    }
}

/// The lowest world z of a volume: the table is a plane, so contact is exact from the support
/// point along -z.
fn lowest_point_z(vol: &Volume, pose: &Isometry3<f64>) -> f64 {
    let down = pose.inverse_transform_vector(&-Vector3::z());
    let support = vol
        .shape
        .as_ref()
        .as_support_map()
        .map(|s| pose * s.local_support_point(&down));
    support.map(|p| p.z).unwrap_or(f64::INFINITY)
}

struct Volume {
    name: String,
    shape: SharedShape,
    /// Which frame the volume moves with: a link (0..=7), the hand, or the object.
    frame: VolumeFrame,
    local: Isometry3<f64>,
    tests_table: bool,
}

#[derive(Clone, Copy)]
enum VolumeFrame {
    Link(usize),
    Hand,
    Object,
}

fn volumes(model: &Model, object: Option<&Object>, opening_m: f64) -> Vec<Volume> {
    let mut v = Vec::new();
    for (i, cap) in model.link_capsules.iter().enumerate() {
        v.push(Volume {
            name: format!("panda_link{}/capsule{}", cap.link, i),
            shape: SharedShape::new(Capsule::new(
                Point3::from(cap.a_m),
                Point3::from(cap.b_m),
                cap.radius_m,
            )),
            frame: VolumeFrame::Link(cap.link),
            local: Isometry3::identity(),
            tests_table: cap.link >= 2,
        });
    }
    for b in model.hand_boxes_at_opening(opening_m) {
        v.push(Volume {
            name: format!("panda_hand/{}", b.name),
            shape: SharedShape::new(Cuboid::new(b.half_extents_m)),
            frame: VolumeFrame::Hand,
            local: Isometry3::from_parts(Translation3::from(b.center_m), Default::default()),
            tests_table: true,
        });
    }
    if let Some(obj) = object {
        for (i, part) in obj.parts.iter().enumerate() {
            v.push(Volume {
                name: format!("object/{}/part{}", obj.name, i),
                shape: part.parry_shape(),
                frame: VolumeFrame::Object,
                local: part.com_from_part() * part.part_from_parry(),
                tests_table: false,
            });
        }
    }
    v
}

/// The volumes and obstacle shapes of one ground-truth check, built once and reused for every
/// configuration (the trial loop checks the executed motion as it runs).
pub struct ContactChecker {
    vols: Vec<Volume>,
    obstacles: Vec<(String, Option<ConvexPolyhedron>)>,
    table_height_m: f64,
}

impl ContactChecker {
    /// The arm, the hand at `opening_m` and the carried `object` (if any) against `scene`.
    pub fn new(model: &Model, scene: &Scene, object: Option<&Object>, opening_m: f64) -> Self {
        ContactChecker {
            vols: volumes(model, object, opening_m),
            obstacles: scene
                .obstacles
                .iter()
                .map(|o| (o.name.clone(), o.polytope.parry_shape()))
                .collect(),
            table_height_m: scene.table.height_m,
        }
    }

    #[allow(clippy::too_many_arguments)]
    /// Check one configuration `q` with the object at `world_from_com`: the deepest contact
    /// (tagged `sample`, `time_secs`), and each obstacle's smallest distance folded into
    /// `nearest_m` (same order as `Scene::obstacles`).
    pub fn check(
        &self,
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        world_from_com: &Isometry3<f64>,
        sample: usize,
        time_secs: f64,
        nearest_m: &mut [f64],
    ) -> Option<Contact> {
        fk(model, data, q);
        let world_from_hand = data.world_from(crate::panda::FrameId::Hand).to_isometry();
        let mut world_from_link = [Isometry3::identity(); 8];
        for (l, w) in world_from_link.iter_mut().enumerate() {
            *w = data.world_from_link(l).to_isometry();
        }
        let mut deepest: Option<Contact> = None;
        let mut note = |vol: &Volume, obstacle: &str, depth_m: f64| {
            if deepest.as_ref().is_none_or(|d| depth_m > d.depth_m) {
                deepest = Some(Contact {
                    sample,
                    time_secs,
                    link: vol.name.clone(),
                    obstacle: obstacle.to_string(),
                    depth_m,
                });
            }
        };
        for vol in &self.vols {
            let frame = match vol.frame {
                VolumeFrame::Link(l) => world_from_link[l.min(7)],
                VolumeFrame::Hand => world_from_hand,
                VolumeFrame::Object => *world_from_com,
            };
            let pose = frame * vol.local;
            for (i, (name, poly)) in self.obstacles.iter().enumerate() {
                let Some(poly) = poly else { continue };
                let dist = query::distance(
                    &pose,
                    vol.shape.as_ref(),
                    &Isometry3::identity(),
                    poly as &dyn Shape,
                )
                .unwrap_or(f64::INFINITY);
                if let Some(n) = nearest_m.get_mut(i) {
                    if dist < *n {
                        *n = dist.max(0.0);
                    }
                }
                if dist <= 0.0 {
                    let depth = query::contact(
                        &pose,
                        vol.shape.as_ref(),
                        &Isometry3::identity(),
                        poly as &dyn Shape,
                        0.0,
                    )
                    .ok()
                    .flatten()
                    .map(|c| (-c.dist).max(0.0))
                    .unwrap_or(0.0);
                    note(vol, name, depth);
                }
            }
            if vol.tests_table {
                let penetration = self.table_height_m - lowest_point_z(vol, &pose);
                if penetration >= 0.0 {
                    note(vol, "table", penetration);
                }
            }
        }
        deepest
    }
}

/// Check a solved post-grasp path. `world_from_com[k]` is the carried object's pose at
/// `path_q[k]` (pass an empty object to check the arm alone).
#[allow(clippy::too_many_arguments)]
pub fn check_path(
    model: &Model,
    data: &mut Data,
    scene: &Scene,
    object: Option<&Object>,
    times_secs: &[f64],
    path_q: &[JointVector],
    world_from_com: &[Isometry3<f64>],
    opening_m: f64,
) -> ContactReport {
    let checker = ContactChecker::new(model, scene, object, opening_m);
    let mut report = ContactReport {
        first: None,
        deepest: None,
        samples_in_contact: 0,
        nearest_m: vec![f64::INFINITY; scene.obstacles.len()],
    };
    for (k, q) in path_q.iter().enumerate() {
        let com = world_from_com.get(k).copied().unwrap_or_default();
        let time = times_secs.get(k).copied().unwrap_or(0.0);
        if let Some(c) = checker.check(model, data, q, &com, k, time, &mut report.nearest_m) {
            report.samples_in_contact += 1;
            if report.first.is_none() {
                report.first = Some(c.clone());
            }
            if report
                .deepest
                .as_ref()
                .is_none_or(|d| c.depth_m > d.depth_m)
            {
                report.deepest = Some(c);
            }
        }
    }
    report
}
