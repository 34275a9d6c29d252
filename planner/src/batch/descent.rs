//! A walk down a task's heuristic: the path it leads to under one vector's costs, when that
//! path stays below a cap (both rules try it before any search).

use crate::lattice::{Lattice, Task, VertexId};

/// A path of `task` walked down `h` (a consistent lower bound on the cost to the goal under
/// the edge costs `costs`, by edge): from each vertex the edge of the least
/// `costs[e] + h[target]`. Under the costs `h` is exact for ([`cost_to_goal`]'s), the cheapest
/// path. Its edges and its vertices (start to goal); `None` when the goal cannot be reached,
/// or once the walk proves that it would cost at least `cap`.
pub(super) fn descend(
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
