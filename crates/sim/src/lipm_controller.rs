//! The controller side of DESIGN §5's closed loop: one [`Mpc`] per axis, the
//! scenario's references sampled on the MPC grid, and the formulation's command
//! rule (for E clip: the CTM's COP clipped into SP(t_{k+1})). Allocation-free per
//! tick. The in-process runner and the controller process of the IPC split both
//! use it.

use poise_mpc_core::{CommandSource, Measurement, Mpc, Output, Preview, QpStatus, StepError, Timeline};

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
        let (n, dt, clip, objective) = (self.n, self.dt, self.scheme.clips(), self.objective);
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
        let cmd = a.mpc.step(m, &preview)?;
        let cop_rate_cmd = if clip {
            // DESIGN §5 "E clip": the CTM's COP clipped into SP(t_{k+1}).
            let p_cmd = cmd.next_cop.clamp(tl.pmin[k + 1], tl.pmax[k + 1]);
            (p_cmd - m.p) / dt
        } else {
            cmd.cop_rate
        };
        Ok(AxisCommand {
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
