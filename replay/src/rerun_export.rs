//! Rerun export of a graspcue log (`graspcue rerun LOG.mcap --save OUT.rrd | --spawn |
//! --connect [URL]`), with the `rerun` SDK 0.36.3.
//!
//! The log is read with [`graspcue_log::mcap_read`] and everything is logged on one timeline,
//! `sim_time`: a duration, the MCAP log time in ns (which is sim time). Latched topics are logged
//! at their log time (0), link geometry and styling as static data. `world` is the Panda base
//! frame `panda_link0` (z up); transforms are named `parent_from_child`.
//!
//! | entity | what | rows |
//! |---|---|---|
//! | `world` | `ViewCoordinates` right-handed, z up (static) | 1 |
//! | `world/scene/<ns>` | `/scene/markers` per namespace (`table`, `obstacle/<name>`, `object/<name>`): CUBE → `Boxes3D`, CYLINDER → `Cylinders3D`, SPHERE → `Ellipsoids3D`, TRIANGLE_LIST → `Mesh3D`, marker colours kept | one per marker message touching the namespace |
//! | `world/scene/object/<name>` | also `Transform3D` `world_from_com` at each `/tf` sample of `object/<name>` (the carried object moves); its shapes are then in the CoM frame | + `/tf` samples (+1 at the marker time) |
//! | `world/cloud` | `/camera/points` as `Points3D`, coloured by normal (one row per log time; clouds of one time are merged) | clouds |
//! | `world/slave/link0` | the base column's `Capsules3D` (static) | 1 |
//! | `world/slave/link<i>`, i = 1..7 | the link's `Capsules3D` in the link frame (static) and `Transform3D` `world_from_link<i>` (FK of `/slave/joint_states`) per arm sample | 1 + samples |
//! | `world/slave/link7/hand` | `Transform3D` `link7_from_hand` and the palm `Boxes3D` (static) | 2 |
//! | `world/slave/link7/hand/{left,right}_finger` | the finger `Boxes3D` (static) and a translation per change of the opening | 1 + changes |
//! | `world/slave/link7/hand/tcp` | `Transform3D` `hand_from_tcp` and `TransformAxes3D` (static) | 2 |
//! | `world/slave/link7/hand/tcp/cue_force` | `/cue/wrench`'s force as an `Arrows3D` in the TCP frame (its own frame, so no rotation), cleared after the reach | wrenches (+1) |
//! | `world/slave/tcp_path` | the TCP path so far, a growing `LineStrips3D` | see below |
//! | `world/master/...` | a Panda master (joint names `master_panda_joint*` and `master/panda_link0` on `/tf_static`): `Transform3D` `world_from_master_base` (static) on `world/master`, then the same links with `master_base_from_link<i>` | as the slave |
//! | `world/grasps/by_class` | every `/grasps/ranking` candidate as an `Arrows3D` along its approach axis (TCP z) ending at `pose_base`, class ids with an `AnnotationContext` (desired green, undesired red, unknown grey) | rankings (+1 static) |
//! | `world/grasps/by_cost` | the same arrows coloured by `H` (viridis, linear from the ranking's smallest to its largest finite `H`; unreachable or undefined grey) | rankings |
//! | `world/grasps/selected` | the candidate with `selected` (best `R'`), thicker | rankings with one |
//! | `world/grasps/target` | the `Cue` message's `target_grasp` (its candidate's pose, or the `/tf` frame `target_grasp` for an index outside the pool), on every change, cleared when none and after the reach | changes |
//! | `plots/cue_force_n`, `plots/f`, `plots/alpha`, `plots/d_e_m`, `plots/d_u_m` | `Scalars` from every `/cue` message: shaped cue force magnitude, `f`, `alpha`, `d_e`, `d_u` (non-finite values are logged as NaN, a gap) | 1 (static `SeriesLines`) + `/cue` messages |
//! | `plots/informative_torque_nm/joint_<j>`, j = 1..7 | `Cue::informative_torques_nm[j-1]` | 1 + `/cue` messages |
//! | `plots/cost_h` | `H` of the current hand pose: `/cost` with `grasp_index == -1` | 1 + those messages (absent without any) |
//! | `events` | `/trial/events` as `TextLog` (`kind: detail`; collision, ik_failure and timeout as warnings) | events |
//!
//! Rates. Joint states and cues are in the log every control tick (1 kHz), and by default the
//! export keeps every tick: the arm transforms at every joint-state tick
//! ([`ExportOptions::arm_period_secs`] `None`) and the series at every `/cue` message
//! ([`ExportOptions::series_period_secs`] `None`). Logged column-wise (`send_columns`), a row
//! costs about 36 bytes in the `.rrd`: the golden 9.2 s Task I P7 trial (both Panda arms, the
//! master until the grasp) gives 6.2 MB, a 20 s Task I P7 trial that times out (both arms moving
//! throughout) 19 MB, well below the 40 MB at which we would decimate to the `/tf` rate. Either
//! period can be set (e.g. 0.02 s, the `/tf` rate) to decimate; the first and the last sample are
//! always kept. The TCP path is sampled every
//! [`ExportOptions::tcp_path_period_secs`] (the `/tf` rate) and the whole path so far is
//! re-logged every [`ExportOptions::tcp_path_redraw_period_secs`], so the strip grows with time
//! at a size quadratic only in the number of redraws.
//!
//! A grasp log (`graspcue grasps`, no joint states) gets the scene, the cloud, the candidates and
//! the arm at the start configuration of the scenario in its metadata, at time 0.
//!
//! The blueprint (the SDK's `rerun::blueprint` API, sent into the same stream, active and
//! default): a horizontal split with, on the left, tabs with two 3D views of `world` (candidates
//! by class, and by `H`) and, on the right, the time series (cue force; `f` and `alpha`; `d_e`
//! and `d_u`; `H` when logged; informative torques) and the event log, each only when its
//! entities exist.
//!
//! [`ExportSummary`] holds every entity path with the number of rows logged to it, sorted.

use crate::ReplayError;
use graspcue_log::mcap_read::{read_file, LogContents};
use graspcue_log::msgs::{
    GraspCandidate, GraspRanking, JointState, Marker, MarkerArray, Pose, RosMessage,
    TransformStamped,
};
use graspcue_log::scenario::Scenario;
use graspcue_log::topics::{self, Topic};
use graspcue_log::trial_log::{
    MASTER_FRAME_PREFIX, MASTER_PANDA_JOINTS, OBJECT_FRAME_PREFIX, TARGET_FRAME,
};
use graspcue_model::panda::{fk, Data, FrameId, JointVector, Model, NQ};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rerun::log::{Chunk, TimeColumn};
use rerun::time::{TimeInt, TimeType};
use rerun::{AsComponents, RecordingStream, SerializedComponentColumn, TimePoint, Timeline};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The timeline every temporal row is logged on (a duration: sim time).
pub const TIMELINE: &str = "sim_time";
/// The application id of the recordings made by [`export_to`].
pub const APPLICATION_ID: &str = "graspcue";
/// The gRPC URL of a local viewer (`rerun` listens there by default).
pub const DEFAULT_CONNECT_URL: &str = rerun::DEFAULT_CONNECT_URL;

/// What to export and how densely.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportOptions {
    /// Period of the arms' link transforms, s; `None`: every joint-state tick.
    pub arm_period_secs: Option<f64>,
    /// Period of the `/cue` series, s; `None`: every `/cue` message.
    pub series_period_secs: Option<f64>,
    /// Sampling period of the TCP path, s.
    pub tcp_path_period_secs: f64,
    /// How often the TCP path so far is re-logged, s.
    pub tcp_path_redraw_period_secs: f64,
    /// Length of the cue force arrow per newton, m/N.
    pub force_arrow_m_per_n: f64,
    /// Length of a grasp candidate's approach arrow, m.
    pub grasp_arrow_m: f64,
    /// Send the default blueprint (3D views and plots).
    pub blueprint: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            arm_period_secs: None,
            series_period_secs: None,
            tcp_path_period_secs: 0.02,
            tcp_path_redraw_period_secs: 0.1,
            force_arrow_m_per_n: 0.005,
            grasp_arrow_m: 0.05,
            blueprint: true,
        }
    }
}

/// What an export logged.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportSummary {
    /// The log.
    pub log: PathBuf,
    /// Rows logged per entity path (`/world/slave/link1`, ...), static rows included.
    pub entities: BTreeMap<String, usize>,
    /// What was left out and why, with counts (undecodable messages, unsupported markers, ...).
    pub skipped: BTreeMap<String, usize>,
    /// Log time span of the temporal rows, s.
    pub sim_secs: f64,
    /// Whether a blueprint was sent.
    pub blueprint: bool,
}

impl ExportSummary {
    /// Rows of every entity.
    pub fn total_rows(&self) -> usize {
        self.entities.values().sum()
    }

    /// One line per entity (sorted), then what was skipped.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "rerun export of {}: {} entities, {} rows, {:.3} s of sim time{}",
            self.log.display(),
            self.entities.len(),
            self.total_rows(),
            self.sim_secs,
            if self.blueprint { ", blueprint" } else { "" }
        );
        let width = self.entities.keys().map(|k| k.len()).max().unwrap_or(0);
        for (path, rows) in &self.entities {
            let _ = writeln!(s, "  {path:<width$} {rows:>7}");
        }
        for (what, n) in &self.skipped {
            let _ = writeln!(s, "  skipped: {what}: {n}");
        }
        s
    }
}

/// Where [`export_to`] sends the recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sink {
    /// Write an `.rrd` file.
    Save(PathBuf),
    /// Spawn a viewer (`rerun` on `PATH`) and stream to it.
    Spawn,
    /// Stream to a running viewer or server at this gRPC URL (`rerun+http://host:port/proxy`).
    Connect(String),
}

fn rr_err(e: impl std::fmt::Display) -> ReplayError {
    ReplayError::Rerun(e.to_string())
}

/// Reads a log for export: fails when the file cannot be read or holds nothing MCAP.
pub fn open_log(path: &Path) -> Result<LogContents, ReplayError> {
    let log = read_file(path).map_err(|e| ReplayError::Log(e.to_string()))?;
    if log.profile.is_none() && log.messages.is_empty() && log.metadata.is_empty() {
        return Err(ReplayError::Log(format!(
            "{}: not an MCAP log (no readable header, message or metadata)",
            path.display()
        )));
    }
    Ok(log)
}

/// Exports the log at `log_path` into `rec`.
pub fn export(
    log_path: &Path,
    rec: &RecordingStream,
    opts: &ExportOptions,
) -> Result<ExportSummary, ReplayError> {
    let log = open_log(log_path)?;
    export_log(log_path, &log, rec, opts)
}

/// Reads the log, opens the sink, exports and flushes. With [`Sink::Save`] the log is read
/// before the file is created, and a partial file is removed when the export fails.
pub fn export_to(
    log_path: &Path,
    sink: &Sink,
    opts: &ExportOptions,
) -> Result<ExportSummary, ReplayError> {
    let log = open_log(log_path)?;
    let name = log_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "log".into());
    let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID).recording_name(name);
    let rec = match sink {
        Sink::Save(path) => builder.save(path),
        Sink::Spawn => builder.spawn(),
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()),
    }
    .map_err(|e| match sink {
        Sink::Save(path) => ReplayError::Rerun(format!("{}: {e}", path.display())),
        _ => rr_err(e),
    })?;
    let result = export_log(log_path, &log, &rec, opts).and_then(|summary| {
        rec.flush_blocking().map_err(rr_err)?;
        Ok(summary)
    });
    drop(rec);
    if result.is_err() {
        if let Sink::Save(path) = sink {
            let _ = std::fs::remove_file(path);
        }
    }
    result
}

// ---------------------------------------------------------------------------------------------
// Logging with row counts.

struct Emitter<'a> {
    rec: &'a RecordingStream,
    timeline: Timeline,
    rows: BTreeMap<String, usize>,
    min_nanos: Option<u64>,
    max_nanos: Option<u64>,
}

fn time_i64(nanos: u64) -> i64 {
    i64::try_from(nanos).unwrap_or(i64::MAX)
}

impl<'a> Emitter<'a> {
    fn new(rec: &'a RecordingStream) -> Self {
        Emitter {
            rec,
            timeline: Timeline::new(TIMELINE, TimeType::DurationNs),
            rows: BTreeMap::new(),
            min_nanos: None,
            max_nanos: None,
        }
    }

    fn seen(&mut self, nanos: u64) {
        self.min_nanos = Some(self.min_nanos.map_or(nanos, |m| m.min(nanos)));
        self.max_nanos = Some(self.max_nanos.map_or(nanos, |m| m.max(nanos)));
    }

    fn count(&mut self, path: &str, n: usize) {
        *self.rows.entry(format!("/{path}")).or_default() += n;
    }

    /// One row: static when `time_nanos` is `None`.
    fn row(
        &mut self,
        path: &str,
        time_nanos: Option<u64>,
        arch: &dyn AsComponents,
    ) -> Result<(), ReplayError> {
        let timepoint = match time_nanos {
            None => TimePoint::default(),
            Some(t) => {
                self.seen(t);
                TimePoint::default().with(self.timeline, TimeInt::new_temporal(time_i64(t)))
            }
        };
        let chunk = Chunk::builder(path)
            .with_archetype_auto_row(timepoint, arch)
            .build()
            .map_err(rr_err)?;
        self.rec.send_chunk(chunk);
        self.count(path, 1);
        Ok(())
    }

    fn static_row(&mut self, path: &str, arch: &dyn AsComponents) -> Result<(), ReplayError> {
        self.row(path, None, arch)
    }

    /// Many rows at once, one per time.
    fn columns(
        &mut self,
        path: &str,
        times_nanos: &[u64],
        columns: impl IntoIterator<Item = SerializedComponentColumn>,
    ) -> Result<(), ReplayError> {
        if times_nanos.is_empty() {
            return Ok(());
        }
        for &t in times_nanos {
            self.seen(t);
        }
        let time =
            TimeColumn::new_duration_nanos(TIMELINE, times_nanos.iter().map(|&t| time_i64(t)));
        self.rec
            .send_columns(path, [time], columns)
            .map_err(rr_err)?;
        self.count(path, times_nanos.len());
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Conversions.

fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(r: &UnitQuaternion<f64>) -> rerun::components::RotationQuat {
    let q = r.quaternion();
    rerun::components::RotationQuat(rerun::datatypes::Quaternion::from_xyzw([
        q.i as f32, q.j as f32, q.k as f32, q.w as f32,
    ]))
}

fn pose_iso(p: &Pose) -> Isometry3<f64> {
    let q = Quaternion::new(
        p.orientation.w,
        p.orientation.x,
        p.orientation.y,
        p.orientation.z,
    );
    let rotation = if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        rotation,
    )
}

fn transform_iso(t: &TransformStamped) -> Isometry3<f64> {
    let r = &t.transform.rotation;
    let q = Quaternion::new(r.w, r.x, r.y, r.z);
    let rotation = if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    let p = &t.transform.translation;
    Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), rotation)
}

fn transform3d(iso: &Isometry3<f64>) -> rerun::Transform3D {
    rerun::Transform3D::from_translation(v3(&iso.translation.vector))
        .with_quaternion(quat(&iso.rotation))
}

fn rgba(r: f32, g: f32, b: f32, a: f32) -> rerun::Color {
    let c = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    rerun::Color::from_unmultiplied_rgba(c(r), c(g), c(b), c(a))
}

/// Viridis, piecewise linear through five anchors, `x` in 0..1.
fn viridis(x: f64) -> rerun::Color {
    const ANCHORS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = x * (ANCHORS.len() - 1) as f64;
    let i = (s.floor() as usize).min(ANCHORS.len() - 2);
    let f = s - i as f64;
    let ch = |k: usize| (ANCHORS[i][k] + f * (ANCHORS[i + 1][k] - ANCHORS[i][k])).round() as u8;
    rerun::Color::from_rgb(ch(0), ch(1), ch(2))
}

const GREY: (u8, u8, u8) = (150, 150, 150);
const DESIRED: (u8, u8, u8) = (46, 204, 64);
const UNDESIRED: (u8, u8, u8) = (230, 57, 70);

fn finite_or_nan(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

/// An entity path part from free text (marker namespaces, object names).
fn path_part(s: &str) -> String {
    let cleaned: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if cleaned.is_empty() {
        "_".into()
    } else {
        cleaned
    }
}

/// A namespace such as `obstacle/wall` as entity path parts.
fn ns_path(ns: &str) -> String {
    let parts: Vec<String> = ns
        .split('/')
        .filter(|p| !p.is_empty())
        .map(path_part)
        .collect();
    if parts.is_empty() {
        "unnamed".into()
    } else {
        parts.join("/")
    }
}

/// The indices of `times` kept at `period_nanos`: the first, each one at least a period after
/// the last kept (with 1 % slack for rounded tick times), and the last.
fn decimate(times: &[u64], period_secs: Option<f64>) -> Vec<usize> {
    let period = match period_secs {
        Some(p) if p.is_finite() && p > 0.0 => (p * 1e9).round() as u64,
        _ => return (0..times.len()).collect(),
    };
    let slack = period / 100;
    let mut kept = Vec::new();
    let mut last: Option<u64> = None;
    for (i, &t) in times.iter().enumerate() {
        if last.is_none_or(|l| t + slack >= l.saturating_add(period)) {
            kept.push(i);
            last = Some(t);
        }
    }
    if let (Some(&k), Some(n)) = (kept.last(), times.len().checked_sub(1)) {
        if k != n {
            kept.push(n);
        }
    }
    kept
}

fn typed<M: RosMessage>(
    log: &LogContents,
    topic: &Topic<M>,
    skipped: &mut BTreeMap<String, usize>,
) -> Vec<(u64, M)> {
    let mut out = Vec::new();
    for (t, m) in log.typed(topic) {
        match m {
            Ok(m) => out.push((t, m)),
            Err(_) => {
                *skipped
                    .entry(format!("{}: undecodable messages", topic.name()))
                    .or_default() += 1
            }
        }
    }
    out
}

fn skip(skipped: &mut BTreeMap<String, usize>, what: impl Into<String>) {
    *skipped.entry(what.into()).or_default() += 1;
}

// ---------------------------------------------------------------------------------------------
// The export.

/// Exports an already read log (`log_path` names it in the summary and messages).
pub fn export_log(
    log_path: &Path,
    log: &LogContents,
    rec: &RecordingStream,
    opts: &ExportOptions,
) -> Result<ExportSummary, ReplayError> {
    let mut em = Emitter::new(rec);
    let mut skipped = BTreeMap::new();
    let model = Model::panda_with_hand();

    em.static_row("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;

    let tf = typed(log, &topics::TF, &mut skipped);
    let tf_static = typed(log, &topics::TF_STATIC, &mut skipped);

    log_markers(&mut em, log, &tf, &mut skipped)?;
    log_cloud(&mut em, log, &mut skipped)?;

    // The arms.
    let slave_states = typed(log, &topics::SLAVE_JOINT_STATES, &mut skipped);
    let mut slave = ArmTrack::default();
    for (t, js) in &slave_states {
        match joints(js) {
            Some(q) => {
                slave.times.push(*t);
                slave.q.push(q);
                slave.opening_m.push(opening(js, &model));
            }
            None => skip(&mut skipped, "/slave/joint_states: fewer than 7 positions"),
        }
    }
    if slave.times.is_empty() {
        // A grasp log: the scenario's start configuration, at the first log time.
        match start_configuration(log_path, log) {
            Ok(q) => {
                let t0 = log.messages.first().map_or(0, |m| m.log_time);
                slave.times.push(t0);
                slave.q.push(q);
                slave.opening_m.push(model.finger_opening_m);
            }
            Err(what) => skip(&mut skipped, format!("slave arm not drawn: {what}")),
        }
    }
    let slave_style = ArmStyle {
        link: rgba(0.93, 0.93, 0.93, 1.0),
        hand: rgba(0.35, 0.35, 0.38, 1.0),
    };
    log_arm(
        &mut em,
        &model,
        "world/slave",
        &slave,
        opts,
        &slave_style,
        None,
    )?;
    log_tcp_path(&mut em, &model, "world/slave", &slave, opts)?;

    let master_states = typed(log, &topics::MASTER_JOINT_STATES, &mut skipped);
    if !master_states.is_empty() {
        let is_panda = master_states.iter().all(|(_, js)| {
            js.name.len() >= NQ
                && js.name[..NQ]
                    .iter()
                    .zip(MASTER_PANDA_JOINTS)
                    .all(|(a, b)| a == b)
        });
        let base = tf_static
            .iter()
            .flat_map(|(_, m)| m.transforms.iter())
            .find(|t| t.child_frame_id == format!("{MASTER_FRAME_PREFIX}panda_link0"))
            .map(transform_iso);
        match (is_panda, base) {
            (true, Some(world_from_master_base)) => {
                let mut master = ArmTrack::default();
                for (t, js) in &master_states {
                    if let Some(q) = joints(js) {
                        master.times.push(*t);
                        master.q.push(q);
                        // The master's fingers follow the slave's, as on `/tf`.
                        master.opening_m.push(opening_at(&slave, *t, &model));
                    }
                }
                let style = ArmStyle {
                    link: rgba(0.55, 0.7, 0.95, 1.0),
                    hand: rgba(0.25, 0.35, 0.6, 1.0),
                };
                log_arm(
                    &mut em,
                    &model,
                    "world/master",
                    &master,
                    opts,
                    &style,
                    Some(&world_from_master_base),
                )?;
            }
            (true, None) => skip(
                &mut skipped,
                "master arm not drawn: no master/panda_link0 on /tf_static",
            ),
            (false, _) => skip(
                &mut skipped,
                "master arm not drawn: not a Panda master (impedance device)",
            ),
        }
    }

    // Grasps, cue and plots.
    let rankings = typed(log, &topics::GRASP_RANKING, &mut skipped);
    log_rankings(&mut em, &rankings, opts)?;
    let cues = typed(log, &topics::CUE, &mut skipped);
    let reach_end = cues
        .last()
        .and_then(|(t_last, _)| slave.times.iter().find(|&&t| t > *t_last).copied());
    log_target(&mut em, &rankings, &cues, &tf, reach_end, opts)?;
    log_cue_series(&mut em, &cues, opts)?;
    let wrenches = typed(log, &topics::CUE_WRENCH, &mut skipped);
    log_cue_force(&mut em, &wrenches, reach_end, opts)?;
    let costs = typed(log, &topics::COST, &mut skipped);
    log_cost(&mut em, &costs)?;
    let events = typed(log, &topics::TRIAL_EVENTS, &mut skipped);
    log_events(&mut em, &events)?;

    if opts.blueprint {
        blueprint(&em.rows)
            .send(rec, rerun::blueprint::BlueprintActivation::default())
            .map_err(rr_err)?;
    }

    let sim_secs = match (em.min_nanos, em.max_nanos) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
        _ => 0.0,
    };
    Ok(ExportSummary {
        log: log_path.to_path_buf(),
        entities: em.rows,
        skipped,
        sim_secs,
        blueprint: opts.blueprint,
    })
}

fn joints(js: &JointState) -> Option<JointVector> {
    (js.position.len() >= NQ && js.position[..NQ].iter().all(|x| x.is_finite()))
        .then(|| JointVector::from_column_slice(&js.position[..NQ]))
}

fn opening(js: &JointState, model: &Model) -> f64 {
    if js.position.len() >= NQ + 2 {
        let o = js.position[NQ] + js.position[NQ + 1];
        if o.is_finite() {
            return o;
        }
    }
    model.finger_opening_m
}

fn opening_at(track: &ArmTrack, t: u64, model: &Model) -> f64 {
    let i = track.times.partition_point(|&x| x <= t);
    match i.checked_sub(1) {
        Some(i) => track.opening_m[i],
        None => track
            .opening_m
            .first()
            .copied()
            .unwrap_or(model.finger_opening_m),
    }
}

fn start_configuration(log_path: &Path, log: &LogContents) -> Result<JointVector, String> {
    let meta = log
        .metadata_named("scenario")
        .ok_or("no scenario metadata")?;
    let text = meta.entries.get("text").ok_or("no scenario text")?;
    let name = meta
        .entries
        .get("name")
        .cloned()
        .unwrap_or_else(|| "scenario.toml".into());
    let scenario = Scenario::from_text(&log_path.join(name), text)
        .map_err(|e| format!("scenario in the log: {e}"))?;
    Ok(scenario.q_start)
}

// ---------------------------------------------------------------------------------------------
// Scene markers.

#[derive(Default)]
struct Shapes {
    box_centers: Vec<[f32; 3]>,
    box_half_sizes: Vec<[f32; 3]>,
    box_rotations: Vec<rerun::components::RotationQuat>,
    box_colors: Vec<rerun::Color>,
    cyl_centers: Vec<[f32; 3]>,
    cyl_lengths: Vec<f32>,
    cyl_radii: Vec<f32>,
    cyl_rotations: Vec<rerun::components::RotationQuat>,
    cyl_colors: Vec<rerun::Color>,
    ell_centers: Vec<[f32; 3]>,
    ell_half_sizes: Vec<[f32; 3]>,
    ell_rotations: Vec<rerun::components::RotationQuat>,
    ell_colors: Vec<rerun::Color>,
    mesh_positions: Vec<[f32; 3]>,
    mesh_normals: Vec<[f32; 3]>,
    mesh_colors: Vec<rerun::Color>,
}

/// Which shape archetypes an entity holds (to clear the ones a later message drops).
#[derive(Clone, Copy, Default, PartialEq, Eq)]
struct ShapeKinds {
    boxes: bool,
    cylinders: bool,
    ellipsoids: bool,
    mesh: bool,
}

fn marker_color(c: &graspcue_log::msgs::ColorRGBA) -> rerun::Color {
    // An all-zero colour is the message default: draw it grey rather than invisible.
    if c.r == 0.0 && c.g == 0.0 && c.b == 0.0 && c.a == 0.0 {
        return rerun::Color::from_rgb(GREY.0, GREY.1, GREY.2);
    }
    rgba(c.r, c.g, c.b, c.a)
}

impl Shapes {
    /// Adds a marker given in the world, expressed in the entity frame `frame_from_world`.
    fn add(
        &mut self,
        m: &Marker,
        frame_from_world: &Isometry3<f64>,
        skipped: &mut BTreeMap<String, usize>,
    ) {
        let pose = frame_from_world * pose_iso(&m.pose);
        let s = Vector3::new(m.scale.x, m.scale.y, m.scale.z);
        let color = marker_color(&m.color);
        match m.r#type {
            Marker::CUBE => {
                self.box_centers.push(v3(&pose.translation.vector));
                self.box_half_sizes.push(v3(&(s * 0.5)));
                self.box_rotations.push(quat(&pose.rotation));
                self.box_colors.push(color);
            }
            Marker::SPHERE => {
                self.ell_centers.push(v3(&pose.translation.vector));
                self.ell_half_sizes.push(v3(&(s * 0.5)));
                self.ell_rotations.push(quat(&pose.rotation));
                self.ell_colors.push(color);
            }
            Marker::CYLINDER => {
                self.cyl_centers.push(v3(&pose.translation.vector));
                self.cyl_lengths.push(s.z as f32);
                self.cyl_radii.push((s.x.max(s.y) * 0.5) as f32);
                self.cyl_rotations.push(quat(&pose.rotation));
                self.cyl_colors.push(color);
            }
            Marker::TRIANGLE_LIST => {
                let per_vertex = m.colors.len() == m.points.len();
                for (k, tri) in m.points.chunks_exact(3).enumerate() {
                    let p: Vec<Vector3<f64>> = tri
                        .iter()
                        .map(|p| {
                            pose.transform_point(&nalgebra::Point3::new(
                                p.x * s.x,
                                p.y * s.y,
                                p.z * s.z,
                            ))
                            .coords
                        })
                        .collect();
                    let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
                    let n = if n.norm() > 1e-12 {
                        n.normalize()
                    } else {
                        Vector3::z()
                    };
                    for (j, p) in p.iter().enumerate() {
                        self.mesh_positions.push(v3(p));
                        self.mesh_normals.push(v3(&n));
                        self.mesh_colors.push(if per_vertex {
                            marker_color(&m.colors[3 * k + j])
                        } else {
                            color
                        });
                    }
                }
            }
            other => skip(skipped, format!("/scene/markers: marker type {other}")),
        }
    }

    fn kinds(&self) -> ShapeKinds {
        ShapeKinds {
            boxes: !self.box_centers.is_empty(),
            cylinders: !self.cyl_centers.is_empty(),
            ellipsoids: !self.ell_centers.is_empty(),
            mesh: !self.mesh_positions.is_empty(),
        }
    }

    /// Logs the shapes at `t` (each kind present; `clear` the kinds that were there before).
    fn log(
        self,
        em: &mut Emitter<'_>,
        path: &str,
        t: u64,
        before: ShapeKinds,
    ) -> Result<ShapeKinds, ReplayError> {
        use rerun::components::FillMode;
        let now = self.kinds();
        if now.boxes {
            em.row(
                path,
                Some(t),
                &rerun::Boxes3D::from_centers_and_half_sizes(self.box_centers, self.box_half_sizes)
                    .with_quaternions(self.box_rotations)
                    .with_colors(self.box_colors)
                    .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.boxes {
            em.row(path, Some(t), &rerun::Boxes3D::clear_fields())?;
        }
        if now.cylinders {
            em.row(
                path,
                Some(t),
                &rerun::Cylinders3D::from_lengths_and_radii(self.cyl_lengths, self.cyl_radii)
                    .with_centers(self.cyl_centers)
                    .with_quaternions(self.cyl_rotations)
                    .with_colors(self.cyl_colors)
                    .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.cylinders {
            em.row(path, Some(t), &rerun::Cylinders3D::clear_fields())?;
        }
        if now.ellipsoids {
            em.row(
                path,
                Some(t),
                &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                    self.ell_centers,
                    self.ell_half_sizes,
                )
                .with_quaternions(self.ell_rotations)
                .with_colors(self.ell_colors)
                .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.ellipsoids {
            em.row(path, Some(t), &rerun::Ellipsoids3D::clear_fields())?;
        }
        if now.mesh {
            em.row(
                path,
                Some(t),
                &rerun::Mesh3D::new(self.mesh_positions)
                    .with_vertex_normals(self.mesh_normals)
                    .with_vertex_colors(self.mesh_colors),
            )?;
        } else if before.mesh {
            em.row(path, Some(t), &rerun::Mesh3D::clear_fields())?;
        }
        Ok(now)
    }
}

fn is_world_frame(frame: &str) -> bool {
    matches!(frame, "" | graspcue_log::grasp_report::BASE_FRAME | "world")
}

fn log_markers(
    em: &mut Emitter<'_>,
    log: &LogContents,
    tf: &[(u64, graspcue_log::msgs::TFMessage)],
    skipped: &mut BTreeMap<String, usize>,
) -> Result<(), ReplayError> {
    let arrays: Vec<(u64, MarkerArray)> = typed(log, &topics::SCENE_MARKERS, skipped);
    // `world_from_com` of every object with frames on `/tf`, in time order.
    let mut object_frames: BTreeMap<String, Vec<(u64, Isometry3<f64>)>> = BTreeMap::new();
    for (t, m) in tf {
        for tr in &m.transforms {
            if let Some(name) = tr.child_frame_id.strip_prefix(OBJECT_FRAME_PREFIX) {
                if is_world_frame(&tr.header.frame_id) {
                    object_frames
                        .entry(format!("object/{name}"))
                        .or_default()
                        .push((*t, transform_iso(tr)));
                }
            }
        }
    }
    // The markers alive per namespace and id, updated message by message.
    let mut alive: BTreeMap<String, BTreeMap<i32, Marker>> = BTreeMap::new();
    let mut kinds: BTreeMap<String, ShapeKinds> = BTreeMap::new();
    let mut frame_logged: BTreeMap<String, bool> = BTreeMap::new();
    for (t, array) in &arrays {
        let mut touched: Vec<String> = Vec::new();
        for m in &array.markers {
            if !is_world_frame(&m.header.frame_id) {
                skip(
                    skipped,
                    format!(
                        "/scene/markers: frame {:?} is not the base",
                        m.header.frame_id
                    ),
                );
                continue;
            }
            match m.action {
                Marker::DELETEALL => {
                    touched.extend(alive.keys().cloned());
                    alive.clear();
                }
                Marker::DELETE => {
                    if let Some(ns) = alive.get_mut(&m.ns) {
                        ns.remove(&m.id);
                    }
                    touched.push(m.ns.clone());
                }
                _ => {
                    alive
                        .entry(m.ns.clone())
                        .or_default()
                        .insert(m.id, m.clone());
                    touched.push(m.ns.clone());
                }
            }
        }
        touched.sort();
        touched.dedup();
        for ns in touched {
            let path = format!("world/scene/{}", ns_path(&ns));
            let frames = object_frames.get(&ns);
            // Shapes of an object that moves are in its CoM frame at its first `/tf` sample.
            let world_from_frame = frames
                .and_then(|f| f.first())
                .map(|(_, iso)| *iso)
                .unwrap_or_else(Isometry3::identity);
            let frame_from_world = world_from_frame.inverse();
            let markers = alive.get(&ns);
            let before = kinds.get(&ns).copied().unwrap_or_default();
            match markers.filter(|m| !m.is_empty()) {
                None => {
                    if before != ShapeKinds::default() {
                        em.row(&path, Some(*t), &rerun::Clear::flat())?;
                        kinds.insert(ns.clone(), ShapeKinds::default());
                    }
                }
                Some(markers) => {
                    let mut shapes = Shapes::default();
                    for m in markers.values() {
                        shapes.add(m, &frame_from_world, skipped);
                    }
                    let now = shapes.log(em, &path, *t, before)?;
                    kinds.insert(ns.clone(), now);
                }
            }
            if let Some(frames) = frames {
                if !frame_logged.get(&ns).copied().unwrap_or(false) {
                    frame_logged.insert(ns.clone(), true);
                    let mut times: Vec<u64> = frames.iter().map(|(t, _)| *t).collect();
                    let mut isos: Vec<Isometry3<f64>> = frames.iter().map(|(_, i)| *i).collect();
                    if times.first().is_some_and(|&t0| t0 > *t) {
                        times.insert(0, *t);
                        isos.insert(0, world_from_frame);
                    }
                    log_transforms(em, &path, &times, &isos)?;
                }
            }
        }
    }
    Ok(())
}

fn log_transforms(
    em: &mut Emitter<'_>,
    path: &str,
    times: &[u64],
    isos: &[Isometry3<f64>],
) -> Result<(), ReplayError> {
    let columns = rerun::Transform3D::new()
        .with_many_translation(isos.iter().map(|i| v3(&i.translation.vector)))
        .with_many_quaternion(isos.iter().map(|i| quat(&i.rotation)))
        .columns_of_unit_batches()
        .map_err(rr_err)?;
    em.columns(path, times, columns)
}

// ---------------------------------------------------------------------------------------------
// The cloud.

fn log_cloud(
    em: &mut Emitter<'_>,
    log: &LogContents,
    skipped: &mut BTreeMap<String, usize>,
) -> Result<(), ReplayError> {
    let clouds = typed(log, &topics::CAMERA_POINTS, skipped);
    let mut by_time: BTreeMap<u64, (Vec<[f32; 3]>, Vec<rerun::Color>)> = BTreeMap::new();
    for (t, m) in &clouds {
        if !is_world_frame(&m.header.frame_id) {
            skip(
                skipped,
                format!(
                    "/camera/points: frame {:?} is not the base",
                    m.header.frame_id
                ),
            );
            continue;
        }
        match m.points_normals() {
            Ok((points, normals)) => {
                let entry = by_time.entry(*t).or_default();
                for (p, n) in points.iter().zip(&normals) {
                    if p.iter().all(|x| x.is_finite()) {
                        entry.0.push(*p);
                        let c = |x: f32| {
                            if x.is_finite() {
                                0.5 + 0.5 * x
                            } else {
                                0.5
                            }
                        };
                        entry.1.push(rgba(c(n[0]), c(n[1]), c(n[2]), 1.0));
                    }
                }
            }
            Err(_) => skip(skipped, "/camera/points: unreadable clouds"),
        }
    }
    for (t, (points, colors)) in by_time {
        em.row(
            "world/cloud",
            Some(t),
            &rerun::Points3D::new(points)
                .with_colors(colors)
                .with_radii([0.002]),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The arms.

#[derive(Default)]
struct ArmTrack {
    times: Vec<u64>,
    q: Vec<JointVector>,
    opening_m: Vec<f64>,
}

struct ArmStyle {
    link: rerun::Color,
    hand: rerun::Color,
}

/// Static link and hand geometry, then the link transforms (`base_from_link<i>`, the root's own
/// transform `world_from_base` static when given) and the finger translations.
fn log_arm(
    em: &mut Emitter<'_>,
    model: &Model,
    root: &str,
    track: &ArmTrack,
    opts: &ExportOptions,
    style: &ArmStyle,
    world_from_base: Option<&Isometry3<f64>>,
) -> Result<(), ReplayError> {
    use rerun::components::FillMode;
    if track.times.is_empty() {
        return Ok(());
    }
    if let Some(iso) = world_from_base {
        em.static_row(root, &transform3d(iso))?;
    }
    for link in 0..=NQ {
        let caps: Vec<_> = model
            .link_capsules
            .iter()
            .filter(|c| c.link == link)
            .collect();
        if caps.is_empty() {
            continue;
        }
        let mut lengths = Vec::new();
        let mut radii = Vec::new();
        let mut translations = Vec::new();
        let mut rotations = Vec::new();
        for c in caps {
            let d = c.b_m - c.a_m;
            lengths.push(d.norm() as f32);
            radii.push(c.radius_m as f32);
            translations.push(v3(&c.a_m));
            let r = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
                if d.z < 0.0 {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                } else {
                    UnitQuaternion::identity()
                }
            });
            rotations.push(quat(&r));
        }
        let n = lengths.len();
        em.static_row(
            &format!("{root}/link{link}"),
            &rerun::Capsules3D::from_lengths_and_radii(lengths, radii)
                .with_translations(translations)
                .with_quaternions(rotations)
                .with_colors(vec![style.link; n])
                .with_fill_mode(FillMode::Solid),
        )?;
    }
    // Link transforms.
    let kept = decimate(&track.times, opts.arm_period_secs);
    let times: Vec<u64> = kept.iter().map(|&i| track.times[i]).collect();
    let mut data = Data::new(model);
    let mut per_link: Vec<Vec<Isometry3<f64>>> = vec![Vec::with_capacity(kept.len()); NQ];
    for &i in &kept {
        fk(model, &mut data, &track.q[i]);
        for (link, isos) in per_link.iter_mut().enumerate() {
            isos.push(data.world_from(FrameId::Link(link as u8 + 1)).to_isometry());
        }
    }
    for (link, isos) in per_link.iter().enumerate() {
        log_transforms(em, &format!("{root}/link{}", link + 1), &times, isos)?;
    }
    // Hand, fingers, TCP.
    let hand = format!("{root}/link{NQ}/hand");
    em.static_row(&hand, &transform3d(&model.link7_from_hand().to_isometry()))?;
    let boxes = model.hand_boxes_at_opening(0.0);
    for b in &boxes {
        let path = match b.name {
            "palm" => hand.clone(),
            name => format!("{hand}/{name}"),
        };
        em.static_row(
            &path,
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [v3(&b.center_m)],
                [v3(&b.half_extents_m)],
            )
            .with_colors([style.hand])
            .with_fill_mode(FillMode::Solid),
        )?;
    }
    // Finger translations (each finger moves by half the opening), on change.
    let mut finger_times = Vec::new();
    let mut finger_openings = Vec::new();
    for (t, o) in track.times.iter().zip(&track.opening_m) {
        if finger_openings
            .last()
            .is_none_or(|last: &f64| (last - o).abs() > 1e-6)
        {
            finger_times.push(*t);
            finger_openings.push(*o);
        }
    }
    for (name, sign) in [("left_finger", 1.0), ("right_finger", -1.0)] {
        let columns = rerun::Transform3D::new()
            .with_many_translation(
                finger_openings
                    .iter()
                    .map(|o| [0.0, (sign * o / 2.0) as f32, 0.0]),
            )
            .columns_of_unit_batches()
            .map_err(rr_err)?;
        em.columns(&format!("{hand}/{name}"), &finger_times, columns)?;
    }
    let tcp = format!("{hand}/tcp");
    em.static_row(&tcp, &transform3d(&model.hand_from_tcp.to_isometry()))?;
    em.static_row(&tcp, &rerun::TransformAxes3D::new(0.05))?;
    Ok(())
}

fn log_tcp_path(
    em: &mut Emitter<'_>,
    model: &Model,
    root: &str,
    track: &ArmTrack,
    opts: &ExportOptions,
) -> Result<(), ReplayError> {
    if track.times.len() < 2 {
        return Ok(());
    }
    let mut data = Data::new(model);
    let samples = decimate(&track.times, Some(opts.tcp_path_period_secs));
    let redraws: Vec<usize> = decimate(
        &samples.iter().map(|&i| track.times[i]).collect::<Vec<_>>(),
        Some(opts.tcp_path_redraw_period_secs),
    );
    let mut points: Vec<[f32; 3]> = Vec::with_capacity(samples.len());
    let mut next = 0;
    let path = format!("{root}/tcp_path");
    for (k, &i) in samples.iter().enumerate() {
        fk(model, &mut data, &track.q[i]);
        points.push(v3(&data.world_from(FrameId::Tcp).translation));
        if redraws.get(next) == Some(&k) {
            next += 1;
            if points.len() >= 2 {
                em.row(
                    &path,
                    Some(track.times[i]),
                    &rerun::LineStrips3D::new([points.clone()])
                        .with_colors([rerun::Color::from_rgb(255, 140, 0)])
                        .with_radii([0.002]),
                )?;
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Grasp candidates.

/// An arrow along the approach axis (the grasp frame's z) ending at the grasp point.
fn approach_arrow(world_from_grasp: &Isometry3<f64>, length_m: f64) -> ([f32; 3], [f32; 3]) {
    let iso = world_from_grasp;
    let z = iso.rotation * Vector3::z() * length_m;
    (v3(&(iso.translation.vector - z)), v3(&z))
}

fn class_of(c: &GraspCandidate) -> u16 {
    match c.grasp_class {
        GraspCandidate::CLASS_DESIRED => 0,
        GraspCandidate::CLASS_UNDESIRED => 1,
        _ => 255,
    }
}

fn log_rankings(
    em: &mut Emitter<'_>,
    rankings: &[(u64, GraspRanking)],
    opts: &ExportOptions,
) -> Result<(), ReplayError> {
    if rankings.is_empty() {
        return Ok(());
    }
    em.static_row(
        "world/grasps/by_class",
        &rerun::AnnotationContext::new([
            (
                0u16,
                "desired",
                rerun::Rgba32::from_rgb(DESIRED.0, DESIRED.1, DESIRED.2),
            ),
            (
                1u16,
                "undesired",
                rerun::Rgba32::from_rgb(UNDESIRED.0, UNDESIRED.1, UNDESIRED.2),
            ),
            (
                255u16,
                "unknown",
                rerun::Rgba32::from_rgb(GREY.0, GREY.1, GREY.2),
            ),
        ]),
    )?;
    for (t, ranking) in rankings {
        let (origins, vectors): (Vec<_>, Vec<_>) = ranking
            .candidates
            .iter()
            .map(|c| approach_arrow(&pose_iso(&c.pose_base), opts.grasp_arrow_m))
            .unzip();
        em.row(
            "world/grasps/by_class",
            Some(*t),
            &rerun::Arrows3D::from_vectors(vectors.clone())
                .with_origins(origins.clone())
                .with_class_ids(ranking.candidates.iter().map(class_of))
                .with_radii([0.0015])
                .with_show_labels(false),
        )?;
        let finite: Vec<f64> = ranking
            .candidates
            .iter()
            .filter(|c| c.reachable)
            .map(|c| c.cost_h)
            .filter(|h| h.is_finite())
            .collect();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let colors: Vec<rerun::Color> = ranking
            .candidates
            .iter()
            .map(|c| {
                if !c.reachable
                    || !c.cost_h.is_finite()
                    || c.grasp_class == GraspCandidate::CLASS_UNKNOWN
                {
                    rerun::Color::from_rgb(GREY.0, GREY.1, GREY.2)
                } else if hi > lo {
                    viridis((c.cost_h - lo) / (hi - lo))
                } else {
                    viridis(0.0)
                }
            })
            .collect();
        em.row(
            "world/grasps/by_cost",
            Some(*t),
            &rerun::Arrows3D::from_vectors(vectors)
                .with_origins(origins)
                .with_colors(colors)
                .with_radii([0.0015]),
        )?;
        if let Some(c) = ranking.candidates.iter().find(|c| c.selected) {
            let (o, v) = approach_arrow(&pose_iso(&c.pose_base), opts.grasp_arrow_m * 1.4);
            em.row(
                "world/grasps/selected",
                Some(*t),
                &rerun::Arrows3D::from_vectors([v])
                    .with_origins([o])
                    .with_colors([rerun::Color::from_rgb(0, 190, 255)])
                    .with_radii([0.003])
                    .with_labels([format!("selected {} (best R')", c.index)]),
            )?;
        }
    }
    Ok(())
}

/// The target of every `/cue` tick, on change.
fn log_target(
    em: &mut Emitter<'_>,
    rankings: &[(u64, GraspRanking)],
    cues: &[(u64, graspcue_log::msgs::Cue)],
    tf: &[(u64, graspcue_log::msgs::TFMessage)],
    reach_end: Option<u64>,
    opts: &ExportOptions,
) -> Result<(), ReplayError> {
    const PATH: &str = "world/grasps/target";
    let target_frames: Vec<(u64, Isometry3<f64>)> = tf
        .iter()
        .filter_map(|(t, m)| {
            m.transforms
                .iter()
                .find(|tr| tr.child_frame_id == TARGET_FRAME)
                .map(|tr| (*t, transform_iso(tr)))
        })
        .collect();
    let mut current: Option<i32> = None;
    let mut shown = false;
    for (t, cue) in cues {
        if current == Some(cue.target_grasp) {
            continue;
        }
        current = Some(cue.target_grasp);
        let ranking = rankings
            .iter()
            .rev()
            .find(|(tr, _)| tr <= t)
            .or(rankings.first())
            .map(|(_, r)| r);
        let pose = if cue.target_grasp < 0 {
            None
        } else {
            ranking
                .and_then(|r| {
                    r.candidates
                        .iter()
                        .find(|c| i64::from(c.index) == i64::from(cue.target_grasp))
                })
                .map(|c| pose_iso(&c.pose_base))
                .or_else(|| {
                    // Outside the pool (the scenario's intuitive grasp): the `/tf` target frame.
                    target_frames
                        .iter()
                        .find(|(tt, _)| tt >= t)
                        .or(target_frames.last())
                        .map(|(_, iso)| *iso)
                })
        };
        match pose {
            Some(pose) => {
                let (o, v) = approach_arrow(&pose, opts.grasp_arrow_m * 1.6);
                em.row(
                    PATH,
                    Some(*t),
                    &rerun::Arrows3D::from_vectors([v])
                        .with_origins([o])
                        .with_colors([rerun::Color::from_rgb(255, 215, 0)])
                        .with_radii([0.004])
                        .with_labels([format!("target {}", cue.target_grasp)]),
                )?;
                shown = true;
            }
            None if shown => {
                em.row(PATH, Some(*t), &rerun::Clear::flat())?;
                shown = false;
            }
            None => {}
        }
    }
    if let (true, Some(t)) = (shown, reach_end) {
        em.row(PATH, Some(t), &rerun::Clear::flat())?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Cue, cost, events.

fn log_scalars(
    em: &mut Emitter<'_>,
    path: &str,
    name: &str,
    times: &[u64],
    values: Vec<f64>,
) -> Result<(), ReplayError> {
    if times.is_empty() {
        return Ok(());
    }
    em.static_row(path, &rerun::SeriesLines::new().with_names([name]))?;
    let columns = rerun::Scalars::new(values.into_iter().map(finite_or_nan))
        .columns_of_unit_batches()
        .map_err(rr_err)?;
    em.columns(path, times, columns)
}

fn log_cue_series(
    em: &mut Emitter<'_>,
    cues: &[(u64, graspcue_log::msgs::Cue)],
    opts: &ExportOptions,
) -> Result<(), ReplayError> {
    let all_times: Vec<u64> = cues.iter().map(|(t, _)| *t).collect();
    let kept = decimate(&all_times, opts.series_period_secs);
    let times: Vec<u64> = kept.iter().map(|&i| all_times[i]).collect();
    let series = |f: &dyn Fn(&graspcue_log::msgs::Cue) -> f64| -> Vec<f64> {
        kept.iter().map(|&i| f(&cues[i].1)).collect()
    };
    log_scalars(
        em,
        "plots/cue_force_n",
        "|cue force| (N)",
        &times,
        series(&|c| Vector3::new(c.cue_shaped[0], c.cue_shaped[1], c.cue_shaped[2]).norm()),
    )?;
    log_scalars(em, "plots/f", "f(d_e)", &times, series(&|c| c.f))?;
    log_scalars(
        em,
        "plots/alpha",
        "alpha(d_u)",
        &times,
        series(&|c| c.alpha),
    )?;
    // A distance of -1 means "no candidate of the class": a gap (NaN) in the plot.
    let distance = |d: f64| if d < 0.0 { f64::NAN } else { d };
    log_scalars(
        em,
        "plots/d_e_m",
        "d_e (m)",
        &times,
        series(&|c| distance(c.d_e_m)),
    )?;
    log_scalars(
        em,
        "plots/d_u_m",
        "d_u (m)",
        &times,
        series(&|c| distance(c.d_u_m)),
    )?;
    for j in 0..NQ {
        log_scalars(
            em,
            &format!("plots/informative_torque_nm/joint_{}", j + 1),
            &format!("tau_{} (N m)", j + 1),
            &times,
            series(&|c| c.informative_torques_nm[j]),
        )?;
    }
    Ok(())
}

fn log_cue_force(
    em: &mut Emitter<'_>,
    wrenches: &[(u64, graspcue_log::msgs::WrenchStamped)],
    reach_end: Option<u64>,
    opts: &ExportOptions,
) -> Result<(), ReplayError> {
    const PATH: &str = "world/slave/link7/hand/tcp/cue_force";
    if wrenches.is_empty() {
        return Ok(());
    }
    em.static_row(
        PATH,
        &rerun::Arrows3D::update_fields()
            .with_colors([rerun::Color::from_rgb(230, 0, 200)])
            .with_radii([0.004]),
    )?;
    let times: Vec<u64> = wrenches.iter().map(|(t, _)| *t).collect();
    let vectors = wrenches.iter().map(|(_, w)| {
        let f = &w.wrench.force;
        let v = Vector3::new(f.x, f.y, f.z) * opts.force_arrow_m_per_n;
        if v.iter().all(|x| x.is_finite()) {
            v3(&v)
        } else {
            [0.0; 3]
        }
    });
    let columns = rerun::Arrows3D::update_fields()
        .with_vectors(vectors)
        .columns_of_unit_batches()
        .map_err(rr_err)?;
    em.columns(PATH, &times, columns)?;
    if let Some(t) = reach_end.filter(|t| times.last().is_some_and(|l| t > l)) {
        em.row(
            PATH,
            Some(t),
            &rerun::Arrows3D::update_fields().with_vectors(Vec::<[f32; 3]>::new()),
        )?;
    }
    Ok(())
}

fn log_cost(
    em: &mut Emitter<'_>,
    costs: &[(u64, graspcue_log::msgs::Cost)],
) -> Result<(), ReplayError> {
    let hand: Vec<&(u64, graspcue_log::msgs::Cost)> =
        costs.iter().filter(|(_, c)| c.grasp_index == -1).collect();
    let times: Vec<u64> = hand.iter().map(|(t, _)| *t).collect();
    let values: Vec<f64> = hand.iter().map(|(_, c)| c.cost_h).collect();
    log_scalars(em, "plots/cost_h", "H (hand pose)", &times, values)
}

fn log_events(
    em: &mut Emitter<'_>,
    events: &[(u64, graspcue_log::msgs::TrialEvent)],
) -> Result<(), ReplayError> {
    use graspcue_log::msgs::TrialEvent;
    for (t, e) in events {
        let text = if e.detail.is_empty() {
            e.kind.clone()
        } else {
            format!("{}: {}", e.kind, e.detail)
        };
        let level = match e.kind.as_str() {
            TrialEvent::KIND_COLLISION | TrialEvent::KIND_IK_FAILURE | TrialEvent::KIND_TIMEOUT => {
                rerun::components::TextLogLevel::WARN
            }
            _ => rerun::components::TextLogLevel::INFO,
        };
        em.row(
            "events",
            Some(*t),
            &rerun::TextLog::new(text).with_level(level),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Blueprint.

fn blueprint(rows: &BTreeMap<String, usize>) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TextLogView, TimeSeriesView,
        Vertical,
    };
    let has = |p: &str| rows.contains_key(p);
    let has_under = |p: &str| rows.keys().any(|k| k.starts_with(p));
    let view_3d = |name: &str, hide: &str| -> ContainerLike {
        Spatial3DView::new(name)
            .with_origin("/world")
            .with_contents(["/world/**".to_string(), format!("- {hide}")])
            .into()
    };
    let scene = Tabs::new([
        view_3d("3D: grasps by class", "/world/grasps/by_cost"),
        view_3d("3D: grasps by H", "/world/grasps/by_class"),
    ]);
    let mut plots: Vec<ContainerLike> = Vec::new();
    let mut series = |name: &str, paths: &[&str]| {
        let present: Vec<String> = paths
            .iter()
            .filter(|p| has(p) || has_under(&format!("{p}/")))
            .map(|p| {
                if has(p) {
                    p.to_string()
                } else {
                    format!("{p}/**")
                }
            })
            .collect();
        if !present.is_empty() {
            plots.push(
                TimeSeriesView::new(name)
                    .with_origin("/plots")
                    .with_contents(present)
                    .into(),
            );
        }
    };
    series("cue force", &["/plots/cue_force_n"]);
    series("zone f, repulsion alpha", &["/plots/f", "/plots/alpha"]);
    series("distances d_e, d_u", &["/plots/d_e_m", "/plots/d_u_m"]);
    series("H of the hand pose", &["/plots/cost_h"]);
    series("informative torques", &["/plots/informative_torque_nm"]);
    if has("/events") {
        plots.push(TextLogView::new("events").with_origin("/events").into());
    }
    if plots.is_empty() {
        Blueprint::new(scene)
    } else {
        Blueprint::new(
            Horizontal::new([scene.into(), Vertical::new(plots).into()])
                .with_column_shares([0.6, 0.4]),
        )
    }
    .with_auto_views(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_first_last_and_the_period() {
        let times: Vec<u64> = (0..=100).map(|k| k * 1_000_000).collect();
        let kept = decimate(&times, Some(0.02));
        assert_eq!(kept.first(), Some(&0));
        assert_eq!(kept.last(), Some(&100));
        assert_eq!(kept.len(), 6);
        assert_eq!(decimate(&times, None).len(), 101);
        assert_eq!(decimate(&[], Some(0.02)), Vec::<usize>::new());
    }

    #[test]
    fn entity_parts_are_sanitised() {
        assert_eq!(ns_path("obstacle/wall"), "obstacle/wall");
        assert_eq!(ns_path("a b//c"), "a_b/c");
        assert_eq!(ns_path(""), "unnamed");
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), rerun::Color::from_rgb(68, 1, 84));
        assert_eq!(viridis(1.0), rerun::Color::from_rgb(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
