//! Rigid-body dynamics of the arm (fixed base, modified DH link frames).
//!
//! `tau = M(q) qdd + c(q, qd) + g(q)` (friction separate, [`friction`]). RNEA follows Craig's
//! outward/inward recursion in link frames; CRBA builds `M` from composite rigid bodies.
//! The two are independent algorithms, cross-checked in the tests.

use super::{Data, JointVector, MassMatrix, Model, NQ};
use nalgebra::{Matrix3, Vector3};

/// Recursive Newton–Euler inverse dynamics with the model's gravity:
/// `tau = M qdd + c + g`. Fills `data.parent_from_link`.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> JointVector {
    rnea_with_gravity(model, data, q, qd, qdd, &model.gravity_m_per_s2)
}

/// Coriolis and centrifugal torques `c(q, qd) = C(q, qd) qd`: RNEA with zero gravity and qdd.
pub fn coriolis(model: &Model, data: &mut Data, q: &JointVector, qd: &JointVector) -> JointVector {
    rnea_with_gravity(model, data, q, qd, &JointVector::zeros(), &Vector3::zeros())
}

/// Gravity torques `g(q)`: RNEA at rest.
pub fn gravity(model: &Model, data: &mut Data, q: &JointVector) -> JointVector {
    let zero = JointVector::zeros();
    rnea_with_gravity(model, data, q, &zero, &zero, &model.gravity_m_per_s2)
}

/// Joint friction torques of Gaz et al. 2019 at joint velocities `qd` (N·m).
pub fn friction(model: &Model, qd: &JointVector) -> JointVector {
    JointVector::from_fn(|i, _| model.friction[i].torque(qd[i]))
}

/// Potential energy `U(q) = -sum_i m_i g · p_ci` (J), whose gradient is `g(q)`.
pub fn potential_energy(model: &Model, data: &mut Data, q: &JointVector) -> f64 {
    super::fk(model, data, q);
    (0..NQ)
        .map(|i| {
            let com = data.world_from_frame[i].transform_point(&model.links[i].com_m);
            -model.links[i].mass_kg * model.gravity_m_per_s2.dot(&com)
        })
        .sum()
}

fn rnea_with_gravity(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
    gravity: &Vector3<f64>,
) -> JointVector {
    let z = Vector3::z();
    // Outward recursion: velocities and accelerations in link frames.
    let mut omega_prev = Vector3::zeros();
    let mut omega_dot_prev = Vector3::zeros();
    // The base accelerates upward at -g, which adds gravity to every link (Craig §6.5).
    let mut v_dot_prev = -gravity;
    for i in 0..NQ {
        let x = model.dh[i].parent_from_link(q[i]);
        data.parent_from_link[i] = x;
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
        data.force[i] = vc_dot * link.mass_kg;
        let i_omega = link.inertia_com * omega;
        data.moment[i] = link.inertia_com * omega_dot + omega.cross(&i_omega);
        data.omega[i] = omega;
        data.omega_dot[i] = omega_dot;
        data.v_dot[i] = v_dot;
        omega_prev = omega;
        omega_dot_prev = omega_dot;
        v_dot_prev = v_dot;
    }
    // Inward recursion: forces and moments, joint torques.
    let mut tau = JointVector::zeros();
    let mut f_next = Vector3::zeros();
    let mut n_next = Vector3::zeros();
    for i in (0..NQ).rev() {
        let c = model.links[i].com_m;
        let (f_child, n_child) = if i + 1 < NQ {
            let x = &data.parent_from_link[i + 1];
            let f = x.rotation * f_next;
            (f, x.rotation * n_next + x.translation.cross(&f))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let f = data.force[i] + f_child;
        let n = data.moment[i] + n_child + c.cross(&data.force[i]);
        tau[i] = n.z;
        f_next = f;
        n_next = n;
    }
    tau
}

/// Composite rigid body algorithm: the joint-space mass matrix `M(q)`, symmetric positive
/// definite. Stored in `data.mass_matrix` and returned.
///
/// Each composite body is kept as (mass, first moment `h = m c`, inertia about the frame
/// origin) in its link frame, and folded into the parent with
/// `I' = R I Rᵀ - m [p]×[p]× - [p]×[R h]× - [R h]×[p]×` (expanded without skew matrices).
pub fn crba(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    for i in 0..NQ {
        data.parent_from_link[i] = model.dh[i].parent_from_link(q[i]);
        let link = &model.links[i];
        let c = link.com_m;
        data.composite_mass[i] = link.mass_kg;
        data.composite_first_moment[i] = c * link.mass_kg;
        // I_O = I_c - m [c]×[c]× = I_c + m (|c|² I - c cᵀ).
        data.composite_inertia[i] = link.inertia_com
            + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * link.mass_kg;
    }
    for i in (1..NQ).rev() {
        let x = data.parent_from_link[i];
        let m = data.composite_mass[i];
        let rh = x.rotation * data.composite_first_moment[i];
        let p = x.translation;
        // With [a]×[b]× = b aᵀ - (a·b) I:
        // -m[p]×[p]× - [p]×[Rh]× - [Rh]×[p]× = m(|p|² I - p pᵀ) + 2(p·Rh) I - Rh pᵀ - p Rhᵀ.
        let inertia: Matrix3<f64> = x.rotation * data.composite_inertia[i] * x.rotation.transpose()
            + Matrix3::identity() * (m * p.norm_squared() + 2.0 * p.dot(&rh))
            - p * (p * m + rh).transpose()
            - rh * p.transpose();
        data.composite_mass[i - 1] += m;
        data.composite_first_moment[i - 1] += rh + x.translation * m;
        data.composite_inertia[i - 1] += inertia;
    }
    let z = Vector3::z();
    for i in 0..NQ {
        // Force of composite i moving with unit rate about its joint axis.
        let mut f = z.cross(&data.composite_first_moment[i]);
        let mut n = data.composite_inertia[i].column(2).into_owned();
        data.mass_matrix[(i, i)] = n.z;
        let mut j = i;
        while j > 0 {
            let x = &data.parent_from_link[j];
            let f_parent = x.rotation * f;
            n = x.rotation * n + x.translation.cross(&f_parent);
            f = f_parent;
            j -= 1;
            data.mass_matrix[(i, j)] = n.z;
            data.mass_matrix[(j, i)] = n.z;
        }
    }
    data.mass_matrix
}

/// Forward dynamics: the joint accelerations of `(M(q) + added_inertia) qdd = tau - c(q, qd) -
/// g(q) - friction(qd)`, with `M` from [`crba`] and `c + g` from one [`rnea`] at `qdd = 0`
/// (the trial loop's integrator, semi-implicit Euler, calls this once per arm and tick).
/// `added_inertia` is a symmetric positive semi-definite joint-space inertia carried along,
/// e.g. the operator's hand mass `J_vᵀ m_h J_v`. `None` when the matrix is not positive definite
/// (never for the Panda's identified parameters). Fills `data.mass_matrix` with `M(q)` alone and
/// `data.bias` with `c + g`.
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
    added_inertia: Option<&MassMatrix>,
) -> Option<JointVector> {
    let bias = rnea(model, data, q, qd, &JointVector::zeros());
    data.bias = bias;
    let mut m = crba(model, data, q);
    if let Some(a) = added_inertia {
        m += a;
    }
    let rhs = tau - bias - friction(model, qd);
    let chol = nalgebra::Cholesky::new(m)?;
    Some(chol.solve(&rhs))
}
