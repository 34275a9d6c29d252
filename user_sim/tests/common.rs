//! Helpers shared by the user_sim tests.
#![allow(dead_code, unused_imports)]

use std::path::PathBuf;

use planner::{CostMap, Lattice, PrimitiveSet};

pub use lfc_shared::testkit::shared_map;

/// The campus map and its lattice under the paper's primitives.
pub fn campus() -> (CostMap, Lattice) {
    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    (map, lattice)
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("user_sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}
