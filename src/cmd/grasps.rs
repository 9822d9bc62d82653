//! `graspcue grasps`: the grasp plan of a scenario, listed and optionally logged.

use anyhow::Result;
use graspcue_log::grasp_log::write_grasp_log;
use graspcue_record::grasps::{log_input, plan_grasps, report};
use graspcue_scenario::Scenario;
use std::path::Path;

pub(crate) fn run(
    scenario_path: &Path,
    json: bool,
    top: Option<usize>,
    out: Option<&Path>,
    seed: Option<u64>,
) -> Result<()> {
    let scenario = Scenario::load(scenario_path)?;
    let seed = seed.unwrap_or(scenario.seed);
    // Wall-clock time of the generation, reported to the user; the pipeline itself has no clock.
    let started = std::time::Instant::now();
    let plan = plan_grasps(&scenario, seed)?;
    let generation_secs = started.elapsed().as_secs_f64();
    let report = report(&plan, &scenario, generation_secs);
    if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json(top))?);
    } else {
        print!("{}", report.to_text(top));
    }
    if let Some(path) = out {
        let input = log_input(&plan, &scenario, scenario_path, seed, generation_secs)?;
        write_grasp_log(path, &input)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
