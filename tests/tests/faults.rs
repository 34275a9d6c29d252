//! Faults and bad input over the real processes: clear errors with the right exit codes, and
//! nothing lost.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lfc_shared::testkit::process_gone;
use lfc_tests::orchestrator;
use orchestrator::find_binary;

fn temp(name: &str) -> PathBuf {
    lfc_tests::fresh_dir("faults", name)
}

/// Run to completion; (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let out = orchestrator().arg("--quiet").args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The orchestrator's own error is the last line of `err`, and nothing alarming precedes it (no
/// warning of any kind, none of iceoryx2's "static storage … corrupted system"); returns it.
fn assert_error_is_last_and_alone(err: &str) -> &str {
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    let last = lines.last().copied().unwrap_or_default();
    assert!(
        last.starts_with("error: "),
        "the error is the last line:\n{err}"
    );
    for line in &lines[..lines.len() - 1] {
        let l = line.to_lowercase();
        assert!(
            !l.contains("warn") && !l.contains("corrupt") && !l.contains("static storage"),
            "an alarming line precedes the error: {line}\n{err}"
        );
    }
    last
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
    let nowhere = dir.join("no/such/dir/x");
    assert_input_error(
        &["preferences", "--out", nowhere.to_str().unwrap()],
        "--out",
    );
    assert_input_error(
        &["preferences", "--constraints", "61", "--out", o],
        "--constraints",
    );
    assert_input_error(&["map", "--export", nowhere.to_str().unwrap()], "--export");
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

/// Whether two texts are the same but for numbers that differ by at most `tol` relative.
fn same_numbers(a: &str, b: &str, tol: f64) -> bool {
    let split = |s: &str| -> Vec<String> {
        s.split(|c: char| c == ',' || c == ':' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect()
    };
    let (ta, tb) = (split(a), split(b));
    ta.len() == tb.len()
        && ta
            .iter()
            .zip(&tb)
            .all(|(x, y)| match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(u), Ok(v)) => (u - v).abs() <= tol * u.abs().max(v.abs()).max(1.0),
                _ => x == y,
            })
}

/// The resume test writes the weights after every iteration too.
const EVERY: [&str; 2] = ["--save-weights", "every"];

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
    for victim in ["planner", "learner", "user_sim"] {
        let reference = temp(&format!("ref-{victim}"));
        let (code, err) = run(&[
            &["run", "--out", reference.to_str().unwrap()][..],
            &TRIAL[..],
            &EVERY[..],
        ]
        .concat());
        assert_eq!(code, 0, "{err}");
        let dir = temp(&format!("killed-{victim}"));
        // The run pauses once iteration 4 is saved; the kill lands there, every time.
        let mut child = orchestrator()
            .args(["--quiet", "run", "--out", dir.to_str().unwrap()])
            .args(TRIAL)
            .args(EVERY)
            .env(orchestrator::PAUSE_ENV, "4")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let marker = dir.join("paused-run-run-0");
        let waited = Instant::now();
        while !marker.exists() {
            if let Ok(Some(st)) = child.try_wait() {
                panic!("{victim}: the orchestrator exited before the pause point: {st}");
            }
            assert!(waited.elapsed() < Duration::from_secs(60), "never paused");
            std::thread::sleep(Duration::from_millis(2));
        }
        let kids = children_of(child.id());
        let Some(&(pid, _)) = kids.iter().find(|(_, name)| name == victim) else {
            let _ = child.kill();
            panic!("no {victim} among {kids:?}");
        };
        // SAFETY: a signal to a process we started (a grandchild).
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        std::fs::remove_file(&marker).unwrap();
        let t = Instant::now();
        let out = child.wait_with_output().unwrap();
        let took = t.elapsed();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{victim}: {err}");
        assert!(
            took < Duration::from_secs(5),
            "{victim}: stopped after {took:?}"
        );
        assert!(
            assert_error_is_last_and_alone(&err).contains(victim) && err.contains("SIGKILL"),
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
        let answers =
            |d: &Path| std::fs::read_to_string(d.join("answers/run-run-0.jsonl")).unwrap();
        assert_eq!(
            answers(&dir),
            answers(&reference),
            "resumed after killing {victim}: the same answers, each once"
        );
        // the resumed run keeps --save-weights every (from its saved configuration) and writes
        // the uninterrupted run's weight files: the same files, the same numbers to 1e-12 (the
        // resumed learner replays its saved corrections in order, which gives the very bits;
        // tests/tests/resume_exact.rs checks that exactly)
        let weights = |d: &Path| -> Vec<(String, String)> {
            let w = d.join("weights/run-run-0");
            let mut files: Vec<(String, String)> = ["", "iterations"]
                .iter()
                .flat_map(|sub| std::fs::read_dir(w.join(sub)).unwrap())
                .map(|e| e.unwrap().path())
                .filter(|p| p.is_file())
                .map(|p| {
                    let name = p.strip_prefix(&w).unwrap().display().to_string();
                    (name, std::fs::read_to_string(&p).unwrap())
                })
                .collect();
            files.sort();
            files
        };
        let resumed = weights(&dir);
        assert_eq!(
            resumed
                .iter()
                .filter(|(n, _)| n.starts_with("iterations/"))
                .count(),
            2 * 13,
            "a .csv and a .json for each k = 0..12"
        );
        let uninterrupted = weights(&reference);
        let names = |f: &[(String, String)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        assert_eq!(
            names(&resumed),
            names(&uninterrupted),
            "resumed after killing {victim}"
        );
        for ((name, a), (_, b)) in resumed.iter().zip(&uninterrupted) {
            assert!(
                same_numbers(a, b, 1e-12),
                "resumed after killing {victim}: {name} differs"
            );
        }
    }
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
    while kids.iter().any(|(p, _)| !process_gone(*p)) {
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

fn bad_user(mode: &str, pid_file: Option<&Path>) -> String {
    let exe = env!("CARGO_BIN_EXE_misbehaving_user");
    match pid_file {
        Some(f) => format!("{exe} --mode {mode} --pid-file {}", f.display()),
        None => format!("{exe} --mode {mode}"),
    }
}

fn events(dir: &Path) -> Vec<(String, String)> {
    let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap_or_default();
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.splitn(16, ',').collect();
            (f[5].to_string(), f.get(15).unwrap_or(&"").to_string())
        })
        .collect()
}

#[test]
fn a_hung_user_times_out_with_exit_3_and_is_killed() {
    let dir = temp("hang");
    let pid_file = dir.join("user.pid");
    let t = Instant::now();
    let (code, err) = run(&[
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--iterations",
        "3",
        "--train",
        "2",
        "--test",
        "2",
        "--timeout",
        "1",
        "--user-cmd",
        &bad_user("hang", Some(&pid_file)),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        t.elapsed() < Duration::from_secs(15),
        "took {:?}",
        t.elapsed()
    );
    assert!(
        assert_error_is_last_and_alone(&err).contains("did not answer in time"),
        "{err}"
    );
    let pid: u32 = std::fs::read_to_string(&pid_file)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(process_gone(pid), "the hung user {pid} is still running");
    // the prior's evaluation is saved: nothing done before the hang is lost
    assert!(dir.join("state/run-run-0.bin").exists());
}

#[test]
fn misbehaving_corrections_are_rejected_recorded_and_the_run_goes_on() {
    let cases = [
        ("out-of-range", "out of range"),
        ("no-edge", "no lattice edge joins"),
        ("wrong-start", "starts at vertex"),
        ("empty", "correction is empty"),
        ("no-section", "correction is empty"),
        ("costlier", "not better than the presented path"),
        ("bad-version", "protocol version 99"),
    ];
    for (mode, needle) in cases {
        let dir = temp(&format!("bad-{mode}"));
        let (code, err) = run(&[
            "run",
            "--out",
            dir.to_str().unwrap(),
            "--iterations",
            "3",
            "--train",
            "3",
            "--test",
            "2",
            "--max-rejections",
            "10",
            "--user-cmd",
            &bad_user(mode, None),
        ]);
        assert_eq!(code, 0, "{mode}: {err}");
        let ev = events(&dir);
        assert_eq!(ev.len(), 4, "{mode}: {ev:?}");
        let rejected: Vec<_> = ev.iter().filter(|(e, _)| e == "rejected").collect();
        assert!(!rejected.is_empty(), "{mode}: nothing rejected: {ev:?}");
        assert!(
            rejected.iter().all(|(_, d)| d.contains(needle)),
            "{mode}: {rejected:?} should say {needle:?}"
        );
    }
    // too many in a row: a clear stop
    let dir = temp("bad-stop");
    let (code, err) = run(&[
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--iterations",
        "6",
        "--train",
        "3",
        "--test",
        "2",
        "--max-rejections",
        "2",
        "--user-cmd",
        &bad_user("no-edge", None),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("--max-rejections 2") && err.contains("no lattice edge"),
        "{err}"
    );
}

#[test]
fn a_correction_no_weights_can_explain_keeps_the_weights_and_the_run_goes_on() {
    let dir = temp("inconsistent");
    let (code, err) = run(&[
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--iterations",
        "4",
        "--train",
        "2",
        "--test",
        "1",
        "--max-rejections",
        "10",
        "--user-cmd",
        &bad_user("inconsistent", None),
    ]);
    assert_eq!(code, 0, "{err}");
    let ev = events(&dir);
    let infeasible: Vec<_> = ev.iter().filter(|(e, _)| e == "infeasible").collect();
    assert!(!infeasible.is_empty(), "no infeasible update: {ev:?}");
    assert!(
        infeasible
            .iter()
            .all(|(_, d)| d.contains("weights kept") && d.contains("INFEASIBLE")),
        "{infeasible:?}"
    );
    // the weights never moved: every update was infeasible, so the state holds the prior
    let state = orchestrator::load_state_file(&dir.join("state/run-run-0.bin")).unwrap();
    assert!(state.pairs.is_empty());
    assert!(state.w.iter().all(|&x| x == 1.0) && state.u.iter().all(|&x| x == 1.0));
    // no hidden truth: no errors are reported
    let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    assert!(
        csv.lines().skip(1).all(|l| l.split(',').nth(6) == Some("")),
        "{csv}"
    );
}

#[test]
fn a_crashed_user_is_named_by_its_command_and_its_error_is_the_last_line() {
    let dir = temp("segv");
    let out = orchestrator()
        .args(["run", "--out", dir.to_str().unwrap()])
        .args(["--iterations", "3", "--train", "2", "--test", "2"])
        .args(["--user-cmd", &bad_user("segfault", None)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    let last = assert_error_is_last_and_alone(&err);
    assert!(
        last.contains("user process `misbehaving_user --mode segfault`")
            && last.contains("signal 11 (SIGSEGV)"),
        "names the command line and the signal: {last}"
    );
    assert!(
        dir.join("state/run-run-0.bin").exists(),
        "the state is kept"
    );
}

/// Runs the orchestrator with `args` in a private mount namespace whose `/dev/shm` is a new
/// tmpfs of `size` (`unshare`, as root): (exit code, stderr). `None` where the namespace cannot
/// be made (a failure under `CI=true`).
fn in_small_shm(size: &str, args: &[&str]) -> Option<(i32, String)> {
    let script = format!("mount -t tmpfs -o size={size} tmpfs /dev/shm && exec \"$@\"");
    let out = Command::new("unshare")
        .args([
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            &script,
            "sh",
        ])
        .arg(find_binary("orchestrator").expect("orchestrator binary"))
        .arg("--quiet")
        .args(args)
        .output();
    let err = out
        .as_ref()
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default();
    match out {
        Ok(o) if !err.starts_with("unshare:") && !err.starts_with("mount:") => {
            Some((o.status.code().unwrap_or(-1), err))
        }
        other => {
            lfc_tests::needs::skip(&format!(
                "cannot make a private /dev/shm with `unshare` (needs root): {other:?} {err}"
            ));
            None
        }
    }
}

#[test]
fn a_full_dev_shm_is_named_with_its_free_space_and_the_state_is_kept() {
    // Too small from the start: refused before any child starts.
    let dir = temp("shm-small");
    let d = dir.to_str().unwrap();
    let Some((code, err)) = in_small_shm("200k", &["run", "--out", d, "--iterations", "2"]) else {
        return;
    };
    assert_eq!(code, 3, "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line:\n{err}");
    assert!(
        lines[0].contains("shared memory is full (0.2 MiB free in /dev/shm)"),
        "{err}"
    );

    // Full in the middle of a run: the child that hits it dies of SIGBUS, and the error says why.
    let dir = temp("shm-full");
    let d = dir.to_str().unwrap();
    let user = bad_user("fill-shm", None);
    let Some((code, err)) = in_small_shm(
        "2m",
        &[
            "run",
            "--out",
            d,
            "--iterations",
            "3",
            "--train",
            "2",
            "--test",
            "2",
            "--user-cmd",
            &user,
        ],
    ) else {
        return;
    };
    assert_eq!(code, 3, "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("misbehaving_user --mode fill-shm")
            && last.contains("signal 7 (SIGBUS)")
            && last.contains("shared memory is full (0.0 MiB free in /dev/shm)"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let state = orchestrator::load_state_file(&dir.join("state/run-run-0.bin"))
        .expect("the state of the prior's iteration is kept");
    assert_eq!(state.records.len(), 1);
}
