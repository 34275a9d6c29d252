//! A task: the start and goal vertices to plan between. The goal is a vertex, position and
//! heading: a task is reached only at that heading.

use serde::{Deserialize, Serialize};

use super::graph::VertexId;

/// A planning task `(s, g)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Task {
    /// Start vertex.
    pub start: VertexId,
    /// Goal vertex (position and heading).
    pub goal: VertexId,
}
