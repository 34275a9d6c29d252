//! The weight update of "Learning user preferences from corrections on state lattices"
//! (paper eq. 11–13): after each correction `(P^k, Q^k)` the learner finds new cell weights `w`
//! and motion-primitive weights `u` by solving the QP
//!
//! ```text
//! minimise   λ Σ_i Σ_{j∈N(i)} (w_i − w_j)² + (1 − λ) Σ_i (w_i − 1)² + Σ_l (u_l − 1)²   (eq. 12)
//! subject to (φ(Q^k) − φ(P^k))·w + (η(Q^k) − η(P^k))·u ≤ −ε_k   for every k         (eq. 10, 11)
//!            w ≥ 0, u ≥ 1
//! ```
//!
//! Three interchangeable [`WeightUpdate`] implementations, chosen by [`Method`]:
//! - [`Method::Dual`] (default): an exact dual active-set method (Goldfarb–Idnani) that factors
//!   the Hessian once per trial ([`DualActiveSet`]);
//! - [`Method::Clarabel`]: the Clarabel interior-point solver, polished to the exact optimum on
//!   its active set (the reference, `clarabel_qp`);
//! - [`Method::Naive`]: the paper's naive baseline, eq. (13) ([`Naive`]).
//!
//! [`kkt`] checks any candidate answer independently. [`Sampler`] draws weights consistent with
//! the corrections (perturb-and-MAP over the dual solver), for the active selection of tasks.

mod clarabel_qp;
mod confidence;
mod dense;
mod dual;
mod error;
pub mod kkt;
mod naive;
mod problem;
mod sample;
mod service;
mod slack;
mod sparse_chol;
mod tying;

use std::fmt;
use std::str::FromStr;
use std::time::Duration;

pub use clarabel_qp::ClarabelQp;
use confidence::AdaptiveConfidence;
pub use confidence::Confidence;
pub use dual::DualActiveSet;
pub use error::LearnError;
pub use naive::Naive;
pub use planner::PathFeatures;
pub use problem::{
    objective, roughness, unshared_cells, Correction, Margin, MarginError, QpShape,
    DEFAULT_EPSILON, DEFAULT_LAMBDA, DEFAULT_MARGIN,
};
pub use sample::{SampleSet, Sampler, DEFAULT_SAMPLE_SCALE, MAX_SAMPLES};
pub use service::{sample_error_code, update_error_code, LearnerService};
pub use slack::Slack;
pub use tying::{MotionTying, MotionWeights, Tied};

/// Which algorithm updates the weights (`--method`; in configurations `"dual"`, `"clarabel"`,
/// `"naive"`).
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
pub enum Method {
    /// Exact dual active-set QP solver (Goldfarb–Idnani) with one sparse Cholesky per trial.
    #[default]
    Dual,
    /// Clarabel interior point, polished on its active set: the reference solver.
    Clarabel,
    /// The naive baseline of eq. (13): double / halve weights of cells on only one of the paths.
    Naive,
}

impl Method {
    /// The method's name as accepted by [`FromStr`]: `dual`, `clarabel` or `naive`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Dual => "dual",
            Method::Clarabel => "clarabel",
            Method::Naive => "naive",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = LearnError;

    /// Parses `dual`, `clarabel` or `naive` (case-insensitive, surrounding spaces ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "dual" => Ok(Method::Dual),
            "clarabel" => Ok(Method::Clarabel),
            "naive" => Ok(Method::Naive),
            _ => Err(LearnError::UnknownMethod(s.to_string())),
        }
    }
}

/// How a solver's answer was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolveStatus {
    /// The exact optimum of eq. (11): all KKT conditions verified to the solver's stated
    /// tolerance (relative 1e-9).
    Solved,
    /// Clarabel's interior-point answer, used as is because polishing it on its active set did not
    /// give a verified optimum; accurate only to the interior-point tolerances (about 1e-5 near
    /// active bounds).
    Approximate,
    /// A heuristic update that solves no optimisation problem (the naive baseline, eq. 13).
    Heuristic,
}

impl SolveStatus {
    /// The status as it travels in the flags of an `UPDATE`/`RESET` response.
    pub fn code(self) -> u32 {
        match self {
            SolveStatus::Solved => 0,
            SolveStatus::Approximate => 1,
            SolveStatus::Heuristic => 2,
        }
    }

    /// The status a response's flags carry, if they name one.
    pub fn from_code(code: u32) -> Option<Self> {
        [
            SolveStatus::Solved,
            SolveStatus::Approximate,
            SolveStatus::Heuristic,
        ]
        .into_iter()
        .find(|s| s.code() == code)
    }
}

impl fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SolveStatus::Solved => "solved",
            SolveStatus::Approximate => "approximate",
            SolveStatus::Heuristic => "heuristic",
        })
    }
}

/// The result of one weight update: the new weights and how they were obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// New cell weights `w`, one per cell (`j = row * width + col`), all `≥ 0`.
    pub w: Vec<f64>,
    /// New motion-primitive weights `u`, one per primitive, all `≥ 1`.
    pub u: Vec<f64>,
    /// How the answer was obtained.
    pub status: SolveStatus,
    /// Solver iterations of this update: active-set steps for `dual`, interior-point iterations
    /// for `clarabel`, 0 for `naive`.
    pub iterations: u32,
    /// Wall-clock time of this update.
    pub solve_time: Duration,
    /// Number of bound constraints (`w_j ≥ 0` or `u_l ≥ 1`) active at the answer.
    pub active_bounds: usize,
}

/// A learner that turns corrections into weights; one per trial (Algorithm 1, line 11).
pub trait WeightUpdate: Send {
    /// Adds one correction row and re-solves. On `Err` the learner state is exactly as before the
    /// call (the row is NOT kept), so the caller keeps the previous weights.
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError>;
    /// Drops all rows and rebuilds from `rows` (used to resume a run). On `Err` the learner state
    /// is exactly as before the call.
    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError>;
    /// The current weights `(w, u)`; exactly `w = 1`, `u = 1` before any correction.
    fn weights(&self) -> (&[f64], &[f64]);
    /// Number of correction rows kept.
    fn len(&self) -> usize;
    /// Whether no correction row is kept.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Which method this learner uses.
    fn method(&self) -> Method;
}

/// Creates a learner for a map of `shape` with smoothing weight `λ ∈ [0, 1)` (eq. 12; rejects 1,
/// negatives and NaN). For [`Method::Dual`] this factors the Hessian (the expensive step, done
/// once per trial).
pub fn new_update(
    method: Method,
    shape: QpShape,
    lambda: f64,
) -> Result<Box<dyn WeightUpdate>, LearnError> {
    problem::validate_lambda(lambda)?;
    shape.validate()?;
    Ok(match method {
        Method::Dual => Box::new(dual::DualActiveSet::new(shape, lambda)?),
        Method::Clarabel => Box::new(clarabel_qp::ClarabelQp::new(shape, lambda)?),
        Method::Naive => Box::new(naive::Naive::new(shape, lambda)?),
    })
}

/// [`new_update`] with soft correction rows ([`Slack`], `--slack C`, and with
/// `--confidence adaptive` a learned penalty per correction, [`Confidence`]);
/// [`Slack::Hard`] is [`new_update`] itself. The naive method solves no QP and refuses slack.
pub fn new_update_with_slack(
    method: Method,
    shape: QpShape,
    lambda: f64,
    slack: Slack,
) -> Result<Box<dyn WeightUpdate>, LearnError> {
    slack.validate()?;
    let Some(c) = slack.penalty() else {
        return new_update(method, shape, lambda);
    };
    problem::validate_lambda(lambda)?;
    shape.validate()?;
    let adaptive = matches!(slack, Slack::Adaptive(_));
    Ok(match method {
        Method::Dual if adaptive => Box::new(AdaptiveConfidence::new(
            dual::DualActiveSet::new(shape, lambda)?.with_slack(c),
            shape,
            c,
        )),
        Method::Clarabel if adaptive => Box::new(AdaptiveConfidence::new(
            clarabel_qp::ClarabelQp::new(shape, lambda)?.with_slack(c),
            shape,
            c,
        )),
        Method::Dual => Box::new(dual::DualActiveSet::new(shape, lambda)?.with_slack(c)),
        Method::Clarabel => Box::new(clarabel_qp::ClarabelQp::new(shape, lambda)?.with_slack(c)),
        Method::Naive => return Err(LearnError::SlackUnsupported(method)),
    })
}

/// [`new_update_with_slack`] on motion weights tied by `tying` ([`MotionWeights`]): the same
/// solver on the tied problem, its motion weights spread back over the classes; `None` is
/// [`new_update_with_slack`] itself. The naive method keeps the motion weights at the prior
/// and refuses a tying.
pub fn new_update_tied(
    method: Method,
    shape: QpShape,
    lambda: f64,
    slack: Slack,
    tying: Option<MotionTying>,
) -> Result<Box<dyn WeightUpdate>, LearnError> {
    let Some(tying) = tying else {
        return new_update_with_slack(method, shape, lambda, slack);
    };
    if method == Method::Naive {
        return Err(LearnError::TyingUnsupported(
            method,
            MotionWeights::PerDirection,
        ));
    }
    if tying.primitives() != shape.primitives {
        return Err(LearnError::ShapeMismatch {
            what: "motion classes of the tying".into(),
            expected: shape.primitives,
            got: tying.primitives(),
        });
    }
    let inner = new_update_with_slack(method, tying.tied_shape(shape), lambda, slack)?;
    Ok(Box::new(Tied::new(inner, tying)))
}
