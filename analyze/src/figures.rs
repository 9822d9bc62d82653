//! The figures, drawn with plotters into PNG and SVG, text in the embedded DejaVu Sans (so a
//! machine without system fonts draws the same figures):
//! - [`time_to_grasp`]: time to grasp per policy, mean ± standard deviation, one panel per
//!   task (seed 000 Fig. 7b/7d);
//! - [`informative_torques`]: a trial's informative joint torques over time (Fig. 7a/7c);
//! - [`zone_function`]: `f(d_e)` and the cue magnitude against `d_e` (Fig. 4b);
//! - [`hand_paths`]: top view of the hand paths with the scene and the candidates coloured
//!   by class (Fig. 5);
//! - [`pool_costs`]: `H` per candidate, and LoCoMo's `R` against `H`;
//! - [`sweep_parameter`]: each claim's simulated effect against a swept parameter, with its
//!   95 % band and the claimed size.

use crate::claims::ClaimedSize;
use crate::tables::GroupRow;
use crate::trial_data::{ShapeKind, TrialData};
use crate::AnalyzeError;
use graspcue_log::msgs::GraspCandidate;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The embedded font (DejaVu Sans, Bitstream Vera licence: `assets/DejaVuSans.LICENSE`).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const SANS: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

fn register_font() {
    FONT_ONCE.call_once(|| {
        // The bytes are a valid TrueType font (tested); a failure would only lose the text.
        let _ = plotters::style::register_font(SANS, FontStyle::Normal, FONT);
    });
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A figure written as `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File stem, e.g. `time_to_grasp`.
    pub stem: String,
    /// Title (also the caption in the report).
    pub title: String,
    pub png: PathBuf,
    pub svg: PathBuf,
}

/// Draw a figure into `<stem>.png` and `<stem>.svg`: the body is expanded once per back-end
/// (plotters' back-ends are different types), with `$root` bound to its drawing area.
macro_rules! draw_both {
    ($dir:expr, $stem:expr, $title:expr, $size:expr, |$root:ident| $body:expr) => {{
        register_font();
        let stem: String = $stem.to_string();
        let png = $dir.join(format!("{stem}.png"));
        let svg = $dir.join(format!("{stem}.svg"));
        let fig_err = |path: &Path, problem: String| AnalyzeError::Figure {
            path: path.to_path_buf(),
            problem,
        };
        {
            let $root = &BitMapBackend::new(&png, $size).into_drawing_area();
            $root
                .fill(&WHITE)
                .map_err(|e| fig_err(&png, e.to_string()))?;
            let r: DrawResult = $body;
            r.map_err(|e| fig_err(&png, e.to_string()))?;
            $root.present().map_err(|e| fig_err(&png, e.to_string()))?;
        }
        {
            let $root = &SVGBackend::new(&svg, $size).into_drawing_area();
            $root
                .fill(&WHITE)
                .map_err(|e| fig_err(&svg, e.to_string()))?;
            let r: DrawResult = $body;
            r.map_err(|e| fig_err(&svg, e.to_string()))?;
            $root.present().map_err(|e| fig_err(&svg, e.to_string()))?;
        }
        Ok(Figure {
            stem,
            title: $title.to_string(),
            png,
            svg,
        })
    }};
}

/// Policy colours: fixed per policy id so every figure agrees.
pub fn policy_color(policy: &str) -> RGBColor {
    const COLORS: [RGBColor; 9] = [
        RGBColor(0, 0, 0),       // P1: black
        RGBColor(31, 119, 180),  // P2
        RGBColor(23, 190, 207),  // P3
        RGBColor(44, 160, 44),   // P4
        RGBColor(188, 189, 34),  // P5
        RGBColor(140, 86, 75),   // P6
        RGBColor(214, 39, 40),   // P7: red
        RGBColor(148, 103, 189), // P8
        RGBColor(255, 127, 14),  // P9
    ];
    policy
        .strip_prefix('P')
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(|n| COLORS.get(n.wrapping_sub(1)).copied())
        .unwrap_or(RGBColor(127, 127, 127))
}

fn class_color(class: u8) -> RGBColor {
    match class {
        GraspCandidate::CLASS_DESIRED => RGBColor(27, 158, 119),
        GraspCandidate::CLASS_UNDESIRED => RGBColor(217, 95, 2),
        _ => RGBColor(150, 150, 150),
    }
}

fn class_label(class: u8) -> &'static str {
    match class {
        GraspCandidate::CLASS_DESIRED => "desired (H < median)",
        GraspCandidate::CLASS_UNDESIRED => "undesired (H ≥ median or unreachable)",
        _ => "unclassified",
    }
}

fn font(size: u32) -> TextStyle<'static> {
    (SANS, size).into_font().into()
}

/// The tick label of a bar chart whose `k`-th bar in rank stands at `x = k` (k = 1, 2, ...):
/// the rank as an integer at whole positions, nothing between them (an axis that counts things
/// has no fractional ticks).
fn rank_label(x: f64) -> String {
    let k = x.round();
    if (x - k).abs() < 1e-9 && k >= 1.0 {
        format!("{}", k as u64)
    } else {
        String::new()
    }
}

fn range_with_margin(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo - frac * span, hi + frac * span)
}

// ---------------------------------------------------------------------------------------------
// Time to grasp per policy (Fig. 7b/7d).

fn draw_time_to_grasp<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    tasks: &[(String, Vec<&GroupRow>)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = root.titled(title, font(22))?;
    let panels = root.split_evenly((1, tasks.len().max(1)));
    for ((task, rows), area) in tasks.iter().zip(panels.iter()) {
        let ymax = rows
            .iter()
            .filter_map(|r| Some(r.time_mean_secs? + r.time_sd_secs.unwrap_or(0.0)))
            .fold(1.0f64, f64::max)
            * 1.4;
        let n = rows.len();
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{task}"), font(18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0..ymax)?;
        let labels: Vec<String> = rows.iter().map(|r| r.policy.clone()).collect();
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .disable_x_mesh()
            .x_labels(n.max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_desc("policy")
            .y_desc("time to grasp (s)")
            .label_style(font(14))
            .axis_desc_style(font(15))
            .draw()?;
        for (i, r) in rows.iter().enumerate() {
            let Some(m) = r.time_mean_secs else { continue };
            let x = i as f64;
            let c = policy_color(&r.policy);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.32, 0.0), (x + 0.32, m)],
                c.mix(0.55).filled(),
            )))?;
            if let Some(sd) = r.time_sd_secs {
                chart.draw_series(std::iter::once(ErrorBar::new_vertical(
                    x,
                    (m - sd).max(0.0),
                    m,
                    m + sd,
                    BLACK.stroke_width(2),
                    12,
                )))?;
            }
            chart.draw_series(std::iter::once(Text::new(
                format!("{}/{}", r.n_grasped, r.n),
                (x - 0.2, m + r.time_sd_secs.unwrap_or(0.0) + 0.03 * ymax),
                font(12),
            )))?;
        }
        // Legend entries: what the bar, the whisker and the label mean.
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label("mean time to grasp")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 14, y + 5)],
                    RGBColor(127, 127, 127).mix(0.55).filled(),
                )
            });
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            .label("± 1 standard deviation; label: grasped/trials")
            .legend(|(x, y)| {
                PathElement::new(vec![(x + 7, y - 6), (x + 7, y + 6)], BLACK.stroke_width(2))
            });
        chart
            .configure_series_labels()
            .label_font(font(13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

/// Time to grasp per policy with standard-deviation error bars, one panel per task.
pub fn time_to_grasp(dir: &Path, groups: &[GroupRow]) -> Result<Figure, AnalyzeError> {
    let mut tasks: Vec<(String, Vec<&GroupRow>)> = Vec::new();
    for g in groups {
        match tasks.iter_mut().find(|(t, _)| *t == g.task) {
            Some((_, v)) => v.push(g),
            None => tasks.push((g.task.clone(), vec![g])),
        }
    }
    let title = "Time to grasp per policy (mean ± SD), cf. seed 000 Fig. 7b/7d";
    let w = 520 * tasks.len().max(1) as u32;
    draw_both!(dir, "time_to_grasp", title, (w, 520), |root| {
        draw_time_to_grasp(root, title, &tasks)
    })
}

// ---------------------------------------------------------------------------------------------
// Informative torques over time (Fig. 7a/7c).

fn draw_torques<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    trial: &TrialData,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let rows: Vec<(f64, [f64; 7], u8)> = trial
        .reach_ticks()
        .map(|(r, c)| (r.t_secs, c.informative_torques_nm, c.zone))
        .collect();
    let t_max = rows.last().map_or(1.0, |r| r.0).max(1e-3);
    let (lo, hi) = rows.iter().fold((0.0f64, 0.0f64), |(lo, hi), r| {
        r.1.iter()
            .fold((lo, hi), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
    });
    let (lo, hi) = range_with_margin(lo.min(-0.1), hi.max(0.1), 0.08);
    let mut chart = ChartBuilder::on(root)
        .caption(title, font(20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, lo..hi)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .y_label_formatter(&|y| tick_label(*y))
        .x_desc("sim time (s)")
        .y_desc("informative torque (N·m)")
        .label_style(font(14))
        .axis_desc_style(font(15))
        .draw()?;
    // Shade the runs of ticks in the transition and guided zones (seed 000 eq. (11)).
    for (zone, color, label) in [
        (
            graspcue_log::msgs::Cue::ZONE_TRANSITION,
            RGBColor(255, 240, 200),
            "transition zone (d_1 < d_e < d_2)",
        ),
        (
            graspcue_log::msgs::Cue::ZONE_GUIDED,
            RGBColor(205, 235, 205),
            "guided zone (d_e ≤ d_1)",
        ),
    ] {
        let mut runs: Vec<(f64, f64)> = Vec::new();
        for r in &rows {
            match (r.2 == zone, runs.last_mut()) {
                (true, Some(last)) if last.1 >= 0.0 => last.1 = r.0,
                (true, _) => runs.push((r.0, r.0)),
                (false, Some(last)) if last.1 >= 0.0 => runs.push((f64::NAN, -1.0)),
                (false, _) => {}
            }
        }
        runs.retain(|r| r.0.is_finite());
        if runs.is_empty() {
            continue;
        }
        chart
            .draw_series(
                runs.iter()
                    .map(|(a, b)| Rectangle::new([(*a, lo), (*b, hi)], color.filled())),
            )?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
    }
    for j in 0..7 {
        let c = Palette99::pick(j).to_rgba();
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.0, r.1[j])),
                c.stroke_width(2),
            ))?
            .label(format!("joint {}", j + 1))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
}

/// A trial's informative joint torques during the reach.
pub fn informative_torques(
    dir: &Path,
    stem: &str,
    trial: &TrialData,
) -> Result<Figure, AnalyzeError> {
    let title = format!(
        "Informative joint torques, {} {} seed {} (cf. seed 000 Fig. 7a/7c)",
        trial.scenario, trial.policy, trial.seed
    );
    draw_both!(dir, stem, &title, (1000, 520), |root| draw_torques(
        root, &title, trial
    ))
}

// ---------------------------------------------------------------------------------------------
// Zone function and cue magnitude against distance (Fig. 4b).

fn draw_zone<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    trials: &[&TrialData],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut pts: Vec<(f64, f64, f64)> = trials
        .iter()
        .flat_map(|t| {
            t.reach_ticks()
                .map(|(_, c)| (c.d_e_m, c.f, c.force_norm_n()))
        })
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let d_max = pts.iter().map(|p| p.0).fold(0.05f64, f64::max);
    let f_max = pts.iter().map(|p| p.2).fold(0.1f64, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(root)
        .caption(title, font(20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(55)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..d_max, 0.0..1.1)?
        .set_secondary_coord(0.0..d_max, 0.0..f_max);
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_desc("distance to the nearest desired grasp d_e (m)")
        .y_desc("zone function f(d_e)")
        .label_style(font(14))
        .axis_desc_style(font(15))
        .draw()?;
    chart
        .configure_secondary_axes()
        .y_desc("cue force magnitude (N)")
        .label_style(font(14))
        .axis_desc_style(font(15))
        .draw()?;
    let step = (pts.len() / 4000).max(1);
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_secondary_series(
            pts.iter()
                .step_by(step)
                .map(|p| Circle::new((p.0, p.2), 2, blue.mix(0.35).filled())),
        )?
        .label("|cue force| at each tick (right axis)")
        .legend(move |(x, y)| Circle::new((x + 8, y), 4, blue.filled()));
    let red = RGBColor(214, 39, 40);
    chart
        .draw_series(LineSeries::new(
            pts.iter().step_by(step).map(|p| (p.0, p.1)),
            red.stroke_width(3),
        ))?
        .label("f(d_e), eq. (11) (left axis)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red.stroke_width(3)));
    chart
        .configure_series_labels()
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// `f(d_e)` and the cue magnitude against `d_e`, over the given (HG-2) trials.
pub fn zone_function(dir: &Path, trials: &[&TrialData]) -> Result<Figure, AnalyzeError> {
    let policies: Vec<&str> = {
        let mut p: Vec<&str> = trials.iter().map(|t| t.policy.as_str()).collect();
        p.sort_unstable();
        p.dedup();
        p
    };
    let title = format!(
        "Zone function and cue magnitude vs distance, {} (cf. seed 000 Fig. 4b)",
        policies.join(", ")
    );
    draw_both!(dir, "zone_function", &title, (1000, 520), |root| {
        draw_zone(root, &title, trials)
    })
}

// ---------------------------------------------------------------------------------------------
// Top view of the hand paths (Fig. 5).

fn draw_paths<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    trials: &[&TrialData],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let first = trials[0];
    // The view: every path and candidate, with a margin, equal scales.
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for t in trials {
        let end = t.grasp().map_or(f64::INFINITY, |g| g.0);
        for r in t.ticks.iter().filter(|r| r.t_secs <= end) {
            xs.push(r.tcp_position_m[0]);
            ys.push(r.tcp_position_m[1]);
        }
    }
    for c in &first.pool {
        xs.push(c.position_m[0]);
        ys.push(c.position_m[1]);
    }
    for s in first
        .scene_top
        .iter()
        .filter(|s| s.kind != ShapeKind::Table)
    {
        for tri in &s.triangles_xy_m {
            for p in tri {
                xs.push(p[0]);
                ys.push(p[1]);
            }
        }
    }
    let (x0, x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(*v), a.1.max(*v))
    });
    let (y0, y1) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(*v), a.1.max(*v))
    });
    // Equal scales: the spans follow the plot area's aspect ratio.
    let (w, h) = root.dim_in_pixel();
    let (plot_w, plot_h) = (w as f64 - 55.0 - 24.0, h as f64 - 42.0 - 24.0 - 30.0);
    let aspect = plot_w / plot_h;
    let span_y = ((y1 - y0) * 1.12).max((x1 - x0) * 1.12 / aspect).max(0.05);
    let span_x = span_y * aspect;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (xr, yr) = (
        (cx - span_x / 2.0)..(cx + span_x / 2.0),
        (cy - span_y / 2.0)..(cy + span_y / 2.0),
    );
    let mut chart = ChartBuilder::on(root)
        .caption(title, font(18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(55)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x| tick_label(*x))
        .y_label_formatter(&|y| tick_label(*y))
        .x_desc("x, robot base (m)")
        .y_desc("y, robot base (m)")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for s in &first.scene_top {
        let color = match s.kind {
            ShapeKind::Table => continue,
            ShapeKind::Obstacle => RGBColor(90, 90, 90),
            ShapeKind::Object => RGBColor(205, 170, 110),
        };
        chart.draw_series(s.triangles_xy_m.iter().map(|t| {
            Polygon::new(
                t.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                color.mix(0.6).filled(),
            )
        }))?;
    }
    for class in [
        GraspCandidate::CLASS_DESIRED,
        GraspCandidate::CLASS_UNDESIRED,
        GraspCandidate::CLASS_UNKNOWN,
    ] {
        let c = class_color(class);
        let pts: Vec<_> = first.pool.iter().filter(|p| p.class == class).collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(
                pts.iter().map(|p| {
                    TriangleMarker::new((p.position_m[0], p.position_m[1]), 5, c.filled())
                }),
            )?
            .label(format!("candidate, {}", class_label(class)))
            .legend(move |(x, y)| TriangleMarker::new((x + 8, y), 5, c.filled()));
    }
    let mut legend_done: Vec<String> = Vec::new();
    for t in trials {
        let end = t.grasp().map_or(f64::INFINITY, |g| g.0);
        let c = policy_color(&t.policy);
        let series = chart.draw_series(LineSeries::new(
            t.ticks
                .iter()
                .filter(|r| r.t_secs <= end)
                .step_by(5)
                .map(|r| (r.tcp_position_m[0], r.tcp_position_m[1])),
            c.mix(0.8).stroke_width(2),
        ))?;
        if !legend_done.contains(&t.policy) {
            legend_done.push(t.policy.clone());
            series
                .label(format!("hand path, {}", t.policy))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        if let Some(r) = t.ticks.iter().rfind(|r| r.t_secs <= end) {
            chart.draw_series(std::iter::once(Circle::new(
                (r.tcp_position_m[0], r.tcp_position_m[1]),
                4,
                c.filled(),
            )))?;
        }
    }
    if let Some(r) = first.ticks.first() {
        chart
            .draw_series(std::iter::once(Cross::new(
                (r.tcp_position_m[0], r.tcp_position_m[1]),
                7,
                BLACK.stroke_width(2),
            )))?
            .label("start")
            .legend(|(x, y)| Cross::new((x + 8, y), 5, BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(font(12))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// Top view of the hand paths of a task's trials, with the scene and the pool by class.
pub fn hand_paths(dir: &Path, task: &str, trials: &[&TrialData]) -> Result<Figure, AnalyzeError> {
    if trials.is_empty() {
        return Err(AnalyzeError::Missing(format!(
            "no trials of {task} to draw"
        )));
    }
    let title = format!("Hand paths, top view, {task} (cf. seed 000 Fig. 5)");
    draw_both!(
        dir,
        &format!("hand_paths_{task}"),
        &title,
        (1100, 760),
        |root| { draw_paths(root, &title, trials) }
    )
}

// ---------------------------------------------------------------------------------------------
// H per candidate; R against H.

fn draw_pool<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    trial: &TrialData,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = root.titled(title, font(20))?;
    let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    let mut pool: Vec<_> = trial.pool.iter().collect();
    pool.sort_by(|a, b| a.cost_h.total_cmp(&b.cost_h).then(a.index.cmp(&b.index)));
    let h_max = pool
        .iter()
        .map(|c| c.cost_h)
        .filter(|h| h.is_finite())
        .fold(1e-6f64, f64::max)
        * 1.08;
    let n = pool.len().max(1);
    let mut chart = ChartBuilder::on(&left)
        .caption("post-grasp cost H per candidate (sorted)", font(16))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5f64..(n as f64 + 0.5), 0.0..h_max)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .disable_x_mesh()
        .x_label_formatter(&|x| rank_label(*x))
        .x_desc("candidate, by rank of H (1 = lowest H)")
        .y_desc("H, seed 000 eqs. (1)–(2)")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for class in [
        GraspCandidate::CLASS_DESIRED,
        GraspCandidate::CLASS_UNDESIRED,
        GraspCandidate::CLASS_UNKNOWN,
    ] {
        let c = class_color(class);
        let bars: Vec<_> = pool
            .iter()
            .enumerate()
            .filter(|(_, p)| p.class == class)
            .map(|(i, p)| ((i + 1) as f64, p.cost_h))
            .collect();
        if bars.is_empty() {
            continue;
        }
        chart
            .draw_series(bars.iter().map(|(x, h)| {
                Rectangle::new([(x - 0.4, 0.0), (x + 0.4, h.min(h_max))], c.filled())
            }))?
            .label(class_label(class))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
    }
    if let Some(m) = trial.median_h {
        chart
            .draw_series(LineSeries::new(
                [(0.5, m), (n as f64 + 0.5, m)],
                BLACK.stroke_width(2),
            ))?
            .label(format!("median H = {m:.3}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(font(12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;

    let r_hi = pool
        .iter()
        .map(|c| c.score_r)
        .filter(|r| r.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let r_lo = pool
        .iter()
        .map(|c| c.score_r)
        .filter(|r| r.is_finite())
        .fold(f64::INFINITY, f64::min);
    let (r_min, r_max) = range_with_margin(r_lo, r_hi, 0.15);
    let h_lo = pool
        .iter()
        .map(|c| c.cost_h)
        .filter(|h| h.is_finite())
        .fold(f64::INFINITY, f64::min);
    let h_min = range_with_margin(h_lo, h_max, 0.05).0.max(0.0);
    let mut chart = ChartBuilder::on(&right)
        .caption("LoCoMo score R against H", font(16))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(h_min..h_max, r_min..r_max)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_desc("H")
        .y_desc("LoCoMo score R (seed 001 eq. (11))")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for class in [
        GraspCandidate::CLASS_DESIRED,
        GraspCandidate::CLASS_UNDESIRED,
        GraspCandidate::CLASS_UNKNOWN,
    ] {
        let c = class_color(class);
        let pts: Vec<_> = pool.iter().filter(|p| p.class == class).collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new((p.cost_h.min(h_max), p.score_r), 4, c.filled())),
            )?
            .label(class_label(class))
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
        let collide: Vec<_> = pts.iter().filter(|p| p.collides).collect();
        if !collide.is_empty() {
            chart.draw_series(collide.iter().map(|p| {
                Circle::new((p.cost_h.min(h_max), p.score_r), 7, BLACK.stroke_width(1))
            }))?;
        }
    }
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
        .label("ring: post-grasp motion collides")
        .legend(|(x, y)| Circle::new((x + 8, y), 6, BLACK.stroke_width(1)));
    chart
        .configure_series_labels()
        .label_font(font(12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// `H` per candidate and `R` against `H`, for one scenario's pool.
pub fn pool_costs(dir: &Path, trial: &TrialData) -> Result<Figure, AnalyzeError> {
    if trial.pool.is_empty() {
        return Err(AnalyzeError::Missing(format!(
            "{}: no grasp ranking to draw",
            trial.path.display()
        )));
    }
    let title = format!(
        "Teleop pool of {}: cost and score per candidate",
        trial.scenario
    );
    draw_both!(
        dir,
        &format!("pool_{}", trial.scenario),
        &title,
        (1200, 540),
        |root| { draw_pool(root, &title, trial) }
    )
}

#[cfg(test)]
mod tests {
    use super::{rank_label, tick_label};

    fn check(x: f64, expect: &str) {
        assert_eq!(rank_label(x), expect, "rank_label({x})");
    }

    #[test]
    fn rank_axis_labels_are_whole_ranks() {
        // The k-th candidate stands at x = k; plotters' f64 key points of 0.5..60.5 are
        // 10, 20, ... and of short ranges halves, which get no label.
        check(1.0, "1");
        check(10.0, "10");
        check(60.0, "60");
        check(2.5, "");
        check(0.5, "");
        check(0.0, "");
        check(-1.0, "");
        check(9.999_999_999_99, "10");
    }

    #[test]
    fn parameter_ticks_have_no_negative_zero() {
        // -0.4 + 0.05 * 8, as a tick walk from the range's start reaches it.
        let walked = (0..8).fold(-0.4f64, |x, _| x + 0.05);
        assert!(walked != 0.0 && walked.abs() < 1e-12);
        for (x, expect) in [
            (walked, "0.0"),
            (-0.0, "0.0"),
            (-0.35, "-0.35"),
            (2.0, "2.0"),
            (0.125, "0.125"),
            (0.1 + 0.2, "0.3"),
            (300.0, "300.0"),
        ] {
            assert_eq!(tick_label(x), expect, "tick_label({x})");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A sweep: each claim's effect against one swept parameter.

/// One claim's effect along a swept parameter: `(value, estimate, 95 % interval)`, sorted by
/// value.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectSeries {
    pub claim_id: String,
    pub title: String,
    pub points: Vec<(f64, f64, Option<(f64, f64)>)>,
    pub claimed: ClaimedSize,
}

/// A continuous axis's tick: at most six decimals, trailing zeros dropped but one kept, and a
/// tick that is zero up to rounding written `0.0` (plotters' own labels wrote `-0.0` for a
/// tick reached by summing negative steps).
fn tick_label(x: f64) -> String {
    let x = if x.abs() < 1e-9 { 0.0 } else { x };
    let text = format!("{x:.6}");
    let trimmed = text.trim_end_matches('0');
    if trimmed.ends_with('.') {
        format!("{trimmed}0")
    } else {
        trimmed.to_owned()
    }
}

/// The lowest effect a sweep figure's band is drawn to, as a fraction (-100 %).
const BAND_FLOOR: f64 = -1.0;

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    key: &str,
    series: &[&EffectSeries],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = root.titled(title, font(22))?;
    let cols = series.len().clamp(1, 3);
    let rows = series.len().div_ceil(cols).max(1);
    let panels = root.split_evenly((rows, cols));
    for (s, area) in series.iter().zip(panels.iter()) {
        let xs: Vec<f64> = s.points.iter().map(|p| p.0).collect();
        let (x0, x1) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (x0, x1) = if x1 > x0 {
            range_with_margin(x0, x1, 0.05)
        } else {
            (x0 - 0.5, x0 + 0.5)
        };
        let (nb_lo, nb_hi) = s.claimed.neighbourhood();
        let mut lo = 0.0f64.min(nb_lo);
        let mut hi = 0.0f64.max(if nb_hi.is_finite() { nb_hi } else { 0.1 });
        // An effect is a reduction, at most 100 %, unbounded below: a 2-seed interval can reach
        // -800 % and squash the estimates into a line. The axis shows down to -100 % (further
        // only for an estimate below it); the band is clipped there.
        for (_, e, ci) in &s.points {
            let (a, b) = ci.unwrap_or((*e, *e));
            lo = lo.min(a.max(BAND_FLOOR)).min(*e);
            hi = hi.max(b).max(*e);
        }
        let (lo, hi) = range_with_margin(100.0 * lo, 100.0 * hi, 0.08);
        let mut chart = ChartBuilder::on(area)
            .caption(s.claim_id.replace('_', " "), font(16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, lo..hi)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_label_formatter(&|x| tick_label(*x))
            .y_label_formatter(&|y| tick_label(*y))
            .x_desc(key)
            .y_desc("effect (% reduction)")
            .label_style(font(12))
            .axis_desc_style(font(13))
            .draw()?;
        // The claimed neighbourhood, shaded; the claimed value as a line; no effect dashed.
        let nb_top = if nb_hi.is_finite() { 100.0 * nb_hi } else { hi };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, (100.0 * nb_lo).max(lo)), (x1, nb_top.min(hi))],
                RGBColor(205, 235, 205).mix(0.6).filled(),
            )))?
            .label(format!("claimed: {}", s.claimed.text()))
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 14, y + 5)],
                    RGBColor(205, 235, 205).filled(),
                )
            });
        if let Some(v) = s.claimed.value() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x0, 100.0 * v), (x1, 100.0 * v)],
                RGBColor(27, 120, 55).stroke_width(2),
            )))?;
        }
        chart.draw_series(DashedLineSeries::new(
            vec![(x0, 0.0), (x1, 0.0)],
            6,
            4,
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
        // The 95 % band, then the estimates.
        let band: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .filter_map(|(x, _, ci)| {
                ci.map(|(a, b)| (*x, (100.0 * a).clamp(lo, hi), (100.0 * b).clamp(lo, hi)))
            })
            .collect();
        if band.len() >= 2 {
            let mut poly: Vec<(f64, f64)> = band.iter().map(|b| (b.0, b.2)).collect();
            poly.extend(band.iter().rev().map(|b| (b.0, b.1)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    RGBColor(31, 119, 180).mix(0.22).filled(),
                )))?
                .label("95 % interval (clipped at -100 %)")
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 5), (x + 14, y + 5)],
                        RGBColor(31, 119, 180).mix(0.22).filled(),
                    )
                });
        }
        for (x, e, ci) in &s.points {
            if let Some((a, b)) = ci {
                chart.draw_series(std::iter::once(ErrorBar::new_vertical(
                    *x,
                    100.0 * a,
                    100.0 * e,
                    100.0 * b,
                    RGBColor(31, 119, 180).stroke_width(1),
                    8,
                )))?;
            }
        }
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.0, 100.0 * p.1)),
                blue.stroke_width(2),
            ))?
            .label("simulated effect")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], blue.stroke_width(2))
            });
        chart.draw_series(
            s.points
                .iter()
                .map(|p| Circle::new((p.0, 100.0 * p.1), 4, blue.filled())),
        )?;
        chart
            .configure_series_labels()
            .label_font(font(11))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerLeft)
            .draw()?;
    }
    Ok(())
}

/// Each claim's effect (a reduction, %) against the swept parameter `key`: the estimate at
/// each point, its 95 % band, the claimed size's neighbourhood shaded and the claimed value as
/// a line. File stem `sweep_<key>`.
pub fn sweep_parameter(
    dir: &Path,
    key: &str,
    series: &[EffectSeries],
) -> Result<Figure, AnalyzeError> {
    let shown: Vec<&EffectSeries> = series.iter().filter(|s| !s.points.is_empty()).collect();
    let stem = format!(
        "sweep_{}",
        key.replace(|c: char| !c.is_ascii_alphanumeric() && c != '_', "_")
    );
    let title = format!("Effects against {key}");
    let cols = shown.len().clamp(1, 3) as u32;
    let rows = shown.len().div_ceil(3).max(1) as u32;
    draw_both!(
        dir,
        stem,
        title,
        ((460 * cols).max(620), 40 + 380 * rows),
        |root| { draw_sweep(root, &title, key, &shown) }
    )
}
