//! The naive baseline of the paper's experiment 2 (eq. 13): for each correction `(P, Q)`,
//!
//! ```text
//! w_j ← 2 w_j   if φ_j(P) > 0 and φ_j(Q) = 0   (cell only on the presented path: penalise)
//! w_j ← w_j / 2 if φ_j(P) = 0 and φ_j(Q) > 0   (cell only on the correction: reward)
//! w_j ← w_j     otherwise
//! ```
//!
//! Motion weights stay at the prior `u = 1`; the margin ε and λ play no part (they are still
//! validated, so every method accepts the same inputs).

use std::collections::BTreeSet;
use std::time::Instant;

use crate::problem::{rows_of, ConstraintRow, QpShape};
use crate::{Correction, LearnError, Method, SolveStatus, Update, WeightUpdate};

/// The naive learner ([`Method::Naive`]).
#[derive(Debug, Clone)]
pub struct Naive {
    shape: QpShape,
    rows: usize,
    w: Vec<f64>,
    u: Vec<f64>,
}

impl Naive {
    /// A naive learner at the prior `w = 1`, `u = 1` (λ is validated but unused).
    pub fn new(shape: QpShape, lambda: f64) -> Result<Self, LearnError> {
        crate::problem::validate_lambda(lambda)?;
        shape.validate()?;
        Ok(Self {
            shape,
            rows: 0,
            w: vec![1.0; shape.cells()],
            u: vec![1.0; shape.primitives],
        })
    }

    /// Applies eq. (13) for one (already validated) correction to `w`.
    fn apply(w: &mut [f64], c: &Correction) {
        let crossed = |f: &planner::PathFeatures| -> BTreeSet<usize> {
            f.env
                .iter()
                .filter(|&&(_, len)| len > 0.0)
                .map(|&(j, _)| j as usize)
                .collect()
        };
        let (p, q) = (crossed(&c.presented), crossed(&c.corrected));
        for &j in p.difference(&q) {
            w[j] *= 2.0;
        }
        for &j in q.difference(&p) {
            w[j] /= 2.0;
        }
    }

    fn update(&self, start: Instant) -> Update {
        Update {
            w: self.w.clone(),
            u: self.u.clone(),
            status: SolveStatus::Heuristic,
            iterations: 0,
            solve_time: start.elapsed(),
            active_bounds: 0,
        }
    }
}

impl WeightUpdate for Naive {
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError> {
        let start = Instant::now();
        ConstraintRow::new(&self.shape, c, self.rows)?;
        Self::apply(&mut self.w, c);
        self.rows += 1;
        Ok(self.update(start))
    }

    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError> {
        let start = Instant::now();
        rows_of(&self.shape, rows)?;
        self.w = vec![1.0; self.shape.cells()];
        for c in rows {
            Self::apply(&mut self.w, c);
        }
        self.rows = rows.len();
        Ok(self.update(start))
    }

    fn weights(&self) -> (&[f64], &[f64]) {
        (&self.w, &self.u)
    }

    fn len(&self) -> usize {
        self.rows
    }

    fn method(&self) -> Method {
        Method::Naive
    }
}
