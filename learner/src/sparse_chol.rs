//! Sparse Cholesky factorisation `H = L Lᵀ` (faer) of the cell block of the Hessian, or of a
//! principal submatrix of it, and solves with many right-hand sides.
//!
//! The full grid Hessian is ordered by geometric nested dissection of the grid (separators are
//! middle rows / columns), which on a 2-D grid gives the optimal `O(n log n)` fill; other
//! matrices use faer's approximate minimum degree ordering.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Side};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The most entries [`SparseChol::forward_neg_unit`] keeps (2²³ values and indices, 96 MiB);
/// half-solves beyond it are computed at every call.
pub(crate) const KEPT_UNIT_ENTRIES_MAX: usize = 1 << 23;

/// A factored symmetric positive definite sparse matrix `P H Pᵀ = L Lᵀ`.
#[derive(Debug)]
pub(crate) struct SparseChol {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    n: usize,
    /// `fwd[new] = old` index.
    fwd: Vec<usize>,
    /// `inv[old] = new` index.
    inv: Vec<usize>,
    /// The supernode of each column (of a supernodal factor; empty else).
    supernode_of: Vec<u32>,
    /// Each supernode's parent in the supernodal elimination tree (`usize::MAX`: a root): the
    /// supernode of the first row below its diagonal block.
    supernode_parent: Vec<usize>,
    /// `L⁻¹ P (−e_j)` of every `j` asked for so far ([`SparseChol::forward_neg_unit`]).
    neg_units: Vec<OnceLock<Arc<SparseVec>>>,
    /// Entries kept in `neg_units`.
    kept_entries: AtomicUsize,
}

/// A sparse vector in the factor's order: sorted indices and their values.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct SparseVec {
    /// Positions (in the factor's order), increasing.
    pub(crate) idx: Vec<u32>,
    /// Values at those positions.
    pub(crate) val: Vec<f64>,
}

impl SparseVec {
    /// `self · x` for a dense `x` (in the factor's order) that is zero before position
    /// `first`: the terms from `first` on, the same sum as over every term but the zero ones.
    pub(crate) fn dot_dense_from(&self, x: &[f64], first: u32) -> f64 {
        let skip = self.idx.partition_point(|&i| i < first);
        self.idx[skip..]
            .iter()
            .zip(&self.val[skip..])
            .map(|(&i, v)| v * x[i as usize])
            .sum()
    }

    /// `x += a · self`.
    pub(crate) fn axpy_into(&self, a: f64, x: &mut [f64]) {
        for (&i, v) in self.idx.iter().zip(&self.val) {
            x[i as usize] += a * v;
        }
    }
}

impl SparseChol {
    /// Factors the `n × n` matrix given by its upper-triangle triplets `(row ≤ col, value)`,
    /// with elimination order `order` (old indices, first eliminated first) or, if `None`,
    /// approximate minimum degree. `supernodal` forces the supernodal layout, which
    /// [`SparseChol::forward_sparse`] and [`SparseChol::backward`] need.
    pub(crate) fn from_upper_triplets(
        n: usize,
        upper: &[(usize, usize, f64)],
        order: Option<&[usize]>,
        supernodal: bool,
    ) -> Result<Self, String> {
        let trips: Vec<Triplet<usize, usize, f64>> = upper
            .iter()
            .map(|&(i, j, v)| Triplet::new(i, j, v))
            .collect();
        let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trips)
            .map_err(|e| format!("could not assemble the sparse Hessian: {e:?}"))?;
        drop(trips);
        let inverse: Option<Vec<usize>> = match order {
            Some(fwd) => {
                if fwd.len() != n {
                    return Err("ordering of the wrong length".to_string());
                }
                let mut inv = vec![usize::MAX; n];
                for (new, &old) in fwd.iter().enumerate() {
                    if old >= n || inv[old] != usize::MAX {
                        return Err("ordering is not a permutation".to_string());
                    }
                    inv[old] = new;
                }
                Some(inv)
            }
            None => None,
        };
        let ordering = match (order, &inverse) {
            (Some(fwd), Some(inv)) => SymmetricOrdering::Custom(PermRef::new_checked(fwd, inv, n)),
            _ => SymmetricOrdering::Amd,
        };
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: if supernodal {
                SupernodalThreshold::FORCE_SUPERNODAL
            } else {
                SupernodalThreshold::AUTO
            },
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(h.symbolic(), Side::Upper, ordering, params)
            .map_err(|e| format!("symbolic Cholesky failed: {e:?}"))?;
        let mut values = Vec::new();
        values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| "out of memory for the Cholesky factor".to_string())?;
        values.resize(symbolic.len_val(), 0.0);
        let par = faer::get_global_parallelism();
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| "out of memory for the Cholesky workspace".to_string())?;
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut values,
                h.as_ref(),
                Side::Upper,
                Default::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| {
                format!("numeric Cholesky failed (Hessian not positive definite?): {e:?}")
            })?;
        let (fwd, inv) = match symbolic.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (f.to_vec(), i.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        let (mut supernode_of, mut supernode_parent) = (Vec::new(), Vec::new());
        if let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() {
            let (begin, end) = (sn.supernode_begin(), sn.supernode_end());
            supernode_of = vec![0u32; n];
            for (s, (&a, &b)) in begin.iter().zip(end).enumerate() {
                supernode_of[a..b].iter_mut().for_each(|x| *x = s as u32);
            }
            let (rptr, rows) = (sn.col_ptr_for_row_idx(), sn.row_idx());
            supernode_parent = (0..begin.len())
                .map(|s| {
                    rows[rptr[s]..rptr[s + 1]]
                        .iter()
                        .min()
                        .map_or(usize::MAX, |&r| supernode_of[r] as usize)
                })
                .collect();
        }
        Ok(Self {
            symbolic,
            values,
            n,
            fwd,
            inv,
            supernode_of,
            supernode_parent,
            neg_units: (0..n).map(|_| OnceLock::new()).collect(),
            kept_entries: AtomicUsize::new(0),
        })
    }

    /// `z = L⁻¹ P b` for a sparse `b` given as `(original index, value)`, with `P H Pᵀ = L Lᵀ`;
    /// returned sparse, in the factor's order. Supernodes whose part of `z` is zero are skipped,
    /// so the work is proportional to the part of `L` reachable from `b`'s support. `work` must
    /// be `n` zeros; it is left zeroed. `None` if the factor is not supernodal.
    pub(crate) fn forward_sparse(&self, b: &[(usize, f64)], work: &mut [f64]) -> Option<SparseVec> {
        let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() else {
            return None;
        };
        // the supernodes z can be nonzero in: those of b's entries and their ancestors
        let mut reach: Vec<usize> = Vec::new();
        let mut reached = vec![false; self.supernode_parent.len()];
        for &(j, v) in b {
            let p = self.inv[j];
            work[p] += v;
            let mut s = self.supernode_of[p] as usize;
            // up to the root, or to a supernode reached already (its ancestors are too)
            while s != usize::MAX && !reached[s] {
                reached[s] = true;
                reach.push(s);
                s = self.supernode_parent[s];
            }
        }
        if reach.is_empty() {
            return Some(SparseVec::default());
        }
        // children before parents
        reach.sort_unstable();
        let begin = sn.supernode_begin();
        let end = sn.supernode_end();
        let rptr = sn.col_ptr_for_row_idx();
        let vptr = sn.col_ptr_for_val();
        let rows = sn.row_idx();
        for &s in &reach {
            let (start, stop) = (begin[s], end[s]);
            if work[start..stop].iter().all(|&v| v == 0.0) {
                continue;
            }
            let ncols = stop - start;
            let pattern = &rows[rptr[s]..rptr[s + 1]];
            let nrows = ncols + pattern.len();
            let block = &self.values[vptr[s]..vptr[s + 1]];
            for c in 0..ncols {
                let col = &block[c * nrows..(c + 1) * nrows];
                let xc = work[start + c] / col[c];
                work[start + c] = xc;
                if xc == 0.0 {
                    continue;
                }
                for r in c + 1..ncols {
                    work[start + r] -= col[r] * xc;
                }
                for (&i, &l) in pattern.iter().zip(&col[ncols..]) {
                    work[i] -= l * xc;
                }
            }
        }
        let mut out = SparseVec::default();
        for &s in &reach {
            for (i, v) in work.iter_mut().enumerate().take(end[s]).skip(begin[s]) {
                if *v != 0.0 {
                    out.idx.push(i as u32);
                    out.val.push(*v);
                    *v = 0.0;
                }
            }
        }
        Some(out)
    }

    /// [`SparseChol::forward_sparse`] of `−e_j` (the row of a bound `x_j ≥ lo`), kept once
    /// computed (up to [`KEPT_UNIT_ENTRIES_MAX`] entries in all): it depends on the factor
    /// alone, so every solve with this factor (each of many in parallel) shares it, and it is
    /// the very vector a fresh half-solve gives. `None` as `forward_sparse`, or for `j ≥ n`.
    pub(crate) fn forward_neg_unit(&self, j: usize, work: &mut [f64]) -> Option<Arc<SparseVec>> {
        if let Some(z) = self.neg_units.get(j)?.get() {
            return Some(Arc::clone(z));
        }
        let z = Arc::new(self.forward_sparse(&[(j, -1.0)], work)?);
        let entries = z.idx.len();
        if self.kept_entries.fetch_add(entries, Ordering::Relaxed) + entries
            <= KEPT_UNIT_ENTRIES_MAX
        {
            // another thread may have kept the same vector first: the same values
            let _ = self.neg_units[j].set(Arc::clone(&z));
        } else {
            self.kept_entries.fetch_sub(entries, Ordering::Relaxed);
        }
        Some(z)
    }

    /// `y = Pᵀ L⁻ᵀ v` for a dense `v` in the factor's order; returned in original order. With
    /// `v = Σ μ_j z_j` (from [`SparseChol::forward_sparse`]) this is `H⁻¹ Σ μ_j b_j`. `None` if
    /// the factor is not supernodal.
    pub(crate) fn backward(&self, v: Vec<f64>) -> Option<Vec<f64>> {
        let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() else {
            return None;
        };
        let par = faer::get_global_parallelism();
        let mut x = Mat::<f64>::zeros(self.n, 1);
        x.col_as_slice_mut(0).copy_from_slice(&v);
        drop(v);
        let mut mem = MemBuffer::new(sn.solve_in_place_scratch::<f64>(1, par));
        SupernodalLltRef::<usize, f64>::new(sn, &self.values).l_transpose_solve_with_conj(
            Conj::No,
            x.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
        let xs = x.col_as_slice(0);
        let mut y = vec![0.0; self.n];
        for (i, &old) in self.fwd.iter().enumerate() {
            y[old] = xs[i];
        }
        Some(y)
    }

    /// Order of the matrix.
    pub(crate) fn n(&self) -> usize {
        self.n
    }

    /// Solves `H y = b` for every column `b` of `cols` (each of length `n`), in place.
    pub(crate) fn solve_columns(&self, cols: &mut [Vec<f64>]) {
        if cols.is_empty() || self.n == 0 {
            return;
        }
        let mut rhs = Mat::<f64>::zeros(self.n, cols.len());
        for (j, c) in cols.iter().enumerate() {
            rhs.col_as_slice_mut(j).copy_from_slice(c);
        }
        let par = faer::get_global_parallelism();
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(cols.len(), par));
        LltRef::<usize, f64>::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
        for (j, c) in cols.iter_mut().enumerate() {
            c.copy_from_slice(rhs.col_as_slice(j));
        }
    }
}

/// Elimination order of the cells of a `width × height` grid (cell `j = row * width + col`) by
/// geometric nested dissection: order each half of the rectangle recursively, then the middle
/// line that separates them.
pub(crate) fn grid_nested_dissection(width: usize, height: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(width * height);
    // explicit stack of rectangles [c0, c1) × [r0, r1) and separators to emit after them
    enum Job {
        Rect(usize, usize, usize, usize),
        Emit(usize, usize, usize, usize),
    }
    let mut stack = vec![Job::Rect(0, width, 0, height)];
    while let Some(job) = stack.pop() {
        match job {
            Job::Emit(c0, c1, r0, r1) => {
                for r in r0..r1 {
                    for c in c0..c1 {
                        out.push(r * width + c);
                    }
                }
            }
            Job::Rect(c0, c1, r0, r1) => {
                let (w, h) = (c1 - c0, r1 - r0);
                if w == 0 || h == 0 {
                    continue;
                }
                if w * h <= 16 || w.min(h) <= 1 {
                    stack.push(Job::Emit(c0, c1, r0, r1));
                } else if w >= h {
                    let mid = c0 + w / 2;
                    // popped in reverse: left, right, then separator column
                    stack.push(Job::Emit(mid, mid + 1, r0, r1));
                    stack.push(Job::Rect(mid + 1, c1, r0, r1));
                    stack.push(Job::Rect(c0, mid, r0, r1));
                } else {
                    let mid = r0 + h / 2;
                    stack.push(Job::Emit(c0, c1, mid, mid + 1));
                    stack.push(Job::Rect(c0, c1, mid + 1, r1));
                    stack.push(Job::Rect(c0, c1, r0, mid));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_dissection_is_a_permutation() {
        for (w, h) in [(1, 1), (64, 43), (7, 3), (1, 9), (100, 100)] {
            let mut o = grid_nested_dissection(w, h);
            o.sort_unstable();
            assert_eq!(o, (0..w * h).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_kept_bound_half_solve_is_a_fresh_one_and_its_sparse_dot_the_full_one() {
        // 2-D grid Hessian (4λ Laplacian + 2(1 − λ) I), nested-dissection order
        let (w, h) = (9, 7);
        let n = w * h;
        let mut t = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let i = r * w + c;
                let degree = [c > 0, c + 1 < w, r > 0, r + 1 < h]
                    .iter()
                    .filter(|&&x| x)
                    .count();
                t.push((i, i, 2.0 * degree as f64 + 1.0));
                if c + 1 < w {
                    t.push((i, i + 1, -2.0));
                }
                if r + 1 < h {
                    t.push((i, i + w, -2.0));
                }
            }
        }
        let order = grid_nested_dissection(w, h);
        let f = SparseChol::from_upper_triplets(n, &t, Some(&order), true).unwrap();
        let mut work = vec![0.0; n];
        let fresh: Vec<SparseVec> = (0..n)
            .map(|j| f.forward_sparse(&[(j, -1.0)], &mut work).unwrap())
            .collect();
        for _ in 0..2 {
            // computed, then kept
            for (j, z) in fresh.iter().enumerate() {
                assert_eq!(&*f.forward_neg_unit(j, &mut work).unwrap(), z);
                assert!(work.iter().all(|&v| v == 0.0));
            }
        }
        assert_eq!(f.forward_neg_unit(n, &mut work), None);
        // a dot from the first position of a dense vector's support is the whole dot, to the bit
        for (a, b) in fresh.iter().zip(fresh.iter().skip(5)) {
            let mut dense = vec![0.0; n];
            b.axpy_into(1.0, &mut dense);
            let whole: f64 = a
                .idx
                .iter()
                .zip(&a.val)
                .map(|(&i, v)| v * dense[i as usize])
                .sum();
            let from = a.dot_dense_from(&dense, b.idx[0]);
            assert_eq!(from.to_bits(), whole.to_bits());
        }
    }

    #[test]
    fn factor_solves() {
        // 1-D Laplacian + 2I on 5 nodes
        let n = 5;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
            }
        }
        let order: Vec<usize> = vec![4, 0, 2, 1, 3];
        for (ord, sup) in [
            (None, false),
            (Some(&order[..]), false),
            (Some(&order[..]), true),
        ] {
            let f = SparseChol::from_upper_triplets(n, &t, ord, sup).unwrap();
            let mut cols = vec![vec![1.0, 2.0, 3.0, 4.0, 5.0]];
            f.solve_columns(&mut cols);
            let y = &cols[0];
            for i in 0..n {
                let mut s = 4.0 * y[i];
                if i > 0 {
                    s -= y[i - 1];
                }
                if i + 1 < n {
                    s -= y[i + 1];
                }
                assert!((s - (i + 1) as f64).abs() < 1e-12);
            }
            if sup {
                // forward (sparse) then backward gives the same solution
                let b: Vec<(usize, f64)> = (0..n).map(|i| (i, (i + 1) as f64)).collect();
                let mut work = vec![0.0; n];
                let z = f.forward_sparse(&b, &mut work).unwrap();
                assert!(work.iter().all(|&v| v == 0.0));
                let mut dense = vec![0.0; n];
                z.axpy_into(1.0, &mut dense);
                let y2 = f.backward(dense).unwrap();
                for i in 0..n {
                    assert!((y2[i] - y[i]).abs() < 1e-12);
                }
                // a sparse right-hand side
                let z1 = f.forward_sparse(&[(2, 1.0)], &mut work).unwrap();
                let mut dense = vec![0.0; n];
                z1.axpy_into(1.0, &mut dense);
                let e2 = f.backward(dense).unwrap();
                let mut cols = vec![vec![0.0, 0.0, 1.0, 0.0, 0.0]];
                f.solve_columns(&mut cols);
                for i in 0..n {
                    assert!((e2[i] - cols[0][i]).abs() < 1e-12);
                }
            }
        }
    }
}
