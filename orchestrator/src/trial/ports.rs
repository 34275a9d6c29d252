//! What the trial loop asks of the planner, the learner and the user, whether they run as
//! processes over IPC or in this process.
//!
//! Every call returns `anyhow::Result` for faults of the transport or the process (fatal for the
//! trial), and an inner `Result` with a [`Refusal`] for a refusal the trial can go on from.

use anyhow::Result;
use lfc_shared::ErrorCode;
use planner::{PathFeatures, Task, VertexId};

/// Why a part refused one request, which the trial goes on from: a refused correction is
/// rejected and a refused update keeps the weights, the message recorded as the reason.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct Refusal {
    /// The protocol's status of the refusal: the response's over IPC (`Failed` for a status
    /// that names no code), and in this process the one the part's service answers with.
    pub code: ErrorCode,
    /// What the part said, as the trial records it.
    pub message: String,
}

impl Refusal {
    /// A refusal with `code` and `message`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

/// What a port answers a request it may refuse with.
pub type Refusable<T> = Result<std::result::Result<T, Refusal>>;

/// A path the planner found.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// Vertex ids from start to goal.
    pub vertices: Vec<VertexId>,
    /// `φ(P)` and `η(P)`.
    pub features: PathFeatures,
    /// `C(P, w, u)` under the weights it was planned with.
    pub cost: f64,
}

/// The learner's answer to one update.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedWeights {
    /// New cell weights `w`.
    pub w: Vec<f64>,
    /// New motion weights `u`.
    pub u: Vec<f64>,
    /// How the solver's answer was obtained.
    pub status: learner::SolveStatus,
    /// Solver iterations.
    pub iterations: u32,
    /// Time the solver reported, in milliseconds.
    pub solve_ms: f64,
}

/// What a user answered to a presented path.
#[derive(Debug, Clone, PartialEq)]
pub enum UserAnswer {
    /// The path is fine: no correction.
    Accept,
    /// A corrected path, as the user sent it (not yet validated).
    Correction(Vec<VertexId>),
}

/// The planner: shortest paths and the features of given paths.
pub trait PlannerPort {
    /// Plan every task under `w`, `u`.
    fn plan(&mut self, w: &[f64], u: &[f64], tasks: &[Task]) -> Result<Vec<PlannedPath>>;
    /// Validate a vertex sequence and give its features and cost under `w`, `u`; refused when it
    /// is not a lattice path.
    fn features(
        &mut self,
        path: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Refusable<(PathFeatures, f64)>;
    /// Plan every task under each weight vector `(w_v, u_v)`: `paths[v][t]`, vertices and cost
    /// (the active selection's candidates under the learner's samples), as `rule` says. The
    /// rules that need them ([`BatchRule::needs_references`]) take each task's current path in
    /// `references` (else empty): [`BatchRule::MaxRegret`] plans only enough pairs to find the
    /// largest relative regret of those paths, and [`BatchRule::Disagreement`] answers whether
    /// each vector prefers another path; the pairs they leave without a path come back pruned
    /// ([`BatchPath::is_pruned`]).
    fn plan_batch(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        rule: BatchRule,
        references: &[&[VertexId]],
    ) -> Result<Vec<Vec<BatchPath>>>;
    /// Milliseconds the planner spent computing since the last call of this (for the IPC share).
    fn take_compute_ms(&mut self) -> f64;
}

/// A path of a batched plan: vertices and cost under the vector it was planned with.
pub use lfc_shared::messages::plan_batch::BatchPath;

/// Which pairs a batched plan answers, and how.
pub use lfc_shared::messages::plan_batch::BatchRule;

/// The learner: the weight update of eq. (11).
pub trait LearnerPort {
    /// Add a correction (presented `P`, corrected `Q`, the cost of `P` under the weights it was
    /// planned with) and solve; refused when the update failed (e.g. infeasible) and the
    /// learner kept its previous state.
    fn update(
        &mut self,
        presented: &PathFeatures,
        corrected: &PathFeatures,
        presented_cost: f64,
    ) -> Refusable<LearnedWeights>;
    /// Forget every correction and rebuild from these (to resume a run).
    fn reset(&mut self, pairs: &[(PathFeatures, PathFeatures, f64)]) -> Refusable<LearnedWeights>;
    /// Draw `count` weight vectors consistent with the corrections from `seed`, with
    /// perturbation scale `scale` (`learner::Sampler`); refused when the learner has none to
    /// give (no consistent weights, or it does not sample).
    fn sample(&mut self, count: usize, seed: u64, scale: f64) -> Refusable<learner::SampleSet>;
    /// Milliseconds the learner spent computing since the last call of this.
    fn take_compute_ms(&mut self) -> f64;
}

/// The user: corrections, and scores when it has a hidden truth.
pub trait UserPort {
    /// Ask for a correction of `presented` for `task`, planned with `w`, `u`, in iteration
    /// `iteration` (a simulated user derives its random choices from it, so a resumed run gets
    /// the same answers).
    fn correct(
        &mut self,
        iteration: usize,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Refusable<UserAnswer>;
    /// Relative errors `C(P_j, w*, u*) / C(P*_j, w*, u*) − 1` of one path per task, or `None` when
    /// the user has no hidden truth (a real person).
    fn score(&mut self, tasks: &[Task], paths: &[Vec<VertexId>]) -> Result<Option<Vec<f64>>>;
    /// Milliseconds the user spent computing since the last call of this.
    fn take_compute_ms(&mut self) -> f64;
}

/// The three parts a trial talks to.
pub struct Ports<'a> {
    /// Shortest paths and features.
    pub planner: &'a mut dyn PlannerPort,
    /// Weight updates.
    pub learner: &'a mut dyn LearnerPort,
    /// Corrections and scores.
    pub user: &'a mut dyn UserPort,
}

/// Wall and reported compute time of the requests of one iteration.
#[derive(Default)]
pub(crate) struct Clock {
    pub(crate) planner_ms: f64,
    pub(crate) user_ms: f64,
    pub(crate) learner_ms: f64,
}
