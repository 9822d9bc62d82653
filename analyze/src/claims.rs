//! The seeds' claims (`SPEC.md`, "The seeds' claims a study must answer"), each evaluated on
//! the study: the simulated numbers, a verdict and the caveat.
//!
//! Verdicts: `reproduced` when the simulated effect has the claimed direction and its 95 %
//! interval excludes no effect (or, for shape claims, every criterion holds); `partly` when the
//! direction holds but the interval includes no effect, or only part of a compound claim holds;
//! `not reproduced` when the direction is wrong; `not testable` when the study lacks the trials.

use crate::tables::GroupRow;
use crate::trial_data::TrialData;
use graspcue_log::msgs::Cue;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::collections::BTreeMap;
use std::fmt;

/// A verdict on one claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Reproduced,
    Partly,
    NotReproduced,
    NotTestable,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Partly => "partly",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotTestable => "not testable",
        })
    }
}

/// One claim against the study.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// `seed 000` or `seed 001`.
    pub source: &'static str,
    pub claim: String,
    /// The simulated result, with its numbers.
    pub result: String,
    pub verdict: Verdict,
    pub caveat: String,
}

/// Per-trial times to grasp by (task, policy).
pub type Times = BTreeMap<(String, String), Vec<f64>>;

/// Times to grasp of the trials that grasped, by (task, policy).
pub fn times(trials: &[&TrialData]) -> Times {
    let mut m: Times = BTreeMap::new();
    for t in trials {
        if let Some((s, _)) = t.grasp() {
            m.entry((t.scenario.clone(), t.policy.clone()))
                .or_default()
                .push(s);
        }
    }
    m
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn var(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// Welch's 95 % interval of `mean(a) - mean(b)`.
pub fn welch_ci(a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (va, vb) = (var(a) / a.len() as f64, var(b) / b.len() as f64);
    let se2 = va + vb;
    let d = mean(a) - mean(b);
    if se2 <= 0.0 {
        return Some((d, d));
    }
    let df = se2 * se2 / (va * va / (a.len() as f64 - 1.0) + vb * vb / (b.len() as f64 - 1.0));
    let t = StudentsT::new(0.0, 1.0, df).ok()?.inverse_cdf(0.975);
    Some((d - t * se2.sqrt(), d + t * se2.sqrt()))
}

/// "`slower` is slower than `faster`": the verdict from Welch's interval of the difference.
fn faster_verdict(faster: &[f64], slower: &[f64]) -> (Verdict, String) {
    if faster.is_empty() || slower.is_empty() {
        return (Verdict::NotTestable, "no grasps to compare".into());
    }
    let (mf, ms) = (mean(faster), mean(slower));
    let ci = welch_ci(slower, faster);
    let ci_text = ci.map_or("interval needs ≥ 2 grasps each".into(), |(lo, hi)| {
        format!("difference {:.2} s, 95 % CI [{lo:.2}, {hi:.2}] s", ms - mf)
    });
    let v = if mf < ms {
        match ci {
            Some((lo, _)) if lo > 0.0 => Verdict::Reproduced,
            _ => Verdict::Partly,
        }
    } else {
        Verdict::NotReproduced
    };
    (v, ci_text)
}

fn group<'a>(groups: &'a [GroupRow], task: &str, policy: &str) -> Option<&'a GroupRow> {
    groups.iter().find(|g| g.task == task && g.policy == policy)
}

fn pooled(times: &Times, task: &str, policies: &[&str]) -> Vec<f64> {
    policies
        .iter()
        .filter_map(|p| times.get(&(task.to_string(), p.to_string())))
        .flatten()
        .copied()
        .collect()
}

fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

const HG1: [&str; 5] = ["P2", "P3", "P4", "P5", "P6"];

/// Evaluate every claim.
pub fn evaluate(groups: &[GroupRow], trials: &[&TrialData]) -> Vec<Claim> {
    let times = times(trials);
    let t = |task: &str, p: &str| {
        times
            .get(&(task.to_string(), p.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    let mut out = Vec::new();

    // 1. HG-2 vs no cues.
    for (task, claimed) in [("task1", 28.0), ("task2", 24.0)] {
        let (p1, p7) = (t(task, "P1"), t(task, "P7"));
        let claim = format!(
            "HG-2 (P7) shortens reach-to-grasp time against no cues (P1) by {claimed:.0} % in {}.",
            if task == "task1" { "Task I" } else { "Task II" }
        );
        if p1.is_empty() || p7.is_empty() {
            out.push(Claim {
                source: "seed 000",
                claim,
                result: "the study has no grasps of P1 or P7 in this task".into(),
                verdict: Verdict::NotTestable,
                caveat: String::new(),
            });
            continue;
        }
        let (m1, m7) = (mean(&p1), mean(&p7));
        let (verdict, ci) = faster_verdict(&p7, &p1);
        out.push(Claim {
            source: "seed 000",
            claim,
            result: format!(
                "P1 {m1:.2} s (n = {}), P7 {m7:.2} s (n = {}): {:+.0} % ({ci})",
                p1.len(),
                p7.len(),
                -100.0 * (m1 - m7) / m1
            ),
            verdict,
            caveat: "one simulated operator; times are of the trials that grasped".into(),
        });
    }

    // 2. Task II without cues: horizontal bar, collision.
    if let Some(g) = group(groups, "task2", "P1") {
        let p1: Vec<&&TrialData> = trials
            .iter()
            .filter(|t| t.scenario == "task2" && t.policy == "P1" && t.grasp().is_some())
            .collect();
        let horizontal = p1
            .iter()
            .filter(|t| {
                t.grasp_part
                    .as_deref()
                    .is_some_and(|p| p.contains("horizontal"))
            })
            .count();
        let share = horizontal as f64 / p1.len().max(1) as f64;
        let coll = g.collision_rate.unwrap_or(0.0);
        out.push(Claim {
            source: "seed 000",
            claim: "In Task II, without cues the operator grasps the horizontal bar, and the post-grasp motion collides.".into(),
            result: format!(
                "P1: {horizontal}/{} grasps on the horizontal bar, collision rate {} ({} of {} trials)",
                p1.len(),
                pct(coll),
                g.collisions,
                g.n
            ),
            verdict: if share > 0.5 && coll > 0.5 {
                Verdict::Reproduced
            } else if share > 0.5 || coll > 0.5 {
                Verdict::Partly
            } else {
                Verdict::NotReproduced
            },
            caveat: "the simulated operator reaches first for the scenario's intuitive grasp by construction".into(),
        });
    }

    // 3. Task II: P1 about 50 % faster than P2–P6.
    {
        let (p1, hg1) = (t("task2", "P1"), pooled(&times, "task2", &HG1));
        let (verdict, ci) = faster_verdict(&p1, &hg1);
        out.push(Claim {
            source: "seed 000",
            claim: "In Task II, P1 is nevertheless about 50 % faster than P2–P6.".into(),
            result: if p1.is_empty() || hg1.is_empty() {
                "no grasps to compare".into()
            } else {
                format!(
                    "P1 {:.2} s (n = {}), P2–P6 pooled {:.2} s (n = {}): P2–P6 take {:+.0} % ({ci})",
                    mean(&p1),
                    p1.len(),
                    mean(&hg1),
                    hg1.len(),
                    100.0 * (mean(&hg1) - mean(&p1)) / mean(&p1)
                )
            },
            verdict,
            caveat: "in the simulation P1's grasps collide afterwards; the time is reach-to-grasp only".into(),
        });
    }

    // 4. Task I: P1 slightly faster than P2–P6; P2 and P6 best among HG-1.
    {
        let (p1, hg1) = (t("task1", "P1"), pooled(&times, "task1", &HG1));
        let (verdict, ci) = faster_verdict(&p1, &hg1);
        out.push(Claim {
            source: "seed 000",
            claim: "Task I: P1 is slightly faster than P2–P6.".into(),
            result: if p1.is_empty() || hg1.is_empty() {
                "no grasps to compare".into()
            } else {
                format!(
                    "P1 {:.2} s (n = {}), P2–P6 pooled {:.2} s (n = {}) ({ci})",
                    mean(&p1),
                    p1.len(),
                    mean(&hg1),
                    hg1.len()
                )
            },
            verdict,
            caveat: String::new(),
        });
        out.push(best_of_hg1("task1", "Task I", &["P2", "P6"], groups));
    }

    // 5. Task II: P3 best among HG-1.
    out.push(best_of_hg1("task2", "Task II", &["P3"], groups));

    // 6. HG-1 update rate.
    {
        let rates: Vec<(String, f64)> = trials
            .iter()
            .filter(|t| HG1.contains(&t.policy.as_str()))
            .filter_map(|t| {
                let reach: Vec<f64> = t.reach_ticks().map(|(r, _)| r.t_secs).collect();
                let span = reach.last()? - reach.first()?;
                (span > 0.0 && t.cost_updates_in_reach > 0)
                    .then(|| (t.policy.clone(), t.cost_updates_in_reach as f64 / span))
            })
            .collect();
        let (verdict, result) = if rates.is_empty() {
            (
                Verdict::NotTestable,
                "no HG-1 trials in the study".to_string(),
            )
        } else {
            let lo = rates.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
            let hi = rates.iter().map(|r| r.1).fold(0.0f64, f64::max);
            (
                Verdict::NotReproduced,
                format!(
                    "our HG-1 recomputes H and its gradient every tick: {lo:.0}–{hi:.0} updates per second of reach in the {} HG-1 logs (seed: 5 Hz)",
                    rates.len()
                ),
            )
        };
        out.push(Claim {
            source: "seed 000",
            claim: "HG-1 updates at 5 Hz (0.2 s per update) in the seed's implementation; HG-2 exists to run faster.".into(),
            result,
            verdict,
            caveat: "an implementation limit, not a property of the method: the wall-clock cost per update is in `cargo bench` (record/benches/trial.rs)".into(),
        });
    }

    // 7. HG-2 torque shape.
    out.push(hg2_shape(trials));

    // 8. Seed 001: re-ranking selects close and well-scored grasps.
    out.push(rerank_claim(trials));

    // 9. Seed 001: guidance reduces effort and time against unassisted teleoperation.
    for task in tasks_of(groups) {
        let (p1, p8) = (t(&task, "P1"), t(&task, "P8"));
        let (g1, g8) = (group(groups, &task, "P1"), group(groups, &task, "P8"));
        let claim = format!(
            "Guidance and automatic orientation alignment (P8) reduce the operator's effort and task time against unassisted teleoperation (P1), {task}."
        );
        let (Some(g1), Some(g8)) = (g1, g8) else {
            out.push(Claim {
                source: "seed 001",
                claim,
                result: "the study has no P1 or P8 trials here".into(),
                verdict: Verdict::NotTestable,
                caveat: String::new(),
            });
            continue;
        };
        let (tv, ci) = faster_verdict(&p8, &p1);
        let path_less = match (g8.hand_path_mean_m, g1.hand_path_mean_m) {
            (Some(a), Some(b)) => a < b,
            _ => false,
        };
        let verdict = match (tv, path_less) {
            (Verdict::Reproduced, true) => Verdict::Reproduced,
            (Verdict::NotTestable, _) => Verdict::NotTestable,
            (Verdict::NotReproduced, false) => Verdict::NotReproduced,
            _ => Verdict::Partly,
        };
        out.push(Claim {
            source: "seed 001",
            claim,
            result: format!(
                "time to grasp P1 {} vs P8 {} ({ci}); hand path P1 {} vs P8 {}",
                g1.time_mean_secs.map_or("–".into(), |v| format!("{v:.2} s")),
                g8.time_mean_secs.map_or("–".into(), |v| format!("{v:.2} s")),
                g1.hand_path_mean_m.map_or("–".into(), |v| format!("{v:.3} m")),
                g8.hand_path_mean_m.map_or("–".into(), |v| format!("{v:.3} m")),
            ),
            verdict,
            caveat: "effort is measured as the hand's path length (the simulated operator has no muscles to tire)".into(),
        });
    }
    out
}

fn tasks_of(groups: &[GroupRow]) -> Vec<String> {
    let mut t: Vec<String> = groups.iter().map(|g| g.task.clone()).collect();
    t.sort();
    t.dedup();
    t
}

fn best_of_hg1(task: &str, label: &str, best: &[&str], groups: &[GroupRow]) -> Claim {
    let mut hg1: Vec<(&str, f64)> = groups
        .iter()
        .filter(|g| g.task == task && HG1.contains(&g.policy.as_str()))
        .filter_map(|g| Some((g.policy.as_str(), g.time_mean_secs?)))
        .collect();
    hg1.sort_by(|a, b| a.1.total_cmp(&b.1));
    let claim = format!(
        "{label}: among HG-1 policies, {} {} best.",
        best.join(" and "),
        if best.len() > 1 { "are" } else { "is" }
    );
    if hg1.len() < best.len() + 1 {
        return Claim {
            source: "seed 000",
            claim,
            result: "too few HG-1 policies with grasps".into(),
            verdict: Verdict::NotTestable,
            caveat: String::new(),
        };
    }
    let top: Vec<&str> = hg1.iter().take(best.len()).map(|p| p.0).collect();
    let hits = best.iter().filter(|b| top.contains(b)).count();
    Claim {
        source: "seed 000",
        claim,
        result: format!(
            "fastest first: {}",
            hg1.iter()
                .map(|(p, m)| format!("{p} {m:.2} s"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        verdict: if hits == best.len() {
            Verdict::Reproduced
        } else if hits > 0 {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        },
        caveat: "ranks by mean time to grasp over few seeds; neighbouring ranks are within one standard deviation".into(),
    }
}

/// HG-2's informative torques: zero outside the zones, smooth in the transition zone, toward
/// zero at the desired grasp.
fn hg2_shape(trials: &[&TrialData]) -> Claim {
    let claim = "With HG-2, informative torques are zero outside the zones, rise smoothly in the transition zone and converge to zero as the hand reaches the desired grasp (Fig. 7a/7c).".to_string();
    let p7: Vec<&&TrialData> = trials.iter().filter(|t| t.policy == "P7").collect();
    if p7.is_empty() {
        return Claim {
            source: "seed 000",
            claim,
            result: "no P7 trials".into(),
            verdict: Verdict::NotTestable,
            caveat: String::new(),
        };
    }
    let norm = |tau: &[f64; 7]| tau.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut outside_max = 0.0f64;
    let mut peak = 0.0f64;
    let mut jump_max = 0.0f64;
    let mut final_ratios = Vec::new();
    for t in &p7 {
        let rows: Vec<(u8, f64)> = t
            .reach_ticks()
            .map(|(_, c)| (c.zone, norm(&c.informative_torques_nm)))
            .collect();
        let trial_peak = rows.iter().map(|r| r.1).fold(0.0f64, f64::max);
        peak = peak.max(trial_peak);
        for w in rows.windows(2) {
            if w[0].0 == Cue::ZONE_OUTSIDE {
                outside_max = outside_max.max(w[0].1);
            }
            if w[0].0 == Cue::ZONE_TRANSITION && w[1].0 == Cue::ZONE_TRANSITION {
                jump_max = jump_max.max((w[1].1 - w[0].1).abs());
            }
        }
        if t.grasp_class() == Some(graspcue_log::msgs::GraspCandidate::CLASS_DESIRED)
            && trial_peak > 0.0
        {
            if let Some(last) = rows.last() {
                final_ratios.push(last.1 / trial_peak);
            }
        }
    }
    let final_ratio = if final_ratios.is_empty() {
        None
    } else {
        Some(mean(&final_ratios))
    };
    let ok_outside = outside_max <= 1e-9 + 0.01 * peak;
    let ok_smooth = jump_max <= 0.05 * peak;
    let ok_final = final_ratio.is_some_and(|r| r <= 0.2);
    let holds = [ok_outside, ok_smooth, ok_final]
        .iter()
        .filter(|b| **b)
        .count();
    Claim {
        source: "seed 000",
        claim,
        result: format!(
            "over {} P7 trials: peak |τ| {peak:.3} N·m; largest |τ| outside the zones {outside_max:.2e} N·m; largest change per tick in the transition zone {jump_max:.2e} N·m ({:.1} % of the peak); |τ| at the grasp {} of the trial's peak (mean over {} desired grasps)",
            p7.len(),
            100.0 * jump_max / peak.max(1e-12),
            final_ratio.map_or("–".into(), pct),
            final_ratios.len()
        ),
        verdict: match holds {
            3 => Verdict::Reproduced,
            0 => Verdict::NotReproduced,
            _ => Verdict::Partly,
        },
        caveat: "criteria: outside ≤ 1 % of the peak, per-tick change ≤ 5 % of the peak, at the grasp ≤ 20 % of the peak".into(),
    }
}

/// P8's chosen grasps: how their score and their distance from the start hand pose rank in
/// the pool.
fn rerank_claim(trials: &[&TrialData]) -> Claim {
    let claim =
        "Re-ranking (eq. (13)) selects grasps that are both close to the gripper and well scored."
            .to_string();
    let mut r_pct = Vec::new();
    let mut d_pct = Vec::new();
    for t in trials.iter().filter(|t| t.policy == "P8") {
        let (Some((_, i)), Some(start)) = (t.grasp(), t.ticks.first()) else {
            continue;
        };
        let Some(chosen) = t.pool.iter().find(|c| c.index == i) else {
            continue;
        };
        let dist = |p: &[f64; 3]| {
            ((p[0] - start.tcp_position_m[0]).powi(2)
                + (p[1] - start.tcp_position_m[1]).powi(2)
                + (p[2] - start.tcp_position_m[2]).powi(2))
            .sqrt()
        };
        let n = t.pool.len() as f64;
        r_pct.push(t.pool.iter().filter(|c| c.score_r < chosen.score_r).count() as f64 / n);
        let dc = dist(&chosen.position_m);
        d_pct.push(t.pool.iter().filter(|c| dist(&c.position_m) > dc).count() as f64 / n);
    }
    if r_pct.is_empty() {
        return Claim {
            source: "seed 001",
            claim,
            result: "no P8 trial grasped a pool candidate".into(),
            verdict: Verdict::NotTestable,
            caveat: String::new(),
        };
    }
    let (mr, md) = (mean(&r_pct), mean(&d_pct));
    Claim {
        source: "seed 001",
        claim,
        result: format!(
            "over {} P8 grasps: the chosen grasp scores above {} of the pool (mean) and is closer to the start hand pose than {} of it",
            r_pct.len(),
            pct(mr),
            pct(md)
        ),
        verdict: if mr > 0.5 && md > 0.5 {
            Verdict::Reproduced
        } else if mr > 0.5 || md > 0.5 {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        },
        caveat: "ranks within the teleop pool (already LoCoMo's top candidates); re-ranking runs against the current hand pose each cycle, the distance here is from the start".into(),
    }
}
