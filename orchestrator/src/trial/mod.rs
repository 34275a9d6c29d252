//! One trial of the paper's Algorithm 1: its state, the ports it talks to (processes over IPC,
//! or in this process), line 5's selection of the presented task, and the map it plans on.

mod algorithm;
pub(crate) mod ipc;
pub(crate) mod local;
mod ports;
mod select;
mod state;
mod world;

pub use algorithm::{restore_learner, run_trial};
pub use ports::{
    BatchRule, LearnerPort, PlannerPort, Ports, Refusable, Refusal, UserAnswer, UserPort,
};
pub use state::{AnswerKind, Event, IterationRecord, RecordedAnswer, SelectionState, TrialState};
pub use world::World;
