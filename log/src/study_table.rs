//! The per-trial summary table of a study, `trials.csv` (RFC 4180: a header row, fields with a
//! comma, quote or line break quoted, quotes doubled; numbers in full precision; empty fields
//! for what a trial does not have).

use crate::trial_report::TrialReport;
use std::fmt::Write as _;

/// The columns, in order.
pub const COLUMNS: [&str; 18] = [
    "task",
    "policy",
    "master",
    "seed",
    "outcome",
    "time_to_grasp_secs",
    "grasp_rank",
    "grasp_object",
    "grasp_class",
    "grasp_H",
    "grasp_actual_H",
    "collision_link",
    "collision_obstacle",
    "collision_time_secs",
    "retargets",
    "hand_path_m",
    "sim_secs",
    "log",
];

fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else if x.is_nan() {
        String::new()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

/// The table of `reports`, in the order given.
pub fn trials_csv(reports: &[TrialReport]) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for r in reports {
        let g = r.grasp.as_ref();
        let c = r.collision.as_ref();
        let row = [
            field(&r.scenario),
            field(&r.policy),
            field(&r.master),
            r.seed.to_string(),
            field(&r.outcome),
            r.time_to_grasp_secs.map(num).unwrap_or_default(),
            g.and_then(|g| g.rank)
                .map(|x| x.to_string())
                .unwrap_or_default(),
            g.map(|g| field(&g.object)).unwrap_or_default(),
            g.map(|g| field(&g.class)).unwrap_or_default(),
            g.map(|g| num(g.cost_h)).unwrap_or_default(),
            g.map(|g| num(g.actual_cost_h)).unwrap_or_default(),
            c.map(|c| field(&c.link)).unwrap_or_default(),
            c.map(|c| field(&c.obstacle)).unwrap_or_default(),
            c.map(|c| num(c.time_secs)).unwrap_or_default(),
            r.retargets.to_string(),
            num(r.hand_path_m),
            num(r.sim_secs),
            field(&r.log),
        ];
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial_report::{CollisionSummary, GraspSummary};

    #[test]
    fn rows_have_every_column_and_quote_what_needs_it() {
        let r = TrialReport {
            scenario: "task2".into(),
            policy: "P1".into(),
            master: "panda".into(),
            seed: 3,
            outcome: "collision".into(),
            time_to_grasp_secs: Some(6.5),
            sim_secs: 9.0,
            grasp: Some(GraspSummary {
                rank: None,
                object: "h".into(),
                class: "undesired".into(),
                cost_h: f64::INFINITY,
                actual_cost_h: 140.25,
            }),
            collision: Some(CollisionSummary {
                link: "panda_hand/palm".into(),
                obstacle: "wall, east".into(),
                time_secs: 8.75,
            }),
            retargets: 0,
            hand_path_m: 0.8,
            log: "out/a.mcap".into(),
        };
        let csv = trials_csv(&[r]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], COLUMNS.join(","));
        assert_eq!(
            lines[1],
            "task2,P1,panda,3,collision,6.5,,h,undesired,inf,140.25,panda_hand/palm,\"wall, east\",8.75,0,0.8,9,out/a.mcap"
        );
    }
}
