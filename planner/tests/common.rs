//! Helpers shared by the planner's tests.
#![allow(dead_code, unused_imports)]

/// What a test needs from outside the repository (skip, or fail under `CI=true`): the one
/// helper of the workspace, shared with the tests crate.
#[path = "../../tests/src/needs.rs"]
pub mod needs;

pub use needs::{shared_map, shared_primitives};
