//! Integration tests live in `tests/`; this library holds what several of them need.

use std::path::PathBuf;

/// An empty temporary directory for one test, `<tmp>/lfc-<suite>-<pid>-<name>` (emptied if it
/// was left by an earlier run).
pub fn fresh_dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lfc-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("create {}: {e}", d.display()));
    d
}
