//! [`RobotLogger`]: MCAP logs of a multibody robot that Foxglove's 3D panel plays back
//! (DESIGN §8, §10), written off the control path like the LIPM logs (§9).
//!
//! With [`RobotLogFormat::Ros2`] the same record is a ROS 2 bag instead (topics in
//! `ros2::robot`). In the default [`RobotLogFormat::Foxglove`], the channels are all
//! JSON with a JSON schema:
//! - `/robot_description` (`std_msgs/msg/String`, one message at t = 0): the URDF as
//!   [`display_urdf`](super::display_urdf) rewrites it, primitives for the missing
//!   meshes. Foxglove's 3D panel loads a URDF from this topic by itself.
//! - `/tf` (`foxglove.FrameTransforms`): `world` → root link (the floating base), then
//!   parent → child link for every URDF joint, fixed ones included, so the URDF layer's
//!   frames move with the robot.
//! - `/joint_states` (`sensor_msgs/msg/JointState`): name, position, velocity and
//!   effort of every moving joint.
//! - `/contacts` (`foxglove.SceneUpdate`): an arrow per contact point along its force
//!   (length `force_scale` m per N), a sphere at the COM and one at the overall COP.
//! - `/contact_forces` (`poise.ContactForces`): the same numbers for plots: per point
//!   position and force, per foot COP and normal force, the overall COP, the COM and
//!   the non-foot-contact flag.
//! - `/estimate` (`poise.StateEstimate`), in records that carry one: the state
//!   estimator's base and COM beside the truth, and the error ([`EstimateSample`]).
//!
//! ```no_run
//! # use poise_log::{RobotLogConfig, RobotLogger};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let urdf = String::new();
//! let model = poise_rbd::Model::from_urdf_str(&urdf, poise_rbd::BaseKind::Floating)?;
//! let mut data = poise_rbd::Data::new(&model);
//! let config = RobotLogConfig::new(&urdf, vec!["l_foot_0".into()], vec!["left".into()]);
//! let mut log = RobotLogger::create("sim.mcap", &model, config)?; // allocates, once
//! let q = poise_rbd::neutral(&model);
//! poise_rbd::forward_kinematics(&model, &mut data, &q)?;
//! poise_rbd::frame_placements(&model, &mut data);
//! let layout = log.layout().clone();
//! log.record_with(|s| {
//!     s.t = 0.0; // never blocks, never allocates
//!     s.set_kinematics(&layout, &data, q.as_slice(), None, None);
//! });
//! log.finish()?;
//! # Ok(())
//! # }
//! ```

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use poise_rbd::{Data, FrameKind, JointKind, Model, Se3};
use serde_json::{json, Value};

use super::estimate::EstimateSample;
use super::pool::{open_writer, FlushPolicy, McapWriter, PooledRecord, RecordPool, WhenFull, WriteCount};
use super::robot_display::{display_urdf, LinkTree};
use super::ros2::{
    self,
    robot::{Ros2Channels, Ros2Context},
};
use super::schema::time_ns;
use super::writer::{LogCompression, LogSummary};
use super::LogError;

poise_settings::settings! {
    /// Settings of a [`RobotLogger`]. No `Default`: the URDF and the contact and foot
    /// names belong to a robot ([`RobotLogConfig::new`] holds the other defaults).
    /// Every field shapes the layout, the pool or the file at `create`, so every field
    /// is fixed at setup.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RobotLogConfig => LogError, no_default {
        /// The robot's URDF text (the one its Model was built from).
        [setup] pub urdf: String,
        /// Names of the contact points, in the order the plant reports them.
        [setup] pub contact_names: Vec<String>,
        /// Names of the feet, in the order of [`RobotSample::feet`].
        [setup] pub foot_names: Vec<String>,
        /// The fixed frame the floating base moves in.
        [setup] pub world_frame: String,
        /// Arrow length per newton of contact force, m/N.
        [setup] pub force_scale: f64,
        /// Records in the pool: how many records the writer may lag before drops.
        [setup] pub capacity: usize,
        /// Target uncompressed chunk size, bytes.
        [setup] pub chunk_size: u64,
        /// A chunk reaches the OS at least this often.
        [setup] pub flush_interval: Duration,
        /// Chunk compression.
        [setup] pub compression: LogCompression,
        /// Free-form run description, written as the file's `poise.run` metadata.
        [setup] pub metadata: BTreeMap<String, String>,
        /// The messages' encoding: Foxglove's JSON channels, or ROS 2 messages.
        [setup] pub format: RobotLogFormat,
        /// What recording does when the writer lags by the whole pool: drop (never
        /// block, the default) or wait (no record lost: offline runs).
        [setup] pub when_full: WhenFull,
    }
}

/// How a [`RobotLogger`] encodes the robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum RobotLogFormat {
    /// JSON with JSON schemas: Foxglove's well-known types (`foxglove.FrameTransforms`,
    /// `foxglove.SceneUpdate`), the ROS 2 ones Foxglove reads (`/robot_description`,
    /// `/joint_states`) and poise's own (`/contact_forces`, `/estimate`). The module
    /// documentation lists the channels.
    #[default]
    Foxglove,
    /// A ROS 2 bag: CDR messages with `ros2msg` schemas, which `ros2 bag play`
    /// replays (topics in `ros2::robot`).
    Ros2,
}

impl RobotLogFormat {
    /// The MCAP header's profile: `ros2` for a ROS 2 bag, none for Foxglove's JSON.
    fn mcap_profile(self) -> &'static str {
        match self {
            RobotLogFormat::Foxglove => "",
            RobotLogFormat::Ros2 => "ros2",
        }
    }

    /// `foxglove` or `ros2`.
    pub fn label(self) -> &'static str {
        match self {
            RobotLogFormat::Foxglove => "foxglove",
            RobotLogFormat::Ros2 => "ros2",
        }
    }
}

impl std::str::FromStr for RobotLogFormat {
    type Err = LogError;
    fn from_str(s: &str) -> Result<Self, LogError> {
        match s {
            "foxglove" => Ok(RobotLogFormat::Foxglove),
            "ros2" => Ok(RobotLogFormat::Ros2),
            other => Err(LogError::Config(format!(
                "unknown log format `{other}` (foxglove, ros2)"
            ))),
        }
    }
}

impl RobotLogConfig {
    /// Defaults for a robot with these contact points and feet.
    pub fn new(urdf: &str, contact_names: Vec<String>, foot_names: Vec<String>) -> Self {
        Self {
            urdf: urdf.to_owned(),
            contact_names,
            foot_names,
            world_frame: "world".to_owned(),
            force_scale: 2e-3,
            capacity: 256,
            chunk_size: 1 << 20,
            flush_interval: Duration::from_secs(1),
            compression: LogCompression::Zstd,
            metadata: BTreeMap::new(),
            format: RobotLogFormat::Foxglove,
            when_full: WhenFull::Drop,
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), LogError> {
        let bad = |m: &str| Err(LogError::Config(m.to_owned()));
        if self.capacity == 0 {
            return bad("capacity must be >= 1");
        }
        if self.chunk_size == 0 || self.flush_interval.is_zero() {
            return bad("chunk_size and flush_interval must be > 0");
        }
        if !(self.force_scale.is_finite() && self.force_scale > 0.0) {
            return bad("force_scale must be finite and > 0");
        }
        if self.world_frame.is_empty() {
            return bad("world_frame must not be empty");
        }
        Ok(())
    }
}

/// How a Model's frames and joints map onto the logged links and joint states; built
/// by [`RobotLogger::create`], read by [`RobotSample::set_kinematics`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLayout {
    tree: LinkTree,
    /// The Model's body frame of each URDF link.
    link_frames: Vec<usize>,
    joints: Vec<LoggedJoint>,
    contact_names: Vec<String>,
    foot_names: Vec<String>,
    nv: usize,
}

#[derive(Debug, Clone, PartialEq)]
struct LoggedJoint {
    name: String,
    idx_q: usize,
    idx_v: usize,
    /// `continuous` joints store (cos θ, sin θ).
    unbounded: bool,
}

impl RobotLayout {
    fn new(model: &Model, tree: LinkTree, config: &RobotLogConfig) -> Result<Self, LogError> {
        let mut link_frames = Vec::with_capacity(tree.links.len());
        for name in &tree.links {
            let frame = model
                .frames
                .iter()
                .position(|f| f.kind == FrameKind::Body && &f.name == name)
                .ok_or_else(|| LogError::Format(format!("URDF link `{name}` has no body frame in the Model")))?;
            link_frames.push(frame);
        }
        let joints = model
            .joints
            .iter()
            .filter_map(|j| match j.kind {
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } | JointKind::RevoluteUnbounded { .. } => {
                    Some(LoggedJoint {
                        name: j.name.clone(),
                        idx_q: j.idx_q,
                        idx_v: j.idx_v,
                        unbounded: matches!(j.kind, JointKind::RevoluteUnbounded { .. }),
                    })
                }
                JointKind::Universe | JointKind::FreeFlyer => None,
            })
            .collect();
        Ok(Self {
            tree,
            link_frames,
            joints,
            contact_names: config.contact_names.clone(),
            foot_names: config.foot_names.clone(),
            nv: model.nv,
        })
    }

    /// The URDF link tree.
    pub fn tree(&self) -> &LinkTree {
        &self.tree
    }

    /// Writes each logged joint's effort as `effort(idx_v)` (its dof's generalised
    /// force), into `out` in `/joint_states` order. Allocation-free.
    pub fn fill_efforts(&self, out: &mut [f64], effort: impl Fn(usize) -> f64) {
        for (slot, joint) in out.iter_mut().zip(&self.joints) {
            *slot = effort(joint.idx_v);
        }
    }

    /// Names of the logged (moving) joints, in `/joint_states` order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The feet's names (their links), in the order of [`RobotSample::feet`].
    pub fn foot_names(&self) -> &[String] {
        &self.foot_names
    }
}

/// One contact point of one record.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactSample {
    /// World position, m.
    pub position: [f64; 3],
    /// Force on the robot, world frame, N.
    pub force: [f64; 3],
}

/// One foot of one record.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FootSample {
    /// Measured COP of the foot, world frame, m (meaningless when `normal_force` is 0).
    pub cop: [f64; 3],
    /// Total normal force, N.
    pub normal_force: f64,
    /// The ground's wrench on the foot about its link frame's origin, in that frame,
    /// `[force; torque]` (what an ankle force/torque sensor reads), N and N m.
    pub wrench: [f64; 6],
}

/// One logged instant of a multibody robot. Every buffer is sized at creation; write
/// them in place.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSample {
    /// Time, s.
    pub t: f64,
    /// World placement of every URDF link, in [`LinkTree::links`] order.
    pub link_poses: Vec<Se3>,
    /// Moving joints' positions, rad or m.
    pub joint_position: Vec<f64>,
    /// Moving joints' velocities.
    pub joint_velocity: Vec<f64>,
    /// Moving joints' efforts (the generalised force on each joint's dof).
    pub joint_effort: Vec<f64>,
    /// Centre of mass, world, m.
    pub com: [f64; 3],
    /// Centre-of-mass velocity, m/s.
    pub com_velocity: [f64; 3],
    /// Centre-of-mass acceleration, m/s².
    pub com_acceleration: [f64; 3],
    /// One entry per contact point, in the configured order.
    pub contacts: Vec<ContactSample>,
    /// One entry per foot, in the configured order.
    pub feet: Vec<FootSample>,
    /// Overall COP, world, m (meaningless with no foot contact).
    pub cop: [f64; 3],
    /// Whether any link other than a foot touches the terrain.
    pub non_foot_contact: bool,
    /// The state estimator's view beside the truth, when the run has one.
    pub estimate: Option<EstimateSample>,
}

impl RobotSample {
    fn new(layout: &RobotLayout) -> Self {
        let nj = layout.joints.len();
        Self {
            t: 0.0,
            link_poses: vec![Se3::identity(); layout.tree.links.len()],
            joint_position: vec![0.0; nj],
            joint_velocity: vec![0.0; nj],
            joint_effort: vec![0.0; nj],
            com: [0.0; 3],
            com_velocity: [0.0; 3],
            com_acceleration: [0.0; 3],
            contacts: vec![ContactSample::default(); layout.contact_names.len()],
            feet: vec![FootSample::default(); layout.foot_names.len()],
            cop: [0.0; 3],
            non_foot_contact: false,
            estimate: None,
        }
    }

    /// Copies link placements from `data.o_m_f` (call `forward_kinematics` and
    /// `frame_placements` first), and joint positions from `q`, velocities from `v`
    /// and efforts from `tau` (both of length nv; None writes zeros). Allocation-free.
    pub fn set_kinematics(
        &mut self,
        layout: &RobotLayout,
        data: &Data,
        q: &[f64],
        v: Option<&[f64]>,
        tau: Option<&[f64]>,
    ) {
        for (pose, &frame) in self.link_poses.iter_mut().zip(&layout.link_frames) {
            if let Some(placement) = data.o_m_f.get(frame) {
                *pose = *placement;
            }
        }
        let at = |x: Option<&[f64]>, i: usize| x.filter(|x| x.len() == layout.nv).map_or(0.0, |x| x[i]);
        for (k, joint) in layout.joints.iter().enumerate() {
            let i = joint.idx_q;
            self.joint_position[k] = match (joint.unbounded, q.get(i), q.get(i + 1)) {
                (true, Some(&c), Some(&s)) => s.atan2(c),
                (false, Some(&x), _) => x,
                _ => f64::NAN,
            };
            self.joint_velocity[k] = at(v, joint.idx_v);
            self.joint_effort[k] = at(tau, joint.idx_v);
        }
    }
}

/// Writes a multibody run to an MCAP file for Foxglove from a non-real-time thread:
/// `record_with` never blocks, locks or allocates (DESIGN §9); see the module docs for
/// the channels.
pub struct RobotLogger {
    pool: RecordPool<RobotSample>,
    layout: RobotLayout,
}

impl std::fmt::Debug for RobotLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotLogger")
            .field("path", &self.pool.path())
            .field("recorded", &self.pool.recorded())
            .field("dropped", &self.pool.dropped())
            .finish_non_exhaustive()
    }
}

/// The JSON channels' ids ([`RobotLogFormat::Foxglove`]).
struct JsonChannels {
    description: u16,
    tf: u16,
    joint_states: u16,
    scene: u16,
    forces: u16,
    estimate: u16,
}

impl JsonChannels {
    fn add(writer: &mut McapWriter) -> Result<Self, LogError> {
        let mut channel = |topic: &str, schema_name: &str, schema: Value| -> Result<u16, LogError> {
            let schema_id = writer.add_schema(schema_name, "jsonschema", &serde_json::to_vec(&schema)?)?;
            Ok(writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?)
        };
        Ok(Self {
            description: channel("/robot_description", "std_msgs/msg/String", string_schema())?,
            tf: channel("/tf", "foxglove.FrameTransforms", frame_transforms_schema())?,
            joint_states: channel("/joint_states", "sensor_msgs/msg/JointState", joint_state_schema())?,
            scene: channel("/contacts", "foxglove.SceneUpdate", scene_update_schema())?,
            forces: channel("/contact_forces", "poise.ContactForces", contact_forces_schema())?,
            estimate: channel("/estimate", "poise.StateEstimate", super::estimate::schema())?,
        })
    }
}

enum Channels {
    Json(JsonChannels),
    Ros2(Ros2Channels),
}

/// MCAP channel ids and what the writer thread needs to encode a record.
pub(crate) struct RobotChannels {
    channels: Channels,
    display_urdf: String,
    world_frame: String,
    force_scale: f64,
    layout: RobotLayout,
    buf: Vec<u8>,
}

impl RobotLogger {
    /// Creates (truncates) the file, writes the header, schemas, channels and the URDF
    /// attachment, allocates the record pool and starts the writer thread.
    pub fn create(path: impl AsRef<Path>, model: &Model, config: RobotLogConfig) -> Result<Self, LogError> {
        config.validate()?;
        let tree = LinkTree::from_urdf(&config.urdf)?;
        let layout = RobotLayout::new(model, tree, &config)?;
        let display = display_urdf(&config.urdf)?;
        let path = path.as_ref().to_path_buf();
        let mut writer = open_writer(&path, config.compression, config.format.mcap_profile())?;
        let channels = match config.format {
            RobotLogFormat::Foxglove => Channels::Json(JsonChannels::add(&mut writer)?),
            RobotLogFormat::Ros2 => Channels::Ros2(Ros2Channels::add(&mut writer, &config.foot_names)?),
        };
        writer.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "robot_description.urdf".to_owned(),
            media_type: "application/xml".to_owned(),
            data: std::borrow::Cow::Borrowed(display.as_bytes()),
        })?;
        let mut metadata = config.metadata.clone();
        metadata.insert("robot".to_owned(), model.name.clone());
        writer.write_metadata(&mcap::records::Metadata {
            name: "poise.run".to_owned(),
            metadata,
        })?;
        let records = (0..config.capacity).map(|_| RobotSample::new(&layout)).collect();
        let channels = RobotChannels {
            channels,
            display_urdf: display,
            world_frame: config.world_frame.clone(),
            force_scale: config.force_scale,
            layout: layout.clone(),
            buf: Vec::with_capacity(64 * 1024),
        };
        let policy = FlushPolicy {
            when_full: config.when_full,
            chunk_size: config.chunk_size,
            flush_interval: config.flush_interval,
        };
        let pool = RecordPool::start(path, writer, channels, records, policy, "poise-robot-mcap")?;
        Ok(Self { pool, layout })
    }

    /// How the model maps onto the record (pass it to [`RobotSample::set_kinematics`]).
    pub fn layout(&self) -> &RobotLayout {
        &self.layout
    }

    /// Fills a free record in place and queues it; never blocks or allocates. The
    /// record is recycled: write every field that matters. Returns false (and counts a
    /// drop) when the writer lags by the pool's capacity.
    pub fn record_with<F: FnOnce(&mut RobotSample)>(&mut self, fill: F) -> bool {
        self.pool.record_with(fill)
    }

    /// Records dropped so far.
    pub fn dropped(&self) -> u64 {
        self.pool.dropped()
    }

    /// Drains the queue, writes the summary and footer, and joins the writer thread.
    pub fn finish(mut self) -> Result<LogSummary, LogError> {
        self.pool.finish()
    }
}

impl PooledRecord for RobotSample {
    type Channels = RobotChannels;

    fn write(&self, writer: &mut McapWriter, ch: &mut RobotChannels, sequence: u32) -> Result<WriteCount, LogError> {
        let time = time_ns(self.t);
        let mut buf = std::mem::take(&mut ch.buf);
        let count = match &ch.channels {
            Channels::Json(json) => self.write_json(writer, ch, json, &mut buf, sequence, time),
            Channels::Ros2(ros2) => {
                let ctx = Ros2Context {
                    layout: &ch.layout,
                    world_frame: &ch.world_frame,
                    force_scale: ch.force_scale,
                    display_urdf: &ch.display_urdf,
                };
                ros2::robot::write(self, &ctx, ros2, writer, &mut buf, sequence, time)
            }
        };
        ch.buf = buf;
        count
    }

    fn restore(&mut self, ch: &RobotChannels) {
        let layout = &ch.layout;
        let joints = layout.joints.len();
        self.link_poses.resize(layout.tree.links.len(), Se3::identity());
        self.joint_position.resize(joints, 0.0);
        self.joint_velocity.resize(joints, 0.0);
        self.joint_effort.resize(joints, 0.0);
        self.contacts
            .resize(layout.contact_names.len(), ContactSample::default());
        self.feet.resize(layout.foot_names.len(), FootSample::default());
    }
}

impl RobotSample {
    fn write_json(
        &self,
        writer: &mut McapWriter,
        ch: &RobotChannels,
        json: &JsonChannels,
        buf: &mut Vec<u8>,
        sequence: u32,
        time: u64,
    ) -> Result<WriteCount, LogError> {
        let stamp = stamp(time);
        let mut count = WriteCount::default();
        let mut put = |writer: &mut McapWriter, buf: &mut Vec<u8>, channel_id: u16, msg: &Value| {
            buf.clear();
            serde_json::to_writer(&mut *buf, msg)?;
            count.put(writer, channel_id, sequence, time, buf)
        };
        if sequence == 0 {
            put(writer, buf, json.description, &json!({ "data": ch.display_urdf }))?;
        }
        put(writer, buf, json.tf, &self.transforms(ch, &stamp))?;
        put(
            writer,
            &mut *buf,
            json.joint_states,
            &self.joint_states(&ch.layout, &stamp),
        )?;
        put(writer, buf, json.scene, &self.scene(ch, &stamp))?;
        put(writer, buf, json.forces, &self.forces(&ch.layout))?;
        if let Some(estimate) = &self.estimate {
            put(writer, buf, json.estimate, &estimate.message(self.t))?;
        }
        Ok(count)
    }
}

impl RobotSample {
    /// `world` → root, then parent → child for every URDF joint.
    fn transforms(&self, ch: &RobotChannels, stamp: &Value) -> Value {
        let transforms: Vec<Value> = self
            .link_transforms(&ch.layout.tree, &ch.world_frame)
            .map(|(parent, child, pose)| transform(stamp, parent, child, &pose))
            .collect();
        json!({ "transforms": transforms })
    }

    /// `world` → root link, then parent → child link (relative placement) for every
    /// URDF joint: the transforms of `/tf` in either format.
    pub(crate) fn link_transforms<'a>(
        &'a self,
        tree: &'a LinkTree,
        world_frame: &'a str,
    ) -> impl Iterator<Item = (&'a str, &'a str, Se3)> + 'a {
        let root = self
            .link_poses
            .get(tree.root)
            .map(|pose| (world_frame, tree.links[tree.root].as_str(), *pose));
        let edges = tree.edges.iter().filter_map(|edge| {
            let (parent, child) = (self.link_poses.get(edge.parent)?, self.link_poses.get(edge.child)?);
            Some((
                tree.links[edge.parent].as_str(),
                tree.links[edge.child].as_str(),
                parent.inverse().compose(child),
            ))
        });
        root.into_iter().chain(edges)
    }

    fn joint_states(&self, layout: &RobotLayout, stamp: &Value) -> Value {
        json!({
            "header": { "stamp": ros_stamp(stamp), "frame_id": "" },
            "name": layout.joint_names().collect::<Vec<_>>(),
            "position": self.joint_position,
            "velocity": self.joint_velocity,
            "effort": self.joint_effort,
        })
    }

    /// Force arrows, the COM and the overall COP as one scene entity, replaced each time.
    fn scene(&self, ch: &RobotChannels, stamp: &Value) -> Value {
        let arrows: Vec<Value> = self
            .contacts
            .iter()
            .filter_map(|c| {
                force_arrow(c).map(|(rotation, norm)| {
                    let length = norm * ch.force_scale;
                    json!({
                        "pose": pose(&c.position, &rotation),
                        "shaft_length": length * 0.8,
                        "shaft_diameter": 0.008,
                        "head_length": length * 0.2,
                        "head_diameter": 0.02,
                        "color": { "r": 1.0, "g": 0.35, "b": 0.1, "a": 1.0 },
                    })
                })
            })
            .collect();
        let sphere = |p: &[f64; 3], d: f64, rgb: [f64; 3]| {
            json!({
                "pose": pose(p, &UnitQuaternion::identity()),
                "size": { "x": d, "y": d, "z": d },
                "color": { "r": rgb[0], "g": rgb[1], "b": rgb[2], "a": 1.0 },
            })
        };
        let spheres = vec![
            sphere(&self.com, 0.05, [0.1, 0.4, 1.0]),
            sphere(&self.cop, 0.03, [0.1, 0.8, 0.2]),
        ];
        let empty: [Value; 0] = [];
        json!({
            "deletions": empty,
            "entities": [{
                "timestamp": stamp,
                "frame_id": ch.world_frame,
                "id": "poise.contacts",
                "lifetime": { "sec": 0, "nsec": 0 },
                "frame_locked": false,
                "metadata": empty,
                "arrows": arrows,
                "cubes": empty, "spheres": spheres, "cylinders": empty, "lines": empty,
                "triangles": empty, "texts": empty, "models": empty,
            }],
        })
    }

    fn forces(&self, layout: &RobotLayout) -> Value {
        let points: Vec<Value> = layout
            .contact_names
            .iter()
            .zip(&self.contacts)
            .map(|(name, c)| json!({ "name": name, "position": c.position, "force": c.force }))
            .collect();
        let feet: Vec<Value> = layout
            .foot_names
            .iter()
            .zip(&self.feet)
            .map(|(name, f)| json!({ "name": name, "cop": f.cop, "normal_force": f.normal_force }))
            .collect();
        json!({
            "t": self.t,
            "points": points,
            "feet": feet,
            "cop": self.cop,
            "com": self.com,
            "com_velocity": self.com_velocity,
            "com_acceleration": self.com_acceleration,
            "non_foot_contact": self.non_foot_contact,
        })
    }
}

/// A ROS 2 `builtin_interfaces/Time` (`sec`, `nanosec`) from a Foxglove time (`sec`, `nsec`).
fn ros_stamp(stamp: &Value) -> Value {
    json!({ "sec": stamp["sec"], "nanosec": stamp["nsec"] })
}

/// The orientation of an arrow along a contact force (arrows, in Foxglove and in
/// RViz, point along their pose's +x axis) and the force's magnitude; None for a
/// contact that carries no (finite) force.
pub(crate) fn force_arrow(contact: &ContactSample) -> Option<(UnitQuaternion<f64>, f64)> {
    let f = Vector3::from(contact.force);
    let norm = f.norm();
    (norm > 1e-9 && norm.is_finite()).then(|| {
        let rotation = UnitQuaternion::rotation_between(&Vector3::x(), &(f / norm))
            .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI));
        (rotation, norm)
    })
}

fn stamp(time_ns: u64) -> Value {
    json!({ "sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000 })
}

pub(crate) fn quaternion_of(rotation: &nalgebra::Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation))
}

fn transform(stamp: &Value, parent: &str, child: &str, pose: &Se3) -> Value {
    let q = quaternion_of(&pose.rotation);
    let t = &pose.translation;
    json!({
        "timestamp": stamp,
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": { "x": t.x, "y": t.y, "z": t.z },
        "rotation": { "x": q.i, "y": q.j, "z": q.k, "w": q.w },
    })
}

fn pose(position: &[f64; 3], rotation: &UnitQuaternion<f64>) -> Value {
    json!({
        "position": { "x": position[0], "y": position[1], "z": position[2] },
        "orientation": { "x": rotation.i, "y": rotation.j, "z": rotation.k, "w": rotation.w },
    })
}

// JSON schemas (draft 2020-12) of the messages above: Foxglove recognises the
// well-known ones by name and uses the schema to type the fields in its plots.

fn object(props: Value) -> Value {
    json!({ "type": "object", "properties": props })
}

fn vec3_schema() -> Value {
    object(json!({ "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } }))
}

fn quaternion_schema() -> Value {
    object(json!({
        "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }, "w": { "type": "number" },
    }))
}

fn time_schema() -> Value {
    object(json!({ "sec": { "type": "integer" }, "nsec": { "type": "integer" } }))
}

fn numbers() -> Value {
    json!({ "type": "array", "items": { "type": ["number", "null"] } })
}

fn string_schema() -> Value {
    object(json!({ "data": { "type": "string" } }))
}

fn frame_transforms_schema() -> Value {
    let transform = object(json!({
        "timestamp": time_schema(),
        "parent_frame_id": { "type": "string" },
        "child_frame_id": { "type": "string" },
        "translation": vec3_schema(),
        "rotation": quaternion_schema(),
    }));
    object(json!({ "transforms": { "type": "array", "items": transform } }))
}

fn joint_state_schema() -> Value {
    object(json!({
        "header": object(json!({
            "stamp": object(json!({ "sec": { "type": "integer" }, "nanosec": { "type": "integer" } })),
            "frame_id": { "type": "string" },
        })),
        "name": { "type": "array", "items": { "type": "string" } },
        "position": numbers(),
        "velocity": numbers(),
        "effort": numbers(),
    }))
}

fn scene_update_schema() -> Value {
    let pose = object(json!({ "position": vec3_schema(), "orientation": quaternion_schema() }));
    let color = object(json!({
        "r": { "type": "number" }, "g": { "type": "number" }, "b": { "type": "number" }, "a": { "type": "number" },
    }));
    let arrow = object(json!({
        "pose": pose, "shaft_length": { "type": "number" }, "shaft_diameter": { "type": "number" },
        "head_length": { "type": "number" }, "head_diameter": { "type": "number" }, "color": color,
    }));
    let sphere = object(json!({ "pose": pose, "size": vec3_schema(), "color": color }));
    let entity = object(json!({
        "timestamp": time_schema(),
        "frame_id": { "type": "string" },
        "id": { "type": "string" },
        "lifetime": time_schema(),
        "frame_locked": { "type": "boolean" },
        "arrows": { "type": "array", "items": arrow },
        "spheres": { "type": "array", "items": sphere },
    }));
    object(json!({ "deletions": { "type": "array" }, "entities": { "type": "array", "items": entity } }))
}

fn contact_forces_schema() -> Value {
    let point = object(json!({ "name": { "type": "string" }, "position": numbers(), "force": numbers() }));
    let foot = object(json!({ "name": { "type": "string" }, "cop": numbers(), "normal_force": { "type": "number" } }));
    object(json!({
        "t": { "type": "number", "description": "time, s" },
        "points": { "type": "array", "items": point },
        "feet": { "type": "array", "items": foot },
        "cop": numbers(),
        "com": numbers(),
        "com_velocity": numbers(),
        "com_acceleration": numbers(),
        "non_foot_contact": { "type": "boolean" },
    }))
}
