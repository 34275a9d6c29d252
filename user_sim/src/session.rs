//! A simulated user as one trial sees it: its hidden preferences, its kind, its corrections
//! and its scores. Both the `user_sim` process and the orchestrator's in-process runs use it.

use std::path::Path;

use planner::{CostMap, Lattice, PrimitiveSet, Task, VertexId};

use crate::boltzmann::BoltzmannUser;
use crate::constraints::{ConstraintLibrary, TRIAL_AREAS};
use crate::error::UserError;
use crate::mistaken::{MistakenUser, OTHER_PERSON_SEED};
use crate::motion::MotionPreferences;
use crate::noise::NoiseParams;
use crate::partial::PartialUser;
use crate::preferences::HiddenPreferences;
use crate::score::Scorer;
use crate::user::{Answer, OptimalUser, UniformUser, User};

/// The seed of the constraint library: the library is one fixed set of 60 areas per map (the
/// paper's "subset of 60 constraints"); each trial draws from it with its own seed.
pub const LIBRARY_SEED: u64 = 0x5EED_0060;

/// Which simulated user (`--kind optimal|uniform|partial|boltzmann|mistaken` of `user_sim`, the
/// same lowercase names in serde).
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
    /// Corrects only the stretch of the path it dislikes most ([`PartialUser`]).
    Partial,
    /// Picks noisily among candidate paths, `∝ exp(−β C(Q) / C(P*))` ([`BoltzmannUser`]).
    Boltzmann,
    /// With probability `p` answers as a second person ([`MistakenUser`]).
    Mistaken,
}

/// The former name of [`UserKind`].
pub type Kind = UserKind;

impl UserKind {
    /// Every kind, in the order of the documentation.
    pub const ALL: [UserKind; 5] = [
        UserKind::Optimal,
        UserKind::Uniform,
        UserKind::Partial,
        UserKind::Boltzmann,
        UserKind::Mistaken,
    ];

    /// The lowercase name (`optimal`, `uniform`, …), as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            UserKind::Optimal => "optimal",
            UserKind::Uniform => "uniform",
            UserKind::Partial => "partial",
            UserKind::Boltzmann => "boltzmann",
            UserKind::Mistaken => "mistaken",
        }
    }

    /// Whether this user's model allows answers that break Assumption 1 under its own weights
    /// (a correction no better than the presented path, or an accept of a path that is not
    /// optimal): the orchestrator then learns from such a correction instead of rejecting it.
    pub fn may_break_assumption1(self) -> bool {
        matches!(self, UserKind::Boltzmann | UserKind::Mistaken)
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
        UserKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                UserError::Parameter(format!(
                    "user kind `{s}`: expected optimal, uniform, partial, boltzmann or mistaken"
                ))
            })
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
    Partial(Box<PartialUser>),
    Boltzmann(Box<BoltzmannUser>),
    Mistaken(Box<MistakenUser>),
}

/// A simulated user for one trial.
pub struct Session {
    seed: u64,
    user: SimUser,
    scorer: Scorer,
}

impl Session {
    /// A user of `kind` on `lattice` (built from `map`), hidden weights from `source`, random
    /// choices from `seed`, the default noise parameters.
    pub fn new(
        map: &CostMap,
        lattice: &Lattice,
        kind: Kind,
        source: Source<'_>,
        seed: u64,
    ) -> Result<Self, UserError> {
        Self::with_noise(map, lattice, kind, source, seed, NoiseParams::default())
    }

    /// [`Session::new`] with the noise parameters of the Boltzmann and mistaken users (checked
    /// whatever the kind).
    pub fn with_noise(
        map: &CostMap,
        lattice: &Lattice,
        kind: Kind,
        source: Source<'_>,
        seed: u64,
        noise: NoiseParams,
    ) -> Result<Self, UserError> {
        noise.validate()?;
        let hidden = hidden_preferences(map, lattice.primitives(), source, seed)?;
        let user = match kind {
            Kind::Partial => {
                SimUser::Partial(Box::new(PartialUser::new(lattice.clone(), hidden.clone())?))
            }
            Kind::Boltzmann => SimUser::Boltzmann(Box::new(BoltzmannUser::new(
                lattice.clone(),
                hidden.clone(),
                noise.beta,
                seed,
            )?)),
            Kind::Mistaken => {
                // the second person: other areas of the same library, the same motion taste
                let other = hidden_preferences(
                    map,
                    lattice.primitives(),
                    Source::Library { count: TRIAL_AREAS },
                    seed ^ OTHER_PERSON_SEED,
                )?;
                SimUser::Mistaken(Box::new(MistakenUser::new(
                    lattice.clone(),
                    hidden.clone(),
                    other,
                    noise.p,
                    seed,
                )?))
            }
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
            SimUser::Partial(_) => Kind::Partial,
            SimUser::Boltzmann(_) => Kind::Boltzmann,
            SimUser::Mistaken(_) => Kind::Mistaken,
        }
    }

    /// Answer the presented path of iteration `iteration` (Assumption 1 for the paper's users).
    /// The random users' choices depend only on the seed and the iteration.
    pub fn correct(
        &mut self,
        iteration: u64,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        let reseed = self.seed ^ iteration.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        match &mut self.user {
            SimUser::Optimal(user) => user.correct(task, presented, w, u),
            SimUser::Uniform(user) => {
                user.reseed(reseed);
                user.correct(task, presented, w, u)
            }
            SimUser::Partial(user) => user.correct(task, presented, w, u),
            SimUser::Boltzmann(user) => {
                user.reseed(reseed);
                user.correct(task, presented, w, u)
            }
            SimUser::Mistaken(user) => {
                user.reseed(reseed);
                user.correct(task, presented, w, u)
            }
        }
    }

    /// Corrections that fell back to the optimal one (uniform and partial users), or, for the
    /// mistaken user, answers given as the other person.
    pub fn fallbacks(&self) -> u64 {
        match &self.user {
            SimUser::Optimal(_) | SimUser::Boltzmann(_) => 0,
            SimUser::Uniform(user) => user.fallbacks(),
            SimUser::Partial(user) => user.fallbacks(),
            SimUser::Mistaken(user) => user.mistakes(),
        }
    }

    /// Relative errors `C(P_j, w*, u*) / C(P*_j, w*, u*) − 1` (DESIGN §8).
    pub fn score(
        &mut self,
        tasks: &[Task],
        paths: &[Vec<VertexId>],
    ) -> Result<Vec<f64>, UserError> {
        self.scorer.relative_errors(tasks, paths)
    }

    /// SCORE for one task: the relative error of `path`.
    pub fn score_one(&mut self, task: Task, path: &[VertexId]) -> Result<f64, UserError> {
        self.scorer.relative_error(task, path)
    }
}
