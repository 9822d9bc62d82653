//! One log, read into the values analysis needs: the run's metadata, the per-tick rows, the
//! events, the teleop pool and the scene seen from above.
//!
//! Everything comes from the log (through `graspcue-log`); the only recomputation is the
//! slave's TCP pose by forward kinematics of the logged joint states (`graspcue-model`), which
//! `verify` checks against `/tf`.
//!
//! Per-tick rows are the slave's joint-state ticks. A row carries the `/cue` of the same log
//! time when there is one (the reach), the operator's phase (`/operator/intent`, last at or
//! before the tick, during the reach; `closing` from the `grasp` event until the post-grasp
//! path's `/cost`, then `post_grasp`), and the `H` of the hand's grasp when the policy updates
//! it per tick (HG-1 logs `/cost` with `grasp_index = -1` at each update; the row holds the last
//! one at or before the tick).

use crate::AnalyzeError;
use graspcue_log::mcap_read::{read_file, LogContents};
use graspcue_log::msgs::{Cue, GraspCandidate, JointState, Marker, TrialEvent};
use graspcue_log::topics;
use graspcue_model::panda::{fk, tcp_pose, Data, JointVector, Model};
use graspcue_scenario::{pose_from_rpy, PartSection, Scenario};
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};

/// The phase of a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    /// Before the operator has started (the intent says `start`).
    Start,
    /// Reaching toward a target.
    Reach,
    /// Close to the target, aligning.
    Approach,
    /// The gripper closes.
    Closing,
    /// The post-grasp motion.
    PostGrasp,
}

impl Phase {
    /// The name used in tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Start => "start",
            Phase::Reach => "reach",
            Phase::Approach => "approach",
            Phase::Closing => "closing",
            Phase::PostGrasp => "post_grasp",
        }
    }

    fn from_intent(s: &str) -> Phase {
        match s {
            "start" => Phase::Start,
            "approach" => Phase::Approach,
            _ => Phase::Reach,
        }
    }
}

/// The cue of one tick, as logged.
#[derive(Clone, Debug, PartialEq)]
pub struct TickCue {
    /// Shaped cue force, base frame, N.
    pub force_n: [f64; 3],
    /// Shaped cue torque, base frame, N m.
    pub torque_nm: [f64; 3],
    /// |raw cue force|, N.
    pub raw_force_norm_n: f64,
    /// Informative joint torques, N m.
    pub informative_torques_nm: [f64; 7],
    /// Zone code (`Cue::ZONE_*`).
    pub zone: u8,
    /// `f(d_e)`.
    pub f: f64,
    /// `alpha(d_u)`.
    pub alpha: f64,
    /// Distance to the nearest desired grasp, m (infinite when there is none; the log says -1).
    pub d_e_m: f64,
    /// Distance to the nearest undesired grasp, m (infinite when there is none).
    pub d_u_m: f64,
    /// Target candidate, -1 when none.
    pub target_grasp: i32,
}

impl TickCue {
    /// |shaped cue force|, N.
    pub fn force_norm_n(&self) -> f64 {
        Vector3::from(self.force_n).norm()
    }

    /// Sum of |informative torque| over the joints, N m.
    pub fn torque_abs_sum_nm(&self) -> f64 {
        self.informative_torques_nm.iter().map(|t| t.abs()).sum()
    }
}

/// One control tick.
#[derive(Clone, Debug, PartialEq)]
pub struct TickRow {
    /// Sim time, s.
    pub t_secs: f64,
    pub phase: Phase,
    /// Slave TCP position, base frame, m.
    pub tcp_position_m: [f64; 3],
    /// Slave TCP orientation, base frame, quaternion (x, y, z, w).
    pub tcp_quat_xyzw: [f64; 4],
    /// The cue of this tick (the reach only).
    pub cue: Option<TickCue>,
    /// `H` of the grasp the hand would make now, when the policy updates it per tick (HG-1).
    pub cost_h: Option<f64>,
}

/// One candidate of the teleop pool (the first `/grasps/ranking`).
#[derive(Clone, Debug, PartialEq)]
pub struct PoolCandidate {
    pub index: usize,
    /// The object it grasps.
    pub object: String,
    pub score_r: f64,
    pub score_r_prime: f64,
    pub cost_h: f64,
    /// `GraspCandidate::CLASS_*`.
    pub class: u8,
    pub collides: bool,
    pub reachable: bool,
    /// Whether the ranking marks it as the selected candidate (best `R'`).
    pub selected: bool,
    /// Grasp position, base frame, m.
    pub position_m: [f64; 3],
    /// The grasp in the object's CoM frame, `^c x_g`: x, y, z (m), qx, qy, qz, qw.
    pub pose_object: [f64; 7],
    /// Gripper opening, m.
    pub opening_m: f64,
    /// The object part it grasps (see [`TrialData::part_label`]).
    pub part: String,
}

/// What a shape of the scene is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    Table,
    Obstacle,
    Object,
}

/// A scene marker projected on the base frame's x-y plane: triangles (each three points).
#[derive(Clone, Debug, PartialEq)]
pub struct TopShape {
    pub kind: ShapeKind,
    pub name: String,
    pub triangles_xy_m: Vec<[[f64; 2]; 3]>,
}

/// A log, read for analysis.
#[derive(Clone, Debug)]
pub struct TrialData {
    pub path: PathBuf,
    /// The scenario's `name` (`task1`, `task2`, ...).
    pub scenario: String,
    /// Policy id, empty for a grasp log.
    pub policy: String,
    pub seed: u64,
    /// `panda` or `impedance`, empty for a grasp log.
    pub master: String,
    pub ticks: Vec<TickRow>,
    /// Events with their sim time, s.
    pub events: Vec<(f64, TrialEvent)>,
    pub pool: Vec<PoolCandidate>,
    /// Median `H` of the pool's classified candidates (the class threshold of seed 000 §II.C).
    pub median_h: Option<f64>,
    pub scene_top: Vec<TopShape>,
    /// The post-grasp `H` of the grasp as made (the `/cost` after the `grasp` event).
    pub grasp_cost_h: Option<f64>,
    /// The part grasped (the intuitive grasp included).
    pub grasp_part: Option<String>,
    /// Number of per-tick `H` updates during the reach (HG-1).
    pub cost_updates_in_reach: usize,
    /// Number of messages lost to damage.
    pub messages_lost: u64,
    /// The trial's timeout, s (`[trial] timeout_secs` of the logged scenario).
    pub timeout_secs: f64,
    /// The object the task carries (`[task] object`), when the scenario has a task.
    pub task_object: Option<String>,
    /// The sweep point's run-metadata entries (`sweep.*`), empty outside a sweep.
    pub sweep: std::collections::BTreeMap<String, String>,
}

fn nanos_to_secs(t: u64) -> f64 {
    t as f64 * 1e-9
}

impl TrialData {
    /// Read a graspcue log (trial or grasp log).
    pub fn read(path: &Path) -> Result<TrialData, AnalyzeError> {
        let log = read_file(path).map_err(|source| AnalyzeError::Log {
            path: path.to_path_buf(),
            source: Box::new(source),
        })?;
        Self::from_contents(path, &log)
    }

    /// Analyse an already-read log.
    pub fn from_contents(path: &Path, log: &LogContents) -> Result<TrialData, AnalyzeError> {
        let meta = log.log_meta();
        let run = meta.run.ok_or_else(|| {
            AnalyzeError::Missing(format!(
                "{}: no graspcue run metadata (a log from another recorder?)",
                path.display()
            ))
        })?;
        let logged = meta.scenario.unwrap_or_default();
        let text = logged.text.as_deref().ok_or_else(|| {
            AnalyzeError::Missing(format!("{}: no scenario metadata", path.display()))
        })?;
        let scenario =
            Scenario::from_text(Path::new(logged.file_name()), text).map_err(|source| {
                AnalyzeError::LoggedScenario {
                    path: path.to_path_buf(),
                    source,
                }
            })?;
        let seed = run.seed.unwrap_or(scenario.seed);

        let events: Vec<(f64, TrialEvent)> = log
            .typed(&topics::TRIAL_EVENTS)
            .into_iter()
            .filter_map(|(t, m)| m.ok().map(|m| (nanos_to_secs(t), m)))
            .collect();
        let grasp_time = events
            .iter()
            .find(|(_, e)| e.kind == TrialEvent::KIND_GRASP)
            .map(|(t, e)| (*t, e.value));

        // The pool.
        let ranking = log
            .typed(&topics::GRASP_RANKING)
            .into_iter()
            .find_map(|(_, m)| m.ok());
        let parts = object_parts(&scenario);
        let pool: Vec<PoolCandidate> = ranking
            .map(|r| {
                r.candidates
                    .iter()
                    .map(|c| PoolCandidate {
                        index: c.index as usize,
                        object: c.object.clone(),
                        score_r: c.score_r,
                        score_r_prime: c.score_r_prime,
                        cost_h: c.cost_h,
                        class: c.grasp_class,
                        collides: c.collides,
                        reachable: c.reachable,
                        selected: c.selected,
                        position_m: [
                            c.pose_base.position.x,
                            c.pose_base.position.y,
                            c.pose_base.position.z,
                        ],
                        pose_object: {
                            let (p, q) = (&c.pose_object.position, &c.pose_object.orientation);
                            [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
                        },
                        opening_m: c.opening_m,
                        part: part_label(
                            &parts,
                            &c.object,
                            Point3::new(
                                c.pose_object.position.x,
                                c.pose_object.position.y,
                                c.pose_object.position.z,
                            ),
                        ),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut classified: Vec<f64> = pool
            .iter()
            .filter(|c| c.class != GraspCandidate::CLASS_UNKNOWN)
            .map(|c| c.cost_h)
            .collect();
        classified.sort_by(f64::total_cmp);
        let median_h = median_sorted(&classified);

        // The grasped part: a pool candidate, or (index = pool size) the intuitive grasp.
        let grasp_part = grasp_time.and_then(|(_, v)| {
            let i = v as usize;
            pool.iter()
                .find(|c| c.index == i)
                .map(|c| c.part.clone())
                .or_else(|| {
                    let g = scenario.grasps.get(scenario.trial.intuitive_grasp?)?;
                    let object = scenario.file.objects.get(g.object)?;
                    Some(part_label(
                        &parts,
                        &object.name,
                        Point3::from(g.com_from_grasp.translation.vector),
                    ))
                })
        });

        // Costs: per-tick H of HG-1 (grasp_index -1 before the grasp), the grasp as made.
        let costs: Vec<(u64, f64, i32)> = log
            .typed(&topics::COST)
            .into_iter()
            .filter_map(|(t, m)| m.ok().map(|m| (t, m.cost_h, m.grasp_index)))
            .collect();
        let grasp_nanos = grasp_time.map(|(t, _)| (t * 1e9).round() as u64);
        let reach_costs: Vec<(u64, f64)> = costs
            .iter()
            .filter(|(t, _, i)| *i == -1 && grasp_nanos.is_none_or(|g| *t <= g) && *t > 0)
            .map(|(t, h, _)| (*t, *h))
            .collect();
        let post_cost = grasp_nanos.and_then(|g| {
            costs
                .iter()
                .find(|(t, _, i)| *i == -1 && *t > g)
                .map(|(t, h, _)| (*t, *h))
        });

        // Ticks.
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let cues = log.typed(&topics::CUE);
        let intents = log.typed(&topics::OPERATOR_INTENT);
        let mut cue_i = 0;
        let mut intent_i = 0;
        let mut cost_i = 0;
        let mut phase = Phase::Start;
        let mut h_now = None;
        let mut ticks = Vec::new();
        for (t, js) in tick_joint_states(log) {
            let q = JointVector::from_iterator(js.position.iter().take(7).copied());
            fk(&model, &mut data, &q);
            let tcp = tcp_pose(&data);
            while intent_i < intents.len() && intents[intent_i].0 <= t {
                if let Ok(m) = &intents[intent_i].1 {
                    phase = Phase::from_intent(&m.phase);
                }
                intent_i += 1;
            }
            while cost_i < reach_costs.len() && reach_costs[cost_i].0 <= t {
                h_now = Some(reach_costs[cost_i].1);
                cost_i += 1;
            }
            while cue_i < cues.len() && cues[cue_i].0 < t {
                cue_i += 1;
            }
            let cue = match cues.get(cue_i) {
                Some((tc, Ok(c))) if *tc == t => Some(tick_cue(c)),
                _ => None,
            };
            let row_phase = match (grasp_nanos, post_cost) {
                (Some(g), Some((p, _))) if t >= p && t > g => Phase::PostGrasp,
                (Some(g), _) if t >= g => Phase::Closing,
                _ => phase,
            };
            let q = tcp.rotation.quaternion();
            ticks.push(TickRow {
                t_secs: nanos_to_secs(t),
                phase: row_phase,
                tcp_position_m: tcp.translation.vector.into(),
                tcp_quat_xyzw: [q.i, q.j, q.k, q.w],
                cost_h: if cue.is_some() && !reach_costs.is_empty() {
                    h_now
                } else {
                    None
                },
                cue,
            });
        }

        let scene_top = log
            .typed(&topics::SCENE_MARKERS)
            .into_iter()
            .find_map(|(_, m)| m.ok())
            .map(|m| m.markers.iter().filter_map(top_shape).collect())
            .unwrap_or_default();

        Ok(TrialData {
            path: path.to_path_buf(),
            scenario: scenario.file.name.clone(),
            policy: run.policy.unwrap_or_default(),
            seed,
            master: run.master.unwrap_or_default(),
            ticks,
            events,
            pool,
            median_h,
            scene_top,
            grasp_cost_h: post_cost.map(|(_, h)| h),
            grasp_part,
            cost_updates_in_reach: reach_costs.len(),
            messages_lost: log.damage.messages_lost(),
            timeout_secs: scenario.trial.params.timeout_secs,
            task_object: scenario
                .task
                .as_ref()
                .map(|t| scenario.file.objects[t.object].name.clone()),
            sweep: run
                .extra
                .iter()
                .filter(|(k, _)| k.starts_with(graspcue_log::run_meta::SWEEP_PREFIX))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        })
    }

    /// Whether this is a trial log (it has joint-state ticks and events).
    pub fn is_trial(&self) -> bool {
        !self.ticks.is_empty() && !self.policy.is_empty()
    }

    /// The `end` event's detail: `success`, `collision`, `ik_failure`, `timeout`, `interrupted`.
    pub fn outcome(&self) -> Option<&str> {
        self.events
            .iter()
            .rev()
            .find(|(_, e)| e.kind == TrialEvent::KIND_END)
            .map(|(_, e)| e.detail.as_str())
    }

    /// The `grasp` event: sim time, s, and the grasped candidate's index.
    pub fn grasp(&self) -> Option<(f64, usize)> {
        self.events
            .iter()
            .find(|(_, e)| e.kind == TrialEvent::KIND_GRASP)
            .map(|(t, e)| (*t, e.value as usize))
    }

    /// The `collision` event: sim time, s, and its detail (link with obstacle).
    pub fn collision(&self) -> Option<(f64, &str)> {
        self.events
            .iter()
            .find(|(_, e)| e.kind == TrialEvent::KIND_COLLISION)
            .map(|(t, e)| (*t, e.detail.as_str()))
    }

    /// The number of re-targetings.
    pub fn retargets(&self) -> usize {
        self.events
            .iter()
            .filter(|(_, e)| e.kind == TrialEvent::KIND_RETARGET)
            .count()
    }

    /// The class of the grasp as made: from the pool, or for a grasp outside it (the
    /// intuitive grasp), its post-grasp `H` against the pool's median.
    pub fn grasp_class(&self) -> Option<u8> {
        let (_, i) = self.grasp()?;
        if let Some(c) = self.pool.iter().find(|c| c.index == i) {
            return Some(c.class);
        }
        let (h, m) = (self.grasp_cost_h?, self.median_h?);
        Some(if h < m {
            GraspCandidate::CLASS_DESIRED
        } else {
            GraspCandidate::CLASS_UNDESIRED
        })
    }

    /// The ticks of the reach (those with a cue).
    pub fn reach_ticks(&self) -> impl Iterator<Item = (&TickRow, &TickCue)> {
        self.ticks
            .iter()
            .filter_map(|r| r.cue.as_ref().map(|c| (r, c)))
    }

    /// Length of the TCP path from the start to the grasp (the whole log without one), m.
    pub fn hand_path_m(&self) -> f64 {
        let end = self.grasp().map_or(f64::INFINITY, |(t, _)| t);
        self.ticks
            .windows(2)
            .take_while(|w| w[1].t_secs <= end + 1e-12)
            .map(|w| {
                (Vector3::from(w[1].tcp_position_m) - Vector3::from(w[0].tcp_position_m)).norm()
            })
            .sum()
    }

    /// Mean cosine between the shaped cue force and the TCP velocity over the reach ticks where
    /// both are non-negligible (|F| > 0.01 N, |v| > 5 mm/s): +1 when the hand always moves
    /// along the cue. `None` without such ticks.
    pub fn cue_velocity_agreement(&self) -> Option<f64> {
        let mut sum = 0.0;
        let mut n = 0usize;
        for w in self.ticks.windows(2) {
            let (Some(c), dt) = (&w[0].cue, w[1].t_secs - w[0].t_secs) else {
                continue;
            };
            if dt <= 0.0 {
                continue;
            }
            let v = (Vector3::from(w[1].tcp_position_m) - Vector3::from(w[0].tcp_position_m)) / dt;
            let f = Vector3::from(c.force_n);
            if f.norm() > 0.01 && v.norm() > 0.005 {
                sum += f.dot(&v) / (f.norm() * v.norm());
                n += 1;
            }
        }
        (n > 0).then(|| sum / n as f64)
    }
}

/// The slave joint states that make the per-tick rows ([`TrialData::ticks`]): those that
/// decode and carry the seven arm joints, in log-time order.
pub fn tick_joint_states(log: &LogContents) -> Vec<(u64, JointState)> {
    log.typed(&topics::SLAVE_JOINT_STATES)
        .into_iter()
        .filter_map(|(t, js)| {
            js.ok()
                .filter(|js| js.position.len() >= 7)
                .map(|js| (t, js))
        })
        .collect()
}

fn tick_cue(c: &Cue) -> TickCue {
    TickCue {
        force_n: [c.cue_shaped[0], c.cue_shaped[1], c.cue_shaped[2]],
        torque_nm: [c.cue_shaped[3], c.cue_shaped[4], c.cue_shaped[5]],
        raw_force_norm_n: Vector3::new(c.cue_raw[0], c.cue_raw[1], c.cue_raw[2]).norm(),
        informative_torques_nm: c.informative_torques_nm,
        zone: c.zone,
        f: c.f,
        alpha: c.alpha,
        d_e_m: if c.d_e_m < 0.0 {
            f64::INFINITY
        } else {
            c.d_e_m
        },
        d_u_m: if c.d_u_m < 0.0 {
            f64::INFINITY
        } else {
            c.d_u_m
        },
        target_grasp: c.target_grasp,
    }
}

/// Median of sorted values.
pub fn median_sorted(x: &[f64]) -> Option<f64> {
    let n = x.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(x[n / 2]),
        _ => Some(0.5 * (x[n / 2 - 1] + x[n / 2])),
    }
}

/// An object's parts as (object name, part index, part frame in the object's CoM frame, part).
type Parts = Vec<(String, usize, nalgebra::Isometry3<f64>, PartSection)>;

fn object_parts(scenario: &Scenario) -> (Parts, Vec<(String, String, Point3<f64>)>) {
    let mut parts = Vec::new();
    for o in &scenario.file.objects {
        for (k, p) in o.parts.iter().enumerate() {
            let (c, r) = match p {
                PartSection::Box {
                    center_m, rpy_rad, ..
                }
                | PartSection::Cylinder {
                    center_m, rpy_rad, ..
                } => (center_m, rpy_rad),
            };
            parts.push((o.name.clone(), k, pose_from_rpy(c, r), p.clone()));
        }
    }
    // The named grasps, in their object's frame.
    let named = scenario
        .grasps
        .iter()
        .filter_map(|g| {
            let o = scenario.file.objects.get(g.object)?;
            Some((
                o.name.clone(),
                g.name.clone(),
                Point3::from(g.com_from_grasp.translation.vector),
            ))
        })
        .collect();
    (parts, named)
}

/// Distance from a point (part frame) to a part, m (0 inside).
fn part_distance(p: &PartSection, x: &Point3<f64>) -> f64 {
    match p {
        PartSection::Box { size_m, .. } => {
            let d = Vector3::new(
                (x.x.abs() - 0.5 * size_m[0]).max(0.0),
                (x.y.abs() - 0.5 * size_m[1]).max(0.0),
                (x.z.abs() - 0.5 * size_m[2]).max(0.0),
            );
            d.norm()
        }
        PartSection::Cylinder {
            radius_m, height_m, ..
        } => {
            let radial = ((x.x * x.x + x.y * x.y).sqrt() - radius_m).max(0.0);
            let axial = (x.z.abs() - 0.5 * height_m).max(0.0);
            (radial * radial + axial * axial).sqrt()
        }
    }
}

fn nearest_part(parts: &Parts, object: &str, x: Point3<f64>) -> Option<usize> {
    parts
        .iter()
        .filter(|(o, ..)| o == object)
        .map(|(_, k, pose, p)| (*k, part_distance(p, &pose.inverse_transform_point(&x))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// The label of the part a grasp at `x` (object frame) holds: the names of the scenario's
/// named grasps on the same part (e.g. `horizontal_bar`), else `<object> part <k>`; the
/// object's name when it has one part.
fn part_label(
    (parts, named): &(Parts, Vec<(String, String, Point3<f64>)>),
    object: &str,
    x: Point3<f64>,
) -> String {
    let Some(k) = nearest_part(parts, object, x) else {
        return object.to_string();
    };
    if parts.iter().filter(|(o, ..)| o == object).count() == 1 {
        return object.to_string();
    }
    let mut names: Vec<&str> = named
        .iter()
        .filter(|(o, _, p)| o == object && nearest_part(parts, object, *p) == Some(k))
        .map(|(_, n, _)| n.as_str())
        .collect();
    names.sort_unstable();
    if names.is_empty() {
        format!("{object} part {k}")
    } else {
        names.join("+")
    }
}

/// A marker's triangles on the x-y plane (cubes: their top face as two triangles; triangle
/// lists: every triangle). Other marker types are not scene solids.
fn top_shape(m: &Marker) -> Option<TopShape> {
    let kind = if m.ns == "table" {
        ShapeKind::Table
    } else if m.ns.starts_with("obstacle") {
        ShapeKind::Obstacle
    } else {
        ShapeKind::Object
    };
    let iso = m.pose.to_isometry();
    let xy = |p: Point3<f64>| {
        let w = iso * p;
        [w.x, w.y]
    };
    let triangles_xy_m = match m.r#type {
        1 => {
            // CUBE: the footprint of its eight corners as two triangles per face pair.
            let (a, b, c) = (0.5 * m.scale.x, 0.5 * m.scale.y, 0.5 * m.scale.z);
            let corners: Vec<[f64; 2]> = [-1.0, 1.0]
                .iter()
                .flat_map(|sx| {
                    [-1.0, 1.0].iter().flat_map(move |sy| {
                        [-1.0, 1.0]
                            .iter()
                            .map(move |sz| Point3::new(sx * a, sy * b, sz * c))
                    })
                })
                .map(xy)
                .collect();
            // Faces of the box (as quads), each as two triangles.
            const FACES: [[usize; 4]; 6] = [
                [0, 1, 3, 2],
                [4, 5, 7, 6],
                [0, 1, 5, 4],
                [2, 3, 7, 6],
                [0, 2, 6, 4],
                [1, 3, 7, 5],
            ];
            FACES
                .iter()
                .flat_map(|f| {
                    [
                        [corners[f[0]], corners[f[1]], corners[f[2]]],
                        [corners[f[0]], corners[f[2]], corners[f[3]]],
                    ]
                })
                .collect()
        }
        11 => m
            .points
            .chunks_exact(3)
            .map(|t| {
                let p = |i: usize| xy(Point3::new(t[i].x, t[i].y, t[i].z));
                [p(0), p(1), p(2)]
            })
            .collect(),
        _ => return None,
    };
    Some(TopShape {
        kind,
        name: m.ns.clone(),
        triangles_xy_m,
    })
}
