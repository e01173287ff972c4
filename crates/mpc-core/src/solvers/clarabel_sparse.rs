//! `ClarabelSparse`: the [`OcpQp`] posed sparse for Clarabel 0.11, the reference backend.
//!
//! # Problem posed
//!
//! Variables z = [u_0, x_1, u_1, x_2, …, u_{N−1}, x_N, v_1, …, v_s] (x_0 is data; one v per
//! soft row, stage rows first). Clarabel's form is min ½ zᵀPz + qᵀz s.t. A z + s = b,
//! s ∈ K with
//!
//! * P: Q, Sᵀ, R per stage (only R at stage 0), Q_N at the end; q: r_0 + S x0, q_k, r_k,
//!   q_N, ρ for every v;
//! * `ZeroConeT`: x_{k+1} − A x_k − B u_k = 0 (A x0 moves to b at k = 0);
//! * `NonnegativeConeT`: two rows per constraint row, −(D x + E u) − v ≤ −lower and
//!   D x + E u − v ≤ upper (the v term only for soft rows, D x0 moved to b at stage 0),
//!   then −v ≤ 0 for every v. One v per soft row makes the penalty ρ max(lower − g,
//!   g − upper, 0), the term in `OcpQp::objective`.
//!
//! # Infinite bounds
//!
//! Clarabel caps b at 1e20 (`get_infinity`) in `new` only, not in `update_b`, and without
//! presolve a 1e20 row stays in the problem: its slack sits near 1e20, which swamps the
//! relative primal residual (normalised by |b|∞) and the scaling of the cone. Instead, the
//! structure is built with every side present and a side that is ±∞ in a given solve
//! becomes the row 0·z ≤ 1: its A entries are set to zero (they stay structural, since
//! `input_sparse_dropzeros` is off) and its b to 1, a constraint that always holds with
//! slack 1 and multiplier → 0. A entries are rewritten with `update_A` only when the set of
//! infinite sides changes from the previous solve; b and q are rewritten every solve with
//! `update_b` / `update_q`.
//!
//! # Cost
//!
//! Clarabel's `solve` allocates (its timers) and refactorises a sparse LDLᵀ of the whole
//! KKT system every iteration, so this backend is for reference and tests, not for the
//! real-time path.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

use crate::problem::checks::{self as common, OcpSetupError};
use crate::problem::ocp_qp::{OcpDims, OcpQp};
use crate::solvers::backend::{QpBackend, QpStatus, SolveInfo};
use crate::solvers::clarabel_settings::ClarabelSettings;

/// Clarabel on the sparse (stage-wise) form of an [`OcpQp`], built once, updated per solve.
///
/// Like [`RiccatiIpm`](super::RiccatiIpm) it captures the constant matrices and the soft
/// weights at construction and reads only x0, the linear costs and the bounds per solve.
///
/// Status mapping: `Solved` → Solved; `AlmostSolved` → Solved if
/// [`ClarabelSettings::accept_almost_solved`], else MaxIterations; `MaxIterations`,
/// `MaxTime` → MaxIterations; `(Almost)PrimalInfeasible` → PrimalInfeasible;
/// `(Almost)DualInfeasible` → DualInfeasible; `NumericalError`, `InsufficientProgress`,
/// `CallbackTerminated` → NumericalError; `Unsolved` → NotSolved.
pub struct ClarabelSparse {
    dims: OcpDims,
    settings: ClarabelSettings,
    solver: DefaultSolver<f64>,
    /// Number of decision variables and of Nonneg rows.
    nvar: usize,
    /// For every side row (2 per constraint row): its range in `side_nz`.
    side_ptr: Vec<usize>,
    /// Indices into A's nzval of the entries of each side row.
    side_nz: Vec<usize>,
    /// A's values with every side present.
    a_nominal: Vec<f64>,
    /// A's values of the current pattern (passed to `update_A`).
    a_values: Vec<f64>,
    /// Which sides were finite in the last data sent to Clarabel.
    pattern: Vec<bool>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// Scratch for `max_violation`.
    scratch: Vec<f64>,
    states: DMatrix<f64>,
    inputs: DMatrix<f64>,
    info: SolveInfo,
    /// Clarabel's own iteration count and status of the last solve.
    last_status: SolverStatus,
}

impl std::fmt::Debug for ClarabelSparse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelSparse")
            .field("dims", &self.dims)
            .field("settings", &self.settings)
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

/// Layout helpers.
#[derive(Clone, Copy)]
struct Layout {
    nx: usize,
    nu: usize,
    n: usize,
    ng: usize,
}

impl Layout {
    fn u(&self, k: usize) -> usize {
        k * (self.nx + self.nu)
    }
    /// Column of x_k, k ≥ 1.
    fn x(&self, k: usize) -> usize {
        (k - 1) * (self.nx + self.nu) + self.nu
    }
    /// Row of the lower (side 0) or upper (side 1) Nonneg row of constraint row r.
    fn side_row(&self, r: usize, side: usize) -> usize {
        self.n * self.nx + 2 * r + side
    }
    fn ncon_rows(&self) -> usize {
        self.n * self.ng
    }
}

impl ClarabelSparse {
    /// Validates `qp` as [`RiccatiIpm::new`](super::RiccatiIpm::new) does, builds the sparse
    /// problem (with the bounds pattern and vectors of `qp` where they are usable) and sets
    /// up Clarabel once.
    pub fn new(qp: &OcpQp, settings: ClarabelSettings) -> Result<Self, OcpSetupError> {
        settings.validate()?;
        common::validate_setup(qp)?;
        let dims = qp.dims;
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal: ngt,
        } = dims;
        let lay = Layout { nx, nu, n, ng };
        let nrows = n * ng + ngt;
        let rho = |r: usize| {
            if r < n * ng {
                qp.soft_weight[r % ng]
            } else {
                qp.soft_weight_terminal[r - n * ng]
            }
        };
        let nstage = n * (nx + nu);
        let mut v_col = vec![usize::MAX; nrows];
        let mut nv = 0;
        for (r, vc) in v_col.iter_mut().enumerate() {
            if rho(r) > 0.0 {
                *vc = nstage + nv;
                nv += 1;
            }
        }
        let nvar = nstage + nv;
        let m_eq = n * nx;
        let m_total = m_eq + 2 * nrows + nv;

        // P, upper triangle, as triplets.
        let mut pt: Vec<(usize, usize, f64)> = Vec::new();
        let push_sym = |pt: &mut Vec<(usize, usize, f64)>, off_r: usize, off_c: usize, m: &DMatrix<f64>, diag: bool| {
            for c in 0..m.ncols() {
                for r in 0..m.nrows() {
                    if (!diag || r <= c) && m[(r, c)] != 0.0 {
                        pt.push((off_r + r, off_c + c, m[(r, c)]));
                    }
                }
            }
        };
        push_sym(&mut pt, lay.u(0), lay.u(0), &qp.r, true);
        let st = qp.s.transpose();
        for k in 1..n {
            push_sym(&mut pt, lay.x(k), lay.x(k), &qp.q, true);
            push_sym(&mut pt, lay.x(k), lay.u(k), &st, false);
            push_sym(&mut pt, lay.u(k), lay.u(k), &qp.r, true);
        }
        push_sym(&mut pt, lay.x(n), lay.x(n), &qp.q_terminal, true);
        let p = csc_from_triplets(nvar, nvar, &pt).0;

        // A as tagged triplets (tag = side row id + 1, 0 for dynamics and v ≥ 0 rows).
        let mut at: Vec<(usize, usize, f64, usize)> = Vec::new();
        for k in 0..n {
            let row0 = k * nx;
            for i in 0..nx {
                at.push((row0 + i, lay.x(k + 1) + i, 1.0, 0));
                if k > 0 {
                    for j in 0..nx {
                        if qp.a[(i, j)] != 0.0 {
                            at.push((row0 + i, lay.x(k) + j, -qp.a[(i, j)], 0));
                        }
                    }
                }
                let b = qp.b_at(k);
                for j in 0..nu {
                    if b[(i, j)] != 0.0 {
                        at.push((row0 + i, lay.u(k) + j, -b[(i, j)], 0));
                    }
                }
            }
        }
        for r in 0..nrows {
            let (k, dmat, i, terminal) = if r < lay.ncon_rows() {
                (r / ng, &qp.d, r % ng, false)
            } else {
                (n, &qp.d_terminal, r - n * ng, true)
            };
            for side in 0..2 {
                let sign = if side == 0 { -1.0 } else { 1.0 };
                let row = lay.side_row(r, side);
                let tag = 2 * r + side + 1;
                if k >= 1 {
                    for j in 0..nx {
                        if dmat[(i, j)] != 0.0 {
                            at.push((row, lay.x(k) + j, sign * dmat[(i, j)], tag));
                        }
                    }
                }
                if !terminal {
                    for j in 0..nu {
                        if qp.e[(i, j)] != 0.0 {
                            at.push((row, lay.u(k) + j, sign * qp.e[(i, j)], tag));
                        }
                    }
                }
                if v_col[r] != usize::MAX {
                    at.push((row, v_col[r], -1.0, tag));
                }
            }
        }
        for r in 0..nrows {
            if v_col[r] != usize::MAX {
                let vi = v_col[r] - nstage;
                at.push((m_eq + 2 * nrows + vi, v_col[r], -1.0, 0));
            }
        }
        let trip: Vec<(usize, usize, f64)> = at.iter().map(|&(r, c, v, _)| (r, c, v)).collect();
        let (a, order) = csc_from_triplets(m_total, nvar, &trip);
        debug_assert!(a.check_format().is_ok());
        // Side row → nz indices.
        let nsides = 2 * nrows;
        let mut counts = vec![0usize; nsides + 1];
        for &(_, _, _, tag) in &at {
            if tag > 0 {
                counts[tag] += 1;
            }
        }
        let mut side_ptr = vec![0usize; nsides + 1];
        for s in 0..nsides {
            side_ptr[s + 1] = side_ptr[s] + counts[s + 1];
        }
        let mut fill = side_ptr.clone();
        let mut side_nz = vec![0usize; side_ptr[nsides]];
        for (nz, &t) in order.iter().enumerate() {
            let tag = at[t].3;
            if tag > 0 {
                side_nz[fill[tag - 1]] = nz;
                fill[tag - 1] += 1;
            }
        }
        let a_nominal = a.nzval.clone();

        let mut cones = vec![SupportedConeT::ZeroConeT(m_eq)];
        if 2 * nrows + nv > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(2 * nrows + nv));
        }

        // Setup data: A with every side present (so that the equilibration sees every row),
        // q and b from `qp` where usable. The first solve applies the actual pattern of
        // infinite sides with `update_A`.
        let mut this_q = vec![0.0; nvar];
        let mut this_b = vec![0.0; m_total];
        let mut pattern = vec![true; nsides];
        if common::per_tick_data_ok(qp, &dims) {
            fill_vectors(qp, lay, &mut this_q, &mut this_b, &mut pattern);
        }
        pattern.fill(true);
        let a_values = a_nominal.clone();
        for r in 0..nrows {
            if v_col[r] != usize::MAX {
                this_q[v_col[r]] = rho(r);
            }
        }
        let a_setup = a;
        let solver = DefaultSolver::new(&p, &this_q, &a_setup, &this_b, &cones, settings.to_clarabel()?)
            .map_err(|e| OcpSetupError::Clarabel(e.to_string()))?;
        Ok(Self {
            dims,
            settings,
            solver,
            nvar,
            side_ptr,
            side_nz,
            a_nominal,
            a_values,
            pattern,
            q: this_q,
            b: this_b,
            scratch: vec![0.0; nx],
            states: DMatrix::zeros(nx, n + 1),
            inputs: DMatrix::zeros(nu, n),
            info: SolveInfo::default(),
            last_status: SolverStatus::Unsolved,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &ClarabelSettings {
        &self.settings
    }

    /// Clarabel's own status of the last solve.
    pub fn clarabel_status(&self) -> SolverStatus {
        self.last_status
    }

    /// Report of the last solve.
    pub fn info(&self) -> SolveInfo {
        self.info
    }

    /// Number of Clarabel decision variables (stage variables plus one per soft row).
    pub fn num_variables(&self) -> usize {
        self.nvar
    }
}

/// Builds a CSC matrix from (row, col, value) triplets without duplicates; also returns,
/// for each nz position, the index of the triplet stored there.
pub(crate) fn csc_from_triplets(m: usize, n: usize, t: &[(usize, usize, f64)]) -> (CscMatrix<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..t.len()).collect();
    order.sort_by_key(|&i| (t[i].1, t[i].0));
    let mut colptr = vec![0usize; n + 1];
    for &(_, c, _) in t {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let rowval = order.iter().map(|&i| t[i].0).collect();
    let nzval = order.iter().map(|&i| t[i].2).collect();
    (CscMatrix::new(m, n, colptr, rowval, nzval), order)
}

/// q and b of the current tick, and which sides are finite; returns whether that pattern
/// differs from the one `pattern` held.
fn fill_vectors(qp: &OcpQp, lay: Layout, q: &mut [f64], b: &mut [f64], pattern: &mut [bool]) -> bool {
    let Layout { nx, nu, n, ng } = lay;
    let x0 = qp.x0.as_slice();
    // q: r_0 + S x0, then q_k, r_k, and q_N (v entries are constant).
    for k in 0..n {
        let ou = lay.u(k);
        for j in 0..nu {
            let mut v = qp.r_lin[(j, k)];
            if k == 0 {
                for l in 0..nx {
                    v += qp.s[(j, l)] * x0[l];
                }
            }
            q[ou + j] = v;
        }
        let ox = lay.x(k + 1);
        for j in 0..nx {
            q[ox + j] = qp.q_lin[(j, k + 1)];
        }
    }
    // Dynamics: b = A x0 for the first block, 0 after.
    b[..n * nx].fill(0.0);
    for i in 0..nx {
        let mut v = 0.0;
        for l in 0..nx {
            v += qp.a[(i, l)] * x0[l];
        }
        b[i] = v;
    }
    let nrows = n * ng + qp.dims.ng_terminal;
    let mut changed = false;
    for r in 0..nrows {
        let (lo, up) = if r < n * ng {
            (qp.lower[(r % ng, r / ng)], qp.upper[(r % ng, r / ng)])
        } else {
            (qp.lower_terminal[r - n * ng], qp.upper_terminal[r - n * ng])
        };
        // Stage 0: D x0 is a constant.
        let mut c = 0.0;
        if r < ng {
            for l in 0..nx {
                c += qp.d[(r, l)] * x0[l];
            }
        }
        let (rl, ru) = (lay.side_row(r, 0), lay.side_row(r, 1));
        changed |= pattern[2 * r] != lo.is_finite() || pattern[2 * r + 1] != up.is_finite();
        pattern[2 * r] = lo.is_finite();
        pattern[2 * r + 1] = up.is_finite();
        b[rl] = if lo.is_finite() { -lo + c } else { 1.0 };
        b[ru] = if up.is_finite() { up - c } else { 1.0 };
    }
    // v ≥ 0 rows have b = 0 (left as built).
    changed
}

fn apply_pattern(pattern: &[bool], side_ptr: &[usize], side_nz: &[usize], nominal: &[f64], values: &mut [f64]) {
    for (s, &on) in pattern.iter().enumerate() {
        for &nz in &side_nz[side_ptr[s]..side_ptr[s + 1]] {
            values[nz] = if on { nominal[nz] } else { 0.0 };
        }
    }
}

impl QpBackend for ClarabelSparse {
    fn name(&self) -> &'static str {
        "clarabel-sparse"
    }

    /// Updates q, b (and A when the set of infinite sides changed) and solves. Bad
    /// per-tick data returns `NumericalError` without calling Clarabel (NaN outputs).
    fn solve(&mut self, qp: &OcpQp) -> SolveInfo {
        let OcpDims { nx, nu, n, ng, .. } = self.dims;
        if !common::per_tick_data_ok(qp, &self.dims) {
            self.states.fill(f64::NAN);
            self.inputs.fill(f64::NAN);
            self.info = SolveInfo::unsolved(QpStatus::NumericalError);
            return self.info;
        }
        let lay = Layout { nx, nu, n, ng };
        let pattern_changed = fill_vectors(qp, lay, &mut self.q, &mut self.b, &mut self.pattern);
        let mut ok = true;
        if pattern_changed {
            apply_pattern(
                &self.pattern,
                &self.side_ptr,
                &self.side_nz,
                &self.a_nominal,
                &mut self.a_values,
            );
            ok &= self.solver.update_A(&self.a_values).is_ok();
        }
        ok &= self.solver.update_q(&self.q).is_ok();
        ok &= self.solver.update_b(&self.b).is_ok();
        if !ok {
            self.info = SolveInfo::unsolved(QpStatus::NumericalError);
            return self.info;
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        self.last_status = sol.status;
        let status = self.settings.status_of(sol.status);
        self.states.column_mut(0).copy_from(&qp.x0);
        for k in 0..n {
            for j in 0..nu {
                self.inputs[(j, k)] = sol.x[lay.u(k) + j];
            }
            for j in 0..nx {
                self.states[(j, k + 1)] = sol.x[lay.x(k + 1) + j];
            }
        }
        let objective = common::objective(qp, self.states.as_slice(), self.inputs.as_slice());
        let primal_residual =
            common::max_violation(qp, self.states.as_slice(), self.inputs.as_slice(), &mut self.scratch);
        self.info = SolveInfo {
            status,
            iterations: sol.iterations,
            objective,
            primal_residual,
        };
        self.info
    }

    fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    fn states(&self) -> &DMatrix<f64> {
        &self.states
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csc_builder_sorts_and_tracks_positions() {
        let t = [(2, 1, 5.0), (0, 0, 1.0), (1, 1, 4.0), (0, 2, -1.0)];
        let (m, order) = csc_from_triplets(3, 3, &t);
        assert!(m.check_format().is_ok());
        assert_eq!(m.colptr, vec![0, 1, 3, 4]);
        assert_eq!(m.rowval, vec![0, 1, 2, 0]);
        assert_eq!(m.nzval, vec![1.0, 4.0, 5.0, -1.0]);
        assert_eq!(order, vec![1, 2, 0, 3]);
    }

    #[test]
    fn layout_interleaves_inputs_and_states() {
        let lay = Layout {
            nx: 4,
            nu: 1,
            n: 3,
            ng: 2,
        };
        assert_eq!(
            (lay.u(0), lay.x(1), lay.u(1), lay.x(2), lay.u(2), lay.x(3)),
            (0, 1, 5, 6, 10, 11)
        );
        // Dynamics rows first, then two Nonneg rows per constraint row.
        assert_eq!(
            (lay.side_row(0, 0), lay.side_row(0, 1), lay.side_row(1, 0)),
            (12, 13, 14)
        );
    }

    #[test]
    fn default_settings_are_valid() {
        assert!(ClarabelSettings::default().validate().is_ok());
        assert!(ClarabelSettings::default().to_clarabel().is_ok());
    }
}
