//! The helper commands of the orchestrator and the files a run writes for users of their own:
//! `preferences` (a simulated user's hidden weights as a weight grid), `map --export`, and the
//! answers file a session can be replayed from.

use std::path::{Path, PathBuf};
use std::process::Command;

use orchestrator::ipc::find_binary;
use orchestrator::results::load_state_file;
use orchestrator::trial::TrialState;
use planner::CostMap;

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("commands", name)
}

fn orchestrator(args: &[&str]) {
    let out = Command::new(find_binary("orchestrator").expect("orchestrator binary"))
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
    let summary = |s: &TrialState| -> Vec<(String, Option<f64>, Option<f64>)> {
        s.records
            .iter()
            .map(|r| (r.event.clone(), r.train_error, r.test_error))
            .collect()
    };
    assert_eq!(summary(&from_file), summary(&drawn));
    assert_eq!(from_file.w, drawn.w);
    assert!(drawn.records.iter().any(|r| r.event == "corrected"));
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
        match record.event.as_str() {
            "accepted" => assert_eq!((answer.answer.as_str(), answer.path.len()), ("accept", 0)),
            "corrected" => {
                assert_eq!(
                    (answer.answer.as_str(), answer.outcome.as_str()),
                    ("correct", "learned")
                );
                assert_eq!(answer.path.last(), Some(&task.goal));
                assert_ne!(answer.path, answer.presented);
            }
            other => assert!(answer.outcome.starts_with(other), "{other}: {answer:?}"),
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
