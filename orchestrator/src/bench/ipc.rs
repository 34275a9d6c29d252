//! IPC rows: a plan request and a whole trial over iceoryx2 against in-process.
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use planner::{draw_tasks, Planner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{random_weights, Row};
use crate::trial::BatchRule;
use lfc_shared::stats::median_iqr;

/// Weight vectors of the batched-plan row (the active selection's default sample count).
const BATCH_VECTORS: usize = 32;

/// The IPC rows: a plan request for 10 tasks with the default map's weight vector (2,759 f64)
/// and ten paths back, over iceoryx2 to the planner process and in this process; one batched
/// plan request of the 10 tasks under 32 weight vectors against 32 plan requests; and a whole
/// default trial both ways.
pub fn ipc_rows(quick: bool) -> Result<Vec<Row>> {
    use crate::trial::PlannerPort;
    let mut rows = Vec::new();
    let config = crate::config::TrialConfig::default();
    let world = crate::trial::World::load(&config)?;
    let (cells, prims) = (world.map.cells(), world.lattice.primitives().len());
    let mut local = crate::trial::local::LocalPlanner::new(Planner::shared(std::sync::Arc::clone(
        &world.lattice,
    )));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut scratch = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let tasks = draw_tasks(&mut scratch, &mut rng, 10, &[]).context("drawing tasks")?;
    let (w, u) = random_weights(&mut rng, cells, prims);
    let reps = if quick { 50 } else { 300 };
    let mut children = crate::trial::ipc::Children::start(&config, cells, prims)?;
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
    // the active selection's batched request against the same plans one PLAN per vector
    let vectors: Vec<(Vec<f64>, Vec<f64>)> = (0..BATCH_VECTORS)
        .map(|_| random_weights(&mut rng, cells, prims))
        .collect();
    let weights: Vec<(&[f64], &[f64])> = vectors
        .iter()
        .map(|(w, u)| (w.as_slice(), u.as_slice()))
        .collect();
    children
        .planner
        .plan_batch(&weights, &tasks, BatchRule::EveryPair, &[])?;
    let batch_reps = if quick { 3 } else { 10 };
    let (mut batched, mut singly) = (Vec::new(), Vec::new());
    for _ in 0..batch_reps {
        let t = Instant::now();
        let b = std::hint::black_box(children.planner.plan_batch(
            &weights,
            &tasks,
            BatchRule::EveryPair,
            &[],
        )?);
        batched.push(t.elapsed());
        let t = Instant::now();
        for (v, (w, u)) in weights.iter().enumerate() {
            let one = children.planner.plan(w, u, &tasks)?;
            if one.iter().zip(&b[v]).any(|(a, p)| a.vertices != p.vertices) {
                anyhow::bail!("a batched plan differs from the same plan requested alone");
            }
        }
        singly.push(t.elapsed());
    }
    let one_by_one = Row::timing(
        format!("{BATCH_VECTORS} plan requests of 10 tasks, one weight vector each, over iceoryx2"),
        &singly,
    );
    rows.push(
        Row::timing(
            format!(
                "batched plan request, 10 tasks × {BATCH_VECTORS} weight vectors, over iceoryx2"
            ),
            &batched,
        )
        .against("one request per vector", one_by_one.value),
    );
    rows.push(one_by_one);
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
        let (wall, key, a) = super::trial_over_ipc(&world, &config, "trial", t)?;
        over.push(wall);
        let total: f64 = a.records.iter().map(|r| r.total_ms).sum();
        let ipc_ms: f64 = a.records.iter().map(|r| r.ipc_ms).sum();
        share.push(100.0 * ipc_ms / total);
        let mut b = crate::runner::start_state(&world, &a.config, &key, None, false)?;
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
