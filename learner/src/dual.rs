//! The default, exact solver of eq. (11): a dual active-set method (Goldfarb & Idnani, 1983)
//! that works in the space of the few constraint rows instead of the `n` cells.
//!
//! In `d = x − 1` form the problem is `min ½ dᵀHd` s.t. `a_i·d ≤ b_i`, where the rows `a_i` are
//! the correction rows `g_k` (eq. 10) and the bounds `−e_j·d ≤ 1` (`w_j ≥ 0`), `−e_l·d ≤ 0`
//! (`u_l ≥ 1`). `H` is the same for the whole trial, so `H_ww` is factored once,
//! `P H_ww Pᵀ = L Lᵀ` (faer supernodal sparse Cholesky; `P` is a nested-dissection order of the
//! grid); `H_uu = 2I` is handled by division. Every *working* row `i` (all correction rows, plus
//! bound rows added lazily once seen violated) keeps its half-solve `z_i = L⁻¹ P a_i`, which is
//! sparse (only the part of `L` reachable from the row's cells is touched), and a row of the
//! small matrix `M = A H⁻¹ Aᵀ`, `M_ij = z_i·z_j + a_u,i·a_u,j / 2`. For multipliers `μ ≥ 0` on
//! the active set, `d = −H⁻¹ Σ μ_i a_i` and `a_i·d = −(Mμ)_i`, so the Goldfarb–Idnani
//! iteration over the working rows needs only `M`:
//!
//! 1. pick the most violated working row `p` (violation scaled by `√M_pp`);
//! 2. with the Cholesky factor of `M_AA`: `r = M_AA⁻¹ M_Ap`, `δ² = M_pp − M_pA r` (the step's
//!    curvature; `δ² ≈ 0` means `a_p` depends on the active rows);
//! 3. full step `t₂ = violation / δ²`, partial step `t₁ = min μ_j / r_j` over `r_j > 0`;
//!    neither possible ⇒ the dual is unbounded ⇒ the problem is infeasible;
//! 4. `μ_A −= t r`, `μ_p += t`; add `p` to the active set (full step) or drop the blocking row.
//!
//! When no working row is violated, the multipliers are recomputed exactly from the active set
//! (`M_AA μ_A = −b_A`), `d` is formed by one dense backward solve `d_w = −Pᵀ L⁻ᵀ Σ μ_i z_i`,
//! violated bounds are added as new working rows (the most violated first, in growing batches)
//! and the iteration continues. A new correction is one new working row: the previous active
//! set and multipliers are the warm start.
//!
//! With soft rows (`--slack C`, [`crate::Slack`]) every correction row's multiplier is capped,
//! `μ_k ≤ C`: a row whose multiplier reaches `C` joins the *saturated* set (violated by its
//! slack `ξ_k ≥ 0`, its multiplier fixed at `C`, its contribution to `d` constant), a step is
//! also limited by the entering row or an active row reaching `C`, and a saturated row found
//! over-satisfied enters again with a decreasing multiplier. The dual objective still rises with
//! every step, and the problem is never infeasible. Without slack every cap is `∞` and the
//! method is exactly the one above.
//!
//! Termination is exact: the method stops only when the KKT conditions hold, verified
//! explicitly at the end to a relative tolerance [`KKT_TOL`] = 1e-9: primal feasibility of every
//! row and bound, `μ ≥ 0`, complementary slackness (active rows hold with equality) and
//! stationarity `‖Hd + Aᵀμ‖∞ ≤ 1e-9 · max(1, ‖Aᵀμ‖∞)`, computed from `d` by the grid stencil.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::dense::Chol;
use crate::problem::{hessian_mul, hessian_ww_upper, ConstraintRow, QpShape};
use crate::sparse_chol::{grid_nested_dissection, SparseChol, SparseVec};
use crate::{Correction, LearnError, Method, SolveStatus, Update, WeightUpdate};

/// Relative tolerance to which the final KKT conditions are verified.
pub const KKT_TOL: f64 = 1e-9;
/// Relative tolerance below which a working row counts as satisfied inside the iteration.
const VIOL_TOL: f64 = 1e-11;
/// `δ² ≤ DEP_TOL · M_pp` means the entering row depends linearly on the active rows.
const DEP_TOL: f64 = 1e-11;
/// Bounds violated by less than this (in weight units) are snapped, not added as rows.
const BOUND_TOL: f64 = 1e-11;

/// The most entries of the correction rows' kept `H_ww⁻¹ a_w` ([`WorkRow::solved`]): 2²⁴
/// (128 MiB); the rows beyond take the dot products and backward solves instead.
const KEPT_SOLVED_ENTRIES_MAX: usize = 1 << 24;

/// What a working row constrains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    /// Correction row `k`: `g_k·d ≤ b_k`.
    Row(usize),
    /// `w_j ≥ 0`: `−d_j ≤ 1`.
    W(usize),
    /// `u_l ≥ 1`: `−d_l ≤ 0`.
    U(usize),
}

/// A working row `a·d ≤ b` with its cached half-solve: `z = L⁻¹ P a_w` (sparse, in the
/// factor's order; `P H_ww Pᵀ = L Lᵀ`) and the primitive part `a_u` (`H_uu = 2I`), so that
/// `a_i·H⁻¹a_j = z_i·z_j + a_u,i·a_u,j / 2` and `H⁻¹ Σ μ_j a_j = [Pᵀ L⁻ᵀ Σ μ_j z_j; Σ μ_j a_u,j / 2]`.
#[derive(Debug, Clone)]
struct WorkRow {
    kind: Kind,
    b: f64,
    /// (shared: a sample's solve starts from the learner's rows, a bound's is kept by the
    /// factor)
    z: Arc<SparseVec>,
    au: Vec<f64>,
    /// A correction row's `H_ww⁻¹ a_w` (original order; `None` for a bound, or a row beyond
    /// [`KEPT_SOLVED_ENTRIES_MAX`]), computed at the first sample that needs it and shared by
    /// every sample of the trial ([`WorkRow::solved`]).
    solved: Option<Arc<OnceLock<Vec<f64>>>>,
}

impl WorkRow {
    /// `H_ww⁻¹ a_w = Pᵀ L⁻ᵀ z` of a correction row, once per trial; `None` for a bound or a
    /// row that keeps none.
    fn solved(&self, factor: &SparseChol) -> Result<Option<&[f64]>, LearnError> {
        let Some(cell) = &self.solved else {
            return Ok(None);
        };
        if cell.get().is_none() {
            let mut dense = vec![0.0; factor.n()];
            self.z.axpy_into(1.0, &mut dense);
            // another sample may have set it first: the same values
            let _ = cell.set(backward(factor, dense)?);
        }
        cell.get()
            .map(|v| Some(v.as_slice()))
            .ok_or_else(not_supernodal)
    }
}

/// Everything that changes with the rows (the factor does not).
#[derive(Debug, Clone, Default)]
struct State {
    rows: Vec<ConstraintRow>,
    work: Vec<WorkRow>,
    /// Lower triangle of `M`: `m[i][j] = a_i·y_j`, `j ≤ i`.
    m: Vec<Vec<f64>>,
    bound_of: HashMap<Kind, usize>,
    /// Active working rows, in the order of `chol`.
    active: Vec<usize>,
    /// Working rows whose multiplier is at its cap `C` (soft rows only; never active).
    saturated: Vec<usize>,
    /// Soft rows: the cap `C_k` of every correction row's multiplier (`C` for `--slack C`, a
    /// learned `C_k ≤ C` under `--confidence adaptive`); empty for hard rows.
    caps: Vec<f64>,
    /// Cholesky factor of `M_AA`.
    chol: Chol,
    /// Multiplier of every working row (0 when not active).
    mu: Vec<f64>,
    w: Vec<f64>,
    u: Vec<f64>,
    active_bounds: usize,
    /// The centre `d₀` of a perturbed solve ([`DualActiveSet::solve_centred`]); `None` for the
    /// QP itself (`d₀ = 0`).
    centre: Option<Centre>,
}

/// The centre `d₀ = (d₀_w, d₀_u)` of a perturbed solve: the objective becomes
/// `½ (d − d₀)ᵀH(d − d₀)`, i.e. eq. (12) plus the linear term `−(Hd₀)ᵀd` (perturb-and-MAP,
/// `crate::sample`). The iteration works in `e = d − d₀`: rows `g_k·e ≤ b_k − g_k·d₀`, bounds
/// `e_w ≥ −1 − d₀_w`, `e_u ≥ −d₀_u`.
#[derive(Debug, Clone)]
struct Centre {
    w: Vec<f64>,
    u: Vec<f64>,
}

/// `Pᵀ L⁻ᵀ v` ([`SparseChol::backward`]), or why not.
fn backward(factor: &SparseChol, v: Vec<f64>) -> Result<Vec<f64>, LearnError> {
    factor.backward(v).ok_or_else(not_supernodal)
}

/// The error of a factor that is not supernodal (the dual solver's factor always is).
fn not_supernodal() -> LearnError {
    LearnError::SolverFailed {
        method: Method::Dual,
        reason: "the Hessian factor is not supernodal".to_string(),
    }
}

/// Snapshot to roll back a failed push.
struct Mark {
    rows: usize,
    work: usize,
    caps: Vec<f64>,
    active: Vec<usize>,
    saturated: Vec<usize>,
    chol: Chol,
    mu: Vec<f64>,
}

/// The dual active-set learner ([`Method::Dual`]); see the module documentation.
#[derive(Debug)]
pub struct DualActiveSet {
    shape: QpShape,
    lambda: f64,
    /// `P H_ww Pᵀ = L Lᵀ`, factored once.
    factor: SparseChol,
    /// `n` zeros, scratch space for the sparse solves.
    scratch: Vec<f64>,
    /// The cap `C` of the correction rows' multipliers (`--slack C`); `None`: hard rows.
    slack: Option<f64>,
    st: State,
}

impl DualActiveSet {
    /// Validates λ and the shape, and factors `H_ww = 4λL + 2(1 − λ)I` (eq. 12).
    pub fn new(shape: QpShape, lambda: f64) -> Result<Self, LearnError> {
        crate::problem::validate_lambda(lambda)?;
        shape.validate()?;
        let n = shape.cells();
        let order = grid_nested_dissection(shape.width, shape.height);
        let factor = SparseChol::from_upper_triplets(
            n,
            &hessian_ww_upper(&shape, lambda),
            Some(&order),
            true,
        )
        .map_err(|reason| LearnError::SolverFailed {
            method: Method::Dual,
            reason,
        })?;
        Ok(Self {
            shape,
            lambda,
            factor,
            scratch: vec![0.0; n],
            slack: None,
            st: State::fresh(&shape),
        })
    }

    /// The same learner with soft correction rows: slack penalty `c` (`--slack C`, finite and
    /// `> 0`, checked by [`crate::new_update_with_slack`]).
    pub fn with_slack(mut self, c: f64) -> Self {
        self.slack = Some(c);
        self
    }

    /// The multipliers of the correction rows at the current solution (one per row, `≥ 0`).
    pub fn row_multipliers(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.st.rows.len()];
        for (i, wr) in self.st.work.iter().enumerate() {
            if let Kind::Row(k) = wr.kind {
                out[k] = self.st.mu[i];
            }
        }
        out
    }
}

impl State {
    fn fresh(shape: &QpShape) -> Self {
        State {
            w: vec![1.0; shape.cells()],
            u: vec![1.0; shape.primitives],
            ..State::default()
        }
    }

    /// The lower bound of `e_w[j]` (`−1` for the QP itself).
    fn lo_w(&self, j: usize) -> f64 {
        -1.0 - self.centre.as_ref().map_or(0.0, |c| c.w[j])
    }

    /// The lower bound of `e_u[l]` (`0` for the QP itself).
    fn lo_u(&self, l: usize) -> f64 {
        -self.centre.as_ref().map_or(0.0, |c| c.u[l])
    }

    fn mark(&self) -> Mark {
        Mark {
            rows: self.rows.len(),
            work: self.work.len(),
            caps: self.caps.clone(),
            active: self.active.clone(),
            saturated: self.saturated.clone(),
            chol: self.chol.clone(),
            mu: self.mu.clone(),
        }
    }

    fn rollback(&mut self, mk: Mark) {
        self.rows.truncate(mk.rows);
        self.caps = mk.caps;
        self.work.truncate(mk.work);
        self.m.truncate(mk.work);
        self.bound_of.retain(|_, &mut i| i < mk.work);
        self.active = mk.active;
        self.saturated = mk.saturated;
        self.chol = mk.chol;
        self.mu = mk.mu;
    }

    fn mij(&self, i: usize, j: usize) -> f64 {
        if j <= i {
            self.m[i][j]
        } else {
            self.m[j][i]
        }
    }

    /// Adds working rows of these kinds: one sparse half-solve each, and their rows of `M`.
    fn add_work(
        &mut self,
        factor: &SparseChol,
        scratch: &mut [f64],
        kinds: &[Kind],
        shape: &QpShape,
    ) -> Result<(), LearnError> {
        let m = shape.primitives;
        for &kind in kinds {
            let (env, au, b): (Vec<(usize, f64)>, Vec<f64>, f64) = match kind {
                Kind::Row(k) => (
                    self.rows[k].env.clone(),
                    self.rows[k].motion.clone(),
                    self.rows[k].rhs,
                ),
                Kind::W(j) => (vec![(j, -1.0)], vec![0.0; m], -self.lo_w(j)),
                Kind::U(l) => {
                    let mut au = vec![0.0; m];
                    au[l] = -1.0;
                    (Vec::new(), au, -self.lo_u(l))
                }
            };
            // a bound's half-solve depends on the factor alone: kept by it once computed
            let z = match kind {
                Kind::W(j) => factor.forward_neg_unit(j, scratch),
                _ => factor.forward_sparse(&env, scratch).map(Arc::new),
            }
            .ok_or_else(not_supernodal)?;
            // a dense vector per correction row, while they fit in KEPT_SOLVED_ENTRIES_MAX
            let solved = match kind {
                Kind::Row(k) => ((k + 1).saturating_mul(shape.cells()) <= KEPT_SOLVED_ENTRIES_MAX)
                    .then(|| Arc::new(OnceLock::new())),
                _ => None,
            };
            self.work.push(WorkRow {
                kind,
                b,
                z,
                au,
                solved,
            });
            let p = self.work.len() - 1;
            if !matches!(kind, Kind::Row(_)) {
                self.bound_of.insert(kind, p);
            }
            // row p of M: z_p·z_j + a_u,p·a_u,j / 2 for j ≤ p (z_p is zero before its first
            // position, and empty for a motion bound)
            let wp = &self.work[p];
            wp.z.axpy_into(1.0, scratch);
            let first = wp.z.idx.first().copied();
            let mut row = Vec::with_capacity(p + 1);
            for wj in &self.work {
                let u: f64 = wp.au.iter().zip(&wj.au).map(|(a, b)| a * b).sum();
                // a sample's bound `−e_c` against a correction row: `−(H_ww⁻¹ a_w)_c`, kept
                // (the learner's own solve keeps the dot products it has always taken)
                let kept = match kind {
                    Kind::W(c) if self.centre.is_some() => wj.solved(factor)?.map(|y| -y[c]),
                    _ => None,
                };
                let z =
                    kept.unwrap_or_else(|| first.map_or(0.0, |f| wj.z.dot_dense_from(scratch, f)));
                row.push(z + u / 2.0);
            }
            for &i in &wp.z.idx {
                scratch[i as usize] = 0.0;
            }
            self.m.push(row);
            self.mu.push(0.0);
        }
        Ok(())
    }

    /// `a_i·d − b_i` from the multipliers (`a_i·d = −(Mμ)_i`) and its tolerance.
    fn slack(&self, i: usize, support: &[usize]) -> (f64, f64) {
        let mut s = 0.0;
        let mut mag = 0.0;
        for &j in support {
            let t = self.mij(i, j) * self.mu[j];
            s -= t;
            mag += t.abs();
        }
        let b = self.work[i].b;
        (s - b, VIOL_TOL * (1.0 + b.abs() + mag))
    }

    /// The cap of working row `i`'s multiplier: `C_k` for a soft correction row, else `∞`.
    fn cap(&self, i: usize, slack: Option<&[f64]>) -> f64 {
        match (self.work[i].kind, slack) {
            (Kind::Row(k), Some(c)) => c[k],
            _ => f64::INFINITY,
        }
    }

    /// Goldfarb–Idnani iterations over the working rows until none violates its KKT condition
    /// (hard rows: none is violated; soft rows also: none below its cap is violated and none at
    /// its cap is over-satisfied).
    fn iterate(&mut self, iters: &mut u32, slack: Option<&[f64]>) -> Result<(), LearnError> {
        let limit = 50 * (self.work.len() as u64 + 10) + 10_000;
        let mut steps: u64 = 0;
        // the entering row and the direction of its multiplier (+1 up, −1 down)
        let mut entering: Option<(usize, f64)> = None;
        loop {
            steps += 1;
            if steps > limit {
                return Err(LearnError::SolverFailed {
                    method: Method::Dual,
                    reason: format!("no convergence after {limit} active-set steps (cycling?)"),
                });
            }
            let mut support = self.active.clone();
            support.extend_from_slice(&self.saturated);
            if let Some((p, _)) = entering {
                support.push(p);
            }
            let (p, dir) = match entering {
                Some(e) => e,
                None => {
                    // most violated working row, violation scaled by its H⁻¹-norm √M_pp
                    let mut best: Option<(f64, usize, f64)> = None;
                    for i in 0..self.work.len() {
                        if self.active.contains(&i) {
                            continue;
                        }
                        let (v, tol) = self.slack(i, &support);
                        let dir = if v > tol && self.mu[i] < self.cap(i, slack) {
                            1.0
                        } else if v < -tol && self.mu[i] > 0.0 {
                            -1.0
                        } else {
                            continue;
                        };
                        let score = dir * v / self.mij(i, i).max(1e-300).sqrt();
                        if best.is_none_or(|(s, _, _)| score > s) {
                            best = Some((score, i, dir));
                        }
                    }
                    match best {
                        Some((_, p, dir)) => {
                            // a saturated row leaves its cap as it enters
                            self.saturated.retain(|&j| j != p);
                            (p, dir)
                        }
                        None => return Ok(()),
                    }
                }
            };
            entering = Some((p, dir));
            let map: Vec<f64> = self.active.iter().map(|&j| self.mij(j, p)).collect();
            let l = self.chol.forward(&map);
            let mpp = self.mij(p, p);
            let delta2 = mpp - l.iter().map(|v| v * v).sum::<f64>();
            let r = self.chol.backward(&l);
            let mut support = self.active.clone();
            support.extend_from_slice(&self.saturated);
            support.push(p);
            let (viol, _) = self.slack(p, &support);
            let dependent = delta2.is_nan() || delta2 <= DEP_TOL * mpp;
            let t2 = if dependent {
                f64::INFINITY
            } else {
                (dir * viol).max(0.0) / delta2
            };
            // the entering row's own multiplier reaching its cap (up) or 0 (down)
            let t_cap = if dir > 0.0 {
                self.cap(p, slack) - self.mu[p]
            } else {
                self.mu[p]
            };
            let mut t1 = f64::INFINITY;
            let mut block = None;
            for (idx, &j) in self.active.iter().enumerate() {
                let rr = dir * r[idx];
                if rr > 0.0 {
                    let t = self.mu[j] / rr;
                    if t < t1 {
                        t1 = t;
                        block = Some((idx, false));
                    }
                } else if rr < 0.0 {
                    let cap = self.cap(j, slack);
                    if cap.is_finite() {
                        let t = (cap - self.mu[j]) / -rr;
                        if t < t1 {
                            t1 = t;
                            block = Some((idx, true));
                        }
                    }
                }
            }
            if t1.is_infinite() && t2.is_infinite() && t_cap.is_infinite() {
                return Err(LearnError::Infeasible {
                    reason: format!(
                        "{} is violated by {viol:.3e}, depends linearly on the active constraints and no multiplier can decrease (dual unbounded)",
                        self.describe(p)
                    ),
                });
            }
            *iters += 1;
            let t = t1.min(t2).min(t_cap);
            for (idx, &j) in self.active.iter().enumerate() {
                let cap = self.cap(j, slack);
                self.mu[j] = (self.mu[j] - t * (dir * r[idx])).max(0.0).min(cap);
            }
            self.mu[p] += dir * t;
            match block {
                Some((k, to_cap)) if t1 < t2.min(t_cap) => {
                    // partial step: the blocking row leaves the active set, at 0 or at its cap
                    let j = self.active[k];
                    self.active.remove(k);
                    self.chol.remove(k);
                    if to_cap {
                        self.mu[j] = self.cap(j, slack);
                        self.saturated.push(j);
                    } else {
                        self.mu[j] = 0.0;
                    }
                }
                _ if t_cap < t2 => {
                    // the entering row reached its cap (it saturates) or 0 (it leaves)
                    if dir > 0.0 {
                        self.mu[p] = self.cap(p, slack);
                        self.saturated.push(p);
                    } else {
                        self.mu[p] = 0.0;
                    }
                    entering = None;
                }
                _ => {
                    self.chol.append(l, delta2.sqrt());
                    self.active.push(p);
                    entering = None;
                }
            }
        }
    }

    fn describe(&self, i: usize) -> String {
        match self.work[i].kind {
            Kind::Row(k) => format!("correction row {k}"),
            Kind::W(j) => format!("bound w[{j}] >= 0"),
            Kind::U(l) => format!("bound u[{l}] >= 1"),
        }
    }

    /// Re-solves `M_AA μ_A = −b_A` (the exact multipliers of the active set); keeps the
    /// iteration's multipliers if rounding would make any of them negative.
    fn refine_multipliers(&mut self, slack: Option<&[f64]>) {
        let mut b: Vec<f64> = self.active.iter().map(|&j| -self.work[j].b).collect();
        if !self.saturated.is_empty() {
            // M_AA μ_A = −b_A − M_AE μ_E: the saturated rows' fixed multipliers
            for (bi, &i) in b.iter_mut().zip(&self.active) {
                for &e in &self.saturated {
                    *bi -= self.mij(i, e) * self.mu[e];
                }
            }
        }
        let mu = self.chol.solve(&b);
        let scale = mu.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        let caps: Vec<f64> = self.active.iter().map(|&j| self.cap(j, slack)).collect();
        if mu
            .iter()
            .zip(&caps)
            .all(|(v, cap)| v.is_finite() && *v >= -1e-12 * scale && *v <= cap + 1e-12 * scale)
        {
            for ((&j, v), cap) in self.active.iter().zip(mu).zip(caps) {
                self.mu[j] = v.max(0.0).min(cap);
            }
        }
    }

    /// `d = −H⁻¹ Σ_{j∈A} μ_j a_j`: one dense backward solve; in a sample's solve while only
    /// correction rows hold, their kept `H_ww⁻¹ a_w` summed instead.
    fn primal(
        &self,
        factor: &SparseChol,
        shape: &QpShape,
    ) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        let mut v = vec![0.0; shape.cells()];
        let mut du = vec![0.0; shape.primitives];
        let holding = || self.active.iter().chain(&self.saturated);
        // `v` is `d_w` itself from the kept vectors, else `−Σ μ_j z_j` for a backward solve
        let kept = self.centre.is_some() && holding().all(|&j| self.work[j].solved.is_some());
        for &j in holding() {
            let (mu, wr) = (self.mu[j], &self.work[j]);
            let y = if kept { wr.solved(factor)? } else { None };
            match y {
                Some(y) => v.iter_mut().zip(y).for_each(|(d, y)| *d -= mu * y),
                None => wr.z.axpy_into(-mu, &mut v),
            }
            for (d, a) in du.iter_mut().zip(&wr.au) {
                *d -= mu * a / 2.0;
            }
        }
        if kept {
            return Ok((v, du));
        }
        Ok((backward(factor, v)?, du))
    }

    /// Solves to optimality over all constraints: iterate, then add violated bounds, repeat.
    fn solve(
        &mut self,
        factor: &SparseChol,
        scratch: &mut [f64],
        shape: &QpShape,
        lambda: f64,
        soft: bool,
    ) -> Result<Update, LearnError> {
        let start = Instant::now();
        let caps = soft.then(|| self.caps.clone());
        let slack = caps.as_deref();
        let mut iters = 0u32;
        if self.rows.is_empty() && self.centre.is_none() {
            return Ok(self.finish(
                vec![0.0; shape.cells()],
                vec![0.0; shape.primitives],
                0,
                start,
            ));
        }
        // (a soft zero row is simply violated by ξ_k = ε_k at its cap)
        if let Some(k) = self
            .rows
            .iter()
            .position(|r| r.is_zero())
            .filter(|_| slack.is_none())
        {
            return Err(LearnError::Infeasible {
                reason: format!(
                    "correction row {k} has the presented path's features exactly, so 0 <= -epsilon would be required"
                ),
            });
        }
        let mut batch = 16usize;
        loop {
            self.iterate(&mut iters, slack)?;
            self.refine_multipliers(slack);
            let (dw, du) = self.primal(factor, shape)?;
            // violated bounds not yet working rows
            let mut viol: Vec<(f64, Kind)> = Vec::new();
            for (j, &d) in dw.iter().enumerate() {
                let lo = self.lo_w(j);
                if d < lo - BOUND_TOL && !self.bound_of.contains_key(&Kind::W(j)) {
                    viol.push((lo - d, Kind::W(j)));
                }
            }
            for (l, &d) in du.iter().enumerate() {
                let lo = self.lo_u(l);
                if d < lo - BOUND_TOL && !self.bound_of.contains_key(&Kind::U(l)) {
                    viol.push((lo - d, Kind::U(l)));
                }
            }
            if viol.is_empty() {
                self.verify(shape, lambda, &dw, &du, slack)?;
                return Ok(self.finish(dw, du, iters, start));
            }
            viol.sort_by(|a, b| b.0.total_cmp(&a.0));
            viol.truncate(batch);
            batch = (batch * 2).min(1024);
            let kinds: Vec<Kind> = viol.into_iter().map(|(_, k)| k).collect();
            self.add_work(factor, scratch, &kinds, shape)?;
        }
    }

    /// Explicit KKT verification of the final point (see [`KKT_TOL`]).
    fn verify(
        &self,
        shape: &QpShape,
        lambda: f64,
        dw: &[f64],
        du: &[f64],
        slack: Option<&[f64]>,
    ) -> Result<(), LearnError> {
        let fail = |what: String| LearnError::SolverFailed {
            method: Method::Dual,
            reason: format!("KKT verification failed: {what}"),
        };
        // stationarity: H d + Σ μ_j a_j = 0
        let (mut gw, mut gu) = hessian_mul(shape, lambda, dw, du);
        let mut aw = vec![0.0; dw.len()];
        let mut au = vec![0.0; du.len()];
        for &j in self.active.iter().chain(&self.saturated) {
            let mu = self.mu[j];
            match self.work[j].kind {
                Kind::Row(k) => {
                    for &(c, g) in &self.rows[k].env {
                        aw[c] += mu * g;
                    }
                    for (a, g) in au.iter_mut().zip(&self.rows[k].motion) {
                        *a += mu * g;
                    }
                }
                Kind::W(c) => aw[c] -= mu,
                Kind::U(l) => au[l] -= mu,
            }
        }
        let scale = aw.iter().chain(&au).fold(1.0f64, |a, v| a.max(v.abs()));
        for (g, a) in gw.iter_mut().zip(&aw).chain(gu.iter_mut().zip(&au)) {
            *g += a;
        }
        let stat = gw.iter().chain(&gu).fold(0.0f64, |a, v| a.max(v.abs()));
        if stat.is_nan() || stat > KKT_TOL * scale {
            return Err(fail(format!(
                "stationarity residual {stat:.3e} (scale {scale:.3e})"
            )));
        }
        // primal feasibility of the rows, complementary slackness of the active ones
        for (i, wr) in self.work.iter().enumerate() {
            if let Kind::Row(k) = wr.kind {
                let r = &self.rows[k];
                let v = r.dot(dw, du) - r.rhs;
                let tol = KKT_TOL * (1.0 + r.rhs.abs() + r.abs_dot(dw, du));
                if self.saturated.contains(&i) {
                    // at its cap C: violated by its slack ξ_k = v ≥ 0
                    if v < -tol || Some(self.mu[i]) != slack.map(|c| c[k]) {
                        return Err(fail(format!(
                            "saturated correction row {k} has multiplier {:.3e} and slack {v:.3e}",
                            self.mu[i]
                        )));
                    }
                    continue;
                }
                if v > tol {
                    return Err(fail(format!("correction row {k} violated by {v:.3e}")));
                }
                if slack.is_some_and(|c| self.mu[i] > c[k]) {
                    return Err(fail(format!(
                        "correction row {k} has multiplier {:.3e} above its cap",
                        self.mu[i]
                    )));
                }
                if self.mu[i] > 0.0 && v.abs() > tol {
                    return Err(fail(format!(
                        "correction row {k} has multiplier {:.3e} but slack {v:.3e}",
                        self.mu[i]
                    )));
                }
            }
        }
        for &j in &self.active {
            let (v, tol) = match self.work[j].kind {
                Kind::W(c) => (dw[c] - self.lo_w(c), KKT_TOL),
                Kind::U(l) => (du[l] - self.lo_u(l), KKT_TOL),
                Kind::Row(_) => continue,
            };
            if v.abs() > tol {
                return Err(fail(format!(
                    "active {} has slack {v:.3e}",
                    self.describe(j)
                )));
            }
        }
        // bounds (working bound rows were satisfied to VIOL_TOL, others to BOUND_TOL)
        let worst = dw
            .iter()
            .enumerate()
            .map(|(j, d)| self.lo_w(j) - d)
            .chain(du.iter().enumerate().map(|(l, d)| self.lo_u(l) - d))
            .fold(0.0f64, f64::max);
        if worst > KKT_TOL {
            return Err(fail(format!("a bound is violated by {worst:.3e}")));
        }
        Ok(())
    }

    /// Stores the answer `x = 1 + d₀ + e` (bounds snapped exactly) and reports it.
    fn finish(&mut self, dw: Vec<f64>, du: Vec<f64>, iterations: u32, start: Instant) -> Update {
        let (cw, cu) = match &self.centre {
            Some(c) => (c.w.as_slice(), c.u.as_slice()),
            None => (&[][..], &[][..]),
        };
        let at = |c: &[f64], i: usize| c.get(i).copied().unwrap_or(0.0);
        let mut w: Vec<f64> = dw
            .into_iter()
            .enumerate()
            .map(|(j, d)| (1.0 + at(cw, j) + d).max(0.0))
            .collect();
        let mut u: Vec<f64> = du
            .into_iter()
            .enumerate()
            .map(|(l, d)| (1.0 + at(cu, l) + d).max(1.0))
            .collect();
        let mut active_bounds = 0;
        for &j in &self.active {
            match self.work[j].kind {
                Kind::W(c) => {
                    w[c] = 0.0;
                    active_bounds += 1;
                }
                Kind::U(l) => {
                    u[l] = 1.0;
                    active_bounds += 1;
                }
                Kind::Row(_) => {}
            }
        }
        self.w = w;
        self.u = u;
        self.active_bounds = active_bounds;
        Update {
            w: self.w.clone(),
            u: self.u.clone(),
            status: SolveStatus::Solved,
            iterations,
            solve_time: start.elapsed(),
            active_bounds,
        }
    }
}

impl DualActiveSet {
    /// The solution of the QP with its centre moved from `d = 0` to `d₀ = (d0w, d0u)`:
    /// `min ½ (d − d₀)ᵀH(d − d₀)` under the same rows and bounds, i.e. eq. (12) with the linear
    /// term `−(Hd₀)ᵀd` added (one perturb-and-MAP sample, `crate::sample`). Reuses the rows'
    /// half-solves and their block of `M`; the learner's own state is left as it is (so it takes
    /// `&self`, and many centres can be solved at once). Returns the weights `(w, u)`.
    pub(crate) fn solve_centred(
        &self,
        d0w: Vec<f64>,
        d0u: Vec<f64>,
    ) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        let mut st = State::fresh(&self.shape);
        st.rows = self
            .st
            .rows
            .iter()
            .map(|r| {
                let mut r = r.clone();
                r.rhs -= r.dot(&d0w, &d0u);
                r
            })
            .collect();
        let rows: Vec<usize> = (0..self.st.work.len())
            .filter(|&i| matches!(self.st.work[i].kind, Kind::Row(_)))
            .collect();
        for (p, &i) in rows.iter().enumerate() {
            let mut wr = self.st.work[i].clone();
            if let Kind::Row(k) = wr.kind {
                wr.b = st.rows[k].rhs;
            }
            st.work.push(wr);
            st.m.push((0..=p).map(|q| self.st.mij(i, rows[q])).collect());
            st.mu.push(0.0);
        }
        st.centre = Some(Centre { w: d0w, u: d0u });
        // scratch of its own, so that samples are solved in parallel
        let mut scratch = vec![0.0; self.shape.cells()];
        let up = st.solve(&self.factor, &mut scratch, &self.shape, self.lambda, false)?;
        Ok((up.w, up.u))
    }

    /// `d₀_w = Pᵀ L⁻ᵀ ξ` for a vector `ξ` of independent standard normals: a draw of
    /// `N(0, H_ww⁻¹)` (`H_ww = Pᵀ L Lᵀ P`), one dense backward solve.
    pub(crate) fn gaussian_w(&self, xi: Vec<f64>) -> Result<Vec<f64>, LearnError> {
        backward(&self.factor, xi)
    }

    /// The shape of the problem.
    pub(crate) fn shape(&self) -> QpShape {
        self.shape
    }
}

impl crate::confidence::RowCaps for DualActiveSet {
    /// Re-solves from `μ = 0` (a cold start over the cached working rows and their block of
    /// `M`: lowering a cap can make the old multipliers infeasible for the dual). On `Err` the
    /// learner is as before.
    fn solve_with_caps(&mut self, caps: &[f64]) -> Result<Update, LearnError> {
        let start = Instant::now();
        let before = self.st.clone();
        self.st.caps = caps.to_vec();
        self.st.active.clear();
        self.st.saturated.clear();
        self.st.chol = Chol::default();
        self.st.mu.iter_mut().for_each(|m| *m = 0.0);
        match self.st.solve(
            &self.factor,
            &mut self.scratch,
            &self.shape,
            self.lambda,
            true,
        ) {
            Ok(mut up) => {
                up.solve_time = start.elapsed();
                Ok(up)
            }
            Err(e) => {
                self.st = before;
                Err(e)
            }
        }
    }
}

impl WeightUpdate for DualActiveSet {
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError> {
        let start = Instant::now();
        let row = ConstraintRow::new(&self.shape, c, self.st.rows.len())?;
        let mark = self.st.mark();
        let k = self.st.rows.len();
        self.st.rows.push(row);
        if let Some(c) = self.slack {
            self.st.caps.push(c);
        }
        let res = self
            .st
            .add_work(
                &self.factor,
                &mut self.scratch,
                &[Kind::Row(k)],
                &self.shape,
            )
            .and_then(|()| {
                self.st.solve(
                    &self.factor,
                    &mut self.scratch,
                    &self.shape,
                    self.lambda,
                    self.slack.is_some(),
                )
            });
        match res {
            Ok(mut up) => {
                up.solve_time = start.elapsed();
                Ok(up)
            }
            Err(e) => {
                self.st.rollback(mark);
                Err(e)
            }
        }
    }

    /// Replays the rows one push at a time, in their order: the very operations of the run that
    /// learned them, so a resumed trial's weights (and the later updates, which start from this
    /// state) are those of the uninterrupted run to the last bit. (Adding every row at once and
    /// solving from scratch reaches the same optimum by other roundings.)
    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError> {
        let start = Instant::now();
        crate::problem::rows_of(&self.shape, rows)?;
        let before = std::mem::replace(&mut self.st, State::fresh(&self.shape));
        let mut last = None;
        for c in rows {
            match self.push(c) {
                Ok(up) => last = Some(up),
                Err(e) => {
                    self.st = before;
                    return Err(e);
                }
            }
        }
        let mut up = match last {
            Some(up) => up,
            None => {
                let st = &mut self.st;
                match st.solve(
                    &self.factor,
                    &mut self.scratch,
                    &self.shape,
                    self.lambda,
                    self.slack.is_some(),
                ) {
                    Ok(up) => up,
                    Err(e) => {
                        self.st = before;
                        return Err(e);
                    }
                }
            }
        };
        up.solve_time = start.elapsed();
        Ok(up)
    }

    fn weights(&self) -> (&[f64], &[f64]) {
        (&self.st.w, &self.st.u)
    }

    fn len(&self) -> usize {
        self.st.rows.len()
    }

    fn method(&self) -> Method {
        Method::Dual
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::PathFeatures;

    #[test]
    fn single_row_closed_form() {
        // one row g·d ≤ b with H = 2I (λ = 0): d = b g / |g|² when violated (no bound active)
        let shape = QpShape {
            width: 3,
            height: 1,
            primitives: 1,
        };
        let mut s = DualActiveSet::new(shape, 0.0).unwrap();
        let c = Correction::new(
            PathFeatures {
                env: vec![(0, 1.0)],
                motion: vec![0.0],
            },
            PathFeatures {
                env: vec![(1, 1.0)],
                motion: vec![0.0],
            },
            0.5,
        );
        // g = e1 − e0, b = −0.5, need w1 − w0 ≤ −0.5: d = (0.25, −0.25)
        let up = s.push(&c).unwrap();
        assert!((up.w[0] - 1.25).abs() < 1e-14 && (up.w[1] - 0.75).abs() < 1e-14);
        assert_eq!(up.w[2], 1.0);
        assert_eq!(s.row_multipliers().len(), 1);
    }
}
