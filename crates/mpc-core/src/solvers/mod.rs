//! The QP backends behind one trait ([`QpBackend`]): our structure-exploiting solvers
//! and Clarabel, the reference, on the sparse and the condensed form.

pub(crate) mod backend;
pub(crate) mod clarabel_condensed;
pub(crate) mod clarabel_settings;
pub(crate) mod clarabel_sparse;
pub(crate) mod dual_active_set;
pub(crate) mod riccati;

pub use backend::{
    BackendKind, BackendSettings, BackendSetupError, QpBackend, QpStatus, SolveInfo, SolveProgress, UnknownBackend,
};
pub use clarabel_condensed::ClarabelCondensed;
pub use clarabel_settings::ClarabelSettings;
pub use clarabel_sparse::ClarabelSparse;
pub use dual_active_set::{DasSettings, DualActiveSet, WarmStart};
pub use riccati::{IpmSettings, RiccatiIpm, SolvePath};
