//! The Rust user of `docs/USER_PROTOCOL.md` section 8, `user_sim/examples/minimal_user.rs`, as
//! the `--user-cmd` of a real `orchestrator run` over the real iceoryx2 transport.
//!
//! The example is built by `cargo test --workspace` (Cargo builds every example of the
//! workspace's packages before the tests) or by `cargo build --release -p user_sim --examples`;
//! without it the test skips with a message, except under `CI=true`, where it fails.

use std::process::Stdio;
use std::time::{Duration, Instant};

use planner::{Planner, Turn, VertexId};
use serde_json::Value;

/// The example's hidden weights, as its `setup` states them: 1 in every cell; 1 for a straight
/// motion, 4 for a left turn, 1.5 for any other.
fn example_weights(lattice: &planner::Lattice) -> (Vec<f64>, Vec<f64>) {
    let u = (lattice.primitives().iter())
        .map(|motion| match motion.turn() {
            Turn::Straight => 1.0,
            Turn::Left => 4.0,
            _ => 1.5,
        })
        .collect();
    (vec![1.0; lattice.cells()], u)
}

fn vertices(v: &Value) -> Vec<VertexId> {
    (v.as_array().expect("an array of vertex ids").iter())
        .map(|x| x.as_u64().expect("a vertex id") as VertexId)
        .collect()
}

#[test]
fn the_documented_rust_user_runs_a_trial_and_its_answers_are_its_own() {
    let Some(user) = lfc_tests::needs::example(
        "minimal_user",
        "cargo build --release -p user_sim --examples",
    ) else {
        return;
    };
    let dir = lfc_tests::fresh_dir("rust-user", "minimal");
    let iterations = 4;
    let k = iterations.to_string();
    let mut child = lfc_tests::orchestrator()
        .args(["--quiet", "run", "--train", "4", "--test", "2"])
        .args(["--seed", "2", "--iterations", &k, "--out"])
        .arg(&dir)
        .arg("--user-cmd")
        .arg(&user)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the orchestrator");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for the orchestrator") {
            break status;
        }
        if started.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("the run with {} did not finish in 300 s", user.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read as _;
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(status.success(), "the run failed: {stderr}");

    // Every answer to CORRECT, as the run recorded it (section 4 of the protocol).
    let answers_file = dir.join("answers/run-run-0.jsonl");
    let text = std::fs::read_to_string(&answers_file)
        .unwrap_or_else(|e| panic!("{}: {e}", answers_file.display()));
    let answers: Vec<Value> = (text.lines())
        .map(|l| serde_json::from_str(l).expect("one JSON object a line"))
        .collect();
    // Each iteration presents a training task (an accept takes at most one out of play).
    assert_eq!(answers.len(), iterations, "{text}");

    // What the example answers, computed here with its weights on the run's lattice (the
    // orchestrator's defaults: campus, downsample 1, the paper's primitives).
    let (_, lattice) = lfc_tests::campus();
    let (w, u) = example_weights(&lattice);
    let mut planner = Planner::new(lattice);
    let mut corrections = 0;
    for a in &answers {
        let task = vertices(&a["task"]);
        let presented = vertices(&a["presented"]);
        let best = planner.plan(&w, &u, task[0], task[1]).expect("a path");
        let cost = (planner.lattice().path_features(&presented))
            .expect("the presented path is a lattice path")
            .cost(&w, &u);
        match a["answer"].as_str() {
            Some("accept") => assert!(cost <= best.cost * (1.0 + 1e-9), "{a}"),
            Some("correct") => {
                assert!(cost > best.cost * (1.0 + 1e-9), "{a}");
                assert_eq!(vertices(&a["path"]), best.vertices, "{a}");
                assert_eq!(a["outcome"], "learned", "{a}");
                corrections += 1;
            }
            other => panic!("answer {other:?}: {a}"),
        }
    }
    assert!(corrections > 0, "the example corrected nothing: {text}");
}

#[test]
fn the_rust_user_reports_bad_input_on_one_line_with_exit_code_2() {
    let Some(user) = lfc_tests::needs::example(
        "minimal_user",
        "cargo build --release -p user_sim --examples",
    ) else {
        return;
    };
    let missing = lfc_tests::fresh_dir("rust-user", "bad").join("no-lattice.json");
    let out = std::process::Command::new(&user)
        .args(["--run-id", "bad", "--map", "campus", "--downsample", "1"])
        .args(["--seed", "0", "--lattice"])
        .arg(&missing)
        .output()
        .expect("run the example");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("minimal_user: error: --lattice: "),
        "{stderr}"
    );
}
