//! The ROS 2 message types poise writes: their `ros2msg` definitions (the text a bag
//! carries as its schema: the type's own `.msg`, then every type it uses, each after
//! a `MSG: package/Type` line) and their CDR encoders, field by field in definition
//! order.

use super::cdr::Cdr;

const SEPARATOR: &str = "================================================================================\n";

const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const DURATION: (&str, &str) = ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n");
const HEADER: (&str, &str) = ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n");
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
const POINT: (&str, &str) = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n");
const QUATERNION: (&str, &str) = (
    "geometry_msgs/Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
);
const POSE: (&str, &str) = (
    "geometry_msgs/Pose",
    "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
);
const TRANSFORM: (&str, &str) = (
    "geometry_msgs/Transform",
    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
);
const TRANSFORM_STAMPED: (&str, &str) = (
    "geometry_msgs/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
);
const WRENCH: (&str, &str) = (
    "geometry_msgs/Wrench",
    "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
);
const COLOR: (&str, &str) = ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n");
const COMPRESSED_IMAGE: (&str, &str) = (
    "sensor_msgs/CompressedImage",
    "std_msgs/Header header\nstring format\nuint8[] data\n",
);
const UV_COORDINATE: (&str, &str) = ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n");
const MESH_FILE: (&str, &str) = ("visualization_msgs/MeshFile", "string filename\nuint8[] data\n");
const MARKER: (&str, &str) = (
    "visualization_msgs/Marker",
    "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\n\
     int32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n\
     int32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
     std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
     geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
     bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n\
     sensor_msgs/CompressedImage texture\nvisualization_msgs/UVCoordinate[] uv_coordinates\nstring text\n\
     string mesh_resource\nvisualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n",
);

/// One ROS 2 message type: its name (`package/msg/Type`) and its `ros2msg` definition.
pub(crate) struct MessageType {
    pub name: &'static str,
    pub definition: String,
}

fn message_type(name: &'static str, main: &str, uses: &[(&str, &str)]) -> MessageType {
    let mut definition = main.to_owned();
    for (dep, text) in uses {
        definition.push_str(SEPARATOR);
        definition.push_str("MSG: ");
        definition.push_str(dep);
        definition.push('\n');
        definition.push_str(text);
    }
    MessageType { name, definition }
}

pub(crate) fn string_type() -> MessageType {
    message_type("std_msgs/msg/String", "string data\n", &[])
}

pub(crate) fn tf_message_type() -> MessageType {
    message_type(
        "tf2_msgs/msg/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
        &[TRANSFORM_STAMPED, HEADER, TIME, TRANSFORM, VECTOR3, QUATERNION],
    )
}

pub(crate) fn joint_state_type() -> MessageType {
    message_type(
        "sensor_msgs/msg/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        &[HEADER, TIME],
    )
}

pub(crate) fn wrench_stamped_type() -> MessageType {
    message_type(
        "geometry_msgs/msg/WrenchStamped",
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
        &[HEADER, TIME, WRENCH, VECTOR3],
    )
}

pub(crate) fn point_stamped_type() -> MessageType {
    message_type(
        "geometry_msgs/msg/PointStamped",
        "std_msgs/Header header\ngeometry_msgs/Point point\n",
        &[HEADER, TIME, POINT],
    )
}

pub(crate) fn marker_array_type() -> MessageType {
    message_type(
        "visualization_msgs/msg/MarkerArray",
        "visualization_msgs/Marker[] markers\n",
        &[
            MARKER,
            HEADER,
            TIME,
            POSE,
            POINT,
            QUATERNION,
            VECTOR3,
            COLOR,
            DURATION,
            COMPRESSED_IMAGE,
            UV_COORDINATE,
            MESH_FILE,
        ],
    )
}

/// `builtin_interfaces/Time` of a log time in ns.
pub(crate) fn time(w: &mut Cdr<'_>, time_ns: u64) {
    let sec = i32::try_from(time_ns / 1_000_000_000).unwrap_or(i32::MAX);
    w.i32(sec).u32((time_ns % 1_000_000_000) as u32);
}

pub(crate) fn header(w: &mut Cdr<'_>, time_ns: u64, frame_id: &str) {
    time(w, time_ns);
    w.string(frame_id);
}

pub(crate) fn vector3(w: &mut Cdr<'_>, v: [f64; 3]) {
    w.f64(v[0]).f64(v[1]).f64(v[2]);
}

/// `x, y, z, w`.
pub(crate) fn quaternion(w: &mut Cdr<'_>, q: [f64; 4]) {
    w.f64(q[0]).f64(q[1]).f64(q[2]).f64(q[3]);
}

/// One `geometry_msgs/TransformStamped`.
pub(crate) fn transform_stamped(
    w: &mut Cdr<'_>,
    time_ns: u64,
    parent: &str,
    child: &str,
    translation: [f64; 3],
    rotation: [f64; 4],
) {
    header(w, time_ns, parent);
    w.string(child);
    vector3(w, translation);
    quaternion(w, rotation);
}

/// The parts of a `visualization_msgs/Marker` poise draws: arrows and spheres, added
/// in `frame_id`, living until the next message replaces them.
pub(crate) struct Marker<'a> {
    pub frame_id: &'a str,
    pub ns: &'a str,
    pub id: i32,
    /// `Marker.ARROW` (0) or `Marker.SPHERE` (2).
    pub kind: i32,
    /// `Marker.ADD` (0) or `Marker.DELETEALL` (3).
    pub action: i32,
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    /// Arrow: length, shaft diameter, head diameter. Sphere: the diameters.
    pub scale: [f64; 3],
    pub color: [f32; 4],
}

pub(crate) const ARROW: i32 = 0;
pub(crate) const SPHERE: i32 = 2;
pub(crate) const ADD: i32 = 0;
pub(crate) const DELETE_ALL: i32 = 3;

pub(crate) fn marker(w: &mut Cdr<'_>, time_ns: u64, m: &Marker<'_>) {
    header(w, time_ns, m.frame_id);
    w.string(m.ns).i32(m.id).i32(m.kind).i32(m.action);
    vector3(w, m.position);
    quaternion(w, m.orientation);
    vector3(w, m.scale);
    for c in m.color {
        w.f32(c);
    }
    w.i32(0).u32(0); // lifetime: forever (replaced by the next message)
    w.bool(false); // frame_locked
    w.len(0).len(0); // points, colors
    w.string(""); // texture_resource
    header(w, 0, ""); // texture: an empty CompressedImage
    w.string("").len(0);
    w.len(0); // uv_coordinates
    w.string("").string(""); // text, mesh_resource
    w.string("").len(0); // mesh_file
    w.bool(false); // mesh_use_embedded_materials
}
