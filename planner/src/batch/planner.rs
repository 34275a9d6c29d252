//! The batch planner: every task under every weight vector, each vector's edges priced once
//! and every search of a task sharing one heuristic, tasks spread over rayon's threads.

use std::sync::Arc;

use rayon::prelude::*;

use super::pricing::{cost_to_goal, InEdges, STORED_COSTS_MAX};
use crate::lattice::{Lattice, Task};
use crate::search::{
    check_weights, price_edges_side_by_side, BatchPlan, BucketWidth, PlanError, Planner,
};

/// A planner of many weight vectors; it keeps one search buffer per thread between requests.
#[derive(Debug, Clone)]
pub struct BatchPlanner {
    pub(super) lattice: Arc<Lattice>,
    pub(super) planners: Vec<Planner>,
    pub(super) into: Option<Arc<InEdges>>,
    /// [`STORED_COSTS_MAX`] (lowered by tests to take the other way).
    pub(super) stored_costs_max: usize,
    /// Buffers kept between requests (fresh memory costs a page fault per page, every
    /// request): each vector's edge costs, their least over the vectors by edge and in the
    /// order of the entering edges, and one heuristic per task.
    pub(super) costs: Vec<Vec<f64>>,
    /// The same costs interleaved by vector (`side_by_side[e · vectors + v]`), for the proofs
    /// of many vectors at once (`max-regret`).
    pub(super) side_by_side: Vec<f64>,
    pub(super) least: Vec<f64>,
    pub(super) lower: Vec<f64>,
    /// The bucket queue's width for `lower`'s costs, if they suit one.
    pub(super) width: Option<BucketWidth>,
    pub(super) heuristics: Vec<Vec<f64>>,
}

impl BatchPlanner {
    /// A batch planner on `lattice`.
    pub fn new(lattice: Arc<Lattice>) -> Self {
        Self {
            lattice,
            planners: Vec::new(),
            into: None,
            stored_costs_max: STORED_COSTS_MAX,
            costs: Vec::new(),
            side_by_side: Vec::new(),
            least: Vec::new(),
            lower: Vec::new(),
            width: None,
            heuristics: Vec::new(),
        }
    }

    /// Plan every task under every weight vector `(w_v, u_v)`: each an optimal path under its
    /// vector (ties between paths of equal cost may be broken otherwise than by
    /// [`Planner::plan_many`]). A vector with weights that do not fit the lattice fails the whole
    /// batch, naming the vector.
    pub fn plan(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
    ) -> Result<BatchPlans, PlanError> {
        self.check(weights)?;
        let threads = self.threads(tasks.len());
        let into = match self.start(weights, tasks, threads, false)? {
            Start::Answered(plans) => return Ok(plans),
            Start::Priced(into) => into,
        };
        let chunk = tasks.len().div_ceil(threads);
        let n = self.lattice.num_vertices();
        let (costs, lower, width) = (&self.costs[..weights.len()], &self.lower, self.width);
        self.heuristics.resize_with(threads, Vec::new);
        // by_task[t][v]: task t under vector v
        let by_task: Vec<Vec<Result<BatchPlan, PlanError>>> = self.planners[..threads]
            .par_iter_mut()
            .zip(&mut self.heuristics[..threads])
            .zip(tasks.par_chunks(chunk))
            .flat_map_iter(|((planner, h), part)| {
                h.resize(n, f64::INFINITY);
                let into = &into;
                part.iter()
                    .map(move |task| {
                        // a goal off the lattice is refused by each search, naming it
                        if (task.goal as usize) < n {
                            cost_to_goal(into, lower, width, task.goal, h, f64::INFINITY, planner);
                        }
                        costs
                            .iter()
                            .map(|c| planner.plan_priced(c, task, h, f64::INFINITY))
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Ok(vector_major(by_task, weights.len()))
    }
}

impl BatchPlanner {
    /// What every batch does first: answer one without vectors or tasks, or one whose edge
    /// costs or `heuristics` per-task heuristics would not fit in [`STORED_COSTS_MAX`] entries
    /// (one vector at a time, every pair planned); else price the edges of every vector (with
    /// `side_by_side`, also interleaved by vector).
    pub(super) fn start(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        heuristics: usize,
        side_by_side: bool,
    ) -> Result<Start, PlanError> {
        if weights.is_empty() {
            return Ok(Start::Answered(Vec::new()));
        }
        if tasks.is_empty() {
            return Ok(Start::Answered(vec![Vec::new(); weights.len()]));
        }
        let vertices = heuristics.saturating_mul(self.lattice.num_vertices());
        let into = self.in_edges();
        if vertices > self.stored_costs_max || !self.price(weights, &into, side_by_side) {
            return self
                .plan_vector_by_vector(weights, tasks)
                .map(Start::Answered);
        }
        Ok(Start::Priced(into))
    }

    /// Refuse the batch if a vector's weights do not fit the lattice, naming the vector.
    pub(super) fn check(&self, weights: &[(&[f64], &[f64])]) -> Result<(), PlanError> {
        for (i, (w, u)) in weights.iter().enumerate() {
            check_weights(&self.lattice, w, u)
                .map_err(|e| PlanError::Weights(format!("weight vector {i}: {e}")))?;
        }
        Ok(())
    }

    /// Every vector's edge costs into `costs` (with `side_by_side`, interleaved by vector as
    /// well), and their least over the vectors into `lower` (in the order of `into`'s entering
    /// edges); `false` when they would not fit in [`STORED_COSTS_MAX`] entries.
    pub(super) fn price(
        &mut self,
        weights: &[(&[f64], &[f64])],
        into: &InEdges,
        side_by_side: bool,
    ) -> bool {
        let copies = if side_by_side { 2 } else { 1 };
        if weights
            .len()
            .saturating_mul(self.lattice.num_edges())
            .saturating_mul(copies)
            > self.stored_costs_max
        {
            return false;
        }
        self.costs.resize_with(weights.len(), Vec::new);
        price_edges_side_by_side(
            &self.lattice,
            weights,
            &mut self.costs[..weights.len()],
            &mut self.least,
            side_by_side.then_some(&mut self.side_by_side),
        );
        self.lower.clear();
        self.lower.extend(into.edges.iter().map(|&e| self.least[e]));
        let (cheapest, dearest) = self
            .lower
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &c| (a.min(c), b.max(c)));
        self.width = BucketWidth::of(cheapest, dearest);
        true
    }

    /// The lattice's edges by their target, built at the first batch.
    pub(super) fn in_edges(&mut self) -> Arc<InEdges> {
        let lattice = &self.lattice;
        Arc::clone(
            self.into
                .get_or_insert_with(|| Arc::new(InEdges::of(lattice))),
        )
    }

    /// Planners for up to `jobs` threads at once; how many there are.
    pub(super) fn threads(&mut self, jobs: usize) -> usize {
        let threads = rayon::current_num_threads().clamp(1, jobs.max(1));
        while self.planners.len() < threads {
            self.planners
                .push(Planner::shared(Arc::clone(&self.lattice)));
        }
        threads
    }

    /// One vector at a time over its own edge costs, with the distance heuristic (when the
    /// costs of every vector at once would take too much memory).
    pub(super) fn plan_vector_by_vector(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
    ) -> Result<BatchPlans, PlanError> {
        let threads = self.threads(weights.len());
        let chunk = weights.len().div_ceil(threads);
        let parts: Vec<Result<BatchPlans, PlanError>> = self.planners[..threads]
            .par_iter_mut()
            .zip(weights.par_chunks(chunk))
            .enumerate()
            .map(|(c, (planner, part))| {
                part.iter()
                    .enumerate()
                    .map(|(i, (w, u))| {
                        let plans = planner.plan_many(w, u, tasks).map_err(|e| {
                            PlanError::Weights(format!("weight vector {}: {e}", c * chunk + i))
                        })?;
                        Ok(plans.into_iter().map(|p| p.map(BatchPlan::from)).collect())
                    })
                    .collect()
            })
            .collect();
        let mut out = Vec::with_capacity(weights.len());
        for p in parts {
            out.extend(p?);
        }
        Ok(out)
    }
}

/// How [`BatchPlanner::start`] left a batch.
pub(super) enum Start {
    /// Answered already.
    Answered(BatchPlans),
    /// Every vector's edges priced; the lattice's edges by their target.
    Priced(Arc<InEdges>),
}

/// `by_task[t][v]` turned vector-major.
pub(super) fn vector_major(
    by_task: Vec<Vec<Result<BatchPlan, PlanError>>>,
    vectors: usize,
) -> BatchPlans {
    let mut out: BatchPlans = (0..vectors)
        .map(|_| Vec::with_capacity(by_task.len()))
        .collect();
    for per_vector in by_task {
        for (v, plan) in per_vector.into_iter().enumerate() {
            out[v].push(plan);
        }
    }
    out
}

/// Plans of every task under every vector: `plans[v][t]` is task `t` under vector `v`.
pub type BatchPlans = Vec<Vec<Result<BatchPlan, PlanError>>>;
