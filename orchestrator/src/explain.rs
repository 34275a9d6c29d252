//! One update taken apart (`orchestrator explain`): what iteration `k`'s correction did to the
//! weights, and why each task whose path got worse under the user's hidden weights did.
//!
//! The trial is run in this process up to iteration `k − 1`, its weights kept, and continued to
//! `k` (a continued trial is the trial run whole). Every
//! training and test task is planned under the weights before and after; a task got worse when
//! its new path costs more under the hidden weights `(w*, u*)` than its old one. The extra
//! hidden cost of such a task splits exactly into the cells part `φ(P')·w* − φ(P)·w*` and the
//! motion part `η(P')·u* − η(P)·u*`.

use anyhow::{Context, Result};
use planner::{PathFeatures, Planner, Task};
use serde::Serialize;

use crate::config::TrialConfig;
use crate::exit::input;
use crate::results::{hidden_of, TrialKey};
use crate::runner::{run_in_process, start_state};
use crate::trial::{TrialState, World};

/// A change of weights smaller than this is no change.
const MOVED: f64 = 1e-9;

/// The cells whose weight moved one way.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CellMoves {
    /// How many.
    pub count: usize,
    /// The sum of their changes.
    pub total: f64,
    /// The largest change (in absolute value).
    pub largest: f64,
}

/// One motion class's weight before and after, and the user's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionMove {
    /// The class's name (`L(1,1)`, …).
    pub name: String,
    /// Its direction: `straight`, `left`, `right`, …
    pub turn: String,
    /// `u_l` before the update.
    pub before: f64,
    /// `u_l` after it.
    pub after: f64,
    /// `u*_l` of the hidden weights.
    pub hidden: f64,
}

/// A task whose path got worse under the hidden weights.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorseTask {
    /// `train` or `test`.
    pub set: &'static str,
    /// Its index among that set's tasks.
    pub index: usize,
    /// Its relative error before the update.
    pub error_before: f64,
    /// Its relative error after.
    pub error_after: f64,
    /// The new path's hidden cost minus the old one's.
    pub extra_cost: f64,
    /// The part of it from the cells: `φ(P')·w* − φ(P)·w*`.
    pub extra_cells: f64,
    /// The part of it from the motions: `η(P')·u* − η(P)·u*`.
    pub extra_motion: f64,
    /// Cells the new path crosses that the old one did not.
    pub new_cells: usize,
    /// For each motion class the path's use changed: its name, and the travel time on it
    /// before and after.
    pub motions: Vec<(String, f64, f64)>,
}

/// Iteration `k`'s update taken apart.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Explained {
    /// The iteration.
    pub iteration: usize,
    /// What happened in it (`corrected`, `accepted`, …).
    pub event: String,
    /// Cells whose weight went down.
    pub lowered: CellMoves,
    /// Cells whose weight went up.
    pub raised: CellMoves,
    /// Every motion class's weight.
    pub motion: Vec<MotionMove>,
    /// Mean relative error over the training tasks before and after (the trial's `train`).
    pub train_error: (f64, f64),
    /// The same over the test tasks.
    pub test_error: (f64, f64),
    /// Tasks whose path got better, the same, worse.
    pub better_same_worse: (usize, usize, usize),
    /// The hidden cost the worse tasks' new paths add, in all, from cells and from motions.
    pub extra_cost: (f64, f64, f64),
    /// The worse tasks, most extra cost first.
    pub worse: Vec<WorseTask>,
}

/// Run `state`'s remaining iterations in this process, without their per-iteration log (the
/// report says what the iterations did).
fn run_quietly(world: &World, state: &mut TrialState, key: &TrialKey) -> Result<()> {
    tracing::subscriber::with_default(tracing::subscriber::NoSubscriber::default(), || {
        run_in_process(world, state, key, None)
    })
}

/// Iteration `k`'s update of the trial `config` describes, taken apart; the user must be a
/// simulated one (its hidden weights are the measure).
pub fn explain(config: &TrialConfig, k: usize) -> Result<Explained> {
    if k == 0 || k > config.iterations {
        return Err(input(format!(
            "--iteration {k}: expected an iteration from 1 to --iterations {}",
            config.iterations
        )));
    }
    let world = World::load(config)?;
    let hidden = hidden_of(&world, config)?.ok_or_else(|| {
        input("explain needs a simulated user: its hidden weights measure the paths")
    })?;
    let key = TrialKey {
        experiment: "explain".into(),
        arm: "explain".into(),
        trial: 0,
    };
    // One trial: run up to iteration k − 1, its weights kept, then continued to k (a trial
    // continued is the trial run whole, tests/tests/resume_exact.rs).
    let mut state = start_state(&world, config, &key, None, false)?;
    state.config.iterations = k - 1;
    run_quietly(&world, &mut state, &key)?;
    let (w0, u0) = (state.w.clone(), state.u.clone());
    state.config.iterations = k;
    run_quietly(&world, &mut state, &key)?;
    let event = state
        .records
        .get(k)
        .map(|r| r.event.to_string())
        .unwrap_or_default();
    let (w1, u1) = (state.w.clone(), state.u.clone());

    let cell_moves = |up: bool| {
        let mut m = CellMoves::default();
        for (a, b) in w0.iter().zip(&w1) {
            let d = b - a;
            if (up && d > MOVED) || (!up && d < -MOVED) {
                m.count += 1;
                m.total += d;
                if d.abs() > m.largest.abs() {
                    m.largest = d;
                }
            }
        }
        m
    };
    let prims = world.lattice.primitives();
    let motion = prims
        .iter()
        .enumerate()
        .map(|(l, c)| MotionMove {
            name: c.name.clone(),
            turn: c.turn().name().into(),
            before: u0[l],
            after: u1[l],
            hidden: hidden.u()[l],
        })
        .collect();

    let mut planner = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let mut plan = |w: &[f64], u: &[f64], t: Task| -> Result<PathFeatures> {
        planner
            .plan(w, u, t.start, t.goal)
            .map(|p| p.features)
            .with_context(|| format!("planning task {t:?}"))
    };
    let (hw, hu) = (hidden.w().to_vec(), hidden.u().to_vec());
    let mut worse = Vec::new();
    let (mut better, mut same) = (0, 0);
    let mut errors = [[Vec::new(), Vec::new()], [Vec::new(), Vec::new()]];
    for (s, (set, tasks)) in [("train", &state.train), ("test", &state.test)]
        .into_iter()
        .enumerate()
    {
        for (index, &task) in tasks.iter().enumerate() {
            let best = plan(&hw, &hu, task)?.cost(&hw, &hu);
            let old = plan(&w0, &u0, task)?;
            let new = plan(&w1, &u1, task)?;
            let error = |f: &PathFeatures| {
                if best > 0.0 {
                    f.cost(&hw, &hu) / best - 1.0
                } else {
                    0.0
                }
            };
            let (before, after) = (error(&old), error(&new));
            errors[s][0].push(before);
            errors[s][1].push(after);
            let cells_cost =
                |f: &PathFeatures| f.env.iter().map(|&(j, l)| hw[j as usize] * l).sum::<f64>();
            let motion_cost =
                |f: &PathFeatures| f.motion.iter().zip(&hu).map(|(t, u)| t * u).sum::<f64>();
            let extra = new.cost(&hw, &hu) - old.cost(&hw, &hu);
            if extra > MOVED * best.max(1.0) {
                let old_cells: std::collections::HashSet<u32> =
                    old.env.iter().map(|&(j, _)| j).collect();
                worse.push(WorseTask {
                    set,
                    index,
                    error_before: before,
                    error_after: after,
                    extra_cost: extra,
                    extra_cells: cells_cost(&new) - cells_cost(&old),
                    extra_motion: motion_cost(&new) - motion_cost(&old),
                    new_cells: new
                        .env
                        .iter()
                        .filter(|(j, _)| !old_cells.contains(j))
                        .count(),
                    motions: prims
                        .iter()
                        .enumerate()
                        .filter(|&(l, _)| (new.motion[l] - old.motion[l]).abs() > MOVED)
                        .map(|(l, c)| (c.name.clone(), old.motion[l], new.motion[l]))
                        .collect(),
                });
            } else if extra < -MOVED * best.max(1.0) {
                better += 1;
            } else {
                same += 1;
            }
        }
    }
    worse.sort_by(|a, b| b.extra_cost.total_cmp(&a.extra_cost));
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let total = |f: fn(&WorseTask) -> f64| worse.iter().map(f).sum::<f64>();
    Ok(Explained {
        iteration: k,
        event,
        lowered: cell_moves(false),
        raised: cell_moves(true),
        motion,
        train_error: (mean(&errors[0][0]), mean(&errors[0][1])),
        test_error: (mean(&errors[1][0]), mean(&errors[1][1])),
        better_same_worse: (better, same, worse.len()),
        extra_cost: (
            total(|t| t.extra_cost),
            total(|t| t.extra_cells),
            total(|t| t.extra_motion),
        ),
        worse,
    })
}
