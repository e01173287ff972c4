//! The paper's condensed QP ([`CondensedOcp`]) solved by Clarabel: the reference
//! backend on the condensed form.

use clarabel::solver::{DefaultSolver, IPSolver, SupportedConeT};
use nalgebra::{DMatrix, DVector};

use crate::condense::CondensedOcp;
use crate::problem::OcpSetupError;
use crate::problem::{OcpDims, OcpQp};
use crate::solvers::backend::{BackendSetupError, QpBackend, QpStatus, SolveInfo};
use crate::solvers::clarabel_settings::ClarabelSettings;
use crate::solvers::clarabel_sparse::csc_from_triplets;

/// The condensed QP solved by Clarabel, built once and updated in place per tick.
///
/// Clarabel 0.11's `solve` allocates (its timers), so this backend is not
/// allocation-free; it is the reference, not the real-time path.
pub struct ClarabelCondensed {
    settings: ClarabelSettings,
    cond: CondensedOcp,
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    f: DVector<f64>,
    bside: DVector<f64>,
    inputs: DMatrix<f64>,
    states: DMatrix<f64>,
}

impl ClarabelCondensed {
    pub fn new(qp: &OcpQp, settings: ClarabelSettings) -> Result<Self, BackendSetupError> {
        qp.check_dims().map_err(BackendSetupError::Dims)?;
        if qp.b_initial.is_some() {
            return Err(OcpSetupError::Unsupported("a stage-0 input matrix (b_initial)").into());
        }
        let cond = CondensedOcp::new(qp);
        let OcpDims { nx, nu, n, .. } = qp.dims;
        let nv = nu * n;
        let ns = cond.slack_weights.len();
        let nz = nv + ns;
        // P: upper triangle of H, dense, then zero columns for the slacks.
        let mut p_trip = Vec::new();
        for j in 0..nv {
            for i in 0..=j {
                p_trip.push((i, j, cond.h[(i, j)]));
            }
        }
        let (p, _) = csc_from_triplets(nz, nz, &p_trip);
        // A: side rows [G, −e_slack], then −v ≤ 0 for every slack.
        let m = cond.sides.len() + ns;
        let mut a_trip = Vec::new();
        for j in 0..nv {
            for s in 0..cond.sides.len() {
                a_trip.push((s, j, cond.g[(s, j)]));
            }
        }
        for (s, side) in cond.sides.iter().enumerate() {
            if let Some(v) = side.slack {
                a_trip.push((s, nv + v, -1.0));
            }
        }
        for v in 0..ns {
            a_trip.push((cond.sides.len() + v, nv + v, -1.0));
        }
        let (a, _) = csc_from_triplets(m, nz, &a_trip);
        let mut q = vec![0.0; nz];
        q[nv..].copy_from_slice(&cond.slack_weights);
        let b = vec![0.0; m];
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings.to_clarabel()?)
            .map_err(|e| BackendSetupError::Clarabel(e.to_string()))?;
        Ok(Self {
            settings,
            f: DVector::zeros(nv),
            bside: DVector::zeros(cond.sides.len()),
            inputs: DMatrix::zeros(nu, n),
            states: DMatrix::zeros(nx, n + 1),
            cond,
            solver,
            q,
            b,
        })
    }

    /// The condensed data (H, G, ...) this backend solves.
    pub fn condensed(&self) -> &CondensedOcp {
        &self.cond
    }
}

impl QpBackend for ClarabelCondensed {
    fn name(&self) -> &'static str {
        "clarabel-condensed"
    }

    fn solve(&mut self, qp: &OcpQp) -> SolveInfo {
        let nv = self.f.len();
        self.cond.linear_term_into(qp, &mut self.f);
        self.cond.bounds_into(qp, &mut self.bside);
        self.q[..nv].copy_from_slice(self.f.as_slice());
        let nsides = self.bside.len();
        self.b[..nsides].copy_from_slice(self.bside.as_slice());
        if self.q.iter().chain(&self.b).any(|v| !v.is_finite()) {
            return SolveInfo {
                status: QpStatus::NumericalError,
                ..SolveInfo::default()
            };
        }
        if self.solver.update_q(&self.q).is_err() || self.solver.update_b(&self.b).is_err() {
            return SolveInfo {
                status: QpStatus::NumericalError,
                ..SolveInfo::default()
            };
        }
        self.solver.solve();
        let status = self.settings.status_of(self.solver.solution.status);
        self.inputs
            .as_mut_slice()
            .copy_from_slice(&self.solver.solution.x[..nv]);
        CondensedOcp::rollout(qp, &self.inputs, &mut self.states);
        SolveInfo {
            status,
            iterations: self.solver.info.iterations,
            objective: qp.objective(&self.states, &self.inputs),
            primal_residual: qp.max_violation(&self.states, &self.inputs),
        }
    }

    fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    fn states(&self) -> &DMatrix<f64> {
        &self.states
    }
}
