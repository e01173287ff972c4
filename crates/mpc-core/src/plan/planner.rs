//! Long-horizon gait planning (DESIGN §6): one QP over the whole footstep plan.
//!
//! The footstep plan gives the ZMP reference and support polygon; one QP of the
//! chosen formulation over the whole duration (N = 10,000 for 100 s at T = 0.01)
//! gives the nominal COM trajectory. The sparse form with our Riccati IPM costs
//! O(N) per iteration and memory O(N); the condensed form is offered for short
//! horizons only, to reproduce the paper's breakdown of C.

use std::time::{Duration, Instant};

use crate::error::{ConfigError, ModelError};
use crate::plan::footsteps::{FootstepPlan, Timeline};
use crate::problem::model::{Formulation, Output};
use crate::problem::mpc_qp::{ConstraintSet, MpcStructure};
use crate::problem::params::Params;
use crate::solvers::backend::{BackendKind, QpStatus};

poise_settings::settings! {
    /// What to plan and how. A plan is computed once from it, so no field is marked
    /// setup-only: there is nothing to update.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
    pub struct PlannerConfig => PlannerError {
        pub formulation: Formulation = Formulation::D,
        /// Tracked output: the ZMP (COP) reference or the CP reference.
        pub objective: Output = Output::Cop,
        /// dt, zc, q, r (n is set from the duration).
        pub params: Params = Params::default(),
        pub pd_max: f64 = 2.0,
        pub backend: BackendKind = BackendKind::Riccati,
        /// Plan duration, s.
        pub duration: f64 = 100.0,
    }
}

impl PlannerConfig {
    /// `params` with the horizon n of `duration`, checked.
    fn horizon_params(&self) -> Result<Params, PlannerError> {
        let mut params = self.params;
        params.n = params.steps_for(self.duration)?;
        params.validate()?;
        if self.backend.is_condensed() && params.n > MAX_CONDENSED_STEPS {
            return Err(PlannerError::CondensedTooLong {
                n: params.n,
                max: MAX_CONDENSED_STEPS,
            });
        }
        Ok(params)
    }

    /// Checks the duration against dt, the parameters with the horizon it gives and the
    /// condensed form's limit: the errors [`plan`] returns before it builds anything
    /// (besides the footstep plan's own).
    pub fn validate(&self) -> Result<(), PlannerError> {
        self.horizon_params().map(|_| ())
    }
}

/// Largest horizon the condensed form is built for: its dense Γ is nx N × N doubles.
pub const MAX_CONDENSED_STEPS: usize = 2_000;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Backend(#[from] crate::solvers::backend::BackendSetupError),
    #[error("the condensed form is dense in N and limited to {max} steps (asked {n}); use the sparse form")]
    CondensedTooLong { n: usize, max: usize },
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// The planned trajectory and its quality figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Plan {
    pub config: PlannerConfig,
    pub n: usize,
    pub status: QpStatus,
    pub iterations: u32,
    /// Time to build the QP and the solver, s.
    pub setup_time: f64,
    /// Time of the solve alone, s.
    pub solve_time: f64,
    /// Largest ZMP-constraint violation of the planned COP, m.
    pub max_zmp_violation: f64,
    /// RMS of planned COP − ZMP reference, m.
    pub rms_cop_error: f64,
    /// Times t_i = i T, i = 0..N.
    pub t: Vec<f64>,
    /// Planned COM position, velocity, COP and COP rate at t_i (rate: i = 0..N−1, last repeated).
    pub com: Vec<f64>,
    pub com_velocity: Vec<f64>,
    pub cop: Vec<f64>,
    pub cop_rate: Vec<f64>,
    /// The references the plan tracked.
    pub pref: Vec<f64>,
    pub pmin: Vec<f64>,
    pub pmax: Vec<f64>,
    /// Capture point of the plan, x + xd / w.
    pub cp: Vec<f64>,
}

/// Plans `footsteps` with `config` (see the module documentation).
pub fn plan(footsteps: &FootstepPlan, config: &PlannerConfig) -> Result<Plan, PlannerError> {
    footsteps.validate()?;
    let params = config.horizon_params()?;
    let n = params.n;
    let started = Instant::now();
    let timeline: Timeline = footsteps.sample(params.dt, n + 1, params.omega());
    let structure = MpcStructure::new(
        config.formulation,
        config.objective,
        &params,
        config.pd_max,
        ConstraintSet::ZmpAndRate,
    )?;
    let mut qp = structure.template.clone();
    let reference = match config.objective {
        Output::Cp => &timeline.cp_ref[1..],
        _ => &timeline.pref[1..],
    };
    // Start at rest at the first reference (A/B/C carry the COP in their stage state).
    let nx = qp.dims.nx;
    let mut x0 = nalgebra::DVector::zeros(nx);
    x0[0] = timeline.pref[0];
    if let Some(i) = structure.cop_row.iter().position(|&c| c == 1.0) {
        x0[i] = timeline.pref[0];
    }
    structure.fill(&mut qp, &x0, reference, &timeline.pmin[1..], &timeline.pmax[1..]);
    let mut backend = config.backend.build(&qp)?;
    let setup_time = started.elapsed();
    let solve_started = Instant::now();
    let info = backend.solve(&qp);
    let solve_time: Duration = solve_started.elapsed();

    let states = backend.states();
    let inputs = backend.inputs();
    let cop: Vec<f64> = (0..=n)
        .map(|i| {
            structure
                .cop_row
                .iter()
                .zip(states.column(i).iter())
                .map(|(c, v)| c * v)
                .sum()
        })
        .collect();
    let mut cop_rate: Vec<f64> = (0..n)
        .map(|i| structure.cop_rate(states.column(i).as_slice(), inputs[(0, i)]))
        .collect();
    cop_rate.push(*cop_rate.last().unwrap_or(&0.0));
    let com: Vec<f64> = (0..=n).map(|i| states[(0, i)]).collect();
    let com_velocity: Vec<f64> = (0..=n).map(|i| states[(1, i)]).collect();
    let w = params.omega();
    let cp = com.iter().zip(&com_velocity).map(|(x, v)| x + v / w).collect();
    let max_zmp_violation = (1..=n)
        .map(|i| (timeline.pmin[i] - cop[i]).max(cop[i] - timeline.pmax[i]).max(0.0))
        .fold(0.0, f64::max);
    let rms_cop_error = ((1..=n).map(|i| (cop[i] - timeline.pref[i]).powi(2)).sum::<f64>() / n as f64).sqrt();
    Ok(Plan {
        config: *config,
        n,
        status: info.status,
        iterations: info.iterations,
        setup_time: setup_time.as_secs_f64(),
        solve_time: solve_time.as_secs_f64(),
        max_zmp_violation,
        rms_cop_error,
        t: (0..=n).map(|i| i as f64 * params.dt).collect(),
        com,
        com_velocity,
        cop,
        cop_rate,
        pref: timeline.pref.clone(),
        pmin: timeline.pmin.clone(),
        pmax: timeline.pmax.clone(),
        cp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(pd_max: f64, backend: BackendKind, duration: f64) -> PlannerConfig {
        PlannerConfig {
            pd_max,
            backend,
            duration,
            objective: Output::Cp,
            ..PlannerConfig::default()
        }
    }

    /// A 20 s plan with a binding rate limit: ZMP constraints hold, the rate limit holds,
    /// the COP tracks its reference and the COM ends standing over the last foot.
    #[test]
    fn plan_holds_constraints_and_tracks() {
        let steps = FootstepPlan::walking_for(20.0);
        let p = plan(&steps, &config(0.8, BackendKind::Riccati, 20.0)).unwrap();
        assert_eq!((p.status, p.n), (QpStatus::Solved, 2000));
        assert!(p.max_zmp_violation <= 1e-7, "{}", p.max_zmp_violation);
        assert!(p.cop_rate.iter().all(|v| v.abs() <= 0.8 + 1e-7));
        assert!(p.rms_cop_error < 0.02, "{}", p.rms_cop_error);
        let last = *steps.positions.last().unwrap();
        assert!((p.com[p.n] - last).abs() < 0.01 && p.com_velocity[p.n].abs() < 0.01);
    }

    /// The Riccati plan equals Clarabel's on the same sparse QP.
    #[test]
    fn riccati_plan_equals_clarabel() {
        let steps = FootstepPlan::walking_for(4.0);
        let ours = plan(&steps, &config(0.8, BackendKind::Riccati, 4.0)).unwrap();
        let reference = plan(&steps, &config(0.8, BackendKind::ClarabelSparse, 4.0)).unwrap();
        let err = ours
            .cop
            .iter()
            .zip(&reference.cop)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-6, "COP differs by {err:e}");
    }

    #[test]
    fn condensed_form_refuses_long_horizons() {
        let steps = FootstepPlan::walking_for(30.0);
        let err = plan(&steps, &config(2.0, BackendKind::ClarabelCondensed, 30.0)).unwrap_err();
        assert!(matches!(err, PlannerError::CondensedTooLong { n: 3000, .. }));
    }
}
