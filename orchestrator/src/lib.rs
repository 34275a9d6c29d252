//! The orchestrator: runs the paper's Algorithm 1 over the planner, learner and user processes,
//! the paper's experiments, and the benchmarks; and the user-facing commands around them.

mod bench;
pub mod commands;
mod config;
mod exit;
mod experiment;
mod export;
mod figures;
mod ipc;
mod local;
mod output;
mod ports;
mod results;
mod runner;
mod stats;
mod trial;
mod weights;

pub use config::{PrimitiveArgs, TrialConfig, UserSpec};
pub use exit::{report, ProcessError, EXIT_INPUT, EXIT_PROCESS};
pub use experiment::{preset, run_experiment, summarise, RunOptions};
pub use export::{export_nav2, CostScale, SmacPenalties};
pub use figures::DEFAULT_FONT;
pub use ipc::{find_binary, Children};
pub use ports::{LearnerPort, PlannerPort};
pub use results::{load_state_file, OutDir, TrialKey};
pub use runner::{run_in_process, run_over_ipc, start_state, World, PAUSE_ENV};
pub use trial::{AnswerKind, Event, TrialState};
pub use weights::{motion_order_right, pearson, MotionWeightsFile};
