//! Every vector's edge costs at once, their least over the vectors, and each task's heuristic:
//! the exact cost to its goal under those least costs (a backward Dijkstra).

use crate::lattice::{Lattice, Task, VertexId};
use crate::search::{BucketWidth, Key, Planner};

/// The most edge costs (vectors × edges) a batch keeps at once, and the most heuristic values
/// (tasks × vertices for the rules with references): 2²⁵ each (256 MiB). `max-regret` keeps its
/// costs twice (by vector and interleaved), and counts both; each of its planners' lane labels
/// (vectors × vertices) are fewer than one copy.
pub const STORED_COSTS_MAX: usize = 1 << 25;

/// The lattice's edges by their target: for each vertex, the edges that enter it.
#[derive(Debug, Clone)]
pub(super) struct InEdges {
    pub(super) offsets: Vec<usize>,
    /// The source vertex of each entering edge.
    pub(super) sources: Vec<VertexId>,
    /// The index of each entering edge.
    pub(super) edges: Vec<usize>,
}

impl InEdges {
    pub(super) fn of(lattice: &Lattice) -> Self {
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
pub(super) fn cost_to_goal(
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
pub(super) fn above_every(reference: &[f64]) -> f64 {
    reference.iter().copied().fold(0.0, f64::max) * (1.0 + 1e-6)
}

/// A task's reference path's cost under each vector (`edges` its edges), and `h` its
/// heuristic ([`cost_to_goal`], stopped above every cap of the task's searches).
#[allow(clippy::too_many_arguments)]
pub(super) fn reference_and_heuristic(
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
