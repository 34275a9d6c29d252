//! Motion weights tied by turn direction (`--motion-weights per-direction`).
//!
//! The paper's QP gives every motion class `l` its own weight `u_l` and prior term
//! `(u_l − 1)²`. A correction that swaps one quarter-circle turn for a straight move then raises
//! that turn's weight alone: the cheapest way to satisfy the row. The planner answers by taking
//! the longer turns of the same direction, still at the prior, and every path that did gets
//! worse under the person's own costs (`docs/UPDATES.md` takes such an update apart). Tying
//! the weights of one direction makes the row raise them together.
//!
//! With `u = T v` (`T_lc = 1` when class `l` turns in direction `c`), the tied problem is the
//! paper's QP in `(w, v)`:
//!
//! ```text
//! minimise   λ Σ_i Σ_{j∈N(i)} (w_i − w_j)² + (1 − λ) Σ_i (w_i − 1)² + Σ_c (v_c − 1)²
//! subject to (φ(Q^k) − φ(P^k))·w + (Tᵀ(η(Q^k) − η(P^k)))·v ≤ −ε_k   for every k
//!            w ≥ 0, v ≥ 1
//! ```
//!
//! one weight and one prior term per direction, as the paper has per primitive. Every solver of
//! the paper's QP solves it unchanged, on a shape with one "primitive" per direction, and
//! `u = T v` satisfies every correction of the original problem with its margin (the rows are
//! the same sums), so Algorithm 1 still ends with every training task optimal, as long as the
//! corrections admit tied weights: a person whose turns of one direction cost differently can
//! give rows no tied weights satisfy, and the hard update then says infeasible and keeps the
//! weights, as the paper's does for contradicting corrections (`--slack` never is).

use planner::Turn;

use crate::problem::{Correction, QpShape};
use crate::{LearnError, Method, PathFeatures, Update, WeightUpdate};

/// How the motion weights `u` are learned (`--motion-weights`; in configurations
/// `"per-primitive"`, `"per-direction"`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum MotionWeights {
    /// One weight per motion class, each with its own prior term: the paper's QP.
    #[default]
    PerPrimitive,
    /// One weight per turn direction (straight, left, right, in place, reverse), shared by
    /// every class that turns that way: the paper's QP on the tied weights.
    PerDirection,
}

impl MotionWeights {
    /// The name `--motion-weights` takes.
    pub fn name(self) -> &'static str {
        match self {
            MotionWeights::PerPrimitive => "per-primitive",
            MotionWeights::PerDirection => "per-direction",
        }
    }
}

impl std::fmt::Display for MotionWeights {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Which tied weight each motion class takes: `u_l = v_{group(l)}`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MotionTying {
    group: Vec<usize>,
    groups: usize,
}

impl MotionTying {
    /// The tying `weights` asks for on classes turning in `turns` (one per class, in the
    /// set's order); `None` for the paper's one weight per class.
    pub fn of(weights: MotionWeights, turns: &[Turn]) -> Option<Self> {
        match weights {
            MotionWeights::PerPrimitive => None,
            MotionWeights::PerDirection => Some(Self::by_direction(turns)),
        }
    }

    /// The tying `weights` asks for on the motion classes of `set`.
    pub fn for_set(weights: MotionWeights, set: &planner::PrimitiveSet) -> Option<Self> {
        let turns: Vec<Turn> = set.iter().map(|c| c.turn()).collect();
        Self::of(weights, &turns)
    }

    /// One group per direction that occurs, numbered in the order the classes first turn
    /// that way.
    pub fn by_direction(turns: &[Turn]) -> Self {
        let mut seen: Vec<Turn> = Vec::new();
        let group = turns
            .iter()
            .map(|t| match seen.iter().position(|s| s == t) {
                Some(g) => g,
                None => {
                    seen.push(*t);
                    seen.len() - 1
                }
            })
            .collect();
        Self {
            group,
            groups: seen.len(),
        }
    }

    /// Motion classes (the length of `u`).
    pub fn primitives(&self) -> usize {
        self.group.len()
    }

    /// Tied weights (the length of `v`).
    pub fn groups(&self) -> usize {
        self.groups
    }

    /// The group of each class.
    pub fn group_of(&self) -> &[usize] {
        &self.group
    }

    /// The shape of the tied problem: one "primitive" per group.
    pub fn tied_shape(&self, shape: QpShape) -> QpShape {
        QpShape {
            primitives: self.groups,
            ..shape
        }
    }

    /// `Tᵀη`: the motion features summed per group.
    pub fn tie_features(&self, f: &PathFeatures, which: &str) -> Result<PathFeatures, LearnError> {
        if f.motion.len() != self.group.len() {
            return Err(LearnError::ShapeMismatch {
                what: format!("motion features of the {which} path"),
                expected: self.group.len(),
                got: f.motion.len(),
            });
        }
        let mut motion = vec![0.0; self.groups];
        for (t, &g) in f.motion.iter().zip(&self.group) {
            motion[g] += t;
        }
        Ok(PathFeatures {
            env: f.env.clone(),
            motion,
        })
    }

    /// The correction as a row of the tied problem (the same margin).
    pub fn tie(&self, c: &Correction) -> Result<Correction, LearnError> {
        Ok(Correction::new(
            self.tie_features(&c.presented, "presented")?,
            self.tie_features(&c.corrected, "corrected")?,
            c.margin,
        ))
    }

    /// `u = T v`.
    pub fn untie(&self, v: &[f64]) -> Vec<f64> {
        self.group.iter().map(|&g| v[g]).collect()
    }

    /// `v` of motion weights `u` that are tied (each group's weight, read at its first class).
    pub fn tie_weights(&self, u: &[f64]) -> Vec<f64> {
        (0..self.groups)
            .map(|g| {
                let first = self.group.iter().position(|&x| x == g).unwrap_or(0);
                u[first]
            })
            .collect()
    }
}

/// A weight update on tied motion weights: any solver of the paper's QP, given the tied rows,
/// its motion weights spread back over the classes.
pub struct Tied {
    inner: Box<dyn WeightUpdate>,
    tying: MotionTying,
    u: Vec<f64>,
}

impl Tied {
    /// `inner` must solve the tied problem (built on [`MotionTying::tied_shape`]).
    pub fn new(inner: Box<dyn WeightUpdate>, tying: MotionTying) -> Self {
        let u = tying.untie(inner.weights().1);
        Self { inner, tying, u }
    }

    fn untied(&mut self, r: Result<Update, LearnError>) -> Result<Update, LearnError> {
        let mut up = r?;
        up.u = self.tying.untie(&up.u);
        self.u.clone_from(&up.u);
        Ok(up)
    }
}

impl WeightUpdate for Tied {
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError> {
        let row = self.tying.tie(c)?;
        let r = self.inner.push(&row);
        self.untied(r)
    }

    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError> {
        let tied = rows
            .iter()
            .map(|c| self.tying.tie(c))
            .collect::<Result<Vec<_>, _>>()?;
        let r = self.inner.reset(&tied);
        self.untied(r)
    }

    fn weights(&self) -> (&[f64], &[f64]) {
        (self.inner.weights().0, &self.u)
    }

    fn len(&self) -> usize {
        self.inner.len()
    }

    fn method(&self) -> Method {
        self.inner.method()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_group_in_order_of_first_use() {
        let t = MotionTying::by_direction(&[
            Turn::Straight,
            Turn::Left,
            Turn::Right,
            Turn::Left,
            Turn::Right,
        ]);
        assert_eq!(t.group_of(), [0, 1, 2, 1, 2]);
        assert_eq!((t.primitives(), t.groups()), (5, 3));
        assert_eq!(t.untie(&[1.0, 4.0, 1.5]), [1.0, 4.0, 1.5, 4.0, 1.5]);
        let f = PathFeatures {
            env: vec![(3, 1.0)],
            motion: vec![1.0, 2.0, 0.5, 1.0, 0.0],
        };
        let tied = t.tie_features(&f, "presented").unwrap();
        assert_eq!(tied.motion, [1.0, 3.0, 0.5]);
        assert_eq!(tied.env, f.env);
        // the cost is the same under u = T v
        let v = [1.2, 3.0, 1.7];
        let cost = |f: &PathFeatures, u: &[f64]| f.cost(&[0.0, 0.0, 0.0, 2.0], u);
        assert!((cost(&f, &t.untie(&v)) - cost(&tied, &v)).abs() < 1e-12);
        let short = PathFeatures {
            env: vec![],
            motion: vec![1.0],
        };
        assert!(matches!(
            t.tie_features(&short, "corrected"),
            Err(LearnError::ShapeMismatch {
                expected: 5,
                got: 1,
                ..
            })
        ));
        assert_eq!(
            MotionTying::of(MotionWeights::PerPrimitive, &[Turn::Left]),
            None
        );
    }
}
