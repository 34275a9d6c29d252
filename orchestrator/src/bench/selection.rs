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
    let mut last_sampler = None;
    let sampling: Vec<Duration> = (0..reps)
        .map(|_| {
            let mut sampler = learner::Sampler::new(world.shape(), config.lambda);
            let mut last = Duration::ZERO;
            for (k, c) in corrections.iter().enumerate() {
                sampler.push(c);
                let t = Instant::now();
                sampler.sample(SAMPLES, k as u64, learner::DEFAULT_SAMPLE_SCALE)?;
                last = t.elapsed();
            }
            last_sampler = Some(sampler);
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
    // The batches' work depends on the samples (max-regret's most: its largest regret sets how
    // far each proof must go), so their rows are over several sample sets of that sampler.
    let mut sampler = last_sampler.ok_or_else(|| anyhow::anyhow!("no trial corrections"))?;
    let sets: Vec<learner::SampleSet> = (0..if quick { 4 } else { 8 })
        .map(|i| {
            sampler
                .sample(SAMPLES, 1000 + i, learner::DEFAULT_SAMPLE_SCALE)
                .map_err(anyhow::Error::from)
        })
        .collect::<Result<_>>()?;
    let mut single = planner::Planner::shared(Arc::clone(&world.lattice));
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let pool = planner::draw_tasks(&mut single, &mut rng, POOL, &state.test)?;
    let current = single.plan_many(&state.w, &state.u, &pool)?;
    let references: Vec<&[planner::VertexId]> = current
        .iter()
        .map(|c| c.as_ref().map(|c| c.vertices.as_slice()).unwrap_or(&[]))
        .collect();
    let (n, m) = (world.lattice.cells(), world.lattice.primitives().len());
    let lattice = &world.lattice;
    let mut batch = planner::BatchPlanner::new(Arc::clone(lattice));
    let (mut batched, mut one_by_one, mut pricing) = (Vec::new(), Vec::new(), Vec::new());
    let (mut regret, mut disagreement) = (Vec::new(), Vec::new());
    let mut counts = Counts::default();
    let (mut costs, mut least) = (Vec::new(), Vec::new());
    for (i, set) in sets.iter().enumerate() {
        let weights: Vec<(&[f64], &[f64])> = (0..set.drawn)
            .map(|s| (&set.w[s * n..(s + 1) * n], &set.u[s * m..(s + 1) * m]))
            .collect();
        // each batch once before it is timed (its buffers filled)
        let plans = batch.plan(&weights, &pool)?;
        let pruned = batch.plan_max_regret(&weights, &pool, &references)?;
        let answered = batch.plan_disagreement(&weights, &pool, &references)?;
        counts.add(&plans, &pruned, &answered, &current)?;
        for _ in 0..reps {
            batched.push(timed(|| batch.plan(&weights, &pool).map(drop))?);
            regret.push(timed(|| {
                batch
                    .plan_max_regret(&weights, &pool, &references)
                    .map(drop)
            })?);
            disagreement.push(timed(|| {
                batch
                    .plan_disagreement(&weights, &pool, &references)
                    .map(drop)
            })?);
        }
        // Where the batched plans' time goes: pricing the edges of every vector (the first
        // pricing fills fresh buffers; a batch keeps its own between requests).
        costs.resize_with(weights.len(), Vec::new);
        planner::price_edges_many(lattice, &weights, &mut costs, &mut least);
        for _ in 0..reps {
            pricing.push(timed(|| {
                planner::price_edges_many(lattice, &weights, &mut costs, &mut least);
                Ok::<_, planner::PlanError>(())
            })?);
        }
        // the same plans one vector at a time, on the first set (the slow reference)
        if i == 0 {
            for _ in 0..reps {
                one_by_one.push(timed(|| {
                    weights
                        .iter()
                        .try_for_each(|(w, u)| single.plan_many(w, u, &pool).map(drop))
                })?);
            }
        }
    }
    let pairs = counts.pairs.max(1) as f64;
    let per_pair = |x: usize| x as f64 / pairs;
    let percent = |x: usize| 100.0 * x as f64 / pairs;
    let sets_note = format!("{} sample sets", sets.len());
    let pricing_row = Row::timing(
        format!(
            "selection: edge costs of {SAMPLES} vectors at once (part of the batched plans, {} threads)",
            rayon::current_num_threads()
        ),
        &pricing,
    );
    let agree_row = Row::quantity(
        "selection: sample-task pairs whose optimal path is the current one",
        percent(counts.same),
        "%",
    );
    let expanded_row = Row::quantity(
        format!(
            "selection: vertices expanded per search (of {})",
            lattice.num_vertices()
        ),
        per_pair(counts.expanded),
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
            "selection: {POOL} pool tasks under {SAMPLES} samples, batched ({} threads, {sets_note})",
            rayon::current_num_threads()
        ),
        &batched,
    )
    .against("one vector at a time", loose.value);
    let regret_row = Row::timing(
        format!(
            "selection: max-regret's batch, {POOL} pool tasks under {SAMPLES} samples, pruned ({} threads, {sets_note})",
            rayon::current_num_threads()
        ),
        &regret,
    )
    .against("every pair", batch_row.value);
    let left_row = Row::quantity(
        "selection: max-regret's pairs left unplanned (regret proven below the largest)",
        percent(counts.left),
        "%",
    );
    let regret_expanded_row = Row::quantity(
        "selection: max-regret's vertices expanded per pair",
        per_pair(counts.regret_expanded),
        "",
    );
    let disagreement_row = Row::timing(
        format!(
            "selection: disagreement's batch, {POOL} pool tasks under {SAMPLES} samples, first cheaper paths ({} threads, {sets_note})",
            rayon::current_num_threads()
        ),
        &disagreement,
    )
    .against("every pair", batch_row.value);
    let searched_row = Row::quantity(
        "selection: disagreement's pairs searched (no known path cheaper than the current one)",
        percent(counts.searched),
        "%",
    );
    let disagreement_expanded_row = Row::quantity(
        "selection: disagreement's vertices expanded per pair",
        per_pair(counts.disagreement_expanded),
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

/// One call's wall time.
fn timed<E: std::error::Error + Send + Sync + 'static>(
    f: impl FnOnce() -> std::result::Result<(), E>,
) -> Result<Duration> {
    let t = Instant::now();
    f()?;
    Ok(t.elapsed())
}

/// A batch's answer of one pair, or its error.
fn answer(
    p: &std::result::Result<planner::BatchPlan, planner::PlanError>,
) -> Result<&planner::BatchPlan> {
    p.as_ref().map_err(|e| anyhow::anyhow!("{e}"))
}

/// What the batches did, summed over the sample sets.
#[derive(Default)]
struct Counts {
    pairs: usize,
    /// Pairs whose optimal path is the current one.
    same: usize,
    /// Vertices every pair's search expanded.
    expanded: usize,
    /// max-regret's pairs left unplanned, and its vertices expanded.
    left: usize,
    regret_expanded: usize,
    /// disagreement's pairs searched, and its vertices expanded.
    searched: usize,
    disagreement_expanded: usize,
}

impl Counts {
    fn add(
        &mut self,
        plans: &planner::BatchPlans,
        pruned: &planner::BatchPlans,
        answered: &planner::BatchPlans,
        current: &[std::result::Result<planner::Plan, planner::PlanError>],
    ) -> Result<()> {
        for ((every, regret), disagree) in plans.iter().zip(pruned).zip(answered) {
            for (((p, r), d), c) in every.iter().zip(regret).zip(disagree).zip(current) {
                let (p, r, d) = (answer(p)?, answer(r)?, answer(d)?);
                let Ok(c) = c else {
                    continue;
                };
                self.pairs += 1;
                self.expanded += p.expanded;
                self.same += usize::from(p.path.as_ref() == Some(&c.vertices));
                self.left += usize::from(r.path.is_none());
                self.regret_expanded += r.expanded;
                self.searched += usize::from(d.expanded > 0);
                self.disagreement_expanded += d.expanded;
            }
        }
        Ok(())
    }
}
