//! In-place dense Cholesky factorisation and triangular solves on preallocated
//! nalgebra buffers (DESIGN §9: nothing here allocates). nalgebra's `Cholesky`
//! consumes its matrix and gives nothing back on failure, so the whole-body QP
//! (the mass matrix each tick) and the interior-point solver (its reduced KKT
//! matrix each iteration) use these instead. Column-major loops: every inner loop
//! runs down a contiguous column.

use nalgebra::{DMatrix, DVector};

/// Overwrites the lower triangle of the symmetric positive definite `a` with its
/// Cholesky factor L (a = L Lᵀ); the strict upper triangle is left untouched and
/// never read. Returns the index of the first non-positive pivot on failure.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    let s = a.as_mut_slice();
    for j in 0..n {
        // Column j below the diagonal: a[j.., j] -= Σ_{k<j} L[j, k] L[j.., k].
        let (left, right) = s.split_at_mut(j * n);
        let col_j = &mut right[j..n];
        for k in 0..j {
            let col_k = &left[k * n + j..k * n + n];
            let ljk = col_k[0];
            if ljk != 0.0 {
                for (x, l) in col_j.iter_mut().zip(col_k) {
                    *x -= ljk * l;
                }
            }
        }
        let d = col_j[0];
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        col_j[0] = d;
        let inv = 1.0 / d;
        for x in &mut col_j[1..] {
            *x *= inv;
        }
    }
    Ok(())
}

/// Solves L y = b in place (forward substitution) with L the lower triangle of `l`.
pub fn solve_lower(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let s = l.as_slice();
    for k in 0..n {
        let col = &s[k * n..k * n + n];
        let yk = b[k] / col[k];
        b[k] = yk;
        if yk != 0.0 {
            for (x, lk) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
                *x -= lk * yk;
            }
        }
    }
}

/// Solves Lᵀ y = b in place (backward substitution) with L the lower triangle of `l`.
pub fn solve_lower_transpose(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let s = l.as_slice();
    for k in (0..n).rev() {
        let col = &s[k * n..k * n + n];
        b[k] = (b[k] - dot(&col[k + 1..], &b[k + 1..])) / col[k];
    }
}

/// Solves (L Lᵀ) y = b in place.
pub fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    solve_lower(l, b);
    solve_lower_transpose(l, b);
}

/// Solves (L Lᵀ) Y = B in place, column by column.
pub fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = b.nrows();
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        cholesky_solve(l, col);
    }
}

/// Solves L Y = B in place, column by column.
pub fn solve_lower_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = b.nrows();
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        solve_lower(l, col);
    }
}

/// `out[row0 .. row0 + k, ..] = A B` for a short A (k × m, k small) and B (m × n).
/// nalgebra's `gemm` hands such products to matrixmultiply, which allocates its
/// packing buffers per call; this loop does not.
pub fn mul_rows_into(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>, row0: usize) {
    let (k, m) = a.shape();
    debug_assert_eq!(m, b.nrows());
    for c in 0..b.ncols() {
        let bc = b.column(c);
        for r in 0..k {
            let mut acc = 0.0;
            for i in 0..m {
                acc += a[(r, i)] * bc[i];
            }
            out[(row0 + r, c)] = acc;
        }
    }
}

/// `out = Aᵀ A` for the lower triangle only, then mirrored (a symmetric rank-k
/// update without the wasted upper half of a general product).
pub fn add_gram(a: &DMatrix<f64>, scale: f64, out: &mut DMatrix<f64>) {
    let (m, n) = a.shape();
    let s = a.as_slice();
    for j in 0..n {
        let cj = &s[j * m..j * m + m];
        for i in j..n {
            let ci = &s[i * m..i * m + m];
            out[(i, j)] += scale * dot(ci, cj);
        }
    }
    for j in 0..n {
        for i in 0..j {
            out[(i, j)] = out[(j, i)];
        }
    }
}

/// Dot product with four independent accumulators, so that it vectorises (a
/// plain `sum()` of products is a serial floating-point chain).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `‖x‖∞` of a slice.
pub fn amax(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `‖x‖∞` of a vector.
pub fn amax_vec(x: &DVector<f64>) -> f64 {
    amax(x.as_slice())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_random_spd_system() {
        let n = 7;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let a = &b * b.transpose() + DMatrix::identity(n, n);
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let x0 = DVector::from_fn(n, |i, _| i as f64 - 2.0);
        let mut x = &a * &x0;
        cholesky_solve(&l, x.as_mut_slice());
        assert!((x - x0).amax() < 1e-12);
        let mut g = DMatrix::zeros(n, n);
        add_gram(&b, 2.0, &mut g);
        assert!((g - 2.0 * b.transpose() * &b).amax() < 1e-12);
        let mut bad = -a;
        assert_eq!(cholesky_in_place(&mut bad), Err(0));
    }
}
