//! The `disagreement` rule's batch: whether each vector has a path cheaper than the task's
//! reference path, searched only until the first such path or the proof that there is none.

use rayon::prelude::*;

use super::descent::descend;
use super::planner::{vector_major, BatchPlanner, BatchPlans};
use super::pool::PlannerPool;
use super::pricing::reference_and_heuristic;
use crate::lattice::{Task, VertexId};
use crate::search::{BatchPlan, PlanError};

/// How much cheaper than a task's reference path a path must be for
/// [`BatchPlanner::plan_disagreement`] to count its vector as preferring it, relative: more
/// than any rounding of a sum along a path, and the `max-regret` rule's ties (a regret of
/// `1e-12`).
pub const DISAGREEMENT_MARGIN: f64 = 1e-12;

impl BatchPlanner {
    /// [`BatchPlanner::plan`] for the `disagreement` rule: whether each vector prefers another
    /// path to task `t`'s reference path `R_t` (the robot's current path), one that costs less
    /// than `C(R_t, w_v, u_v) / (1 +` [`DISAGREEMENT_MARGIN`]`)`. A pair that does comes back
    /// with such a path (the first found, not necessarily the cheapest) and its cost; a pair
    /// under whose vector `R_t` is optimal (up to the margin) without a path, its cost a lower
    /// bound on the cheapest. Per task: first each vector's walk down the heuristic under its
    /// own costs ([`descend`], capped); then, vector after vector, for a pair whose walk did
    /// not get below its cap, the paths known to the task (the walks, its cheapest under the
    /// least costs, and each path found for an earlier vector) are priced, and only when none
    /// is below the cap is it searched, the search stopping at the first path below the cap or
    /// once it proves there is none ([`Planner::plan_priced_any_below`]). The answer depends on
    /// the request alone (not on the threads). References are checked as
    /// [`BatchPlanner::plan_max_regret`]'s.
    pub fn plan_disagreement(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        references: &[&[VertexId]],
    ) -> Result<BatchPlans, PlanError> {
        let (edges, into) = match self.start_with_references(weights, tasks, references, false)? {
            Ok(started) => started,
            Err(every_pair) => {
                return Ok(self.agreeing_without_path(every_pair, weights, references))
            }
        };
        let vectors = weights.len();
        let (costs, lower, width) = (&self.costs[..vectors], &self.lower, self.width);
        let (lattice, least_costs) = (&self.lattice, &self.least);
        self.heuristics.resize_with(tasks.len(), Vec::new);
        let pool = PlannerPool::new(lattice, &mut self.planners);
        let by_task: Vec<Vec<Result<BatchPlan, PlanError>>> = self.heuristics[..tasks.len()]
            .par_iter_mut()
            .zip(tasks.par_iter().zip(edges.par_iter()))
            .with_max_len(1)
            .map(|(h, (task, e))| {
                let e = match e {
                    Ok(e) => e,
                    Err(refused) => return vec![Err(refused.clone()); vectors],
                };
                let mut planner = pool.take();
                let reference =
                    reference_and_heuristic(costs, e, &into, lower, width, task, h, &mut planner);
                let caps: Vec<f64> = reference
                    .iter()
                    .map(|&r| r / (1.0 + DISAGREEMENT_MARGIN))
                    .collect();
                // first, the walk down the heuristic under each vector's own costs: a walk that
                // reaches the goal is below the vector's cap
                let walks: Vec<Option<(Vec<usize>, Vec<VertexId>)>> = costs
                    .iter()
                    .zip(&caps)
                    .map(|(c, &cap)| descend(lattice, c, h, task, cap))
                    .collect();
                // the paths known to the task, as edges and vertices: the walks, and its
                // cheapest under the least costs
                let mut known: Vec<(Vec<usize>, Vec<VertexId>)> =
                    walks.iter().flatten().cloned().collect();
                known.extend(descend(lattice, least_costs, h, task, f64::INFINITY));
                costs
                    .iter()
                    .zip(&caps)
                    .zip(walks)
                    .map(|((c, &cap), walk)| {
                        if let Some((edges, vertices)) = walk {
                            return Ok(BatchPlan {
                                path: Some(vertices),
                                cost: edges.iter().map(|&e| c[e]).sum(),
                                expanded: 0,
                            });
                        }
                        let cheapest = known
                            .iter()
                            .map(|(edges, vertices)| {
                                (edges.iter().map(|&e| c[e]).sum::<f64>(), vertices)
                            })
                            .min_by(|a, b| a.0.total_cmp(&b.0));
                        if let Some((cost, vertices)) = cheapest.filter(|(cost, _)| *cost < cap) {
                            return Ok(BatchPlan {
                                path: Some(vertices.clone()),
                                cost,
                                expanded: 0,
                            });
                        }
                        let plan = planner.plan_priced_any_below(c, task, h, cap)?;
                        if let Some(path) = &plan.path {
                            if let Ok(found) = lattice.path_edges(path) {
                                known.push((found, path.clone()));
                            }
                        }
                        Ok(plan)
                    })
                    .collect()
            })
            .collect();
        Ok(vector_major(by_task, vectors))
    }

    /// [`BatchPlanner::plan_disagreement`]'s answer from every pair's cheapest path (when the
    /// batch planned every pair, one vector at a time): a pair whose cheapest path is not below
    /// its cap keeps no path, its cost the cheapest's.
    pub(super) fn agreeing_without_path(
        &self,
        every_pair: BatchPlans,
        weights: &[(&[f64], &[f64])],
        references: &[&[VertexId]],
    ) -> BatchPlans {
        // the references were checked to be paths of their tasks
        let features: Vec<Option<crate::PathFeatures>> = references
            .iter()
            .map(|r| self.lattice.path_features(r).ok())
            .collect();
        every_pair
            .into_iter()
            .zip(weights)
            .map(|(per_task, (w, u))| {
                per_task
                    .into_iter()
                    .zip(&features)
                    .map(|(plan, reference)| {
                        plan.map(|p| {
                            let cap = reference.as_ref().map_or(f64::INFINITY, |f| {
                                f.cost(w, u) / (1.0 + DISAGREEMENT_MARGIN)
                            });
                            if p.cost < cap {
                                p
                            } else {
                                BatchPlan { path: None, ..p }
                            }
                        })
                    })
                    .collect()
            })
            .collect()
    }
}
