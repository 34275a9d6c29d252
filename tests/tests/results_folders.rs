//! A researcher's results are never lost or mislabelled: a run holds its folder, a second run
//! or a resume into a held folder is refused naming the holder, a folder with results is not
//! overwritten without `--overwrite`, and the default folder is new every time.
//!
//! Found as: `run --out D --seed 3` and, while it ran, `run --out D --seed 4` left D with the
//! configuration of seed 4 and the iterations of seed 3.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use lfc_tests::orchestrator;

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("folders", name)
}

/// Run to completion in `cwd`; (exit code, stderr).
fn run_in(cwd: &Path, args: &[&str]) -> (i32, String) {
    let out = orchestrator()
        .current_dir(cwd)
        .arg("--quiet")
        .args(args)
        .output()
        .expect("run the orchestrator");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn assert_one_line_input_error(code: i32, err: &str, needles: &[&str]) {
    assert_eq!(code, 2, "exit {code}, stderr:\n{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line:\n{err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} does not say {n:?}");
    }
}

const SMALL: [&str; 6] = ["--iterations", "2", "--train", "2", "--test", "2"];

/// A run whose user never answers: it holds its folder until it is dropped (killed and reaped).
struct Holder(Child);

impl Drop for Holder {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A run into `dir` that holds it: its lock file names it, and it has saved the prior's
/// evaluation (the state file is there).
fn holding_run(dir: &Path, seed: &str) -> Holder {
    let user = format!("{} --mode hang", env!("CARGO_BIN_EXE_misbehaving_user"));
    let holder = Holder(
        orchestrator()
            .args(["--quiet", "run", "--out"])
            .arg(dir)
            .args(["--seed", seed, "--timeout", "120", "--user-cmd", &user])
            .args(SMALL)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn the holding run"),
    );
    let t = Instant::now();
    let pid = holder.0.id().to_string();
    loop {
        let lock = std::fs::read_to_string(dir.join(".lock")).unwrap_or_default();
        if lock.lines().next() == Some(pid.as_str()) && dir.join("state/run-run-0.bin").exists() {
            return holder;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "the run never held {}",
            dir.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn config_seed(dir: &Path) -> u64 {
    let text = std::fs::read_to_string(dir.join("config.json")).expect("config.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    v["config"]["seed"].as_u64().expect("a seed")
}

#[test]
fn a_second_run_into_a_held_folder_is_refused_and_results_are_never_mixed() {
    let root = temp("held");
    let dir = root.join("D");
    let first = holding_run(&dir, "3");
    let pid = first.0.id().to_string();
    let d = dir.to_str().expect("utf-8 path");

    let (code, err) = run_in(
        &root,
        &[&["run", "--out", d, "--seed", "4"][..], &SMALL].concat(),
    );
    assert_one_line_input_error(code, &err, &["in use by another run", &pid, d]);
    let (code, err) = run_in(&root, &["run", "--resume", d]);
    assert_one_line_input_error(code, &err, &["in use by another run", &pid]);
    let (code, err) = run_in(
        &root,
        &[
            "experiment",
            "--preset",
            "exp3",
            "--trials",
            "1",
            "--out",
            d,
            "--overwrite",
        ],
    );
    assert_one_line_input_error(code, &err, &["in use by another run", &pid]);
    assert_eq!(
        config_seed(&dir),
        3,
        "the holder's configuration is untouched"
    );

    drop(first);
    // Its results stay: a new run into the folder is refused without --overwrite, and the
    // refused run leaves the lock file naming the run that wrote them.
    let lock = || std::fs::read_to_string(dir.join(".lock")).expect("the lock file");
    let holder = lock();
    let (code, err) = run_in(
        &root,
        &[&["run", "--out", d, "--seed", "4"][..], &SMALL].concat(),
    );
    let resume = format!("`--resume {d}`");
    assert_one_line_input_error(code, &err, &["holds the results", "--overwrite", &resume]);
    assert_eq!(
        lock(),
        holder,
        "a refused run does not name itself in the lock file"
    );
    let (code, err) = run_in(
        &root,
        &[
            "experiment",
            "--preset",
            "exp3",
            "--trials",
            "1",
            "--out",
            d,
        ],
    );
    // experiment continues a folder with `--out DIR --resume` (its --resume takes no folder)
    let resume = format!("`--out {d} --resume`");
    assert_one_line_input_error(code, &err, &["holds the results", "--overwrite", &resume]);
    assert_eq!(config_seed(&dir), 3);
    // --resume into a folder that does not exist is refused, not a fresh experiment
    let missing = root.join("no-such-experiment");
    let m = missing.to_str().expect("utf-8 path");
    let (code, err) = run_in(
        &root,
        &[
            "experiment",
            "--preset",
            "exp3",
            "--trials",
            "1",
            "--out",
            m,
            "--resume",
        ],
    );
    assert_one_line_input_error(code, &err, &["--resume", "no such folder", m]);
    assert!(!missing.exists(), "a refused --resume creates no folder");

    // With --overwrite the new run replaces them whole: its configuration and only its rows.
    let (code, err) = run_in(
        &root,
        &[
            &["run", "--out", d, "--seed", "4", "--overwrite"][..],
            &SMALL,
        ]
        .concat(),
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(config_seed(&dir), 4);
    let csv = std::fs::read_to_string(dir.join("iterations.csv")).expect("iterations.csv");
    assert_eq!(
        csv.lines().count(),
        1 + 3,
        "a header and iterations 0..=2:\n{csv}"
    );
    // and the finished folder is free again: it resumes (nothing left to do)
    let (code, err) = run_in(&root, &["run", "--resume", d]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn the_default_folder_is_new_every_time_and_latest_points_at_it() {
    let root = temp("default");
    let mut made = Vec::new();
    for _ in 0..2 {
        let (code, err) = run_in(
            &root,
            &["run", "--iterations", "1", "--train", "1", "--test", "1"],
        );
        assert_eq!(code, 0, "{err}");
        let latest = std::fs::read_link(root.join("out/latest")).expect("out/latest is a link");
        made.push(latest);
    }
    assert_ne!(made[0], made[1], "two runs, two folders");
    for m in &made {
        let name = m.to_string_lossy().into_owned();
        assert!(name.starts_with("run-"), "{name}");
        assert!(
            root.join("out").join(m).join("config.json").exists(),
            "{name}"
        );
    }
    let mut folders: Vec<String> = std::fs::read_dir(root.join("out"))
        .expect("out")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("run-"))
        .collect();
    folders.sort();
    assert_eq!(folders.len(), 2, "{folders:?}");
}
