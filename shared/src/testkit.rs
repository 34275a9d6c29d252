//! Handlers for tests and benchmarks of the rpc layer (used by the `lfc-echo-server` binary,
//! this crate's tests and `examples/rpc_bench.rs`). Not part of the pipeline's protocol.
//!
//! Kinds (slot types fixed per kind, as the protocol requires):
//!
//! | kind | request | response |
//! |---|---|---|
//! | [`ECHO`] | slot 0 f64, slot 1 u32, scalars | the same sections and scalars |
//! | [`SLEEP`] | `scalars[0]` = milliseconds | empty, after sleeping |
//! | [`FAIL`] | `scalars[0]` = error code | error response with [`FAIL_MESSAGE`] |
//! | [`SUM`] | slot 0 f64 | `scalars[0]` = sum, `scalars[1]` = element count |

use std::time::Duration;

use crate::protocol::{Layout, PayloadReader, PayloadWriter, RequestHeader};
use crate::rpc::{Handler, Reply, ServiceError};

/// Echo slot 0 (f64) and slot 1 (u32) and the scalars.
pub const ECHO: u32 = 1000;
/// Sleep `scalars[0]` milliseconds, then answer.
pub const SLEEP: u32 = 1001;
/// Answer with error code `scalars[0]` and [`FAIL_MESSAGE`].
pub const FAIL: u32 = 1002;
/// Sum slot 0 (f64) into `scalars[0]`.
pub const SUM: u32 = 1003;
/// Message of [`FAIL`] responses.
pub const FAIL_MESSAGE: &str = "failure requested by the client";

/// Sum of `v` in eight interleaved lanes (vectorisable, so it reads memory at full speed;
/// exact for integers below 2^53 like a sequential sum).
pub fn sum(v: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let rest: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (l, x) in lanes.iter_mut().zip(c) {
            *l += x;
        }
    }
    lanes.iter().sum::<f64>() + rest
}

/// Answers [`ECHO`], [`SLEEP`], [`FAIL`] and [`SUM`].
#[derive(Debug, Default)]
pub struct EchoHandler {
    f: Vec<f64>,
    u: Vec<u32>,
    /// Requests handled so far (HELLO and SHUTDOWN excluded).
    pub handled: u64,
}

impl Handler for EchoHandler {
    fn handle(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        self.handled += 1;
        self.f.clear();
        self.u.clear();
        match header.kind {
            ECHO => {
                self.f.extend_from_slice(payload.f64(0)?);
                self.u.extend_from_slice(payload.u32(1)?);
                Ok(Reply {
                    layout: Layout::new().f64(0, self.f.len()).u32(1, self.u.len()),
                    scalars: header.scalars,
                    flags: 0,
                })
            }
            SLEEP => {
                let ms = header.scalars[0];
                if !(0.0..=600_000.0).contains(&ms) {
                    return Err(ServiceError::invalid_value(format!("sleep of {ms} ms")));
                }
                std::thread::sleep(Duration::from_secs_f64(ms / 1000.0));
                Ok(Reply::default())
            }
            FAIL => {
                let code = header.scalars[0];
                let known = (1.0..=u32::MAX as f64)
                    .contains(&code)
                    .then(|| crate::ErrorCode::try_from(code as u32).ok())
                    .flatten();
                match known {
                    Some(code) => Err(ServiceError::new(code, FAIL_MESSAGE)),
                    None => Err(ServiceError::invalid_value(format!("error code {code}"))),
                }
            }
            SUM => {
                let v = payload.f64(0)?;
                Ok(Reply::scalars([sum(v), v.len() as f64, 0.0, 0.0]))
            }
            other => Err(ServiceError::unknown_kind(other)),
        }
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        if out.layout().slot_type(0).is_some() {
            out.f64_mut(0).copy_from_slice(&self.f);
        }
        if out.layout().slot_type(1).is_some() {
            out.u32_mut(1).copy_from_slice(&self.u);
        }
    }
}

/// True once `pid` no longer runs: gone, or a zombie (`Z`) or dead (`X`) nobody has reaped yet
/// (Linux `/proc`).
pub fn process_gone(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .rsplit_once(')')
            .map(|(_, rest)| rest.trim_start().starts_with(['Z', 'X']))
            .unwrap_or(true),
    }
}

/// Asserts that every file of `run` is gone but iceoryx2's per-domain node counter
/// (`…global_mgmt`, persistent by design), then removes that with [`crate::cleanup_run`]:
/// what a cleanly ended run leaves behind.
pub fn assert_released(run: &crate::RunId) {
    let left: Vec<std::path::PathBuf> = crate::run_files(run)
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    crate::cleanup_run(run).expect("cleanup");
    assert!(crate::run_files(run).is_empty());
}

/// Random weights for planner tests: one cell in ten at weight 0 (the heuristic's hardest
/// case), the others in [0.2, 4); motion weights in [1, 4).
pub fn random_weights(
    rng: &mut rand_chacha::ChaCha8Rng,
    n: usize,
    m: usize,
) -> (Vec<f64>, Vec<f64>) {
    use rand::Rng;
    (
        (0..n)
            .map(|_| {
                if rng.random_bool(0.1) {
                    0.0
                } else {
                    rng.random_range(0.2..4.0)
                }
            })
            .collect(),
        (0..m).map(|_| rng.random_range(1.0..4.0)).collect(),
    )
}
