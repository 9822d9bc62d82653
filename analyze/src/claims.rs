//! The seeds' claims (`SPEC.md`, "The seeds' claims a study must answer"), each evaluated on
//! the study: the simulated effect beside the claimed one, a verdict and the caveat.
//!
//! The rules ([`VERDICT_RULES`] is their text in the report):
//! - **Time to grasp counts every trial.** A trial that did not grasp (timeout, IK failure, a
//!   collision on the way) grasps no sooner than the timeout `τ`: its time is censored at `τ`.
//!   With every censoring at `τ`, the Kaplan–Meier estimate of the time to grasp is the
//!   empirical distribution of `min(T, τ)`, and its restricted mean to `τ` (the area under the
//!   survival curve) is the mean of `min(T, τ)`: the time measure of every timing claim
//!   ([`restricted_times`]). The Kaplan–Meier median is reported beside it (`> τ` when half the
//!   trials did not grasp).
//! - **Effects are sizes.** A timing claim "A is x % faster than B" is the reduction
//!   `1 − RMST_A / RMST_B`, with a 95 % interval from the delta method on the log of the ratio
//!   (Welch–Satterthwaite degrees of freedom; [`reduction`]), beside the claimed size. A claimed
//!   "about x %" is matched by the neighbourhood `x ± 50 %` of `x` ([`NEIGHBOURHOOD`]); "slightly"
//!   is a reduction above 0 and at most 10 %; a claim of direction only (seed 001) by any
//!   reduction above 0.
//! - **Verdicts of effect claims** ([`Effect::verdict`]): `reproduced` when the interval excludes
//!   no effect in the claimed direction and the estimate is within the claimed neighbourhood;
//!   `partly` when the estimate has the claimed direction but the interval includes no effect or
//!   the size is outside the neighbourhood; `not reproduced` when the estimate has the wrong
//!   direction (or none); `not testable` when a group has no trials.
//! - **Rankings are tested.** "Among HG-1, P2 and P6 are best" is judged by Friedman's test over
//!   the five HG-1 policies, blocked by seed (censored times, ties given mean ranks, the
//!   tie-corrected statistic against χ² with 4 degrees of freedom; [`friedman`]): `not
//!   distinguishable` when p ≥ 0.05, else the claimed policies against the mean ranks.
//! - **HG-2's shape over the whole reach:** no one-tick change of |τ_inf| above 5 % of the
//!   trial's peak anywhere, |τ_inf| ≤ 1 % of the peak outside the zones, ≤ 20 % of the peak at a
//!   desired grasp; `reproduced` when all hold, `not reproduced` when one fails.
//! - **Re-ranking from the current hand pose:** each time P8's target changes, the new target's
//!   score `R` and its distance from the hand *at that tick* are ranked among the carried
//!   object's candidates.
//! - **By construction:** a result that follows from how the scenario or the model is built
//!   (Task II's P1 reaches for the scenario's intuitive grasp, on the horizontal bar; HG-1 runs
//!   at the seed's update period because that is its default) is marked so.

use crate::tables::GroupRow;
use crate::trial_data::TrialData;
use graspcue_log::msgs::Cue;
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};
use std::collections::BTreeMap;
use std::fmt;

/// The verdict rules, as the report states them.
pub const VERDICT_RULES: &str = "Time to grasp counts every trial: a trial that did not grasp \
(timeout, IK failure, collision on the way) is censored at the timeout τ, and the time measure is \
the restricted mean to τ (the area under the Kaplan–Meier curve, here the mean of min(T, τ)); the \
Kaplan–Meier median is given beside it. A timing claim's effect is the reduction 1 − RMST_A / \
RMST_B with a 95 % interval (delta method on the log ratio, Welch–Satterthwaite df), beside the \
claimed size: \"about x %\" is matched by x ± 50 % of x, \"slightly\" by a reduction in (0, 10 %], \
a claim of direction only by any reduction above 0. Reproduced: the interval excludes no effect \
in the claimed direction and the estimate is within the claimed size. Partly: the direction \
holds but the interval includes no effect or the size is off. Not reproduced: the direction is \
wrong. HG-1 rankings are judged by Friedman's test over the five HG-1 policies blocked by seed \
(not distinguishable when p ≥ 0.05). HG-2's shape is judged over the whole reach: no one-tick \
change of |τ_inf| above 5 % of the trial's peak, ≤ 1 % of the peak outside the zones, ≤ 20 % at \
a desired grasp (reproduced only when all hold). Re-ranking is checked from the hand pose at each \
change of P8's target. \"By construction\" marks a result that follows from how the scenario or \
the model is built.";

/// A verdict on one claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    Reproduced,
    Partly,
    NotReproduced,
    /// A ranking whose test does not separate the policies.
    NotDistinguishable,
    NotTestable,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Partly => "partly",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotDistinguishable => "not distinguishable",
            Verdict::NotTestable => "not testable",
        }
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The relative width of the neighbourhood of a claimed "about x": `x (1 ± 0.5)`.
pub const NEIGHBOURHOOD: f64 = 0.5;

/// What a claim says about the size of its effect (a reduction, as a fraction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClaimedSize {
    /// "about x": matched by `x (1 ± NEIGHBOURHOOD)`.
    About(f64),
    /// A range of sizes ("slightly": `(0, 0.1]`; direction only: `(0, ∞)`).
    Between(f64, f64),
}

impl ClaimedSize {
    /// The sizes that match the claim, `[lo, hi]` (an open lower end at 0 for `Between(0, _)`).
    pub fn neighbourhood(self) -> (f64, f64) {
        match self {
            ClaimedSize::About(x) => (x * (1.0 - NEIGHBOURHOOD), x * (1.0 + NEIGHBOURHOOD)),
            ClaimedSize::Between(lo, hi) => (lo, hi),
        }
    }

    /// The claimed value for a figure's line (`None` for a range).
    pub fn value(self) -> Option<f64> {
        match self {
            ClaimedSize::About(x) => Some(x),
            ClaimedSize::Between(..) => None,
        }
    }

    pub fn contains(self, x: f64) -> bool {
        let (lo, hi) = self.neighbourhood();
        match self {
            ClaimedSize::Between(lo0, _) if lo0 == 0.0 => x > 0.0 && x <= hi,
            _ => x >= lo && x <= hi,
        }
    }

    pub fn text(self) -> String {
        match self {
            ClaimedSize::About(x) => format!(
                "about {:.0} % (matched by {:.0}–{:.0} %)",
                100.0 * x,
                100.0 * x * (1.0 - NEIGHBOURHOOD),
                100.0 * x * (1.0 + NEIGHBOURHOOD)
            ),
            ClaimedSize::Between(lo, hi) if hi.is_infinite() => {
                format!("a reduction above {:.0} %", 100.0 * lo)
            }
            ClaimedSize::Between(lo, hi) => {
                format!("a reduction in ({:.0} %, {:.0} %]", 100.0 * lo, 100.0 * hi)
            }
        }
    }
}

/// A claim's simulated effect: a reduction (positive in the claimed direction).
#[derive(Clone, Debug, PartialEq)]
pub struct Effect {
    /// What is measured.
    pub measure: String,
    pub estimate: f64,
    /// 95 % interval (`None` with fewer than 2 trials in a group).
    pub ci95: Option<(f64, f64)>,
    pub claimed: ClaimedSize,
}

impl Effect {
    /// The estimate has the claimed direction.
    pub fn direction_holds(&self) -> bool {
        self.estimate > 0.0
    }

    /// The interval excludes no effect, on the claimed side.
    pub fn significant(&self) -> bool {
        self.ci95.is_some_and(|(lo, _)| lo > 0.0)
    }

    /// The estimate is within the claimed size's neighbourhood.
    pub fn size_holds(&self) -> bool {
        self.claimed.contains(self.estimate)
    }

    pub fn verdict(&self) -> Verdict {
        if !self.direction_holds() {
            Verdict::NotReproduced
        } else if self.significant() && self.size_holds() {
            Verdict::Reproduced
        } else {
            Verdict::Partly
        }
    }

    fn text(&self) -> String {
        format!(
            "{}: {:+.0} %{} (claimed {})",
            self.measure,
            100.0 * self.estimate,
            self.ci95
                .map_or(" (interval needs ≥ 2 trials each)".into(), |(lo, hi)| {
                    format!(", 95 % CI [{:+.0}, {:+.0}] %", 100.0 * lo, 100.0 * hi)
                }),
            self.claimed.text()
        )
    }
}

/// One claim against the study.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// A stable identifier (the sweep tables' key).
    pub id: String,
    /// `seed 000` or `seed 001`.
    pub source: &'static str,
    pub claim: String,
    /// The simulated result, with its numbers.
    pub result: String,
    pub verdict: Verdict,
    pub caveat: String,
    /// The effect and the claimed size, for claims of a size.
    pub effect: Option<Effect>,
    /// The result follows from how the scenario or the model is built.
    pub by_construction: bool,
    /// For a compound claim with an effect: whether its other parts hold (seed 001's "effort"
    /// beside the time); `true` for a claim that is its effect alone.
    pub parts_hold: bool,
}

impl Claim {
    /// The verdict as the report prints it.
    pub fn verdict_text(&self) -> String {
        if self.by_construction {
            format!("{} (by construction)", self.verdict)
        } else {
            self.verdict.to_string()
        }
    }
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn var(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// A trial's time to grasp censored at its timeout (`min(T, τ)`, `τ` for a trial that did not
/// grasp); `None` for a trial that did not finish (interrupted, or cut short by damage before
/// a grasp): it says nothing about the time.
pub fn censored_time(t: &TrialData) -> Option<f64> {
    match (t.grasp(), t.outcome()) {
        (Some((s, _)), _) => Some(s.min(t.timeout_secs)),
        (None, None | Some("interrupted")) => None,
        (None, Some(_)) => Some(t.timeout_secs),
    }
}

/// The censored times to grasp of `task`'s trials under `policies`.
pub fn restricted_times(trials: &[&TrialData], task: &str, policies: &[&str]) -> Vec<f64> {
    trials
        .iter()
        .filter(|t| t.scenario == task && policies.contains(&t.policy.as_str()))
        .filter_map(|t| censored_time(t))
        .collect()
}

/// The Kaplan–Meier median of censored times whose every censoring is at `tau` (the empirical
/// median of `min(T, τ)`); `None` when half the trials or more did not grasp.
pub fn km_median(x: &[f64], tau: f64) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    // S(t) drops to 0.5 or below at the ceil(n/2)-th smallest time.
    let k = s.len().div_ceil(2) - 1;
    (s[k] < tau).then_some(s[k])
}

/// The reduction `1 − mean(fast) / mean(slow)` and its 95 % interval: the delta method on
/// `log(mean_f / mean_s)`, se² = s_f² / (n_f m_f²) + s_s² / (n_s m_s²), Student's t with
/// Welch–Satterthwaite degrees of freedom. `None` when a group is empty or a mean is not
/// positive; no interval with fewer than 2 values in a group.
pub fn reduction(fast: &[f64], slow: &[f64]) -> Option<(f64, Option<(f64, f64)>)> {
    if fast.is_empty() || slow.is_empty() {
        return None;
    }
    let (mf, ms) = (mean(fast), mean(slow));
    if mf <= 0.0 || ms <= 0.0 {
        return None;
    }
    let ratio = mf / ms;
    let est = 1.0 - ratio;
    if fast.len() < 2 || slow.len() < 2 {
        return Some((est, None));
    }
    let a = var(fast) / (fast.len() as f64 * mf * mf);
    let b = var(slow) / (slow.len() as f64 * ms * ms);
    let se2 = a + b;
    if se2 <= 0.0 {
        return Some((est, Some((est, est))));
    }
    let df = se2 * se2 / (a * a / (fast.len() as f64 - 1.0) + b * b / (slow.len() as f64 - 1.0));
    let t = StudentsT::new(0.0, 1.0, df).ok()?.inverse_cdf(0.975);
    let (lo_ratio, hi_ratio) = (
        ratio * (-t * se2.sqrt()).exp(),
        ratio * (t * se2.sqrt()).exp(),
    );
    Some((est, Some((1.0 - hi_ratio, 1.0 - lo_ratio))))
}

/// Friedman's test: `blocks[i][j]` is treatment `j` in block `i` (lower is better). Returns
/// the tie-corrected statistic, its p-value against χ²(k − 1) and each treatment's mean rank
/// (1 = best). `None` with fewer than 2 blocks or 2 treatments.
pub fn friedman(blocks: &[Vec<f64>]) -> Option<(f64, f64, Vec<f64>)> {
    let n = blocks.len();
    let k = blocks.first()?.len();
    if n < 2 || k < 2 || blocks.iter().any(|b| b.len() != k) {
        return None;
    }
    let mut rank_sum = vec![0.0; k];
    let mut sum_sq = 0.0;
    for b in blocks {
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&i, &j| b[i].total_cmp(&b[j]));
        let mut pos = 0;
        while pos < k {
            let mut end = pos + 1;
            while end < k && b[order[end]] == b[order[pos]] {
                end += 1;
            }
            // Ranks pos+1 ..= end share their mean.
            let r = (pos + 1 + end) as f64 / 2.0;
            for &i in &order[pos..end] {
                rank_sum[i] += r;
                sum_sq += r * r;
            }
            pos = end;
        }
    }
    let (nf, kf) = (n as f64, k as f64);
    let centre = nf * (kf + 1.0) / 2.0;
    let num: f64 = rank_sum.iter().map(|r| (r - centre).powi(2)).sum();
    let den = sum_sq - nf * kf * (kf + 1.0).powi(2) / 4.0;
    let mean_ranks = rank_sum.iter().map(|r| r / nf).collect();
    if den <= 1e-12 {
        return Some((0.0, 1.0, mean_ranks));
    }
    let q = (kf - 1.0) * num / den;
    let p = 1.0 - ChiSquared::new(kf - 1.0).ok()?.cdf(q);
    Some((q, p, mean_ranks))
}

fn group<'a>(groups: &'a [GroupRow], task: &str, policy: &str) -> Option<&'a GroupRow> {
    groups.iter().find(|g| g.task == task && g.policy == policy)
}

fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

const HG1: [&str; 5] = ["P2", "P3", "P4", "P5", "P6"];

fn task_label(task: &str) -> String {
    match task {
        "task1" => "Task I".into(),
        "task2" => "Task II".into(),
        t => t.to_string(),
    }
}

/// The timeout of `task`'s trials (the largest, should they differ).
fn tau(trials: &[&TrialData], task: &str) -> f64 {
    trials
        .iter()
        .filter(|t| t.scenario == task)
        .map(|t| t.timeout_secs)
        .fold(0.0, f64::max)
}

fn times_text(label: &str, x: &[f64], grasped: usize, tau: f64) -> String {
    format!(
        "{label} RMST {:.2} s, KM median {} ({grasped} of {} grasped)",
        mean(x),
        km_median(x, tau).map_or(format!("> {tau:.0} s"), |m| format!("{m:.2} s")),
        x.len()
    )
}

fn grasped(trials: &[&TrialData], task: &str, policies: &[&str]) -> usize {
    trials
        .iter()
        .filter(|t| t.scenario == task && policies.contains(&t.policy.as_str()))
        .filter(|t| t.grasp().is_some())
        .count()
}

/// A timing claim: `fast` reduces the time to grasp against `slow` by `claimed`.
#[allow(clippy::too_many_arguments)]
fn timing_claim(
    id: String,
    source: &'static str,
    claim: String,
    trials: &[&TrialData],
    task: &str,
    (fast_label, fast): (&str, &[&str]),
    (slow_label, slow): (&str, &[&str]),
    claimed: ClaimedSize,
    caveat: &str,
) -> Claim {
    let (xf, xs) = (
        restricted_times(trials, task, fast),
        restricted_times(trials, task, slow),
    );
    let tau = tau(trials, task);
    let Some((estimate, ci95)) = reduction(&xf, &xs) else {
        return Claim {
            id,
            source,
            claim,
            result: format!("the study has no {fast_label} or {slow_label} trials in this task"),
            verdict: Verdict::NotTestable,
            caveat: caveat.into(),
            effect: None,
            by_construction: false,
            parts_hold: true,
        };
    };
    let effect = Effect {
        measure: format!("{fast_label} against {slow_label}"),
        estimate,
        ci95,
        claimed,
    };
    Claim {
        id,
        source,
        claim,
        result: format!(
            "{}; {}; {}",
            times_text(slow_label, &xs, grasped(trials, task, slow), tau),
            times_text(fast_label, &xf, grasped(trials, task, fast), tau),
            effect.text()
        ),
        verdict: effect.verdict(),
        caveat: caveat.into(),
        effect: Some(effect),
        by_construction: false,
        parts_hold: true,
    }
}

/// Evaluate every claim.
pub fn evaluate(groups: &[GroupRow], trials: &[&TrialData]) -> Vec<Claim> {
    let mut out = Vec::new();

    // 1. HG-2 vs no cues.
    for (task, claimed) in [("task1", 0.28), ("task2", 0.24)] {
        out.push(timing_claim(
            format!("hg2_faster_{task}"),
            "seed 000",
            format!(
                "HG-2 (P7) shortens reach-to-grasp time against no cues (P1) by {:.0} % in {}.",
                100.0 * claimed,
                task_label(task)
            ),
            trials,
            task,
            ("P7", &["P7"]),
            ("P1", &["P1"]),
            ClaimedSize::About(claimed),
            "one simulated operator; several of the operator model's defaults have no published value (docs/operator-model.md; see the sweep)",
        ));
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
            id: "task2_p1_horizontal_collides".into(),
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
            caveat: "the simulated operator reaches first for the scenario's intuitive grasp, on the horizontal bar, and the scenario places the obstacle in its post-grasp path".into(),
            effect: None,
            by_construction: true,
            parts_hold: true,
        });
    }

    // 3. Task II: P1 about 50 % faster than P2–P6.
    out.push(timing_claim(
        "task2_p1_faster_than_hg1".into(),
        "seed 000",
        "In Task II, P1 is nevertheless about 50 % faster than P2–P6.".into(),
        trials,
        "task2",
        ("P1", &["P1"]),
        ("P2–P6", &HG1),
        ClaimedSize::About(0.5),
        "in the simulation P1's grasps collide afterwards; the time is reach-to-grasp only",
    ));

    // 4. Task I: P1 slightly faster than P2–P6; P2 and P6 best among HG-1.
    out.push(timing_claim(
        "task1_p1_slightly_faster_than_hg1".into(),
        "seed 000",
        "Task I: P1 is slightly faster than P2–P6.".into(),
        trials,
        "task1",
        ("P1", &["P1"]),
        ("P2–P6", &HG1),
        ClaimedSize::Between(0.0, 0.10),
        "\"slightly\" read as a reduction of at most 10 %",
    ));
    out.push(best_of_hg1("task1", &["P2", "P6"], trials));

    // 5. Task II: P3 best among HG-1.
    out.push(best_of_hg1("task2", &["P3"], trials));

    // 6. HG-1 update rate.
    out.push(hg1_rate(trials));

    // 7. HG-2 torque shape.
    out.push(hg2_shape(trials));

    // 8. Seed 001: re-ranking selects close and well-scored grasps.
    out.push(rerank_claim(trials));

    // 9. Seed 001: guidance reduces effort and time against unassisted teleoperation.
    for task in tasks_of(groups) {
        let mut c = timing_claim(
            format!("guidance_faster_{task}"),
            "seed 001",
            format!(
                "Guidance and automatic orientation alignment (P8) reduce the operator's effort and task time against unassisted teleoperation (P1), {}.",
                task_label(&task)
            ),
            trials,
            &task,
            ("P8", &["P8"]),
            ("P1", &["P1"]),
            ClaimedSize::Between(0.0, f64::INFINITY),
            "effort is measured as the hand's path length (the simulated operator has no muscles to tire)",
        );
        let (g1, g8) = (group(groups, &task, "P1"), group(groups, &task, "P8"));
        if let (Some(g1), Some(g8), Some(_)) = (g1, g8, c.effect.as_ref()) {
            let path_less = match (g8.hand_path_mean_m, g1.hand_path_mean_m) {
                (Some(a), Some(b)) => a < b,
                _ => false,
            };
            c.parts_hold = path_less;
            c.verdict = match (c.verdict, path_less) {
                (Verdict::Reproduced, true) => Verdict::Reproduced,
                (Verdict::NotReproduced, false) => Verdict::NotReproduced,
                _ => Verdict::Partly,
            };
            c.result.push_str(&format!(
                "; hand path P1 {} vs P8 {}",
                g1.hand_path_mean_m
                    .map_or("–".into(), |v| format!("{v:.3} m")),
                g8.hand_path_mean_m
                    .map_or("–".into(), |v| format!("{v:.3} m")),
            ));
        }
        out.push(c);
    }
    out
}

fn tasks_of(groups: &[GroupRow]) -> Vec<String> {
    let mut t: Vec<String> = groups.iter().map(|g| g.task.clone()).collect();
    t.sort();
    t.dedup();
    t
}

/// "Among HG-1 policies, `best` are best": Friedman's test over the five, blocked by seed.
fn best_of_hg1(task: &str, best: &[&str], trials: &[&TrialData]) -> Claim {
    let claim = format!(
        "{}: among HG-1 policies, {} {} best.",
        task_label(task),
        best.join(" and "),
        if best.len() > 1 { "are" } else { "is" }
    );
    let id = format!("{task}_hg1_best_{}", best.join("_").to_lowercase());
    // seed -> censored time per HG-1 policy (the first trial of each).
    let mut by_seed: BTreeMap<u64, [Option<f64>; 5]> = BTreeMap::new();
    for t in trials.iter().filter(|t| t.scenario == task) {
        if let Some(j) = HG1.iter().position(|p| *p == t.policy) {
            if let Some(x) = censored_time(t) {
                by_seed.entry(t.seed).or_default()[j].get_or_insert(x);
            }
        }
    }
    let blocks: Vec<Vec<f64>> = by_seed
        .values()
        .filter_map(|row| row.iter().copied().collect::<Option<Vec<f64>>>())
        .collect();
    let caveat =
        "Friedman's test over the five HG-1 policies, blocked by seed, on censored times to grasp"
            .to_string();
    let Some((q, p, ranks)) = friedman(&blocks) else {
        return Claim {
            id,
            source: "seed 000",
            claim,
            result: format!(
                "{} seeds with all five HG-1 policies: the test needs 2",
                blocks.len()
            ),
            verdict: Verdict::NotTestable,
            caveat,
            effect: None,
            by_construction: false,
            parts_hold: true,
        };
    };
    let mut order: Vec<(&str, f64)> = HG1.iter().copied().zip(ranks).collect();
    order.sort_by(|a, b| a.1.total_cmp(&b.1));
    let ranking = order
        .iter()
        .map(|(p, r)| format!("{p} {r:.1}"))
        .collect::<Vec<_>>()
        .join(", ");
    let top: Vec<&str> = order.iter().take(best.len()).map(|p| p.0).collect();
    let hits = best.iter().filter(|b| top.contains(b)).count();
    let verdict = if p >= 0.05 {
        Verdict::NotDistinguishable
    } else if hits == best.len() {
        Verdict::Reproduced
    } else if hits > 0 {
        Verdict::Partly
    } else {
        Verdict::NotReproduced
    };
    Claim {
        id,
        source: "seed 000",
        claim,
        result: format!(
            "mean ranks over {} seeds (1 = fastest): {ranking}; Friedman χ² = {q:.2}, {}",
            blocks.len(),
            if p < 0.001 {
                "p < 0.001".to_string()
            } else {
                format!("p = {p:.3}")
            }
        ),
        verdict,
        caveat,
        effect: None,
        by_construction: false,
        parts_hold: true,
    }
}

/// HG-1's update rate against the seed's 5 Hz.
fn hg1_rate(trials: &[&TrialData]) -> Claim {
    let rates: Vec<f64> = trials
        .iter()
        .filter(|t| HG1.contains(&t.policy.as_str()))
        .filter_map(|t| {
            let reach: Vec<f64> = t.reach_ticks().map(|(r, _)| r.t_secs).collect();
            let span = reach.last()? - reach.first()?;
            (span > 0.0 && t.cost_updates_in_reach > 0)
                .then(|| t.cost_updates_in_reach as f64 / span)
        })
        .collect();
    let claim = "HG-1 updates at 5 Hz (0.2 s per update) in the seed's implementation; HG-2 exists to run faster.".to_string();
    if rates.is_empty() {
        return Claim {
            id: "hg1_update_rate".into(),
            source: "seed 000",
            claim,
            result: "no HG-1 trials in the study".into(),
            verdict: Verdict::NotTestable,
            caveat: String::new(),
            effect: None,
            by_construction: false,
            parts_hold: true,
        };
    }
    let m = mean(&rates);
    let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rates.iter().copied().fold(0.0f64, f64::max);
    Claim {
        id: "hg1_update_rate".into(),
        source: "seed 000",
        claim,
        result: format!(
            "{m:.1} updates per second of reach on average ({lo:.1}–{hi:.1}) over {} HG-1 logs",
            rates.len()
        ),
        verdict: if (m - 5.0).abs() <= 0.5 {
            Verdict::Reproduced
        } else {
            Verdict::NotReproduced
        },
        caveat: "HG-1's update period is a parameter whose default is the seed's 0.2 s (`[policy.hg1] update_period_secs`); the wall-clock cost per update is in `cargo bench`".into(),
        effect: None,
        by_construction: true,
        parts_hold: true,
    }
}

/// The largest one-tick change of |τ_inf| over a P7 trial's reach, as a share of the trial's
/// peak; the largest |τ_inf| outside the zones, as a share; |τ_inf| at the end of the reach, as
/// a share (`None` when the peak is zero).
pub fn hg2_trial_shape(t: &TrialData) -> Option<(f64, f64, f64)> {
    let norm = |tau: &[f64; 7]| tau.iter().map(|v| v * v).sum::<f64>().sqrt();
    let rows: Vec<(u8, f64)> = t
        .reach_ticks()
        .map(|(_, c)| (c.zone, norm(&c.informative_torques_nm)))
        .collect();
    let peak = rows.iter().map(|r| r.1).fold(0.0f64, f64::max);
    if peak <= 0.0 {
        return None;
    }
    let jump = rows
        .windows(2)
        .map(|w| (w[1].1 - w[0].1).abs())
        .fold(0.0f64, f64::max);
    let outside = rows
        .iter()
        .filter(|r| r.0 == Cue::ZONE_OUTSIDE)
        .map(|r| r.1)
        .fold(0.0f64, f64::max);
    let last = rows.last().map_or(0.0, |r| r.1);
    Some((jump / peak, outside / peak, last / peak))
}

/// HG-2's informative torques over the whole reach: no jump, zero outside the zones, toward
/// zero at the desired grasp.
fn hg2_shape(trials: &[&TrialData]) -> Claim {
    let claim = "With HG-2, informative torques are zero outside the zones, rise smoothly in the transition zone and converge to zero as the hand reaches the desired grasp (Fig. 7a/7c).".to_string();
    let caveat = "criteria over the whole reach: per-tick change ≤ 5 % of the trial's peak, outside the zones ≤ 1 % of the peak, at a desired grasp ≤ 20 % of the peak".to_string();
    let p7: Vec<&&TrialData> = trials.iter().filter(|t| t.policy == "P7").collect();
    let shapes: Vec<(&&TrialData, (f64, f64, f64))> = p7
        .iter()
        .filter_map(|t| Some((*t, hg2_trial_shape(t)?)))
        .collect();
    if shapes.is_empty() {
        return Claim {
            id: "hg2_shape".into(),
            source: "seed 000",
            claim,
            result: "no P7 trial with informative torques".into(),
            verdict: Verdict::NotTestable,
            caveat,
            effect: None,
            by_construction: false,
            parts_hold: true,
        };
    }
    let jump = shapes.iter().map(|s| s.1 .0).fold(0.0f64, f64::max);
    let jumps_over = shapes.iter().filter(|s| s.1 .0 > 0.05).count();
    let outside = shapes.iter().map(|s| s.1 .1).fold(0.0f64, f64::max);
    let finals: Vec<f64> = shapes
        .iter()
        .filter(|(t, _)| t.grasp_class() == Some(graspcue_log::msgs::GraspCandidate::CLASS_DESIRED))
        .map(|s| s.1 .2)
        .collect();
    let final_mean = (!finals.is_empty()).then(|| mean(&finals));
    let ok_smooth = jump <= 0.05;
    let ok_outside = outside <= 0.01;
    let ok_final = final_mean.map(|r| r <= 0.2);
    let verdict = match (ok_smooth && ok_outside, ok_final) {
        (true, Some(true)) => Verdict::Reproduced,
        (true, None) => Verdict::Partly,
        _ => Verdict::NotReproduced,
    };
    Claim {
        id: "hg2_shape".into(),
        source: "seed 000",
        claim,
        result: format!(
            "over {} P7 trials: largest one-tick change {:.1} % of the trial's peak ({} trials above 5 %){}; largest |τ| outside the zones {:.1} % of the peak{}; |τ| at the grasp {} of the peak (mean over {} desired grasps){}",
            shapes.len(),
            100.0 * jump,
            jumps_over,
            if ok_smooth { "" } else { " [fails]" },
            100.0 * outside,
            if ok_outside { "" } else { " [fails]" },
            final_mean.map_or("–".into(), pct),
            finals.len(),
            match ok_final {
                Some(false) => " [fails]",
                None => " [not testable]",
                Some(true) => "",
            }
        ),
        verdict,
        caveat,
        effect: None,
        by_construction: false,
        parts_hold: true,
    }
}

/// P8's targets as they change: how the new target's score and its distance from the hand at
/// that tick rank among the carried object's candidates.
fn rerank_claim(trials: &[&TrialData]) -> Claim {
    let claim =
        "Re-ranking (eq. (13)) selects grasps that are both close to the gripper and well scored."
            .to_string();
    let mut r_pct = Vec::new();
    let mut d_pct = Vec::new();
    for t in trials.iter().filter(|t| t.policy == "P8") {
        let candidates: Vec<_> = t
            .pool
            .iter()
            .filter(|c| t.task_object.as_ref().is_none_or(|o| c.object == *o))
            .collect();
        let mut prev = -1;
        for (row, cue) in t.reach_ticks() {
            let target = cue.target_grasp;
            if target < 0 || target == prev {
                prev = target;
                continue;
            }
            prev = target;
            let Some(chosen) = candidates.iter().find(|c| c.index as i32 == target) else {
                continue;
            };
            let hand = row.tcp_position_m;
            let dist = |p: &[f64; 3]| {
                ((p[0] - hand[0]).powi(2) + (p[1] - hand[1]).powi(2) + (p[2] - hand[2]).powi(2))
                    .sqrt()
            };
            let n = candidates.len() as f64;
            r_pct.push(
                candidates
                    .iter()
                    .filter(|c| c.score_r < chosen.score_r)
                    .count() as f64
                    / n,
            );
            let dc = dist(&chosen.position_m);
            d_pct.push(
                candidates
                    .iter()
                    .filter(|c| dist(&c.position_m) > dc)
                    .count() as f64
                    / n,
            );
        }
    }
    let caveat = "ranks among the carried object's candidates of the teleop pool (already LoCoMo's top candidates), from the hand position at the tick the target changed".to_string();
    if r_pct.is_empty() {
        return Claim {
            id: "rerank_close_and_scored".into(),
            source: "seed 001",
            claim,
            result: "no P8 trial selected a target".into(),
            verdict: Verdict::NotTestable,
            caveat,
            effect: None,
            by_construction: false,
            parts_hold: true,
        };
    }
    let (mr, md) = (mean(&r_pct), mean(&d_pct));
    Claim {
        id: "rerank_close_and_scored".into(),
        source: "seed 001",
        claim,
        result: format!(
            "over {} target selections in P8 trials: the new target scores above {} of the candidates (mean) and is closer to the hand at that moment than {} of them",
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
        caveat,
        effect: None,
        by_construction: false,
        parts_hold: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn km_median_of_times_censored_at_tau() {
        let tau = 10.0;
        assert_eq!(km_median(&[1.0, 2.0, 3.0], tau), Some(2.0));
        // S(t) = 0.5 first at the 2nd of 4: the median is 2.
        assert_eq!(km_median(&[4.0, 2.0, 1.0, 3.0], tau), Some(2.0));
        assert_eq!(km_median(&[1.0, tau, tau], tau), None);
        assert_eq!(km_median(&[1.0, 2.0, tau], tau), Some(2.0));
        assert_eq!(km_median(&[], tau), None);
    }

    #[test]
    fn the_reduction_and_its_interval_by_the_delta_method() {
        let fast = [4.0, 5.0, 6.0];
        let slow = [8.0, 10.0, 12.0];
        let (est, ci) = reduction(&fast, &slow).unwrap();
        assert!((est - 0.5).abs() < 1e-12);
        // By hand: both groups have var 1 and 4, means 5 and 10, so a = 1/(3·25), b = 4/(3·100):
        // se² = 2/75, df = se⁴ / (a²/2 + b²/2) = 4.
        let (a, b): (f64, f64) = (1.0 / 75.0, 1.0 / 75.0);
        let se = (a + b).sqrt();
        let df = (a + b) * (a + b) / (a * a / 2.0 + b * b / 2.0);
        assert!((df - 4.0).abs() < 1e-12);
        let t: f64 = 2.776_445_105_197_799; // t(0.975, 4), from tables
        let (lo, hi) = ci.unwrap();
        assert!((lo - (1.0 - 0.5 * (t * se).exp())).abs() < 1e-9, "{lo}");
        assert!((hi - (1.0 - 0.5 * (-t * se).exp())).abs() < 1e-9, "{hi}");
        assert!(lo < est && est < hi);
        assert_eq!(reduction(&[1.0], &[2.0]), Some((0.5, None)));
        assert_eq!(reduction(&[], &[2.0]), None);
        assert_eq!(
            reduction(&[3.0, 3.0], &[6.0, 6.0]),
            Some((0.5, Some((0.5, 0.5))))
        );
    }

    #[test]
    fn friedman_against_a_hand_computation() {
        // Three blocks, three treatments, no ties: ranks (1,2,3), (1,3,2), (1,2,3); rank sums
        // 3, 7, 8; Q = 12/(n k (k+1)) Σ R² − 3 n (k+1) = 12/36 · 122 − 36 = 4.667.
        let blocks = vec![
            vec![1.0, 2.0, 3.0],
            vec![1.0, 3.0, 2.0],
            vec![0.5, 2.0, 9.0],
        ];
        let (q, p, ranks) = friedman(&blocks).unwrap();
        assert!((q - 14.0 / 3.0).abs() < 1e-12, "{q}");
        // χ²(2) survival: exp(−q/2).
        assert!((p - (-q / 2.0f64).exp()).abs() < 1e-12, "{p}");
        assert_eq!(ranks, vec![1.0, 7.0 / 3.0, 8.0 / 3.0]);
        // All tied: no evidence at all.
        let (q, p, _) = friedman(&[vec![1.0, 1.0], vec![2.0, 2.0]]).unwrap();
        assert_eq!((q, p), (0.0, 1.0));
        assert!(friedman(&[vec![1.0, 2.0]]).is_none());
    }

    #[test]
    fn effect_verdicts_follow_direction_interval_and_size() {
        let e = |estimate, ci95, claimed| Effect {
            measure: String::new(),
            estimate,
            ci95,
            claimed,
        };
        let about = ClaimedSize::About(0.28);
        assert_eq!(
            e(0.26, Some((0.1, 0.4)), about).verdict(),
            Verdict::Reproduced
        );
        assert_eq!(e(0.26, Some((-0.1, 0.4)), about).verdict(), Verdict::Partly);
        assert_eq!(e(0.60, Some((0.5, 0.7)), about).verdict(), Verdict::Partly);
        assert_eq!(
            e(-0.05, Some((-0.2, 0.1)), about).verdict(),
            Verdict::NotReproduced
        );
        let slightly = ClaimedSize::Between(0.0, 0.10);
        assert!(slightly.contains(0.05) && !slightly.contains(0.0) && !slightly.contains(0.2));
        let direction = ClaimedSize::Between(0.0, f64::INFINITY);
        assert!(direction.contains(3.0) && !direction.contains(-0.1));
        assert_eq!(about.neighbourhood(), (0.14, 0.42000000000000004));
    }
}
