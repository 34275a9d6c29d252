//! Cost maps, the state lattice and shortest paths under learned weights.
//!
//! This crate is the planning core of the project (paper §II, SPEC §2–4): it loads maps
//! ([`map`]), builds the state lattice of a motion-primitive set over them ([`primitive`],
//! [`lattice`]), and plans the cheapest path for edge costs `c(e) = Σ_j w_j φ_j(e) + u_l t_l`
//! ([`search`]), returning each path with its features ([`features`]). The `planner` binary
//! serves it over IPC.

pub mod features;
pub mod lattice;
pub mod lattice_file;
pub mod map;
pub mod movingai;
mod open_list;
pub mod pgm;
pub mod primitive;
pub mod ros;
pub mod search;
pub mod service;
pub mod tasks;

pub use features::PathFeatures;
pub use lattice::{Lattice, PathError, Pose, VertexId, HEADINGS};
pub use lattice_file::{LatticeFile, LatticeFileError, LATTICE_FORMAT, LATTICE_VERSION};
pub use map::{CostMap, MapError};
pub use primitive::{Primitive, PrimitiveSet, Turn};
pub use search::{check_weights, Plan, PlanError, Planner};
pub use tasks::{draw_tasks, Task};
