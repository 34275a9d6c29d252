//! Sparse Cholesky factorisation `H = L Lᵀ` (faer, fill-reducing ordering) of the cell block of
//! the Hessian, or of a principal submatrix of it, and solves with many right-hand sides.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

/// A factored symmetric positive definite sparse matrix.
#[derive(Debug)]
pub(crate) struct SparseChol {
    llt: Llt<usize, f64>,
    n: usize,
}

impl SparseChol {
    /// Factors the `n × n` matrix given by its upper-triangle triplets `(row ≤ col, value)`.
    pub(crate) fn from_upper_triplets(n: usize, upper: &[(usize, usize, f64)]) -> Result<Self, String> {
        let trips: Vec<Triplet<usize, usize, f64>> =
            upper.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trips)
            .map_err(|e| format!("could not assemble the sparse Hessian: {e:?}"))?;
        drop(trips);
        let symbolic = SymbolicLlt::try_new(h.symbolic(), Side::Upper)
            .map_err(|e| format!("symbolic Cholesky failed: {e:?}"))?;
        let llt = Llt::try_new_with_symbolic(symbolic, h.as_ref(), Side::Upper)
            .map_err(|e| format!("numeric Cholesky failed (Hessian not positive definite?): {e:?}"))?;
        Ok(Self { llt, n })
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
        self.llt.solve_in_place(rhs.as_mut());
        for (j, c) in cols.iter_mut().enumerate() {
            c.copy_from_slice(rhs.col_as_slice(j));
        }
    }
}
