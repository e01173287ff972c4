//! The stack's contact logic and foot references (DESIGN §11, §14): which feet are
//! in stance (the gait schedule corrected by the measured loads), each swing foot's
//! trajectory and, with footstep adaptation, its re-targeting and the hold on the
//! MPC's next footstep; each stance foot's share of the commanded COP.

use nalgebra::{Vector2, Vector3};
use poise_rbd::spatial::join;
use poise_rbd::Se3;
use poise_wbc::{ContactSet, FootReference};

use super::{HumanoidStack, RobotState};
use crate::gait::{Phase, Side};
use crate::lipm_stepping::NextStep;
use crate::swing::SwingTrajectory;

/// Where a foot is in the stack's contact logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum FootState {
    /// On the ground, carrying the robot.
    Stance,
    /// Swinging in step `step` on `swing`, from the sole centre where it left (its
    /// touch-down height is set each tick from the stance sole's plane).
    Swing { step: usize, swing: SwingTrajectory },
    /// Past its planned touch-down without ground: descending from `from` at `t0`.
    Descending { from: Vector3<f64>, t0: f64 },
}

impl HumanoidStack {
    /// The contact logic of the module docs, and the swing references; `t` is gait
    /// time.
    pub(super) fn update_feet(&mut self, s: &RobotState<'_>, t: f64, ground: f64) {
        let phase = self.gait.phase_at(t);
        let frames = self.wbc.foot_frames();
        let adapting = self.mpc.stepping().is_some();
        for side in Side::BOTH {
            let k = side.index();
            let loaded = s.foot_force[k] > self.touchdown_force;
            let sole = self.data.o_m_f[frames[k]].act_point(&self.sole_center[k]);
            // The step this foot swings in, and whether its swing is in its second half.
            let (swinging, late_half, touchdown) = match phase {
                Phase::Single { stance, step, t0, t1 } if stance != side => (Some(step), t >= 0.5 * (t0 + t1), t1),
                _ => (None, false, t),
            };
            self.feet[k] = match swinging {
                // Touched down early in this step: stance until the step ends.
                Some(step) if self.landed_early[k] == step => FootState::Stance,
                Some(step) => match self.feet[k] {
                    FootState::Swing { step: current, swing } if current == step => {
                        // With adapted footsteps a foot lands early only once it has
                        // reached its aim: a foot that meets the ground on the way to
                        // a moved footstep (the body pitched toward it) scuffs, and
                        // swings on.
                        let may_land = if adapting {
                            t >= swing.horizontal_end()
                        } else {
                            late_half
                        };
                        if may_land && loaded {
                            self.landed_early[k] = step;
                            self.freeze_footstep(step, [sole.x, sole.y]);
                            if adapting {
                                // Footstep adaptation re-times the plan: the double
                                // support starts now, not at the planned touch-down.
                                let early = touchdown - t;
                                self.plan_t0 -= early;
                                self.mpc.advance_plan(early);
                            }
                            FootState::Stance
                        } else {
                            FootState::Swing { step, swing }
                        }
                    }
                    // A new swing begins where the foot is.
                    _ => match self.gait.swing_at(t, ground, self.swing_apex) {
                        Some((_, mut swing)) => {
                            swing.liftoff = sole;
                            FootState::Swing { step, swing }
                        }
                        None => FootState::Stance,
                    },
                },
                None => match self.feet[k] {
                    FootState::Stance => FootState::Stance,
                    FootState::Swing { .. } | FootState::Descending { .. } if loaded => FootState::Stance,
                    // Planned touch-down without ground: descend from the swing's end.
                    FootState::Swing { .. } => {
                        let last = &self.reference.feet[k].placement;
                        FootState::Descending {
                            from: last.act_point(&self.sole_center[k]),
                            t0: t,
                        }
                    }
                    state @ FootState::Descending { .. } => state,
                },
            };
            self.adapt_swing(k, t);
            if let Some(target) = self.foot_reference(side, t, ground) {
                self.reference.feet[k] = target;
            }
            let single = matches!(phase, Phase::Single { .. });
            self.reference.min_normal_force[k] = if single { self.single_support_min_force } else { 0.0 };
        }
        self.reference.contacts = match (self.feet[0] == FootState::Stance, self.feet[1] == FootState::Stance) {
            (true, true) => ContactSet::Both,
            (true, false) => ContactSet::Left,
            (false, true) => ContactSet::Right,
            // Both feet in the air is never planned; hold both.
            (false, false) => ContactSet::Both,
        };
    }

    /// The swing or descent reference of a foot that is not in stance. Blind: the
    /// ground is taken to be the plane of the other (stance) sole, so the foot
    /// lands parallel to that sole at that plane's height under its planned
    /// place. On flat ground that is level ground at the stance height; on a
    /// uniform slope it is the slope, which a level foot would meet on its edge.
    fn foot_reference(&self, side: Side, t: f64, ground: f64) -> Option<FootReference> {
        let k = side.index();
        let frames = self.wbc.foot_frames();
        let other = side.other().index();
        let stance = &self.data.o_m_f[frames[other]];
        let stance_sole = stance.act_point(&self.sole_center[other]);
        let normal = stance.rotation.column(2).into_owned();
        let plane_height = |x: f64, y: f64| {
            if normal.z > 0.5 {
                stance_sole.z - (normal.x * (x - stance_sole.x) + normal.y * (y - stance_sole.y)) / normal.z
            } else {
                ground
            }
        };
        let (position, velocity, acceleration) = match self.feet[k] {
            FootState::Stance => return None,
            FootState::Swing { mut swing, .. } => {
                swing.touchdown.z = plane_height(swing.touchdown.x, swing.touchdown.y);
                let w = swing.sample(t);
                (w.position, w.velocity, w.acceleration)
            }
            FootState::Descending { from, t0 } => {
                let v = Vector3::new(0.0, 0.0, -self.descent_speed);
                (from + v * (t - t0), v, Vector3::zeros())
            }
        };
        // The sole centre sits at `sole_center` in the foot frame.
        let rotation = stance.rotation;
        Some(FootReference {
            placement: Se3::new(rotation, position - rotation * self.sole_center[k]),
            velocity: join(&velocity, &Vector3::zeros()),
            acceleration: join(&acceleration, &Vector3::zeros()),
        })
    }

    /// Footstep adaptation (module docs): aims foot `k`'s swing at the MPC's next
    /// footstep, or, once too little of its horizontal motion is left, holds the MPC
    /// to the place the foot is aimed at.
    fn adapt_swing(&mut self, k: usize, t: f64) {
        let FootState::Swing { step, swing } = &mut self.feet[k] else {
            return;
        };
        let Some((c, adaptation)) = self.mpc.stepping_mut() else {
            return;
        };
        // The MPC's next foot must be this swing's (the same index in gait and plan).
        let (Some(x), Some(y)) = (c.next_step(0), c.next_step(1)) else {
            return;
        };
        if x.index != *step || y.index != *step || c.next_step_frozen(0) || c.next_step_frozen(1) {
            return;
        }
        let aim = |n: NextStep| {
            let follows = (n.place - n.nominal).abs() >= adaptation.aim_threshold;
            if follows {
                n.place
            } else {
                n.nominal
            }
        };
        let min_remaining = adaptation.min_swing_remaining;
        if swing.horizontal_end() - t < min_remaining || swing.retarget(t, [aim(x), aim(y)], min_remaining).is_err() {
            let aimed = [swing.touchdown.x, swing.touchdown.y];
            for (axis, n) in [x, y].into_iter().enumerate() {
                c.freeze_next_step(axis, aimed[axis] - n.nominal);
            }
        }
    }

    /// Holds the MPC's next footstep, step `step` of the gait, at `place` (x, y) (the
    /// foot landed there early); no effect without footstep adaptation.
    fn freeze_footstep(&mut self, step: usize, place: [f64; 2]) {
        let Some((c, _)) = self.mpc.stepping_mut() else {
            return;
        };
        for (axis, p) in place.into_iter().enumerate() {
            let next = c
                .next_step(axis)
                .filter(|n| n.index == step && !c.next_step_frozen(axis));
            if let Some(n) = next {
                c.freeze_next_step(axis, p - n.nominal);
            }
        }
    }

    /// DESIGN §11's "each stance foot's COP at the MPC's COP share": p_cmd is split
    /// along the segment between the stance soles' centres (the load share s the
    /// COM and angular-momentum tasks will realise), and the rest of p_cmd, off that
    /// segment, goes to both feet; each foot's reference is clamped to its sole.
    pub(super) fn share_cop(&mut self) {
        let corners = self.wbc.corners_world();
        let frames = self.wbc.foot_frames();
        let p = Vector2::new(self.cop_cmd[0], self.cop_cmd[1]);
        let center = |k: usize| self.data.o_m_f[frames[k]].act_point(&self.sole_center[k]).xy();
        let clamp_to_sole = |k: usize, r: Vector2<f64>| {
            let (mut lo, mut hi) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
            for c in &corners[k] {
                lo = lo.inf(&c.xy());
                hi = hi.sup(&c.xy());
            }
            r.sup(&lo).inf(&hi)
        };
        let contacts = self.reference.contacts;
        let (cl, cr) = (center(0), center(1));
        self.reference.cop = match (contacts.has(0), contacts.has(1)) {
            (true, true) => {
                let d = cl - cr;
                let share = ((p - cr).dot(&d) / d.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                let off = p - (cr + d * share);
                [Some(clamp_to_sole(0, cl + off)), Some(clamp_to_sole(1, cr + off))]
            }
            (true, false) => [Some(clamp_to_sole(0, p)), None],
            (false, true) => [None, Some(clamp_to_sole(1, p))],
            (false, false) => [None, None],
        };
    }

    /// The blind controller's ground: the height of the stance soles now.
    pub(super) fn stance_height(&self) -> f64 {
        let frames = self.wbc.foot_frames();
        let mut sum = 0.0;
        let mut count = 0.0;
        for side in Side::BOTH {
            let k = side.index();
            if self.feet[k] == FootState::Stance {
                sum += self.data.o_m_f[frames[k]].act_point(&self.sole_center[k]).z;
                count += 1.0;
            }
        }
        if count > 0.0 {
            sum / count
        } else {
            0.0
        }
    }
}
