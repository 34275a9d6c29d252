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
    /// Python with numpy, scipy, networkx and cvxpy for the peer comparison
    /// (`../shared/peer/peer.py`); without it the peer rows are skipped with a message.
    #[arg(long, default_value = ".venv-peer/bin/python")]
    pub peer_python: PathBuf,
    /// Python with the `lfc_user` package (`python/`) for the Python-user rows; without it they
    /// are skipped with a message.
    #[arg(long, default_value = "python/.venv/bin/python")]
    pub user_python: PathBuf,
    /// Internal: measure one size of the scaling benchmark in this process and print it as JSON
    /// (the parent runs each size in its own process, so each peak memory is its own).
    #[arg(long, hide = true)]
    pub scaling_case: Option<usize>,
    /// Internal: serve the iceoryx2 side of the transport benchmark for this run id.
    #[arg(long, hide = true)]
    pub iox_server: Option<String>,
    /// Internal: serve the Unix-socket side of the transport benchmark at this path.
    #[arg(long, hide = true)]
    pub uds_server: Option<PathBuf>,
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

/// A `kB` field of `/proc/self/status` (`VmRSS`, `VmHWM`, …) in bytes, if the system reports it.
pub fn proc_status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status
        .lines()
        .find(|l| l.strip_prefix(field).is_some_and(|r| r.starts_with(':')))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resident memory of this process in bytes (VmRSS), if the system reports it.
pub fn resident_bytes() -> Option<u64> {
    proc_status_bytes("VmRSS")
}

/// A default trial run in-process: the real workload the query and QP rows are measured on.
pub struct LearnedTrial {
    /// Its map and lattice.
    pub world: crate::runner::World,
    /// Its final state: tasks, corrections and learned weights.
    pub state: crate::trial::TrialState,
}

impl LearnedTrial {
    /// Run the default trial (K = 20, 10 training and 20 test tasks, optimal user).
    pub fn run() -> Result<Self> {
        let config = crate::config::TrialConfig::default();
        let world = crate::runner::World::load(&config)?;
        let key = crate::results::TrialKey {
            experiment: "bench".into(),
            arm: "learned".into(),
            trial: 0,
        };
        let mut state = crate::runner::start_state(&world, &config, &key, None, false)?;
        crate::runner::run_in_process(&world, &mut state, &key, None)?;
        Ok(Self { world, state })
    }
}

/// Random weights around the prior, as after a few learning steps.
pub fn random_weights(rng: &mut ChaCha8Rng, cells: usize, prims: usize) -> (Vec<f64>, Vec<f64>) {
    let w = (0..cells).map(|_| rng.random_range(0.2..3.0)).collect();
    let u = (0..prims).map(|_| rng.random_range(1.0..4.0)).collect();
    (w, u)
}

/// The planner rows: lattice construction and queries at the default size, and at scale.
pub fn planner_rows(quick: bool, trial: &LearnedTrial) -> Result<Vec<Row>> {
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
    let (world, state, config) = (&trial.world, &trial.state, &trial.state.config);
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

/// The Python user rows: the requests of one iteration (CORRECT of a presented path, SCORE of
/// it and the correction, SCORE of all 30 paths of the default trial) answered by the example
/// `python/examples/lazy_user.py` on `lfc_user`, against `user_sim` with the same hidden
/// weights; wall time, and wall time minus what the user reports computing (the cost of the
/// transport and of the user package's reading and writing).
pub fn python_user_rows(args: &BenchArgs) -> Result<Vec<Row>> {
    use crate::config::UserSpec;
    use crate::ports::{PlannerPort, UserAnswer, UserPort};
    let python = &args.user_python;
    let lazy = PathBuf::from("python/examples/lazy_user.py");
    if !python.exists() || !lazy.exists() {
        crate::outln!(
            "skipping the Python user rows: {} or {} is missing (run from the checkout; the README's test command makes the venv)",
            python.display(),
            lazy.display()
        )?;
        return Ok(Vec::new());
    }
    let config = crate::config::TrialConfig::default();
    let world = crate::runner::World::load(&config)?;
    let (cells, prims) = (world.map.cells(), world.lattice.primitives().len());
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let weights = args.out.join("python_user_weights.csv");
    let w_star =
        super::preferences::hidden_cell_weights(&world.map, config.seed, config.constraints)?;
    user_sim::grid::write_grid_file(&weights, &w_star, world.map.width())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut planner =
        crate::local::LocalPlanner::new(Planner::shared(std::sync::Arc::clone(&world.lattice)));
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut scratch = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let tasks = draw_tasks(&mut scratch, &mut rng, config.train + config.test, &[])
        .context("drawing tasks")?;
    let (w, u) = (vec![1.0; cells], vec![1.0; prims]);
    let paths: Vec<Vec<u32>> = planner
        .plan(&w, &u, &tasks)?
        .into_iter()
        .map(|p| p.vertices)
        .collect();
    let reps = if args.quick { 30 } else { 200 };
    let mut measured = Vec::new();
    for (label, spec, preferences) in [
        (
            "Python lfc_user (lazy_user.py)",
            UserSpec::Command(format!(
                "{} {} --weights {}",
                python.display(),
                lazy.display(),
                weights.display()
            )),
            None,
        ),
        (
            "Rust user_sim",
            UserSpec::Simulated("optimal".into()),
            Some(weights.display().to_string()),
        ),
    ] {
        let mut c = config.clone();
        c.user = spec;
        c.preferences = preferences;
        let mut children = crate::ipc::Children::start(&c, cells, prims)?;
        let mut walls = Vec::with_capacity(reps);
        let mut overheads = Vec::with_capacity(reps);
        for r in 0..reps + 5 {
            let k = r % 20 + 1;
            let task = tasks[k % config.train];
            let presented = &paths[k % config.train];
            let t = Instant::now();
            let answer = children.user.correct(k, task, presented, &w, &u)?;
            let q = match answer {
                Ok(UserAnswer::Correction(q)) => q,
                _ => presented.clone(),
            };
            children
                .user
                .score(&[task, task], &[presented.clone(), q])?;
            children.user.score(&tasks, &paths)?;
            let wall = t.elapsed();
            let compute_ms = children.user.take_compute_ms();
            if r >= 5 {
                // the first iterations warm up (page faults, slice growth, caches)
                walls.push(wall.as_secs_f64() * 1e6);
                overheads.push(wall.as_secs_f64() * 1e6 - compute_ms * 1e3);
            }
        }
        children.shutdown()?;
        measured.push((label, median_iqr(&walls), median_iqr(&overheads)));
    }
    let (py, rust) = (&measured[0], &measured[1]);
    let row = |what: &str, (value, spread): (f64, f64), baseline: f64| {
        Row {
            spread,
            ..Row::quantity(format!("{what}, {}", py.0), value, "µs")
        }
        .against(rust.0, baseline)
    };
    Ok(vec![
        row(
            "user requests of one iteration (CORRECT + 2 SCORE of 30 paths)",
            py.1,
            rust.1 .0,
        ),
        row(
            "  of which transport and protocol (wall minus the user's reported compute)",
            py.2,
            rust.2 .0,
        ),
    ])
}

/// The QP rows: the corrections of a real default trial, learned by `dual` and by `clarabel`
/// (the whole sequence, factorisation included), against the paper's 9 s per solve.
pub fn qp_rows(quick: bool, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let (world, state, config) = (&trial.world, &trial.state, &trial.state.config);
    let rows: Vec<learner::Correction> = state
        .pairs
        .iter()
        .map(|p| {
            learner::Correction::new(
                p.presented_features.clone(),
                p.corrected_features.clone(),
                config.margin.for_cost(p.presented_cost),
            )
        })
        .collect();
    let n = rows.len();
    let sequence = |method: learner::Method| -> Result<Duration> {
        let t = Instant::now();
        let mut up = learner::new_update(method, world.shape(), config.lambda)?;
        for r in &rows {
            up.push(r)?;
        }
        Ok(t.elapsed())
    };
    let reps = if quick { 3 } else { 11 };
    let dual: Vec<Duration> = (0..reps)
        .map(|_| sequence(learner::Method::Dual))
        .collect::<Result<_>>()?;
    let clar: Vec<Duration> = (0..reps.min(5))
        .map(|_| sequence(learner::Method::Clarabel))
        .collect::<Result<_>>()?;
    let clar_row = Row::timing(
        format!("QP: {n}-correction sequence of a real trial, clarabel"),
        &clar,
    );
    let dual_row = Row::timing(
        format!("QP: {n}-correction sequence of a real trial, dual"),
        &dual,
    )
    .against("clarabel, same sequence", clar_row.value);
    let per_solve = Row::quantity(
        "QP: one solve with dual (sequence / corrections)",
        dual_row.value / n.max(1) as f64,
        "ms",
    )
    .against("paper's implementation, 9 s per solve", 9_000.0);
    Ok(vec![dual_row, clar_row, per_solve])
}

/// Synthetic correction rows for a `w × h` map: presented paths along one row, corrections
/// along a row two cells away and back (the shape of real corrections, without planning them).
/// Presented paths lie on rows `4k`, corrections on rows `4k + 1` and `4k + 2`, so a hidden
/// weight vector that penalises the former satisfies every row: the sequence is feasible.
fn synthetic_rows(w: usize, h: usize, n: usize, rng: &mut ChaCha8Rng) -> Vec<learner::Correction> {
    let len = (w / 3).max(2);
    (0..n)
        .map(|_| {
            let y = 4 * rng.random_range(0..(h.saturating_sub(3) / 4).max(1));
            let x0 = rng.random_range(0..w.saturating_sub(len).max(1));
            let cells = |row: usize| -> Vec<(u32, f64)> {
                (x0..(x0 + len).min(w))
                    .map(|x| ((row * w + x) as u32, 1.0))
                    .collect()
            };
            let mut q = cells((y + 2).min(h - 1));
            q.push((((y + 1).min(h - 1) * w + x0) as u32, 1.0));
            let q = planner::lattice::merge_cells(q);
            let mut motion_p = vec![0.0; 7];
            motion_p[0] = len as f64;
            let mut motion_q = motion_p.clone();
            motion_q[1] = 1.57;
            motion_q[4] = 1.57;
            learner::Correction::new(
                planner::PathFeatures {
                    env: cells(y),
                    motion: motion_p,
                },
                planner::PathFeatures {
                    env: q,
                    motion: motion_q,
                },
                3.0,
            )
        })
        .collect()
}

/// Scaling rows: lattice build, one long A* query and a 20-step `dual` sequence on square maps
/// of growing size, with resident memory; the fitted growth exponent of each; and the log-log
/// plot `bench_scaling.png`.
pub fn scaling_rows(quick: bool, out: &std::path::Path) -> Result<Vec<Row>> {
    let sides: &[usize] = if quick {
        &[64, 128, 256]
    } else {
        &[64, 128, 256, 512, 1000]
    };
    let mut rows = Vec::new();
    let mut series: Vec<(&str, Vec<(f64, f64)>)> = vec![
        ("lattice build", vec![]),
        ("one A* query", vec![]),
        ("20-step dual QP", vec![]),
    ];
    let exe = std::env::current_exe().context("locating this executable")?;
    for &side in sides {
        let output = std::process::Command::new(&exe)
            .args(["--quiet", "bench", "--scaling-case", &side.to_string()])
            .output()
            .context("running a scaling case")?;
        if !output.status.success() {
            anyhow::bail!(
                "scaling case {side} failed ({}): {}",
                output.status,
                String::from_utf8_lossy(&output.stderr)
            );
        }
        let v: serde_json::Value = serde_json::from_slice(&output.stdout)
            .with_context(|| format!("scaling case {side}: not JSON"))?;
        let num = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
        let tag = format!(
            "{}×{} ({}, {} cells)",
            num("width"),
            num("height"),
            v.get("source").and_then(|x| x.as_str()).unwrap_or("?"),
            num("cells")
        );
        let ms = |k: &str| Duration::from_secs_f64(num(k) / 1e3);
        rows.push(Row::timing(
            format!("scaling: lattice build, {tag}"),
            &[ms("build_ms")],
        ));
        rows.push(Row::timing(
            format!("scaling: one A* query, {tag}"),
            &[ms("query_ms")],
        ));
        rows.push(Row::timing(
            format!("scaling: 20-step dual QP, synthetic rows, {tag}"),
            &[ms("qp_ms")],
        ));
        rows.push(Row::quantity(
            format!("scaling: peak resident memory of the case, {tag}"),
            num("peak_mib"),
            "MiB",
        ));
        for (k, key) in ["build_ms", "query_ms", "qp_ms"].into_iter().enumerate() {
            series[k].1.push((num("cells"), num(key)));
        }
    }
    for (name, pts) in &series {
        rows.push(Row::quantity(
            format!("scaling: fitted growth exponent of {name} (time ∝ cells^k)"),
            fit_exponent(pts),
            "",
        ));
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if let Err(e) = crate::figures::scaling_plot(&out.join("bench_scaling.png"), &series) {
        tracing::warn!("bench_scaling.png not drawn: {e:#}");
    }
    Ok(rows)
}

/// One size of the scaling benchmark, measured in this process: build, one A* query, a 20-step
/// `dual` sequence, and the process's peak resident memory, as JSON on stdout.
pub fn scaling_case(side: usize) -> Result<()> {
    let set = PrimitiveSet::paper();
    let mut rng = ChaCha8Rng::seed_from_u64(9 + side as u64);
    // The real Berlin street map, downsampled or upsampled to the side; else an open map.
    let (map, source) = match lfc_shared::testkit::shared_map("Berlin_1_256.map") {
        Some(p) => {
            let path = p.display().to_string();
            let m = match side {
                64 => CostMap::load(&path, 4)?,
                128 => CostMap::load(&path, 2)?,
                256 => CostMap::load(&path, 1)?,
                s => CostMap::load(&path, 1)?.upsample(s.div_ceil(256))?,
            };
            (m, "Berlin_1_256")
        }
        None => (CostMap::open(side, side)?, "open"),
    };
    let cells = map.cells();
    let t = Instant::now();
    let lattice = Lattice::build(&map, &set);
    let build = t.elapsed();
    let mut planner = Planner::new(lattice);
    let tasks = draw_tasks(&mut planner, &mut rng, 1, &[]).context("drawing a task")?;
    let (w, u) = random_weights(&mut rng, cells, set.len());
    let t = Instant::now();
    planner.plan(&w, &u, tasks[0].start, tasks[0].goal)?;
    let query = t.elapsed();
    let shape = learner::QpShape {
        width: map.width(),
        height: map.height(),
        primitives: set.len(),
    };
    let qp_rows = synthetic_rows(map.width(), map.height(), 20, &mut rng);
    let t = Instant::now();
    let mut up = learner::new_update(learner::Method::Dual, shape, 0.5)?;
    for r in &qp_rows {
        up.push(r)?;
    }
    let qp = t.elapsed();
    let peak = proc_status_bytes("VmHWM").map_or(f64::NAN, |b| b as f64 / (1u64 << 20) as f64);
    crate::outln!(
        "{}",
        serde_json::json!({
            "width": map.width(), "height": map.height(), "cells": cells, "source": source,
            "build_ms": build.as_secs_f64() * 1e3, "query_ms": query.as_secs_f64() * 1e3,
            "qp_ms": qp.as_secs_f64() * 1e3, "peak_mib": peak,
        })
    )?;
    Ok(())
}

/// The peer rows: `../shared/peer/peer.py` (networkx A*, cvxpy) run in the same run on the same
/// lattice size, beside our figures for the same work.
pub fn peer_rows(args: &BenchArgs, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let Some(peer_dir) = lfc_shared::testkit::shared_map("SOURCES.md")
        .and_then(|p| p.parent().and_then(|d| d.parent()).map(|d| d.join("peer")))
    else {
        return Ok(Vec::new());
    };
    let script = peer_dir.join("peer.py");
    let python = &args.peer_python;
    let ok = std::process::Command::new(python)
        .args(["-c", "import numpy, scipy, networkx, cvxpy"])
        .stderr(std::process::Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok || !script.exists() {
        crate::outln!(
            "peer rows skipped: {} cannot import numpy, scipy, networkx and cvxpy (set up with `python3 -m venv .venv-peer && .venv-peer/bin/pip install numpy scipy networkx cvxpy`, or pass --peer-python)",
            python.display()
        )?;
        return Ok(Vec::new());
    }
    let reps = if args.quick { "1" } else { "3" };
    let mut cmd = std::process::Command::new(python);
    cmd.arg(&script)
        .args(["--reps", reps, "--solvers", "CLARABEL,OSQP"]);
    if args.quick {
        cmd.arg("--no-seq");
    }
    let out = cmd.output().context("running peer.py")?;
    if !out.status.success() {
        anyhow::bail!(
            "peer.py failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let json = text
        .lines()
        .find_map(|l| l.strip_prefix("JSON "))
        .context("peer.py printed no JSON line")?;
    let v: serde_json::Value = serde_json::from_str(json).context("peer.py's JSON")?;
    let get = |path: &[&str]| -> Option<f64> {
        let mut x = &v;
        for k in path {
            x = x.get(k)?;
        }
        x.as_f64()
    };
    // Ours on the same instance shape: an open 64 × 43 map, peer.py's weight ranges.
    let set = PrimitiveSet::paper();
    let open = CostMap::open(64, 43)?;
    let mut rows = Vec::new();
    let builds = repeat(20, || Lattice::build(&open, &set));
    if let Some(p) = get(&["lattice", "total_s"]) {
        rows.push(
            Row::timing("peer: lattice build, open 64×43", &builds)
                .against("peer.py (numpy/scipy/networkx)", p * 1e3),
        );
    }
    let mut planner = Planner::new(Lattice::build(&open, &set));
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let tasks = draw_tasks(&mut planner, &mut rng, 10, &[])?;
    let mut samples = Vec::new();
    for _ in 0..20 {
        let w: Vec<f64> = (0..open.cells())
            .map(|_| rng.random_range(0.5..1.5))
            .collect();
        let u: Vec<f64> = (0..set.len()).map(|_| rng.random_range(1.0..2.0)).collect();
        let t = Instant::now();
        for p in planner.plan_many(&w, &u, &tasks)? {
            p?;
        }
        samples.push(t.elapsed());
    }
    if let Some(p) = get(&["query", "query_astar_s"]) {
        rows.push(
            Row::timing(
                "peer: query, edge costs + 10 A* searches, open 64×43",
                &samples,
            )
            .against("peer.py (networkx A*)", p * 1e3),
        );
    }
    if let Some(p) = get(&["qp_seq", "total_s"]) {
        let ours = qp_rows(true, trial)?.into_iter().next();
        if let Some(ours) = ours {
            rows.push(
                Row {
                    name: "peer: QP 20-step sequence (ours: a real trial's corrections, dual)"
                        .into(),
                    ..ours
                }
                .against("peer.py (cvxpy, default solver)", p * 1e3),
            );
        }
    }
    Ok(rows)
}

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

/// Least-squares slope of log(y) over log(x).
pub fn fit_exponent(pts: &[(f64, f64)]) -> f64 {
    let l: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let n = l.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (
        l.iter().map(|p| p.0).sum::<f64>() / n,
        l.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = l.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// Print the table.
pub fn print_table(rows: &[Row]) -> std::io::Result<()> {
    crate::outln!(
        "{:<62} {:>12} {:>10} {:>6}  {:>12} {:>9}",
        "benchmark",
        "value",
        "± IQR",
        "unit",
        "baseline",
        "ratio"
    )?;
    for r in rows {
        let base = r
            .baseline_value
            .map(|b| format!("{b:.3}"))
            .unwrap_or_default();
        let ratio = r.ratio.map(|x| format!("{x:.2e}")).unwrap_or_default();
        crate::outln!(
            "{:<62} {:>12.3} {:>10.3} {:>6}  {:>12} {:>9}",
            r.name,
            r.value,
            r.spread,
            r.unit,
            base,
            ratio
        )?;
        if let Some(b) = &r.baseline {
            crate::outln!("{:<62}   (baseline: {b})", "")?;
        }
    }
    Ok(())
}

/// Run every benchmark, print the table and write `bench.json`.
pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(side) = args.scaling_case {
        return scaling_case(side);
    }
    if let Some(run) = &args.iox_server {
        let run = lfc_shared::RunId::new(run).map_err(crate::exit::input)?;
        return lfc_shared::transport_bench::iox_server(&run).map_err(|e| anyhow::anyhow!("{e}"));
    }
    if let Some(path) = &args.uds_server {
        return lfc_shared::transport_bench::uds_server(path).map_err(|e| anyhow::anyhow!("{e}"));
    }
    let trial = LearnedTrial::run().context("running the default trial the rows measure on")?;
    let mut rows = planner_rows(args.quick, &trial)?;
    rows.extend(qp_rows(args.quick, &trial)?);
    rows.extend(ipc_rows(args.quick)?);
    rows.extend(transport_rows(args.quick)?);
    rows.extend(scaling_rows(args.quick, &args.out)?);
    rows.extend(peer_rows(args, &trial)?);
    rows.extend(python_user_rows(args)?);
    if !args.quick {
        // the whole paper reproduction, as users run it
        let started = Instant::now();
        let exe = std::env::current_exe().context("locating this executable")?;
        let dir = args.out.join("reproduction");
        let status = std::process::Command::new(exe)
            .args([
                "--quiet",
                "experiment",
                "--preset",
                "all",
                "--trials",
                "24",
                "--jobs",
                "2",
                "--overwrite",
                "--out",
            ])
            .arg(&dir)
            .stdout(std::process::Stdio::null())
            .status()
            .context("running the paper reproduction")?;
        if !status.success() {
            anyhow::bail!("the paper reproduction failed: {status}");
        }
        rows.push(Row::timing(
            "paper reproduction: 3 experiments, 168 trials, --jobs 2",
            &[started.elapsed()],
        ));
    }
    print_table(&rows)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("bench.json");
    std::fs::write(&path, serde_json::to_string_pretty(&rows)?)
        .with_context(|| format!("writing {}", path.display()))?;
    crate::outln!("\nwrote {}", path.display())?;
    Ok(())
}
