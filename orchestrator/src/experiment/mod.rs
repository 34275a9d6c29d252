//! Experiments: files of arms (and the paper's presets), many trials in parallel, shards and
//! their merge, the plan a folder records, its status, and Slurm array jobs.

mod arms;
pub(crate) mod compare;
pub(crate) mod file;
pub(crate) mod merge;
pub(crate) mod paired;
pub(crate) mod plan;
mod run;
pub(crate) mod shard;
pub(crate) mod slurm;
pub(crate) mod status;
mod summary;
pub(crate) mod tidy;

pub use arms::{trial_key, Arm, Experiment};
pub use run::{load_record, run_experiment, RunOptions};
pub use summary::{summarise, ArmSummary, FinishedTrial, COMPARED_AT};
