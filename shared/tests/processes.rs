//! Child processes over the real transport: spawning, readiness, calls, a child killed
//! mid-call, servers whose parent dies, and a server whose client dies.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{always_alive, assert_clean};
use lfc_shared::testkit::{EchoHandler, ECHO, SLEEP};
use lfc_shared::Layout;
use lfc_shared::{cleanup_dead_nodes, ChildProcess, SuperviseError};
use lfc_shared::{wait_ready, RunId};
use lfc_shared::{Client, RpcError, Server, StopReason};

const T: Duration = Duration::from_secs(10);
const BIN: &str = env!("CARGO_BIN_EXE_lfc-echo-server");

fn spawn_echo(run: &RunId, extra: &[&str]) -> ChildProcess {
    let mut args = vec!["--run".to_string(), run.to_string()];
    args.extend(extra.iter().map(|s| s.to_string()));
    ChildProcess::spawn("echo", Path::new(BIN), &args).expect("spawn")
}

fn wait_gone(pid: u32, within: Duration) -> Option<Duration> {
    let start = Instant::now();
    while start.elapsed() < within {
        if lfc_shared::testkit::process_gone(pid) {
            return Some(start.elapsed());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

fn hello_pid(client: &mut Client) -> u32 {
    let r = client
        .call(
            lfc_shared::RequestKind::Hello,
            [0.0; 4],
            &Layout::new(),
            |_| {},
            T,
            &mut always_alive,
        )
        .unwrap();
    r.scalars()[1] as u32
}

#[test]
fn child_server_round_trip_and_clean_shutdown() {
    let (run, _guard) = common::fresh_run();
    let mut child = spawn_echo(&run, &[]);
    wait_ready(&run, "echo", T, &mut child.liveness()).expect("ready");
    {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        assert_eq!(hello_pid(&mut client), child.pid());
        let n = 100_000;
        let f: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let u: Vec<u32> = (0..n as u32).collect();
        let r = client
            .call(
                ECHO,
                [1.0, 2.0, 3.0, 4.0],
                &Layout::new().f64(0, n).u32(1, n),
                |w| {
                    w.f64_mut(0).copy_from_slice(&f);
                    w.u32_mut(1).copy_from_slice(&u);
                },
                T,
                &mut child.liveness(),
            )
            .unwrap();
        assert_eq!(r.payload().f64(0).unwrap(), &f[..]);
        assert_eq!(r.payload().u32(1).unwrap(), &u[..]);
        drop(r);
        client.shutdown(T, &mut child.liveness()).unwrap();
    }
    child.wait_exit(Duration::from_secs(5)).expect("clean exit");
    assert_clean(&run);
}

#[test]
fn child_killed_mid_call_is_named_with_its_signal() {
    let (run, _guard) = common::fresh_run();
    let mut child = spawn_echo(&run, &[]);
    wait_ready(&run, "echo", T, &mut child.liveness()).unwrap();
    let pid = child.pid();
    let mut client = Client::connect(&run, "echo", T).unwrap();
    // The call checks liveness only once its request is sent and it waits for the answer: the
    // first check kills the child, mid call. The child would answer after 30 s and the call
    // times out after 60 s, so an error naming the signal means the death was noticed.
    let mut killed = false;
    let err = {
        let mut alive = child.liveness();
        let mut kill_then_check = || {
            if !killed {
                killed = true;
                // SAFETY: plain kill(2) of our child's pid.
                unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
            }
            alive()
        };
        client
            .call(
                SLEEP,
                [30_000.0, 0.0, 0.0, 0.0],
                &Layout::new(),
                |_| {},
                Duration::from_secs(60),
                &mut kill_then_check,
            )
            .unwrap_err()
    };
    assert!(killed, "the call never checked liveness");
    let text = err.to_string();
    assert!(
        text.contains(&format!("echo (pid {pid}) exited with signal 9 (SIGKILL)")),
        "{text}"
    );
    match err {
        RpcError::Process(SuperviseError::Exited { signal, .. }) => assert_eq!(signal, Some(9)),
        other => panic!("{other:?}"),
    }
    drop(client);
    let report = cleanup_dead_nodes(&run, Duration::from_secs(1));
    assert_eq!(report.failed, 0, "{report:?}");
    drop(child);
    assert_clean(&run);
}

#[test]
fn child_exit_code_is_named() {
    let (run, _guard) = common::fresh_run();
    // A usage error: exit code 2.
    let mut child = ChildProcess::spawn("echo", Path::new(BIN), &["--bogus".to_string()]).unwrap();
    let err = wait_ready(&run, "echo", T, &mut child.liveness()).unwrap_err();
    assert!(
        err.to_string()
            .contains(&format!("echo (pid {}) exited with code 2", child.pid())),
        "{err}"
    );
    let err = ChildProcess::spawn("nothing", Path::new("/nonexistent/program"), &[]).unwrap_err();
    assert!(err.to_string().contains("could not start nothing"), "{err}");
    assert_clean(&run);
}

fn orphaned_server_exits(pdeathsig: bool) {
    let (run, _guard) = common::fresh_run();
    let mut extra = vec!["--intermediate", "--parent-watch"];
    if !pdeathsig {
        extra.push("--no-pdeathsig");
    }
    let mut intermediate = spawn_echo(&run, &extra);
    wait_ready(&run, "echo", T, &mut intermediate.liveness()).unwrap();
    let server_pid = {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        hello_pid(&mut client)
    };
    assert_ne!(server_pid, intermediate.pid());
    assert!(!lfc_shared::testkit::process_gone(server_pid));
    intermediate.kill().unwrap();
    let gone = wait_gone(server_pid, Duration::from_secs(2));
    assert!(
        gone.is_some(),
        "server {server_pid} still runs 2 s after its parent died"
    );
    cleanup_dead_nodes(&run, Duration::from_secs(1));
    assert_clean(&run);
}

#[test]
fn server_dies_with_its_parent_pdeathsig() {
    orphaned_server_exits(true);
}

#[test]
fn server_exits_when_parent_gone_parent_watch() {
    orphaned_server_exits(false);
}

#[test]
fn server_stops_when_its_client_dies() {
    let (run, _guard) = common::fresh_run();
    let mut server = Server::create(&run, "echo").unwrap();
    let mut client_proc = spawn_echo(&run, &["--client-loop"]);
    let mut handler = EchoHandler::default();
    let start = Instant::now();
    let mut killed_at = None;
    let mut should_stop = || {
        // HELLOs are answered by the server itself; kill the client after ~0.5 s.
        if killed_at.is_none() && start.elapsed() > Duration::from_millis(500) {
            client_proc.signal(libc::SIGKILL).unwrap();
            killed_at = Some(Instant::now());
        }
        start.elapsed() > Duration::from_secs(20)
    };
    let reason = server.serve(&mut handler, &mut should_stop).unwrap();
    assert_eq!(reason, StopReason::ClientDied);
    let killed_at = killed_at.expect("client was killed");
    assert!(
        killed_at.elapsed() < Duration::from_secs(2),
        "{:?}",
        killed_at.elapsed()
    );
    let st = client_proc.kill().unwrap();
    assert_eq!(lfc_shared::describe_status(&st), "signal 9 (SIGKILL)");
    drop(server);
    assert_clean(&run);
}

#[test]
fn spawned_child_has_stdin_null_and_parent_env() {
    // The env variable lets children find their parent even if it died before they looked.
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg("test \"$LFC_PARENT_PID\" = \"$PPID\"")
        .stdin(Stdio::null());
    let mut child = ChildProcess::spawn_command("sh", cmd, true).unwrap();
    child
        .wait_exit(Duration::from_secs(5))
        .expect("LFC_PARENT_PID is the parent");
}

#[test]
fn files_of_a_crashed_run_are_removed_by_cleanup_run() {
    let (run, _guard) = common::fresh_run();
    let mut child = spawn_echo(&run, &[]);
    wait_ready(&run, "echo", T, &mut child.liveness()).unwrap();
    {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        hello_pid(&mut client);
    }
    child.kill().unwrap();
    let left = lfc_shared::run_files(&run);
    assert!(!left.is_empty(), "a killed server leaves files");
    assert!(left
        .iter()
        .all(|p| p.to_string_lossy().contains(&run.prefix())));
    let removed = lfc_shared::cleanup_run(&run).unwrap();
    assert!(removed >= left.len().min(1));
    assert_clean(&run);
}
