//! Panda kinematics and dynamics, each quantity cross-checked a second, independent way.

use graspcue_model::panda::{
    self, aba, body_point_jacobian, body_points, coriolis, crba, fk, forward_dynamics,
    frame_jacobian, friction, gravity, ik, ik_from, point_jacobian, potential_energy, reference,
    rnea, Data, FrameId, IkOptions, IkStatus, JointVector, Model, TcpKinematics, NQ,
};
use graspcue_model::se3::{orientation_error, Transform};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(model: &Model, rng: &mut impl Rng, margin: f64) -> JointVector {
    JointVector::from_fn(|i, _| {
        let lo = model.q_min_rad[i] + margin;
        let hi = model.q_max_rad[i] - margin;
        rng.random_range(lo..hi)
    })
}

fn random_vec(rng: &mut impl Rng, scale: f64) -> JointVector {
    JointVector::from_fn(|_, _| rng.random_range(-scale..scale))
}

/// One sanity pose of panda.md: joint angles, expected TCP position, expected TCP rotation.
struct Pose {
    q: [f64; 7],
    tcp_m: [f64; 3],
    rotation: Option<Matrix3<f64>>,
    flange_m: Option<[f64; 3]>,
}

fn check_pose(case: &Pose) {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    fk(&model, &mut data, &JointVector::from_column_slice(&case.q));
    let tcp = data.world_from(FrameId::Tcp);
    let expect = Vector3::from_column_slice(&case.tcp_m);
    assert!(
        (tcp.translation - expect).norm() <= 1e-4,
        "TCP {:?} != {:?}",
        tcp.translation,
        expect
    );
    if let Some(r) = case.rotation {
        assert!(
            (tcp.rotation - r).abs().max() <= 1e-4,
            "R = {}",
            tcp.rotation
        );
    }
    if let Some(f) = case.flange_m {
        let flange = data.world_from(FrameId::Flange).translation;
        assert!((flange - Vector3::from_column_slice(&f)).norm() <= 1e-4);
    }
}

#[test]
fn sanity_poses_of_panda_md() {
    use std::f64::consts::PI;
    let cases = [
        Pose {
            q: [0.0; 7],
            tcp_m: [0.088, 0.0, 0.8226],
            // "tool z axis pointing down".
            rotation: None,
            flange_m: Some([0.088, 0.0, 0.926]),
        },
        Pose {
            q: [
                0.0,
                -PI / 4.0,
                0.0,
                -3.0 * PI / 4.0,
                0.0,
                PI / 2.0,
                PI / 4.0,
            ],
            tcp_m: [0.3069, 0.0, 0.4869],
            rotation: Some(Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))),
            flange_m: None,
        },
    ];
    for case in &cases {
        check_pose(case);
    }
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    fk(&model, &mut data, &JointVector::zeros());
    let z_tool = data
        .world_from(FrameId::Tcp)
        .rotation
        .column(2)
        .into_owned();
    assert!((z_tool - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
}

#[test]
fn jacobian_matches_central_differences() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let h = 1e-6;
    let frames = [
        FrameId::Link(3),
        FrameId::Link(6),
        FrameId::Flange,
        FrameId::Tcp,
    ];
    for _ in 0..120 {
        let q = random_q(&model, &mut rng, 0.0);
        fk(&model, &mut data, &q);
        for frame in frames {
            let jac = frame_jacobian(&data, frame);
            for j in 0..NQ {
                let mut qp = q;
                let mut qm = q;
                qp[j] += h;
                qm[j] -= h;
                fk(&model, &mut data, &qp);
                let tp = data.world_from(frame);
                fk(&model, &mut data, &qm);
                let tm = data.world_from(frame);
                let dp = (tp.translation - tm.translation) / (2.0 * h);
                let dw = orientation_error(&tp.rotation, &tm.rotation) / (2.0 * h);
                for r in 0..3 {
                    assert!((jac[(r, j)] - dp[r]).abs() <= 1e-6, "{frame:?} lin {r},{j}");
                    assert!(
                        (jac[(3 + r, j)] - dw[r]).abs() <= 1e-6,
                        "{frame:?} ang {r},{j}"
                    );
                }
            }
            fk(&model, &mut data, &q);
        }
        // A point fixed to link 5, and the body points.
        let offset = Vector3::new(0.03, -0.02, -0.1);
        let world_point = data.world_from_link(5).transform_point(&offset);
        let jac = point_jacobian(&data, 5, &world_point);
        let mut pts = Vec::new();
        body_points(&model, &data, &mut pts);
        let bjac: Vec<_> = (0..pts.len())
            .map(|i| body_point_jacobian(&model, &data, i).unwrap())
            .collect();
        for j in 0..NQ {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let mut pp = Vec::new();
            let mut pm = Vec::new();
            fk(&model, &mut data, &qp);
            let p_plus = data.world_from_link(5).transform_point(&offset);
            body_points(&model, &data, &mut pp);
            fk(&model, &mut data, &qm);
            let p_minus = data.world_from_link(5).transform_point(&offset);
            body_points(&model, &data, &mut pm);
            let d = (p_plus - p_minus) / (2.0 * h);
            for r in 0..3 {
                assert!((jac[(r, j)] - d[r]).abs() <= 1e-6);
            }
            for (k, bj) in bjac.iter().enumerate() {
                let d = (pp[k] - pm[k]) / (2.0 * h);
                for r in 0..3 {
                    assert!((bj[(r, j)] - d[r]).abs() <= 1e-6, "body point {k}");
                }
            }
        }
        fk(&model, &mut data, &q);
    }
}

#[test]
fn body_points_cover_every_joint_and_link() {
    let model = Model::panda_with_hand();
    assert!(model.body_points.len() >= 15);
    for i in 1..=7 {
        assert!(model
            .body_points
            .iter()
            .any(|b| b.name == format!("joint{i}")));
    }
    // Every moving link carries a point, and the hand end (link 7) several.
    for link in 1..=7 {
        assert!(model.body_points.iter().any(|b| b.link == link));
    }
    assert!(model.body_points.iter().filter(|b| b.link == 7).count() >= 4);
    let mut names: Vec<_> = model.body_points.iter().map(|b| b.name.clone()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), model.body_points.len(), "names are unique");
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..200 {
        let q = random_q(&model, &mut rng, 0.0);
        let m = crba(&model, &mut data, &q);
        assert!((m - m.transpose()).abs().max() <= 1e-12);
        let eig = m.symmetric_eigen();
        assert!(
            eig.eigenvalues.min() > 1e-4,
            "eigenvalues {}",
            eig.eigenvalues
        );
    }
}

#[test]
fn rnea_equals_crba_plus_bias() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..200 {
        let q = random_q(&model, &mut rng, 0.0);
        let qd = random_vec(&mut rng, 2.0);
        let qdd = random_vec(&mut rng, 10.0);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd);
        let m = crba(&model, &mut data, &q);
        let c = coriolis(&model, &mut data, &q, &qd);
        let g = gravity(&model, &mut data, &q);
        let rhs = m * qdd + c + g;
        assert!((tau - rhs).amax() <= 1e-9, "tau {tau} vs {rhs}");
    }
}

#[test]
fn mass_matrix_columns_match_rnea_unit_accelerations() {
    // A second, independent construction of M: column j = RNEA(q, 0, e_j) - g(q).
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..50 {
        let q = random_q(&model, &mut rng, 0.0);
        let m = crba(&model, &mut data, &q);
        let g = gravity(&model, &mut data, &q);
        for j in 0..NQ {
            let mut e = JointVector::zeros();
            e[j] = 1.0;
            let col = rnea(&model, &mut data, &q, &JointVector::zeros(), &e) - g;
            assert!((col - m.column(j)).amax() <= 1e-10);
        }
    }
}

#[test]
fn coriolis_matches_mass_matrix_derivative() {
    // Kinetic energy T = ½ qdᵀ M qd; c = Ṁ qd - ½ ∂(qdᵀ M qd)/∂q, built from CRBA by differences.
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let h = 1e-6;
    for _ in 0..30 {
        let q = random_q(&model, &mut rng, 0.01);
        let qd = random_vec(&mut rng, 1.5);
        let c = coriolis(&model, &mut data, &q, &qd);
        let m_dot = (crba(&model, &mut data, &(q + qd * h))
            - crba(&model, &mut data, &(q - qd * h)))
            / (2.0 * h);
        let mut grad = JointVector::zeros();
        for k in 0..NQ {
            let mut qp = q;
            let mut qm = q;
            qp[k] += h;
            qm[k] -= h;
            let tp = (qd.transpose() * crba(&model, &mut data, &qp) * qd)[0];
            let tm = (qd.transpose() * crba(&model, &mut data, &qm) * qd)[0];
            grad[k] = (tp - tm) / (2.0 * h);
        }
        let expect = m_dot * qd - grad * 0.5;
        assert!((c - expect).amax() <= 1e-6, "{c} vs {expect}");
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let h = 1e-6;
    for _ in 0..100 {
        let q = random_q(&model, &mut rng, 0.0);
        let g = gravity(&model, &mut data, &q);
        for j in 0..NQ {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let d = (potential_energy(&model, &mut data, &qp)
                - potential_energy(&model, &mut data, &qm))
                / (2.0 * h);
            assert!((g[j] - d).abs() <= 1e-6, "joint {j}: {} vs {d}", g[j]);
        }
    }
}

#[test]
fn hand_adds_its_mass_to_link_7() {
    let with = Model::panda_with_hand();
    let without = Model::panda_arm_only();
    let added = with.links[6].mass_kg - without.links[6].mass_kg;
    assert!((added - (panda::HAND_MASS_KG + 2.0 * panda::FINGER_MASS_KG)).abs() < 1e-12);
    // Holding the arm horizontal costs more shoulder torque with the hand.
    let q = JointVector::from_column_slice(&[0.0, 1.2, 0.0, -0.2, 0.0, 1.5, 0.0]);
    let (mut d1, mut d2) = (Data::new(&with), Data::new(&without));
    assert!(gravity(&with, &mut d1, &q)[1].abs() > gravity(&without, &mut d2, &q)[1].abs());
}

#[test]
fn friction_follows_gaz_model() {
    let model = Model::panda_with_hand();
    // Zero at rest by construction; odd-ish and saturating towards ±phi1.
    assert_eq!(
        friction(&model, &JointVector::zeros()),
        JointVector::zeros()
    );
    let fast = friction(&model, &JointVector::repeat(50.0));
    for j in 0..NQ {
        let p = model.friction[j];
        let offset = p.phi1_nm / (1.0 + (-p.phi2_s_per_rad * p.phi3_rad_per_s).exp());
        assert!((fast[j] - (p.phi1_nm - offset)).abs() < 1e-9);
        let slow = friction(&model, &JointVector::repeat(0.1));
        assert!(slow[j] > 0.0 && slow[j] < fast[j]);
    }
}

/// Gaz et al. 2019, Table I, as printed in `../shared/reference/panda.md` (phi1, phi2, phi3 per
/// joint), typed in here independently of the model's own table.
const GAZ_TABLE_I: [[f64; 3]; 7] = [
    [0.54615, 5.1181, 0.039533],
    [0.87224, 9.0657, 0.025882],
    [0.64068, 10.136, -0.04607],
    [1.2794, 5.5903, 0.036194],
    [0.83904, 8.3469, 0.026226],
    [0.30301, 17.133, -0.021047],
    [0.56489, 10.336, 0.0035526],
];

#[test]
fn friction_is_the_reference_formula_at_negative_positive_and_mixed_velocities() {
    let model = Model::panda_with_hand();
    // tau_f,j(dq) = phi1 / (1 + exp(-phi2 (dq + phi3))) - phi1 / (1 + exp(-phi2 phi3))
    let reference = |j: usize, dq: f64| {
        let [p1, p2, p3] = GAZ_TABLE_I[j];
        p1 / (1.0 + (-p2 * (dq + p3)).exp()) - p1 / (1.0 + (-p2 * p3).exp())
    };
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    for _ in 0..500 {
        // Each joint its own velocity, of either sign, so a mix-up of joints or signs shows.
        let qd = JointVector::from_fn(|_, _| rng.random_range(-2.5..2.5));
        let tau = friction(&model, &qd);
        for j in 0..NQ {
            assert!(
                (tau[j] - reference(j, qd[j])).abs() < 1e-12,
                "joint {j} at {} rad/s: {} vs {}",
                qd[j],
                tau[j],
                reference(j, qd[j])
            );
        }
    }
    // Friction opposes clear motion either way (the offsets phi3 are a few hundredths of a
    // rad/s), so it is not an even function of the velocity.
    let back = friction(&model, &JointVector::repeat(-0.5));
    let forth = friction(&model, &JointVector::repeat(0.5));
    for j in 0..NQ {
        assert!(back[j] < 0.0 && forth[j] > 0.0, "joint {j}");
    }
}

#[test]
fn ik_round_trip_from_random_reachable_poses() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let options = IkOptions::default();
    let mut restarts_used = 0;
    for n in 0..250 {
        let q_true = random_q(&model, &mut rng, 0.05);
        fk(&model, &mut data, &q_true);
        let target = data.world_from(FrameId::Tcp).to_isometry();
        // Warm start: the ready pose for half the cases, a nearby configuration for the rest.
        let warm = if n % 2 == 0 {
            Model::q_ready()
        } else {
            q_true + random_vec(&mut rng, 0.2)
        };
        let result = ik(&model, &mut data, &target, &warm, &options);
        assert_eq!(result.status, IkStatus::Converged, "case {n}: {result:?}");
        assert!(model.within_limits(&result.q, 1e-12));
        fk(&model, &mut data, &result.q);
        let got = data.world_from(FrameId::Tcp);
        let want = Transform::from_isometry(&target);
        assert!((got.translation - want.translation).norm() <= 1e-5);
        assert!(orientation_error(&want.rotation, &got.rotation).norm() <= 1e-4);
        restarts_used += result.seed_index.min(1);
    }
    // The warm start alone solves most cases.
    assert!(restarts_used < 125, "{restarts_used} cases needed restarts");
}

#[test]
fn ik_warm_start_stays_on_the_branch() {
    // A small TCP displacement from a solution is solved from that solution in a few
    // iterations, without restarts, and the joints move little.
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let q0 = Model::q_ready();
    fk(&model, &mut data, &q0);
    let start = data.world_from(FrameId::Tcp).to_isometry();
    let target = Isometry3::from_parts(
        Translation3::new(0.01, -0.01, 0.005),
        UnitQuaternion::identity(),
    ) * start;
    let options = IkOptions {
        restarts: 0,
        ..IkOptions::default()
    };
    let result = ik(&model, &mut data, &target, &q0, &options);
    assert!(result.converged());
    assert!(result.iterations <= 10, "{} iterations", result.iterations);
    assert!((result.q - q0).amax() < 0.1);
}

#[test]
fn ik_from_known_kinematics_is_ik_without_restarts_bit_for_bit() {
    // The warm start's kinematics given (as HG-1 keeps them from the previous tick) change no
    // bit of the result, whatever the number of iterations (including 0, a converged start,
    // and starts at a joint limit, where the IK freezes joints); `data` ends at fk(result.q).
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut check = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for n in 0..400 {
        let mut q0 = random_q(&model, &mut rng, 0.0);
        if n % 5 == 0 {
            q0[n % NQ] = model.q_max_rad[n % NQ];
        }
        fk(&model, &mut data, &q0);
        let at_q0 = data.world_from(FrameId::Tcp).to_isometry();
        let step = match n % 4 {
            0 => 0.0,
            1 => 1e-4,
            2 => 1e-2,
            _ => 0.1,
        };
        let target = Isometry3::from_parts(
            Translation3::new(step, -0.5 * step, step),
            UnitQuaternion::from_euler_angles(step, 0.0, -step),
        ) * at_q0;
        let options = IkOptions {
            max_iterations: 1 + n % 4,
            restarts: 0,
            posture_gain: if n % 2 == 0 { 0.0 } else { 0.05 },
            ..IkOptions::default()
        };
        let want = ik(&model, &mut data, &target, &q0, &options);
        let start = TcpKinematics::at_warm_start(&model, &mut data, &q0);
        let got = ik_from(&model, &mut data, &target, &start, &options);
        assert_eq!(got, want, "case {n}");
        assert_eq!(
            got.q.map(f64::to_bits),
            want.q.map(f64::to_bits),
            "case {n}"
        );
        fk(&model, &mut check, &got.q);
        assert_eq!(data.world_from_frame, check.world_from_frame, "case {n}");
    }
}

#[test]
fn ik_reports_unreachable_and_invalid_targets() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let far = Isometry3::translation(1.5, 0.2, 0.4);
    let result = ik(
        &model,
        &mut data,
        &far,
        &Model::q_ready(),
        &IkOptions::default(),
    );
    assert_eq!(result.status, IkStatus::Unreachable);
    assert!(result.position_error_m > 0.3);
    assert!(model.within_limits(&result.q, 1e-12));
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.4);
    let result = ik(
        &model,
        &mut data,
        &nan,
        &Model::q_ready(),
        &IkOptions::default(),
    );
    assert_eq!(result.status, IkStatus::InvalidInput);
    // Within the reach sphere but against the base column, no seed converges: a value again.
    let inside = Isometry3::translation(0.0, 0.0, 0.05);
    let result = ik(
        &model,
        &mut data,
        &inside,
        &Model::q_ready(),
        &IkOptions::default(),
    );
    assert_ne!(result.status, IkStatus::Converged);
    assert!(result.position_error_m > 1e-3 || result.rotation_error_rad > 1e-3);
}

#[test]
fn jacobian_into_a_dirty_buffer_equals_the_returned_one() {
    use graspcue_model::panda::{frame_jacobian_into, Jacobian};
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut buf = Jacobian::repeat(f64::NAN);
    for _ in 0..20 {
        fk(&model, &mut data, &random_q(&model, &mut rng, 0.0));
        for frame in FrameId::ALL.into_iter().chain([FrameId::Link(9)]) {
            frame_jacobian_into(&data, frame, &mut buf);
            assert_eq!(buf, frame_jacobian(&data, frame), "{frame:?}");
        }
    }
}

#[test]
fn ik_null_space_posture_moves_the_elbow_not_the_tcp() {
    // The same TCP target solved toward two different postures: the TCP is reached both times,
    // and each solution lies nearer its own posture (the redundant joint was used).
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let q0 = Model::q_ready();
    fk(&model, &mut data, &q0);
    let target = Isometry3::from_parts(
        Translation3::new(0.05, 0.02, -0.03),
        UnitQuaternion::identity(),
    ) * data.world_from(FrameId::Tcp).to_isometry();
    let mut posture_a = q0;
    posture_a[2] = 0.6;
    let mut posture_b = q0;
    posture_b[2] = -0.6;
    let solve = |posture: JointVector, data: &mut Data| {
        let options = IkOptions {
            restarts: 0,
            posture: Some(posture),
            posture_gain: 0.3,
            max_iterations: 400,
            ..IkOptions::default()
        };
        ik(&model, data, &target, &q0, &options)
    };
    let a = solve(posture_a, &mut data);
    let b = solve(posture_b, &mut data);
    assert!(a.converged() && b.converged(), "{a:?} {b:?}");
    assert!(
        (a.q[2] - b.q[2]).abs() > 0.05,
        "q3 {} vs {}",
        a.q[2],
        b.q[2]
    );
    assert!((a.q - posture_a).norm() < (b.q - posture_a).norm());
    assert!((b.q - posture_b).norm() < (a.q - posture_b).norm());
}

/// Scale of a comparison: absolute below 1, relative to the larger magnitude above.
fn scaled_error(a: &JointVector, b: &JointVector) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

#[test]
fn aba_equals_crba_cholesky_forward_dynamics() {
    // Two algorithms for M⁻¹ (tau - c - g): Featherstone's articulated bodies against CRBA +
    // Cholesky + RNEA (forward_dynamics, which subtracts friction: pass tau + friction).
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        let q = random_q(&model, &mut rng, 0.0);
        let qd = JointVector::from_fn(|i, _| {
            rng.random_range(-model.dq_max_rad_per_s[i]..model.dq_max_rad_per_s[i])
        });
        let tau = JointVector::from_fn(|i, _| {
            rng.random_range(-model.tau_max_nm[i]..model.tau_max_nm[i])
        });
        let got = aba(&model, &mut data, &q, &qd, &tau);
        let want = forward_dynamics(
            &model,
            &mut data,
            &q,
            &qd,
            &(tau + friction(&model, &qd)),
            None,
        )
        .expect("M is positive definite");
        let err = scaled_error(&got, &want);
        worst = worst.max(err);
        assert!(err <= 1e-10, "q {q} qd {qd} tau {tau}: aba {got} vs {want}");
    }
    eprintln!("aba vs forward_dynamics: largest scaled difference {worst:e}");
}

#[test]
fn aba_inverts_rnea() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    for _ in 0..1000 {
        let q = random_q(&model, &mut rng, 0.0);
        let qd = random_vec(&mut rng, 2.0);
        let qdd = random_vec(&mut rng, 15.0);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd);
        let back = aba(&model, &mut data, &q, &qd, &tau);
        assert!(scaled_error(&back, &qdd) <= 1e-10, "{back} vs {qdd}");
    }
}

#[test]
fn aba_of_the_bare_arm_and_at_rest() {
    // Without the hand (a different link 7) and at rest with the gravity torques: zero motion.
    for model in [Model::panda_arm_only(), Model::panda_with_hand()] {
        let mut data = Data::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        for _ in 0..200 {
            let q = random_q(&model, &mut rng, 0.0);
            let zero = JointVector::zeros();
            let g = gravity(&model, &mut data, &q);
            let qdd = aba(&model, &mut data, &q, &zero, &g);
            assert!(qdd.amax() <= 1e-10, "{qdd}");
            let tau = random_vec(&mut rng, 10.0);
            let qd = random_vec(&mut rng, 1.0);
            let got = aba(&model, &mut data, &q, &qd, &tau);
            let m = crba(&model, &mut data, &q);
            let c = coriolis(&model, &mut data, &q, &qd);
            let want = m.cholesky().unwrap().solve(&(tau - c - g));
            assert!(scaled_error(&got, &want) <= 1e-10, "{got} vs {want}");
        }
    }
}

#[test]
fn forward_dynamics_matches_the_reference_form_and_its_parts() {
    // The CRBA + RNEA + Cholesky of forward_dynamics against the previous form (reference:
    // 3×3 rotations, libm, nalgebra-order Cholesky) and against crba, rnea and nalgebra's
    // Cholesky one after the other, with and without an added inertia.
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(34);
    let mut worst = 0.0f64;
    for case in 0..20_000 {
        let q = random_q(&model, &mut rng, 0.0);
        let qd = random_vec(&mut rng, 2.0);
        let tau = random_vec(&mut rng, 30.0);
        let added = (case % 2 == 1).then(|| {
            let j = nalgebra::SMatrix::<f64, 3, 7>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            j.transpose() * j * 1.5
        });
        let got = forward_dynamics(&model, &mut data, &q, &qd, &tau, added.as_ref()).unwrap();
        let m_fd = data.mass_matrix;
        let bias_fd = data.bias;
        let old = reference::forward_dynamics(&model, &q, &qd, &tau, added.as_ref()).unwrap();
        let err = scaled_error(&got, &old);
        worst = worst.max(err);
        assert!(err <= 1e-12, "case {case}: {got} vs {old}");
        let bias = rnea(&model, &mut data, &q, &qd, &JointVector::zeros());
        let mut m = crba(&model, &mut data, &q);
        assert_eq!(m_fd, m, "case {case}");
        assert_eq!(bias_fd, bias, "case {case}");
        if let Some(a) = &added {
            m += a;
        }
        let want = m
            .cholesky()
            .unwrap()
            .solve(&(tau - bias - friction(&model, &qd)));
        assert!(
            scaled_error(&got, &want) <= 1e-12,
            "case {case}: {got} vs {want}"
        );
    }
    eprintln!(
        "forward_dynamics vs reference::forward_dynamics: largest scaled difference {worst:e}"
    );
}

#[test]
fn mass_cholesky_solves_as_nalgebras_and_refuses_what_it_refuses() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(39);
    let mut worst = 0.0f64;
    for case in 0..20_000 {
        let q = random_q(&model, &mut rng, 0.0);
        let mut m = crba(&model, &mut data, &q);
        match case % 4 {
            1 => {
                let j = nalgebra::SMatrix::<f64, 3, 7>::from_fn(|_, _| rng.random_range(-1.0..1.0));
                m += j.transpose() * j * 1.5;
            }
            2 if case % 40 == 2 => m[(3, 3)] = -1.0,
            3 if case % 400 == 3 => m[(5, 2)] = f64::NAN,
            _ => {}
        }
        let b = random_vec(&mut rng, 50.0);
        let ours = panda::MassCholesky::new(&m);
        let theirs = m.cholesky();
        assert_eq!(ours.is_some(), theirs.is_some(), "case {case}: {m}");
        if let (Some(o), Some(t)) = (ours, theirs) {
            let (x, y) = (o.solve(&b), t.solve(&b));
            let err = scaled_error(&x, &y);
            worst = worst.max(err);
            assert!(err <= 1e-12, "case {case}: {x} vs {y}");
            assert!(scaled_error(&(m * x), &b) <= 1e-11, "case {case}");
        }
    }
    eprintln!("MassCholesky vs nalgebra's Cholesky: largest scaled difference {worst:e}");
}

#[test]
fn crba_matches_the_reference_form() {
    for model in [Model::panda_with_hand(), Model::panda_arm_only()] {
        let mut data = Data::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(35);
        let mut worst = 0.0f64;
        for _ in 0..20_000 {
            let q = random_q(&model, &mut rng, 0.0);
            let m = crba(&model, &mut data, &q);
            assert_eq!(data.mass_matrix, m);
            assert_eq!(m, m.transpose());
            let old = reference::crba(&model, &q);
            let err = (m - old).amax() / old.amax();
            worst = worst.max(err);
            assert!(err <= 1e-14, "q {q}: {m} vs {old}");
        }
        eprintln!("crba vs reference::crba: largest relative difference {worst:e}");
    }
}

#[test]
fn fk_matches_the_reference_form() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut old = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(36);
    let mut worst = 0.0f64;
    for _ in 0..20_000 {
        let q = random_q(&model, &mut rng, 0.0);
        fk(&model, &mut data, &q);
        reference::fk(&model, &mut old, &q);
        for (a, b) in data
            .world_from_frame
            .iter()
            .zip(old.world_from_frame.iter())
        {
            let err = (a.rotation - b.rotation)
                .amax()
                .max((a.translation - b.translation).amax());
            worst = worst.max(err);
            assert!(err <= 1e-15, "q {q}: {err:e}");
        }
    }
    eprintln!("fk vs reference::fk: largest difference {worst:e}");
}

#[test]
fn rnea_coriolis_and_gravity_match_the_reference_form() {
    for model in [Model::panda_with_hand(), Model::panda_arm_only()] {
        let mut data = Data::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(37);
        let mut worst = 0.0f64;
        let zero = JointVector::zeros();
        for _ in 0..20_000 {
            let q = random_q(&model, &mut rng, 0.0);
            let qd = random_vec(&mut rng, 2.5);
            let qdd = random_vec(&mut rng, 20.0);
            let got = rnea(&model, &mut data, &q, &qd, &qdd);
            let want = reference::rnea(&model, &q, &qd, &qdd);
            let err = scaled_error(&got, &want);
            worst = worst.max(err);
            assert!(err <= 1e-14, "q {q} qd {qd} qdd {qdd}: {got} vs {want}");
            let g = gravity(&model, &mut data, &q);
            let g_old = reference::rnea(&model, &q, &zero, &zero);
            assert!(scaled_error(&g, &g_old) <= 1e-14, "{g} vs {g_old}");
            let c = coriolis(&model, &mut data, &q, &qd);
            let c_old = reference::rnea(&model, &q, &qd, &zero) - g_old;
            assert!(scaled_error(&c, &c_old) <= 1e-13, "{c} vs {c_old}");
        }
        eprintln!("rnea vs reference::rnea: largest scaled difference {worst:e}");
    }
}
