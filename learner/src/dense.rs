//! Small dense linear algebra for the multiplier-sized systems (a few dozen to a few hundred
//! unknowns): a Cholesky factor that can grow and shrink by one row/column, and least squares by
//! Householder QR.

/// Lower-triangular Cholesky factor `L` of a symmetric positive definite matrix `S = L Lᵀ`,
/// stored row by row (row `i` has `i + 1` entries), updatable when `S` gains its last row and
/// column or loses any row and column.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Chol {
    l: Vec<Vec<f64>>,
}

impl Chol {
    /// Factors the largest leading-first linearly independent subset of a positive semidefinite
    /// matrix (lower triangle `a[i][j]`, `j ≤ i`): row/column `i` is skipped when its Schur
    /// complement is below `1e-12 · a_ii`. Returns the factor of the kept submatrix and the
    /// kept indices.
    pub(crate) fn factor_independent(a: &[Vec<f64>]) -> (Self, Vec<usize>) {
        let mut c = Chol::default();
        let mut kept: Vec<usize> = Vec::new();
        for (i, row) in a.iter().enumerate() {
            let col: Vec<f64> = kept.iter().map(|&j| row[j]).collect();
            let l = c.forward(&col);
            let d2 = row[i] - l.iter().map(|v| v * v).sum::<f64>();
            if d2.is_finite() && d2 > 1e-12 * row[i].abs() {
                c.append(l, d2.sqrt());
                kept.push(i);
            }
        }
        (c, kept)
    }

    /// Solves `L x = v`.
    pub(crate) fn forward(&self, v: &[f64]) -> Vec<f64> {
        let mut x = v.to_vec();
        for i in 0..x.len() {
            let row = &self.l[i];
            let s: f64 = row[..i].iter().zip(&x[..i]).map(|(a, b)| a * b).sum();
            x[i] = (x[i] - s) / row[i];
        }
        x
    }

    /// Solves `Lᵀ x = v`.
    pub(crate) fn backward(&self, v: &[f64]) -> Vec<f64> {
        let mut x = v.to_vec();
        for i in (0..x.len()).rev() {
            x[i] /= self.l[i][i];
            let xi = x[i];
            for (xj, lij) in x[..i].iter_mut().zip(&self.l[i][..i]) {
                *xj -= lij * xi;
            }
        }
        x
    }

    /// Solves `S x = v`.
    pub(crate) fn solve(&self, v: &[f64]) -> Vec<f64> {
        self.backward(&self.forward(v))
    }

    /// Appends a last row/column to `S`: `l = L⁻¹ s_new` and `diag = sqrt(s_pp − |l|²) > 0`.
    pub(crate) fn append(&mut self, mut l: Vec<f64>, diag: f64) {
        l.push(diag);
        self.l.push(l);
    }

    /// Removes row and column `k` of `S`, restoring triangularity with Givens rotations
    /// (applied to columns, so `L Lᵀ` is unchanged apart from the removal).
    pub(crate) fn remove(&mut self, k: usize) {
        self.l.remove(k);
        let p = self.l.len();
        for j in k..p {
            let (a, b) = (self.l[j][j], self.l[j][j + 1]);
            let r = a.hypot(b);
            let (c, s) = if r > 0.0 { (a / r, b / r) } else { (1.0, 0.0) };
            for i in j..p {
                let (x, y) = (self.l[i][j], self.l[i][j + 1]);
                self.l[i][j] = c * x + s * y;
                self.l[i][j + 1] = -s * x + c * y;
            }
            self.l[j].pop();
        }
    }
}

/// Least squares `min ‖C x − rhs‖₂` for a tall dense `C` given by its columns, by Householder QR.
/// Returns `None` if `C` is (numerically) rank deficient.
pub(crate) fn lstsq(cols: &[Vec<f64>], rhs: &[f64]) -> Option<Vec<f64>> {
    let p = cols.len();
    let n = rhs.len();
    if p == 0 {
        return Some(Vec::new());
    }
    if n < p {
        return None;
    }
    let mut a: Vec<Vec<f64>> = cols.to_vec();
    let mut b = rhs.to_vec();
    let scale = a
        .iter()
        .map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let mut diag = vec![0.0; p];
    for k in 0..p {
        let norm = a[k][k..].iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 1e-13 * scale {
            return None;
        }
        let alpha = if a[k][k] > 0.0 { -norm } else { norm };
        // Householder vector v = a_k[k..] − alpha e_1, stored in a[k][k..]
        a[k][k] -= alpha;
        let vnorm2: f64 = a[k][k..].iter().map(|v| v * v).sum();
        diag[k] = alpha;
        if vnorm2 == 0.0 {
            continue;
        }
        let (head, tail) = a.split_at_mut(k + 1);
        let v = &head[k][k..];
        for col in tail.iter_mut() {
            let t: f64 = v.iter().zip(&col[k..]).map(|(x, y)| x * y).sum::<f64>() * 2.0 / vnorm2;
            for (c, x) in col[k..].iter_mut().zip(v) {
                *c -= t * x;
            }
        }
        let t: f64 = v.iter().zip(&b[k..]).map(|(x, y)| x * y).sum::<f64>() * 2.0 / vnorm2;
        for (c, x) in b[k..].iter_mut().zip(v) {
            *c -= t * x;
        }
    }
    // back substitution with R (diag on the diagonal, a[j][i] above it)
    let mut x = vec![0.0; p];
    for i in (0..p).rev() {
        let mut s = b[i];
        for (j, xj) in x.iter().enumerate().skip(i + 1) {
            s -= a[j][i] * xj;
        }
        x[i] = s / diag[i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full(a: &[Vec<f64>]) -> Vec<Vec<f64>> {
        a.iter()
            .enumerate()
            .map(|(i, r)| r[..=i].to_vec())
            .collect()
    }

    #[test]
    fn chol_update_and_remove() {
        let n = 6;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            10.0 + i as f64
                        } else {
                            1.0 / (1.0 + (i + j) as f64)
                        }
                    })
                    .collect()
            })
            .collect();
        let (mut c, kept) = Chol::factor_independent(&full(&a));
        assert_eq!(kept.len(), n);
        c.remove(2);
        let keep: Vec<usize> = vec![0, 1, 3, 4, 5];
        let sub: Vec<Vec<f64>> = keep
            .iter()
            .map(|&i| keep.iter().map(|&j| a[i][j]).collect())
            .collect();
        let v = vec![1.0, -2.0, 0.5, 3.0, 1.5];
        let x = c.solve(&v);
        for i in 0..5 {
            let s: f64 = (0..5).map(|j| sub[i][j] * x[j]).sum();
            assert!((s - v[i]).abs() < 1e-12);
        }
        assert_eq!(c.l.len(), 5);
    }

    #[test]
    fn independent_subset() {
        // rows 0 and 2 equal: row 2 is dropped
        let a = vec![vec![2.0], vec![1.0, 3.0], vec![2.0, 1.0, 2.0]];
        let (c, kept) = Chol::factor_independent(&a);
        assert_eq!(kept, vec![0, 1]);
        let x = c.solve(&[1.0, 1.0]);
        assert!((2.0 * x[0] + x[1] - 1.0).abs() < 1e-14 && (x[0] + 3.0 * x[1] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn lstsq_solves() {
        let cols = vec![vec![1.0, 1.0, 1.0, 1.0], vec![0.0, 1.0, 2.0, 3.0]];
        let rhs = vec![1.0, 3.0, 5.0, 7.0];
        let x = lstsq(&cols, &rhs).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12);
        assert!(lstsq(&[vec![1.0, 2.0], vec![2.0, 4.0]], &rhs[..2]).is_none());
    }
}
