//! The MPC QP of a formulation with a COP state or output (C, D', D, E) with the next
//! two footsteps as decision variables (DESIGN §14), in the stage-wise form every
//! Riccati step keeps. Formulation D is the one §14 asks for; C and E are built the
//! same way so the benchmark can compare them.
//!
//! Stage state x̃ = [x_f, δ₁, δ₂]: the formulation's state x_f (D: [x, ẋ, ẍ, p]) and the
//! offsets of the next two footsteps from their nominal positions along this axis.
//! Input ũ = [u, w₁, w₂] (D: u = x⃛). The offsets have identity dynamics, and the w
//! act at stage 0 only (B_0 of [`OcpQp::b_initial`]): δ_j = w_{j,0} over the whole
//! horizon. So the footsteps are decision variables of the one QP while A, B (k ≥ 1),
//! Q, R, D and E stay time-invariant and the Riccati recursion runs per stage as for
//! fixed footsteps (an augmented state, nx = n_f + 2, nu = 3; D: 6 and 3). For k ≥ 1
//! the w act on nothing and cost ½ W w², so they are zero; at stage 0 that same term
//! is the cost toward the nominal footsteps, ½ W δ_j².
//!
//! Rows per stage (on x̃_k, ũ_k), with COP(x_f) the formulation's COP (D: p; E:
//! x − (z_c/g) ẍ):
//! - [`FIXED_ZMP_ROW`]: COP(x_f), the support sides of the feet on the ground;
//! - [`RATE_ROW`]: the COP rate, ẋ − (z_c/g) u for D and E, u for C and D';
//! - [`STEP_ZMP_ROWS`]: COP(x_f) − δ_j, the support sides of step j, which move with it
//!   (those of the feet after the second step too: a landed step moves every later
//!   foot by its offset, [`crate::FootstepPlan::commit_step`]);
//! - [`REACH_ROWS`]: δ₁ and δ₂ − δ₁, each step's reachability box relative to the foot
//!   before it (at stage 1 only: the offsets are constant);
//!
//! and on x̃_N the three ZMP rows. Each side of the support interval at a stage has an
//! owner, the foot that makes it ([`SupportOwner`]): in single support both sides are
//! the stance foot's; in double support the lower side is the foot further back along
//! the axis and the upper side the other. A side goes on its owner's row, the other
//! rows of the stage have it at ±∞. The ZMP rows are soft (exact L1 penalty) or hard,
//! the rate and reach rows hard.
//!
//! The tracking cost is D's on the nominal reference: the reference does not follow the
//! adapted footsteps (that would make the cost's p–δ coupling change from stage to
//! stage). The adaptation is therefore driven by the support constraints: a footstep
//! moves when, and as far as, the COP the balance needs leaves its nominal polygon,
//! against W. With no push and no binding support side, δ = 0 exactly.

use nalgebra::RowDVector;

use crate::error::ModelError;
use crate::problem::discretize::LipmModel;
use crate::problem::model::{Formulation, Output};
use crate::problem::mpc_qp::{write_rate_row, ConstraintSet, RATE_ROW as MPC_RATE_ROW};
use crate::problem::params::Params;
use crate::problem::{OcpDims, OcpQp};

/// Footsteps adapted per axis.
pub const ADAPTED_STEPS: usize = 2;
/// Row of the ZMP sides of the feet that stay where they are.
pub const FIXED_ZMP_ROW: usize = 0;
/// Row of the COP-rate limit (the fixed-footstep QP's row).
pub const RATE_ROW: usize = MPC_RATE_ROW;
/// Rows of the ZMP sides of the next and the second footstep.
pub const STEP_ZMP_ROWS: [usize; ADAPTED_STEPS] = [2, 3];
/// Rows of the reachability boxes of the next and the second footstep.
pub const REACH_ROWS: [usize; ADAPTED_STEPS] = [4, 5];

/// Which foot makes one side of the support interval at one stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SupportOwner {
    /// A foot on the ground, which does not move in this QP.
    #[default]
    Fixed,
    /// Adapted step j (0: the next footstep, 1: the one after and every later foot,
    /// which move with it).
    Step(usize),
}

impl SupportOwner {
    fn row(self) -> usize {
        match self {
            SupportOwner::Fixed => FIXED_ZMP_ROW,
            SupportOwner::Step(j) => STEP_ZMP_ROWS[j],
        }
    }
}

/// One tick's data of a [`SteppingStructure`]: the nominal plan over stages 1..N (each
/// slice of length N) and the adapted steps' boxes.
#[derive(Debug, Clone, Copy)]
pub struct SteppingPreview<'a> {
    /// Reference of the tracked output (COP or CP) of the nominal plan, m.
    pub reference: &'a [f64],
    /// Support bounds of the nominal footsteps, m.
    pub pmin: &'a [f64],
    pub pmax: &'a [f64],
    /// The owner of each stage's lower and upper side.
    pub lower_owner: &'a [SupportOwner],
    pub upper_owner: &'a [SupportOwner],
    /// Bounds on δ₁ and on δ₂ − δ₁ (the change of step j's offset from the foot
    /// before it), m; `None`: the step is not in the horizon, its offset stays 0.
    pub reach: [Option<(f64, f64)>; ADAPTED_STEPS],
    /// The offsets the change cost ½ W_c (δ − anchor)² pulls toward (the last
    /// tick's; [`SteppingStructure::with_change_weight`]), m.
    pub anchor: [f64; ADAPTED_STEPS],
}

/// The constant structure of one axis' footstep-adapting QP (module docs).
#[derive(Debug, Clone)]
pub struct SteppingStructure {
    pub formulation: Formulation,
    pub objective: Output,
    pub params: Params,
    pub pd_max: f64,
    pub constraints: ConstraintSet,
    /// W, the cost of a footstep offset: ½ W δ² (scaled as the tracking cost, 1/m²).
    pub step_weight: f64,
    /// W_c, the cost of moving a footstep from where the last tick put it
    /// ([`SteppingStructure::with_change_weight`]; 0: none).
    pub change_weight: f64,
    pub model: LipmModel,
    /// COP of a stage state (of its formulation part: the offsets enter the step rows).
    pub cop_row: RowDVector<f64>,
    /// Tracked output of a stage state.
    pub track_row: RowDVector<f64>,
    /// Index of δ_j in the stage state.
    pub offset_states: [usize; ADAPTED_STEPS],
    /// The QP with zero vectors; `fill` writes the per-tick ones.
    pub template: OcpQp,
}

impl SteppingStructure {
    /// Input size: the formulation's input and one per adapted step.
    pub const NU: usize = 1 + ADAPTED_STEPS;

    /// `formulation`'s model (C, D', D or E: A and B have no COP state to move with a
    /// footstep, [`ModelError::OutputUnavailable`]) with `objective` (COP or CP), the
    /// rate limit `pd_max`, ZMP rows as `constraints` says (the reach and rate rows are
    /// always hard) and the footstep weight `step_weight` (> 0).
    pub fn new(
        formulation: Formulation,
        objective: Output,
        params: &Params,
        pd_max: f64,
        constraints: ConstraintSet,
        step_weight: f64,
    ) -> Result<Self, ModelError> {
        let model = LipmModel::new(formulation, params)?;
        let base = model.state_dim();
        let cop_base = model.output_row(Output::Cop)?;
        let offset_states = [base, base + 1];
        let (nx, nu, n) = (base + ADAPTED_STEPS, Self::NU, params.n);
        let dims = OcpDims {
            nx,
            nu,
            n,
            ng: 6,
            ng_terminal: 3,
        };
        let mut qp = OcpQp::zeros(dims);
        qp.a.view_mut((0, 0), (base, base)).copy_from(&model.ad);
        for j in offset_states {
            qp.a[(j, j)] = 1.0;
        }
        qp.b.view_mut((0, 0), (base, 1)).copy_from(&model.bd);
        let mut b0 = qp.b.clone();
        for (j, &state) in offset_states.iter().enumerate() {
            b0[(state, 1 + j)] = 1.0;
        }
        qp.b_initial = Some(b0);
        let mut cop_row = RowDVector::zeros(nx);
        cop_row.columns_mut(0, base).copy_from(&cop_base);
        let mut track_row = RowDVector::zeros(nx);
        track_row.columns_mut(0, base).copy_from(&model.output_row(objective)?);
        let ctc = track_row.transpose() * &track_row;
        qp.q.copy_from(&ctc);
        qp.q_terminal.copy_from(&ctc);
        qp.r[(0, 0)] = params.input_weight_ratio();
        for j in 0..ADAPTED_STEPS {
            qp.r[(1 + j, 1 + j)] = step_weight;
        }
        qp.d.row_mut(FIXED_ZMP_ROW).copy_from(&cop_row);
        qp.d_terminal.row_mut(0).copy_from(&cop_row);
        for (j, (&row, &state)) in STEP_ZMP_ROWS.iter().zip(&offset_states).enumerate() {
            qp.d.row_mut(row).copy_from(&cop_row);
            qp.d[(row, state)] = -1.0;
            qp.d_terminal.row_mut(1 + j).copy_from(&cop_row);
            qp.d_terminal[(1 + j, state)] = -1.0;
        }
        qp.d[(REACH_ROWS[0], offset_states[0])] = 1.0;
        qp.d[(REACH_ROWS[1], offset_states[1])] = 1.0;
        qp.d[(REACH_ROWS[1], offset_states[0])] = -1.0;
        // A and B were refused by their missing COP row.
        write_rate_row(&mut qp, formulation, params, pd_max);
        if let ConstraintSet::SoftZmp { weight } = constraints {
            for row in [FIXED_ZMP_ROW, STEP_ZMP_ROWS[0], STEP_ZMP_ROWS[1]] {
                qp.soft_weight[row] = weight;
            }
            qp.soft_weight_terminal.fill(weight);
        }
        Ok(Self {
            formulation,
            objective,
            params: *params,
            pd_max,
            constraints,
            step_weight,
            change_weight: 0.0,
            model,
            cop_row,
            track_row,
            offset_states,
            template: qp,
        })
    }

    /// Adds the change cost ½ W_c (δ_j − anchor_j)² per adapted footstep, the anchor
    /// given per tick ([`SteppingPreview::anchor`]): a footstep the last tick moved
    /// moves again only for a gain worth W_c, so that an answer flipping from tick
    /// to tick on a noisy measurement stays where it was. `weight` ≥ 0.
    pub fn with_change_weight(mut self, weight: f64) -> Self {
        for j in 0..ADAPTED_STEPS {
            self.template.r[(1 + j, 1 + j)] += weight;
        }
        self.change_weight = weight;
        self
    }

    pub fn dims(&self) -> OcpDims {
        self.template.dims
    }

    /// States of the formulation, without the offsets.
    pub fn model_states(&self) -> usize {
        self.offset_states[0]
    }

    /// Writes the per-tick vectors: the formulation's measured state `x0`
    /// ([`SteppingStructure::model_states`] values; the offsets start at 0) and the
    /// preview. Allocation-free; the caller checks the lengths.
    pub fn fill(&self, qp: &mut OcpQp, x0: &[f64], preview: &SteppingPreview<'_>) {
        let n = self.params.n;
        let base = self.model_states();
        qp.x0.fill(0.0);
        qp.x0.rows_mut(0, base).copy_from_slice(&x0[..base]);
        // q_i = −cᵀ zref_i.
        let row = &self.track_row;
        qp.q_lin.column_mut(0).fill(0.0);
        for i in 1..=n {
            let z = preview.reference[i - 1];
            for (j, c) in row.iter().enumerate() {
                qp.q_lin[(j, i)] = -c * z;
            }
        }
        let zmp = self.constraints.has_zmp();
        let rows = [FIXED_ZMP_ROW, STEP_ZMP_ROWS[0], STEP_ZMP_ROWS[1]];
        for (terminal_row, &row) in rows.iter().enumerate() {
            for k in 0..n {
                qp.lower[(row, k)] = f64::NEG_INFINITY;
                qp.upper[(row, k)] = f64::INFINITY;
            }
            qp.lower_terminal[terminal_row] = f64::NEG_INFINITY;
            qp.upper_terminal[terminal_row] = f64::INFINITY;
        }
        if zmp {
            // Stage i's bounds: stage rows for i < N, terminal rows at N.
            for i in 1..=n {
                let (lo, up) = (preview.pmin[i - 1], preview.pmax[i - 1]);
                let (lo_row, up_row) = (preview.lower_owner[i - 1].row(), preview.upper_owner[i - 1].row());
                if i < n {
                    qp.lower[(lo_row, i)] = lo;
                    qp.upper[(up_row, i)] = up;
                } else {
                    let terminal = |row: usize| rows.iter().position(|&r| r == row).unwrap_or(0);
                    qp.lower_terminal[terminal(lo_row)] = lo;
                    qp.upper_terminal[terminal(up_row)] = up;
                }
            }
        }
        // ½ W_c (w_j − a_j)² at stage 0, where w_j sets δ_j: W_c on the diagonal
        // (with_change_weight), −W_c a_j here.
        for j in 0..ADAPTED_STEPS {
            qp.r_lin[(1 + j, 0)] = -self.change_weight * preview.anchor[j];
        }
        for (j, &row) in REACH_ROWS.iter().enumerate() {
            for k in 0..n {
                qp.lower[(row, k)] = f64::NEG_INFINITY;
                qp.upper[(row, k)] = f64::INFINITY;
            }
            // A step outside the horizon has no rows: only W sees its offset, which
            // is then 0.
            if let Some((lo, up)) = preview.reach[j] {
                if n > 1 {
                    qp.lower[(row, 1)] = lo;
                    qp.upper[(row, 1)] = up;
                }
            }
        }
    }

    /// COP rate of a stage (formulation state, input) as the rate row defines it.
    pub fn cop_rate(&self, x: &[f64], u: f64) -> f64 {
        let qp = &self.template;
        let mut g = qp.e[(RATE_ROW, 0)] * u;
        for (j, xj) in x.iter().take(self.model_states()).enumerate() {
            g += qp.d[(RATE_ROW, j)] * xj;
        }
        g
    }
}
