//! The orchestrator: runs the paper's Algorithm 1 over the planner, learner and user processes,
//! the paper's experiments, and the benchmarks; and the user-facing commands around them.

mod bench;
pub mod commands;
mod config;
mod exit;
mod experiment;
mod experiment_file;
mod export;
mod figures;
mod ipc;
mod local;
mod merge;
mod output;
mod paired;
mod plan;
mod ports;
mod results;
mod runner;
mod select;
mod shard;
mod slurm;
mod stats;
mod status;
mod strict_keys;
mod trial;
mod web;
mod weights;

pub use config::{PrimitiveArgs, Selection, TrialConfig, UserSpec, DEFAULT_SAMPLES};
pub use exit::{report, ProcessError, EXIT_INPUT, EXIT_PROCESS};
pub use experiment::{run_experiment, summarise, Experiment, RunOptions};
pub use experiment_file::{
    given_options, load as load_experiment, parse as parse_experiment, preset,
};
pub use export::{export_nav2, CostScale, SmacPenalties};
pub use figures::DEFAULT_FONT;
pub use ipc::{find_binary, Children};
pub use merge::{merge, Merged};
pub use ports::{LearnerPort, PlannerPort};
pub use results::{load_state_file, OutDir, TrialKey, CSV_HEADER};
pub use runner::{run_in_process, run_over_ipc, start_state, World, PAUSE_ENV};
pub use select::SelectionState;
pub use shard::Shard;
pub use slurm::{on_path, read_jobs, shard_dir, Jobs as SlurmJobs};
pub use trial::{AnswerKind, Event, TrialState};
pub use web::{parse_user, UserChoice, WebUserSpec, ACTIONS_FILE, FINAL_WEIGHTS_FILE};
pub use weights::{motion_order_right, pearson, MotionWeightsFile};
