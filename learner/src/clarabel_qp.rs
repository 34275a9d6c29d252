//! The reference solver of eq. (11): Clarabel 0.11 (interior point) on the `d = x − 1` form,
//! followed by polishing on the active set it identifies.
//!
//! Interior-point answers are off by up to 1e-4 near active bounds (cells at `w = 0`) even at tight
//! tolerances, so the raw answer is polished: the rows and bounds Clarabel identifies as active
//! (multiplier `z` larger than slack `s`) are imposed as equalities (bounds by fixing their
//! variables), and the equality-constrained KKT system is solved exactly by a Schur complement
//! in the row multipliers (sparse Cholesky of `H_FF` over the free cells). The polished point is
//! accepted only if it is feasible and every multiplier is `≥ 0` (relative tolerance 1e-9); if
//! not, the active set is corrected (violated constraints added, negative multipliers dropped) for
//! a few rounds, and if that fails the raw answer is returned with
//! [`SolveStatus::Approximate`]. Clarabel has no warm start: every push builds a new solver.
//!
//! With soft rows (`--slack C`, [`crate::Slack`]) the variables are `[d; ξ]`: each row reads
//! `g_k·d − ξ_k ≤ b_k`, `ξ ≥ 0`, and the objective adds `C Σ ξ_k`. Polishing then knows three
//! kinds of rows: active (equality, `0 ≤ μ_k ≤ C`), saturated (`ξ_k > 0`, `μ_k = C`, a constant
//! term in the stationarity equations) and inactive.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};

use crate::dense::Chol;
use crate::problem::{hessian_ww_upper, rows_of, ConstraintRow, QpShape};
use crate::sparse_chol::SparseChol;
use crate::{Correction, LearnError, Method, SolveStatus, Update, WeightUpdate};

/// Clarabel's gap and feasibility tolerances (1e-12 does not converge reliably).
const IPM_TOL: f64 = 1e-10;
/// Relative tolerance of the polished point's feasibility and multiplier signs.
const POLISH_TOL: f64 = 1e-9;
/// Active-set corrections tried before giving up polishing.
const POLISH_ROUNDS: usize = 8;

/// The Clarabel learner ([`Method::Clarabel`]); see the module documentation.
#[derive(Debug)]
pub struct ClarabelQp {
    shape: QpShape,
    lambda: f64,
    /// Upper triangle of `H` (cells then primitives), built once.
    p: CscMatrix<f64>,
    rows: Vec<ConstraintRow>,
    w: Vec<f64>,
    u: Vec<f64>,
    /// The slack penalty `C` of soft rows (`--slack C`); `None`: the paper's hard rows.
    slack: Option<f64>,
    /// Soft rows: the penalty `C_k` of every row's slack (`C`, or learned under
    /// `--confidence adaptive`); empty for hard rows.
    caps: Vec<f64>,
}

/// An exactly solved equality-constrained subproblem.
struct EqSolution {
    dw: Vec<f64>,
    du: Vec<f64>,
    /// Multiplier per correction row (0 outside the active set).
    mu: Vec<f64>,
    /// Multiplier per fixed cell / primitive (0 for free ones).
    nu_w: Vec<f64>,
    nu_u: Vec<f64>,
}

impl ClarabelQp {
    /// Validates λ and the shape and assembles the Hessian.
    pub fn new(shape: QpShape, lambda: f64) -> Result<Self, LearnError> {
        crate::problem::validate_lambda(lambda)?;
        shape.validate()?;
        let n = shape.cells();
        let m = shape.primitives;
        let mut tr = hessian_ww_upper(&shape, lambda);
        tr.extend((0..m).map(|l| (n + l, n + l, 2.0)));
        let (i, j, v) = unzip3(tr);
        Ok(Self {
            shape,
            lambda,
            p: CscMatrix::new_from_triplets(n + m, n + m, i, j, v),
            rows: Vec::new(),
            w: vec![1.0; n],
            u: vec![1.0; m],
            slack: None,
            caps: Vec::new(),
        })
    }

    /// The same learner with soft correction rows: slack penalty `c` (`--slack C`, finite and
    /// `> 0`, checked by [`crate::new_update_with_slack`]).
    pub fn with_slack(mut self, c: f64) -> Self {
        self.slack = Some(c);
        self
    }

    fn fail(reason: String) -> LearnError {
        LearnError::SolverFailed {
            method: Method::Clarabel,
            reason,
        }
    }

    /// Solves eq. (11) with the given rows (soft ones with slack penalties `caps`, one per row);
    /// does not change `self`.
    fn solve(&self, rows: &[ConstraintRow], caps: Option<&[f64]>) -> Result<Update, LearnError> {
        let start = Instant::now();
        let n = self.shape.cells();
        let m = self.shape.primitives;
        if rows.is_empty() {
            return Ok(Update {
                w: vec![1.0; n],
                u: vec![1.0; m],
                status: SolveStatus::Solved,
                iterations: 0,
                solve_time: start.elapsed(),
                active_bounds: 0,
            });
        }
        let k = rows.len();
        // A = [G; −I], b = [b_k; 1 (w ≥ 0); 0 (u ≥ 1)], all in the nonnegative cone: A d ≤ b
        let mut tr: Vec<(usize, usize, f64)> = Vec::new();
        for (r, row) in rows.iter().enumerate() {
            tr.extend(row.env.iter().map(|&(j, g)| (r, j, g)));
            tr.extend(
                row.motion
                    .iter()
                    .enumerate()
                    .filter(|(_, g)| **g != 0.0)
                    .map(|(l, &g)| (r, n + l, g)),
            );
        }
        tr.extend((0..n + m).map(|i| (k + i, i, -1.0)));
        // soft rows: variables [d; ξ], g_k·d − ξ_k ≤ b_k and −ξ ≤ 0, objective + C Σ ξ_k
        let xi = if caps.is_some() { k } else { 0 };
        tr.extend((0..xi).map(|r| (r, n + m + r, -1.0)));
        tr.extend((0..xi).map(|r| (k + n + m + r, n + m + r, -1.0)));
        let (ai, aj, av) = unzip3(tr);
        let a = CscMatrix::new_from_triplets(k + n + m + xi, n + m + xi, ai, aj, av);
        let mut b: Vec<f64> = rows.iter().map(|r| r.rhs).collect();
        b.extend(std::iter::repeat_n(1.0, n));
        b.extend(std::iter::repeat_n(0.0, m));
        b.extend(std::iter::repeat_n(0.0, xi));
        let mut q = vec![0.0; n + m];
        q.extend(caps.unwrap_or(&[]).iter().copied());
        let cones = [NonnegativeConeT(k + n + m + xi)];
        let p_soft;
        let p = if xi > 0 {
            let mut tr = hessian_ww_upper(&self.shape, self.lambda);
            tr.extend((0..m).map(|l| (n + l, n + l, 2.0)));
            let (i, j, v) = unzip3(tr);
            p_soft = CscMatrix::new_from_triplets(n + m + xi, n + m + xi, i, j, v);
            &p_soft
        } else {
            &self.p
        };
        let mut iterations = 0;
        let mut raw: Option<(Vec<f64>, usize)> = None;
        // tight tolerances first; if Clarabel stalls there, once more at its default ones
        for tol in [IPM_TOL, 1e-8] {
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                .tol_gap_abs(tol)
                .tol_gap_rel(tol)
                .tol_feas(tol)
                .tol_ktratio(1e-6_f64.min(tol * 100.0))
                .max_iter(300)
                .build()
                .map_err(|e| Self::fail(format!("bad settings: {e}")))?;
            let mut solver = DefaultSolver::new(p, &q, &a, &b, &cones, settings)
                .map_err(|e| Self::fail(format!("could not set up Clarabel: {e}")))?;
            solver.solve();
            let sol = &solver.solution;
            iterations += sol.iterations;
            let converged = match sol.status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => true,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    return Err(LearnError::Infeasible {
                        reason: format!(
                            "Clarabel found a certificate of primal infeasibility ({:?})",
                            sol.status
                        ),
                    })
                }
                SolverStatus::MaxIterations
                | SolverStatus::InsufficientProgress
                | SolverStatus::NumericalError => false,
                other => {
                    return Err(Self::fail(format!(
                        "Clarabel stopped with status {other:?}"
                    )))
                }
            };
            let (x, z, s) = (&sol.x, &sol.z, &sol.s);
            // polishing verifies optimality itself, so even a stalled iterate may be polished
            if let Some((eq, fixed)) = self.polish(rows, z, s, caps)? {
                let w: Vec<f64> = eq.dw.iter().map(|d| (1.0 + d).max(0.0)).collect();
                let u: Vec<f64> = eq.du.iter().map(|d| (1.0 + d).max(1.0)).collect();
                return Ok(Update {
                    w,
                    u,
                    status: SolveStatus::Solved,
                    iterations,
                    solve_time: start.elapsed(),
                    active_bounds: fixed,
                });
            }
            if converged {
                let fixed = (0..n + m).filter(|&i| z[k + i] > s[k + i]).count();
                raw = Some((x.clone(), fixed));
                break;
            }
        }
        let Some((x, active_bounds)) = raw else {
            return Err(Self::fail(
                "Clarabel did not converge and its iterate could not be polished".to_string(),
            ));
        };
        let mut w: Vec<f64> = x[..n].iter().map(|d| 1.0 + d).collect();
        let mut u: Vec<f64> = x[n..n + m].iter().map(|d| 1.0 + d).collect();
        let status = SolveStatus::Approximate;
        w.iter_mut().for_each(|v| *v = v.max(0.0));
        u.iter_mut().for_each(|v| *v = v.max(1.0));
        Ok(Update {
            w,
            u,
            status,
            iterations,
            solve_time: start.elapsed(),
            active_bounds,
        })
    }

    /// Polishes on Clarabel's active set; `None` if no verified optimum was found.
    fn polish(
        &self,
        rows: &[ConstraintRow],
        z: &[f64],
        s: &[f64],
        caps: Option<&[f64]>,
    ) -> Result<Option<(EqSolution, usize)>, LearnError> {
        let n = self.shape.cells();
        let m = self.shape.primitives;
        let k = rows.len();
        // soft rows: saturated when ξ_k (the slack of ξ_k ≥ 0) exceeds its multiplier C − μ_k
        let xs = k + n + m;
        let mut sat: Vec<bool> = (0..k)
            .map(|i| caps.is_some() && s[xs + i] > z[xs + i])
            .collect();
        let mut act: Vec<bool> = (0..k).map(|i| !sat[i] && z[i] > s[i]).collect();
        let mut fix_w: Vec<bool> = (0..n).map(|i| z[k + i] > s[k + i]).collect();
        let mut fix_u: Vec<bool> = (0..m).map(|l| z[k + n + l] > s[k + n + l]).collect();
        for _ in 0..POLISH_ROUNDS {
            let eq = self.solve_equality(rows, &act, &sat, &fix_w, &fix_u, caps)?;
            let mscale = eq
                .mu
                .iter()
                .chain(&eq.nu_w)
                .chain(&eq.nu_u)
                .fold(1.0f64, |a, v| a.max(v.abs()));
            let mtol = POLISH_TOL * mscale;
            let mut changed = false;
            for (i, r) in rows.iter().enumerate() {
                let v = r.dot(&eq.dw, &eq.du) - r.rhs;
                let tol = POLISH_TOL * (1.0 + r.rhs.abs() + r.abs_dot(&eq.dw, &eq.du));
                if sat[i] {
                    if v < -tol {
                        // over-satisfied at μ = C: back to an equality
                        sat[i] = false;
                        act[i] = true;
                        changed = true;
                    }
                } else if act[i] && caps.is_some_and(|c| eq.mu[i] > c[i] + mtol) {
                    act[i] = false;
                    sat[i] = true;
                    changed = true;
                } else if !act[i] && v > tol {
                    act[i] = true;
                    changed = true;
                } else if act[i] && eq.mu[i] < -mtol {
                    act[i] = false;
                    changed = true;
                }
            }
            changed |= update_fixed(&mut fix_w, &eq.dw, &eq.nu_w, -1.0, mtol);
            changed |= update_fixed(&mut fix_u, &eq.du, &eq.nu_u, 0.0, mtol);
            if !changed {
                let fixed = fix_w.iter().chain(&fix_u).filter(|f| **f).count();
                return Ok(Some((eq, fixed)));
            }
        }
        Ok(None)
    }

    /// Solves `min ½ dᵀHd + C Σ_{k saturated} g_k·d` s.t. `g_k·d = b_k` (k active), `d_j = −1`
    /// (fixed cells), `d_l = 0` (fixed primitives) exactly (rows dependent on earlier active
    /// rows get multiplier 0). Without slack no row is saturated.
    fn solve_equality(
        &self,
        rows: &[ConstraintRow],
        act: &[bool],
        sat: &[bool],
        fix_w: &[bool],
        fix_u: &[bool],
        caps: Option<&[f64]>,
    ) -> Result<EqSolution, LearnError> {
        let shape = &self.shape;
        let n = shape.cells();
        let m = shape.primitives;
        let lambda = self.lambda;
        // free cells F, renumbered
        let mut idx = vec![usize::MAX; n];
        let mut nf = 0;
        for j in 0..n {
            if !fix_w[j] {
                idx[j] = nf;
                nf += 1;
            }
        }
        let hff: Vec<(usize, usize, f64)> = hessian_ww_upper(shape, lambda)
            .into_iter()
            .filter(|&(i, j, _)| idx[i] != usize::MAX && idx[j] != usize::MAX)
            .map(|(i, j, v)| (idx[i], idx[j], v))
            .collect();
        // H_FF d_F = −H_FB d_B − G_Fᵀ μ with d_B = −1: −H_FB d_B = −4λ · (fixed neighbours)
        let mut d0 = vec![0.0; nf];
        for (i, j) in shape.neighbour_pairs() {
            match (idx[i] != usize::MAX, idx[j] != usize::MAX) {
                (true, false) => d0[idx[i]] -= 4.0 * lambda,
                (false, true) => d0[idx[j]] -= 4.0 * lambda,
                _ => {}
            }
        }
        let active: Vec<usize> = (0..rows.len()).filter(|&i| act[i]).collect();
        let saturated: Vec<usize> = (0..rows.len()).filter(|&i| sat[i]).collect();
        let c_sat = |k: usize| caps.map_or(0.0, |c| c[k]);
        let mut cols = vec![d0];
        for &k in active.iter().chain(&saturated) {
            let mut c = vec![0.0; nf];
            for &(j, g) in &rows[k].env {
                if idx[j] != usize::MAX {
                    c[idx[j]] = g;
                }
            }
            cols.push(c);
        }
        let na = active.len();
        let gf: Vec<Vec<f64>> = cols[1..1 + na].to_vec();
        if nf > 0 {
            let f = SparseChol::from_upper_triplets(nf, &hff, None, false).map_err(Self::fail)?;
            debug_assert_eq!(f.n(), nf);
            f.solve_columns(&mut cols);
        }
        // u part: H_uu = 2I on free primitives
        let gu = |k: usize, l: usize| if fix_u[l] { 0.0 } else { rows[k].motion[l] };
        // the saturated rows' constant term −C Σ H⁻¹ g_s joins d0 (w part) and d0u (u part)
        let mut d0u = vec![0.0; m];
        if !saturated.is_empty() {
            let (head, sat_cols) = cols.split_at_mut(1 + na);
            for (col, &ks) in sat_cols.iter().zip(&saturated) {
                for (d, x) in head[0].iter_mut().zip(col.iter()) {
                    *d -= c_sat(ks) * x;
                }
                for (l, d) in d0u.iter_mut().enumerate() {
                    *d -= c_sat(ks) * gu(ks, l) / 2.0;
                }
            }
        }
        let d0 = &cols[0];
        let v = &cols[1..1 + na];
        // Schur complement S_ab = g_a,F · H_FF⁻¹ g_b,F, rhs_a = g_a,F·d0 − (b_a − g_a,B·d_B)
        let mut smat: Vec<Vec<f64>> = Vec::with_capacity(na);
        let mut rhs = Vec::with_capacity(na);
        for (a, &ka) in active.iter().enumerate() {
            let mut row = Vec::with_capacity(a + 1);
            for (b, &kb) in active.iter().enumerate().take(a + 1) {
                let sw: f64 = gf[a].iter().zip(&v[b]).map(|(x, y)| x * y).sum();
                let su: f64 = (0..m).map(|l| gu(ka, l) * gu(kb, l) / 2.0).sum();
                row.push(sw + su);
            }
            smat.push(row);
            let fixed_part: f64 = rows[ka]
                .env
                .iter()
                .filter(|&&(j, _)| idx[j] == usize::MAX)
                .map(|&(_, g)| -g)
                .sum();
            let mut g_d0: f64 = gf[a].iter().zip(d0).map(|(x, y)| x * y).sum();
            if !saturated.is_empty() {
                g_d0 += (0..m).map(|l| gu(ka, l) * d0u[l]).sum::<f64>();
            }
            rhs.push(g_d0 - (rows[ka].rhs - fixed_part));
        }
        // rows that depend linearly on earlier active rows are redundant here (multiplier 0);
        // if one is not, the feasibility check of the polished point catches it
        let (ch, kept) = Chol::factor_independent(&smat);
        let sub: Vec<f64> = kept.iter().map(|&i| rhs[i]).collect();
        let mut mu_a = vec![0.0; na];
        for (&i, x) in kept.iter().zip(ch.solve(&sub)) {
            mu_a[i] = x;
        }
        let mut dw = vec![-1.0; n];
        for j in 0..n {
            if idx[j] != usize::MAX {
                let f = idx[j];
                dw[j] = d0[f] - mu_a.iter().zip(v).map(|(mu, vb)| mu * vb[f]).sum::<f64>();
            }
        }
        let du: Vec<f64> = (0..m)
            .map(|l| {
                let d = -mu_a
                    .iter()
                    .zip(&active)
                    .map(|(mu, &k)| mu * gu(k, l))
                    .sum::<f64>()
                    / 2.0;
                if saturated.is_empty() {
                    d
                } else {
                    d + d0u[l]
                }
            })
            .collect();
        let mut mu = vec![0.0; rows.len()];
        for (&k, &x) in active.iter().zip(&mu_a) {
            mu[k] = x;
        }
        for &k in &saturated {
            mu[k] = c_sat(k);
        }
        // bound multipliers from stationarity: ν = (H d + Gᵀ μ) on the fixed variables
        let (hw, _) = crate::problem::hessian_mul(shape, lambda, &dw, &du);
        let mut gtw = vec![0.0; n];
        let mut gtu = vec![0.0; m];
        let sat_mu: Vec<f64> = saturated.iter().map(|&k| c_sat(k)).collect();
        for (&k, &x) in active
            .iter()
            .zip(&mu_a)
            .chain(saturated.iter().zip(&sat_mu))
        {
            for &(j, g) in &rows[k].env {
                gtw[j] += x * g;
            }
            for (l, g) in rows[k].motion.iter().enumerate() {
                gtu[l] += x * g;
            }
        }
        let nu_w = (0..n)
            .map(|j| if fix_w[j] { hw[j] + gtw[j] } else { 0.0 })
            .collect();
        let nu_u = (0..m)
            .map(|l| if fix_u[l] { 2.0 * du[l] + gtu[l] } else { 0.0 })
            .collect();
        Ok(EqSolution {
            dw,
            du,
            mu,
            nu_w,
            nu_u,
        })
    }
}

/// Fixes free variables below their bound `lower` (in d-form) and frees fixed ones with a
/// negative multiplier; returns whether anything changed.
fn update_fixed(fixed: &mut [bool], d: &[f64], nu: &[f64], lower: f64, mtol: f64) -> bool {
    let mut changed = false;
    for ((f, &d), &nu) in fixed.iter_mut().zip(d).zip(nu) {
        if !*f && d < lower - POLISH_TOL {
            *f = true;
            changed = true;
        } else if *f && nu < -mtol {
            *f = false;
            changed = true;
        }
    }
    changed
}

fn unzip3(t: Vec<(usize, usize, f64)>) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let mut a = Vec::with_capacity(t.len());
    let mut b = Vec::with_capacity(t.len());
    let mut c = Vec::with_capacity(t.len());
    for (x, y, z) in t {
        a.push(x);
        b.push(y);
        c.push(z);
    }
    (a, b, c)
}

impl WeightUpdate for ClarabelQp {
    fn push(&mut self, c: &Correction) -> Result<Update, LearnError> {
        let row = ConstraintRow::new(&self.shape, c, self.rows.len())?;
        self.rows.push(row);
        if let Some(c) = self.slack {
            self.caps.push(c);
        }
        let caps = self.slack.map(|_| self.caps.as_slice());
        match self.solve(&self.rows, caps) {
            Ok(up) => {
                self.w.clone_from(&up.w);
                self.u.clone_from(&up.u);
                Ok(up)
            }
            Err(e) => {
                self.rows.pop();
                if self.slack.is_some() {
                    self.caps.pop();
                }
                Err(e)
            }
        }
    }

    fn reset(&mut self, rows: &[Correction]) -> Result<Update, LearnError> {
        let rows = rows_of(&self.shape, rows)?;
        let caps = self.slack.map(|c| vec![c; rows.len()]);
        let up = self.solve(&rows, caps.as_deref())?;
        self.rows = rows;
        self.caps = caps.unwrap_or_default();
        self.w.clone_from(&up.w);
        self.u.clone_from(&up.u);
        Ok(up)
    }

    fn weights(&self) -> (&[f64], &[f64]) {
        (&self.w, &self.u)
    }

    fn len(&self) -> usize {
        self.rows.len()
    }

    fn method(&self) -> Method {
        Method::Clarabel
    }
}

impl crate::confidence::RowCaps for ClarabelQp {
    fn solve_with_caps(&mut self, caps: &[f64]) -> Result<Update, LearnError> {
        let up = self.solve(&self.rows, Some(caps))?;
        self.caps = caps.to_vec();
        self.w.clone_from(&up.w);
        self.u.clone_from(&up.u);
        Ok(up)
    }
}
