//! The simulated user as a [`UserModel`]: what the `user_sim` process serves, testable in
//! process (see `lfc_shared::answer_in_process`).
//!
//! Its arguments ([`UserArgs`]) are what the orchestrator appends to any user command
//! (`--run-id --map --downsample --seed`) plus `--kind`, `--constraints` and `--preferences`;
//! [`setup`] turns them into a run id and a [`SimulatedUser`]. Only paths (vertex ids) and
//! relative errors leave it, never the hidden weights.

use lfc_shared::ServiceError;
use lfc_shared::{Answer, CorrectRequest, Limits, UserModel};
use lfc_shared::{ErrorCode, RunId};
use planner::{Lattice, PlanError, Task};

use crate::error::UserError;
use crate::session::{Session, UserKind};
use crate::world::{HiddenArgs, SetupError, WorldArgs};

/// Command line of the user process. The orchestrator appends `--run-id --map --downsample
/// --seed` to any user command; the other flags have defaults.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "user_sim",
    version,
    about = "A simulated user with hidden preferences, served over iceoryx2 (docs/USER_PROTOCOL.md)."
)]
pub struct UserArgs {
    /// The run, the map, the lattice and the seed (shared with every Rust user process).
    #[command(flatten)]
    pub world: WorldArgs,
    /// Which simulated user.
    #[arg(long, value_enum, value_name = "KIND", default_value_t = UserKind::Optimal)]
    pub kind: UserKind,
    /// Where the hidden preferences come from.
    #[command(flatten)]
    pub hidden: HiddenArgs,
    /// Rationality β > 0 of `--kind boltzmann` (small is noisy).
    #[arg(long, value_name = "B", default_value_t = crate::noise::DEFAULT_BETA)]
    pub beta: f64,
    /// Probability in [0, 1] that `--kind mistaken` answers as the other person.
    #[arg(long, value_name = "P", default_value_t = crate::noise::DEFAULT_MISTAKE_P)]
    pub p: f64,
}

/// The run id and the simulated user the flags ask for: the map loaded, the lattice built, the
/// hidden preferences drawn (or read).
pub fn setup(args: &UserArgs) -> Result<(RunId, SimulatedUser), SetupError> {
    let noise = crate::noise::NoiseParams {
        beta: args.beta,
        p: args.p,
    };
    noise
        .validate()
        .map_err(SetupError::at("the noise flags"))?;
    let (run, map, lattice) = args.world.load()?;
    let seed = args.world.seed;
    let session = Session::with_noise(&map, &lattice, args.kind, args.hidden.source(), seed, noise)
        .map_err(SetupError::at(args.hidden.describe(seed)))?;
    Ok((run, SimulatedUser::new(session, &lattice)))
}

/// A simulated user's [`Session`] served as a [`UserModel`]: CORRECT answers a presented path
/// (Assumption 1), SCORE gives relative errors under the hidden weights.
pub struct SimulatedUser {
    session: Session,
    limits: Limits,
}

impl std::fmt::Debug for SimulatedUser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimulatedUser")
            .field("kind", &self.session.kind())
            .field("limits", &self.limits)
            .finish_non_exhaustive()
    }
}

impl SimulatedUser {
    /// Serves `session`, whose lattice is `lattice` (its sizes are checked in every request).
    pub fn new(session: Session, lattice: &Lattice) -> Self {
        Self {
            session,
            limits: Limits {
                cells: Some(lattice.cells()),
                primitives: Some(lattice.primitives().len()),
                vertices: Some(lattice.num_vertices()),
            },
        }
    }

    /// Its kind.
    pub fn kind(&self) -> UserKind {
        self.session.kind()
    }
}

/// SCORE's answer (DESIGN §8): `one(task, path)`, the relative error of one path, for every task
/// in order; the lists must be as long as each other, and an error names its task.
pub fn score_each(
    tasks: &[(u32, u32)],
    paths: &[Vec<u32>],
    mut one: impl FnMut(Task, &[u32]) -> Result<f64, UserError>,
) -> Result<Vec<f64>, ServiceError> {
    crate::score::one_path_per_task(tasks.len(), paths.len()).map_err(user_error)?;
    tasks
        .iter()
        .zip(paths)
        .enumerate()
        .map(|(k, (&(start, goal), path))| {
            one(Task { start, goal }, path).map_err(|e| {
                let e = user_error(e);
                ServiceError::new(e.code, format!("task {k}: {}", e.message))
            })
        })
        .collect()
}

/// The error code of a user error caused by the request.
pub fn user_error(e: UserError) -> ServiceError {
    let code = match &e {
        UserError::Path {
            source: planner::PathError::OutOfRange { .. },
            ..
        } => ErrorCode::OutOfRange,
        UserError::Plan(PlanError::OutOfRange { .. }) => ErrorCode::OutOfRange,
        UserError::Plan(PlanError::Unreachable { .. } | PlanError::Blocked { .. }) => {
            ErrorCode::Infeasible
        }
        UserError::Path { .. }
        | UserError::PathEnds { .. }
        | UserError::Weights(_)
        | UserError::Plan(PlanError::Weights(_))
        | UserError::Degenerate { .. } => ErrorCode::InvalidValue,
        UserError::Length { .. } => ErrorCode::Malformed,
        _ => ErrorCode::Failed,
    };
    ServiceError::new(code, e.to_string())
}

impl UserModel for SimulatedUser {
    fn hello(&self) -> String {
        format!("user_sim {} {}", self.kind(), env!("CARGO_PKG_VERSION"))
    }

    fn limits(&self) -> Limits {
        self.limits
    }

    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
        let task = Task {
            start: req.task.0,
            goal: req.task.1,
        };
        match self
            .session
            .correct(req.iteration, task, req.presented, req.w, req.u)
            .map_err(user_error)?
        {
            crate::Answer::Accept => Ok(Answer::Accept),
            crate::Answer::Correction(q) => Ok(Answer::Correct(q)),
        }
    }

    fn score(
        &mut self,
        tasks: &[(u32, u32)],
        paths: &[Vec<u32>],
    ) -> Result<Vec<f64>, ServiceError> {
        score_each(tasks, paths, |task, path| {
            self.session.score_one(task, path)
        })
    }

    fn fallbacks(&self) -> u64 {
        self.session.fallbacks()
    }
}
