//! The small dense second-order cone program the whole-body QP reduces to
//! (DESIGN §7, paper eqs 22–25), and the backends that solve it.
//!
//! ```text
//! minimise   ½ xᵀ P x + qᵀ x
//! subject to E x = e,
//!            G x + s = h,  s ∈ K = R₊^nonneg × SOC(3)^soc,
//! ```
//!
//! rows of G ordered as K: the `nonneg` orthant rows first, then three rows per
//! cone, `(s₀, s₁, s₂)` with `‖(s₁, s₂)‖ ≤ s₀`. One trait, [`SocpBackend`]
//! (update, solve, solution — the HPIPM/Clarabel split of problem data and solver
//! state), and two backends built once per structure:
//!
//! * [`DenseIpm`], ours and the default: a primal-dual interior-point method with
//!   Mehrotra's predictor-corrector and Nesterov–Todd scaling of the cones (the
//!   CVXOPT `coneqp` iteration without its embedding), on dense preallocated
//!   nalgebra buffers. It exploits the structure the whole-body QP has: every
//!   cone's rows of G touch only a few columns (a torque bound one, a corner force
//!   three), so the scaled Gram matrix `Gᵀ W⁻² G` is a sum of tiny blocks; the
//!   few equalities (the stance feet) are eliminated by a Schur complement
//!   `E H⁻¹ Eᵀ = VᵀV`, `V = L⁻¹ Eᵀ`. Per iteration: one n × n Cholesky, p
//!   triangular solves, a p × p Cholesky, and two right-hand sides (predictor and
//!   corrector). Allocation-free after [`DenseIpm::new`].
//! * [`ClarabelSocp`], the reference: Clarabel 0.11 on the same data, its
//!   sparsity fixed at setup (presolve and zero dropping off), values updated in
//!   place. Its `solve()` allocates (timers); tests compare the two backends.

mod clarabel;
mod cones;
mod ipm;
mod problem;
mod settings;

pub use clarabel::ClarabelSocp;
pub use ipm::DenseIpm;
pub use problem::{SocpBackend, SocpDims, SocpInfo, SocpProblem, WbcStatus};
pub use settings::SocpSettings;
