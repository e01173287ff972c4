//! [`RobotLogFormat::Ros2`](crate::RobotLogFormat::Ros2): a [`RobotSample`] as ROS 2
//! messages. Topics:
//! - `/robot_description` (`std_msgs/msg/String`, once): the display URDF;
//! - `/tf` (`tf2_msgs/msg/TFMessage`): world → root link, then parent → child for
//!   every URDF joint;
//! - `/joint_states` (`sensor_msgs/msg/JointState`);
//! - `/contacts` (`visualization_msgs/msg/MarkerArray`): a `DELETEALL`, then an arrow
//!   per loaded contact point along its force and spheres at the COM and the overall
//!   COP;
//! - `/wrench/<foot link>` (`geometry_msgs/msg/WrenchStamped`), one per foot: the
//!   ground's wrench on the foot about its link frame's origin, in that frame (what an
//!   ankle force/torque sensor reads);
//! - `/com` (`geometry_msgs/msg/PointStamped`): the centre of mass in the world frame.
//!
//! The JSON-only channels of the Foxglove format (`/contact_forces`, `/estimate`)
//! are not written: every channel of a ROS 2 bag is a ROS 2 type.

use std::collections::BTreeMap;

use nalgebra::UnitQuaternion;

use super::cdr::Cdr;
use super::msgs::{self, MessageType};
use crate::pool::{McapWriter, WriteCount};
use crate::robot::{force_arrow, quaternion_of, RobotLayout, RobotSample};
use crate::LogError;

/// The channel ids of a ROS 2 robot log.
pub(crate) struct Ros2Channels {
    description: u16,
    tf: u16,
    joint_states: u16,
    contacts: u16,
    wrenches: Vec<u16>,
    com: u16,
}

impl Ros2Channels {
    /// Adds the schemas and channels to `writer`.
    pub(crate) fn add(writer: &mut McapWriter, foot_names: &[String]) -> Result<Self, LogError> {
        let mut schemas: BTreeMap<&'static str, u16> = BTreeMap::new();
        let mut channel = |topic: &str, t: MessageType| -> Result<u16, LogError> {
            let schema_id = match schemas.get(t.name) {
                Some(&id) => id,
                None => {
                    let id = writer.add_schema(t.name, "ros2msg", t.definition.as_bytes())?;
                    schemas.insert(t.name, id);
                    id
                }
            };
            Ok(writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new())?)
        };
        Ok(Self {
            description: channel("/robot_description", msgs::string_type())?,
            tf: channel("/tf", msgs::tf_message_type())?,
            joint_states: channel("/joint_states", msgs::joint_state_type())?,
            contacts: channel("/contacts", msgs::marker_array_type())?,
            wrenches: foot_names
                .iter()
                .map(|foot| channel(&format!("/wrench/{foot}"), msgs::wrench_stamped_type()))
                .collect::<Result<_, _>>()?,
            com: channel("/com", msgs::point_stamped_type())?,
        })
    }
}

/// What the writer needs besides the sample.
pub(crate) struct Ros2Context<'a> {
    pub layout: &'a RobotLayout,
    pub world_frame: &'a str,
    pub force_scale: f64,
    pub display_urdf: &'a str,
}

/// Writes one sample's messages (and, for the first, the robot description).
pub(crate) fn write(
    sample: &RobotSample,
    ctx: &Ros2Context<'_>,
    ch: &Ros2Channels,
    writer: &mut McapWriter,
    buf: &mut Vec<u8>,
    sequence: u32,
    time: u64,
) -> Result<WriteCount, LogError> {
    let mut count = WriteCount::default();
    let mut put =
        |writer: &mut McapWriter, channel_id: u16, buf: &[u8]| count.put(writer, channel_id, sequence, time, buf);
    if sequence == 0 {
        Cdr::new(buf).string(ctx.display_urdf);
        put(writer, ch.description, buf)?;
    }
    transforms(sample, ctx, time, buf);
    put(writer, ch.tf, buf)?;
    joint_states(sample, ctx.layout, time, buf);
    put(writer, ch.joint_states, buf)?;
    markers(sample, ctx, time, buf);
    put(writer, ch.contacts, buf)?;
    for ((foot, name), &channel) in sample.feet.iter().zip(ctx.layout.foot_names()).zip(&ch.wrenches) {
        let w = &mut Cdr::new(buf);
        msgs::header(w, time, name);
        msgs::vector3(w, [foot.wrench[0], foot.wrench[1], foot.wrench[2]]);
        msgs::vector3(w, [foot.wrench[3], foot.wrench[4], foot.wrench[5]]);
        put(writer, channel, buf)?;
    }
    let w = &mut Cdr::new(buf);
    msgs::header(w, time, ctx.world_frame);
    msgs::vector3(w, sample.com);
    put(writer, ch.com, buf)?;
    Ok(count)
}

fn xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

fn transforms(sample: &RobotSample, ctx: &Ros2Context<'_>, time: u64, buf: &mut Vec<u8>) {
    let transforms = || sample.link_transforms(ctx.layout.tree(), ctx.world_frame);
    let w = &mut Cdr::new(buf);
    w.len(transforms().count());
    for (parent, child, pose) in transforms() {
        let t = &pose.translation;
        let q = quaternion_of(&pose.rotation);
        msgs::transform_stamped(w, time, parent, child, [t.x, t.y, t.z], xyzw(&q));
    }
}

fn joint_states(sample: &RobotSample, layout: &RobotLayout, time: u64, buf: &mut Vec<u8>) {
    let w = &mut Cdr::new(buf);
    msgs::header(w, time, "");
    w.len(layout.joint_names().count());
    for name in layout.joint_names() {
        w.string(name);
    }
    w.f64s(&sample.joint_position)
        .f64s(&sample.joint_velocity)
        .f64s(&sample.joint_effort);
}

fn markers(sample: &RobotSample, ctx: &Ros2Context<'_>, time: u64, buf: &mut Vec<u8>) {
    let arrows: Vec<msgs::Marker<'_>> = sample
        .contacts
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            force_arrow(c).map(|(rotation, norm)| msgs::Marker {
                frame_id: ctx.world_frame,
                ns: "poise.contacts",
                id: i as i32,
                kind: msgs::ARROW,
                action: msgs::ADD,
                position: c.position,
                orientation: xyzw(&rotation),
                scale: [norm * ctx.force_scale, 0.008, 0.02],
                color: [1.0, 0.35, 0.1, 1.0],
            })
        })
        .collect();
    let sphere = |id: i32, position: [f64; 3], d: f64, color: [f32; 4]| msgs::Marker {
        frame_id: ctx.world_frame,
        ns: "poise.centres",
        id,
        kind: msgs::SPHERE,
        action: msgs::ADD,
        position,
        orientation: [0.0, 0.0, 0.0, 1.0],
        scale: [d; 3],
        color,
    };
    let spheres = [
        sphere(0, sample.com, 0.05, [0.1, 0.4, 1.0, 1.0]),
        sphere(1, sample.cop, 0.03, [0.1, 0.8, 0.2, 1.0]),
    ];
    // First clear the last message's markers: an arrow whose contact unloaded must go.
    let clear = msgs::Marker {
        action: msgs::DELETE_ALL,
        ..sphere(0, [0.0; 3], 0.0, [0.0; 4])
    };
    let w = &mut Cdr::new(buf);
    w.len(1 + arrows.len() + spheres.len());
    for m in std::iter::once(&clear).chain(&arrows).chain(&spheres) {
        msgs::marker(w, time, m);
    }
}
