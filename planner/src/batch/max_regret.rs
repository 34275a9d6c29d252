//! The `max-regret` rule's batch: only the pairs that could hold the largest relative regret
//! of each task's reference path are planned (branch and bound), the rest proven below it.

use rayon::prelude::*;

use super::descent::descend;
use super::planner::{BatchPlanner, BatchPlans};
use super::pool::PlannerPool;
use super::pricing::reference_and_heuristic;
use super::references::reference_edges;
use crate::lattice::{Task, VertexId};
use crate::search::{BatchPlan, LaneProof, PlanError};

/// Pairs in the first round of [`BatchPlanner::plan_max_regret`]'s second part, and in a round
/// after one that raised the largest regret known (which is brought up to date between rounds;
/// the pairs of a round are searched in parallel under the largest known when it starts).
pub(super) const REGRET_ROUND: usize = 16;

/// The most pairs in a round: a round that did not raise the largest regret is followed by one
/// twice as long, up to this.
pub(super) const REGRET_ROUND_MAX: usize = 64;

/// How far below the largest regret found a pair's regret must be proven before
/// [`BatchPlanner::plan_max_regret`] leaves it unplanned, as a fraction of that regret; and
/// at least [`REGRET_FLOOR`]. Every pair within this margin of the largest regret is planned
/// exactly: the selection's ties, within `1e-12 · max(1, largest)` of it, are well inside.
pub const REGRET_MARGIN: f64 = 1e-9;

/// The least margin of [`REGRET_MARGIN`], for regrets near 0 (absolute).
pub const REGRET_FLOOR: f64 = 1e-10;

/// The regret below which a pair may be left unplanned when `best` is the largest found.
pub(super) fn prune_below(best: f64) -> f64 {
    (best - (REGRET_MARGIN * best).max(REGRET_FLOOR)).max(0.0)
}

/// The relative regret `C(R) / C(P*) − 1` of a path `R` of cost `cost` against the cheapest
/// path's cost `optimal` (`max-regret`'s score of a sample; 0 when the cheapest costs nothing).
pub fn relative_regret(cost: f64, optimal: f64) -> f64 {
    if optimal > 0.0 {
        (cost / optimal - 1.0).max(0.0)
    } else {
        0.0
    }
}

impl BatchPlanner {
    /// [`BatchPlanner::plan`] for the `max-regret` rule: `references[t]` is task `t`'s
    /// reference path `R_t` (the robot's current path, start to goal), and a pair may be left
    /// unplanned ([`BatchPlan::path`] `None`, its cost a lower bound) once its relative regret
    /// [`relative_regret`]`(C(R_t, w_v, u_v), C(P*))` is proven [`REGRET_MARGIN`] (at least
    /// [`REGRET_FLOOR`]) below the largest regret known. So the pairs of the largest regret,
    /// and every pair within the margin of it, are always planned, and the largest regret of
    /// each task's planned pairs is its true largest whenever that could be the batch's. Which
    /// pairs are planned depends on the request alone (not on the threads). A pair left
    /// unplanned by a task's proof of many pairs at once counts no expansions: the proof's are
    /// counted on the task's first pair in it. A reference that is not a lattice path from its
    /// task's start to its goal fails the whole batch, naming the task.
    pub fn plan_max_regret(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        references: &[&[VertexId]],
    ) -> Result<BatchPlans, PlanError> {
        let (edges, into) = match self.start_with_references(weights, tasks, references, true)? {
            Ok(started) => started,
            Err(answered) => return Ok(answered),
        };
        let vectors = weights.len();
        let (costs, lower, width) = (&self.costs[..vectors], &self.lower, self.width);
        self.heuristics.resize_with(tasks.len(), Vec::new);
        let heuristics = &mut self.heuristics[..tasks.len()];
        let pool = PlannerPool::new(&self.lattice, &mut self.planners);
        // First, per task: the reference's cost under each vector, the shared heuristic, and
        // regrets each pair has at least, against two paths that cost each vector at least its
        // cheapest: the cheapest under the least costs, and the path of the task's pair of the
        // largest upper bound `C(R) / h(start) − 1` on its regret, planned exactly (searched
        // below the reference's cost, which bounds the cheapest).
        let least_costs = &self.least;
        let bounds: Vec<TaskBound> = heuristics
            .par_iter_mut()
            .zip(tasks.par_iter().zip(edges.par_iter()))
            .with_max_len(1)
            .map(|(h, (task, e))| {
                let e = match e {
                    Ok(e) => e,
                    Err(refused) => return TaskBound::refused(refused.clone()),
                };
                let mut planner = pool.take();
                let reference =
                    reference_and_heuristic(costs, e, &into, lower, width, task, h, &mut planner);
                let from = h[task.start as usize];
                let upper: Vec<f64> = reference
                    .iter()
                    .map(|&c| if from > 0.0 { c / from } else { f64::INFINITY })
                    .collect();
                let mut least = vec![0.0; costs.len()];
                if let Some((path, _)) = descend(&self.lattice, least_costs, h, task, f64::INFINITY)
                {
                    raise_regrets(&mut least, costs, &reference, &path);
                }
                let first = (0..upper.len())
                    .max_by(|&x, &y| upper[x].total_cmp(&upper[y]).then(y.cmp(&x)))
                    .unwrap_or(0);
                let plan = planner.plan_priced_below(&costs[first], task, h, reference[first]);
                if let Ok(BatchPlan {
                    path: Some(path), ..
                }) = &plan
                {
                    if let Ok(found) = reference_edges(&self.lattice, task, path) {
                        raise_regrets(&mut least, costs, &reference, &found);
                    }
                }
                TaskBound {
                    reference,
                    upper,
                    least,
                    first: Some((first, plan)),
                    refused: None,
                }
            })
            .collect();
        let heuristics = &*heuristics;
        let mut largest = 0.0f64;
        let mut out: Vec<Vec<Option<Result<BatchPlan, PlanError>>>> =
            (0..vectors).map(|_| vec![None; tasks.len()]).collect();
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        for (t, b) in bounds.iter().enumerate() {
            if let Some(e) = &b.refused {
                (0..vectors).for_each(|v| out[v][t] = Some(Err(e.clone())));
                continue;
            }
            let Some((first, plan)) = &b.first else {
                continue;
            };
            if let Ok(p) = plan {
                largest = largest.max(relative_regret(b.reference[*first], p.cost));
            }
            largest = b.least.iter().copied().fold(largest, f64::max);
            out[*first][t] = Some(plan.clone());
            pairs.extend((0..vectors).filter(|v| v != first).map(|v| (v, t)));
        }
        // Then every other pair, the largest known regret first, in rounds: the pairs of a
        // round are searched in parallel under the largest regret known when it starts, so the
        // answer does not depend on the threads.
        pairs.sort_by(|&(va, ta), &(vb, tb)| {
            let (a, b) = (&bounds[ta], &bounds[tb]);
            (b.least[vb].total_cmp(&a.least[va]))
                .then(b.upper[vb].total_cmp(&a.upper[va]))
                .then((ta, va).cmp(&(tb, vb)))
        });
        let mut best = largest;
        let (mut done, mut round) = (0, REGRET_ROUND);
        let (mut lane_expanded, mut lanes_done) = (Vec::new(), false);
        while done < pairs.len() {
            if done > 0 && !lanes_done {
                // after the first round, the pairs left of each task in one proof
                lanes_done = true;
                lane_expanded = prove_lanes(
                    &pool,
                    &self.side_by_side,
                    tasks,
                    heuristics,
                    &bounds,
                    &pairs[done..],
                    prune_below(best),
                    &mut out,
                );
                let left: Vec<(usize, usize)> = pairs[done..]
                    .iter()
                    .copied()
                    .filter(|&(v, t)| out[v][t].is_none())
                    .collect();
                pairs.truncate(done);
                pairs.extend(left);
                continue;
            }
            let part = &pairs[done..(done + round).min(pairs.len())];
            done += part.len();
            let below = prune_below(best);
            let searched: Vec<Result<BatchPlan, PlanError>> = part
                .par_iter()
                .with_max_len(1)
                .map(|&(v, t)| {
                    let cap = bounds[t].cap(v, below);
                    pool.take()
                        .plan_priced(&costs[v], &tasks[t], &heuristics[t], cap)
                })
                .collect();
            let before = best;
            for (&(v, t), plan) in part.iter().zip(searched) {
                if let Ok(p @ BatchPlan { path: Some(_), .. }) = &plan {
                    best = best.max(relative_regret(bounds[t].reference[v], p.cost));
                }
                out[v][t] = Some(plan);
            }
            // a round that raised the largest regret is followed by a short one, so that the
            // raise prunes soon; one that did not, by one twice as long
            round = if best > before {
                REGRET_ROUND
            } else {
                (2 * round).min(REGRET_ROUND_MAX)
            };
        }
        for (t, counted) in lane_expanded.into_iter().enumerate() {
            if let Some((v, expanded)) = counted {
                if let Some(Ok(p)) = &mut out[v][t] {
                    p.expanded += expanded;
                }
            }
        }
        Ok(out
            .into_iter()
            .map(|per_task| {
                per_task
                    .into_iter()
                    .map(|p| {
                        p.unwrap_or(Err(PlanError::Weights("internal: a pair left out".into())))
                    })
                    .collect()
            })
            .collect())
    }
}

/// What [`BatchPlanner::plan_max_regret`] keeps of a task between its two rounds.
pub(super) struct TaskBound {
    /// `C(R_t, w_v, u_v)` per vector.
    pub(super) reference: Vec<f64>,
    /// The upper bound `C(R_t) / h(start)` on `1 +` the regret, per vector.
    pub(super) upper: Vec<f64>,
    /// A lower bound on the regret, per vector: against the path planned first.
    pub(super) least: Vec<f64>,
    /// The vector planned first and its plan.
    pub(super) first: Option<(usize, Result<BatchPlan, PlanError>)>,
    /// Why every search of the task is refused (a start or goal off the lattice or blocked).
    pub(super) refused: Option<PlanError>,
}

impl TaskBound {
    /// The cap of vector `v`'s search when regrets below `below` may be left unplanned:
    /// `C(P*) ≥ C(R) / (1 + below)` proves `C(R) / C(P*) − 1 ≤ below`; a pair known to be above
    /// it is planned outright.
    pub(super) fn cap(&self, v: usize, below: f64) -> f64 {
        if self.least[v] > below {
            f64::INFINITY
        } else {
            self.reference[v] / (1.0 + below)
        }
    }

    pub(super) fn refused(e: PlanError) -> Self {
        Self {
            reference: Vec::new(),
            upper: Vec::new(),
            least: Vec::new(),
            first: None,
            refused: Some(e),
        }
    }
}

/// [`BatchPlanner::plan_max_regret`]'s proofs of many pairs at once: for each task, one proof
/// ([`Planner::prove_lanes`]) of its pairs among `left` whose regret is not yet known to be
/// above `below`, each capped at `C(R) / (1 + below)`; the pairs it proves below are left
/// unplanned in `out` (their cost the cap, or `h(start)` if more), the others stay to be
/// searched. Per task, the vector and the vertices expanded to count on its plan.
#[allow(clippy::too_many_arguments)]
pub(super) fn prove_lanes(
    pool: &PlannerPool<'_>,
    side_by_side: &[f64],
    tasks: &[Task],
    heuristics: &[Vec<f64>],
    bounds: &[TaskBound],
    left: &[(usize, usize)],
    below: f64,
    out: &mut [Vec<Option<Result<BatchPlan, PlanError>>>],
) -> Vec<Option<(usize, usize)>> {
    let vectors = out.len();
    let mut caps = vec![vec![f64::INFINITY; vectors]; tasks.len()];
    for &(v, t) in left {
        caps[t][v] = bounds[t].cap(v, below);
    }
    let proofs: Vec<Option<LaneProof>> = caps
        .par_iter()
        .zip(tasks.par_iter().zip(heuristics))
        .with_max_len(1)
        .map(|(caps, (task, h))| {
            (task.start != task.goal && caps.iter().any(|c| c.is_finite()))
                .then(|| pool.take().prove_lanes(side_by_side, task, h, caps))
        })
        .collect();
    let mut counted = vec![None; tasks.len()];
    for (t, (proof, caps)) in proofs.into_iter().zip(&caps).enumerate() {
        let Some(proof) = proof else {
            continue;
        };
        let from = heuristics[t][tasks[t].start as usize];
        counted[t] = caps
            .iter()
            .position(|c| c.is_finite())
            .map(|v| (v, proof.expanded));
        for (v, (&cap, &found)) in caps.iter().zip(&proof.below).enumerate() {
            if cap.is_finite() && !found {
                out[v][t] = Some(Ok(BatchPlan {
                    path: None,
                    cost: cap.max(from),
                    expanded: 0,
                }));
            }
        }
    }
    counted
}

/// `regrets[v]` raised to the regret of the reference (cost `reference[v]`) against `path`
/// (its edges) under each vector's `costs[v]`: the cheapest path costs no more than `path`.
pub(super) fn raise_regrets(
    regrets: &mut [f64],
    costs: &[Vec<f64>],
    reference: &[f64],
    path: &[usize],
) {
    for ((r, c), &cost) in regrets.iter_mut().zip(costs).zip(reference) {
        *r = r.max(relative_regret(cost, path.iter().map(|&e| c[e]).sum()));
    }
}
