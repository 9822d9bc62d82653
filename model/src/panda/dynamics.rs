//! Rigid-body dynamics of the arm (fixed base, modified DH link frames).
//!
//! `tau = M(q) qdd + c(q, qd) + g(q)` (friction separate, [`friction`]). RNEA follows Craig's
//! outward/inward recursion in link frames; CRBA builds `M` from composite rigid bodies.
//! The two are independent algorithms, cross-checked in the tests.

use super::{Data, JointVector, MassMatrix, Model, NQ};
use crate::linalg::Cholesky;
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
    avx2_dispatch!(rnea_with_gravity_impl(
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
        gravity: &Vector3<f64>,
    ) -> JointVector)
}

#[inline(always)]
fn rnea_with_gravity_impl(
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
    avx2_dispatch!(crba_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix)
}

#[inline(always)]
fn crba_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    for i in 0..NQ {
        data.parent_from_link[i] = model.dh[i].parent_from_link(q[i]);
    }
    crba_with_transforms(model, data)
}

/// [`crba`] from the `data.parent_from_link` of the configuration (as [`rnea`] leaves them).
#[inline(always)]
fn crba_with_transforms(model: &Model, data: &mut Data) -> MassMatrix {
    for i in 0..NQ {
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
    avx2_dispatch!(forward_dynamics_impl(
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        added_inertia: Option<&MassMatrix>,
    ) -> Option<JointVector>)
}

#[inline(always)]
fn forward_dynamics_impl(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
    added_inertia: Option<&MassMatrix>,
) -> Option<JointVector> {
    let bias = rnea_with_gravity_impl(
        model,
        data,
        q,
        qd,
        &JointVector::zeros(),
        &model.gravity_m_per_s2,
    );
    data.bias = bias;
    // RNEA left the link transforms of q in `data`: CRBA reuses them (the same values).
    let mut m = crba_with_transforms(model, data);
    if let Some(a) = added_inertia {
        m += a;
    }
    let rhs = tau - bias - friction(model, qd);
    // nalgebra's Cholesky factor and solve, operation for operation (bit-identical, tested).
    let chol = Cholesky::<NQ>::new(&m)?;
    Some(chol.solve(&rhs))
}

/// Articulated-body algorithm (Featherstone, *Rigid Body Dynamics Algorithms*, Table 7.1):
/// the rigid-body forward dynamics `qdd = M(q)⁻¹ (tau - c(q, qd) - g(q))` in three passes over
/// the chain, O(n), without forming `M`. Friction is not included (pass `tau - friction(model,
/// qd)` to match [`forward_dynamics`], which subtracts it). Not what the trial loop integrates
/// (that is `forward_dynamics`' CRBA + Cholesky); the tests check the two agree to ~1e-12.
///
/// Specialised for this chain of revolute joints about the z axis of modified-DH link frames.
/// Spatial quantities are pairs of 3-vectors in the link frame (angular or moment about the link
/// origin first), articulated inertias 3×3 blocks `[[A, B], [Bᵀ, C]]` (`A`, `C` symmetric).
/// The joint motion subspace is `S = (e_z, 0)`, so `U = I^A S` is column z of `I^A`, `D` its
/// `A_zz`, and `I^a = I^A - U Uᵀ / D` has a zero row and column z. The link transform is split
/// as `parent_from_link = RotX(α) · Trans(a, 0, d) · RotZ(q)` (`TransZ(d)` commutes with
/// `RotZ(q)`), so each change of frame is a planar rotation about z, a shift with two non-zero
/// components and a planar rotation about x: no 3×3 or 6×6 matrix products. The joint angles'
/// sines and cosines come from [`crate::trig::sin_cos`] (libm's within 2⁻⁵³). Gravity enters as
/// the base accelerating at `-g`. The scratch lives in `data.aba`; nothing is allocated.
pub fn aba(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    avx2_dispatch!(aba_impl(
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
    ) -> JointVector)
}

#[inline(always)]
fn aba_impl(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    let s = &mut data.aba;
    // Pass 1, outward: velocities, velocity-product accelerations c = v ×ₘ S qd, rigid-body
    // inertias and bias forces v ×* I v.
    let mut w_p = [0.0; 3];
    let mut v_p = [0.0; 3];
    for i in 0..NQ {
        let (sn, cs) = crate::trig::sin_cos(q[i]);
        s.sc[i] = (sn, cs);
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        // Into the intermediate frame (RotX(α)ᵀ), the velocity moved to the link origin t.
        let wi = [w_p[0], ca * w_p[1] + sa * w_p[2], ca * w_p[2] - sa * w_p[1]];
        let vi0 = v_p[0];
        let vi1 = ca * v_p[1] + sa * v_p[2];
        let vi2 = ca * v_p[2] - sa * v_p[1];
        // + wi × t, t = (a, 0, d).
        let vi = [
            vi0 + wi[1] * d,
            vi1 + wi[2] * a - wi[0] * d,
            vi2 - wi[1] * a,
        ];
        // Into the link frame (RotZ(q)ᵀ), plus the joint's own rate.
        let w = [
            cs * wi[0] + sn * wi[1],
            cs * wi[1] - sn * wi[0],
            wi[2] + qd[i],
        ];
        let v = [cs * vi[0] + sn * vi[1], cs * vi[1] - sn * vi[0], vi[2]];
        s.c[i] = [w[1] * qd[i], -w[0] * qd[i], v[1] * qd[i], -v[0] * qd[i]];
        // Rigid-body inertia about the link origin: A = I_c + m (|c|² 1 - c cᵀ), B = [h]×,
        // C = m 1, h = m c.
        let link = &model.links[i];
        let (m, c, ic) = (link.mass_kg, link.com_m, &link.inertia_com);
        let h = [m * c.x, m * c.y, m * c.z];
        let ia = Sym3 {
            xx: ic[(0, 0)] + m * (c.y * c.y + c.z * c.z),
            yy: ic[(1, 1)] + m * (c.x * c.x + c.z * c.z),
            zz: ic[(2, 2)] + m * (c.x * c.x + c.y * c.y),
            xy: ic[(0, 1)] - m * c.x * c.y,
            xz: ic[(0, 2)] - m * c.x * c.z,
            yz: ic[(1, 2)] - m * c.y * c.z,
        };
        // Momentum: L = A w + h × v, P = m v - h × w; bias: (w × L + v × P, w × P).
        let hv = cross(&h, &v);
        let hw = cross(&h, &w);
        let l = add(&ia.mul(&w), &hv);
        let p = [m * v[0] - hw[0], m * v[1] - hw[1], m * v[2] - hw[2]];
        s.pn[i] = add(&cross(&w, &l), &cross(&v, &p));
        s.pf[i] = cross(&w, &p);
        s.ia_a[i] = ia;
        s.ia_b[i] = [[0.0, -h[2], h[1]], [h[2], 0.0, -h[0]], [-h[1], h[0], 0.0]];
        s.ia_c[i] = Sym3 {
            xx: m,
            yy: m,
            zz: m,
            xy: 0.0,
            xz: 0.0,
            yz: 0.0,
        };
        w_p = w;
        v_p = v;
    }
    // Pass 2, inward: articulated-body inertias and bias forces, folded into the parents.
    for i in (0..NQ).rev() {
        let (ab, bb, cb) = (s.ia_a[i], s.ia_b[i], s.ia_c[i]);
        let ua = [ab.xz, ab.yz, ab.zz];
        let ul = bb[2];
        let dd = ab.zz;
        let u = tau[i] - s.pn[i][2];
        s.u[i] = [ua[0], ua[1], ua[2], ul[0], ul[1], ul[2]];
        s.d[i] = dd;
        s.tau_u[i] = u;
        if i == 0 {
            break;
        }
        let inv_d = 1.0 / dd;
        let (ga, gl) = (
            [ua[0] * inv_d, ua[1] * inv_d],
            [ul[0] * inv_d, ul[1] * inv_d, ul[2] * inv_d],
        );
        // I^a = I^A - U Uᵀ / D: A keeps its xy block, B its rows x and y.
        let a2 = [
            ab.xx - ga[0] * ua[0],
            ab.xy - ga[0] * ua[1],
            ab.yy - ga[1] * ua[1],
        ];
        let b2 = [
            [
                bb[0][0] - ga[0] * ul[0],
                bb[0][1] - ga[0] * ul[1],
                bb[0][2] - ga[0] * ul[2],
            ],
            [
                bb[1][0] - ga[1] * ul[0],
                bb[1][1] - ga[1] * ul[1],
                bb[1][2] - ga[1] * ul[2],
            ],
        ];
        let c2 = Sym3 {
            xx: cb.xx - gl[0] * ul[0],
            yy: cb.yy - gl[1] * ul[1],
            zz: cb.zz - gl[2] * ul[2],
            xy: cb.xy - gl[0] * ul[1],
            xz: cb.xz - gl[0] * ul[2],
            yz: cb.yz - gl[1] * ul[2],
        };
        // p^a = p^A + I^a c + U u / D, with c = (cx, cy, 0, lx, ly, 0).
        let [cx, cy, lx, ly] = s.c[i];
        let ud = u * inv_d;
        let pn = [
            s.pn[i][0] + a2[0] * cx + a2[1] * cy + b2[0][0] * lx + b2[0][1] * ly + ua[0] * ud,
            s.pn[i][1] + a2[1] * cx + a2[2] * cy + b2[1][0] * lx + b2[1][1] * ly + ua[1] * ud,
            s.pn[i][2] + ua[2] * ud,
        ];
        let pf = [
            s.pf[i][0] + b2[0][0] * cx + b2[1][0] * cy + c2.xx * lx + c2.xy * ly + ul[0] * ud,
            s.pf[i][1] + b2[0][1] * cx + b2[1][1] * cy + c2.xy * lx + c2.yy * ly + ul[1] * ud,
            s.pf[i][2] + b2[0][2] * cx + b2[1][2] * cy + c2.xz * lx + c2.yz * ly + ul[2] * ud,
        ];
        // Into the parent, 1: RotZ(q), M -> R M Rᵀ.
        let (sn, cs) = s.sc[i];
        let (u0, u1) = (cs * a2[0] - sn * a2[1], cs * a2[1] - sn * a2[2]);
        let (w0, w1) = (sn * a2[0] + cs * a2[1], sn * a2[1] + cs * a2[2]);
        let a3 = Sym3 {
            xx: u0 * cs - u1 * sn,
            xy: u0 * sn + u1 * cs,
            yy: w0 * sn + w1 * cs,
            xz: 0.0,
            yz: 0.0,
            zz: 0.0,
        };
        let r0 = [
            cs * b2[0][0] - sn * b2[1][0],
            cs * b2[0][1] - sn * b2[1][1],
            cs * b2[0][2] - sn * b2[1][2],
        ];
        let r1 = [
            sn * b2[0][0] + cs * b2[1][0],
            sn * b2[0][1] + cs * b2[1][1],
            sn * b2[0][2] + cs * b2[1][2],
        ];
        let mut b3 = [
            [r0[0] * cs - r0[1] * sn, r0[0] * sn + r0[1] * cs, r0[2]],
            [r1[0] * cs - r1[1] * sn, r1[0] * sn + r1[1] * cs, r1[2]],
            [0.0, 0.0, 0.0],
        ];
        let c3 = c2.rot_z(sn, cs);
        let f3 = [cs * pf[0] - sn * pf[1], sn * pf[0] + cs * pf[1], pf[2]];
        let n3 = [cs * pn[0] - sn * pn[1], sn * pn[0] + cs * pn[1], pn[2]];
        // 2: the shift by t = (a, 0, d), P = [t]×: B += P C, A += P Kᵀ + K Pᵀ with
        // K = B + P C / 2 (= A + P Bᵀ - B P - P C P), n += t × f.
        let row = &model.dh[i];
        let (a, d) = (row.a_prev_m, row.d_m);
        let (sa, ca) = row.sin_cos_alpha();
        let cr = c3.rows();
        let e = [
            [-d * cr[1][0], -d * cr[1][1], -d * cr[1][2]],
            [
                d * cr[0][0] - a * cr[2][0],
                d * cr[0][1] - a * cr[2][1],
                d * cr[0][2] - a * cr[2][2],
            ],
            [a * cr[1][0], a * cr[1][1], a * cr[1][2]],
        ];
        let mut k = [[0.0; 3]; 3];
        for r in 0..3 {
            for col in 0..3 {
                k[r][col] = b3[r][col] + 0.5 * e[r][col];
                b3[r][col] += e[r][col];
            }
        }
        let a4 = Sym3 {
            xx: a3.xx - 2.0 * d * k[0][1],
            yy: a3.yy + 2.0 * (d * k[1][0] - a * k[1][2]),
            zz: 2.0 * a * k[2][1],
            xy: a3.xy + d * (k[0][0] - k[1][1]) - a * k[0][2],
            xz: a * k[0][1] - d * k[2][1],
            yz: d * k[2][0] + a * (k[1][1] - k[2][2]),
        };
        let n4 = [
            n3[0] - d * f3[1],
            n3[1] + d * f3[0] - a * f3[2],
            n3[2] + a * f3[1],
        ];
        // 3: RotX(α).
        let pa = &mut s.ia_a[i - 1];
        pa.add_assign(&a4.rot_x(sa, ca));
        let rb = [
            b3[0],
            [
                ca * b3[1][0] - sa * b3[2][0],
                ca * b3[1][1] - sa * b3[2][1],
                ca * b3[1][2] - sa * b3[2][2],
            ],
            [
                sa * b3[1][0] + ca * b3[2][0],
                sa * b3[1][1] + ca * b3[2][1],
                sa * b3[1][2] + ca * b3[2][2],
            ],
        ];
        let pb = &mut s.ia_b[i - 1];
        for (r, row) in rb.iter().enumerate() {
            pb[r][0] += row[0];
            pb[r][1] += ca * row[1] - sa * row[2];
            pb[r][2] += sa * row[1] + ca * row[2];
        }
        s.ia_c[i - 1].add_assign(&c3.rot_x(sa, ca));
        let pn = &mut s.pn[i - 1];
        pn[0] += n4[0];
        pn[1] += ca * n4[1] - sa * n4[2];
        pn[2] += sa * n4[1] + ca * n4[2];
        let pf = &mut s.pf[i - 1];
        pf[0] += f3[0];
        pf[1] += ca * f3[1] - sa * f3[2];
        pf[2] += sa * f3[1] + ca * f3[2];
    }
    // Pass 3, outward: spatial accelerations (the base's is -g) and joint accelerations.
    let mut qdd = JointVector::zeros();
    let g = &model.gravity_m_per_s2;
    let mut a_ang = [0.0; 3];
    let mut a_lin = [-g.x, -g.y, -g.z];
    for i in 0..NQ {
        let (sn, cs) = s.sc[i];
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        let ai = [
            a_ang[0],
            ca * a_ang[1] + sa * a_ang[2],
            ca * a_ang[2] - sa * a_ang[1],
        ];
        let li0 = a_lin[0];
        let li1 = ca * a_lin[1] + sa * a_lin[2];
        let li2 = ca * a_lin[2] - sa * a_lin[1];
        let li = [
            li0 + ai[1] * d,
            li1 + ai[2] * a - ai[0] * d,
            li2 - ai[1] * a,
        ];
        let [cx, cy, lx, ly] = s.c[i];
        let ang = [
            cs * ai[0] + sn * ai[1] + cx,
            cs * ai[1] - sn * ai[0] + cy,
            ai[2],
        ];
        let lin = [
            cs * li[0] + sn * li[1] + lx,
            cs * li[1] - sn * li[0] + ly,
            li[2],
        ];
        let uu = &s.u[i];
        let acc = (s.tau_u[i]
            - (uu[0] * ang[0] + uu[1] * ang[1] + uu[2] * ang[2])
            - (uu[3] * lin[0] + uu[4] * lin[1] + uu[5] * lin[2]))
            / s.d[i];
        qdd[i] = acc;
        a_ang = [ang[0], ang[1], ang[2] + acc];
        a_lin = lin;
    }
    qdd
}

#[inline(always)]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn add(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// A symmetric 3×3 matrix by its six entries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Sym3 {
    pub(crate) xx: f64,
    pub(crate) yy: f64,
    pub(crate) zz: f64,
    pub(crate) xy: f64,
    pub(crate) xz: f64,
    pub(crate) yz: f64,
}

impl Sym3 {
    #[inline(always)]
    fn mul(&self, v: &[f64; 3]) -> [f64; 3] {
        [
            self.xx * v[0] + self.xy * v[1] + self.xz * v[2],
            self.xy * v[0] + self.yy * v[1] + self.yz * v[2],
            self.xz * v[0] + self.yz * v[1] + self.zz * v[2],
        ]
    }

    #[inline(always)]
    fn rows(&self) -> [[f64; 3]; 3] {
        [
            [self.xx, self.xy, self.xz],
            [self.xy, self.yy, self.yz],
            [self.xz, self.yz, self.zz],
        ]
    }

    #[inline(always)]
    fn add_assign(&mut self, o: &Sym3) {
        self.xx += o.xx;
        self.yy += o.yy;
        self.zz += o.zz;
        self.xy += o.xy;
        self.xz += o.xz;
        self.yz += o.yz;
    }

    /// `R S Rᵀ` for `R = RotZ` with `(sin, cos)`.
    #[inline(always)]
    fn rot_z(&self, s: f64, c: f64) -> Sym3 {
        let (u0, u1) = (c * self.xx - s * self.xy, c * self.xy - s * self.yy);
        let (w0, w1) = (s * self.xx + c * self.xy, s * self.xy + c * self.yy);
        Sym3 {
            xx: u0 * c - u1 * s,
            xy: u0 * s + u1 * c,
            yy: w0 * s + w1 * c,
            xz: c * self.xz - s * self.yz,
            yz: s * self.xz + c * self.yz,
            zz: self.zz,
        }
    }

    /// `R S Rᵀ` for `R = RotX` with `(sin, cos)`.
    #[inline(always)]
    fn rot_x(&self, s: f64, c: f64) -> Sym3 {
        let (u1, u2) = (c * self.yy - s * self.yz, c * self.yz - s * self.zz);
        let (w1, w2) = (s * self.yy + c * self.yz, s * self.yz + c * self.zz);
        Sym3 {
            xx: self.xx,
            xy: c * self.xy - s * self.xz,
            xz: s * self.xy + c * self.xz,
            yy: u1 * c - u2 * s,
            yz: u1 * s + u2 * c,
            zz: w1 * s + w2 * c,
        }
    }
}

/// [`crba`] specialised for this chain, to the last few ulps of it (not bit-identical, so the
/// recorder keeps [`crba`]; the tests compare the two).
///
/// Composite bodies as 10 parameters (mass, first moment, inertia about the link origin as
/// [`Sym3`]), no 3×3 or 6×6 matrix products: `parent_from_link = RotX(α) · Trans(a, 0, d) ·
/// RotZ(q)` (the DH row with `TransZ(d)` moved before `RotZ(q)`, which it commutes with), so
/// each fold into the parent and each step of a joint's force down the chain is a planar
/// rotation about z by `q`, a shift by `(a, 0, d)` and a planar rotation about x by `α`; and
/// [`crate::trig::sin_cos`] instead of libm's. Fills and returns `data.mass_matrix`.
pub fn crba_fast(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    avx2_dispatch!(crba_fast_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix)
}

#[inline(always)]
fn crba_fast_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    let mut sc = [(0.0, 0.0); NQ];
    let mut mass = [0.0; NQ];
    let mut h = [[0.0; 3]; NQ];
    let mut inertia = [Sym3::default(); NQ];
    for i in 0..NQ {
        sc[i] = crate::trig::sin_cos(q[i]);
        let link = &model.links[i];
        let (m, c, ic) = (link.mass_kg, link.com_m, &link.inertia_com);
        mass[i] = m;
        h[i] = [m * c.x, m * c.y, m * c.z];
        // I_O = I_c + m (|c|² 1 - c cᵀ).
        inertia[i] = Sym3 {
            xx: ic[(0, 0)] + m * (c.y * c.y + c.z * c.z),
            yy: ic[(1, 1)] + m * (c.x * c.x + c.z * c.z),
            zz: ic[(2, 2)] + m * (c.x * c.x + c.y * c.y),
            xy: ic[(0, 1)] - m * c.x * c.y,
            xz: ic[(0, 2)] - m * c.x * c.z,
            yz: ic[(1, 2)] - m * c.y * c.z,
        };
    }
    for i in (1..NQ).rev() {
        let (s, c) = sc[i];
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        let m = mass[i];
        let [hx, hy, hz] = h[i];
        let b = inertia[i];
        // RotZ(q): R I Rᵀ and R h.
        let (u0, u1) = (c * b.xx - s * b.xy, c * b.xy - s * b.yy);
        let (w0, w1) = (s * b.xx + c * b.xy, s * b.xy + c * b.yy);
        let mut r = Sym3 {
            xx: u0 * c - u1 * s,
            xy: u0 * s + u1 * c,
            yy: w0 * s + w1 * c,
            xz: c * b.xz - s * b.yz,
            yz: s * b.xz + c * b.yz,
            zz: b.zz,
        };
        let (h1x, h1y, h1z) = (c * hx - s * hy, s * hx + c * hy, hz);
        // Shift by t = (a, 0, d): with g = h + m t / 2,
        // I += 2 (g·t) 1 - (g tᵀ + t gᵀ), h += m t.
        let (gx, gy, gz) = (h1x + 0.5 * m * a, h1y, h1z + 0.5 * m * d);
        let (gxa, gzd) = (gx * a, gz * d);
        r.xx += 2.0 * gzd;
        r.yy += 2.0 * (gxa + gzd);
        r.zz += 2.0 * gxa;
        r.xy -= gy * a;
        r.xz -= gx * d + gz * a;
        r.yz -= gy * d;
        let (h2x, h2y, h2z) = (h1x + m * a, h1y, h1z + m * d);
        // RotX(α): R I Rᵀ and R h.
        let (x11, x12) = (ca * r.yy - sa * r.yz, ca * r.yz - sa * r.zz);
        let (x21, x22) = (sa * r.yy + ca * r.yz, sa * r.yz + ca * r.zz);
        let p = &mut inertia[i - 1];
        p.xx += r.xx;
        p.xy += r.xy * ca - r.xz * sa;
        p.xz += r.xy * sa + r.xz * ca;
        p.yy += x11 * ca - x12 * sa;
        p.yz += x11 * sa + x12 * ca;
        p.zz += x21 * sa + x22 * ca;
        let hp = &mut h[i - 1];
        hp[0] += h2x;
        hp[1] += ca * h2y - sa * h2z;
        hp[2] += sa * h2y + ca * h2z;
        mass[i - 1] += m;
    }
    let mm = &mut data.mass_matrix;
    for i in 0..NQ {
        // The force of composite i turning at unit rate about its z axis: n = I e_z,
        // f = e_z × h; its z moment at each joint below is M(i, j).
        let b = &inertia[i];
        mm[(i, i)] = b.zz;
        let (mut nx, mut ny, mut nz) = (b.xz, b.yz, b.zz);
        let (mut fx, mut fy, mut fz) = (-h[i][1], h[i][0], 0.0);
        for j in (1..=i).rev() {
            let (s, c) = sc[j];
            let row = &model.dh[j];
            let (sa, ca) = row.sin_cos_alpha();
            let (a, d) = (row.a_prev_m, row.d_m);
            let (f1x, f1y) = (c * fx - s * fy, s * fx + c * fy);
            let (n1x, n1y) = (c * nx - s * ny, s * nx + c * ny);
            // n += t × f with t = (a, 0, d).
            let n2x = n1x - d * f1y;
            let n2y = n1y + d * f1x - a * fz;
            let n2z = nz + a * f1y;
            fx = f1x;
            (fy, fz) = (ca * f1y - sa * fz, sa * f1y + ca * fz);
            nx = n2x;
            (ny, nz) = (ca * n2y - sa * n2z, sa * n2y + ca * n2z);
            mm[(i, j - 1)] = nz;
            mm[(j - 1, i)] = nz;
        }
    }
    data.mass_matrix
}

/// [`rnea`] with each link transform split as in [`crba_fast`] (`RotX(α) · Trans(a, 0, d) ·
/// RotZ(q)`: planar rotations and a sparse shift instead of 3×3 products) and
/// [`crate::trig::sin_cos`]: ulp-close to [`rnea`] (tested), not bit-identical, so the recorder
/// keeps [`rnea`]. The same recursion (Craig's, link frames, centre-of-mass form); does not
/// fill `data.parent_from_link`.
pub fn rnea_fast(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> JointVector {
    avx2_dispatch!(rnea_fast_impl(
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> JointVector)
}

#[inline(always)]
fn rnea_fast_impl(
    model: &Model,
    _data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> JointVector {
    let mut sc = [(0.0, 0.0); NQ];
    let mut force = [[0.0; 3]; NQ];
    let mut moment = [[0.0; 3]; NQ];
    let mut w = [0.0; 3];
    let mut wd = [0.0; 3];
    let g = &model.gravity_m_per_s2;
    let mut vd = [-g.x, -g.y, -g.z];
    for i in 0..NQ {
        let (sn, cs) = crate::trig::sin_cos(q[i]);
        sc[i] = (sn, cs);
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        // Into the intermediate frame: RotX(α)ᵀ.
        let rx_t = |v: &[f64; 3]| [v[0], ca * v[1] + sa * v[2], ca * v[2] - sa * v[1]];
        let wi = rx_t(&w);
        let wdi = rx_t(&wd);
        let vdi = rx_t(&vd);
        // v̇ of the link origin t = (a, 0, d): v̇ + ω̇ × t + ω × (ω × t).
        let wt = [wi[1] * d, wi[2] * a - wi[0] * d, -wi[1] * a];
        let wwt = cross(&wi, &wt);
        let vdt = [
            vdi[0] + wdi[1] * d + wwt[0],
            vdi[1] + wdi[2] * a - wdi[0] * d + wwt[1],
            vdi[2] - wdi[1] * a + wwt[2],
        ];
        // Into the link frame: RotZ(q)ᵀ.
        let rz_t = |v: &[f64; 3]| [cs * v[0] + sn * v[1], cs * v[1] - sn * v[0], v[2]];
        let w_in = rz_t(&wi);
        let wd_in = rz_t(&wdi);
        let v_dot = rz_t(&vdt);
        // ω = ω_in + qd z, ω̇ = ω̇_in + ω_in × qd z + qdd z.
        let omega = [w_in[0], w_in[1], w_in[2] + qd[i]];
        let omega_dot = [
            wd_in[0] + w_in[1] * qd[i],
            wd_in[1] - w_in[0] * qd[i],
            wd_in[2] + qdd[i],
        ];
        let link = &model.links[i];
        let c = [link.com_m.x, link.com_m.y, link.com_m.z];
        let wc = cross(&omega, &c);
        let vc = add(&add(&cross(&omega_dot, &c), &cross(&omega, &wc)), &v_dot);
        let m = link.mass_kg;
        force[i] = [vc[0] * m, vc[1] * m, vc[2] * m];
        let ic = &link.inertia_com;
        let iw = [
            ic[(0, 0)] * omega[0] + ic[(0, 1)] * omega[1] + ic[(0, 2)] * omega[2],
            ic[(1, 0)] * omega[0] + ic[(1, 1)] * omega[1] + ic[(1, 2)] * omega[2],
            ic[(2, 0)] * omega[0] + ic[(2, 1)] * omega[1] + ic[(2, 2)] * omega[2],
        ];
        let iwd = [
            ic[(0, 0)] * omega_dot[0] + ic[(0, 1)] * omega_dot[1] + ic[(0, 2)] * omega_dot[2],
            ic[(1, 0)] * omega_dot[0] + ic[(1, 1)] * omega_dot[1] + ic[(1, 2)] * omega_dot[2],
            ic[(2, 0)] * omega_dot[0] + ic[(2, 1)] * omega_dot[1] + ic[(2, 2)] * omega_dot[2],
        ];
        // N + c × F (the moment about the link origin).
        moment[i] = add(&add(&iwd, &cross(&omega, &iw)), &cross(&c, &force[i]));
        w = omega;
        wd = omega_dot;
        vd = v_dot;
    }
    let mut tau = JointVector::zeros();
    let (mut f, mut n) = ([0.0; 3], [0.0; 3]);
    for i in (0..NQ).rev() {
        f = add(&force[i], &f);
        n = add(&moment[i], &n);
        tau[i] = n[2];
        if i == 0 {
            break;
        }
        // Into the parent: RotZ(q), the shift n += t × f, RotX(α).
        let (sn, cs) = sc[i];
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        let f1 = [cs * f[0] - sn * f[1], sn * f[0] + cs * f[1], f[2]];
        let n1 = [cs * n[0] - sn * n[1], sn * n[0] + cs * n[1], n[2]];
        let n2 = [
            n1[0] - d * f1[1],
            n1[1] + d * f1[0] - a * f1[2],
            n1[2] + a * f1[1],
        ];
        f = [f1[0], ca * f1[1] - sa * f1[2], sa * f1[1] + ca * f1[2]];
        n = [n2[0], ca * n2[1] - sa * n2[2], sa * n2[1] + ca * n2[2]];
    }
    tau
}

#[cfg(test)]
mod avx2_tests {
    //! The AVX2 builds (what the public functions run on this CPU, when it has AVX2) against the
    //! baseline builds of the same code (the `_impl` functions, inlined here into code compiled
    //! for the x86-64 baseline): bit for bit.
    use super::*;
    use crate::panda::kinematics;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn avx2_and_baseline_builds_agree_bit_for_bit() {
        let model = Model::panda_with_hand();
        let (mut d1, mut d2) = (Data::new(&model), Data::new(&model));
        let mut rng = ChaCha8Rng::seed_from_u64(38);
        for case in 0..10_000 {
            let q = JointVector::from_fn(|i, _| {
                rng.random_range(model.q_min_rad[i]..model.q_max_rad[i])
            });
            let qd = JointVector::from_fn(|_, _| rng.random_range(-2.5..2.5));
            let qdd = JointVector::from_fn(|_, _| rng.random_range(-20.0..20.0));
            let tau = JointVector::from_fn(|_, _| rng.random_range(-80.0..80.0));
            let g = model.gravity_m_per_s2;
            let a = rnea(&model, &mut d1, &q, &qd, &qdd);
            let b = rnea_with_gravity_impl(&model, &mut d2, &q, &qd, &qdd, &g);
            assert!(same(a.as_slice(), b.as_slice()), "rnea, case {case}");
            let a = crba(&model, &mut d1, &q);
            let b = crba_impl(&model, &mut d2, &q);
            assert!(same(a.as_slice(), b.as_slice()), "crba, case {case}");
            let a = forward_dynamics(&model, &mut d1, &q, &qd, &tau, None).unwrap();
            let b = forward_dynamics_impl(&model, &mut d2, &q, &qd, &tau, None).unwrap();
            assert!(
                same(a.as_slice(), b.as_slice()),
                "forward_dynamics, case {case}"
            );
            let a = aba(&model, &mut d1, &q, &qd, &tau);
            let b = aba_impl(&model, &mut d2, &q, &qd, &tau);
            assert!(same(a.as_slice(), b.as_slice()), "aba, case {case}");
            let a = crba_fast(&model, &mut d1, &q);
            let b = crba_fast_impl(&model, &mut d2, &q);
            assert!(same(a.as_slice(), b.as_slice()), "crba_fast, case {case}");
            let a = rnea_fast(&model, &mut d1, &q, &qd, &qdd);
            let b = rnea_fast_impl(&model, &mut d2, &q, &qd, &qdd);
            assert!(same(a.as_slice(), b.as_slice()), "rnea_fast, case {case}");
            for (fast, (f1, f2)) in [
                (
                    false,
                    (
                        kinematics::fk as fn(&Model, &mut Data, &JointVector),
                        kinematics::fk_libm as fn(&Model, &mut Data, &JointVector),
                    ),
                ),
                (true, (kinematics::fk_fast, kinematics::fk_trig)),
            ] {
                f1(&model, &mut d1, &q);
                f2(&model, &mut d2, &q);
                for (x, y) in d1.world_from_frame.iter().zip(d2.world_from_frame.iter()) {
                    assert!(
                        same(x.rotation.as_slice(), y.rotation.as_slice())
                            && same(x.translation.as_slice(), y.translation.as_slice()),
                        "fk (fast {fast}), case {case}"
                    );
                }
            }
        }
    }
}
