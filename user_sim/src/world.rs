//! What every Rust user process is started with and loads first: the flags the orchestrator
//! appends to any user command (`--run-id --map --downsample --seed`, and `--lattice`), the
//! hidden preferences' flags (`--constraints`, `--preferences`), and the start-up that turns
//! them into a run id, a map, a lattice and `(w*, u*)`. `user_sim` and `web_user` flatten
//! these into their own command lines.

use std::path::PathBuf;

use lfc_shared::RunId;
use planner::{CostMap, Lattice};

use crate::error::UserError;
use crate::preferences::HiddenPreferences;
use crate::session::{hidden_preferences, Source};

/// The world a user process answers in: the run, the map, its lattice, the trial seed.
#[derive(Debug, Clone, clap::Args)]
pub struct WorldArgs {
    /// The run id: the user service is `lfc/<run-id>/user`.
    #[arg(long, value_name = "ID")]
    pub run_id: String,
    /// The trial seed: the hidden weights and a simulated user's random choices derive from it.
    #[arg(long, value_name = "S")]
    pub seed: u64,
    /// The run's lattice file (the orchestrator appends it to a `--user-cmd` user's arguments):
    /// the map and the lattice come from it instead of from `--map` and `--downsample`.
    #[arg(long, value_name = "FILE")]
    pub lattice: Option<PathBuf>,
    /// The map and the primitive set, as every process takes them.
    #[command(flatten)]
    pub world: planner::WorldArgs,
}

/// Where a trial's hidden preferences come from.
#[derive(Debug, Clone, clap::Args)]
pub struct HiddenArgs {
    /// Areas drawn from the map's constraint library of 60.
    #[arg(long, value_name = "N", default_value_t = 25)]
    pub constraints: usize,
    /// Hidden cell weights from a weight grid file instead of the constraint library.
    #[arg(long, value_name = "FILE")]
    pub preferences: Option<PathBuf>,
}

/// Why a user process could not start: the flag or file concerned and the error (every one is
/// bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{what}")]
pub struct SetupError {
    /// The flags or file concerned.
    pub what: String,
    /// What was wrong.
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

impl SetupError {
    /// A setup error about `what`.
    pub fn at<E: Into<Box<dyn std::error::Error + Send + Sync + 'static>>>(
        what: impl Into<String>,
    ) -> impl FnOnce(E) -> SetupError {
        let what = what.into();
        move |e| SetupError {
            what,
            source: e.into(),
        }
    }
}

impl WorldArgs {
    /// The run id, the map and its lattice: from `--lattice` when given, else the map loaded
    /// from `--map` and `--downsample` and the lattice built with `--primitives`.
    pub fn load(&self) -> Result<(RunId, CostMap, Lattice), SetupError> {
        let run = RunId::new(&self.run_id)
            .map_err(SetupError::at(format!("--run-id {:?}", self.run_id)))?;
        let world = &self.world;
        if world.downsample == 0 {
            return Err(SetupError::at("--downsample 0")(UserError::Parameter(
                "expected a whole number of at least 1".into(),
            )));
        }
        let (map, lattice) = match &self.lattice {
            Some(path) => planner::LatticeFile::read(path)
                .and_then(|f| f.lattice(path))
                .map_err(SetupError::at(format!("--lattice {}", path.display())))?,
            None => {
                let (map, set) = world.load().map_err(SetupError::at(format!(
                    "--map {} --downsample {} --primitives {}",
                    world.map, world.downsample, world.primitives
                )))?;
                let lattice = Lattice::build(&map, &set);
                (map, lattice)
            }
        };
        Ok((run, map, lattice))
    }
}

impl HiddenArgs {
    /// The source the flags name.
    pub fn source(&self) -> Source<'_> {
        match &self.preferences {
            Some(path) => Source::GridFile(path),
            None => Source::Library {
                count: self.constraints,
            },
        }
    }

    /// The flags as an error message names them, for trial seed `seed`.
    pub fn describe(&self, seed: u64) -> String {
        match &self.preferences {
            Some(path) => format!("hidden preferences from --preferences {}", path.display()),
            None => format!(
                "hidden preferences from --constraints {} with --seed {seed}",
                self.constraints
            ),
        }
    }

    /// The trial's hidden preferences `(w*, u*)` ([`hidden_preferences`]): the same as every
    /// simulated user of this seed holds.
    pub fn hidden(
        &self,
        map: &CostMap,
        lattice: &Lattice,
        seed: u64,
    ) -> Result<HiddenPreferences, SetupError> {
        hidden_preferences(map, lattice.primitives(), self.source(), seed)
            .map_err(SetupError::at(self.describe(seed)))
    }
}
