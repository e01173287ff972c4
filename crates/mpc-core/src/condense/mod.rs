//! Condensing (DESIGN §3, HPIPM's `cond/`): the states eliminated through the dynamics,
//! x = Φ x0 + Γ U, leaving the inputs U as the only variables of
//!
//!   min ½ Uᵀ H U + fᵀ U   s.t.   G U ≤ b.
//!
//! As HPIPM splits `cond_lhs` from `cond_rhs`, the matrices are built once and the
//! vectors per tick without allocating:
//!
//! * [`Condensing`] (module `states`): Φ and Γ of an [`OcpQp`](crate::OcpQp), from the
//!   one block-Toeplitz prediction (`states::output_prediction`) that the output
//!   prediction matrices At, Bt of [`PredictionMatrices`](crate::PredictionMatrices)
//!   come from too;
//! * [`CondensedOcp`]: H, the state sensitivity f_x of the gradient, the constraint rows
//!   G and their state sensitivity g_x, on which the condensed backends (Clarabel's and
//!   the dual active set) build; f and b per tick;
//! * [`CondensedQp`]: the same H for one tracked output, H = Btᵀ Bt + (R/Q) I, formed
//!   from the output prediction Bt = C Γ: the form the numerical study of DESIGN §4
//!   (paper Table II) reads its condition numbers and the last row of Bt from. Table
//!   II's numbers are those of this product, so the study keeps it; a test checks that
//!   both forms give one H.

pub(crate) mod ocp;
pub(crate) mod states;
pub(crate) mod tracking;

pub use ocp::{CondensedOcp, ConstraintSide};
pub use states::Condensing;
pub use tracking::CondensedQp;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{ConstraintSet, Formulation, LipmModel, MpcStructure, Output, Params, PredictionMatrices};

    /// The stage-wise condensing of the MPC's QP and the output form of the study are
    /// one condensing: for the COP tracking of D (Q = cᵀc, R = R/Q, S = 0) both give the
    /// same H and the same state sensitivity of the gradient, Btᵀ At.
    #[test]
    fn stage_wise_and_output_condensing_give_one_hessian() {
        let params = Params::default().n(80);
        let structure =
            MpcStructure::new(Formulation::D, Output::Cop, &params, 2.0, ConstraintSet::ZmpAndRate).unwrap();
        let cond = CondensedOcp::new(&structure.template);
        let model = LipmModel::new(Formulation::D, &params).unwrap();
        let pred = PredictionMatrices::new(&model, Output::Cop, params.n).unwrap();
        let tracking = CondensedQp::new(&pred, &params);
        let dh = (&cond.h - &tracking.h).amax();
        assert!(dh <= 1e-9 * tracking.h.amax(), "H differs by {dh:e}");
        let df = (&cond.f_x - &tracking.bt_t_at).amax();
        assert!(df <= 1e-9 * tracking.bt_t_at.amax(), "f_x differs by {df:e}");
    }
}
