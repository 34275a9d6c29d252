//! `orchestrator bench`: the performance table, every figure measured in the same run.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Options of `orchestrator bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Fewer repetitions and sizes (under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Folder for `bench.json`.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What was measured.
    pub name: String,
    /// The median (or the single measurement).
    pub value: f64,
    /// Unit of `value`.
    pub unit: String,
    /// Interquartile range of the repetitions, same unit (0 for one measurement).
    pub spread: f64,
    /// What it is compared with, if anything.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<String>,
    /// The comparison's value, same unit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_value: Option<f64>,
    /// `value / baseline_value`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
}

impl Row {
    /// A row from repeated timings, in milliseconds.
    pub fn timing(name: impl Into<String>, samples: &[Duration]) -> Self {
        let ms: Vec<f64> = samples.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        let (median, spread) = median_iqr(&ms);
        Self {
            name: name.into(),
            value: median,
            unit: "ms".into(),
            spread,
            baseline: None,
            baseline_value: None,
            ratio: None,
        }
    }

    /// A plain measured quantity.
    pub fn quantity(name: impl Into<String>, value: f64, unit: &str) -> Self {
        Self {
            name: name.into(),
            value,
            unit: unit.into(),
            spread: 0.0,
            baseline: None,
            baseline_value: None,
            ratio: None,
        }
    }

    /// Compare with `baseline` measured (or published) as `value` in the same unit.
    pub fn against(mut self, baseline: impl Into<String>, value: f64) -> Self {
        self.baseline = Some(baseline.into());
        self.baseline_value = Some(value);
        self.ratio = Some(self.value / value);
        self
    }
}

/// Median and interquartile range.
pub fn median_iqr(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let x = p * (v.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
    };
    (q(0.5), q(0.75) - q(0.25))
}

/// Time `f` `reps` times.
pub fn repeat<T>(reps: usize, mut f: impl FnMut() -> T) -> Vec<Duration> {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed()
        })
        .collect()
}

/// Resident memory of this process in bytes (VmRSS), if the system reports it.
pub fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Random weights around the prior, as after a few learning steps.
pub fn random_weights(rng: &mut ChaCha8Rng, cells: usize, prims: usize) -> (Vec<f64>, Vec<f64>) {
    let w = (0..cells).map(|_| rng.random_range(0.2..3.0)).collect();
    let u = (0..prims).map(|_| rng.random_range(1.0..4.0)).collect();
    (w, u)
}

/// The planner rows: lattice construction and queries at the default size, and at scale.
pub fn planner_rows(quick: bool) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let set = PrimitiveSet::paper();
    let campus = CostMap::campus();
    let reps = if quick { 10 } else { 30 };
    rows.push(Row::timing(
        "lattice build, campus 64×43 (11,008 vertices)",
        &repeat(reps, || Lattice::build(&campus, &set)),
    ));
    let mut planner = Planner::new(Lattice::build(&campus, &set));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for n in [5usize, 10] {
        let tasks = draw_tasks(&mut planner, &mut rng, n, &[]).context("drawing tasks")?;
        let mut samples = Vec::new();
        for _ in 0..reps {
            let (w, u) = random_weights(&mut rng, campus.cells(), set.len());
            let t = Instant::now();
            for plan in planner.plan_many(&w, &u, &tasks)? {
                plan?;
            }
            samples.push(t.elapsed());
        }
        let paper = if n == 5 { 11_000.0 } else { 20_000.0 };
        rows.push(
            Row::timing(
                format!("query: {n} tasks under random weights (stress), campus"),
                &samples,
            )
            .against("paper's implementation", paper),
        );
    }
    // The real workload: the training tasks of a default trial under the weights its learner
    // produced (after K = 20 corrections), as Algorithm 1 plans them for the next query.
    let config = crate::config::TrialConfig::default();
    let world = crate::runner::World::load(&config)?;
    let key = crate::results::TrialKey {
        experiment: "bench".into(),
        arm: "learned".into(),
        trial: 0,
    };
    let mut state = crate::runner::start_state(&world, &config, &key, None, false)?;
    crate::runner::run_in_process(&world, &mut state, &key, None)?;
    let mut learned = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let samples = repeat(reps, || learned.plan_many(&state.w, &state.u, &state.train));
    rows.push(
        Row::timing(
            format!(
                "query: {} training tasks under learned weights (after K = {}), campus",
                state.train.len(),
                config.iterations
            ),
            &samples,
        )
        .against("paper's implementation", 20_000.0),
    );
    let side = if quick { 512 } else { 1000 };
    let big = CostMap::open(side, side)?;
    let before = resident_bytes().unwrap_or(0);
    let t = Instant::now();
    let lattice = Lattice::build(&big, &set);
    let build = t.elapsed();
    let after = resident_bytes().unwrap_or(0);
    rows.push(Row::timing(
        format!(
            "lattice build, open {side}×{side} ({} vertices)",
            lattice.num_vertices()
        ),
        &[build],
    ));
    let mut planner = Planner::new(lattice);
    let after_planner = resident_bytes().unwrap_or(0);
    rows.push(Row::quantity(
        format!("resident memory of lattice + planner, {side}×{side}"),
        (after_planner.max(after) - before) as f64 / (1u64 << 20) as f64,
        "MiB",
    ));
    let (w, u) = random_weights(&mut rng, big.cells(), set.len());
    let from = planner
        .lattice()
        .vertex(planner::Pose {
            col: 1,
            row: 1,
            heading: 0,
        })
        .context("start pose")?;
    let to = planner
        .lattice()
        .vertex(planner::Pose {
            col: side - 2,
            row: side - 2,
            heading: 3,
        })
        .context("goal pose")?;
    let samples = repeat(if quick { 1 } else { 3 }, || planner.plan(&w, &u, from, to));
    rows.push(Row::timing(
        format!("one long A* query, corner to corner, {side}×{side}"),
        &samples,
    ));
    Ok(rows)
}

/// The IPC rows: a plan request for 10 tasks with the default map's weight vector (2,759 f64)
/// and ten paths back, over iceoryx2 to the planner process and in this process; and a whole
/// default trial both ways.
pub fn ipc_rows(quick: bool) -> Result<Vec<Row>> {
    use crate::ports::PlannerPort;
    let mut rows = Vec::new();
    let config = crate::config::TrialConfig::default();
    let world = crate::runner::World::load(&config)?;
    let (cells, prims) = (world.map.cells(), world.lattice.primitives().len());
    let mut local =
        crate::local::LocalPlanner::new(Planner::shared(std::sync::Arc::clone(&world.lattice)));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut scratch = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let tasks = draw_tasks(&mut scratch, &mut rng, 10, &[]).context("drawing tasks")?;
    let (w, u) = random_weights(&mut rng, cells, prims);
    let reps = if quick { 50 } else { 300 };
    let mut children = crate::ipc::Children::start(&config, cells, prims)?;
    // warm up both (page faults, slice growth)
    for _ in 0..5 {
        children.planner.plan(&w, &u, &tasks)?;
        local.plan(&w, &u, &tasks)?;
    }
    let mut ipc = Vec::with_capacity(reps);
    let mut inproc = Vec::with_capacity(reps);
    let mut transport_us = Vec::with_capacity(reps);
    children.planner.take_compute_ms();
    for _ in 0..reps {
        let t = Instant::now();
        std::hint::black_box(children.planner.plan(&w, &u, &tasks)?);
        let wall = t.elapsed();
        ipc.push(wall);
        transport_us.push(wall.as_secs_f64() * 1e6 - children.planner.take_compute_ms() * 1e3);
        let t = Instant::now();
        std::hint::black_box(local.plan(&w, &u, &tasks)?);
        inproc.push(t.elapsed());
    }
    children.shutdown()?;
    drop(children);
    let us = |d: &[Duration]| -> Vec<f64> { d.iter().map(|x| x.as_secs_f64() * 1e6).collect() };
    let (ipc_m, ipc_s) = median_iqr(&us(&ipc));
    let (loc_m, loc_s) = median_iqr(&us(&inproc));
    rows.push(Row {
        name: "plan request, 10 tasks + 2,759 weights, over iceoryx2".into(),
        value: ipc_m,
        unit: "µs".into(),
        spread: ipc_s,
        baseline: Some("the same call in-process".into()),
        baseline_value: Some(loc_m),
        ratio: Some(ipc_m / loc_m),
    });
    let _ = loc_s;
    let (tr_m, tr_s) = median_iqr(&transport_us);
    rows.push(Row {
        name: "plan request IPC overhead (wall minus the planner's reported compute)".into(),
        value: tr_m,
        unit: "µs".into(),
        spread: tr_s,
        baseline: None,
        baseline_value: None,
        ratio: None,
    });
    // a whole default trial, over IPC and in-process
    let trials = if quick { 2 } else { 5 };
    let mut over = Vec::new();
    let mut inside = Vec::new();
    let mut share = Vec::new();
    for t in 0..trials {
        let mut c = config.clone();
        c.seed = 100 + t as u64;
        let key = crate::results::TrialKey {
            experiment: "bench".into(),
            arm: "trial".into(),
            trial: t,
        };
        let mut a = crate::runner::start_state(&world, &c, &key, None, false)?;
        let started = Instant::now();
        crate::runner::run_over_ipc(&world, &mut a, &key, None)?;
        over.push(started.elapsed());
        let total: f64 = a.records.iter().map(|r| r.total_ms).sum();
        let ipc_ms: f64 = a.records.iter().map(|r| r.ipc_ms).sum();
        share.push(100.0 * ipc_ms / total);
        let mut b = crate::runner::start_state(&world, &c, &key, None, false)?;
        let started = Instant::now();
        crate::runner::run_in_process(&world, &mut b, &key, None)?;
        inside.push(started.elapsed());
    }
    let (inside_m, _) = median_iqr(
        &inside
            .iter()
            .map(|d| d.as_secs_f64() * 1e3)
            .collect::<Vec<_>>(),
    );
    rows.push(
        Row::timing(
            "full default trial (K = 20, 10 train / 20 test) over IPC, with process start-up",
            &over,
        )
        .against("the same trial in-process", inside_m),
    );
    let (share_m, share_s) = median_iqr(&share);
    rows.push(Row {
        name: "IPC share of a trial's iterations (wall minus what the processes report computing)"
            .into(),
        value: share_m,
        unit: "%".into(),
        spread: share_s,
        baseline: None,
        baseline_value: None,
        ratio: None,
    });
    Ok(rows)
}

/// Print the table.
pub fn print_table(rows: &[Row]) {
    println!(
        "{:<62} {:>12} {:>10} {:>6}  {:>12} {:>9}",
        "benchmark", "value", "± IQR", "unit", "baseline", "ratio"
    );
    for r in rows {
        let base = r
            .baseline_value
            .map(|b| format!("{b:.3}"))
            .unwrap_or_default();
        let ratio = r.ratio.map(|x| format!("{x:.2e}")).unwrap_or_default();
        println!(
            "{:<62} {:>12.3} {:>10.3} {:>6}  {:>12} {:>9}",
            r.name, r.value, r.spread, r.unit, base, ratio
        );
        if let Some(b) = &r.baseline {
            println!("{:<62}   (baseline: {b})", "");
        }
    }
}

/// Run every benchmark, print the table and write `bench.json`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let mut rows = planner_rows(args.quick)?;
    rows.extend(ipc_rows(args.quick)?);
    print_table(&rows);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("bench.json");
    std::fs::write(&path, serde_json::to_string_pretty(&rows)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!("\nwrote {}", path.display());
    Ok(())
}
