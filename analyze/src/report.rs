//! `graspcue analyze`: a study (a directory of logs, merged shards included) or a list of log
//! files into tables, figures and a report.
//!
//! Output layout (`OUT/`):
//! - `tables/trials.{csv,parquet}`, `tables/policies.{csv,parquet}`, `tables/ticks.parquet`
//!   (every tick of every trial) and `tables/ticks_<trial>.csv` for the trials the figures show
//!   (every trial with `--ticks-csv`: the per-tick CSV of a study runs to hundreds of MB);
//! - `figures/*.png` and `figures/*.svg`;
//! - `report.md` (figures linked) and `report.html` (self-contained: figures inlined as PNG data).
//!
//! The report is built once as a list of blocks and rendered to both formats, so they say the
//! same thing.

use crate::claims::{self, Claim};
use crate::figures::{self, Figure};
use crate::sweep::{self, SweepAnalysis};
use crate::tables::{self, GroupRow};
use crate::trial_data::TrialData;
use crate::AnalyzeError;
use base64::Engine;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of an analysis.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Write the per-tick CSV of every trial (the Parquet table always has every tick).
    pub ticks_csv: bool,
}

/// What an analysis wrote.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub out: PathBuf,
    pub report_md: PathBuf,
    pub report_html: PathBuf,
    /// Every table file written, sorted.
    pub tables: Vec<PathBuf>,
    pub figures: Vec<Figure>,
    pub trial_logs: usize,
    pub grasp_logs: usize,
    /// Files that were not analysed, with the reason.
    pub skipped: Vec<(PathBuf, String)>,
    pub claims: Vec<Claim>,
    pub groups: Vec<GroupRow>,
    /// The sweep, when some logs are of one.
    pub sweep: Option<SweepAnalysis>,
}

/// The `.mcap` files of the inputs: a directory's files (and its sub-directories', two levels
/// deep: shards written into sub-directories, a sweep's point directories, a demo's sweep),
/// or the files themselves; sorted, deduplicated.
pub fn collect_logs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut files = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| AnalyzeError::io(input, e))?;
        if meta.is_dir() {
            let mut dirs = vec![(input.clone(), 0)];
            while let Some((dir, depth)) = dirs.pop() {
                for e in std::fs::read_dir(&dir).map_err(|e| AnalyzeError::io(&dir, e))? {
                    let p = e.map_err(|e| AnalyzeError::io(&dir, e))?.path();
                    if p.is_dir() && depth < 2 {
                        dirs.push((p, depth + 1));
                    } else if p.extension().is_some_and(|x| x == "mcap") {
                        files.push(p);
                    }
                }
            }
        } else {
            files.push(input.clone());
        }
    }
    files.sort();
    files.dedup();
    if files.is_empty() {
        return Err(AnalyzeError::Missing(format!(
            "no .mcap logs in {}",
            inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(files)
}

/// The logs of `inputs` ([`collect_logs`]) read in parallel: those read, in file order, and
/// those that could not be, with the reason.
pub type ReadLogs = (Vec<TrialData>, Vec<(PathBuf, String)>);

/// Reads every log of `inputs` ([`collect_logs`]), in parallel; a log that cannot be read is
/// skipped with its reason.
pub fn read_logs(inputs: &[PathBuf]) -> Result<ReadLogs, AnalyzeError> {
    Ok(read_files(&collect_logs(inputs)?, &|| {}))
}

/// Reads the logs `files` in parallel, calling `on_read` once per log read (from the reading
/// threads, in any order: a progress count); a log that cannot be read is skipped with its
/// reason.
pub fn read_files(files: &[PathBuf], on_read: &(dyn Fn() + Sync)) -> ReadLogs {
    let read: Vec<(PathBuf, Result<TrialData, AnalyzeError>)> = files
        .par_iter()
        .map(|f| {
            let r = TrialData::read(f);
            on_read();
            (f.clone(), r)
        })
        .collect();
    let mut data = Vec::new();
    let mut skipped = Vec::new();
    for (f, r) in read {
        match r {
            Ok(d) => data.push(d),
            Err(e) => skipped.push((f, e.to_string())),
        }
    }
    (data, skipped)
}

/// Analyse the logs `files` (as [`collect_logs`] gives them) into `out`, calling `on_read` once
/// per log read ([`read_files`]). A sweep's logs are grouped by their point (from their run
/// metadata) and read one point at a time, each point's claims evaluated and its data dropped
/// before the next is read, so a sweep of thousands of trials analyses in the memory of one
/// point; the other logs, and the point the report's body shows when there are no others,
/// are read as a study's.
pub fn analyze_files(
    files: &[PathBuf],
    out: &Path,
    opts: &Options,
    on_read: &(dyn Fn() + Sync),
) -> Result<Analysis, AnalyzeError> {
    let points: Vec<Option<usize>> = files.par_iter().map(|f| sweep::point_of_file(f)).collect();
    let mut plain = Vec::new();
    let mut by_point: std::collections::BTreeMap<usize, Vec<PathBuf>> = Default::default();
    for (f, p) in files.iter().zip(points) {
        match p {
            Some(p) => by_point.entry(p).or_default().push(f.clone()),
            None => plain.push(f.clone()),
        }
    }
    if by_point.is_empty() {
        let (data, skipped) = read_files(files, on_read);
        return analyze_data(&data, skipped, out, opts);
    }
    let (mut data, mut skipped) = read_files(&plain, on_read);
    let body_from_sweep = !data.iter().any(|d| d.is_trial());
    let body_point = *by_point.keys().next().expect("not empty");
    let mut points = Vec::new();
    for (p, files) in &by_point {
        let (point_data, point_skipped) = read_files(files, on_read);
        skipped.extend(point_skipped);
        let trials: Vec<&TrialData> = point_data.iter().filter(|d| d.is_trial()).collect();
        points.extend(sweep::evaluate_point(&trials)?);
        if body_from_sweep && *p == body_point {
            data.extend(point_data);
        }
    }
    analyze_with(&data, Some(points), skipped, out, opts)
}

/// The error when none of the inputs could be read as a graspcue log.
pub fn no_graspcue_logs(skipped: &[(PathBuf, String)]) -> AnalyzeError {
    AnalyzeError::Missing(format!(
        "none of the inputs is a graspcue log ({})",
        skipped
            .iter()
            .map(|(p, why)| format!("{}: {why}", p.display()))
            .collect::<Vec<_>>()
            .join("; ")
    ))
}

/// Analyse the logs of `inputs` into `out`.
pub fn analyze(inputs: &[PathBuf], out: &Path, opts: &Options) -> Result<Analysis, AnalyzeError> {
    let (data, skipped) = read_logs(inputs)?;
    analyze_data(&data, skipped, out, opts)
}

fn create_dir(p: &Path) -> Result<(), AnalyzeError> {
    std::fs::create_dir_all(p).map_err(|e| AnalyzeError::io(p, e))
}

/// Analyse logs already read.
pub fn analyze_data(
    data: &[TrialData],
    skipped: Vec<(PathBuf, String)>,
    out: &Path,
    opts: &Options,
) -> Result<Analysis, AnalyzeError> {
    analyze_with(data, None, skipped, out, opts)
}

/// Analyse logs already read; a sweep's points either evaluated already (`sweep_points`, the
/// streaming path, where `data` holds only the body's sweep point) or from `data`'s swept logs.
fn analyze_with(
    data: &[TrialData],
    sweep_points: Option<Vec<sweep::SweepPoint>>,
    skipped: Vec<(PathBuf, String)>,
    out: &Path,
    opts: &Options,
) -> Result<Analysis, AnalyzeError> {
    // A sweep's trials are analysed per point (crate::sweep); the body of the report is the
    // other trials', or, when there are none, the sweep's baseline point's (else its first).
    let swept: Vec<&TrialData> = data
        .iter()
        .filter(|d| d.is_trial() && sweep::point_info(d).is_some())
        .collect();
    let mut trials: Vec<&TrialData> = data
        .iter()
        .filter(|d| d.is_trial() && sweep::point_info(d).is_none())
        .collect();
    let grasp_logs: Vec<&TrialData> = data.iter().filter(|d| !d.is_trial()).collect();
    if trials.is_empty()
        && grasp_logs.is_empty()
        && swept.is_empty()
        && sweep_points.as_ref().is_none_or(|p| p.is_empty())
    {
        return Err(no_graspcue_logs(&skipped));
    }
    let mut body_note = None;
    if trials.is_empty() && !swept.is_empty() {
        let infos: Vec<_> = swept.iter().filter_map(|t| sweep::point_info(t)).collect();
        let body = infos
            .iter()
            .find(|i| i.varied.is_empty())
            .or_else(|| infos.iter().min_by_key(|i| i.index))
            .map(|i| i.index)
            .unwrap_or(0);
        trials = swept
            .iter()
            .copied()
            .filter(|t| sweep::point_info(t).is_some_and(|i| i.index == body))
            .collect();
        body_note = Some(format!(
            "The tables, figures and claims below are of the sweep's point {body} ({}); the sweep's own section follows them.",
            if infos.iter().any(|i| i.index == body && i.varied.is_empty()) {
                "its baseline: the scenarios as written"
            } else {
                "its first"
            }
        ));
    }
    let tables_dir = out.join("tables");
    let figures_dir = out.join("figures");
    create_dir(&tables_dir)?;
    create_dir(&figures_dir)?;

    // Tables.
    let mut table_files = Vec::new();
    let mut trials_df = tables::trials_frame(&trials)?;
    tables::write_both(&mut trials_df, &tables_dir, "trials")?;
    table_files.extend(["trials.csv", "trials.parquet"].map(|f| tables_dir.join(f)));
    let mut policies_df = tables::policies_frame(&trials_df)?;
    tables::write_both(&mut policies_df, &tables_dir, "policies")?;
    table_files.extend(["policies.csv", "policies.parquet"].map(|f| tables_dir.join(f)));
    let groups = tables::group_rows(&policies_df)?;
    let mut ticks_df = tables::ticks_frame(&trials)?;
    tables::write_parquet(&mut ticks_df, &tables_dir.join("ticks.parquet"))?;
    table_files.push(tables_dir.join("ticks.parquet"));

    // Figures.
    let mut figs = Vec::new();
    let mut notes = Vec::new();
    if !groups.is_empty() {
        figs.push(figures::time_to_grasp(&figures_dir, &groups)?);
    }
    let mut tasks: Vec<&str> = trials.iter().map(|t| t.scenario.as_str()).collect();
    tasks.sort_unstable();
    tasks.dedup();
    let mut shown: Vec<&TrialData> = Vec::new();
    for task in &tasks {
        // Fig. 7a/7c: the first successful P7 trial (lowest seed), else the first P7 trial.
        let p7: Vec<&TrialData> = trials
            .iter()
            .copied()
            .filter(|t| t.scenario == *task && t.policy == "P7")
            .collect();
        let pick = p7
            .iter()
            .copied()
            .filter(|t| t.outcome() == Some("success"))
            .min_by_key(|t| t.seed)
            .or_else(|| p7.iter().copied().min_by_key(|t| t.seed));
        match pick {
            Some(t) => {
                figs.push(figures::informative_torques(
                    &figures_dir,
                    &format!("informative_torques_{task}"),
                    t,
                )?);
                shown.push(t);
            }
            None => notes.push(format!(
                "{task}: no P7 trial, so no informative-torque figure"
            )),
        }
        let of_task: Vec<&TrialData> = trials
            .iter()
            .copied()
            .filter(|t| t.scenario == *task)
            .collect();
        figs.push(figures::hand_paths(&figures_dir, task, &of_task)?);
    }
    let p7_all: Vec<&TrialData> = trials
        .iter()
        .copied()
        .filter(|t| t.policy == "P7")
        .collect();
    if !p7_all.is_empty() {
        figs.push(figures::zone_function(&figures_dir, &p7_all)?);
    }
    // The pools: one log per scenario (a grasp log if there is one).
    let mut scenarios: Vec<&str> = data.iter().map(|d| d.scenario.as_str()).collect();
    scenarios.sort_unstable();
    scenarios.dedup();
    for s in &scenarios {
        let pick = grasp_logs
            .iter()
            .chain(trials.iter())
            .find(|d| d.scenario == *s && !d.pool.is_empty());
        if let Some(d) = pick {
            figs.push(figures::pool_costs(&figures_dir, d)?);
        }
    }

    // Per-tick CSVs.
    let csv_trials: Vec<&TrialData> = if opts.ticks_csv {
        trials.clone()
    } else {
        shown.clone()
    };
    for t in &csv_trials {
        let stem = tables::trial_id(t).trim_end_matches(".mcap").to_string();
        let mut df = tables::ticks_frame(&[t])?;
        let p = tables_dir.join(format!("ticks_{stem}.csv"));
        tables::write_csv(&mut df, &p)?;
        table_files.push(p);
    }
    let sweep_analysis = match sweep_points {
        Some(points) => sweep::summarize(points, &tables_dir, &figures_dir)?,
        None => sweep::analyze_sweep(&swept, &tables_dir, &figures_dir)?,
    };
    if let Some(sw) = &sweep_analysis {
        table_files.extend(sw.tables.iter().cloned());
    }
    table_files.sort();

    let claims = claims::evaluate(&groups, &trials);
    let blocks = report_blocks(
        &trials,
        &grasp_logs,
        &groups,
        &claims,
        &figs,
        &table_files,
        out,
        &skipped,
        &notes,
        body_note.as_deref(),
        sweep_analysis.as_ref(),
    );
    let report_md = out.join("report.md");
    let report_html = out.join("report.html");
    std::fs::write(&report_md, render_markdown(&blocks))
        .map_err(|e| AnalyzeError::io(&report_md, e))?;
    std::fs::write(&report_html, render_html(&blocks, out)?)
        .map_err(|e| AnalyzeError::io(&report_html, e))?;
    Ok(Analysis {
        out: out.to_path_buf(),
        report_md,
        report_html,
        tables: table_files,
        figures: figs,
        trial_logs: trials.len(),
        grasp_logs: grasp_logs.len(),
        skipped,
        claims,
        groups,
        sweep: sweep_analysis,
    })
}

/// A block of the report.
#[derive(Clone, Debug, PartialEq)]
pub enum Block {
    Heading(u8, String),
    Para(String),
    Table(Vec<String>, Vec<Vec<String>>),
    /// An image: path relative to the report, caption.
    Image(String, String),
    /// A list of links: (text, path relative to the report).
    Links(Vec<(String, String)>),
}

fn opt(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}{unit}"))
}

fn rate(r: Option<f64>, ci: Option<(f64, f64)>) -> String {
    match (r, ci) {
        (Some(r), Some((lo, hi))) => {
            format!("{:.0} % [{:.0}, {:.0}]", 100.0 * r, 100.0 * lo, 100.0 * hi)
        }
        (Some(r), None) => format!("{:.0} %", 100.0 * r),
        _ => "–".into(),
    }
}

fn rel(out: &Path, p: &Path) -> String {
    p.strip_prefix(out)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

#[allow(clippy::too_many_arguments)]
fn report_blocks(
    trials: &[&TrialData],
    grasp_logs: &[&TrialData],
    groups: &[GroupRow],
    claims: &[Claim],
    figs: &[Figure],
    table_files: &[PathBuf],
    out: &Path,
    skipped: &[(PathBuf, String)],
    notes: &[String],
    body_note: Option<&str>,
    sweep: Option<&SweepAnalysis>,
) -> Vec<Block> {
    let mut b = vec![Block::Heading(1, "graspcue study report".into())];
    if let Some(n) = body_note {
        b.push(Block::Para(n.to_string()));
    }
    let mut policies: Vec<&str> = trials.iter().map(|t| t.policy.as_str()).collect();
    policies.sort_unstable();
    policies.dedup();
    let mut tasks: Vec<&str> = trials.iter().map(|t| t.scenario.as_str()).collect();
    tasks.sort_unstable();
    tasks.dedup();
    b.push(Block::Para(format!(
        "{} trial logs ({} tasks: {}; policies {}) and {} grasp logs. Every number below is read \
         from the logs (`graspcue-log`); the TCP pose is recomputed from the logged joint states by \
         forward kinematics. Time to grasp is seed 000's reach-to-grasp time (the `grasp` event); \
         intervals are 95 %: Student's t for means, Wilson score for rates.",
        trials.len(),
        tasks.len(),
        tasks.join(", "),
        policies.join(", "),
        grasp_logs.len()
    )));

    b.push(Block::Heading(2, "The seeds' claims".into()));
    b.push(Block::Table(
        ["source", "claim", "simulated result", "verdict", "caveat"]
            .map(String::from)
            .to_vec(),
        claims
            .iter()
            .map(|c| {
                vec![
                    c.source.to_string(),
                    c.claim.clone(),
                    c.result.clone(),
                    format!("**{}**", c.verdict_text()),
                    c.caveat.clone(),
                ]
            })
            .collect(),
    ));
    b.push(Block::Para(format!(
        "How the verdicts are reached. {}",
        claims::VERDICT_RULES
    )));

    b.push(Block::Heading(2, "Per task and policy".into()));
    b.push(Block::Table(
        [
            "task",
            "policy",
            "n",
            "grasped",
            "time to grasp (s), mean ± SD [95 % CI]",
            "success",
            "collision",
            "desired grasp",
            "hand path (m)",
            "cue force (N)",
            "|τ_inf| (N·m)",
            "cue·velocity",
        ]
        .map(String::from)
        .to_vec(),
        groups
            .iter()
            .map(|g| {
                vec![
                    g.task.clone(),
                    g.policy.clone(),
                    g.n.to_string(),
                    g.n_grasped.to_string(),
                    match (g.time_mean_secs, g.time_sd_secs, g.time_ci95_secs) {
                        (Some(m), Some(s), Some((lo, hi))) => {
                            format!("{m:.2} ± {s:.2} [{lo:.2}, {hi:.2}]")
                        }
                        (Some(m), _, _) => format!("{m:.2}"),
                        _ => "–".into(),
                    },
                    rate(g.success_rate, g.success_ci95),
                    rate(g.collision_rate, g.collision_ci95),
                    rate(g.desired_rate, g.desired_ci95),
                    opt(g.hand_path_mean_m, 3, ""),
                    opt(g.cue_force_mean_n, 2, ""),
                    opt(g.informative_torque_mean_nm, 3, ""),
                    opt(g.cue_velocity_agreement, 2, ""),
                ]
            })
            .collect(),
    ));
    b.push(Block::Para(
        "Success: the object reached its goal without collision. Collision: the post-grasp motion \
         touched an obstacle. Desired grasp: the grasp as made is below the pool's median H (its \
         share of the trials that grasped). Cue force and |τ_inf| are means over the reach; \
         cue·velocity is the mean cosine between the cue force and the hand's velocity."
            .into(),
    ));

    b.push(Block::Heading(2, "Figures".into()));
    for f in figs {
        b.push(Block::Image(rel(out, &f.png), f.title.clone()));
    }
    for n in notes {
        b.push(Block::Para(n.clone()));
    }

    b.push(Block::Heading(2, "Teleop pools".into()));
    b.push(Block::Para(
        "Each scenario's LoCoMo teleop pool (seed 001), classified by the post-grasp cost H \
         against the pool's median (seed 000 §II.C), with the ground-truth collision of each \
         candidate's post-grasp motion: a cost that separates the classes makes the desired \
         class collide less."
            .into(),
    ));
    let mut pool_rows = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for d in grasp_logs.iter().chain(trials.iter()) {
        if d.pool.is_empty() || seen.contains(&d.scenario.as_str()) {
            continue;
        }
        seen.push(d.scenario.as_str());
        let class = |k: u8| {
            let c: Vec<_> = d.pool.iter().filter(|c| c.class == k).collect();
            let coll = c.iter().filter(|c| c.collides).count();
            let mean_h = if c.is_empty() {
                f64::NAN
            } else {
                c.iter().map(|c| c.cost_h).sum::<f64>() / c.len() as f64
            };
            (c.len(), coll, mean_h)
        };
        let (dn, dc, dh) = class(graspcue_log::msgs::GraspCandidate::CLASS_DESIRED);
        let (un, uc, uh) = class(graspcue_log::msgs::GraspCandidate::CLASS_UNDESIRED);
        pool_rows.push(vec![
            d.scenario.clone(),
            d.pool.len().to_string(),
            format!("{dn} ({dc} collide)"),
            format!("{un} ({uc} collide)"),
            (d.pool.len() - dn - un).to_string(),
            opt(d.median_h, 3, ""),
            format!("{dh:.3}"),
            format!("{uh:.3}"),
        ]);
    }
    pool_rows.sort();
    b.push(Block::Table(
        [
            "scenario",
            "pool",
            "desired",
            "undesired",
            "unclassified",
            "median H",
            "mean H desired",
            "mean H undesired",
        ]
        .map(String::from)
        .to_vec(),
        pool_rows,
    ));

    b.push(Block::Heading(2, "Trials".into()));
    let mut sorted: Vec<&&TrialData> = trials.iter().collect();
    sorted.sort_by(|a, b| {
        (a.scenario.as_str(), a.policy.as_str(), a.seed).cmp(&(
            b.scenario.as_str(),
            b.policy.as_str(),
            b.seed,
        ))
    });
    const MAX_ROWS: usize = 300;
    b.push(Block::Table(
        [
            "task",
            "policy",
            "seed",
            "outcome",
            "time to grasp (s)",
            "grasp",
            "part",
            "class",
            "H",
            "collision",
            "hand path (m)",
        ]
        .map(String::from)
        .to_vec(),
        sorted
            .iter()
            .take(MAX_ROWS)
            .map(|t| {
                let g = t.grasp();
                vec![
                    t.scenario.clone(),
                    t.policy.clone(),
                    t.seed.to_string(),
                    t.outcome().unwrap_or("unfinished").to_string(),
                    opt(g.map(|g| g.0), 3, ""),
                    g.map_or("–".into(), |g| g.1.to_string()),
                    t.grasp_part.clone().unwrap_or_else(|| "–".into()),
                    t.grasp_class().map_or("–".into(), |c| {
                        if c == 0 {
                            "desired".into()
                        } else {
                            "undesired".into()
                        }
                    }),
                    opt(
                        g.and_then(|(_, i)| {
                            t.pool
                                .iter()
                                .find(|c| c.index == i)
                                .map(|c| c.cost_h)
                                .or(t.grasp_cost_h)
                        }),
                        3,
                        "",
                    ),
                    t.collision()
                        .map_or("–".into(), |c| format!("{:.2} s: {}", c.0, c.1)),
                    format!("{:.3}", t.hand_path_m()),
                ]
            })
            .collect(),
    ));
    if sorted.len() > MAX_ROWS {
        b.push(Block::Para(format!(
            "The first {MAX_ROWS} of {} trials; all are in `tables/trials.csv`.",
            sorted.len()
        )));
    }

    if let Some(sw) = sweep {
        sweep_blocks(&mut b, sw, out);
    }

    b.push(Block::Heading(2, "Tables".into()));
    b.push(Block::Links(
        table_files
            .iter()
            .map(|p| (rel(out, p), rel(out, p)))
            .collect(),
    ));
    if !skipped.is_empty() {
        b.push(Block::Heading(2, "Not analysed".into()));
        b.push(Block::Table(
            vec!["file".into(), "reason".into()],
            skipped
                .iter()
                .map(|(p, r)| vec![p.display().to_string(), r.clone()])
                .collect(),
        ));
    }
    let lost: Vec<String> = trials
        .iter()
        .chain(grasp_logs.iter())
        .filter(|t| t.messages_lost > 0)
        .map(|t| format!("{} ({} messages lost)", t.path.display(), t.messages_lost))
        .collect();
    if !lost.is_empty() {
        b.push(Block::Para(format!(
            "Damaged logs, analysed up to their last good record: {}.",
            lost.join("; ")
        )));
    }
    b
}

fn share_text(s: Option<f64>) -> String {
    s.map_or("–".into(), |s| format!("{:.0} %", 100.0 * s))
}

/// The sweep's section: its points, the robustness table, the figures.
fn sweep_blocks(b: &mut Vec<Block>, sw: &SweepAnalysis, out: &Path) {
    b.push(Block::Heading(
        2,
        "Sensitivity sweep: which claims survive the model's unknowns".into(),
    ));
    let trials: usize = sw.points.iter().map(|p| p.trials).sum();
    b.push(Block::Para(format!(
        "{} points ({}) over {}, {trials} trials; the same seeds run at every point. At each point \
         every claim is evaluated as above. A claim of a size holds at a point when the simulated \
         effect has the claimed direction and lies within the claimed size's neighbourhood \
         (about x: x ± {:.0} % of x); another claim holds where its verdict is reproduced. The \
         summary says whether a claim holds at every testable point of the range (across the \
         range), at some (in part of the range) or at none (nowhere); the share where the 95 % \
         interval excludes no effect is beside it. Rows per parameter cover that parameter's \
         points with the baseline.",
        sw.points.len(),
        sw.design.replace('_', " "),
        sw.axes.join(", "),
        100.0 * claims::NEIGHBOURHOOD
    )));
    let mut header = vec!["point".to_string(), "varied".to_string()];
    header.extend(sw.axes.iter().cloned());
    header.push("trials".into());
    header.push("claims reproduced".into());
    b.push(Block::Table(
        header,
        sw.points
            .iter()
            .map(|p| {
                let mut row = vec![
                    p.info.index.to_string(),
                    if p.info.varied.is_empty() {
                        "baseline".into()
                    } else {
                        p.info.varied.join(", ")
                    },
                ];
                for k in &sw.axes {
                    row.push(p.info.values.get(k).cloned().unwrap_or_default());
                }
                row.push(p.trials.to_string());
                row.push(format!(
                    "{} of {}",
                    p.claims
                        .iter()
                        .filter(|c| c.verdict == claims::Verdict::Reproduced)
                        .count(),
                    p.claims.len()
                ));
                row
            })
            .collect(),
    ));
    b.push(Block::Heading(3, "Robustness".into()));
    b.push(Block::Table(
        [
            "claim",
            "testable points",
            "direction holds",
            "interval excludes 0",
            "size within claim",
            "holds",
            "summary",
        ]
        .map(String::from)
        .to_vec(),
        sw.robustness
            .iter()
            .filter(|r| r.scope == "all points")
            .map(|r| {
                vec![
                    format!("{} ({}; `{}`)", r.claim, r.source, r.claim_id),
                    format!("{} of {}", r.testable, r.points),
                    share_text(r.direction_share),
                    share_text(r.significant_share),
                    share_text(r.size_share),
                    share_text(r.holds_share),
                    format!("**{}**", r.summary),
                ]
            })
            .collect(),
    ));
    // Per parameter (one at a time): the summary over that parameter's points.
    let scopes: Vec<&String> = sw
        .axes
        .iter()
        .filter(|k| sw.robustness.iter().any(|r| &r.scope == *k))
        .collect();
    if !scopes.is_empty() {
        b.push(Block::Para(
            "Per parameter: the summary over that parameter's points with the baseline (the share of them where the claim holds)."
                .into(),
        ));
        let mut header = vec!["claim".to_string()];
        header.extend(scopes.iter().map(|k| k.to_string()));
        let mut rows = Vec::new();
        for r in sw.robustness.iter().filter(|r| r.scope == "all points") {
            let mut row = vec![format!("`{}`", r.claim_id)];
            for k in &scopes {
                row.push(
                    sw.robustness
                        .iter()
                        .find(|q| q.claim_id == r.claim_id && &q.scope == *k)
                        .map_or("–".into(), |q| {
                            format!("{} ({})", q.summary, share_text(q.holds_share))
                        }),
                );
            }
            rows.push(row);
        }
        b.push(Block::Table(header, rows));
    }
    for f in &sw.figures {
        b.push(Block::Image(rel(out, &f.png), f.title.clone()));
    }
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The report as Markdown.
pub fn render_markdown(blocks: &[Block]) -> String {
    let mut s = String::new();
    for b in blocks {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(s, "{} {t}\n", "#".repeat(*l as usize));
            }
            Block::Para(t) => {
                let _ = writeln!(s, "{t}\n");
            }
            Block::Table(h, rows) => {
                let _ = writeln!(
                    s,
                    "| {} |",
                    h.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")
                );
                let _ = writeln!(s, "|{}", "---|".repeat(h.len()));
                for r in rows {
                    let _ = writeln!(
                        s,
                        "| {} |",
                        r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")
                    );
                }
                s.push('\n');
            }
            Block::Image(p, c) => {
                let _ = writeln!(
                    s,
                    "![{c}]({p})\n\n*{c}* ([SVG]({}))\n",
                    p.replace(".png", ".svg")
                );
            }
            Block::Links(l) => {
                for (t, p) in l {
                    let _ = writeln!(s, "- [{t}]({p})");
                }
                s.push('\n');
            }
        }
    }
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown of our own text (`code`, **bold**) as HTML.
fn inline_html(s: &str) -> String {
    let e = esc(s);
    let mut out = String::new();
    let mut code = false;
    for (i, part) in e.split('`').enumerate() {
        if i > 0 {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        }
        out.push_str(part);
    }
    let mut res = String::new();
    for (i, part) in out.split("**").enumerate() {
        if i > 0 {
            res.push_str(if i % 2 == 1 { "<strong>" } else { "</strong>" });
        }
        res.push_str(part);
    }
    res
}

/// Tables with more rows than this scroll in a box of their own in `report.html`.
pub const LONG_TABLE_ROWS: usize = 15;

/// The report as one self-contained HTML file (figures inlined as base64 PNG).
pub fn render_html(blocks: &[Block], out: &Path) -> Result<String, AnalyzeError> {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>graspcue study report</title>\n<style>\
         body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
         table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}\
         th{background:#eee;position:sticky;top:0;z-index:1}\
         .long{max-height:70vh;overflow:auto;margin:1em 0;border-bottom:1px solid #bbb}.long table{margin:0}img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}figcaption{font-style:italic}\
         code{background:#f4f4f4;padding:0 2px}</style></head><body>\n",
    );
    for b in blocks {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(s, "<h{l}>{}</h{l}>", inline_html(t));
            }
            Block::Para(t) => {
                let _ = writeln!(s, "<p>{}</p>", inline_html(t));
            }
            Block::Table(h, rows) => {
                // A long table scrolls in its own box under a sticky header, so its column
                // names stay in view.
                let long = rows.len() > LONG_TABLE_ROWS;
                if long {
                    s.push_str("<div class=\"long\">");
                }
                s.push_str("<table><thead><tr>");
                for c in h {
                    let _ = write!(s, "<th>{}</th>", inline_html(c));
                }
                s.push_str("</tr></thead><tbody>\n");
                for r in rows {
                    s.push_str("<tr>");
                    for c in r {
                        let _ = write!(s, "<td>{}</td>", inline_html(c));
                    }
                    s.push_str("</tr>\n");
                }
                s.push_str("</tbody></table>");
                s.push_str(if long { "</div>\n" } else { "\n" });
            }
            Block::Image(p, c) => {
                let path = out.join(p);
                let bytes = std::fs::read(&path).map_err(|e| AnalyzeError::io(&path, e))?;
                let data = base64::engine::general_purpose::STANDARD.encode(bytes);
                let _ = writeln!(
                    s,
                    "<figure><img alt=\"{}\" src=\"data:image/png;base64,{data}\"><figcaption>{}</figcaption></figure>",
                    esc(c),
                    inline_html(c)
                );
            }
            Block::Links(l) => {
                s.push_str("<ul>");
                for (t, p) in l {
                    let _ = write!(s, "<li><a href=\"{}\">{}</a></li>", esc(p), esc(t));
                }
                s.push_str("</ul>\n");
            }
        }
    }
    s.push_str("</body></html>\n");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::{render_html, Block, LONG_TABLE_ROWS};

    fn table(rows: usize) -> Block {
        Block::Table(
            vec!["policy".into(), "n".into()],
            (0..rows)
                .map(|i| vec![format!("P{i}"), i.to_string()])
                .collect(),
        )
    }

    fn check(rows: usize, expect_scroll_box: bool) {
        let html = render_html(&[table(rows)], std::path::Path::new(".")).unwrap();
        assert_eq!(
            html.contains("<div class=\"long\"><table>"),
            expect_scroll_box,
            "{rows} rows"
        );
        assert_eq!(html.matches("<tr>").count(), rows + 1, "{rows} rows");
        // The header row stays in view: the style makes every th sticky.
        assert!(html.contains("th{background:#eee;position:sticky;top:0"));
    }

    #[test]
    fn long_tables_scroll_under_a_sticky_header() {
        check(1, false);
        check(LONG_TABLE_ROWS, false);
        check(LONG_TABLE_ROWS + 1, true);
        check(200, true);
    }
}
