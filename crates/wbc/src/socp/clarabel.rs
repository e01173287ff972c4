//! [`ClarabelSocp`], the reference backend: Clarabel 0.11 on the same
//! [`SocpProblem`], its sparsity fixed at setup and its values updated in place.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

use super::problem::{SocpBackend, SocpDims, SocpInfo, SocpProblem, WbcStatus};
use super::settings::SocpSettings;
use crate::error::WbcError;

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
    /// Checks `settings` and sets up Clarabel with the fixed structure (presolve
    /// and zero dropping off, so
    /// `update_*` keep the pattern).
    pub fn new(problem: &SocpProblem, settings: SocpSettings) -> Result<Self, WbcError> {
        settings.validate()?;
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
        let mut status = status_of(sol.status);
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

/// Our status for Clarabel's.
fn status_of(s: SolverStatus) -> WbcStatus {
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

#[cfg(test)]
mod tests {
    use nalgebra::DVector;

    use super::*;
    use crate::socp::DenseIpm;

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
}
