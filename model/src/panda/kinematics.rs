//! Forward kinematics and geometric Jacobians.

use super::{Data, FrameId, Jacobian, JointVector, Model, NQ};
use crate::se3::Transform;
use nalgebra::{Isometry3, Matrix3, SMatrix, Vector3};

/// Forward kinematics of every frame: fills `data.world_from_frame`.
///
/// Modified DH (panda.md): `world_from_link_i = world_from_link_{i-1} · RotX(alpha) · TransX(a)
/// · RotZ(q_i) · TransZ(d)`; then flange, hand and TCP as fixed transforms of link 7. The
/// joints' sines and cosines come from [`crate::trig::sin_cos_array`] (within 2⁻⁵³ of libm's,
/// all seven at once in vector registers).
pub fn fk(model: &Model, data: &mut Data, q: &JointVector) {
    avx2_dispatch!(fk_impl(model: &Model, data: &mut Data, q: &JointVector) -> ())
}

#[inline(always)]
pub(super) fn fk_impl(model: &Model, data: &mut Data, q: &JointVector) {
    let (sn, cs) = super::dynamics::joint_sin_cos(q);
    fk_with(model, data, |i| (sn[i], cs[i]))
}

/// [`fk`] with the joints' `(sin, cos)` from `sin_cos(i)`. Link 1's pose is its DH transform
/// (the base frame is the world's), and the flange, hand and TCP come from link 7 each by one
/// fixed transform (the model's `link7_from_*`, not a chain of three).
#[inline(always)]
pub(super) fn fk_with(model: &Model, data: &mut Data, sin_cos: impl Fn(usize) -> (f64, f64)) {
    let mut world_from_prev = model.dh[0].parent_from_link_sin_cos(sin_cos(0));
    data.world_from_frame[0] = world_from_prev;
    for i in 1..NQ {
        world_from_prev = compose_dh(&world_from_prev, &model.dh[i], sin_cos(i));
        data.world_from_frame[i] = world_from_prev;
    }
    let [link7_from_hand, link7_from_tcp] = model.link7_from_hand_tcp();
    data.world_from_frame[7] = world_from_prev.compose(&model.link7_from_flange);
    data.world_from_frame[8] = world_from_prev.compose(link7_from_hand);
    data.world_from_frame[9] = world_from_prev.compose(link7_from_tcp);
}

/// `world_from_prev · RotX(α) TransX(a) RotZ(q) TransZ(d)` without forming the DH matrix:
/// `A = R RotX(α)` touches columns 2 and 3, `A RotZ(q)` columns 1 and 2, and the translation is
/// `t + R (a, -d sin α, d cos α)`.
#[inline(always)]
pub(super) fn compose_dh(prev: &Transform, row: &super::DhRow, (s, c): (f64, f64)) -> Transform {
    let r = &prev.rotation;
    let (r1, r2, r3) = (r.column(0), r.column(1), r.column(2));
    let origin = row.origin_in_parent();
    let (sa, ca) = row.sin_cos_alpha();
    let a2 = r2 * ca + r3 * sa;
    let a3 = r3 * ca - r2 * sa;
    let col1 = r1 * c + a2 * s;
    let col2 = a2 * c - r1 * s;
    Transform {
        rotation: Matrix3::from_columns(&[col1, col2, a3]),
        translation: prev.translation + r1 * origin.x + r2 * origin.y + r3 * origin.z,
    }
}

/// The TCP pose after [`fk`], as an isometry.
pub fn tcp_pose(data: &Data) -> Isometry3<f64> {
    data.world_from_frame[9].to_isometry()
}

/// Geometric Jacobian of a point given in the base frame, moving with link `link` (0..=7).
/// Requires a prior [`fk`]. Columns of joints beyond `link` are zero.
///
/// For revolute joint j with world axis `z_j` through `o_j`: `J_v = z_j × (p - o_j)`, `J_w = z_j`.
#[inline]
pub fn point_jacobian(data: &Data, link: usize, world_point: &Vector3<f64>) -> Jacobian {
    let mut jac = Jacobian::zeros();
    point_jacobian_into(data, link, world_point, &mut jac);
    jac
}

/// [`point_jacobian`] written into `jac` (every entry overwritten), for loops that keep one
/// Jacobian buffer, as Pinocchio's `computeFrameJacobian` does.
#[inline]
pub fn point_jacobian_into(
    data: &Data,
    link: usize,
    world_point: &Vector3<f64>,
    jac: &mut Jacobian,
) {
    let n = link.min(NQ);
    // Column-major storage: column j is elements 6j..6j+6.
    let cols = jac.as_mut_slice();
    for (j, frame) in data.world_from_frame[..n].iter().enumerate() {
        let r = &frame.rotation;
        let axis = Vector3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]);
        let lin = axis.cross(&(world_point - frame.translation));
        cols[6 * j..6 * j + 6].copy_from_slice(&[lin.x, lin.y, lin.z, axis.x, axis.y, axis.z]);
    }
    cols[6 * n..].fill(0.0);
}

/// [`frame_jacobian`] written into `jac`.
#[inline]
pub fn frame_jacobian_into(data: &Data, frame: FrameId, jac: &mut Jacobian) {
    match frame.index() {
        Some(idx) => {
            let p = data.world_from_frame[idx].translation;
            point_jacobian_into(data, frame.link(), &p, jac)
        }
        None => jac.fill(0.0),
    }
}

/// Geometric Jacobian of a frame's origin (6×7, linear rows first, base frame).
/// Requires a prior [`fk`]. `FrameId::Link(i)` outside 1..=7 gives a zero Jacobian.
pub fn frame_jacobian(data: &Data, frame: FrameId) -> Jacobian {
    match frame.index() {
        Some(idx) => point_jacobian(data, frame.link(), &data.world_from_frame[idx].translation),
        None => Jacobian::zeros(),
    }
}

/// World positions of the model's body points (seed 000 §II.A), after [`fk`].
/// Writes into `out`, which is cleared first.
pub fn body_points(model: &Model, data: &Data, out: &mut Vec<Vector3<f64>>) {
    out.clear();
    out.extend(model.body_points.iter().map(|bp| {
        data.world_from_link(bp.link)
            .transform_point(&bp.offset_in_link_m)
    }));
}

/// Linear (3×7) Jacobian of body point `index`, after [`fk`]; `None` for a bad index.
pub fn body_point_jacobian(
    model: &Model,
    data: &Data,
    index: usize,
) -> Option<SMatrix<f64, 3, NQ>> {
    let bp = model.body_points.get(index)?;
    let p = data
        .world_from_link(bp.link)
        .transform_point(&bp.offset_in_link_m);
    let jac = point_jacobian(data, bp.link, &p);
    Some(jac.fixed_rows::<3>(0).into_owned())
}
