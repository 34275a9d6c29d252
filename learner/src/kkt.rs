//! An independent check of the KKT conditions of eq. (11) at a candidate `(w, u)`, sharing no
//! code with the solvers beyond the problem definition: it finds the active constraints from the
//! candidate itself, computes the multipliers by nonnegative least squares, and reports how far
//! each condition is from holding.
//!
//! With `d = x − 1`, the gradient of the objective is `H d`; the conditions are
//! - primal feasibility: `g_k·x ≤ −ε_k`, `w ≥ 0`, `u ≥ 1`;
//! - stationarity: `H d + Σ_k μ_k g_k − Σ_j ν_j e_j = 0` (ν on the active bounds);
//! - dual feasibility: `μ ≥ 0`, `ν ≥ 0`;
//! - complementary slackness: `μ_k · slack_k = 0`, `ν_j · (x_j − bound_j) = 0`.
//!
//! The row multipliers `μ ≥ 0` of the (nearly) active rows are fitted by Lawson–Hanson NNLS to the
//! stationarity equations of the variables not at a bound; the bound multipliers `ν` then follow
//! from the stationarity equations of the variables at a bound, so a bound that should not be
//! active shows up as a negative `ν` (dual infeasibility), and a wrong point as a stationarity
//! residual.
//!
//! [`check_soft`] checks the problem with soft rows (`--slack C`, [`crate::Slack`]): a row
//! violated at the candidate has slack `ξ_k > 0` and so multiplier exactly `C` (a constant
//! term of stationarity), a row within tolerance of equality gets its multiplier fitted (and
//! must lie in `[0, C]`), and the rows are no primal constraints (the slacks absorb them).

use crate::dense::lstsq;
use crate::problem::{hessian_mul, rows_of, QpShape};
use crate::{Correction, LearnError};

/// How far a candidate is from satisfying the KKT conditions (all absolute, in the problem's
/// units; 0 means the condition holds exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktReport {
    /// Largest violation of `g_k·x ≤ −ε_k`, `w ≥ 0`, `u ≥ 1`.
    pub primal: f64,
    /// Largest negative part of the computed multipliers.
    pub dual: f64,
    /// Largest `multiplier × |slack|` over the active constraints.
    pub complementarity: f64,
    /// Largest entry of `|H d + Σ μ_k g_k − Σ ν_j e_j|` on the variables not at a bound.
    pub stationarity: f64,
    /// Number of correction rows treated as active.
    pub active_rows: usize,
    /// Number of bounds treated as active.
    pub active_bounds: usize,
}

impl KktReport {
    /// The largest of the four violations.
    pub fn max_violation(&self) -> f64 {
        self.primal
            .max(self.dual)
            .max(self.complementarity)
            .max(self.stationarity)
    }
}

/// Checks the KKT conditions of eq. (11) for shape, λ and corrections at the candidate `(w, u)`.
/// A row counts as active if its slack is at most `1e-7 · (1 + |ε_k| + Σ_j |g_kj x_j|)`, a bound
/// if the variable is within `1e-7` of it.
pub fn check(
    shape: &QpShape,
    lambda: f64,
    corrections: &[Correction],
    w: &[f64],
    u: &[f64],
) -> Result<KktReport, LearnError> {
    check_with(shape, lambda, corrections, w, u, 1e-7)
}

/// [`check`] with a chosen activity tolerance `active_tol`.
pub fn check_with(
    shape: &QpShape,
    lambda: f64,
    corrections: &[Correction],
    w: &[f64],
    u: &[f64],
    active_tol: f64,
) -> Result<KktReport, LearnError> {
    check_inner(shape, lambda, None, corrections, w, u, active_tol)
}

/// The KKT conditions of the soft problem with slack penalty `c` (`--slack C`) at `(w, u)`,
/// with the tolerances of [`check`]; `primal` counts only the bounds, `dual` also multipliers
/// above `C`.
pub fn check_soft(
    shape: &QpShape,
    lambda: f64,
    c: f64,
    corrections: &[Correction],
    w: &[f64],
    u: &[f64],
) -> Result<KktReport, LearnError> {
    crate::Slack::Penalty(c).validate()?;
    let caps = vec![c; corrections.len()];
    check_inner(shape, lambda, Some(&caps), corrections, w, u, 1e-7)
}

/// [`check_soft`] with a penalty `C_k` of its own for every correction's slack (`caps`, one per
/// correction, each finite and `> 0`; `--confidence adaptive`): a violated row's multiplier is
/// its `C_k`, a fitted one must lie in `[0, C_k]`.
pub fn check_soft_caps(
    shape: &QpShape,
    lambda: f64,
    caps: &[f64],
    corrections: &[Correction],
    w: &[f64],
    u: &[f64],
) -> Result<KktReport, LearnError> {
    if caps.len() != corrections.len() {
        return Err(LearnError::ShapeMismatch {
            what: "slack penalties (one per correction)".to_string(),
            expected: corrections.len(),
            got: caps.len(),
        });
    }
    for &c in caps {
        crate::Slack::Penalty(c).validate()?;
    }
    check_inner(shape, lambda, Some(caps), corrections, w, u, 1e-7)
}

fn check_inner(
    shape: &QpShape,
    lambda: f64,
    slack_c: Option<&[f64]>,
    corrections: &[Correction],
    w: &[f64],
    u: &[f64],
    active_tol: f64,
) -> Result<KktReport, LearnError> {
    crate::problem::validate_lambda(lambda)?;
    shape.validate()?;
    let n = shape.cells();
    let m = shape.primitives;
    for (what, got, expected) in [("w", w.len(), n), ("u", u.len(), m)] {
        if got != expected {
            return Err(LearnError::ShapeMismatch {
                what: format!("candidate {what}"),
                expected,
                got,
            });
        }
    }
    let rows = rows_of(shape, corrections)?;
    // primal feasibility
    let mut primal = 0.0f64;
    let mut slack = Vec::with_capacity(rows.len());
    let mut active = Vec::new();
    // soft rows violated beyond the tolerance: multiplier C
    let mut saturated = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        let v = r.violation(w, u);
        slack.push(-v);
        let tol = active_tol * (1.0 + r.margin + r.abs_dot(w, u));
        if slack_c.is_some() {
            if v > tol {
                saturated.push(k);
            } else if -v <= tol {
                active.push(k);
            }
            continue;
        }
        primal = primal.max(v);
        if -v <= tol {
            active.push(k);
        }
    }
    for &x in w {
        primal = primal.max(-x);
    }
    for &x in u {
        primal = primal.max(1.0 - x);
    }
    let at_w: Vec<bool> = w.iter().map(|&x| x <= active_tol).collect();
    let at_u: Vec<bool> = u.iter().map(|&x| x - 1.0 <= active_tol).collect();
    // gradient H d and the equations of the free variables
    let dw: Vec<f64> = w.iter().map(|x| x - 1.0).collect();
    let du: Vec<f64> = u.iter().map(|x| x - 1.0).collect();
    let (mut gw, mut gu) = hessian_mul(shape, lambda, &dw, &du);
    if let Some(c) = slack_c {
        for &k in &saturated {
            for &(j, g) in &rows[k].env {
                gw[j] += c[k] * g;
            }
            for (l, &g) in rows[k].motion.iter().enumerate() {
                gu[l] += c[k] * g;
            }
        }
    }
    let free: Vec<usize> = (0..n + m)
        .filter(|&i| if i < n { !at_w[i] } else { !at_u[i - n] })
        .collect();
    let mut pos = vec![usize::MAX; n + m];
    for (p, &i) in free.iter().enumerate() {
        pos[i] = p;
    }
    let grad = |i: usize| if i < n { gw[i] } else { gu[i - n] };
    let f: Vec<f64> = free.iter().map(|&i| grad(i)).collect();
    let cols: Vec<Vec<f64>> = active
        .iter()
        .map(|&k| {
            let mut c = vec![0.0; free.len()];
            for &(j, g) in &rows[k].env {
                if pos[j] != usize::MAX {
                    c[pos[j]] = g;
                }
            }
            for (l, &g) in rows[k].motion.iter().enumerate() {
                if pos[n + l] != usize::MAX {
                    c[pos[n + l]] = g;
                }
            }
            c
        })
        .collect();
    let mu = nnls(&cols, &f);
    // residual r = ∇f + Σ μ_k g_k over all variables
    let mut res_w = gw.clone();
    let mut res_u = gu.clone();
    for (&k, &x) in active.iter().zip(&mu) {
        for &(j, g) in &rows[k].env {
            res_w[j] += x * g;
        }
        for (l, &g) in rows[k].motion.iter().enumerate() {
            res_u[l] += x * g;
        }
    }
    let mut stationarity = 0.0f64;
    let mut dual = mu.iter().fold(0.0f64, |a, &x| a.max(-x));
    if let Some(c) = slack_c {
        dual = active
            .iter()
            .zip(&mu)
            .fold(dual, |a, (&k, &x)| a.max(x - c[k]));
    }
    let mut complementarity = 0.0f64;
    for (&k, &x) in active.iter().zip(&mu) {
        complementarity = complementarity.max(x * slack[k].abs());
    }
    let mut active_bounds = 0;
    for i in 0..n + m {
        let (r, at, gap) = if i < n {
            (res_w[i], at_w[i], w[i].abs())
        } else {
            (res_u[i - n], at_u[i - n], (u[i - n] - 1.0).abs())
        };
        if at {
            // ν_i = r_i must be ≥ 0
            active_bounds += 1;
            dual = dual.max(-r);
            complementarity = complementarity.max(r.max(0.0) * gap);
        } else {
            stationarity = stationarity.max(r.abs());
        }
    }
    Ok(KktReport {
        primal,
        dual,
        complementarity,
        stationarity,
        active_rows: active.len(),
        active_bounds,
    })
}

/// Lawson–Hanson nonnegative least squares: `min ‖C μ + f‖₂` over `μ ≥ 0`, `C` given by columns.
fn nnls(cols: &[Vec<f64>], f: &[f64]) -> Vec<f64> {
    let p = cols.len();
    let mut x = vec![0.0; p];
    if p == 0 {
        return x;
    }
    let neg_f: Vec<f64> = f.iter().map(|v| -v).collect();
    let scale = 1.0 + f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut passive = vec![false; p];
    // negative gradient of ½‖Cμ + f‖²: Cᵀ(−f − Cμ)
    let gradient = |x: &[f64]| -> Vec<f64> {
        let mut r = neg_f.clone();
        for (c, &xi) in cols.iter().zip(x) {
            if xi != 0.0 {
                for (ri, ci) in r.iter_mut().zip(c) {
                    *ri -= xi * ci;
                }
            }
        }
        cols.iter()
            .map(|c| c.iter().zip(&r).map(|(a, b)| a * b).sum())
            .collect()
    };
    for _outer in 0..3 * p + 10 {
        let g = gradient(&x);
        let cand = (0..p)
            .filter(|&j| !passive[j])
            .max_by(|&a, &b| g[a].total_cmp(&g[b]));
        let Some(j) = cand else { break };
        let cnorm = cols[j].iter().map(|v| v * v).sum::<f64>().sqrt();
        if g[j].is_nan() || g[j] <= 1e-13 * scale * cnorm.max(1.0) {
            break;
        }
        passive[j] = true;
        let mut stuck = false;
        for _inner in 0..3 * p + 10 {
            let idx: Vec<usize> = (0..p).filter(|&i| passive[i]).collect();
            let sub: Vec<Vec<f64>> = idx.iter().map(|&i| cols[i].clone()).collect();
            let Some(z) = lstsq(&sub, &neg_f) else {
                // dependent columns: drop the one just added and stop
                passive[j] = false;
                stuck = true;
                break;
            };
            if z.iter().all(|&v| v > 0.0) {
                for (&i, &v) in idx.iter().zip(&z) {
                    x[i] = v;
                }
                break;
            }
            let mut alpha = f64::INFINITY;
            for (&i, &v) in idx.iter().zip(&z) {
                if v <= 0.0 {
                    alpha = alpha.min(x[i] / (x[i] - v));
                }
            }
            for (&i, &v) in idx.iter().zip(&z) {
                x[i] += alpha * (v - x[i]);
                if x[i] <= 1e-300 {
                    x[i] = 0.0;
                    passive[i] = false;
                }
            }
        }
        if stuck {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_small() {
        // min ‖Cμ + f‖ with C = I, f = (−1, 2): μ = (1, 0)
        let x = nnls(&[vec![1.0, 0.0], vec![0.0, 1.0]], &[-1.0, 2.0]);
        assert!((x[0] - 1.0).abs() < 1e-14 && x[1] == 0.0);
    }
}
