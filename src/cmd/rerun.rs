//! `graspcue rerun LOG.mcap --save OUT.rrd | --spawn | --connect [URL]`: the Rerun export of a
//! log (`graspcue_replay::rerun_export`), its summary printed (how the links were drawn, then
//! entities and rows, sorted). The links are the Panda's meshes from `GRASPCUE_MESHES` or the
//! cache `scripts/fetch-meshes` fills, else capsules (the summary says why).

use clap::{ArgGroup, Args};
use graspcue_replay::rerun_export::{check_connect_url, export_to, Sink, DEFAULT_CONNECT_URL};
use std::path::PathBuf;

/// The arguments of `graspcue rerun`: the log and exactly one sink.
#[derive(Args)]
#[command(group(ArgGroup::new("sink").required(true).multiple(false).args(["save", "spawn", "connect"])))]
pub(crate) struct RerunArgs {
    /// The graspcue log (a grasp or trial log).
    log: PathBuf,
    /// Write the recording to this .rrd file.
    #[arg(long, value_name = "OUT.rrd")]
    save: Option<PathBuf>,
    /// Spawn a Rerun viewer (`rerun` on PATH) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Stream to a running viewer or server (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    connect: Option<String>,
}

pub(crate) fn run(args: RerunArgs) -> anyhow::Result<()> {
    let sink = match (args.save, args.spawn, args.connect) {
        (Some(path), _, _) => Sink::Save(path),
        (None, true, _) => Sink::Spawn,
        (None, false, Some(url)) => {
            check_connect_url(&url).map_err(|e| crate::UsageError(format!("--connect {e}")))?;
            Sink::Connect(url)
        }
        (None, false, None) => {
            return Err(
                crate::UsageError("one of --save, --spawn or --connect is required".into()).into(),
            )
        }
    };
    let summary = export_to(&args.log, &sink, &crate::viz::export_options())?;
    print!("{}", summary.to_text());
    if let Sink::Save(path) = &sink {
        println!("wrote {}", path.display());
    }
    Ok(())
}
