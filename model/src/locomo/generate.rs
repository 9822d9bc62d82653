//! Grasp hypothesis generation and ranking (seed 001 §II.C, eqs. (10)–(11)) and the teleop
//! pool (SPEC.md "Grasp candidates and costs").

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::cloud::{voxel_representatives, PointCloud};
use super::collision::{rotation_table, tcp_rotation, Collider, ColliderScratch, Frame};
use super::gripper::ParallelGripper;
use super::index::PointIndex;
use super::metric::{metric_at, metric_with_index, pad_contact_moment, pad_point_capacity};
use super::pairs::{cone_cos, feature_frame, feature_frame_with_unit_normal, PairSearch};
use super::{ContactMoment, LocomoError, LocomoParams};
use rayon::prelude::*;

/// Contacts per rayon task of the hypothesis search (a few hundred tasks for a 5,000-point
/// cloud: enough to balance two to a few dozen threads, few enough to keep the overhead low).
const CONTACTS_PER_TASK: usize = 16;

/// One finger contact: a cloud point and its outward unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub point: Point3<f64>,
    pub normal: Vector3<f64>,
}

/// A grasp candidate.
///
/// `world_from_grasp` is the gripper TCP frame (see [`super::gripper`]): origin at the midpoint
/// of the contacts, `y` along the closing axis from contact 0 to contact 1, `z` the approach
/// direction into the object. `world_from_pregrasp` is the same frame moved back along `-z`
/// by `LocomoParams::pregrasp_distance_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspCandidate {
    pub world_from_grasp: Isometry3<f64>,
    pub world_from_pregrasp: Isometry3<f64>,
    pub contacts: [Contact; 2],
    /// Indices of the two contacts in the input cloud.
    pub point_indices: [usize; 2],
    /// Which of the `LocomoParams::rotations` orientations about the closing axis.
    pub rotation_index: usize,
    /// Distance between the contacts.
    pub opening_m: f64,
    /// The per-finger contact moments entering the score (per-point `C` or eq. (10)).
    pub locomo: [f64; 2],
    /// `R` of seed 001 eq. (11).
    pub score: f64,
    /// The object id both contacts lie on, when they agree.
    pub object: Option<usize>,
    /// `^c x_g = (world_from_object)⁻¹ · world_from_grasp`, filled by [`attach_object_frames`].
    pub object_from_grasp: Option<Isometry3<f64>>,
}

/// The output of [`generate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraspSet {
    /// The teleop pool: best-scoring distinct candidates, score descending.
    pub candidates: Vec<GraspCandidate>,
    /// Collision-free hypotheses before suppression and the cap (the reference code's output
    /// size).
    pub raw_count: usize,
    /// Ordered contact pairs passing the opening and force-closure tests.
    pub pair_count: usize,
}

/// A collision-free hypothesis, compact.
#[derive(Clone, Copy, Debug)]
struct Hyp {
    score: f64,
    i: u32,
    j: u32,
    k: u16,
    c: [f64; 2],
}

fn hyp_order(a: &Hyp, b: &Hyp) -> std::cmp::Ordering {
    b.score
        .total_cmp(&a.score)
        .then(a.i.cmp(&b.i))
        .then(a.j.cmp(&b.j))
        .then(a.k.cmp(&b.k))
}

fn score_of(c: [f64; 2], params: &LocomoParams) -> f64 {
    // seed 001 eq. (11): R = k · Π C_i^{w_i}
    params.score_scale
        * c[0].max(0.0).powf(params.weights[0])
        * c[1].max(0.0).powf(params.weights[1])
}

/// Runs LoCoMo on the cloud and returns every collision-free hypothesis, in no particular
/// order (sort by [`hyp_order`]: score descending, then contact indices, then rotation index,
/// a total order on unique keys), plus the pair count.
fn hypotheses(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<(Vec<Hyp>, usize), LocomoError> {
    cloud.validate()?;
    params.validate()?;
    if !gripper.is_valid() {
        return Err(LocomoError::InvalidGripper);
    }
    if let Some(z) = table_z {
        if !z.is_finite() {
            return Err(LocomoError::InvalidParameter("table_z must be finite"));
        }
    }
    let index = PointIndex::new(&cloud.points);
    let mut candidates = match params.candidate_voxel_m {
        Some(v) => voxel_representatives(cloud, v),
        None => (0..cloud.len()).collect(),
    };
    if params.objects_only {
        candidates.retain(|&i| matches!(cloud.labels[i], super::Label::Object(_)));
    }
    let search = PairSearch::new(
        cloud,
        &candidates,
        gripper.min_opening_m,
        gripper.max_opening_m,
        cone_cos(params.friction_coefficient),
    );
    // The per-point moment reads `C` at the two contacts only, both contact candidates; the
    // finger-pad moment (eq. (10)) sums it over the pad's vicinity, any point of the cloud.
    let metric = match params.contact_moment {
        ContactMoment::PerPoint if search.contacts().len() < cloud.len() => {
            metric_at(cloud, &index, params, search.contacts())
        }
        _ => metric_with_index(cloud, &index, params),
    };
    let cs = rotation_table(params.rotations);
    let collider = Collider::new(cloud, gripper, params, table_z);
    let pad_ns = pad_point_capacity(
        gripper.pad.length_m,
        gripper.pad.width_m,
        params.resolution_m,
    );
    // Eq. (11)'s factors `C^{w}` per point, for the per-point moment: `score_of` on the pair's
    // `[C_i, C_j]` is `(k · C_i^{w_0}) · C_j^{w_1}`, the same products of the same powers.
    // Only the contact candidates' are read.
    let powers: Vec<[f64; 2]> = match params.contact_moment {
        ContactMoment::PerPoint => {
            let mut powers = vec![[0.0; 2]; cloud.len()];
            for &i in search.contacts() {
                let c = metric[i];
                powers[i] = [
                    params.score_scale * c.max(0.0).powf(params.weights[0]),
                    c.max(0.0).powf(params.weights[1]),
                ];
            }
            powers
        }
        ContactMoment::FingerPad { .. } => Vec::new(),
    };

    // One contact's hypotheses: its partners (force closure), each pair's free rotations and
    // their scores. Contacts are independent (a thread's collision scratch only orders the
    // point tests), and the hypotheses are sorted below by a total order on unique keys, so
    // the result is the same at any thread count and in any chunking.
    struct Work {
        scratch: ColliderScratch,
        pad: Vec<usize>,
        pair_count: usize,
    }
    let contact_hyps = |w: &mut Work, i: usize, out: &mut Vec<Hyp>| {
        let p1 = &cloud.points[i];
        let n1 = cloud.normals[i].try_normalize(0.0);
        search.partners(i, |j| {
            w.pair_count += 1;
            // A pair the table blocks at every rotation has no hypothesis: skipped before its
            // frame (the midpoint's height and the closing axis's z, the frame's own
            // expressions).
            let p2 = &cloud.points[j];
            let d = p2 - p1;
            if collider.table_blocks_every_rotation((p1.z + p2.z) * 0.5, d.z / d.norm()) {
                return;
            }
            let Some((mid, f)) = feature_frame_with_unit_normal(p1, n1.as_ref(), p2) else {
                return;
            };
            let free = collider.free_rotations(&mut w.scratch, &Frame::new(&mid, &f));
            if free == 0 {
                return;
            }
            for (k, &(cth, sth)) in cs.iter().enumerate() {
                if free & (1 << k) == 0 {
                    continue;
                }
                let (c, score) = match params.contact_moment {
                    ContactMoment::PerPoint => {
                        ([metric[i], metric[j]], powers[i][0] * powers[j][1])
                    }
                    ContactMoment::FingerPad { depth_m } => {
                        let r = tcp_rotation(&f, cth, sth);
                        let xd = r.column(0).into_owned();
                        let zd = r.column(2).into_owned();
                        let mut c = [0.0; 2];
                        for (slot, &pi) in c.iter_mut().zip(&[i, j]) {
                            *slot = pad_contact_moment(
                                cloud,
                                &index,
                                &metric,
                                &cloud.points[pi],
                                &zd,
                                &xd,
                                gripper.pad.length_m,
                                gripper.pad.width_m,
                                depth_m,
                                pad_ns,
                                &mut w.pad,
                            );
                        }
                        (c, score_of(c, params))
                    }
                };
                out.push(Hyp {
                    score,
                    i: i as u32,
                    j: j as u32,
                    k: k as u16,
                    c,
                });
            }
        });
    };
    let chunks: Vec<(Vec<Hyp>, usize)> = search
        .contacts()
        .par_chunks(CONTACTS_PER_TASK)
        .map_init(
            || Work {
                scratch: collider.scratch(),
                pad: Vec::new(),
                pair_count: 0,
            },
            |w, chunk| {
                w.pair_count = 0;
                let mut out = Vec::new();
                for &i in chunk {
                    contact_hyps(w, i, &mut out);
                }
                (out, w.pair_count)
            },
        )
        .collect();
    let pair_count = chunks.iter().map(|(_, n)| n).sum();
    let mut hyps = Vec::with_capacity(chunks.iter().map(|(h, _)| h.len()).sum());
    for (h, _) in chunks {
        hyps.extend(h);
    }
    Ok((hyps, pair_count))
}

fn materialize(cloud: &PointCloud, params: &LocomoParams, h: &Hyp) -> Option<GraspCandidate> {
    let (i, j, k) = (h.i as usize, h.j as usize, h.k as usize);
    let p1 = cloud.points[i];
    let p2 = cloud.points[j];
    let (mid, f) = feature_frame(&p1, &cloud.normals[i], &p2)?;
    let t = std::f64::consts::TAU * k as f64 / params.rotations as f64;
    let r = tcp_rotation(&f, t.cos(), t.sin());
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let world_from_grasp = Isometry3::from_parts(Translation3::from(mid.coords), rot);
    let world_from_pregrasp =
        world_from_grasp * Isometry3::translation(0.0, 0.0, -params.pregrasp_distance_m);
    let object = match (cloud.labels[i].object_id(), cloud.labels[j].object_id()) {
        (Some(a), Some(b)) if a == b => Some(a),
        _ => None,
    };
    Some(GraspCandidate {
        world_from_grasp,
        world_from_pregrasp,
        contacts: [
            Contact {
                point: p1,
                normal: cloud.normals[i].normalize(),
            },
            Contact {
                point: p2,
                normal: cloud.normals[j].normalize(),
            },
        ],
        point_indices: [i, j],
        rotation_index: k,
        opening_m: (p2 - p1).norm(),
        locomo: h.c,
        score: h.score,
        object,
        object_from_grasp: None,
    })
}

/// Rotation angle between two unit quaternions, in [0, π].
pub(crate) fn rotation_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let dot = a.coords.dot(&b.coords).abs().min(1.0);
    2.0 * dot.acos()
}

/// LoCoMo grasp generation for a parallel gripper on a cloud with normals, followed by the
/// teleop pool (non-maximum suppression in pose space and a top-K cap, `params.pool`).
///
/// Steps: per-point metric (eqs. (7)–(9)); ordered contact pairs within the opening by k-d
/// tree; force closure; `params.rotations` orientations about the closing axis; rejection of
/// orientations whose open gripper boxes contain a cloud point or reach below
/// `table_z + params.table_clearance_m`; score of eq. (11); sort.
///
/// Suppression: walking the sorted hypotheses, a candidate is dropped when an already kept one
/// is within `nms_translation_m` (TCP position) and `nms_rotation_rad` (orientation) of it;
/// with `pool.merge_half_turn`, also of its finger-swapped twin (a half turn about the
/// approach axis, the same grasp of a symmetric parallel gripper).
pub fn generate(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<GraspSet, LocomoError> {
    let (mut hyps, pair_count) = hypotheses(cloud, gripper, params, table_z)?;
    let raw_count = hyps.len();
    let pool = &params.pool;
    let mut kept: Vec<GraspCandidate> = Vec::new();
    for h in SortedPrefix::new(&mut hyps, 4 * pool.top_k.max(1)) {
        if kept.len() >= pool.top_k {
            break;
        }
        let Some(c) = materialize(cloud, params, h) else {
            continue;
        };
        let t = c.world_from_grasp.translation.vector;
        let q = c.world_from_grasp.rotation;
        // The same grasp with the fingers swapped: a half turn about the approach axis (z).
        let flipped = q * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
        let suppressed = kept.iter().any(|o| {
            (o.world_from_grasp.translation.vector - t).norm() <= pool.nms_translation_m
                && (rotation_angle(&o.world_from_grasp.rotation, &q) <= pool.nms_rotation_rad
                    || (pool.merge_half_turn
                        && rotation_angle(&o.world_from_grasp.rotation, &flipped)
                            <= pool.nms_rotation_rad))
        });
        if !suppressed {
            kept.push(c);
        }
    }
    Ok(GraspSet {
        candidates: kept,
        raw_count,
        pair_count,
    })
}

/// The hypotheses in [`hyp_order`], sorted lazily: the best `batch` are selected
/// (`select_nth_unstable_by`) and sorted, then the best of the rest in a batch four times
/// larger, and so on. The order is total, so the walk is the fully sorted order; the pool
/// usually needs only the first batch of the several hundred thousand hypotheses of a dense
/// cloud.
struct SortedPrefix<'a> {
    rest: &'a mut [Hyp],
    head: std::slice::Iter<'a, Hyp>,
    batch: usize,
}

impl<'a> SortedPrefix<'a> {
    fn new(hyps: &'a mut [Hyp], batch: usize) -> Self {
        SortedPrefix {
            rest: hyps,
            head: [].iter(),
            batch: batch.max(1),
        }
    }
}

impl<'a> Iterator for SortedPrefix<'a> {
    type Item = &'a Hyp;

    fn next(&mut self) -> Option<&'a Hyp> {
        if let Some(h) = self.head.next() {
            return Some(h);
        }
        if self.rest.is_empty() {
            return None;
        }
        let m = self.batch.min(self.rest.len());
        let rest = std::mem::take(&mut self.rest);
        if m < rest.len() {
            rest.select_nth_unstable_by(m - 1, hyp_order);
        }
        let (head, tail) = rest.split_at_mut(m);
        head.sort_unstable_by(hyp_order);
        self.rest = tail;
        self.batch = self.batch.saturating_mul(4);
        let head: &'a [Hyp] = head;
        self.head = head.iter();
        self.head.next()
    }
}

/// Every collision-free hypothesis as a candidate, sorted by score descending (ties: contact
/// indices, then rotation index), without suppression or cap: the reference code's output.
pub fn generate_raw(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<Vec<GraspCandidate>, LocomoError> {
    let (mut hyps, _) = hypotheses(cloud, gripper, params, table_z)?;
    hyps.par_sort_unstable_by(hyp_order);
    Ok(hyps
        .iter()
        .filter_map(|h| materialize(cloud, params, h))
        .collect())
}

/// Fills `object_from_grasp = (world_from_object)⁻¹ · world_from_grasp` for every candidate
/// whose `object` appears in `world_from_objects` (pairs of object id and `world_from_com`);
/// others get `None`. When an id is listed twice, the first entry wins.
pub fn attach_object_frames(
    candidates: &mut [GraspCandidate],
    world_from_objects: &[(usize, Isometry3<f64>)],
) {
    for c in candidates.iter_mut() {
        c.object_from_grasp = c.object.and_then(|id| {
            world_from_objects
                .iter()
                .find(|(oid, _)| *oid == id)
                .map(|(_, w)| w.inverse() * c.world_from_grasp)
        });
    }
}

/// The TCP-frame direction of a world vector for a candidate (helper for callers and tests).
pub fn to_grasp_frame(c: &GraspCandidate, v: &Vector3<f64>) -> Vector3<f64> {
    c.world_from_grasp.inverse_transform_vector(v)
}
