//! In-place dense Cholesky factorisation and triangular solves on preallocated
//! nalgebra buffers (DESIGN §9: nothing here allocates). nalgebra's `Cholesky`
//! consumes its matrix and gives nothing back on failure, so the whole-body QP
//! (the mass matrix each tick) and the interior-point solver (its reduced KKT
//! matrix each iteration) use these instead. Column-major loops: every inner loop
//! runs down a contiguous column. The hot kernels are compiled twice, for the
//! x86-64 baseline (SSE2, two doubles per instruction) and for AVX2 (four), and
//! pick the AVX2 copy at run time when the CPU has it (`is_x86_feature_detected!`
//! reads a cached flag; no allocation); same results up to rounding order.

use nalgebra::{DMatrix, DVector};

/// Overwrites the lower triangle of the symmetric positive definite `a` with its
/// Cholesky factor L (a = L Lᵀ); the strict upper triangle is left untouched and
/// never read. Returns the index of the first non-positive pivot on failure.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { cholesky_in_place_avx2(a) };
    }
    cholesky_in_place_generic(a)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cholesky_in_place_avx2(a: &mut DMatrix<f64>) -> Result<(), usize> {
    cholesky_in_place_generic(a)
}

#[inline(always)]
fn cholesky_in_place_generic(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    let s = a.as_mut_slice();
    for j in 0..n {
        // Column j below the diagonal: a[j.., j] -= Σ_{k<j} L[j, k] L[j.., k], four
        // columns k at a time (one pass over column j per four updates).
        let (left, right) = s.split_at_mut(j * n);
        let col_j = &mut right[j..n];
        let mut k = 0;
        while k + 4 <= j {
            let c0 = &left[k * n + j..k * n + n];
            let c1 = &left[(k + 1) * n + j..(k + 1) * n + n];
            let c2 = &left[(k + 2) * n + j..(k + 2) * n + n];
            let c3 = &left[(k + 3) * n + j..(k + 3) * n + n];
            let (l0, l1, l2, l3) = (c0[0], c1[0], c2[0], c3[0]);
            // Equal lengths up front, so the loop has no bounds checks and vectorises.
            let m = col_j.len();
            let (c0, c1, c2, c3) = (&c0[..m], &c1[..m], &c2[..m], &c3[..m]);
            for i in 0..m {
                col_j[i] -= l0 * c0[i] + l1 * c1[i] + l2 * c2[i] + l3 * c3[i];
            }
            k += 4;
        }
        while k < j {
            let col_k = &left[k * n + j..k * n + n];
            let ljk = col_k[0];
            for (x, l) in col_j.iter_mut().zip(col_k) {
                *x -= ljk * l;
            }
            k += 1;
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
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { solve_lower_avx2(l, b) };
    }
    solve_lower_generic(l, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn solve_lower_avx2(l: &DMatrix<f64>, b: &mut [f64]) {
    solve_lower_generic(l, b)
}

#[inline(always)]
fn solve_lower_generic(l: &DMatrix<f64>, b: &mut [f64]) {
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
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { solve_lower_transpose_avx2(l, b) };
    }
    solve_lower_transpose_generic(l, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn solve_lower_transpose_avx2(l: &DMatrix<f64>, b: &mut [f64]) {
    solve_lower_transpose_generic(l, b)
}

#[inline(always)]
fn solve_lower_transpose_generic(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let s = l.as_slice();
    for k in (0..n).rev() {
        let col = &s[k * n..k * n + n];
        b[k] = (b[k] - dot_generic(&col[k + 1..], &b[k + 1..])) / col[k];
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

/// Solves L Y = B in place, four right-hand sides at a time (each column of L is
/// read once per four).
pub fn solve_lower_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { solve_lower_columns_avx2(l, b) };
    }
    solve_lower_columns_generic(l, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn solve_lower_columns_avx2(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    solve_lower_columns_generic(l, b)
}

#[inline(always)]
fn solve_lower_columns_generic(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = b.nrows();
    let ls = l.as_slice();
    let mut cols = b.as_mut_slice().chunks_exact_mut(4 * n);
    for block in &mut cols {
        let (y0, rest) = block.split_at_mut(n);
        let (y1, rest) = rest.split_at_mut(n);
        let (y2, y3) = rest.split_at_mut(n);
        for k in 0..n {
            let col = &ls[k * n..k * n + n];
            let inv = 1.0 / col[k];
            let (a0, a1, a2, a3) = (y0[k] * inv, y1[k] * inv, y2[k] * inv, y3[k] * inv);
            y0[k] = a0;
            y1[k] = a1;
            y2[k] = a2;
            y3[k] = a3;
            let tail = &col[k + 1..];
            let m = tail.len();
            let (t0, t1, t2, t3) = (&mut y0[k + 1..], &mut y1[k + 1..], &mut y2[k + 1..], &mut y3[k + 1..]);
            let (t0, t1, t2, t3) = (&mut t0[..m], &mut t1[..m], &mut t2[..m], &mut t3[..m]);
            for i in 0..m {
                let lik = tail[i];
                t0[i] -= lik * a0;
                t1[i] -= lik * a1;
                t2[i] -= lik * a2;
                t3[i] -= lik * a3;
            }
        }
    }
    for col in cols.into_remainder().chunks_exact_mut(n) {
        solve_lower_generic(l, col);
    }
}

/// `out[row0 .. row0 + k, ..] = A B` for a short A (k × m, k small) and B (m × n).
/// nalgebra's `gemm` hands such products to matrixmultiply, which allocates its
/// packing buffers per call; this loop does not.
pub fn mul_rows_into(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>, row0: usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { mul_rows_into_avx2(a, b, out, row0) };
    }
    mul_rows_into_generic(a, b, out, row0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn mul_rows_into_avx2(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>, row0: usize) {
    mul_rows_into_generic(a, b, out, row0)
}

#[inline(always)]
fn mul_rows_into_generic(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>, row0: usize) {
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
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { add_gram_avx2(a, scale, out) };
    }
    add_gram_generic(a, scale, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn add_gram_avx2(a: &DMatrix<f64>, scale: f64, out: &mut DMatrix<f64>) {
    add_gram_generic(a, scale, out)
}

#[inline(always)]
fn add_gram_generic(a: &DMatrix<f64>, scale: f64, out: &mut DMatrix<f64>) {
    let (m, n) = a.shape();
    let s = a.as_slice();
    for j in 0..n {
        let cj = &s[j * m..j * m + m];
        for i in j..n {
            let ci = &s[i * m..i * m + m];
            out[(i, j)] += scale * dot_generic(ci, cj);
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
    dot_generic(a, b)
}

#[inline(always)]
fn dot_generic(a: &[f64], b: &[f64]) -> f64 {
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

/// No parent dof (a root of the kinematic tree).
pub const NO_PARENT: usize = usize::MAX;

/// The parent of every velocity dof (the previous dof of the same joint, else the
/// last dof of the parent joint; [`NO_PARENT`] at the root), the tree that the
/// mass matrix's sparsity follows: M[i, j] ≠ 0 only if one dof is an ancestor of
/// the other. Pinocchio's `parents_fromRow`.
pub fn dof_parents(model: &poise_rbd::Model) -> Vec<usize> {
    let mut last_dof = vec![NO_PARENT; model.njoints()];
    let mut parent = vec![NO_PARENT; model.nv];
    for (j, joint) in model.joints.iter().enumerate().skip(1) {
        let mut prev = last_dof[joint.parent];
        for k in 0..joint.nv() {
            parent[joint.idx_v + k] = prev;
            prev = joint.idx_v + k;
        }
        last_dof[j] = prev;
    }
    parent
}

/// Featherstone's sparse `M = Lᵀ D L` factorisation of a mass matrix in place
/// (RBDA §6.5; Pinocchio's `cholesky::decompose`): L unit lower triangular with
/// the sparsity of M (no fill-in on a tree), stored below the diagonal, D on the
/// diagonal. Cost Σ depth² instead of n³/6. `parent` from [`dof_parents`]; needs
/// parent < child (depth-first dof order). Returns the first non-positive pivot.
pub fn ltdl_in_place(m: &mut DMatrix<f64>, parent: &[usize]) -> Result<(), usize> {
    let n = m.nrows();
    for k in (0..n).rev() {
        let d = m[(k, k)];
        if !(d > 0.0 && d.is_finite()) {
            return Err(k);
        }
        let mut i = parent[k];
        while i != NO_PARENT {
            let a = m[(k, i)] / d;
            let mut j = i;
            while j != NO_PARENT {
                m[(i, j)] -= a * m[(k, j)];
                j = parent[j];
            }
            m[(k, i)] = a;
            i = parent[i];
        }
    }
    Ok(())
}

/// Solves `(Lᵀ D L) x = b` in place with the factor of [`ltdl_in_place`].
pub fn ltdl_solve(f: &DMatrix<f64>, parent: &[usize], b: &mut [f64]) {
    let n = f.nrows();
    // Lᵀ z = b: leaves to root.
    for k in (0..n).rev() {
        let bk = b[k];
        if bk != 0.0 {
            let mut i = parent[k];
            while i != NO_PARENT {
                b[i] -= f[(k, i)] * bk;
                i = parent[i];
            }
        }
    }
    for k in 0..n {
        b[k] /= f[(k, k)];
    }
    // L x = w: root to leaves.
    for k in 0..n {
        let mut acc = b[k];
        let mut i = parent[k];
        while i != NO_PARENT {
            acc -= f[(k, i)] * b[i];
            i = parent[i];
        }
        b[k] = acc;
    }
}

/// Solves `(Lᵀ D L) X = B` in place, column by column.
pub fn ltdl_solve_columns(f: &DMatrix<f64>, parent: &[usize], b: &mut DMatrix<f64>) {
    let n = b.nrows();
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        ltdl_solve(f, parent, col);
    }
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
        let mut y = DMatrix::from_fn(n, 6, |i, j| (i + 2 * j) as f64);
        let y0 = y.clone();
        solve_lower_columns(&l, &mut y);
        let lower = l.lower_triangle();
        assert!((lower * y - y0).amax() < 1e-10);
        let mut g = DMatrix::zeros(n, n);
        add_gram(&b, 2.0, &mut g);
        assert!((g - 2.0 * b.transpose() * &b).amax() < 1e-12);
        let mut bad = -a;
        assert_eq!(cholesky_in_place(&mut bad), Err(0));
    }

    #[test]
    fn ltdl_solves_the_g1_mass_matrix() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../rbd/robots/g1_29dof_rev_1_0.urdf");
        let model = poise_rbd::Model::from_urdf(path, poise_rbd::BaseKind::Floating).unwrap();
        let mut data = poise_rbd::Data::new(&model);
        let mut q = DVector::zeros(model.nq);
        poise_rbd::random_configuration(&model, 3, &mut q).unwrap();
        let m = poise_rbd::crba(&model, &mut data, &q).unwrap().clone();
        let parent = dof_parents(&model);
        let mut f = m.clone();
        ltdl_in_place(&mut f, &parent).unwrap();
        let x0 = DVector::from_fn(model.nv, |i, _| (i as f64 * 0.3).cos());
        let mut x = &m * &x0;
        ltdl_solve(&f, &parent, x.as_mut_slice());
        assert!((x - x0).amax() < 1e-10);
    }
}
