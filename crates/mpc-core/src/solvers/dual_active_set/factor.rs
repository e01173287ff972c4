//! The QR factorisation of the active constraint normals in the transformed space
//! v = Lᵀ U (H = L Lᵀ), kept up to date as constraints enter and leave.
//!
//! With the normals a_j = L⁻¹ n_j of the q active constraints as columns,
//! [a_1 … a_q] = Q₁ R with Q₁ (nv × q) orthonormal and R (q × q) upper triangular. This is
//! Goldfarb–Idnani's J = L⁻ᵀ [Q₁ Q₂] in thin form: the primal step direction of a
//! candidate a is its component orthogonal to the active span, a − Q₁ Q₁ᵀ a (GI's J₂ J₂ᵀ n
//! in the transformed space), and its dual direction is r = R⁻¹ Q₁ᵀ a. Storing Q₁ thin
//! makes an update O(nv q) instead of GI's O(nv²).
//!
//! * Entering: classical Gram–Schmidt applied twice ("twice is enough", Giraud et al.
//!   2005), which keeps Q₁ orthonormal to working precision.
//! * Leaving: the column is deleted from R and the Hessenberg remainder re-triangularised
//!   by Givens rotations, applied to the columns of Q₁ as well (GI's downdate).
//!
//! Every buffer is sized at construction for the largest possible active set (nv
//! independent normals); nothing here allocates.

// Dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

/// Thin QR of the active normals. See the module documentation.
#[derive(Debug, Clone)]
pub(super) struct ActiveQr {
    nv: usize,
    /// nv × nv; columns 0..len are Q₁.
    q: DMatrix<f64>,
    /// nv × nv; the leading len × len block is R.
    r: DMatrix<f64>,
    len: usize,
    /// Q₁ᵀ a of the last [`Self::project`] (length nv, first len used).
    d1: Vec<f64>,
    /// Second Gram–Schmidt pass coefficients.
    e: Vec<f64>,
}

impl ActiveQr {
    pub(super) fn new(nv: usize) -> Self {
        Self {
            nv,
            q: DMatrix::zeros(nv, nv),
            r: DMatrix::zeros(nv, nv),
            len: 0,
            d1: vec![0.0; nv],
            e: vec![0.0; nv],
        }
    }

    pub(super) fn clear(&mut self) {
        self.len = 0;
    }

    /// Column j of Q₁.
    pub(super) fn q_col(&self, j: usize) -> &[f64] {
        &self.q.as_slice()[j * self.nv..(j + 1) * self.nv]
    }

    /// Q₁ᵀ a from the last [`Self::project`].
    pub(super) fn d1(&self) -> &[f64] {
        &self.d1[..self.len]
    }

    /// Splits `a` into its part in the active span (coefficients kept as `d1`) and the
    /// orthogonal rest, written to `perp`; returns ‖perp‖.
    pub(super) fn project(&mut self, a: &[f64], perp: &mut [f64]) -> f64 {
        let (nv, len) = (self.nv, self.len);
        perp[..nv].copy_from_slice(&a[..nv]);
        for pass in 0..2 {
            for j in 0..len {
                let c = dot(self.q_col(j), perp);
                if pass == 0 {
                    self.d1[j] = c;
                } else {
                    self.e[j] = c;
                }
            }
            for j in 0..len {
                let c = if pass == 0 { self.d1[j] } else { self.e[j] };
                let col = &self.q.as_slice()[j * nv..(j + 1) * nv];
                for i in 0..nv {
                    perp[i] -= c * col[i];
                }
            }
        }
        for j in 0..len {
            self.d1[j] += self.e[j];
        }
        dot(perp, perp).sqrt()
    }

    /// Appends the column last passed to [`Self::project`], whose orthogonal part is
    /// `perp` with norm `norm` > 0. No-op when the factorisation is full.
    pub(super) fn append(&mut self, perp: &[f64], norm: f64) -> bool {
        let (nv, len) = (self.nv, self.len);
        if len == nv {
            return false;
        }
        for i in 0..len {
            self.r[(i, len)] = self.d1[i];
        }
        self.r[(len, len)] = norm;
        let inv = 1.0 / norm;
        let col = &mut self.q.as_mut_slice()[len * nv..(len + 1) * nv];
        for i in 0..nv {
            col[i] = perp[i] * inv;
        }
        self.len += 1;
        true
    }

    /// Deletes column k (0-based), keeping the order of the others.
    pub(super) fn remove(&mut self, k: usize) {
        let (nv, len) = (self.nv, self.len);
        if k >= len {
            return;
        }
        // Shift columns k+1.. of R left: R becomes upper Hessenberg from column k.
        for j in k..len - 1 {
            for i in 0..=(j + 1) {
                self.r[(i, j)] = self.r[(i, j + 1)];
            }
        }
        for j in k..len - 1 {
            let (a, b) = (self.r[(j, j)], self.r[(j + 1, j)]);
            let h = a.hypot(b);
            if h == 0.0 {
                continue;
            }
            let (c, s) = (a / h, b / h);
            for col in j..len - 1 {
                let (x, y) = (self.r[(j, col)], self.r[(j + 1, col)]);
                self.r[(j, col)] = c * x + s * y;
                self.r[(j + 1, col)] = -s * x + c * y;
            }
            self.r[(j + 1, j)] = 0.0;
            let qs = self.q.as_mut_slice();
            let (left, right) = qs.split_at_mut((j + 1) * nv);
            let qj = &mut left[j * nv..];
            let qj1 = &mut right[..nv];
            for i in 0..nv {
                let (x, y) = (qj[i], qj1[i]);
                qj[i] = c * x + s * y;
                qj1[i] = -s * x + c * y;
            }
        }
        self.len -= 1;
    }

    /// Solves R x = rhs (first len entries) into `out`.
    pub(super) fn solve_r(&self, rhs: &[f64], out: &mut [f64]) {
        let len = self.len;
        for i in (0..len).rev() {
            let mut v = rhs[i];
            for j in i + 1..len {
                v -= self.r[(i, j)] * out[j];
            }
            out[i] = v / self.r[(i, i)];
        }
    }

    /// Solves Rᵀ y = rhs (first len entries) into `out`.
    pub(super) fn solve_rt(&self, rhs: &[f64], out: &mut [f64]) {
        let len = self.len;
        for i in 0..len {
            let mut v = rhs[i];
            let col = &self.r.as_slice()[i * self.nv..i * self.nv + i];
            for j in 0..i {
                v -= col[j] * out[j];
            }
            out[i] = v / self.r[(i, i)];
        }
    }

    /// out = Q₁ᵀ x (first len entries).
    pub(super) fn qt_mul(&self, x: &[f64], out: &mut [f64]) {
        for j in 0..self.len {
            out[j] = dot(self.q_col(j), x);
        }
    }

    /// y += alpha · Q₁ c.
    pub(super) fn q_mul_add(&self, alpha: f64, c: &[f64], y: &mut [f64]) {
        for j in 0..self.len {
            let s = alpha * c[j];
            for (yi, qi) in y.iter_mut().zip(self.q_col(j)) {
                *yi += s * qi;
            }
        }
    }
}

#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_and_remove_keep_a_valid_qr() {
        let nv = 6;
        let cols: Vec<Vec<f64>> = (0..5)
            .map(|j| {
                (0..nv)
                    .map(|i| ((i * 5 + j * 3) as f64 * 0.37).sin() + 0.1 * j as f64)
                    .collect()
            })
            .collect();
        let mut qr = ActiveQr::new(nv);
        let mut perp = vec![0.0; nv];
        for c in &cols {
            let n = qr.project(c, &mut perp);
            assert!(qr.append(&perp, n));
        }
        qr.remove(1);
        qr.remove(2);
        let kept = [&cols[0], &cols[2], &cols[4]];
        assert_eq!(qr.len, 3);
        for (j, c) in kept.iter().enumerate() {
            // Q₁ R e_j reproduces column j.
            for i in 0..nv {
                let v: f64 = (0..=j).map(|l| qr.q_col(l)[i] * qr.r[(l, j)]).sum();
                assert!((v - c[i]).abs() < 1e-12, "column {j} row {i}");
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot(qr.q_col(a), qr.q_col(b)) - want).abs() < 1e-12);
            }
            for b in 0..a {
                assert!(qr.r[(a, b)].abs() < 1e-14);
            }
        }
        // A column in the span has no orthogonal part.
        let inside: Vec<f64> = (0..nv).map(|i| 2.0 * cols[0][i] - cols[4][i]).collect();
        assert!(qr.project(&inside, &mut perp) < 1e-12);
    }
}
