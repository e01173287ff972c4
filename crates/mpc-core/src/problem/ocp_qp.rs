//! The stage-wise (sparse) form of the MPC QP, DESIGN §3 "posed sparse".
//!
//! Decision variables u_0..u_{N−1} and x_1..x_N (x_0 is given):
//!
//!   min  Σ_{k=0}^{N−1} [ ½ x_kᵀ Q x_k + u_kᵀ S x_k + ½ u_kᵀ R u_k + q_kᵀ x_k + r_kᵀ u_k ]
//!        + ½ x_Nᵀ Q_N x_N + q_Nᵀ x_N
//!   s.t. x_{k+1} = A x_k + B_k u_k                     k = 0..N−1
//!        lower_k ≤ D x_k + E u_k ≤ upper_k             k = 0..N−1   (ng rows)
//!        lower_N ≤ D_N x_N ≤ upper_N                              (ng_terminal rows)
//!
//! A bound of ±∞ means that side is absent. A row with soft weight ρ > 0 is soft:
//! its violation v ≥ 0 costs ρ v (exact L1 penalty), so for ρ larger than the row's
//! optimal multiplier the soft problem has the hard problem's solution whenever that
//! exists, and always has a solution. The state terms at stage 0 are constants (x_0
//! is fixed) and only their coupling S x_0 to u_0 matters.
//!
//! Matrices are time-invariant but for one exception, B_0: the first stage may have an
//! input matrix of its own (`b_initial`; B_k = B for k ≥ 1). That is what lets a few
//! decision variables that stay constant over the horizon (the adapted footsteps of
//! DESIGN §14) be states with identity dynamics set by inputs that act at stage 0 only,
//! keeping the stage-wise structure. Vectors (x0, linear costs, bounds) change per tick.

use nalgebra::{DMatrix, DVector};

/// (rows, columns) of a matrix.
type Shape = (usize, usize);

/// Sizes of an [`OcpQp`] (HPIPM's `dim` struct).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct OcpDims {
    /// States per stage.
    pub nx: usize,
    /// Inputs per stage.
    pub nu: usize,
    /// Number of stages N (inputs u_0..u_{N−1}).
    pub n: usize,
    /// Constraint rows per stage k = 0..N−1.
    pub ng: usize,
    /// Constraint rows on the terminal state x_N.
    pub ng_terminal: usize,
}

/// A linear-time-invariant optimal-control QP with stage-wise constraints.
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQp {
    pub dims: OcpDims,
    /// nx × nx.
    pub a: DMatrix<f64>,
    /// nx × nu: B_k for every stage, or for k ≥ 1 when `b_initial` is set.
    pub b: DMatrix<f64>,
    /// nx × nu: B_0, the first stage's input matrix; `None` is `b`. Only the
    /// stage-wise backends (Riccati, Clarabel sparse) take one.
    pub b_initial: Option<DMatrix<f64>>,
    /// Stage state Hessian, nx × nx, symmetric PSD.
    pub q: DMatrix<f64>,
    /// Stage cross term, nu × nx.
    pub s: DMatrix<f64>,
    /// Stage input Hessian, nu × nu, symmetric PD.
    pub r: DMatrix<f64>,
    /// Terminal state Hessian, nx × nx.
    pub q_terminal: DMatrix<f64>,
    /// Linear state costs, nx × (N + 1); column k is q_k (column 0 unused: x_0 is fixed).
    pub q_lin: DMatrix<f64>,
    /// Linear input costs, nu × N; column k is r_k.
    pub r_lin: DMatrix<f64>,
    /// Stage constraint rows on the state, ng × nx.
    pub d: DMatrix<f64>,
    /// Stage constraint rows on the input, ng × nu.
    pub e: DMatrix<f64>,
    /// Stage lower bounds, ng × N (−∞ = none).
    pub lower: DMatrix<f64>,
    /// Stage upper bounds, ng × N (+∞ = none).
    pub upper: DMatrix<f64>,
    /// L1 weight per stage row, length ng (0 = hard).
    pub soft_weight: DVector<f64>,
    /// Terminal constraint rows, ng_terminal × nx.
    pub d_terminal: DMatrix<f64>,
    pub lower_terminal: DVector<f64>,
    pub upper_terminal: DVector<f64>,
    /// L1 weight per terminal row (0 = hard).
    pub soft_weight_terminal: DVector<f64>,
    /// Initial state x_0.
    pub x0: DVector<f64>,
}

impl OcpQp {
    /// A zero problem of the given sizes: zero matrices and costs, R = I, no bounds.
    pub fn zeros(dims: OcpDims) -> Self {
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal,
        } = dims;
        Self {
            dims,
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            b_initial: None,
            q: DMatrix::zeros(nx, nx),
            s: DMatrix::zeros(nu, nx),
            r: DMatrix::identity(nu, nu),
            q_terminal: DMatrix::zeros(nx, nx),
            q_lin: DMatrix::zeros(nx, n + 1),
            r_lin: DMatrix::zeros(nu, n),
            d: DMatrix::zeros(ng, nx),
            e: DMatrix::zeros(ng, nu),
            lower: DMatrix::from_element(ng, n, f64::NEG_INFINITY),
            upper: DMatrix::from_element(ng, n, f64::INFINITY),
            soft_weight: DVector::zeros(ng),
            d_terminal: DMatrix::zeros(ng_terminal, nx),
            lower_terminal: DVector::from_element(ng_terminal, f64::NEG_INFINITY),
            upper_terminal: DVector::from_element(ng_terminal, f64::INFINITY),
            soft_weight_terminal: DVector::zeros(ng_terminal),
            x0: DVector::zeros(nx),
        }
    }

    /// Checks that every matrix has the size `dims` says. Backends call it at setup.
    pub fn check_dims(&self) -> Result<(), String> {
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal,
        } = self.dims;
        let shapes: [(&str, Shape, Shape); 15] = [
            ("a", self.a.shape(), (nx, nx)),
            ("b", self.b.shape(), (nx, nu)),
            ("q", self.q.shape(), (nx, nx)),
            ("s", self.s.shape(), (nu, nx)),
            ("r", self.r.shape(), (nu, nu)),
            ("q_terminal", self.q_terminal.shape(), (nx, nx)),
            ("q_lin", self.q_lin.shape(), (nx, n + 1)),
            ("r_lin", self.r_lin.shape(), (nu, n)),
            ("d", self.d.shape(), (ng, nx)),
            ("e", self.e.shape(), (ng, nu)),
            ("lower", self.lower.shape(), (ng, n)),
            ("upper", self.upper.shape(), (ng, n)),
            ("soft_weight", self.soft_weight.shape(), (ng, 1)),
            ("d_terminal", self.d_terminal.shape(), (ng_terminal, nx)),
            ("x0", self.x0.shape(), (nx, 1)),
        ];
        for (name, got, want) in shapes {
            if got != want {
                return Err(format!("{name} is {got:?}, expected {want:?}"));
            }
        }
        if let Some(b0) = &self.b_initial {
            if b0.shape() != (nx, nu) {
                return Err(format!("b_initial is {:?}, expected {:?}", b0.shape(), (nx, nu)));
            }
        }
        for (name, len) in [
            ("lower_terminal", self.lower_terminal.len()),
            ("upper_terminal", self.upper_terminal.len()),
            ("soft_weight_terminal", self.soft_weight_terminal.len()),
        ] {
            if len != ng_terminal {
                return Err(format!("{name} has length {len}, expected {ng_terminal}"));
            }
        }
        Ok(())
    }

    /// B_k, the input matrix of stage k.
    pub fn b_at(&self, k: usize) -> &DMatrix<f64> {
        match &self.b_initial {
            Some(b0) if k == 0 => b0,
            _ => &self.b,
        }
    }

    /// Objective of a candidate (states nx × (N+1), inputs nu × N), constants of
    /// stage 0 included; soft-row penalties included.
    pub fn objective(&self, states: &DMatrix<f64>, inputs: &DMatrix<f64>) -> f64 {
        let n = self.dims.n;
        let mut j = 0.0;
        for k in 0..n {
            let x = states.column(k);
            let u = inputs.column(k);
            j += 0.5 * x.dot(&(&self.q * x)) + u.dot(&(&self.s * x)) + 0.5 * u.dot(&(&self.r * u));
            j += self.q_lin.column(k).dot(&x) + self.r_lin.column(k).dot(&u);
            let g = &self.d * x + &self.e * u;
            for i in 0..self.dims.ng {
                let v = (self.lower[(i, k)] - g[i]).max(g[i] - self.upper[(i, k)]).max(0.0);
                j += self.soft_weight[i] * v;
            }
        }
        let x = states.column(n);
        j += 0.5 * x.dot(&(&self.q_terminal * x)) + self.q_lin.column(n).dot(&x);
        let g = &self.d_terminal * x;
        for i in 0..self.dims.ng_terminal {
            let v = (self.lower_terminal[i] - g[i])
                .max(g[i] - self.upper_terminal[i])
                .max(0.0);
            j += self.soft_weight_terminal[i] * v;
        }
        j
    }

    /// Largest violation of dynamics and hard constraints by a candidate (∞-norm).
    pub fn max_violation(&self, states: &DMatrix<f64>, inputs: &DMatrix<f64>) -> f64 {
        let n = self.dims.n;
        let mut worst = (states.column(0) - &self.x0).amax();
        for k in 0..n {
            let x = states.column(k);
            let u = inputs.column(k);
            let next = &self.a * x + self.b_at(k) * u;
            worst = worst.max((next - states.column(k + 1)).amax());
            let g = &self.d * x + &self.e * u;
            for i in 0..self.dims.ng {
                if self.soft_weight[i] == 0.0 {
                    worst = worst.max(self.lower[(i, k)] - g[i]).max(g[i] - self.upper[(i, k)]);
                }
            }
        }
        let g = &self.d_terminal * states.column(n);
        for i in 0..self.dims.ng_terminal {
            if self.soft_weight_terminal[i] == 0.0 {
                worst = worst
                    .max(self.lower_terminal[i] - g[i])
                    .max(g[i] - self.upper_terminal[i]);
            }
        }
        worst
    }
}
