//! Malformed or unsupported URDF gives a typed error naming the element.

use poise_rbd::{BaseKind, Model, UrdfError};

const LINK: &str =
    r#"<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{LINK}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>"#
    )
}

fn robot(body: &str) -> Result<Model, UrdfError> {
    Model::from_urdf_str(&format!(r#"<robot name="r">{body}</robot>"#), BaseKind::Floating)
}

#[test]
fn a_valid_chain_builds() {
    let m = robot(
        &(link("a") + &link("b") + &link("c") + &joint("j1", "revolute", "a", "b") + &joint("f", "fixed", "b", "c")),
    )
    .unwrap();
    assert_eq!((m.nq, m.nv, m.njoints()), (8, 7, 3));
    assert!((m.inertias[2].mass - 2.0).abs() < 1e-15, "fixed child merged");
    assert!(m.frame_id("c").is_some());
    let m = robot(&(link("a") + &link("b") + &joint("j1", "continuous", "a", "b"))).unwrap();
    assert_eq!((m.nq, m.nv), (9, 7));
}

#[test]
fn planar_and_floating_joints_are_unsupported() {
    for kind in ["planar", "floating"] {
        let e = robot(&(link("a") + &link("b") + &joint("j1", kind, "a", "b"))).unwrap_err();
        assert_eq!(
            e,
            UrdfError::UnsupportedJoint {
                joint: "j1".into(),
                kind: kind.into()
            }
        );
    }
}

#[test]
fn missing_parent_or_child_link_is_refused() {
    let e = robot(&(link("a") + &joint("j1", "revolute", "nope", "a"))).unwrap_err();
    assert_eq!(
        e,
        UrdfError::MissingParent {
            joint: "j1".into(),
            link: "nope".into()
        }
    );
    let e = robot(&(link("a") + &joint("j1", "revolute", "a", "gone"))).unwrap_err();
    assert_eq!(
        e,
        UrdfError::MissingChild {
            joint: "j1".into(),
            link: "gone".into()
        }
    );
}

#[test]
fn cycles_are_detected() {
    let e = robot(&(link("a") + &link("b") + &joint("j1", "revolute", "a", "b") + &joint("j2", "revolute", "b", "a")))
        .unwrap_err();
    assert!(matches!(e, UrdfError::Cycle(_)), "{e}");
    // A root plus a detached loop.
    let body =
        link("r") + &link("a") + &link("b") + &joint("j1", "revolute", "a", "b") + &joint("j2", "revolute", "b", "a");
    assert!(matches!(robot(&body).unwrap_err(), UrdfError::Cycle(_)));
}

#[test]
fn non_finite_inertia_is_refused() {
    let bad = r#"<link name="b"><inertial><mass value="1"/><inertia ixx="NaN" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#;
    let e = robot(&(link("a") + bad + &joint("j1", "revolute", "a", "b"))).unwrap_err();
    assert!(
        matches!(e, UrdfError::BadInertial { ref link, .. } if link == "b"),
        "{e}"
    );
    let neg = r#"<link name="b"><inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#;
    let e = robot(&(link("a") + neg + &joint("j1", "revolute", "a", "b"))).unwrap_err();
    assert!(e.to_string().contains("link `b`"), "{e}");
}

#[test]
fn duplicate_links_roots_parents_zero_axes_and_unparsable_files_are_refused() {
    assert!(matches!(
        robot(&(link("a") + &link("a"))).unwrap_err(),
        UrdfError::DuplicateLink(_)
    ));
    assert!(matches!(
        robot(&(link("a") + &link("b"))).unwrap_err(),
        UrdfError::MultipleRoots(..)
    ));
    let body =
        link("a") + &link("b") + &link("c") + &joint("j1", "revolute", "a", "c") + &joint("j2", "revolute", "b", "c");
    assert!(matches!(robot(&body).unwrap_err(), UrdfError::MultipleParents { .. }));
    let zero_axis = r#"<joint name="z" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let e = robot(&(link("a") + &link("b") + zero_axis)).unwrap_err();
    assert!(
        matches!(e, UrdfError::BadJoint { ref joint, .. } if joint == "z"),
        "{e}"
    );
    assert!(matches!(
        Model::from_urdf_str("<robot", BaseKind::Fixed).unwrap_err(),
        UrdfError::Parse(_)
    ));
    assert!(matches!(
        Model::from_urdf("/nonexistent.urdf", BaseKind::Fixed).unwrap_err(),
        UrdfError::Parse(_)
    ));
}

#[test]
fn wrong_sizes_are_typed_errors_and_data_stays_usable() {
    use nalgebra::DVector;
    let m = robot(&(link("a") + &link("b") + &joint("j1", "revolute", "a", "b"))).unwrap();
    let mut d = poise_rbd::Data::new(&m);
    let q = poise_rbd::neutral(&m);
    let v = DVector::zeros(m.nv);
    assert!(poise_rbd::rnea(&m, &mut d, &q, &v, &DVector::zeros(3)).is_err());
    let mut nan = v.clone();
    nan[0] = f64::NAN;
    assert!(poise_rbd::aba(&m, &mut d, &q, &nan, &v).is_err());
    assert!(poise_rbd::rnea(&m, &mut d, &q, &v, &v).is_ok());
}

fn link_with(name: &str, mass: &str, [ixx, iyy, izz, ixy]: [&str; 4]) -> String {
    format!(
        r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>"#
    )
}

/// Physically impossible inertias and absurd masses are refused with the link named:
/// a negative principal moment, moments breaking the triangle inequality, a mass of
/// 1e308 kg. A rod (one moment 0, the others equal) and a massless link load.
#[test]
fn impossible_inertias_are_refused_with_the_link_named() {
    let with = |bad: String| robot(&(link("a") + &bad + &joint("j1", "revolute", "a", "b")));
    for (l, says) in [
        (link_with("b", "1", ["-1", "1", "1", "0"]), "negative principal moment"),
        // Off-diagonal 2 with unit diagonal: eigenvalues −1, 3, 1.
        (link_with("b", "1", ["1", "1", "1", "2"]), "negative principal moment"),
        (link_with("b", "1", ["1", "1", "3", "0"]), "triangle inequality"),
        (link_with("b", "1e308", ["1", "1", "1", "0"]), "10⁶ kg"),
    ] {
        match with(l) {
            Err(UrdfError::BadInertial { link, reason }) => {
                assert_eq!(link, "b");
                assert!(reason.contains(says), "{reason}");
            }
            other => panic!("{says}: {other:?}"),
        }
    }
    assert!(with(link_with("b", "1", ["0", "1", "1", "0"])).is_ok(), "a rod");
    assert!(
        with(link_with("b", "0", ["0", "0", "0", "0"])).is_ok(),
        "a massless link"
    );
}

/// A 10,000-link chain loads (the loader walks the tree with a stack of its own, not
/// the call stack), in the order a recursive walk gives.
#[test]
fn a_very_long_chain_loads() {
    let n = 10_000;
    let mut body: String = (0..=n).map(|i| link(&format!("l{i}"))).collect();
    for i in 0..n {
        body += &joint(
            &format!("j{i:05}"),
            "revolute",
            &format!("l{i}"),
            &format!("l{}", i + 1),
        );
    }
    let m = robot(&body).unwrap();
    assert_eq!(m.njoints(), n + 2);
    assert_eq!(m.joints[n + 1].name, format!("j{:05}", n - 1));
    assert_eq!(m.joints[n + 1].parent, n);
}

/// Siblings and their subtrees come in pre-order, as Pinocchio's parseTree: a's first
/// child joint (by name) and its whole subtree before the second.
#[test]
fn joints_are_numbered_in_pre_order() {
    let m = robot(
        &(link("a")
            + &link("b")
            + &link("c")
            + &link("d")
            + &joint("j1", "revolute", "a", "b")
            + &joint("j2", "revolute", "a", "c")
            + &joint("j1a", "revolute", "b", "d")),
    )
    .unwrap();
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["universe", "root_joint", "j1", "j1a", "j2"]);
}
