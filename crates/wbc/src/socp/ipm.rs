//! The small dense second-order cone program the whole-body QP reduces to
//! (DESIGN §7, paper eqs 22–25), and the backends that solve it.
//!
//! ```text
//! minimise   ½ xᵀ P x + qᵀ x
//! subject to E x = e,
//!            G x + s = h,  s ∈ K = R₊^nonneg × SOC(3)^soc,
//! ```
//!
//! rows of G ordered as K: the `nonneg` orthant rows first, then three rows per
//! cone, `(s₀, s₁, s₂)` with `‖(s₁, s₂)‖ ≤ s₀`. One trait, [`SocpBackend`]
//! (update, solve, solution — the HPIPM/Clarabel split of problem data and solver
//! state), and two backends built once per structure:
//!
//! * [`DenseIpm`], ours and the default: a primal-dual interior-point method with
//!   Mehrotra's predictor-corrector and Nesterov–Todd scaling of the cones (the
//!   CVXOPT `coneqp` iteration without its embedding), on dense preallocated
//!   nalgebra buffers. It exploits the structure the whole-body QP has: every
//!   cone's rows of G touch only a few columns (a torque bound one, a corner force
//!   three), so the scaled Gram matrix `Gᵀ W⁻² G` is a sum of tiny blocks; the
//!   few equalities (the stance feet) are eliminated by a Schur complement
//!   `E H⁻¹ Eᵀ = VᵀV`, `V = L⁻¹ Eᵀ`. Per iteration: one n × n Cholesky, p
//!   triangular solves, a p × p Cholesky, and two right-hand sides (predictor and
//!   corrector). Allocation-free after [`DenseIpm::new`].
//! * [`ClarabelSocp`], the reference: Clarabel 0.11 on the same data, its
//!   sparsity fixed at setup (presolve and zero dropping off), values updated in
//!   place. Its `solve()` allocates (timers); tests compare the two backends.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::dense;
use crate::error::WbcError;

/// Solver outcome of a whole-body QP tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WbcStatus {
    Solved,
    /// Clarabel's reduced tolerances; the solution is used.
    AlmostSolved,
    MaxIterations,
    PrimalInfeasible,
    DualInfeasible,
    /// Non-finite iterates, a failed factorisation or an iterate that left its cone.
    NumericalError,
    NotSolved,
}

impl WbcStatus {
    /// Whether the QP solution is used (`Solved` or `AlmostSolved`).
    pub fn usable(self) -> bool {
        matches!(self, WbcStatus::Solved | WbcStatus::AlmostSolved)
    }
    /// The snake_case name (logs, Python).
    pub fn label(self) -> &'static str {
        match self {
            WbcStatus::Solved => "solved",
            WbcStatus::AlmostSolved => "almost_solved",
            WbcStatus::MaxIterations => "max_iterations",
            WbcStatus::PrimalInfeasible => "primal_infeasible",
            WbcStatus::DualInfeasible => "dual_infeasible",
            WbcStatus::NumericalError => "numerical_error",
            WbcStatus::NotSolved => "not_solved",
        }
    }
    fn of_clarabel(s: SolverStatus) -> WbcStatus {
        match s {
            SolverStatus::Solved => WbcStatus::Solved,
            SolverStatus::AlmostSolved => WbcStatus::AlmostSolved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => WbcStatus::MaxIterations,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => WbcStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => WbcStatus::DualInfeasible,
            SolverStatus::NumericalError | SolverStatus::InsufficientProgress | SolverStatus::CallbackTerminated => {
                WbcStatus::NumericalError
            }
            SolverStatus::Unsolved => WbcStatus::NotSolved,
        }
    }
}

/// Sizes of a [`SocpProblem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SocpDims {
    /// Variables.
    pub n: usize,
    /// Equality rows.
    pub p: usize,
    /// Nonnegative-orthant rows of G.
    pub nonneg: usize,
    /// Three-dimensional second-order cones (three rows of G each).
    pub soc: usize,
}

impl SocpDims {
    /// Rows of G.
    pub fn m(&self) -> usize {
        self.nonneg + 3 * self.soc
    }
}

/// Problem data, dense, with the structural pattern of G fixed at construction.
#[derive(Debug, Clone, PartialEq)]
pub struct SocpProblem {
    pub dims: SocpDims,
    /// Symmetric (both triangles filled).
    pub p: DMatrix<f64>,
    pub q: DVector<f64>,
    pub e: DMatrix<f64>,
    pub e_rhs: DVector<f64>,
    pub g: DMatrix<f64>,
    pub h: DVector<f64>,
    /// Structural nonzeros of G; entries outside it must stay zero. P and E are
    /// treated as dense.
    pub g_mask: DMatrix<bool>,
}

impl SocpProblem {
    /// Zero data of the given sizes and G pattern (allocates; construction only).
    pub fn new(dims: SocpDims, g_mask: DMatrix<bool>) -> Result<Self, WbcError> {
        if g_mask.shape() != (dims.m(), dims.n) {
            return Err(WbcError::Solver(format!(
                "G pattern is {}x{}, expected {}x{}",
                g_mask.nrows(),
                g_mask.ncols(),
                dims.m(),
                dims.n
            )));
        }
        Ok(SocpProblem {
            dims,
            p: DMatrix::zeros(dims.n, dims.n),
            q: DVector::zeros(dims.n),
            e: DMatrix::zeros(dims.p, dims.n),
            e_rhs: DVector::zeros(dims.p),
            g: DMatrix::zeros(dims.m(), dims.n),
            h: DVector::zeros(dims.m()),
            g_mask,
        })
    }
}

/// Settings shared by the backends (Clarabel style: defaults per field).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocpSettings {
    /// Iteration limit (default 100).
    pub max_iter: u32,
    /// Relative primal/dual feasibility and gap tolerance (default 1e-10).
    pub tolerance: f64,
    /// Iterative-refinement steps per reduced KKT solve of [`DenseIpm`] (default
    /// 0: once ds comes from the primal linearisation no test case needed it, the
    /// infeasible command included, and one step costs 12 % of the tick's
    /// instructions). Clarabel ignores it.
    pub refinement_steps: u32,
}

impl Default for SocpSettings {
    fn default() -> Self {
        SocpSettings {
            max_iter: 100,
            tolerance: 1e-10,
            refinement_steps: 0,
        }
    }
}

/// What a solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocpInfo {
    pub status: WbcStatus,
    pub iterations: u32,
    /// Wall time of the solve, s.
    pub solve_time: f64,
}

/// The whole-body QP's solver backend: built for one structure, then per tick
/// `update` (copy values in place) and `solve`.
pub trait SocpBackend: Send + Sync {
    /// Short name ("ipm", "clarabel").
    fn name(&self) -> &'static str;
    /// Takes the values of `problem` (same dims and G pattern as at construction).
    fn update(&mut self, problem: &SocpProblem) -> Result<(), WbcError>;
    /// Solves the last updated problem.
    fn solve(&mut self) -> SocpInfo;
    /// Primal solution x of the last solve (meaningful when the status is usable).
    fn solution(&self) -> &[f64];
}

// ---------------------------------------------------------------------------
// Our interior-point method.

/// Nesterov–Todd scaling of one 3-D cone: `W = η W̄`, with W̄ the hyperbolic
/// reflection of the unit-determinant vector w̄ (CVXOPT/Clarabel's NT point); W,
/// W⁻¹ and W⁻² stored explicitly (3 × 3 each, cheap).
#[derive(Debug, Clone, Copy)]
struct SocScaling {
    w: Matrix3<f64>,
    w_inv: Matrix3<f64>,
    w_inv2: Matrix3<f64>,
}

/// Columns touched by each cone's rows of G: cone k's list is
/// `cols[ptr[k]..ptr[k + 1]]` (orthant rows are cones of size 1, listed first).
struct ConePattern {
    dims: SocpDims,
    cols: Vec<usize>,
    ptr: Vec<usize>,
}

impl ConePattern {
    fn cone_cols(&self, k: usize) -> &[usize] {
        &self.cols[self.ptr[k]..self.ptr[k + 1]]
    }

    /// `out += Gᵀ t` over the structural columns.
    fn add_gt(&self, g: &DMatrix<f64>, t: &DVector<f64>, out: &mut DVector<f64>) {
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
    fn g_times(&self, g: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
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
    /// Sizes every buffer from `problem` (the only allocating call).
    pub fn new(problem: &SocpProblem, settings: SocpSettings) -> Result<Self, WbcError> {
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
        let id = SocScaling {
            w: Matrix3::identity(),
            w_inv: Matrix3::identity(),
            w_inv2: Matrix3::identity(),
        };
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
            w_soc: vec![id; d.soc],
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
            let (ds, dz) = (soc_det(&s), soc_det(&z));
            if !(ds > 0.0 && dz > 0.0 && s.x > 0.0 && z.x > 0.0) {
                return false;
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
            let sc = SocScaling {
                w: wbar * eta,
                w_inv: wbar_inv / eta,
                w_inv2: (2.0 * jw * jw.transpose() - j) / (eta * eta),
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
            *sc = SocScaling {
                w: Matrix3::identity(),
                w_inv: Matrix3::identity(),
                w_inv2: Matrix3::identity(),
            };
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

fn v3(x: &DVector<f64>, r: usize) -> Vector3<f64> {
    Vector3::new(x[r], x[r + 1], x[r + 2])
}

fn set3(x: &mut DVector<f64>, r: usize, v: &Vector3<f64>) {
    x[r] = v.x;
    x[r + 1] = v.y;
    x[r + 2] = v.z;
}

/// `x₀² − ‖x₁‖²`.
fn soc_det(x: &Vector3<f64>) -> f64 {
    x.x * x.x - x.y * x.y - x.z * x.z
}

/// The hyperbolic reflection of a unit-determinant w: `[w₀ w₁ᵀ; w₁ I + w₁w₁ᵀ/(1+w₀)]`.
fn reflection(w: &Vector3<f64>) -> Matrix3<f64> {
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
fn jordan(x: &Vector3<f64>, y: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(x.dot(y), x.x * y.y + y.x * x.y, x.x * y.z + y.x * x.z)
}

/// Solves `λ ∘ u = d` for u (λ in the interior of the cone).
fn jordan_div(l: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
    let u0 = (l.x * d.x - l.y * d.y - l.z * d.z) / soc_det(l);
    Vector3::new(u0, (d.y - u0 * l.y) / l.x, (d.z - u0 * l.z) / l.x)
}

/// Largest α in (0, cap] with `x + α d` in the cone (x interior): the first
/// positive root of `det(x + α d) = 0`.
fn soc_step(x: &Vector3<f64>, d: &Vector3<f64>, cap: f64) -> f64 {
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

// ---------------------------------------------------------------------------
// Clarabel, the reference backend.

/// Clarabel 0.11 on a [`SocpProblem`]: P's upper triangle dense, A = [E; G] with
/// E dense and G's pattern, cones Zero(p), Nonnegative(nonneg), SOC(3)^soc.
pub struct ClarabelSocp {
    dims: SocpDims,
    solver: DefaultSolver<f64>,
    p_nz: Vec<(usize, usize)>,
    a_nz: Vec<(usize, usize)>,
    p_val: Vec<f64>,
    a_val: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl ClarabelSocp {
    /// Sets up Clarabel with the fixed structure (presolve and zero dropping off, so
    /// `update_*` keep the pattern).
    pub fn new(problem: &SocpProblem, settings: SocpSettings) -> Result<Self, WbcError> {
        let d = problem.dims;
        let (n, p, m) = (d.n, d.p, d.m());
        let pm = DMatrix::from_fn(n, n, |i, j| i <= j);
        let am = DMatrix::from_fn(p + m, n, |i, j| i < p || problem.g_mask[(i - p, j)]);
        let (p_csc, p_nz) = pattern(&pm, |i, j| if i == j { 1.0 } else { 0.0 });
        let (a_csc, a_nz) = pattern(&am, |_, _| 0.0);
        let mut cones = vec![SupportedConeT::ZeroConeT(p), SupportedConeT::NonnegativeConeT(d.nonneg)];
        for _ in 0..d.soc {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let mut b = vec![0.0; p + m];
        for r in 0..d.nonneg {
            b[p + r] = 1.0;
        }
        for k in 0..d.soc {
            b[p + d.nonneg + 3 * k] = 1.0;
        }
        let q = vec![0.0; n];
        let cs = DefaultSettingsBuilder::default()
            .max_iter(settings.max_iter)
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(settings.tolerance)
            .tol_gap_rel(settings.tolerance)
            .tol_feas(settings.tolerance)
            .build()
            .map_err(|e| WbcError::Solver(e.to_string()))?;
        let solver =
            DefaultSolver::new(&p_csc, &q, &a_csc, &b, &cones, cs).map_err(|e| WbcError::Solver(e.to_string()))?;
        let (np, na) = (p_nz.len(), a_nz.len());
        Ok(ClarabelSocp {
            dims: d,
            solver,
            p_nz,
            a_nz,
            p_val: vec![0.0; np],
            a_val: vec![0.0; na],
            q,
            b,
        })
    }
}

impl SocpBackend for ClarabelSocp {
    fn name(&self) -> &'static str {
        "clarabel"
    }
    fn update(&mut self, pr: &SocpProblem) -> Result<(), WbcError> {
        if pr.dims != self.dims {
            return Err(WbcError::Update);
        }
        let p = self.dims.p;
        for (k, &(i, j)) in self.p_nz.iter().enumerate() {
            self.p_val[k] = pr.p[(i, j)];
        }
        for (k, &(i, j)) in self.a_nz.iter().enumerate() {
            self.a_val[k] = if i < p { pr.e[(i, j)] } else { pr.g[(i - p, j)] };
        }
        self.q.copy_from_slice(pr.q.as_slice());
        self.b[..p].copy_from_slice(pr.e_rhs.as_slice());
        self.b[p..].copy_from_slice(pr.h.as_slice());
        let ok = self.solver.update_P(&self.p_val).is_ok()
            && self.solver.update_A(&self.a_val).is_ok()
            && self.solver.update_q(&self.q).is_ok()
            && self.solver.update_b(&self.b).is_ok();
        if ok {
            Ok(())
        } else {
            Err(WbcError::Update)
        }
    }
    /// **Allocates** (Clarabel 0.11's timers keep a `HashMap` of named sections).
    fn solve(&mut self) -> SocpInfo {
        self.solver.solve();
        let sol = &self.solver.solution;
        let mut status = WbcStatus::of_clarabel(sol.status);
        if status.usable() && !sol.x.iter().all(|v| v.is_finite()) {
            status = WbcStatus::NumericalError;
        }
        SocpInfo {
            status,
            iterations: sol.iterations,
            solve_time: sol.solve_time,
        }
    }
    fn solution(&self) -> &[f64] {
        &self.solver.solution.x
    }
}

/// CSC pattern of a boolean mask (column-major), initial values from `init`, and
/// the (row, col) of every stored entry.
fn pattern(mask: &DMatrix<bool>, init: impl Fn(usize, usize) -> f64) -> (CscMatrix<f64>, Vec<(usize, usize)>) {
    let (m, n) = mask.shape();
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    let mut nz = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in 0..m {
            if mask[(i, j)] {
                rowval.push(i);
                nzval.push(init(i, j));
                nz.push((i, j));
            }
        }
        colptr.push(rowval.len());
    }
    (CscMatrix::new(m, n, colptr, rowval, nzval), nz)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A generic feasible SOCP (dense G, so every cone touches every column):
    /// our IPM, with and without iterative refinement, against Clarabel.
    #[test]
    fn dense_ipm_matches_clarabel_on_a_generic_socp() {
        let dims = SocpDims {
            n: 6,
            p: 2,
            nonneg: 4,
            soc: 2,
        };
        let f = |i: usize, j: usize, a: f64| ((i * 13 + j * 7) as f64 * a).sin();
        let mut pr = SocpProblem::new(dims, DMatrix::from_element(dims.m(), dims.n, true)).unwrap();
        let a = DMatrix::from_fn(6, 6, |i, j| f(i, j, 0.37));
        pr.p = a.transpose() * &a + DMatrix::identity(6, 6) * 0.1;
        pr.q = DVector::from_fn(6, |i, _| 3.0 * f(i, 1, 0.91));
        pr.e = DMatrix::from_fn(2, 6, |i, j| f(i, j, 1.3));
        pr.g = DMatrix::from_fn(dims.m(), 6, |i, j| f(i, j, 0.53));
        // Feasible by construction: x0 with a slack inside K.
        let x0 = DVector::from_fn(6, |i, _| 0.1 * i as f64);
        pr.e_rhs = &pr.e * &x0;
        let mut s0 = DVector::from_element(dims.m(), 0.5);
        s0[4] = 2.0;
        s0[7] = 2.0;
        pr.h = &pr.g * &x0 + s0;
        let mut sols = vec![];
        for refinement_steps in [0, 2] {
            let settings = SocpSettings {
                refinement_steps,
                ..SocpSettings::default()
            };
            let mut ipm = DenseIpm::new(&pr, settings).unwrap();
            ipm.update(&pr).unwrap();
            let info = ipm.solve();
            assert_eq!(info.status, WbcStatus::Solved, "refinement {refinement_steps}");
            sols.push(DVector::from_column_slice(ipm.solution()));
        }
        let mut cl = ClarabelSocp::new(&pr, SocpSettings::default()).unwrap();
        cl.update(&pr).unwrap();
        assert!(cl.solve().status.usable());
        let xc = DVector::from_column_slice(cl.solution());
        for x in &sols {
            assert!((x - &xc).amax() < 1e-7, "{x} vs {xc}");
        }
        // Some cone is active, or the test would be an unconstrained QP.
        let slack = &pr.h - &pr.g * &xc;
        let active = (0..4).any(|r| slack[r] < 1e-6)
            || (0..2).any(|k| {
                let r = 4 + 3 * k;
                slack[r] - (slack[r + 1].powi(2) + slack[r + 2].powi(2)).sqrt() < 1e-6
            });
        assert!(active, "no active constraint: {slack}");
    }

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
