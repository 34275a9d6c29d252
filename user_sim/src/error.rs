//! Why a simulated user, its hidden preferences or the scorer could not do what was asked.

use std::path::PathBuf;

use planner::{MapError, PathError, PlanError, VertexId};

/// Every error of this crate. Each message says what was found and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum UserError {
    /// A map or ROS mask could not be loaded.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A file could not be read or written.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// `read` or `write`.
        action: &'static str,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A value in a weight grid file is not what the format requires.
    #[error("{}:{line}:{column}: {message}", path.display())]
    GridFormat {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based character column (the start of the offending field, or the line's end).
        column: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A file as a whole does not fit (too few lines, a mask of the wrong size, …).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A weight vector holds a value outside its bounds (`w ≥ 0`, `u ≥ 1`, finite).
    #[error("{0}")]
    Weights(String),
    /// A vector or list has the wrong number of entries.
    #[error("{what} has {got} entries, expected {expected}")]
    Length {
        /// What was counted.
        what: String,
        /// Entries found.
        got: usize,
        /// Entries expected.
        expected: usize,
    },
    /// A presented path is not a lattice path.
    #[error("the path for task {start} → {goal} is not a lattice path: {source}")]
    Path {
        /// The task's start vertex.
        start: VertexId,
        /// The task's goal vertex.
        goal: VertexId,
        /// What is wrong with it.
        source: PathError,
    },
    /// A presented path does not start at the task's start or end at its goal.
    #[error("the path for task {start} → {goal} runs from {first} to {last}: expected it to start at {start} and end at {goal}")]
    PathEnds {
        /// The task's start vertex.
        start: VertexId,
        /// The task's goal vertex.
        goal: VertexId,
        /// The path's first vertex.
        first: VertexId,
        /// The path's last vertex.
        last: VertexId,
    },
    /// The planner could not plan (bad task or weights, unreachable goal).
    #[error("planning failed: {0}")]
    Plan(#[from] PlanError),
    /// The constraint library could not be generated on this map.
    #[error("constraint library: {0}")]
    Library(String),
    /// More areas were asked for than the library holds.
    #[error("cannot draw {requested} areas without replacement from a library of {available}: expected at most {available}")]
    Draw {
        /// Areas asked for.
        requested: usize,
        /// Areas in the library.
        available: usize,
    },
    /// A task whose optimal cost is 0 (start equals goal) was given a path of positive cost, so
    /// its relative error is undefined.
    #[error("task {start} → {goal} has optimal cost 0 but the path costs {cost}: the relative error is undefined")]
    Degenerate {
        /// The task's start vertex.
        start: VertexId,
        /// The task's goal vertex.
        goal: VertexId,
        /// `C(P, w*, u*)`.
        cost: f64,
    },
    /// A parameter (not a file) is out of range.
    #[error("{0}")]
    Parameter(String),
}
