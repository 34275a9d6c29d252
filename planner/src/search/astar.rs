//! Shortest paths on the lattice under weights `w` (per cell) and `u` (per primitive).
//!
//! A* with the Euclidean distance between cell centres as heuristic, scaled by
//! `min_j w_j + min_l u_l` (DESIGN §4: it equals the plain distance when some cell has weight 0 and
//! some primitive weight 1), with `min u` taken times the lattice's least travel time
//! per cell of length when a primitive file's motions are faster than one cell per second (never
//! for the shipped files). It is admissible and consistent: every edge costs at least
//! `(min w + min u)` times its swept length, and a swept length is at least the distance between
//! its end cells' centres (a turn in place has neither). Ties are broken deterministically: lower `f`, then higher `g`,
//! then lower vertex id; a predecessor is replaced only by a strictly cheaper one. The open list
//! ([`super::open_list`]) holds each vertex once and lowers its key in place.

use std::sync::Arc;

use super::buckets::Buckets;
use super::lanes::{LaneProof, Lanes};
use super::open_list::{Key, OpenList};
use crate::lattice::{Lattice, PathFeatures, Task, VertexId};

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Vertex ids from start to goal.
    pub vertices: Vec<VertexId>,
    /// `φ(P)` and `η(P)`.
    pub features: PathFeatures,
    /// `C(P, w, u)`, summed along the path as the search found it.
    pub cost: f64,
    /// Vertices expanded by the search.
    pub expanded: usize,
}

/// Why no path was planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A weight vector has the wrong length or a bad value.
    #[error("{0}")]
    Weights(String),
    /// A vertex id that is not on the lattice.
    #[error("{what} vertex {vertex} is out of range: the lattice has {vertices} vertices")]
    OutOfRange {
        /// `start` or `goal`.
        what: &'static str,
        /// The id.
        vertex: VertexId,
        /// Number of vertices.
        vertices: usize,
    },
    /// The start or goal cell is an obstacle (or has no edges at all).
    #[error("{what} vertex {vertex} lies in an obstacle or has no lattice edges")]
    Blocked {
        /// `start` or `goal`.
        what: &'static str,
        /// The id.
        vertex: VertexId,
    },
    /// A batch's reference path is not a lattice path of its task
    /// ([`crate::BatchPlanner::plan_max_regret`]).
    #[error("{0}")]
    Reference(String),
    /// No lattice path joins start and goal.
    #[error("the goal {goal} cannot be reached from the start {start}")]
    Unreachable {
        /// Start vertex.
        start: VertexId,
        /// Goal vertex.
        goal: VertexId,
    },
}

/// Check that `w` and `u` fit the lattice and give non-negative edge costs: `|w| = |M|`,
/// `|u| = |B|`, all finite, `w ≥ 0`, `u ≥ 0` (the learner keeps `u ≥ 1`).
pub fn check_weights(lattice: &Lattice, w: &[f64], u: &[f64]) -> Result<(), PlanError> {
    if w.len() != lattice.cells() {
        return Err(PlanError::Weights(format!(
            "cell weight vector w has {} entries, expected {} (one per cell)",
            w.len(),
            lattice.cells()
        )));
    }
    if u.len() != lattice.primitives().len() {
        return Err(PlanError::Weights(format!(
            "motion weight vector u has {} entries, expected {} (one per motion class)",
            u.len(),
            lattice.primitives().len()
        )));
    }
    if let Some(j) = w.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(PlanError::Weights(format!(
            "cell weight w[{j}] = {}: expected a finite number ≥ 0",
            w[j]
        )));
    }
    if let Some(l) = u.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(PlanError::Weights(format!(
            "motion weight u[{l}] = {}: expected a finite number ≥ 0",
            u[l]
        )));
    }
    Ok(())
}

/// Refuse a start or goal off the lattice or in an obstacle, as a search does.
pub(crate) fn check_endpoints(
    lat: &Lattice,
    start: VertexId,
    goal: VertexId,
) -> Result<(), PlanError> {
    let n = lat.num_vertices();
    for (what, v) in [("start", start), ("goal", goal)] {
        if v as usize >= n {
            return Err(PlanError::OutOfRange {
                what,
                vertex: v,
                vertices: n,
            });
        }
    }
    for (what, v) in [("start", start), ("goal", goal)] {
        if lat.out_degree(v) == 0 && !(what == "goal" && v == start) {
            // A goal with no out-edges lies in an obstacle (a free cell hemmed in so that no
            // primitive leaves it cannot be entered either).
            return Err(PlanError::Blocked { what, vertex: v });
        }
    }
    Ok(())
}

/// The heuristic's factor: every edge costs at least `(min w + min u · r)` per unit of length,
/// `r` the lattice's least travel time per cell of length ([`Lattice::time_per_length`], 1 for
/// the paper's set, where a travel time is the length).
fn heuristic_scale(lattice: &Lattice, w: &[f64], u: &[f64]) -> f64 {
    let min_w = w.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
    let min_u = u.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
    min_w + min_u * lattice.time_per_length()
}

/// The cost of every edge of the lattice under `w`, `u` (eq. 1), into `costs` (indexed by edge).
pub fn price_edges(lattice: &Lattice, w: &[f64], u: &[f64], costs: &mut Vec<f64>) {
    costs.clear();
    costs.resize(lattice.num_edges(), 0.0);
    for v in 0..lattice.num_vertices() as VertexId {
        for (e, _, l) in lattice.out_edges(v) {
            costs[e] = lattice.edge_cost(v, l, w, u);
        }
    }
}

/// [`price_edges`] of many weight vectors at once, the same numbers: `costs[v]` gets the cost
/// of every edge under `weights[v]`, and `least` the least of them by edge. The vertices are
/// split among rayon's threads, every edge priced under all vectors side by side.
pub fn price_edges_many(
    lattice: &Lattice,
    weights: &[(&[f64], &[f64])],
    costs: &mut [Vec<f64>],
    least: &mut Vec<f64>,
) {
    price_edges_side_by_side(lattice, weights, costs, least, None);
}

/// [`price_edges_many`], and with `interleaved` every edge's costs side by side as well
/// (`interleaved[e · vectors + v]`, for [`super::lanes::Lanes`]).
pub(crate) fn price_edges_side_by_side(
    lattice: &Lattice,
    weights: &[(&[f64], &[f64])],
    costs: &mut [Vec<f64>],
    least: &mut Vec<f64>,
    mut interleaved: Option<&mut Vec<f64>>,
) {
    use rayon::prelude::*;
    let (vectors, edges) = (weights.len(), lattice.num_edges());
    let interleave = |of: &mut dyn Iterator<Item = &[f64]>, len: usize| -> Vec<f64> {
        let mut t = vec![0.0; len * vectors];
        for (v, x) in of.enumerate() {
            for (j, &x) in x.iter().enumerate() {
                t[j * vectors + v] = x;
            }
        }
        t
    };
    let w_t = interleave(&mut weights.iter().map(|x| x.0), lattice.cells());
    let u_t = interleave(&mut weights.iter().map(|x| x.1), lattice.primitives().len());
    // every entry is written below: a buffer of the right length is kept as it is
    for c in costs.iter_mut().chain(std::iter::once(&mut *least)) {
        c.resize(edges, 0.0);
    }
    if let Some(t) = interleaved.as_deref_mut() {
        t.resize(edges * vectors, 0.0);
    }
    // the vertices in parts, each part's edges a slice of every vector's costs
    let parts = (4 * rayon::current_num_threads()).clamp(1, lattice.num_vertices().max(1));
    let per_part = lattice.num_vertices().div_ceil(parts);
    let bounds: Vec<(usize, usize)> = (0..parts)
        .map(|p| {
            let a = (p * per_part).min(lattice.num_vertices());
            let b = ((p + 1) * per_part).min(lattice.num_vertices());
            (a, b)
        })
        .collect();
    let edge_at = |v: usize| lattice.first_edge(v);
    // per part: its slice of every vector's costs, then of `least`
    let mut slices: Vec<Vec<&mut [f64]>> = (0..parts).map(|_| Vec::new()).collect();
    for c in costs.iter_mut().chain(std::iter::once(&mut *least)) {
        let mut rest = &mut c[..];
        for (p, &(a, b)) in bounds.iter().enumerate() {
            let (this, after) = rest.split_at_mut(edge_at(b) - edge_at(a));
            slices[p].push(this);
            rest = after;
        }
    }
    // and per part, its slice of the interleaved costs
    let mut side: Vec<Option<&mut [f64]>> = (0..parts).map(|_| None).collect();
    if let Some(t) = interleaved {
        let mut rest = &mut t[..];
        for (p, &(a, b)) in bounds.iter().enumerate() {
            let (this, after) = rest.split_at_mut((edge_at(b) - edge_at(a)) * vectors);
            side[p] = Some(this);
            rest = after;
        }
    }
    slices
        .into_par_iter()
        .zip(side)
        .zip(bounds)
        .for_each(|((mut out, mut side), (a, b))| {
            let Some(least) = out.pop() else {
                return;
            };
            let mut c = vec![0.0; vectors];
            let base = edge_at(a);
            for v in a..b {
                for (e, _, l) in lattice.out_edges(v as VertexId) {
                    lattice.edge_cost_many(v as VertexId, l, &w_t, &u_t, &mut c);
                    let i = e - base;
                    for (out, &c) in out.iter_mut().zip(&c) {
                        out[i] = c;
                    }
                    least[i] = c.iter().copied().fold(f64::INFINITY, f64::min);
                    if let Some(side) = side.as_deref_mut() {
                        side[i * vectors..(i + 1) * vectors].copy_from_slice(&c);
                    }
                }
            }
        });
}

/// Buckets of `f` in [`Planner::search_buckets`], from `h(start)` to the cap.
const PROOF_BUCKETS: usize = 256;

/// What [`Planner::search_buckets`] found.
enum Bucketed {
    /// Every path costs at least `bound`.
    AtLeast { bound: f64, expanded: usize },
    /// A path costs less than the cap (the search stopped at the first).
    Below { expanded: usize },
    /// The cheapest path costs `cost` (its predecessors kept).
    Goal { cost: f64, expanded: usize },
}

/// How [`Planner::search_core`] ended.
enum Reached {
    Goal { cost: f64, expanded: usize },
    AtLeast { bound: f64, expanded: usize },
}

/// Search state of one vertex.
#[derive(Debug, Clone, Copy)]
struct Node {
    g: f64,
    parent: VertexId,
    stamp: u32,
}

/// A shortest-path planner over one lattice; it keeps its search buffers between queries.
#[derive(Debug, Clone)]
pub struct Planner {
    lattice: Arc<Lattice>,
    /// Per vertex: the best cost found, its predecessor and the search that set them, kept
    /// together so a relaxation touches one cache line.
    nodes: Vec<Node>,
    generation: u32,
    open: OpenList,
    edge_costs: Vec<f64>,
    buckets: Buckets,
    lanes: Lanes,
}

impl Planner {
    /// A planner for `lattice`.
    pub fn new(lattice: Lattice) -> Self {
        Self::shared(Arc::new(lattice))
    }

    /// A planner for a lattice shared with other planners (one per thread, say).
    pub fn shared(lattice: Arc<Lattice>) -> Self {
        let n = lattice.num_vertices();
        Self {
            lattice,
            nodes: vec![
                Node {
                    g: f64::INFINITY,
                    parent: 0,
                    stamp: 0,
                };
                n
            ],
            generation: 0,
            open: OpenList::new(n),
            edge_costs: Vec::new(),
            buckets: Buckets::default(),
            lanes: Lanes::default(),
        }
    }

    /// Its open list, for another search between its own (the batch's backward Dijkstra).
    pub(crate) fn open_list(&mut self) -> &mut OpenList {
        &mut self.open
    }

    /// Its bucket queue, for the batch's backward Dijkstra.
    pub(crate) fn buckets(&mut self) -> &mut Buckets {
        &mut self.buckets
    }

    /// The proof of many vectors at once `task` has ([`Lanes::prove`]): which of the lanes of
    /// `caps` (edge costs side by side, `costs[e · lanes + v]`) have a path below their cap.
    pub(crate) fn prove_lanes(
        &mut self,
        costs: &[f64],
        task: &Task,
        h: &[f64],
        caps: &[f64],
    ) -> LaneProof {
        let lattice = Arc::clone(&self.lattice);
        self.lanes
            .prove(&lattice, costs, h, task.start, task.goal, caps)
    }

    /// The lattice it plans on.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// The shared handle of the lattice.
    pub fn lattice_arc(&self) -> &Arc<Lattice> {
        &self.lattice
    }

    /// The cheapest path from `start` to `goal` under `w`, `u` (A*).
    pub fn plan(
        &mut self,
        w: &[f64],
        u: &[f64],
        start: VertexId,
        goal: VertexId,
    ) -> Result<Plan, PlanError> {
        check_weights(&self.lattice, w, u)?;
        self.plan_checked(w, u, start, goal, true)
    }

    /// The cheapest path cost by plain Dijkstra (no heuristic), for cross-checks.
    pub fn dijkstra(
        &mut self,
        w: &[f64],
        u: &[f64],
        start: VertexId,
        goal: VertexId,
    ) -> Result<Plan, PlanError> {
        check_weights(&self.lattice, w, u)?;
        self.plan_checked(w, u, start, goal, false)
    }

    /// [`Planner::plan`] for weights already checked with [`check_weights`]; `heuristic: false`
    /// runs plain Dijkstra. Edge costs are computed as the search reaches them.
    pub fn plan_checked(
        &mut self,
        w: &[f64],
        u: &[f64],
        start: VertexId,
        goal: VertexId,
        heuristic: bool,
    ) -> Result<Plan, PlanError> {
        let scale = if heuristic {
            heuristic_scale(&self.lattice, w, u)
        } else {
            0.0
        };
        let lat = Arc::clone(&self.lattice);
        self.search(start, goal, scale, |e, v| {
            lat.edge_cost(v, lat.edge_motion(e), w, u)
        })
    }

    /// Plan every task under the same weights: the edge costs of eq. (1) are computed once for
    /// the whole lattice, then each task is an A* query over them.
    pub fn plan_many(
        &mut self,
        w: &[f64],
        u: &[f64],
        tasks: &[Task],
    ) -> Result<Vec<Result<Plan, PlanError>>, PlanError> {
        check_weights(&self.lattice, w, u)?;
        let lat = Arc::clone(&self.lattice);
        let mut costs = std::mem::take(&mut self.edge_costs);
        price_edges(&lat, w, u, &mut costs);
        let scale = heuristic_scale(&self.lattice, w, u);
        let plans = tasks
            .iter()
            .map(|t| self.search(t.start, t.goal, scale, |e, _| costs[e]))
            .collect();
        self.edge_costs = costs;
        Ok(plans)
    }

    /// A* from `start` to `goal` with heuristic `scale × distance` and edge costs from `cost`
    /// (called with edge index and source vertex).
    fn search(
        &mut self,
        start: VertexId,
        goal: VertexId,
        scale: f64,
        cost: impl Fn(usize, VertexId) -> f64,
    ) -> Result<Plan, PlanError> {
        let lat = Arc::clone(&self.lattice);
        let width = lat.width();
        let headings = lat.headings();
        let goal_cell = goal as usize / headings;
        let (gx, gy) = ((goal_cell % width) as f64, (goal_cell / width) as f64);
        let h = |v: VertexId| {
            let c = v as usize / headings;
            let (dx, dy) = ((c % width) as f64 - gx, (c / width) as f64 - gy);
            scale * (dx * dx + dy * dy).sqrt()
        };
        self.search_with(start, goal, h, cost)
    }

    /// Plan `task` over edge costs priced already (`costs[e]`, every one ≥ 0) with the
    /// heuristic `h[v]`, which must be consistent for them (`h[v] ≤ costs[e] + h[t]` on every
    /// edge `e = (v, t)`, and `h[goal] = 0`; `∞` where the goal cannot be reached), as
    /// [`crate::BatchPlanner`]'s per-task lower bounds are. The search gives up once it proves
    /// that no path costs less than `cap` (`f64::INFINITY`: never): then the plan has no path
    /// and its cost is that lower bound. With a cap, [`Planner::prove_at_least`] tries that
    /// proof first, and only a task with a path below the cap is then searched by A* (its
    /// expanded vertices count both). No features are computed.
    pub(crate) fn plan_priced(
        &mut self,
        costs: &[f64],
        task: &Task,
        h: &[f64],
        cap: f64,
    ) -> Result<BatchPlan, PlanError> {
        let (start, goal) = (task.start, task.goal);
        let mut proof = 0;
        if cap.is_finite() {
            check_endpoints(&self.lattice, start, goal)?;
            match self.prove_at_least(start, goal, h, costs, cap) {
                Bucketed::AtLeast { bound, expanded } => {
                    return Ok(BatchPlan {
                        path: None,
                        cost: bound,
                        expanded,
                    })
                }
                // a path below the cap: the exact search finds the cheapest
                Bucketed::Below { expanded } | Bucketed::Goal { expanded, .. } => proof = expanded,
            }
        }
        let reached = self.search_core(start, goal, |v| h[v as usize], |e, _| costs[e], cap)?;
        Ok(match reached {
            Reached::Goal { cost, expanded } => BatchPlan {
                path: Some(self.path_to(start, goal)),
                cost,
                expanded: proof + expanded,
            },
            Reached::AtLeast { bound, expanded } => BatchPlan {
                path: None,
                cost: bound,
                expanded: proof + expanded,
            },
        })
    }

    /// [`Planner::plan_priced`] of a task with a path known to cost `known` (finite; say the
    /// robot's current path): the cheapest path, by [`Planner::search_buckets`] below a cap a
    /// hair above `known` instead of A* (between paths of equal cost the choice may differ).
    pub(crate) fn plan_priced_below(
        &mut self,
        costs: &[f64],
        task: &Task,
        h: &[f64],
        known: f64,
    ) -> Result<BatchPlan, PlanError> {
        let (start, goal) = (task.start, task.goal);
        check_endpoints(&self.lattice, start, goal)?;
        // above `known` by more than any rounding of a sum along its path
        let cap = known + 1e-9 * known.abs() + 1e-12;
        if !cap.is_finite() || start == goal {
            return self.plan_priced(costs, task, h, f64::INFINITY);
        }
        Ok(
            match self.search_buckets(start, goal, h, costs, cap, false) {
                Bucketed::Goal { cost, expanded } => BatchPlan {
                    path: Some(self.path_to(start, goal)),
                    cost,
                    expanded,
                },
                // no path below the known one's cost: it was not a path of this task's
                Bucketed::AtLeast { .. } | Bucketed::Below { .. } => {
                    return self.plan_priced(costs, task, h, f64::INFINITY)
                }
            },
        )
    }

    /// A path of `task` that costs less than `cap` under `costs`, or the proof that none does
    /// (with the consistent heuristic `h`, as [`Planner::plan_priced`]'s): the first path the
    /// proof search ([`Planner::search_buckets`]) meets below the cap, not necessarily the
    /// cheapest, with its cost; else no path, and a lower bound on the cheapest (the cap, or
    /// `h(start)` when more).
    pub(crate) fn plan_priced_any_below(
        &mut self,
        costs: &[f64],
        task: &Task,
        h: &[f64],
        cap: f64,
    ) -> Result<BatchPlan, PlanError> {
        let (start, goal) = (task.start, task.goal);
        check_endpoints(&self.lattice, start, goal)?;
        if !cap.is_finite() {
            return self.plan_priced(costs, task, h, f64::INFINITY);
        }
        if start == goal {
            // the empty path costs nothing
            return Ok(if cap > 0.0 {
                BatchPlan {
                    path: Some(vec![start]),
                    cost: 0.0,
                    expanded: 0,
                }
            } else {
                BatchPlan {
                    path: None,
                    cost: 0.0,
                    expanded: 0,
                }
            });
        }
        Ok(
            match self.search_buckets(start, goal, h, costs, cap, true) {
                // (a first-path search ends `Below`; a cheapest path is a path below the cap too)
                Bucketed::Below { expanded } | Bucketed::Goal { expanded, .. } => BatchPlan {
                    path: Some(self.path_to(start, goal)),
                    cost: self.nodes[goal as usize].g,
                    expanded,
                },
                Bucketed::AtLeast { bound, expanded } => BatchPlan {
                    path: None,
                    cost: bound,
                    expanded,
                },
            },
        )
    }

    /// Whether every path from `start` to `goal` costs at least `cap` (finite), over edge costs
    /// `costs` with the consistent heuristic `h` (as [`Planner::plan_priced`]'s): the vertices
    /// of `f = g + h < cap` are searched exhaustively ([`Planner::search_buckets`]), and the
    /// first path found below the cap ends the search.
    fn prove_at_least(
        &mut self,
        start: VertexId,
        goal: VertexId,
        h: &[f64],
        costs: &[f64],
        cap: f64,
    ) -> Bucketed {
        if start == goal {
            return Bucketed::Below { expanded: 0 };
        }
        self.search_buckets(start, goal, h, costs, cap, true)
    }

    /// The vertices of `f = g + h < cap` (`cap` finite) searched exhaustively, not in exact
    /// order of `f` but in buckets of it ([`PROOF_BUCKETS`] from `h(start)` to `cap`, each
    /// emptied last in, first out), a vertex whose `g` falls after it was expanded expanded
    /// again (label correcting). No binary heap, so each step is cheaper than A*'s, and few
    /// are repeated: only a vertex lowered from within its own bucket. Every `g` found is a
    /// path's cost. With `first`, the first path to the goal below the cap ends the search
    /// ([`Bucketed::Below`]); without, each path found lowers the cap to its cost, so the last
    /// is the cheapest ([`Bucketed::Goal`], its predecessors kept). Exhausting the vertices
    /// below the cap proves that no path costs less ([`Bucketed::AtLeast`]). `start ≠ goal`.
    fn search_buckets(
        &mut self,
        start: VertexId,
        goal: VertexId,
        h: &[f64],
        costs: &[f64],
        mut cap: f64,
        first: bool,
    ) -> Bucketed {
        let lat = Arc::clone(&self.lattice);
        let gen = self.next_generation();
        let f0 = h[start as usize];
        if f0 >= cap {
            return Bucketed::AtLeast {
                bound: f0,
                expanded: 0,
            };
        }
        let per_cost = PROOF_BUCKETS as f64 / (cap - f0);
        let bucket = |f: f64| (((f - f0) * per_cost) as usize).min(PROOF_BUCKETS - 1);
        let buckets = self.buckets.proof_buckets(PROOF_BUCKETS);
        self.nodes[start as usize] = Node {
            g: 0.0,
            parent: start,
            stamp: gen,
        };
        buckets[0].push((start, 0.0));
        let (mut expanded, mut found) = (0, false);
        for k in 0..PROOF_BUCKETS {
            while let Some((v, g)) = buckets[k].pop() {
                // an entry left behind when its vertex was lowered again, or by a lower cap
                if self.nodes[v as usize].g != g || g + h[v as usize] >= cap {
                    continue;
                }
                expanded += 1;
                let (first_edge, targets) = lat.out_targets(v);
                let out = &costs[first_edge..first_edge + targets.len()];
                for (&t, &c) in targets.iter().zip(out) {
                    let ng = g + c;
                    let ti = t as usize;
                    let node = &mut self.nodes[ti];
                    let fresh = node.stamp != gen;
                    if fresh || ng < node.g {
                        let f = ng + h[ti];
                        if f >= cap {
                            continue;
                        }
                        *node = Node {
                            g: ng,
                            parent: v,
                            stamp: gen,
                        };
                        if t == goal {
                            if first {
                                buckets.iter_mut().for_each(Vec::clear);
                                return Bucketed::Below { expanded };
                            }
                            (cap, found) = (ng, true);
                            continue;
                        }
                        // never before bucket k: h is consistent (up to rounding)
                        buckets[bucket(f).max(k)].push((t, ng));
                    }
                }
            }
        }
        if found {
            Bucketed::Goal {
                cost: cap,
                expanded,
            }
        } else {
            Bucketed::AtLeast {
                bound: cap,
                expanded,
            }
        }
    }

    /// A* from `start` to `goal` with the heuristic `h` and edge costs from `cost`.
    fn search_with(
        &mut self,
        start: VertexId,
        goal: VertexId,
        h: impl Fn(VertexId) -> f64,
        cost: impl Fn(usize, VertexId) -> f64,
    ) -> Result<Plan, PlanError> {
        let Reached::Goal { cost, expanded } =
            self.search_core(start, goal, h, cost, f64::INFINITY)?
        else {
            return Err(PlanError::Unreachable { start, goal });
        };
        let vertices = self.path_to(start, goal);
        let features = self
            .lattice
            .path_features(&vertices)
            .map_err(|e| PlanError::Weights(format!("internal: planned path invalid: {e}")))?;
        Ok(Plan {
            vertices,
            features,
            cost,
            expanded,
        })
    }

    /// A* from `start` to `goal` with the heuristic `h` and edge costs from `cost`, giving up
    /// once every path left costs at least `cap` (a vertex whose `f` reaches `cap` is never
    /// queued). With `cap = ∞` it either reaches the goal or fails `Unreachable`.
    fn search_core(
        &mut self,
        start: VertexId,
        goal: VertexId,
        h: impl Fn(VertexId) -> f64,
        cost: impl Fn(usize, VertexId) -> f64,
        cap: f64,
    ) -> Result<Reached, PlanError> {
        check_endpoints(&self.lattice, start, goal)?;
        let lat = Arc::clone(&self.lattice);
        let gen = self.next_generation();
        self.open.clear();
        self.nodes[start as usize] = Node {
            g: 0.0,
            parent: start,
            stamp: gen,
        };
        let mut expanded = 0;
        let f0 = h(start);
        if cap.is_finite() && f0 >= cap {
            return Ok(Reached::AtLeast {
                bound: f0,
                expanded,
            });
        }
        self.open.push_or_decrease(Key::new(f0, 0.0, start), true);
        while let Some(key) = self.open.pop() {
            let v = key.vertex();
            let g = self.nodes[v as usize].g;
            if v == goal {
                return Ok(Reached::Goal { cost: g, expanded });
            }
            expanded += 1;
            let (first, targets) = lat.out_targets(v);
            for (i, &t) in targets.iter().enumerate() {
                let e = first + i;
                let ng = g + cost(e, v);
                let ti = t as usize;
                let node = &mut self.nodes[ti];
                let fresh = node.stamp != gen;
                if fresh || ng < node.g {
                    let f = ng + h(t);
                    if cap.is_finite() && f >= cap {
                        // never expanded before the search gives up
                        continue;
                    }
                    *node = Node {
                        g: ng,
                        parent: v,
                        stamp: gen,
                    };
                    self.open.push_or_decrease(Key::new(f, ng, t), fresh);
                }
            }
        }
        if cap.is_finite() {
            Ok(Reached::AtLeast {
                bound: cap,
                expanded,
            })
        } else {
            Err(PlanError::Unreachable { start, goal })
        }
    }

    /// The path the last search found from `start` to `goal`, from the predecessors.
    fn path_to(&self, start: VertexId, goal: VertexId) -> Vec<VertexId> {
        let mut vertices = vec![goal];
        let mut v = goal;
        while v != start {
            v = self.nodes[v as usize].parent;
            vertices.push(v);
        }
        vertices.reverse();
        vertices
    }

    fn next_generation(&mut self) -> u32 {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.nodes.iter_mut().for_each(|n| n.stamp = 0);
            self.generation = 1;
        }
        self.generation
    }

    /// Whether `goal` can be reached from `start` at all (breadth-first, no weights).
    pub fn reachable(&mut self, start: VertexId, goal: VertexId) -> bool {
        let lat = Arc::clone(&self.lattice);
        let n = lat.num_vertices();
        if start as usize >= n || goal as usize >= n {
            return false;
        }
        let gen = self.next_generation();
        let mut queue = std::collections::VecDeque::new();
        self.nodes[start as usize].stamp = gen;
        queue.push_back(start);
        while let Some(v) = queue.pop_front() {
            if v == goal {
                return true;
            }
            for (_, t, _) in lat.out_edges(v) {
                if self.nodes[t as usize].stamp != gen {
                    self.nodes[t as usize].stamp = gen;
                    queue.push_back(t);
                }
            }
        }
        false
    }
}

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
