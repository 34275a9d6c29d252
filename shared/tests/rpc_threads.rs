//! The rpc layer over the real iceoryx2 transport, server and client in two threads of one
//! process (each with its own node).

mod common;

use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{always_alive, assert_clean, echo_server_thread};
use lfc_shared::testkit::{EchoHandler, ECHO, FAIL, FAIL_MESSAGE, SLEEP, SUM};
use lfc_shared::{Client, Handler, Reply, RpcError, ServiceError, StopReason};
use lfc_shared::{ErrorCode, Layout, PayloadReader, PayloadWriter, RequestHeader, RequestKind};

const T: Duration = Duration::from_secs(10);

/// How long a test waits for something that must happen before it calls it a hang: far beyond
/// any expected delay, so only a hang reaches it (never a measurement).
const HANG: Duration = Duration::from_secs(60);

/// The echo handler, except that a [`SLEEP`] request is held until the test lets it go: the
/// handler says on `held` that it holds one, waits for `release` (or [`HANG`], or the test's
/// end), then answers it with an empty reply. While it holds a request no answer can exist,
/// so a call that ends then was ended by its own timeout or liveness check.
struct HoldingHandler {
    echo: EchoHandler,
    held: mpsc::Sender<()>,
    release: mpsc::Receiver<()>,
    answered_late: u64,
}

impl Handler for HoldingHandler {
    fn handle(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        if header.kind != SLEEP {
            return self.echo.handle(header, payload);
        }
        let _ = self.held.send(());
        let _ = self.release.recv_timeout(HANG);
        self.answered_late += 1;
        Ok(Reply::default())
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        self.echo.write(out);
    }
}

fn echo(client: &mut Client, f: &[f64], u: &[u32], scalars: [f64; 4]) {
    let layout = Layout::new().f64(0, f.len()).u32(1, u.len());
    let r = client
        .call(
            ECHO,
            scalars,
            &layout,
            |w| {
                w.f64_mut(0).copy_from_slice(f);
                w.u32_mut(1).copy_from_slice(u);
            },
            T,
            &mut always_alive,
        )
        .expect("echo call");
    assert_eq!(r.scalars(), scalars);
    let p = r.payload();
    assert_eq!(p.f64(0).unwrap(), f, "f64 section of {} elements", f.len());
    assert_eq!(p.u32(1).unwrap(), u, "u32 section of {} elements", u.len());
}

#[test]
fn round_trip_grows_slices() {
    let (run, _guard) = common::fresh_run();
    let server = echo_server_thread(&run, "echo");
    {
        let mut client = Client::connect(&run, "echo", T).expect("connect");
        let info = client.hello(T).expect("hello");
        assert!(info.starts_with("echo pid="), "{info}");
        for &n in &[0usize, 1, 1_000, 1_000_000, 7, 1_000_001, 3] {
            let f: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 - 3.0).collect();
            let u: Vec<u32> = (0..n as u32)
                .map(|i| i.wrapping_mul(2_654_435_761))
                .collect();
            echo(&mut client, &f, &u, [n as f64, -1.0, f64::MAX, 0.25]);
        }
        // Odd and different lengths in the two sections.
        echo(&mut client, &[1.0, 2.0], &[9; 5], [0.0; 4]);
        let r = client
            .call(
                SUM,
                [0.0; 4],
                &Layout::new().f64(0, 4),
                |w| w.f64_mut(0).copy_from_slice(&[1.0, 2.0, 3.0, 4.5]),
                T,
                &mut always_alive,
            )
            .unwrap();
        assert_eq!(r.scalars()[..2], [10.5, 4.0]);
        drop(r);
        client.shutdown(T, &mut always_alive).expect("shutdown");
    }
    let (reason, handled) = server.join().unwrap().expect("serve");
    assert_eq!(reason, StopReason::Shutdown);
    assert_eq!(handled, 9);
    assert_clean(&run);
}

#[test]
fn handler_error_arrives_and_server_goes_on() {
    let (run, _guard) = common::fresh_run();
    let server = echo_server_thread(&run, "echo");
    {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        let err = client
            .call(
                FAIL,
                [ErrorCode::Infeasible.code() as f64, 0.0, 0.0, 0.0],
                &Layout::new(),
                |_| {},
                T,
                &mut always_alive,
            )
            .unwrap_err();
        match &err {
            RpcError::Remote {
                code,
                message,
                service,
            } => {
                assert_eq!(*code, ErrorCode::Infeasible);
                assert_eq!(message, FAIL_MESSAGE);
                assert!(service.ends_with("/echo"));
            }
            other => panic!("expected Remote, got {other:?}"),
        }
        assert!(err.to_string().contains("INFEASIBLE"), "{err}");
        // Unknown kind.
        let err = client
            .call(
                4242u32,
                [0.0; 4],
                &Layout::new(),
                |_| {},
                T,
                &mut always_alive,
            )
            .unwrap_err();
        assert_eq!(err.remote_code(), Some(ErrorCode::UnknownKind.code()));
        // Wrong section type for ECHO slot 0 (a u32 section of 3 elements needs 2 words but
        // f64 needs 3): the handler's bounds check gives MALFORMED.
        let err = client
            .call(
                ECHO,
                [0.0; 4],
                &Layout::new().u32(0, 3),
                |w| w.u32_mut(0).fill(1),
                T,
                &mut always_alive,
            )
            .unwrap_err();
        assert_eq!(
            err.remote_code(),
            Some(ErrorCode::Malformed.code()),
            "{err}"
        );
        // The server still answers.
        echo(&mut client, &[1.0, 2.0, 3.0], &[4, 5], [1.0; 4]);
        client.shutdown(T, &mut always_alive).unwrap();
    }
    let (reason, _) = server.join().unwrap().unwrap();
    assert_eq!(reason, StopReason::Shutdown);
    assert_clean(&run);
}

#[test]
fn malformed_and_bad_version_headers_from_a_foreign_client() {
    use iceoryx2::prelude::*;
    use lfc_shared::{RequestHeader, ResponseHeader, Section, MAX_SECTIONS, PROTOCOL_VERSION};

    let (run, _guard) = common::fresh_run();
    let server = echo_server_thread(&run, "echo");
    {
        // A raw iceoryx2 client, as a foreign process would write it (no event notification:
        // the server's housekeeping tick picks the request up).
        let node = NodeBuilder::new()
            .config(&run.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap();
        let name = lfc_shared::service_name(&run, "echo").unwrap();
        let svc = node
            .service_builder(&name.as_str().try_into().unwrap())
            .request_response::<[u64], [u64]>()
            .request_user_header::<RequestHeader>()
            .response_user_header::<ResponseHeader>()
            .open()
            .unwrap();
        let client = svc
            .client_builder()
            .initial_max_slice_len(16)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .unwrap();
        let send =
            |version: u32, sections: [Section; MAX_SECTIONS], words: usize| -> ResponseHeader {
                let mut req = client.loan_slice_uninit(words).unwrap();
                *req.user_header_mut() = RequestHeader {
                    version,
                    kind: ECHO,
                    sequence: 7,
                    scalars: [0.0; 4],
                    sections,
                };
                let req = req.write_from_fn(|_| 0u64);
                let pending = req.send().unwrap();
                // Polled (the raw client has no event to wait on); HANG only ends a hang.
                let start = Instant::now();
                loop {
                    if let Some(r) = pending.receive().unwrap() {
                        return *r.user_header();
                    }
                    assert!(start.elapsed() < HANG, "no answer: the server hangs");
                    std::thread::sleep(Duration::from_millis(1));
                }
            };
        let mut bad = [Section::default(); MAX_SECTIONS];
        bad[0] = Section {
            offset: 2,
            len: u32::MAX,
        };
        let h = send(PROTOCOL_VERSION, bad, 4);
        assert_eq!(h.status, ErrorCode::Malformed, "{}", h.message());
        assert_eq!(h.sequence, 7);
        assert!(
            h.message().contains("exceeds the payload"),
            "{}",
            h.message()
        );
        let h = send(PROTOCOL_VERSION + 1, [Section::default(); MAX_SECTIONS], 0);
        assert_eq!(h.status, ErrorCode::BadVersion, "{}", h.message());
        let mut ok = [Section::default(); MAX_SECTIONS];
        ok[0] = Section { offset: 0, len: 2 };
        let h = send(PROTOCOL_VERSION, ok, 2);
        assert_eq!(h.status, ErrorCode::Ok, "{}", h.message());
    }
    {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        client.shutdown(T, &mut always_alive).unwrap();
    }
    server.join().unwrap().unwrap();
    assert_clean(&run);
}

#[test]
fn two_runs_do_not_meet() {
    let (run_a, _guard_a) = common::fresh_run();
    let (run_b, _guard_b) = common::fresh_run();
    assert_ne!(run_a, run_b);
    let server_b = echo_server_thread(&run_b, "echo");
    // Run A has no server with that name: connecting times out, and so does readiness.
    let err = Client::connect(&run_a, "echo", Duration::from_millis(300)).unwrap_err();
    assert!(matches!(err, RpcError::NotReady { .. }), "{err:?}");
    let err = lfc_shared::wait_ready(
        &run_a,
        "echo",
        Duration::from_millis(100),
        &mut always_alive,
    )
    .unwrap_err();
    assert!(err.to_string().contains(run_a.as_str()), "{err}");
    // A server of run A with the same service name is independent of run B's.
    let server_a = echo_server_thread(&run_a, "echo");
    {
        let mut a = Client::connect(&run_a, "echo", T).unwrap();
        let mut b = Client::connect(&run_b, "echo", T).unwrap();
        echo(&mut a, &[1.0], &[1], [1.0; 4]);
        echo(&mut b, &[2.0], &[2], [2.0; 4]);
        a.shutdown(T, &mut always_alive).unwrap();
        echo(&mut b, &[3.0], &[3], [3.0; 4]);
        b.shutdown(T, &mut always_alive).unwrap();
    }
    assert_eq!(server_a.join().unwrap().unwrap(), (StopReason::Shutdown, 1));
    assert_eq!(server_b.join().unwrap().unwrap(), (StopReason::Shutdown, 2));
    assert_clean(&run_a);
    assert_clean(&run_b);
}

#[test]
fn timeout_and_liveness_are_reported() {
    let (run, _guard) = common::fresh_run();
    let (held_tx, held) = mpsc::channel();
    let (release, release_rx) = mpsc::channel();
    let handler = HoldingHandler {
        echo: EchoHandler::default(),
        held: held_tx,
        release: release_rx,
        answered_late: 0,
    };
    let server = common::server_thread(&run, "echo", handler, |h| h.echo.handled + h.answered_late);
    let hold = |client: &mut Client,
                timeout: Duration,
                alive: &mut dyn FnMut() -> Result<(), RpcError>| {
        client
            .call(SLEEP, [0.0; 4], &Layout::new(), |_| {}, timeout, alive)
            .unwrap_err()
    };
    {
        let mut client = Client::connect(&run, "echo", T).unwrap();
        // The server holds the request: only the call's own timeout can end it.
        let err = hold(&mut client, Duration::from_millis(100), &mut always_alive);
        assert!(matches!(err, RpcError::Timeout { .. }), "{err:?}");
        held.recv_timeout(HANG)
            .expect("the server holds the request");
        // Its answer comes late, once released; the next call gets its own answer, not that.
        release.send(()).unwrap();
        echo(&mut client, &[1.0, 2.0], &[3], [4.0; 4]);

        // A failing liveness check ends the wait, at the first check that fails, while the
        // server still holds the request (a timeout of T would say Timeout instead).
        let mut checks = 0;
        let mut liveness = || {
            checks += 1;
            if checks > 2 {
                Err(RpcError::Disconnected {
                    service: "test".into(),
                    reason: "liveness".into(),
                })
            } else {
                Ok(())
            }
        };
        let err = hold(&mut client, T, &mut liveness);
        assert!(matches!(err, RpcError::Disconnected { .. }), "{err:?}");
        assert!(err.to_string().contains("liveness"), "{err}");
        assert_eq!(checks, 3, "the wait ends at the first failing check");
        held.recv_timeout(HANG)
            .expect("the server holds the request");
        // Released, its late answer is discarded too: HELLO gets HELLO's answer.
        release.send(()).unwrap();
        let r = client
            .call(
                RequestKind::Hello,
                [0.0; 4],
                &Layout::new(),
                |_| {},
                T,
                &mut always_alive,
            )
            .unwrap();
        assert!(r.message().contains("protocol=1"), "{}", r.message());
        drop(r);
        client.shutdown(T, &mut always_alive).unwrap();
    }
    // Both held requests were answered (late), and the echo between them.
    assert_eq!(server.join().unwrap().unwrap(), (StopReason::Shutdown, 3));
    assert_clean(&run);
}

#[test]
fn prepared_service_then_server_then_client() {
    let (run, _guard) = common::fresh_run();
    // As for a peer in another language: the services exist before the server does.
    let prepared = lfc_shared::prepare_service(&run, "user").expect("prepare");
    let err = Client::connect(&run, "user", Duration::from_millis(100)).unwrap_err();
    assert!(matches!(err, RpcError::NotReady { .. }), "{err:?}");
    let server = echo_server_thread(&run, "user");
    {
        let mut client = Client::connect(&run, "user", T).unwrap();
        echo(&mut client, &[1.5; 10], &[7; 3], [0.0; 4]);
        client.shutdown(T, &mut always_alive).unwrap();
    }
    server.join().unwrap().unwrap();
    drop(prepared);
    assert_clean(&run);
}

#[test]
fn call_after_the_server_is_gone_is_disconnected() {
    let (run, _guard) = common::fresh_run();
    let server = echo_server_thread(&run, "echo");
    let mut client = Client::connect(&run, "echo", T).unwrap();
    client.shutdown(T, &mut always_alive).unwrap();
    server.join().unwrap().unwrap();
    // Disconnected, not a Timeout after waiting T: the call saw that the server is gone.
    let err = client
        .call(ECHO, [0.0; 4], &Layout::new(), |_| {}, T, &mut always_alive)
        .unwrap_err();
    assert!(matches!(err, RpcError::Disconnected { .. }), "{err:?}");
    drop(client);
    assert_clean(&run);
}
