//! Round trips of the rpc layer between two processes for growing payloads, side by side with
//! the same messages serialised with bincode over a Unix domain socket: the evidence that the
//! iceoryx2 path does not copy. Used by `examples/rpc_bench.rs` and `orchestrator bench`.

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::protocol::Layout;
use crate::rpc::{Client, RpcError, Server};
use crate::supervise::{parent_watch, ChildProcess};
use crate::testkit::{EchoHandler, SUM};
use crate::{cleanup_run, wait_ready, RunId};
use serde::{Deserialize, Serialize};

/// Request sizes, in f64.
pub const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
/// Calls before timing starts.
pub const WARMUP: usize = 20;
const T: Duration = Duration::from_secs(30);

#[derive(Serialize, Deserialize)]
struct BenchRequest {
    kind: u32,
    sequence: u64,
    scalars: [f64; 4],
    data: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct BenchResponse {
    kind: u32,
    sequence: u64,
    status: u32,
    scalars: [f64; 4],
}

/// Errors of the transport benchmark.
pub type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Serve the iceoryx2 side (a child process of [`bench_iox`]).
pub fn iox_server(run: &RunId) -> Res<()> {
    let mut server = Server::create(run, "bench")?;
    let mut stop = parent_watch();
    server.serve(&mut EchoHandler::default(), &mut stop)?;
    Ok(())
}

fn read_frame(stream: &mut UnixStream, buf: &mut Vec<u8>) -> std::io::Result<bool> {
    let mut len = [0u8; 8];
    match stream.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(false),
        Err(e) => return Err(e),
    }
    buf.resize(u64::from_le_bytes(len) as usize, 0);
    stream.read_exact(buf)?;
    Ok(true)
}

fn write_frame(stream: &mut UnixStream, body: &[u8]) -> std::io::Result<()> {
    stream.write_all(&(body.len() as u64).to_le_bytes())?;
    stream.write_all(body)
}

/// Serve the socket side (a child process of [`bench_uds`]).
pub fn uds_server(path: &Path) -> Res<()> {
    let listener = UnixListener::bind(path)?;
    let (mut stream, _) = listener.accept()?;
    let cfg = bincode::config::standard();
    let mut buf = Vec::new();
    while read_frame(&mut stream, &mut buf)? {
        let (req, _): (BenchRequest, usize) = bincode::serde::decode_from_slice(&buf, cfg)?;
        let sum = crate::testkit::sum(&req.data);
        let resp = BenchResponse {
            kind: req.kind,
            sequence: req.sequence,
            status: 0,
            scalars: [sum, req.data.len() as f64, 0.0, 0.0],
        };
        write_frame(&mut stream, &bincode::serde::encode_to_vec(&resp, cfg)?)?;
    }
    Ok(())
}

/// Round-trip times of one size.
pub struct Stats {
    /// Median.
    pub median: Duration,
    /// 10th percentile.
    pub p10: Duration,
    /// 90th percentile.
    pub p90: Duration,
}

fn stats(v: Vec<Duration>) -> Stats {
    let secs: Vec<f64> = v.iter().map(Duration::as_secs_f64).collect();
    let at = |q: f64| Duration::from_secs_f64(crate::stats::quantile(&secs, q).max(0.0));
    Stats {
        median: at(0.5),
        p10: at(0.1),
        p90: at(0.9),
    }
}

fn expected_sum(n: usize) -> f64 {
    (0..n).map(|i| i as f64).sum()
}

/// Round trips over iceoryx2 for each of [`SIZES`]; `server` starts a process that calls
/// [`iox_server`] when given `--iox-server RUN` after its own arguments.
pub fn bench_iox(server: &Path, server_args: &[String], calls: usize) -> Res<Vec<Stats>> {
    let run = RunId::fresh();
    let mut args = server_args.to_vec();
    args.extend(["--iox-server".to_string(), run.to_string()]);
    let mut child = ChildProcess::spawn("bench-server", server, &args)?;
    wait_ready(&run, "bench", T, &mut child.liveness())?;
    let mut out = Vec::new();
    {
        let mut client = Client::connect(&run, "bench", T)?;
        for &n in &SIZES {
            let layout = Layout::new().f64(0, n);
            let want = expected_sum(n);
            let mut times = Vec::with_capacity(calls);
            for i in 0..WARMUP + calls {
                let start = Instant::now();
                let r = client.call(
                    SUM,
                    [0.0; 4],
                    &layout,
                    |w| {
                        for (j, x) in w.f64_mut(0).iter_mut().enumerate() {
                            *x = j as f64;
                        }
                    },
                    T,
                    &mut child.liveness(),
                )?;
                let sum = r.scalars()[0];
                drop(r);
                let dt = start.elapsed();
                if sum != want {
                    return Err(format!("iceoryx2: wrong sum {sum} for n={n}").into());
                }
                if i >= WARMUP {
                    times.push(dt);
                }
            }
            out.push(stats(times));
        }
        client.shutdown(T, &mut || Ok::<(), RpcError>(()))?;
    }
    child.wait_exit(Duration::from_secs(5))?;
    cleanup_run(&run)?;
    Ok(out)
}

/// The same messages serialised with bincode over a Unix domain socket; `server` is started
/// with `--uds-server PATH` after its own arguments and calls [`uds_server`].
pub fn bench_uds(server: &Path, server_args: &[String], calls: usize) -> Res<Vec<Stats>> {
    let path = PathBuf::from(format!("/tmp/lfc-rpc-bench-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let mut args = server_args.to_vec();
    args.extend(["--uds-server".to_string(), path.display().to_string()]);
    let mut child = ChildProcess::spawn("bench-uds-server", server, &args)?;
    let start = Instant::now();
    let mut stream = loop {
        match UnixStream::connect(&path) {
            Ok(s) => break s,
            Err(_) if start.elapsed() < T => {
                child.check_alive()?;
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e.into()),
        }
    };
    let cfg = bincode::config::standard();
    let mut out = Vec::new();
    let mut buf = Vec::new();
    let mut data = Vec::new();
    let mut sequence = 0u64;
    for &n in &SIZES {
        let want = expected_sum(n);
        let mut times = Vec::with_capacity(calls);
        for i in 0..WARMUP + calls {
            sequence += 1;
            let t0 = Instant::now();
            data.clear();
            data.extend((0..n).map(|j| j as f64));
            let req = BenchRequest {
                kind: SUM,
                sequence,
                scalars: [0.0; 4],
                data: std::mem::take(&mut data),
            };
            write_frame(&mut stream, &bincode::serde::encode_to_vec(&req, cfg)?)?;
            data = req.data;
            if !read_frame(&mut stream, &mut buf)? {
                return Err("socket server closed the connection".into());
            }
            let (resp, _): (BenchResponse, usize) = bincode::serde::decode_from_slice(&buf, cfg)?;
            let dt = t0.elapsed();
            if resp.scalars[0] != want || resp.sequence != sequence {
                return Err(format!("socket: wrong answer for n={n}").into());
            }
            if i >= WARMUP {
                times.push(dt);
            }
        }
        out.push(stats(times));
    }
    drop(stream);
    child.wait_exit(Duration::from_secs(5))?;
    let _ = std::fs::remove_file(&path);
    Ok(out)
}
