//! The `graspcue cost` report: one grasp's post-grasp cost, gradient, reachability and
//! ground-truth collision, as stable JSON and as text.
//!
//! JSON fields:
//! - `scenario`, `object`: names;
//! - `grasp_object`: `{position, quaternion_xyzw}`, the grasp `^c x_g` as given;
//! - `H`: the collision cost of seed 000 eq. (2) summed over the path (`sum h dt`);
//! - `gradient_object`: `∂H/∂(^c x_g)`, 6 (translation m⁻¹·s, then rotation rad⁻¹·s; object frame);
//! - `gradient_base`: the same in the base frame;
//! - `nearest`: per obstacle `{obstacle, seed_distance_m, distance_m}`: the smallest `d_i` of
//!   eq. (1) over body points and samples, and the smallest Euclidean distance between the
//!   robot, hand or object volumes and the obstacle;
//! - `q_grasp_rad`: the arm configuration the path starts from (7, rad); `starts_tried`: how
//!   many distinct initial configurations were compared for it;
//! - `reachable`: every sample solved without a branch jump; `path_issues`: what went wrong;
//! - `collision`: `null`, or the first contact `{time_secs, link, obstacle, depth}` (depth m);
//! - `samples`, `dt_secs`, `h_per_sample`.

use graspcue_model::evaluate::GraspEvaluation;
use graspcue_model::post_grasp::PathIssue;
use graspcue_model::scene::Scene;
use nalgebra::Isometry3;
use serde_json::{json, Value};
use std::fmt::Write;

fn pose_json(p: &Isometry3<f64>) -> Value {
    let q = p.rotation.quaternion();
    json!({
        "position": [p.translation.x, p.translation.y, p.translation.z],
        "quaternion_xyzw": [q.i, q.j, q.k, q.w],
    })
}

fn issue_json(i: &PathIssue) -> Value {
    match i {
        PathIssue::Unreachable {
            sample,
            time_secs,
            position_error_m,
            rotation_error_rad,
        } => json!({"kind": "unreachable", "sample": sample, "time_secs": time_secs,
                    "position_error_m": position_error_m, "rotation_error_rad": rotation_error_rad}),
        PathIssue::BranchJump {
            sample,
            time_secs,
            max_joint_jump_rad,
        } => json!({"kind": "branch_jump", "sample": sample, "time_secs": time_secs,
                    "max_joint_jump_rad": max_joint_jump_rad}),
    }
}

/// The report as JSON.
pub fn cost_json(
    scenario: &str,
    scene: &Scene,
    object: usize,
    com_from_grasp: &Isometry3<f64>,
    eval: &GraspEvaluation,
    dt_secs: f64,
) -> Value {
    let nearest: Vec<Value> = scene
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            json!({
                "obstacle": o.name,
                "seed_distance_m": eval.cost.nearest_seed_distance_m.get(i).copied().unwrap_or(f64::INFINITY),
                "distance_m": eval.contact.nearest_m.get(i).copied().unwrap_or(f64::INFINITY),
            })
        })
        .collect();
    let collision = match &eval.contact.first {
        None => Value::Null,
        Some(c) => {
            json!({"time_secs": c.time_secs, "link": c.link, "obstacle": c.obstacle, "depth": c.depth_m})
        }
    };
    json!({
        "scenario": scenario,
        "object": scene.objects.get(object).map(|o| o.name.clone()).unwrap_or_default(),
        "grasp_object": pose_json(com_from_grasp),
        "H": eval.cost.total,
        "gradient_object": eval.cost.gradient_object.as_slice(),
        "gradient_base": eval.cost.gradient_base.as_slice(),
        "nearest": nearest,
        "q_grasp_rad": eval.q_grasp.as_slice(),
        "starts_tried": eval.starts_tried,
        "reachable": eval.path.reachable(),
        "path_issues": eval.path.issues.iter().map(issue_json).collect::<Vec<_>>(),
        "collision": collision,
        "samples": eval.samples.len(),
        "dt_secs": dt_secs,
        "h_per_sample": eval.cost.per_sample,
    })
}

/// The report as text.
pub fn cost_text(v: &Value) -> String {
    let mut s = String::new();
    let f = |x: &Value| {
        x.as_f64()
            .map(|x| format!("{x:.6}"))
            .unwrap_or_else(|| x.to_string())
    };
    let vec = |x: &Value| {
        x.as_array()
            .map(|a| {
                a.iter()
                    .map(|e| format!("{:>11}", f(e)))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default()
    };
    let _ = writeln!(
        s,
        "scenario {}  object {}",
        v["scenario"].as_str().unwrap_or(""),
        v["object"].as_str().unwrap_or("")
    );
    let _ = writeln!(
        s,
        "grasp ^c x_g    position {}  quaternion_xyzw {}",
        vec(&v["grasp_object"]["position"]),
        vec(&v["grasp_object"]["quaternion_xyzw"])
    );
    let _ = writeln!(
        s,
        "H               {}   ({} samples, dt {} s)",
        f(&v["H"]),
        v["samples"],
        f(&v["dt_secs"])
    );
    let _ = writeln!(s, "gradient object {}", vec(&v["gradient_object"]));
    let _ = writeln!(s, "gradient base   {}", vec(&v["gradient_base"]));
    for n in v["nearest"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "nearest {:<12} d_i (eq. 1) {} m, distance {} m",
            n["obstacle"].as_str().unwrap_or(""),
            f(&n["seed_distance_m"]),
            f(&n["distance_m"])
        );
    }
    let _ = writeln!(
        s,
        "q_grasp         {}   (best of {} starts)",
        vec(&v["q_grasp_rad"]),
        v["starts_tried"]
    );
    let _ = writeln!(s, "reachable       {}", v["reachable"]);
    for i in v["path_issues"].as_array().into_iter().flatten() {
        let _ = writeln!(s, "  issue {i}");
    }
    match &v["collision"] {
        Value::Null => {
            let _ = writeln!(s, "collision       none");
        }
        c => {
            let _ = writeln!(
                s,
                "collision       at {} s: {} touches {} (depth {} m)",
                f(&c["time_secs"]),
                c["link"].as_str().unwrap_or(""),
                c["obstacle"].as_str().unwrap_or(""),
                f(&c["depth"])
            );
        }
    }
    s
}
