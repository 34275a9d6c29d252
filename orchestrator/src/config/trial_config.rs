//! What a trial needs to run, and to be rerun exactly.

use serde::{Deserialize, Serialize};

use crate::exit::InputError;

/// Which learned weights a trial writes as files (`weights/<trial>/`, `docs/RESULTS.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SaveWeights {
    /// Only the final weights `w^K`, `u^K`.
    Final,
    /// The final weights, and the weights after every iteration `k = 0..K` as well.
    Every,
}

/// What `--save-weights` is when it is not given.
pub const DEFAULT_SAVE_WEIGHTS: SaveWeights = SaveWeights::Final;

/// How the task presented in each iteration is chosen (Algorithm 1, line 5; `--select`;
/// `crate::trial` has each rule).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// Uniformly at random among the candidates in play (the paper's rule).
    #[default]
    Random,
    /// In turn: the next candidate in play after the one presented last.
    RoundRobin,
    /// The candidate whose current path the most of the learner's weight samples disagree with
    /// (each has a path it prefers: one cheaper under the sample).
    Disagreement,
    /// The candidate whose current path has the largest relative regret under some sample.
    MaxRegret,
    /// The candidate whose current path crosses the most cells no earlier presented path or
    /// correction touched.
    Coverage,
    /// The candidate whose current path the user's hidden truth scores worst: a diagnostic upper
    /// bound, only for users with a hidden truth.
    Oracle,
}

impl Selection {
    /// The name `--select` takes and `iterations.csv` records.
    pub fn name(self) -> &'static str {
        match self {
            Selection::Random => "random",
            Selection::RoundRobin => "round-robin",
            Selection::Disagreement => "disagreement",
            Selection::MaxRegret => "max-regret",
            Selection::Coverage => "coverage",
            Selection::Oracle => "oracle",
        }
    }

    /// Whether the rule asks the learner for weight samples.
    pub fn needs_samples(self) -> bool {
        matches!(self, Selection::Disagreement | Selection::MaxRegret)
    }
}

impl std::fmt::Display for Selection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Weight samples per iteration for `disagreement` and `max-regret` when `--samples` is not given.
pub const DEFAULT_SAMPLES: usize = 32;

fn default_samples() -> usize {
    DEFAULT_SAMPLES
}

impl UserSpec {
    /// Whether the orchestrator rejects a correction that is not better than the presented
    /// path under the user's own score: yes for the paper's users and any user command, no for
    /// a simulated user whose model allows such answers (`boltzmann`, `mistaken`).
    pub fn rejects_worse_corrections(&self) -> bool {
        match self {
            UserSpec::Simulated(kind) => !kind.may_break_assumption1(),
            UserSpec::Command(_) => true,
            // A person has no hidden score to be checked against.
            UserSpec::Web(_) => false,
        }
    }
}

/// Seconds a child may take to answer one request when `--timeout` is not given (a web user
/// then has no limit).
pub const DEFAULT_TIMEOUT_S: f64 = 30.0;

/// Which user answers the corrections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum UserSpec {
    /// The built-in simulated user of this kind.
    Simulated(user_sim::UserKind),
    /// Any user process, by its command line (the documented arguments are appended).
    Command(String),
    /// A person, in a browser: the `web_user` process (`--user web`).
    Web(super::user::WebUserSpec),
}

/// Everything one trial of Algorithm 1 depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialConfig {
    /// Map source: `campus`, a Moving AI file or a ROS YAML file.
    pub map: planner::MapSource,
    /// Cost cells of N × N map pixels.
    pub downsample: usize,
    /// Iterations `K`.
    pub iterations: usize,
    /// Training tasks.
    pub train: usize,
    /// Test tasks.
    pub test: usize,
    /// Areas the simulated user draws from its library of 60.
    pub constraints: usize,
    /// Generalisation weight `λ ∈ [0, 1)` (eq. 12).
    pub lambda: f64,
    /// The margin rule of `ε_k` (eq. 11): absolute, or relative to the presented path's cost.
    pub margin: learner::Margin,
    /// The weight update.
    pub method: learner::Method,
    /// Who corrects.
    pub user: UserSpec,
    /// Hidden preferences from a file instead of the constraint library.
    pub preferences: Option<String>,
    /// The trial's seed: tasks, the user's hidden weights and its random choices derive from it.
    pub seed: u64,
    /// Seconds a child may take to answer one request.
    pub timeout_s: f64,
    /// Rejected corrections in a row after which the trial stops.
    pub max_rejections: usize,
    /// Which learned weights are written as files.
    pub save_weights: SaveWeights,
    /// `β` of the Boltzmann user and `p` of the mistaken user (`--beta`, `--p`; the other
    /// kinds ignore them).
    #[serde(default)]
    pub noise: user_sim::NoiseParams,
    /// Hard correction rows (the paper's) or soft ones with penalty `C` (`--slack C`).
    #[serde(default)]
    pub slack: learner::Slack,
    /// How the presented task is chosen (`--select`).
    #[serde(default)]
    pub select: Selection,
    /// Candidate tasks of the robot's own choosing (`--query-pool N`), drawn like the others
    /// and disjoint from them; the rule picks among these instead of the training tasks.
    #[serde(default)]
    pub query_pool: Option<usize>,
    /// Weight samples per iteration for `disagreement` and `max-regret` (`--samples`).
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// The primitive set: `paper` (the default) or a Nav2 `.json` / SBPL `.mprim` file.
    #[serde(default)]
    pub primitives: planner::PrimitiveChoice,
    /// Angular speed ω of turns in place, rad/s (their travel time is `|Δθ| / ω`).
    #[serde(default = "default_angular_speed")]
    pub angular_speed: f64,
    /// How the motion weights are learned (`--motion-weights`): one per motion class (the
    /// paper's) or one per turn direction.
    #[serde(default)]
    pub motion_weights: learner::MotionWeights,
}

fn default_angular_speed() -> f64 {
    planner::DEFAULT_ANGULAR_SPEED
}

impl TrialConfig {
    /// How many tasks are in play at the start: the `--query-pool` tasks, or the training
    /// tasks (a task leaves play when its path is accepted).
    pub fn candidates(&self) -> usize {
        self.query_pool.unwrap_or(self.train)
    }

    /// The tying of the motion weights `--motion-weights` asks for on `primitives`.
    pub fn motion_tying(&self, primitives: &planner::PrimitiveSet) -> Option<learner::MotionTying> {
        learner::MotionTying::for_set(self.motion_weights, primitives)
    }

    /// The map and primitive set of the trial, as the world flags name them.
    pub fn world(&self) -> planner::WorldArgs {
        planner::WorldArgs {
            map: self.map.clone(),
            downsample: self.downsample,
            primitives: self.primitives.clone(),
            angular_speed: self.angular_speed,
        }
    }

    /// The flags that give a child process (planner, learner, `user_sim`) the primitive set:
    /// none for the paper's set at the default angular speed (the children's defaults).
    pub fn primitive_args(&self) -> Vec<String> {
        if self.primitives.is_paper() && self.angular_speed == planner::DEFAULT_ANGULAR_SPEED {
            return Vec::new();
        }
        vec![
            "--primitives".into(),
            self.primitives.to_string(),
            "--angular-speed".into(),
            self.angular_speed.to_string(),
        ]
    }

    /// Where a simulated user's hidden cell weights come from: the weight grid of
    /// `--preferences`, else `--constraints` areas of the map's constraint library.
    pub fn preference_source(&self) -> user_sim::Source<'_> {
        match &self.preferences {
            Some(p) => user_sim::Source::GridFile(std::path::Path::new(p)),
            None => user_sim::Source::Library {
                count: self.constraints,
            },
        }
    }

    /// Check every parameter; the error names the flag and what was expected.
    pub fn validate(&self) -> Result<(), InputError> {
        let bad = |m: String| Err(InputError(m));
        if self.iterations == 0 {
            return bad("--iterations 0: expected at least 1 iteration".into());
        }
        if self.train == 0 {
            return bad("--train 0: expected at least 1 training task".into());
        }
        if !(self.lambda >= 0.0 && self.lambda < 1.0) {
            return bad(format!(
                "--lambda {}: expected a number in [0, 1) (λ = 1 would drive all weights toward 0)",
                self.lambda
            ));
        }
        self.margin
            .validate()
            .map_err(|e| InputError(e.to_string()))?;
        if self.downsample == 0 {
            return bad("--downsample 0: expected a whole number of at least 1".into());
        }
        if !(self.timeout_s > 0.0 && self.timeout_s.is_finite()) {
            return bad(format!(
                "--timeout {}: expected positive seconds",
                self.timeout_s
            ));
        }
        self.noise
            .validate()
            .map_err(|e| InputError(e.to_string()))?;
        self.slack
            .validate()
            .map_err(|e| InputError(e.to_string()))?;
        if self.motion_weights != learner::MotionWeights::PerPrimitive
            && self.method == learner::Method::Naive
        {
            return bad(format!(
                "--motion-weights {} with --method naive: expected --method dual or clarabel (the naive update keeps the motion weights at the prior)",
                self.motion_weights
            ));
        }
        if self.slack.penalty().is_some() && self.method == learner::Method::Naive {
            return bad("--slack with --method naive: expected --method dual or clarabel (the naive update solves no QP)".into());
        }
        if let UserSpec::Web(web) = &self.user {
            if let Some(t) = web.timeout_s {
                if !(t > 0.0 && t.is_finite()) {
                    return bad(format!("--timeout {t}: expected positive seconds"));
                }
            }
        }
        if !(self.angular_speed > 0.0 && self.angular_speed.is_finite()) {
            return bad(format!(
                "--angular-speed {}: expected a positive number of rad/s",
                self.angular_speed
            ));
        }
        if self.max_rejections == 0 {
            return bad("--max-rejections 0: expected at least 1".into());
        }
        if self.query_pool == Some(0) {
            return bad("--query-pool 0: expected at least 1 candidate task".into());
        }
        if !(1..=learner::MAX_SAMPLES).contains(&self.samples) {
            return bad(format!(
                "--samples {}: expected a whole number from 1 to {}",
                self.samples,
                learner::MAX_SAMPLES
            ));
        }
        if self.select == Selection::Oracle {
            if let UserSpec::Command(cmd) = &self.user {
                return bad(format!(
                    "--select oracle needs a user with a hidden truth to score the candidates' paths: the built-in simulated users have one, the user process `{cmd}` (--user-cmd) has none"
                ));
            }
        }
        Ok(())
    }
}
