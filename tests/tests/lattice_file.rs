//! The lattice file is the one source of the lattice outside Rust: `orchestrator map
//! --export-lattice` writes it, `lfc_user.lattice` (Python) loads it and plans on it, and the
//! paths Python finds equal the Rust planner's vertex for vertex, their costs bit for bit,
//! under random weights (with zero cell weights) and under uniform and integer weights (where
//! equal costs, and so the tie-break, decide), on campus and on a Moving AI map. Every
//! footprint Python loads equals the Rust lattice's exactly.
//!
//! Needs the virtual environment `python/.venv` (`.ci/run` makes it); without it the test
//! skips, except under `CI=true`. The Moving AI map comes from `../shared/maps`.

use std::path::Path;
use std::process::Command;

use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveChoice, PrimitiveSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

/// Tasks per map, drawn once and split over the weight sets.
const TASKS: usize = 200;
/// Weight sets per map: uniform, small integers, zero cell or motion weights, and random with
/// some zero cell weights.
const WEIGHT_SETS: usize = 10;

fn weights(set: usize, rng: &mut ChaCha8Rng, n: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
    match set {
        0 => (vec![1.0; n], vec![1.0; m]),
        1 => (
            (0..n).map(|_| rng.random_range(0..3) as f64).collect(),
            (0..m).map(|_| rng.random_range(1..3) as f64).collect(),
        ),
        // Costs from few distinct values: many paths of exactly equal cost, so the order of
        // expansion (the tie-break) decides which one is found.
        2 => (vec![0.0; n], vec![1.0; m]),
        3 => (
            (0..n).map(|_| rng.random_range(0..2) as f64).collect(),
            vec![0.0; m],
        ),
        _ => lfc_tests::random_weights(rng, n, m),
    }
}

/// What was compared on one map.
#[derive(Default)]
struct Counts {
    tasks: usize,
    unreachable: usize,
    edges: usize,
    footprints: usize,
    footprint_cells: usize,
    load_s: f64,
}

fn compare(py: &Path, name: &str, map_arg: &str, map: &CostMap, seed: u64) -> Counts {
    compare_with(py, name, map_arg, map, &PrimitiveChoice::Paper, seed)
}

fn compare_with(
    py: &Path,
    name: &str,
    map_arg: &str,
    map: &CostMap,
    primitives: &PrimitiveChoice,
    seed: u64,
) -> Counts {
    let dir = lfc_tests::fresh_dir("lattice-file", name);
    let file = dir.join("lattice.json");
    let out = lfc_tests::orchestrator()
        .args(["--quiet", "map", "--map", map_arg, "--export-lattice"])
        .arg(&file)
        .args(["--primitives", &primitives.to_string()])
        .output()
        .expect("run orchestrator map");
    assert!(
        out.status.success(),
        "orchestrator map --export-lattice: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let set = primitives.load(1.0).expect("the primitive set");
    let lattice = Lattice::build(map, &set);
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tasks = draw_tasks(&mut planner, &mut rng, TASKS, &[]).expect("tasks");
    let per = TASKS / WEIGHT_SETS;
    let mut cases = Vec::new();
    let mut expected = Vec::new();
    for (set, chunk) in tasks.chunks(per).enumerate() {
        let (w, u) = weights(set, &mut rng, n, m);
        let plans: Vec<_> = chunk
            .iter()
            .map(|t| planner.plan(&w, &u, t.start, t.goal).ok())
            .collect();
        cases.push(json!({
            "w": w,
            "u": u,
            "tasks": chunk.iter().map(|t| [t.start, t.goal]).collect::<Vec<_>>(),
        }));
        expected.push((chunk.to_vec(), plans));
    }
    let spec = dir.join("cases.json");
    std::fs::write(
        &spec,
        json!({ "lattice": file, "cases": cases }).to_string(),
    )
    .expect("write cases");
    let result = dir.join("result.json");
    let run = Command::new(py)
        .arg(lfc_tests::workspace_root().join("python/tests/lattice_golden.py"))
        .arg(&spec)
        .arg(&result)
        .output()
        .expect("run python");
    assert!(
        run.status.success(),
        "lattice_golden.py: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let got: Value =
        serde_json::from_str(&std::fs::read_to_string(&result).expect("result")).expect("json");

    let mut counts = Counts {
        load_s: got["load_s"].as_f64().unwrap_or(f64::NAN),
        ..Counts::default()
    };
    assert_eq!(got["edges"].as_u64(), Some(lattice.num_edges() as u64));
    let edges: Vec<[u64; 3]> = (0..lattice.num_vertices() as u32)
        .flat_map(|v| {
            lattice
                .out_edges(v)
                .map(move |(_, t, l)| [v as u64, t as u64, l as u64])
        })
        .collect();
    assert!(
        got["out"] == json!(edges),
        "{name}: Python's edges differ from the Rust lattice's"
    );
    counts.edges = edges.len();
    if primitives.is_paper() {
        let times: Vec<u64> = lattice.times()[..m].iter().map(|t| t.to_bits()).collect();
        assert_eq!(got["times_bits"], json!(times), "{name}: travel times");
    }
    let feet = got["footprints"].as_array().expect("footprints");
    assert_eq!(feet.len(), lattice.times().len());
    let mut i = 0;
    for h in 0..lattice.headings() {
        for k in 0..lattice.motions_at(h) {
            let f = lattice.footprint(h, k);
            let cells: Vec<(i64, i64, u64)> = f
                .cells
                .iter()
                .map(|&(c, r, x)| (c, r, x.to_bits()))
                .collect();
            let want = json!({
                "start_heading": h,
                "primitive": lattice.class_of(h, k),
                "end": [f.end.0, f.end.1],
                "end_heading": f.end_heading,
                "cells": cells,
                "time_bits": lattice.time_of(h, k).to_bits(),
            });
            assert_eq!(
                feet[i], want,
                "{name}: footprint of heading {h}, motion {k}"
            );
            i += 1;
            counts.footprints += 1;
            counts.footprint_cells += cells.len();
        }
    }
    let got_cases = got["cases"].as_array().expect("cases");
    assert_eq!(got_cases.len(), expected.len());
    for (set, ((tasks, plans), answers)) in expected.iter().zip(got_cases).enumerate() {
        let answers = answers.as_array().expect("answers");
        assert_eq!(answers.len(), tasks.len());
        for ((t, plan), a) in tasks.iter().zip(plans).zip(answers) {
            match plan {
                None => {
                    assert!(
                        a.is_null(),
                        "{name} set {set} {t:?}: Python found a path, Rust none"
                    );
                    counts.unreachable += 1;
                }
                Some(p) => {
                    let path: Vec<u64> = a["path"]
                        .as_array()
                        .unwrap_or_else(|| panic!("{name} set {set} {t:?}: Python found no path"))
                        .iter()
                        .filter_map(Value::as_u64)
                        .collect();
                    let want: Vec<u64> = p.vertices.iter().map(|&v| v as u64).collect();
                    assert_eq!(path, want, "{name} set {set} {t:?}: different paths");
                    assert_eq!(
                        a["cost_bits"].as_u64(),
                        Some(p.cost.to_bits()),
                        "{name} set {set} {t:?}: costs differ: Python {:?}, Rust {}",
                        a["cost_bits"].as_u64().map(f64::from_bits),
                        p.cost
                    );
                }
            }
            counts.tasks += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "{name}: {} tasks compared vertex for vertex and cost bit for bit ({} unreachable), {} edges, {} footprints with {} cells bit for bit; Python loaded the file in {:.3} s",
        counts.tasks, counts.unreachable, counts.edges, counts.footprints, counts.footprint_cells, counts.load_s
    );
    counts
}

#[test]
fn python_plans_on_the_lattice_file_exactly_as_the_rust_planner() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let campus = compare(&py, "campus", "campus", &CostMap::campus(), 13);
    assert_eq!(campus.tasks, TASKS);
    let Some(path) = lfc_tests::needs::shared_map("random-64-64-20.map") else {
        return;
    };
    let arg = path.to_string_lossy().into_owned();
    let map = CostMap::load(&arg, 1).expect("random-64-64-20.map");
    let random = compare(&py, "random", &arg, &map, 14);
    assert_eq!(random.tasks, TASKS);
}

/// The 16-heading Nav2 `diff` set, with its turns in place, through a version-2 lattice file.
#[test]
fn python_plans_on_a_nav2_lattice_file_exactly_as_the_rust_planner() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let Some(path) = lfc_tests::needs::shared_primitives("nav2_diff_r0.5_res0.05.json") else {
        return;
    };
    let choice = PrimitiveChoice::File(path);
    let nav2 = compare_with(&py, "nav2", "campus", &CostMap::campus(), &choice, 16);
    assert_eq!(nav2.tasks, TASKS);
}

#[test]
fn python_plans_on_an_open_map_exactly_as_the_rust_planner() {
    // No obstacles: the most paths of equal cost, where only the tie-break decides.
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("lattice-file", "open-map");
    let map = CostMap::open(40, 30).expect("an open map");
    let file = dir.join("open.map");
    std::fs::write(&file, map.to_movingai()).expect("write the map");
    let open = compare(&py, "open", &file.to_string_lossy(), &map, 15);
    assert_eq!(open.tasks, TASKS);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_user_command_is_given_the_runs_lattice_file() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("lattice-file", "given");
    let user = format!(
        "{} {}",
        py.display(),
        lfc_tests::workspace_root()
            .join("python/examples/minimal_user.py")
            .display()
    );
    // `orchestrator run --out DIR`: DIR/lattice.json, the file `map --export-lattice` writes.
    let out = dir.join("out");
    let status = lfc_tests::orchestrator()
        .args([
            "--quiet",
            "run",
            "--iterations",
            "2",
            "--train",
            "2",
            "--test",
            "2",
        ])
        .args(["--seed", "3", "--user-cmd", &user, "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("orchestrator run");
    assert!(status.success(), "the run with {user:?} failed");
    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let want = planner::LatticeFile::new(&map, &lattice, "campus", 1).to_json();
    let given = std::fs::read_to_string(out.join("lattice.json")).expect("out/lattice.json");
    assert_eq!(given, want);

    // A trial with no results folder: a temporary file named by the run id, gone with the
    // children.
    let config = orchestrator::TrialConfig {
        user: orchestrator::UserSpec::Command(user),
        ..Default::default()
    };
    let mut children =
        orchestrator::Children::start(&config, lattice.cells(), lattice.primitives().len())
            .expect("children start");
    let temp = std::env::temp_dir().join(format!("lfc-{}-lattice.json", children.run));
    assert_eq!(
        std::fs::read_to_string(&temp).expect("the temporary lattice file"),
        want
    );
    children.shutdown().expect("shutdown");
    drop(children);
    assert!(!temp.exists(), "{} is left behind", temp.display());
    let _ = std::fs::remove_dir_all(&dir);
}
