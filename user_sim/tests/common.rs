//! Helpers shared by the user_sim tests.
#![allow(dead_code)]

use std::path::PathBuf;

use planner::{CostMap, Lattice, PrimitiveSet};

/// Path of a map in `../shared/maps/`, or `None` (with a message) when the folder is absent
/// outside CI. Under `CI=true` a missing map fails the test.
pub fn shared_map(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/maps")
        .join(name);
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("map {} is missing under CI=true", p.display());
    }
    eprintln!(
        "skipping: {} not found (no ../shared beside the checkout)",
        p.display()
    );
    None
}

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
