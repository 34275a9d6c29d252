//! Integration tests live in `tests/`; this library holds what several of them need.

use std::path::{Path, PathBuf};

/// The workspace's root folder (the checkout).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// The Python interpreter the tests of Python code use: `$LFC_PYTHON`, else
/// `python/.venv/bin/python` of the checkout (`.ci/run` creates it). It may not exist.
pub fn venv_python() -> PathBuf {
    std::env::var_os("LFC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("python/.venv/bin/python"))
}

/// An empty temporary directory for one test, `<tmp>/lfc-<suite>-<pid>-<name>` (emptied if it
/// was left by an earlier run).
pub fn fresh_dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lfc-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("create {}: {e}", d.display()));
    d
}

/// The lattice file of the embedded `campus` map (downsample 1) written into `dir`: what the
/// orchestrator gives a user command as `--lattice PATH`, for tests that start a user by hand.
pub fn campus_lattice_file(dir: &Path) -> PathBuf {
    let map = planner::CostMap::campus();
    let lattice = planner::Lattice::build(&map, &planner::PrimitiveSet::paper());
    let path = dir.join("campus-lattice.json");
    planner::LatticeFile::new(&map, &lattice, "campus", 1)
        .write(&path)
        .unwrap_or_else(|e| panic!("{e}"));
    path
}

/// Random weights for planner tests: one cell in ten at weight 0 (the heuristic's hardest
/// case), the others in [0.2, 4); motion weights in [1, 4).
pub fn random_weights(
    rng: &mut rand_chacha::ChaCha8Rng,
    n: usize,
    m: usize,
) -> (Vec<f64>, Vec<f64>) {
    use rand::Rng;
    (
        (0..n)
            .map(|_| {
                if rng.random_bool(0.1) {
                    0.0
                } else {
                    rng.random_range(0.2..4.0)
                }
            })
            .collect(),
        (0..m).map(|_| rng.random_range(1.0..4.0)).collect(),
    )
}
