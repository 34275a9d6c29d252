//! User processes written in Python with `lfc_user` (`python/`), over the real orchestrator
//! and the real iceoryx2 transport.
//!
//! The Python interpreter is `$LFC_PYTHON`, else `python/.venv/bin/python` of the checkout
//! (`.ci/run` and the README's test command create it and install the package). Without it the
//! tests skip with a message, except under `CI=true`, where a missing interpreter fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lfc_shared::messages::correct;
use lfc_shared::testkit::assert_released;
use lfc_shared::{prepare_service, ChildProcess, Client, ErrorCode, RequestKind, RpcError, RunId};
use lfc_tests::orchestrator;
use orchestrator::find_binary;
use orchestrator::load_state_file;
use orchestrator::{AnswerKind, TrialState};
use planner::{CostMap, Lattice, Planner, PrimitiveSet, VertexId};
use user_sim::{HiddenPreferences, MotionPreferences};

use lfc_tests::workspace_root as root;

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("python", name)
}

/// The hidden weights of seed `seed` as a weight grid file, written by the orchestrator.
fn weights_file(dir: &Path, seed: u64) -> PathBuf {
    let path = dir.join(format!("w{seed}.csv"));
    let out = orchestrator()
        .args(["preferences", "--seed", &seed.to_string(), "--out"])
        .arg(&path)
        .output()
        .expect("orchestrator preferences");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    path
}

/// Files in /dev/shm and iceoryx2's directories of any run of the orchestrator with `pid`.
fn files_of_runs_of(pid: u32) -> Vec<PathBuf> {
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(e.path());
            } else if e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&e.path(), prefix, out);
            }
        }
    }
    let prefix = format!("lfc.{pid:x}-");
    let mut out = Vec::new();
    walk(Path::new("/dev/shm"), &prefix, &mut out);
    let config = iceoryx2::config::Config::default();
    walk(&lfc_shared::iceoryx_root(&config), &prefix, &mut out);
    out
}

/// `orchestrator run` with a Python user command; returns the saved state and the
/// orchestrator's pid. Panics with its stderr when it fails.
fn run_with_user(dir: &Path, seed: u64, iterations: usize, user_cmd: &str) -> (TrialState, u32) {
    let mut child = orchestrator()
        .args(["--quiet", "run", "--train", "5", "--test", "5", "--seed"])
        .arg(seed.to_string())
        .arg("--iterations")
        .arg(iterations.to_string())
        .arg("--out")
        .arg(dir)
        .args(["--user-cmd", user_cmd])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start orchestrator");
    let pid = child.id();
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if started.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("the run with {user_cmd:?} did not finish in 300 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    assert!(status.success(), "run with {user_cmd:?} failed: {err}");
    let state = load_state_file(&dir.join("state/run-run-0.bin")).expect("state");
    (state, pid)
}

fn lazy_cmd(py: &Path, weights: &Path) -> String {
    format!(
        "{} {} --weights {}",
        py.display(),
        root().join("python/examples/lazy_user.py").display(),
        weights.display()
    )
}

#[test]
fn python_package_tests_pass() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let out = Command::new(&py)
        .args(["-m", "unittest", "discover", "-v", "-s"])
        .arg(root().join("python/tests"))
        .env(
            "LFC_ORCHESTRATOR",
            find_binary("orchestrator").expect("orchestrator binary"),
        )
        .output()
        .expect("run python");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "python tests failed:\n{text}");
    assert!(text.contains("OK"), "{text}");
    assert!(
        !text.contains("skipped"),
        "python tests skipped some: {text}"
    );
}

#[test]
fn lazy_python_user_completes_a_trial_and_its_corrections_hold_assumption_1() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("lazy");
    let seed = 3;
    let weights = weights_file(&dir, seed);
    let k = 12;
    let (state, pid) = run_with_user(&dir.join("out"), seed, k, &lazy_cmd(&py, &weights));
    assert!(state.finished());
    assert_eq!(state.records.len(), k + 1);
    assert!(state.records.iter().all(|r| r.train_error.is_some()));

    // Check every answer against the file's weights with the Rust planner.
    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let u = MotionPreferences::default().weights(lattice.primitives());
    let hidden = HiddenPreferences::from_grid_file(&weights, &map, u).expect("weights");
    let mut planner = Planner::new(lattice.clone());
    let cost = |p: &[VertexId]| hidden.cost(&lattice.path_features(p).expect("a lattice path"));
    let (mut corrected, mut accepted) = (0, 0);
    for a in &state.answers {
        let best = planner
            .plan(hidden.w(), hidden.u(), a.task[0], a.task[1])
            .expect("reachable")
            .cost;
        let presented = cost(&a.presented);
        match a.answer {
            AnswerKind::Correct => {
                corrected += 1;
                let q = cost(&a.path);
                assert!(
                    q < presented,
                    "iteration {}: C(Q) {q} ≥ C(P) {presented}",
                    a.iteration
                );
                assert!(
                    presented >= 1.1 * best - 1e-9,
                    "corrected a path within 10 %"
                );
                assert!((q - best).abs() <= 1e-9 * best, "Q is the optimum");
                assert_eq!(a.outcome, "learned", "{a:?}");
            }
            AnswerKind::Accept => {
                accepted += 1;
                assert!(presented < 1.1 * best, "accepted a path 10 % worse");
            }
            other => panic!("iteration {}: answer {other:?}", a.iteration),
        }
    }
    assert!(
        corrected > 0 && accepted > 0,
        "{corrected} corrected, {accepted} accepted"
    );
    assert_eq!(corrected, state.pairs.len());
    let answers =
        std::fs::read_to_string(dir.join("out/answers/run-run-0.jsonl")).expect("answers file");
    assert_eq!(answers.lines().count(), state.answers.len());
    let left = files_of_runs_of(pid);
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
}

#[test]
fn replay_user_replays_a_recorded_session_exactly() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("replay");
    let seed = 5;
    let k = 10;
    let weights = weights_file(&dir, seed);
    let (recorded, _) = run_with_user(&dir.join("lazy"), seed, k, &lazy_cmd(&py, &weights));
    let replay = format!(
        "{} {} --strict --answers {}",
        py.display(),
        root().join("python/examples/replay_user.py").display(),
        dir.join("lazy/answers/run-run-0.jsonl").display()
    );
    let (replayed, pid) = run_with_user(&dir.join("replay"), seed, k, &replay);
    let events = |s: &TrialState| -> Vec<(orchestrator::Event, Option<usize>)> {
        s.records.iter().map(|r| (r.event, r.task)).collect()
    };
    assert_eq!(events(&replayed), events(&recorded));
    assert_eq!(replayed.pairs, recorded.pairs);
    assert_eq!(replayed.w, recorded.w, "the same weights, bit for bit");
    assert_eq!(replayed.u, recorded.u);
    assert_eq!(replayed.answers.len(), recorded.answers.len());
    assert!(
        replayed.records.iter().all(|r| r.train_error.is_none()),
        "the replay user has no hidden truth"
    );
    assert!(files_of_runs_of(pid).is_empty());
}

/// A lazy user of `run` started by hand, and a client connected to it.
fn start_lazy_user(py: &Path, run: &RunId, weights: &Path) -> (ChildProcess, Client) {
    let mut cmd = Command::new(py);
    cmd.arg(root().join("python/examples/lazy_user.py"))
        .arg("--weights")
        .arg(weights)
        .args([
            "--run-id",
            run.as_str(),
            "--map",
            "campus",
            "--downsample",
            "1",
            "--seed",
            "1",
        ])
        .arg("--lattice")
        .arg(lfc_tests::campus_lattice_file(
            weights.parent().expect("the weights' folder"),
        ));
    let mut child = ChildProcess::spawn_command("lazy_user", cmd, true).expect("spawn");
    let client = {
        let mut alive = child.liveness();
        Client::connect_with(run, lfc_shared::USER, Duration::from_secs(30), &mut alive)
            .expect("connect")
    };
    (child, client)
}

#[test]
fn python_user_answers_bad_requests_with_errors_and_keeps_serving() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("bad");
    let weights = weights_file(&dir, 1);
    let run = RunId::fresh();
    let prepared = prepare_service(&run, lfc_shared::USER).expect("prepare");
    let (mut child, mut client) = start_lazy_user(&py, &run, &weights);
    let t = Duration::from_secs(10);
    let hello = client.hello(t).expect("hello");
    assert!(hello.contains("lazy_user"), "{hello}");

    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let start = ((30 * 64 + 10) * 4) as VertexId;
    let goal = ((30 * 64 + 30) * 4) as VertexId;
    let mut planner = Planner::new(lattice.clone());
    let path = planner
        .plan(&vec![1.0; n], &vec![1.0; m], start, goal)
        .expect("path")
        .vertices;
    let mut call = |kind: RequestKind,
                    k: f64,
                    task: [u32; 2],
                    path: &[u32],
                    w: Vec<f64>,
                    u: Vec<f64>|
     -> Result<(u32, Vec<u32>), (u32, String)> {
        let layout = correct::request_layout(path.len(), w.len(), u.len());
        let r = client.call(
            kind,
            [k, 0.0, 0.0, 0.0],
            &layout,
            |out| {
                out.u32_mut(correct::TASK).copy_from_slice(&task);
                out.u32_mut(correct::PATH).copy_from_slice(path);
                out.f64_mut(correct::W).copy_from_slice(&w);
                out.f64_mut(correct::U).copy_from_slice(&u);
            },
            t,
            &mut || Ok(()),
        );
        match r {
            Ok(resp) => {
                let q = resp
                    .payload()
                    .u32(correct::CORRECTION)
                    .map(<[u32]>::to_vec)
                    .unwrap_or_default();
                Ok((resp.flags(), q))
            }
            Err(RpcError::Remote { code, message, .. }) => Err((code, message)),
            Err(e) => panic!("transport error: {e}"),
        }
    };
    let ones = || (vec![1.0; n], vec![1.0; m]);
    let (w, u) = ones();
    let e = call(
        RequestKind::Correct,
        1.0,
        [start, goal],
        &path,
        w,
        vec![1.0; m - 1],
    )
    .unwrap_err();
    assert_eq!(e.0, ErrorCode::Malformed, "{e:?}");
    let (w, u1) = ones();
    let e = call(RequestKind::Correct, 1.0, [start, 999_999], &path, w, u1).unwrap_err();
    assert_eq!(e.0, ErrorCode::OutOfRange, "{e:?}");
    assert!(e.1.contains("999999"), "{e:?}");
    let (w, u1) = ones();
    let e = call(RequestKind::Correct, 0.5, [start, goal], &path, w, u1).unwrap_err();
    assert_eq!(e.0, ErrorCode::InvalidValue, "{e:?}");
    let (w, u1) = ones();
    let e = call(RequestKind::Correct, 1.0, [start, goal], &path[1..], w, u1).unwrap_err();
    assert_eq!(e.0, ErrorCode::InvalidValue, "{e:?}");
    let (w, u1) = ones();
    let e = call(RequestKind::Plan, 0.0, [start, goal], &path, w, u1).unwrap_err();
    assert_eq!(e.0, ErrorCode::UnknownKind, "{e:?}");
    // and it still serves: the prior path is at least 10 % worse than the hidden optimum here,
    // or it is accepted; either way the answer holds Assumption 1.
    let (w, _) = ones();
    let (flags, q) = call(RequestKind::Correct, 1.0, [start, goal], &path, w, u).expect("answer");
    let hidden = HiddenPreferences::from_grid_file(
        &weights,
        &map,
        MotionPreferences::default().weights(lattice.primitives()),
    )
    .expect("weights");
    let cost = |p: &[VertexId]| hidden.cost(&lattice.path_features(p).expect("lattice path"));
    if flags == correct::CORRECTED {
        assert!(cost(&q) < cost(&path));
    } else {
        assert_eq!(flags, correct::ACCEPT);
    }
    let _ = client.shutdown(Duration::from_secs(3), &mut || Ok(()));
    child
        .wait_exit(Duration::from_secs(5))
        .expect("exit code 0 after SHUTDOWN");
    drop(client);
    drop(prepared);
    assert_released(&run);
}

#[test]
fn python_user_stops_cleanly_on_sigterm() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("term");
    let weights = weights_file(&dir, 1);
    let run = RunId::fresh();
    let prepared = prepare_service(&run, lfc_shared::USER).expect("prepare");
    let (mut child, mut client) = start_lazy_user(&py, &run, &weights);
    client.hello(Duration::from_secs(10)).expect("hello");
    // SAFETY: kill(2) with a pid of our own child and a valid signal.
    let rc = unsafe { libc::kill(child.pid() as i32, libc::SIGTERM) };
    assert_eq!(rc, 0);
    let t = Instant::now();
    child
        .wait_exit(Duration::from_secs(3))
        .expect("exit code 0 after SIGTERM");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    drop(client);
    drop(prepared);
    assert_released(&run);
}

#[test]
fn the_documented_minimal_user_runs_a_trial_and_holds_assumption_1() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("minimal");
    let cmd = format!(
        "{} {}",
        py.display(),
        root().join("python/examples/minimal_user.py").display()
    );
    let (state, pid) = run_with_user(&dir, 2, 6, &cmd);
    assert!(state.finished());
    assert!(state.records.iter().all(|r| r.train_error.is_none()));
    // Its own weights, as the example states them: w = 1, u = S 1, left 4, right 1.5.
    let (_, lattice) = lfc_tests::campus();
    let u = [1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5];
    let cost = |p: &[VertexId]| {
        lattice
            .path_features(p)
            .expect("a lattice path")
            .cost(&vec![1.0; lattice.cells()], &u)
    };
    let corrections: Vec<_> = state
        .answers
        .iter()
        .filter(|a| a.answer == AnswerKind::Correct)
        .collect();
    assert!(!corrections.is_empty());
    for a in corrections {
        assert!(cost(&a.path) < cost(&a.presented), "{a:?}");
    }
    assert!(files_of_runs_of(pid).is_empty());
}

#[test]
fn a_python_user_behind_a_wrapper_that_forks_still_serves() {
    // `sh -c '…; exit $?'` forks the interpreter: its parent is the shell, not the
    // orchestrator, as with launchers such as `conda run`.
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = temp("wrapped");
    let cmd = format!(
        "sh -c '{} {} \"$@\"; exit $?' sh",
        py.display(),
        root().join("python/examples/minimal_user.py").display()
    );
    let (state, pid) = run_with_user(&dir, 4, 3, &cmd);
    assert!(state.finished());
    assert_eq!(state.answers.len(), 3);
    assert!(files_of_runs_of(pid).is_empty());
}
