//! Simulated users (paper §III-A Assumption 1, §IV; DESIGN §6).
//!
//! Given a presented path `P` for a task `(s, g)`, a user accepts it when it is optimal under
//! the hidden weights, `C(P, w*, u*) ≤ C(P*, w*, u*) · (1 + 1e-9)`, and otherwise returns a
//! correction `Q` with `C(Q, w*, u*) < C(P, w*, u*)` (Assumption 1).
//! - [`OptimalUser`]: `Q = P*`, the shortest path under `(w*, u*)`.
//! - [`UniformUser`]: `Q` is the shortest path under weights `(w̄, ū)` drawn uniformly from the
//!   box between the weights `(w, u)` `P` was planned with and `(w*, u*)`, kept when it is not `P`
//!   and satisfies Assumption 1 (with the margin `C(Q) < C(P) − 1e-9 · C(P*)`, so that a
//!   difference of rounding never counts as an improvement); up to [`MAX_DRAWS`] draws, then the
//!   optimal correction (a counted fallback).

use planner::{Lattice, Task, VertexId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::UserError;
use crate::oracle::{Oracle, OPTIMALITY_TOLERANCE};
use crate::preferences::HiddenPreferences;

/// Draws of `(w̄, ū)` a uniform user makes before it falls back to the optimal correction.
pub const MAX_DRAWS: usize = 100;

/// A user's answer to a presented path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Answer {
    /// The path is optimal under the hidden weights: no correction.
    Accept,
    /// A better path `Q` (vertex ids from start to goal).
    Correction(Vec<VertexId>),
}

/// A simulated user with hidden preferences.
pub trait User {
    /// Answer path `presented` for `task`; `w`, `u` are the weights it was planned with. Errors
    /// when the path is not a lattice path from the task's start to its goal, or the weights do
    /// not fit the lattice.
    fn correct(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError>;

    /// A short name (`optimal`, `uniform`).
    fn name(&self) -> &str;
}

/// The user that always corrects with the optimal path `P*`.
#[derive(Debug, Clone)]
pub struct OptimalUser {
    oracle: Oracle,
}

impl OptimalUser {
    /// An optimal user on `lattice` with `hidden` preferences (which must fit the lattice). It is
    /// deterministic, so it takes no seed.
    pub fn new(lattice: Lattice, hidden: HiddenPreferences) -> Result<Self, UserError> {
        Ok(Self {
            oracle: Oracle::new(lattice, hidden)?,
        })
    }
}

impl User for OptimalUser {
    fn correct(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        optimal_answer(&mut self.oracle, task, presented, w, u)
    }

    fn name(&self) -> &str {
        "optimal"
    }
}

/// The optimal user's answer under `oracle`'s preferences: accept an optimal `P`, else `P*`
/// (also the mistaken user's answer, as either person).
pub(crate) fn optimal_answer(
    oracle: &mut Oracle,
    task: Task,
    presented: &[VertexId],
    w: &[f64],
    u: &[f64],
) -> Result<Answer, UserError> {
    Ok(match oracle.assess(task, presented, w, u)? {
        None => Answer::Accept,
        Some((_, best)) => Answer::Correction(best.path),
    })
}

/// The random choices of a user that draws: a ChaCha8 generator the session reseeds before
/// every correction from the trial seed and the iteration (so a resumed run answers as the
/// uninterrupted one would), and the scratch weights of its draws.
#[derive(Debug, Clone)]
pub(crate) struct Draws {
    /// The generator.
    pub rng: ChaCha8Rng,
    w_bar: Vec<f64>,
    u_bar: Vec<f64>,
}

impl Draws {
    /// Choices from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            w_bar: Vec::new(),
            u_bar: Vec::new(),
        }
    }

    /// Restart the choices from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The uniform user's draw: the shortest path for `task` under weights `(w̄, ū)` uniform in
    /// the box between the planner's `(w, u)` and `oracle`'s hidden ones, with its cost under
    /// the hidden weights.
    pub fn uniform_path(
        &mut self,
        oracle: &mut Oracle,
        task: Task,
        w: &[f64],
        u: &[f64],
    ) -> Result<(Vec<VertexId>, f64), UserError> {
        draw_between(&mut self.rng, w, oracle.hidden.w(), &mut self.w_bar);
        draw_between(&mut self.rng, u, oracle.hidden.u(), &mut self.u_bar);
        // Both ends are checked (w, w* ≥ 0; u, u* finite), so the box is too.
        let q =
            oracle
                .planner
                .plan_checked(&self.w_bar, &self.u_bar, task.start, task.goal, true)?;
        Ok((q.vertices, oracle.hidden.cost(&q.features)))
    }
}

/// The user that corrects with the shortest path under random weights between the planner's and
/// its own (paper §IV "uniform users", DESIGN §6).
#[derive(Debug, Clone)]
pub struct UniformUser {
    oracle: Oracle,
    random: Draws,
    draws: u64,
    fallbacks: u64,
}

impl UniformUser {
    /// A uniform user on `lattice` with `hidden` preferences (which must fit the lattice), drawing
    /// from a ChaCha8 generator seeded with `seed`.
    pub fn new(lattice: Lattice, hidden: HiddenPreferences, seed: u64) -> Result<Self, UserError> {
        Ok(Self {
            oracle: Oracle::new(lattice, hidden)?,
            random: Draws::new(seed),
            draws: 0,
            fallbacks: 0,
        })
    }

    /// Restart the random choices from `seed`: the user process reseeds before every
    /// correction from the trial seed and the iteration, so a resumed run answers as the
    /// uninterrupted one would.
    pub fn reseed(&mut self, seed: u64) {
        self.random.reseed(seed);
    }

    /// Weight draws `(w̄, ū)` made so far (one shortest-path search each).
    pub fn draws(&self) -> u64 {
        self.draws
    }

    /// Corrections for which no draw in [`MAX_DRAWS`] was acceptable, so that the optimal
    /// correction was given instead.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}

/// `x + r (y − x)` per component, `r` uniform in [0, 1): uniform in the box between `x` and `y`.
fn draw_between<R: Rng>(rng: &mut R, x: &[f64], y: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(
        x.iter()
            .zip(y)
            .map(|(&a, &b)| a + rng.random::<f64>() * (b - a)),
    );
}

impl User for UniformUser {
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
        // Assumption 1 with a margin against rounding; P* itself satisfies it since
        // C(P) > C(P*)(1 + tol).
        let bound = c_p - OPTIMALITY_TOLERANCE * best.cost;
        for _ in 0..MAX_DRAWS {
            self.draws += 1;
            let (q, c_q) = self.random.uniform_path(&mut self.oracle, task, w, u)?;
            if q != presented && c_q < bound {
                return Ok(Answer::Correction(q));
            }
        }
        self.fallbacks += 1;
        Ok(Answer::Correction(best.path))
    }

    fn name(&self) -> &str {
        "uniform"
    }
}
