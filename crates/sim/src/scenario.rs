//! Walking scenarios (DESIGN §5): one [`FootstepPlan`] per horizontal axis.
//!
//! `walk-10s` is the paper's sagittal benchmark. `walk-10s-2d` adds the lateral
//! sway of the same walk (feet at y = ±0.1 m, half-width 0.05 m), so that both
//! axes run. [`Scenario::from_footsteps`] builds either from a footstep list.

use poise_humanoid::{axis_plans, StepTiming};
use poise_mpc_core::{ConfigError, FootstepPlan};

/// A closed-loop scenario: what the robot is asked to do, and for how long.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scenario {
    pub name: String,
    /// Simulated duration, s.
    pub duration: f64,
    /// One plan per axis: `axes[0]` is x (the walking direction), `axes[1]`, if
    /// present, is y.
    pub axes: Vec<FootstepPlan>,
}

/// A footstep list that does not describe a walk.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("unknown scenario `{0}` (known: {known})", known = Scenario::NAMES.join(", "))]
    Unknown(String),
    #[error("duration must be finite and > 0, got {0}")]
    BadDuration(f64),
    #[error("duration {duration} s is longer than a run may be ({max} s: its trace would not fit in memory)")]
    TooLong { duration: f64, max: f64 },
    #[error("a scenario has one or two axes, got {0}")]
    AxisCount(usize),
    #[error(transparent)]
    Plan(#[from] ConfigError),
}

impl Scenario {
    /// The built-in scenarios, by name.
    pub const NAMES: [&'static str; 2] = ["walk-10s", "walk-10s-2d"];

    /// DESIGN §5 `walk-10s`: sagittal only, 10 s.
    pub fn walk_10s() -> Self {
        Self {
            name: "walk-10s".into(),
            duration: 10.0,
            axes: vec![FootstepPlan::walk_10s()],
        }
    }

    /// walk-10s with lateral sway: the same steps, alternating feet at y = ∓0.1 m
    /// (right foot first), foot half-width 0.05 m.
    pub fn walk_10s_2d() -> Self {
        let initial = [[0.0, -0.1], [0.0, 0.1]];
        let steps: Vec<[f64; 2]> = (1..=8)
            .map(|j| [0.2 * j as f64, if j % 2 == 0 { -0.1 } else { 0.1 }])
            .collect();
        let mut s = Self::from_footsteps(initial, &steps, StepTiming::default(), [0.12, 0.05], 10.0)
            .expect("walk-10s-2d is a valid walk");
        s.name = "walk-10s-2d".into();
        s
    }

    /// A built-in scenario by name.
    pub fn by_name(name: &str) -> Result<Self, ScenarioError> {
        match name {
            "walk-10s" => Ok(Self::walk_10s()),
            "walk-10s-2d" => Ok(Self::walk_10s_2d()),
            other => Err(ScenarioError::Unknown(other.into())),
        }
    }

    /// A 2-D walk from a footstep list, for axis-aligned rectangular feet
    /// ([`axis_plans`]): named `footsteps`, running `duration` seconds.
    pub fn from_footsteps(
        initial_feet: [[f64; 2]; 2],
        steps: &[[f64; 2]],
        timing: StepTiming,
        foot_half_size: [f64; 2],
        duration: f64,
    ) -> Result<Self, ScenarioError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(ScenarioError::BadDuration(duration));
        }
        Ok(Self {
            name: "footsteps".into(),
            duration,
            axes: axis_plans(initial_feet, steps, timing, foot_half_size)?,
        })
    }

    /// Only the sagittal axis of this scenario.
    pub fn sagittal(mut self) -> Self {
        self.axes.truncate(1);
        self
    }

    /// The longest run, s: 10⁶ MPC ticks at 100 Hz, a trace of about 400 MB.
    pub const MAX_DURATION: f64 = 10_000.0;

    /// Checks the duration (at most [`Scenario::MAX_DURATION`]) and every axis plan.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(ScenarioError::BadDuration(self.duration));
        }
        if self.duration > Self::MAX_DURATION {
            return Err(ScenarioError::TooLong {
                duration: self.duration,
                max: Self::MAX_DURATION,
            });
        }
        if !(1..=2).contains(&self.axes.len()) {
            return Err(ScenarioError::AxisCount(self.axes.len()));
        }
        for plan in &self.axes {
            plan.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The footstep builder reproduces walk-10s exactly on x, on the whole 1 ms grid.
    #[test]
    fn footstep_list_reproduces_walk_10s_on_x() {
        let two_d = Scenario::walk_10s_2d();
        let x = &two_d.axes[0];
        let reference = FootstepPlan::walk_10s();
        for i in 0..=11_000 {
            let t = i as f64 * 1e-3;
            let (a, b) = (x.support_at(t), reference.support_at(t));
            assert!(
                (a.pref - b.pref).abs() < 1e-12 && (a.pmin - b.pmin).abs() < 1e-12 && (a.pmax - b.pmax).abs() < 1e-12,
                "t = {t}: {a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn lateral_axis_sways_between_the_feet() {
        let y = &Scenario::walk_10s_2d().axes[1];
        let at = |t: f64| y.support_at(t);
        // Initial double support: centred, both feet.
        let s = at(0.5);
        assert!(s.pref.abs() < 1e-12 && (s.pmin + 0.15).abs() < 1e-12 && (s.pmax - 0.15).abs() < 1e-12);
        // First single support on the right foot, then on the left.
        let s = at(1.3);
        assert!((s.pref + 0.1).abs() < 1e-12 && (s.pmin + 0.15).abs() < 1e-12 && (s.pmax + 0.05).abs() < 1e-12);
        let s = at(2.1);
        assert!((s.pref - 0.1).abs() < 1e-12 && (s.pmin - 0.05).abs() < 1e-12);
        // Double support between them: the ramp's midpoint and both feet.
        let s = at(1.7);
        assert!(s.pref.abs() < 1e-9 && (s.pmax - 0.15).abs() < 1e-12 && (s.pmin + 0.15).abs() < 1e-12);
        // The last double support ramps to the centre, then stands on both feet.
        let s = at(7.3);
        assert!((s.pref - 0.05).abs() < 1e-9, "{s:?}");
        let s = at(9.0);
        assert!(s.pref.abs() < 1e-12 && (s.pmin + 0.15).abs() < 1e-12 && (s.pmax - 0.15).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert!(matches!(Scenario::by_name("moonwalk"), Err(ScenarioError::Unknown(_))));
        let e = Scenario::from_footsteps([[0.0; 2]; 2], &[], StepTiming::default(), [0.1, 0.05], f64::NAN);
        assert!(matches!(e, Err(ScenarioError::BadDuration(_))));
        let timing = StepTiming {
            single_support: -1.0,
            ..StepTiming::default()
        };
        let e = Scenario::from_footsteps([[0.0; 2]; 2], &[[0.2, 0.1]], timing, [0.1, 0.05], 5.0);
        assert!(matches!(e, Err(ScenarioError::Plan(_))));
        // Standing only: both feet all the time.
        let s =
            Scenario::from_footsteps([[0.0, -0.1], [0.0, 0.1]], &[], StepTiming::default(), [0.1, 0.05], 3.0).unwrap();
        let y = s.axes[1].support_at(2.0);
        assert!(y.pref.abs() < 1e-12 && (y.pmax - 0.15).abs() < 1e-12);
    }
}
