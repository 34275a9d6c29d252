//! The helper commands of the orchestrator and the files a run writes for users of their own:
//! `preferences` (a simulated user's hidden weights as a weight grid), `map --export`, and the
//! answers file a session can be replayed from.

use std::path::{Path, PathBuf};

use orchestrator::load_state_file;
use orchestrator::{AnswerKind, Event, TrialState};
use planner::CostMap;

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("commands", name)
}

fn orchestrator(args: &[&str]) {
    let out = lfc_tests::orchestrator()
        .arg("--quiet")
        .args(args)
        .output()
        .expect("run orchestrator");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn trial(dir: &Path, extra: &[&str]) -> TrialState {
    let d = dir.to_str().expect("utf-8 path");
    let base = [
        "run",
        "--in-process",
        "--seed",
        "9",
        "--iterations",
        "8",
        "--train",
        "4",
        "--test",
        "4",
        "--out",
        d,
    ];
    orchestrator(&[&base[..], extra].concat());
    load_state_file(&dir.join("state/run-run-0.bin")).expect("state")
}

#[test]
fn a_preferences_file_gives_the_same_user_as_the_library_it_was_drawn_from() {
    let dir = temp("prefs");
    let file = dir.join("w9.csv");
    let f = file.to_str().expect("utf-8 path");
    orchestrator(&["preferences", "--seed", "9", "--out", f]);
    let drawn = trial(&dir.join("library"), &[]);
    let from_file = trial(&dir.join("file"), &["--preferences", f]);
    let summary = |s: &TrialState| -> Vec<(Event, Option<f64>, Option<f64>)> {
        s.records
            .iter()
            .map(|r| (r.event, r.train_error, r.test_error))
            .collect()
    };
    assert_eq!(summary(&from_file), summary(&drawn));
    assert_eq!(from_file.w, drawn.w);
    assert!(drawn.records.iter().any(|r| r.event == Event::Corrected));
}

#[test]
fn an_exported_map_is_the_same_cost_map() {
    let dir = temp("export");
    for factor in [1usize, 3] {
        let file = dir.join(format!("campus{factor}.map"));
        orchestrator(&[
            "map",
            "--map",
            "campus",
            "--downsample",
            &factor.to_string(),
            "--export",
            file.to_str().expect("utf-8 path"),
        ]);
        let exported = CostMap::load(file.to_str().expect("utf-8 path"), 1).expect("load");
        assert_eq!(exported, CostMap::load("campus", factor).expect("campus"));
    }
}

#[test]
fn the_answers_file_holds_every_answer_as_the_user_gave_it() {
    let dir = temp("answers");
    let state = trial(&dir, &["--user", "uniform"]);
    let text = std::fs::read_to_string(dir.join("answers/run-run-0.jsonl")).expect("answers");
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object a line"))
        .collect();
    let asked: Vec<_> = state.records.iter().filter(|r| r.task.is_some()).collect();
    assert_eq!(lines.len(), asked.len());
    assert_eq!(state.answers.len(), asked.len());
    for ((line, answer), record) in lines.iter().zip(&state.answers).zip(asked) {
        assert_eq!(line["iteration"], record.iteration);
        assert_eq!(answer.iteration, record.iteration);
        let task = state.train[record.task.expect("a task")];
        assert_eq!(answer.task, [task.start, task.goal]);
        assert_eq!(answer.presented.first(), Some(&task.start));
        match record.event {
            Event::Accepted => {
                assert_eq!((answer.answer, answer.path.len()), (AnswerKind::Accept, 0))
            }
            Event::Corrected => {
                assert_eq!(
                    (answer.answer, answer.outcome.as_str()),
                    (AnswerKind::Correct, "learned")
                );
                assert_eq!(answer.path.last(), Some(&task.goal));
                assert_ne!(answer.path, answer.presented);
            }
            other => assert!(
                answer.outcome.starts_with(other.name()),
                "{other}: {answer:?}"
            ),
        }
        assert_eq!(
            line["path"].as_array().map(Vec::len),
            Some(answer.path.len())
        );
    }
    let learned: Vec<_> = state
        .answers
        .iter()
        .filter(|a| a.outcome == "learned")
        .map(|a| a.path.clone())
        .collect();
    let pairs: Vec<_> = state.pairs.iter().map(|p| p.corrected.clone()).collect();
    assert_eq!(learned, pairs);
}

/// Runs the orchestrator with a stdout whose reader is already gone (as `| head -1` is once
/// it has its line): (exit code, stderr).
fn with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    use std::os::fd::FromRawFd;
    let mut fds = [0i32; 2];
    // SAFETY: pipe(2) fills the two descriptors; each is owned by exactly one File below.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    let (reader, writer) = unsafe {
        (
            std::fs::File::from_raw_fd(fds[0]),
            std::fs::File::from_raw_fd(fds[1]),
        )
    };
    drop(reader);
    let out = lfc_tests::orchestrator()
        .args(args)
        .stdout(writer)
        .output()
        .expect("run orchestrator");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_command_ends_quietly_when_its_reader_goes_away() {
    let dir = temp("pipe");
    let run_dir = dir.join("run");
    let exp_dir = dir.join("exp");
    let grid = dir.join("w.csv");
    let cases: Vec<Vec<&str>> = vec![
        vec!["map", "--map", "campus"],
        vec![
            "plan", "--map", "campus", "--from", "10,30,0", "--to", "30,30,0",
        ],
        vec![
            "plan", "--map", "campus", "--from", "10,30,0", "--to", "30,30,0", "--json",
        ],
        vec![
            "preferences",
            "--seed",
            "2",
            "--out",
            grid.to_str().unwrap(),
        ],
        vec![
            "--quiet",
            "run",
            "--iterations",
            "2",
            "--train",
            "2",
            "--test",
            "2",
            "--out",
            run_dir.to_str().unwrap(),
        ],
        vec![
            "--quiet",
            "experiment",
            "--preset",
            "exp3",
            "--trials",
            "1",
            "--iterations",
            "2",
            "--test",
            "2",
            "--out",
            exp_dir.to_str().unwrap(),
        ],
        vec!["plot", run_dir.to_str().unwrap()],
    ];
    for args in &cases {
        let (code, err) = with_closed_stdout(args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe") && !err.contains("error"),
            "{args:?} did not end quietly:\n{err}"
        );
    }
    // Nothing is lost: the results were saved before anything was printed.
    for d in [&run_dir, &exp_dir] {
        assert!(d.join("summary.json").exists(), "{}", d.display());
    }
    assert!(grid.exists());
}

fn output_of(args: &[&str]) -> (String, String) {
    let out = lfc_tests::orchestrator()
        .args(args)
        .output()
        .expect("run orchestrator");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `run` prints each iteration once (its table, the columns explained), `--quiet` only where
/// the results are, and `status` tells of a run folder; the help says what no command means
/// and keeps the web user's options out of `experiment`'s.
#[test]
fn run_prints_its_table_once_and_quiet_only_the_results_folder() {
    let dir = temp("printing");
    let d = dir.join("loud").display().to_string();
    let small = ["--iterations", "2", "--train", "2", "--test", "1"];
    let mut args = vec!["run", "--out", &d];
    args.extend(small);
    let (stdout, stderr) = output_of(&args);
    assert!(
        stdout.contains("   1  corrected") || stdout.contains("   1  accepted"),
        "{stdout}"
    );
    assert!(
        stdout.contains("(train, test: the mean relative error"),
        "the columns explained: {stdout}"
    );
    assert!(
        !stderr.contains("iteration  1:"),
        "each iteration once, not also in the log: {stderr}"
    );
    assert!(!stdout.contains("straight wrong"), "{stdout}");
    // where the results came from, in config.json and summary.json
    for file in ["config.json", "summary.json"] {
        let text = std::fs::read_to_string(dir.join("loud").join(file)).expect(file);
        let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        let p = &v["provenance"];
        let line: Vec<String> = serde_json::from_value(p["command_line"].clone()).expect("args");
        assert!(
            line.iter().any(|a| a == "run") && line.iter().any(|a| a == &d),
            "{file}: {p}"
        );
        assert!(
            p["host"].as_str().is_some_and(|h| !h.is_empty()),
            "{file}: {p}"
        );
        assert!(
            p["crates"]["iceoryx2"]
                .as_str()
                .is_some_and(|c| c.starts_with("0.10")),
            "{p}"
        );
        if lfc_tests::workspace_root().join(".git").exists() {
            let commit = p["commit"].as_str().unwrap_or_default();
            assert!(
                commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit()),
                "{p}"
            );
            assert!(p["tree_dirty"].is_boolean(), "{p}");
        }
    }
    let q = dir.join("quiet").display().to_string();
    let mut args = vec!["--quiet", "run", "--out", &q];
    args.extend(small);
    let (stdout, _) = output_of(&args);
    assert_eq!(stdout, format!("results in {q}\n"));
    // `status` of a run folder counts its iterations
    let (status, _) = output_of(&["status", &q]);
    assert!(
        status.starts_with("run          done, 2 of 2 iterations"),
        "{status}"
    );
    // `runs` lists both folders, with their final medians
    let (runs, _) = output_of(&["runs", &dir.display().to_string()]);
    assert!(
        runs.contains(&d) && runs.contains(&q) && runs.contains("2 results folders"),
        "{runs}"
    );
    assert!(
        runs.lines().filter(|l| l.contains(" run ")).count() == 2,
        "{runs}"
    );
    let (help, _) = output_of(&["--help"]);
    assert!(
        help.contains("Without a command, `orchestrator` is `orchestrator run`"),
        "{help}"
    );
    assert!(help.contains("Global options:"), "{help}");
    let (help, _) = output_of(&["experiment", "--help"]);
    for web in ["--port", "--bind", "--show-preferences"] {
        assert!(!help.contains(web), "experiment --help lists {web}");
    }
    // the help comes from the code: every preset, every user
    for (name, _) in orchestrator::PRESETS {
        assert!(
            help.contains(&format!("`{name}`: ")),
            "experiment --help names {name}"
        );
    }
    let (help, _) = output_of(&["run", "--help"]);
    use clap::ValueEnum as _;
    for kind in user_sim::UserKind::value_variants() {
        assert!(
            help.contains(&format!("`{kind}`")),
            "run --help names the user {kind}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
