//! Footstep plans and the references they imply (DESIGN §5 `walk-10s`, §6).
//!
//! A sagittal plan is a list of stance-foot centres c_0..c_M. After an initial
//! double support at c_0, each cycle j = 0..M−1 is a single support on c_j followed
//! by a double support in which the COP reference ramps linearly to c_{j+1}; then
//! the robot stands on c_M. The support polygon (SP) is the stance foot in single
//! support and the hull of both feet in double support.
//!
//! One `FootstepPlan` describes one axis. The sagittal walk-10s needs nothing more;
//! the lateral axis of a 2-D walk starts and ends on both feet side by side, which
//! the optional [`Stance`] overrides describe (see `poise_sim::scenario`).

use crate::error::ConfigError;

/// A sagittal footstep plan with fixed timing.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FootstepPlan {
    /// Stance foot centres c_0..c_M, m. The last one is where the robot stands.
    pub positions: Vec<f64>,
    /// Initial double support at c_0, s.
    pub initial_double_support: f64,
    /// Single-support duration, s.
    pub single_support: f64,
    /// Double-support duration, s.
    pub double_support: f64,
    /// Half the foot's extent along this axis, m (its half-length sagittally,
    /// half-width laterally).
    pub foot_half_length: f64,
    /// COP reference and SP before the first single support; `None` is the
    /// foot at c_0 (both feet side by side along this axis, as in walk-10s).
    #[serde(default)]
    pub initial_stance: Option<Stance>,
    /// With an `initial_stance`: over the last `initial_shift` seconds of the initial
    /// double support the reference ramps from that stance's `pref` to c_0 (the
    /// weight shift onto the first stance foot), the SP staying the initial one.
    /// 0 keeps the reference on the stance until the first single support.
    #[serde(default)]
    pub initial_shift: f64,
    /// COP reference and SP once the walk ends; `None` stands on c_M. When set, the
    /// last double support ramps the reference to this stance's `pref`.
    #[serde(default)]
    pub final_stance: Option<Stance>,
}

/// A double stance on both feet: the reference and the SP along one axis.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stance {
    pub pref: f64,
    pub pmin: f64,
    pub pmax: f64,
}

/// The COP reference and SP bounds at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    pub pref: f64,
    pub pmin: f64,
    pub pmax: f64,
}

impl FootstepPlan {
    /// Becomes a copy of `other`, reusing the position buffer (no allocation while it
    /// has room).
    pub fn assign(&mut self, other: &FootstepPlan) {
        self.positions.clear();
        self.positions.extend_from_slice(&other.positions);
        self.initial_double_support = other.initial_double_support;
        self.single_support = other.single_support;
        self.double_support = other.double_support;
        self.foot_half_length = other.foot_half_length;
        self.initial_stance = other.initial_stance;
        self.initial_shift = other.initial_shift;
        self.final_stance = other.final_stance;
    }

    /// DESIGN §5 `walk-10s`: 8 steps of 0.2 m, 0.6 s single and 0.2 s double
    /// support after 1 s of double support, standing at 1.6 m from 7.4 s.
    pub fn walk_10s() -> Self {
        Self::straight(8, 0.2)
    }

    /// `steps` steps of `length` in the walk-10s timing.
    pub fn straight(steps: usize, length: f64) -> Self {
        Self {
            positions: (0..=steps).map(|j| length * j as f64).collect(),
            initial_double_support: 1.0,
            single_support: 0.6,
            double_support: 0.2,
            foot_half_length: 0.12,
            initial_stance: None,
            initial_shift: 0.0,
            final_stance: None,
        }
    }

    /// The most steps [`FootstepPlan::walking_for`] makes (a walk of about 8 × 10⁴
    /// s; a plan that long is refused by its horizon, `Params::MAX_STEPS`).
    pub const MAX_WALKING_STEPS: usize = 100_000;

    /// The walk-10s pattern continued to fill `duration` seconds, keeping its final
    /// 2.6 s of standing (the 100 s plan of DESIGN §6 uses this); at least one step,
    /// at most [`FootstepPlan::MAX_WALKING_STEPS`] (a non-finite duration gets one
    /// or the most).
    pub fn walking_for(duration: f64) -> Self {
        let base = Self::walk_10s();
        let cycle = base.single_support + base.double_support;
        let standing = 10.0 - base.end_of_walk();
        let steps = ((duration - base.initial_double_support - standing) / cycle)
            .floor()
            .clamp(1.0, Self::MAX_WALKING_STEPS as f64) as usize;
        Self::straight(steps, 0.2)
    }

    /// Checks durations and sizes.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, value) in [
            ("single_support", self.single_support),
            ("double_support", self.double_support),
            ("foot_half_length", self.foot_half_length),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::NotPositive { name, value });
            }
        }
        for (name, value) in [
            ("initial_double_support", self.initial_double_support),
            ("initial_shift", self.initial_shift),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError::Negative { name, value });
            }
        }
        if self.positions.is_empty() || self.positions.iter().any(|p| !p.is_finite()) {
            return Err(ConfigError::NotPositive {
                name: "positions (count, finite)",
                value: self.positions.len() as f64,
            });
        }
        for (name, stance) in [
            ("initial_stance", self.initial_stance),
            ("final_stance", self.final_stance),
        ] {
            let Some(s) = stance else { continue };
            let finite = s.pref.is_finite() && s.pmin.is_finite() && s.pmax.is_finite();
            if !(finite && s.pmin <= s.pref && s.pref <= s.pmax) {
                return Err(ConfigError::BadStance { name });
            }
        }
        Ok(())
    }

    /// Time at which the last double support ends and standing begins.
    pub fn end_of_walk(&self) -> f64 {
        let cycles = self.positions.len().saturating_sub(1) as f64;
        self.initial_double_support + cycles * (self.single_support + self.double_support)
    }

    /// COP reference and SP at time t.
    pub fn support_at(&self, t: f64) -> Support {
        let h = self.foot_half_length;
        let c = &self.positions;
        let around = |p: f64| Support {
            pref: p,
            pmin: p - h,
            pmax: p + h,
        };
        let stance = |s: Stance| Support {
            pref: s.pref,
            pmin: s.pmin,
            pmax: s.pmax,
        };
        if t < self.initial_double_support {
            let Some(s) = self.initial_stance else {
                return around(c[0]);
            };
            let shift_start = self.initial_double_support - self.initial_shift;
            if self.initial_shift > 0.0 && t > shift_start {
                let f = ((t - shift_start) / self.initial_shift).min(1.0);
                return Support {
                    pref: s.pref + f * (c[0] - s.pref),
                    ..stance(s)
                };
            }
            return stance(s);
        }
        let cycle = self.single_support + self.double_support;
        let since = t - self.initial_double_support;
        // Small epsilon keeps grid instants on exact boundaries in the later phase.
        let j = ((since + 1e-12) / cycle).floor() as usize;
        if j + 1 >= c.len() {
            return self.final_stance.map_or_else(|| around(c[c.len() - 1]), stance);
        }
        let phase = since - j as f64 * cycle;
        if phase < self.single_support - 1e-12 {
            around(c[j])
        } else {
            let s = ((phase - self.single_support) / self.double_support).clamp(0.0, 1.0);
            let target = match self.final_stance {
                Some(f) if j + 2 == c.len() => f.pref,
                _ => c[j + 1],
            };
            Support {
                pref: c[j] + s * (target - c[j]),
                pmin: c[j].min(c[j + 1]) - h,
                pmax: c[j].max(c[j + 1]) + h,
            }
        }
    }

    /// Samples the plan at t_i = i dt for i = 0..samples.
    pub fn sample(&self, dt: f64, samples: usize, omega: f64) -> Timeline {
        let mut timeline = Timeline::with_capacity(dt, samples);
        self.sample_into(dt, samples, omega, &mut timeline);
        timeline
    }

    /// [`FootstepPlan::sample`] into `out`, reusing its buffers: no allocation when
    /// they hold `samples` already (a controller that re-plans between ticks).
    pub fn sample_into(&self, dt: f64, samples: usize, omega: f64, out: &mut Timeline) {
        out.dt = dt;
        out.pref.clear();
        out.pmin.clear();
        out.pmax.clear();
        for i in 0..samples {
            let s = self.support_at(i as f64 * dt);
            out.pref.push(s.pref);
            out.pmin.push(s.pmin);
            out.pmax.push(s.pmax);
        }
        capture_point_reference_into(&out.pref, dt, omega, &mut out.cp_ref);
    }
}

/// The bounded solution of d/dt xi = w (xi − pref), integrated backward from a
/// standstill at the last sample (xi = pref there). Exact for a pref that is linear
/// between samples: on [t0, t0 + h] with slope m, xi(t0) = a + m/w + (xi(t1) − b − m/w) e^{−w h}.
pub fn capture_point_reference(pref: &[f64], dt: f64, omega: f64) -> Vec<f64> {
    let mut xi = Vec::with_capacity(pref.len());
    capture_point_reference_into(pref, dt, omega, &mut xi);
    xi
}

/// [`capture_point_reference`] into `xi`, reusing its buffer.
pub fn capture_point_reference_into(pref: &[f64], dt: f64, omega: f64, xi: &mut Vec<f64>) {
    xi.clear();
    xi.resize(pref.len(), 0.0);
    let Some(&last) = pref.last() else { return };
    let decay = (-omega * dt).exp();
    let n = pref.len();
    xi[n - 1] = last;
    for i in (0..n - 1).rev() {
        xi[i] = capture_point_back(pref[i], pref[i + 1], xi[i + 1], omega, dt, decay);
    }
}

/// One step of that backward integration: ξ at a sample whose COP reference is `a`,
/// from ξ = `xi_next` one `dt` later where it is `b` (linear between), `decay` =
/// e^{−ω dt}.
pub fn capture_point_back(a: f64, b: f64, xi_next: f64, omega: f64, dt: f64, decay: f64) -> f64 {
    let m = (b - a) / dt;
    a + m / omega + (xi_next - b - m / omega) * decay
}

/// A plan sampled on the MPC grid: t_i = i dt.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    pub dt: f64,
    pub pref: Vec<f64>,
    pub pmin: Vec<f64>,
    pub pmax: Vec<f64>,
    /// Capture-point reference.
    pub cp_ref: Vec<f64>,
}

impl Timeline {
    /// An empty timeline with room for `samples` samples.
    pub fn with_capacity(dt: f64, samples: usize) -> Self {
        Self {
            dt,
            pref: Vec::with_capacity(samples),
            pmin: Vec::with_capacity(samples),
            pmax: Vec::with_capacity(samples),
            cp_ref: Vec::with_capacity(samples),
        }
    }

    pub fn len(&self) -> usize {
        self.pref.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pref.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_initial_weight_shift_ramps_the_reference_inside_the_initial_sp() {
        let mut plan = FootstepPlan::straight(2, 0.2);
        plan.initial_stance = Some(Stance {
            pref: -0.1,
            pmin: -0.3,
            pmax: 0.2,
        });
        plan.initial_shift = 0.4;
        assert_eq!(plan.validate(), Ok(()));
        // Before the ramp: the stance; through it: linear to c_0 = 0; the SP unchanged.
        assert_eq!(plan.support_at(0.5).pref, -0.1);
        let mid = plan.support_at(0.8);
        assert!((mid.pref - -0.05).abs() < 1e-12);
        assert_eq!((mid.pmin, mid.pmax), (-0.3, 0.2));
        assert!(plan.support_at(0.999_999).pref.abs() < 1e-5);
        // Without a shift the reference stays on the stance until the first step.
        plan.initial_shift = 0.0;
        assert_eq!(plan.support_at(0.999).pref, -0.1);
        plan.initial_shift = -1.0;
        assert!(plan.validate().is_err());
    }

    #[test]
    fn walk_10s_matches_design_section_5() {
        let plan = FootstepPlan::walk_10s();
        let at = |t: f64| plan.support_at(t);
        assert_eq!(
            at(0.5),
            Support {
                pref: 0.0,
                pmin: -0.12,
                pmax: 0.12
            }
        );
        // j = 2: single support on 0.4 from 2.6 to 3.2, then ramp to 0.6 until 3.4.
        let ss = at(2.9);
        assert!((ss.pref - 0.4).abs() < 1e-12 && (ss.pmin - 0.28).abs() < 1e-12);
        let ds = at(3.3);
        assert!((ds.pref - 0.5).abs() < 1e-9, "{ds:?}");
        assert!((ds.pmin - 0.28).abs() < 1e-12 && (ds.pmax - 0.72).abs() < 1e-12);
        assert!((plan.end_of_walk() - 7.4).abs() < 1e-12);
        let stand = at(8.0);
        assert!((stand.pref - 1.6).abs() < 1e-12 && (stand.pmin - 1.48).abs() < 1e-12);
        assert_eq!(FootstepPlan::walking_for(10.0), plan);
    }

    /// The CP reference satisfies its ODE: a fine check of d/dt xi = w (xi − pref)
    /// by central differences, and it ends at the standstill.
    #[test]
    fn capture_point_reference_solves_its_ode() {
        let plan = FootstepPlan::walk_10s();
        let omega = (9.81f64 / 1.05).sqrt();
        let dt = 0.001;
        let tl = plan.sample(dt, 10_001, omega);
        assert!((tl.cp_ref[10_000] - 1.6).abs() < 1e-12);
        for i in (1..10_000).step_by(7) {
            let d = (tl.cp_ref[i + 1] - tl.cp_ref[i - 1]) / (2.0 * dt);
            let rhs = omega * (tl.cp_ref[i] - tl.pref[i]);
            assert!((d - rhs).abs() < 2e-3, "t = {}: {d} vs {rhs}", i as f64 * dt);
        }
    }
}
