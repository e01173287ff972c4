//! Second-order cone arithmetic of the interior-point method: the cone
//! determinant, the Jordan product and its inverse, the largest step inside the
//! cone, the Nesterov–Todd scaling of a 3-D cone, and the column pattern of
//! each cone's rows of G that the scaled Gram matrix is summed over.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::problem::SocpDims;

/// Nesterov–Todd scaling of one 3-D cone: `W = η W̄`, with W̄ the hyperbolic
/// reflection of the unit-determinant vector w̄ (CVXOPT/Clarabel's NT point); W,
/// W⁻¹ and W⁻² stored explicitly (3 × 3 each, cheap).
#[derive(Debug, Clone, Copy)]
pub(super) struct SocScaling {
    pub(super) w: Matrix3<f64>,
    pub(super) w_inv: Matrix3<f64>,
    pub(super) w_inv2: Matrix3<f64>,
}

impl SocScaling {
    /// W = W⁻¹ = W⁻² = I, the scaling of the starting point.
    pub(super) const IDENTITY: SocScaling = SocScaling {
        w: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        w_inv: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        w_inv2: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
    };

    /// The Nesterov–Todd scaling at the primal-dual pair (s, z), the W with
    /// `W z = W⁻¹ s`; `None` unless both lie in the interior of the cone.
    pub(super) fn nesterov_todd(s: &Vector3<f64>, z: &Vector3<f64>) -> Option<SocScaling> {
        let (ds, dz) = (soc_det(s), soc_det(z));
        if !(ds > 0.0 && dz > 0.0 && s.x > 0.0 && z.x > 0.0) {
            return None;
        }
        let (ds, dz) = (ds.sqrt(), dz.sqrt());
        let (sb, zb) = (s / ds, z / dz);
        let gamma = ((1.0 + sb.dot(&zb)) / 2.0).sqrt();
        let wb = Vector3::new(sb.x + zb.x, sb.y - zb.y, sb.z - zb.z) / (2.0 * gamma);
        let eta = (ds / dz).sqrt();
        let wbar = reflection(&wb);
        let jw = Vector3::new(wb.x, -wb.y, -wb.z);
        let wbar_inv = reflection(&jw);
        let j = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        Some(SocScaling {
            w: wbar * eta,
            w_inv: wbar_inv / eta,
            w_inv2: (2.0 * jw * jw.transpose() - j) / (eta * eta),
        })
    }
}

/// Columns touched by each cone's rows of G: cone k's list is
/// `cols[ptr[k]..ptr[k + 1]]` (orthant rows are cones of size 1, listed first).
pub(super) struct ConePattern {
    pub(super) dims: SocpDims,
    pub(super) cols: Vec<usize>,
    pub(super) ptr: Vec<usize>,
}

impl ConePattern {
    pub(super) fn cone_cols(&self, k: usize) -> &[usize] {
        &self.cols[self.ptr[k]..self.ptr[k + 1]]
    }

    /// `out += Gᵀ t` over the structural columns.
    pub(super) fn add_gt(&self, g: &DMatrix<f64>, t: &DVector<f64>, out: &mut DVector<f64>) {
        let d = self.dims;
        for r in 0..d.nonneg {
            for &j in self.cone_cols(r) {
                out[j] += g[(r, j)] * t[r];
            }
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            for &j in self.cone_cols(d.nonneg + k) {
                out[j] += g[(r, j)] * t[r] + g[(r + 1, j)] * t[r + 1] + g[(r + 2, j)] * t[r + 2];
            }
        }
    }

    /// `out = G x` over the structural columns.
    pub(super) fn g_times(&self, g: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
        let d = self.dims;
        for r in 0..d.nonneg {
            out[r] = self.cone_cols(r).iter().map(|&j| g[(r, j)] * x[j]).sum();
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            for i in r..r + 3 {
                out[i] = self.cone_cols(d.nonneg + k).iter().map(|&j| g[(i, j)] * x[j]).sum();
            }
        }
    }
}

pub(super) fn v3(x: &DVector<f64>, r: usize) -> Vector3<f64> {
    Vector3::new(x[r], x[r + 1], x[r + 2])
}

pub(super) fn set3(x: &mut DVector<f64>, r: usize, v: &Vector3<f64>) {
    x[r] = v.x;
    x[r + 1] = v.y;
    x[r + 2] = v.z;
}

/// `x₀² − ‖x₁‖²`.
pub(super) fn soc_det(x: &Vector3<f64>) -> f64 {
    x.x * x.x - x.y * x.y - x.z * x.z
}

/// The hyperbolic reflection of a unit-determinant w: `[w₀ w₁ᵀ; w₁ I + w₁w₁ᵀ/(1+w₀)]`.
pub(super) fn reflection(w: &Vector3<f64>) -> Matrix3<f64> {
    let w1 = Vector3::new(0.0, w.y, w.z);
    let c = 1.0 / (1.0 + w.x);
    let mut m = Matrix3::identity() + w1 * w1.transpose() * c;
    m[(0, 0)] = w.x;
    m[(0, 1)] = w.y;
    m[(0, 2)] = w.z;
    m[(1, 0)] = w.y;
    m[(2, 0)] = w.z;
    m
}

/// Jordan product of the second-order cone: `(xᵀy, x₀y₁ + y₀x₁)`.
pub(super) fn jordan(x: &Vector3<f64>, y: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(x.dot(y), x.x * y.y + y.x * x.y, x.x * y.z + y.x * x.z)
}

/// Solves `λ ∘ u = d` for u (λ in the interior of the cone).
pub(super) fn jordan_div(l: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
    let u0 = (l.x * d.x - l.y * d.y - l.z * d.z) / soc_det(l);
    Vector3::new(u0, (d.y - u0 * l.y) / l.x, (d.z - u0 * l.z) / l.x)
}

/// Largest α in (0, cap] with `x + α d` in the cone (x interior): the first
/// positive root of `det(x + α d) = 0`.
pub(super) fn soc_step(x: &Vector3<f64>, d: &Vector3<f64>, cap: f64) -> f64 {
    let a = soc_det(d);
    let b = 2.0 * (x.x * d.x - x.y * d.y - x.z * d.z);
    let c = soc_det(x).max(0.0);
    let scale = a.abs().max(b.abs()).max(c);
    if scale == 0.0 {
        return cap;
    }
    if a.abs() <= 1e-14 * scale {
        return if b < 0.0 { (-c / b).min(cap) } else { cap };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return cap;
    }
    // Stable roots: q = −(b + sign(b)√disc)/2, roots q/a and c/q.
    let sq = disc.sqrt();
    let qv = -0.5 * (b + b.signum() * sq);
    let mut best = cap;
    for root in [qv / a, if qv != 0.0 { c / qv } else { f64::INFINITY }] {
        if root > 0.0 && root < best {
            best = root;
        }
    }
    best
}
