//! An experiment folder's plan: the resolved experiments (every arm's whole configuration, the
//! trials, the paper's figures) as `config.json` records them under `experiments`. `--resume`,
//! `merge` and `status` read it back: a folder is resumed, and shards are merged, only under the
//! same plan.

use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::config::TrialConfig;
use crate::exit::InputError;
use crate::experiment::shard::Shard;
use crate::experiment::{Arm, Experiment};

/// The plan of a run: its experiments in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Plan(pub Vec<PlanExperiment>);

/// One experiment of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanExperiment {
    /// Its name.
    pub experiment: String,
    /// What it compares.
    pub title: String,
    /// Trials per arm.
    pub trials: usize,
    /// Its arms.
    pub arms: Vec<PlanArm>,
}

/// One arm of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanArm {
    /// Its name.
    pub arm: String,
    /// Its trials' configuration (trial `t` has seed `config.seed + t`).
    pub config: TrialConfig,
    /// What the paper reports, as text.
    #[serde(default)]
    pub paper: String,
    /// The paper's final training median.
    #[serde(default)]
    pub paper_train_median: Option<f64>,
    /// The paper's final test median.
    #[serde(default)]
    pub paper_test_median: Option<f64>,
}

impl Plan {
    /// The plan of `experiments`.
    pub fn of(experiments: &[Experiment]) -> Self {
        Self(
            experiments
                .iter()
                .map(|e| PlanExperiment {
                    experiment: e.name.clone(),
                    title: e.title.clone(),
                    trials: e.trials,
                    arms: e
                        .arms
                        .iter()
                        .map(|a| PlanArm {
                            arm: a.name.clone(),
                            config: a.config.clone(),
                            paper: a.paper.clone(),
                            paper_train_median: a.paper_medians.0,
                            paper_test_median: a.paper_medians.1,
                        })
                        .collect(),
                })
                .collect(),
        )
    }

    /// The experiments of the plan.
    pub fn experiments(&self) -> Vec<Experiment> {
        self.0
            .iter()
            .map(|e| Experiment {
                name: e.experiment.clone(),
                title: e.title.clone(),
                trials: e.trials,
                arms: e
                    .arms
                    .iter()
                    .map(|a| Arm {
                        name: a.arm.clone(),
                        config: a.config.clone(),
                        paper: a.paper.clone(),
                        paper_medians: (a.paper_train_median, a.paper_test_median),
                    })
                    .collect(),
                slurm: Default::default(),
            })
            .collect()
    }

    /// Where `other` differs from this plan, in words; `None` when they are the same.
    pub fn difference(&self, other: &Plan) -> Option<String> {
        if self == other {
            return None;
        }
        let names = |p: &Plan| p.0.iter().map(|e| e.experiment.clone()).collect::<Vec<_>>();
        if names(self) != names(other) {
            return Some(format!(
                "experiments {} against {}",
                names(self).join(", "),
                names(other).join(", ")
            ));
        }
        for (a, b) in self.0.iter().zip(&other.0) {
            if a.trials != b.trials {
                return Some(format!(
                    "{}: {} trials against {}",
                    a.experiment, a.trials, b.trials
                ));
            }
            let arms =
                |e: &PlanExperiment| e.arms.iter().map(|a| a.arm.clone()).collect::<Vec<_>>();
            if arms(a) != arms(b) {
                return Some(format!(
                    "{}: arms {} against {}",
                    a.experiment,
                    arms(a).join(", "),
                    arms(b).join(", ")
                ));
            }
            for (x, y) in a.arms.iter().zip(&b.arms) {
                if x != y {
                    return Some(format!(
                        "{} arm {}: another configuration",
                        a.experiment, x.arm
                    ));
                }
            }
        }
        Some("the titles".into())
    }
}

/// What an experiment folder's `config.json` says of its plan and shard.
#[derive(Debug, Clone, Deserialize)]
pub struct FolderConfig {
    /// The shard it is, if it is one.
    #[serde(default)]
    pub shard: Option<Shard>,
    /// Its plan (`None` in folders written before plans were recorded).
    #[serde(default)]
    pub experiments: Option<Plan>,
}

/// Read `dir/config.json` of an experiment folder; `Ok(None)` when there is none.
pub fn read_folder_config(dir: &Path) -> Result<Option<FolderConfig>> {
    let path = dir.join("config.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let config: FolderConfig = serde_json::from_str(&text).map_err(|e| {
        InputError(format!(
            "{}: not the configuration of an experiment folder ({e})",
            path.display()
        ))
    })?;
    Ok(Some(config))
}

/// `--resume` into `dir`: refused when its saved plan or shard is another.
pub fn check_resumable(dir: &Path, plan: &Plan, shard: Option<Shard>) -> Result<()> {
    let Some(saved) = read_folder_config(dir)? else {
        return Ok(());
    };
    if saved.shard != shard {
        let name =
            |s: Option<Shard>| s.map_or("the whole experiment".into(), |s| format!("shard {s}"));
        let fix = match saved.shard {
            Some(s) => format!("add --shard {s} to continue it"),
            None => "leave out --shard to continue it".into(),
        };
        return Err(InputError(format!(
            "--resume {}: the folder holds {}, not {}: {fix}",
            dir.display(),
            name(saved.shard),
            name(shard)
        ))
        .into());
    }
    match &saved.experiments {
        Some(saved) => match saved.difference(plan) {
            Some(diff) => Err(InputError(format!(
                "--resume {}: the folder's experiment differs from this one ({diff}); give the same file and flags, or another --out",
                dir.display()
            ))
            .into()),
            None => Ok(()),
        },
        None => {
            tracing::warn!(
                "{}: an older folder without a recorded plan; resuming it as given",
                dir.display()
            );
            Ok(())
        }
    }
}
