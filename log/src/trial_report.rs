//! The report of `graspcue record` (stable JSON, text).

use serde_json::{json, Value};

/// The chosen grasp of a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspSummary {
    /// Pool index; `None` for the scenario's intuitive grasp outside the pool.
    pub rank: Option<usize>,
    pub object: String,
    /// `desired`, `undesired` or `unknown`.
    pub class: String,
    /// The candidate's offline `H` (infinite when its path is not clean).
    pub cost_h: f64,
    /// `H` of the grasp the hand actually made.
    pub actual_cost_h: f64,
}

/// The first contact of the post-grasp motion.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionSummary {
    pub link: String,
    pub obstacle: String,
    pub time_secs: f64,
}

/// One trial's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialReport {
    pub scenario: String,
    pub policy: String,
    pub master: String,
    pub seed: u64,
    /// `success`, `collision`, `ik_failure`, `timeout` (or `interrupted`).
    pub outcome: String,
    pub time_to_grasp_secs: Option<f64>,
    pub sim_secs: f64,
    pub grasp: Option<GraspSummary>,
    pub collision: Option<CollisionSummary>,
    pub retargets: u32,
    pub hand_path_m: f64,
    pub log: String,
}

fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else if x.is_nan() {
        Value::Null
    } else {
        json!(if x > 0.0 { "inf" } else { "-inf" })
    }
}

impl TrialReport {
    /// Stable JSON (field names in the README).
    pub fn to_json(&self) -> Value {
        json!({
            "scenario": self.scenario,
            "policy": self.policy,
            "master": self.master,
            "seed": self.seed,
            "outcome": self.outcome,
            "time_to_grasp_secs": self.time_to_grasp_secs,
            "sim_secs": self.sim_secs,
            "grasp": self.grasp.as_ref().map(|g| json!({
                "rank": g.rank,
                "object": g.object,
                "class": g.class,
                "H": num(g.cost_h),
                "actual_H": num(g.actual_cost_h),
            })),
            "collision": self.collision.as_ref().map(|c| json!({
                "link": c.link,
                "obstacle": c.obstacle,
                "time_secs": c.time_secs,
            })),
            "retargets": self.retargets,
            "hand_path_m": self.hand_path_m,
            "log": self.log,
        })
    }

    /// Human-readable lines.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "{} {} ({} master, seed {}): {}\n",
            self.scenario, self.policy, self.master, self.seed, self.outcome
        );
        match self.time_to_grasp_secs {
            Some(t) => s += &format!("  time to grasp  {t:.3} s\n"),
            None => s += "  time to grasp  - (no grasp)\n",
        }
        if let Some(g) = &self.grasp {
            s += &format!(
                "  grasp          {} on {} ({}, H {:.4}; as made {:.4})\n",
                g.rank.map_or(
                    "the intuitive grasp (not in the pool)".to_string(),
                    |r| format!("candidate {r}")
                ),
                g.object,
                g.class,
                g.cost_h,
                g.actual_cost_h
            );
        }
        if let Some(c) = &self.collision {
            s += &format!(
                "  collision      {} with {} at {:.3} s\n",
                c.link, c.obstacle, c.time_secs
            );
        }
        s += &format!(
            "  re-targets     {}\n  hand path      {:.3} m\n  sim time       {:.3} s\n  log            {}\n",
            self.retargets, self.hand_path_m, self.sim_secs, self.log
        );
        s
    }
}
