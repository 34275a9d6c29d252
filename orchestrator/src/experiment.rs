//! Experiments: their arms (the paper's three, SPEC §9, are the files of
//! `crate::experiment_file`), many trials in parallel, and the table of final errors beside the
//! paper's numbers.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::config::TrialConfig;
use crate::exit::InputError;
use crate::results::{OutDir, TrialKey};
use crate::runner::{run_in_process, run_over_ipc, start_state, World};
use crate::stats::median_quartiles;
use crate::trial::TrialState;
use crate::weights::{arm_figures, finish_trial, Comparison};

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

/// One arm of an experiment: a name and how it changes the base configuration.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Short name (a CSV column value).
    pub name: String,
    /// The configuration of its trials, but for the seed.
    pub config: TrialConfig,
    /// What the paper reports for this arm, as text.
    pub paper: String,
    /// The paper's final medians (train, test), where it gives them.
    pub paper_medians: (Option<f64>, Option<f64>),
}

/// An experiment: its arms, all run on the same trial seeds (paired comparison).
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Its name (`exp1` …; file names and CSV rows carry it).
    pub name: String,
    /// What it compares.
    pub title: String,
    /// Trials per arm.
    pub trials: usize,
    /// The arms.
    pub arms: Vec<Arm>,
}

/// The summary of one arm over its trials.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ArmSummary {
    /// Experiment name.
    pub experiment: String,
    /// Arm name.
    pub arm: String,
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
    /// (`crate::paired`; `None` for a random arm or where no such arm ran).
    #[serde(default)]
    pub paired_vs_random: Option<crate::paired::PairedDifference>,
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
        left_above_right_share: crate::weights::left_above_right_share(&comparisons),
        paired_vs_random: None,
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

/// How the trials of an experiment run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Trials run at the same time.
    pub jobs: usize,
    /// Only these (arm, trial) pairs (a shard's share, `crate::shard`); `None`: every pair.
    pub only: Option<Vec<(usize, usize)>>,
    /// Call the parts in this process instead of as processes.
    pub in_process: bool,
    /// Continue saved trials instead of starting over; a trial with a record
    /// (`trials/<stem>.json`) is not run again.
    pub resume: bool,
    /// Print a progress line per finished trial.
    pub progress: bool,
}

/// The key of trial `t` of arm `a` of `exp`.
pub fn trial_key(exp: &Experiment, a: usize, t: usize) -> TrialKey {
    TrialKey {
        experiment: exp.name.clone(),
        arm: exp.arms[a].name.clone(),
        trial: t,
    }
}

/// The configuration of trial `t` of an arm: the arm's, with seed `seed + t` (trial `t` has the
/// same seed in every arm).
pub fn trial_config(arm: &Arm, t: usize) -> TrialConfig {
    let mut config = arm.config.clone();
    config.seed = arm.config.seed + t as u64;
    config
}

/// The record of a finished trial in `out`, if it has one; a damaged one is bad input naming it.
pub fn load_record(out: &Path, key: &TrialKey) -> Result<Option<FinishedTrial>> {
    let path = out.join(OutDir::record_path(key));
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let record: FinishedTrial = serde_json::from_str(&text).map_err(|e| {
        InputError(format!(
            "{}: not a finished trial's record ({e})",
            path.display()
        ))
    })?;
    Ok(Some(record))
}

/// Run every arm's trials of `exp` (or those of `opts.only`), in parallel, saving as they go and
/// writing each trial's weight files and record when it ends; the finished trials per arm, in
/// trial order.
pub fn run_experiment(
    exp: &Experiment,
    out: &OutDir,
    opts: &RunOptions,
) -> Result<Vec<Vec<FinishedTrial>>> {
    let jobs: Vec<(usize, usize)> = match &opts.only {
        Some(pairs) => pairs.clone(),
        None => (0..exp.arms.len())
            .flat_map(|a| (0..exp.trials).map(move |t| (a, t)))
            .collect(),
    };
    let mut worlds = Vec::new();
    for (a, arm) in exp.arms.iter().enumerate() {
        worlds.push(if jobs.iter().any(|&(b, _)| b == a) {
            Some(World::load(&arm.config).with_context(|| format!("arm {}", arm.name))?)
        } else {
            None
        });
    }
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FinishedTrial>>> = Mutex::new(vec![None; jobs.len()]);
    let first_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let started = Instant::now();
    let bar = if opts.progress {
        let bar = indicatif::ProgressBar::new(jobs.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} trials, {elapsed} (eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(exp.name.clone());
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            scope.spawn(|| loop {
                if first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    return;
                }
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(&(a, t)) = jobs.get(i) else { return };
                let arm = &exp.arms[a];
                let key = trial_key(exp, a, t);
                let config = trial_config(arm, t);
                let outcome = (|| -> Result<FinishedTrial> {
                    if opts.resume {
                        if let Some(record) = load_record(out.root(), &key)? {
                            return Ok(record);
                        }
                    }
                    let world = worlds[a].as_ref().context("the arm's map was not loaded")?;
                    let mut state = start_state(world, &config, &key, Some(out), opts.resume)?;
                    if state.finished() {
                        // Saved whole but not recorded (ended between the two): make sure every
                        // row of it is in iterations.csv.
                        crate::runner::save(world, Some(out), &key, &state)?;
                    } else {
                        if opts.in_process {
                            run_in_process(world, &mut state, &key, Some(out))?;
                        } else {
                            run_over_ipc(world, &mut state, &key, Some(out))?;
                        }
                    }
                    let comparison = finish_trial(world, &state, &key, Some(out))?;
                    let record = FinishedTrial::of(t, &state, comparison);
                    out.write_json(&OutDir::record_path(&key).to_string_lossy(), &record)?;
                    Ok(record)
                })();
                match outcome {
                    Ok(trial) => {
                        let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                        if opts.progress {
                            let f =
                                |e: Option<f64>| e.map(|x| format!("{x:.3}")).unwrap_or("-".into());
                            eprintln!(
                                "[{}] {n}/{} {} trial {t}: train {} test {} ({:.0} s)",
                                exp.name,
                                jobs.len(),
                                arm.name,
                                f(trial.train_errors.last().copied().flatten()),
                                f(trial.test_errors.last().copied().flatten()),
                                started.elapsed().as_secs_f64()
                            );
                        }
                        if let Ok(mut r) = results.lock() {
                            r[i] = Some(trial);
                        }
                    }
                    Err(e) => {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e.context(format!("{} trial {t}", key.stem())));
                        }
                        return;
                    }
                }
            });
        }
    });
    bar.finish();
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let flat = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a trial thread panicked"))?;
    let mut per_arm: Vec<Vec<FinishedTrial>> = vec![Vec::new(); exp.arms.len()];
    for ((a, _), s) in jobs.iter().zip(flat) {
        per_arm[*a].push(s.context("a trial finished without a result")?);
    }
    for trials in &mut per_arm {
        trials.sort_by_key(|t| t.trial);
    }
    Ok(per_arm)
}
