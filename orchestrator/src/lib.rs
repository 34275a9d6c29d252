//! The orchestrator: runs the paper's Algorithm 1 over the planner, learner and user processes,
//! the paper's experiments, and the benchmarks; and the user-facing commands around them.

pub mod bench;
pub mod commands;
pub mod config;
pub mod exit;
pub mod experiment;
pub mod figures;
pub mod ipc;
pub mod local;
pub mod output;
pub mod ports;
pub mod results;
pub mod runner;
pub mod stats;
pub mod trial;
pub mod weights;
