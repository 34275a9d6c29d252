//! Many weight vectors at once: every task planned under each of a set of weight vectors (the
//! active selection's candidates under the learner's samples, `PLAN_BATCH`).
//!
//! Each vector's edge costs are computed once. Every search of a task then shares one heuristic:
//! the exact cost to the task's goal under the least cost of each edge over the vectors (one
//! backward Dijkstra per task). No vector's edge costs less than that least cost, so the bound is
//! admissible and consistent for every vector's search, and far tighter than the distance: the
//! searches of a task under samples of the same posterior expand little beyond their paths.
//! Tasks are spread over rayon's threads, each thread with planners of its own. When the costs of
//! every vector would not fit in [`STORED_COSTS_MAX`] entries (a large map), the vectors are
//! planned one at a time with the distance heuristic ([`Planner::plan_many`]) instead.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

use rayon::prelude::*;

use crate::lattice::{Lattice, VertexId};
use crate::search::{check_weights, price_edges, Plan, PlanError, Planner};
use crate::tasks::Task;

/// Plans of every task under every vector: `plans[v][t]` is task `t` under vector `v`.
pub type BatchPlans = Vec<Vec<Result<Plan, PlanError>>>;

/// The most edge costs (vectors × edges) a batch keeps at once: 2²⁵ (256 MiB).
pub const STORED_COSTS_MAX: usize = 1 << 25;

/// The lattice's edges by their target: for each vertex, the edges that enter it.
#[derive(Debug, Clone)]
struct InEdges {
    offsets: Vec<usize>,
    /// `(source vertex, edge index)`.
    edges: Vec<(VertexId, usize)>,
}

impl InEdges {
    fn of(lattice: &Lattice) -> Self {
        let n = lattice.num_vertices();
        let mut offsets = vec![0usize; n + 1];
        for v in 0..n as VertexId {
            for (_, t, _) in lattice.out_edges(v) {
                offsets[t as usize + 1] += 1;
            }
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut next = offsets.clone();
        let mut edges = vec![(0, 0); lattice.num_edges()];
        for v in 0..n as VertexId {
            for (e, t, _) in lattice.out_edges(v) {
                edges[next[t as usize]] = (v, e);
                next[t as usize] += 1;
            }
        }
        Self { offsets, edges }
    }

    fn entering(&self, v: VertexId) -> &[(VertexId, usize)] {
        &self.edges[self.offsets[v as usize]..self.offsets[v as usize + 1]]
    }
}

/// `h[v]`: the cheapest cost from `v` to `goal` over the edge costs `lower` (Dijkstra backwards
/// from the goal; `∞` where the goal cannot be reached).
fn cost_to_goal(
    into: &InEdges,
    lower: &[f64],
    goal: VertexId,
    h: &mut [f64],
    heap: &mut BinaryHeap<Reverse<(u64, VertexId)>>,
) {
    h.fill(f64::INFINITY);
    heap.clear();
    h[goal as usize] = 0.0;
    // non-negative f64s order like their bit patterns
    heap.push(Reverse((0.0f64.to_bits(), goal)));
    while let Some(Reverse((bits, v))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > h[v as usize] {
            continue;
        }
        for &(s, e) in into.entering(v) {
            let nd = d + lower[e];
            if nd < h[s as usize] {
                h[s as usize] = nd;
                heap.push(Reverse(((nd + 0.0).to_bits(), s)));
            }
        }
    }
}

/// A planner of many weight vectors; it keeps one search buffer per thread between requests.
#[derive(Debug, Clone)]
pub struct BatchPlanner {
    lattice: Arc<Lattice>,
    planners: Vec<Planner>,
    into: Option<Arc<InEdges>>,
    /// [`STORED_COSTS_MAX`] (lowered by tests to take the other way).
    stored_costs_max: usize,
}

impl BatchPlanner {
    /// A batch planner on `lattice`.
    pub fn new(lattice: Arc<Lattice>) -> Self {
        Self {
            lattice,
            planners: Vec::new(),
            into: None,
            stored_costs_max: STORED_COSTS_MAX,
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
        if weights.is_empty() {
            return Ok(Vec::new());
        }
        for (i, (w, u)) in weights.iter().enumerate() {
            check_weights(&self.lattice, w, u)
                .map_err(|e| PlanError::Weights(format!("weight vector {i}: {e}")))?;
        }
        if tasks.is_empty() {
            return Ok(vec![Vec::new(); weights.len()]);
        }
        if weights.len().saturating_mul(self.lattice.num_edges()) > self.stored_costs_max {
            return self.plan_vector_by_vector(weights, tasks);
        }
        let lattice = Arc::clone(&self.lattice);
        let costs: Vec<Vec<f64>> = weights
            .par_iter()
            .map(|(w, u)| {
                let mut c = Vec::new();
                price_edges(&lattice, w, u, &mut c);
                c
            })
            .collect();
        let mut lower = costs[0].clone();
        for c in &costs[1..] {
            for (l, &x) in lower.iter_mut().zip(c) {
                *l = l.min(x);
            }
        }
        let into = Arc::clone(
            self.into
                .get_or_insert_with(|| Arc::new(InEdges::of(&lattice))),
        );
        let threads = self.threads(tasks.len());
        let chunk = tasks.len().div_ceil(threads);
        let n = lattice.num_vertices();
        // by_task[t][v]: task t under vector v
        let by_task: Vec<Vec<Result<Plan, PlanError>>> = self.planners[..threads]
            .par_iter_mut()
            .zip(tasks.par_chunks(chunk))
            .flat_map_iter(|(planner, part)| {
                let mut h = vec![f64::INFINITY; n];
                let mut heap = BinaryHeap::new();
                let costs = &costs;
                let (into, lower) = (&into, &lower);
                part.iter()
                    .map(move |task| {
                        // a goal off the lattice is refused by each search, naming it
                        if (task.goal as usize) < n {
                            cost_to_goal(into, lower, task.goal, &mut h, &mut heap);
                        }
                        costs
                            .iter()
                            .map(|c| planner.plan_priced(c, task, &h))
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut out: BatchPlans = (0..weights.len())
            .map(|_| Vec::with_capacity(tasks.len()))
            .collect();
        for per_vector in by_task {
            for (v, plan) in per_vector.into_iter().enumerate() {
                out[v].push(plan);
            }
        }
        Ok(out)
    }

    /// Planners for up to `jobs` threads at once; how many there are.
    fn threads(&mut self, jobs: usize) -> usize {
        let threads = rayon::current_num_threads().clamp(1, jobs.max(1));
        while self.planners.len() < threads {
            self.planners
                .push(Planner::shared(Arc::clone(&self.lattice)));
        }
        threads
    }

    /// One vector at a time over its own edge costs, with the distance heuristic (when the
    /// costs of every vector at once would take too much memory).
    fn plan_vector_by_vector(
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
                        planner.plan_many(w, u, tasks).map_err(|e| {
                            PlanError::Weights(format!("weight vector {}: {e}", c * chunk + i))
                        })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{draw_tasks, CostMap, PrimitiveSet};
    use rand::{Rng, SeedableRng};

    /// Weight vectors around a common centre, as the learner's samples are: every cell and
    /// motion weight perturbed independently (some cells down to 0).
    fn vectors(lattice: &Lattice, n: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let w = (0..lattice.cells())
                    .map(|j| (1.0 + (j % 7) as f64 / 4.0 + rng.random_range(-1.0..1.0)).max(0.0))
                    .collect();
                let u = (0..lattice.primitives().len())
                    .map(|_| rng.random_range(1.0..3.0))
                    .collect();
                (w, u)
            })
            .collect()
    }

    #[test]
    fn every_batched_plan_is_optimal_under_its_vector() {
        let map = CostMap::load("campus", 1).unwrap();
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        let mut single = Planner::shared(Arc::clone(&lattice));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let tasks = draw_tasks(&mut single, &mut rng, 12, &[]).unwrap();
        let vectors = vectors(&lattice, 9, 5);
        let weights: Vec<(&[f64], &[f64])> = vectors
            .iter()
            .map(|(w, u)| (w.as_slice(), u.as_slice()))
            .collect();
        let mut shared_bound = BatchPlanner::new(Arc::clone(&lattice));
        let mut by_vector = BatchPlanner::new(Arc::clone(&lattice));
        by_vector.stored_costs_max = 0;
        let (batch, each) = (
            shared_bound.plan(&weights, &tasks).unwrap(),
            by_vector.plan(&weights, &tasks).unwrap(),
        );
        assert_eq!(batch.len(), 9);
        let (mut expanded, mut expanded_each) = (0, 0);
        for (v, (w, u)) in weights.iter().enumerate() {
            // the other way is exactly the planner's own, one vector at a time
            assert_eq!(
                each[v],
                single.plan_many(w, u, &tasks).unwrap(),
                "vector {v}"
            );
            for (t, task) in tasks.iter().enumerate() {
                let (p, q) = (batch[v][t].as_ref().unwrap(), each[v][t].as_ref().unwrap());
                let d = single.dijkstra(w, u, task.start, task.goal).unwrap();
                assert!(
                    (p.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0),
                    "vector {v} task {t}: {} against Dijkstra's {}",
                    p.cost,
                    d.cost
                );
                assert_eq!(
                    (p.vertices[0], *p.vertices.last().unwrap()),
                    (task.start, task.goal)
                );
                let recomputed: f64 = p
                    .vertices
                    .windows(2)
                    .map(|e| {
                        let l = lattice.edge_between(e[0], e[1]).expect("a lattice edge");
                        lattice.edge_cost(e[0], l, w, u)
                    })
                    .sum();
                assert!((recomputed - p.cost).abs() <= 1e-9 * p.cost.max(1.0));
                expanded += p.expanded;
                expanded_each += q.expanded;
            }
        }
        // the shared bound is the point: far fewer vertices expanded than with the distance
        assert!(
            2 * expanded < expanded_each,
            "{expanded} vertices expanded against {expanded_each}"
        );
        // a task off the lattice is refused for that task alone, as one vector at a time
        let off = Task {
            start: tasks[0].start,
            goal: lattice.num_vertices() as VertexId + 5,
        };
        let with_off = [tasks[0], off];
        let (a, b) = (
            shared_bound.plan(&weights, &with_off).unwrap(),
            by_vector.plan(&weights, &with_off).unwrap(),
        );
        assert!(a[0][0].is_ok() && matches!(a[0][1], Err(PlanError::OutOfRange { .. })));
        assert_eq!(a[0][1], b[0][1]);
        let mut bad = vectors[0].0.clone();
        bad[3] = -1.0;
        for mut planner in [shared_bound, by_vector] {
            let e = planner
                .plan(&[weights[1], (&bad, weights[0].1)], &tasks)
                .unwrap_err();
            assert!(e.to_string().contains("weight vector 1"), "{e}");
        }
    }
}
