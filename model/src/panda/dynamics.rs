//! Rigid-body dynamics of the arm (fixed base, modified DH link frames).
//!
//! `tau = M(q) qdd + c(q, qd) + g(q)` (friction separate, [`friction`]). RNEA follows Craig's
//! outward/inward recursion in link frames; CRBA builds `M` from composite rigid bodies; ABA is
//! Featherstone's articulated-body forward dynamics. They are independent algorithms,
//! cross-checked in the tests (and against the previous forms in [`super::reference`]).
//!
//! All of them split each link transform as `parent_from_link = RotX(α) · Trans(a, 0, d) ·
//! RotZ(q)` (the DH row with `TransZ(d)` moved before `RotZ(q)`, which it commutes with), so a
//! change of frame is a planar rotation about z by `q`, a shift with two non-zero components
//! and a planar rotation about x by `α`: no 3×3 or 6×6 matrix products. The joints' sines and
//! cosines come from [`crate::trig::sin_cos_array`] (within 2⁻⁵³ of libm's, the seven angles in
//! vector registers), the links' inertias about their own origins from the model (prepared once,
//! [`Model::update_derived`]).

use super::{Data, JointVector, MassMatrix, Model, NQ};

/// Recursive Newton–Euler inverse dynamics with the model's gravity:
/// `tau = M qdd + c + g`.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> JointVector {
    let _ = data;
    let g = &model.gravity_m_per_s2;
    rnea_with_gravity(model, q, qd, qdd, &[g.x, g.y, g.z])
}

/// Coriolis and centrifugal torques `c(q, qd) = C(q, qd) qd`: RNEA with zero gravity and qdd.
pub fn coriolis(model: &Model, data: &mut Data, q: &JointVector, qd: &JointVector) -> JointVector {
    let _ = data;
    rnea_with_gravity(model, q, qd, &JointVector::zeros(), &[0.0; 3])
}

/// Gravity torques `g(q)`: RNEA at rest.
pub fn gravity(model: &Model, data: &mut Data, q: &JointVector) -> JointVector {
    let _ = data;
    let zero = JointVector::zeros();
    let g = &model.gravity_m_per_s2;
    rnea_with_gravity(model, q, &zero, &zero, &[g.x, g.y, g.z])
}

/// Joint friction torques of Gaz et al. 2019 at joint velocities `qd` (N·m):
/// [`super::FrictionParams::torque`] of each joint, the seven exponentials by
/// [`crate::trig::exp_array`] (within an ulp of libm's) and the offsets prepared once.
pub fn friction(model: &Model, qd: &JointVector) -> JointVector {
    avx2_dispatch!(friction_impl(model: &Model, qd: &JointVector) -> JointVector)
}

#[inline(always)]
fn friction_impl(model: &Model, qd: &JointVector) -> JointVector {
    let mut x = [0.0; 8];
    for i in 0..NQ {
        let f = &model.friction[i];
        x[i] = -(f.phi2_s_per_rad * (qd[i] + f.phi3_rad_per_s));
    }
    let e = crate::trig::exp_array(&x);
    let offset = model.friction_offset_nm();
    JointVector::from_fn(|i, _| model.friction[i].phi1_nm / (1.0 + e[i]) - offset[i])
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

/// `(sin q_i, cos q_i)` of the seven joints as two arrays of eight (the last one padding, the
/// sine and cosine of 0).
#[inline(always)]
pub(super) fn joint_sin_cos(q: &JointVector) -> ([f64; 8], [f64; 8]) {
    let mut x = [0.0; 8];
    x[..NQ].copy_from_slice(q.as_slice());
    crate::trig::sin_cos_array(&x)
}

fn rnea_with_gravity(
    model: &Model,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
    gravity: &[f64; 3],
) -> JointVector {
    avx2_dispatch!(rnea_impl(
        model: &Model,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
        gravity: &[f64; 3],
    ) -> JointVector)
}

#[inline(always)]
fn rnea_impl(
    model: &Model,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
    gravity: &[f64; 3],
) -> JointVector {
    let (sn, cs) = joint_sin_cos(q);
    rnea_core(model, &sn, &cs, qd, qdd, gravity)
}

/// RNEA from the joints' sines and cosines. Velocities and accelerations in link frames
/// (Craig's recursion); each link's force and moment about its own origin,
/// `f = m v̇ + ω̇ × h + ω × (ω × h)` and `n = I_O ω̇ + ω × I_O ω + h × v̇` (`h = m c`, `I_O` the
/// inertia about the origin). Link 1 is special-cased: its parent (the base) does not move, and
/// only the z component of its moment is a torque (nothing below it needs its force).
#[inline(always)]
fn rnea_core(
    model: &Model,
    sn: &[f64; 8],
    cs: &[f64; 8],
    qd: &JointVector,
    qdd: &JointVector,
    gravity: &[f64; 3],
) -> JointVector {
    let mut force = [[0.0; 3]; NQ];
    let mut moment = [[0.0; 3]; NQ];
    // Link 1: ω = qd₀ z, ω̇ = qdd₀ z; the base accelerates upward at -g, which adds gravity to
    // every link (Craig §6.5): v̇ = RotZ(q₀)ᵀ RotX(α₀)ᵀ (-g).
    let (sa, ca) = model.dh[0].sin_cos_alpha();
    let g = [-gravity[0], -gravity[1], -gravity[2]];
    let gi = [g[0], ca * g[1] + sa * g[2], ca * g[2] - sa * g[1]];
    let mut vd = [
        cs[0] * gi[0] + sn[0] * gi[1],
        cs[0] * gi[1] - sn[0] * gi[0],
        gi[2],
    ];
    let mut w = [0.0, 0.0, qd[0]];
    let mut wd = [0.0, 0.0, qdd[0]];
    let b0 = &model.origin_inertia()[0];
    // n_z = (I_O ω̇)_z + (ω × I_O ω)_z + (h × v̇)_z, the middle term zero for ω along z.
    let n0z = b0.i.zz * qdd[0] + (b0.h[0] * vd[1] - b0.h[1] * vd[0]);
    for i in 1..NQ {
        let (s, c) = (sn[i], cs[i]);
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
        let rz_t = |v: &[f64; 3]| [c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]];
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
        let b = &model.origin_inertia()[i];
        let (m, h) = (b.m, &b.h);
        let wh = cross(&omega, h);
        let wwh = cross(&omega, &wh);
        let wdh = cross(&omega_dot, h);
        force[i] = [
            m * v_dot[0] + wdh[0] + wwh[0],
            m * v_dot[1] + wdh[1] + wwh[1],
            m * v_dot[2] + wdh[2] + wwh[2],
        ];
        let iw = b.i.mul(&omega);
        let iwd = b.i.mul(&omega_dot);
        let wiw = cross(&omega, &iw);
        let hv = cross(h, &v_dot);
        moment[i] = [
            iwd[0] + wiw[0] + hv[0],
            iwd[1] + wiw[1] + hv[1],
            iwd[2] + wiw[2] + hv[2],
        ];
        w = omega;
        wd = omega_dot;
        vd = v_dot;
    }
    let mut tau = JointVector::zeros();
    let (mut f, mut n) = ([0.0; 3], [0.0; 3]);
    for i in (1..NQ).rev() {
        f = add(&force[i], &f);
        n = add(&moment[i], &n);
        tau[i] = n[2];
        // Into the parent: RotZ(q), the shift n += t × f, RotX(α).
        let (s, c) = (sn[i], cs[i]);
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        let f1 = [c * f[0] - s * f[1], s * f[0] + c * f[1], f[2]];
        let n1 = [c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]];
        let n2 = [
            n1[0] - d * f1[1],
            n1[1] + d * f1[0] - a * f1[2],
            n1[2] + a * f1[1],
        ];
        if i == 1 {
            // Link 1 needs only the z moment.
            tau[0] = n0z + (sa * n2[1] + ca * n2[2]);
            break;
        }
        f = [f1[0], ca * f1[1] - sa * f1[2], sa * f1[1] + ca * f1[2]];
        n = [n2[0], ca * n2[1] - sa * n2[2], sa * n2[1] + ca * n2[2]];
    }
    tau
}

/// Composite rigid body algorithm: the joint-space mass matrix `M(q)`, symmetric positive
/// definite. Stored in `data.mass_matrix` and returned.
///
/// Composite bodies as 10 parameters (mass, first moment `h`, inertia about the link origin as
/// [`Sym3`]); each fold into the parent and each step of a joint's force down the chain is a
/// planar rotation about z, a shift by `(a, 0, d)` and a planar rotation about x. Link 1's
/// composite is needed only for `M(0, 0)`, and a force's last step down only for its z moment.
pub fn crba(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    avx2_dispatch!(crba_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix)
}

#[inline(always)]
fn crba_impl(model: &Model, data: &mut Data, q: &JointVector) -> MassMatrix {
    let (sn, cs) = joint_sin_cos(q);
    crba_core(model, &sn, &cs, &mut data.mass_matrix);
    data.mass_matrix
}

#[inline(always)]
fn crba_core(model: &Model, sn: &[f64; 8], cs: &[f64; 8], mm: &mut MassMatrix) {
    let mut mass = [0.0; NQ];
    let mut h = [[0.0; 3]; NQ];
    let mut inertia = [Sym3::default(); NQ];
    for i in 0..NQ {
        let b = &model.origin_inertia()[i];
        mass[i] = b.m;
        h[i] = b.h;
        inertia[i] = b.i;
    }
    for i in (1..NQ).rev() {
        // Composite i is complete (every link beyond it folded in): its column of M first, then
        // its fold into the parent (the two are independent, so their latencies overlap).
        {
            // The force of composite i turning at unit rate about its z axis: n = I e_z,
            // f = e_z × h; its z moment at each joint below is M(i, j).
            let b = &inertia[i];
            mm[(i, i)] = b.zz;
            let (mut nx, mut ny, mut nz) = (b.xz, b.yz, b.zz);
            let (mut fx, mut fy, mut fz) = (-h[i][1], h[i][0], 0.0);
            for j in (1..=i).rev() {
                let (s, c) = (sn[j], cs[j]);
                let row = &model.dh[j];
                let (sa, ca) = row.sin_cos_alpha();
                let (a, d) = (row.a_prev_m, row.d_m);
                let (f1x, f1y) = (c * fx - s * fy, s * fx + c * fy);
                let (n1x, n1y) = (c * nx - s * ny, s * nx + c * ny);
                // n += t × f with t = (a, 0, d).
                let n2y = n1y + d * f1x - a * fz;
                let n2z = nz + a * f1y;
                if j == 1 {
                    // The last step: only the z moment.
                    let z = sa * n2y + ca * n2z;
                    mm[(i, 0)] = z;
                    mm[(0, i)] = z;
                    break;
                }
                let n2x = n1x - d * f1y;
                fx = f1x;
                (fy, fz) = (ca * f1y - sa * fz, sa * f1y + ca * fz);
                nx = n2x;
                (ny, nz) = (ca * n2y - sa * n2z, sa * n2y + ca * n2z);
                mm[(i, j - 1)] = nz;
                mm[(j - 1, i)] = nz;
            }
        }
        let (s, c) = (sn[i], cs[i]);
        let row = &model.dh[i];
        let (sa, ca) = row.sin_cos_alpha();
        let (a, d) = (row.a_prev_m, row.d_m);
        let m = mass[i];
        let [hx, hy, hz] = h[i];
        let b = inertia[i];
        // RotZ(q): R I Rᵀ and R h.
        let mut r = b.rot_z(s, c);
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
        // RotX(α): R I Rᵀ and R h.
        let (x21, x22) = (sa * r.yy + ca * r.yz, sa * r.yz + ca * r.zz);
        if i == 1 {
            // Link 1's composite: only its zz (M(0, 0)).
            inertia[0].zz += x21 * sa + x22 * ca;
            break;
        }
        let (x11, x12) = (ca * r.yy - sa * r.yz, ca * r.yz - sa * r.zz);
        let (h2x, h2y, h2z) = (h1x + m * a, h1y, h1z + m * d);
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
    mm[(0, 0)] = inertia[0].zz;
}

/// `M(q)` ([`crba`]) and `c(q, qd) + g(q)` ([`rnea`] at `qdd = 0`) on one evaluation of the
/// joints' sines and cosines: what one step of an arm needs. Fills `data.mass_matrix` and
/// `data.bias`.
pub fn mass_matrix_and_bias(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
) -> (MassMatrix, JointVector) {
    avx2_dispatch!(mass_matrix_and_bias_impl(
        model: &Model,
        data: &mut Data,
        q: &JointVector,
        qd: &JointVector,
    ) -> (MassMatrix, JointVector))
}

#[inline(always)]
fn mass_matrix_and_bias_impl(
    model: &Model,
    data: &mut Data,
    q: &JointVector,
    qd: &JointVector,
) -> (MassMatrix, JointVector) {
    let (sn, cs) = joint_sin_cos(q);
    let g = &model.gravity_m_per_s2;
    data.bias = rnea_core(model, &sn, &cs, qd, &JointVector::zeros(), &[g.x, g.y, g.z]);
    crba_core(model, &sn, &cs, &mut data.mass_matrix);
    (data.mass_matrix, data.bias)
}

/// Forward dynamics, what the trial loop integrates with: the joint accelerations of
/// `(M(q) + added_inertia) qdd = tau - c(q, qd) - g(q) - friction(qd)`, with `M` and `c + g`
/// from [`mass_matrix_and_bias`] and the solve of [`MassCholesky`]. `added_inertia` is a
/// symmetric positive semi-definite joint-space inertia carried along, e.g. the operator's hand
/// mass `J_vᵀ m_h J_v`. `None` when the matrix is not positive definite (never for the Panda's
/// identified parameters). Fills `data.mass_matrix` with `M(q)` alone and `data.bias` with
/// `c + g`. [`aba`] computes the same accelerations (friction and added inertia aside) by
/// another algorithm.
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
    let (mut m, bias) = mass_matrix_and_bias_impl(model, data, q, qd);
    if let Some(a) = added_inertia {
        m += a;
    }
    let rhs = tau - bias - friction(model, qd);
    Some(MassCholesky::new(&m)?.solve(&rhs))
}

/// The square-root-free Cholesky factorisation `M = L D Lᵀ` (`L` unit lower triangular, `D`
/// diagonal and positive) of a 7×7 symmetric positive-definite matrix, its lower triangle read,
/// and the solves with it. The pivots' reciprocals are kept, so the factor divides once per
/// column and the solves only multiply.
#[derive(Clone, Copy, Debug)]
pub struct MassCholesky {
    /// `l[i + NQ j] = L(i, j)` for `i > j`.
    l: [f64; NQ * NQ],
    /// `1 / D(j)`.
    inv_d: [f64; NQ],
}

impl MassCholesky {
    /// Factor `a`; `None` when a pivot is not positive (or NaN), i.e. when `a` is not positive
    /// definite.
    #[inline]
    pub fn new(a: &MassMatrix) -> Option<MassCholesky> {
        // w[i + NQ j] = L(i, j) D(j), the column before its scaling.
        let mut w = [0.0; NQ * NQ];
        w.copy_from_slice(a.as_slice());
        let mut l = [0.0; NQ * NQ];
        let mut inv_d = [0.0; NQ];
        for j in 0..NQ {
            for k in 0..j {
                let f = l[j + NQ * k];
                for i in j..NQ {
                    w[i + NQ * j] -= f * w[i + NQ * k];
                }
            }
            let pivot = w[j + NQ * j];
            if !(pivot > 0.0) {
                return None;
            }
            let r = 1.0 / pivot;
            inv_d[j] = r;
            for i in j + 1..NQ {
                l[i + NQ * j] = w[i + NQ * j] * r;
            }
        }
        Some(MassCholesky { l, inv_d })
    }

    /// Solve `A x = b`: `L y = b`, then `Lᵀ x = D⁻¹ y`.
    #[inline]
    pub fn solve(&self, b: &JointVector) -> JointVector {
        let l = &self.l;
        let mut x = [0.0; NQ];
        x.copy_from_slice(b.as_slice());
        for j in 0..NQ {
            let y = x[j];
            for i in j + 1..NQ {
                x[i] -= y * l[i + NQ * j];
            }
        }
        for j in (0..NQ).rev() {
            let mut v = x[j] * self.inv_d[j];
            for i in j + 1..NQ {
                v -= l[i + NQ * j] * x[i];
            }
            x[j] = v;
        }
        JointVector::from_column_slice(&x)
    }
}

/// Articulated-body algorithm (Featherstone, *Rigid Body Dynamics Algorithms*, Table 7.1):
/// the rigid-body forward dynamics `qdd = M(q)⁻¹ (tau - c(q, qd) - g(q))` in three passes over
/// the chain, O(n), without forming `M`. Friction is not included (pass `tau - friction(model,
/// qd)` to match [`forward_dynamics`], which subtracts it); the tests check the two agree to
/// ~1e-12. What the slaves integrate with (`teleop::device`).
///
/// Specialised for this chain of revolute joints about the z axis of modified-DH link frames.
/// Spatial quantities are pairs of 3-vectors in the link frame (angular or moment about the link
/// origin first), articulated inertias 3×3 blocks `[[A, B], [Bᵀ, C]]` (`A`, `C` symmetric).
/// The joint motion subspace is `S = (e_z, 0)`, so `U = I^A S` is column z of `I^A`, `D` its
/// `A_zz`, and `I^a = I^A - U Uᵀ / D` has a zero row and column z. The link transform is split
/// as `parent_from_link = RotX(α) · Trans(a, 0, d) · RotZ(q)` (`TransZ(d)` commutes with
/// `RotZ(q)`), so each change of frame is a planar rotation about z, a shift with two non-zero
/// components and a planar rotation about x: no 3×3 or 6×6 matrix products. Gravity enters as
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
    let (sn_all, cs_all) = joint_sin_cos(q);
    let s = &mut data.aba;
    // Pass 1, outward: velocities, velocity-product accelerations c = v ×ₘ S qd, rigid-body
    // inertias and bias forces v ×* I v.
    let mut w_p = [0.0; 3];
    let mut v_p = [0.0; 3];
    for i in 0..NQ {
        let (sn, cs) = (sn_all[i], cs_all[i]);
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
        // Rigid-body inertia about the link origin: A = I_O, B = [h]×, C = m 1, h = m c.
        let b = &model.origin_inertia()[i];
        let (m, h, ia) = (b.m, b.h, b.i);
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
        let (sn, cs) = (sn_all[i], cs_all[i]);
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
        let (sn, cs) = (sn_all[i], cs_all[i]);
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
            let b = rnea_impl(&model, &q, &qd, &qdd, &[g.x, g.y, g.z]);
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
            let a = friction(&model, &qd);
            let b = friction_impl(&model, &qd);
            assert!(same(a.as_slice(), b.as_slice()), "friction, case {case}");
            kinematics::fk(&model, &mut d1, &q);
            kinematics::fk_impl(&model, &mut d2, &q);
            for (x, y) in d1.world_from_frame.iter().zip(d2.world_from_frame.iter()) {
                assert!(
                    same(x.rotation.as_slice(), y.rotation.as_slice())
                        && same(x.translation.as_slice(), y.translation.as_slice()),
                    "fk, case {case}"
                );
            }
        }
    }
}
