//! The whole-body inverse-dynamics QP of DESIGN §7 (paper eqs 22–25), built once
//! per robot and contact set and solved as a small dense second-order cone
//! program ([`crate::socp`]).
//!
//! # Decision variable
//!
//! The QP is posed over X = [q̈ (nv), τ (the actuated dofs: nv − 6 for a floating
//! base), f (3 per sole corner, 4 corners per stance foot, world axes)]. Each
//! foot's contact wrench is parametrised by **four corner forces** at the corners
//! of its sole rectangle ([`FootConfig::corners`]): then each friction cone is an
//! exact second-order cone per corner, ‖f_t‖ ≤ μ f_n, unilaterality is
//! f_n ≥ f_min, and the centre of pressure stays inside the sole (a convex
//! combination of the corners) without any further row — paper eq. 25's COP
//! constraint holds by construction. The foot wrench at the sole frame origin is
//! `[Σ f_i; Σ r_i × f_i]` ([`WbcOutput::wrench`]).
//!
//! # Elimination of q̈ (what the solver sees)
//!
//! The equations of motion (eq. 23), `M q̈ + h = Sᵀ τ + Σ J_cᵀ f_c` (J_c the linear
//! LOCAL_WORLD_ALIGNED Jacobian of each corner), are all nv rows of equality with
//! M positive definite, so q̈ is eliminated exactly: `q̈ = G_q x + g₀` with
//! x = [τ, f], `G_q = M⁻¹ [Sᵀ, J_cᵀ]`, `g₀ = −M⁻¹ h` (one Cholesky of M per tick).
//! Every constraint that is left acts on the raw variables — torque bounds on one
//! τ each, the cones on one corner force each — which is the structure
//! [`crate::socp::DenseIpm`] exploits; eliminating τ instead would turn the torque
//! limits into dense rows. The solver's problem, x = [τ, f] (n = 29 + 24 on G1
//! standing):
//!
//! * equalities, eq. 24: `J_foot G_q x = −J̇_foot v − J_foot g₀` (6 per stance
//!   foot, LWA);
//! * nonnegative rows, eq. 25: `τ ≤ τ_max`, `−τ ≤ τ_max` (URDF effort limits ×
//!   [`WbcConfig::torque_limit_scale`]), `−n·f_i ≤ −f_min` per corner;
//! * second-order cones, eq. 25: `(μ n·f_i, t₁·f_i, t₂·f_i) ∈ SOC(3)` per corner,
//!   n, t₁, t₂ the sole frame's z, x, y axes.
//!
//! # Cost (eq. 22), ½ Σ w ‖A_t X − b_t‖²
//!
//! COM acceleration `J_com q̈ + J̇_com v = a*_com + kp (c* − c) + kd (ċ* − ċ)`;
//! swing-foot acceleration (feet not in the contact set) `J_foot q̈ + J̇ v =` a PD
//! on the placement ([`crate::tasks::placement_error`]); per-foot COP
//! `Σ (n·f_i)(p_i − r*)_{xy} = 0` (normal-force weighted, optional); posture on the
//! one-dof joints; and regularisation of q̈, τ and f. Each q̈ term becomes a term
//! in x through `q̈ = G_q x + g₀`; the Hessian is dense in x.
//!
//! # Backends
//!
//! [`WbcSolver::Ipm`] (default): our dense interior-point method,
//! allocation-free. [`WbcSolver::Clarabel`]: Clarabel 0.11 on the same problem,
//! the reference the tests compare against. One backend per contact set
//! ([`ContactSet::Both`], `Left`, `Right`) is built in [`WholeBodyController::new`];
//! each tick fills the dense problem in place and calls its `update`; switching
//! the contact set selects another prebuilt one.
//!
//! # Real time
//!
//! [`WholeBodyController::prepare`] (dynamics, elimination, task rows, the
//! backend's `update`) and [`WholeBodyController::finish`] (extraction, fallback)
//! do not allocate, and neither does [`WholeBodyController::solve_qp`] with the
//! IPM backend (tests/wbc_alloc.rs). Clarabel 0.11's `solve()` **does** allocate:
//! its timers (`Timers` keeps a `HashMap` of named sections created on the first
//! start of each) and the info/print paths; with that backend it is the only
//! allocating call of a tick.
//!
//! # Failure
//!
//! If the backend does not return `Solved`/`AlmostSolved` (our IPM has no
//! infeasibility certificate: an infeasible QP ends in `MaxIterations` or
//! `NumericalError`), or the solution is not finite,
//! [`WholeBodyController::finish`] returns the **safe output**: q̈ = 0, the
//! contact forces of the last feasible solve for the feet of the current set
//! (zero for a foot that was not in contact then), and gravity-compensation
//! torques `τ = clamp(S (g(q) − Σ J_cᵀ f_last), ±τ_max)`, with `fallback = true`

mod assemble;
mod config;
mod controller;
mod references;

pub use crate::socp::WbcStatus;
pub use config::{ContactSet, FootConfig, WbcConfig, WbcSolver, WbcWeights};
pub use controller::{TaskErrors, WbcOutput, WholeBodyController};
pub use references::{FootReference, WbcReference};
