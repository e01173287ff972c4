//! The plant side of DESIGN §5's closed loop: one exact LIPM per axis, its push,
//! its support polygon, the COP actuator's saturation and the failure rules that are
//! judged at every 1 ms plant step. The in-process runner and the plant process of
//! the IPC split both drive a `LipmWorld`, so their traces are the same by
//! construction.

use poise_mpc_core::{FootstepPlan, Measurement};

use crate::disturbance::Disturbance;
use crate::lipm_plant::LipmPlant;
use crate::runner::{FailReason, Failure, RunConfig, RunError};
use crate::scenario::Scenario;

/// One axis of the world.
#[derive(Debug, Clone)]
struct WorldAxis {
    plant: LipmPlant,
    push: Disturbance,
    plan: FootstepPlan,
}

/// The plants, pushes and rules of one run.
#[derive(Debug, Clone)]
pub struct LipmWorld {
    axes: Vec<WorldAxis>,
    dt: f64,
    substeps: usize,
    sp_tolerance: f64,
    max_tracking_error: f64,
    max_sp_usage: f64,
}

impl LipmWorld {
    /// Every axis at rest on its initial COP reference; missing pushes are none.
    pub fn new(scenario: &Scenario, pushes: &[Disturbance], config: &RunConfig) -> Result<Self, RunError> {
        scenario.validate()?;
        if pushes.len() > scenario.axes.len() {
            return Err(RunError::PushCount {
                got: pushes.len(),
                axes: scenario.axes.len(),
            });
        }
        for p in pushes {
            p.validate()?;
        }
        config.validate()?;
        let axes = scenario
            .axes
            .iter()
            .enumerate()
            .map(|(i, plan)| {
                let start = plan.support_at(0.0).pref;
                WorldAxis {
                    plant: LipmPlant {
                        x: start,
                        p: start,
                        ..LipmPlant::new(&config.controller.params, config.controller.pd_max)
                    },
                    push: pushes.get(i).cloned().unwrap_or(Disturbance::None),
                    plan: plan.clone(),
                }
            })
            .collect();
        Ok(Self {
            axes,
            dt: config.controller.params.dt,
            substeps: config.substeps,
            sp_tolerance: config.rules.sp_tolerance,
            max_tracking_error: config.rules.max_tracking_error,
            max_sp_usage: 0.0,
        })
    }

    pub fn axis_count(&self) -> usize {
        self.axes.len()
    }

    /// Footsteps of all axes' plans.
    pub fn footsteps(&self) -> usize {
        self.axes.iter().map(|a| a.plan.positions.len()).sum()
    }

    /// Moves footstep `step` of `axis` and every later one by `offset`
    /// ([`FootstepPlan::commit_step`]): a foot that landed off its nominal place.
    pub fn commit_step(&mut self, axis: usize, step: usize, offset: f64) {
        self.axes[axis].plan.commit_step(step, offset);
    }

    /// The push on `axis` at time t.
    pub fn push_at(&self, axis: usize, t: f64) -> f64 {
        self.axes[axis].push.accel_at(t)
    }

    /// What the controller measures on `axis` at tick time t (DESIGN §5: the real
    /// acceleration, push included, and the real COP).
    pub fn measure(&self, axis: usize, t: f64) -> Measurement {
        self.axes[axis].plant.measure(self.push_at(axis, t))
    }

    /// The COP actuator: the command saturated to ±pd_max.
    pub fn saturate(&self, axis: usize, pd_cmd: f64) -> f64 {
        self.axes[axis].plant.saturate(pd_cmd)
    }

    /// Largest |p* − SP centre| / SP half-width seen so far over all plant steps.
    pub fn max_sp_usage(&self) -> f64 {
        self.max_sp_usage
    }

    /// Integrates one control period from tick time t with the applied (saturated)
    /// COP rates, judging the failure rules after every plant step.
    pub fn advance(&mut self, t: f64, applied: &[f64]) -> Result<(), Failure> {
        let h = self.dt / self.substeps as f64;
        for s in 0..self.substeps {
            let ts = t + s as f64 * h;
            let t_end = t + (s + 1) as f64 * h;
            for (i, (a, &pd)) in self.axes.iter_mut().zip(applied).enumerate() {
                a.plant.advance(pd, a.push.accel_at(ts), h);
                let sp = a.plan.support_at(t_end);
                let (x, cop) = (a.plant.x, a.plant.p);
                let half = 0.5 * (sp.pmax - sp.pmin);
                if half > 0.0 {
                    self.max_sp_usage = self.max_sp_usage.max((cop - 0.5 * (sp.pmax + sp.pmin)).abs() / half);
                }
                let fail = |reason| Err(Failure { time: t_end, reason });
                if !(x.is_finite() && a.plant.xd.is_finite() && cop.is_finite())
                    || (x - sp.pref).abs() > self.max_tracking_error
                {
                    return fail(FailReason::Diverged {
                        axis: i,
                        x,
                        pref: sp.pref,
                    });
                }
                if cop < sp.pmin - self.sp_tolerance || cop > sp.pmax + self.sp_tolerance {
                    return fail(FailReason::CopOutsideSupport {
                        axis: i,
                        cop,
                        pmin: sp.pmin,
                        pmax: sp.pmax,
                    });
                }
            }
        }
        Ok(())
    }
}
