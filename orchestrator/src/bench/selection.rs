//! Active-selection rows: what choosing a task costs per iteration with 32 weight samples and a
//! pool of 40 candidates (the learner's sampling, the planner's batched plans), and the batched
//! plans against the same plans one weight vector at a time. In-process: the work the learner
//! and planner do for `SAMPLE` and `PLAN_BATCH`, without the transport.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Result;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{LearnedTrial, Row};

/// Samples and pool size of the rows (the setting).
const SAMPLES: usize = 32;
const POOL: usize = 40;
/// The per-iteration target of the selection overhead.
const TARGET_MS: f64 = 50.0;

/// The rows, on the corrections of the default trial.
pub fn selection_rows(quick: bool, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let (world, state, config) = (&trial.world, &trial.state, &trial.state.config);
    let corrections = trial.corrections();
    let reps = if quick { 2 } else { 5 };
    // The sampler as a trial uses it: one request after each correction, in order (what it
    // keeps of the Hessian's factor serves the later ones); the row times the request of the
    // last iteration, with all the trial's corrections.
    let mut set = None;
    let sampling: Vec<Duration> = (0..reps)
        .map(|_| {
            let mut sampler = learner::Sampler::new(world.shape(), config.lambda);
            let mut last = Duration::ZERO;
            for (k, c) in corrections.iter().enumerate() {
                sampler.push(c);
                let t = Instant::now();
                let s = sampler.sample(SAMPLES, k as u64, learner::DEFAULT_SAMPLE_SCALE)?;
                last = t.elapsed();
                set = Some(s);
            }
            Ok(last)
        })
        .collect::<Result<_>>()?;
    // The same request of a fresh sampler given every correction at once (a resumed trial's
    // first), after the request that factors the Hessian.
    let fresh: Vec<Duration> = (0..reps)
        .map(|r| {
            let mut sampler = learner::Sampler::new(world.shape(), config.lambda);
            corrections.iter().for_each(|c| sampler.push(c));
            sampler.sample(1, 0, learner::DEFAULT_SAMPLE_SCALE)?;
            let t = Instant::now();
            sampler.sample(SAMPLES, r as u64, learner::DEFAULT_SAMPLE_SCALE)?;
            Ok(t.elapsed())
        })
        .collect::<Result<_>>()?;
    let set = set.ok_or_else(|| anyhow::anyhow!("no samples drawn"))?;
    let mut single = planner::Planner::shared(Arc::clone(&world.lattice));
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let pool = planner::draw_tasks(&mut single, &mut rng, POOL, &state.test)?;
    let (n, m) = (world.lattice.cells(), world.lattice.primitives().len());
    let weights: Vec<(&[f64], &[f64])> = (0..set.drawn)
        .map(|s| (&set.w[s * n..(s + 1) * n], &set.u[s * m..(s + 1) * m]))
        .collect();
    let mut batch = planner::BatchPlanner::new(Arc::clone(&world.lattice));
    let batched: Vec<Duration> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            batch.plan(&weights, &pool)?;
            Ok(t.elapsed())
        })
        .collect::<Result<_>>()?;
    let one_by_one: Vec<Duration> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for (w, u) in &weights {
                single.plan_many(w, u, &pool)?;
            }
            Ok(t.elapsed())
        })
        .collect::<Result<_>>()?;
    // Where the batched plans' time goes: pricing the edges of every vector, and how many of
    // the (sample, task) pairs keep the current path optimal (the only pairs a search that
    // stops once it proves the current path optimal could cut short).
    let lattice = &world.lattice;
    let (mut costs, mut least) = (vec![Vec::new(); weights.len()], Vec::new());
    let pricing: Vec<Duration> = (0..reps + 1)
        .map(|_| {
            let t = Instant::now();
            planner::price_edges_many(lattice, &weights, &mut costs, &mut least);
            std::hint::black_box((&costs, &least));
            t.elapsed()
        })
        .skip(1) // the first fills fresh buffers; a batch keeps its own between requests
        .collect();
    let current = single.plan_many(&state.w, &state.u, &pool)?;
    let plans = batch.plan(&weights, &pool)?;
    let (mut same, mut pairs, mut expanded) = (0usize, 0usize, 0usize);
    for vector in &plans {
        for (p, c) in vector.iter().zip(&current) {
            if let (Ok(p), Ok(c)) = (p, c) {
                pairs += 1;
                expanded += p.expanded;
                same += usize::from(p.path.as_ref() == Some(&c.vertices));
            }
        }
    }
    let pairs = pairs.max(1);
    // max-regret's batch: only the pairs that could hold the largest regret of the current paths
    let references: Vec<&[planner::VertexId]> = current
        .iter()
        .map(|c| c.as_ref().map(|c| c.vertices.as_slice()).unwrap_or(&[]))
        .collect();
    let regret: Vec<Duration> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            batch.plan_max_regret(&weights, &pool, &references)?;
            Ok(t.elapsed())
        })
        .collect::<Result<_>>()?;
    let (mut left, mut regret_expanded) = (0usize, 0usize);
    for p in batch
        .plan_max_regret(&weights, &pool, &references)?
        .iter()
        .flatten()
    {
        let p = p.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
        left += usize::from(p.path.is_none());
        regret_expanded += p.expanded;
    }
    // disagreement's batch: whether each sample prefers another path to the current one
    let disagreement: Vec<Duration> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            batch.plan_disagreement(&weights, &pool, &references)?;
            Ok(t.elapsed())
        })
        .collect::<Result<_>>()?;
    let (mut searched, mut disagreement_expanded) = (0usize, 0usize);
    for p in batch
        .plan_disagreement(&weights, &pool, &references)?
        .iter()
        .flatten()
    {
        let p = p.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
        searched += usize::from(p.expanded > 0);
        disagreement_expanded += p.expanded;
    }
    let pricing_row = Row::timing(
        format!(
            "selection: edge costs of {SAMPLES} vectors at once (part of the batched plans, {} threads)",
            rayon::current_num_threads()
        ),
        &pricing,
    );
    let agree_row = Row::quantity(
        "selection: sample-task pairs whose optimal path is the current one",
        100.0 * same as f64 / pairs as f64,
        "%",
    );
    let expanded_row = Row::quantity(
        format!(
            "selection: vertices expanded per search (of {})",
            lattice.num_vertices()
        ),
        expanded as f64 / pairs as f64,
        "",
    );
    let sample_row = Row::timing(
        format!(
            "selection: {SAMPLES} weight samples at the last of a real trial's {} iterations (perturb-and-MAP)",
            state.pairs.len()
        ),
        &sampling,
    );
    let fresh_row = Row::timing(
        format!(
            "selection: the same, a fresh sampler given the {} corrections at once",
            state.pairs.len()
        ),
        &fresh,
    );
    let loose = Row::timing(
        format!("selection: {POOL} pool tasks under {SAMPLES} samples, one vector at a time"),
        &one_by_one,
    );
    let batch_row = Row::timing(
        format!(
            "selection: {POOL} pool tasks under {SAMPLES} samples, batched ({} threads)",
            rayon::current_num_threads()
        ),
        &batched,
    )
    .against("one vector at a time", loose.value);
    let regret_row = Row::timing(
        format!(
            "selection: max-regret's batch, {POOL} pool tasks under {SAMPLES} samples, pruned ({} threads)",
            rayon::current_num_threads()
        ),
        &regret,
    )
    .against("every pair", batch_row.value);
    let left_row = Row::quantity(
        "selection: max-regret's pairs left unplanned (regret proven below the largest)",
        100.0 * left as f64 / pairs as f64,
        "%",
    );
    let regret_expanded_row = Row::quantity(
        "selection: max-regret's vertices expanded per pair",
        regret_expanded as f64 / pairs as f64,
        "",
    );
    let disagreement_row = Row::timing(
        format!(
            "selection: disagreement's batch, {POOL} pool tasks under {SAMPLES} samples, first cheaper paths ({} threads)",
            rayon::current_num_threads()
        ),
        &disagreement,
    )
    .against("every pair", batch_row.value);
    let searched_row = Row::quantity(
        "selection: disagreement's pairs searched (no known path cheaper than the current one)",
        100.0 * searched as f64 / pairs as f64,
        "%",
    );
    let disagreement_expanded_row = Row::quantity(
        "selection: disagreement's vertices expanded per pair",
        disagreement_expanded as f64 / pairs as f64,
        "",
    );
    let overhead = Row::quantity(
        "selection: overhead per iteration, disagreement (samples + its batch)",
        sample_row.value + disagreement_row.value,
        "ms",
    )
    .against("target", TARGET_MS);
    let regret_overhead = Row::quantity(
        "selection: overhead per iteration, max-regret (samples + pruned batch)",
        sample_row.value + regret_row.value,
        "ms",
    )
    .against("target", TARGET_MS);
    Ok(vec![
        sample_row,
        fresh_row,
        batch_row,
        loose,
        pricing_row,
        agree_row,
        expanded_row,
        regret_row,
        left_row,
        regret_expanded_row,
        disagreement_row,
        searched_row,
        disagreement_expanded_row,
        overhead,
        regret_overhead,
    ])
}
