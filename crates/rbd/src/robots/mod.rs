//! The robots poise ships: each vendored URDF (`crates/rbd/robots/`, licences beside
//! them) with what a controller and a plant need to know about it beyond the URDF —
//! its feet (the link that carries each sole and the sole's contact points in that
//! link's frame), the link carrying its IMU and a standing posture. The simulator's
//! contact points, the whole-body controller's foot rectangles, the Python wheel's
//! `Robot.builtin` and the CLI's `--robot` all read these, so they describe one robot.

use nalgebra::{DVector, Vector3};

use crate::{neutral, BaseKind, JointKind, Model, UrdfError};

const G1_URDF: &str = include_str!("../../robots/g1_29dof_rev_1_0.urdf");
const SOLO12_URDF: &str = include_str!("../../robots/solo12.urdf");
const SIMPLE_HUMANOID_URDF: &str = include_str!("../../robots/simple_humanoid.urdf");

/// A vendored robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Robot {
    /// Unitree G1, 29 dof, rev 1.0 (`g1_29dof_rev_1_0.urdf`).
    #[cfg_attr(feature = "clap", value(name = "g1", alias = "g1_29dof_rev_1_0"))]
    G1,
    /// Solo12 quadruped (example-robot-data).
    #[cfg_attr(feature = "clap", value(name = "solo12"))]
    Solo12,
    /// simple_humanoid (example-robot-data), no foot geometry of its own.
    #[cfg_attr(feature = "clap", value(name = "simple_humanoid"))]
    SimpleHumanoid,
}

/// A foot: the link whose frame carries the sole, and its contact points in that
/// frame (m). For a flat sole the points are the sole rectangle's four corners, whose
/// convex hull is the foot's support polygon.
#[derive(Debug, Clone, PartialEq)]
pub struct Foot {
    /// URDF link name.
    pub link: &'static str,
    /// Contact points in the link frame (m).
    pub points: Vec<Vector3<f64>>,
}

/// The sole rectangle of G1's `*_ankle_roll_link`: the URDF's four collision spheres
/// on each foot have centres at x = −0.05 m (heel) / 0.12 m (toe), y = ±0.025 m /
/// ±0.03 m, z = −0.03 m and radius 0.005 m, so the corners sit on the sphere
/// bottoms, z = −0.035 m.
const G1_SOLE: [[f64; 3]; 4] = [
    [-0.05, 0.025, -0.035],
    [-0.05, -0.025, -0.035],
    [0.12, 0.03, -0.035],
    [0.12, -0.03, -0.035],
];

/// simple_humanoid's URDF has no foot geometry, so we choose a 0.25 × 0.12 m sole
/// 0.1 m below each ankle-roll link origin, 5 cm behind to 20 cm ahead.
const SIMPLE_HUMANOID_SOLE: [[f64; 3]; 4] = [
    [-0.05, 0.06, -0.1],
    [-0.05, -0.06, -0.1],
    [0.2, 0.06, -0.1],
    [0.2, -0.06, -0.1],
];

impl Robot {
    /// Every vendored robot.
    pub const ALL: [Robot; 3] = [Robot::G1, Robot::Solo12, Robot::SimpleHumanoid];

    /// The name the CLI and Python use (`g1`, `solo12`, `simple_humanoid`).
    pub fn name(&self) -> &'static str {
        match self {
            Robot::G1 => "g1",
            Robot::Solo12 => "solo12",
            Robot::SimpleHumanoid => "simple_humanoid",
        }
    }

    /// The URDF text.
    pub fn urdf(&self) -> &'static str {
        match self {
            Robot::G1 => G1_URDF,
            Robot::Solo12 => SOLO12_URDF,
            Robot::SimpleHumanoid => SIMPLE_HUMANOID_URDF,
        }
    }

    /// The floating-base model.
    pub fn model(&self) -> Result<Model, UrdfError> {
        self.model_with(BaseKind::Floating)
    }

    /// The model with the given base.
    pub fn model_with(&self, base: BaseKind) -> Result<Model, UrdfError> {
        Model::from_urdf_str(self.urdf(), base)
    }

    /// The feet, left before right for the bipeds (G1, simple_humanoid: the four sole
    /// corners each); Solo12: one point per foot at the `*_FOOT` link origin (the
    /// URDF's feet are meshes; the origin is the centre of the foot ball, so the point
    /// sinks by its radius, ≈ 1.7 cm, below the drawn foot: a geometric offset, not
    /// dynamics).
    pub fn feet(&self) -> Vec<Foot> {
        let sole = |link, corners: &[[f64; 3]; 4]| Foot {
            link,
            points: corners.iter().map(|c| Vector3::new(c[0], c[1], c[2])).collect(),
        };
        match self {
            Robot::G1 => vec![
                sole("left_ankle_roll_link", &G1_SOLE),
                sole("right_ankle_roll_link", &G1_SOLE),
            ],
            Robot::Solo12 => ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
                .into_iter()
                .map(|link| Foot {
                    link,
                    points: vec![Vector3::zeros()],
                })
                .collect(),
            Robot::SimpleHumanoid => vec![
                sole("l_ankle", &SIMPLE_HUMANOID_SOLE),
                sole("r_ankle", &SIMPLE_HUMANOID_SOLE),
            ],
        }
    }

    /// The link carrying the IMU (G1's `imu_in_pelvis`; the base link otherwise).
    pub fn imu_link(&self) -> &'static str {
        match self {
            Robot::G1 => "imu_in_pelvis",
            Robot::Solo12 | Robot::SimpleHumanoid => "base_link",
        }
    }

    /// The joints a standing posture sets away from zero: G1 with slightly bent knees
    /// (hip −0.2, knee 0.4, ankle −0.2 rad keep the soles level), Solo12 in its usual
    /// crouch (HFE ±0.8, KFE ∓1.6), simple_humanoid none.
    pub fn standing_joints(&self) -> &'static [(&'static str, f64)] {
        match self {
            Robot::G1 => &[
                ("left_hip_pitch_joint", -0.2),
                ("right_hip_pitch_joint", -0.2),
                ("left_knee_joint", 0.4),
                ("right_knee_joint", 0.4),
                ("left_ankle_pitch_joint", -0.2),
                ("right_ankle_pitch_joint", -0.2),
            ],
            Robot::Solo12 => &[
                ("FL_HFE", 0.8),
                ("FR_HFE", 0.8),
                ("HL_HFE", -0.8),
                ("HR_HFE", -0.8),
                ("FL_KFE", -1.6),
                ("FR_KFE", -1.6),
                ("HL_KFE", 1.6),
                ("HR_KFE", 1.6),
            ],
            Robot::SimpleHumanoid => &[],
        }
    }

    /// The standing posture ([`Robot::standing_joints`], every joint clamped into its
    /// limits), base at the origin with identity orientation.
    pub fn standing(&self, model: &Model) -> DVector<f64> {
        let mut q = neutral(model);
        for (name, value) in self.standing_joints() {
            if let Some(j) = model.joint_id(name) {
                q[model.joints[j].idx_q] = *value;
            }
        }
        for j in &model.joints {
            if let JointKind::Revolute { .. } | JointKind::Prismatic { .. } = j.kind {
                let (lo, hi) = (model.lower_position_limit[j.idx_q], model.upper_position_limit[j.idx_q]);
                q[j.idx_q] = q[j.idx_q].clamp(lo, hi);
            }
        }
        q
    }
}

impl std::fmt::Display for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A robot name that is not one of [`Robot::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown robot `{0}` (g1, solo12, simple_humanoid)")]
pub struct UnknownRobot(pub String);

impl std::str::FromStr for Robot {
    type Err = UnknownRobot;
    /// The [`Robot::name`]s, and `g1_29dof_rev_1_0` (the URDF's own name) for G1.
    fn from_str(s: &str) -> Result<Robot, UnknownRobot> {
        match s {
            "g1" | "g1_29dof_rev_1_0" => Ok(Robot::G1),
            "solo12" => Ok(Robot::Solo12),
            "simple_humanoid" => Ok(Robot::SimpleHumanoid),
            other => Err(UnknownRobot(other.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_robot_loads_and_names_its_feet_and_imu_links() {
        for robot in Robot::ALL {
            let model = robot.model().unwrap();
            assert_eq!(robot.name().parse::<Robot>(), Ok(robot));
            for foot in robot.feet() {
                assert!(model.frame_id(foot.link).is_some(), "{robot}: no link {}", foot.link);
                assert!(!foot.points.is_empty());
            }
            assert!(model.frame_id(robot.imu_link()).is_some(), "{robot}: no IMU link");
            for (joint, _) in robot.standing_joints() {
                assert!(model.joint_id(joint).is_some(), "{robot}: no joint {joint}");
            }
            assert_eq!(robot.standing(&model).len(), model.nq);
        }
        assert!("atlas".parse::<Robot>().is_err());
    }
}
