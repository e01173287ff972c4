//! The LIPM controller of DESIGN §5 and §11: one [`Mpc`] per horizontal axis, each
//! axis's references (a [`FootstepPlan`]) sampled on the MPC grid, and the
//! formulation's command rule (for E clip: the CTM's COP clipped into SP(t_{k+1})).
//! Allocation-free per tick. The LIPM closed loop, the controller process of the
//! IPC split and the humanoid stack all use it.

use poise_mpc_core::{
    BackendKind, CommandSource, ConfigError, FootstepPlan, Formulation, Measurement, Mpc, MpcConfig, MpcSetupError,
    Output, Params, Preview, QpStatus, StepError, TickProgress, Timeline,
};

use crate::scheme::{ConstraintMode, Scheme};

poise_settings::settings! {
    /// The controller's settings: which formulation and command rule, what it tracks,
    /// the MPC's parameters and how its QP is posed and solved. `Default` is DESIGN
    /// §5: D tracking the COP, N = 250, Q = 1, R = 1e-6, pd_max = 2 m/s, hard
    /// constraints. Every field shapes the MPCs built by [`LipmController::new`]
    /// (as every field of [`MpcConfig`] but the backend's settings is), so every
    /// field is fixed at setup.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
    pub struct LipmConfig => LipmError {
        [setup] pub scheme: Scheme = Scheme::Formulation(Formulation::D),
        [setup] pub objective: Output = Output::Cop,
        /// zc, g, T, N, Q, R of the MPC.
        [setup] pub params: Params = Params::default(),
        /// COP-rate limit of the QP, m/s.
        [setup] pub pd_max: f64 = 2.0,
        [setup] pub constraints: ConstraintMode = ConstraintMode::Hard,
        [setup] pub backend: BackendKind = BackendKind::default(),
        [setup] pub fast_path: bool = true,
    }
}

impl LipmConfig {
    /// Checks the settings as the MPC of each axis would ([`MpcConfig::validate`]).
    pub fn validate(&self) -> Result<(), LipmError> {
        Ok(self.mpc_config().validate()?)
    }

    /// The MPC of one axis. Under the hard protocol an infeasible QP is a failure,
    /// so there is no soft fallback.
    pub fn mpc_config(&self) -> MpcConfig {
        MpcConfig::default()
            .formulation(self.scheme.formulation())
            .objective(self.objective)
            .params(self.params)
            .pd_max(self.pd_max)
            .constraints(self.scheme.constraint_set(self.constraints))
            .backend(self.backend)
            .fast_path(self.fast_path)
            .fallback_soft_weight(None)
    }
}

/// Why a [`LipmController`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LipmError {
    #[error(transparent)]
    Mpc(#[from] MpcSetupError),
    #[error(transparent)]
    Plan(#[from] ConfigError),
    #[error("the references must run for a finite duration > 0 s, got {0}")]
    BadDuration(f64),
    /// Footstep adaptation needs a COP state or output to move with the feet.
    #[error("{0} has no footstep-adapting form (C, D', D and E have)")]
    NoSteppingForm(&'static str),
    #[error("a LIPM controller has one or two axes, got {0}")]
    AxisCount(usize),
    #[error("a plan of {ticks} MPC ticks exceeds the {capacity} the controller was built for")]
    PlanTooLong { ticks: usize, capacity: usize },
    /// An update changed a field fixed when the controller was built
    /// (`LipmConfig::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// What one axis's controller answered at one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisCommand {
    pub u0: f64,
    /// The COP-rate command pd_cmd, before the actuator saturates it.
    pub cop_rate_cmd: f64,
    pub next_cop: f64,
    pub status: QpStatus,
    pub source: CommandSource,
    pub iterations: u32,
    pub solve_time_us: f64,
    pub primal_residual: f64,
}

struct ControllerAxis {
    mpc: Mpc,
    timeline: Timeline,
    /// The tick index and measurement of the last `begin` (the E-clip command needs
    /// them when the tick finishes).
    k: usize,
    measurement: Measurement,
}

/// The MPC of every axis of a scenario.
pub struct LipmController {
    axes: Vec<ControllerAxis>,
    scheme: Scheme,
    objective: Output,
    dt: f64,
    n: usize,
    omega: f64,
    ticks: usize,
    /// The longest plan [`LipmController::replan`] takes, in ticks.
    capacity: usize,
    /// The tick at which the references' sample 0 applies.
    origin: usize,
}

impl LipmController {
    /// Builds one MPC per axis plan (x, then y if present) and samples its
    /// references for `duration` seconds (plus one horizon).
    pub fn new(axes: &[FootstepPlan], duration: f64, config: &LipmConfig) -> Result<Self, LipmError> {
        Self::with_capacity(axes, duration, duration, config)
    }

    /// [`LipmController::new`], with room for re-planned references of up to
    /// `capacity` seconds ([`LipmController::replan`] then allocates nothing).
    pub fn with_capacity(
        axes: &[FootstepPlan],
        duration: f64,
        capacity: f64,
        config: &LipmConfig,
    ) -> Result<Self, LipmError> {
        for d in [duration, capacity] {
            if !(d.is_finite() && d > 0.0) {
                return Err(LipmError::BadDuration(d));
            }
        }
        if !(1..=2).contains(&axes.len()) {
            return Err(LipmError::AxisCount(axes.len()));
        }
        for plan in axes {
            plan.validate()?;
        }
        let p = config.params;
        let ticks = (duration / p.dt).round() as usize;
        let capacity = ticks.max((capacity / p.dt).round() as usize);
        let axes = axes
            .iter()
            .map(|plan| {
                let mut timeline = Timeline::with_capacity(p.dt, capacity + p.n + 1);
                plan.sample_into(p.dt, ticks + p.n + 1, p.omega(), &mut timeline);
                Ok(ControllerAxis {
                    mpc: Mpc::new(config.mpc_config())?,
                    timeline,
                    k: 0,
                    measurement: Measurement::default(),
                })
            })
            .collect::<Result<Vec<_>, LipmError>>()?;
        Ok(Self {
            axes,
            scheme: config.scheme,
            objective: config.objective,
            dt: p.dt,
            n: p.n,
            omega: p.omega(),
            ticks,
            capacity,
            origin: 0,
        })
    }

    /// Replaces the references between ticks: `axes` (one plan per axis, as built)
    /// sampled for `duration` seconds, their time 0 at tick `origin`. Ticks before
    /// `origin` read the first sample. Allocates nothing within the capacity; a
    /// longer plan is refused and the old references are kept.
    pub fn replan(&mut self, axes: &[FootstepPlan], duration: f64, origin: usize) -> Result<(), LipmError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(LipmError::BadDuration(duration));
        }
        if axes.len() != self.axes.len() {
            return Err(LipmError::AxisCount(axes.len()));
        }
        let ticks = (duration / self.dt).round() as usize;
        if ticks > self.capacity {
            return Err(LipmError::PlanTooLong {
                ticks,
                capacity: self.capacity,
            });
        }
        for plan in axes {
            plan.validate()?;
        }
        for (a, plan) in self.axes.iter_mut().zip(axes) {
            plan.sample_into(self.dt, ticks + self.n + 1, self.omega, &mut a.timeline);
        }
        self.ticks = ticks;
        self.origin = origin;
        Ok(())
    }

    /// The tick at which the references' sample 0 applies.
    pub fn origin(&self) -> usize {
        self.origin
    }

    pub fn axis_count(&self) -> usize {
        self.axes.len()
    }

    /// Ticks in the scenario (duration / T).
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The references of `axis` on the MPC grid (sample i at tick origin + i).
    pub fn timeline(&self, axis: usize) -> &Timeline {
        &self.axes[axis].timeline
    }

    /// The COP predicted by `axis`'s last tick over the horizon.
    pub fn predicted_cop(&self, axis: usize) -> &[f64] {
        self.axes[axis].mpc.predicted_cop()
    }

    /// The COM position predicted by `axis`'s last tick over the horizon.
    pub fn predicted_com(&self, axis: usize) -> &[f64] {
        self.axes[axis].mpc.predicted_com()
    }

    /// One tick k of `axis` from its measurement.
    pub fn step(&mut self, axis: usize, k: usize, m: &Measurement) -> Result<AxisCommand, StepError> {
        let mut progress = self.begin(axis, k, m, u32::MAX)?;
        while progress == TickProgress::Running {
            progress = self.advance(axis, u32::MAX);
        }
        Ok(self.command(axis).unwrap_or_default())
    }

    /// Starts tick k of `axis` with at most `max_iterations` solver iterations now
    /// ([`Mpc::begin`]); [`LipmController::advance`] continues it.
    pub fn begin(
        &mut self,
        axis: usize,
        k: usize,
        m: &Measurement,
        max_iterations: u32,
    ) -> Result<TickProgress, StepError> {
        let (n, objective) = (self.n, self.objective);
        let a = &mut self.axes[axis];
        let tl = &a.timeline;
        let last = tl.len().saturating_sub(n + 1);
        let k = k.saturating_sub(self.origin).min(last);
        let window = k + 1..k + 1 + n;
        let reference = match objective {
            Output::Cp => &tl.cp_ref[window.clone()],
            _ => &tl.pref[window.clone()],
        };
        let preview = Preview {
            reference,
            pmin: &tl.pmin[window.clone()],
            pmax: &tl.pmax[window],
        };
        let progress = a.mpc.begin(m, &preview, max_iterations)?;
        a.k = k;
        a.measurement = *m;
        Ok(progress)
    }

    /// Continues `axis`'s tick for at most `max_iterations` solver iterations.
    pub fn advance(&mut self, axis: usize, max_iterations: u32) -> TickProgress {
        self.axes[axis].mpc.advance(max_iterations)
    }

    /// Whether `axis` has a tick in progress.
    pub fn in_progress(&self, axis: usize) -> bool {
        self.axes[axis].mpc.in_progress()
    }

    /// The command of `axis`'s last finished tick (`None` while one is in progress).
    pub fn command(&self, axis: usize) -> Option<AxisCommand> {
        let a = &self.axes[axis];
        let cmd = a.mpc.command()?;
        let (tl, k, m) = (&a.timeline, a.k, &a.measurement);
        let cop_rate_cmd = if self.scheme.clips() {
            // DESIGN §5 "E clip": the CTM's COP clipped into SP(t_{k+1}).
            let p_cmd = cmd.next_cop.clamp(tl.pmin[k + 1], tl.pmax[k + 1]);
            (p_cmd - m.p) / self.dt
        } else {
            cmd.cop_rate
        };
        Some(AxisCommand {
            u0: cmd.u0,
            cop_rate_cmd,
            next_cop: cmd.next_cop,
            status: cmd.status,
            source: cmd.source,
            iterations: cmd.iterations,
            solve_time_us: cmd.solve_time.as_secs_f64() * 1e6,
            primal_residual: cmd.primal_residual,
        })
    }
}
