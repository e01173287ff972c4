//! The robot as Foxglove's 3D panel sees it (DESIGN §8): the URDF's link tree, and a
//! display copy of the URDF whose visuals are primitives.
//!
//! The vendored URDFs ship without their meshes (DESIGN §7 vendors URDF text only), so
//! their `package://` mesh visuals would render as nothing. [`display_urdf`] keeps
//! every link, joint and inertial as they are and replaces the visuals by a stick
//! figure (a cylinder from each link's origin to each child joint, a sphere at each
//! link origin) and drops mesh collisions, so the panel draws the robot with no files
//! beside the log.

use std::collections::HashMap;

use urdf_rs::{Geometry, Pose, Visual};

use super::LogError;

/// One URDF joint as an edge of the link tree: `parent` → `child` link indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkEdge {
    /// The URDF joint's name.
    pub joint: String,
    /// Index of the parent link in [`LinkTree::links`].
    pub parent: usize,
    /// Index of the child link in [`LinkTree::links`].
    pub child: usize,
}

/// The URDF's links and the joints between them, fixed joints included.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkTree {
    /// Every link name, in URDF order.
    pub links: Vec<String>,
    /// Index of the root link (the one that is no joint's child).
    pub root: usize,
    /// Every joint, in URDF order.
    pub edges: Vec<LinkEdge>,
}

impl LinkTree {
    /// Parses the link tree of a URDF.
    pub fn from_urdf(urdf: &str) -> Result<Self, LogError> {
        let robot = parse(urdf)?;
        let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
        let index: HashMap<&str, usize> = links.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
        let find = |name: &str, joint: &str| {
            index
                .get(name)
                .copied()
                .ok_or_else(|| LogError::Format(format!("URDF joint `{joint}` names unknown link `{name}`")))
        };
        let mut edges = Vec::with_capacity(robot.joints.len());
        let mut is_child = vec![false; links.len()];
        for joint in &robot.joints {
            let parent = find(&joint.parent.link, &joint.name)?;
            let child = find(&joint.child.link, &joint.name)?;
            is_child[child] = true;
            edges.push(LinkEdge {
                joint: joint.name.clone(),
                parent,
                child,
            });
        }
        let root = is_child
            .iter()
            .position(|&c| !c)
            .ok_or_else(|| LogError::Format("URDF has no root link".to_owned()))?;
        Ok(Self { links, root, edges })
    }
}

/// Radius of the stick-figure cylinders, m.
const STICK_RADIUS: f64 = 0.015;
/// Radius of the sphere drawn at each link origin, m.
const JOINT_SPHERE_RADIUS: f64 = 0.025;

/// A copy of `urdf` with primitive visuals (see the module docs), as URDF text.
pub fn display_urdf(urdf: &str) -> Result<String, LogError> {
    let mut robot = parse(urdf)?;
    // Child joint origins per parent link, in the parent link's frame.
    let mut children: HashMap<String, Vec<[f64; 3]>> = HashMap::new();
    for joint in &robot.joints {
        let xyz = joint.origin.xyz.0;
        children.entry(joint.parent.link.clone()).or_default().push(xyz);
    }
    for link in &mut robot.links {
        let mut visuals = vec![Visual {
            name: Some(format!("{}_origin", link.name)),
            origin: Pose::default(),
            geometry: Geometry::Sphere {
                radius: JOINT_SPHERE_RADIUS,
            },
            material: None,
        }];
        for xyz in children.get(&link.name).into_iter().flatten() {
            if let Some(stick) = stick(xyz) {
                visuals.push(stick);
            }
        }
        link.visual = visuals;
        link.collision.retain(|c| !matches!(c.geometry, Geometry::Mesh { .. }));
    }
    urdf_rs::write_to_string(&robot).map_err(|e| LogError::Format(format!("cannot write the display URDF: {e}")))
}

/// A cylinder from the link origin to `to` (link frame), or None for a zero length.
fn stick(to: &[f64; 3]) -> Option<Visual> {
    let length = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
    if length < 1e-6 {
        return None;
    }
    // URDF cylinders lie along their z axis; with roll = 0, Rz(yaw) Ry(pitch) maps z
    // to (cos yaw sin pitch, sin yaw sin pitch, cos pitch).
    let pitch = (to[2] / length).clamp(-1.0, 1.0).acos();
    let yaw = to[1].atan2(to[0]);
    Some(Visual {
        name: None,
        origin: Pose {
            xyz: urdf_rs::Vec3([to[0] / 2.0, to[1] / 2.0, to[2] / 2.0]),
            rpy: urdf_rs::Vec3([0.0, pitch, yaw]),
        },
        geometry: Geometry::Cylinder {
            radius: STICK_RADIUS,
            length,
        },
        material: None,
    })
}

fn parse(urdf: &str) -> Result<urdf_rs::Robot, LogError> {
    urdf_rs::read_from_string(urdf).map_err(|e| LogError::Format(format!("cannot parse the URDF: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: &str = r#"<robot name="arm">
      <link name="base"><visual><geometry><mesh filename="package://x/base.stl"/></geometry></visual></link>
      <link name="upper"/>
      <link name="tool"/>
      <joint name="shoulder" type="revolute">
        <parent link="base"/><child link="upper"/>
        <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
      </joint>
      <joint name="flange" type="fixed">
        <parent link="upper"/><child link="tool"/><origin xyz="0.2 0.1 0"/>
      </joint>
    </robot>"#;

    #[test]
    fn link_tree_has_every_joint_and_the_root() {
        let tree = LinkTree::from_urdf(ARM).unwrap();
        assert_eq!(tree.links, ["base", "upper", "tool"]);
        assert_eq!(tree.root, 0);
        assert_eq!(tree.edges.len(), 2);
        assert_eq!((tree.edges[1].parent, tree.edges[1].child), (1, 2));
    }

    #[test]
    fn display_copy_replaces_meshes_by_sticks_that_reach_the_child_joints() {
        let display = urdf_rs::read_from_string(&display_urdf(ARM).unwrap()).unwrap();
        assert_eq!(display.joints.len(), 2);
        for link in &display.links {
            assert!(link.visual.iter().all(|v| !matches!(v.geometry, Geometry::Mesh { .. })));
        }
        // The stick in `upper` ends at the flange origin (0.2, 0.1, 0): its centre is
        // half-way and its axis, Rz(yaw) Ry(pitch) e_z, points there.
        let upper = &display.links[1];
        let stick = upper
            .visual
            .iter()
            .find(|v| matches!(v.geometry, Geometry::Cylinder { .. }))
            .unwrap();
        let Geometry::Cylinder { length, .. } = stick.geometry else {
            unreachable!()
        };
        let [_, pitch, yaw] = stick.origin.rpy.0;
        let axis = [yaw.cos() * pitch.sin(), yaw.sin() * pitch.sin(), pitch.cos()];
        for k in 0..3 {
            assert!((stick.origin.xyz.0[k] + axis[k] * length / 2.0 - [0.2, 0.1, 0.0][k]).abs() < 1e-12);
        }
    }

    #[test]
    fn unknown_link_is_a_format_error() {
        let bad = ARM.replace(r#"<child link="tool"/>"#, r#"<child link="nope"/>"#);
        assert!(matches!(LinkTree::from_urdf(&bad), Err(LogError::Format(_))));
    }
}
