//! `graspcue cues`: argument handling and the report only; the per-message loop is
//! `graspcue_record::offline::offline_cues`.

use crate::UsageError;
use anyhow::{anyhow, Result};
use graspcue_log::mcap_read::read_file;
use graspcue_model::teleop::cue::{PolicyId, UnknownPolicy};
use graspcue_record::offline::{offline_cues, OfflineOptions, OfflineSummary};
use graspcue_scenario::Scenario;
use std::path::PathBuf;

/// `graspcue cues --scenario FILE LOG --policy P --out CUES`.
#[derive(clap::Args)]
pub(crate) struct CuesArgs {
    /// Scenario file (TOML): the scene, the grasp plan and the policy's parameters.
    #[arg(long)]
    scenario: PathBuf,
    /// The recorded motion: any MCAP log with `sensor_msgs/msg/JointState` naming
    /// `panda_joint1..7` (a franka_ros2 rosbag2, a graspcue trial log).
    log: PathBuf,
    /// Cue policy, P1..P9 (as for `record`).
    #[arg(long)]
    policy: String,
    /// The output trial log (written under a temporary name, renamed when finished).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the grasp plan's camera noise (default: the scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Joint-state topic (default: `/joint_states` if present, else `/slave/joint_states`).
    #[arg(long)]
    joint_states: Option<String>,
}

pub(crate) fn run(args: CuesArgs) -> Result<()> {
    let id: PolicyId = args
        .policy
        .parse()
        .map_err(|e: UnknownPolicy| UsageError(format!("--policy: {e}")))?;
    let scenario = Scenario::load(&args.scenario)?;
    if scenario.trial.policy(id).is_none() {
        return Err(UsageError(format!("--policy: {id} is not available")).into());
    }
    let source = read_file(&args.log)?;
    if source.channels.is_empty() && !source.damage.is_empty() {
        return Err(anyhow!(
            "{}: not a readable MCAP log ({})",
            args.log.display(),
            source.damage
        ));
    }
    let source_name = args
        .log
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| args.log.display().to_string());
    let summary = offline_cues(
        &scenario,
        &args.scenario,
        &source,
        &OfflineOptions {
            policy: id,
            seed: args.seed,
            joint_states_topic: args.joint_states,
            source_name,
        },
        &args.out,
    )?;
    if !source.damage.is_empty() {
        eprintln!(
            "warning: {}: damaged: {}",
            args.log.display(),
            source.damage
        );
    }
    print!("{}", report_text(&summary, &args.log));
    Ok(())
}

fn report_text(s: &OfflineSummary, log: &std::path::Path) -> String {
    let skipped: usize = s.skipped.values().sum();
    let reasons = s
        .skipped
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ");
    let secs = |t: u64| graspcue_log::dump::format_time(t);
    let mut out = format!(
        "cues of {} (seed {}) along {} of {}\n",
        s.policy,
        s.seed,
        s.joint_states_topic,
        log.display()
    );
    out.push_str(&format!("  messages read   {}\n", s.messages_read));
    if skipped == 0 {
        out.push_str("  skipped         0\n");
    } else {
        out.push_str(&format!("  skipped         {skipped} ({reasons})\n"));
    }
    out.push_str(&format!(
        "  velocities      {} from the messages, {} by finite differences\n",
        s.cues_written - s.velocity_by_differences,
        s.velocity_by_differences
    ));
    out.push_str(&format!(
        "  cues written    {} (log time {} s to {} s)\n",
        s.cues_written,
        secs(s.first_nanos),
        secs(s.last_nanos)
    ));
    if s.cost_updates > 0 {
        out.push_str(&format!(
            "  cost updates    {} (/cost, grasp_index -1)\n",
            s.cost_updates
        ));
    }
    out.push_str(&format!(
        "  out             {} ({} bytes)\n",
        s.out.display(),
        s.bytes_written
    ));
    out
}
