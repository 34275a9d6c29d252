//! Running an experiment: every arm's trials, many in parallel, each saved as it goes and its
//! record written when it ends.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};

use super::arms::{trial_config, trial_key, Experiment};
use super::summary::FinishedTrial;
use crate::exit::InputError;
use crate::results::{finish_trial, OutDir, TrialKey};
use crate::runner::{run_in_process, run_over_ipc, start_state};
use crate::trial::World;

/// How the trials of an experiment run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Trials run at the same time.
    pub jobs: usize,
    /// Only these (arm, trial) pairs (a shard's share, `crate::experiment::shard`); `None`: every pair.
    pub only: Option<Vec<(usize, usize)>>,
    /// Call the parts in this process instead of as processes.
    pub in_process: bool,
    /// Continue saved trials instead of starting over; a trial with a record
    /// (`trials/<stem>.json`) is not run again.
    pub resume: bool,
    /// Print a progress line per finished trial.
    pub progress: bool,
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
