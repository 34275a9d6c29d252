//! The paper's three experiments (SPEC §9): their arms, many trials in parallel, and the
//! table of final errors beside the paper's numbers.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::config::{Selection, TrialConfig, UserSpec};
use crate::results::{OutDir, TrialKey};
use crate::runner::{run_in_process, run_over_ipc, start_state, World};
use crate::stats::median_quartiles;
use crate::trial::TrialState;
use crate::weights::{arm_figures, finish_trial, Comparison};

/// What an experiment keeps of a finished trial for its summary: the errors per iteration and
/// how the learned weights compare with the hidden ones. Not the whole state (its weights and
/// corrections are on disk): an experiment of 1,000 trials keeps a few hundred bytes a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedTrial {
    /// The trial's seed.
    pub seed: u64,
    /// Training error after each iteration `0..=K` (`None` where it was not measured).
    pub train_errors: Vec<Option<f64>>,
    /// Test error after each iteration `0..=K`.
    pub test_errors: Vec<Option<f64>>,
    /// Its learned weights against the hidden ones.
    pub comparison: Comparison,
}

impl FinishedTrial {
    /// What the summary needs of `state`.
    pub fn of(state: &TrialState, comparison: Comparison) -> Self {
        Self {
            seed: state.config.seed,
            train_errors: state.records.iter().map(|r| r.train_error).collect(),
            test_errors: state.records.iter().map(|r| r.test_error).collect(),
            comparison,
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
    /// `exp1`, `exp2` or `exp3`.
    pub name: String,
    /// What it compares.
    pub title: String,
    /// The arms.
    pub arms: Vec<Arm>,
}

fn arm(
    name: &str,
    base: &TrialConfig,
    f: impl FnOnce(&mut TrialConfig),
    paper: &str,
    medians: (Option<f64>, Option<f64>),
) -> Arm {
    let mut config = base.clone();
    f(&mut config);
    Arm {
        name: name.into(),
        config,
        paper: paper.into(),
        paper_medians: medians,
    }
}

/// The pool of exp5's `-pool` arms: 40 candidate tasks of the robot's own choosing.
pub const EXP5_POOL: usize = 40;

/// The experiments of a preset (`exp1`, `exp2`, `exp3`, `exp5` or `all`; `all` is the paper's
/// three) on top of `base` (map,
/// iterations, test tasks, constraints, ε and timeouts come from it).
pub fn preset(name: &str, base: &TrialConfig) -> Result<Vec<Experiment>> {
    let optimal = UserSpec::Simulated(user_sim::UserKind::Optimal);
    let exp1 = Experiment {
        name: "exp1".into(),
        title: "generalisation: λ = 0, 0.5, 0.99 (optimal user, 5 training tasks)".into(),
        arms: [
            (0.0, "lambda0", "train 0.09", (Some(0.09), None)),
            (0.5, "lambda0.5", "train 0.01", (Some(0.01), None)),
            (
                0.99,
                "lambda0.99",
                "worse than λ = 0.5 on both",
                (None, None),
            ),
        ]
        .into_iter()
        .map(|(l, n, p, m)| {
            arm(
                n,
                base,
                |c| {
                    c.lambda = l;
                    c.train = 5;
                    c.method = learner::Method::Dual;
                    c.user = optimal.clone();
                },
                p,
                m,
            )
        })
        .collect(),
    };
    let exp2 = Experiment {
        name: "exp2".into(),
        title: "naive baseline vs the QP (λ = 0.5, optimal user, 10 training tasks)".into(),
        arms: vec![
            arm(
                "naive",
                base,
                |c| {
                    c.method = learner::Method::Naive;
                    c.train = 10;
                    c.user = optimal.clone();
                },
                "0.19 / 0.41",
                (Some(0.19), Some(0.41)),
            ),
            arm(
                "qp",
                base,
                |c| {
                    c.method = learner::Method::Dual;
                    c.lambda = 0.5;
                    c.train = 10;
                    c.user = optimal.clone();
                },
                "0.06 / 0.07",
                (Some(0.06), Some(0.07)),
            ),
        ],
    };
    let exp3 = Experiment {
        name: "exp3".into(),
        title: "user types: optimal vs uniform (λ = 0.5, 10 training tasks)".into(),
        arms: [
            (
                user_sim::UserKind::Optimal,
                "0.01 / 0.02, 42 % at train 0",
                (Some(0.01), Some(0.02)),
            ),
            (
                user_sim::UserKind::Uniform,
                "0.02 / 0.03, 31 % at train 0",
                (Some(0.02), Some(0.03)),
            ),
        ]
        .into_iter()
        .map(|(kind, paper, medians)| {
            arm(
                kind.name(),
                base,
                |c| {
                    c.method = learner::Method::Dual;
                    c.lambda = 0.5;
                    c.train = 10;
                    c.user = UserSpec::Simulated(kind);
                },
                paper,
                medians,
            )
        })
        .collect(),
    };
    // Active selection (issue 20): every rule of `--select`, on the training tasks and on a pool
    // of 40 tasks of the robot's own choosing, for the optimal and the uniform user; exp2's QP
    // setting otherwise. Arms `<user>-<rule>` and `<user>-<rule>-pool`.
    let exp5 = Experiment {
        name: "exp5".into(),
        title: "active selection: each --select rule, with and without a pool of 40 (λ = 0.5, 10 training tasks)".into(),
        arms: [user_sim::UserKind::Optimal, user_sim::UserKind::Uniform]
            .into_iter()
            .flat_map(|kind| {
                [
                    Selection::Random,
                    Selection::RoundRobin,
                    Selection::Disagreement,
                    Selection::MaxRegret,
                    Selection::Coverage,
                    Selection::Oracle,
                ]
                .into_iter()
                .flat_map(move |rule| [None, Some(EXP5_POOL)].map(|pool| (kind, rule, pool)))
            })
            .map(|(kind, rule, pool)| {
                let name = match pool {
                    Some(_) => format!("{}-{}-pool", kind.name(), rule.name()),
                    None => format!("{}-{}", kind.name(), rule.name()),
                };
                arm(
                    &name,
                    base,
                    |c| {
                        c.method = learner::Method::Dual;
                        c.lambda = 0.5;
                        c.train = 10;
                        c.user = UserSpec::Simulated(kind);
                        c.select = rule;
                        c.query_pool = pool;
                    },
                    "-",
                    (None, None),
                )
            })
            .collect(),
    };
    Ok(match name {
        "exp1" => vec![exp1],
        "exp2" => vec![exp2],
        "exp3" => vec![exp3],
        "exp5" => vec![exp5],
        "all" => vec![exp1, exp2, exp3],
        other => {
            return Err(crate::exit::InputError(format!(
                "--preset {other}: expected exp1, exp2, exp3, exp5 or all"
            ))
            .into())
        }
    })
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
        trial_weights: trials
            .iter()
            .enumerate()
            .map(|(i, t)| TrialWeights {
                trial: i,
                seed: t.seed,
                comparison: t.comparison.clone(),
            })
            .collect(),
    }
}

/// How the trials of an experiment run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Trials per arm.
    pub trials: usize,
    /// Trials run at the same time.
    pub jobs: usize,
    /// Seed of trial 0; trial t uses `seed + t` (the same in every arm).
    pub seed: u64,
    /// Call the parts in this process instead of as processes.
    pub in_process: bool,
    /// Continue saved trials instead of starting over.
    pub resume: bool,
    /// Print a progress line per finished trial.
    pub progress: bool,
}

/// Run every arm's trials of `exp` (in parallel), saving as they go and writing each trial's
/// weight files when it ends; the finished trials per arm, in trial order.
pub fn run_experiment(
    exp: &Experiment,
    world: &World,
    out: &OutDir,
    opts: &RunOptions,
) -> Result<Vec<Vec<FinishedTrial>>> {
    let jobs: Vec<(usize, usize)> = (0..exp.arms.len())
        .flat_map(|a| (0..opts.trials).map(move |t| (a, t)))
        .collect();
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
                let key = TrialKey {
                    experiment: exp.name.clone(),
                    arm: arm.name.clone(),
                    trial: t,
                };
                let mut config = arm.config.clone();
                config.seed = opts.seed + t as u64;
                let outcome = (|| -> Result<FinishedTrial> {
                    let mut state = start_state(world, &config, &key, Some(out), opts.resume)?;
                    if !state.finished() {
                        if opts.in_process {
                            run_in_process(world, &mut state, &key, Some(out))?;
                        } else {
                            run_over_ipc(world, &mut state, &key, Some(out))?;
                        }
                    }
                    let comparison = finish_trial(world, &state, &key, Some(out))?;
                    Ok(FinishedTrial::of(&state, comparison))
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
    Ok(per_arm)
}
