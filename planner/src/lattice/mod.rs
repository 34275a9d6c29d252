//! The state lattice: vertices `(cell, heading)`, the edges of every motion with their swept
//! cells and lengths `φ_j(e)` and class `η(e)`, paths and their features, tasks, and the lattice
//! file a user process reads.

mod features;
mod file;
mod graph;
mod task;

pub use features::PathFeatures;
pub use file::{
    LatticeFile, LatticeFileError, LATTICE_FORMAT, LATTICE_VERSION, LATTICE_VERSION_CLASSES,
};
pub use graph::{merge_cells, Lattice, PathError, Pose, VertexId};
pub use task::Task;
