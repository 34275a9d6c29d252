//! What an experiment keeps of each finished trial, and the summary of an arm over its trials:
//! the medians and quartiles of `summary.json` and the printed table.

use serde::{Deserialize, Serialize};

use super::arms::Arm;
use crate::results::{arm_figures, left_above_right_share, Comparison};
use crate::trial::TrialState;
use lfc_shared::stats::median_quartiles;

/// What an experiment keeps of a finished trial for its summary: the errors per iteration and
/// how the learned weights compare with the hidden ones. Not the whole state (its weights and
/// corrections are on disk): an experiment of 1,000 trials keeps a few hundred bytes a trial.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct FinishedTrial {
    /// Trial number within its arm.
    pub trial: usize,
    /// The trial's seed.
    pub seed: u64,
    /// Training error after each iteration `0..=K` (`None` where it was not measured).
    pub train_errors: Vec<Option<f64>>,
    /// Test error after each iteration `0..=K`.
    pub test_errors: Vec<Option<f64>>,
    /// Its learned weights against the hidden ones.
    pub comparison: Comparison,
    /// Whether the QP was infeasible in some iteration (the weights were then kept).
    pub infeasible: bool,
    /// Answers judged against Assumption 1 under the user's own score.
    pub answers_judged: usize,
    /// Of those, the answers that broke it.
    pub answers_broken: usize,
}

impl FinishedTrial {
    /// What the summary needs of `state`, trial number `trial` of its arm.
    pub fn of(trial: usize, state: &TrialState, comparison: Comparison) -> Self {
        Self {
            trial,
            seed: state.config.seed,
            train_errors: state.records.iter().map(|r| r.train_error).collect(),
            test_errors: state.records.iter().map(|r| r.test_error).collect(),
            comparison,
            infeasible: state
                .records
                .iter()
                .any(|r| r.event == crate::trial::Event::Infeasible),
            answers_judged: state
                .records
                .iter()
                .filter(|r| r.assumption1.is_some())
                .count(),
            answers_broken: state
                .records
                .iter()
                .filter(|r| r.assumption1 == Some(false))
                .count(),
        }
    }
}

/// One trial's line in an arm's `trial_weights`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct TrialWeights {
    /// Trial number within the arm.
    pub trial: usize,
    /// Its seed.
    pub seed: u64,
    /// Its learned weights against the hidden ones.
    #[serde(flatten)]
    pub comparison: Comparison,
}

/// The summary of one arm over its trials.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ArmSummary {
    /// Experiment name.
    pub experiment: String,
    /// Arm name.
    pub arm: String,
    /// Its values of the options in which the experiment's arms differ (a sweep's values, the
    /// arms' own options), by the configuration's key.
    #[serde(default)]
    pub parameters: std::collections::BTreeMap<String, serde_json::Value>,
    /// Trials that finished.
    pub trials: usize,
    /// Median training error at iteration 0 (the prior).
    pub initial_train_median: f64,
    /// Median test error at iteration 0.
    pub initial_test_median: f64,
    /// Median training error after K iterations.
    pub final_train_median: f64,
    /// Its quartiles.
    pub final_train_quartiles: [f64; 2],
    /// Median test error after K iterations.
    pub final_test_median: f64,
    /// Its quartiles.
    pub final_test_quartiles: [f64; 2],
    /// Share of trials whose final training error is 0.
    pub share_train_zero: f64,
    /// What the paper reports.
    pub paper: String,
    /// The paper's final training median, if given.
    pub paper_train_median: Option<f64>,
    /// The paper's final test median, if given.
    pub paper_test_median: Option<f64>,
    /// Median (over trials) of the training error per iteration 0..K.
    pub train_curve_median: Vec<f64>,
    /// First and third quartile of the training error per iteration.
    pub train_curve_quartiles: Vec<[f64; 2]>,
    /// Median of the test error per iteration.
    pub test_curve_median: Vec<f64>,
    /// Quartiles of the test error per iteration.
    pub test_curve_quartiles: Vec<[f64; 2]>,
    /// Share of trials whose learned motion weights put every left turn above every right turn
    /// above straight, as the hidden ones do (`None`: no hidden truth known).
    #[serde(default)]
    pub motion_order_right_share: Option<f64>,
    /// Median over trials of the correlation of learned and hidden cell weights over the cells
    /// the trial's paths touched (`None`: undefined in every trial).
    #[serde(default)]
    pub cell_weight_correlation_median: Option<f64>,
    /// Per trial, its correlation, the cells it is taken over and its motion order.
    #[serde(default)]
    pub trial_weights: Vec<TrialWeights>,
    /// Share of trials in which the QP was infeasible at least once (weights kept then).
    #[serde(default)]
    pub infeasible_share: Option<f64>,
    /// Share of the user's answers (over all trials) that broke Assumption 1 under its own
    /// score (`None`: no answer was judged).
    #[serde(default)]
    pub assumption1_broken_share: Option<f64>,
    /// Share of trials whose learned motion weights put every left turn above every right turn
    /// (hidden: 4 against 1.5; `None`: no hidden truth known).
    #[serde(default)]
    pub left_above_right_share: Option<f64>,
    /// This arm's final errors against random selection on the same seeds
    /// (`super::paired`; `None` for a random arm or where no such arm ran).
    #[serde(default)]
    pub paired_vs_random: Option<PairedDifference>,
    /// This arm's final errors against the experiment's first arm on the same seeds (`None` for
    /// the first arm; in the saved table as `Δ train vs …`, `Δ test vs …`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paired_vs_first: Option<PairedDifference>,
    /// This arm's errors against the paper's QP on the same seeds, at the iterations of
    /// [`COMPARED_AT`] (`super::paired`; only for an arm whose update is not the paper's QP,
    /// where the arm of the paper's QP with its other options ran).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paired_vs_qp: Option<PairedCurve>,
}

/// Summarise the finished trials of one arm.
pub fn summarise(experiment: &str, arm: &Arm, trials: &[FinishedTrial]) -> ArmSummary {
    let k = arm.config.iterations;
    let at = |i: usize, train: bool| -> Vec<f64> {
        trials
            .iter()
            .filter_map(|t| {
                let errors = if train {
                    &t.train_errors
                } else {
                    &t.test_errors
                };
                errors.get(i).copied().flatten()
            })
            .collect()
    };
    let curve = |train: bool| -> (Vec<f64>, Vec<[f64; 2]>) {
        (0..=k).map(|i| median_quartiles(&at(i, train))).unzip()
    };
    let (train_m, train_q) = curve(true);
    let (test_m, test_q) = curve(false);
    let finals = at(k, true);
    let zero = finals.iter().filter(|&&e| e == 0.0).count();
    let comparisons: Vec<Comparison> = trials.iter().map(|t| t.comparison.clone()).collect();
    let (order_share, correlation_median) = arm_figures(&comparisons);
    ArmSummary {
        experiment: experiment.into(),
        arm: arm.name.clone(),
        parameters: Default::default(),
        paired_vs_first: None,
        trials: trials.len(),
        initial_train_median: train_m.first().copied().unwrap_or(f64::NAN),
        initial_test_median: test_m.first().copied().unwrap_or(f64::NAN),
        final_train_median: train_m.last().copied().unwrap_or(f64::NAN),
        final_train_quartiles: train_q.last().copied().unwrap_or([f64::NAN; 2]),
        final_test_median: test_m.last().copied().unwrap_or(f64::NAN),
        final_test_quartiles: test_q.last().copied().unwrap_or([f64::NAN; 2]),
        share_train_zero: if finals.is_empty() {
            f64::NAN
        } else {
            zero as f64 / finals.len() as f64
        },
        paper: arm.paper.clone(),
        paper_train_median: arm.paper_medians.0,
        paper_test_median: arm.paper_medians.1,
        train_curve_median: train_m,
        train_curve_quartiles: train_q,
        test_curve_median: test_m,
        test_curve_quartiles: test_q,
        motion_order_right_share: order_share,
        cell_weight_correlation_median: correlation_median,
        infeasible_share: (!trials.is_empty())
            .then(|| trials.iter().filter(|t| t.infeasible).count() as f64 / trials.len() as f64),
        assumption1_broken_share: {
            let judged: usize = trials.iter().map(|t| t.answers_judged).sum();
            let broken: usize = trials.iter().map(|t| t.answers_broken).sum();
            (judged > 0).then(|| broken as f64 / judged as f64)
        },
        left_above_right_share: left_above_right_share(&comparisons),
        paired_vs_random: None,
        paired_vs_qp: None,
        trial_weights: trials
            .iter()
            .map(|t| TrialWeights {
                trial: t.trial,
                seed: t.seed,
                comparison: t.comparison.clone(),
            })
            .collect(),
    }
}

/// An arm's final errors minus its reference arm's, trial by trial (same seeds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedDifference {
    /// The reference arm (random selection, no pool, otherwise the same options).
    pub reference: String,
    /// Trials present in both arms with a final error.
    pub pairs: usize,
    /// Median over those trials of (this arm's final training error − the reference's).
    pub train_median: f64,
    /// Median of the final test error differences.
    pub test_median: f64,
    /// Trials whose final test error is below the reference's.
    pub test_better: usize,
    /// Trials whose final test error is above the reference's.
    pub test_worse: usize,
}

/// The iterations `k` at which an update is compared with the paper's QP.
pub const COMPARED_AT: [usize; 6] = [1, 2, 3, 5, 10, 20];

/// An arm's errors after `k` iterations minus its reference arm's, trial by trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedAt {
    /// The iteration.
    pub k: usize,
    /// Trials with errors at `k` in both arms.
    pub pairs: usize,
    /// Median of (this arm's training error − the reference's).
    pub train_median: f64,
    /// Median of the test error differences.
    pub test_median: f64,
    /// Trials whose test error is below the reference's.
    pub test_better: usize,
    /// Trials whose test error is above the reference's.
    pub test_worse: usize,
}

/// An arm's errors against a reference arm's at several iterations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedCurve {
    /// The reference arm.
    pub reference: String,
    /// One entry per iteration of [`COMPARED_AT`] the trials reached.
    pub at: Vec<PairedAt>,
}
