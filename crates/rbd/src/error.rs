//! Typed errors (DESIGN §9: bad input returns a typed error, never a panic).
//!
//! `UrdfError` is the construction stage (URDF text to `Model`); `DynamicsError`
//! is the per-call stage (wrong sizes, non-finite input) and leaves `Data` usable.

use thiserror::Error;

/// Why a URDF could not become a [`crate::Model`]; each variant names the element.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UrdfError {
    #[error("cannot read URDF: {0}")]
    Parse(String),
    #[error("duplicate link name `{0}`")]
    DuplicateLink(String),
    #[error("duplicate joint name `{0}`")]
    DuplicateJoint(String),
    #[error("joint `{joint}`: parent link `{link}` does not exist")]
    MissingParent { joint: String, link: String },
    #[error("joint `{joint}`: child link `{link}` does not exist")]
    MissingChild { joint: String, link: String },
    #[error("link `{link}` is the child of more than one joint (`{first}`, `{second}`)")]
    MultipleParents {
        link: String,
        first: String,
        second: String,
    },
    #[error("the kinematic graph has a cycle through link `{0}`")]
    Cycle(String),
    #[error("the URDF has several root links (`{0}`, `{1}`); a tree has one")]
    MultipleRoots(String, String),
    #[error("the URDF has no links")]
    Empty,
    #[error("joint `{joint}`: type `{kind}` is not supported inside the tree")]
    UnsupportedJoint { joint: String, kind: String },
    #[error("joint `{joint}`: {reason}")]
    BadJoint { joint: String, reason: String },
    #[error("link `{link}`: {reason}")]
    BadInertial { link: String, reason: String },
}

/// Why a rigid-body algorithm refused its input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DynamicsError {
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} is {rows}x{cols}, expected {er}x{ec}")]
    Shape {
        what: &'static str,
        rows: usize,
        cols: usize,
        er: usize,
        ec: usize,
    },
    #[error("frame index {0} does not exist")]
    UnknownFrame(usize),
    #[error("{0} contains a non-finite value")]
    NonFinite(&'static str),
    /// A free-flyer's quaternion or an unbounded joint's (cos θ, sin θ) in q is not of
    /// unit norm (within [`UNIT_NORM_TOLERANCE`]): the algorithms would silently scale
    /// rotations by it.
    #[error("q of joint {joint} has norm {norm} (its quaternion or (cos, sin) must have norm 1 within 1e-6)")]
    NotUnit { joint: usize, norm: f64 },
    #[error("articulated inertia of joint {0} is not positive definite")]
    Singular(usize),
}

/// How far from 1 the norm of a quaternion or (cos, sin) in q may be.
pub const UNIT_NORM_TOLERANCE: f64 = 1e-6;

/// `Ok` when `q` is a configuration of `model`: its length, finite values, and every
/// free-flyer quaternion and unbounded joint's (cos, sin) of unit norm.
pub fn check_configuration(model: &crate::Model, q: &nalgebra::DVector<f64>) -> Result<(), DynamicsError> {
    check_vec("q", model.nq, q)?;
    for (joint, j) in model.joints.iter().enumerate() {
        let unit = match j.kind {
            crate::JointKind::FreeFlyer => &q.as_slice()[j.idx_q + 3..j.idx_q + 7],
            crate::JointKind::RevoluteUnbounded { .. } => &q.as_slice()[j.idx_q..j.idx_q + 2],
            _ => continue,
        };
        let norm = unit.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > UNIT_NORM_TOLERANCE {
            return Err(DynamicsError::NotUnit { joint, norm });
        }
    }
    Ok(())
}

/// `Ok` when a length is the expected one, else [`DynamicsError::Dimension`].
pub fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), DynamicsError> {
    if expected == got {
        Ok(())
    } else {
        Err(DynamicsError::Dimension { what, expected, got })
    }
}

/// `Ok` when `x` has the expected length and only finite values.
pub fn check_vec(what: &'static str, expected: usize, x: &nalgebra::DVector<f64>) -> Result<(), DynamicsError> {
    check_len(what, expected, x.len())?;
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::NonFinite(what))
    }
}
