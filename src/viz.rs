//! The Panda's meshes and the live Rerun stream in the CLI: `graspcue urdf --meshes`,
//! `graspcue record --meshes | --rerun-connect [URL] | --rerun-spawn [--real-time]`, and where
//! `graspcue rerun` finds the meshes.
//!
//! The live stream is `graspcue_replay::rerun_export::Exporter` fed by a
//! [`graspcue_log::mcap_write::WriteTap`] on the trial log's writer: every message the recorder
//! writes goes to the exporter as it is written, and the exporter is flushed to the viewer every
//! [`LIVE_WINDOW_SECS`] of sim time, so the viewer gets what `graspcue rerun LOG --save` would
//! write for the finished log. `--real-time` holds the recorder back so that sim time does not
//! run ahead of the wall clock (a wall clock here only: the recorder and its log know sim time
//! alone, and the log is the same byte for byte).

use anyhow::Result;
use clap::{ArgGroup, Args};
use graspcue::api::{self, ApiError, Recorded};
use graspcue_log::meshes::{file_uri_prefix, mesh_dir, PandaMeshes};
use graspcue_record::trial::RecordExtras;
use graspcue_replay::rerun_export::{
    check_connect_url, open_sink, ArmGeometry, ExportOptions, ExportSummary, Exporter, Sink,
    DEFAULT_CONNECT_URL,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Sim time between two flushes of the live stream, s.
pub(crate) const LIVE_WINDOW_SECS: f64 = 0.05;
/// How long the end of a live stream may take to reach the viewer.
const LIVE_DELIVERY_TIMEOUT: Duration = Duration::from_secs(60);

/// `record`'s visualization flags.
#[derive(Args, Clone, Debug, Default)]
#[command(group(ArgGroup::new("rerun_live").multiple(false).args(["rerun_connect", "rerun_spawn"])))]
pub(crate) struct RecordViz {
    /// Put the URDF with franka_description's visual meshes on /robot_description: a mesh
    /// directory (file:// URIs) or a URI prefix such as package://franka_description.
    #[arg(long, value_name = "DIR|URI")]
    pub meshes: Option<String>,
    /// Stream the trial to a Rerun viewer or server as it records (default
    /// rerun+http://127.0.0.1:9876/proxy): the same entities as `graspcue rerun LOG`.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    pub rerun_connect: Option<String>,
    /// Spawn a Rerun viewer (`rerun` on PATH) and stream the trial to it as it records.
    #[arg(long)]
    pub rerun_spawn: bool,
    /// With a live stream: keep sim time from running ahead of the wall clock.
    #[arg(long)]
    pub real_time: bool,
}

/// The URI prefix of `--meshes DIR|URI`: a URI (it has `://`) as given; a directory checked
/// for every visual mesh and turned into a `file://` prefix.
pub(crate) fn mesh_uri_prefix(arg: &str) -> Result<String> {
    if arg.contains("://") {
        return Ok(arg.trim_end_matches('/').to_string());
    }
    let dir = PathBuf::from(arg);
    PandaMeshes::check_dir(&dir).map_err(|e| {
        crate::UsageError(format!(
            "--meshes {arg}: {e} (a franka_description with meshes/visual/*.dae; scripts/fetch-meshes installs one)"
        ))
    })?;
    Ok(file_uri_prefix(&dir))
}

/// The links' geometry for an export: the meshes where [`mesh_dir`] says (the exporter falls
/// back to capsules, saying why, when they are not there or cannot be read).
pub(crate) fn export_geometry() -> ArmGeometry {
    match mesh_dir() {
        Some((dir, _)) => ArmGeometry::Meshes(dir),
        None => ArmGeometry::Capsules,
    }
}

/// The export options of `graspcue rerun` and the live stream.
pub(crate) fn export_options() -> ExportOptions {
    ExportOptions {
        geometry: export_geometry(),
        ..ExportOptions::default()
    }
}

/// What the recorder's writer hands the exporter thread.
enum Feed {
    Message(String, u64, Vec<u8>),
    Metadata(String, BTreeMap<String, String>),
}

/// Messages the exporter may fall behind by before the live stream gives up (about 15 s of a
/// trial at 1 kHz); the recorder itself never waits for the viewer.
const LIVE_QUEUE: usize = 150_000;

/// The tap on the trial log's writer: every message to the exporter thread, never blocking
/// (a viewer that stops reading ends the live stream, not the recording); with `--real-time`,
/// at every window of sim time a wait until the wall clock has caught up.
struct LiveTap {
    tx: Option<std::sync::mpsc::SyncSender<Feed>>,
    dropped: Arc<std::sync::atomic::AtomicBool>,
    real_time: bool,
    started: Option<Instant>,
    next_pace: u64,
    window: u64,
}

impl LiveTap {
    fn send(&mut self, feed: Feed) {
        if let Some(tx) = &self.tx {
            match tx.try_send(feed) {
                Ok(()) => {}
                Err(std::sync::mpsc::TrySendError::Full(_)) => {
                    // The viewer is not keeping up: stop streaming, keep recording.
                    self.dropped
                        .store(true, std::sync::atomic::Ordering::Relaxed);
                    self.tx = None;
                }
                // The exporter stopped (its error is reported at the end).
                Err(std::sync::mpsc::TrySendError::Disconnected(_)) => self.tx = None,
            }
        }
    }
}

impl graspcue_log::mcap_write::WriteTap for LiveTap {
    fn message(&mut self, topic: &str, log_time_nanos: u64, data: &[u8]) {
        let started = *self.started.get_or_insert_with(Instant::now);
        self.send(Feed::Message(
            topic.to_string(),
            log_time_nanos,
            data.to_vec(),
        ));
        if self.real_time && log_time_nanos >= self.next_pace {
            self.next_pace = log_time_nanos.saturating_add(self.window);
            let due = started + Duration::from_nanos(log_time_nanos);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }

    fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) {
        self.send(Feed::Metadata(name.to_string(), entries.clone()));
    }
}

/// The exporter thread: every message in order into the exporter, a flush every window of
/// sim time, the summary at the end and whether it reached the viewer.
fn export_live(
    mut ex: Exporter,
    rx: std::sync::mpsc::Receiver<Feed>,
    window: u64,
) -> Result<(ExportSummary, Option<String>), String> {
    let mut next_flush = 0u64;
    for feed in rx {
        match feed {
            Feed::Metadata(name, entries) => ex.metadata(&name, &entries),
            Feed::Message(topic, t, data) => {
                ex.message(&topic, t, &data).map_err(|e| e.to_string())?;
                if t >= next_flush {
                    next_flush = t.saturating_add(window);
                    ex.flush().map_err(|e| e.to_string())?;
                }
            }
        }
    }
    let (summary, delivered) = ex
        .finish_delivered(LIVE_DELIVERY_TIMEOUT)
        .map_err(|e| e.to_string())?;
    Ok((summary, delivered.err().map(|e| e.to_string())))
}

/// `host:port` of a gRPC URL (`rerun+http://host:port/proxy`), for a check that something
/// listens there before the trial starts.
fn url_address(url: &str) -> Option<String> {
    let (scheme, rest) = url.split_once("://")?;
    let authority = rest.split('/').next()?;
    if authority.is_empty() {
        return None;
    }
    if authority
        .rsplit_once(':')
        .is_some_and(|(_, p)| p.parse::<u16>().is_ok())
    {
        return Some(authority.to_string());
    }
    let port = match scheme {
        "rerun+https" => 443,
        "rerun+http" => 80,
        _ => 9876,
    };
    Some(format!("{authority}:{port}"))
}

fn check_listening(url: &str) -> Result<()> {
    use std::net::ToSocketAddrs;
    let Some(address) = url_address(url) else {
        return Ok(());
    };
    let addrs: Vec<_> = address
        .to_socket_addrs()
        .map_err(|e| anyhow::anyhow!("--rerun-connect {url}: {address}: {e}"))?
        .collect();
    if addrs
        .iter()
        .any(|a| std::net::TcpStream::connect_timeout(a, Duration::from_secs(3)).is_ok())
    {
        Ok(())
    } else {
        Err(anyhow::anyhow!(
            "--rerun-connect {url}: nothing listens on {address} (start a viewer, `rerun`, or a server, `rerun --serve-grpc`); nothing was recorded"
        ))
    }
}

/// `graspcue record` with its visualization flags ([`graspcue::api::record_with`]): the mesh
/// URDF on `/robot_description`, the live stream. Returns the recording and, with a live
/// stream, the lines to print about it.
pub(crate) fn record(
    scenario_path: &Path,
    policy: &str,
    seed: Option<u64>,
    out: Option<&Path>,
    stop: &AtomicBool,
    viz: &RecordViz,
) -> Result<(Recorded, Option<String>)> {
    let urdf_mesh_uri = viz.meshes.as_deref().map(mesh_uri_prefix).transpose()?;
    let sink = match (&viz.rerun_connect, viz.rerun_spawn) {
        (Some(url), _) => {
            check_connect_url(url)
                .map_err(|e| crate::UsageError(format!("--rerun-connect {e}")))?;
            Some(Sink::Connect(url.clone()))
        }
        (None, true) => Some(Sink::Spawn),
        (None, false) => None,
    };
    if viz.real_time && sink.is_none() {
        return Err(crate::UsageError(
            "--real-time paces a live stream: give --rerun-connect or --rerun-spawn".into(),
        )
        .into());
    }
    let Some(sink) = sink else {
        let recorded = api::record_with(scenario_path, policy, seed, out, stop, |_| {
            Ok(RecordExtras {
                urdf_mesh_uri,
                tap: None,
                run_extra: Default::default(),
            })
        })?;
        return Ok((recorded, None));
    };
    if let Sink::Connect(url) = &sink {
        check_listening(url)?;
    }
    // Set up once the arguments are checked and the log's path is known, before the trial.
    let mut live = None;
    let recorded = api::record_with(scenario_path, policy, seed, out, stop, |out| {
        let failed = |e: &dyn std::fmt::Display| ApiError::Failed(format!("rerun: {e}"));
        let name = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "trial".into());
        let rec = open_sink(&sink, &name).map_err(|e| failed(&e))?;
        let exporter = Exporter::new(out, &rec, &export_options()).map_err(|e| failed(&e))?;
        let window = (LIVE_WINDOW_SECS * 1e9) as u64;
        let (tx, rx) = std::sync::mpsc::sync_channel(LIVE_QUEUE);
        let dropped = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let thread = std::thread::Builder::new()
            .name("rerun-live".into())
            .spawn(move || export_live(exporter, rx, window))
            .map_err(|e| failed(&e))?;
        let tap = LiveTap {
            tx: Some(tx),
            dropped: Arc::clone(&dropped),
            real_time: viz.real_time,
            started: None,
            next_pace: 0,
            window,
        };
        live = Some((rec, thread, dropped));
        // The tap (and the channel's sender) go with the log when the recording ends.
        Ok(RecordExtras {
            urdf_mesh_uri,
            tap: Some(Box::new(tap)),
            run_extra: Default::default(),
        })
    });
    let Some((rec, thread, dropped)) = live else {
        // Nothing was streamed: the arguments or the scenario failed first.
        return Ok((recorded?, None));
    };
    let target = match &sink {
        Sink::Connect(url) => url.clone(),
        _ => "a spawned viewer".into(),
    };
    // Bounded: a viewer that stopped reading must not keep the command from ending.
    let deadline = Instant::now() + LIVE_DELIVERY_TIMEOUT + Duration::from_secs(30);
    while !thread.is_finished() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut text = if thread.is_finished() {
        match thread.join() {
            Ok(Ok((summary, undelivered))) => live_text(&summary, &target, undelivered),
            Ok(Err(e)) => format!("rerun: the live stream to {target} stopped: {e}\n"),
            Err(_) => format!("rerun: the live stream to {target} failed\n"),
        }
    } else {
        format!("rerun: the live stream to {target} did not finish (the viewer stopped reading)\n")
    };
    drop(rec);
    if let Sink::Connect(url) = &sink {
        // The SDK drops what it cannot send to a server that went away: say so.
        if let Some(address) = url_address(url).filter(|_| check_listening(url).is_err()) {
            text.push_str(&format!(
                "  nothing listens on {address} any more: the viewer may not have received all of it\n"
            ));
        }
    }
    if dropped.load(std::sync::atomic::Ordering::Relaxed) {
        text.push_str(&format!(
            "  the viewer fell behind by more than {LIVE_QUEUE} messages: the live stream stopped there (the log is complete)\n"
        ));
    }
    Ok((recorded?, Some(text)))
}

fn live_text(summary: &ExportSummary, target: &str, undelivered: Option<String>) -> String {
    let mut s = format!(
        "rerun: streamed live to {target}: {} entities, {} rows, {:.3} s of sim time\n  links: {}\n",
        summary.entities.len(),
        summary.total_rows(),
        summary.sim_secs,
        summary.geometry
    );
    if let Some(e) = undelivered {
        s.push_str(&format!("  not all of it reached {target}: {e}\n"));
    }
    s
}

/// `graspcue urdf --meshes`: the URDF text for an optional `DIR|URI`.
pub(crate) fn urdf_text(meshes: Option<&str>) -> Result<String> {
    let model = graspcue_model::panda::Model::panda_with_hand();
    Ok(match meshes {
        None => graspcue_log::urdf::panda_urdf(&model),
        Some(arg) => graspcue_log::urdf::panda_urdf_with_meshes(&model, &mesh_uri_prefix(arg)?),
    })
}
