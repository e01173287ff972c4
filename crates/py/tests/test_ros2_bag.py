"""``--log-format ros2``: the robot log as a ROS 2 bag, read by two independent readers.

``rosbags`` decodes the CDR messages with its own definitions of the ROS 2 Humble
types (not the schemas in the file); ``mcap-ros2-support`` decodes them with the
``ros2msg`` schemas the file carries. Both must decode every message, agree with
each other, and agree with the Foxglove-format log of the same (deterministic) run.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise

rosbags_reader = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")
mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2 = pytest.importorskip("mcap_ros2.decoder")

FEET = ("left_ankle_roll_link", "right_ankle_roll_link")
TOPICS = {
    "/robot_description": "std_msgs/msg/String",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/contacts": "visualization_msgs/msg/MarkerArray",
    "/wrench/left_ankle_roll_link": "geometry_msgs/msg/WrenchStamped",
    "/wrench/right_ankle_roll_link": "geometry_msgs/msg/WrenchStamped",
    "/com": "geometry_msgs/msg/PointStamped",
}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """The same g1-stand run logged twice: as a ROS 2 bag and in Foxglove's format."""
    d = tmp_path_factory.mktemp("ros2")
    bag, fox = d / "stand.mcap", d / "stand_foxglove.mcap"
    r = poise.walk("g1-stand", log=str(bag), log_every=100, log_format="ros2")
    poise.walk("g1-stand", log=str(fox), log_every=100)
    return bag, fox, r


def rosbags_messages(path):
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    out = []
    with rosbags_reader.Reader(path) as reader:
        for connection, timestamp, raw in reader.messages():
            out.append((connection.topic, connection.msgtype, timestamp, store.deserialize_cdr(raw, connection.msgtype)))
    return out


def mcap_messages(path):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2.DecoderFactory()])
        return [(c.topic, s.name, m.log_time, d) for s, c, m, d in reader.iter_decoded_messages(log_time_order=False)]


def test_every_message_decodes_in_rosbags_and_mcap_ros2_with_the_official_types(logs):
    bag, _, result = logs
    a, b = rosbags_messages(bag), mcap_messages(bag)
    assert len(a) == len(b) == 1 + result.log["records"] * (len(TOPICS) - 1)
    for (topic, msgtype, _, _), (topic_b, name, _, _) in zip(a, b):
        assert TOPICS[topic] == msgtype == name and topic == topic_b
    for (topic, _, t, x), (_, _, t_b, y) in zip(a, b):
        assert t == t_b
        if topic == "/joint_states":
            assert list(x.name) == list(y.name)
            np.testing.assert_array_equal(x.position, y.position)
            np.testing.assert_array_equal(x.effort, y.effort)
            assert (x.header.stamp.sec, x.header.stamp.nanosec) == (y.header.stamp.sec, y.header.stamp.nanosec)
        elif topic == "/tf":
            assert [s.child_frame_id for s in x.transforms] == [s.child_frame_id for s in y.transforms]
            assert [s.transform.rotation.w for s in x.transforms] == [s.transform.rotation.w for s in y.transforms]
        elif topic.startswith("/wrench/"):
            assert x.header.frame_id == y.header.frame_id == topic.split("/")[-1]
            assert (x.wrench.force.z, x.wrench.torque.y) == (y.wrench.force.z, y.wrench.torque.y)
        elif topic == "/contacts":
            assert x.markers[0].action == 3  # DELETEALL first
            assert [m.type for m in x.markers] == [m.type for m in y.markers]
            assert [m.scale.x for m in x.markers] == [m.scale.x for m in y.markers]
        elif topic == "/robot_description":
            assert x.data == y.data and x.data.startswith("<robot")


def test_the_bag_holds_what_the_foxglove_log_of_the_same_run_holds(logs):
    bag, fox, _ = logs
    ros = rosbags_messages(bag)
    log = poise.read_log(str(fox), strict=True)
    joints = [x for topic, _, _, x in ros if topic == "/joint_states"]
    np.testing.assert_array_equal(np.array([j.position for j in joints]), log["/joint_states"]["position"])
    np.testing.assert_array_equal(np.array([j.velocity for j in joints]), log["/joint_states"]["velocity"])
    assert list(joints[0].name) == list(log["/joint_states"]["name"][0])
    tf = [x for topic, _, _, x in ros if topic == "/tf"]
    np.testing.assert_array_equal(
        np.array([[s.transform.translation.x for s in m.transforms] for m in tf]), log["/tf"]["transforms.translation.x"]
    )
    assert [s.child_frame_id for s in tf[0].transforms] == list(log["/tf"]["transforms.child_frame_id"][0])
    com = np.array([[m.point.x, m.point.y, m.point.z] for topic, _, _, m in ros if topic == "/com"])
    np.testing.assert_array_equal(com, log["/contact_forces"]["com"])
    # Each foot's wrench is its contact points' forces in the foot frame: the same
    # magnitude as their world-frame sum in the Foxglove log.
    names, forces = log["/contact_forces"]["points.name"][0], log["/contact_forces"]["points.force"]
    for foot in FEET:
        wrench = [m.wrench.force for topic, _, _, m in ros if topic == f"/wrench/{foot}"]
        local = np.linalg.norm([[f.x, f.y, f.z] for f in wrench], axis=1)
        mine = np.array([n.startswith(foot + "/") for n in names])
        world = np.linalg.norm(forces[:, mine, :].sum(axis=1), axis=1)
        np.testing.assert_allclose(local, world, rtol=1e-12, atol=1e-9)
        assert world.mean() > 100.0  # each foot carries weight: the check is not on zeros


def test_a_bad_log_format_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"unknown log format `ros1` \(foxglove, ros2\)"):
        poise.walk("g1-stand", log=str(tmp_path / "x.mcap"), log_format="ros1")
    plant = poise.MultibodyPlant("g1")
    with pytest.raises(ValueError, match="unknown log format"):
        plant.start_log(str(tmp_path / "y.mcap"), format="bag")
    plant.start_log(str(tmp_path / "z.mcap"), format="ros2")
    plant.step_posture(50)
    summary = plant.stop_log()
    assert summary["records"] == 5
    assert {t for t, *_ in rosbags_messages(tmp_path / "z.mcap")} == set(TOPICS)


def test_read_log_decodes_the_bag_by_its_schemas(logs):
    bag, fox, _ = logs
    ros = poise.read_log(str(bag), strict=True)
    log = poise.read_log(str(fox), strict=True)
    assert set(ros) == set(TOPICS)
    np.testing.assert_array_equal(ros["/joint_states"]["position"], log["/joint_states"]["position"])
    assert (ros["/joint_states"]["name"] == log["/joint_states"]["name"]).all()
    np.testing.assert_array_equal(ros["/joint_states"]["header.stamp.nanosec"], log["/joint_states"]["header.stamp.nanosec"])
    np.testing.assert_array_equal(ros["/tf"]["transforms.transform.translation.x"], log["/tf"]["transforms.translation.x"])
    assert (ros["/tf"]["transforms.child_frame_id"] == log["/tf"]["transforms.child_frame_id"]).all()
    np.testing.assert_array_equal(np.stack([ros["/com"][f"point.{a}"] for a in "xyz"], axis=1), log["/contact_forces"]["com"])
    assert ros["/contacts"]["markers.action"][0, 0] == 3 and ros["/robot_description"]["data"][0].startswith("<robot")
