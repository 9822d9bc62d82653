//! The collision check of grasp hypotheses: which of the `rotations` orientations of a contact
//! pair leave the open gripper (palm and finger boxes) free of cloud points and above the
//! table.
//!
//! Semantics (the definition, [`free_rotations_brute_force`]): for the pair's feature frame
//! (`mid`, `Xf`, `Yf`, `Zf`, [`feature_frame`]) and rotation `k` (angle `t = 2π k / rotations`,
//! `c = cos t`, `s = sin t`), a cloud point `q` has feature coordinates
//! `(a, b, e) = ((q − mid)·Xf, (q − mid)·Yf, (q − mid)·Zf)` and TCP coordinates
//! `(x, y, z) = (e·c − b·s, a, b·c + e·s)`; it blocks rotation `k` when it lies in one of the
//! open boxes ([`ParallelGripper::open_boxes`], boundary included). Rotation `k` is also
//! blocked when the lowest corner of a box is below `table_z + table_clearance_m`.
//!
//! The accelerated check (`Collider`, behind [`free_rotations`]) computes exactly that set
//! with the same floating-point expressions for every point it tests; it only avoids testing
//! points that provably cannot change the answer:
//! - the table test runs first (no cloud needed);
//! - each rotation remembers the last two points that blocked it (its *witnesses*), tried
//!   first with those of the neighbouring rotations: they usually block the next pair too, as
//!   consecutive pairs share the first contact and have nearby second contacts;
//! - the cloud points sit in a bounding-volume hierarchy (median splits, axis-aligned bounds,
//!   at most 8 points per leaf); for each rotation still open, a traversal drops a node for a
//!   box when the separating-axis test on the world axes or on the box's axes separates them,
//!   stops at a node whose bounds lie wholly inside a box (rotation blocked), and tests the
//!   points of the leaves it reaches one by one with the exact expressions;
//! - each traversal stops at the first blocking point.
//!
//! Bounds carry a 1e-9 m margin, far above the rounding of the expressions (≈ 1e-16 m) and far
//! below any gripper dimension, so culling never changes a decision.

use nalgebra::{Point3, Rotation3};

use super::cloud::PointCloud;
use super::gripper::{GripperBox, ParallelGripper};
use super::pairs::feature_frame;
use super::{LocomoError, LocomoParams};

/// Safety margin of every culling bound (m).
const EPS: f64 = 1e-9;

/// A gripper box in the TCP frame: centre and half extents.
#[derive(Clone, Copy, Debug)]
struct BoxK {
    cx: f64,
    cy: f64,
    cz: f64,
    hx: f64,
    hy: f64,
    hz: f64,
}

impl BoxK {
    fn new(b: &GripperBox) -> Self {
        let h = b.half_extents();
        BoxK {
            cx: b.center.x,
            cy: b.center.y,
            cz: b.center.z,
            hx: h.x,
            hy: h.y,
            hz: h.z,
        }
    }

    /// The exact containment test of the definition (boundary included).
    #[inline(always)]
    fn contains(&self, x: f64, a: f64, z: f64) -> bool {
        (x - self.cx).abs() <= self.hx
            && (a - self.cy).abs() <= self.hy
            && (z - self.cz).abs() <= self.hz
    }
}

/// The rotation angles' `(cos, sin)` for `n` orientations evenly spaced over 360°.
pub(crate) fn rotation_table(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            (t.cos(), t.sin())
        })
        .collect()
}

/// A pair's feature frame as plain arrays.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    pub mid: [f64; 3],
    pub x: [f64; 3],
    pub y: [f64; 3],
    pub z: [f64; 3],
}

impl Frame {
    pub(crate) fn new(mid: &Point3<f64>, f: &Rotation3<f64>) -> Self {
        let m = f.matrix();
        let col = |j: usize| [m[(0, j)], m[(1, j)], m[(2, j)]];
        Frame {
            mid: [mid.x, mid.y, mid.z],
            x: col(0),
            y: col(1),
            z: col(2),
        }
    }

    /// Feature coordinates `(a, b, e)` of a world point: the same expressions as
    /// `(q − mid).dot(&Xf)` etc. with nalgebra (left-to-right sums).
    #[inline(always)]
    fn local(&self, px: f64, py: f64, pz: f64) -> (f64, f64, f64) {
        let dx = px - self.mid[0];
        let dy = py - self.mid[1];
        let dz = pz - self.mid[2];
        (
            dx * self.x[0] + dy * self.x[1] + dz * self.x[2],
            dx * self.y[0] + dy * self.y[1] + dz * self.y[2],
            dx * self.z[0] + dy * self.z[1] + dz * self.z[2],
        )
    }
}

#[inline(always)]
fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn abs3(a: [f64; 3]) -> [f64; 3] {
    [a[0].abs(), a[1].abs(), a[2].abs()]
}

fn all_mask(n_rot: usize) -> u64 {
    if n_rot >= 64 {
        u64::MAX
    } else {
        (1u64 << n_rot) - 1
    }
}

/// Rotation-independent reach of each box about the closing axis for the table test: the
/// lowest corner of box `b` at any rotation is `base ± rho·d` with `base = mid.z + Xf.z·cy −
/// |Xf.z|·hy`, `rho = |(Yf.z, Zf.z)|`, and the rotating part within
/// `[−rho·lo_reach, rho·hi_reach]`.
#[derive(Clone, Copy, Debug)]
struct TableReach {
    lo_reach: f64,
    hi_reach: f64,
}

impl TableReach {
    fn new(b: &GripperBox) -> Self {
        let h = b.half_extents();
        let (cx, cz) = (b.center.x, b.center.z);
        TableReach {
            lo_reach: ((cx.abs() + h.x).powi(2) + (cz.abs() + h.z).powi(2)).sqrt(),
            hi_reach: (cx * cx + cz * cz).sqrt(),
        }
    }
}

/// The rotation-independent part of box `b`'s lowest height for a pair whose midpoint is at
/// height `mid_z` and whose closing axis has `z` component `axis_z` ([`TableReach`]).
#[inline(always)]
fn table_base(b: &GripperBox, mid_z: f64, axis_z: f64) -> f64 {
    mid_z + axis_z * b.center.y - axis_z.abs() * b.half_extents().y
}

/// Bit k set = rotation k puts a box below `zmin` (the definition's table test). Boxes whose
/// rotation-independent range of lowest heights lies clearly above `zmin` are not evaluated,
/// and one clearly below blocks every rotation.
fn table_blocked(
    raw_boxes: &[GripperBox; 3],
    reach: &[TableReach; 3],
    cs: &[(f64, f64)],
    fr: &Frame,
    zmin: f64,
) -> u64 {
    let rho = (fr.y[2] * fr.y[2] + fr.z[2] * fr.z[2]).sqrt();
    let r1 = fr.x[2];
    let mut exact = 0u8;
    for (bi, b) in raw_boxes.iter().enumerate() {
        let base = table_base(b, fr.mid[2], r1);
        if base + rho * reach[bi].hi_reach < zmin - EPS {
            return all_mask(cs.len());
        }
        if base - rho * reach[bi].lo_reach <= zmin + EPS {
            exact |= 1 << bi;
        }
    }
    if exact == 0 {
        return 0;
    }
    let mut blocked = 0u64;
    // Row 2 of the TCP rotation [Xf·(…)]: (Zf.z·c − Yf.z·s, Xf.z, Yf.z·c + Zf.z·s).
    for (k, &(c, s)) in cs.iter().enumerate() {
        let r0 = fr.z[2] * c - fr.y[2] * s;
        let r2 = fr.y[2] * c + fr.z[2] * s;
        let low = raw_boxes.iter().enumerate().any(|(bi, b)| {
            if exact & (1 << bi) == 0 {
                return false;
            }
            let h = b.half_extents();
            let cz = fr.mid[2] + (r0 * b.center.x + r1 * b.center.y + r2 * b.center.z);
            let reach = r0.abs() * h.x + r1.abs() * h.y + r2.abs() * h.z;
            cz - reach < zmin
        });
        if low {
            blocked |= 1 << k;
        }
    }
    blocked
}

/// A node of the bounding-volume hierarchy over the cloud points: axis-aligned bounds (centre,
/// half extents) and its points `start..end` of the reordered arrays. Nodes are in depth-first preorder: the first child of an inner node follows it,
/// the second is at `right`.
#[derive(Clone, Copy, Debug)]
struct Node {
    center: [f64; 3],
    half: [f64; 3],
    right: u32,
    start: u32,
    end: u32,
    leaf: bool,
}

/// Points per leaf, at most.
const LEAF_SIZE: usize = 8;

/// The accelerated collision checker for one cloud, gripper and parameter set (immutable,
/// shared by the threads; each keeps its own [`ColliderScratch`]).
pub(crate) struct Collider {
    boxes: [BoxK; 3],
    raw_boxes: [GripperBox; 3],
    table_reach: [TableReach; 3],
    cs: Vec<(f64, f64)>,
    table_min_z: Option<f64>,
    nodes: Vec<Node>,
    // The points in hierarchy order (structure of arrays).
    px: Vec<f64>,
    py: Vec<f64>,
    pz: Vec<f64>,
}

/// A thread's mutable state of the collision check: the witnesses and the traversal stack.
/// The witnesses only choose which points are tested first, never the answer, so the result
/// of [`Collider::free_rotations`] does not depend on which pairs a scratch saw before.
pub(crate) struct ColliderScratch {
    // Per rotation: the last two blocking points (indices into px/py/pz), u32::MAX if none.
    witness: Vec<[u32; 2]>,
    stack: Vec<(u32, u8)>,
}

/// Appends the subtree over the points `idx` (whose coordinates are `pts[idx[..]]`; they sit at
/// `offset..` of the reordered arrays) in preorder. Bounds are the points' exact minimum and
/// maximum, as centre and half extents (widened by far less than `EPS` against rounding).
fn build_node(pts: &[[f64; 3]], idx: &mut [u32], offset: usize, nodes: &mut Vec<Node>) {
    let mut lo = pts[idx[0] as usize];
    let mut hi = lo;
    for &i in idx.iter() {
        let p = &pts[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let center = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    let half = [
        0.5 * (hi[0] - lo[0]) * (1.0 + 1e-12) + 1e-15,
        0.5 * (hi[1] - lo[1]) * (1.0 + 1e-12) + 1e-15,
        0.5 * (hi[2] - lo[2]) * (1.0 + 1e-12) + 1e-15,
    ];
    let leaf = idx.len() <= LEAF_SIZE;
    let me = nodes.len();
    nodes.push(Node {
        center,
        half,
        right: 0,
        start: offset as u32,
        end: (offset + idx.len()) as u32,
        leaf,
    });
    if leaf {
        return;
    }
    // Median split along the longest axis (ties by index: deterministic).
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let mid = idx.len() / 2;
    idx.select_nth_unstable_by(mid, |&a, &b| {
        pts[a as usize][axis]
            .total_cmp(&pts[b as usize][axis])
            .then(a.cmp(&b))
    });
    let (left, right) = idx.split_at_mut(mid);
    build_node(pts, left, offset, nodes);
    nodes[me].right = nodes.len() as u32;
    build_node(pts, right, offset + mid, nodes);
}

impl Collider {
    pub(crate) fn new(
        cloud: &PointCloud,
        gripper: &ParallelGripper,
        params: &LocomoParams,
        table_z: Option<f64>,
    ) -> Self {
        let raw_boxes = gripper.open_boxes();
        let cs = rotation_table(params.rotations);
        let pts: Vec<[f64; 3]> = cloud.points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let mut idx: Vec<u32> = (0..pts.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * pts.len() / LEAF_SIZE + 1);
        if !idx.is_empty() {
            build_node(&pts, &mut idx, 0, &mut nodes);
        }
        Collider {
            boxes: [
                BoxK::new(&raw_boxes[0]),
                BoxK::new(&raw_boxes[1]),
                BoxK::new(&raw_boxes[2]),
            ],
            table_reach: [
                TableReach::new(&raw_boxes[0]),
                TableReach::new(&raw_boxes[1]),
                TableReach::new(&raw_boxes[2]),
            ],
            raw_boxes,
            cs,
            table_min_z: table_z.map(|z| z + params.table_clearance_m),
            nodes,
            px: idx.iter().map(|&i| pts[i as usize][0]).collect(),
            py: idx.iter().map(|&i| pts[i as usize][1]).collect(),
            pz: idx.iter().map(|&i| pts[i as usize][2]).collect(),
        }
    }

    /// Whether the table blocks every rotation of a pair whose midpoint has height `mid_z` and
    /// whose closing axis has `z` component `axis_z` (`Xf.z`), found before its feature frame:
    /// the rotation-independent bound of the table test (a box's lowest corner stays below
    /// the table at every rotation), with `|(Yf.z, Zf.z)| = sqrt(1 − Xf.z²)` taken 1e-7 larger
    /// than any rounding of the frame can make it, and the heights 1e-12 m lower. When this
    /// holds, [`Collider::free_rotations`] of that pair returns 0.
    #[inline]
    pub(crate) fn table_blocks_every_rotation(&self, mid_z: f64, axis_z: f64) -> bool {
        let Some(zmin) = self.table_min_z else {
            return false;
        };
        if !(mid_z.is_finite() && axis_z.is_finite()) {
            return false;
        }
        let rho = (1.0 - axis_z * axis_z).max(0.0).sqrt() + 1e-7;
        self.raw_boxes
            .iter()
            .zip(&self.table_reach)
            .any(|(b, reach)| {
                let base = table_base(b, mid_z, axis_z);
                base + rho * reach.hi_reach < zmin - EPS - 1e-12
            })
    }

    /// A fresh scratch (no witnesses) for [`Collider::free_rotations`].
    pub(crate) fn scratch(&self) -> ColliderScratch {
        ColliderScratch {
            witness: vec![[u32::MAX; 2]; self.cs.len()],
            stack: Vec::new(),
        }
    }

    /// Whether point `q` (index into px/py/pz) blocks rotation `k` (the exact test).
    #[inline(always)]
    fn point_blocks(&self, fr: &Frame, q: usize, k: usize) -> bool {
        let (qa, qb, qc) = fr.local(self.px[q], self.py[q], self.pz[q]);
        let (c, s) = self.cs[k];
        let qz = qb * c + qc * s;
        let qx = qc * c - qb * s;
        self.boxes.iter().any(|b| b.contains(qx, qa, qz))
    }

    /// Bit k set = rotation k is free of cloud points and above the table, for the pair with
    /// frame `fr`.
    pub(crate) fn free_rotations(&self, scratch: &mut ColliderScratch, fr: &Frame) -> u64 {
        let n_rot = self.cs.len();
        let all = all_mask(n_rot);
        let mut blocked: u64 = 0;
        if let Some(zmin) = self.table_min_z {
            blocked = table_blocked(&self.raw_boxes, &self.table_reach, &self.cs, fr, zmin);
            if blocked == all {
                return 0;
            }
        }
        // Witnesses: the last blockers of this rotation and of its neighbours.
        let mut open = all & !blocked;
        while open != 0 {
            let k = open.trailing_zeros() as usize;
            open &= open - 1;
            let w = scratch.witness[k];
            let wp = scratch.witness[(k + n_rot - 1) % n_rot];
            let wn = scratch.witness[(k + 1) % n_rot];
            if [w[0], w[1], wp[0], wn[0], wp[1], wn[1]]
                .iter()
                .any(|&q| q != u32::MAX && self.point_blocks(fr, q as usize, k))
            {
                blocked |= 1 << k;
            }
        }
        if self.nodes.is_empty() {
            return all & !blocked;
        }
        let mut open = all & !blocked;
        while open != 0 {
            let k = open.trailing_zeros() as usize;
            open &= open - 1;
            if let Some(q) = self.blocker(&mut scratch.stack, fr, k) {
                blocked |= 1 << k;
                scratch.witness[k] = [q, scratch.witness[k][0]];
            }
        }
        all & !blocked
    }

    /// A cloud point (index into px/py/pz) inside a box at rotation `k` of the pair with frame
    /// `fr`, or `None`: a traversal of the hierarchy with separating-axis culling.
    fn blocker(&self, stack: &mut Vec<(u32, u8)>, fr: &Frame, k: usize) -> Option<u32> {
        let (c, s) = self.cs[k];
        // The TCP axes in the world: x_k = Zf·c − Yf·s, y = Xf, z_k = Yf·c + Zf·s.
        let xk = [
            fr.z[0] * c - fr.y[0] * s,
            fr.z[1] * c - fr.y[1] * s,
            fr.z[2] * c - fr.y[2] * s,
        ];
        let yk = fr.x;
        let zk = [
            fr.y[0] * c + fr.z[0] * s,
            fr.y[1] * c + fr.z[1] * s,
            fr.y[2] * c + fr.z[2] * s,
        ];
        let (axk, ayk, azk) = (abs3(xk), abs3(yk), abs3(zk));
        // Per box: world centre and world half extents (widened by EPS).
        let mut wc = [[0.0f64; 3]; 3];
        let mut wh = [[0.0f64; 3]; 3];
        for (bi, b) in self.boxes.iter().enumerate() {
            for m in 0..3 {
                wc[bi][m] = fr.mid[m] + xk[m] * b.cx + yk[m] * b.cy + zk[m] * b.cz;
                wh[bi][m] = axk[m] * b.hx + ayk[m] * b.hy + azk[m] * b.hz + EPS;
            }
        }
        let boxes = self.boxes;
        stack.clear();
        stack.push((0, 0b111));
        let mut found = None;
        'walk: while let Some((ni, mut mask)) = stack.pop() {
            let node = &self.nodes[ni as usize];
            let h = &node.half;
            for bi in 0..3 {
                if mask & (1 << bi) == 0 {
                    continue;
                }
                let b = &boxes[bi];
                let d = [
                    node.center[0] - wc[bi][0],
                    node.center[1] - wc[bi][1],
                    node.center[2] - wc[bi][2],
                ];
                // World axes.
                if d[0].abs() > h[0] + wh[bi][0]
                    || d[1].abs() > h[1] + wh[bi][1]
                    || d[2].abs() > h[2] + wh[bi][2]
                {
                    mask &= !(1 << bi);
                    continue;
                }
                // Box axes.
                let px = dot3(&d, &xk).abs();
                let py = dot3(&d, &yk).abs();
                let pz = dot3(&d, &zk).abs();
                let ex = dot3(&axk, h) + EPS;
                let ey = dot3(&ayk, h) + EPS;
                let ez = dot3(&azk, h) + EPS;
                if px > b.hx + ex || py > b.hy + ey || pz > b.hz + ez {
                    mask &= !(1 << bi);
                    continue;
                }
                if px + ex <= b.hx && py + ey <= b.hy && pz + ez <= b.hz {
                    found = Some(node.start);
                    break 'walk;
                }
            }
            if mask == 0 {
                continue;
            }
            if node.leaf {
                let (s0, s1) = (node.start as usize, node.end as usize);
                for q in s0..s1 {
                    let (qa, qb, qe) = fr.local(self.px[q], self.py[q], self.pz[q]);
                    let qz = qb * c + qe * s;
                    let qx = qe * c - qb * s;
                    if boxes
                        .iter()
                        .enumerate()
                        .any(|(bi, b)| mask & (1 << bi) != 0 && b.contains(qx, qa, qz))
                    {
                        found = Some(q as u32);
                        break 'walk;
                    }
                }
            } else {
                stack.push((node.right, mask));
                stack.push((ni + 1, mask));
            }
        }
        found
    }
}

fn check_inputs(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Result<(), LocomoError> {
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
    Ok(())
}

/// For each ordered pair `(i, j)` of cloud indices, the bit mask of collision-free rotations
/// (bit `k` set = rotation `k` of `params.rotations` is free of cloud points and above the
/// table), as [`generate`](super::generate()) uses them; 0 when the pair has no feature frame. The
/// accelerated check; equal to [`free_rotations_brute_force`].
pub fn free_rotations(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
    pairs: &[(usize, usize)],
) -> Result<Vec<u64>, LocomoError> {
    check_inputs(cloud, gripper, params, table_z)?;
    let n = cloud.len();
    if pairs.iter().any(|&(i, j)| i >= n || j >= n) {
        return Err(LocomoError::InvalidParameter("pair index out of range"));
    }
    let col = Collider::new(cloud, gripper, params, table_z);
    let mut scratch = col.scratch();
    let out = pairs
        .iter()
        .map(
            |&(i, j)| match feature_frame(&cloud.points[i], &cloud.normals[i], &cloud.points[j]) {
                Some((mid, f)) => col.free_rotations(&mut scratch, &Frame::new(&mid, &f)),
                None => 0,
            },
        )
        .collect();
    Ok(out)
}

/// The reference for [`free_rotations`]: every cloud point against every open gripper box at
/// every rotation, and the table test, with no acceleration (the definition in the module
/// documentation).
pub fn free_rotations_brute_force(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
    pairs: &[(usize, usize)],
) -> Result<Vec<u64>, LocomoError> {
    check_inputs(cloud, gripper, params, table_z)?;
    let n = cloud.len();
    if pairs.iter().any(|&(i, j)| i >= n || j >= n) {
        return Err(LocomoError::InvalidParameter("pair index out of range"));
    }
    let boxes = gripper.open_boxes();
    let cs = rotation_table(params.rotations);
    let zmin = table_z.map(|z| z + params.table_clearance_m);
    let mut out = Vec::with_capacity(pairs.len());
    for &(i, j) in pairs {
        let Some((mid, f)) = feature_frame(&cloud.points[i], &cloud.normals[i], &cloud.points[j])
        else {
            out.push(0);
            continue;
        };
        let m = f.matrix();
        let xf = m.column(0).into_owned();
        let yf = m.column(1).into_owned();
        let zf = m.column(2).into_owned();
        let mut free = 0u64;
        for (k, &(c, s)) in cs.iter().enumerate() {
            if let Some(zmin) = zmin {
                let rot = tcp_rotation(&f, c, s);
                let row = rot.row(2);
                let low = boxes.iter().any(|b| {
                    let h = b.half_extents();
                    let cz = mid.z + row.dot(&b.center.transpose());
                    let reach = row[0].abs() * h.x + row[1].abs() * h.y + row[2].abs() * h.z;
                    cz - reach < zmin
                });
                if low {
                    continue;
                }
            }
            let hit = cloud.points.iter().any(|q| {
                let dq = q - mid;
                let (qa, qb, qc) = (dq.dot(&xf), dq.dot(&yf), dq.dot(&zf));
                let qz = qb * c + qc * s;
                let qx = qc * c - qb * s;
                boxes.iter().any(|b| {
                    let h = b.half_extents();
                    (qx - b.center.x).abs() <= h.x
                        && (qa - b.center.y).abs() <= h.y
                        && (qz - b.center.z).abs() <= h.z
                })
            });
            if !hit {
                free |= 1 << k;
            }
        }
        out.push(free);
    }
    Ok(out)
}

/// The TCP rotation for the pair frame `f` and rotation `(cos, sin)`: columns
/// `x = cos·Zf − sin·Yf`, `y = Xf`, `z = cos·Yf + sin·Zf`.
pub(crate) fn tcp_rotation(f: &Rotation3<f64>, c: f64, s: f64) -> nalgebra::Matrix3<f64> {
    let m = f.matrix();
    let xf = m.column(0).into_owned();
    let yf = m.column(1).into_owned();
    let zf = m.column(2).into_owned();
    nalgebra::Matrix3::from_columns(&[zf * c - yf * s, xf, yf * c + zf * s])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::locomo::cloud::Label;
    use crate::locomo::pairs::{cone_cos, contact_pairs};
    use nalgebra::Vector3;

    /// The bound before the frame is sound: every pair it says the table blocks at every
    /// rotation has no free rotation in the brute-force definition, on a box resting on the
    /// table and on one just above it; and it decides a large share of the pairs.
    #[test]
    fn the_table_bound_before_the_frame_only_drops_blocked_pairs() {
        let gripper = ParallelGripper::franka_hand();
        for (z0, clearance) in [(0.025, 0.0), (0.03, 0.004), (0.06, 0.0)] {
            let mut cloud = PointCloud::new();
            cloud.push_box_faces(
                Vector3::new(0.0, 0.0, z0),
                Vector3::new(0.03, 0.05, 0.025),
                0.006,
                Label::Object(0),
            );
            let params = LocomoParams {
                table_clearance_m: clearance,
                ..LocomoParams::default()
            };
            let all: Vec<usize> = (0..cloud.len()).collect();
            let pairs = contact_pairs(&cloud, &all, 0.002, 0.08, cone_cos(1.0));
            let col = Collider::new(&cloud, &gripper, &params, Some(0.0));
            let dropped: Vec<(usize, usize)> = pairs
                .iter()
                .copied()
                .filter(|&(i, j)| {
                    let (p1, p2) = (&cloud.points[i], &cloud.points[j]);
                    let d = p2 - p1;
                    col.table_blocks_every_rotation((p1.z + p2.z) * 0.5, d.z / d.norm())
                })
                .collect();
            let free =
                free_rotations_brute_force(&cloud, &gripper, &params, Some(0.0), &dropped).unwrap();
            assert!(free.iter().all(|&m| m == 0), "box at z {z0}");
            if z0 < 0.05 {
                assert!(
                    dropped.len() * 4 > pairs.len(),
                    "box at z {z0}: {} of {} pairs dropped",
                    dropped.len(),
                    pairs.len()
                );
            }
            // Without a table nothing is dropped.
            let no_table = Collider::new(&cloud, &gripper, &params, None);
            assert!(!no_table.table_blocks_every_rotation(0.0, 0.0));
        }
    }
}
