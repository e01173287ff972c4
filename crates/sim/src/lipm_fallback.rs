//! What the LIPM plant commands on its own once its controller is lost (DESIGN §8):
//! the controller's last plan continued, then a capture-point balance law.
//!
//! The plant knows its own state and the scenario (the footsteps, hence the support
//! polygon and the COP and capture-point references of every instant), but not the
//! controller's model. So it first follows the COP the controller last predicted
//! ([`CopPlan`], up to [`PLAN_TICKS`] control periods, carried by every command),
//! steering the real COP onto each planned sample by the time it is due. Past the
//! plan, or at once without one, the capture point ξ = x + ẋ/ω is driven to the
//! scenario's reference ξ_ref by the COP (the DCM tracking law,
//! Englsberger et al. 2015):
//!
//! p_des = p_ref + (1 + k/ω)(ξ − ξ_ref),  which gives  ξ̇ − ξ̇_ref = −k (ξ − ξ_ref),
//!
//! with k = ω, p_des clamped into the support of now and of [`LEAD`] ahead (so the COP
//! is already on the next stance foot when a double support ends), a margin inside it,
//! and reached at the actuator's rate limit. The law allocates nothing.

use poise_mpc_core::{Measurement, Params, Timeline};

/// Control periods of the controller's predicted COP that each command carries.
pub const PLAN_TICKS: usize = 20;

/// How far ahead the support is looked at, s: the COP crosses a 0.1 m half-foot in
/// 0.05 s at the 2 m/s rate limit.
pub const LEAD: f64 = 0.06;

/// Fraction of the support's half-width kept free on each side.
const MARGIN: f64 = 0.2;

/// The COP a controller predicted at tick `tick` for t_{tick+1}, …, t_{tick+len}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CopPlan {
    pub tick: usize,
    pub len: usize,
    pub cop: [f64; PLAN_TICKS],
}

impl CopPlan {
    /// The first `PLAN_TICKS` samples of `predicted` (the MPC's predicted COP from
    /// t_{tick+1}).
    pub fn from_prediction(tick: usize, predicted: &[f64]) -> Self {
        let len = predicted.len().min(PLAN_TICKS);
        let mut cop = [0.0; PLAN_TICKS];
        cop[..len].copy_from_slice(&predicted[..len]);
        Self { tick, len, cop }
    }
}

/// Which part of the fallback commanded a COP rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FallbackPhase {
    /// The controller's last plan, continued.
    Plan,
    /// The capture-point balance law.
    CapturePoint,
}

/// The fallback law of one plant (every axis). See the module documentation.
#[derive(Debug, Clone)]
pub struct LossFallback {
    omega: f64,
    pd_max: f64,
    dt: f64,
    plans: [Option<CopPlan>; 2],
}

impl LossFallback {
    /// For the LIPM of `params` with the actuator's rate limit `pd_max`.
    pub fn new(params: &Params, pd_max: f64) -> Self {
        Self {
            omega: params.omega(),
            pd_max,
            dt: params.dt,
            plans: [None; 2],
        }
    }

    /// Starts the fallback of `axis` from the controller's last plan (None: the
    /// capture-point law at once).
    pub fn start(&mut self, axis: usize, plan: Option<CopPlan>) {
        if let Some(slot) = self.plans.get_mut(axis) {
            *slot = plan.filter(|p| p.len > 0 && p.cop[..p.len].iter().all(|c| c.is_finite()));
        }
    }

    /// The COP rate commanded to `axis` at time t, for its state `m` and its scenario
    /// timeline `tl` (sampled at the control period).
    pub fn cop_rate(&self, axis: usize, t: f64, m: &Measurement, tl: &Timeline) -> (f64, FallbackPhase) {
        let limit = |rate: f64| rate.clamp(-self.pd_max, self.pd_max);
        if let Some(plan) = self.plans.get(axis).copied().flatten() {
            // The first planned sample not yet due: t_{tick+1+j} > t.
            let j = ((t / self.dt).floor() as usize).saturating_sub(plan.tick);
            if j < plan.len {
                let due = (plan.tick + 1 + j) as f64 * self.dt;
                let left = (due - t).max(1e-3);
                return (limit((plan.cop[j] - m.p) / left), FallbackPhase::Plan);
            }
        }
        if tl.is_empty() {
            return (0.0, FallbackPhase::CapturePoint);
        }
        let last = tl.len() - 1;
        let at = |time: f64| ((time / self.dt).round().max(0.0) as usize).min(last);
        let (k, ahead) = (at(t), at(t + LEAD));
        let xi = m.x + m.xd / self.omega;
        let error = xi - tl.cp_ref[k];
        let desired = tl.pref[k] + 2.0 * error;
        // The support of now and of LEAD ahead: the stance foot when a double support
        // ends within LEAD, the current support otherwise.
        let (mut lo, mut hi) = (tl.pmin[k].max(tl.pmin[ahead]), tl.pmax[k].min(tl.pmax[ahead]));
        if lo > hi {
            (lo, hi) = (tl.pmin[k], tl.pmax[k]);
        }
        let margin = MARGIN * 0.5 * (hi - lo);
        let target = desired.clamp(lo + margin, hi - margin);
        (limit((target - m.p) / self.dt), FallbackPhase::CapturePoint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Disturbance, LipmWorld, RunConfig, Scenario};

    /// walk-10s with no controller after t0: the fallback alone (from the nominal
    /// state at t0, no plan) walks and stands to the end of a 12 s run without a
    /// failure of the world's rules, also after a 6 m/s² impulse of 0.05 s at 3 s (8 fails).
    #[test]
    fn the_capture_point_law_alone_keeps_the_lipm_up_for_ten_seconds() {
        let scenario = Scenario::walk_10s();
        let config = RunConfig::default();
        let params = config.controller.params;
        let h = params.dt / config.substeps as f64;
        let mut step_config = config;
        step_config.controller.params.dt = h;
        step_config.substeps = 1;
        let tl = scenario.axes[0].sample(params.dt, 1500, params.omega());
        for push in [Disturbance::None, Disturbance::impulse(3.0, 6.0)] {
            let mut world = LipmWorld::new(&scenario, std::slice::from_ref(&push), &step_config).unwrap();
            let mut fallback = LossFallback::new(&params, config.controller.pd_max);
            fallback.start(0, None);
            for step in 0..12_000 {
                let t = step as f64 * h;
                let m = world.measure(0, t);
                let (rate, phase) = fallback.cop_rate(0, t, &m, &tl);
                assert_eq!(phase, FallbackPhase::CapturePoint);
                let applied = world.saturate(0, rate);
                if let Err(f) = world.advance(t, &[applied]) {
                    panic!("{push:?}: the fallback let the LIPM fail: {f:?}");
                }
            }
        }
    }

    #[test]
    fn a_plan_is_followed_sample_by_sample_then_handed_to_the_law() {
        let params = Params::default();
        let mut predicted = [0.0; 30];
        for (i, p) in predicted.iter_mut().enumerate() {
            *p = 0.001 * (i + 1) as f64;
        }
        let mut fallback = LossFallback::new(&params, 2.0);
        fallback.start(0, Some(CopPlan::from_prediction(100, &predicted)));
        let tl = poise_mpc_core::FootstepPlan::walk_10s().sample(params.dt, 1500, params.omega());
        let m = Measurement::default();
        // Halfway to t_101, the COP at 0 is steered to the plan's 1 mm by then.
        let (rate, phase) = fallback.cop_rate(0, 1.005, &m, &tl);
        assert_eq!(phase, FallbackPhase::Plan);
        assert!((rate - 0.001 / 0.005).abs() < 1e-9, "{rate}");
        // The 20th sample is the last one followed.
        assert_eq!(fallback.cop_rate(0, 1.195, &m, &tl).1, FallbackPhase::Plan);
        assert_eq!(fallback.cop_rate(0, 1.205, &m, &tl).1, FallbackPhase::CapturePoint);
        // A plan with a non-finite sample is not followed at all.
        predicted[3] = f64::NAN;
        fallback.start(0, Some(CopPlan::from_prediction(100, &predicted)));
        assert_eq!(fallback.cop_rate(0, 1.005, &m, &tl).1, FallbackPhase::CapturePoint);
    }
}
