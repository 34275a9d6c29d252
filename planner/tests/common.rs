//! Helpers shared by the planner's tests.
#![allow(dead_code)]

use std::path::PathBuf;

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
