//! `orchestrator compare DIR`: two arms of an experiment folder, trial against trial on the
//! same seeds: the paired differences of their errors at chosen iterations, their median with
//! a bootstrap interval, and the Wilcoxon signed-rank test with its effect size.

use std::path::Path;

use anyhow::Result;
use lfc_shared::stats::{bootstrap_median_interval, median, signed_rank, SignedRank};
use rand::{Rng, SeedableRng};

use crate::exit::InputError;
use crate::experiment::plan::read_folder_config;
use crate::experiment::{load_record, trial_key, Experiment, FinishedTrial};

/// Bootstrap resamples of each interval (drawn from a fixed seed: the same folder gives the
/// same interval).
pub const RESAMPLES: usize = 10_000;

/// The interval's level.
pub const LEVEL: f64 = 0.95;

/// One row: arm `a` against arm `b` at iteration `k`, on the training or the test tasks.
#[derive(Debug, Clone)]
pub struct PairedRow {
    /// The arm compared.
    pub arm: String,
    /// The arm it is compared with.
    pub against: String,
    /// The iteration.
    pub k: usize,
    /// `train` or `test`.
    pub tasks: &'static str,
    /// Pairs (trials of the same seed in both arms, with both errors measured).
    pub pairs: usize,
    /// Median of `error(arm) − error(against)`.
    pub median: f64,
    /// Its bootstrap interval.
    pub interval: (f64, f64),
    /// Pairs in which the arm's error is lower.
    pub better: usize,
    /// Pairs in which it is higher.
    pub worse: usize,
    /// The signed-rank test of the differences.
    pub test: SignedRank,
}

/// The finished trials of arm `a` of `exp` in `dir`.
fn trials_of(dir: &Path, exp: &Experiment, a: usize) -> Result<Vec<FinishedTrial>> {
    let mut out = Vec::new();
    for t in 0..exp.trials {
        if let Some(r) = load_record(dir, &trial_key(exp, a, t))? {
            out.push(r);
        }
    }
    Ok(out)
}

/// The experiments of the folder `dir`'s plan.
fn experiments_of(dir: &Path) -> Result<Vec<Experiment>> {
    let config = read_folder_config(dir)?.ok_or_else(|| {
        InputError(format!(
            "{}: no experiment here (no config.json)",
            dir.display()
        ))
    })?;
    let plan = config.experiments.ok_or_else(|| {
        InputError(format!(
            "{}: not an experiment folder (a run folder has one arm; compare two arms of an experiment)",
            dir.display()
        ))
    })?;
    Ok(plan.experiments())
}

/// The arms of `experiments`, as a list for messages.
fn arm_list(experiments: &[Experiment]) -> String {
    experiments
        .iter()
        .flat_map(|e| {
            e.arms
                .iter()
                .map(move |a| format!("{} ({})", a.name, e.name))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The experiment of `experiments` with an arm named `name`, and the arm's index.
fn find_arm<'a>(experiments: &'a [Experiment], name: &str) -> Option<(&'a Experiment, usize)> {
    experiments
        .iter()
        .find_map(|e| Some((e, e.arms.iter().position(|a| a.name == name)?)))
}

/// Compare the arms `pairs` (`(arm, against)` by name) of the experiment folder `dir` at the
/// iterations `at` (`None`: each trial's last); with `other`, each `against` arm is taken from
/// that folder (a second run of the same experiment file).
pub fn compare(
    dir: &Path,
    other: Option<&Path>,
    pairs: &[(String, String)],
    at: &[Option<usize>],
) -> Result<Vec<PairedRow>> {
    let experiments = experiments_of(dir)?;
    let other_dir = other.unwrap_or(dir);
    let others = match other {
        Some(o) => experiments_of(o)?,
        None => experiments.clone(),
    };
    let mut rows = Vec::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for (arm, against) in pairs {
        let (a, b) = (find_arm(&experiments, arm), find_arm(&others, against));
        let ((exp, i), (exp_b, j)) = match (a, b) {
            (Some(x), Some(y)) if x.0.name == y.0.name => (x, y),
            (Some(_), Some(_)) => {
                return Err(InputError(format!(
                    "{}: arms {arm} and {against} are not of one experiment; the arms there: {}",
                    dir.display(),
                    arm_list(&experiments)
                ))
                .into())
            }
            (None, _) => {
                return Err(InputError(format!(
                    "{}: no arm {arm}; the arms there: {}",
                    dir.display(),
                    arm_list(&experiments)
                ))
                .into())
            }
            (_, None) => {
                return Err(InputError(format!(
                    "{}: no arm {against}; the arms there: {}",
                    other_dir.display(),
                    arm_list(&others)
                ))
                .into())
            }
        };
        let (mine, theirs) = (trials_of(dir, exp, i)?, trials_of(other_dir, exp_b, j)?);
        let matched: Vec<(&FinishedTrial, &FinishedTrial)> = mine
            .iter()
            .filter_map(|t| {
                theirs
                    .iter()
                    .find(|b| b.trial == t.trial && b.seed == t.seed)
                    .map(|b| (t, b))
            })
            .collect();
        if matched.is_empty() {
            return Err(InputError(format!(
                "{}: arms {arm} and {against} share no finished trial of the same seed (each has {} and {} finished)",
                dir.display(),
                mine.len(),
                theirs.len()
            ))
            .into());
        }
        for &k in at {
            for (tasks, train) in [("train", true), ("test", false)] {
                let errors = |t: &FinishedTrial| {
                    let e = if train {
                        &t.train_errors
                    } else {
                        &t.test_errors
                    };
                    let at = k.unwrap_or(e.len().saturating_sub(1));
                    e.get(at).copied().flatten()
                };
                let d: Vec<f64> = matched
                    .iter()
                    .filter_map(|(a, b)| Some(errors(a)? - errors(b)?))
                    .collect();
                if d.is_empty() {
                    continue;
                }
                let interval =
                    bootstrap_median_interval(&d, LEVEL, RESAMPLES, |n| rng.random_range(0..n));
                let last = matched[0].0.train_errors.len().saturating_sub(1);
                rows.push(PairedRow {
                    arm: arm.clone(),
                    against: against.clone(),
                    k: k.unwrap_or(last),
                    tasks,
                    pairs: d.len(),
                    median: median(&d),
                    interval,
                    better: d.iter().filter(|x| **x < 0.0).count(),
                    worse: d.iter().filter(|x| **x > 0.0).count(),
                    test: signed_rank(&d),
                });
            }
        }
    }
    Ok(rows)
}

/// The pairs of `--against ARM`: every other arm of its experiment against it.
pub fn against_all(dir: &Path, reference: &str) -> Result<Vec<(String, String)>> {
    let experiments = experiments_of(dir)?;
    let (exp, _) = find_arm(&experiments, reference).ok_or_else(|| {
        InputError(format!(
            "{}: --against {reference}: no such arm; the arms there: {}",
            dir.display(),
            arm_list(&experiments)
        ))
    })?;
    Ok(exp
        .arms
        .iter()
        .filter(|a| a.name != reference)
        .map(|a| (a.name.clone(), reference.to_string()))
        .collect())
}
