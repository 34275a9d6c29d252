//! A confidence per correction, learned from how consistent it is with the others
//! (`--slack C --confidence adaptive`; in the spirit of Bobu et al.'s situational confidence).
//!
//! A fixed slack penalty `C` trusts every correction alike: a small `C` lets contradicting
//! corrections go but also gives up on consistent ones (more training error), a large `C` is the
//! hard QP. Here each correction's hinge is replaced by a concave, robust loss of its slack,
//!
//! ```text
//! minimise   g(w, u) + Σ_k C ε_k log(1 + ξ_k / ε_k)         ξ_k = max(0, g_k·x + ε_k)   (eq. 12 + robust loss)
//! ```
//!
//! which costs `C ξ_k` for a small violation (the hinge of `--slack C`) but ever less per unit
//! for a large one: a correction that the weights the other corrections support cannot explain
//! stops pulling. It is minimised by majorise–minimise (an iteratively reweighted hinge): the
//! loss lies below its tangent at the current slack, so every round solves the soft QP of
//! [`crate::slack`] exactly, with a penalty of its own per correction,
//!
//! ```text
//! C_k = C · ε_k / (ε_k + ξ_k)        (the confidence of correction k is C_k / C ∈ (0, 1])
//! ```
//!
//! from the slacks of the previous round, starting from `C_k = C`. Each round lowers the robust
//! objective; the rounds stop when no `C_k` moves by more than [`CAP_TOL`]` · C` (or after
//! [`MAX_ROUNDS`]). The starting point is always `C_k = C` for every row; a reset replays the
//! pushes, so resetting to the rows gives the pushes' answer to the bit (resume). A correction consistent with the
//! others keeps `C_k = C`; with a large `C` those rows are nearly hard.

use crate::problem::{ConstraintRow, QpShape};
use crate::{Correction, LearnError, Method, SolveStatus, Update, WeightUpdate};

/// Rounds of reweighting after which the last answer is kept even if the caps still move.
pub const MAX_ROUNDS: usize = 50;
/// The rounds stop when no `C_k` moves by more than this share of `C`.
pub const CAP_TOL: f64 = 1e-7;

/// How far each correction is trusted (`--confidence`; in configurations `"fixed"`,
/// `"adaptive"`). Only soft rows (`--slack C`) have a confidence.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Confidence {
    /// Every correction's slack costs the same `C` (the hinge of `--slack C`).
    #[default]
    Fixed,
    /// A penalty `C_k ≤ C` per correction, learned from its slack (see the module docs).
    Adaptive,
}

/// A solver of the soft QP that takes one slack penalty per correction row.
pub(crate) trait RowCaps: WeightUpdate {
    /// Re-solves the rows kept with the slack penalty `caps[k]` for row `k`; on `Err` the
    /// learner is as before.
    fn solve_with_caps(&mut self, caps: &[f64]) -> Result<Update, LearnError>;
}

/// The learner of `--confidence adaptive`: a soft-row solver ([`crate::DualActiveSet`] or
/// [`crate::ClarabelQp`] with slack `C`) reweighted round by round.
pub(crate) struct AdaptiveConfidence<S> {
    inner: S,
    shape: QpShape,
    c: f64,
    rows: Vec<ConstraintRow>,
    /// The corrections of `rows`, to rebuild `inner` after a failed round.
    corrections: Vec<Correction>,
    caps: Vec<f64>,
}

impl<S: RowCaps> AdaptiveConfidence<S> {
    /// Wraps `inner`, a solver with soft rows of penalty `c` and no rows yet.
    pub(crate) fn new(inner: S, shape: QpShape, c: f64) -> Self {
        Self {
            inner,
            shape,
            c,
            rows: Vec::new(),
            corrections: Vec::new(),
            caps: Vec::new(),
        }
    }

    /// Puts `inner` back to the rows and caps kept (after a failed push or reset; the inner
    /// solvers solved these before, so a failure here is not expected and is left as it is).
    fn restore(&mut self) {
        if self.inner.reset(&self.corrections).is_ok() && !self.caps.is_empty() {
            let _ = self.inner.solve_with_caps(&self.caps);
        }
    }

    /// The caps of the next round from the slacks at `(w, u)`.
    fn reweighted(&self, w: &[f64], u: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|r| {
                let xi = r.violation(w, u).max(0.0);
                self.c * r.margin / (r.margin + xi)
            })
            .collect()
    }

    /// Majorise–minimise from `C_k = C` over the rows kept; on `Err` the caps are as before.
    fn fit(&mut self, start: std::time::Instant) -> Result<Update, LearnError> {
        let mut caps = vec![self.c; self.rows.len()];
        let mut up = self.inner.solve_with_caps(&caps)?;
        let mut iterations = up.iterations;
        let mut approximate = up.status == SolveStatus::Approximate;
        for _ in 0..MAX_ROUNDS {
            let next = self.reweighted(&up.w, &up.u);
            let moved = next
                .iter()
                .zip(&caps)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            if moved <= CAP_TOL * self.c {
                break;
            }
            caps = next;
            up = self.inner.solve_with_caps(&caps)?;
            iterations += up.iterations;
            approximate |= up.status == SolveStatus::Approximate;
        }
        self.caps = caps;
        up.iterations = iterations;
        if approximate {
            up.status = SolveStatus::Approximate;
        }
        up.solve_time = start.elapsed();
        Ok(up)
    }
}

impl<S: RowCaps> WeightUpdate for AdaptiveConfidence<S> {
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError> {
        let start = std::time::Instant::now();
        let row = ConstraintRow::new(&self.shape, c, self.rows.len())?;
        self.inner.push(c)?;
        self.rows.push(row);
        self.corrections.push(c.clone());
        self.fit(start).inspect_err(|_| {
            self.rows.pop();
            self.corrections.pop();
            self.restore();
        })
    }

    /// Replays the rows one push at a time from an empty learner: the very operations of the
    /// run that learned them, so a resumed trial continues bit for bit.
    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError> {
        let start = std::time::Instant::now();
        crate::problem::rows_of(&self.shape, rows)?;
        let old_rows = std::mem::take(&mut self.rows);
        let old = std::mem::take(&mut self.corrections);
        let old_caps = std::mem::take(&mut self.caps);
        let mut replay = || -> Result<Update, LearnError> {
            let mut last = self.inner.reset(&[])?;
            for c in rows {
                last = self.push(c)?;
            }
            Ok(last)
        };
        match replay() {
            Ok(mut up) => {
                up.solve_time = start.elapsed();
                Ok(up)
            }
            Err(e) => {
                self.rows = old_rows;
                self.corrections = old;
                self.caps = old_caps;
                self.restore();
                Err(e)
            }
        }
    }

    fn weights(&self) -> (&[f64], &[f64]) {
        self.inner.weights()
    }

    fn len(&self) -> usize {
        self.rows.len()
    }

    fn method(&self) -> Method {
        self.inner.method()
    }
}
