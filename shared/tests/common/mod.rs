//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use lfc_shared::testkit::EchoHandler;
use lfc_shared::{cleanup_run, run_files, RunId};
use lfc_shared::{Handler, RpcError, Server, StopReason};

/// Removes the run's files when dropped, also when a test panics.
pub struct RunGuard(pub RunId);

impl Drop for RunGuard {
    fn drop(&mut self) {
        let _ = cleanup_run(&self.0);
    }
}

/// A fresh run id whose files are removed when the guard drops.
pub fn fresh_run() -> (RunId, RunGuard) {
    let run = RunId::fresh();
    (run.clone(), RunGuard(run))
}

/// Removes the run's files and asserts none are left.
pub fn assert_clean(run: &RunId) {
    cleanup_run(run).expect("cleanup_run");
    let left = run_files(run);
    assert!(left.is_empty(), "files of run {run} left: {left:#?}");
}

/// Starts an echo server in its own thread (its own node); returns once it is serving. The
/// thread's result is why it stopped and how many requests it handled.
pub fn echo_server_thread(
    run: &RunId,
    service: &str,
) -> JoinHandle<Result<(StopReason, u64), RpcError>> {
    server_thread(run, service, EchoHandler::default(), |h| h.handled)
}

/// Starts a server with `handler` in its own thread (its own node); returns once it is
/// serving. The thread's result is why it stopped and `count(handler)` then.
pub fn server_thread<H: Handler + Send + 'static>(
    run: &RunId,
    service: &str,
    mut handler: H,
    count: fn(&H) -> u64,
) -> JoinHandle<Result<(StopReason, u64), RpcError>> {
    let run = run.clone();
    let service = service.to_string();
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let mut server = match Server::create(&run, &service) {
            Ok(s) => {
                let _ = tx.send(Ok(()));
                s
            }
            Err(e) => {
                let msg = e.to_string();
                let _ = tx.send(Err(msg));
                return Err(e);
            }
        };
        let reason = server.serve(&mut handler, &mut || false)?;
        Ok((reason, count(&handler)))
    });
    match rx.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => panic!("server failed to start: {e}"),
        Err(e) => panic!("server did not start: {e}"),
    }
    handle
}

/// No liveness check.
pub fn always_alive() -> Result<(), RpcError> {
    Ok(())
}
