//! Behaviour on seeded variants of Tasks I and II, not only on the shipped scenes (issue 20,
//! item 5): the whole scene moved on the table, turned about the base's z axis (the robot's start
//! turned with it) and mirrored about the base's xz plane. HG-2's cue must keep leading away
//! from the colliding grasp there, and every variant's logs verify.
//!
//! A variant is written as a scenario file (the shipped text transformed as TOML), so its logs
//! carry it and `verify` recomputes them from it like any other.

mod common;
use common::*;
use graspcue_model::teleop::cue::PolicyId;
use graspcue_record::trial::{record_trial, Outcome, TrialResult};
use graspcue_scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use toml::Value;

/// A rigid change of the whole scene about the robot's base.
#[derive(Clone, Copy, Debug)]
enum Variant {
    /// Moved on the table by (dx, dy), m.
    Moved(f64, f64),
    /// Turned about the base's z axis by a quarter turn (+1 or -1), the robot's start with it.
    /// Quarter turns keep the axis-aligned obstacles axis-aligned.
    Turned(i8),
    /// Mirrored about the base's xz plane (y -> -y).
    Mirrored,
}

impl Variant {
    fn name(&self) -> String {
        match self {
            Variant::Moved(dx, dy) => format!("moved_{:+.0}_{:+.0}mm", dx * 1e3, dy * 1e3),
            Variant::Turned(k) => format!("turned_{}", if *k > 0 { "left" } else { "right" }),
            Variant::Mirrored => "mirrored".into(),
        }
    }

    /// A world point.
    fn point(&self, p: [f64; 3]) -> [f64; 3] {
        match *self {
            Variant::Moved(dx, dy) => [p[0] + dx, p[1] + dy, p[2]],
            Variant::Turned(k) => {
                let s = f64::from(k);
                [-s * p[1], s * p[0], p[2]]
            }
            Variant::Mirrored => [p[0], -p[1], p[2]],
        }
    }

    /// A world orientation as roll, pitch, yaw (R = Rz Ry Rx).
    fn world_rpy(&self, r: [f64; 3]) -> [f64; 3] {
        match *self {
            Variant::Moved(..) => r,
            Variant::Turned(k) => [r[0], r[1], r[2] + f64::from(k) * FRAC_PI_2],
            // S Rz(y) Ry(p) Rx(r) S = Rz(-y) Ry(p) Rx(-r), S = diag(1, -1, 1).
            Variant::Mirrored => [-r[0], r[1], -r[2]],
        }
    }

    /// A point or orientation in an object's own frame: a mirrored world mirrors every frame.
    fn local_point(&self, p: [f64; 3]) -> [f64; 3] {
        match self {
            Variant::Mirrored => [p[0], -p[1], p[2]],
            _ => p,
        }
    }

    fn local_rpy(&self, r: [f64; 3]) -> [f64; 3] {
        match self {
            Variant::Mirrored => [-r[0], r[1], -r[2]],
            _ => r,
        }
    }

    /// An axis-aligned extent (x, y, ...): a quarter turn swaps x and y.
    fn extent(&self, e: &mut [Value]) {
        if matches!(self, Variant::Turned(_)) {
            e.swap(0, 1);
        }
    }
}

fn triple(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("an array");
    let f = |i: usize| {
        let x = &a[i];
        x.as_float()
            .or_else(|| x.as_integer().map(|n| n as f64))
            .expect("a number")
    };
    [f(0), f(1), f(2)]
}

fn set_triple(table: &mut toml::Table, key: &str, f: impl Fn([f64; 3]) -> [f64; 3]) {
    if let Some(v) = table.get(key) {
        let out = f(triple(v));
        table.insert(
            key.into(),
            Value::Array(out.iter().map(|x| Value::Float(*x)).collect()),
        );
    }
}

/// A world pose's `position_m` and `rpy_rad` (an absent orientation is the identity, which a
/// turn or a mirror makes explicit).
fn world_pose(table: &mut toml::Table, variant: Variant) {
    set_triple(table, "position_m", |p| variant.point(p));
    if !table.contains_key("rpy_rad") && !matches!(variant, Variant::Moved(..)) {
        table.insert("rpy_rad".into(), Value::Array(vec![Value::Float(0.0); 3]));
    }
    set_triple(table, "rpy_rad", |r| variant.world_rpy(r));
}

fn tables<'a>(doc: &'a mut toml::Table, key: &str) -> Vec<&'a mut toml::Table> {
    match doc.get_mut(key) {
        Some(Value::Array(a)) => a.iter_mut().filter_map(Value::as_table_mut).collect(),
        _ => Vec::new(),
    }
}

/// The scenario text of `variant` of `text` (named `name`).
fn transform(text: &str, variant: Variant, name: &str) -> String {
    let mut doc: toml::Table = toml::from_str(text).expect("a shipped scenario parses");
    doc.insert("name".into(), Value::String(name.into()));
    if let Some(Value::Table(table)) = doc.get_mut("table") {
        if let Some(Value::Array(c)) = table.get("center_xy_m").cloned() {
            let p = triple(&Value::Array(vec![
                c[0].clone(),
                c[1].clone(),
                Value::Float(0.0),
            ]));
            let q = variant.point(p);
            table.insert(
                "center_xy_m".into(),
                Value::Array(vec![Value::Float(q[0]), Value::Float(q[1])]),
            );
        }
        if let Some(Value::Array(s)) = table.get_mut("size_xy_m") {
            variant.extent(s);
        }
    }
    for o in tables(&mut doc, "obstacles") {
        assert_eq!(
            o["kind"].as_str(),
            Some("box"),
            "only boxes are transformed"
        );
        set_triple(o, "center_m", |p| variant.point(p));
        if let Some(Value::Array(e)) = o.get_mut("half_extents_m") {
            variant.extent(e);
        }
    }
    for o in tables(&mut doc, "objects") {
        world_pose(o, variant);
        for part in tables(o, "parts") {
            set_triple(part, "center_m", |p| variant.local_point(p));
            set_triple(part, "rpy_rad", |r| variant.local_rpy(r));
        }
    }
    if let Some(Value::Table(task)) = doc.get_mut("task") {
        for w in tables(task, "waypoints") {
            world_pose(w, variant);
        }
    }
    for g in tables(&mut doc, "grasps") {
        set_triple(g, "position_m", |p| variant.local_point(p));
        set_triple(g, "rpy_rad", |r| variant.local_rpy(r));
    }
    if let Some(Value::Table(camera)) = doc.get_mut("camera") {
        for v in tables(camera, "views") {
            set_triple(v, "position_m", |p| variant.point(p));
            set_triple(v, "look_at_m", |p| variant.point(p));
        }
    }
    if let Some(Value::Table(op)) = doc.get_mut("operator") {
        set_triple(op, "eye_m", |p| variant.point(p));
    }
    if let (Variant::Turned(k), Some(Value::Table(robot))) = (variant, doc.get_mut("robot")) {
        if let Some(Value::Array(q)) = robot.get_mut("q_start_rad") {
            let q1 = q[0].as_float().unwrap() + f64::from(k) * FRAC_PI_2;
            q[0] = Value::Float(q1);
        }
    }
    toml::to_string(&doc).expect("a TOML table serialises")
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("variants");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The seeded variants: one moved by up to ±4 cm in x and y, one quarter turn (left or right)
/// and the mirror, drawn from `seed`.
fn variants(seed: u64) -> Vec<Variant> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dx = rng.random_range(-0.04..0.04);
    let dy = rng.random_range(-0.04..0.04);
    let k = if rng.random_bool(0.5) { 1 } else { -1 };
    vec![
        Variant::Moved(dx, dy),
        Variant::Turned(k),
        Variant::Mirrored,
    ]
}

/// Write `variant` of the shipped `task` and load it.
fn variant_scenario(task: &str, variant: Variant) -> Scenario {
    let text = std::fs::read_to_string(scenario_path(&format!("{task}.toml"))).unwrap();
    let name = format!("{task}_{}", variant.name());
    let path = out_dir().join(format!("{name}.toml"));
    std::fs::write(&path, transform(&text, variant, &name)).unwrap();
    Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn run(scenario: &Scenario, policy: PolicyId, seed: u64) -> (TrialResult, PathBuf) {
    let out = out_dir().join(format!(
        "{}-{}-{seed}.mcap",
        scenario.file.name,
        policy.as_str()
    ));
    let p = scenario.trial.policy(policy).unwrap();
    let r = record_trial(
        scenario,
        &scenario.path,
        p,
        seed,
        &out,
        &AtomicBool::new(false),
    )
    .unwrap()
    .0;
    (r, out)
}

const SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

/// Task II's bars in the object's CoM frame: the vertical bar is at x < 0 in every variant (a
/// mirror flips the object's y, not its x).
fn on_vertical_bar(r: &TrialResult) -> bool {
    r.grasp
        .as_ref()
        .is_some_and(|g| g.com_from_grasp.translation.x < 0.0)
}

#[test]
fn a_variant_moves_every_world_frame_entry_and_keeps_the_object_frames() {
    let text = std::fs::read_to_string(scenario_path("task2.toml")).unwrap();
    let base = Scenario::load(Path::new(&scenario_path("task2.toml"))).unwrap();
    for v in variants(7) {
        let s = variant_scenario("task2", v);
        // The object's pose maps as a world point; its parts and the grasps stay in its frame
        // (mirrored with it under the mirror).
        let (b, m) = (&base.scene.objects[0], &s.scene.objects[0]);
        let p = b.world_from_com.translation.vector;
        let q = v.point([p.x, p.y, p.z]);
        let got = m.world_from_com.translation.vector;
        assert!(
            (got - nalgebra::Vector3::from(q)).norm() < 1e-9,
            "{v:?}: {got} vs {q:?}"
        );
        assert_eq!(s.grasps.len(), base.grasps.len());
        assert!(transform(&text, v, "x").contains("name = \"x\""));
    }
}

#[test]
fn hg2_leads_away_from_the_colliding_grasp_in_every_variant_of_task2() {
    // Task II: the intuitive grasp (the horizontal bar) collides after the grasp in the shipped
    // scene; HG-2 leads to the vertical bar. The same must hold with the scene moved, turned and
    // mirrored: in each variant P7 collides less often than P1 and grasps the vertical bar more
    // often, and every log verifies.
    for v in variants(20) {
        let s = variant_scenario("task2", v);
        let (mut p1_collisions, mut p7_collisions, mut p1_vertical, mut p7_vertical) = (0, 0, 0, 0);
        for seed in SEEDS {
            let (r1, path1) = run(&s, PolicyId::P1, seed);
            let (r7, path7) = run(&s, PolicyId::P7, seed);
            p1_collisions += usize::from(matches!(r1.outcome, Outcome::Collision(_)));
            p7_collisions += usize::from(matches!(r7.outcome, Outcome::Collision(_)));
            p1_vertical += usize::from(on_vertical_bar(&r1));
            p7_vertical += usize::from(on_vertical_bar(&r7));
            if seed == 1 {
                for p in [path1, path7] {
                    let (code, out, err) = graspcue(&["verify", p.to_str().unwrap()]);
                    assert_eq!(code, 0, "{v:?} {}: {out}{err}", p.display());
                }
            }
        }
        eprintln!(
            "{v:?}: collisions P1 {p1_collisions} P7 {p7_collisions}; vertical bar P1 {p1_vertical} P7 {p7_vertical}"
        );
        assert!(
            p7_collisions < p1_collisions,
            "{v:?}: P7 collides in {p7_collisions} of 5, P1 in {p1_collisions}"
        );
        assert!(
            p7_vertical > p1_vertical,
            "{v:?}: P7 on the vertical bar in {p7_vertical} of 5, P1 in {p1_vertical}"
        );
    }
}

#[test]
fn hg2_is_faster_than_no_cues_in_every_variant_of_task1() {
    // Task I: in the shipped scene P7 grasps sooner than P1 (seed 000: 28 % faster; the model,
    // docs/study-20-seeds.md). In each variant P7 succeeds at least as often as P1 and its
    // median time to grasp (a failure counted as the timeout) is below P1's.
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for v in variants(21) {
        let s = variant_scenario("task1", v);
        let timeout = s.trial.params.timeout_secs;
        let secs = |r: &TrialResult| match r.outcome {
            Outcome::Success => r.time_to_grasp_secs.unwrap_or(timeout),
            _ => timeout,
        };
        let (mut p1, mut p7) = (Vec::new(), Vec::new());
        for seed in SEEDS {
            p1.push(run(&s, PolicyId::P1, seed).0);
            p7.push(run(&s, PolicyId::P7, seed).0);
        }
        let successes =
            |rs: &[TrialResult]| rs.iter().filter(|r| r.outcome == Outcome::Success).count();
        let (t1, t7) = (
            median(p1.iter().map(secs).collect()),
            median(p7.iter().map(secs).collect()),
        );
        eprintln!(
            "{v:?}: successes P1 {} P7 {}; median time P1 {t1:.2} s P7 {t7:.2} s",
            successes(&p1),
            successes(&p7)
        );
        assert!(successes(&p7) >= successes(&p1), "{v:?}");
        assert!(t7 < t1, "{v:?}: P7 {t7:.2} s, P1 {t1:.2} s");
    }
}
