//! The Boltzmann user: a noisily rational person (Boltzmann / reward-rational choice).
//!
//! Shown a path `P` that is not optimal under `(w*, u*)`, it gathers candidate answers — the
//! optimal path `P*`, up to [`UNIFORM_CANDIDATES`] paths the uniform user would draw (shortest
//! paths under weights uniform between the planner's and its own), the best
//! [`PARTIAL_CANDIDATES`] partial corrections ([`PartialUser`](crate::PartialUser)) and `P` itself, each path
//! once — and picks one with probability `∝ exp(−β · C(Q, w*, u*) / C(P*, w*, u*))`. Small `β`
//! is noisy; large `β` is the optimal user. Picking `P` itself is an accept (the person lets a
//! worse path pass); a pick may be no better than `P`, as a real person's may. A path that is
//! optimal is accepted. Its random choices are reseeded per iteration by the session, so a
//! resumed trial answers as the uninterrupted one.

use planner::{Lattice, Task, VertexId};
use rand::Rng;

use crate::error::UserError;
use crate::noise::check_beta;
use crate::oracle::Oracle;
use crate::partial::window_corrections;
use crate::preferences::HiddenPreferences;
use crate::user::{Answer, Draws, User};

/// Uniform-user draws among the Boltzmann user's candidates.
pub const UNIFORM_CANDIDATES: usize = 8;
/// Partial corrections (best windows) among the Boltzmann user's candidates.
pub const PARTIAL_CANDIDATES: usize = 3;

/// The noisily rational user (module documentation).
#[derive(Debug, Clone)]
pub struct BoltzmannUser {
    oracle: Oracle,
    beta: f64,
    random: Draws,
}

impl BoltzmannUser {
    /// A Boltzmann user with rationality `beta > 0` on `lattice` with `hidden` preferences,
    /// drawing from a ChaCha8 generator seeded with `seed`.
    pub fn new(
        lattice: Lattice,
        hidden: HiddenPreferences,
        beta: f64,
        seed: u64,
    ) -> Result<Self, UserError> {
        check_beta(beta)?;
        Ok(Self {
            oracle: Oracle::new(lattice, hidden)?,
            beta,
            random: Draws::new(seed),
        })
    }

    /// Restart the random choices from `seed` (see [`crate::UniformUser::reseed`]).
    pub fn reseed(&mut self, seed: u64) {
        self.random.reseed(seed);
    }
}

/// Index `i` with probability `∝ exp(−β (c_i − c_min) / c_ref)`, from one uniform draw `r`.
pub fn boltzmann_pick(costs: &[f64], beta: f64, c_ref: f64, r: f64) -> usize {
    let c_min = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let scale = if c_ref > 0.0 { c_ref } else { 1.0 };
    let p: Vec<f64> = costs
        .iter()
        .map(|c| (-beta * (c - c_min) / scale).exp())
        .collect();
    let total: f64 = p.iter().sum();
    let mut acc = 0.0;
    let target = r * total;
    for (i, pi) in p.iter().enumerate() {
        acc += pi;
        if target < acc {
            return i;
        }
    }
    costs.len().saturating_sub(1)
}

impl User for BoltzmannUser {
    fn correct(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        let Some((c_p, best)) = self.oracle.assess(task, presented, w, u)? else {
            return Ok(Answer::Accept);
        };
        let mut paths: Vec<Vec<VertexId>> = vec![presented.to_vec(), best.path.clone()];
        let mut costs = vec![c_p, best.cost];
        for _ in 0..UNIFORM_CANDIDATES {
            let (q, c_q) = self.random.uniform_path(&mut self.oracle, task, w, u)?;
            if !paths.contains(&q) {
                costs.push(c_q);
                paths.push(q);
            }
        }
        for q in window_corrections(&mut self.oracle, presented, PARTIAL_CANDIDATES)? {
            if !paths.contains(&q.path) {
                let (_, c) = self.oracle.evaluate(task, &q.path)?;
                costs.push(c);
                paths.push(q.path);
            }
        }
        let r: f64 = self.random.rng.random();
        let pick = boltzmann_pick(&costs, self.beta, best.cost, r);
        Ok(if pick == 0 {
            Answer::Accept
        } else {
            Answer::Correction(paths.swap_remove(pick))
        })
    }

    fn name(&self) -> &str {
        "boltzmann"
    }
}
