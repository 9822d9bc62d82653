//! `graspcue robot`: stable JSON fields, values consistent with each other, usage errors.

mod common;
use common::*;

use serde_json::Value;

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn robot_json_has_the_documented_fields() {
    let q = "0,-0.7853981633974483,0,-2.356194490192345,0,1.5707963267948966,0.7853981633974483";
    let (code, out, err) = graspcue(&[
        "robot",
        "--q",
        q,
        "--qd",
        "0.1,-0.2,0.3,0.1,-0.1,0.2,0.3",
        "--qdd",
        "1,0,-1,0.5,0,0,2",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).expect("valid JSON");
    // panda.md's sanity pose.
    let p = vec_of(&v["tcp"]["position"]);
    let expect = [0.3069, 0.0, 0.4869];
    for i in 0..3 {
        assert!((p[i] - expect[i]).abs() < 1e-4, "{p:?}");
    }
    let quat = vec_of(&v["tcp"]["quaternion_xyzw"]);
    assert_eq!(quat.len(), 4);
    // diag(1, -1, -1) is a half turn about x: quaternion ±(1, 0, 0, 0).
    assert!((quat[0].abs() - 1.0).abs() < 1e-6);
    let rot = v["tcp"]["rotation"].as_array().unwrap();
    assert_eq!(rot.len(), 3);
    assert!((vec_of(&rot[1])[1] + 1.0).abs() < 1e-6);
    let jac = v["jacobian"].as_array().unwrap();
    assert_eq!(jac.len(), 6);
    assert!(jac.iter().all(|r| r.as_array().unwrap().len() == 7));
    let m: Vec<Vec<f64>> = v["mass_matrix"]
        .as_array()
        .unwrap()
        .iter()
        .map(vec_of)
        .collect();
    assert_eq!(m.len(), 7);
    for name in ["coriolis", "gravity", "rnea", "friction"] {
        assert_eq!(vec_of(&v[name]).len(), 7, "{name}");
    }
    // rnea = M qdd + coriolis + gravity, from the printed numbers alone.
    let qdd = [1.0, 0.0, -1.0, 0.5, 0.0, 0.0, 2.0];
    let (c, g, tau) = (
        vec_of(&v["coriolis"]),
        vec_of(&v["gravity"]),
        vec_of(&v["rnea"]),
    );
    for i in 0..7 {
        let mq: f64 = (0..7).map(|j| m[i][j] * qdd[j]).sum();
        assert!((tau[i] - (mq + c[i] + g[i])).abs() < 1e-9, "joint {i}");
    }
    assert_eq!(v["within_limits"], true);
    let frames = v["frames"].as_array().unwrap();
    let names: Vec<&str> = frames.iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(names.first(), Some(&"panda_link1"));
    assert_eq!(names.last(), Some(&"panda_hand_tcp"));
    assert_eq!(names.len(), 10);
}

#[test]
fn robot_text_output_names_every_section() {
    let (code, out, _) = graspcue(&["robot", "--q", "0,0,0,-1.5,0,1.5,0"]);
    assert_eq!(code, 0);
    for section in [
        "TCP",
        "Jacobian",
        "Mass matrix",
        "coriolis",
        "gravity",
        "rnea",
        "friction",
    ] {
        assert!(out.contains(section), "missing {section}");
    }
    assert!(!out.contains("-0.00000 "), "no negative zeros");
}

#[test]
fn robot_rejects_bad_input_with_usage_exit_code() {
    let cases: [(&[&str], &str); 5] = [
        (&["robot", "--q", "0,0,0"], "expected 7"),
        (&["robot", "--q", "0,0,0,0,0,0,x"], "not a number"),
        (&["robot", "--q", "0,0,0,0,0,0,NaN"], "not finite"),
        (&["robot", "--q", "0,0,0,0,0,0,0", "--qd", "1,2"], "--qd"),
        (&["robot"], "--q"),
    ];
    for (args, needle) in cases {
        let (code, out, err) = graspcue(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} printed to stdout");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // Outside the limits (q4 must be negative): computed, with a warning and the flag.
    let (code, out, err) = graspcue(&["robot", "--q", "0,0,0,0.5,0,1,0", "--json"]);
    assert_eq!(code, 0);
    assert!(
        err.contains("q4") && err.contains("outside the joint limits"),
        "{err}"
    );
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["within_limits"], false);
    let (code, _, err) = graspcue(&["robot", "--q", "0,0,0,0,0,0,0,0"]);
    assert_eq!(code, 2);
    assert_eq!(err.trim().lines().count(), 1, "one-line error: {err}");
}

#[test]
fn urdf_check_passes_on_the_committed_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/robots/panda.urdf");
    let (code, _, err) = graspcue(&["urdf", "--out", path, "--check"]);
    assert_eq!(code, 0, "{err}");
}
