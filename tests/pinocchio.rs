//! Pinocchio as a correctness oracle: our `graspcue_model::panda` against Pinocchio 4 (the PyPI
//! package `pin`, which `scripts/test` installs) on the committed URDF
//! `datasets/robots/panda.urdf`, on 1,000 seeded random states (`model/benches/support/states.rs`,
//! the same ones the benchmarks time).
//!
//! This test computes our side (every frame's pose, every frame's Jacobian, RNEA without
//! friction, the full mass matrix, forward dynamics and ABA) and writes it with the inputs and the
//! model's exact parameters to a JSON file; `tests/pinocchio/check.py` loads the URDF into
//! Pinocchio, checks that it describes the same tree and inertias, recomputes everything and
//! exits non-zero naming the first quantity that disagrees by more than 1e-9. Without an
//! importable `pinocchio` the script, and so this test, fails.

#[path = "../model/benches/support/states.rs"]
mod states;

use graspcue_model::panda::{
    aba, crba, finger_inertial, fk, forward_dynamics, frame_jacobian, friction, palm_inertial,
    rnea, Data, FrameId, Inertial, JointVector, Model, NQ,
};
use graspcue_model::se3::Transform;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The agreement tolerance: absolute for quantities of magnitude ≤ 1, relative to the largest
/// entry of the quantity (per case) above.
const TOLERANCE: f64 = 1e-9;

fn transform(t: &Transform) -> Value {
    let r = &t.rotation;
    // Row-major rotation, then translation.
    json!([
        r[(0, 0)],
        r[(0, 1)],
        r[(0, 2)],
        r[(1, 0)],
        r[(1, 1)],
        r[(1, 2)],
        r[(2, 0)],
        r[(2, 1)],
        r[(2, 2)],
        t.translation.x,
        t.translation.y,
        t.translation.z
    ])
}

fn inertial(i: &Inertial) -> Value {
    let c = &i.inertia_com;
    json!({
        "mass": i.mass_kg,
        "com": [i.com_m.x, i.com_m.y, i.com_m.z],
        "inertia": (0..9).map(|k| c[(k / 3, k % 3)]).collect::<Vec<_>>(),
    })
}

fn vector(v: &JointVector) -> Value {
    json!(v.iter().copied().collect::<Vec<_>>())
}

/// The interpreter: `GRASPCUE_PYTHON`, else the venv `scripts/test` makes (`GRASPCUE_VENV` or
/// `~/.cache/graspcue-venv`), else `python3` on PATH.
fn python() -> PathBuf {
    if let Ok(p) = std::env::var("GRASPCUE_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = std::env::var("GRASPCUE_VENV")
        .map(PathBuf::from)
        .or_else(|_| std::env::var("HOME").map(|h| Path::new(&h).join(".cache/graspcue-venv")));
    if let Ok(venv) = venv {
        let p = venv.join("bin/python");
        if p.exists() {
            return p;
        }
    }
    PathBuf::from("python3")
}

#[test]
fn the_shared_states_use_the_models_limits() {
    let model = Model::panda_with_hand();
    for j in 0..NQ {
        assert_eq!(states::Q_MIN[j], model.q_min_rad[j]);
        assert_eq!(states::Q_MAX[j], model.q_max_rad[j]);
        assert_eq!(states::DQ_MAX[j], model.dq_max_rad_per_s[j]);
        assert_eq!(states::DDQ_MAX[j], model.ddq_max_rad_per_s2[j]);
        assert_eq!(states::TAU_MAX[j], model.tau_max_nm[j]);
    }
    let all = states::states();
    assert_eq!(all.len(), 1000);
    for s in &all {
        let q = JointVector::from_column_slice(&s.q);
        assert!(model.within_limits(&q, 0.0));
        for j in 0..NQ {
            assert!(s.qd[j].abs() <= model.dq_max_rad_per_s[j]);
            assert!(s.qdd[j].abs() <= model.ddq_max_rad_per_s2[j]);
            assert!(s.tau[j].abs() <= model.tau_max_nm[j]);
        }
    }
}

#[test]
fn pinocchio_agrees_on_kinematics_and_dynamics() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));

    let dh: Vec<Value> = model
        .dh
        .iter()
        .map(|row| {
            let (sa, ca) = row.sin_cos_alpha();
            json!({
                "a": row.a_prev_m, "d": row.d_m, "alpha": row.alpha_prev_rad,
                "sin_alpha": sa, "cos_alpha": ca,
                // parent_from_link at q = 0: Pinocchio's joint placement.
                "placement": transform(&row.parent_from_link(0.0)),
            })
        })
        .collect();
    let frames: Vec<String> = FrameId::ALL.iter().map(|f| f.name()).collect();
    let model_json = json!({
        "dh": dh,
        "links": model.links.iter().map(inertial).collect::<Vec<_>>(),
        "link7_arm_only": inertial(&model.link7_arm_only),
        "palm": inertial(&palm_inertial()),
        "fingers": [inertial(&finger_inertial(1.0)), inertial(&finger_inertial(-1.0))],
        "finger_q": model.finger_opening_m / 2.0,
        "link7_from": {
            "panda_link8": transform(&model.link7_from_flange),
            "panda_hand": transform(&model.link7_from_hand()),
            "panda_hand_tcp": transform(&model.link7_from_tcp()),
        },
        "gravity": [model.gravity_m_per_s2.x, model.gravity_m_per_s2.y, model.gravity_m_per_s2.z],
        "q_min": vector(&model.q_min_rad),
        "q_max": vector(&model.q_max_rad),
        "dq_max": vector(&model.dq_max_rad_per_s),
        "ddq_max": vector(&model.ddq_max_rad_per_s2),
        "tau_max": vector(&model.tau_max_nm),
        "frames": frames,
    });

    let mut cases = Vec::new();
    for s in states::states() {
        let q = JointVector::from_column_slice(&s.q);
        let qd = JointVector::from_column_slice(&s.qd);
        let qdd = JointVector::from_column_slice(&s.qdd);
        let tau = JointVector::from_column_slice(&s.tau);
        fk(&model, &mut data, &q);
        let poses: Vec<Value> = data.world_from_frame.iter().map(transform).collect();
        let jacobians: Vec<Value> = FrameId::ALL
            .iter()
            .map(|&f| {
                let j = frame_jacobian(&data, f);
                json!((0..42).map(|k| j[(k / 7, k % 7)]).collect::<Vec<_>>())
            })
            .collect();
        // Rigid-body parts only: RNEA has no friction term; forward_dynamics subtracts
        // friction(qd) from tau, so it is given tau + friction(qd) to yield M⁻¹ (tau - c - g).
        let tau_id = rnea(&model, &mut data, &q, &qd, &qdd);
        let m = crba(&model, &mut data, &q);
        let fd = forward_dynamics(
            &model,
            &mut data,
            &q,
            &qd,
            &(tau + friction(&model, &qd)),
            None,
        )
        .expect("M is positive definite");
        let qdd_aba = aba(&model, &mut data, &q, &qd, &tau);
        cases.push(json!({
            "q": s.q, "qd": s.qd, "qdd": s.qdd, "tau": s.tau,
            "poses": poses,
            "jacobians": jacobians,
            "rnea": vector(&tau_id),
            "crba": (0..49).map(|k| m[(k / 7, k % 7)]).collect::<Vec<_>>(),
            "forward_dynamics": vector(&fd),
            "aba": vector(&qdd_aba),
        }));
    }
    let input = json!({
        "generator": {"name": "splitmix64", "seed": states::STATES_SEED, "count": states::STATES_COUNT},
        "tolerance": TOLERANCE,
        "model": model_json,
        "cases": cases,
    });
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pinocchio");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("ours-{}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_vec(&input).unwrap()).unwrap();

    let python = python();
    let out = Command::new(&python)
        .arg(root.join("tests/pinocchio/check.py"))
        .arg(root.join("datasets/robots/panda.urdf"))
        .arg(&path)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{} must run (scripts/test installs `pin` into ~/.cache/graspcue-venv; set GRASPCUE_PYTHON): {e}",
                python.display()
            )
        });
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "tests/pinocchio/check.py failed ({}):\n{stderr}\n{stdout}",
        out.status
    );
    eprintln!("{stderr}");
    let summary: Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("check.py's last line is its JSON summary ({e}): {stdout}"));
    assert_eq!(summary["cases"], 1000, "{summary}");
    let errors = summary["max_error"].as_object().expect("max_error");
    for key in [
        "poses",
        "jacobians",
        "rnea",
        "crba",
        "aba_vs_forward_dynamics",
        "aba_vs_aba",
    ] {
        let e = errors[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key}: {summary}"));
        assert!(e <= TOLERANCE, "{key}: {e:e} > {TOLERANCE:e}");
    }
}
