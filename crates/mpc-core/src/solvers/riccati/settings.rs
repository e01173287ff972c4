//! Settings of [`super::RiccatiIpm`].

use crate::problem::OcpSetupError;

poise_settings::settings! {
    /// Settings of [`super::RiccatiIpm`]. Every field may change between solves
    /// (`RiccatiIpm::update_settings`): none sizes a buffer.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct IpmSettings => OcpSetupError {
        /// Newton iterations before stopping with `MaxIterations` (default 50; the LIPM
        /// instances converge in 6–20).
        pub max_iter: u32 = 50,
        /// Primal tolerance: largest dynamics or inequality residual (∞-norm), relative to
        /// 1 + max(|x0|, |finite bounds|, |x|, |D x + E u|) (default 1e-10).
        pub tol_primal: f64 = 1e-10,
        /// Dual tolerance: largest stationarity residual (∞-norm), relative to
        /// 1 + max(|q_lin|, |r_lin|, ρ, |∇J(z)|, |λ|, |π|) (default 1e-10).
        pub tol_dual: f64 = 1e-10,
        /// Complementarity tolerance: the mean μ = Σ t_j λ_j / m must be at most
        /// `tol_comp` · (1 + primal scale) · (1 + dual scale), the scales being those of
        /// `tol_primal` and `tol_dual` taken from the data (default 1e-16, i.e. ~1e-15 for the
        /// LIPM at N = 250 and ~1e-11 for a 100 s plan whose positions reach 75 m).
        ///
        /// Much tighter than the residual tolerances on purpose. With R/Q = 1e-6 the objective
        /// is very flat along some input directions, and a weakly active constraint (the end
        /// of an active arc, λ and t both small) converges like √μ, so a duality gap m μ of
        /// 1e-10 still leaves ~1e-4 relative error in u. This default costs one or two more
        /// iterations than 1e-12 would and brings u within ~1e-8 of the exact active-set
        /// solution on the LIPM instances of the tests.
        pub tol_comp: f64 = 1e-16,
        /// Smallest initial slack t_j (HPIPM's `thr0`), in the units of the rows (default 0.1:
        /// COP bounds are ~0.1 m from their reference).
        pub init_slack: f64 = 0.1,
        /// Initial duals λ_j = `init_mu` / t_j (HPIPM's `mu0`; default 0.1, which with the
        /// unconstrained start gives the fewest iterations on the LIPM instances: 1.0 costs
        /// about one more iteration, 0.01 is faster on average but slower in the worst case).
        pub init_mu: f64 = 0.1,
        /// Fraction of the step to the boundary that is taken, τ in (0, 1) (default 0.995).
        pub step_fraction: f64 = 0.995,
        /// Infeasibility tolerance (default 1e-8). The iterate is a certificate of primal
        /// infeasibility when, normalised by Λ = max(|λ|∞, |π|∞) ≥ `infeas_min_dual`, its
        /// multipliers annihilate the constraint matrix (|Gᵀλ − Mᵀπ|∞ / Λ ≤ `tol_infeas`) and
        /// separate the bounds (the Farkas value  πᵀ(dynamics residual) − Σ λ_j h_j(z), over Λ,
        /// exceeds `tol_infeas` · (1 + primal scale)). For a feasible problem that value is ≤ 0
        /// up to the homogeneous residual, so this only fires when the duals diverge along a
        /// ray that no feasible point can satisfy.
        pub tol_infeas: f64 = 1e-8,
        /// Smallest Λ for the certificate test, relative to 1 + dual scale (default 1e6).
        pub infeas_min_dual: f64 = 1e6,
        /// When the iteration cannot continue (a failed factorisation or a vanishing step once
        /// the Riccati recursion runs out of precision at very small μ, no progress for 5
        /// iterations, or the iteration limit), the best iterate is returned; it counts as
        /// `Solved` if it meets every tolerance multiplied by this factor (default 1e3;
        /// Clarabel's `AlmostSolved` plays the same role). Set it to 1 for strict reports.
        pub reduced_tol_factor: f64 = 1e3,
        /// Start from the unconstrained optimum (the dynamics-only QP, one extra Riccati
        /// factorisation and solve) instead of zero (default true). When that optimum already
        /// satisfies every row it is the solution, and the solve returns `FastPath` after 0
        /// iterations. Ignored when a warm start applies.
        pub unconstrained_start: bool = true,
        /// Start from the previous solve's primal solution (states and inputs) when that solve
        /// ended Solved, FastPath or MaxIterations; slacks and duals are re-initialised from it
        /// as in a cold start (default false). Only useful when consecutive problems are close.
        pub warm_start: bool = false,
        /// Before iterating, try the last solved QP's active set shifted one stage on per
        /// tick since (module `active_set`; default true). Consecutive MPC ticks share most of their active
        /// set, so a constrained tick after a constrained tick is usually solved by one or
        /// two equality-constrained Riccati solves instead of ~10 IPM iterations.
        pub warm_active_set: bool = true,
        /// When the unconstrained optimum violates rows and no warm guess applies (or it
        /// failed), first try the dual active-set start (module `dual_start`; default true):
        /// with few active rows, as after a moderate push, it solves the QP in that many
        /// Riccati vector passes instead of ~10 IPM iterations. QPs with soft rows, or whose
        /// active set grows past 16 sides, go to the IPM.
        pub dual_start: bool = true,
    }
}

impl IpmSettings {
    /// Sets `tol_primal` and `tol_dual` at once (`tol_comp` is separate, see its docs).
    pub fn tolerance(self, v: f64) -> Self {
        self.tol_primal(v).tol_dual(v)
    }

    /// Checks ranges: tolerances, `init_slack`, `init_mu`, `infeas_min_dual` finite and > 0,
    /// `reduced_tol_factor` finite and ≥ 1, `step_fraction` in (0, 1), `max_iter` ≥ 1.
    pub fn validate(&self) -> Result<(), OcpSetupError> {
        OcpSetupError::check_positive(&[
            ("tol_primal", self.tol_primal),
            ("tol_dual", self.tol_dual),
            ("tol_comp", self.tol_comp),
            ("init_slack", self.init_slack),
            ("init_mu", self.init_mu),
            ("tol_infeas", self.tol_infeas),
            ("infeas_min_dual", self.infeas_min_dual),
            ("reduced_tol_factor", self.reduced_tol_factor),
        ])?;
        if self.reduced_tol_factor < 1.0 {
            return Err(OcpSetupError::BadSetting {
                name: "reduced_tol_factor",
                value: self.reduced_tol_factor,
                reason: "must be >= 1",
            });
        }
        if !(self.step_fraction > 0.0 && self.step_fraction < 1.0) {
            return Err(OcpSetupError::BadSetting {
                name: "step_fraction",
                value: self.step_fraction,
                reason: "must lie in (0, 1)",
            });
        }
        OcpSetupError::check_max_iter(self.max_iter)
    }
}
