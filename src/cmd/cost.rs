//! `graspcue cost`: a grasp's post-grasp cost, reachability and ground truth.

use crate::UsageError;
use anyhow::Result;
use graspcue::api;
use graspcue_log::cost_report;
use nalgebra::Isometry3;
use std::path::Path;

/// `--grasp`: seven comma-separated finite numbers, then [`api::grasp_pose`].
fn parse_grasp(text: &str) -> Result<Isometry3<f64>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 7 {
        return Err(UsageError(format!(
            "--grasp: expected 7 comma-separated numbers x,y,z,qx,qy,qz,qw, got {}",
            parts.len()
        ))
        .into());
    }
    let mut v = [0.0; 7];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                UsageError(format!(
                    "--grasp: value {} ({p:?}) is not a finite number",
                    i + 1
                ))
            })?;
    }
    Ok(api::grasp_pose(&v)?)
}

pub(crate) fn run(
    scenario_path: &Path,
    grasp: &str,
    object: Option<&str>,
    opening: f64,
    json: bool,
) -> Result<()> {
    let com_from_grasp = parse_grasp(grasp)?;
    let report = api::cost(scenario_path, &com_from_grasp, object, opening)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", cost_report::cost_text(&report));
    }
    Ok(())
}
