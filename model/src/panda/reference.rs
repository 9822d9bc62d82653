//! The straightforward forms the kinematics and dynamics had before issue 22 (libm's
//! `sin_cos`, 3×3 link rotations, nalgebra-order Cholesky), kept as test oracles and as the
//! baseline of the benchmarks (`model/benches/panda.rs`). Nothing in the workspace calls them
//! outside tests and benchmarks.
//!
//! They compute the same quantities as [`super::fk`], [`super::rnea`], [`super::crba`] and
//! [`super::forward_dynamics`] by other floating-point operations; the tests compare them on
//! random states (agreement to a few units of 2⁻⁵³ of the largest magnitude).

use super::{Data, DhRow, JointVector, MassMatrix, Model, NQ};
use crate::linalg::Cholesky;
use crate::se3::Transform;
use nalgebra::{Matrix3, Vector3};

/// `parent_from_link` at joint angle `q_rad` with libm's `sin_cos`:
/// `RotX(α) RotZ(q) = [[c, -s, 0], [cα s, cα c, -sα], [sα s, sα c, cα]]`.
#[inline(always)]
fn parent_from_link(row: &DhRow, q_rad: f64) -> Transform {
    let (s, c) = q_rad.sin_cos();
    let (sa, ca) = row.sin_cos_alpha();
    Transform {
        rotation: Matrix3::new(c, -s, 0.0, ca * s, ca * c, -sa, sa * s, sa * c, ca),
        translation: Vector3::new(row.a_prev_m, -row.d_m * sa, row.d_m * ca),
    }
}

/// Forward kinematics of every frame with libm's `sin_cos` (the previous [`super::fk`]).
pub fn fk(model: &Model, data: &mut Data, q: &JointVector) {
    avx2_dispatch!(fk_impl(model: &Model, data: &mut Data, q: &JointVector) -> ())
}

#[inline(always)]
fn fk_impl(model: &Model, data: &mut Data, q: &JointVector) {
    let mut world_from_prev = Transform::IDENTITY;
    for i in 0..NQ {
        world_from_prev =
            super::kinematics::compose_dh(&world_from_prev, &model.dh[i], q[i].sin_cos());
        data.world_from_frame[i] = world_from_prev;
    }
    let world_from_flange = world_from_prev.compose(&model.link7_from_flange);
    let world_from_hand = world_from_flange.compose(&model.flange_from_hand);
    data.world_from_frame[7] = world_from_flange;
    data.world_from_frame[8] = world_from_hand;
    data.world_from_frame[9] = world_from_hand.compose(&model.hand_from_tcp);
}

/// Recursive Newton–Euler, Craig's outward/inward recursion with 3×3 link rotations (the
/// previous [`super::rnea`]).
pub fn rnea(model: &Model, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> JointVector {
    avx2_dispatch!(rnea_impl(
        model: &Model,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> JointVector)
}

#[inline(always)]
fn rnea_impl(model: &Model, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> JointVector {
    let mut x = [Transform::IDENTITY; NQ];
    rnea_transforms(model, q, qd, qdd, &mut x)
}

#[inline(always)]
fn rnea_transforms(
    model: &Model,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
    links_out: &mut [Transform; NQ],
) -> JointVector {
    let gravity = &model.gravity_m_per_s2;
    let z = Vector3::z();
    let mut force = [Vector3::<f64>::zeros(); NQ];
    let mut moment = [Vector3::<f64>::zeros(); NQ];
    let mut omega_prev = Vector3::zeros();
    let mut omega_dot_prev = Vector3::zeros();
    // The base accelerates upward at -g, which adds gravity to every link (Craig §6.5).
    let mut v_dot_prev = -gravity;
    for i in 0..NQ {
        let x = parent_from_link(&model.dh[i], q[i]);
        links_out[i] = x;
        let rt = x.rotation.transpose();
        let p = x.translation;
        let omega_in = rt * omega_prev;
        let omega = omega_in + z * qd[i];
        let omega_dot = rt * omega_dot_prev + omega_in.cross(&(z * qd[i])) + z * qdd[i];
        let v_dot =
            rt * (omega_dot_prev.cross(&p) + omega_prev.cross(&omega_prev.cross(&p)) + v_dot_prev);
        let link = &model.links[i];
        let c = link.com_m;
        let vc_dot = omega_dot.cross(&c) + omega.cross(&omega.cross(&c)) + v_dot;
        force[i] = vc_dot * link.mass_kg;
        let i_omega = link.inertia_com * omega;
        moment[i] = link.inertia_com * omega_dot + omega.cross(&i_omega);
        omega_prev = omega;
        omega_dot_prev = omega_dot;
        v_dot_prev = v_dot;
    }
    let mut tau = JointVector::zeros();
    let mut f_next = Vector3::zeros();
    let mut n_next = Vector3::zeros();
    for i in (0..NQ).rev() {
        let c = model.links[i].com_m;
        let (f_child, n_child) = if i + 1 < NQ {
            let x = &links_out[i + 1];
            let f = x.rotation * f_next;
            (f, x.rotation * n_next + x.translation.cross(&f))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let f = force[i] + f_child;
        let n = moment[i] + n_child + c.cross(&force[i]);
        tau[i] = n.z;
        f_next = f;
        n_next = n;
    }
    tau
}

/// Composite rigid bodies with 3×3 rotations (the previous [`super::crba`]).
pub fn crba(model: &Model, q: &JointVector) -> MassMatrix {
    avx2_dispatch!(crba_impl(model: &Model, q: &JointVector) -> MassMatrix)
}

#[inline(always)]
fn crba_impl(model: &Model, q: &JointVector) -> MassMatrix {
    let x: [Transform; NQ] = std::array::from_fn(|i| parent_from_link(&model.dh[i], q[i]));
    crba_transforms(model, &x)
}

#[inline(always)]
fn crba_transforms(model: &Model, parent_from_link: &[Transform; NQ]) -> MassMatrix {
    let mut mass = [0.0; NQ];
    let mut first_moment = [Vector3::zeros(); NQ];
    let mut inertia = [Matrix3::zeros(); NQ];
    for i in 0..NQ {
        let link = &model.links[i];
        let c = link.com_m;
        mass[i] = link.mass_kg;
        first_moment[i] = c * link.mass_kg;
        inertia[i] = link.inertia_com
            + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * link.mass_kg;
    }
    for i in (1..NQ).rev() {
        let x = parent_from_link[i];
        let m = mass[i];
        let rh = x.rotation * first_moment[i];
        let p = x.translation;
        let folded: Matrix3<f64> = x.rotation * inertia[i] * x.rotation.transpose()
            + Matrix3::identity() * (m * p.norm_squared() + 2.0 * p.dot(&rh))
            - p * (p * m + rh).transpose()
            - rh * p.transpose();
        mass[i - 1] += m;
        first_moment[i - 1] += rh + x.translation * m;
        inertia[i - 1] += folded;
    }
    let z = Vector3::z();
    let mut mm = MassMatrix::zeros();
    for i in 0..NQ {
        let mut f = z.cross(&first_moment[i]);
        let mut n = inertia[i].column(2).into_owned();
        mm[(i, i)] = n.z;
        let mut j = i;
        while j > 0 {
            let x = &parent_from_link[j];
            let f_parent = x.rotation * f;
            n = x.rotation * n + x.translation.cross(&f_parent);
            f = f_parent;
            j -= 1;
            mm[(i, j)] = n.z;
            mm[(j, i)] = n.z;
        }
    }
    mm
}

/// `(M + added) qdd = tau - c - g - friction` by the reference CRBA on the reference RNEA's
/// link transforms and nalgebra-order Cholesky (the previous [`super::forward_dynamics`]).
pub fn forward_dynamics(
    model: &Model,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
    added_inertia: Option<&MassMatrix>,
) -> Option<JointVector> {
    avx2_dispatch!(forward_dynamics_impl(
        model: &Model,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        added_inertia: Option<&MassMatrix>,
    ) -> Option<JointVector>)
}

#[inline(always)]
fn forward_dynamics_impl(
    model: &Model,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
    added_inertia: Option<&MassMatrix>,
) -> Option<JointVector> {
    let mut x = [Transform::IDENTITY; NQ];
    let bias = rnea_transforms(model, q, qd, &JointVector::zeros(), &mut x);
    let mut m = crba_transforms(model, &x);
    if let Some(a) = added_inertia {
        m += a;
    }
    let rhs = tau - bias - super::friction(model, qd);
    let chol = Cholesky::<NQ>::new(&m)?;
    Some(chol.solve(&rhs))
}
