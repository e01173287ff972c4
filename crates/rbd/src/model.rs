//! `Model`: the immutable constants of a multibody tree (Pinocchio `multibody/model.hpp`,
//! DESIGN §7). Built once from URDF, shared read-only; every per-call buffer lives
//! in [`crate::Data`].
//!
//! Indexing is Pinocchio's: joint 0 is the universe, joints are numbered in
//! depth-first order so `parent < child`, and `inertias[i]` is the body carried by
//! joint i with every fixed-jointed link merged into it.

use nalgebra::{DVector, Vector3};

use crate::joint::JointKind;
use crate::spatial::{Inertia, Se3};

/// One joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    pub name: String,
    pub kind: JointKind,
    /// Parent joint index (0 = universe; the universe is its own parent).
    pub parent: usize,
    /// Placement of this joint's frame in its parent joint's frame at q = 0.
    pub placement: Se3,
    pub idx_q: usize,
    pub idx_v: usize,
}

impl JointModel {
    pub fn nq(&self) -> usize {
        self.kind.nq()
    }
    pub fn nv(&self) -> usize {
        self.kind.nv()
    }
}

/// What created a frame (Pinocchio `FrameType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameKind {
    /// A moving joint's frame.
    Joint,
    /// A URDF fixed joint (merged into its parent body).
    FixedJoint,
    /// A URDF link (feet, hands, sensor links: name contact points here).
    Body,
}

/// A named frame rigidly attached to a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub name: String,
    pub kind: FrameKind,
    pub parent_joint: usize,
    /// Placement in the parent joint's frame.
    pub placement: Se3,
}

/// How the URDF root link is attached to the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseKind {
    /// A free-flyer joint `root_joint` between world and root link.
    Floating,
    /// The root link is welded to the world.
    Fixed,
}

/// Where each velocity-space reference frame expresses a frame quantity
/// (Pinocchio `ReferenceFrame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// In the frame itself.
    Local,
    /// Spatial quantity in world coordinates (linear part at the world origin).
    World,
    /// At the frame origin, with world axes.
    LocalWorldAligned,
}

/// Immutable multibody model.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    pub nq: usize,
    pub nv: usize,
    /// Joints, index 0 the universe.
    pub joints: Vec<JointModel>,
    /// Body inertia of each joint in its frame; `inertias[0]` holds links welded to
    /// the world and is ignored by the dynamics and the COM, as in Pinocchio.
    pub inertias: Vec<Inertia>,
    pub frames: Vec<Frame>,
    pub gravity: Vector3<f64>,
    pub lower_position_limit: DVector<f64>,
    pub upper_position_limit: DVector<f64>,
    pub velocity_limit: DVector<f64>,
    pub effort_limit: DVector<f64>,
}

impl Model {
    /// Number of joints including the universe.
    pub fn njoints(&self) -> usize {
        self.joints.len()
    }
    /// Index of a joint by name.
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    /// Index of a frame by name, preferring a link (body) frame when a joint shares it.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name && f.kind == FrameKind::Body)
            .or_else(|| self.frames.iter().position(|f| f.name == name))
    }
    /// Sum of the body masses carried by moving joints.
    pub fn total_mass(&self) -> f64 {
        self.inertias.iter().skip(1).map(|i| i.mass).sum()
    }
    /// Joint indices from `joint` up to (excluding) the universe.
    pub(crate) fn support(&self, joint: usize) -> impl Iterator<Item = usize> + '_ {
        let mut j = joint;
        std::iter::from_fn(move || {
            if j == 0 {
                None
            } else {
                let out = j;
                j = self.joints[j].parent;
                Some(out)
            }
        })
    }
}
