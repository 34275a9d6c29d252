//! One life for every child process (`lfc_shared::process`), over the real processes and the
//! real iceoryx2 transport: SIGTERM ends the planner, the learner and `user_sim` cleanly (exit
//! 0 within 1 s, every file of the run released but iceoryx2's per-domain node counter), and a
//! Rust user behind a wrapper that forks (`sh -c '…; exit $?'`) serves a whole trial and exits
//! within 2 s of the orchestrator's death.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lfc_shared::testkit::assert_released;
use lfc_shared::testkit::process_gone;
use lfc_shared::ChildProcess;
use lfc_shared::{run_files, Client, RunId, LEARNER, PLANNER, USER};
use lfc_tests::orchestrator;
use orchestrator::find_binary;

const T: Duration = Duration::from_secs(30);

fn base(run: &RunId) -> Vec<String> {
    [
        "--run-id",
        run.as_str(),
        "--map",
        "campus",
        "--downsample",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Starts `program`, waits for its service, sends HELLO, then SIGTERM: it must exit 0 within
/// 1 s and leave no file of its run behind.
fn sigterm_ends_cleanly(program: &str, service: &str, extra: &[&str]) {
    let run = RunId::fresh();
    let mut args = base(&run);
    args.extend(extra.iter().map(|s| s.to_string()));
    let path = find_binary(program).expect("binary");
    let mut child = ChildProcess::spawn(program, &path, &args).expect("spawn");
    let client = {
        let mut alive = child.liveness();
        let mut c = Client::connect_with(&run, service, T, &mut alive).expect("connect");
        c.hello(T).expect("hello");
        c
    };
    child.signal(libc::SIGTERM).expect("SIGTERM");
    let t = Instant::now();
    let status = child.wait_timeout(Duration::from_secs(3));
    let took = t.elapsed();
    drop(client);
    let status = status.unwrap_or_else(|| panic!("{program} still runs 3 s after SIGTERM"));
    assert!(status.success(), "{program} after SIGTERM: {status}");
    assert!(took < Duration::from_secs(1), "{program} took {took:?}");
    assert_released(&run);
}

#[test]
fn sigterm_ends_the_planner_cleanly() {
    sigterm_ends_cleanly("planner", PLANNER, &[]);
}

#[test]
fn sigterm_ends_the_learner_cleanly() {
    sigterm_ends_cleanly("learner", LEARNER, &[]);
}

#[test]
fn sigterm_ends_user_sim_cleanly() {
    sigterm_ends_cleanly("user_sim", USER, &["--seed", "1"]);
}

#[test]
fn sigint_ends_user_sim_cleanly() {
    let run = RunId::fresh();
    let mut args = base(&run);
    args.extend(["--seed".to_string(), "2".to_string()]);
    let path = find_binary("user_sim").expect("binary");
    let mut child = ChildProcess::spawn("user_sim", &path, &args).expect("spawn");
    lfc_shared::wait_ready(&run, USER, T, &mut child.liveness()).expect("ready");
    child.signal(libc::SIGINT).expect("SIGINT");
    let status = child
        .wait_timeout(Duration::from_secs(3))
        .expect("exits after SIGINT");
    assert!(status.success(), "{status}");
    assert_released(&run);
}

#[test]
fn bad_flags_exit_2_with_one_line_in_every_child() {
    for program in ["planner", "learner", "user_sim"] {
        let path = find_binary(program).expect("binary");
        let out = Command::new(&path)
            .arg("--bogus")
            .stdin(Stdio::null())
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{program}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{program}: {err}");
        assert!(
            err.starts_with(&format!("{program}: error: ")) && err.contains("--bogus"),
            "{program}: {err}"
        );
    }
    // An unreadable map is bad input too.
    let run = RunId::fresh();
    for program in ["planner", "learner"] {
        let path = find_binary(program).expect("binary");
        let out = Command::new(&path)
            .args(["--run-id", run.as_str(), "--map", "/nonexistent/x.map"])
            .stdin(Stdio::null())
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{program}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{program}: {err}");
        assert!(err.contains("/nonexistent/x.map"), "{program}: {err}");
    }
    assert!(run_files(&run).is_empty());
}

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("child-life", name)
}

/// `user_sim` behind `sh -c '…; exit $?'` (the shell forks it: its parent is the shell, not the
/// orchestrator), writing its pid to `pid_file`.
fn wrapped_user_sim(pid_file: &Path) -> String {
    let bin = find_binary("user_sim").expect("user_sim binary");
    format!(
        "sh -c '{} \"$@\" & echo $! > {}; wait $!; exit $?' sh",
        bin.display(),
        pid_file.display()
    )
}

#[test]
fn a_rust_user_behind_a_wrapper_that_forks_serves_a_trial() {
    let dir = temp("trial");
    let pid_file = dir.join("user.pid");
    let out = orchestrator()
        .args([
            "--quiet", "run", "--train", "4", "--test", "4", "--seed", "3",
        ])
        .args(["--iterations", "3", "--out"])
        .arg(dir.join("out"))
        .args(["--user-cmd", &wrapped_user_sim(&pid_file)])
        .stdout(Stdio::null())
        .output()
        .expect("orchestrator run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the wrapped user_sim's trial: {err}");
    let state = orchestrator::load_state_file(&dir.join("out/state/run-run-0.bin")).expect("state");
    assert!(state.finished());
    assert_eq!(state.answers.len(), 3);
    assert!(
        state.records.iter().all(|r| r.train_error.is_some()),
        "user_sim scored every iteration"
    );
    let pid: u32 = std::fs::read_to_string(&pid_file)
        .expect("pid file")
        .trim()
        .parse()
        .expect("pid");
    let t = Instant::now();
    while !process_gone(pid) {
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "user_sim {pid} still runs"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_wrapped_rust_user_exits_within_2_s_of_the_orchestrators_death() {
    let dir = temp("killed");
    let pid_file = dir.join("user.pid");
    let mut child = orchestrator()
        .args(["--quiet", "run", "--train", "10", "--test", "20"])
        .args(["--iterations", "200", "--out"])
        .arg(dir.join("out"))
        .args(["--user-cmd", &wrapped_user_sim(&pid_file)])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("orchestrator run");
    // Wait for two iterations: the wrapped user serves.
    let start = Instant::now();
    loop {
        let csv = std::fs::read_to_string(dir.join("out/iterations.csv")).unwrap_or_default();
        if csv.lines().count() > 2 {
            break;
        }
        if let Ok(Some(st)) = child.try_wait() {
            panic!("the orchestrator exited early: {st}");
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid: u32 = std::fs::read_to_string(&pid_file)
        .expect("pid file")
        .trim()
        .parse()
        .expect("pid");
    assert!(!process_gone(pid), "user_sim {pid} serves");
    child.kill().expect("SIGKILL the orchestrator");
    child.wait().expect("reap");
    let t = Instant::now();
    while !process_gone(pid) {
        if t.elapsed() > Duration::from_secs(2) {
            // SAFETY: kill(2) of the user_sim this test started (its pid came from the shell).
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
            panic!("user_sim {pid} still ran 2 s after the orchestrator's death");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}
