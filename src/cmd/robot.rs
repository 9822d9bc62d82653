//! `graspcue robot`: the Panda's state at a joint configuration.

use crate::UsageError;
use anyhow::Result;
use graspcue::api;
use graspcue_model::panda::{JointVector, NQ};

fn parse_joints(flag: &str, text: &str) -> Result<JointVector, UsageError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != NQ {
        return Err(UsageError(format!(
            "--{flag}: expected {NQ} comma-separated numbers, got {}",
            parts.len()
        )));
    }
    let mut v = JointVector::zeros();
    for (i, p) in parts.iter().enumerate() {
        let x: f64 = p.parse().map_err(|_| {
            UsageError(format!("--{flag}: value {} ({p:?}) is not a number", i + 1))
        })?;
        if !x.is_finite() {
            return Err(UsageError(format!(
                "--{flag}: value {} ({p}) is not finite",
                i + 1
            )));
        }
        v[i] = x;
    }
    Ok(v)
}

pub(crate) fn run(q: &str, qd: Option<&str>, qdd: Option<&str>, json: bool) -> Result<()> {
    let q = parse_joints("q", q)?;
    let qd = qd
        .map(|s| parse_joints("qd", s))
        .transpose()?
        .unwrap_or_default();
    let qdd = qdd
        .map(|s| parse_joints("qdd", s))
        .transpose()?
        .unwrap_or_default();
    let out = api::robot(&q, &qd, &qdd);
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
    if json {
        println!("{}", out.state.to_json());
    } else {
        print!("{}", out.state.to_text());
    }
    Ok(())
}
