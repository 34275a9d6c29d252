//! Which task to present (Algorithm 1, line 5): the rules of `--select` over the candidates in
//! play (the training tasks, or the `--query-pool` tasks). The presented path is always the
//! candidate's optimal path under the current weights: the person corrects what the robot
//! believes.
//!
//! - `random`: uniformly at random, from the trial seed and `k` only (a resumed trial picks the
//!   same task; the paper's rule);
//! - `round-robin`: the next candidate in play after the one presented last;
//! - `coverage`: the most cells of the current path that no earlier presented path or
//!   correction touched;
//! - `disagreement`: the most of the learner's weight samples (`SAMPLE`) that prefer another
//!   path to the current one, a path cheaper under the sample (`PLAN_BATCH`'s disagreement
//!   rule: a search per pair that stops at the first such path, or once it proves the current
//!   path optimal); 0 when every sample agrees with every current path;
//! - `max-regret`: the largest relative regret `C(P, w_s, u_s) / C(P*_s, w_s, u_s) − 1` of the
//!   current path `P` under some sample `s` (the planner plans only the pairs that could hold
//!   the largest: `PLAN_BATCH`'s max-regret rule, branch and bound);
//! - `oracle`: the largest relative error under the user's hidden truth (`SCORE`): a diagnostic
//!   upper bound.
//!
//! Ties are broken at random from the seed and `k`. A rule with nothing to go on (no samples,
//! every sample agreeing with every current path) falls back to `random` for that iteration,
//! and the record says so.

use std::time::Instant;

use anyhow::{bail, Result};
use planner::Task;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::ports::{BatchRule, PlannedPath};
use super::ports::{Clock, Ports};
use super::state::TrialState;
use crate::config::Selection;
use crate::exit::InputError;

/// The choice of one iteration, as `iterations.csv` records it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Choice {
    /// Index of the chosen candidate (into the training tasks, or the pool).
    pub index: usize,
    /// The rule that chose it (`random` when the configured rule fell back).
    pub by: Selection,
    /// Why the rule fell back, or what it saw.
    pub note: String,
    /// Weight samples drawn for it.
    pub samples: usize,
    /// The samples' mixing diagnostic: mean spread of the cell weights they constrain.
    pub spread: Option<f64>,
    /// The same of the unconstrained perturbations.
    pub prior_spread: Option<f64>,
}

/// The rng of iteration `k`'s random choices: from the seed and `k` only.
fn iteration_rng(seed: u64, k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    rng
}

/// The seed of iteration `k`'s weight samples (a stream of its own).
fn sample_seed(seed: u64, k: usize) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((1u64 << 32) | k as u64);
    rng.next_u64()
}

/// The open candidates with the highest score (scores within 1e-12 of the best, relative),
/// one of them at random.
fn best(open: &[usize], scores: &[f64], rng: &mut ChaCha8Rng) -> usize {
    let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties: Vec<usize> = open
        .iter()
        .zip(scores)
        .filter(|(_, &s)| s >= top - 1e-12 * top.abs().max(1.0))
        .map(|(&i, _)| i)
        .collect();
    ties[rng.random_range(0..ties.len())]
}

/// Choose the candidate of iteration `k` among `open` (indices into `candidates`, non-empty),
/// whose current paths are `paths` (one per candidate).
#[allow(clippy::too_many_arguments)]
pub(crate) fn choose(
    state: &TrialState,
    ports: &mut Ports<'_>,
    clock: &mut Clock,
    k: usize,
    open: &[usize],
    candidates: &[Task],
    paths: &[PlannedPath],
) -> Result<Choice> {
    let config = &state.config;
    let mut rng = iteration_rng(config.seed, k);
    let random = |rng: &mut ChaCha8Rng, note: String| Choice {
        index: open[rng.random_range(0..open.len())],
        by: Selection::Random,
        note,
        ..Choice::default()
    };
    let rule = config.select;
    match rule {
        Selection::Random => Ok(random(&mut rng, String::new())),
        Selection::RoundRobin => {
            let last = state.records.iter().rev().find_map(|r| r.task);
            let next = match last {
                Some(l) => open.iter().copied().find(|&i| i > l).unwrap_or(open[0]),
                None => open[0],
            };
            Ok(Choice {
                index: next,
                by: rule,
                ..Choice::default()
            })
        }
        Selection::Coverage => {
            let scores: Vec<f64> = open
                .iter()
                .map(|&i| state.selection.uncovered(&paths[i].features) as f64)
                .collect();
            let index = best(open, &scores, &mut rng);
            let new = state.selection.uncovered(&paths[index].features);
            Ok(Choice {
                index,
                by: rule,
                note: format!("{new} cells not shown before"),
                ..Choice::default()
            })
        }
        Selection::Oracle => {
            let tasks: Vec<Task> = open.iter().map(|&i| candidates[i]).collect();
            let shown: Vec<Vec<_>> = open.iter().map(|&i| paths[i].vertices.clone()).collect();
            let t = Instant::now();
            let scores = ports.user.score(&tasks, &shown)?;
            clock.user_ms += t.elapsed().as_secs_f64() * 1e3;
            let Some(errors) = scores.filter(|e| e.len() == open.len()) else {
                bail!(InputError(
                    "--select oracle: the user did not score the candidates' paths (it has no hidden truth)".into()
                ));
            };
            let index = best(open, &errors, &mut rng);
            let worst = errors.iter().copied().fold(0.0, f64::max);
            Ok(Choice {
                index,
                by: rule,
                note: format!("relative error {worst:.4}"),
                ..Choice::default()
            })
        }
        Selection::Disagreement | Selection::MaxRegret => {
            let t = Instant::now();
            let drawn = ports.learner.sample(
                config.samples,
                sample_seed(config.seed, k),
                learner::DEFAULT_SAMPLE_SCALE,
            )?;
            clock.learner_ms += t.elapsed().as_secs_f64() * 1e3;
            let set = match drawn {
                Ok(set) if set.drawn > 0 => set,
                Ok(_) => return Ok(random(&mut rng, "fallback: no weight sample".into())),
                Err(e) => return Ok(random(&mut rng, format!("fallback: no samples ({e})"))),
            };
            let (n, m) = (state.w.len(), state.u.len());
            let weights: Vec<(&[f64], &[f64])> = (0..set.drawn)
                .map(|s| (&set.w[s * n..(s + 1) * n], &set.u[s * m..(s + 1) * m]))
                .collect();
            let tasks: Vec<Task> = open.iter().map(|&i| candidates[i]).collect();
            // max-regret needs only the pairs that could hold the largest regret, disagreement
            // only whether each sample prefers another path to the current one
            let current: Vec<&[u32]> = open.iter().map(|&i| paths[i].vertices.as_slice()).collect();
            let batch_rule = if rule == Selection::Disagreement {
                BatchRule::Disagreement
            } else {
                BatchRule::MaxRegret
            };
            let t = Instant::now();
            let plans = ports
                .planner
                .plan_batch(&weights, &tasks, batch_rule, &current)?;
            clock.planner_ms += t.elapsed().as_secs_f64() * 1e3;
            let scores: Vec<f64> = open
                .iter()
                .enumerate()
                .map(|(c, &i)| {
                    let current = &paths[i];
                    if rule == Selection::Disagreement {
                        // the samples with a path cheaper than the current one
                        plans.iter().filter(|p| !p[c].is_pruned()).count() as f64
                    } else {
                        // a pair left unplanned has a regret below the largest: it is not the
                        // largest of a task that could be chosen
                        weights
                            .iter()
                            .zip(&plans)
                            .filter(|(_, p)| !p[c].is_pruned())
                            .map(|((w, u), p)| {
                                planner::relative_regret(current.features.cost(w, u), p[c].cost)
                            })
                            .fold(0.0, f64::max)
                    }
                })
                .collect();
            let spread = (Some(set.spread), Some(set.prior_spread));
            let top = scores.iter().copied().fold(0.0, f64::max);
            let mut choice = if top <= 1e-12 {
                random(
                    &mut rng,
                    format!(
                        "fallback: all {} samples agree with every candidate's current path",
                        set.drawn
                    ),
                )
            } else {
                Choice {
                    index: best(open, &scores, &mut rng),
                    by: rule,
                    note: if rule == Selection::Disagreement {
                        format!("{top:.0} samples prefer another path")
                    } else {
                        format!("regret {top:.4}")
                    },
                    ..Choice::default()
                }
            };
            choice.samples = set.drawn;
            (choice.spread, choice.prior_spread) = spread;
            Ok(choice)
        }
    }
}
