//! The closed loop of DESIGN §5: the MPC at 1/T = 100 Hz, the exact LIPM plant at
//! 1/Tsim = 1 kHz, one independent controller and plant per axis.
//!
//! Each tick t_k the controller measures x, xd, the real acceleration (push
//! included) and p*; it returns a COP-rate command by the formulation's rule (for
//! E clip: the CTM's COP clipped into SP(t_{k+1})); the actuator saturates it to
//! ±pd_max and the plant integrates ten 1 ms steps with the COP moving linearly.
//! A run fails at the first of: p* outside the SP by more than 1 mm at a plant step;
//! a QP that is not solved (hard protocol; under the soft one the controller's
//! fallback is applied and counted); a non-finite state or |x − pref| > 1 m.
//!
//! The loop allocates nothing per tick: traces are reserved for the whole run.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use poise_humanoid::{
    AxisCommand, ConstraintMode, Landing, LipmConfig, LipmController, LipmError, SteppingLipmConfig,
    SteppingLipmController,
};
use poise_mpc_core::{CommandSource, Measurement, MpcConfig, MpcSetupError, QpStatus, StepError, Support};

use crate::disturbance::{Disturbance, DisturbanceError};
use crate::lipm_world::LipmWorld;
use crate::scenario::{Scenario, ScenarioError};

/// Axis names, in `Scenario::axes` order.
pub const AXIS_NAMES: [&str; 2] = ["x", "y"];

poise_settings::settings! {
    /// When a run counts as failed (DESIGN §5's rules, with its numbers as defaults).
    /// They are read at every plant step, so none is fixed at setup.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
    pub struct FailureRules => RunError {
        /// p* may leave the SP by this much, m.
        pub sp_tolerance: f64 = 1e-3,
        /// |x − pref| beyond this is divergence, m.
        pub max_tracking_error: f64 = 1.0,
    }
}

impl FailureRules {
    /// Accepts every value (a negative tolerance fails every run, as asked).
    pub fn validate(&self) -> Result<(), RunError> {
        Ok(())
    }
}

poise_settings::settings! {
    /// Everything a closed-loop run is built from, except the scenario and the push.
    /// `Default` is DESIGN §5: the controller's defaults ([`LipmConfig::default`]: D
    /// tracking the COP, N = 250, Q = 1, R = 1e-6, pd_max = 2 m/s, hard constraints),
    /// Tsim = 1 ms. The controller and `substeps` shape the MPCs and the plant built for
    /// the run; the failure rules do not.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
    pub struct RunConfig => RunError {
        /// The controller of every axis. Its `params` (zc, g) are the plant's too, and its
        /// `pd_max` is the actuator's COP-rate limit as well as the QP's.
        #[serde(flatten)]
        [setup] pub controller: LipmConfig = LipmConfig::default(),
        /// Plant steps per MPC tick (T / Tsim).
        [setup] pub substeps: usize = 10,
        pub rules: FailureRules = FailureRules::default(),
    }
}

impl RunConfig {
    /// At least one plant step per MPC tick (the controller's settings are checked as
    /// its MPCs are built).
    pub fn validate(&self) -> Result<(), RunError> {
        if self.substeps == 0 {
            return Err(RunError::NoSubsteps);
        }
        Ok(())
    }

    /// A run of `controller` with DESIGN §5's plant rate and failure rules.
    pub fn with_controller(controller: LipmConfig) -> Self {
        Self {
            controller,
            ..Self::default()
        }
    }

    /// The MPC of one axis ([`LipmConfig::mpc_config`]).
    pub fn mpc_config(&self) -> MpcConfig {
        self.controller.mpc_config()
    }
}

/// Why a run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Mpc(#[from] MpcSetupError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Disturbance(#[from] DisturbanceError),
    #[error("{got} pushes for a scenario with {axes} axes")]
    PushCount { got: usize, axes: usize },
    #[error("substeps must be >= 1")]
    NoSubsteps,
    /// A controller error with no name of the run's (a re-plan beyond its capacity).
    #[error(transparent)]
    Controller(LipmError),
    /// An update changed a field fixed when the run was built
    /// (`RunConfig::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

impl From<LipmError> for RunError {
    /// The controller's setup errors, under the run's names for them (its MPC, its
    /// scenario's plans and duration).
    fn from(e: LipmError) -> Self {
        match e {
            LipmError::Mpc(e) => RunError::Mpc(e),
            LipmError::Plan(e) => RunError::Scenario(ScenarioError::Plan(e)),
            LipmError::BadDuration(d) => RunError::Scenario(ScenarioError::BadDuration(d)),
            LipmError::AxisCount(n) => RunError::Scenario(ScenarioError::AxisCount(n)),
            LipmError::SetupFieldChanged(e) => RunError::SetupFieldChanged(e),
            e @ (LipmError::PlanTooLong { .. } | LipmError::NoSteppingForm(_)) => RunError::Controller(e),
        }
    }
}

/// Why a run failed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailReason {
    /// The real COP left the SP by more than the tolerance.
    CopOutsideSupport {
        axis: usize,
        cop: f64,
        pmin: f64,
        pmax: f64,
    },
    /// The QP was not solved (infeasible, iteration limit or numerical failure).
    QpNotSolved { axis: usize, status: QpStatus },
    /// A non-finite state or the COM too far from the reference.
    Diverged { axis: usize, x: f64, pref: f64 },
    /// The controller rejected its input (cannot happen with finite plant states).
    Controller { axis: usize },
}

impl FailReason {
    /// A short, stable name: "cop_outside_support", "qp_not_solved", ...
    pub fn kind(&self) -> &'static str {
        match self {
            FailReason::CopOutsideSupport { .. } => "cop_outside_support",
            FailReason::QpNotSolved { .. } => "qp_not_solved",
            FailReason::Diverged { .. } => "diverged",
            FailReason::Controller { .. } => "controller",
        }
    }

    /// The kind with its detail, for reports: "qp_not_solved (x: primal_infeasible)".
    pub fn describe(&self) -> String {
        let axis_name = |a: usize| AXIS_NAMES.get(a).copied().unwrap_or("?");
        match *self {
            FailReason::CopOutsideSupport { axis, cop, pmin, pmax } => {
                let by = (pmin - cop).max(cop - pmax);
                format!("cop_outside_support ({}: {:.1} mm outside)", axis_name(axis), by * 1e3)
            }
            FailReason::QpNotSolved { axis, status } => {
                let status = serde_json::to_value(status)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_owned))
                    .unwrap_or_default();
                format!("qp_not_solved ({}: {status})", axis_name(axis))
            }
            FailReason::Diverged { axis, x, pref } => {
                format!("diverged ({}: |x - pref| = {:.3} m)", axis_name(axis), (x - pref).abs())
            }
            FailReason::Controller { axis } => format!("controller ({}: input rejected)", axis_name(axis)),
        }
    }
}

/// A failure and when it happened.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Failure {
    pub time: f64,
    pub reason: FailReason,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    Survived,
    Failed(Failure),
    /// Stopped by the caller's flag (Ctrl-C) at this time.
    Interrupted {
        time: f64,
    },
}

/// Median, p99 and max of a set of durations, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Percentiles {
    pub median: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles (sorts a copy).
    pub fn of(samples: &[f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = |q: f64| s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
        Self {
            median: rank(0.5),
            p99: rank(0.99),
            max: s[s.len() - 1],
        }
    }
}

/// One axis at one tick, as the observer sees it.
#[derive(Debug, Clone, Copy)]
pub struct AxisTick<'a> {
    pub measurement: Measurement,
    /// Measured capture point x + xd / w.
    pub cp: f64,
    pub pref: f64,
    pub cp_ref: f64,
    pub pmin: f64,
    pub pmax: f64,
    /// Push at t_k, m/s².
    pub a_ext: f64,
    pub u0: f64,
    pub cop_rate_cmd: f64,
    pub cop_rate_applied: f64,
    pub next_cop: f64,
    pub predicted_cop: &'a [f64],
    pub status: QpStatus,
    pub source: CommandSource,
    pub iterations: u32,
    pub solve_time_us: f64,
    pub primal_residual: f64,
}

/// Sees every tick of a run, e.g. to log it. Must not block: it runs in the loop.
pub trait TickObserver {
    fn on_tick(&mut self, t: f64, axes: &[AxisTick<'_>]);
}

/// Observes nothing.
pub struct NoObserver;

impl TickObserver for NoObserver {
    fn on_tick(&mut self, _t: f64, _axes: &[AxisTick<'_>]) {}
}

/// Per-tick traces of one axis (index i is t_i = i T).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct AxisTrace {
    pub x: Vec<f64>,
    pub xd: Vec<f64>,
    pub xdd: Vec<f64>,
    /// Real COP p*.
    pub p: Vec<f64>,
    pub cp: Vec<f64>,
    pub pref: Vec<f64>,
    pub cp_ref: Vec<f64>,
    pub pmin: Vec<f64>,
    pub pmax: Vec<f64>,
    pub a_ext: Vec<f64>,
    pub cop_rate_cmd: Vec<f64>,
    pub cop_rate_applied: Vec<f64>,
    pub next_cop: Vec<f64>,
    pub iterations: Vec<u32>,
    pub solve_time_us: Vec<f64>,
    pub status: Vec<QpStatus>,
    pub source: Vec<CommandSource>,
}

impl AxisTrace {
    /// Empty traces with room for `n` ticks.
    pub fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            x: v(),
            xd: v(),
            xdd: v(),
            p: v(),
            cp: v(),
            pref: v(),
            cp_ref: v(),
            pmin: v(),
            pmax: v(),
            a_ext: v(),
            cop_rate_cmd: v(),
            cop_rate_applied: v(),
            next_cop: v(),
            iterations: Vec::with_capacity(n),
            solve_time_us: v(),
            status: Vec::with_capacity(n),
            source: Vec::with_capacity(n),
        }
    }

    /// Appends one tick's view of this axis.
    pub fn push(&mut self, a: &AxisTick<'_>) {
        let m = a.measurement;
        self.x.push(m.x);
        self.xd.push(m.xd);
        self.xdd.push(m.xdd);
        self.p.push(m.p);
        self.cp.push(a.cp);
        self.pref.push(a.pref);
        self.cp_ref.push(a.cp_ref);
        self.pmin.push(a.pmin);
        self.pmax.push(a.pmax);
        self.a_ext.push(a.a_ext);
        self.cop_rate_cmd.push(a.cop_rate_cmd);
        self.cop_rate_applied.push(a.cop_rate_applied);
        self.next_cop.push(a.next_cop);
        self.iterations.push(a.iterations);
        self.solve_time_us.push(a.solve_time_us);
        self.status.push(a.status);
        self.source.push(a.source);
    }
}

/// The result of one closed-loop run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunResult {
    pub outcome: Outcome,
    /// Ticks whose command exceeded pd_max and was saturated (all axes).
    pub saturated_ticks: usize,
    /// Soft protocol only: ticks whose QP the solver did not solve, where the
    /// controller's fallback (the shifted plan) was applied.
    pub unsolved_ticks: usize,
    /// Largest |p* − SP centre| / SP half-width over all plant steps and axes:
    /// 1 is the edge, above 1 is outside.
    pub max_sp_usage: f64,
    /// Wall time of the controller per tick (all axes), µs.
    pub tick_time_us: Percentiles,
    /// Tick times t_i.
    pub t: Vec<f64>,
    pub axes: Vec<AxisTrace>,
    /// Wall time of each tick, µs.
    pub tick_times_us: Vec<f64>,
    /// Adaptive footsteps only: each foot committed where it landed, in order.
    pub landings: Vec<AxisLanding>,
}

/// A footstep of one axis committed at time t ([`run_stepping`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AxisLanding {
    pub time: f64,
    pub axis: usize,
    #[serde(flatten)]
    pub landing: Landing,
}

impl RunResult {
    pub fn survived(&self) -> bool {
        self.outcome == Outcome::Survived
    }

    pub fn failure(&self) -> Option<Failure> {
        match self.outcome {
            Outcome::Failed(f) => Some(f),
            _ => None,
        }
    }
}

/// The controllers a closed-loop run drives, one per axis: the fixed-footstep
/// [`LipmController`] or the footstep-adapting [`SteppingLipmController`].
pub trait LoopController {
    /// Ticks in the run.
    fn ticks(&self) -> usize;
    /// At the start of tick time t, before any axis measures: a controller that adapts
    /// its footsteps commits the feet that have just landed and says which.
    fn land(&mut self, _t: f64) -> [Option<Landing>; 2] {
        [None; 2]
    }
    /// Tick k (time t) of `axis` from its measurement.
    fn step(&mut self, axis: usize, k: usize, t: f64, m: &Measurement) -> Result<AxisCommand, StepError>;
    /// `axis`'s support and CP reference at its tick k (the one just stepped).
    fn reference(&self, axis: usize, k: usize) -> (Support, f64);
    /// The COP `axis`'s last tick predicted over the horizon.
    fn predicted_cop(&self, axis: usize) -> &[f64];
}

impl LoopController for LipmController {
    fn ticks(&self) -> usize {
        LipmController::ticks(self)
    }

    fn step(&mut self, axis: usize, k: usize, _t: f64, m: &Measurement) -> Result<AxisCommand, StepError> {
        LipmController::step(self, axis, k, m)
    }

    fn reference(&self, axis: usize, k: usize) -> (Support, f64) {
        let tl = self.timeline(axis);
        let support = Support {
            pref: tl.pref[k],
            pmin: tl.pmin[k],
            pmax: tl.pmax[k],
        };
        (support, tl.cp_ref[k])
    }

    fn predicted_cop(&self, axis: usize) -> &[f64] {
        LipmController::predicted_cop(self, axis)
    }
}

impl LoopController for SteppingLipmController {
    fn ticks(&self) -> usize {
        SteppingLipmController::ticks(self)
    }

    fn land(&mut self, t: f64) -> [Option<Landing>; 2] {
        SteppingLipmController::land(self, t)
    }

    fn step(&mut self, axis: usize, _k: usize, t: f64, m: &Measurement) -> Result<AxisCommand, StepError> {
        SteppingLipmController::step(self, axis, t, m)
    }

    fn reference(&self, axis: usize, _k: usize) -> (Support, f64) {
        SteppingLipmController::reference(self, axis)
    }

    fn predicted_cop(&self, axis: usize) -> &[f64] {
        SteppingLipmController::predicted_cop(self, axis)
    }
}

/// Runs `scenario` in closed loop with one push per axis (missing axes get none):
/// a [`LipmController`] against a [`LipmWorld`].
///
/// `stop`, when given, is polled every tick (a Ctrl-C flag); the run then ends as
/// [`Outcome::Interrupted`].
pub fn run(
    scenario: &Scenario,
    pushes: &[Disturbance],
    config: &RunConfig,
    observer: &mut dyn TickObserver,
    stop: Option<&AtomicBool>,
) -> Result<RunResult, RunError> {
    let mut world = LipmWorld::new(scenario, pushes, config)?;
    let mut controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller)?;
    Ok(run_loop(&mut world, &mut controller, config, observer, stop))
}

/// [`run`] with adaptive footsteps (DESIGN §14): a [`SteppingLipmController`] built
/// from `config.controller` and `stepping`'s weight and reach; each foot that lands
/// is committed in the controller's plan and the world's alike, so the support the
/// plant is judged on is where the feet are.
pub fn run_stepping(
    scenario: &Scenario,
    pushes: &[Disturbance],
    config: &RunConfig,
    stepping: &SteppingLipmConfig,
    observer: &mut dyn TickObserver,
    stop: Option<&AtomicBool>,
) -> Result<RunResult, RunError> {
    let mut world = LipmWorld::new(scenario, pushes, config)?;
    let stepping = SteppingLipmConfig {
        lipm: config.controller,
        ..*stepping
    };
    let mut controller = SteppingLipmController::new(&scenario.axes, scenario.duration, &stepping)?;
    Ok(run_loop(&mut world, &mut controller, config, observer, stop))
}

/// The closed loop of the module docs over any [`LoopController`].
fn run_loop(
    world: &mut LipmWorld,
    controller: &mut dyn LoopController,
    config: &RunConfig,
    observer: &mut dyn TickObserver,
    stop: Option<&AtomicBool>,
) -> RunResult {
    let ticks = controller.ticks();
    let axis_count = world.axis_count();
    let omega = config.controller.params.omega();
    let dt = config.controller.params.dt;
    let mut traces: Vec<AxisTrace> = (0..axis_count).map(|_| AxisTrace::with_capacity(ticks)).collect();
    let mut t_trace = Vec::with_capacity(ticks);
    let mut tick_times = Vec::with_capacity(ticks);
    // At most one landing per footstep and axis: reserved, so the loop never grows it.
    let mut landings = Vec::with_capacity(world.footsteps());
    let mut measured = [Measurement::default(); 2];
    let mut commands = [AxisCommand::default(); 2];
    let mut applied = [0.0; 2];
    let mut saturated_ticks = 0;
    let mut unsolved_ticks = 0;
    let mut outcome = Outcome::Survived;

    'ticks: for k in 0..ticks {
        let t = k as f64 * dt;
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            outcome = Outcome::Interrupted { time: t };
            break;
        }
        let started = Instant::now();
        for (axis, landing) in controller.land(t).into_iter().enumerate() {
            if let Some(landing) = landing {
                world.commit_step(axis, landing.step, landing.offset);
                landings.push(AxisLanding { time: t, axis, landing });
            }
        }
        for i in 0..axis_count {
            measured[i] = world.measure(i, t);
            match controller.step(i, k, t, &measured[i]) {
                Ok(cmd) => commands[i] = cmd,
                Err(_) => {
                    outcome = Outcome::Failed(Failure {
                        time: t,
                        reason: FailReason::Controller { axis: i },
                    });
                    break 'ticks;
                }
            }
            applied[i] = world.saturate(i, commands[i].cop_rate_cmd);
        }
        tick_times.push(started.elapsed().as_secs_f64() * 1e6);

        // Observe and record this tick before judging it, so the trace shows the failure.
        let view = |i: usize| {
            let (m, c) = (measured[i], commands[i]);
            let (support, cp_ref) = controller.reference(i, k);
            AxisTick {
                measurement: m,
                cp: m.x + m.xd / omega,
                pref: support.pref,
                cp_ref,
                pmin: support.pmin,
                pmax: support.pmax,
                a_ext: world.push_at(i, t),
                u0: c.u0,
                cop_rate_cmd: c.cop_rate_cmd,
                cop_rate_applied: applied[i],
                next_cop: c.next_cop,
                predicted_cop: controller.predicted_cop(i),
                status: c.status,
                source: c.source,
                iterations: c.iterations,
                solve_time_us: c.solve_time_us,
                primal_residual: c.primal_residual,
            }
        };
        // A 1-axis run fills the second slot with a copy it never exposes.
        let views = [view(0), view(axis_count - 1)];
        observer.on_tick(t, &views[..axis_count]);
        t_trace.push(t);
        for (trace, view) in traces.iter_mut().zip(&views[..axis_count]) {
            trace.push(view);
        }

        for (i, view) in views[..axis_count].iter().enumerate() {
            if !view.status.is_optimal() && config.controller.constraints == ConstraintMode::Soft {
                // A soft QP always has a solution; when the solver still misses it
                // (far from recoverable, the slacks make it ill-conditioned) the
                // controller's fallback command is applied and the run goes on,
                // to fail physically if it must.
                unsolved_ticks += 1;
            } else if !view.status.is_optimal() {
                outcome = Outcome::Failed(Failure {
                    time: t,
                    reason: FailReason::QpNotSolved {
                        axis: i,
                        status: view.status,
                    },
                });
                break 'ticks;
            }
            if (view.cop_rate_cmd - view.cop_rate_applied).abs() > 1e-12 {
                saturated_ticks += 1;
            }
        }

        if let Err(f) = world.advance(t, &applied[..axis_count]) {
            outcome = Outcome::Failed(f);
            break;
        }
    }

    RunResult {
        outcome,
        saturated_ticks,
        unsolved_ticks,
        max_sp_usage: world.max_sp_usage(),
        tick_time_us: Percentiles::of(&tick_times),
        t: t_trace,
        axes: traces,
        tick_times_us: tick_times,
        landings,
    }
}
