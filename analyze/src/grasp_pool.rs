//! The teleop pool of grasp logs, tabulated: per scenario, how many candidates are desired or
//! undesired (seed 000 §II.C), how often each class collides in the ground-truth check, and
//! their mean cost. This answers, before any trial, whether the collision cost separates the
//! grasps that collide from those that do not.

use crate::AnalyzeError;
use graspcue_log::mcap_read::read_file;
use graspcue_log::msgs::GraspCandidate;
use graspcue_log::topics;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Per-class statistics of one pool.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClassStats {
    pub count: usize,
    pub collisions: usize,
    pub mean_h: f64,
}

/// One log's pool.
#[derive(Clone, Debug, PartialEq)]
pub struct PoolSummary {
    pub path: PathBuf,
    pub scenario: String,
    pub raw_count: u64,
    pub pool: usize,
    pub desired: ClassStats,
    pub undesired: ClassStats,
    pub unknown: usize,
    /// The best-scoring candidate's class and collision.
    pub best: Option<(u8, bool)>,
}

fn stats(c: &[&GraspCandidate]) -> ClassStats {
    let count = c.len();
    ClassStats {
        count,
        collisions: c.iter().filter(|g| g.collides).count(),
        mean_h: if count == 0 {
            f64::NAN
        } else {
            c.iter().map(|g| g.cost_h).sum::<f64>() / count as f64
        },
    }
}

/// Summarise the last ranking of a grasp log.
pub fn summarize(path: &Path) -> Result<PoolSummary, AnalyzeError> {
    let log = read_file(path).map_err(|source| AnalyzeError::Log {
        path: path.to_path_buf(),
        source,
    })?;
    let scenario = log
        .log_meta()
        .scenario
        .and_then(|m| m.name)
        .unwrap_or_default();
    let ranking = log
        .typed(&topics::GRASP_RANKING)
        .into_iter()
        .filter_map(|(_, m)| m.ok())
        .next_back()
        .ok_or_else(|| {
            AnalyzeError::Missing(format!("{}: no /grasps/ranking message", path.display()))
        })?;
    let by = |k: u8| {
        ranking
            .candidates
            .iter()
            .filter(|c| c.grasp_class == k)
            .collect::<Vec<_>>()
    };
    Ok(PoolSummary {
        path: path.to_path_buf(),
        scenario,
        raw_count: ranking.raw_candidate_count,
        pool: ranking.candidates.len(),
        desired: stats(&by(GraspCandidate::CLASS_DESIRED)),
        undesired: stats(&by(GraspCandidate::CLASS_UNDESIRED)),
        unknown: by(GraspCandidate::CLASS_UNKNOWN).len(),
        best: ranking
            .candidates
            .first()
            .map(|c| (c.grasp_class, c.collides)),
    })
}

fn rate(s: &ClassStats) -> String {
    if s.count == 0 {
        "-".into()
    } else {
        format!("{:.0} %", 100.0 * s.collisions as f64 / s.count as f64)
    }
}

/// A Markdown table of pools, sorted by scenario name.
pub fn markdown(summaries: &[PoolSummary]) -> String {
    let mut rows: Vec<&PoolSummary> = summaries.iter().collect();
    rows.sort_by(|a, b| a.scenario.cmp(&b.scenario));
    let mut s = String::new();
    let _ = writeln!(s, "| scenario | raw candidates | pool | desired | collide (desired) | mean H (desired) | undesired | collide (undesired) | mean H (undesired) | other objects |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for p in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.1} | {} | {} | {:.1} | {} |",
            p.scenario,
            p.raw_count,
            p.pool,
            p.desired.count,
            rate(&p.desired),
            p.desired.mean_h,
            p.undesired.count,
            rate(&p.undesired),
            p.undesired.mean_h,
            p.unknown
        );
    }
    s
}
