//! Transport rows: round trips over iceoryx2 against bincode over a Unix socket.
use std::time::Duration;

use anyhow::{Context, Result};

use super::Row;

/// The transport rows: round trips of 10³ … 10⁶ f64 over iceoryx2 and, with the same messages
/// serialised by bincode, over a Unix domain socket (this executable serves both sides).
pub fn transport_rows(quick: bool) -> Result<Vec<Row>> {
    use lfc_shared::transport_bench::{bench_iox, bench_uds, SIZES};
    let exe = std::env::current_exe().context("locating this executable")?;
    let prefix = vec!["--quiet".to_string(), "bench".to_string()];
    let calls = if quick { 50 } else { 300 };
    let iox = bench_iox(&exe, &prefix, calls)
        .map_err(|e| anyhow::anyhow!("iceoryx2 transport benchmark: {e}"))?;
    let uds = bench_uds(&exe, &prefix, calls)
        .map_err(|e| anyhow::anyhow!("socket transport benchmark: {e}"))?;
    let mut rows = Vec::new();
    for ((n, a), b) in SIZES.iter().zip(&iox).zip(&uds) {
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        rows.push(Row {
            name: format!("round trip, {n} f64 request: iceoryx2 (± is p10–p90)"),
            value: us(a.median),
            unit: "µs".into(),
            spread: us(a.p90) - us(a.p10),
            baseline: Some("bincode over a Unix domain socket".into()),
            baseline_value: Some(us(b.median)),
            ratio: Some(a.median.as_secs_f64() / b.median.as_secs_f64()),
        });
    }
    Ok(rows)
}
