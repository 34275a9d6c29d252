//! The mistaken user: two people share the robot.
//!
//! With probability `p` it answers as a second person whose hidden cell weights are drawn once
//! per trial from the same constraint library (with a seed derived from the trial seed, the
//! same motion preferences), otherwise as the optimal user with its own `(w*, u*)`. The second
//! person's answers are optimal under their preferences (they accept a path optimal for them),
//! so the mistakes of a trial contradict the first person's corrections consistently, as two
//! people's would. Scores are always the first person's. The choice is reseeded per iteration
//! by the session, so a resumed trial answers as the uninterrupted one.

use planner::{Lattice, Task, VertexId};
use rand::Rng;

use crate::error::UserError;
use crate::noise::check_p;
use crate::oracle::Oracle;
use crate::preferences::HiddenPreferences;
use crate::user::{optimal_answer, Answer, Draws, User};

/// Mixed into the trial seed to draw the second person's areas.
pub const OTHER_PERSON_SEED: u64 = 0x0711_E250_2D00_0001;

/// The user that sometimes answers as somebody else (module documentation).
#[derive(Debug, Clone)]
pub struct MistakenUser {
    own: Oracle,
    other: Oracle,
    p: f64,
    random: Draws,
    mistakes: u64,
}

impl MistakenUser {
    /// A mistaken user with its own `hidden` preferences and the `other` person's, answering as
    /// the other with probability `p ∈ [0, 1]`; random choices from `seed`.
    pub fn new(
        lattice: Lattice,
        hidden: HiddenPreferences,
        other: HiddenPreferences,
        p: f64,
        seed: u64,
    ) -> Result<Self, UserError> {
        check_p(p)?;
        Ok(Self {
            own: Oracle::new(lattice.clone(), hidden)?,
            other: Oracle::new(lattice, other)?,
            p,
            random: Draws::new(seed),
            mistakes: 0,
        })
    }

    /// Restart the random choices from `seed` (see [`crate::UniformUser::reseed`]).
    pub fn reseed(&mut self, seed: u64) {
        self.random.reseed(seed);
    }

    /// Answers given as the other person so far.
    pub fn mistakes(&self) -> u64 {
        self.mistakes
    }
}

impl User for MistakenUser {
    fn correct(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        // validate the request against the user's own view first, whoever answers
        let own = optimal_answer(&mut self.own, task, presented, w, u)?;
        let r: f64 = self.random.rng.random();
        if r < self.p {
            self.mistakes += 1;
            optimal_answer(&mut self.other, task, presented, w, u)
        } else {
            Ok(own)
        }
    }

    fn name(&self) -> &str {
        "mistaken"
    }
}
