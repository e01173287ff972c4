//! The gait schedule of a biped walk (DESIGN §11): which feet are in contact, which
//! one swings, from where to where, and the per-axis COP references of the same walk
//! for the MPC (through [`axis_plans`], so the LIPM benchmark and the humanoid walk
//! share one timeline).
//!
//! Timeline, as in walk-10s (DESIGN §5): double support on the initial feet for
//! `initial_double_support`; then for each step j = 1..M a single support of
//! `single_support` on the stance foot while the other foot swings to `steps[j-1]`,
//! and a double support of `double_support` that shifts the weight onto it. Feet
//! alternate, starting with the foot that is not `first_stance`.

use poise_mpc_core::{ConfigError, FootstepPlan};

use crate::footsteps::{axis_plans, axis_plans_into, StepTiming};
use crate::swing::SwingTrajectory;

/// A foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// Both feet, in index order.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// 0 for the left foot, 1 for the right one.
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// The other foot.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// What the gait does at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Both feet on the ground (initial, between steps, and standing at the end).
    Double,
    /// Step `step` (1-based): `stance` carries the robot while the other foot swings.
    Single {
        stance: Side,
        step: usize,
        t0: f64,
        t1: f64,
    },
}

/// A biped footstep plan with fixed timing.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitPlan {
    /// Initial ground position (x, y) of each foot, indexed by [`Side::index`], m.
    pub initial: [[f64; 2]; 2],
    /// The foot that carries the first single support.
    pub first_stance: Side,
    /// Touch-down places of the swinging feet, in order, m.
    pub steps: Vec<[f64; 2]>,
    pub timing: StepTiming,
    /// Half the sole's length and width, m (the SP of the MPC).
    pub foot_half_size: [f64; 2],
}

/// A gait plan that cannot be walked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    #[error("non-finite foot position in the gait plan")]
    NonFinite,
    #[error("step timing and foot size must be finite and > 0 (initial double support >= weight shift >= 0)")]
    BadTiming,
}

impl GaitPlan {
    /// `steps` steps of `length` straight ahead with the feet `width` apart, the right
    /// foot carrying the first single support, then one closing step that brings the
    /// trailing foot beside the leading one, so the robot ends standing on both feet.
    pub fn straight(steps: usize, length: f64, width: f64, timing: StepTiming, foot_half_size: [f64; 2]) -> Self {
        let half = 0.5 * width;
        let y = |side: Side| if side == Side::Left { half } else { -half };
        let first_stance = Side::Right;
        let mut list: Vec<[f64; 2]> = Vec::with_capacity(steps + 1);
        let mut swing = first_stance.other();
        for j in 1..=steps {
            list.push([length * j as f64, y(swing)]);
            swing = swing.other();
        }
        if steps > 0 {
            list.push([length * steps as f64, y(swing)]);
        }
        Self {
            initial: [[0.0, half], [0.0, -half]],
            first_stance,
            steps: list,
            timing,
            foot_half_size,
        }
    }

    /// Becomes a copy of `other`, reusing the step list's buffer (no allocation while
    /// it has room).
    pub fn assign(&mut self, other: &GaitPlan) {
        self.initial = other.initial;
        self.first_stance = other.first_stance;
        self.steps.clear();
        self.steps.extend_from_slice(&other.steps);
        self.timing = other.timing;
        self.foot_half_size = other.foot_half_size;
    }

    /// Checks positions, timing and sizes.
    pub fn validate(&self) -> Result<(), GaitError> {
        let finite = |p: &[f64; 2]| p.iter().all(|x| x.is_finite());
        if !self.initial.iter().all(finite) || !self.steps.iter().all(finite) {
            return Err(GaitError::NonFinite);
        }
        let t = &self.timing;
        let positive = [
            t.single_support,
            t.double_support,
            self.foot_half_size[0],
            self.foot_half_size[1],
        ];
        let initial_ok = t.initial_double_support.is_finite()
            && t.initial_double_support >= 0.0
            && (0.0..=t.initial_double_support).contains(&t.weight_shift);
        if !(initial_ok && positive.iter().all(|x| x.is_finite() && *x > 0.0)) {
            return Err(GaitError::BadTiming);
        }
        Ok(())
    }

    fn cycle(&self) -> f64 {
        self.timing.single_support + self.timing.double_support
    }

    /// The foot that swings in step `j` (1-based).
    pub fn swing_foot(&self, j: usize) -> Side {
        if j % 2 == 1 {
            self.first_stance.other()
        } else {
            self.first_stance
        }
    }

    /// Time at which the last double support ends and standing begins, s.
    pub fn end_of_walk(&self) -> f64 {
        self.timing.initial_double_support + self.steps.len() as f64 * self.cycle()
    }

    /// The phase at time `t`.
    pub fn phase_at(&self, t: f64) -> Phase {
        let since = t - self.timing.initial_double_support;
        // `since < 0` or NaN: before the first step.
        if since.is_nan() || since < 0.0 || t >= self.end_of_walk() {
            return Phase::Double;
        }
        let j = (since / self.cycle()).floor() as usize + 1;
        let j = j.min(self.steps.len());
        let t0 = self.timing.initial_double_support + (j - 1) as f64 * self.cycle();
        let t1 = t0 + self.timing.single_support;
        if t < t1 {
            Phase::Single {
                stance: self.swing_foot(j).other(),
                step: j,
                t0,
                t1,
            }
        } else {
            Phase::Double
        }
    }

    /// Which feet touch the ground at `t`, by [`Side::index`].
    pub fn contacts_at(&self, t: f64) -> [bool; 2] {
        match self.phase_at(t) {
            Phase::Double => [true, true],
            Phase::Single { stance, .. } => {
                let mut c = [false, false];
                c[stance.index()] = true;
                c
            }
        }
    }

    /// Where `side` last touched down before step `j` began (its lift-off place in
    /// step j), m.
    fn place_before(&self, side: Side, j: usize) -> [f64; 2] {
        (1..j)
            .rev()
            .find(|&i| self.swing_foot(i) == side)
            .map_or(self.initial[side.index()], |i| self.steps[i - 1])
    }

    /// The planned ground position of `side` at `t`: where it stands, or, while it
    /// swings, where it will land.
    pub fn foot_target(&self, side: Side, t: f64) -> [f64; 2] {
        let since = t - self.timing.initial_double_support;
        if since.is_nan() || since < 0.0 || self.steps.is_empty() {
            return self.initial[side.index()];
        }
        // Steps begun by t (a step begins at its single support).
        let begun = ((since / self.cycle()).floor() as usize + 1).min(self.steps.len());
        self.place_before(side, begun + 1)
    }

    /// The swing at `t`, if a foot is swinging: that foot and its trajectory from its
    /// lift-off place to its touch-down place, both at height `ground`, with `apex`.
    pub fn swing_at(&self, t: f64, ground: f64, apex: f64) -> Option<(Side, SwingTrajectory)> {
        let Phase::Single { stance, step, t0, t1 } = self.phase_at(t) else {
            return None;
        };
        let side = stance.other();
        let from = self.place_before(side, step);
        let to = self.steps[step - 1];
        Some((
            side,
            SwingTrajectory {
                liftoff: nalgebra::Vector3::new(from[0], from[1], ground),
                touchdown: nalgebra::Vector3::new(to[0], to[1], ground),
                t0,
                duration: t1 - t0,
                apex,
                hold: 0.2,
                replanned: None,
            },
        ))
    }

    /// Every touch-down: foot, time, place.
    pub fn touchdowns(&self) -> impl Iterator<Item = (Side, f64, [f64; 2])> + '_ {
        (1..=self.steps.len()).map(move |j| {
            let t = self.timing.initial_double_support + (j - 1) as f64 * self.cycle() + self.timing.single_support;
            (self.swing_foot(j), t, self.steps[j - 1])
        })
    }

    /// The same walk as per-axis COP references and support polygons for the MPC.
    pub fn axis_plans(&self) -> Result<Vec<FootstepPlan>, ConfigError> {
        let first = self.first_stance;
        let initial = [self.initial[first.index()], self.initial[first.other().index()]];
        axis_plans(initial, &self.steps, self.timing, self.foot_half_size)
    }

    /// [`GaitPlan::axis_plans`] into `out`, reusing its buffers.
    pub fn axis_plans_into(&self, out: &mut [FootstepPlan; 2]) -> Result<(), ConfigError> {
        let first = self.first_stance;
        let initial = [self.initial[first.index()], self.initial[first.other().index()]];
        axis_plans_into(initial, &self.steps, self.timing, self.foot_half_size, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk() -> GaitPlan {
        GaitPlan::straight(10, 0.2, 0.24, StepTiming::default(), [0.085, 0.035])
    }

    #[test]
    fn feet_alternate_and_the_walk_closes_on_both_feet() {
        let g = walk();
        assert_eq!(g.steps.len(), 11);
        let sides: Vec<Side> = g.touchdowns().map(|(s, _, _)| s).collect();
        for w in sides.windows(2) {
            assert_ne!(w[0], w[1]);
        }
        let (l, r) = (g.foot_target(Side::Left, 100.0), g.foot_target(Side::Right, 100.0));
        assert_eq!(l[0], r[0]);
        assert_eq!(l[0], 2.0);
        assert!((l[1] - r[1] - 0.24).abs() < 1e-15);
        assert_eq!(g.end_of_walk(), 1.0 + 11.0 * 0.8);
    }

    #[test]
    fn one_foot_swings_in_single_support_only() {
        let g = walk();
        assert_eq!(g.contacts_at(0.5), [true, true]);
        // Step 1 (1.0–1.6 s): the right foot stands, the left one swings.
        assert_eq!(g.contacts_at(1.3), [false, true]);
        assert_eq!(g.contacts_at(1.7), [true, true]);
        assert_eq!(g.contacts_at(2.1), [true, false]);
        assert!(g.swing_at(1.7, 0.0, 0.05).is_none());
        let (side, swing) = g.swing_at(1.3, 0.0, 0.05).unwrap();
        assert_eq!(side, Side::Left);
        assert_eq!((swing.liftoff.x, swing.touchdown.x), (0.0, 0.2));
        // Step 3: the left foot again, from 0.2 to 0.6.
        let (side, swing) = g.swing_at(2.9, 0.0, 0.05).unwrap();
        assert_eq!(side, Side::Left);
        assert!((swing.liftoff.x - 0.2).abs() < 1e-15 && (swing.touchdown.x - 0.6).abs() < 1e-15);
        assert!((swing.t0 - 2.6).abs() < 1e-12 && (swing.duration - 0.6).abs() < 1e-12);
    }

    #[test]
    fn the_mpc_support_polygon_is_the_stance_foot_in_single_support() {
        let g = walk();
        let axes = g.axis_plans().unwrap();
        for j in 1..=g.steps.len() {
            let t = 1.0 + (j - 1) as f64 * 0.8 + 0.3;
            let Phase::Single { stance, .. } = g.phase_at(t) else {
                panic!("single support at {t}")
            };
            let foot = g.foot_target(stance, t);
            for (axis, (&c, &h)) in foot.iter().zip(&g.foot_half_size).enumerate() {
                let sp = axes[axis].support_at(t);
                assert!((sp.pmin - (c - h)).abs() < 1e-12, "step {j} axis {axis}");
                assert!((sp.pmax - (c + h)).abs() < 1e-12, "step {j} axis {axis}");
            }
        }
    }

    #[test]
    fn bad_plans_are_rejected() {
        let mut g = walk();
        g.steps[3][0] = f64::NAN;
        assert_eq!(g.validate(), Err(GaitError::NonFinite));
        let mut g = walk();
        g.timing.single_support = 0.0;
        assert_eq!(g.validate(), Err(GaitError::BadTiming));
        assert_eq!(walk().validate(), Ok(()));
    }
}
