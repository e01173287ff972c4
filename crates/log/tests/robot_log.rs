//! The Foxglove robot log (DESIGN §8): what Foxglove's 3D panel needs is in the file,
//! and the transforms it will compose put every link where the URDF and the logged
//! joint positions say, computed here independently of poise's dynamics (from the
//! URDF's joint origins and axes, by urdf-rs and our own rpy algebra).

use std::collections::HashMap;

use nalgebra::{Translation3, Unit, UnitQuaternion, Vector3};
use poise_log::{ContactSample, FootSample, RobotLogConfig, RobotLogger};
use poise_rbd::{BaseKind, Data, Model};
use serde_json::Value;

const G1: &str = include_str!("../../rbd/robots/g1_29dof_rev_1_0.urdf");

type Iso = nalgebra::Isometry3<f64>;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("poise-robot-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Messages per topic, in file order, as JSON, plus each topic's schema name.
fn read(path: &std::path::Path) -> (HashMap<String, Vec<Value>>, HashMap<String, String>) {
    let bytes = std::fs::read(path).unwrap();
    let mut messages: HashMap<String, Vec<Value>> = HashMap::new();
    let mut schemas = HashMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        let schema = message.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(message.channel.message_encoding, "json");
        schemas.insert(topic.clone(), schema.name.clone());
        messages
            .entry(topic)
            .or_default()
            .push(serde_json::from_slice(&message.data).unwrap());
    }
    (messages, schemas)
}

fn iso_of(t: &Value) -> Iso {
    let v = |o: &Value, k: &str| o[k].as_f64().unwrap();
    let (p, r) = (&t["translation"], &t["rotation"]);
    let q = nalgebra::Quaternion::new(v(r, "w"), v(r, "x"), v(r, "y"), v(r, "z"));
    assert!((q.norm() - 1.0).abs() < 1e-12, "rotation is a unit quaternion");
    Iso::from_parts(
        Translation3::new(v(p, "x"), v(p, "y"), v(p, "z")),
        UnitQuaternion::from_quaternion(q),
    )
}

/// URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
fn rpy(r: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r[2])
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), r[1])
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), r[0])
}

#[test]
fn g1_log_has_what_foxglove_needs_and_the_transforms_follow_the_urdf() {
    let model = Model::from_urdf_str(G1, BaseKind::Floating).unwrap();
    let mut data = Data::new(&model);
    let contacts = vec!["left_0".to_owned(), "right_0".to_owned()];
    let feet = vec!["left".to_owned(), "right".to_owned()];
    let path = temp("g1.mcap");
    let mut log = RobotLogger::create(&path, &model, RobotLogConfig::new(G1, contacts, feet)).unwrap();
    let layout = log.layout().clone();
    let mut qs = Vec::new();
    for k in 0..5u64 {
        let mut q = poise_rbd::neutral(&model);
        poise_rbd::random_configuration(&model, 7 + k, &mut q).unwrap();
        poise_rbd::forward_kinematics(&model, &mut data, &q).unwrap();
        poise_rbd::frame_placements(&model, &mut data);
        let tau = nalgebra::DVector::from_fn(model.nv, |i, _| i as f64);
        assert!(log.record_with(|s| {
            s.t = 0.01 * k as f64;
            s.set_kinematics(&layout, &data, q.as_slice(), None, Some(tau.as_slice()));
            s.contacts[0] = ContactSample {
                position: [0.1, 0.1, 0.0],
                force: [0.0, 0.0, 150.0 + k as f64],
            };
            s.contacts[1] = ContactSample::default();
            s.feet[0] = FootSample {
                cop: [0.1, 0.1, 0.0],
                normal_force: 150.0,
                wrench: [0.0, 0.0, 150.0, 0.0, 0.0, 0.0],
            };
            s.com = [0.0, 0.0, 0.7];
        }));
        qs.push(q);
    }
    let summary = log.finish().unwrap();
    assert_eq!((summary.recorded, summary.written, summary.dropped), (5, 5, 0));
    assert_eq!(summary.messages, 1 + 5 * 4);

    let (messages, schemas) = read(&path);
    assert_eq!(schemas["/robot_description"], "std_msgs/msg/String");
    assert_eq!(schemas["/tf"], "foxglove.FrameTransforms");
    assert_eq!(schemas["/joint_states"], "sensor_msgs/msg/JointState");
    assert_eq!(schemas["/contacts"], "foxglove.SceneUpdate");
    assert_eq!(schemas["/contact_forces"], "poise.ContactForces");

    // The description parses, has the same tree and no mesh left to fetch.
    let description = messages["/robot_description"][0]["data"].as_str().unwrap();
    let display = urdf_rs::read_from_string(description).unwrap();
    let urdf = urdf_rs::read_from_string(G1).unwrap();
    assert_eq!(display.links.len(), urdf.links.len());
    assert_eq!(display.joints.len(), urdf.joints.len());
    assert!(!description.contains("package://"));

    // Every URDF joint's transform equals origin · motion(q) from the URDF itself.
    let root = "pelvis";
    for (k, (tf, js)) in messages["/tf"].iter().zip(&messages["/joint_states"]).enumerate() {
        let transforms = tf["transforms"].as_array().unwrap();
        assert_eq!(transforms.len(), urdf.joints.len() + 1);
        assert_eq!(transforms[0]["parent_frame_id"], "world");
        assert_eq!(transforms[0]["child_frame_id"], root);
        // The base: q = [position, quaternion xyzw, ...].
        let q = &qs[k];
        let base = iso_of(&transforms[0]);
        assert!((base.translation.vector - Vector3::new(q[0], q[1], q[2])).norm() < 1e-12);
        let qb = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
        assert!(base.rotation.angle_to(&qb) < 1e-9);
        let names: Vec<&str> = js["name"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        let position: Vec<f64> = js["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(names.len(), model.nv - 6);
        for joint in &urdf.joints {
            let t = transforms
                .iter()
                .find(|t| t["child_frame_id"] == joint.child.link.as_str())
                .unwrap_or_else(|| panic!("no transform for {}", joint.name));
            assert_eq!(t["parent_frame_id"], joint.parent.link.as_str());
            let origin = Iso::from_parts(
                Translation3::from(Vector3::from(joint.origin.xyz.0)),
                rpy(joint.origin.rpy.0),
            );
            let motion = match &joint.joint_type {
                urdf_rs::JointType::Fixed => Iso::identity(),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let i = names.iter().position(|n| *n == joint.name).unwrap();
                    let axis = Unit::new_normalize(Vector3::from(joint.axis.xyz.0));
                    Iso::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&axis, position[i]),
                    )
                }
                other => panic!("G1 has no {other:?} joint"),
            };
            let expected = origin * motion;
            let got = iso_of(t);
            assert!(
                (got.translation.vector - expected.translation.vector).norm() < 1e-9,
                "{}",
                joint.name
            );
            assert!(got.rotation.angle_to(&expected.rotation) < 1e-9, "{}", joint.name);
        }
        // Efforts are the generalised forces of each joint's dof (tau[i] = i here).
        let effort: Vec<f64> = js["effort"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for (name, e) in names.iter().zip(&effort) {
            let j = &model.joints[model.joint_id(name).unwrap()];
            assert_eq!(*e, j.idx_v as f64);
        }
    }

    // One arrow for the one loaded point, along +z, scaled by force_scale (2 mm/N).
    for (k, scene) in messages["/contacts"].iter().enumerate() {
        let entity = &scene["entities"][0];
        let arrows = entity["arrows"].as_array().unwrap();
        assert_eq!(arrows.len(), 1);
        let length = arrows[0]["shaft_length"].as_f64().unwrap() + arrows[0]["head_length"].as_f64().unwrap();
        assert!((length - 2e-3 * (150.0 + k as f64)).abs() < 1e-12);
        let o = &arrows[0]["pose"]["orientation"];
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            o["w"].as_f64().unwrap(),
            o["x"].as_f64().unwrap(),
            o["y"].as_f64().unwrap(),
            o["z"].as_f64().unwrap(),
        ));
        assert!(
            (r * Vector3::x() - Vector3::z()).norm() < 1e-12,
            "arrow +x along the force"
        );
        assert_eq!(entity["spheres"].as_array().unwrap().len(), 2);
    }
    let forces = &messages["/contact_forces"][2];
    assert_eq!(forces["points"][0]["force"][2].as_f64(), Some(152.0));
    assert_eq!(forces["feet"][0]["normal_force"].as_f64(), Some(150.0));
    assert_eq!(forces["non_foot_contact"], false);
}

#[test]
fn unknown_link_or_bad_settings_are_errors_not_panics() {
    let model = Model::from_urdf_str(G1, BaseKind::Floating).unwrap();
    let bad_urdf = RobotLogConfig::new("<robot name='x'><link name='a'/></robot>", vec![], vec![]);
    assert!(RobotLogger::create(temp("bad1.mcap"), &model, bad_urdf).is_err());
    let mut zero = RobotLogConfig::new(G1, vec![], vec![]);
    zero.capacity = 0;
    assert!(RobotLogger::create(temp("bad2.mcap"), &model, zero).is_err());
    assert!(RobotLogger::create(
        temp("bad3.mcap"),
        &model,
        RobotLogConfig::new("not xml", vec![], vec![])
    )
    .is_err());
}
