//! `graspcue rerun LOG.mcap --save OUT.rrd | --spawn | --connect [URL]`: the Rerun export of a
//! log (`graspcue_replay::rerun_export`), its summary printed (entities and rows, sorted).

use clap::{ArgGroup, Args};
use graspcue_replay::rerun_export::{export_to, ExportOptions, Sink, DEFAULT_CONNECT_URL};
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
            if !["rerun://", "rerun+http://", "rerun+https://"]
                .iter()
                .any(|scheme| url.starts_with(scheme))
            {
                return Err(crate::UsageError(format!(
                    "--connect {url:?}: expected a URL such as {DEFAULT_CONNECT_URL}"
                ))
                .into());
            }
            Sink::Connect(url)
        }
        (None, false, None) => {
            return Err(
                crate::UsageError("one of --save, --spawn or --connect is required".into()).into(),
            )
        }
    };
    let summary = export_to(&args.log, &sink, &ExportOptions::default())?;
    print!("{}", summary.to_text());
    if let Sink::Save(path) = &sink {
        println!("wrote {}", path.display());
    }
    Ok(())
}
