//! The weight updates of `--motion-weights` from the command line: `orchestrator explain` takes
//! a trial's update apart with the trial's own figures, and bad combinations are refused with
//! exit code 2 naming the flag and what works.

use lfc_tests::quiet_run as orchestrator;
use std::process::Output;

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The training and test errors `run` records after iteration 1 of the same trial.
fn recorded_errors(extra: &[&str]) -> (f64, f64) {
    let dir = lfc_tests::fresh_dir("updates", &format!("run{}", extra.len()));
    let d = dir.join("run");
    let d = d.to_str().expect("utf-8 path");
    let mut args = vec![
        "run",
        "--in-process",
        "--seed",
        "4",
        "--train",
        "6",
        "--test",
        "6",
        "--out",
        d,
    ];
    args.extend(extra);
    let out = orchestrator(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("run/iterations.csv")).expect("iterations.csv");
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let row: Vec<&str> = csv
        .lines()
        .nth(2)
        .expect("iteration 1")
        .split(',')
        .collect();
    let num = |name: &str| row[col(name)].parse::<f64>().expect("a number");
    (num("train_error"), num("test_error"))
}

#[test]
fn explain_takes_the_first_update_apart_with_the_trials_own_errors() {
    for extra in [vec![], vec!["--motion-weights", "per-direction"]] {
        let mut args = vec![
            "explain", "--seed", "4", "--train", "6", "--test", "6", "--json",
        ];
        args.extend(&extra);
        let e = json(&orchestrator(&args));
        let (train, test) = recorded_errors(&extra);
        let after = |key: &str| e[key][1].as_f64().expect("error after");
        assert!(
            (after("train_error") - train).abs() < 1e-9,
            "{extra:?}: {e}"
        );
        assert!((after("test_error") - test).abs() < 1e-9, "{extra:?}: {e}");
        assert_eq!(e["iteration"], 1);
        let counts = e["better_same_worse"].as_array().expect("counts");
        let total: u64 = counts.iter().map(|c| c.as_u64().expect("a count")).sum();
        assert_eq!(total, 12, "every task is better, the same or worse");
        let worse = e["worse"].as_array().expect("worse tasks");
        assert_eq!(worse.len() as u64, counts[2].as_u64().expect("worse"));
        for t in worse {
            let f = |k: &str| t[k].as_f64().expect("a number");
            assert!(f("extra_cost") > 0.0, "{t}");
            // the extra hidden cost splits exactly into cells and motions
            let split = f("extra_cells") + f("extra_motion");
            assert!(
                (split - f("extra_cost")).abs() < 1e-9 * f("extra_cost").max(1.0),
                "{t}"
            );
            assert!(f("error_after") > f("error_before"), "{t}");
        }
        let motion = e["motion"].as_array().expect("motion weights");
        assert_eq!(motion.len(), 7);
        if !extra.is_empty() {
            // tied: the three left turns share one weight, the three right turns another
            let u: Vec<f64> = motion
                .iter()
                .map(|m| m["after"].as_f64().unwrap())
                .collect();
            assert_eq!((u[1], u[4]), (u[2], u[5]));
            assert_eq!((u[1], u[4]), (u[3], u[6]));
        }
    }
}

fn refused(args: &[&str], needles: &[&str]) {
    let out = orchestrator(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "{args:?}: one line: {stderr}"
    );
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: {stderr:?} should name {n:?}");
    }
}

#[test]
fn bad_updates_are_refused_naming_what_works() {
    refused(
        &["run", "--motion-weights", "tied"],
        &["--motion-weights", "per-primitive", "per-direction"],
    );
    refused(
        &[
            "run",
            "--method",
            "naive",
            "--motion-weights",
            "per-direction",
        ],
        &[
            "--motion-weights per-direction",
            "--method naive",
            "dual or clarabel",
        ],
    );
    let dir = lfc_tests::fresh_dir("updates", "bad-arm");
    let file = dir.join("bad.yaml");
    std::fs::write(
        &file,
        "name: bad\narms:\n  - {name: qp}\n  - {name: tied-naive, options: {method: naive, motion-weights: per-direction}}\n",
    )
    .expect("write the experiment file");
    let file = file.to_str().expect("utf-8 path");
    refused(
        &["experiment", "--config", file, "--trials", "1"],
        &[
            "tied-naive",
            "--motion-weights per-direction",
            "--method naive",
        ],
    );
    refused(
        &["explain", "--iteration", "0"],
        &["--iteration 0", "from 1 to"],
    );
    refused(
        &["explain", "--iterations", "2", "--iteration", "3"],
        &["--iteration 3", "--iterations 2"],
    );
    refused(
        &["explain", "--user-cmd", "python3 user.py"],
        &["explain needs a simulated user"],
    );
}
