//! URDF (parsed by urdf-rs) to [`Model`], as Pinocchio's `buildModelFromUrdf`:
//! a depth-first walk from the single root link, child joints visited in name
//! order (urdfdom keeps joints in a sorted map, so Pinocchio's joint order is
//! this one); fixed joints merge the child link's inertia into the parent body
//! and keep the link as a frame. Everything is validated before use; bad content
//! is a [`UrdfError`] naming the element, never a panic (DESIGN §9).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

use crate::error::UrdfError;
use crate::joint::JointKind;
use crate::model::{BaseKind, Frame, FrameKind, JointModel, Model};
use crate::spatial::{Inertia, Se3};

impl Model {
    /// Load a URDF file.
    pub fn from_urdf(path: impl AsRef<Path>, base: BaseKind) -> Result<Model, UrdfError> {
        let text = std::fs::read_to_string(path.as_ref())
            .map_err(|e| UrdfError::Parse(format!("{}: {e}", path.as_ref().display())))?;
        Model::from_urdf_str(&text, base)
    }

    /// Build from URDF text.
    pub fn from_urdf_str(text: &str, base: BaseKind) -> Result<Model, UrdfError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse(e.to_string()))?;
        build(&robot, base)
    }
}

/// A URDF pose, if every figure is finite and the offset within [`MAX_OFFSET`].
fn pose(p: &urdf_rs::Pose) -> Option<Se3> {
    let (x, r) = (p.xyz.0, p.rpy.0);
    if x.iter().all(|v| v.is_finite() && v.abs() <= MAX_OFFSET) && r.iter().all(|v| v.is_finite()) {
        let rot = Rotation3::from_euler_angles(r[0], r[1], r[2]);
        Some(Se3::new(*rot.matrix(), Vector3::new(x[0], x[1], x[2])))
    } else {
        None
    }
}

fn inertial(link: &urdf_rs::Link) -> Result<Inertia, UrdfError> {
    let bad = |reason: &str| UrdfError::BadInertial {
        link: link.name.clone(),
        reason: reason.to_string(),
    };
    let i = &link.inertial;
    let m = i.mass.value;
    if !m.is_finite() || m < 0.0 {
        return Err(bad("mass must be finite and non-negative"));
    }
    if m > MAX_LINK_MASS {
        return Err(bad("mass is beyond 10⁶ kg (a unit error?)"));
    }
    let t = &i.inertia;
    let ic = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    if !ic.iter().all(|v| v.is_finite()) {
        return Err(bad("inertia tensor is not finite"));
    }
    if ic.iter().any(|v| v.abs() > MAX_LINK_INERTIA) {
        return Err(bad("inertia tensor is beyond 10¹² kg m² (a unit error?)"));
    }
    // A rigid body's principal moments are ≥ 0 and each at most the sum of the other
    // two (equality for a rod or a plate); the tolerance absorbs the rounding of the
    // figures a URDF is written with.
    let mut moments = ic.symmetric_eigenvalues();
    moments.as_mut_slice().sort_by(f64::total_cmp);
    let tolerance = INERTIA_TOLERANCE * ic.trace().abs();
    if moments[0] < -tolerance {
        return Err(bad(
            "inertia tensor is not positive semi-definite (a negative principal moment)",
        ));
    }
    if moments[2] > moments[0] + moments[1] + tolerance {
        return Err(bad(
            "principal moments violate the triangle inequality (the largest exceeds the sum of the others)",
        ));
    }
    let origin =
        pose(&i.origin).ok_or_else(|| bad("inertial origin is not finite, or farther than 1 km (a unit error?)"))?;
    Ok(Inertia {
        mass: m,
        lever: origin.translation,
        inertia: origin.rotation * ic * origin.rotation.transpose(),
    })
}

/// The heaviest link a URDF may have, kg.
pub const MAX_LINK_MASS: f64 = 1e6;
/// The largest inertia tensor component a URDF may give, kg m² (10⁶ kg at 1 km).
pub const MAX_LINK_INERTIA: f64 = 1e12;
/// The farthest a joint or an inertial origin may be from its parent, m: the
/// dynamics square and cube lengths, and 10³⁰⁸ overflows them.
pub const MAX_OFFSET: f64 = 1e3;
/// The slack of the inertia checks, relative to the tensor's trace.
pub const INERTIA_TOLERANCE: f64 = 1e-3;

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    children: HashMap<&'a str, Vec<usize>>,
    joints: Vec<JointModel>,
    inertias: Vec<Inertia>,
    frames: Vec<Frame>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    vel: Vec<f64>,
    eff: Vec<f64>,
    nq: usize,
    nv: usize,
}

fn build(robot: &urdf_rs::Robot, base: BaseKind) -> Result<Model, UrdfError> {
    if robot.links.is_empty() {
        return Err(UrdfError::Empty);
    }
    let mut links: HashMap<&str, &urdf_rs::Link> = HashMap::new();
    for l in &robot.links {
        if links.insert(l.name.as_str(), l).is_some() {
            return Err(UrdfError::DuplicateLink(l.name.clone()));
        }
    }
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    let mut names: HashMap<&str, ()> = HashMap::new();
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        if names.insert(j.name.as_str(), ()).is_some() {
            return Err(UrdfError::DuplicateJoint(j.name.clone()));
        }
        if !links.contains_key(j.parent.link.as_str()) {
            return Err(UrdfError::MissingParent {
                joint: j.name.clone(),
                link: j.parent.link.clone(),
            });
        }
        if !links.contains_key(j.child.link.as_str()) {
            return Err(UrdfError::MissingChild {
                joint: j.name.clone(),
                link: j.child.link.clone(),
            });
        }
        if let Some(first) = parent_of.insert(j.child.link.as_str(), j.name.as_str()) {
            return Err(UrdfError::MultipleParents {
                link: j.child.link.clone(),
                first: first.to_string(),
                second: j.name.clone(),
            });
        }
        children.entry(j.parent.link.as_str()).or_default().push(k);
    }
    for c in children.values_mut() {
        c.sort_by(|&a, &b| robot.joints[a].name.cmp(&robot.joints[b].name));
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_of.contains_key(n))
        .collect();
    let root = match roots.as_slice() {
        [] => return Err(UrdfError::Cycle(robot.links[0].name.clone())),
        [r] => *r,
        [a, b, ..] => return Err(UrdfError::MultipleRoots(a.to_string(), b.to_string())),
    };

    let mut b = Builder {
        robot,
        children,
        joints: vec![JointModel {
            name: "universe".into(),
            kind: JointKind::Universe,
            parent: 0,
            placement: Se3::identity(),
            idx_q: 0,
            idx_v: 0,
        }],
        inertias: vec![Inertia::zero()],
        frames: vec![Frame {
            name: "universe".into(),
            kind: FrameKind::FixedJoint,
            parent_joint: 0,
            placement: Se3::identity(),
        }],
        lower: vec![],
        upper: vec![],
        vel: vec![],
        eff: vec![],
        nq: 0,
        nv: 0,
    };
    let mut attach = 0;
    if base == BaseKind::Floating {
        attach = b.add_joint("root_joint", JointKind::FreeFlyer, 0, Se3::identity());
        // Pinocchio gives the free flyer its joint frame too, so frame ids match its.
        b.frames.push(Frame {
            name: "root_joint".into(),
            kind: FrameKind::Joint,
            parent_joint: attach,
            placement: Se3::identity(),
        });
        let m = f64::MAX;
        b.lower.extend([-m; 7]);
        b.upper.extend([m; 7]);
        b.vel.extend([m; 6]);
        b.eff.extend([m; 6]);
    }
    let mut visited = 0usize;
    b.walk(&links, root, attach, &mut visited)?;
    if visited != robot.links.len() {
        let lost = robot
            .links
            .iter()
            .find(|l| parent_of.contains_key(l.name.as_str()) && !b.frames.iter().any(|f| f.name == l.name))
            .map(|l| l.name.clone())
            .unwrap_or_default();
        return Err(UrdfError::Cycle(lost));
    }
    Ok(Model {
        name: robot.name.clone(),
        nq: b.nq,
        nv: b.nv,
        joints: b.joints,
        inertias: b.inertias,
        frames: b.frames,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        lower_position_limit: DVector::from_vec(b.lower),
        upper_position_limit: DVector::from_vec(b.upper),
        velocity_limit: DVector::from_vec(b.vel),
        effort_limit: DVector::from_vec(b.eff),
    })
}

impl<'a> Builder<'a> {
    fn add_joint(&mut self, name: &str, kind: JointKind, parent: usize, placement: Se3) -> usize {
        self.joints.push(JointModel {
            name: name.to_string(),
            kind,
            parent,
            placement,
            idx_q: self.nq,
            idx_v: self.nv,
        });
        self.nq += kind.nq();
        self.nv += kind.nv();
        self.inertias.push(Inertia::zero());
        self.joints.len() - 1
    }

    /// Pre-order walk (Pinocchio's `parseTree`): the link's body, then each child
    /// joint and its whole subtree before the next sibling. Iterative, with the joints
    /// still to take on a stack (the next sibling below a subtree), so a 10⁴-link chain
    /// needs no deep call stack.
    fn walk(
        &mut self,
        links: &HashMap<&'a str, &'a urdf_rs::Link>,
        root: &'a str,
        joint: usize,
        visited: &mut usize,
    ) -> Result<(), UrdfError> {
        // (URDF joint index, our parent joint, the parent link's placement in it).
        let mut pending: Vec<(usize, usize, Se3)> = Vec::new();
        self.add_link(links, root, joint, Se3::identity(), visited, &mut pending)?;
        while let Some((k, parent, place)) = pending.pop() {
            let (child, joint, at) = self.add_child_joint(k, parent, place)?;
            self.add_link(links, child, joint, at, visited, &mut pending)?;
        }
        Ok(())
    }

    /// Link `name`'s body in `joint` at `place`, and its child joints onto `pending`
    /// (in reverse, so the first is taken next).
    fn add_link(
        &mut self,
        links: &HashMap<&'a str, &'a urdf_rs::Link>,
        name: &'a str,
        joint: usize,
        place: Se3,
        visited: &mut usize,
        pending: &mut Vec<(usize, usize, Se3)>,
    ) -> Result<(), UrdfError> {
        *visited += 1;
        let link = links[name];
        let body = inertial(link)?.transformed(&place);
        self.inertias[joint] = self.inertias[joint].add(&body);
        self.frames.push(Frame {
            name: name.to_string(),
            kind: FrameKind::Body,
            parent_joint: joint,
            placement: place,
        });
        if let Some(kids) = self.children.get(name) {
            pending.extend(kids.iter().rev().map(|&k| (k, joint, place)));
        }
        Ok(())
    }

    /// URDF joint `k` below `parent` (whose link is at `place`): a fixed joint's frame,
    /// or a new joint. Returns the child link, the joint it belongs to and its
    /// placement there.
    fn add_child_joint(&mut self, k: usize, parent: usize, place: Se3) -> Result<(&'a str, usize, Se3), UrdfError> {
        let robot = self.robot;
        let j = &robot.joints[k];
        let bad = |reason: &str| UrdfError::BadJoint {
            joint: j.name.clone(),
            reason: reason.to_string(),
        };
        let origin =
            pose(&j.origin).ok_or_else(|| bad("origin is not finite, or farther than 1 km (a unit error?)"))?;
        let at = place.compose(&origin);
        use urdf_rs::JointType as T;
        let axis = || -> Result<Vector3<f64>, UrdfError> {
            let a = Vector3::from(j.axis.xyz.0);
            let n = a.norm();
            if !n.is_finite() || n < 1e-12 {
                return Err(bad("axis must be finite and non-zero"));
            }
            Ok(a / n)
        };
        let kind = match j.joint_type {
            T::Fixed => None,
            T::Revolute => Some(JointKind::Revolute { axis: axis()? }),
            T::Continuous => Some(JointKind::RevoluteUnbounded { axis: axis()? }),
            T::Prismatic => Some(JointKind::Prismatic { axis: axis()? }),
            ref other => {
                return Err(UrdfError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        let child = j.child.link.as_str();
        let Some(kind) = kind else {
            self.frames.push(Frame {
                name: j.name.clone(),
                kind: FrameKind::FixedJoint,
                parent_joint: parent,
                placement: at,
            });
            return Ok((child, parent, at));
        };
        let l = &j.limit;
        if ![l.lower, l.upper, l.effort, l.velocity].iter().all(|v| v.is_finite()) {
            return Err(bad("limits are not finite"));
        }
        if let JointKind::RevoluteUnbounded { .. } = kind {
            // Pinocchio's bounds on (cos, sin).
            self.lower.extend([-1.01, -1.01]);
            self.upper.extend([1.01, 1.01]);
        } else {
            if l.lower > l.upper {
                return Err(bad("lower position limit exceeds upper"));
            }
            self.lower.push(l.lower);
            self.upper.push(l.upper);
        }
        self.vel.push(l.velocity);
        self.eff.push(l.effort);
        let id = self.add_joint(&j.name, kind, parent, at);
        self.frames.push(Frame {
            name: j.name.clone(),
            kind: FrameKind::Joint,
            parent_joint: id,
            placement: Se3::identity(),
        });
        Ok((child, id, Se3::identity()))
    }
}
