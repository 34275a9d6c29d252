//! A simulated user as one trial sees it: its hidden preferences, its kind, its corrections
//! and its scores. Both the `user_sim` process and the orchestrator's in-process runs use it.

use std::path::Path;

use planner::{CostMap, Lattice, PrimitiveSet, Task, VertexId};

use crate::constraints::ConstraintLibrary;
use crate::error::UserError;
use crate::motion::MotionPreferences;
use crate::preferences::HiddenPreferences;
use crate::score::Scorer;
use crate::user::{Answer, OptimalUser, UniformUser, User};

/// The seed of the constraint library: the library is one fixed set of 60 areas per map (the
/// paper's "subset of 60 constraints"); each trial draws from it with its own seed.
pub const LIBRARY_SEED: u64 = 0x5EED_0060;

/// Which simulated user (`--kind optimal|uniform` of `user_sim`, `optimal` / `uniform` in
/// serde).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
#[value(rename_all = "lowercase")]
pub enum UserKind {
    /// Always the optimal correction.
    Optimal,
    /// A random correction that still satisfies Assumption 1.
    Uniform,
}

/// The former name of [`UserKind`].
pub type Kind = UserKind;

impl UserKind {
    /// The lowercase name (`optimal`, `uniform`), as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            UserKind::Optimal => "optimal",
            UserKind::Uniform => "uniform",
        }
    }
}

impl std::fmt::Display for UserKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for UserKind {
    type Err = UserError;
    fn from_str(s: &str) -> Result<Self, UserError> {
        match s {
            "optimal" => Ok(UserKind::Optimal),
            "uniform" => Ok(UserKind::Uniform),
            other => Err(UserError::Parameter(format!(
                "user kind `{other}`: expected optimal or uniform"
            ))),
        }
    }
}

/// Where the hidden cell weights come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source<'a> {
    /// `count` areas drawn from the map's constraint library with the trial seed.
    Library {
        /// Areas to draw (25 in the paper).
        count: usize,
    },
    /// A weight grid file (`crate::grid`).
    GridFile(&'a Path),
}

/// A trial's hidden preferences `(w*, u*)`: the paper's motion preferences by turn direction
/// and cell weights from `source` (areas of the map's constraint library drawn with `seed`, or
/// a weight grid file). Every simulated user of the project holds these.
pub fn hidden_preferences(
    map: &CostMap,
    primitives: &PrimitiveSet,
    source: Source<'_>,
    seed: u64,
) -> Result<HiddenPreferences, UserError> {
    let u = MotionPreferences::default().weights(primitives);
    match source {
        Source::Library { count } => {
            let library = ConstraintLibrary::generate(map, LIBRARY_SEED, 60)?;
            HiddenPreferences::from_library(map, &library, count, seed, u)
        }
        Source::GridFile(path) => HiddenPreferences::from_grid_file(path, map, u),
    }
}

/// The one simulated user a session answers with.
enum SimUser {
    Optimal(Box<OptimalUser>),
    Uniform(Box<UniformUser>),
}

/// A simulated user for one trial.
pub struct Session {
    seed: u64,
    user: SimUser,
    scorer: Scorer,
}

impl Session {
    /// A user of `kind` on `lattice` (built from `map`), hidden weights from `source`, random
    /// choices from `seed`.
    pub fn new(
        map: &CostMap,
        lattice: &Lattice,
        kind: Kind,
        source: Source<'_>,
        seed: u64,
    ) -> Result<Self, UserError> {
        let hidden = hidden_preferences(map, lattice.primitives(), source, seed)?;
        let user = match kind {
            Kind::Optimal => {
                SimUser::Optimal(Box::new(OptimalUser::new(lattice.clone(), hidden.clone())?))
            }
            Kind::Uniform => SimUser::Uniform(Box::new(UniformUser::new(
                lattice.clone(),
                hidden.clone(),
                seed,
            )?)),
        };
        Ok(Self {
            seed,
            user,
            scorer: Scorer::new(lattice.clone(), hidden)?,
        })
    }

    /// The user's kind.
    pub fn kind(&self) -> Kind {
        match self.user {
            SimUser::Optimal(_) => Kind::Optimal,
            SimUser::Uniform(_) => Kind::Uniform,
        }
    }

    /// Answer the presented path of iteration `iteration` (Assumption 1). The uniform user's
    /// random choices depend only on the seed and the iteration.
    pub fn correct(
        &mut self,
        iteration: u64,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        match &mut self.user {
            SimUser::Optimal(user) => user.correct(task, presented, w, u),
            SimUser::Uniform(user) => {
                user.reseed(self.seed ^ iteration.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                user.correct(task, presented, w, u)
            }
        }
    }

    /// Corrections that fell back to the optimal one (uniform user only).
    pub fn fallbacks(&self) -> u64 {
        match &self.user {
            SimUser::Optimal(_) => 0,
            SimUser::Uniform(user) => user.fallbacks(),
        }
    }

    /// Relative errors `C(P_j, w*, u*) / C(P*_j, w*, u*) − 1` (SPEC §8).
    pub fn score(
        &mut self,
        tasks: &[Task],
        paths: &[Vec<VertexId>],
    ) -> Result<Vec<f64>, UserError> {
        self.scorer.relative_errors(tasks, paths)
    }
}
