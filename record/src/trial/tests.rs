//! Each phase of [`Trial`] on its own, on the shipped scenarios with their real plans. Where a
//! value is compared, it comes from the golden logs (recorded by the earlier build, which
//! `golden check` keeps identical) or from a property of the phase, never from this code.

use super::entry::Entry;
use super::state::Phase;
use super::targets::target_of;
use super::*;
use crate::grasps::{plan_grasps, GraspPlan};
use graspcue_log::mcap_read::read_file;
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::TrialEvent;
use graspcue_log::topics;
use graspcue_model::panda::{fk, Data, FrameId, Model};
use graspcue_model::teleop::cue::PolicyId;
use std::path::{Path, PathBuf};

fn datasets(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../datasets")
        .join(rel)
}

fn load(name: &str) -> Scenario {
    Scenario::load(&datasets(&format!("scenarios/{name}"))).unwrap()
}

/// The plan `record_trial` makes for `seed` (camera noise on stream 0 of the seed).
fn plan(scenario: &Scenario, seed: u64) -> GraspPlan {
    plan_grasps(scenario, seed).unwrap()
}

fn input<'a>(
    scenario: &'a Scenario,
    plan: &'a GraspPlan,
    policy: PolicyId,
    seed: u64,
) -> TrialInput<'a> {
    TrialInput {
        scenario,
        plan,
        policy: scenario.trial.policy(policy).unwrap(),
        seed,
    }
}

/// A scratch file, one name per test: a rerun overwrites the last run's logs rather than
/// adding a directory per process.
fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("graspcue-record-trial");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A trial log with the header `record_trial` writes.
fn create_log(input: &TrialInput<'_>, path: &Path) -> TrialLog {
    let header = trial_log_header(
        input.scenario,
        &input.scenario.path,
        input.plan,
        &input.policy,
        input.seed,
    )
    .unwrap();
    TrialLog::create(
        path,
        &WriterOptions::default(),
        &header,
        master_layout(&input.scenario.trial.master),
        input.policy.id.as_str(),
    )
    .unwrap()
}

/// An event as the log has it: log time, kind, detail, value.
type Event = (u64, String, String, f64);

fn events_of(entries: &[Entry]) -> Vec<Event> {
    entries
        .iter()
        .filter_map(|e| match e {
            Entry::Event {
                stamp_nanos,
                kind,
                detail,
                value,
            } => Some((*stamp_nanos, kind.to_string(), detail.clone(), *value)),
            _ => None,
        })
        .collect()
}

fn log_events(path: &Path) -> Vec<Event> {
    read_file(path)
        .unwrap()
        .typed(&topics::TRIAL_EVENTS)
        .into_iter()
        .map(|(t, e)| {
            let e = e.unwrap();
            (t, e.kind, e.detail, e.value)
        })
        .collect()
}

fn golden_events(name: &str) -> Vec<Event> {
    log_events(&datasets(&format!("golden/{name}")))
}

/// The online `/cost` messages (`grasp_index` -1) of a golden log: log time and `H`.
fn golden_online_costs(name: &str) -> Vec<(u64, f64)> {
    read_file(datasets(&format!("golden/{name}")))
        .unwrap()
        .typed(&topics::COST)
        .into_iter()
        .map(|(t, c)| (t, c.unwrap()))
        .filter(|(_, c)| c.grasp_index == -1)
        .map(|(t, c)| (t, c.cost_h))
        .collect()
}

/// Tick until the trial leaves `phase`; the entries of every tick, with the tick's index.
fn run_phase(trial: &mut Trial<'_>, phase: PhaseKind) -> Vec<(u64, Vec<Entry>)> {
    let mut ticks = Vec::new();
    while trial.phase() == phase {
        let k = trial.ticks();
        ticks.push((k, trial.tick().unwrap().to_vec()));
    }
    ticks
}

fn joint_states(entries: &[Entry]) -> Vec<(&Option<MasterJoints>, f64)> {
    entries
        .iter()
        .filter_map(|e| match e {
            Entry::JointStates {
                master, opening_m, ..
            } => Some((master, *opening_m)),
            _ => None,
        })
        .collect()
}

fn count(entries: &[Entry], pred: impl Fn(&Entry) -> bool) -> usize {
    entries.iter().filter(|e| pred(e)).count()
}

/// The golden trials: (log, scenario, policy, seed).
const GOLDEN_TRIALS: [(&str, &str, PolicyId, u64); 3] = [
    ("task1-p7-seed18.mcap", "task1.toml", PolicyId::P7, 18),
    ("task2-p2-seed6.mcap", "task2.toml", PolicyId::P2, 6),
    ("task2-p1-seed2.mcap", "task2.toml", PolicyId::P1, 2),
];

#[test]
fn the_reach_ends_in_the_grasp_phase_when_the_operator_decides_to_close() {
    let (golden, name, policy, seed) = GOLDEN_TRIALS[0];
    let scenario = load(name);
    let plan = plan(&scenario, seed);
    let mut trial = Trial::new(&input(&scenario, &plan, policy, seed)).unwrap();
    let (dt, dt_nanos, series_every) = (trial.dt, trial.dt_nanos, trial.series_every);
    let reach = run_phase(&mut trial, PhaseKind::Reach);
    let mut events = Vec::new();
    for (k, entries) in &reach {
        // Every reach tick logs the state at t_k with the master's joints, and the cue; the
        // intent at the series rate.
        let stamp = k * dt_nanos;
        let states = joint_states(entries);
        assert_eq!(states.len(), 1, "tick {k}");
        assert!(states[0].0.is_some(), "tick {k}: the master moves");
        let cues: Vec<u64> = entries
            .iter()
            .filter_map(|e| match e {
                Entry::Cue { stamp_nanos, .. } => Some(*stamp_nanos),
                _ => None,
            })
            .collect();
        assert_eq!(cues, vec![stamp], "tick {k}");
        assert_eq!(
            count(entries, |e| matches!(e, Entry::Intent { .. })),
            usize::from(k % series_every == 0),
            "tick {k}"
        );
        events.extend(events_of(entries));
    }
    // The trial left the reach in the tick the operator decided to close: its grasp event is
    // the tick's, and the events up to it are the golden log's.
    let (k_last, last) = reach.last().unwrap();
    let grasp: Vec<Event> = events_of(last)
        .into_iter()
        .filter(|e| e.1 == TrialEvent::KIND_GRASP)
        .collect();
    assert_eq!(grasp.len(), 1, "{:?}", events_of(last));
    assert_eq!(grasp[0].0, k_last * dt_nanos);
    assert_eq!(
        events
            .iter()
            .filter(|e| e.1 == TrialEvent::KIND_GRASP)
            .count(),
        1
    );
    let golden = golden_events(golden);
    let upto = golden.iter().position(|e| e.1 == "grasp").unwrap();
    assert_eq!(events, golden[..=upto]);
    assert_eq!(trial.phase(), PhaseKind::Grasp);
    assert_eq!(trial.time_to_grasp, Some(*k_last as f64 * dt));
    // The fingers started closing in that tick; the hand path is at least the hand's
    // displacement.
    assert!(trial.opening_m() < scenario.trial.params.open_width_m);
    let mut data = Data::new(&trial.model);
    fk(&trial.model, &mut data, &scenario.q_start);
    let start = data
        .world_from(FrameId::Tcp)
        .to_isometry()
        .translation
        .vector;
    assert!(trial.hand_path_m >= (trial.last_hand - start).norm());
}

#[test]
fn the_grasp_phase_closes_the_fingers_at_the_gripper_speed_then_starts_the_post_grasp() {
    let (golden, name, policy, seed) = GOLDEN_TRIALS[2];
    let scenario = load(name);
    let plan = plan(&scenario, seed);
    let mut trial = Trial::new(&input(&scenario, &plan, policy, seed)).unwrap();
    let (dt, dt_nanos) = (trial.dt, trial.dt_nanos);
    let p = scenario.trial.params;
    let reach = run_phase(&mut trial, PhaseKind::Reach);
    let index = events_of(&reach.last().unwrap().1)
        .into_iter()
        .find(|e| e.1 == TrialEvent::KIND_GRASP)
        .unwrap()
        .3 as usize;
    let target = target_of(&scenario, &plan, index)
        .unwrap()
        .1
        .min(p.open_width_m);
    assert!(target < p.open_width_m - p.gripper_speed_m_per_s * dt);
    let step = p.gripper_speed_m_per_s * dt;
    // The first step of the closing is the deciding tick's.
    assert!((p.open_width_m - trial.opening_m() - step).abs() < 1e-12);
    let mut before = trial.opening_m();
    let grasp = run_phase(&mut trial, PhaseKind::Grasp);
    for (i, (k, entries)) in grasp.iter().enumerate() {
        // The master still moves (held by the operator), the cue is off.
        let states = joint_states(entries);
        assert_eq!(states.len(), 1);
        assert!(states[0].0.is_some());
        assert_eq!(
            states[0].1, before,
            "tick {k}: the opening at t_k is logged"
        );
        assert_eq!(count(entries, |e| matches!(e, Entry::Cue { .. })), 0);
        assert_eq!(count(entries, |e| matches!(e, Entry::Intent { .. })), 0);
        if i + 1 < grasp.len() {
            // Closing at the gripper's speed, not yet at the target's width.
            let next = joint_states(&grasp[i + 1].1)[0].1;
            assert!((before - next - step).abs() < 1e-12, "tick {k}");
            assert!(next > target + 1e-12);
            assert!(!entries.contains(&Entry::Flush));
            before = next;
        } else {
            // The last tick reaches the target's width: the grasp as made on /cost at
            // t_{k+1} (the golden log's value), then the post-grasp motion.
            let now = trial.opening_m();
            assert!(now <= target + 1e-12 && now >= target && before - now <= step + 1e-12);
            let costs: Vec<(u64, f64)> = entries
                .iter()
                .filter_map(|e| match e {
                    Entry::Cost {
                        stamp_nanos,
                        index: None,
                        cost_h,
                        ..
                    } => Some((*stamp_nanos, *cost_h)),
                    _ => None,
                })
                .collect();
            assert_eq!(costs.len(), 1);
            assert_eq!(costs[0].0, (k + 1) * dt_nanos);
            let golden_cost = *golden_online_costs(golden).last().unwrap();
            assert_eq!(costs[0], golden_cost);
            assert_eq!(entries.last(), Some(&Entry::Flush));
            let g = trial.grasp.as_ref().unwrap();
            assert_eq!(g.actual_cost_h, costs[0].1);
            assert_eq!(g.rank, (index < plan.candidates.len()).then_some(index));
        }
    }
    // As many closing steps as the width to close takes (the deciding tick's included).
    let steps = (0usize..)
        .find(|n| p.open_width_m - *n as f64 * step <= target + 1e-12)
        .unwrap();
    assert_eq!(grasp.len() + 1, steps);
    assert_eq!(trial.phase(), PhaseKind::PostGrasp);
}

#[test]
fn the_post_grasp_phase_carries_the_object_along_the_task_and_ends_as_the_golden_logs() {
    for (golden, name, policy, seed) in GOLDEN_TRIALS {
        let scenario = load(name);
        let plan = plan(&scenario, seed);
        let mut trial = Trial::new(&input(&scenario, &plan, policy, seed)).unwrap();
        let mut events: Vec<Event> = Vec::new();
        for (_, entries) in run_phase(&mut trial, PhaseKind::Reach)
            .iter()
            .chain(&run_phase(&mut trial, PhaseKind::Grasp))
        {
            events.extend(events_of(entries));
        }
        let Phase::PostGrasp(pg) = &trial.phase else {
            panic!("{golden}: the grasp is followed by the post-grasp motion");
        };
        let (start_secs, tcp_from_com) = (pg.start_secs, pg.tcp_from_com);
        let task = scenario.task.as_ref().unwrap();
        let post = run_phase(&mut trial, PhaseKind::PostGrasp);
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let mut frames = 0;
        let mut worst: f64 = 0.0;
        for (k, entries) in &post {
            // The master stands still: only the slave's states are logged.
            let states = joint_states(entries);
            assert_eq!(states.len(), 1);
            assert!(states[0].0.is_none(), "{golden} tick {k}");
            assert_eq!(count(entries, |e| matches!(e, Entry::Cue { .. })), 0);
            for e in entries {
                if let Entry::Tf {
                    slave_q,
                    world_from_object,
                    ..
                } = e
                {
                    // The object is in the hand, and the hand follows the task's motion.
                    fk(&model, &mut data, slave_q);
                    let hand = data.world_from(FrameId::Tcp).to_isometry();
                    let in_hand = hand * tcp_from_com;
                    assert!(
                        (in_hand.translation.vector - world_from_object.translation.vector).norm()
                            < 1e-9
                    );
                    let tau = (*k as f64 * trial.dt - start_secs).max(0.0);
                    let planned = task.trajectory.pose_at(task.trajectory.start_secs() + tau);
                    let off =
                        (planned.translation.vector - world_from_object.translation.vector).norm();
                    assert!(off < 0.005, "{golden} tick {k}: {off} m off the task");
                    worst = worst.max(off);
                    frames += 1;
                }
            }
            events.extend(events_of(entries));
        }
        // `/tf` at its rate through the motion.
        let tf_ticks = post.iter().filter(|(k, _)| k % trial.tf_every == 0).count();
        assert_eq!(frames, tf_ticks, "{golden}");
        eprintln!(
            "{golden}: {} post-grasp ticks, the object at most {worst} m off the task",
            post.len()
        );
        // The outcome, its events and the tick count are the golden log's.
        assert_eq!(trial.phase(), PhaseKind::Done);
        let golden_events = golden_events(golden);
        assert_eq!(events, golden_events, "{golden}");
        let (end_stamp, _, end, _) = golden_events.last().unwrap();
        let result = trial.result().unwrap();
        assert_eq!(result.outcome.as_str(), end);
        assert_eq!(result.ticks * trial.dt_nanos, *end_stamp);
        if let Outcome::Collision(c) = &result.outcome {
            // Found by a contact check, at t_{k+1} of the last tick.
            assert!(c.time_secs >= start_secs);
            assert_eq!(
                c.time_secs,
                post.last().unwrap().0 as f64 * trial.dt + trial.dt
            );
        }
        // A tick after the end gives nothing and changes nothing.
        assert!(trial.tick().unwrap().is_empty());
        assert_eq!(trial.result().unwrap(), result);
    }
}

#[test]
fn the_reach_times_out_at_timeout_secs_without_a_grasp() {
    let mut scenario = load("task2.toml");
    scenario.trial.params.timeout_secs = 0.25;
    // An operator who never closes (as in the trial bench).
    scenario.trial.operator.grasp_tolerance_m = 1e-9;
    let plan = plan(&scenario, 1);
    let mut trial = Trial::new(&input(&scenario, &plan, PolicyId::P7, 1)).unwrap();
    let (dt, dt_nanos) = (trial.dt, trial.dt_nanos);
    let reach = run_phase(&mut trial, PhaseKind::Reach);
    // The first tick whose time reaches the timeout ends the trial before logging its state.
    let k_end = (0u64..)
        .find(|k| *k as f64 * dt >= scenario.trial.params.timeout_secs)
        .unwrap();
    let (k, last) = reach.last().unwrap();
    assert_eq!(*k, k_end);
    let end_stamp = k_end * dt_nanos;
    let end_secs = k_end as f64 * dt;
    assert_eq!(
        last,
        &vec![
            Entry::Event {
                stamp_nanos: end_stamp,
                kind: TrialEvent::KIND_TIMEOUT,
                detail: String::new(),
                value: end_secs,
            },
            Entry::Event {
                stamp_nanos: end_stamp,
                kind: TrialEvent::KIND_END,
                detail: "timeout".into(),
                value: end_secs,
            },
        ]
    );
    assert_eq!(reach.len() as u64, k_end + 1);
    let r = trial.result().unwrap();
    assert_eq!(r.outcome, Outcome::Timeout);
    assert_eq!((r.ticks, r.sim_secs), (k_end, end_secs));
    assert_eq!((r.time_to_grasp_secs, r.grasp), (None, None));
}

#[test]
fn an_interrupt_in_any_phase_ends_the_trial_and_leaves_a_valid_log() {
    let (_, name, policy, seed) = GOLDEN_TRIALS[2];
    let scenario = load(name);
    let plan = plan(&scenario, seed);
    let input = input(&scenario, &plan, policy, seed);
    // Stopped before the first tick (run_trial polls the flag): the start and the end.
    let path = tmp("interrupted-at-0.mcap");
    let mut log = create_log(&input, &path);
    let r = run_trial(&input, &mut log, &AtomicBool::new(true)).unwrap();
    log.finish().unwrap();
    assert_eq!((r.outcome.clone(), r.ticks), (Outcome::Interrupted, 0));
    let kinds: Vec<String> = log_events(&path).into_iter().map(|e| e.1).collect();
    assert_eq!(kinds, ["start", "end"]);
    // Stopped in each phase: the log reads back whole, every tick's state in it, the end event
    // at the tick the trial reached.
    for phase in [PhaseKind::Reach, PhaseKind::Grasp, PhaseKind::PostGrasp] {
        let path = tmp(&format!("interrupted-in-{phase:?}.mcap"));
        let mut log = create_log(&input, &path);
        let mut trial = Trial::new(&input).unwrap();
        let object = trial.object_name().to_string();
        let mut in_phase = 0;
        while in_phase < 50 {
            assert!(
                trial.outcome().is_none(),
                "{phase:?}: ended before 50 ticks in it"
            );
            for e in trial.tick().unwrap() {
                e.write(&mut log, &object).unwrap();
            }
            if trial.phase() == phase {
                in_phase += 1;
            }
        }
        let k = trial.ticks();
        let end = trial.interrupt().to_vec();
        for e in &end {
            e.write(&mut log, &object).unwrap();
        }
        let r = trial.result().unwrap();
        assert_eq!((r.outcome.clone(), r.ticks), (Outcome::Interrupted, k));
        assert_eq!(r.grasp.is_some(), phase == PhaseKind::PostGrasp);
        assert_eq!(r.time_to_grasp_secs.is_some(), phase != PhaseKind::Reach);
        // Interrupting a finished trial changes nothing.
        assert!(trial.interrupt().is_empty());
        assert_eq!(trial.result().unwrap(), r);
        log.finish().unwrap();
        let contents = read_file(&path).unwrap();
        assert!(contents.damage.is_empty(), "{}", contents.damage);
        assert_eq!(
            contents.typed(&topics::SLAVE_JOINT_STATES).len() as u64,
            k,
            "{phase:?}"
        );
        let last = log_events(&path).pop().unwrap();
        assert_eq!(
            last,
            (
                k * trial.dt_nanos,
                "end".to_string(),
                "interrupted".to_string(),
                k as f64 * trial.dt
            )
        );
    }
}
