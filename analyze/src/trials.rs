//! Trial logs, tabulated from what the logs say (metadata and `/trial/events`): per trial the
//! outcome, the time to grasp and the re-targetings; per (scenario, policy) the count, the
//! success and collision rates and the mean and standard deviation of the time to grasp.

use crate::AnalyzeError;
use graspcue_log::mcap_read::read_file;
use graspcue_log::msgs::TrialEvent;
use graspcue_log::topics;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// One trial, as its log tells it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialSummary {
    pub path: PathBuf,
    /// The scenario's `name`.
    pub scenario: String,
    pub policy: String,
    pub seed: u64,
    /// The `end` event's detail: `success`, `collision`, `ik_failure`, `timeout`, `interrupted`.
    pub outcome: String,
    /// Sim time of the `grasp` event, s.
    pub time_to_grasp_secs: Option<f64>,
    /// Pool index of the grasped candidate (the pool's size for the intuitive grasp).
    pub grasped: Option<usize>,
    pub retargets: usize,
    /// The `collision` event's detail.
    pub collision: Option<String>,
}

/// Read a trial log's summary.
pub fn summarize(path: &Path) -> Result<TrialSummary, AnalyzeError> {
    let log = read_file(path).map_err(|source| AnalyzeError::Log {
        path: path.to_path_buf(),
        source,
    })?;
    let meta = log.log_meta();
    let run = meta
        .run
        .ok_or_else(|| AnalyzeError::Missing(format!("{}: no run metadata", path.display())))?;
    let scenario_text = meta.scenario.and_then(|m| m.text).unwrap_or_default();
    let scenario = scenario_text
        .lines()
        .find_map(|l| l.trim().strip_prefix("name = "))
        .map(|n| n.trim().trim_matches('"').to_string())
        .unwrap_or_default();
    let events: Vec<(u64, TrialEvent)> = log
        .typed(&topics::TRIAL_EVENTS)
        .into_iter()
        .filter_map(|(t, m)| m.ok().map(|m| (t, m)))
        .collect();
    let end = events
        .iter()
        .rev()
        .find(|(_, e)| e.kind == TrialEvent::KIND_END)
        .ok_or_else(|| AnalyzeError::Missing(format!("{}: no end event", path.display())))?;
    let grasp = events
        .iter()
        .find(|(_, e)| e.kind == TrialEvent::KIND_GRASP);
    Ok(TrialSummary {
        path: path.to_path_buf(),
        scenario,
        policy: run.policy.unwrap_or_default(),
        seed: run.seed.unwrap_or_default(),
        outcome: end.1.detail.clone(),
        time_to_grasp_secs: grasp.map(|(t, _)| *t as f64 * 1e-9),
        grasped: grasp.map(|(_, e)| e.value as usize),
        retargets: events
            .iter()
            .filter(|(_, e)| e.kind == TrialEvent::KIND_RETARGET)
            .count(),
        collision: events
            .iter()
            .find(|(_, e)| e.kind == TrialEvent::KIND_COLLISION)
            .map(|(_, e)| e.detail.clone()),
    })
}

/// Mean and sample standard deviation.
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let var = if x.len() > 1 {
        x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// Per-trial and per-(scenario, policy) tables, Markdown.
pub fn markdown(trials: &[TrialSummary]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| scenario | policy | n | success | collision | IK failure | timeout | time to grasp, s (mean ± sd) |\n|---|---|---|---|---|---|---|---|"
    );
    let mut groups: BTreeMap<(&str, &str), Vec<&TrialSummary>> = BTreeMap::new();
    for t in trials {
        groups
            .entry((t.scenario.as_str(), t.policy.as_str()))
            .or_default()
            .push(t);
    }
    for ((scenario, policy), g) in &groups {
        let count = |o: &str| g.iter().filter(|t| t.outcome == o).count();
        let times: Vec<f64> = g.iter().filter_map(|t| t.time_to_grasp_secs).collect();
        let (m, sd) = mean_sd(&times);
        let _ = writeln!(
            s,
            "| {scenario} | {policy} | {} | {} | {} | {} | {} | {m:.2} ± {sd:.2} |",
            g.len(),
            count("success"),
            count("collision"),
            count("ik_failure"),
            count("timeout"),
        );
    }
    let _ = writeln!(
        s,
        "\n| log | seed | outcome | time to grasp, s | grasped | re-targets | collision |\n|---|---|---|---|---|---|---|"
    );
    for t in trials {
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} | {} | {} |",
            t.path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            t.seed,
            t.outcome,
            t.time_to_grasp_secs
                .map_or("-".into(), |x| format!("{x:.3}")),
            t.grasped.map_or("-".into(), |x| x.to_string()),
            t.retargets,
            t.collision.as_deref().unwrap_or("-"),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_sd() {
        let (m, sd) = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((m - 5.0).abs() < 1e-12);
        // Sample variance 32 / 7.
        assert!((sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert!(mean_sd(&[]).0.is_nan());
    }
}
