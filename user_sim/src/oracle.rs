//! What every simulated user and the scorer share: a planner on the lattice, the hidden
//! preferences, and the optimal path `P*` of each task under them, cached.

use std::collections::HashMap;

use planner::{check_weights, Lattice, PathFeatures, Planner, Task, VertexId};

use crate::error::UserError;
use crate::preferences::HiddenPreferences;

/// Relative tolerance of "optimal": `C(P, w*, u*) ≤ C(P*, w*, u*) · (1 + 1e-9)` (DESIGN §6).
pub const OPTIMALITY_TOLERANCE: f64 = 1e-9;

/// The optimal path of a task under the hidden preferences.
#[derive(Debug, Clone)]
pub(crate) struct Optimum {
    /// `P*`, vertex ids from start to goal.
    pub path: Vec<VertexId>,
    /// `C(P*, w*, u*)`, computed from the path's features (as every other cost here).
    pub cost: f64,
}

/// A planner with hidden preferences and a cache of optimal paths.
#[derive(Debug, Clone)]
pub(crate) struct Oracle {
    pub planner: Planner,
    pub hidden: HiddenPreferences,
    optimal: HashMap<Task, Optimum>,
}

impl Oracle {
    /// An oracle on `lattice`; the preferences must fit its cells and primitives.
    pub fn new(lattice: Lattice, hidden: HiddenPreferences) -> Result<Self, UserError> {
        hidden.check_sizes(lattice.cells(), lattice.primitives().len())?;
        Ok(Self {
            planner: Planner::new(lattice),
            hidden,
            optimal: HashMap::new(),
        })
    }

    /// The lattice.
    pub fn lattice(&self) -> &Lattice {
        self.planner.lattice()
    }

    /// `P*` and `C(P*, w*, u*)` of `task`, planned once and cached.
    pub fn optimum(&mut self, task: Task) -> Result<Optimum, UserError> {
        if let Some(o) = self.optimal.get(&task) {
            return Ok(o.clone());
        }
        let plan = self
            .planner
            .plan(self.hidden.w(), self.hidden.u(), task.start, task.goal)?;
        let o = Optimum {
            cost: self.hidden.cost(&plan.features),
            path: plan.vertices,
        };
        self.optimal.insert(task, o.clone());
        Ok(o)
    }

    /// `C(P*, w*, u*)` for `task`, from the same cache as [`Oracle::optimum`].
    pub fn optimal_cost(&mut self, task: Task) -> Result<f64, UserError> {
        if let Some(o) = self.optimal.get(&task) {
            return Ok(o.cost);
        }
        Ok(self.optimum(task)?.cost)
    }

    /// Validate `path` as a lattice path from the task's start to its goal; its features and
    /// `C(P, w*, u*)`.
    pub fn evaluate(
        &self,
        task: Task,
        path: &[VertexId],
    ) -> Result<(PathFeatures, f64), UserError> {
        let features = self
            .lattice()
            .path_features(path)
            .map_err(|source| UserError::Path {
                start: task.start,
                goal: task.goal,
                source,
            })?;
        // path_features rejects the empty path, so both ends exist.
        let (first, last) = match (path.first(), path.last()) {
            (Some(&f), Some(&l)) => (f, l),
            _ => {
                return Err(UserError::Path {
                    start: task.start,
                    goal: task.goal,
                    source: planner::PathError::Empty,
                })
            }
        };
        if first != task.start || last != task.goal {
            return Err(UserError::PathEnds {
                start: task.start,
                goal: task.goal,
                first,
                last,
            });
        }
        let cost = self.hidden.cost(&features);
        Ok((features, cost))
    }

    /// Check the weights a path was planned with: sizes of the lattice, finite, `w ≥ 0`, `u ≥ 0`.
    /// Assumption 1's first half: `None` when `presented` is optimal under the hidden weights
    /// (`C(P) ≤ C(P*)(1 + tol)`: the user accepts), else `C(P)` and the optimum to improve on.
    /// Checks the planning weights and the path first.
    pub fn assess(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Option<(f64, Optimum)>, UserError> {
        self.check_planning_weights(w, u)?;
        let (_, c_p) = self.evaluate(task, presented)?;
        let best = self.optimum(task)?;
        Ok((c_p > best.cost * (1.0 + OPTIMALITY_TOLERANCE)).then_some((c_p, best)))
    }

    pub fn check_planning_weights(&self, w: &[f64], u: &[f64]) -> Result<(), UserError> {
        check_weights(self.lattice(), w, u).map_err(|e| {
            UserError::Weights(format!(
                "the weights the presented path was planned with: {e}"
            ))
        })
    }
}
