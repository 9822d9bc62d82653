//! `graspcue cost`: the JSON report agrees with the library, and bad input is a usage error.

mod common;
use common::*;

use graspcue_model::panda::{Data, Model};
use graspcue_scenario::Scenario;
use serde_json::Value;

#[test]
fn cost_json_reports_the_grasp_the_library_evaluates() {
    let path = scenario_path("task2.toml");
    // The horizontal-bar grasp of task2.toml, rpy (pi, 0, 0) = quaternion (1, 0, 0, 0).
    let (code, out, err) = graspcue(&[
        "cost",
        "--scenario",
        &path,
        "--grasp",
        "0.0418,-0.0193,0,1,0,0,0",
        "--opening",
        "0.03",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let s = Scenario::load(std::path::Path::new(&path)).unwrap();
    let g = s.grasp("horizontal_bar").unwrap();
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let e = s
        .evaluate_grasp(&model, &mut data, &g.com_from_grasp, 0.03)
        .unwrap()
        .unwrap();
    let h = v["H"].as_f64().unwrap();
    assert!((h - e.cost.total).abs() < 1e-9 * h.abs().max(1.0));
    let go: Vec<f64> = v["gradient_object"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let gb: Vec<f64> = v["gradient_base"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!((go.len(), gb.len()), (6, 6));
    for i in 0..6 {
        assert!((go[i] - e.cost.gradient_object[i]).abs() < 1e-9 * e.cost.gradient_object.norm());
    }
    assert_eq!(v["reachable"], Value::Bool(true));
    let c = &v["collision"];
    assert!(c.is_object(), "this grasp collides: {c}");
    assert!(c["time_secs"].as_f64().unwrap() > 0.0);
    assert!(c["link"].as_str().unwrap().starts_with("panda_"));
    assert!(c["depth"].as_f64().unwrap() >= 0.0);
    assert_eq!(v["nearest"][0]["obstacle"], "wall");
    assert_eq!(v["object"], "h");
}

#[test]
fn cost_of_a_free_grasp_has_null_collision_and_text_output() {
    let path = scenario_path("task2.toml");
    let grasp = "-0.0232,0.0107,0,0.70710678,0.70710678,0,0";
    let (code, out, _) = graspcue(&[
        "cost",
        "--scenario",
        &path,
        "--grasp",
        grasp,
        "--opening",
        "0.03",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(v["collision"].is_null());
    let (code, text, _) = graspcue(&[
        "cost",
        "--scenario",
        &path,
        "--grasp",
        grasp,
        "--object",
        "h",
    ]);
    assert_eq!(code, 0);
    assert!(text.contains("collision       none"), "{text}");
}

#[test]
fn cost_rejects_bad_input() {
    let path = scenario_path("task1.toml");
    let cases: [(&[&str], i32, &str); 5] = [
        (
            &["cost", "--scenario", &path, "--grasp", "0,0,0,1,0,0"],
            2,
            "expected 7",
        ),
        (
            &["cost", "--scenario", &path, "--grasp", "0,0,0,2,0,0,0"],
            2,
            "norm",
        ),
        (
            &[
                "cost",
                "--scenario",
                &path,
                "--grasp",
                "0,0,0,1,0,0,0",
                "--object",
                "ball",
            ],
            2,
            "ball",
        ),
        (
            &[
                "cost",
                "--scenario",
                "/nonexistent.toml",
                "--grasp",
                "0,0,0,1,0,0,0",
            ],
            1,
            "/nonexistent.toml",
        ),
        (
            &["cost", "--scenario", &path, "--grasp", "0,0,nan,1,0,0,0"],
            2,
            "finite",
        ),
    ];
    for (args, want, needle) in cases {
        let (code, _, err) = graspcue(args);
        assert_eq!(code, want, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
