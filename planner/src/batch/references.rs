//! What the rules with references (`max-regret`, `disagreement`) do first: check each task's
//! reference path, price it under every vector, and give each task its shared heuristic.

use std::sync::Arc;

use super::planner::{BatchPlanner, BatchPlans, Start};
use super::pricing::InEdges;
use crate::lattice::{Lattice, Task, VertexId};
use crate::search::{check_endpoints, PlanError};

impl BatchPlanner {
    /// What a batch of a rule with references does first: check the vectors and the references
    /// (the edges of each task's, or why its searches are refused), then
    /// [`BatchPlanner::start`] with one heuristic per task; `Err` holds the batch when that
    /// answered it already.
    #[allow(clippy::type_complexity)]
    pub(super) fn start_with_references(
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
    pub(super) fn references(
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
}

/// The edges of `path` if it is a lattice path from `task.start` to `task.goal`
/// ([`Lattice::path_edges`]).
pub(super) fn reference_edges(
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
