//! A footstep plan seen by the footstep-adapting MPC (DESIGN §14): which footsteps are
//! still to come, who owns each side of the support over the horizon, each adapted
//! step's reachability box, and the commit of a step where it landed.

use crate::plan::footsteps::{capture_point_back, FootstepPlan};
use crate::problem::{Output, SteppingPreview, SupportOwner, ADAPTED_STEPS};

/// The reachability of a step along one axis: bounds on c_j − c_{j−1}, the step from
/// the foot before it. `mirrored`: a step in the negative direction has the bounds
/// (−max, −min) — the lateral axis, where a left step goes left by at least `min` and
/// a right step right, so the legs never cross.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepReach {
    pub min: f64,
    pub max: f64,
    pub mirrored: bool,
}

impl StepReach {
    /// G1-sized sagittal reach: 0.25 m back to 0.35 m forward.
    pub fn sagittal() -> Self {
        Self {
            min: -0.25,
            max: 0.35,
            mirrored: false,
        }
    }

    /// G1-sized lateral reach: feet 0.10 to 0.40 m apart.
    pub fn lateral() -> Self {
        Self {
            min: 0.10,
            max: 0.40,
            mirrored: true,
        }
    }

    /// The bounds on a step of nominal length `d`, widened to hold `d` (a nominal plan
    /// outside the box is the plan's, not the QP's, to answer for).
    pub fn bounds(&self, d: f64) -> (f64, f64) {
        let (lo, hi) = if self.mirrored && d < 0.0 {
            (-self.max, -self.min)
        } else {
            (self.min, self.max)
        };
        (lo.min(d), hi.max(d))
    }
}

/// The nominal plan over one horizon, in the buffers a [`SteppingPreview`] borrows.
#[derive(Debug, Clone, PartialEq)]
pub struct SteppingTimeline {
    pub pref: Vec<f64>,
    /// The capture-point reference of the nominal plan (filled by
    /// [`FootstepPlan::cp_reference_into`] for an MPC that tracks the CP).
    pub cp_ref: Vec<f64>,
    pub pmin: Vec<f64>,
    pub pmax: Vec<f64>,
    pub lower_owner: Vec<SupportOwner>,
    pub upper_owner: Vec<SupportOwner>,
    /// Bounds on δ₁ and δ₂ − δ₁ (see [`SteppingPreview::reach`]).
    pub reach: [Option<(f64, f64)>; ADAPTED_STEPS],
    /// The plan's indices of the adapted steps.
    pub steps: [Option<usize>; ADAPTED_STEPS],
    /// The change cost's anchor ([`SteppingPreview::anchor`]); the caller's to set.
    pub anchor: [f64; ADAPTED_STEPS],
}

impl SteppingTimeline {
    /// Room for a horizon of `n` stages.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            pref: Vec::with_capacity(n),
            cp_ref: Vec::with_capacity(n),
            pmin: Vec::with_capacity(n),
            pmax: Vec::with_capacity(n),
            lower_owner: Vec::with_capacity(n),
            upper_owner: Vec::with_capacity(n),
            reach: [None; ADAPTED_STEPS],
            steps: [None; ADAPTED_STEPS],
            anchor: [0.0; ADAPTED_STEPS],
        }
    }

    /// The preview of an MPC tracking the COP reference.
    pub fn preview(&self) -> SteppingPreview<'_> {
        self.preview_for(Output::Cop)
    }

    /// The preview of an MPC tracking `objective`: the CP reference for
    /// [`Output::Cp`], the COP reference otherwise.
    pub fn preview_for(&self, objective: Output) -> SteppingPreview<'_> {
        let reference = match objective {
            Output::Cp => &self.cp_ref,
            _ => &self.pref,
        };
        SteppingPreview {
            reference,
            pmin: &self.pmin,
            pmax: &self.pmax,
            lower_owner: &self.lower_owner,
            upper_owner: &self.upper_owner,
            reach: self.reach,
            anchor: self.anchor,
        }
    }
}

impl FootstepPlan {
    /// The index of the last foot to have landed at `t`: c_0 before the first step
    /// lands, c_{j+1} from the double support of cycle j on.
    pub fn landed_at(&self, t: f64) -> usize {
        let last = self.positions.len() - 1;
        if t < self.initial_double_support {
            return 0;
        }
        let cycle = self.single_support + self.double_support;
        let since = t - self.initial_double_support;
        let j = ((since + 1e-12) / cycle).floor() as usize;
        if j >= last {
            return last;
        }
        let phase = since - j as f64 * cycle;
        if phase < self.single_support - 1e-12 {
            j
        } else {
            j + 1
        }
    }

    /// The feet owning the lower and upper support side at `s`, the adapted steps
    /// being the two after `landed`.
    fn owners_at(&self, s: f64, landed: usize) -> (SupportOwner, SupportOwner) {
        // Feet after the second adapted step move with it: committing step j moves
        // every later foot by its offset (`commit_step`).
        let owner = |j: usize| match j.checked_sub(landed + 1) {
            Some(m) => SupportOwner::Step(m.min(ADAPTED_STEPS - 1)),
            None => SupportOwner::Fixed,
        };
        let c = &self.positions;
        let last = c.len() - 1;
        if s < self.initial_double_support {
            return (SupportOwner::Fixed, SupportOwner::Fixed);
        }
        let cycle = self.single_support + self.double_support;
        let since = s - self.initial_double_support;
        let j = ((since + 1e-12) / cycle).floor() as usize;
        let pair = |a: usize, b: usize| {
            if c[a] <= c[b] {
                (owner(a), owner(b))
            } else {
                (owner(b), owner(a))
            }
        };
        if j >= last {
            return match self.final_stance {
                Some(_) if last > 0 => pair(last - 1, last),
                _ => (owner(last), owner(last)),
            };
        }
        let phase = since - j as f64 * cycle;
        if phase < self.single_support - 1e-12 {
            (owner(j), owner(j))
        } else {
            pair(j, j + 1)
        }
    }

    /// The horizon of an MPC tick at `t`: stages t + dt, …, t + n dt of the nominal
    /// plan, the owners of their support sides, and the reach of the two steps after
    /// the last landed foot. A stage's support is the intersection of the supports
    /// just before and at its time, so that the COP's linear path between stages
    /// stays in the support the plant judges it on (at a touchdown: the stance foot). Reuses `out`'s buffers (no allocation once they hold n).
    pub fn stepping_into(&self, t: f64, dt: f64, n: usize, reach: &StepReach, out: &mut SteppingTimeline) {
        let landed = self.landed_at(t);
        for v in [&mut out.pref, &mut out.pmin, &mut out.pmax] {
            v.clear();
        }
        out.lower_owner.clear();
        out.upper_owner.clear();
        for i in 1..=n {
            let s = t + i as f64 * dt;
            let support = self.support_at(s);
            let (mut lo_owner, mut up_owner) = self.owners_at(s, landed);
            // The COP moves linearly between stages, so stage i's COP ends the segment
            // before it and starts the one after: it must lie in the support of both.
            // That differs from SP(s) at a touchdown, where the foot lands at s and the
            // segment before is still single support.
            let (mut pmin, mut pmax) = (support.pmin, support.pmax);
            let before = self.support_at(s - Self::JUST_BEFORE);
            let (before_lo, before_up) = self.owners_at(s - Self::JUST_BEFORE, landed);
            if before.pmin.max(pmin) <= before.pmax.min(pmax) {
                if before.pmin > pmin {
                    (pmin, lo_owner) = (before.pmin, before_lo);
                }
                if before.pmax < pmax {
                    (pmax, up_owner) = (before.pmax, before_up);
                }
            }
            out.pref.push(support.pref);
            out.pmin.push(pmin);
            out.pmax.push(pmax);
            out.lower_owner.push(lo_owner);
            out.upper_owner.push(up_owner);
        }
        for m in 0..ADAPTED_STEPS {
            let j = landed + 1 + m;
            let step = (j < self.positions.len()).then_some(j);
            out.steps[m] = step;
            out.reach[m] = step.map(|j| {
                let d = self.positions[j] - self.positions[j - 1];
                let (lo, hi) = reach.bounds(d);
                (lo - d, hi - d)
            });
        }
    }

    /// The capture-point reference at t + dt, …, t + n dt into `out.cp_ref`: the
    /// bounded solution of ξ̇ = ω (ξ − pref) of [`crate::capture_point_reference`],
    /// integrated backward on the dt grid from a standstill after the walk ends, and
    /// at most [`Self::CP_LOOKAHEAD`] / ω beyond the horizon (the influence of what
    /// lies further decays as e^{−ω s}: below 2·10⁻⁹ of it). No allocation once
    /// `out.cp_ref` holds n.
    pub fn cp_reference_into(&self, t: f64, dt: f64, n: usize, omega: f64, out: &mut SteppingTimeline) {
        let to_end = ((self.end_of_walk() - t) / dt).ceil().max(0.0) as usize + 1;
        let cap = n + (Self::CP_LOOKAHEAD / (omega * dt)).ceil() as usize;
        let last = to_end.clamp(n, cap.max(n));
        let decay = (-omega * dt).exp();
        out.cp_ref.clear();
        out.cp_ref.resize(n, 0.0);
        let mut b = self.support_at(t + last as f64 * dt).pref;
        let mut xi = b;
        if last <= n {
            out.cp_ref[last - 1] = xi;
        }
        for i in (1..last).rev() {
            let a = self.support_at(t + i as f64 * dt).pref;
            xi = capture_point_back(a, b, xi, omega, dt, decay);
            if i <= n {
                out.cp_ref[i - 1] = xi;
            }
            b = a;
        }
    }

    /// ω times the look-ahead beyond the horizon of [`Self::cp_reference_into`].
    pub const CP_LOOKAHEAD: f64 = 20.0;

    /// How far before a stage [`Self::stepping_into`] looks for the support of the
    /// segment that ends there, s (well below any phase length, above round-off).
    pub const JUST_BEFORE: f64 = 1e-7;

    /// Moves footstep `j` and every later one by `offset` (the step landed off its
    /// nominal place; the rest of the plan keeps its steps relative to it). A final
    /// stance on both feet moves with it, or, when `j` is the last foot, only on
    /// that foot's side.
    pub fn commit_step(&mut self, j: usize, offset: f64) {
        let last = self.positions.len() - 1;
        if j > last || offset == 0.0 {
            return;
        }
        for c in &mut self.positions[j..] {
            *c += offset;
        }
        if let Some(f) = &mut self.final_stance {
            if j < last || last == 0 {
                f.pref += offset;
                f.pmin += offset;
                f.pmax += offset;
            } else {
                // The last foot's side of the hull moves; the other foot stays.
                if self.positions[last] >= self.positions[last - 1] {
                    f.pmax += offset;
                } else {
                    f.pmin += offset;
                }
                f.pref = (f.pref + 0.5 * offset).clamp(f.pmin.min(f.pmax), f.pmax.max(f.pmin));
            }
        }
    }
}
