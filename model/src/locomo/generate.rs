//! Grasp hypothesis generation and ranking (seed 001 §II.C, eqs. (10)–(11)) and the teleop
//! pool (SPEC.md "Grasp candidates and costs").

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::cloud::{voxel_representatives, PointCloud};
use super::gripper::{GripperBox, ParallelGripper};
use super::index::PointIndex;
use super::metric::{metric_with_index, pad_contact_moment, pad_point_capacity};
use super::pairs::{cone_cos, contact_pairs, feature_frame};
use super::{ContactMoment, LocomoError, LocomoParams};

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

/// Edge of the cells grouping cloud points for the collision checks.
const COLLISION_CELL_M: f64 = 0.025;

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

/// A gripper box with its rotation-invariant bounds about the closing axis.
#[derive(Clone, Copy)]
struct EnvBox {
    cx: f64,
    cy: f64,
    cz: f64,
    hx: f64,
    hy: f64,
    hz: f64,
    r_min: f64,
    r_max: f64,
}

impl EnvBox {
    fn new(b: &GripperBox) -> Self {
        let h = b.half_extents();
        let (x0, x1) = (b.center.x - h.x, b.center.x + h.x);
        let (z0, z1) = (b.center.z - h.z, b.center.z + h.z);
        // Nearest and farthest points of the (x, z) rectangle from the closing axis.
        let nx = if x0 > 0.0 {
            x0
        } else if x1 < 0.0 {
            x1
        } else {
            0.0
        };
        let nz = if z0 > 0.0 {
            z0
        } else if z1 < 0.0 {
            z1
        } else {
            0.0
        };
        let fx = x0.abs().max(x1.abs());
        let fz = z0.abs().max(z1.abs());
        EnvBox {
            cx: b.center.x,
            cy: b.center.y,
            cz: b.center.z,
            hx: h.x,
            hy: h.y,
            hz: h.z,
            r_min: (nx * nx + nz * nz).sqrt(),
            r_max: (fx * fx + fz * fz).sqrt(),
        }
    }
}

/// Everything the per-pair evaluation needs, computed once per call.
struct Context<'a> {
    cells: &'a Cells,
    boxes: [EnvBox; 3],
    raw_boxes: [GripperBox; 3],
    cs: Vec<(f64, f64)>,
    table_min_z: Option<f64>,
}

impl Context<'_> {
    /// The TCP rotation for the pair frame `f` and rotation `(cos, sin)`: columns
    /// `x = cos·Zf − sin·Yf`, `y = Xf`, `z = cos·Yf + sin·Zf`.
    fn tcp_rotation(f: &Rotation3<f64>, c: f64, s: f64) -> Matrix3<f64> {
        let m = f.matrix();
        let xf = m.column(0).into_owned();
        let yf = m.column(1).into_owned();
        let zf = m.column(2).into_owned();
        Matrix3::from_columns(&[zf * c - yf * s, xf, yf * c + zf * s])
    }

    /// Bit k set = rotation k is free of cloud points and above the table.
    ///
    /// Exact, accelerated by the cells: a cell whose bounding sphere misses every box (for
    /// all rotations, by the rotation-invariant slab and radius bounds, or for one rotation)
    /// is skipped; one lying wholly inside a box blocks that rotation; only cells straddling a
    /// box boundary have their points tested one by one.
    fn free_rotations(
        &self,
        mid: &Point3<f64>,
        f: &Rotation3<f64>,
        cell_list: &[usize],
        local: &mut Vec<[f64; 3]>,
    ) -> u64 {
        let n_rot = self.cs.len();
        let all: u64 = if n_rot >= 64 {
            u64::MAX
        } else {
            (1u64 << n_rot) - 1
        };
        let mut blocked: u64 = 0;
        // Table: the lowest corner of every box must stay above the plane.
        if let Some(zmin) = self.table_min_z {
            for (k, &(c, s)) in self.cs.iter().enumerate() {
                let r = Self::tcp_rotation(f, c, s);
                let row = r.row(2);
                let low = self.raw_boxes.iter().any(|b| {
                    let h = b.half_extents();
                    let cz = mid.z + row.dot(&b.center.transpose());
                    let reach = row[0].abs() * h.x + row[1].abs() * h.y + row[2].abs() * h.z;
                    cz - reach < zmin
                });
                if low {
                    blocked |= 1 << k;
                }
            }
            if blocked == all {
                return 0;
            }
        }
        let m = f.matrix();
        let xf = m.column(0).into_owned();
        let yf = m.column(1).into_owned();
        let zf = m.column(2).into_owned();
        let cells = self.cells;
        for &ci in cell_list {
            let d = cells.centers[ci] - mid;
            let rho = cells.radii[ci];
            let a = d.dot(&xf);
            let mut rel = 0u8;
            for (bi, b) in self.boxes.iter().enumerate() {
                if (a - b.cy).abs() <= b.hy + rho {
                    rel |= 1 << bi;
                }
            }
            if rel == 0 {
                continue;
            }
            let bb = d.dot(&yf);
            let cc = d.dot(&zf);
            let r = (bb * bb + cc * cc).sqrt();
            for (bi, b) in self.boxes.iter().enumerate() {
                if rel & (1 << bi) != 0 && (r - rho > b.r_max || r + rho < b.r_min) {
                    rel &= !(1 << bi);
                }
            }
            if rel == 0 {
                continue;
            }
            let mut have_local = false;
            for (k, &(c, s)) in self.cs.iter().enumerate() {
                if blocked & (1 << k) != 0 {
                    continue;
                }
                let z = bb * c + cc * s;
                let x = cc * c - bb * s;
                let mut inside = false;
                let mut undecided = 0u8;
                for (bi, b) in self.boxes.iter().enumerate() {
                    if rel & (1 << bi) == 0 {
                        continue;
                    }
                    let dx = (x - b.cx).abs();
                    let dy = (a - b.cy).abs();
                    let dz = (z - b.cz).abs();
                    if dx > b.hx + rho || dy > b.hy + rho || dz > b.hz + rho {
                        continue;
                    }
                    if dx + rho <= b.hx && dy + rho <= b.hy && dz + rho <= b.hz {
                        inside = true;
                        break;
                    }
                    undecided |= 1 << bi;
                }
                if !inside && undecided != 0 {
                    if !have_local {
                        local.clear();
                        let (s0, s1) = (cells.start[ci], cells.start[ci + 1]);
                        for q in s0..s1 {
                            let dq = cells.points[q] - mid;
                            local.push([dq.dot(&xf), dq.dot(&yf), dq.dot(&zf)]);
                        }
                        have_local = true;
                    }
                    inside = local.iter().any(|&[qa, qb, qc]| {
                        let qz = qb * c + qc * s;
                        let qx = qc * c - qb * s;
                        self.boxes.iter().enumerate().any(|(bi, b)| {
                            undecided & (1 << bi) != 0
                                && (qx - b.cx).abs() <= b.hx
                                && (qa - b.cy).abs() <= b.hy
                                && (qz - b.cz).abs() <= b.hz
                        })
                    });
                }
                if inside {
                    blocked |= 1 << k;
                }
            }
            if blocked == all {
                return 0;
            }
        }
        all & !blocked
    }
}

/// The cloud grouped into cubic cells, each with a bounding sphere, for the collision checks.
struct Cells {
    centers: Vec<Point3<f64>>,
    radii: Vec<f64>,
    /// Points of cell `c` are `points[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    points: Vec<Point3<f64>>,
    index: PointIndex,
    max_radius: f64,
}

impl Cells {
    fn new(points: &[Point3<f64>], cell_m: f64) -> Self {
        let mut map: BTreeMap<[i64; 3], Vec<usize>> = BTreeMap::new();
        for (i, p) in points.iter().enumerate() {
            let key = [
                (p.x / cell_m).floor() as i64,
                (p.y / cell_m).floor() as i64,
                (p.z / cell_m).floor() as i64,
            ];
            map.entry(key).or_default().push(i);
        }
        let mut centers = Vec::with_capacity(map.len());
        let mut radii = Vec::with_capacity(map.len());
        let mut start = Vec::with_capacity(map.len() + 1);
        let mut pts = Vec::with_capacity(points.len());
        let mut max_radius: f64 = 0.0;
        for idx in map.values() {
            let mut lo = points[idx[0]].coords;
            let mut hi = lo;
            for &i in idx {
                lo = lo.inf(&points[i].coords);
                hi = hi.sup(&points[i].coords);
            }
            let c = Point3::from((lo + hi) * 0.5);
            let r = idx
                .iter()
                .map(|&i| (points[i] - c).norm())
                .fold(0.0, f64::max)
                * (1.0 + 1e-12)
                + 1e-12;
            start.push(pts.len());
            pts.extend(idx.iter().map(|&i| points[i]));
            centers.push(c);
            radii.push(r);
            max_radius = max_radius.max(r);
        }
        start.push(pts.len());
        let index = PointIndex::new(&centers);
        Cells {
            centers,
            radii,
            start,
            points: pts,
            index,
            max_radius,
        }
    }
}

fn score_of(c: [f64; 2], params: &LocomoParams) -> f64 {
    // seed 001 eq. (11): R = k · Π C_i^{w_i}
    params.score_scale
        * c[0].max(0.0).powf(params.weights[0])
        * c[1].max(0.0).powf(params.weights[1])
}

/// Runs LoCoMo on the cloud and returns every collision-free hypothesis, sorted by score
/// descending (ties: contact indices, then rotation index, ascending), plus the pair count.
fn hypotheses(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<(Vec<Hyp>, usize, PointIndex, Vec<f64>), LocomoError> {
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
    let metric = metric_with_index(cloud, &index, params);
    let candidates = match params.candidate_voxel_m {
        Some(v) => voxel_representatives(cloud, v),
        None => (0..cloud.len()).collect(),
    };
    let pairs = contact_pairs(
        cloud,
        &candidates,
        gripper.min_opening_m,
        gripper.max_opening_m,
        cone_cos(params.friction_coefficient),
    );
    let raw_boxes = gripper.open_boxes();
    let n_rot = params.rotations;
    let cs: Vec<(f64, f64)> = (0..n_rot)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n_rot as f64;
            (t.cos(), t.sin())
        })
        .collect();
    let cells = Cells::new(&cloud.points, COLLISION_CELL_M);
    let ctx = Context {
        cells: &cells,
        boxes: [
            EnvBox::new(&raw_boxes[0]),
            EnvBox::new(&raw_boxes[1]),
            EnvBox::new(&raw_boxes[2]),
        ],
        raw_boxes,
        cs,
        table_min_z: table_z.map(|z| z + params.table_clearance_m),
    };
    let reach = gripper.bounding_radius();
    let pad_ns = pad_point_capacity(
        gripper.pad.length_m,
        gripper.pad.width_m,
        params.resolution_m,
    );

    let mut hyps = Vec::new();
    let mut nbrs = Vec::new();
    let mut pad_scratch = Vec::new();
    let mut local = Vec::new();
    let mut keyed: Vec<(f64, usize)> = Vec::new();
    let palm_r = 0.5 * (ctx.boxes[0].r_min + ctx.boxes[0].r_max);
    let mut current_i = usize::MAX;
    for &(i, j) in &pairs {
        let p1 = &cloud.points[i];
        let p2 = &cloud.points[j];
        let Some((mid, f)) = feature_frame(p1, &cloud.normals[i], p2) else {
            continue;
        };
        if i != current_i {
            // Every pair of contact i has its midpoint within max_opening/2 of p_i, so one
            // query per first contact covers the gripper at all of them.
            cells.index.within_unsorted(
                p1,
                reach + 0.5 * gripper.max_opening_m + cells.max_radius + 1e-9,
                &mut nbrs,
            );
            // Likely blockers first, so fully blocked pairs stop early: the pairs of contact i
            // close roughly along its normal, and the palm sweeps the cells at a distance of
            // `palm_r` from that axis. (Order only affects speed; the result is exact.)
            let n1 = cloud.normals[i].normalize();
            keyed.clear();
            keyed.extend(nbrs.iter().map(|&c| {
                let d = cells.centers[c] - p1;
                let r = (d - n1 * d.dot(&n1)).norm();
                ((r - palm_r).abs(), c)
            }));
            keyed.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            nbrs.clear();
            nbrs.extend(keyed.iter().map(|&(_, c)| c));
            current_i = i;
        }
        let free = ctx.free_rotations(&mid, &f, &nbrs, &mut local);
        if free == 0 {
            continue;
        }
        for k in 0..n_rot {
            if free & (1 << k) == 0 {
                continue;
            }
            let c = match params.contact_moment {
                ContactMoment::PerPoint => [metric[i], metric[j]],
                ContactMoment::FingerPad { depth_m } => {
                    let (cth, sth) = ctx.cs[k];
                    let r = Context::tcp_rotation(&f, cth, sth);
                    let xd = r.column(0).into_owned();
                    let zd = r.column(2).into_owned();
                    let mut out = [0.0; 2];
                    for (slot, &pi) in out.iter_mut().zip(&[i, j]) {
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
                            &mut pad_scratch,
                        );
                    }
                    out
                }
            };
            hyps.push(Hyp {
                score: score_of(c, params),
                i: i as u32,
                j: j as u32,
                k: k as u16,
                c,
            });
        }
    }
    hyps.sort_unstable_by(hyp_order);
    let pair_count = pairs.len();
    Ok((hyps, pair_count, index, metric))
}

fn materialize(cloud: &PointCloud, params: &LocomoParams, h: &Hyp) -> Option<GraspCandidate> {
    let (i, j, k) = (h.i as usize, h.j as usize, h.k as usize);
    let p1 = cloud.points[i];
    let p2 = cloud.points[j];
    let (mid, f) = feature_frame(&p1, &cloud.normals[i], &p2)?;
    let t = std::f64::consts::TAU * k as f64 / params.rotations as f64;
    let r = Context::tcp_rotation(&f, t.cos(), t.sin());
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
/// is within `nms_translation_m` (TCP position) and `nms_rotation_rad` (orientation) of it.
pub fn generate(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<GraspSet, LocomoError> {
    let (hyps, pair_count, _, _) = hypotheses(cloud, gripper, params, table_z)?;
    let pool = &params.pool;
    let mut kept: Vec<GraspCandidate> = Vec::new();
    for h in &hyps {
        if kept.len() >= pool.top_k {
            break;
        }
        let Some(c) = materialize(cloud, params, h) else {
            continue;
        };
        let t = c.world_from_grasp.translation.vector;
        let q = c.world_from_grasp.rotation;
        let suppressed = kept.iter().any(|o| {
            (o.world_from_grasp.translation.vector - t).norm() <= pool.nms_translation_m
                && rotation_angle(&o.world_from_grasp.rotation, &q) <= pool.nms_rotation_rad
        });
        if !suppressed {
            kept.push(c);
        }
    }
    Ok(GraspSet {
        candidates: kept,
        raw_count: hyps.len(),
        pair_count,
    })
}

/// Every collision-free hypothesis as a candidate, sorted by score descending (ties: contact
/// indices, then rotation index), without suppression or cap: the reference code's output.
pub fn generate_raw(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<Vec<GraspCandidate>, LocomoError> {
    let (hyps, _, _, _) = hypotheses(cloud, gripper, params, table_z)?;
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
