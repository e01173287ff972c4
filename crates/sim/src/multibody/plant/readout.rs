//! What the plant reports: its model and state, the last step's torques and
//! accelerations, the per-point contact forces, the feet's and the overall COP, the
//! COM and the IMU readings. Read-only; every value was computed by the last `step`
//! or `reset`.

use nalgebra::{DVector, Vector3};
use poise_rbd::{Data, Force, Model};

use super::{Foot, MultibodyPlant};
use crate::multibody::contact::{ContactForce, ContactParams};
use crate::multibody::terrain::Terrain;

impl MultibodyPlant {
    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Rigid-body data at the current state: `o_m_i` (joint placements), `o_m_f`
    /// (frame placements), `v` (joint velocities, LOCAL); `a_gf` and `ddq` are the
    /// last step's accelerations.
    pub fn data(&self) -> &Data {
        &self.data
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Configuration (Pinocchio layout: base position, quaternion xyzw, joints).
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }
    /// Velocity (base linear and angular in the base frame, then joint rates).
    pub fn v(&self) -> &DVector<f64> {
        &self.v
    }
    /// The last step's generalised acceleration.
    pub fn ddq(&self) -> &DVector<f64> {
        &self.ddq
    }
    /// The last step's torques after saturation (per actuated dof).
    pub fn applied_torque(&self) -> &DVector<f64> {
        &self.tau_applied
    }
    /// Number of actuated dofs (the length of `step`'s torque vector).
    pub fn actuated(&self) -> usize {
        self.model.nv - self.v0
    }
    /// First velocity index of the actuated dofs (6 with a floating base).
    pub fn actuated_offset(&self) -> usize {
        self.v0
    }
    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }
    /// The contact law in use.
    pub fn contact_params(&self) -> &ContactParams {
        &self.params
    }
    /// λ_max of the contact points' inverse inertia `J M⁻¹ Jᵀ` (1/kg) at the neutral
    /// posture: `1/λ_max` is the lightest mass a contact force can push.
    pub fn contact_mobility(&self) -> f64 {
        self.mobility
    }
    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    /// Per-point contact state and force, in [`ContactGeometry`](crate::multibody::ContactGeometry) order (feet first).
    pub fn contacts(&self) -> &[ContactForce] {
        &self.contacts
    }
    /// The feet, in [`ContactGeometry`](crate::multibody::ContactGeometry) order.
    pub fn feet(&self) -> &[Foot] {
        &self.feet
    }
    /// Each foot's centre of pressure (world), `None` when it carries no load.
    pub fn foot_cops(&self) -> &[Option<Vector3<f64>>] {
        &self.foot_cop
    }
    /// The normal load foot `foot` carries (sum over its points; 0 for an unknown
    /// foot), N: what a foot force sensor reads.
    pub fn foot_load(&self, foot: usize) -> f64 {
        self.contacts
            .iter()
            .filter(|c| c.foot == Some(foot))
            .map(|c| c.normal_force)
            .sum()
    }
    /// The ground's wrench on foot `foot` about its frame's origin, in that frame,
    /// `[force; torque]` (what a six-axis sensor in the ankle reads; zero for an
    /// unknown foot).
    pub fn foot_wrench(&self, foot: usize) -> Force {
        let Some(f) = self.feet.get(foot) else {
            return Force::zeros();
        };
        let m = &self.data.o_m_f[f.frame];
        let (mut force, mut torque) = (Vector3::zeros(), Vector3::zeros());
        for c in self.contacts.iter().filter(|c| c.foot == Some(foot)) {
            force += c.force;
            torque += (c.position - m.translation).cross(&c.force);
        }
        let rt = m.rotation.transpose();
        poise_rbd::spatial::join(&(rt * force), &(rt * torque))
    }

    /// The overall centre of pressure over all feet.
    pub fn cop(&self) -> Option<Vector3<f64>> {
        self.cop
    }
    /// A link that is not a foot touches the terrain (a contact point on it, or its
    /// origin below the surface).
    pub fn non_foot_contact(&self) -> bool {
        self.non_foot_contact
    }
    /// Centre of mass (world).
    pub fn com(&self) -> Vector3<f64> {
        self.com
    }
    /// COM velocity (world).
    pub fn com_velocity(&self) -> Vector3<f64> {
        self.com_vel
    }
    /// COM acceleration (world). Floating base: Newton's law with the current
    /// contact and push forces, exact at this instant; fixed base: the backward
    /// difference of the COM velocity over the last step.
    pub fn com_acceleration(&self) -> Vector3<f64> {
        self.com_acc
    }
    /// Sum of the contact forces (world).
    pub fn total_contact_force(&self) -> Vector3<f64> {
        self.contacts.iter().map(|c| c.force).sum()
    }
    /// The IMU frame index.
    pub fn imu_frame(&self) -> usize {
        self.imu.0
    }
    /// Specific force at the IMU (its frame) from the last step's dynamics (m/s²).
    pub fn imu_specific_force(&self) -> Vector3<f64> {
        self.imu_specific_force
    }
}
