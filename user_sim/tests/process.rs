//! The `user_sim` process and the via-point example user over the REAL transport (iceoryx2
//! shared memory between processes): answers against Assumption 1 and against an in-process
//! [`Session`] with the same arguments, scores, malformed requests, exit paths, clean-up, and
//! that the hidden weights never travel.

mod common;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{campus, presented_paths};
use lfc_shared::messages::{correct, score};
use lfc_shared::ChildProcess;
use lfc_shared::{cleanup_run, run_files, wait_ready, ErrorCode, Layout, RequestKind, RunId};
use lfc_shared::{Client, RpcError};
use planner::{CostMap, Lattice, Planner, Task, VertexId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use user_sim::{Answer, ConstraintLibrary, HiddenPreferences, MotionPreferences};
use user_sim::{Session, Source, UserKind as Kind, LIBRARY_SEED};

const T: Duration = Duration::from_secs(30);
const BIN: &str = env!("CARGO_BIN_EXE_user_sim");
const CONSTRAINTS: usize = 25;

/// Removes the run's files when dropped, also when a test panics.
struct RunGuard(RunId);

impl Drop for RunGuard {
    fn drop(&mut self) {
        let _ = cleanup_run(&self.0);
    }
}

fn fresh_run() -> (RunId, RunGuard) {
    let run = RunId::fresh();
    (run.clone(), RunGuard(run))
}

fn assert_clean(run: &RunId) {
    cleanup_run(run).expect("cleanup_run");
    let left = run_files(run);
    assert!(left.is_empty(), "files of run {run} left: {left:#?}");
}

/// The hidden preferences a user with `seed` holds (the way `user_sim` and the via-point user
/// build them), for checking answers in the test.
fn hidden(map: &CostMap, lattice: &Lattice, seed: u64) -> HiddenPreferences {
    let library = ConstraintLibrary::generate(map, LIBRARY_SEED, 60).expect("library");
    let u = MotionPreferences::default().weights(lattice.primitives());
    HiddenPreferences::from_library(map, &library, CONSTRAINTS, seed, u).expect("hidden")
}

/// The arguments the orchestrator appends to every user command.
fn appended(run: &RunId, seed: u64) -> Vec<String> {
    [
        "--run-id",
        run.as_str(),
        "--map",
        "campus",
        "--downsample",
        "1",
        "--seed",
        &seed.to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// What came back over the wire, copied out of shared memory.
#[derive(Debug)]
struct Wire {
    flags: u32,
    scalars: [f64; 4],
    sections: [lfc_shared::Section; lfc_shared::MAX_SECTIONS],
    message_len: u32,
    words: Vec<u64>,
}

#[allow(clippy::too_many_arguments)]
fn call_correct(
    client: &mut Client,
    child: &mut ChildProcess,
    iteration: f64,
    task: (u32, u32),
    path: &[u32],
    w: &[f64],
    u: &[f64],
) -> Result<Wire, RpcError> {
    let layout = correct::request_layout(path.len(), w.len(), u.len());
    let r = client.call(
        RequestKind::Correct,
        [iteration, 0.0, 0.0, 0.0],
        &layout,
        |out| {
            out.u32_mut(correct::TASK)
                .copy_from_slice(&[task.0, task.1]);
            out.u32_mut(correct::PATH).copy_from_slice(path);
            out.f64_mut(correct::W).copy_from_slice(w);
            out.f64_mut(correct::U).copy_from_slice(u);
        },
        T,
        &mut child.liveness(),
    )?;
    Ok(Wire {
        flags: r.flags(),
        scalars: r.scalars(),
        sections: r.header().sections,
        message_len: r.header().message_len,
        words: r.payload().words().to_vec(),
    })
}

fn call_score(
    client: &mut Client,
    child: &mut ChildProcess,
    tasks: &[(u32, u32)],
    paths: &[Vec<u32>],
) -> Result<Wire, RpcError> {
    let layout = score::request_layout(paths);
    let r = client.call(
        RequestKind::Score,
        [0.0; 4],
        &layout,
        |out| score::write_request(out, tasks, paths),
        T,
        &mut child.liveness(),
    )?;
    Ok(Wire {
        flags: r.flags(),
        scalars: r.scalars(),
        sections: r.header().sections,
        message_len: r.header().message_len,
        words: r.payload().words().to_vec(),
    })
}

impl Wire {
    fn reader(&self) -> lfc_shared::PayloadReader<'_> {
        lfc_shared::PayloadReader::new(&self.words, &self.sections).expect("valid sections")
    }

    /// The answer of a CORRECT response.
    fn answer(&self) -> Answer {
        match self.flags {
            correct::ACCEPT => {
                assert!(self.words.is_empty(), "an accept carries no payload");
                Answer::Accept
            }
            correct::CORRECTED => Answer::Correction(
                self.reader()
                    .u32(correct::CORRECTION)
                    .expect("correction slot")
                    .to_vec(),
            ),
            other => panic!("CORRECT response flags {other}"),
        }
    }

    /// The relative errors of a SCORE response.
    fn errors(&self) -> Vec<f64> {
        self.reader()
            .f64(score::ERRORS)
            .expect("errors slot")
            .to_vec()
    }
}

/// Leak check (d). No response may carry the hidden weights, and by construction none can: the
/// user's responses hold only (i) the vertex ids of one corrected path (u32, slot 0 of CORRECT),
/// (ii) one relative error per task (f64, slot 0 of SCORE), (iii) flags and four informational
/// scalars (time spent, fallbacks). Neither has room for a weight vector of one entry per cell
/// or per primitive, and no other slot is used. The planning weights the orchestrator sends to
/// the user go only *to* it. Here every word and scalar received is checked against the
/// distinctive hidden cell weights (those of the drawn areas, not the default 1.0 and not the
/// published motion preferences), and the response's shape is checked to be exactly the one
/// documented.
fn assert_no_leak(
    wire: &Wire,
    secret: &HashSet<u64>,
    kind: RequestKind,
    tasks: usize,
    cells: usize,
) {
    for (slot, s) in wire.sections.iter().enumerate() {
        if slot != 0 {
            assert_eq!(
                (s.offset, s.len),
                (0, 0),
                "response slot {slot} is used: only slot 0 is documented"
            );
        }
    }
    assert_eq!(wire.message_len, 0, "a successful answer carries no text");
    let s0 = wire.sections[0];
    match kind {
        RequestKind::Correct => {
            // u32 vertex ids only: exactly ceil(len / 2) words.
            assert_eq!(wire.words.len(), (s0.len as usize).div_ceil(2));
            assert!(wire.words.len() < cells, "a correction cannot hold w*");
        }
        RequestKind::Score => {
            assert_eq!(s0.len as usize, tasks, "one error per task");
            assert_eq!(wire.words.len(), tasks);
        }
        _ => unreachable!(),
    }
    for (i, w) in wire.words.iter().enumerate() {
        assert!(
            !secret.contains(w),
            "payload word {i} equals a hidden weight"
        );
    }
    for (i, s) in wire.scalars.iter().enumerate() {
        assert!(
            !secret.contains(&s.to_bits()),
            "scalar {i} equals a hidden weight"
        );
    }
}

/// The bit patterns of the distinctive hidden cell weights.
fn secret_bits(hidden: &HiddenPreferences) -> HashSet<u64> {
    hidden
        .w()
        .iter()
        .filter(|&&x| x != 1.0)
        .map(|x| x.to_bits())
        .collect()
}

fn assumption_1(
    who: &str,
    lattice: &Lattice,
    hidden: &HiddenPreferences,
    task: Task,
    presented: &[VertexId],
    answer: &Answer,
) -> bool {
    let mut planner = Planner::new(lattice.clone());
    let c_p = hidden.cost(&lattice.path_features(presented).expect("presented path"));
    let best = planner
        .plan(hidden.w(), hidden.u(), task.start, task.goal)
        .expect("optimum");
    let c_star = hidden.cost(&best.features);
    common::check_assumption_1(who, lattice, hidden, task, c_p, c_star, answer)
}

fn spawn(program: &Path, name: &str, args: &[String]) -> ChildProcess {
    ChildProcess::spawn(name, program, args).unwrap_or_else(|e| panic!("spawn {name}: {e}"))
}

fn connect(run: &RunId, child: &mut ChildProcess) -> Client {
    wait_ready(run, lfc_shared::USER, T, &mut child.liveness()).expect("user service ready");
    Client::connect_with(run, lfc_shared::USER, T, &mut child.liveness()).expect("connect")
}

/// Starts `program` as `name` with `args` in `run`, checks that its HELLO text starts with
/// `hello` (when given), runs `check` with a connected client, sends SHUTDOWN, and asserts
/// exit code 0 and that no file of the run is left.
fn serve_checked(
    program: &Path,
    name: &str,
    args: &[String],
    run: &RunId,
    hello: Option<&str>,
    check: impl FnOnce(&mut Client, &mut ChildProcess),
) {
    let mut child = spawn(program, name, args);
    {
        let mut client = connect(run, &mut child);
        if let Some(prefix) = hello {
            let info = client.hello(T).expect("hello");
            assert!(info.starts_with(prefix), "{info}");
        }
        check(&mut client, &mut child);
        client.shutdown(T, &mut child.liveness()).expect("shutdown");
    }
    child
        .wait_exit(Duration::from_secs(10))
        .expect("exit code 0 after SHUTDOWN");
    assert_clean(run);
}

/// Runs the common checks against a user process of `kind` with `seed`: 20 corrections checked
/// against Assumption 1 (and, for `user_sim`, against the in-process session), the SCORE of all
/// presented paths against the in-process scores, and the leak check.
fn exercise(
    client: &mut Client,
    child: &mut ChildProcess,
    who: &str,
    kind: Kind,
    seed: u64,
    compare_answers: bool,
) {
    let (map, lattice) = campus();
    let hidden = hidden(&map, &lattice, seed);
    let session = Session::new(
        &map,
        &lattice,
        kind,
        Source::Library { count: CONSTRAINTS },
        seed,
    )
    .expect("session");
    exercise_with(client, child, who, session, &hidden, seed, compare_answers);
}

/// [`exercise`] for given hidden preferences and an in-process session holding the same.
fn exercise_with(
    client: &mut Client,
    child: &mut ChildProcess,
    who: &str,
    mut session: Session,
    hidden: &HiddenPreferences,
    seed: u64,
    compare_answers: bool,
) {
    let (_, lattice) = campus();
    let secret = secret_bits(hidden);
    assert!(secret.len() > 10, "the hidden weights are distinctive");
    let presented = presented_paths(&lattice, 20, seed ^ 0xABCD);
    let mut corrections = 0;
    for (k, p) in presented.iter().enumerate() {
        let iteration = (k + 1) as u64;
        let wire = call_correct(
            client,
            child,
            iteration as f64,
            (p.task.start, p.task.goal),
            &p.path,
            &p.w,
            &p.u,
        )
        .unwrap_or_else(|e| panic!("{who}: CORRECT {k}: {e}"));
        assert_no_leak(&wire, &secret, RequestKind::Correct, 0, lattice.cells());
        let answer = wire.answer();
        if assumption_1(who, &lattice, hidden, p.task, &p.path, &answer) {
            corrections += 1;
        }
        if compare_answers {
            let local = session
                .correct(iteration, p.task, &p.path, &p.w, &p.u)
                .expect("in-process answer");
            assert_eq!(
                answer, local,
                "{who}: answer {k} differs from the in-process one"
            );
        }
    }
    assert!(
        corrections >= 10,
        "{who}: only {corrections} of 20 random-weight paths were corrected"
    );
    // SCORE of all presented paths equals the in-process scores, bit for bit.
    let tasks: Vec<(u32, u32)> = presented
        .iter()
        .map(|p| (p.task.start, p.task.goal))
        .collect();
    let paths: Vec<Vec<u32>> = presented.iter().map(|p| p.path.clone()).collect();
    let wire =
        call_score(client, child, &tasks, &paths).unwrap_or_else(|e| panic!("{who}: SCORE: {e}"));
    assert_no_leak(
        &wire,
        &secret,
        RequestKind::Score,
        tasks.len(),
        lattice.cells(),
    );
    let local = session
        .score(
            &presented.iter().map(|p| p.task).collect::<Vec<_>>(),
            &paths,
        )
        .expect("in-process scores");
    let remote = wire.errors();
    assert_eq!(remote.len(), local.len());
    for (i, (a, b)) in remote.iter().zip(&local).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "{who}: score {i}: {a} vs {b}");
    }
    assert!(remote.iter().all(|&e| e >= 0.0 && e.is_finite()));
}

fn expect_remote(result: Result<Wire, RpcError>, code: ErrorCode, needle: &str, what: &str) {
    match result {
        Err(RpcError::Remote {
            code: got, message, ..
        }) => {
            assert_eq!(
                got,
                code.code(),
                "{what}: expected {code}, got {} ({message})",
                ErrorCode::name_of(got)
            );
            assert!(
                message.contains(needle),
                "{what}: the message {message:?} does not name {needle:?}"
            );
        }
        Err(e) => panic!("{what}: expected an error response, got {e}"),
        Ok(w) => panic!("{what}: expected an error response, got {w:?}"),
    }
}

#[test]
fn user_sim_answers_over_the_real_transport_and_exits_cleanly() {
    let (run, _guard) = fresh_run();
    let seed = 11;
    serve_checked(
        Path::new(BIN),
        "user_sim",
        &appended(&run, seed),
        &run,
        Some("user_sim optimal "),
        |client, child| exercise(client, child, "user_sim", Kind::Optimal, seed, true),
    );
}

#[test]
fn uniform_user_process_matches_the_in_process_session() {
    let (run, _guard) = fresh_run();
    let seed = 5;
    let mut args = appended(&run, seed);
    args.extend(["--kind".into(), "uniform".into()]);
    serve_checked(
        Path::new(BIN),
        "user_sim",
        &args,
        &run,
        Some("user_sim uniform "),
        |client, child| exercise(client, child, "uniform user_sim", Kind::Uniform, seed, true),
    );
}

#[test]
fn malformed_requests_get_errors_and_the_server_keeps_serving() {
    let (run, _guard) = fresh_run();
    let seed = 3;
    let (_, lattice) = campus();
    let n = lattice.num_vertices() as u32;
    let p = presented_paths(&lattice, 2, 99);
    let (a, b) = (&p[0], &p[1]);
    let task = (a.task.start, a.task.goal);
    let args = appended(&run, seed);
    serve_checked(Path::new(BIN), "user_sim", &args, &run, None, |c, ch| {
        let short_w = &a.w[..a.w.len() - 1];
        expect_remote(
            call_correct(c, ch, 1.0, task, &a.path, short_w, &a.u),
            ErrorCode::Malformed,
            "w (slot 2",
            "w one short",
        );
        expect_remote(
            call_correct(c, ch, 1.0, task, &a.path, &a.w, &a.u[..3]),
            ErrorCode::Malformed,
            "u (slot 3",
            "u too short",
        );
        let mut bad_path = a.path.clone();
        bad_path[1] = n + 7;
        expect_remote(
            call_correct(c, ch, 1.0, task, &bad_path, &a.w, &a.u),
            ErrorCode::OutOfRange,
            &format!("vertex {}", n + 7),
            "path vertex out of range",
        );
        expect_remote(
            call_correct(c, ch, 1.0, (n, task.1), &a.path, &a.w, &a.u),
            ErrorCode::OutOfRange,
            "task start",
            "task start out of range",
        );
        expect_remote(
            call_correct(c, ch, 1.0, task, &b.path, &a.w, &a.u),
            ErrorCode::InvalidValue,
            "expected it to start at",
            "path of another task",
        );
        expect_remote(
            call_correct(c, ch, 1.0, task, &[task.0, task.1], &a.w, &a.u),
            ErrorCode::InvalidValue,
            "not a lattice path",
            "not a lattice path",
        );
        let mut nan_w = a.w.clone();
        nan_w[0] = f64::NAN;
        expect_remote(
            call_correct(c, ch, 1.0, task, &a.path, &nan_w, &a.u),
            ErrorCode::InvalidValue,
            "planned with",
            "NaN weight",
        );
        expect_remote(
            call_correct(c, ch, -1.5, task, &a.path, &a.w, &a.u),
            ErrorCode::InvalidValue,
            "iteration",
            "bad iteration",
        );
        // A task section of the wrong length.
        let layout = Layout::new().u32(correct::TASK, 3);
        let r = c.call(
            RequestKind::Correct,
            [1.0, 0.0, 0.0, 0.0],
            &layout,
            |o| o.u32_mut(correct::TASK).fill(0),
            T,
            &mut ch.liveness(),
        );
        match r {
            Err(e) => assert_eq!(e.remote_code(), Some(ErrorCode::Malformed.code()), "{e}"),
            Ok(_) => panic!("a 3-element task was accepted"),
        }
        // SCORE: offsets that do not end at the vertex count, and a vertex out of range.
        let layout = Layout::new()
            .u32(score::TASKS, 2)
            .u32(score::PATH_OFFSETS, 2)
            .u32(score::VERTICES, 2);
        let r = c.call(
            RequestKind::Score,
            [0.0; 4],
            &layout,
            |o| {
                o.u32_mut(score::TASKS).copy_from_slice(&[task.0, task.1]);
                o.u32_mut(score::PATH_OFFSETS).copy_from_slice(&[0, 5]);
                o.u32_mut(score::VERTICES)
                    .copy_from_slice(&[task.0, task.1]);
            },
            T,
            &mut ch.liveness(),
        );
        match r {
            Err(e) => {
                assert_eq!(e.remote_code(), Some(ErrorCode::Malformed.code()), "{e}");
                assert!(e.to_string().contains("offsets"), "{e}");
            }
            Ok(_) => panic!("bad offsets were accepted"),
        }
        let mut bad_path = a.path.clone();
        bad_path[0] = u32::MAX;
        expect_remote(
            call_score(c, ch, &[task], &[bad_path]),
            ErrorCode::OutOfRange,
            "task 0",
            "SCORE vertex out of range",
        );
        // An unknown kind.
        let r = c.call(
            4242u32,
            [0.0; 4],
            &Layout::new(),
            |_| {},
            T,
            &mut ch.liveness(),
        );
        match r {
            Err(e) => assert_eq!(e.remote_code(), Some(ErrorCode::UnknownKind.code()), "{e}"),
            Ok(_) => panic!("kind 4242 was answered"),
        }
        // Still serving: a valid CORRECT and SCORE are answered.
        let wire = call_correct(c, ch, 1.0, task, &a.path, &a.w, &a.u).expect("valid CORRECT");
        let _ = wire.answer();
        let wire = call_score(c, ch, &[task], std::slice::from_ref(&a.path)).expect("valid SCORE");
        assert_eq!(wire.errors().len(), 1);
        assert!(ch.check_alive().is_ok());
    });
}

#[test]
fn hidden_weights_from_a_preferences_file() {
    let (run, _guard) = fresh_run();
    let (map, lattice) = campus();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let w: Vec<f64> = (0..map.cells())
        .map(|_| rng.random_range(0.2..8.0))
        .collect();
    let dir = std::env::temp_dir().join(format!("user_sim-process-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("weights.grid");
    user_sim::write_grid_file(&file, &w, map.width()).expect("write grid");
    let u = MotionPreferences::default().weights(lattice.primitives());
    let hidden = HiddenPreferences::new(w, u).expect("hidden");
    let session =
        Session::new(&map, &lattice, Kind::Optimal, Source::GridFile(&file), 4).expect("session");
    let mut args = appended(&run, 4);
    args.extend(["--preferences".into(), file.display().to_string()]);
    serve_checked(
        Path::new(BIN),
        "user_sim",
        &args,
        &run,
        None,
        |client, child| {
            exercise_with(
                client,
                child,
                "user_sim --preferences",
                session,
                &hidden,
                4,
                true,
            )
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `user_sim` with `args` and returns its exit code and stderr.
fn run_to_end(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run user_sim");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_and_unreadable_inputs_exit_2_with_one_line() {
    let run = RunId::fresh();
    let id = run.as_str();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--run-id", id], "--seed"),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "/nonexistent/x.map",
                "--downsample",
                "1",
                "--seed",
                "1",
            ],
            "/nonexistent/x.map",
        ),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "1",
                "--kind",
                "lazy",
            ],
            "lazy",
        ),
        (
            vec![
                "--run-id",
                "a.b",
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "1",
            ],
            "a.b",
        ),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "campus",
                "--downsample",
                "0",
                "--seed",
                "1",
            ],
            "--downsample",
        ),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "x",
            ],
            "--seed",
        ),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "1",
                "--constraints",
                "61",
            ],
            "61",
        ),
        (
            vec![
                "--run-id",
                id,
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "1",
                "--preferences",
                "/nonexistent/w.grid",
            ],
            "/nonexistent/w.grid",
        ),
        (vec!["--bogus"], "--bogus"),
    ];
    for (args, needle) in cases {
        let (code, stderr) = run_to_end(&args);
        assert_eq!(code, Some(2), "{args:?}: exit code (stderr: {stderr})");
        let text = stderr.trim_end();
        assert_eq!(text.lines().count(), 1, "{args:?}: one line, got {text:?}");
        assert!(text.starts_with("user_sim: "), "{args:?}: {text}");
        assert!(
            text.contains(needle),
            "{args:?}: {text:?} should name {needle:?}"
        );
        assert!(!text.contains("panicked"), "{args:?}: {text}");
    }
    assert_clean(&run);
}

#[test]
fn stops_when_the_parent_is_gone() {
    let (run, _guard) = fresh_run();
    // A shell starts user_sim in the background, prints its pid and exits two seconds later:
    // user_sim's parent is gone and it must notice (LFC_PARENT_PID is not set, so it watches
    // the pid of its parent at start, the shell).
    use std::io::BufRead as _;
    let args = appended(&run, 1).join(" ");
    let mut sh = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{BIN}' {args} >/dev/null 2>&1 </dev/null & echo $!; sleep 2"
        ))
        .env_remove(lfc_shared::PARENT_PID_ENV)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .expect("sh");
    let mut line = String::new();
    std::io::BufReader::new(sh.stdout.take().expect("sh stdout"))
        .read_line(&mut line)
        .expect("pid from sh");
    let pid: u32 = line.trim().parse().expect("pid from sh");
    // It serves while the shell lives…
    wait_ready(&run, lfc_shared::USER, T, &mut || Ok(())).expect("user service ready");
    assert!(
        !lfc_shared::testkit::process_gone(pid),
        "user_sim stopped while its parent lived"
    );
    // …and stops once the shell has exited.
    sh.wait().expect("sh exits");
    let start = Instant::now();
    while !lfc_shared::testkit::process_gone(pid) {
        if start.elapsed() > Duration::from_secs(20) {
            // SAFETY: kill(2) of the user_sim this test started (its pid came from the shell).
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
            panic!("user_sim {pid} still ran 20 s after its parent exited");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_clean(&run);
}

#[test]
fn sigterm_stops_it_cleanly() {
    let (run, _guard) = fresh_run();
    let mut child = spawn(Path::new(BIN), "user_sim", &appended(&run, 2));
    {
        let mut client = connect(&run, &mut child);
        client.hello(T).expect("hello");
    }
    child.signal(libc::SIGTERM).expect("SIGTERM");
    child
        .wait_exit(Duration::from_secs(10))
        .expect("exit code 0 after SIGTERM");
    assert_clean(&run);
}

/// `target/release/examples/via_point_user` next to this test's executable, or `None` (with a
/// message) when it was not built; under `CI=true` a missing example fails.
fn via_point_example() -> Option<PathBuf> {
    common::needs::example(
        "via_point_user",
        "cargo build --release -p user_sim --examples",
    )
}

#[test]
fn via_point_example_user_answers_over_the_real_transport() {
    let Some(program) = via_point_example() else {
        return;
    };
    let (run, _guard) = fresh_run();
    let seed = 21;
    let mut args = appended(&run, seed);
    args.extend(["--constraints".into(), CONSTRAINTS.to_string()]);
    // Its answers differ from user_sim's, but must satisfy Assumption 1, and its scores equal
    // user_sim's for the same seed (same hidden weights).
    serve_checked(
        &program,
        "via_point_user",
        &args,
        &run,
        Some("via_point_user"),
        |client, child| exercise(client, child, "via_point_user", Kind::Optimal, seed, false),
    );
}
