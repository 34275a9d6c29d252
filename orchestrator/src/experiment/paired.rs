//! Paired comparisons on the same trial seeds: each arm whose `--select` is not `random`
//! against the arm that differs from it only by choosing at random from the training tasks (no
//! pool, the paper's Algorithm 1 line 5; `exp5`), and each arm whose update is not the paper's
//! QP against the arm that differs from it only by that (`exp6`), at several iterations.

use super::arms::Experiment;
use super::summary::{
    ArmSummary, FinishedTrial, PairedAt, PairedCurve, PairedDifference, COMPARED_AT,
};
use crate::config::{Selection, TrialConfig};
use lfc_shared::stats::median_iqr;

/// The configuration an arm's reference arm has: random selection over the training tasks.
fn reference_config(c: &TrialConfig) -> TrialConfig {
    TrialConfig {
        select: Selection::Random,
        query_pool: None,
        samples: crate::config::DEFAULT_SAMPLES,
        ..c.clone()
    }
}

/// Final error of a trial, training or test.
fn final_error(t: &FinishedTrial, train: bool) -> Option<f64> {
    let e = if train {
        &t.train_errors
    } else {
        &t.test_errors
    };
    e.last().copied().flatten()
}

/// This arm's trials against the reference's, paired by trial number; `None` when no trial has
/// final errors in both (nothing to compare).
fn difference(
    reference: &str,
    arm: &[FinishedTrial],
    base: &[FinishedTrial],
) -> Option<PairedDifference> {
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for t in arm {
        let Some(b) = base.iter().find(|b| b.trial == t.trial && b.seed == t.seed) else {
            continue;
        };
        if let (Some(x), Some(y)) = (final_error(t, true), final_error(b, true)) {
            train.push(x - y);
        }
        if let (Some(x), Some(y)) = (final_error(t, false), final_error(b, false)) {
            test.push(x - y);
        }
    }
    if train.is_empty() || test.is_empty() {
        return None;
    }
    Some(PairedDifference {
        reference: reference.into(),
        pairs: test.len(),
        train_median: median_iqr(&train).0,
        test_median: median_iqr(&test).0,
        test_better: test.iter().filter(|&&d| d < 0.0).count(),
        test_worse: test.iter().filter(|&&d| d > 0.0).count(),
    })
}

/// Fill in `paired_vs_random` of every summary of `exp` whose arm selects other than at random
/// from the training tasks and has a reference arm among `exp`'s (`trials[a]`: arm `a`'s
/// finished trials). Experiments without such arms (the paper's) are left as they are.
pub fn annotate(exp: &Experiment, trials: &[Vec<FinishedTrial>], summaries: &mut [ArmSummary]) {
    for s in summaries.iter_mut() {
        let Some(a) = exp.arms.iter().position(|arm| arm.name == s.arm) else {
            continue;
        };
        let config = &exp.arms[a].config;
        if config.select == Selection::Random && config.query_pool.unwrap_or(0) == 0 {
            continue;
        }
        let want = reference_config(config);
        let Some(r) = exp.arms.iter().position(|arm| {
            arm.config.select == Selection::Random
                && arm.config.query_pool.unwrap_or(0) == 0
                && reference_config(&arm.config) == want
        }) else {
            continue;
        };
        let (Some(mine), Some(base)) = (trials.get(a), trials.get(r)) else {
            continue;
        };
        s.paired_vs_random = difference(&exp.arms[r].name, mine, base);
    }
}

/// The configuration of an arm's paper's-QP arm: one weight per motion class, the same solver
/// (the dual one for naive), every other option the same.
fn paper_qp_config(c: &TrialConfig) -> TrialConfig {
    TrialConfig {
        method: match c.method {
            learner::Method::Naive => learner::Method::Dual,
            solver => solver,
        },
        motion_weights: learner::MotionWeights::PerPrimitive,
        ..c.clone()
    }
}

/// Whether an arm's update is the paper's QP (either solver, one weight per motion class).
fn is_paper_qp(c: &TrialConfig) -> bool {
    c.method != learner::Method::Naive && c.motion_weights == learner::MotionWeights::PerPrimitive
}

/// This arm's trials against the reference's at each iteration of [`COMPARED_AT`] they reach.
fn curve_difference(
    reference: &str,
    arm: &[FinishedTrial],
    base: &[FinishedTrial],
) -> Option<PairedCurve> {
    let at: Vec<PairedAt> = COMPARED_AT
        .iter()
        .filter_map(|&k| {
            let (mut train, mut test) = (Vec::new(), Vec::new());
            for t in arm {
                let Some(b) = base.iter().find(|b| b.trial == t.trial && b.seed == t.seed) else {
                    continue;
                };
                let at = |e: &[Option<f64>]| e.get(k).copied().flatten();
                if let (Some(x), Some(y)) = (at(&t.train_errors), at(&b.train_errors)) {
                    train.push(x - y);
                }
                if let (Some(x), Some(y)) = (at(&t.test_errors), at(&b.test_errors)) {
                    test.push(x - y);
                }
            }
            (!train.is_empty() && !test.is_empty()).then(|| PairedAt {
                k,
                pairs: test.len(),
                train_median: median_iqr(&train).0,
                test_median: median_iqr(&test).0,
                test_better: test.iter().filter(|&&d| d < 0.0).count(),
                test_worse: test.iter().filter(|&&d| d > 0.0).count(),
            })
        })
        .collect();
    (!at.is_empty()).then(|| PairedCurve {
        reference: reference.into(),
        at,
    })
}

/// Fill in `paired_vs_qp` of every summary of `exp` whose arm's update is not the paper's QP
/// and whose paper's-QP arm ran in `exp` (`trials[a]`: arm `a`'s finished trials).
pub fn annotate_updates(
    exp: &Experiment,
    trials: &[Vec<FinishedTrial>],
    summaries: &mut [ArmSummary],
) {
    for s in summaries.iter_mut() {
        let Some(a) = exp.arms.iter().position(|arm| arm.name == s.arm) else {
            continue;
        };
        let config = &exp.arms[a].config;
        if is_paper_qp(config) {
            continue;
        }
        let want = paper_qp_config(config);
        let Some(r) = exp.arms.iter().position(|arm| arm.config == want) else {
            continue;
        };
        let (Some(mine), Some(base)) = (trials.get(a), trials.get(r)) else {
            continue;
        };
        s.paired_vs_qp = curve_difference(&exp.arms[r].name, mine, base);
    }
}

/// Fill in `paired_vs_first` of every summary of `exp` but its first arm's: the final errors
/// against the first arm's on the same seeds (`trials[a]`: arm `a`'s finished trials).
pub fn annotate_first(
    exp: &Experiment,
    trials: &[Vec<FinishedTrial>],
    summaries: &mut [ArmSummary],
) {
    let (Some(first), Some(base)) = (exp.arms.first(), trials.first()) else {
        return;
    };
    for s in summaries.iter_mut() {
        let Some(a) = exp
            .arms
            .iter()
            .position(|arm| arm.name == s.arm)
            .filter(|&a| a > 0)
        else {
            continue;
        };
        if let Some(mine) = trials.get(a) {
            s.paired_vs_first = difference(&first.name, mine, base);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Comparison;

    fn trial(trial: usize, train: f64, test: f64) -> FinishedTrial {
        FinishedTrial {
            trial,
            seed: 100 + trial as u64,
            train_errors: vec![Some(1.0), Some(train)],
            test_errors: vec![Some(1.0), Some(test)],
            comparison: Comparison::default(),
            infeasible: false,
            answers_judged: 0,
            answers_broken: 0,
        }
    }

    #[test]
    fn differences_pair_trials_by_seed_and_count_the_better_ones() {
        let base = [trial(0, 0.2, 0.3), trial(1, 0.2, 0.3), trial(2, 0.1, 0.1)];
        let arm = [trial(0, 0.1, 0.1), trial(1, 0.2, 0.4), trial(2, 0.0, 0.0)];
        let d = difference("random", &arm, &base).expect("three pairs");
        assert_eq!((d.pairs, d.test_better, d.test_worse), (3, 2, 1));
        assert!((d.test_median - -0.1).abs() < 1e-12, "{d:?}");
        assert!((d.train_median - -0.1).abs() < 1e-12, "{d:?}");
        // no trial in common: nothing to compare, rather than a NaN in the summary
        assert_eq!(difference("random", &arm[..1], &base[1..]), None);
    }
}
