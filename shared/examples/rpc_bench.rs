//! Round-trip times of the rpc layer between two processes, side by side with the same
//! messages serialised with bincode over a Unix domain socket.
//!
//! ```text
//! cargo run --release -p lfc-shared --example rpc_bench [-- --calls 300]
//! ```
//!
//! The parent spawns itself as the server (first an iceoryx2 server, then a socket server).
//! Each call sends `n` f64 (written in place into shared memory, or into a `Vec` that bincode
//! serialises) and gets a small answer (their sum, which makes the server read every element).

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use lfc_shared::protocol::Layout;
use lfc_shared::rpc::{Client, RpcError, Server};
use lfc_shared::supervise::{parent_watch, ChildProcess};
use lfc_shared::testkit::{EchoHandler, SUM};
// The servers sum the request with `lfc_shared::testkit::sum` (8 lanes) in both transports.
use lfc_shared::{cleanup_run, wait_ready, RunId};
use serde::{Deserialize, Serialize};

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
const WARMUP: usize = 20;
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

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("--iox-server") => iox_server(&RunId::new(&args[1])?),
        Some("--uds-server") => uds_server(Path::new(&args[1])),
        _ => {
            let calls = match args.iter().position(|a| a == "--calls") {
                Some(i) => args.get(i + 1).ok_or("--calls N")?.parse()?,
                None => 300,
            };
            parent(calls.max(1))
        }
    }
}

fn iox_server(run: &RunId) -> Res<()> {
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

fn uds_server(path: &Path) -> Res<()> {
    let listener = UnixListener::bind(path)?;
    let (mut stream, _) = listener.accept()?;
    let cfg = bincode::config::standard();
    let mut buf = Vec::new();
    while read_frame(&mut stream, &mut buf)? {
        let (req, _): (BenchRequest, usize) = bincode::serde::decode_from_slice(&buf, cfg)?;
        let sum = lfc_shared::testkit::sum(&req.data);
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

struct Stats {
    median: Duration,
    p10: Duration,
    p90: Duration,
}

fn stats(mut v: Vec<Duration>) -> Stats {
    v.sort();
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Stats {
        median: at(0.5),
        p10: at(0.1),
        p90: at(0.9),
    }
}

fn expected_sum(n: usize) -> f64 {
    (0..n).map(|i| i as f64).sum()
}

fn bench_iox(exe: &Path, calls: usize) -> Res<Vec<Stats>> {
    let run = RunId::fresh();
    let mut child = ChildProcess::spawn(
        "bench-server",
        exe,
        &["--iox-server".into(), run.to_string()],
    )?;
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
        let (apparent, resident) = shm_usage(&run);
        println!(
            "shared memory of the iceoryx2 run after 10^6-f64 calls: {:.1} MiB mapped, {:.1} MiB resident",
            apparent as f64 / 1048576.0,
            resident as f64 / 1048576.0
        );
        client.shutdown(T, &mut || Ok::<(), RpcError>(()))?;
    }
    child.wait_exit(Duration::from_secs(5))?;
    cleanup_run(&run)?;
    Ok(out)
}

/// Apparent and resident bytes of the run's files in /dev/shm.
fn shm_usage(run: &RunId) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    lfc_shared::run_files(run)
        .iter()
        .filter(|p| p.starts_with(lfc_shared::naming::SHM_DIR))
        .filter_map(|p| std::fs::metadata(p).ok())
        .fold((0, 0), |(a, r), m| (a + m.len(), r + m.blocks() * 512))
}

fn bench_uds(exe: &Path, calls: usize) -> Res<Vec<Stats>> {
    let path = PathBuf::from(format!("/tmp/lfc-rpc-bench-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let mut child = ChildProcess::spawn(
        "bench-uds-server",
        exe,
        &["--uds-server".into(), path.display().to_string()],
    )?;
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

fn us(d: Duration) -> String {
    format!("{:.1}", d.as_secs_f64() * 1e6)
}

fn parent(calls: usize) -> Res<()> {
    let exe = std::env::current_exe()?;
    let iox = bench_iox(&exe, calls)?;
    let uds = bench_uds(&exe, calls)?;
    println!(
        "round trip, {calls} calls per size after {WARMUP} warm-up calls; request n f64, response = their sum"
    );
    println!(
        "{:>9} {:>10} | {:>12} {:>16} | {:>12} {:>16} | {:>7}",
        "n f64", "bytes", "iox2 p50 µs", "iox2 p10-p90", "uds p50 µs", "uds p10-p90", "speedup"
    );
    for (i, &n) in SIZES.iter().enumerate() {
        let (a, b) = (&iox[i], &uds[i]);
        println!(
            "{:>9} {:>10} | {:>12} {:>16} | {:>12} {:>16} | {:>6.1}x",
            n,
            n * 8,
            us(a.median),
            format!("{}-{}", us(a.p10), us(a.p90)),
            us(b.median),
            format!("{}-{}", us(b.p10), us(b.p90)),
            b.median.as_secs_f64() / a.median.as_secs_f64()
        );
    }
    Ok(())
}
