//! Helpers shared by the user_sim tests.
#![allow(dead_code, unused_imports)]

use std::path::PathBuf;

use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet, Task, VertexId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use user_sim::{Answer, HiddenPreferences};

/// What a test needs from outside the repository (skip, or fail under `CI=true`): the one
/// helper of the workspace, shared with the tests crate.
#[path = "../../tests/src/needs.rs"]
pub mod needs;

pub use needs::{shared_map, shared_primitives};

/// The campus map (downsample 1, as the processes load it from `--map campus --downsample 1`)
/// and its lattice under the paper's primitives.
pub fn campus() -> (CostMap, Lattice) {
    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    (map, lattice)
}

/// A presented path: the task, the path planned under random weights (as a learner's would
/// be), and those weights.
pub struct Presented {
    /// Start and goal.
    pub task: Task,
    /// The path planned under `w` and `u`.
    pub path: Vec<VertexId>,
    /// The cell weights it was planned under.
    pub w: Vec<f64>,
    /// The motion weights it was planned under.
    pub u: Vec<f64>,
}

/// `n` tasks on `lattice` drawn with `seed`, each with a path planned under its own random
/// weights (cells in [0.1, 6), motions in [1, 3)).
pub fn presented_paths(lattice: &Lattice, n: usize, seed: u64) -> Vec<Presented> {
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tasks = draw_tasks(&mut planner, &mut rng, n, &[]).expect("tasks");
    tasks
        .into_iter()
        .map(|task| {
            let w: Vec<f64> = (0..lattice.cells())
                .map(|_| rng.random_range(0.1..6.0))
                .collect();
            let u: Vec<f64> = (0..lattice.primitives().len())
                .map(|_| rng.random_range(1.0..3.0))
                .collect();
            let path = planner
                .plan(&w, &u, task.start, task.goal)
                .expect("plan")
                .vertices;
            Presented { task, path, w, u }
        })
        .collect()
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("user_sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Check one answer to a path presented for `task` against Assumption 1, given the presented
/// path's cost `c_p` and the optimum `c_star` under `hidden`: an accept only of an optimal path
/// (within 1e-9), a correction only of a non-optimal one, and then a lattice path from the
/// task's start to its goal with `c_star ≤ C(Q) < C(P)`. Returns whether it corrected.
pub fn check_assumption_1(
    who: &str,
    lattice: &Lattice,
    hidden: &HiddenPreferences,
    task: Task,
    c_p: f64,
    c_star: f64,
    answer: &Answer,
) -> bool {
    let optimal = c_p <= c_star * (1.0 + 1e-9);
    match answer {
        Answer::Accept => {
            assert!(
                optimal,
                "{who} accepted a path of cost {c_p} > optimum {c_star}"
            );
            false
        }
        Answer::Correction(q) => {
            assert!(
                !optimal,
                "{who} corrected an optimal path ({c_p} vs {c_star})"
            );
            let f = lattice
                .path_features(q)
                .unwrap_or_else(|e| panic!("{who}: the correction is not a lattice path: {e}"));
            assert_eq!(q.first(), Some(&task.start), "{who}: correction start");
            assert_eq!(q.last(), Some(&task.goal), "{who}: correction goal");
            let c_q = hidden.cost(&f);
            assert!(c_q < c_p, "{who}: C(Q) = {c_q} is not below C(P) = {c_p}");
            assert!(
                c_q >= c_star * (1.0 - 1e-9),
                "{who}: C(Q) = {c_q} below the optimum {c_star}"
            );
            true
        }
    }
}
