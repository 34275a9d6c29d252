//! The errors a weight update can report. Every error is a value: no input makes the learner panic.

use crate::Method;

/// What went wrong in building or solving the weight-update QP (paper eq. 11–12).
///
/// After any error from [`crate::WeightUpdate::push`] the learner is exactly as before the call, so
/// the caller can keep planning with the previous weights.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnError {
    /// λ of eq. (12) outside `[0, 1)` (λ = 1 is excluded by the paper: it drives every weight to 0).
    #[error(
        "invalid lambda {0}: lambda must be a finite number with 0 <= lambda < 1 (paper eq. 12)"
    )]
    InvalidLambda(f64),
    /// The margin ε of eq. (10) of a correction is not a finite positive number.
    #[error("invalid margin {margin} for correction row {row}: the margin epsilon must be finite and > 0 (paper eq. 10)")]
    InvalidMargin {
        /// Index the row has (or would have had) among the learner's rows.
        row: usize,
        /// The rejected margin.
        margin: f64,
    },
    /// A vector or index does not fit the problem's shape.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// Which quantity is wrong (e.g. "motion features of the corrected path").
        what: String,
        /// The size (or exclusive upper bound of an index) that was expected.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// The map shape itself is unusable (no cells, or too many cells for `u32` cell indices).
    #[error(
        "invalid problem shape {width} x {height} cells with {primitives} primitives: {reason}"
    )]
    InvalidShape {
        /// Cells per row.
        width: usize,
        /// Rows of cells.
        height: usize,
        /// Motion primitives.
        primitives: usize,
        /// Why the shape is rejected.
        reason: String,
    },
    /// A feature value is not a finite non-negative number.
    #[error("invalid path features in correction row {row}: {reason}")]
    InvalidFeatures {
        /// Index the row has (or would have had) among the learner's rows.
        row: usize,
        /// What is wrong, naming the offending entry.
        reason: String,
    },
    /// No weights `w >= 0`, `u >= 1` satisfy all correction rows (eq. 11 has no feasible point).
    #[error("the corrections are infeasible (no weights w >= 0, u >= 1 satisfy every row of eq. 11): {reason}")]
    Infeasible {
        /// Why the solver concluded infeasibility.
        reason: String,
    },
    /// The solver failed for a numerical or internal reason (not an infeasible problem).
    #[error("the {method} weight update failed: {reason}")]
    SolverFailed {
        /// Which method failed.
        method: Method,
        /// What happened.
        reason: String,
    },
    /// `--slack C` with `C` not finite and positive.
    #[error("--slack {0}: expected a finite penalty C > 0 per unit of slack")]
    InvalidSlack(f64),
    /// `--confidence adaptive` without `--slack C`.
    #[error("--confidence adaptive needs --slack C (the penalty of a fully trusted correction)")]
    AdaptiveNeedsSlack,
    /// `--slack` with a method that solves no QP.
    #[error("--slack needs a QP method (dual or clarabel), not {0}")]
    SlackUnsupported(crate::Method),
    /// Tied motion weights with a method that solves no QP.
    #[error("--motion-weights {1} needs a QP method (dual or clarabel), not {0} (it keeps the motion weights at the prior)")]
    TyingUnsupported(crate::Method, crate::MotionWeights),
    /// A method name that is not one of `dual`, `clarabel`, `naive`.
    #[error("unknown weight-update method `{0}`: expected one of `dual`, `clarabel`, `naive`")]
    UnknownMethod(String),
}
