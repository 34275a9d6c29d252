//! Many weight vectors at once: every task planned under each of a set of weight vectors (the
//! active selection's candidates under the learner's samples, `PLAN_BATCH`).
//!
//! Each vector's edge costs are computed once, every vector side by side
//! ([`crate::price_edges_many`]). Every search of a task then shares one heuristic: the exact
//! cost to the task's goal under the least cost of each edge over the vectors (one backward
//! Dijkstra per task, over a bucket queue when the costs suit one). No vector's edge costs less
//! than that least cost, so the bound is admissible and consistent for every vector's search,
//! and tighter than the distance (on campus, under the learner's samples, a search expands half
//! as many vertices). Tasks are spread over rayon's threads; each takes a planner from the
//! batch's pool for the task it works on. When the costs of every vector would not fit in
//! [`STORED_COSTS_MAX`] entries (a large map), the vectors are planned one at a time with the
//! distance heuristic ([`Planner::plan_many`]) instead.
//!
//! [`BatchPlanner::plan_max_regret`] answers the `max-regret` rule's question with less work:
//! given each task's reference path (the robot's current path), only the pairs that could have
//! the largest relative regret of it need their cheapest cost (branch and bound). Two paths of
//! each task, priced under every vector, give each pair a regret it has at least: the cheapest
//! path under the least costs (walked down the heuristic) and the path of the task's pair of
//! the largest upper bound on its regret, planned first. Then every other pair's search, in
//! order of those, gives up as soon as it proves its regret below the largest found so far
//! (a proof search over buckets of `f`, [`Planner::plan_priced`]). After the first round of
//! those, the pairs left of each task are proven at once, one lane per vector
//! ([`Planner::prove_lanes`]): the proofs of a task's vectors cover much the same vertices.
//!
//! [`BatchPlanner::plan_disagreement`] answers the `disagreement` rule's question: whether each
//! vector has a path cheaper than the task's reference path. A walk down the heuristic under
//! the vector's own costs, or a path already known to the task, answers most pairs; the others
//! are searched until the first such path, or the proof that there is none.

use std::sync::Arc;

use rayon::prelude::*;

use crate::buckets::BucketWidth;
use crate::lanes::LaneProof;
use crate::lattice::{Lattice, VertexId};
use crate::open_list::Key;
use crate::search::{
    check_endpoints, check_weights, price_edges_side_by_side, Plan, PlanError, Planner,
};
use crate::tasks::Task;

/// One task under one weight vector, as a batch answers it.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchPlan {
    /// The cheapest path under the vector, start to goal; `None` for a pair
    /// [`BatchPlanner::plan_max_regret`] left unplanned.
    pub path: Option<Vec<VertexId>>,
    /// `C(P, w_v, u_v)` of the path, summed along it as the search found it; for a pair left
    /// unplanned, a lower bound on the cheapest path's cost.
    pub cost: f64,
    /// Vertices the search expanded.
    pub expanded: usize,
}

/// Plans of every task under every vector: `plans[v][t]` is task `t` under vector `v`.
pub type BatchPlans = Vec<Vec<Result<BatchPlan, PlanError>>>;

/// Pairs in the first round of [`BatchPlanner::plan_max_regret`]'s second part, and in a round
/// after one that raised the largest regret known (which is brought up to date between rounds;
/// the pairs of a round are searched in parallel under the largest known when it starts).
const REGRET_ROUND: usize = 16;

/// The most pairs in a round: a round that did not raise the largest regret is followed by one
/// twice as long, up to this.
const REGRET_ROUND_MAX: usize = 64;

/// How far below the largest regret found a pair's regret must be proven before
/// [`BatchPlanner::plan_max_regret`] leaves it unplanned, as a fraction of that regret; and
/// at least [`REGRET_FLOOR`]. Every pair within this margin of the largest regret is planned
/// exactly: the selection's ties, within `1e-12 · max(1, largest)` of it, are well inside.
pub const REGRET_MARGIN: f64 = 1e-9;

/// The least margin of [`REGRET_MARGIN`], for regrets near 0 (absolute).
pub const REGRET_FLOOR: f64 = 1e-10;

/// How much cheaper than a task's reference path a path must be for
/// [`BatchPlanner::plan_disagreement`] to count its vector as preferring it, relative: more
/// than any rounding of a sum along a path, and the `max-regret` rule's ties (a regret of
/// `1e-12`).
pub const DISAGREEMENT_MARGIN: f64 = 1e-12;

/// The regret below which a pair may be left unplanned when `best` is the largest found.
fn prune_below(best: f64) -> f64 {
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

impl From<Plan> for BatchPlan {
    fn from(p: Plan) -> Self {
        Self {
            path: Some(p.vertices),
            cost: p.cost,
            expanded: p.expanded,
        }
    }
}

impl From<BatchPlan> for lfc_shared::messages::plan_batch::BatchPath {
    /// What travels of a plan: its vertices (none for a pair left unplanned) and its cost.
    fn from(p: BatchPlan) -> Self {
        Self {
            vertices: p.path.unwrap_or_default(),
            cost: p.cost,
        }
    }
}

/// The most edge costs (vectors × edges) a batch keeps at once, and the most heuristic values
/// (tasks × vertices for the rules with references): 2²⁵ each (256 MiB). `max-regret` keeps its
/// costs twice (by vector and interleaved), and counts both; each of its planners' lane labels
/// (vectors × vertices) are fewer than one copy.
pub const STORED_COSTS_MAX: usize = 1 << 25;

/// The lattice's edges by their target: for each vertex, the edges that enter it.
#[derive(Debug, Clone)]
struct InEdges {
    offsets: Vec<usize>,
    /// The source vertex of each entering edge.
    sources: Vec<VertexId>,
    /// The index of each entering edge.
    edges: Vec<usize>,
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
        let mut sources = vec![0; lattice.num_edges()];
        let mut edges = vec![0; lattice.num_edges()];
        for v in 0..n as VertexId {
            for (e, t, _) in lattice.out_edges(v) {
                sources[next[t as usize]] = v;
                edges[next[t as usize]] = e;
                next[t as usize] += 1;
            }
        }
        Self {
            offsets,
            sources,
            edges,
        }
    }
}

/// `h[v]`: the cheapest cost from `v` to `goal` over the edge costs `lower` (in the order of
/// `into`'s entering edges): Dijkstra backwards from the goal, over `planner`'s bucket queue
/// when the costs suit one (`width`), else over its open list; `∞` where the goal cannot be
/// reached. Both give the same costs. The bucket queue stops at `stop` (finite, above every
/// cost a search of the task is capped at, or `∞`): each vertex it leaves gets `stop`, a
/// bound every search prunes as it would the exact cost.
fn cost_to_goal(
    into: &InEdges,
    lower: &[f64],
    width: Option<BucketWidth>,
    goal: VertexId,
    h: &mut [f64],
    stop: f64,
    planner: &mut Planner,
) {
    let entering = |v: usize| {
        let (a, b) = (into.offsets[v], into.offsets[v + 1]);
        (&into.sources[a..b], &lower[a..b])
    };
    if let Some(width) = width {
        planner
            .buckets()
            .cost_to_goal(width, goal, h, stop, entering);
        return;
    }
    let open = planner.open_list();
    h.fill(f64::INFINITY);
    open.clear();
    h[goal as usize] = 0.0;
    open.push_or_decrease(Key::new(0.0, 0.0, goal), true);
    while let Some(key) = open.pop() {
        let v = key.vertex() as usize;
        let d = h[v];
        let (sources, costs) = entering(v);
        for (&s, &c) in sources.iter().zip(costs) {
            let nd = d + c;
            let old = h[s as usize];
            if nd < old {
                h[s as usize] = nd;
                open.push_or_decrease(Key::new(nd, 0.0, s), old == f64::INFINITY);
            }
        }
    }
}

/// Where a task's backward Dijkstra may stop ([`cost_to_goal`]) when its reference path costs
/// `reference[v]` under each vector: a little above the dearest, so above every cap of its
/// searches (no search of a task with a reference is capped above its reference's cost, and
/// none but [`Planner::plan_priced_below`]'s, a hair above it, at it), and so above the cost
/// of every path A* pops before the goal.
fn above_every(reference: &[f64]) -> f64 {
    reference.iter().copied().fold(0.0, f64::max) * (1.0 + 1e-6)
}

/// A task's reference path's cost under each vector (`edges` its edges), and `h` its
/// heuristic ([`cost_to_goal`], stopped above every cap of the task's searches).
#[allow(clippy::too_many_arguments)]
fn reference_and_heuristic(
    costs: &[Vec<f64>],
    edges: &[usize],
    into: &InEdges,
    lower: &[f64],
    width: Option<BucketWidth>,
    task: &Task,
    h: &mut Vec<f64>,
    planner: &mut Planner,
) -> Vec<f64> {
    let reference: Vec<f64> = costs
        .iter()
        .map(|c| edges.iter().map(|&e| c[e]).sum())
        .collect();
    h.resize(into.offsets.len() - 1, f64::INFINITY);
    let stop = above_every(&reference);
    cost_to_goal(into, lower, width, task.goal, h, stop, planner);
    reference
}

/// A planner of many weight vectors; it keeps one search buffer per thread between requests.
#[derive(Debug, Clone)]
pub struct BatchPlanner {
    lattice: Arc<Lattice>,
    planners: Vec<Planner>,
    into: Option<Arc<InEdges>>,
    /// [`STORED_COSTS_MAX`] (lowered by tests to take the other way).
    stored_costs_max: usize,
    /// Buffers kept between requests (fresh memory costs a page fault per page, every
    /// request): each vector's edge costs, their least over the vectors by edge and in the
    /// order of the entering edges, and one heuristic per task.
    costs: Vec<Vec<f64>>,
    /// The same costs interleaved by vector (`side_by_side[e · vectors + v]`), for the proofs
    /// of many vectors at once (`max-regret`).
    side_by_side: Vec<f64>,
    least: Vec<f64>,
    lower: Vec<f64>,
    /// The bucket queue's width for `lower`'s costs, if they suit one.
    width: Option<BucketWidth>,
    heuristics: Vec<Vec<f64>>,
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
    fn agreeing_without_path(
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

    /// What a batch of a rule with references does first: check the vectors and the references
    /// (the edges of each task's, or why its searches are refused), then
    /// [`BatchPlanner::start`] with one heuristic per task; `Err` holds the batch when that
    /// answered it already.
    #[allow(clippy::type_complexity)]
    fn start_with_references(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        references: &[&[VertexId]],
        side_by_side: bool,
    ) -> Result<Result<(Vec<Result<Vec<usize>, PlanError>>, Arc<InEdges>), BatchPlans>, PlanError>
    {
        self.check(weights)?;
        let edges = self.references(tasks, references)?;
        Ok(
            match self.start(weights, tasks, tasks.len(), side_by_side)? {
                Start::Answered(plans) => Err(plans),
                Start::Priced(into) => Ok((edges, into)),
            },
        )
    }

    /// The edges of each task's reference path, or why every search of its task is refused (a
    /// start or goal off the lattice or blocked); the whole batch is refused, naming the task,
    /// when a reference is not a lattice path from its task's start to its goal.
    fn references(
        &self,
        tasks: &[Task],
        references: &[&[VertexId]],
    ) -> Result<Vec<Result<Vec<usize>, PlanError>>, PlanError> {
        if references.len() != tasks.len() {
            return Err(PlanError::Reference(format!(
                "{} reference paths for {} tasks: expected one per task",
                references.len(),
                tasks.len()
            )));
        }
        tasks
            .iter()
            .zip(references)
            .enumerate()
            .map(
                |(i, (task, path))| match check_endpoints(&self.lattice, task.start, task.goal) {
                    Ok(()) => reference_edges(&self.lattice, task, path)
                        .map(Ok)
                        .map_err(|e| {
                            PlanError::Reference(format!("reference path of task {i}: {e}"))
                        }),
                    Err(refused) => Ok(Err(refused)),
                },
            )
            .collect()
    }

    /// What every batch does first: answer one without vectors or tasks, or one whose edge
    /// costs or `heuristics` per-task heuristics would not fit in [`STORED_COSTS_MAX`] entries
    /// (one vector at a time, every pair planned); else price the edges of every vector (with
    /// `side_by_side`, also interleaved by vector).
    fn start(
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
    fn check(&self, weights: &[(&[f64], &[f64])]) -> Result<(), PlanError> {
        for (i, (w, u)) in weights.iter().enumerate() {
            check_weights(&self.lattice, w, u)
                .map_err(|e| PlanError::Weights(format!("weight vector {i}: {e}")))?;
        }
        Ok(())
    }

    /// Every vector's edge costs into `costs` (with `side_by_side`, interleaved by vector as
    /// well), and their least over the vectors into `lower` (in the order of `into`'s entering
    /// edges); `false` when they would not fit in [`STORED_COSTS_MAX`] entries.
    fn price(&mut self, weights: &[(&[f64], &[f64])], into: &InEdges, side_by_side: bool) -> bool {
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
    fn in_edges(&mut self) -> Arc<InEdges> {
        let lattice = &self.lattice;
        Arc::clone(
            self.into
                .get_or_insert_with(|| Arc::new(InEdges::of(lattice))),
        )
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
enum Start {
    /// Answered already.
    Answered(BatchPlans),
    /// Every vector's edges priced; the lattice's edges by their target.
    Priced(Arc<InEdges>),
}

/// The batch's planners, lent to whichever of rayon's threads takes the next task or pair (so
/// the threads share the work however unevenly it is split), and given back when dropped.
struct PlannerPool<'a> {
    lattice: &'a Arc<Lattice>,
    free: std::sync::Mutex<&'a mut Vec<Planner>>,
}

/// A planner lent by a [`PlannerPool`].
struct LentPlanner<'p, 'a> {
    pool: &'p PlannerPool<'a>,
    planner: Option<Planner>,
}

impl<'a> PlannerPool<'a> {
    fn new(lattice: &'a Arc<Lattice>, planners: &'a mut Vec<Planner>) -> Self {
        Self {
            lattice,
            free: std::sync::Mutex::new(planners),
        }
    }

    /// A free planner, or a new one when every planner is lent (kept by the pool after).
    fn take(&self) -> LentPlanner<'_, 'a> {
        let planner = self
            .free
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .pop()
            .unwrap_or_else(|| Planner::shared(Arc::clone(self.lattice)));
        LentPlanner {
            pool: self,
            planner: Some(planner),
        }
    }
}

impl std::ops::Deref for LentPlanner<'_, '_> {
    type Target = Planner;
    fn deref(&self) -> &Planner {
        self.planner
            .as_ref()
            .expect("a lent planner is held until it is dropped")
    }
}

impl std::ops::DerefMut for LentPlanner<'_, '_> {
    fn deref_mut(&mut self) -> &mut Planner {
        self.planner
            .as_mut()
            .expect("a lent planner is held until it is dropped")
    }
}

impl Drop for LentPlanner<'_, '_> {
    fn drop(&mut self) {
        if let Some(p) = self.planner.take() {
            self.pool
                .free
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .push(p);
        }
    }
}

/// What [`BatchPlanner::plan_max_regret`] keeps of a task between its two rounds.
struct TaskBound {
    /// `C(R_t, w_v, u_v)` per vector.
    reference: Vec<f64>,
    /// The upper bound `C(R_t) / h(start)` on `1 +` the regret, per vector.
    upper: Vec<f64>,
    /// A lower bound on the regret, per vector: against the path planned first.
    least: Vec<f64>,
    /// The vector planned first and its plan.
    first: Option<(usize, Result<BatchPlan, PlanError>)>,
    /// Why every search of the task is refused (a start or goal off the lattice or blocked).
    refused: Option<PlanError>,
}

impl TaskBound {
    /// The cap of vector `v`'s search when regrets below `below` may be left unplanned:
    /// `C(P*) ≥ C(R) / (1 + below)` proves `C(R) / C(P*) − 1 ≤ below`; a pair known to be above
    /// it is planned outright.
    fn cap(&self, v: usize, below: f64) -> f64 {
        if self.least[v] > below {
            f64::INFINITY
        } else {
            self.reference[v] / (1.0 + below)
        }
    }

    fn refused(e: PlanError) -> Self {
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
fn prove_lanes(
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

/// A path of `task` walked down `h` (a consistent lower bound on the cost to the goal under
/// the edge costs `costs`, by edge): from each vertex the edge of the least
/// `costs[e] + h[target]`. Under the costs `h` is exact for ([`cost_to_goal`]'s), the cheapest
/// path. Its edges and its vertices (start to goal); `None` when the goal cannot be reached,
/// or once the walk proves that it would cost at least `cap`.
fn descend(
    lattice: &Lattice,
    costs: &[f64],
    h: &[f64],
    task: &Task,
    cap: f64,
) -> Option<(Vec<usize>, Vec<VertexId>)> {
    let mut at = task.start;
    let (mut edges, mut vertices, mut g) = (Vec::new(), vec![at], 0.0);
    while at != task.goal {
        // every step lowers h by an edge's cost (> 0 where the queue's buckets are used, ≥ 0
        // else) under the costs h is exact for: more steps than vertices would be a cycle of
        // free edges
        let f = g + h[at as usize];
        if !f.is_finite() || f >= cap || edges.len() > lattice.num_vertices() {
            return None;
        }
        let (e, next) =
            lattice
                .out_edges(at)
                .map(|(e, t, _)| (e, t))
                .min_by(|&(a, x), &(b, y)| {
                    (costs[a] + h[x as usize]).total_cmp(&(costs[b] + h[y as usize]))
                })?;
        g += costs[e];
        edges.push(e);
        vertices.push(next);
        at = next;
    }
    (g < cap).then_some((edges, vertices))
}

/// `regrets[v]` raised to the regret of the reference (cost `reference[v]`) against `path`
/// (its edges) under each vector's `costs[v]`: the cheapest path costs no more than `path`.
fn raise_regrets(regrets: &mut [f64], costs: &[Vec<f64>], reference: &[f64], path: &[usize]) {
    for ((r, c), &cost) in regrets.iter_mut().zip(costs).zip(reference) {
        *r = r.max(relative_regret(cost, path.iter().map(|&e| c[e]).sum()));
    }
}

/// The edges of `path` if it is a lattice path from `task.start` to `task.goal`
/// ([`Lattice::path_edges`]).
fn reference_edges(
    lattice: &Lattice,
    task: &Task,
    path: &[VertexId],
) -> Result<Vec<usize>, String> {
    let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
        return Err("it is empty".into());
    };
    if (first, last) != (task.start, task.goal) {
        return Err(format!(
            "it runs from {first} to {last}, the task from {} to {}",
            task.start, task.goal
        ));
    }
    lattice.path_edges(path).map_err(|e| e.to_string())
}

/// `by_task[t][v]` turned vector-major.
fn vector_major(by_task: Vec<Vec<Result<BatchPlan, PlanError>>>, vectors: usize) -> BatchPlans {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{draw_tasks, CostMap, PrimitiveSet};
    use rand::{Rng, SeedableRng};

    /// Weight vectors as a batch takes them.
    pub(super) fn borrowed(vectors: &[(Vec<f64>, Vec<f64>)]) -> Vec<(&[f64], &[f64])> {
        vectors
            .iter()
            .map(|(w, u)| (w.as_slice(), u.as_slice()))
            .collect()
    }

    /// Weight vectors around a common centre, as the learner's samples are: every cell and
    /// motion weight perturbed independently (some cells down to 0).
    pub(super) fn vectors(lattice: &Lattice, n: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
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
    fn pricing_every_vector_at_once_gives_each_its_own_costs_and_their_least() {
        let map = CostMap::load("campus", 1).unwrap();
        let lattice = Lattice::build(&map, &PrimitiveSet::paper());
        let vs = vectors(&lattice, 5, 3);
        let weights = borrowed(&vs);
        // buffers of another length first, as a batch planner keeps them between requests
        let mut costs = vec![vec![7.0; 3]; 5];
        let mut least = vec![7.0; lattice.num_edges() + 9];
        crate::price_edges_many(&lattice, &weights, &mut costs, &mut least);
        let mut one = Vec::new();
        let mut expected_least = vec![f64::INFINITY; lattice.num_edges()];
        for ((w, u), c) in &weights.iter().zip(&costs).collect::<Vec<_>>() {
            crate::price_edges(&lattice, w, u, &mut one);
            assert!(one
                .iter()
                .zip(c.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            assert_eq!(c.len(), lattice.num_edges());
            for (l, &x) in expected_least.iter_mut().zip(&one) {
                *l = l.min(x);
            }
        }
        assert_eq!(least, expected_least);
        // side by side as well: the same numbers, interleaved by vector
        let mut side = vec![7.0; 3];
        let (mut again, mut least_again) = (vec![Vec::new(); 5], Vec::new());
        price_edges_side_by_side(
            &lattice,
            &weights,
            &mut again,
            &mut least_again,
            Some(&mut side),
        );
        assert_eq!((&again, &least_again), (&costs, &least));
        assert_eq!(side.len(), 5 * lattice.num_edges());
        for (e, per_edge) in side.chunks(5).enumerate() {
            for (v, &c) in per_edge.iter().enumerate() {
                assert_eq!(c.to_bits(), costs[v][e].to_bits(), "edge {e}, vector {v}");
            }
        }
    }

    #[test]
    fn every_batched_plan_is_optimal_under_its_vector() {
        let map = CostMap::load("campus", 1).unwrap();
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        let mut single = Planner::shared(Arc::clone(&lattice));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let tasks = draw_tasks(&mut single, &mut rng, 12, &[]).unwrap();
        let vectors = vectors(&lattice, 9, 5);
        let weights = borrowed(&vectors);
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
            let own: Vec<_> = single
                .plan_many(w, u, &tasks)
                .unwrap()
                .into_iter()
                .map(|p| p.map(BatchPlan::from))
                .collect();
            assert_eq!(each[v], own, "vector {v}");
            for (t, task) in tasks.iter().enumerate() {
                let (p, q) = (batch[v][t].as_ref().unwrap(), each[v][t].as_ref().unwrap());
                let (path, _) = (p.path.as_ref().unwrap(), q.path.as_ref().unwrap());
                let d = single.dijkstra(w, u, task.start, task.goal).unwrap();
                assert!(
                    (p.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0),
                    "vector {v} task {t}: {} against Dijkstra's {}",
                    p.cost,
                    d.cost
                );
                assert_eq!((path[0], *path.last().unwrap()), (task.start, task.goal));
                let recomputed: f64 = path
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
        let refs: Vec<&[VertexId]> = vec![&[]; 2];
        assert!(matches!(
            shared_bound.plan_max_regret(&weights, &with_off, &refs[..1]),
            Err(PlanError::Reference(_))
        ));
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

#[cfg(test)]
mod regret_tests {
    use super::tests::borrowed;
    use super::*;
    use crate::{draw_tasks, CostMap, PrimitiveSet};
    use rand::{Rng, SeedableRng};

    /// The largest regret of each task over the pairs planned (0 when none is).
    fn per_task(plans: &BatchPlans, refs: &[f64], tasks: usize) -> Vec<f64> {
        (0..tasks)
            .map(|t| {
                plans
                    .iter()
                    .enumerate()
                    .filter_map(|(v, p)| {
                        let p = p[t].as_ref().unwrap();
                        p.path
                            .as_ref()
                            .map(|_| relative_regret(refs[v * tasks + t], p.cost))
                    })
                    .fold(0.0, f64::max)
            })
            .collect()
    }

    /// Each task's path under uniform weights, as a robot's current path.
    fn uniform_paths(lattice: &Arc<Lattice>, tasks: &[Task]) -> Vec<Vec<VertexId>> {
        let (w0, u0) = (
            vec![1.0; lattice.cells()],
            vec![1.0; lattice.primitives().len()],
        );
        Planner::shared(Arc::clone(lattice))
            .plan_many(&w0, &u0, tasks)
            .unwrap()
            .into_iter()
            .map(|p| p.unwrap().vertices)
            .collect()
    }

    /// What pruning left, against planning every pair.
    struct Pruning {
        pruned: BatchPlans,
        top: f64,
        left: usize,
        pairs: usize,
        expanded: usize,
        expanded_all: usize,
    }

    /// The max-regret batch of `vectors` against `current`, checked against every pair
    /// planned: every planned pair is optimal, every pruned pair's bound holds and proves it
    /// below the largest regret, and every task the selection could choose (within its tie
    /// window `1e-12 · max(1, top)` of the largest) has its true largest regret.
    fn against_every_pair(
        lattice: &Arc<Lattice>,
        tasks: &[Task],
        current: &[Vec<VertexId>],
        vectors: &[(Vec<f64>, Vec<f64>)],
    ) -> Pruning {
        let refs: Vec<&[VertexId]> = current.iter().map(|p| p.as_slice()).collect();
        let weights = borrowed(vectors);
        let reference_costs: Vec<f64> = weights
            .iter()
            .flat_map(|(w, u)| {
                current
                    .iter()
                    .map(|p| lattice.path_features(p).unwrap().cost(w, u))
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut batch = BatchPlanner::new(Arc::clone(lattice));
        let all = batch.plan(&weights, tasks).unwrap();
        let pruned = batch.plan_max_regret(&weights, tasks, &refs).unwrap();
        let (exact, found) = (
            per_task(&all, &reference_costs, tasks.len()),
            per_task(&pruned, &reference_costs, tasks.len()),
        );
        let top = exact.iter().copied().fold(0.0, f64::max);
        let window = 1e-12 * top.max(1.0);
        let (mut left, mut expanded, mut expanded_all) = (0, 0, 0);
        for (v, (p, q)) in pruned.iter().zip(&all).enumerate() {
            for (t, (p, q)) in p.iter().zip(q).enumerate() {
                let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
                expanded += p.expanded;
                expanded_all += q.expanded;
                let r = reference_costs[v * tasks.len() + t];
                match &p.path {
                    Some(_) => assert!((p.cost - q.cost).abs() <= 1e-9 * q.cost, "{v}, {t}"),
                    None => {
                        left += 1;
                        assert!(p.cost <= q.cost * (1.0 + 1e-12), "{v}, {t}");
                        assert!(relative_regret(r, p.cost) < top - window, "{v}, {t}");
                    }
                }
            }
        }
        for (t, (&e, &f)) in exact.iter().zip(&found).enumerate() {
            if e >= top - window {
                assert!(
                    (e - f).abs() <= 1e-12 * e.max(1e-300),
                    "task {t}: {f} against {e}"
                );
            } else {
                assert!(f <= e * (1.0 + 1e-12), "task {t}");
            }
        }
        assert_eq!(found.iter().copied().fold(0.0, f64::max), top);
        // the answer is the request's alone: again, and on one thread
        assert_eq!(
            batch.plan_max_regret(&weights, tasks, &refs).unwrap(),
            pruned
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut alone = BatchPlanner::new(Arc::clone(lattice));
        let on_one = one.install(|| alone.plan_max_regret(&weights, tasks, &refs).unwrap());
        assert_eq!(on_one, pruned);
        Pruning {
            pruned,
            top,
            left,
            pairs: weights.len() * tasks.len(),
            expanded,
            expanded_all,
        }
    }

    /// A batch with every vector of `weights` priced (interleaved too with `side_by_side`),
    /// and the lattice's edges by their target.
    fn priced(
        lattice: &Arc<Lattice>,
        weights: &[(&[f64], &[f64])],
        side_by_side: bool,
    ) -> (BatchPlanner, Arc<InEdges>) {
        let mut batch = BatchPlanner::new(Arc::clone(lattice));
        let into = batch.in_edges();
        assert!(batch.price(weights, &into, side_by_side));
        (batch, into)
    }

    /// `h`: `task`'s heuristic as the batch's searches share it (not stopped).
    fn shared_heuristic(
        batch: &BatchPlanner,
        into: &InEdges,
        task: &Task,
        h: &mut [f64],
        planner: &mut Planner,
    ) {
        let (lower, width) = (&batch.lower, batch.width);
        cost_to_goal(into, lower, width, task.goal, h, f64::INFINITY, planner);
    }

    fn campus_tasks(n: usize) -> (Arc<Lattice>, Vec<Task>) {
        let map = CostMap::load("campus", 1).unwrap();
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        let mut single = Planner::shared(Arc::clone(&lattice));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let tasks = draw_tasks(&mut single, &mut rng, n, &[]).unwrap();
        (lattice, tasks)
    }

    #[test]
    fn a_proof_of_many_vectors_decides_each_as_its_own_search_does() {
        let (lattice, tasks) = campus_tasks(8);
        let vs = super::tests::vectors(&lattice, 12, 17);
        let weights = borrowed(&vs);
        let (batch, into) = priced(&lattice, &weights, true);
        let mut planner = Planner::shared(Arc::clone(&lattice));
        let mut h = vec![0.0; lattice.num_vertices()];
        let factors = [0.9, 1.0 - 1e-9, 1.0 + 1e-9, 1.02, 1.3, f64::INFINITY];
        let (mut below, mut proven) = (0, 0);
        for task in &tasks {
            shared_heuristic(&batch, &into, task, &mut h, &mut planner);
            let cheapest: Vec<f64> = batch.costs[..weights.len()]
                .iter()
                .map(|c| {
                    planner
                        .plan_priced(c, task, &h, f64::INFINITY)
                        .unwrap()
                        .cost
                })
                .collect();
            for shift in 0..factors.len() {
                let caps: Vec<f64> = cheapest
                    .iter()
                    .enumerate()
                    .map(|(v, &c)| c * factors[(v + shift) % factors.len()])
                    .collect();
                let proof = planner.prove_lanes(&batch.side_by_side, task, &h, &caps);
                for (v, (&cap, &found)) in caps.iter().zip(&proof.below).enumerate() {
                    // a lane without a finite cap is not searched
                    let expected = cap.is_finite() && cheapest[v] < cap;
                    assert_eq!(found, expected, "vector {v}: {} against {cap}", cheapest[v]);
                    // as the vector's own proof decides
                    if cap.is_finite() {
                        let own = planner.plan_priced(&batch.costs[v], task, &h, cap).unwrap();
                        assert_eq!(own.path.is_some(), found, "vector {v}");
                    }
                    below += usize::from(found);
                    proven += usize::from(cap.is_finite() && !found);
                }
                assert!(proof.expanded > 0);
            }
        }
        // not a test that cannot fail: both answers were given many times
        assert!(
            below > 100 && proven > 100,
            "{below} below, {proven} proven"
        );
    }

    #[test]
    fn the_disagreement_rule_finds_a_cheaper_path_exactly_where_one_is() {
        let (lattice, tasks) = campus_tasks(12);
        let mut vectors = super::tests::vectors(&lattice, 16, 5);
        // the robot's current paths: the cheapest under vector 0, and so under twice its weights
        let (w0, u0) = vectors[0].clone();
        let double = |x: &Vec<f64>| x.iter().map(|x| 2.0 * x).collect::<Vec<f64>>();
        vectors.push((double(&w0), double(&u0)));
        let current: Vec<Vec<VertexId>> = Planner::shared(Arc::clone(&lattice))
            .plan_many(&w0, &u0, &tasks)
            .unwrap()
            .into_iter()
            .map(|p| p.unwrap().vertices)
            .collect();
        let refs: Vec<&[VertexId]> = current.iter().map(|p| p.as_slice()).collect();
        let weights = borrowed(&vectors);
        let mut batch = BatchPlanner::new(Arc::clone(&lattice));
        let all = batch.plan(&weights, &tasks).unwrap();
        let answered = batch.plan_disagreement(&weights, &tasks, &refs).unwrap();
        let (mut prefer, mut agree, mut expanded, mut expanded_all) = (0, 0, 0, 0);
        for (v, (p, q)) in answered.iter().zip(&all).enumerate() {
            let (w, u) = weights[v];
            for (t, (p, q)) in p.iter().zip(q).enumerate() {
                let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
                expanded += p.expanded;
                expanded_all += q.expanded;
                let reference = lattice.path_features(&current[t]).unwrap().cost(w, u);
                let cap = reference / (1.0 + DISAGREEMENT_MARGIN);
                match &p.path {
                    Some(path) => {
                        assert!(q.cost < cap, "vector {v}, task {t}: no cheaper path");
                        assert_eq!(
                            (path.first(), path.last()),
                            (Some(&tasks[t].start), Some(&tasks[t].goal))
                        );
                        let cost = lattice.path_features(path).unwrap().cost(w, u);
                        assert!((cost - p.cost).abs() <= 1e-9 * cost, "{v}, {t}");
                        assert!(p.cost < cap, "vector {v}, task {t}: {} ≥ {cap}", p.cost);
                        prefer += 1;
                    }
                    None => {
                        assert!(q.cost >= cap, "vector {v}, task {t}: {} < {cap}", q.cost);
                        assert!(p.cost <= q.cost * (1.0 + 1e-12), "{v}, {t}");
                        agree += 1;
                    }
                }
            }
        }
        // vector 0 and its double agree with every current path; not a test that cannot fail
        assert!(agree >= 2 * tasks.len(), "{agree}");
        assert!(prefer > weights.len() * tasks.len() / 2, "{prefer}");
        // the point: a known path or the first found answers most pairs
        assert!(
            2 * expanded < expanded_all,
            "{expanded} against {expanded_all}"
        );
        // the answer is the request's alone: again, and on one thread
        assert_eq!(
            batch.plan_disagreement(&weights, &tasks, &refs).unwrap(),
            answered
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut alone = BatchPlanner::new(Arc::clone(&lattice));
        let on_one = one.install(|| alone.plan_disagreement(&weights, &tasks, &refs).unwrap());
        assert_eq!(on_one, answered);
        // a map too large for the batch's buffers plans every pair one vector at a time, and
        // answers the same question: a path exactly where a cheaper one is
        let mut by_vector = BatchPlanner::new(Arc::clone(&lattice));
        by_vector.stored_costs_max = 0;
        let each = by_vector
            .plan_disagreement(&weights, &tasks, &refs)
            .unwrap();
        for (v, (p, q)) in each.iter().zip(&answered).enumerate() {
            for (t, (p, q)) in p.iter().zip(q).enumerate() {
                let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
                assert_eq!(p.path.is_some(), q.path.is_some(), "vector {v}, task {t}");
            }
        }
        // a reference that is not a path of its task is refused, naming the task
        let mut bad = current.clone();
        bad[2].swap(1, 2);
        let bad_refs: Vec<&[VertexId]> = bad.iter().map(|p| p.as_slice()).collect();
        let e = batch
            .plan_disagreement(&weights, &tasks, &bad_refs)
            .unwrap_err();
        assert!(e.to_string().contains("task 2"), "{e}");
        let e = batch
            .plan_disagreement(&weights, &tasks, &bad_refs[..3])
            .unwrap_err();
        assert!(e.to_string().contains("expected one per task"), "{e}");
    }

    #[test]
    fn the_regret_rule_finds_the_largest_regret_of_every_pair_planned() {
        let (lattice, tasks) = campus_tasks(16);
        let current = uniform_paths(&lattice, &tasks);
        let vectors = super::tests::vectors(&lattice, 24, 9);
        let p = against_every_pair(&lattice, &tasks, &current, &vectors);
        assert!(
            p.top > 0.05,
            "a test that cannot fail: the largest regret is {}",
            p.top
        );
        // the point: most pairs are cut short
        assert!(
            2 * p.left > p.pairs,
            "{} of {} pairs left unplanned",
            p.left,
            p.pairs
        );
        assert!(
            3 * p.expanded < p.expanded_all,
            "{} against {}",
            p.expanded,
            p.expanded_all
        );
        // a reference that is not a path of its task is refused, naming the task
        let weights = borrowed(&vectors);
        let mut batch = BatchPlanner::new(Arc::clone(&lattice));
        let mut bad = current.clone();
        bad[3].swap(1, 2);
        let bad_refs: Vec<&[VertexId]> = bad.iter().map(|p| p.as_slice()).collect();
        let e = batch
            .plan_max_regret(&weights, &tasks, &bad_refs)
            .unwrap_err();
        assert!(e.to_string().contains("task 3"), "{e}");
        let mut moved = current.clone();
        moved[5].remove(0);
        let moved_refs: Vec<&[VertexId]> = moved.iter().map(|p| p.as_slice()).collect();
        let e = batch
            .plan_max_regret(&weights, &tasks, &moved_refs)
            .unwrap_err();
        assert!(
            e.to_string().contains("task 5") && e.to_string().contains("runs from"),
            "{e}"
        );
    }

    #[test]
    fn capped_and_bucket_searches_plan_the_cheapest_below_their_cap_and_prove_the_rest() {
        let (lattice, tasks) = campus_tasks(12);
        let vs = super::tests::vectors(&lattice, 3, 5);
        let weights = borrowed(&vs);
        let (batch, into) = priced(&lattice, &weights, false);
        assert!(batch.width.is_some(), "campus costs suit the bucket queue");
        let mut planner = Planner::shared(Arc::clone(&lattice));
        let mut h = vec![0.0; lattice.num_vertices()];
        let (mut below, mut proven) = (0, 0);
        for task in &tasks {
            shared_heuristic(&batch, &into, task, &mut h, &mut planner);
            for costs in &batch.costs[..weights.len()] {
                let exact = planner.plan_priced(costs, task, &h, f64::INFINITY).unwrap();
                // below a known path's cost, the bucket search finds a cheapest path too
                for known in [exact.cost, exact.cost * 1.3] {
                    let found = planner.plan_priced_below(costs, task, &h, known).unwrap();
                    assert!((found.cost - exact.cost).abs() <= 1e-12 * exact.cost);
                    let path = found.path.expect("a path below the known cost");
                    assert_eq!((path[0], path[path.len() - 1]), (task.start, task.goal));
                    let edges = lattice.path_edges(&path).unwrap();
                    let sum: f64 = edges.iter().map(|&e| costs[e]).sum();
                    assert!((sum - exact.cost).abs() <= 1e-9 * exact.cost);
                }
                for factor in [0.6, 0.95, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.05, 2.0] {
                    let cap = exact.cost * factor;
                    let capped = planner.plan_priced(costs, task, &h, cap).unwrap();
                    if exact.cost < cap {
                        below += 1;
                        assert_eq!(capped.cost.to_bits(), exact.cost.to_bits());
                        let path = capped.path.expect("a path below the cap is planned");
                        let edges = lattice.path_edges(&path).unwrap();
                        let sum: f64 = edges.iter().map(|&e| costs[e]).sum();
                        assert!((sum - exact.cost).abs() <= 1e-9 * exact.cost);
                    } else {
                        proven += 1;
                        assert_eq!(capped.path, None, "cap {factor} of the cheapest");
                        assert!(capped.cost <= exact.cost && capped.cost > 0.0);
                    }
                }
            }
        }
        assert!(below > 50 && proven > 50, "{below} below, {proven} proven");
    }

    #[test]
    fn regrets_near_zero_keep_every_pair_the_selection_could_tie() {
        // samples a hair apart around uniform weights, against the uniform paths: regrets of
        // about 1e-7, where a margin relative to the largest alone would be below the
        // selection's tie window
        let (lattice, tasks) = campus_tasks(10);
        let current = uniform_paths(&lattice, &tasks);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let vectors: Vec<(Vec<f64>, Vec<f64>)> = (0..12)
            .map(|_| {
                let w = (0..lattice.cells())
                    .map(|_| 1.0 + 1e-7 * rng.random_range(-1.0..1.0))
                    .collect();
                (w, vec![1.0; lattice.primitives().len()])
            })
            .collect();
        let p = against_every_pair(&lattice, &tasks, &current, &vectors);
        assert!(
            p.top > 0.0 && p.top < 1e-5,
            "a test that cannot fail: the largest regret is {}",
            p.top
        );
        assert!(p.pruned.iter().flatten().all(|p| p.is_ok()));
    }

    #[test]
    fn a_batch_answers_an_unreachable_task_unreachable() {
        // two rooms split by a wall: the shared heuristic is ∞ at the start
        let obstacle = (0..21).map(|i| i % 7 == 3).collect();
        let map = CostMap::new(7, 3, obstacle).unwrap();
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        let task = Task {
            start: (7 + 1) * 4,
            goal: (7 + 5) * 4,
        };
        let (w, u) = (
            vec![1.0; lattice.cells()],
            vec![1.0; lattice.primitives().len()],
        );
        let plans = BatchPlanner::new(lattice)
            .plan(&[(&w, &u), (&w, &u)], &[task])
            .unwrap();
        for p in plans.iter().flatten() {
            assert!(matches!(p, Err(PlanError::Unreachable { .. })), "{p:?}");
        }
    }
}
