//! Helpers shared by the planner's tests.
#![allow(dead_code, unused_imports)]

pub use lfc_shared::testkit::{shared_map, shared_primitives};
