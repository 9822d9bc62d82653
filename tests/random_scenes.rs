//! Random scenes (seeded): 1,000 generated scenario files with random obstacles, objects,
//! post-grasp tasks and grasps. Each either loads or is rejected with an error (never a panic);
//! every loaded one has its grasp's cost and gradient evaluated (finite, or the grasp's path
//! reported unreachable), and its cameras and LoCoMo run (a small camera) with finite scores;
//! every 40th records a short trial whose log holds no NaN or infinity anywhere.

use graspcue_log::mcap_read::read_file;
use graspcue_model::panda::{Data, Model};
use graspcue_model::teleop::cue::{Policy, PolicyId};
use graspcue_scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn v3(r: &mut ChaCha8Rng, lo: [f64; 3], hi: [f64; 3]) -> String {
    let v: Vec<String> = (0..3)
        .map(|i| format!("{:.4}", r.random_range(lo[i]..hi[i])))
        .collect();
    format!("[{}]", v.join(", "))
}

/// A random scenario: 0–3 box obstacles, one object of 1–2 boxes on the table, a 3-waypoint
/// lift-move-place task, one top-down grasp, a small camera.
fn random_scenario(r: &mut ChaCha8Rng, k: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "name = \"random{k}\"\nseed = {k}\n");
    let _ = writeln!(
        s,
        "[table]\nheight_m = 0.0\ncenter_xy_m = [0.5, 0.0]\nsize_xy_m = [0.9, 1.2]\n"
    );
    for i in 0..r.random_range(0..4) {
        let _ = writeln!(
            s,
            "[[obstacles]]\nname = \"o{i}\"\nkind = \"box\"\ncenter_m = {}\nhalf_extents_m = {}\nrpy_rad = [0.0, 0.0, {:.3}]\n",
            v3(r, [0.2, -0.5, 0.02], [0.8, 0.5, 0.3]),
            v3(r, [0.01, 0.01, 0.01], [0.15, 0.15, 0.15]),
            r.random_range(-3.0..3.0)
        );
    }
    let (x, y) = (r.random_range(0.3..0.75), r.random_range(-0.45..0.45));
    let h = r.random_range(0.02..0.08);
    let _ = writeln!(
        s,
        "[[objects]]\nname = \"obj\"\nposition_m = [{x:.4}, {y:.4}, {:.4}]\nrpy_rad = [0.0, 0.0, {:.3}]",
        h / 2.0,
        r.random_range(-3.0..3.0)
    );
    for _ in 0..r.random_range(1..3) {
        let _ = writeln!(
            s,
            "[[objects.parts]]\nkind = \"box\"\ncenter_m = {}\nsize_m = [{:.3}, {:.3}, {h:.3}]",
            v3(r, [-0.03, -0.03, 0.0], [0.03, 0.03, 0.0001]),
            r.random_range(0.02..0.12),
            r.random_range(0.02..0.2)
        );
    }
    let (tx, ty) = (r.random_range(0.3..0.75), r.random_range(-0.45..0.45));
    let _ = writeln!(
        s,
        "\n[task]\nobject = \"obj\"\ndt_secs = 0.1\n[[task.waypoints]]\ntime_secs = 0.0\nposition_m = [{x:.4}, {y:.4}, {:.4}]\n[[task.waypoints]]\ntime_secs = 1.0\nposition_m = [{x:.4}, {y:.4}, {:.4}]\n[[task.waypoints]]\ntime_secs = 2.5\nposition_m = [{tx:.4}, {ty:.4}, {:.4}]\n",
        h / 2.0,
        h / 2.0 + 0.08,
        h / 2.0 + 0.05
    );
    let _ = writeln!(s, "[cost]\ndelta_m = 0.01\n");
    let _ = writeln!(
        s,
        "[[grasps]]\nname = \"g\"\nobject = \"obj\"\nposition_m = {}\nrpy_rad = [3.141592653589793, 0.0, {:.3}]\nopening_m = 0.03\n",
        v3(r, [-0.02, -0.02, -0.005], [0.02, 0.02, 0.005]),
        r.random_range(-3.0..3.0)
    );
    let _ = writeln!(
        s,
        "[camera]\nwidth = 48\nheight = 36\nhfov_rad = 1.0\nnoise_sigma_m = 0.0005\n[[camera.views]]\nposition_m = [0.5, 0.0, 0.9]\nlook_at_m = [{x:.3}, {y:.3}, 0.0]\n"
    );
    let _ = writeln!(s, "[locomo]\ncandidate_voxel_m = 0.01\ntop_k = 8\n");
    let _ = writeln!(
        s,
        "[operator]\nintuitive_grasp = \"g\"\n\n[trial]\ntimeout_secs = 0.4\n"
    );
    s
}

/// Every float of every message of a log that is NaN or infinite.
fn non_finite_fields(path: &Path) -> Vec<String> {
    let log = read_file(path).unwrap();
    let mut bad = Vec::new();
    for m in &log.messages {
        let Some(schema) = log.schema_of(m) else {
            continue;
        };
        let Some(Ok(decoded)) = graspcue_log::msgs::Decoded::decode(&schema.name, &m.data) else {
            continue;
        };
        for (field, value) in graspcue_log::fields::field_list(&decoded) {
            if let graspcue_log::fields::FieldValue::F64(x) = value {
                if !x.is_finite() {
                    bad.push(format!("{} {field} = {x}", log.topic_of(m)));
                }
            }
        }
    }
    bad
}

#[test]
fn a_thousand_random_scenes() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("random_scenes");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut r = ChaCha8Rng::seed_from_u64(2026);
    let (mut loaded, mut rejected, mut unreachable, mut trials) = (0, 0, 0, 0);
    let mut outcomes = std::collections::BTreeMap::new();
    let stop = AtomicBool::new(false);
    for k in 0..1000 {
        let text = random_scenario(&mut r, k);
        let path = dir.join(format!("random{k}.toml"));
        let scenario = match Scenario::from_text(&path, &text) {
            Ok(s) => s,
            Err(e) => {
                // A rejection names the file.
                assert!(e.to_string().contains("random"), "{e}");
                rejected += 1;
                continue;
            }
        };
        loaded += 1;
        let g = &scenario.grasps[0];
        let e = scenario
            .evaluate_grasp(&model, &mut data, &g.com_from_grasp, g.opening_m)
            .expect("the scenario has a task");
        match e {
            Ok(e) => {
                if !e.path.reachable() {
                    unreachable += 1;
                }
                assert!(e.cost.total.is_finite(), "scene {k}: H = {}", e.cost.total);
                assert!(
                    e.cost.gradient_object.iter().all(|v| v.is_finite()),
                    "scene {k}"
                );
                assert!(
                    e.cost.gradient_base.iter().all(|v| v.is_finite()),
                    "scene {k}"
                );
            }
            Err(err) => assert!(!err.to_string().is_empty()),
        }
        let plan = graspcue_record::grasps::plan_grasps(&scenario, k as u64);
        if let Ok(plan) = &plan {
            for c in &plan.candidates {
                assert!(c.score.is_finite(), "scene {k}: LoCoMo R = {}", c.score);
            }
        }
        if k % 40 == 0 && plan.is_ok() {
            std::fs::write(&path, &text).unwrap();
            let out = dir.join(format!("random{k}.mcap"));
            let policy = Policy::with_defaults(if k % 80 == 0 {
                PolicyId::P7
            } else {
                PolicyId::P2
            })
            .unwrap();
            let (result, _) = graspcue_record::trial::record_trial(
                &scenario, &path, policy, k as u64, &out, &stop,
            )
            .unwrap_or_else(|e| panic!("scene {k}: {e}"));
            *outcomes
                .entry(result.outcome.as_str().to_string())
                .or_insert(0) += 1;
            let bad = non_finite_fields(&out);
            assert!(bad.is_empty(), "scene {k}: {:?}", &bad[..bad.len().min(5)]);
            trials += 1;
        }
    }
    eprintln!(
        "{loaded} loaded, {rejected} rejected, {unreachable} unreachable grasps, {trials} trials: {outcomes:?}"
    );
    assert!(loaded >= 900, "{loaded} loaded");
    assert!(trials >= 20, "{trials} trials");
}
