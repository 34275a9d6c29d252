//! Timing of the weight-update solvers (run in release):
//!
//! ```text
//! CARGO_TARGET_DIR=... cargo run --release -p learner --example qp_bench
//! ```
//!
//! 1. dual vs clarabel on a 20-correction sequence at 64 × 43 (median of several repetitions,
//!    with min and max; learner creation, i.e. the factorisation, included);
//! 2. the dual alone on 20-step sequences at 500 × 500 and 1000 × 1000 cells (whole sequence
//!    including factorisation, and peak resident memory VmHWM);
//! 3. clarabel once at 250,000 cells (one solve with 20 rows) against the dual on the same rows,
//!    abandoned after 60 s.
//!
//! Every case runs in a child process (this program re-run with `--case ...`), so its VmHWM is
//! its own.

#[path = "../tests/common/mod.rs"]
mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use learner::{new_update, Correction, Method, QpShape};

const STEPS: usize = 20;
const EPS: f64 = 3.0;

fn shape(width: usize, height: usize) -> QpShape {
    QpShape {
        width,
        height,
        primitives: 7,
    }
}

/// The corrections of a sequence: realistic random-walk paths (longer on bigger maps), each row
/// violated at the prior and satisfied by a hidden user.
fn rows(shape: QpShape, seed: u64) -> Vec<Correction> {
    let mut sc = common::Scenario::new(shape, seed);
    let scale = (shape.width / 64).max(1);
    if scale == 1 {
        return sc.sequence(STEPS, EPS);
    }
    // on big maps, paths cross a proportionally bigger part of the map: concatenate walks
    let ones_w = vec![1.0; shape.width * shape.height];
    let ones_u = vec![1.0; shape.primitives];
    (0..STEPS)
        .map(|_| {
            let mut acc: Option<Correction> = None;
            for _ in 0..scale.min(8) {
                let c = sc.informative(EPS, &ones_w, &ones_u);
                acc = Some(match acc {
                    None => c,
                    Some(a) => merge(a, c),
                });
            }
            acc.unwrap_or_else(|| sc.correction(EPS))
        })
        .collect()
}

/// Joins two corrections into one (paths concatenated, margin of the first).
fn merge(a: Correction, b: Correction) -> Correction {
    let join = |x: &learner::PathFeatures, y: &learner::PathFeatures| {
        let mut m = std::collections::BTreeMap::new();
        for &(j, l) in x.env.iter().chain(&y.env) {
            *m.entry(j).or_insert(0.0) += l;
        }
        learner::PathFeatures {
            env: m.into_iter().collect(),
            motion: x.motion.iter().zip(&y.motion).map(|(p, q)| p + q).collect(),
        }
    };
    Correction::new(
        join(&a.presented, &b.presented),
        join(&a.corrected, &b.corrected),
        a.margin,
    )
}

fn vm_hwm_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Whole sequence: create the learner (factorisation) and push every row.
fn run_sequence(method: Method, shape: QpShape, rows: &[Correction]) -> Result<Duration, String> {
    let t = Instant::now();
    let mut l = new_update(method, shape, 0.5).map_err(|e| e.to_string())?;
    for c in rows {
        l.push(c).map_err(|e| e.to_string())?;
    }
    Ok(t.elapsed())
}

/// One solve with all rows at once (creation included).
fn run_once(method: Method, shape: QpShape, rows: &[Correction]) -> Result<Duration, String> {
    let t = Instant::now();
    let mut l = new_update(method, shape, 0.5).map_err(|e| e.to_string())?;
    l.reset(rows).map_err(|e| e.to_string())?;
    Ok(t.elapsed())
}

/// Child side: run one case and print `RESULT <seconds...> <VmHWM MiB>`.
fn child(args: &[String]) -> Result<(), String> {
    let get = |i: usize| args.get(i).cloned().unwrap_or_default();
    let method: Method = get(0)
        .parse()
        .map_err(|e: learner::LearnError| e.to_string())?;
    let width: usize = get(1).parse().map_err(|_| "width".to_string())?;
    let height: usize = get(2).parse().map_err(|_| "height".to_string())?;
    let mode = get(3);
    let reps: usize = get(4).parse().unwrap_or(1);
    let sh = shape(width, height);
    let rows = rows(sh, 2024);
    let mut times = Vec::new();
    for _ in 0..reps {
        let t = match mode.as_str() {
            "once" => run_once(method, sh, &rows)?,
            _ => run_sequence(method, sh, &rows)?,
        };
        times.push(t.as_secs_f64());
    }
    let ts: Vec<String> = times.iter().map(|t| format!("{t:.6}")).collect();
    println!("RESULT {} {:.1}", ts.join(","), vm_hwm_mib());
    Ok(())
}

struct Outcome {
    times: Vec<f64>,
    hwm_mib: f64,
}

/// Parent side: run a case in a child, give up after `limit`.
fn case(
    method: Method,
    w: usize,
    h: usize,
    mode: &str,
    reps: usize,
    limit: Duration,
) -> Option<Outcome> {
    let exe = std::env::current_exe().ok()?;
    let mut child = Command::new(exe)
        .args([
            "--case",
            method.name(),
            &w.to_string(),
            &h.to_string(),
            mode,
            &reps.to_string(),
        ])
        .stdout(Stdio::piped())
        .spawn()
        .ok()?;
    let start = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if start.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(_) => return None,
        }
    }
    let out = child.wait_with_output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("RESULT "))?;
    let mut parts = line.split_whitespace().skip(1);
    let times = parts
        .next()?
        .split(',')
        .filter_map(|t| t.parse().ok())
        .collect();
    let hwm_mib = parts.next()?.parse().ok()?;
    Some(Outcome { times, hwm_mib })
}

fn stats(t: &[f64]) -> (f64, f64, f64) {
    let mut s = t.to_vec();
    s.sort_by(f64::total_cmp);
    let med = lfc_shared::stats::median(&s);
    (
        med,
        s.first().copied().unwrap_or(f64::NAN),
        s.last().copied().unwrap_or(f64::NAN),
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--case") {
        if let Err(e) = child(&args[1..]) {
            eprintln!("case failed: {e}");
            std::process::exit(1);
        }
        return;
    }
    let hour = Duration::from_secs(3600);
    println!("weight-update QP benchmark: {STEPS}-correction sequences, λ = 0.5, ε = {EPS}");
    println!(
        "\n1. 64 x 43 cells, 7 primitives: whole sequence (creation + {STEPS} pushes), 11 runs"
    );
    let mut med = [0.0; 2];
    for (i, m) in [Method::Dual, Method::Clarabel].into_iter().enumerate() {
        match case(m, 64, 43, "seq", 11, hour) {
            Some(o) => {
                let (md, lo, hi) = stats(&o.times);
                med[i] = md;
                println!(
                    "   {:<8} median {:>9.2} ms  (min {:.2}, max {:.2})  VmHWM {:.0} MiB",
                    m.name(),
                    md * 1e3,
                    lo * 1e3,
                    hi * 1e3,
                    o.hwm_mib
                );
            }
            None => println!("   {:<8} failed", m.name()),
        }
    }
    println!("   clarabel / dual = {:.0}x", med[1] / med[0]);
    println!("\n2. dual alone, whole sequence including factorisation");
    for (w, h) in [(500, 500), (1000, 1000)] {
        match case(Method::Dual, w, h, "seq", 1, hour) {
            Some(o) => println!(
                "   {w} x {h} ({} cells): {:.2} s, VmHWM {:.0} MiB",
                w * h,
                o.times[0],
                o.hwm_mib
            ),
            None => println!("   {w} x {h}: failed"),
        }
    }
    println!("\n3. one solve with {STEPS} rows at 500 x 500 = 250,000 cells (creation included)");
    let dual = case(Method::Dual, 500, 500, "once", 1, hour);
    if let Some(d) = &dual {
        println!(
            "   dual     {:.2} s, VmHWM {:.0} MiB",
            d.times[0], d.hwm_mib
        );
    }
    match case(
        Method::Clarabel,
        500,
        500,
        "once",
        1,
        Duration::from_secs(60),
    ) {
        Some(c) => {
            println!(
                "   clarabel {:.2} s, VmHWM {:.0} MiB",
                c.times[0], c.hwm_mib
            );
            if let Some(d) = dual {
                println!("   clarabel / dual = {:.1}x", c.times[0] / d.times[0]);
            }
        }
        None => println!("   clarabel did not finish within 60 s"),
    }
}
