//! The loss of paths under the hidden preferences (DESIGN §8, paper eq. 6 as its proof uses it):
//! the relative error `C(P_j, w*, u*) / C(P*_j, w*, u*) − 1` of a path `P_j` for task `j`.

use planner::{Lattice, Task, VertexId};

use crate::error::UserError;
use crate::oracle::{Oracle, OPTIMALITY_TOLERANCE};
use crate::preferences::HiddenPreferences;

/// Scores paths against the hidden preferences, caching `C(P*_j, w*, u*)` per task.
///
/// Relative errors at or below the users' optimality tolerance (1e-9) are reported as exactly 0:
/// the same rule by which a user accepts a path, so a task scores 0 exactly when its user would
/// accept the path (ties between different optimal paths differ only by rounding).
#[derive(Debug, Clone)]
pub struct Scorer {
    oracle: Oracle,
}

impl Scorer {
    /// A scorer on `lattice` with `hidden` preferences (which must fit the lattice).
    pub fn new(lattice: Lattice, hidden: HiddenPreferences) -> Result<Self, UserError> {
        Ok(Self {
            oracle: Oracle::new(lattice, hidden)?,
        })
    }

    /// `C(P*_j, w*, u*)` of a task (planned once, then cached).
    pub fn optimal_cost(&mut self, task: Task) -> Result<f64, UserError> {
        self.oracle.optimal_cost(task)
    }

    /// `C(P, w*, u*) / C(P*, w*, u*) − 1` of `path` for `task` (0 when within 1e-9). Errors when
    /// the path is not a lattice path from the task's start to its goal.
    pub fn relative_error(&mut self, task: Task, path: &[VertexId]) -> Result<f64, UserError> {
        let (_, c_p) = self.oracle.evaluate(task, path)?;
        let c_star = self.optimal_cost(task)?;
        if c_star <= 0.0 {
            // Only an empty optimal path costs 0 (u ≥ 1 and every primitive takes time).
            return if c_p <= 0.0 {
                Ok(0.0)
            } else {
                Err(UserError::Degenerate {
                    start: task.start,
                    goal: task.goal,
                    cost: c_p,
                })
            };
        }
        let e = c_p / c_star - 1.0;
        Ok(if e <= OPTIMALITY_TOLERANCE { 0.0 } else { e })
    }

    /// The relative error of `paths[j]` for `tasks[j]`, for every `j`.
    pub fn relative_errors(
        &mut self,
        tasks: &[Task],
        paths: &[Vec<VertexId>],
    ) -> Result<Vec<f64>, UserError> {
        one_path_per_task(tasks.len(), paths.len())?;
        tasks
            .iter()
            .zip(paths)
            .map(|(&t, p)| self.relative_error(t, p))
            .collect()
    }
}

/// SCORE's lists must be as long as each other: one path per task.
pub(crate) fn one_path_per_task(tasks: usize, paths: usize) -> Result<(), UserError> {
    if tasks != paths {
        return Err(UserError::Length {
            what: format!("the path list for {tasks} tasks"),
            got: paths,
            expected: tasks,
        });
    }
    Ok(())
}
