//! Tasks: start and goal vertices to plan between (DESIGN §8).
//!
//! The goal is a vertex: position and heading. A task is reached only at that heading.

use rand::Rng;

use crate::lattice::{Task, VertexId};
use crate::search::Planner;

/// Why tasks could not be drawn.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct TaskError(pub String);

/// Draw `count` random tasks: start and goal on free cells with lattice edges, the goal
/// reachable from the start, Euclidean distance between their cells at least a third of the
/// map's diagonal, none equal to a task in `exclude` or to each other.
pub fn draw_tasks<R: Rng>(
    planner: &mut Planner,
    rng: &mut R,
    count: usize,
    exclude: &[Task],
) -> Result<Vec<Task>, TaskError> {
    let lat = planner.lattice();
    let (w, h) = (lat.width(), lat.height());
    let headings = lat.headings();
    let min_dist = (w as f64).hypot(h as f64) / 3.0;
    let candidates: Vec<VertexId> = (0..lat.num_vertices() as VertexId)
        .filter(|&v| lat.out_degree(v) > 0)
        .collect();
    if candidates.len() < 2 {
        return Err(TaskError(format!(
            "the map has no two free cells with lattice edges: cannot draw {count} tasks"
        )));
    }
    let mut tasks: Vec<Task> = Vec::with_capacity(count);
    let budget = 2000 * count.max(1) + 10_000;
    let mut tries = 0;
    while tasks.len() < count {
        tries += 1;
        if tries > budget {
            return Err(TaskError(format!(
                "found only {} of {count} tasks whose start and goal are connected and at least {:.1} cells apart ({tries} draws): the map is too small or too fragmented for that many tasks",
                tasks.len(),
                min_dist
            )));
        }
        let s = candidates[rng.random_range(0..candidates.len())];
        let g = candidates[rng.random_range(0..candidates.len())];
        let (cs, cg) = (s as usize / headings, g as usize / headings);
        let d = ((cs % w) as f64 - (cg % w) as f64).hypot((cs / w) as f64 - (cg / w) as f64);
        if d < min_dist {
            continue;
        }
        let t = Task { start: s, goal: g };
        if exclude.contains(&t) || tasks.contains(&t) {
            continue;
        }
        if !planner.reachable(s, g) {
            continue;
        }
        tasks.push(t);
    }
    Ok(tasks)
}
