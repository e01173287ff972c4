//! Planning: footstep plans and their support polygons, and the offline planner that
//! solves one long horizon.

pub(crate) mod footsteps;
pub(crate) mod planner;
pub(crate) mod stepping;

pub use footsteps::{
    capture_point_back, capture_point_reference, capture_point_reference_into, FootstepPlan, Stance, Support, Timeline,
};
pub use planner::{plan, Plan, PlannerConfig, PlannerError, MAX_CONDENSED_STEPS};
pub use stepping::{StepReach, SteppingTimeline};
