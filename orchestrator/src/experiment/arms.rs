//! An experiment and its arms: the configurations its trials run, all on the same trial seeds
//! (paired comparison).

use crate::config::TrialConfig;
use crate::results::TrialKey;

/// One arm of an experiment: a name and how it changes the base configuration.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Short name (a CSV column value).
    pub name: String,
    /// The configuration of its trials, but for the seed.
    pub config: TrialConfig,
    /// What the paper reports for this arm, as text.
    pub paper: String,
    /// The paper's final medians (train, test), where it gives them.
    pub paper_medians: (Option<f64>, Option<f64>),
}

/// An experiment: its arms, all run on the same trial seeds (paired comparison).
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Its name (`exp1` …; file names and CSV rows carry it).
    pub name: String,
    /// What it compares.
    pub title: String,
    /// Trials per arm.
    pub trials: usize,
    /// The arms.
    pub arms: Vec<Arm>,
    /// What its Slurm jobs ask for (the file's `slurm` section; flags of `--slurm` win).
    pub slurm: crate::experiment::slurm::SlurmResources,
}

/// The key of trial `t` of arm `a` of `exp`.
pub fn trial_key(exp: &Experiment, a: usize, t: usize) -> TrialKey {
    TrialKey {
        experiment: exp.name.clone(),
        arm: exp.arms[a].name.clone(),
        trial: t,
    }
}

/// The configuration of trial `t` of an arm: the arm's, with seed `seed + t` (trial `t` has the
/// same seed in every arm).
pub fn trial_config(arm: &Arm, t: usize) -> TrialConfig {
    let mut config = arm.config.clone();
    config.seed = arm.config.seed + t as u64;
    config
}
