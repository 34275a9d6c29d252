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

use lfc_shared::transport_bench::{
    bench_iox, bench_uds, iox_server, uds_server, Res, SIZES, WARMUP,
};
use lfc_shared::RunId;
use std::path::Path;
use std::time::Duration;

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

fn us(d: Duration) -> String {
    format!("{:.1}", d.as_secs_f64() * 1e6)
}

fn parent(calls: usize) -> Res<()> {
    let exe = std::env::current_exe()?;
    let iox = bench_iox(&exe, &[], calls)?;
    let uds = bench_uds(&exe, &[], calls)?;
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
