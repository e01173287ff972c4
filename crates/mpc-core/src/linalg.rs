//! Small dense kernels over column-major slices, shared by the solvers: index loops over
//! the math's subscripts, inlined into the callers' stage loops.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// out = M x for M `rows × cols` column-major.
#[inline(always)]
pub(crate) fn gemv(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    out[..rows].fill(0.0);
    gemv_add(m, rows, cols, x, out);
}

/// out += M x.
#[inline(always)]
pub(crate) fn gemv_add(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    let out = &mut out[..rows];
    for j in 0..cols {
        let c = &m[j * rows..(j + 1) * rows];
        let xj = x[j];
        for i in 0..rows {
            out[i] += c[i] * xj;
        }
    }
}

/// out += Mᵀ x for M `rows × cols` column-major (out has `cols` entries).
#[inline(always)]
pub(crate) fn gemv_t_add(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    let x = &x[..rows];
    for j in 0..cols {
        out[j] += dot(&m[j * rows..(j + 1) * rows], x);
    }
}

/// out += Σ_i c_i row_i over the rows of `rows` (row-major, each `out.len()` long, one per
/// entry of `c`), skipping the rows whose c_i is zero (inactive constraints: most of them).
#[inline(always)]
pub(crate) fn add_scaled_rows(rows: &[f64], c: &[f64], out: &mut [f64]) {
    let width = out.len();
    for (i, &ci) in c.iter().enumerate() {
        if ci != 0.0 {
            let row = &rows[i * width..(i + 1) * width];
            for j in 0..width {
                out[j] += ci * row[j];
            }
        }
    }
}

/// In-place LDLᵀ of an n × n column-major symmetric matrix: D on the diagonal, the unit
/// lower factor below it, 1/D into `dinv`. False unless every pivot is finite and > 0.
#[inline(always)]
pub(crate) fn ldl(a: &mut [f64], n: usize, dinv: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j + j * n];
        for l in 0..j {
            d -= a[j + l * n] * a[j + l * n] * a[l + l * n];
        }
        // Also rejects NaN.
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        a[j + j * n] = d;
        let di = 1.0 / d;
        dinv[j] = di;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for l in 0..j {
                s -= a[i + l * n] * a[j + l * n] * a[l + l * n];
            }
            a[i + j * n] = s * di;
        }
    }
    true
}

/// x ← L⁻¹ x for the unit lower factor of [`ldl`].
#[inline(always)]
pub(crate) fn unit_lower_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 1..n {
        let mut s = x[i];
        for j in 0..i {
            s -= l[i + j * n] * x[j];
        }
        x[i] = s;
    }
}

/// x ← L⁻ᵀ x for the unit lower factor of [`ldl`].
#[inline(always)]
pub(crate) fn unit_upper_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in (0..n.saturating_sub(1)).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= l[j + i * n] * x[j];
        }
        x[i] = s;
    }
}

/// max(acc, |v|) as one `maxsd` (NaN in v is skipped: callers keep a NaN sentinel).
#[inline(always)]
pub(crate) fn amax(acc: f64, v: f64) -> f64 {
    let a = v.abs();
    if a > acc {
        a
    } else {
        acc
    }
}

/// max(acc, v), NaN in v skipped.
#[inline(always)]
pub(crate) fn fmax(acc: f64, v: f64) -> f64 {
    if v > acc {
        v
    } else {
        acc
    }
}
