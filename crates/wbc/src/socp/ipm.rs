//! [`DenseIpm`], our primal-dual interior-point method for [`SocpProblem`]:
//! Mehrotra's predictor-corrector with Nesterov–Todd scaling (module docs of
//! [`crate::socp`]), on dense buffers sized once in [`DenseIpm::new`].

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector3};

use super::cones::{jordan, jordan_div, set3, soc_step, v3, ConePattern, SocScaling};
use super::problem::{SocpBackend, SocpDims, SocpInfo, SocpProblem, WbcStatus};
use super::settings::SocpSettings;
use crate::dense;
use crate::error::WbcError;

/// Our dense Mehrotra predictor-corrector interior-point solver (module docs).
pub struct DenseIpm {
    dims: SocpDims,
    settings: SocpSettings,
    prob: SocpProblem,
    pat: ConePattern,
    // Iterate.
    x: DVector<f64>,
    y: DVector<f64>,
    z: DVector<f64>,
    s: DVector<f64>,
    lam: DVector<f64>,
    // Scaling.
    w_orth: DVector<f64>,
    w_soc: Vec<SocScaling>,
    // Factorisations (H kept for iterative refinement).
    hmat: DMatrix<f64>,
    l: DMatrix<f64>,
    v: DMatrix<f64>,
    ls: DMatrix<f64>,
    // Residuals, directions, scratch.
    rx: DVector<f64>,
    re: DVector<f64>,
    rz: DVector<f64>,
    dx: DVector<f64>,
    dy: DVector<f64>,
    dz: DVector<f64>,
    ds: DVector<f64>,
    ds_t: DVector<f64>,
    dz_t: DVector<f64>,
    u: DVector<f64>,
    tm: DVector<f64>,
    tn: DVector<f64>,
    tp: DVector<f64>,
    // Iterative refinement: right-hand side, correction, residual.
    bx: DVector<f64>,
    by: DVector<f64>,
    cx: DVector<f64>,
    cy: DVector<f64>,
}

impl DenseIpm {
    /// Checks `settings` and sizes every buffer from `problem` (the only
    /// allocating call).
    pub fn new(problem: &SocpProblem, settings: SocpSettings) -> Result<Self, WbcError> {
        settings.validate()?;
        let d = problem.dims;
        let (n, p, m) = (d.n, d.p, d.m());
        let mut cols = Vec::new();
        let mut ptr = vec![0];
        let mut push_cone = |rows: std::ops::Range<usize>| {
            for j in 0..n {
                if rows.clone().any(|r| problem.g_mask[(r, j)]) {
                    cols.push(j);
                }
            }
            ptr.push(cols.len());
        };
        for r in 0..d.nonneg {
            push_cone(r..r + 1);
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            push_cone(r..r + 3);
        }
        let z = |k| DVector::zeros(k);
        Ok(DenseIpm {
            dims: d,
            settings,
            prob: problem.clone(),
            pat: ConePattern { dims: d, cols, ptr },
            x: z(n),
            y: z(p),
            z: z(m),
            s: z(m),
            lam: z(m),
            w_orth: z(d.nonneg),
            w_soc: vec![SocScaling::IDENTITY; d.soc],
            hmat: DMatrix::zeros(n, n),
            l: DMatrix::zeros(n, n),
            v: DMatrix::zeros(n, p),
            ls: DMatrix::zeros(p, p),
            rx: z(n),
            re: z(p),
            rz: z(m),
            dx: z(n),
            dy: z(p),
            dz: z(m),
            ds: z(m),
            ds_t: z(m),
            dz_t: z(m),
            u: z(m),
            tm: z(m),
            tn: z(n),
            tp: z(p),
            bx: z(n),
            by: z(p),
            cx: z(n),
            cy: z(p),
        })
    }

    /// Dual variables of the equalities and cones of the last solve.
    pub fn duals(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.y, &self.z)
    }

    /// H = P + Gᵀ W⁻² G, L Lᵀ = H, V = L⁻¹ Eᵀ, Ls Lsᵀ = VᵀV. False on a failed
    /// factorisation.
    fn factor(&mut self) -> bool {
        let d = self.dims;
        let g = &self.prob.g;
        self.l.copy_from(&self.prob.p);
        for r in 0..d.nonneg {
            let wi2 = 1.0 / (self.w_orth[r] * self.w_orth[r]);
            let c = self.pat.cone_cols(r);
            for &a in c {
                let ga = wi2 * g[(r, a)];
                for &b in c {
                    if b >= a {
                        self.l[(b, a)] += ga * g[(r, b)];
                    }
                }
            }
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            let wi2 = self.w_soc[k].w_inv2;
            let c = self.pat.cone_cols(d.nonneg + k);
            for &a in c {
                let ga = Vector3::new(g[(r, a)], g[(r + 1, a)], g[(r + 2, a)]);
                let t = wi2 * ga;
                for &b in c {
                    if b >= a {
                        self.l[(b, a)] += t.x * g[(r, b)] + t.y * g[(r + 1, b)] + t.z * g[(r + 2, b)];
                    }
                }
            }
        }
        if self.settings.refinement_steps > 0 {
            for j in 0..d.n {
                for i in 0..j {
                    self.l[(i, j)] = self.l[(j, i)];
                }
            }
            self.hmat.copy_from(&self.l);
        }
        if dense::cholesky_in_place(&mut self.l).is_err() {
            return false;
        }
        if d.p == 0 {
            return true;
        }
        self.v.tr_copy_from(&self.prob.e);
        dense::solve_lower_columns(&self.l, &mut self.v);
        self.ls.fill(0.0);
        dense::add_gram(&self.v, 1.0, &mut self.ls);
        dense::cholesky_in_place(&mut self.ls).is_ok()
    }

    /// One solve of H cx + Eᵀ cy = cx_in, E cx = cy_in, in place in (cx, cy).
    fn solve_reduced_once(&mut self) {
        dense::solve_lower(&self.l, self.cx.as_mut_slice());
        if self.dims.p > 0 {
            // S cy = Vᵀ t − by; cx = L⁻ᵀ (t − V cy).
            self.tp.gemv_tr(1.0, &self.v, &self.cx, 0.0);
            self.tp -= &self.cy;
            dense::cholesky_solve(&self.ls, self.tp.as_mut_slice());
            self.cy.copy_from(&self.tp);
            self.cx.gemv(-1.0, &self.v, &self.cy, 1.0);
        }
        dense::solve_lower_transpose(&self.l, self.cx.as_mut_slice());
    }

    /// Solves H dx + Eᵀ dy = bx, E dx = by (right-hand side in `dx`, `dy`, solution
    /// in place), with `settings.refinement_steps` steps of iterative refinement against the
    /// explicit H.
    fn solve_reduced(&mut self) {
        self.bx.copy_from(&self.dx);
        self.by.copy_from(&self.dy);
        self.cx.copy_from(&self.bx);
        self.cy.copy_from(&self.by);
        self.solve_reduced_once();
        self.dx.copy_from(&self.cx);
        self.dy.copy_from(&self.cy);
        let scale = 1.0 + dense::amax_vec(&self.bx).max(dense::amax_vec(&self.by));
        for _ in 0..self.settings.refinement_steps {
            // Residual of the reduced system.
            self.cx.copy_from(&self.bx);
            self.cx.gemv(-1.0, &self.hmat, &self.dx, 1.0);
            if self.dims.p > 0 {
                self.cx.gemv_tr(-1.0, &self.prob.e, &self.dy, 1.0);
                self.cy.copy_from(&self.by);
                self.cy.gemv(-1.0, &self.prob.e, &self.dx, 1.0);
            }
            let res = dense::amax_vec(&self.cx).max(dense::amax_vec(&self.cy));
            if res <= REFINE_TOL * scale {
                break;
            }
            self.solve_reduced_once();
            self.dx += &self.cx;
            self.dy += &self.cy;
        }
    }

    /// Newton direction for the scaled complementarity right-hand side in `u`
    /// (`ds̃ + dz̃ = u`); fills dx, dy, dz, ds and the scaled ds̃, dz̃.
    fn newton(&mut self) {
        let d = self.dims;
        // tm = W⁻² rz + W⁻¹ u.
        for r in 0..d.nonneg {
            let w = self.w_orth[r];
            self.tm[r] = self.rz[r] / (w * w) + self.u[r] / w;
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            let sc = &self.w_soc[k];
            let t = sc.w_inv2 * v3(&self.rz, r) + sc.w_inv * v3(&self.u, r);
            set3(&mut self.tm, r, &t);
        }
        // bx = −rx − Gᵀ tm; by = −re.
        self.dx.copy_from(&self.rx);
        self.pat.add_gt(&self.prob.g, &self.tm, &mut self.dx);
        self.dx.neg_mut();
        self.dy.copy_from(&self.re);
        self.dy.neg_mut();
        self.solve_reduced();
        // dz = W⁻²(G dx + rz) + W⁻¹ u, dz̃ = W dz; ds = −rz − G dx (the primal
        // linearisation itself: W u − W² dz is the same in exact arithmetic but
        // cancels catastrophically once W spans many orders of magnitude), ds̃ = W⁻¹ ds.
        self.pat.g_times(&self.prob.g, &self.dx, &mut self.tm);
        for r in 0..d.nonneg {
            let w = self.w_orth[r];
            let dz = (self.tm[r] + self.rz[r]) / (w * w) + self.u[r] / w;
            self.dz[r] = dz;
            self.dz_t[r] = w * dz;
            self.ds[r] = -self.rz[r] - self.tm[r];
            self.ds_t[r] = self.ds[r] / w;
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            let sc = self.w_soc[k];
            let gdx_rz = v3(&self.tm, r) + v3(&self.rz, r);
            let dz = sc.w_inv2 * gdx_rz + sc.w_inv * v3(&self.u, r);
            let ds = -gdx_rz;
            set3(&mut self.dz, r, &dz);
            set3(&mut self.dz_t, r, &(sc.w * dz));
            set3(&mut self.ds, r, &ds);
            set3(&mut self.ds_t, r, &(sc.w_inv * ds));
        }
    }

    /// NT scaling at (s, z) and λ = W z. False if an iterate left its cone.
    fn scale(&mut self) -> bool {
        let d = self.dims;
        for r in 0..d.nonneg {
            let (s, z) = (self.s[r], self.z[r]);
            if !(s > 0.0 && z > 0.0) {
                return false;
            }
            self.w_orth[r] = (s / z).sqrt();
            self.lam[r] = (s * z).sqrt();
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            let (s, z) = (v3(&self.s, r), v3(&self.z, r));
            let Some(sc) = SocScaling::nesterov_todd(&s, &z) else {
                return false;
            };
            set3(&mut self.lam, r, &(sc.w * z));
            self.w_soc[k] = sc;
        }
        true
    }

    /// Largest step in (0, cap] keeping `x + α dx` in K.
    fn max_step(&self, x: &DVector<f64>, dx: &DVector<f64>, cap: f64) -> f64 {
        let d = self.dims;
        let mut a = cap;
        for r in 0..d.nonneg {
            if dx[r] < 0.0 {
                a = a.min(-x[r] / dx[r]);
            }
        }
        for k in 0..d.soc {
            let r = d.nonneg + 3 * k;
            a = a.min(soc_step(&v3(x, r), &v3(dx, r), cap));
        }
        a
    }

    fn residuals(&mut self) {
        let pr = &self.prob;
        // rx = P x + q + Eᵀ y + Gᵀ z.
        self.rx.copy_from(&pr.q);
        self.rx.gemv(1.0, &pr.p, &self.x, 1.0);
        if self.dims.p > 0 {
            self.rx.gemv_tr(1.0, &pr.e, &self.y, 1.0);
            self.re.copy_from(&pr.e_rhs);
            self.re.gemv(1.0, &pr.e, &self.x, -1.0);
        }
        self.pat.add_gt(&pr.g, &self.z, &mut self.rx);
        self.pat.g_times(&pr.g, &self.x, &mut self.rz);
        self.rz += &self.s;
        self.rz -= &pr.h;
    }

    /// CVXOPT's starting point: the least-squares solution with W = I, then s and
    /// z shifted into the interior of K by a multiple of its identity element.
    fn initialise(&mut self) -> bool {
        let d = self.dims;
        for w in self.w_orth.iter_mut() {
            *w = 1.0;
        }
        for sc in self.w_soc.iter_mut() {
            *sc = SocScaling::IDENTITY;
        }
        if !self.factor() {
            return false;
        }
        // (P + GᵀG) x + Eᵀ y = −q + Gᵀ h, E x = e.
        self.dx.copy_from(&self.prob.q);
        self.dx.neg_mut();
        self.pat.add_gt(&self.prob.g, &self.prob.h, &mut self.dx);
        self.dy.copy_from(&self.prob.e_rhs);
        self.solve_reduced();
        self.x.copy_from(&self.dx);
        self.y.copy_from(&self.dy);
        self.pat.g_times(&self.prob.g, &self.x, &mut self.z);
        self.z -= &self.prob.h;
        self.s.copy_from(&self.z);
        self.s.neg_mut();
        for v in [&mut self.s, &mut self.z] {
            let mut a: f64 = f64::NEG_INFINITY;
            for r in 0..d.nonneg {
                a = a.max(-v[r]);
            }
            for k in 0..d.soc {
                let r = d.nonneg + 3 * k;
                a = a.max((v[r + 1] * v[r + 1] + v[r + 2] * v[r + 2]).sqrt() - v[r]);
            }
            if a >= -1e-8 {
                let shift = 1.0 + a.max(0.0);
                for r in 0..d.nonneg {
                    v[r] += shift;
                }
                for k in 0..d.soc {
                    v[d.nonneg + 3 * k] += shift;
                }
            }
        }
        true
    }

    /// Relative primal residual, dual residual and gap of the current iterate
    /// (after [`Self::residuals`]).
    fn measures(&mut self, q_norm: f64, e_norm: f64) -> (f64, f64, f64) {
        self.tn.copy_from(&self.prob.q);
        self.tn.gemv(0.5, &self.prob.p, &self.x, 1.0);
        let pobj = self.x.dot(&self.tn);
        let gap = self.s.dot(&self.z) / (1.0 + pobj.abs());
        let pres = dense::amax_vec(&self.re).max(dense::amax_vec(&self.rz)) / e_norm;
        let dres = dense::amax_vec(&self.rx) / q_norm;
        (pres, dres, gap)
    }

    /// The status when the iteration cannot go on: `AlmostSolved` if the current
    /// iterate meets the reduced tolerance (Clarabel's notion), else `otherwise`.
    fn stopped(&mut self, otherwise: WbcStatus, q_norm: f64, e_norm: f64) -> WbcStatus {
        self.residuals();
        let (pres, dres, gap) = self.measures(q_norm, e_norm);
        let tol = REDUCED_TOL.max(self.settings.tolerance);
        if pres <= tol && dres <= tol && gap <= tol {
            WbcStatus::AlmostSolved
        } else {
            otherwise
        }
    }

    fn run(&mut self) -> (WbcStatus, u32) {
        let d = self.dims;
        let degree = (d.nonneg + d.soc).max(1) as f64;
        let tol = self.settings.tolerance;
        if !self.initialise() {
            return (WbcStatus::NumericalError, 0);
        }
        let q_norm = 1.0 + dense::amax_vec(&self.prob.q);
        let e_norm = 1.0 + dense::amax_vec(&self.prob.e_rhs).max(dense::amax_vec(&self.prob.h));
        for it in 0..self.settings.max_iter {
            self.residuals();
            let (pres, dres, gap_rel) = self.measures(q_norm, e_norm);
            if !(gap_rel.is_finite() && pres.is_finite() && dres.is_finite()) {
                return (WbcStatus::NumericalError, it);
            }
            if pres <= tol && dres <= tol && gap_rel <= tol {
                return (WbcStatus::Solved, it);
            }
            if !self.scale() || !self.factor() {
                return (self.stopped(WbcStatus::NumericalError, q_norm, e_norm), it);
            }
            let gap = self.s.dot(&self.z);
            let mu = gap / degree;
            // Predictor: ds̃ + dz̃ = −λ.
            self.u.copy_from(&self.lam);
            self.u.neg_mut();
            self.newton();
            let ap = self.max_step(&self.s, &self.ds, 1.0);
            let az = self.max_step(&self.z, &self.dz, 1.0);
            let a = ap.min(az);
            let gap_aff: f64 = (0..self.s.len())
                .map(|i| (self.s[i] + a * self.ds[i]) * (self.z[i] + a * self.dz[i]))
                .sum();
            let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);
            // Corrector: λ ∘ (ds̃ + dz̃) = −λ∘λ − ds̃ₐ∘dz̃ₐ + σμe.
            for r in 0..d.nonneg {
                let l = self.lam[r];
                self.u[r] = (-l * l - self.ds_t[r] * self.dz_t[r] + sigma * mu) / l;
            }
            for k in 0..d.soc {
                let r = d.nonneg + 3 * k;
                let l = v3(&self.lam, r);
                let mut rhs = -jordan(&l, &l) - jordan(&v3(&self.ds_t, r), &v3(&self.dz_t, r));
                rhs.x += sigma * mu;
                set3(&mut self.u, r, &jordan_div(&l, &rhs));
            }
            self.newton();
            let cap = 1e30;
            let amax = self
                .max_step(&self.s, &self.ds, cap)
                .min(self.max_step(&self.z, &self.dz, cap));
            let a = (STEP_FRACTION * amax).min(1.0);
            self.x.axpy(a, &self.dx, 1.0);
            self.y.axpy(a, &self.dy, 1.0);
            self.z.axpy(a, &self.dz, 1.0);
            self.s.axpy(a, &self.ds, 1.0);
        }
        let it = self.settings.max_iter;
        (self.stopped(WbcStatus::MaxIterations, q_norm, e_norm), it)
    }
}

/// Residual (relative to the right-hand side) below which iterative refinement
/// stops.
const REFINE_TOL: f64 = 1e-13;
/// Fraction of the step to the cone boundary taken each iteration.
const STEP_FRACTION: f64 = 0.99;
/// Reduced tolerance for `AlmostSolved` (Clarabel's reduced tolerances are of
/// this order).
const REDUCED_TOL: f64 = 1e-6;

impl SocpBackend for DenseIpm {
    fn name(&self) -> &'static str {
        "ipm"
    }
    fn update(&mut self, problem: &SocpProblem) -> Result<(), WbcError> {
        if problem.dims != self.dims {
            return Err(WbcError::Update);
        }
        self.prob.p.copy_from(&problem.p);
        self.prob.q.copy_from(&problem.q);
        self.prob.e.copy_from(&problem.e);
        self.prob.e_rhs.copy_from(&problem.e_rhs);
        self.prob.g.copy_from(&problem.g);
        self.prob.h.copy_from(&problem.h);
        Ok(())
    }
    fn solve(&mut self) -> SocpInfo {
        let t0 = Instant::now();
        let (status, iterations) = self.run();
        let status = if status.usable() && !self.x.iter().all(|v| v.is_finite()) {
            WbcStatus::NumericalError
        } else {
            status
        };
        SocpInfo {
            status,
            iterations,
            solve_time: t0.elapsed().as_secs_f64(),
        }
    }
    fn solution(&self) -> &[f64] {
        self.x.as_slice()
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Matrix3;

    use super::*;
    use crate::socp::cones::soc_det;

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        let s = Vector3::new(2.0, 0.3, -0.7);
        let z = Vector3::new(1.5, -0.4, 0.2);
        let mut ipm = DenseIpm::new(
            &SocpProblem::new(
                SocpDims {
                    n: 1,
                    p: 0,
                    nonneg: 0,
                    soc: 1,
                },
                DMatrix::from_element(3, 1, true),
            )
            .unwrap(),
            SocpSettings::default(),
        )
        .unwrap();
        set3(&mut ipm.s, 0, &s);
        set3(&mut ipm.z, 0, &z);
        assert!(ipm.scale());
        let sc = ipm.w_soc[0];
        let lam = sc.w * z;
        assert!((lam - sc.w_inv * s).amax() < 1e-12);
        assert!((sc.w * sc.w_inv - Matrix3::identity()).amax() < 1e-12);
        assert!((sc.w_inv * sc.w_inv - sc.w_inv2).amax() < 1e-12);
        assert!((sc.w - sc.w.transpose()).amax() < 1e-12);
        let u = jordan_div(&lam, &Vector3::new(0.3, -1.0, 2.0));
        assert!((jordan(&lam, &u) - Vector3::new(0.3, -1.0, 2.0)).amax() < 1e-12);
        // Step to the boundary.
        let d = Vector3::new(-1.0, 0.5, 0.0);
        let a = soc_step(&s, &d, 1e30);
        assert!(soc_det(&(s + d * a)).abs() < 1e-10 && a > 0.0);
    }
}
