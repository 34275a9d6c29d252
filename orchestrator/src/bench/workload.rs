//! The workloads rows are measured on: a real default trial, random weights, synthetic
//! corrections.

use anyhow::Result;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A default trial run in-process: the real workload the query and QP rows are measured on.
pub struct LearnedTrial {
    /// Its map and lattice.
    pub world: crate::trial::World,
    /// Its final state: tasks, corrections and learned weights.
    pub state: crate::trial::TrialState,
}

impl LearnedTrial {
    /// Run the default trial (K = 20, 10 training and 20 test tasks, optimal user).
    pub fn run() -> Result<Self> {
        let config = crate::config::TrialConfig::default();
        let world = crate::trial::World::load(&config)?;
        let key = crate::results::TrialKey {
            experiment: "bench".into(),
            arm: "learned".into(),
            trial: 0,
        };
        let mut state = crate::runner::start_state(&world, &config, &key, None, false)?;
        crate::runner::run_in_process(&world, &mut state, &key, None)?;
        Ok(Self { world, state })
    }

    /// Its corrections, in order, as the learner holds them (with the trial's margin).
    pub fn corrections(&self) -> Vec<learner::Correction> {
        let margin = self.state.config.margin;
        self.state
            .pairs
            .iter()
            .map(|p| {
                learner::Correction::new(
                    p.presented_features.clone(),
                    p.corrected_features.clone(),
                    margin.of(
                        &p.presented_features,
                        &p.corrected_features,
                        p.presented_cost,
                    ),
                )
            })
            .collect()
    }
}

/// Trial `t` of `config` (seed `100 + t`, arm `arm` of experiment `bench`) over the processes,
/// timed with their start-up; with its key, so it can be run again another way, and its final
/// state (whose `config` is the trial's).
pub fn trial_over_ipc(
    world: &crate::trial::World,
    config: &crate::config::TrialConfig,
    arm: &str,
    t: usize,
) -> Result<(
    std::time::Duration,
    crate::results::TrialKey,
    crate::trial::TrialState,
)> {
    let mut c = config.clone();
    c.seed = 100 + t as u64;
    let key = crate::results::TrialKey {
        experiment: "bench".into(),
        arm: arm.into(),
        trial: t,
    };
    let mut state = crate::runner::start_state(world, &c, &key, None, false)?;
    let started = std::time::Instant::now();
    crate::runner::run_over_ipc(world, &mut state, &key, None)?;
    Ok((started.elapsed(), key, state))
}

/// Random weights around the prior, as after a few learning steps.
pub fn random_weights(rng: &mut ChaCha8Rng, cells: usize, prims: usize) -> (Vec<f64>, Vec<f64>) {
    let w = (0..cells).map(|_| rng.random_range(0.2..3.0)).collect();
    let u = (0..prims).map(|_| rng.random_range(1.0..4.0)).collect();
    (w, u)
}

/// Synthetic correction rows for a `w × h` map: presented paths along one row, corrections
/// along a row two cells away and back (the shape of real corrections, without planning them).
/// Presented paths lie on rows `4k`, corrections on rows `4k + 1` and `4k + 2`, so a hidden
/// weight vector that penalises the former satisfies every row: the sequence is feasible.
/// `classes` is the length of `u` (7 for the paper's set); the corrections' two turns are
/// motions 1 and 4 (the last class where there are fewer).
pub(super) fn synthetic_rows(
    w: usize,
    h: usize,
    n: usize,
    classes: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<learner::Correction> {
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
            let q = planner::merge_cells(q);
            let mut motion_p = vec![0.0; classes];
            motion_p[0] = len as f64;
            let mut motion_q = motion_p.clone();
            motion_q[1.min(classes - 1)] += 1.57;
            motion_q[4.min(classes - 1)] += 1.57;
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
