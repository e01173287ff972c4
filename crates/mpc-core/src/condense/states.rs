//! The state prediction of an [`OcpQp`]: every stage state as an affine function of x0
//! and the stacked inputs U, x_k = Φ_k x0 + Γ_k U. The condensed Hessian, gradient and
//! constraint rows ([`super::CondensedOcp`]) are built on it.

use nalgebra::DMatrix;

use crate::problem::{OcpDims, OcpQp};

/// Dense prediction of a stage-state trajectory: row i of `phi` and `gamma` give
/// x_i = Φ_i x0 + Γ_i U stacked (nx (N+1) rows).
#[derive(Debug, Clone)]
pub struct Condensing {
    /// nx (N+1) × nx.
    pub phi: DMatrix<f64>,
    /// nx (N+1) × nu N.
    pub gamma: DMatrix<f64>,
}

impl Condensing {
    pub fn new(qp: &OcpQp) -> Self {
        let OcpDims { nx, nu, n, .. } = qp.dims;
        let mut phi = DMatrix::zeros(nx * (n + 1), nx);
        let mut gamma = DMatrix::zeros(nx * (n + 1), nu * n);
        phi.view_mut((0, 0), (nx, nx)).fill_with_identity();
        for k in 0..n {
            let prev = phi.view((k * nx, 0), (nx, nx)).into_owned();
            phi.view_mut(((k + 1) * nx, 0), (nx, nx)).copy_from(&(&qp.a * prev));
            // Γ_{k+1} = A Γ_k + [0 .. B (col k) .. 0]
            let prev_g = gamma.view((k * nx, 0), (nx, nu * n)).into_owned();
            let mut next = &qp.a * prev_g;
            next.view_mut((0, k * nu), (nx, nu)).copy_from(&qp.b);
            gamma.view_mut(((k + 1) * nx, 0), (nx, nu * n)).copy_from(&next);
        }
        Self { phi, gamma }
    }
}
