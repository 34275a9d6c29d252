//! The weight-update QP itself (paper eq. 11–12): its shape, the correction rows, the Hessian and
//! the objective. Shared by every solver and by the independent KKT checker.
//!
//! Variables `x = [w; u]`: one `w_j` per cost-map cell (obstacle cells included, `n = width *
//! height`, cell index `j = row * width + col`) and one `u_l` per motion primitive (`m` of them).
//! The objective (eq. 12 plus the motion regulariser)
//!
//! ```text
//! g(w, u) = λ Σ_i Σ_{j∈N(i)} (w_i − w_j)² + (1 − λ) Σ_i (w_i − 1)² + Σ_l (u_l − 1)²
//! ```
//!
//! equals `½ (x − 1)ᵀ H (x − 1)` with `H_ww = 4λL + 2(1 − λ)I` (L the 4-neighbour grid Laplacian,
//! the 4 because the double sum counts every pair twice) and `H_uu = 2I`. The solvers work in
//! `d = x − 1`, where the linear term vanishes: minimise `½ dᵀHd` subject to `g_k·d ≤ b_k` with
//! `b_k = −ε_k − g_k·1`, `d_w ≥ −1`, `d_u ≥ 0`.

use planner::PathFeatures;

use crate::LearnError;

/// Size of the weight-update QP: the cost map is `width × height` cells, and there are
/// `primitives` motion primitives (7 by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QpShape {
    /// Cells per row of the cost map.
    pub width: usize,
    /// Rows of cells of the cost map.
    pub height: usize,
    /// Number of motion primitives, i.e. the length of `u` and of `η(P)`.
    pub primitives: usize,
}

impl QpShape {
    /// Number of cells `n = width * height` (the length of `w`). Only meaningful after
    /// [`QpShape::validate`] succeeded (it saturates instead of overflowing).
    pub fn cells(&self) -> usize {
        self.width.saturating_mul(self.height)
    }

    /// Checks that the map has at least one cell and that every cell index fits in `u32`
    /// (the type of [`PathFeatures::env`] indices).
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |reason: &str| LearnError::InvalidShape {
            width: self.width,
            height: self.height,
            primitives: self.primitives,
            reason: reason.to_string(),
        };
        if self.width == 0 || self.height == 0 {
            return Err(bad("the map needs at least one cell"));
        }
        match self.width.checked_mul(self.height) {
            Some(n) if n <= u32::MAX as usize => Ok(()),
            _ => Err(bad("more cells than u32 cell indices can address")),
        }
    }

    /// Iterates the unordered 4-neighbour pairs `(i, j)`, `i < j`, of the grid (each pair once).
    pub fn neighbour_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (w, h) = (self.width, self.height);
        (0..h).flat_map(move |r| {
            (0..w).flat_map(move |c| {
                let i = r * w + c;
                let right = (c + 1 < w).then_some((i, i + 1));
                let down = (r + 1 < h).then_some((i, i + w));
                right.into_iter().chain(down)
            })
        })
    }

    /// Number of 4-neighbours of cell `i` inside the grid (its degree in the Laplacian `L`).
    pub fn degree(&self, i: usize) -> usize {
        let (r, c) = (i / self.width, i % self.width);
        usize::from(c > 0)
            + usize::from(c + 1 < self.width)
            + usize::from(r > 0)
            + usize::from(r + 1 < self.height)
    }
}

/// One correction of Algorithm 1: the presented path `P^k`, the user's corrected path `Q^k` and
/// the margin `ε_k > 0` of eq. (10) by which `Q^k` must be cheaper than `P^k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// Features of the presented path `P^k`.
    pub presented: PathFeatures,
    /// Features of the corrected path `Q^k`.
    pub corrected: PathFeatures,
    /// The margin `ε_k` of eq. (10), in cost units (one free cell at the prior weights costs 2).
    pub margin: f64,
}

impl Correction {
    /// A correction `(P, Q)` with margin `ε` (see [`Margin`] for a margin relative to the cost
    /// of the presented path).
    pub fn new(presented: PathFeatures, corrected: PathFeatures, margin: f64) -> Self {
        Self {
            presented,
            corrected,
            margin,
        }
    }
}

/// How the margin `ε_k` of eq. (10) is chosen for a correction.
///
/// `ε` acts as a step size (DESIGN §7): `Absolute(3.0)` is the default; a margin relative to the
/// cost of the presented path under the current weights carries over between maps of different
/// sizes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Margin {
    /// `ε_k` = this value, in cost units.
    Absolute(f64),
    /// `ε_k` = this fraction of `C(P^k, w^k, u^k)` (eq. 5) at the weights the path was planned with.
    #[serde(rename = "Relative")]
    RelativeToPresented(f64),
    /// `ε_k = a · max(1, |cells(P^k) △ cells(Q^k)|)`: this many cost units per cell that only one
    /// of the two paths crosses (`--margin-loss A`; Ratliff et al.'s loss-augmented margin, a
    /// Hamming loss over cells). A small correction asks for a small step, a large one for a
    /// large step; two paths over the same cells (they differ only in motions) count as one.
    Loss(f64),
}

/// λ when none is given: generalisation and regularisation weighed equally (DESIGN §7, §9).
pub const DEFAULT_LAMBDA: f64 = 0.5;

/// ε when none is given, in cost units where one free cell at the prior costs 2 (DESIGN §7;
/// `docs/EXPERIMENT_RESULTS.md` has the sweep that confirms it on campus).
pub const DEFAULT_EPSILON: f64 = 3.0;

/// The margin rule when none is given: the absolute [`DEFAULT_EPSILON`].
pub const DEFAULT_MARGIN: Margin = Margin::Absolute(DEFAULT_EPSILON);

impl Margin {
    /// The margin `ε_k` of correction `(presented, corrected)`, the presented path planned with
    /// the current weights `w`, `u`.
    pub fn resolve(
        &self,
        presented: &PathFeatures,
        corrected: &PathFeatures,
        w: &[f64],
        u: &[f64],
    ) -> f64 {
        self.of(presented, corrected, presented.cost(w, u))
    }

    /// The margin `ε_k` of correction `(presented, corrected)` whose presented path's cost
    /// `C(P^k, w^k, u^k)` is already known.
    pub fn of(
        &self,
        presented: &PathFeatures,
        corrected: &PathFeatures,
        presented_cost: f64,
    ) -> f64 {
        match *self {
            Margin::Absolute(e) => e,
            Margin::RelativeToPresented(f) => f * presented_cost,
            Margin::Loss(a) => a * unshared_cells(presented, corrected).max(1) as f64,
        }
    }

    /// The margin the flags `--epsilon` (with its default), `--epsilon-relative` and
    /// `--margin-loss` give: the loss-augmented one over the relative one over the absolute one.
    pub fn from_flags(
        epsilon: f64,
        epsilon_relative: Option<f64>,
        margin_loss: Option<f64>,
    ) -> Margin {
        match (margin_loss, epsilon_relative) {
            (Some(a), _) => Margin::Loss(a),
            (None, Some(r)) => Margin::RelativeToPresented(r),
            (None, None) => Margin::Absolute(epsilon),
        }
    }

    /// The margin's value (`ε`, `r` or `a`) must be finite and `> 0`; the error names the flag.
    pub fn validate(&self) -> Result<(), MarginError> {
        let (flag, value) = match *self {
            Margin::Absolute(e) => ("--epsilon", e),
            Margin::RelativeToPresented(r) => ("--epsilon-relative", r),
            Margin::Loss(a) => ("--margin-loss", a),
        };
        if value > 0.0 && value.is_finite() {
            Ok(())
        } else {
            Err(MarginError { flag, value })
        }
    }
}

/// A margin whose value is not a finite positive number, by the flag that gives it.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{flag} {value}: expected a positive number")]
pub struct MarginError {
    /// `--epsilon`, `--epsilon-relative` or `--margin-loss`.
    pub flag: &'static str,
    /// The value given.
    pub value: f64,
}

/// `|cells(P) △ cells(Q)|`: the number of cells that exactly one of the two paths crosses (with
/// a positive length), the loss of the loss-augmented margin ([`Margin::Loss`]).
pub fn unshared_cells(p: &PathFeatures, q: &PathFeatures) -> usize {
    let cells = |f: &PathFeatures| -> std::collections::BTreeSet<u32> {
        f.env
            .iter()
            .filter(|&&(_, len)| len > 0.0)
            .map(|&(j, _)| j)
            .collect()
    };
    cells(p).symmetric_difference(&cells(q)).count()
}

/// The constraint row of one correction in `d = x − 1` form: `g_k·d ≤ b_k` (eq. 10, 11), with
/// `g_k = [φ(Q^k) − φ(P^k); η(Q^k) − η(P^k)]` kept sparse in its cell part.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintRow {
    /// `φ(Q) − φ(P)` as `(cell, value)`, sorted by cell, exact zeros dropped.
    pub env: Vec<(usize, f64)>,
    /// `η(Q) − η(P)`, dense, one entry per primitive.
    pub motion: Vec<f64>,
    /// The margin `ε_k`.
    pub margin: f64,
    /// Right-hand side in d-form: `b_k = −ε_k − g_k·1`.
    pub rhs: f64,
}

impl ConstraintRow {
    /// Builds and validates the row of correction `c`, which is (or would be) row number `row`.
    pub fn new(shape: &QpShape, c: &Correction, row: usize) -> Result<Self, LearnError> {
        if !(c.margin.is_finite() && c.margin > 0.0) {
            return Err(LearnError::InvalidMargin {
                row,
                margin: c.margin,
            });
        }
        let n = shape.cells();
        let m = shape.primitives;
        let mut env: Vec<(usize, f64)> =
            Vec::with_capacity(c.presented.env.len() + c.corrected.env.len());
        for (feat, sign, name) in [
            (&c.corrected, 1.0, "corrected"),
            (&c.presented, -1.0, "presented"),
        ] {
            if feat.motion.len() != m {
                return Err(LearnError::ShapeMismatch {
                    what: format!("motion features of the {name} path (one per primitive)"),
                    expected: m,
                    got: feat.motion.len(),
                });
            }
            for (l, &t) in feat.motion.iter().enumerate() {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(LearnError::InvalidFeatures {
                        row,
                        reason: format!(
                            "motion time {t} of primitive {l} on the {name} path is not a finite non-negative number"
                        ),
                    });
                }
            }
            for &(j, len) in &feat.env {
                let j = j as usize;
                if j >= n {
                    return Err(LearnError::ShapeMismatch {
                        what: format!("cell index on the {name} path (cells are 0..width*height)"),
                        expected: n,
                        got: j,
                    });
                }
                if !(len.is_finite() && len >= 0.0) {
                    return Err(LearnError::InvalidFeatures {
                        row,
                        reason: format!(
                            "length {len} in cell {j} on the {name} path is not a finite non-negative number"
                        ),
                    });
                }
                env.push((j, sign * len));
            }
        }
        // Merge φ(Q) − φ(P) (the inputs are sorted, but do not rely on it).
        env.sort_by_key(|&(j, _)| j);
        let mut merged: Vec<(usize, f64)> = Vec::with_capacity(env.len());
        for (j, v) in env {
            match merged.last_mut() {
                Some(last) if last.0 == j => last.1 += v,
                _ => merged.push((j, v)),
            }
        }
        merged.retain(|&(_, v)| v != 0.0);
        let motion: Vec<f64> = c
            .corrected
            .motion
            .iter()
            .zip(&c.presented.motion)
            .map(|(q, p)| q - p)
            .collect();
        let sum: f64 = merged.iter().map(|&(_, v)| v).sum::<f64>() + motion.iter().sum::<f64>();
        Ok(Self {
            env: merged,
            motion,
            margin: c.margin,
            rhs: -c.margin - sum,
        })
    }

    /// Whether `g_k = 0` (the corrected path has the presented path's features): such a row
    /// can never hold, since `0 ≤ −ε` is false.
    pub fn is_zero(&self) -> bool {
        self.env.is_empty() && self.motion.iter().all(|&v| v == 0.0)
    }

    /// `g_k·v` for a vector `v = [v_w; v_u]`.
    pub fn dot(&self, vw: &[f64], vu: &[f64]) -> f64 {
        let e: f64 = self.env.iter().map(|&(j, g)| g * vw[j]).sum();
        let m: f64 = self.motion.iter().zip(vu).map(|(g, v)| g * v).sum();
        e + m
    }

    /// `Σ |g_kj| |v_j|`: the magnitude scale of `g_k·v`, for relative tolerances.
    pub fn abs_dot(&self, vw: &[f64], vu: &[f64]) -> f64 {
        let e: f64 = self.env.iter().map(|&(j, g)| (g * vw[j]).abs()).sum();
        let m: f64 = self.motion.iter().zip(vu).map(|(g, v)| (g * v).abs()).sum();
        e + m
    }

    /// `g_k·x + ε_k` at weights `x = [w; u]`: positive when the inequality of eq. (10) is violated.
    pub fn violation(&self, w: &[f64], u: &[f64]) -> f64 {
        self.dot(w, u) + self.margin
    }
}

/// Checks that λ of eq. (12) lies in `[0, 1)`.
pub fn validate_lambda(lambda: f64) -> Result<(), LearnError> {
    if lambda.is_finite() && (0.0..1.0).contains(&lambda) {
        Ok(())
    } else {
        Err(LearnError::InvalidLambda(lambda))
    }
}

/// The upper triangle of `H_ww = 4λL + 2(1 − λ)I` as `(row, col, value)` triplets with
/// `row ≤ col`, column by column (diagonal last in each column).
pub fn hessian_ww_upper(shape: &QpShape, lambda: f64) -> Vec<(usize, usize, f64)> {
    let (w, n) = (shape.width, shape.cells());
    let off = -4.0 * lambda;
    let mut t = Vec::with_capacity(if lambda > 0.0 { 3 * n } else { n });
    for j in 0..n {
        if lambda > 0.0 {
            // neighbours with smaller index: up (j − w) and left (j − 1)
            if j >= w {
                t.push((j - w, j, off));
            }
            if j % w > 0 {
                t.push((j - 1, j, off));
            }
        }
        t.push((j, j, hessian_ww_diag(shape, lambda, j)));
    }
    t
}

/// Diagonal entry `H_jj = 4λ deg(j) + 2(1 − λ)` of `H_ww`.
pub fn hessian_ww_diag(shape: &QpShape, lambda: f64, j: usize) -> f64 {
    4.0 * lambda * shape.degree(j) as f64 + 2.0 * (1.0 - lambda)
}

/// `H d` for `d = [d_w; d_u]` (the gradient of the objective at `x = 1 + d`), by the grid stencil.
pub fn hessian_mul(shape: &QpShape, lambda: f64, dw: &[f64], du: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (w, h) = (shape.width, shape.height);
    let mut out = vec![0.0; dw.len()];
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            let mut lap = 0.0;
            for (ok, j) in [
                (c > 0, i.wrapping_sub(1)),
                (c + 1 < w, i + 1),
                (r > 0, i.wrapping_sub(w)),
                (r + 1 < h, i + w),
            ] {
                if ok {
                    lap += dw[i] - dw[j];
                }
            }
            out[i] = 4.0 * lambda * lap + 2.0 * (1.0 - lambda) * dw[i];
        }
    }
    let ou = du.iter().map(|v| 2.0 * v).collect();
    (out, ou)
}

/// The objective `g(w, u)` of eq. (11)–(12), evaluated from its definition (the double sum over
/// `N(i)` counts every neighbour pair twice).
pub fn objective(shape: &QpShape, lambda: f64, w: &[f64], u: &[f64]) -> f64 {
    let smooth = 2.0 * roughness(shape, w);
    let reg: f64 = w.iter().map(|v| (v - 1.0) * (v - 1.0)).sum();
    let mot: f64 = u.iter().map(|v| (v - 1.0) * (v - 1.0)).sum();
    lambda * smooth + (1.0 - lambda) * reg + mot
}

/// `Σ` over unordered 4-neighbour pairs of `(w_i − w_j)²`: how rough a weight map is.
pub fn roughness(shape: &QpShape, w: &[f64]) -> f64 {
    shape
        .neighbour_pairs()
        .map(|(i, j)| (w[i] - w[j]) * (w[i] - w[j]))
        .sum()
}

/// Validates a whole set of corrections against `shape` and returns their rows.
pub fn rows_of(
    shape: &QpShape,
    corrections: &[Correction],
) -> Result<Vec<ConstraintRow>, LearnError> {
    corrections
        .iter()
        .enumerate()
        .map(|(k, c)| ConstraintRow::new(shape, c, k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hessian_matches_objective() {
        let shape = QpShape {
            width: 4,
            height: 3,
            primitives: 2,
        };
        let lambda = 0.3;
        let w: Vec<f64> = (0..12)
            .map(|i| 1.0 + 0.1 * (i as f64) - 0.02 * (i * i) as f64)
            .collect();
        let u = vec![1.5, 2.0];
        let dw: Vec<f64> = w.iter().map(|v| v - 1.0).collect();
        let du: Vec<f64> = u.iter().map(|v| v - 1.0).collect();
        let (hw, hu) = hessian_mul(&shape, lambda, &dw, &du);
        let quad = 0.5
            * (hw.iter().zip(&dw).map(|(a, b)| a * b).sum::<f64>()
                + hu.iter().zip(&du).map(|(a, b)| a * b).sum::<f64>());
        assert!((quad - objective(&shape, lambda, &w, &u)).abs() < 1e-12);
        // the triplets give the same product
        let mut hw2 = vec![0.0; 12];
        for (i, j, v) in hessian_ww_upper(&shape, lambda) {
            hw2[i] += v * dw[j];
            if i != j {
                hw2[j] += v * dw[i];
            }
        }
        for (a, b) in hw.iter().zip(&hw2) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn loss_margin_counts_unshared_cells() {
        let f = |cells: &[u32]| PathFeatures {
            env: cells.iter().map(|&j| (j, 1.0)).collect(),
            motion: vec![1.0],
        };
        let (p, q) = (f(&[0, 1, 2, 5]), f(&[0, 2, 3, 4]));
        assert_eq!(unshared_cells(&p, &q), 4);
        assert_eq!(Margin::Loss(0.5).of(&p, &q, 100.0), 2.0);
        // the same cells: one cell's worth, never 0
        assert_eq!(Margin::Loss(0.5).of(&p, &p, 100.0), 0.5);
        // the other rules ignore the corrected path
        assert_eq!(Margin::Absolute(3.0).of(&p, &q, 100.0), 3.0);
        assert_eq!(Margin::RelativeToPresented(0.1).of(&p, &q, 100.0), 10.0);
        let e = Margin::Loss(0.0).validate().unwrap_err();
        assert_eq!(e.to_string(), "--margin-loss 0: expected a positive number");
        assert!(Margin::Loss(f64::NAN).validate().is_err());
        // the flags: the loss-augmented margin over the relative one over the absolute one
        assert_eq!(
            Margin::from_flags(2.0, Some(0.1), Some(0.5)),
            Margin::Loss(0.5)
        );
        assert_eq!(
            Margin::from_flags(2.0, Some(0.1), None),
            Margin::RelativeToPresented(0.1)
        );
        assert_eq!(Margin::from_flags(2.0, None, None), Margin::Absolute(2.0));
        assert_eq!(
            Margin::from_flags(DEFAULT_EPSILON, None, None),
            DEFAULT_MARGIN
        );
    }

    #[test]
    fn row_merges_features() {
        let shape = QpShape {
            width: 3,
            height: 1,
            primitives: 1,
        };
        let c = Correction::new(
            PathFeatures {
                env: vec![(0, 1.0), (1, 2.0)],
                motion: vec![3.0],
            },
            PathFeatures {
                env: vec![(1, 2.0), (2, 0.5)],
                motion: vec![1.0],
            },
            0.5,
        );
        let r = ConstraintRow::new(&shape, &c, 0).unwrap();
        assert_eq!(r.env, vec![(0, -1.0), (2, 0.5)]);
        assert_eq!(r.motion, vec![-2.0]);
        assert_eq!(r.rhs, -0.5 - (-1.0 + 0.5 - 2.0));
    }
}
