//! Faults and bad input over the real processes: clear errors with the right exit codes, and
//! nothing lost.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use orchestrator::ipc::find_binary;

fn orchestrator() -> Command {
    Command::new(find_binary("orchestrator").expect("orchestrator binary"))
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lfc-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run to completion; (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let out = orchestrator().arg("--quiet").args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn assert_input_error(args: &[&str], needle: &str) {
    let (code, err) = run(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr:\n{err}");
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{args:?}: expected one line, got:\n{err}");
    assert!(
        err.contains(needle),
        "{args:?}: {err:?} does not name {needle:?}"
    );
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    let dir = temp("input");
    let tiny = dir.join("tiny.map");
    // one row: only straight moves, about a dozen possible tasks
    std::fs::write(&tiny, "height 1\nwidth 5\nmap\n.....\n").unwrap();
    let empty = dir.join("empty.map");
    std::fs::write(&empty, "").unwrap();
    let bad_pgm = dir.join("bad.pgm");
    std::fs::write(&bad_pgm, b"P6\n2 2\n255\n....").unwrap();
    let yaml = dir.join("bad.yaml");
    std::fs::write(&yaml, "image: bad.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n").unwrap();
    let noimage = dir.join("noimage.yaml");
    std::fs::write(&noimage, "image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n").unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    assert_input_error(&["run", "--lambda", "1", "--out", o], "--lambda");
    assert_input_error(&["run", "--epsilon=-1", "--out", o], "--epsilon");
    assert_input_error(&["run", "--iterations", "0", "--out", o], "--iterations");
    assert_input_error(
        &[
            "run",
            "--map",
            tiny.to_str().unwrap(),
            "--train",
            "20",
            "--out",
            o,
        ],
        "--train",
    );
    assert_input_error(
        &["run", "--map", empty.to_str().unwrap(), "--out", o],
        "empty.map",
    );
    assert_input_error(&["map", "--map", yaml.to_str().unwrap()], "bad.pgm");
    assert_input_error(&["map", "--map", noimage.to_str().unwrap()], "gone.pgm");
    assert_input_error(&["plan", "--from", "0,0,0", "--to", "30,20,0"], "--from");
    assert_input_error(&["run", "--method", "magic", "--out", o], "--method");
    // a corrupt resume file
    let resume = dir.join("resume");
    std::fs::create_dir_all(resume.join("state")).unwrap();
    std::fs::write(resume.join("state/run-run-0.bin"), b"not a trial state").unwrap();
    assert_input_error(
        &["run", "--resume", resume.to_str().unwrap()],
        "run-run-0.bin",
    );
    assert_input_error(
        &["run", "--resume", dir.join("nothing").to_str().unwrap()],
        "--resume",
    );
}

fn children_of(pid: u32) -> Vec<(u32, String)> {
    let text =
        std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    text.split_whitespace()
        .filter_map(|p| p.parse().ok())
        .map(|p: u32| {
            (
                p,
                std::fs::read_to_string(format!("/proc/{p}/comm"))
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            )
        })
        .collect()
}

fn alive(pid: u32) -> bool {
    // a zombie is gone for our purposes
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| !s.contains(") Z "))
        .unwrap_or(false)
}

fn wait_for_state(dir: &Path, iterations: usize, child: &mut std::process::Child) {
    let start = Instant::now();
    loop {
        let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap_or_default();
        if csv.lines().count() > iterations {
            return;
        }
        if let Ok(Some(st)) = child.try_wait() {
            panic!("the orchestrator exited early: {st}");
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn final_line(dir: &Path) -> String {
    let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    // experiment,arm,trial,iteration,task,event,train_error,test_error,corrections,...
    let last = csv.lines().last().unwrap().to_string();
    last.split(',').take(9).collect::<Vec<_>>().join(",")
}

const TRIAL: [&str; 8] = [
    "--iterations",
    "12",
    "--train",
    "4",
    "--test",
    "6",
    "--user",
    "uniform",
];

#[test]
fn a_killed_child_stops_the_run_with_exit_3_and_resume_finishes_it_exactly() {
    let mut exercised = 0;
    for victim in ["planner", "learner", "user_sim"] {
        let reference = temp(&format!("ref-{victim}"));
        let (code, err) = run(&[
            &["run", "--out", reference.to_str().unwrap()][..],
            &TRIAL[..],
        ]
        .concat());
        assert_eq!(code, 0, "{err}");
        let dir = temp(&format!("killed-{victim}"));
        let mut child = orchestrator()
            .args(["--quiet", "run", "--out", dir.to_str().unwrap()])
            .args(TRIAL)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for_state(&dir, 4, &mut child);
        let kids = children_of(child.id());
        let Some(&(pid, _)) = kids.iter().find(|(_, name)| name == victim) else {
            // the trial finished before we could kill: too fast a machine; try again bigger
            let _ = child.kill();
            panic!("no {victim} among {kids:?}");
        };
        // SAFETY: a signal to a process we started (a grandchild).
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        let t = Instant::now();
        let out = child.wait_with_output().unwrap();
        let took = t.elapsed();
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.code() == Some(0) {
            // killed after the last request: nothing to check for this victim
            continue;
        }
        assert_eq!(out.status.code(), Some(3), "{victim}: {err}");
        assert!(
            took < Duration::from_secs(5),
            "{victim}: stopped after {took:?}"
        );
        assert!(
            err.contains(victim) && err.contains("SIGKILL"),
            "{victim}: {err}"
        );
        assert!(dir.join("state/run-run-0.bin").exists());
        let (code, err) = run(&["run", "--resume", dir.to_str().unwrap()]);
        assert_eq!(code, 0, "resume after killing {victim}: {err}");
        assert_eq!(
            final_line(&dir),
            final_line(&reference),
            "resumed after killing {victim}"
        );
        let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
        assert_eq!(
            csv.lines().count(),
            1 + 13,
            "one row per iteration, none twice:\n{csv}"
        );
        exercised += 1;
    }
    assert!(
        exercised >= 2,
        "only {exercised} of 3 kills landed before the trial ended"
    );
}

#[test]
fn a_killed_orchestrator_takes_its_children_and_the_next_run_cleans_up() {
    let dir = temp("orch");
    let mut child = orchestrator()
        .args([
            "--quiet",
            "run",
            "--out",
            dir.to_str().unwrap(),
            "--iterations",
            "200",
            "--train",
            "10",
            "--test",
            "20",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_state(&dir, 2, &mut child);
    let kids = children_of(child.id());
    assert_eq!(kids.len(), 3, "{kids:?}");
    let orch_pid = child.id();
    child.kill().unwrap();
    child.wait().unwrap();
    let t = Instant::now();
    while kids.iter().any(|(p, _)| alive(*p)) {
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "children still alive: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // the dead run's files are removed by the next orchestrator that starts
    let prefix = format!("lfc.{:x}-", orch_pid);
    let leftovers = |p: &str| {
        std::fs::read_dir("/dev/shm")
            .map(|d| {
                d.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(p))
                    .count()
            })
            .unwrap_or(0)
    };
    let next = temp("next");
    let (code, err) = run(&[
        "run",
        "--out",
        next.to_str().unwrap(),
        "--iterations",
        "1",
        "--train",
        "1",
        "--test",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(leftovers(&prefix), 0, "files of the killed run remain");
}
