//! The multibody plant's state into the Foxglove robot log (DESIGN §8, §10):
//! [`MultibodyPlant::log_config`] names its contact points and feet, and
//! [`MultibodyPlant::fill_log_sample`] copies one instant into a record without
//! recomputing anything (after `step`, the plant's Data already holds the frame
//! placements of that instant).

use poise_log::{ContactSample, FootSample, RobotLayout, RobotLogConfig, RobotSample};

use super::plant::MultibodyPlant;

impl MultibodyPlant {
    /// [`RobotLogConfig`] defaults for this plant and the URDF its Model came from:
    /// contact points named `link/i` (feet) or `link` (other points), feet by link.
    pub fn log_config(&self, urdf: &str) -> RobotLogConfig {
        let mut seen = vec![0usize; self.feet().len()];
        let names = self
            .contacts()
            .iter()
            .enumerate()
            .map(|(i, c)| match c.foot {
                Some(k) => {
                    seen[k] += 1;
                    format!("{}/{}", self.feet()[k].link, seen[k] - 1)
                }
                None => format!("point{i}"),
            })
            .collect();
        let feet = self.feet().iter().map(|f| f.link.clone()).collect();
        RobotLogConfig::new(urdf, names, feet)
    }

    /// Copies the current instant into `sample` (allocation-free): link placements,
    /// joint positions, velocities and applied torques, COM, per-point forces, foot
    /// and overall COPs, the non-foot-contact flag.
    pub fn fill_log_sample(&self, layout: &RobotLayout, sample: &mut RobotSample) {
        let nv = self.model().nv;
        let v0 = nv - self.actuated();
        sample.t = self.time();
        // The generalised torque on each dof: zero on the base, the applied
        // (saturated) torque on the actuated dofs.
        let tau = self.applied_torque();
        let effort = |i: usize| {
            if i >= v0 {
                tau.get(i - v0).copied().unwrap_or(0.0)
            } else {
                0.0
            }
        };
        sample.set_kinematics(
            layout,
            self.data(),
            self.q().as_slice(),
            Some(self.v().as_slice()),
            None,
        );
        layout.fill_efforts(&mut sample.joint_effort, effort);
        let (com, vel, acc) = (self.com(), self.com_velocity(), self.com_acceleration());
        sample.com = [com.x, com.y, com.z];
        sample.com_velocity = [vel.x, vel.y, vel.z];
        sample.com_acceleration = [acc.x, acc.y, acc.z];
        for (slot, c) in sample.contacts.iter_mut().zip(self.contacts()) {
            *slot = ContactSample {
                position: [c.position.x, c.position.y, c.position.z],
                force: [c.force.x, c.force.y, c.force.z],
            };
        }
        for (k, slot) in sample.feet.iter_mut().enumerate() {
            let normal: f64 = self
                .contacts()
                .iter()
                .filter(|c| c.foot == Some(k))
                .map(|c| c.normal_force)
                .sum();
            let cop = self.foot_cops().get(k).copied().flatten().unwrap_or_default();
            *slot = FootSample {
                cop: [cop.x, cop.y, cop.z],
                normal_force: normal,
            };
        }
        let cop = self.cop().unwrap_or_default();
        sample.cop = [cop.x, cop.y, cop.z];
        sample.non_foot_contact = self.non_foot_contact();
    }
}
