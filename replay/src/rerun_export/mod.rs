//! Rerun export of a graspcue log (`graspcue rerun LOG.mcap --save OUT.rrd | --spawn |
//! --connect [URL]`, and the live stream of `graspcue record --rerun-connect [URL] |
//! --rerun-spawn`), with the `rerun` SDK 0.36.3.
//!
//! One code path for both: an [`Exporter`] takes the messages of a log one at a time in
//! log-time order ([`Exporter::message`]), handles each log time once all its messages are in,
//! sends what it has at every [`Exporter::flush`] and the rest at [`Exporter::finish`].
//! [`export_log`] feeds it a whole log read from a file and flushes once at the end; the
//! recorder's live stream feeds it every message as the recorder writes it and flushes every
//! 50 ms of sim time. Nothing it logs depends on where the flushes fall (everything that needs
//! a later message waits for it, or for the end, and an entity's rows are sent in time order),
//! so a live stream and the `.rrd` of the finished log hold the same rows in the same order;
//! only their chunking differs.
//!
//! Everything is logged on one timeline, `sim_time`: a duration, the MCAP log time in ns (which
//! is sim time). Latched topics are logged at their log time (0), link geometry and styling as
//! static data. `world` is the Panda base frame `panda_link0` (z up); transforms are named
//! `parent_from_child`.
//!
//! The links are drawn with the Panda's visual meshes ([`ArmGeometry::Meshes`]: franka_description's
//! Collada files, [`graspcue_log::meshes`], each in its link frame, which is our FK frame), the
//! master's translucent; without them (no directory, a missing or unreadable file) with the
//! model's collision capsules and hand boxes ([`ArmGeometry::Capsules`]), and
//! [`ExportSummary::geometry`] says which and why. Either way each link entity gets one static
//! row of geometry.
//!
//! | entity | what | rows |
//! |---|---|---|
//! | `world` | `ViewCoordinates` right-handed, z up (static) | 1 |
//! | `world/scene/<ns>` | `/scene/markers` per namespace (`table`, `obstacle/<name>`, `object/<name>`): CUBE → `Boxes3D`, CYLINDER → `Cylinders3D`, SPHERE → `Ellipsoids3D`, TRIANGLE_LIST → `Mesh3D`, marker colours kept | one per marker message touching the namespace |
//! | `world/scene/object/<name>` | also `Transform3D` `world_from_com` at each `/tf` sample of `object/<name>` (the carried object moves); its shapes are then in the CoM frame of its first sample (an object whose first sample comes after its markers is drawn again then, in that frame) | + `/tf` samples (+1 for such a late first sample) |
//! | `world/cloud` | `/camera/points` as `Points3D`, coloured by normal (one row per log time; clouds of one time are merged) | clouds |
//! | `world/slave/link0` | the base: `link0.dae` as `Mesh3D`, or the base column's `Capsules3D` (static) | 1 |
//! | `world/slave/link<i>`, i = 1..7 | the link's `Mesh3D` (`link<i>.dae`) or `Capsules3D` in the link frame (static) and `Transform3D` `world_from_link<i>` (FK of `/slave/joint_states`) per arm sample | 1 + samples |
//! | `world/slave/link7/hand` | `Transform3D` `link7_from_hand` and the hand's `Mesh3D` (`hand.dae`) or palm `Boxes3D` (static) | 2 |
//! | `world/slave/link7/hand/{left,right}_finger` | the finger's `Mesh3D` (`finger.dae` at the finger joint's origin, the right one turned by π about z) or `Boxes3D` (static) and a translation per change of the opening | 1 + changes |
//! | `world/slave/link7/hand/tcp` | `Transform3D` `hand_from_tcp` and `TransformAxes3D` (static) | 2 |
//! | `world/slave/link7/hand/tcp/cue_force` | `/cue/wrench`'s force as an `Arrows3D` in the TCP frame (its own frame, so no rotation), cleared after the reach | wrenches (+1) |
//! | `world/slave/tcp_path` | the TCP path so far, a growing `LineStrips3D` | see below |
//! | `world/master/...` | a Panda master (joint names `master_panda_joint*` and `master/panda_link0` on `/tf_static`): `Transform3D` `world_from_master_base` (static) on `world/master`, then the same links with `master_base_from_link<i>`; meshes translucent (`albedo_factor` alpha 0.4) | as the slave |
//! | `world/grasps/by_class` | every `/grasps/ranking` candidate as an `Arrows3D` along its approach axis (TCP z) ending at `pose_base`, class ids with an `AnnotationContext` (desired green, undesired red, unknown grey) | rankings (+1 static) |
//! | `world/grasps/by_cost` | the same arrows coloured by `H` (viridis, linear from the ranking's smallest to its largest finite `H`; unreachable or undefined grey) | rankings |
//! | `world/grasps/selected` | the candidate with `selected` (best `R'`), thicker | rankings with one |
//! | `world/grasps/target` | the `Cue` message's `target_grasp` (its candidate's pose in the latest ranking, or the first `/tf` frame `target_grasp` at or after the cue for an index outside the pool), on every change, cleared when none and after the reach | changes (+1) |
//! | `plots/cue_force_n`, `plots/f`, `plots/alpha`, `plots/d_e_m`, `plots/d_u_m` | `Scalars` from every `/cue` message: shaped cue force magnitude, `f`, `alpha`, `d_e`, `d_u` (non-finite values are logged as NaN, a gap) | 1 (static `SeriesLines`) + `/cue` messages |
//! | `plots/informative_torque_nm/joint_<j>`, j = 1..7 | `Cue::informative_torques_nm[j-1]` | 1 + `/cue` messages |
//! | `plots/cost_h` | `H` of the current hand pose: `/cost` with `grasp_index == -1` | 1 + those messages (absent without any) |
//! | `events` | `/trial/events` as `TextLog` (`kind: detail`; collision, ik_failure and timeout as warnings) | events |
//!
//! "After the reach" is the first log time with a slave joint state but no `/cue` after one
//! with a `/cue` (the trial's grasp decision: the recorder logs a cue every tick of the reach
//! only); the cue force arrow and the target are cleared there.
//!
//! Rates. Joint states and cues are in the log every control tick (1 kHz), and by default the
//! export keeps every tick: the arm transforms at every joint-state tick
//! ([`ExportOptions::arm_period_secs`] `None`) and the series at every `/cue` message
//! ([`ExportOptions::series_period_secs`] `None`). Logged column-wise (`send_columns`), a row
//! costs about 36 bytes in the `.rrd`: the golden 9.2 s Task I P7 trial (both Panda arms, the
//! master until the grasp) gives 6.2 MB, a 20 s Task I P7 trial that times out (both arms moving
//! throughout) 19 MB, well below the 40 MB at which we would decimate to the `/tf` rate; the
//! meshes add their vertices, normals, colours and triangles once per arm (about 5.5 MB each:
//! 17 MB for the golden P7 trial). Either period can be set (e.g. 0.02 s, the `/tf`
//! rate) to decimate; the first and the last sample are always kept. The TCP path is sampled
//! every [`ExportOptions::tcp_path_period_secs`] (the `/tf` rate) and the whole path so far is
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
//! entities exist. A live stream sends it again when a flush adds one of those entities.
//!
//! [`ExportSummary`] holds every entity path with the number of rows logged to it, sorted.

use crate::ReplayError;
use graspcue_log::mcap_read::{read_file, LogContents};
use graspcue_log::meshes::PandaMeshes;
use graspcue_log::msgs::{
    Cost, Cue, GraspCandidate, GraspRanking, JointState, Marker, MarkerArray, PointCloud2,
    RosMessage, TFMessage, TransformStamped, TrialEvent, WrenchStamped,
};
use graspcue_log::run_meta::{ScenarioMeta, METADATA_SCENARIO};
use graspcue_log::topics;
use graspcue_log::trial_log::{
    MASTER_FRAME_PREFIX, MASTER_PANDA_JOINTS, OBJECT_FRAME_PREFIX, TARGET_FRAME,
};
use graspcue_model::panda::{fk, Data, FrameId, JointVector, Model, NQ};
use graspcue_scenario::Scenario;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rerun::log::{Chunk, TimeColumn};
use rerun::time::{TimeInt, TimeType};
use rerun::{AsComponents, RecordingStream, SerializedComponentColumn, TimePoint, Timeline};
use std::collections::{BTreeMap, VecDeque};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod arm;
mod blueprint;
mod convert;
mod series;
mod shapes;
use arm::*;
use blueprint::*;
use convert::*;
use series::*;
use shapes::*;

/// The timeline every temporal row is logged on (a duration: sim time).
pub const TIMELINE: &str = "sim_time";
/// The application id of the recordings made by [`export_to`] and the live stream.
pub const APPLICATION_ID: &str = "graspcue";
/// The gRPC URL of a local viewer (`rerun` listens there by default).
pub const DEFAULT_CONNECT_URL: &str = rerun::DEFAULT_CONNECT_URL;

/// How the links are drawn.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum ArmGeometry {
    /// The model's collision capsules and hand boxes.
    #[default]
    Capsules,
    /// franka_description's visual meshes in this directory (capsules if they cannot be read).
    Meshes(PathBuf),
}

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
    /// Meshes or capsules.
    pub geometry: ArmGeometry,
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
            geometry: ArmGeometry::Capsules,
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
    /// How the links were drawn: `meshes from DIR`, `capsules`, or `capsules (the reason the
    /// meshes were not used)`.
    pub geometry: String,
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
        if !self.geometry.is_empty() {
            let _ = writeln!(s, "  links: {}", self.geometry);
        }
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

/// Checks a `--connect` URL's scheme (`rerun://`, `rerun+http://`, `rerun+https://`).
pub fn check_connect_url(url: &str) -> Result<(), String> {
    if ["rerun://", "rerun+http://", "rerun+https://"]
        .iter()
        .any(|scheme| url.starts_with(scheme))
    {
        Ok(())
    } else {
        Err(format!(
            "{url:?}: expected a URL such as {DEFAULT_CONNECT_URL}"
        ))
    }
}

/// Opens a recording stream of `name` into `sink` (an `.rrd` file, a spawned viewer, a viewer
/// or server at a URL).
pub fn open_sink(sink: &Sink, name: &str) -> Result<RecordingStream, ReplayError> {
    let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID).recording_name(name);
    match sink {
        Sink::Save(path) => builder.save(path),
        Sink::Spawn => builder.spawn(),
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()),
    }
    .map_err(|source| match sink {
        Sink::Save(path) => ReplayError::RerunSave {
            path: path.clone(),
            source: Box::new(source),
        },
        _ => ReplayError::from(source),
    })
}

/// Reads a log for export: fails when the file cannot be read or holds nothing MCAP.
pub fn open_log(path: &Path) -> Result<LogContents, ReplayError> {
    let log = read_file(path)?;
    if log.profile.is_none() && log.messages.is_empty() && log.metadata.is_empty() {
        return Err(ReplayError::NotMcap {
            path: path.to_path_buf(),
        });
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
    let rec = open_sink(sink, &name)?;
    let result = export_log(log_path, &log, &rec, opts).and_then(|summary| {
        rec.flush_blocking()?;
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

/// Exports an already read log (`log_path` names it in the summary and messages): every
/// metadata record and message into one [`Exporter`], flushed once at the end.
pub fn export_log(
    log_path: &Path,
    log: &LogContents,
    rec: &RecordingStream,
    opts: &ExportOptions,
) -> Result<ExportSummary, ReplayError> {
    let mut ex = Exporter::new(log_path, rec, opts)?;
    for m in &log.metadata {
        ex.metadata(&m.name, &m.entries);
    }
    for m in &log.messages {
        ex.message(log.topic_of(m), m.log_time, &m.data)?;
    }
    ex.finish()
}

// ---------------------------------------------------------------------------------------------
// Logging with row counts.

struct Emitter {
    rec: RecordingStream,
    timeline: Timeline,
    rows: BTreeMap<String, usize>,
    min_nanos: Option<u64>,
    max_nanos: Option<u64>,
}

fn time_i64(nanos: u64) -> i64 {
    i64::try_from(nanos).unwrap_or(i64::MAX)
}

impl Emitter {
    fn new(rec: &RecordingStream) -> Self {
        Emitter {
            rec: rec.clone(),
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
            .build()?;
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
        self.rec.send_columns(path, [time], columns)?;
        self.count(path, times_nanos.len());
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The exporter.

/// A message of a topic the export draws, decoded.
enum Msg {
    TfStatic(TFMessage),
    Tf(TFMessage),
    Markers(MarkerArray),
    Cloud(PointCloud2),
    Ranking(GraspRanking),
    Slave(JointState),
    Master(JointState),
    Cue(Cue),
    Wrench(WrenchStamped),
    Cost(Cost),
    Event(TrialEvent),
}

impl Msg {
    /// The order in which one log time's messages are handled: frames before what is drawn in
    /// them, the slave's opening before the master (its fingers follow the slave's), the
    /// ranking before the cue targets it resolves.
    fn rank(&self) -> u8 {
        match self {
            Msg::TfStatic(_) => 0,
            Msg::Tf(_) => 1,
            Msg::Markers(_) => 2,
            Msg::Cloud(_) => 3,
            Msg::Ranking(_) => 4,
            Msg::Slave(_) => 5,
            Msg::Master(_) => 6,
            Msg::Cue(_) => 7,
            Msg::Wrench(_) => 8,
            Msg::Cost(_) => 9,
            Msg::Event(_) => 10,
        }
    }
}

/// `None`: a topic the export does not draw; `Some(Err)`: undecodable.
fn decode_msg(topic: &str, data: &[u8]) -> Option<Result<Msg, ()>> {
    fn d<M: RosMessage>(data: &[u8], f: fn(M) -> Msg) -> Option<Result<Msg, ()>> {
        Some(M::decode(data).map(f).map_err(|_| ()))
    }
    match topic {
        t if t == topics::TF_STATIC.name() => d(data, Msg::TfStatic),
        t if t == topics::TF.name() => d(data, Msg::Tf),
        t if t == topics::SCENE_MARKERS.name() => d(data, Msg::Markers),
        t if t == topics::CAMERA_POINTS.name() => d(data, Msg::Cloud),
        t if t == topics::GRASP_RANKING.name() => d(data, Msg::Ranking),
        t if t == topics::SLAVE_JOINT_STATES.name() => d(data, Msg::Slave),
        t if t == topics::MASTER_JOINT_STATES.name() => d(data, Msg::Master),
        t if t == topics::CUE.name() => d(data, Msg::Cue),
        t if t == topics::CUE_WRENCH.name() => d(data, Msg::Wrench),
        t if t == topics::COST.name() => d(data, Msg::Cost),
        t if t == topics::TRIAL_EVENTS.name() => d(data, Msg::Event),
        _ => None,
    }
}

fn skip(skipped: &mut BTreeMap<String, usize>, what: impl Into<String>) {
    *skipped.entry(what.into()).or_default() += 1;
}

/// Keeps the first time, then each one at least a period after the last kept (with 1 % slack
/// for rounded tick times); the owner keeps the last time too, at the end.
#[derive(Clone, Copy)]
struct Decimator {
    period: Option<u64>,
    slack: u64,
    last: Option<u64>,
}

impl Decimator {
    fn new(period_secs: Option<f64>) -> Self {
        let period = match period_secs {
            Some(p) if p.is_finite() && p > 0.0 => Some((p * 1e9).round() as u64),
            _ => None,
        };
        Decimator {
            period,
            slack: period.map_or(0, |p| p / 100),
            last: None,
        }
    }

    fn keep(&mut self, t: u64) -> bool {
        let keep = match self.period {
            None => true,
            Some(p) => self
                .last
                .is_none_or(|l| t + self.slack >= l.saturating_add(p)),
        };
        if keep {
            self.last = Some(t);
        }
        keep
    }
}

/// An object's `world_from_com` frames on `/tf`.
#[derive(Default)]
struct ObjectFrames {
    first: Option<Isometry3<f64>>,
    /// Whether its entity has started logging them (at the first marker of its namespace).
    logged: bool,
    times: Vec<u64>,
    isos: Vec<Isometry3<f64>>,
}

#[derive(Default)]
struct Scene {
    alive: BTreeMap<String, BTreeMap<i32, Marker>>,
    kinds: BTreeMap<String, ShapeKinds>,
    objects: BTreeMap<String, ObjectFrames>,
    /// Namespaces drawn so far.
    drawn: std::collections::BTreeSet<String>,
}

enum TargetEvent {
    Change {
        t: u64,
        index: i32,
        ranking: Option<Arc<GraspRanking>>,
    },
    /// After the reach: clear.
    Gap { t: u64 },
}

const TARGET_PATH: &str = "world/grasps/target";
const CUE_FORCE_PATH: &str = "world/slave/link7/hand/tcp/cue_force";

#[derive(Clone, Copy, PartialEq, Eq)]
enum MasterKind {
    Unknown,
    Panda,
    NotPanda,
}

/// A log exported message by message. Feed it the log's metadata and its messages in
/// log-time order (ties in file order), [`Exporter::flush`] whenever the viewer should get what
/// has been handled, and [`Exporter::finish`] at the end. A log time is handled once a message
/// of a later time arrives (or at the end), so a flush never splits one.
pub struct Exporter {
    em: Emitter,
    opts: ExportOptions,
    log_path: PathBuf,
    model: Model,
    data: Data,
    meshes: Option<DrawnMeshes>,
    geometry: String,
    skipped: BTreeMap<String, usize>,
    scenario: Option<ScenarioMeta>,
    first_time: Option<u64>,
    group_time: Option<u64>,
    group: Vec<Msg>,
    scene: Scene,
    slave: Arm,
    slave_samples: usize,
    tcp: TcpPath,
    master: Arm,
    master_kind: MasterKind,
    master_base: Option<Isometry3<f64>>,
    /// Master samples waiting for the master base or the slave's first opening.
    master_wait: Vec<(u64, JointVector)>,
    rankings_seen: bool,
    first_ranking: Option<Arc<GraspRanking>>,
    latest_ranking: Option<Arc<GraspRanking>>,
    target_frames: Vec<(u64, Isometry3<f64>)>,
    targets: VecDeque<TargetEvent>,
    target_current: Option<i32>,
    target_shown: bool,
    cue_active: bool,
    series_fns: Vec<SeriesFn>,
    series: ScalarSeries,
    series_dec: Decimator,
    series_unkept: Option<(u64, Vec<f64>)>,
    cost: ScalarSeries,
    wrench_started: bool,
    wrench_last: Option<u64>,
    wrench_times: Vec<u64>,
    wrench_vectors: Vec<[f32; 3]>,
    blueprint_sent: Option<Vec<bool>>,
}

impl Exporter {
    /// An exporter into `rec`; `log_path` names the log in the summary. Logs the world's view
    /// coordinates and, with [`ArmGeometry::Meshes`], reads the meshes (capsules if it cannot).
    pub fn new(
        log_path: &Path,
        rec: &RecordingStream,
        opts: &ExportOptions,
    ) -> Result<Exporter, ReplayError> {
        let model = Model::panda_with_hand();
        let (meshes, geometry) = match &opts.geometry {
            ArmGeometry::Capsules => (None, "capsules".to_string()),
            ArmGeometry::Meshes(dir) => match PandaMeshes::load(dir) {
                Ok(m) => (
                    Some(DrawnMeshes::new(&m)),
                    format!("meshes from {}", dir.display()),
                ),
                Err(e) => (
                    None,
                    format!(
                        "capsules (the Panda's meshes: {e}; run scripts/fetch-meshes or set {})",
                        graspcue_log::meshes::MESHES_ENV
                    ),
                ),
            },
        };
        let series_def = cue_series();
        let mut ex = Exporter {
            em: Emitter::new(rec),
            opts: opts.clone(),
            log_path: log_path.to_path_buf(),
            data: Data::new(&model),
            model,
            meshes,
            geometry,
            skipped: BTreeMap::new(),
            scenario: None,
            first_time: None,
            group_time: None,
            group: Vec::new(),
            scene: Scene::default(),
            slave: Arm::new(
                "world/slave",
                ArmStyle {
                    link: rgba(0.93, 0.93, 0.93, 1.0),
                    hand: rgba(0.35, 0.35, 0.38, 1.0),
                    albedo: None,
                },
                opts.arm_period_secs,
            ),
            slave_samples: 0,
            tcp: TcpPath::new(opts),
            master: Arm::new(
                "world/master",
                ArmStyle {
                    link: rgba(0.55, 0.7, 0.95, 1.0),
                    hand: rgba(0.25, 0.35, 0.6, 1.0),
                    albedo: Some(rerun::Rgba32::from_unmultiplied_rgba(190, 215, 255, 102)),
                },
                opts.arm_period_secs,
            ),
            master_kind: MasterKind::Unknown,
            master_base: None,
            master_wait: Vec::new(),
            rankings_seen: false,
            first_ranking: None,
            latest_ranking: None,
            target_frames: Vec::new(),
            targets: VecDeque::new(),
            target_current: None,
            target_shown: false,
            cue_active: false,
            series_fns: series_def.iter().map(|(_, _, f)| *f).collect(),
            series: ScalarSeries::new(
                series_def
                    .iter()
                    .map(|(p, n, _)| (p.clone(), n.clone()))
                    .collect(),
            ),
            series_dec: Decimator::new(opts.series_period_secs),
            series_unkept: None,
            cost: ScalarSeries::new(vec![("plots/cost_h".into(), "H (hand pose)".into())]),
            wrench_started: false,
            wrench_last: None,
            wrench_times: Vec::new(),
            wrench_vectors: Vec::new(),
            blueprint_sent: None,
        };
        ex.em
            .static_row("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        Ok(ex)
    }

    /// How the links are drawn (see [`ExportSummary::geometry`]).
    pub fn geometry(&self) -> &str {
        &self.geometry
    }

    /// A metadata record of the log (`scenario` gives a grasp log its start configuration).
    pub fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) {
        if name == METADATA_SCENARIO && self.scenario.is_none() {
            self.scenario = Some(ScenarioMeta::from_entries(entries));
        }
    }

    /// One message of the log (any topic; those the export does not draw are ignored).
    pub fn message(&mut self, topic: &str, log_time: u64, data: &[u8]) -> Result<(), ReplayError> {
        self.first_time = Some(self.first_time.map_or(log_time, |f| f.min(log_time)));
        let msg = match decode_msg(topic, data) {
            None => return Ok(()),
            Some(Ok(m)) => m,
            Some(Err(())) => {
                skip(&mut self.skipped, format!("{topic}: undecodable messages"));
                return Ok(());
            }
        };
        match self.group_time {
            Some(g) if log_time == g => self.group.push(msg),
            Some(g) if log_time < g => {
                // Not in log-time order (a file's messages always are): on its own.
                skip(&mut self.skipped, "messages out of log-time order");
                self.handle(log_time, vec![msg])?;
            }
            _ => {
                self.close_group()?;
                self.group_time = Some(log_time);
                self.group.push(msg);
            }
        }
        Ok(())
    }

    fn close_group(&mut self) -> Result<(), ReplayError> {
        if let Some(t) = self.group_time.take() {
            let msgs = std::mem::take(&mut self.group);
            self.handle(t, msgs)?;
        }
        Ok(())
    }

    /// Sends everything handled so far (the log time still open stays for later).
    pub fn flush(&mut self) -> Result<(), ReplayError> {
        self.slave
            .flush(&mut self.em, &self.model, &mut self.data)?;
        self.master
            .flush(&mut self.em, &self.model, &mut self.data)?;
        for (ns, frames) in &mut self.scene.objects {
            if frames.logged && !frames.times.is_empty() {
                let path = format!("world/scene/{}", ns_path(ns));
                log_transforms(&mut self.em, &path, &frames.times, &frames.isos)?;
                frames.times.clear();
                frames.isos.clear();
            }
        }
        self.series.flush(&mut self.em)?;
        self.cost.flush(&mut self.em)?;
        self.flush_wrenches()?;
        if self.opts.blueprint {
            let key = blueprint_key(&self.em.rows);
            if self.blueprint_sent.as_ref() != Some(&key) {
                blueprint(&self.em.rows).send(
                    &self.em.rec,
                    rerun::blueprint::BlueprintActivation::default(),
                )?;
                self.blueprint_sent = Some(key);
            }
        }
        Ok(())
    }

    fn flush_wrenches(&mut self) -> Result<(), ReplayError> {
        if !self.wrench_times.is_empty() {
            let columns = rerun::Arrows3D::update_fields()
                .with_vectors(std::mem::take(&mut self.wrench_vectors))
                .columns_of_unit_batches()?;
            self.em
                .columns(CUE_FORCE_PATH, &self.wrench_times, columns)?;
            self.wrench_times.clear();
        }
        Ok(())
    }

    /// Handles the last log time and what waited for later messages, sends the rest and
    /// returns what was logged.
    pub fn finish(mut self) -> Result<ExportSummary, ReplayError> {
        self.close_group()?;
        // The master: its base and the slave's opening as known by now.
        if !self.master_wait.is_empty() {
            if self.master_base.is_some() {
                let opening = self
                    .slave
                    .last_opening
                    .unwrap_or(self.model.finger_opening_m);
                self.release_master(Some(opening))?;
            } else {
                skip(
                    &mut self.skipped,
                    "master arm not drawn: no master/panda_link0 on /tf_static",
                );
                self.master_wait.clear();
            }
        }
        if self.slave_samples == 0 {
            // A grasp log: the scenario's start configuration, at the first log time.
            match self.start_configuration() {
                Ok(q) => {
                    let t0 = self.first_time.unwrap_or(0);
                    let opening = self.model.finger_opening_m;
                    self.slave_sample(t0, q, opening)?;
                }
                Err(what) => skip(&mut self.skipped, format!("slave arm not drawn: {what}")),
            }
        }
        self.slave.finish();
        self.master.finish();
        self.tcp.finish(&mut self.em, &self.model, &mut self.data)?;
        if let Some((t, values)) = self.series_unkept.take() {
            self.series.push(&mut self.em, t, &values)?;
        }
        self.resolve_targets(true)?;
        self.flush()?;
        let sim_secs = match (self.em.min_nanos, self.em.max_nanos) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        };
        Ok(ExportSummary {
            log: self.log_path,
            entities: self.em.rows,
            skipped: self.skipped,
            sim_secs,
            blueprint: self.opts.blueprint,
            geometry: self.geometry,
        })
    }

    /// [`Exporter::finish`], then waits (at most `timeout`) until the recording stream has
    /// delivered everything to its sink; the second value says whether it did.
    pub fn finish_delivered(
        self,
        timeout: std::time::Duration,
    ) -> Result<(ExportSummary, Result<(), rerun::sink::SinkFlushError>), ReplayError> {
        let rec = self.em.rec.clone();
        let summary = self.finish()?;
        let delivered = rec.flush_with_timeout(timeout);
        Ok((summary, delivered))
    }

    fn start_configuration(&self) -> Result<JointVector, String> {
        let meta = self.scenario.as_ref().ok_or("no scenario metadata")?;
        let text = meta.text.as_deref().ok_or("no scenario text")?;
        let scenario = Scenario::from_text(&self.log_path.join(meta.file_name()), text)
            .map_err(|e| format!("scenario in the log: {e}"))?;
        Ok(scenario.q_start)
    }

    /// Every message of one log time, in [`Msg::rank`] order.
    fn handle(&mut self, t: u64, mut msgs: Vec<Msg>) -> Result<(), ReplayError> {
        msgs.sort_by_key(Msg::rank);
        let mut has_slave = false;
        let mut has_cue = false;
        let mut cloud: Option<(Vec<[f32; 3]>, Vec<rerun::Color>)> = None;
        for m in msgs {
            match m {
                Msg::TfStatic(m) => {
                    let name = format!("{MASTER_FRAME_PREFIX}panda_link0");
                    if self.master_base.is_none() {
                        if let Some(tr) = m.transforms.iter().find(|tr| tr.child_frame_id == name) {
                            self.master_base = Some(transform_iso(tr));
                            self.master.world_from_base = self.master_base;
                            if self.slave.last_opening.is_some() {
                                self.release_master(None)?;
                            }
                        }
                    }
                }
                Msg::Tf(m) => self.tf(t, &m)?,
                Msg::Markers(a) => self.markers(t, &a)?,
                Msg::Cloud(c) => self.cloud(&c, &mut cloud),
                Msg::Ranking(r) => self.ranking(t, r)?,
                Msg::Slave(js) => {
                    has_slave = true;
                    match joints(&js) {
                        Some(q) => {
                            let o = opening(&js, &self.model);
                            self.slave_sample(t, q, o)?;
                        }
                        None => skip(
                            &mut self.skipped,
                            "/slave/joint_states: fewer than 7 positions",
                        ),
                    }
                }
                Msg::Master(js) => self.master_state(t, &js)?,
                Msg::Cue(c) => {
                    has_cue = true;
                    self.cue(t, &c)?;
                }
                Msg::Wrench(w) => self.wrench(t, &w)?,
                Msg::Cost(c) => {
                    if c.grasp_index == -1 {
                        self.cost.push(&mut self.em, t, &[c.cost_h])?;
                    }
                }
                Msg::Event(e) => self.event(t, &e)?,
            }
        }
        if let Some((points, colors)) = cloud {
            self.em.row(
                "world/cloud",
                Some(t),
                &rerun::Points3D::new(points)
                    .with_colors(colors)
                    .with_radii([0.002]),
            )?;
        }
        if has_cue {
            self.cue_active = true;
        } else if has_slave && self.cue_active {
            // After the reach: the target and the cue force go.
            self.cue_active = false;
            self.target_current = None;
            self.targets.push_back(TargetEvent::Gap { t });
            self.resolve_targets(false)?;
            if self.wrench_started && self.wrench_last.is_some_and(|l| t > l) {
                // The wrenches before it first: an entity's rows go out in time order.
                self.flush_wrenches()?;
                self.em.row(
                    CUE_FORCE_PATH,
                    Some(t),
                    &rerun::Arrows3D::update_fields().with_vectors(Vec::<[f32; 3]>::new()),
                )?;
            }
        }
        Ok(())
    }

    fn slave_sample(&mut self, t: u64, q: JointVector, opening: f64) -> Result<(), ReplayError> {
        self.slave.sample(
            &mut self.em,
            &self.model,
            self.meshes.as_ref(),
            t,
            q,
            opening,
        )?;
        self.slave_samples += 1;
        self.tcp
            .offer(&mut self.em, &self.model, &mut self.data, t, &q)?;
        if self.slave_samples == 1 && self.master_base.is_some() {
            self.release_master(None)?;
        }
        Ok(())
    }

    fn master_state(&mut self, t: u64, js: &JointState) -> Result<(), ReplayError> {
        let is_panda = js.name.len() >= NQ
            && js.name[..NQ]
                .iter()
                .zip(MASTER_PANDA_JOINTS)
                .all(|(a, b)| a == b);
        match (self.master_kind, is_panda) {
            (MasterKind::Unknown, true) => self.master_kind = MasterKind::Panda,
            (MasterKind::Unknown, false) => {
                self.master_kind = MasterKind::NotPanda;
                skip(
                    &mut self.skipped,
                    "master arm not drawn: not a Panda master (impedance device)",
                );
                return Ok(());
            }
            (MasterKind::NotPanda, _) => return Ok(()),
            (MasterKind::Panda, false) => {
                skip(
                    &mut self.skipped,
                    "/master/joint_states: not the Panda master's joints",
                );
                return Ok(());
            }
            (MasterKind::Panda, true) => {}
        }
        let Some(q) = joints(js) else {
            return Ok(());
        };
        self.master_wait.push((t, q));
        if self.master_base.is_some() && self.slave.last_opening.is_some() {
            self.release_master(None)?;
        }
        Ok(())
    }

    /// Draws the waiting master samples, the fingers following the slave's latest opening
    /// (or `opening` when given: the end of the log).
    fn release_master(&mut self, opening: Option<f64>) -> Result<(), ReplayError> {
        let Some(o) = opening.or(self.slave.last_opening) else {
            return Ok(());
        };
        for (t, q) in std::mem::take(&mut self.master_wait) {
            self.master
                .sample(&mut self.em, &self.model, self.meshes.as_ref(), t, q, o)?;
        }
        Ok(())
    }

    fn tf(&mut self, t: u64, m: &TFMessage) -> Result<(), ReplayError> {
        let mut target_seen = false;
        for tr in &m.transforms {
            if let Some(name) = tr.child_frame_id.strip_prefix(OBJECT_FRAME_PREFIX) {
                if is_world_frame(&tr.header.frame_id) {
                    let ns = format!("object/{name}");
                    let iso = transform_iso(tr);
                    let frames = self.scene.objects.entry(ns.clone()).or_default();
                    frames.times.push(t);
                    frames.isos.push(iso);
                    let first = frames.first.is_none();
                    if first {
                        frames.first = Some(iso);
                        // Drawn in the world frame so far: again, in its CoM frame, from now.
                        if self.scene.drawn.contains(&ns) {
                            self.redraw_namespace(&ns, t)?;
                        }
                    }
                }
            }
            if tr.child_frame_id == TARGET_FRAME {
                self.target_frames.push((t, transform_iso(tr)));
                target_seen = true;
            }
        }
        if target_seen {
            self.resolve_targets(false)?;
        }
        Ok(())
    }

    fn markers(&mut self, t: u64, array: &MarkerArray) -> Result<(), ReplayError> {
        let mut touched: Vec<String> = Vec::new();
        for m in &array.markers {
            if !is_world_frame(&m.header.frame_id) {
                skip(
                    &mut self.skipped,
                    format!(
                        "/scene/markers: frame {:?} is not the base",
                        m.header.frame_id
                    ),
                );
                continue;
            }
            let alive = &mut self.scene.alive;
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
            self.redraw_namespace(&ns, t)?;
        }
        Ok(())
    }

    /// A namespace's markers at `t`: an object with a `/tf` frame so far in its CoM frame at
    /// its first frame (its frames logged from then on), else in the world frame.
    /// Draws the namespace `ns` at `t` with the markers alive in it now.
    fn redraw_namespace(&mut self, ns: &str, t: u64) -> Result<(), ReplayError> {
        let markers: Vec<Marker> = self
            .scene
            .alive
            .get(ns)
            .map(|m| m.values().cloned().collect())
            .unwrap_or_default();
        self.draw_namespace(ns, t, &markers)
    }

    fn draw_namespace(&mut self, ns: &str, t: u64, markers: &[Marker]) -> Result<(), ReplayError> {
        let path = format!("world/scene/{}", ns_path(ns));
        self.scene.drawn.insert(ns.to_string());
        // Its frames before it first: an entity's rows go out in time order.
        if let Some(frames) = self.scene.objects.get_mut(ns) {
            if frames.logged && !frames.times.is_empty() {
                log_transforms(&mut self.em, &path, &frames.times, &frames.isos)?;
                frames.times.clear();
                frames.isos.clear();
            }
        }
        let world_from_frame = self
            .scene
            .objects
            .get(ns)
            .and_then(|f| f.first)
            .unwrap_or_else(Isometry3::identity);
        let before = self.scene.kinds.get(ns).copied().unwrap_or_default();
        if markers.is_empty() {
            if before != ShapeKinds::default() {
                self.em.row(&path, Some(t), &rerun::Clear::flat())?;
                self.scene
                    .kinds
                    .insert(ns.to_string(), ShapeKinds::default());
            }
        } else {
            let frame_from_world = world_from_frame.inverse();
            let mut shapes = Shapes::default();
            for m in markers {
                shapes.add(m, &frame_from_world, &mut self.skipped);
            }
            let now = shapes.log(&mut self.em, &path, t, before)?;
            self.scene.kinds.insert(ns.to_string(), now);
        }
        if let Some(frames) = self.scene.objects.get_mut(ns) {
            if !frames.logged && frames.first.is_some() {
                frames.logged = true;
                log_transforms(&mut self.em, &path, &frames.times, &frames.isos)?;
                frames.times.clear();
                frames.isos.clear();
            }
        }
        Ok(())
    }

    fn cloud(&mut self, m: &PointCloud2, out: &mut Option<(Vec<[f32; 3]>, Vec<rerun::Color>)>) {
        if !is_world_frame(&m.header.frame_id) {
            skip(
                &mut self.skipped,
                format!(
                    "/camera/points: frame {:?} is not the base",
                    m.header.frame_id
                ),
            );
            return;
        }
        match m.points_normals() {
            Ok((points, normals)) => {
                let entry = out.get_or_insert_with(Default::default);
                for (p, n) in points.iter().zip(&normals) {
                    if p.iter().all(|x| x.is_finite()) {
                        entry.0.push(*p);
                        let c = |x: f32| if x.is_finite() { 0.5 + 0.5 * x } else { 0.5 };
                        entry.1.push(rgba(c(n[0]), c(n[1]), c(n[2]), 1.0));
                    }
                }
            }
            Err(_) => skip(&mut self.skipped, "/camera/points: unreadable clouds"),
        }
    }

    fn ranking(&mut self, t: u64, ranking: GraspRanking) -> Result<(), ReplayError> {
        let opts = &self.opts;
        let em = &mut self.em;
        if !self.rankings_seen {
            self.rankings_seen = true;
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
        }
        let (origins, vectors): (Vec<_>, Vec<_>) = ranking
            .candidates
            .iter()
            .map(|c| approach_arrow(&c.pose_base.to_isometry(), opts.grasp_arrow_m))
            .unzip();
        em.row(
            "world/grasps/by_class",
            Some(t),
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
            Some(t),
            &rerun::Arrows3D::from_vectors(vectors)
                .with_origins(origins)
                .with_colors(colors)
                .with_radii([0.0015]),
        )?;
        if let Some(c) = ranking.candidates.iter().find(|c| c.selected) {
            let (o, v) = approach_arrow(&c.pose_base.to_isometry(), opts.grasp_arrow_m * 1.4);
            em.row(
                "world/grasps/selected",
                Some(t),
                &rerun::Arrows3D::from_vectors([v])
                    .with_origins([o])
                    .with_colors([rerun::Color::from_rgb(0, 190, 255)])
                    .with_radii([0.003])
                    .with_labels([format!("selected {} (best R')", c.index)]),
            )?;
        }
        let ranking = Arc::new(ranking);
        if self.first_ranking.is_none() {
            self.first_ranking = Some(Arc::clone(&ranking));
            self.latest_ranking = Some(ranking);
            self.resolve_targets(false)?;
        } else {
            self.latest_ranking = Some(ranking);
        }
        Ok(())
    }

    fn cue(&mut self, t: u64, cue: &Cue) -> Result<(), ReplayError> {
        if self.target_current != Some(cue.target_grasp) {
            self.target_current = Some(cue.target_grasp);
            self.targets.push_back(TargetEvent::Change {
                t,
                index: cue.target_grasp,
                ranking: self.latest_ranking.clone(),
            });
            self.resolve_targets(false)?;
        }
        let values: Vec<f64> = self.series_fns.iter().map(|f| f(cue)).collect();
        if self.series_dec.keep(t) {
            self.series_unkept = None;
            self.series.push(&mut self.em, t, &values)?;
        } else {
            self.series_unkept = Some((t, values));
        }
        Ok(())
    }

    /// Draws the target changes whose pose is known (in order); at the end, with what is known.
    fn resolve_targets(&mut self, at_end: bool) -> Result<(), ReplayError> {
        while let Some(front) = self.targets.front_mut() {
            match front {
                TargetEvent::Gap { t } => {
                    let t = *t;
                    if self.target_shown {
                        self.em.row(TARGET_PATH, Some(t), &rerun::Clear::flat())?;
                        self.target_shown = false;
                    }
                }
                TargetEvent::Change { t, index, ranking } => {
                    let (t, index) = (*t, *index);
                    if ranking.is_none() {
                        match &self.first_ranking {
                            Some(r) => *ranking = Some(Arc::clone(r)),
                            None if !at_end => return Ok(()),
                            None => {}
                        }
                    }
                    let pose: Option<Option<Isometry3<f64>>> = if index < 0 {
                        Some(None)
                    } else {
                        let in_pool = ranking.as_ref().and_then(|r| {
                            r.candidates
                                .iter()
                                .find(|c| i64::from(c.index) == i64::from(index))
                                .map(|c| c.pose_base.to_isometry())
                        });
                        match in_pool {
                            Some(p) => Some(Some(p)),
                            // Outside the pool (the scenario's intuitive grasp): the `/tf`
                            // target frame at or after the cue.
                            None => match self.target_frames.iter().find(|(tt, _)| *tt >= t) {
                                Some((_, iso)) => Some(Some(*iso)),
                                None if at_end => {
                                    Some(self.target_frames.last().map(|(_, iso)| *iso))
                                }
                                None => return Ok(()),
                            },
                        }
                    };
                    match pose.flatten() {
                        Some(pose) => {
                            let (o, v) = approach_arrow(&pose, self.opts.grasp_arrow_m * 1.6);
                            self.em.row(
                                TARGET_PATH,
                                Some(t),
                                &rerun::Arrows3D::from_vectors([v])
                                    .with_origins([o])
                                    .with_colors([rerun::Color::from_rgb(255, 215, 0)])
                                    .with_radii([0.004])
                                    .with_labels([format!("target {index}")]),
                            )?;
                            self.target_shown = true;
                        }
                        None if self.target_shown => {
                            self.em.row(TARGET_PATH, Some(t), &rerun::Clear::flat())?;
                            self.target_shown = false;
                        }
                        None => {}
                    }
                }
            }
            self.targets.pop_front();
        }
        Ok(())
    }

    fn wrench(&mut self, t: u64, w: &WrenchStamped) -> Result<(), ReplayError> {
        if !self.wrench_started {
            self.wrench_started = true;
            self.em.static_row(
                CUE_FORCE_PATH,
                &rerun::Arrows3D::update_fields()
                    .with_colors([rerun::Color::from_rgb(230, 0, 200)])
                    .with_radii([0.004]),
            )?;
        }
        let f = &w.wrench.force;
        let v = Vector3::new(f.x, f.y, f.z) * self.opts.force_arrow_m_per_n;
        self.wrench_times.push(t);
        self.wrench_vectors
            .push(if v.iter().all(|x| x.is_finite()) {
                v3(&v)
            } else {
                [0.0; 3]
            });
        self.wrench_last = Some(t);
        Ok(())
    }

    fn event(&mut self, t: u64, e: &TrialEvent) -> Result<(), ReplayError> {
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
        self.em.row(
            "events",
            Some(t),
            &rerun::TextLog::new(text).with_level(level),
        )
    }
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

fn log_transforms(
    em: &mut Emitter,
    path: &str,
    times: &[u64],
    isos: &[Isometry3<f64>],
) -> Result<(), ReplayError> {
    if times.is_empty() {
        return Ok(());
    }
    let columns = rerun::Transform3D::new()
        .with_many_translation(isos.iter().map(|i| v3(&i.translation.vector)))
        .with_many_quaternion(isos.iter().map(|i| quat(&i.rotation)))
        .columns_of_unit_batches()?;
    em.columns(path, times, columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimator_keeps_the_first_and_every_period() {
        let times: Vec<u64> = (0..=100).map(|k| k * 1_000_000).collect();
        let mut d = Decimator::new(Some(0.02));
        let kept: Vec<u64> = times.iter().copied().filter(|&t| d.keep(t)).collect();
        assert_eq!(kept, (0..=5).map(|k| k * 20_000_000).collect::<Vec<_>>());
        let mut all = Decimator::new(None);
        assert!(times.iter().all(|&t| all.keep(t)));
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

    /// Every row of the recording store (blueprints left out): per entity, time (`None`:
    /// static) and component, the rows' values in the order they were sent.
    type Rows = BTreeMap<(String, Option<i64>, String), Vec<String>>;

    /// The rows, and how many there are.
    fn rows_of(storage: &rerun::sink::MemorySinkStorage) -> (Rows, usize) {
        use rerun::external::arrow::array::Array as _;
        let mut out = Rows::new();
        let mut count = 0;
        let timeline = rerun::TimelineName::from(TIMELINE);
        for msg in storage.take() {
            let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg else {
                continue;
            };
            if !store.is_recording() {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
            let entity = chunk.entity_path().to_string();
            // Ours only (the SDK adds the recording's properties, with a wall-clock start).
            if !["/world", "/plots", "/events"]
                .iter()
                .any(|r| entity == *r || entity.starts_with(&format!("{r}/")))
            {
                continue;
            }
            count += chunk.num_rows();
            let times = chunk
                .timelines()
                .get(&timeline)
                .map(|c| c.times_raw().to_vec());
            for column in chunk.components().0.values() {
                for i in 0..chunk.num_rows() {
                    if column.list_array.is_valid(i) {
                        let value = column.list_array.value(i);
                        out.entry((
                            entity.clone(),
                            times.as_ref().map(|t| t[i]),
                            column.descriptor.component.to_string(),
                        ))
                        .or_default()
                        .push(format!("{value:?}"));
                    }
                }
            }
        }
        (out, count)
    }

    fn memory() -> (RecordingStream, rerun::sink::MemorySinkStorage) {
        rerun::RecordingStreamBuilder::new("graspcue-test")
            .memory()
            .expect("a memory sink")
    }

    /// The live stream's way (messages one by one, a flush every `window_nanos` of log time)
    /// gives the rows and the summary of the one-shot export of the whole log.
    fn windowed_equals_one_shot(name: &str, opts: &ExportOptions, window_nanos: u64) {
        let path =
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../datasets/golden")).join(name);
        let log = open_log(&path).unwrap();
        let (rec, storage) = memory();
        let one = export_log(&path, &log, &rec, opts).unwrap();
        rec.flush_blocking().unwrap();
        let (one_rows, one_count) = rows_of(&storage);

        let (rec, storage) = memory();
        let mut ex = Exporter::new(&path, &rec, opts).unwrap();
        for m in &log.metadata {
            ex.metadata(&m.name, &m.entries);
        }
        let mut next = 0;
        let mut flushes = 0;
        for m in &log.messages {
            ex.message(log.topic_of(m), m.log_time, &m.data).unwrap();
            if m.log_time >= next {
                next = m.log_time + window_nanos;
                ex.flush().unwrap();
                flushes += 1;
            }
        }
        let windowed = ex.finish().unwrap();
        rec.flush_blocking().unwrap();
        let (windowed_rows, windowed_count) = rows_of(&storage);
        assert!(
            flushes > 1 || log.messages.iter().all(|m| m.log_time == 0),
            "{name}: windows"
        );
        assert_eq!(one, windowed, "{name}: summaries");
        assert_eq!(
            one.total_rows(),
            one_count,
            "{name}: the summary counts the rows sent"
        );
        assert_eq!(one_count, windowed_count, "{name}: rows");
        assert_eq!(one_rows.len(), windowed_rows.len(), "{name}: keys");
        for (key, values) in &one_rows {
            assert_eq!(Some(values), windowed_rows.get(key), "{name}: {key:?}");
        }
    }

    #[test]
    fn live_windows_give_the_rows_of_the_one_shot_export() {
        let decimated = ExportOptions {
            arm_period_secs: Some(0.02),
            series_period_secs: Some(0.013),
            ..ExportOptions::default()
        };
        windowed_equals_one_shot(
            "task1-p7-seed18.mcap",
            &ExportOptions::default(),
            50_000_000,
        );
        windowed_equals_one_shot("task1-p7-seed18.mcap", &decimated, 7_000_000);
        windowed_equals_one_shot("task2-p2-seed6.mcap", &ExportOptions::default(), 3_000_000);
        windowed_equals_one_shot("task2-grasps.mcap", &ExportOptions::default(), 1);
    }
}
