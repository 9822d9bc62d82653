//! The `graspcue` command line: argument parsing, dispatch and exit codes only; each command's
//! body is a module of [`cmd`].
//!
//! Exit codes: 0 ok, 1 error, 2 usage (bad arguments or input values), 3 checks failed.

use anyhow::Result;
use clap::{Parser, Subcommand};
use graspcue::api::{self, ApiError};
use std::path::PathBuf;
use std::process::ExitCode;

mod cmd;
mod progress;
mod viz;

#[derive(Parser)]
#[command(
    name = "graspcue",
    version,
    about = "Haptic-guided shared-control grasping: simulate, record, replay, analyze"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the Panda's kinematic and dynamic state at a joint configuration.
    Robot {
        /// Joint angles q1..q7, rad, comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Joint velocities, rad/s (default zeros).
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// Joint accelerations, rad/s² (default zeros).
        #[arg(long, allow_hyphen_values = true)]
        qdd: Option<String>,
        /// Print JSON (stable field names, see README).
        #[arg(long)]
        json: bool,
    },
    /// Write the Panda + Franka Hand URDF generated from the model.
    Urdf {
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only check that the file equals the generated text (exit 3 if not).
        #[arg(long)]
        check: bool,
        /// Visuals from franka_description's meshes: a mesh directory (file:// URIs) or a URI
        /// prefix such as package://franka_description (collisions stay primitive).
        #[arg(long, value_name = "DIR|URI")]
        meshes: Option<String>,
    },
    /// What would this grasp cost me later? H, its gradient, reachability and ground truth.
    Cost {
        /// Scenario file (TOML).
        #[arg(long)]
        scenario: PathBuf,
        /// The grasp in the object's CoM frame, `^c x_g`: "x,y,z,qx,qy,qz,qw" (m, unit quaternion).
        #[arg(long, allow_hyphen_values = true)]
        grasp: String,
        /// The grasped object (default: the object the scenario's task carries).
        #[arg(long)]
        object: Option<String>,
        /// Finger opening when closed on the object, m.
        #[arg(long, default_value_t = 0.04)]
        opening: f64,
        /// Print JSON (stable field names, see README).
        #[arg(long)]
        json: bool,
    },
    /// Run the cameras and LoCoMo on a scenario and list the grasp candidates in rank order.
    Grasps {
        /// Scenario file (TOML).
        #[arg(long)]
        scenario: PathBuf,
        /// Print JSON (stable field names, see README).
        #[arg(long)]
        json: bool,
        /// List only the best N candidates.
        #[arg(long)]
        top: Option<usize>,
        /// Also write the scene, cloud and ranked candidates to this MCAP file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// RNG seed (default: the scenario's `seed`).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Print the canonical text dump of an MCAP log (one line per message).
    Dump {
        /// The log.
        file: PathBuf,
    },
    /// Rewrite a damaged MCAP log as a valid one, keeping everything that survived.
    Recover {
        /// The damaged log.
        input: PathBuf,
        /// Where to write the valid copy.
        output: PathBuf,
    },
    /// Recompute a grasp log from the scenario and seed it carries; exit 3 if a check fails.
    Verify {
        /// Logs: grasp logs, trial logs, or another recorder's (e.g. a rosbag2 of a real Panda); a
        /// directory stands for its `.mcap` files and its sub-directories' (a study, shards).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print one JSON document (a list of reports) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Record one trial of the simulated teleop loop (operator, master, slave, cues) to MCAP.
    Record {
        /// Scenario file (TOML).
        #[arg(long)]
        scenario: PathBuf,
        /// Cue policy: P1 (no cues), P2–P6 (HG-1 with eq. (12)'s projections), P7 (HG-2), P8
        /// (seed 001's guidance), P9 (P8 weighted by the post-grasp cost).
        #[arg(long)]
        policy: String,
        /// RNG seed (default: the scenario's `seed`): camera noise and the operator.
        #[arg(long)]
        seed: Option<u64>,
        /// The log (default: <scenario>-<policy>-<seed>.mcap in the current directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON (stable field names, see README).
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        viz: viz::RecordViz,
    },
    /// A policy's cues along a motion recorded elsewhere (a real Panda's rosbag2, a trial log),
    /// written as a trial log for analyze, rerun and verify.
    Cues(cmd::cues::CuesArgs),
    /// Run a study (scenarios × policies × repetitions) in parallel, one MCAP per trial and a
    /// summary table `trials.csv`.
    Study(cmd::study::StudyArgs),
    /// Tables (CSV, Parquet), figures (PNG, SVG) and the report (Markdown, HTML) of a study.
    Analyze {
        /// A study directory (merged shards included) or log files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Report directory.
        #[arg(long)]
        out: PathBuf,
        /// Also write every trial's per-tick table as CSV (Parquet always has every tick).
        #[arg(long)]
        ticks_csv: bool,
    },
    /// The main job: plan, log, verify and tabulate every shipped scenario (see README).
    Demo {
        /// Output directory.
        #[arg(long, default_value = "demo-out")]
        out: PathBuf,
        /// Scenario directory.
        #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/scenarios"))]
        scenarios: PathBuf,
    },
    /// Compare two logs message by message (exit 3 if they differ beyond the tolerance).
    Compare(cmd::compare::CompareArgs),
    /// Describe a log: topics, counts, rates, metadata, attachments, chunks, damage.
    Info(cmd::info::InfoArgs),
    /// Re-record the golden logs from their own metadata and compare (`check`) or overwrite
    /// them (`update`).
    Golden {
        #[command(subcommand)]
        command: cmd::golden::GoldenCommand,
    },
    /// Export a log to Rerun: an .rrd file (--save), a spawned viewer (--spawn) or a running
    /// one (--connect); prints the entities and their rows.
    Rerun(cmd::rerun::RerunArgs),
}

/// A usage error: bad argument values (exit code 2).
#[derive(Debug)]
struct UsageError(String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Checks that ran and failed (exit code 3).
#[derive(Debug)]
pub(crate) struct ChecksFailed(pub(crate) String);

impl std::fmt::Display for ChecksFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ChecksFailed {}

/// The process was interrupted (Ctrl-C) after finishing its files (exit code 130).
#[derive(Debug)]
pub(crate) struct Interrupted(pub(crate) String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The flag Ctrl-C sets; long commands poll it and finish their files.
pub(crate) fn interrupt_flag() -> &'static std::sync::atomic::AtomicBool {
    static FLAG: std::sync::OnceLock<&'static std::sync::atomic::AtomicBool> =
        std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag: &'static std::sync::atomic::AtomicBool =
            Box::leak(Box::new(std::sync::atomic::AtomicBool::new(false)));
        // If a handler cannot be installed (another one exists), Ctrl-C keeps its default.
        let _ = ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst));
        flag
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Robot { q, qd, qdd, json } => {
            cmd::robot::run(&q, qd.as_deref(), qdd.as_deref(), json)
        }
        Command::Urdf { out, check, meshes } => cmd::urdf::run(out, check, meshes.as_deref()),
        Command::Cost {
            scenario,
            grasp,
            object,
            opening,
            json,
        } => cmd::cost::run(&scenario, &grasp, object.as_deref(), opening, json),
        Command::Grasps {
            scenario,
            json,
            top,
            out,
            seed,
        } => cmd::grasps::run(&scenario, json, top, out.as_deref(), seed),
        Command::Dump { file } => cmd::dump::run(&file),
        Command::Recover { input, output } => cmd::recover::run(&input, &output),
        Command::Verify { files, json } => cmd::verify::run(files, json),
        Command::Record {
            scenario,
            policy,
            seed,
            out,
            json,
            viz,
        } => cmd::record::run(&scenario, &policy, seed, out, json, &viz),
        Command::Cues(args) => cmd::cues::run(args),
        Command::Study(args) => cmd::study::run(args),
        Command::Analyze {
            inputs,
            out,
            ticks_csv,
        } => cmd::analyze::run(&inputs, &out, ticks_csv),
        Command::Demo { out, scenarios } => cmd::demo::run(&out, &scenarios),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Info(args) => cmd::info::run(args),
        Command::Golden { command } => cmd::golden::run(command),
        Command::Rerun(args) => cmd::rerun::run(args),
    }
}

/// An error and its causes, each said once ([`api::chain_text`]).
pub(crate) fn error_text(e: &anyhow::Error) -> String {
    api::chain_text(e.chain().map(|c| c.to_string()))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    // Output cut short by a closed pipe (`graspcue dump LOG | head`) ends quietly, as Unix
    // tools do: the default action of SIGPIPE (Rust ignores it, so writes would fail and
    // `println!` panic). Not for `rerun`, whose viewer connection must fail as an error.
    #[cfg(unix)]
    if !matches!(cli.command, Command::Rerun(_)) {
        // SAFETY: setting a signal's disposition to its default before any thread starts.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            if let Some(e) = e.downcast_ref::<ApiError>() {
                ExitCode::from(e.exit_code())
            } else if e.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else if e.downcast_ref::<ChecksFailed>().is_some() {
                ExitCode::from(3)
            } else if e.downcast_ref::<Interrupted>().is_some() {
                ExitCode::from(130)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
