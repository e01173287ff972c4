//! From a formulation to the stage-wise MPC QP of DESIGN §3 (the `OcpQp` every
//! backend solves), and the per-tick refill of its vectors.
//!
//! Stage state: the formulation's state, except for A and B whose input is the COP
//! itself; their COP-rate constraint (u_i − u_{i−1}) / T couples consecutive inputs,
//! so their stage state is augmented with the previous input, x̃ = [x, xd, u_prev].
//!
//! Rows per stage k = 0..N−1 (on x_k, u_k) and on x_N:
//! - row 0, ZMP: pmin(t_{k}) ≤ COP(x_k) ≤ pmax(t_{k}) for k = 1..N (absent at k = 0,
//!   where the state is measured, not decided);
//! - row 1, COP rate: |pd_k| ≤ pd_max with pd_k = u_k (C, D'), xd_k − (zc/g) u_k (D, E),
//!   (u_k − u_{k−1}) / T (A, B).
//!
//! Cost: Σ_{i=1..N} ½ (c x_i − zref_i)² + ½ (R/Q) Σ u_i², the condensed objective
//! ½ Uᵀ H U + fᵀ U of DESIGN §3 plus a constant.

use nalgebra::{DVector, RowDVector};

use crate::error::ModelError;
use crate::problem::discretize::LipmModel;
use crate::problem::model::{Formulation, Output};
use crate::problem::params::Params;
use crate::problem::{OcpDims, OcpQp};

/// Row index of the ZMP constraint.
pub const ZMP_ROW: usize = 0;
/// Row index of the COP-rate constraint.
pub const RATE_ROW: usize = 1;

/// Which constraints the MPC QP carries (DESIGN §3 and §5).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintSet {
    /// Hard ZMP and COP-rate constraints (the paper's protocol).
    #[default]
    ZmpAndRate,
    /// COP-rate constraints only (DESIGN §5's "E clip": the caller clips the COP).
    RateOnly,
    /// ZMP constraints under an exact L1 penalty of this weight, hard rate limits:
    /// the QP always has a solution.
    SoftZmp { weight: f64 },
}

impl ConstraintSet {
    /// Default L1 weight of soft ZMP rows. The exact-penalty theorem needs it above the
    /// largest ZMP multiplier; in the scaled cost (Q = 1, metres) multipliers of hard
    /// ticks stay below ~10, so 1e4 leaves a wide margin without harming conditioning.
    pub const DEFAULT_SOFT_WEIGHT: f64 = 1e4;

    pub fn soft() -> Self {
        ConstraintSet::SoftZmp {
            weight: Self::DEFAULT_SOFT_WEIGHT,
        }
    }

    pub fn has_hard_zmp(self) -> bool {
        self == ConstraintSet::ZmpAndRate
    }

    pub fn has_zmp(self) -> bool {
        !matches!(self, ConstraintSet::RateOnly)
    }
}

/// Row [`RATE_ROW`] of `qp`, the COP rate of DESIGN §3 within ±pd_max at every stage:
/// u for C and D', ẋ − (z_c/g) u for D and E, (u − u_prev) / T for A and B (u_prev the
/// last entry of their augmented stage state).
pub(crate) fn write_rate_row(qp: &mut OcpQp, formulation: Formulation, params: &Params, pd_max: f64) {
    let nx = qp.dims.nx;
    match formulation {
        Formulation::C | Formulation::DPrime => qp.e[(RATE_ROW, 0)] = 1.0,
        Formulation::D | Formulation::E => {
            qp.d[(RATE_ROW, 1)] = 1.0;
            qp.e[(RATE_ROW, 0)] = -params.zc_over_g();
        }
        Formulation::A | Formulation::B => {
            qp.d[(RATE_ROW, nx - 1)] = -1.0 / params.dt;
            qp.e[(RATE_ROW, 0)] = 1.0 / params.dt;
        }
    }
    for col in 0..qp.dims.n {
        qp.lower[(RATE_ROW, col)] = -pd_max;
        qp.upper[(RATE_ROW, col)] = pd_max;
    }
}

/// The constant structure of one axis' MPC QP: matrices of the `OcpQp` and the rows
/// that map a stage state to the COP, the COM and the tracked output.
#[derive(Debug, Clone)]
pub struct MpcStructure {
    pub formulation: Formulation,
    pub objective: Output,
    pub params: Params,
    pub pd_max: f64,
    pub constraints: ConstraintSet,
    /// The model the prediction uses.
    pub model: LipmModel,
    /// COP of a stage state (c_cop x̃).
    pub cop_row: RowDVector<f64>,
    /// Tracked output of a stage state.
    pub track_row: RowDVector<f64>,
    /// The QP with zero vectors; `fill` writes the per-tick ones.
    pub template: OcpQp,
}

impl MpcStructure {
    pub fn new(
        formulation: Formulation,
        objective: Output,
        params: &Params,
        pd_max: f64,
        constraints: ConstraintSet,
    ) -> Result<Self, ModelError> {
        let model = LipmModel::new(formulation, params)?;
        let nx_model = model.state_dim();
        let augmented = matches!(formulation, Formulation::A | Formulation::B);
        let nx = nx_model + usize::from(augmented);
        let n = params.n;
        let dims = OcpDims {
            nx,
            nu: 1,
            n,
            ng: 2,
            ng_terminal: 1,
        };
        let mut qp = OcpQp::zeros(dims);
        qp.a.view_mut((0, 0), (nx_model, nx_model)).copy_from(&model.ad);
        qp.b.view_mut((0, 0), (nx_model, 1)).copy_from(&model.bd);
        let mut cop_row = RowDVector::zeros(nx);
        let mut track_row = RowDVector::zeros(nx);
        if augmented {
            // x̃⁺ = [Ad x + Bd u; u]; the COP of x̃_i is u_{i−1}.
            qp.b[(nx - 1, 0)] = 1.0;
            cop_row[nx - 1] = 1.0;
        } else {
            cop_row.copy_from(&model.output_row(Output::Cop)?);
        }
        match (augmented, objective) {
            (true, Output::Cop) => track_row.copy_from(&cop_row),
            _ => track_row
                .columns_mut(0, nx_model)
                .copy_from(&model.output_row(objective)?),
        }
        // Cost (scaled by 1/Q as the condensed H of DESIGN §3).
        let ctc = track_row.transpose() * &track_row;
        qp.q.copy_from(&ctc);
        qp.q_terminal.copy_from(&ctc);
        qp.r[(0, 0)] = params.input_weight_ratio();
        // Row 0: ZMP on the state.
        qp.d.row_mut(ZMP_ROW).copy_from(&cop_row);
        qp.d_terminal.row_mut(0).copy_from(&cop_row);
        if let ConstraintSet::SoftZmp { weight } = constraints {
            qp.soft_weight[ZMP_ROW] = weight;
            qp.soft_weight_terminal[0] = weight;
        }
        write_rate_row(&mut qp, formulation, params, pd_max);
        // Finite placeholders mark which ZMP sides exist, so backends with a fixed
        // structure (Clarabel) know their rows at setup; `fill` writes the values.
        if constraints.has_zmp() {
            for col in 1..n {
                qp.lower[(ZMP_ROW, col)] = -1.0;
                qp.upper[(ZMP_ROW, col)] = 1.0;
            }
            qp.lower_terminal[0] = -1.0;
            qp.upper_terminal[0] = 1.0;
        }
        Ok(Self {
            formulation,
            objective,
            params: *params,
            pd_max,
            constraints,
            model,
            cop_row,
            track_row,
            template: qp,
        })
    }

    pub fn dims(&self) -> OcpDims {
        self.template.dims
    }

    /// Writes the per-tick vectors: initial stage state `x0`, tracking reference
    /// `zref` (i = 1..N) and SP bounds `pmin`, `pmax` (i = 1..N). Allocation-free;
    /// lengths are the caller's responsibility (checked by the controller).
    pub fn fill(&self, qp: &mut OcpQp, x0: &DVector<f64>, zref: &[f64], pmin: &[f64], pmax: &[f64]) {
        let n = self.params.n;
        qp.x0.copy_from(x0);
        // q_i = −cᵀ zref_i for i = 1..N (column 0 is unused: x0 is fixed).
        qp.q_lin.column_mut(0).fill(0.0);
        for i in 1..=n {
            let z = zref[i - 1];
            for (j, c) in self.track_row.iter().enumerate() {
                qp.q_lin[(j, i)] = -c * z;
            }
        }
        qp.lower[(ZMP_ROW, 0)] = f64::NEG_INFINITY;
        qp.upper[(ZMP_ROW, 0)] = f64::INFINITY;
        let zmp = self.constraints.has_zmp();
        for i in 1..n {
            qp.lower[(ZMP_ROW, i)] = if zmp { pmin[i - 1] } else { f64::NEG_INFINITY };
            qp.upper[(ZMP_ROW, i)] = if zmp { pmax[i - 1] } else { f64::INFINITY };
        }
        qp.lower_terminal[0] = if zmp { pmin[n - 1] } else { f64::NEG_INFINITY };
        qp.upper_terminal[0] = if zmp { pmax[n - 1] } else { f64::INFINITY };
    }

    /// COP rate of stage k given stage state and input, as the rate row defines it.
    pub fn cop_rate(&self, x: &[f64], u: f64) -> f64 {
        let qp = &self.template;
        let mut g = qp.e[(RATE_ROW, 0)] * u;
        for (j, xj) in x.iter().enumerate() {
            g += qp.d[(RATE_ROW, j)] * xj;
        }
        g
    }
}
