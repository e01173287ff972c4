//! The controller side of DESIGN §5's closed loop: one [`Mpc`] per axis, the
//! scenario's references sampled on the MPC grid, and the formulation's command
//! rule (for E clip: the CTM's COP clipped into SP(t_{k+1})). Allocation-free per
//! tick. The in-process runner and the controller process of the IPC split both
//! use it.

use poise_mpc_core::{CommandSource, Measurement, Mpc, Output, Preview, QpStatus, StepError, TickProgress, Timeline};

use crate::runner::{RunConfig, RunError};
use crate::scenario::Scenario;
use crate::scheme::Scheme;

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
    ticks: usize,
}

impl LipmController {
    /// Builds every axis's MPC and samples its references for `scenario.duration`.
    pub fn new(scenario: &Scenario, config: &RunConfig) -> Result<Self, RunError> {
        scenario.validate()?;
        let p = config.params;
        let ticks = (scenario.duration / p.dt).round() as usize;
        let axes = scenario
            .axes
            .iter()
            .map(|plan| {
                Ok(ControllerAxis {
                    mpc: Mpc::new(config.mpc_config())?,
                    timeline: plan.sample(p.dt, ticks + p.n + 1, p.omega()),
                    k: 0,
                    measurement: Measurement::default(),
                })
            })
            .collect::<Result<Vec<_>, RunError>>()?;
        Ok(Self {
            axes,
            scheme: config.scheme,
            objective: config.objective,
            dt: p.dt,
            n: p.n,
            ticks,
        })
    }

    pub fn axis_count(&self) -> usize {
        self.axes.len()
    }

    /// Ticks in the scenario (duration / T).
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The references of `axis` on the MPC grid (t_i = i T).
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
        let k = k.min(last);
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
