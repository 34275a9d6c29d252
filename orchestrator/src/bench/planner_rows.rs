//! Planner rows: lattice construction and queries at the default size and at scale.
use std::time::Instant;

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{random_weights, repeat, resident_bytes, LearnedTrial, Row};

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
