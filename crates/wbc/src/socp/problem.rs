//! The dense second-order cone program (module docs of [`crate::socp`]): its
//! sizes, its data, what a solve reports, and the backend trait.

use nalgebra::{DMatrix, DVector};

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
