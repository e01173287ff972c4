"""poise.WalkingController and poise.RobotDescription through the wheel: the command
it returns, its errors (a bad observation raises and the next good one works), its
commands between ticks, the robot description a user writes, and MuJoCo's layout
conversions. The closed loops are in test_mujoco.py (MuJoCo) and the Rust tests
(poise's plant); here the controller stands G1 on poise's plant for half a second,
fed the plant's foot wrenches computed in Python from its contact forces.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise

G = 9.81


def quat_to_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def foot_wrenches(robot, plant, frames):
    """Per foot, the contact forces' wrench about the foot frame origin, in that frame."""
    q = plant.state()["q"]
    c = plant.contacts()
    out = np.zeros((2, 6))
    for k, frame in enumerate(frames):
        m = robot.frame_placement(q, frame)
        r, p = m[:3, :3], m[:3, 3]
        on = np.asarray(c["foot"]) == k
        f = c["force"][on]
        arm = c["position"][on] - p
        out[k, :3] = r.T @ f.sum(axis=0)
        out[k, 3:] = r.T @ np.cross(arm, f).sum(axis=0)
    return out


@pytest.fixture(scope="module")
def g1():
    return poise.Robot.builtin("g1")


def test_the_command_has_the_robots_sizes_and_gains(g1):
    wc = poise.WalkingController("g1", joint_gains=(30.0, 2.0))
    q = wc.standing_posture()
    assert q.shape == (g1.nq,) and wc.nq == g1.nq and wc.nv == g1.nv
    assert wc.joint_names == g1.joint_names[1:]
    assert wc.sole_corners().shape == (2, 4, 3)
    assert wc.foot_frames == ("left_ankle_roll_link", "right_ankle_roll_link")
    cmd = wc.step(0.0, q, np.zeros(g1.nv))
    for key in ("tau", "q_des", "v_des", "kp", "kd"):
        assert cmd[key].shape == (g1.nv - 6,)
        assert np.all(np.isfinite(cmd[key]))
    assert np.all(cmd["kp"] == 30.0) and np.all(cmd["kd"] == 2.0)
    # At rest the joint targets are the posture one period on: q + ½ q̈ dt².
    assert np.abs(cmd["q_des"] - q[7:]).max() < 1e-3
    assert wc.stance == (True, True) and wc.is_standing
    assert wc.predicted_com.shape[0] == 2
    assert wc.support_polygon.shape == (2, 2)
    lo, hi = wc.support_polygon[:, 0], wc.support_polygon[:, 1]
    assert np.all(lo < hi)


def test_a_bad_observation_raises_and_the_next_good_one_works(g1):
    wc = poise.WalkingController("g1")
    q, v = wc.standing_posture(), np.zeros(g1.nv)
    wc.step(0.0, q, v)
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(poise.ModelError, match="non-finite"):
        wc.step(0.001, bad, v)
    with pytest.raises(ValueError, match=r"q has shape \(35,\), expected \(36,\)"):
        wc.step(0.001, q[:-1], v)
    with pytest.raises(poise.ModelError, match="quaternion"):
        turned = q.copy()
        turned[6] = 2.0
        wc.step(0.001, turned, v)
    with pytest.raises(poise.ModelError, match="does not follow"):
        wc.step(0.0, q, v)
    with pytest.raises(poise.ModelError, match=r"\(2, 6\)"):
        wc.step(0.001, q, v, np.zeros((2, 5)))
    cmd = wc.step(0.001, q, v)
    assert np.all(np.isfinite(cmd["tau"]))


def test_commands_between_ticks(g1):
    wc = poise.WalkingController("g1", max_steps=8)
    q, v = wc.standing_posture(), np.zeros(g1.nv)
    wc.step(0.0, q, v)
    with pytest.raises(poise.ConfigError, match="max_steps"):
        wc.walk(steps=20)
    with pytest.raises(poise.ConfigError, match="first_swing"):
        wc.set_footsteps(np.zeros((2, 2)), first_swing="middle")
    with pytest.raises(poise.ConfigError, match="finite"):
        wc.set_footsteps(np.array([[0.1, np.inf]]))
    wc.walk(steps=2, step_length=0.1)
    t = 0.0
    for _ in range(1300):  # into the first single support
        t += 1e-3
        wc.step(t, q, v)
    assert not wc.is_standing and wc.stance.count(True) == 1
    with pytest.raises(RuntimeError, match="walking"):
        wc.stand()


def test_bad_settings_are_config_errors():
    with pytest.raises(poise.ConfigError, match="horizon"):
        poise.WalkingController("g1", horizon=10**9)
    with pytest.raises(ValueError):
        poise.WalkingController("g1", formulation="Z")
    with pytest.raises(ValueError, match="solo12"):
        poise.WalkingController("solo12")
    with pytest.raises(poise.ConfigError, match="control_period"):
        poise.WalkingController("g1", control_period=-1.0)


def test_a_robot_description_written_by_hand(g1):
    builtin = poise.RobotDescription.builtin("g1")
    corners = builtin.sole_corners()
    frames = builtin.foot_frames
    text = _g1_urdf()
    d = poise.RobotDescription(
        text,
        [(frames[0], corners[0]), (frames[1], corners[1])],
        standing_joints={"left_knee_joint": 0.4, "right_knee_joint": 0.4},
        torque_limits=np.full(g1.nv - 6, 50.0),
        name="my g1",
    )
    assert d.name == "my g1" and d.nq == g1.nq
    assert np.all(d.torque_limits() == 50.0)
    knee = 7 + g1.joint_names.index("left_knee_joint") - 1
    assert d.standing_posture()[knee] == 0.4
    wc = poise.WalkingController(d)
    assert wc.standing_posture()[knee] == 0.4
    with pytest.raises(poise.ConfigError, match="unknown foot frame"):
        poise.RobotDescription(text, [("nowhere", corners[0]), (frames[1], corners[1])])
    with pytest.raises(poise.ConfigError, match=r"\(4, 3\)"):
        poise.RobotDescription(text, [(frames[0], corners[0][:3]), (frames[1], corners[1])])
    with pytest.raises(poise.ConfigError, match="unknown joint"):
        poise.RobotDescription(text, [(frames[0], corners[0]), (frames[1], corners[1])], standing_joints={"x": 1.0})
    with pytest.raises(poise.ConfigError, match="torque limit"):
        poise.RobotDescription(text, [(frames[0], corners[0]), (frames[1], corners[1])],
                               torque_limits=np.zeros(g1.nv - 6))


def _g1_urdf() -> str:
    import pathlib

    here = pathlib.Path(__file__).resolve()
    return (here.parents[2] / "rbd" / "robots" / "g1_29dof_rev_1_0.urdf").read_text()


def test_mujoco_layout_round_trip():
    rng = np.random.default_rng(3)
    q = rng.normal(size=10)
    q[3:7] /= np.linalg.norm(q[3:7])
    v = rng.normal(size=9)
    qpos, qvel = poise.to_mujoco(q, v)
    assert np.allclose(qpos[3:7], [q[6], q[3], q[4], q[5]])
    assert np.allclose(qvel[:3], quat_to_matrix(*q[3:7]) @ v[:3])
    assert np.allclose(qvel[3:], v[3:])
    q2, v2 = poise.from_mujoco(qpos, qvel)
    assert np.abs(q2 - q).max() < 1e-14 and np.abs(v2 - v).max() < 1e-14
    with pytest.raises(ValueError):
        poise.from_mujoco(np.zeros(6), np.zeros(5))
    with pytest.raises(ValueError, match="quaternion"):
        poise.from_mujoco(np.zeros(8), np.zeros(7))


def test_it_stands_g1_on_poises_plant_from_the_plants_wrenches(g1):
    plant = poise.MultibodyPlant("g1")
    plant.step_posture(1000)  # 0.5 s settling on the PD posture
    wc = poise.WalkingController("g1")
    frames = wc.foot_frames
    z0 = plant.state()["q"][2]
    for k in range(500):  # 0.5 s at 1 kHz, the plant at 2 kHz
        s = plant.state()
        cmd = wc.step(s["t"], s["q"], s["v"], foot_wrenches(g1, plant, frames))
        plant.step(cmd["tau"])
        plant.step(cmd["tau"])
    s = plant.state()
    assert abs(s["q"][2] - z0) < 0.02
    assert wc.measured_cop is not None
    load = foot_wrenches(g1, plant, frames)[:, 2].sum()
    assert abs(load - plant.mass * G) < 0.05 * plant.mass * G


def test_step_sensors_estimates_a_still_robot_and_refuses_a_bad_reading(g1):
    """A G1 standing still as its sensors tell it (joints at the standing posture,
    the IMU level and at rest, half the weight on each foot): the estimated base
    stays where the posture puts it, at rest; a NaN gyro, a short joint vector, a
    missing or NaN foot wrench raise, and the next good reading works."""
    wc = poise.WalkingController("g1")
    q0 = wc.standing_posture()
    joints, rates = q0[7:].copy(), np.zeros(g1.nv - 6)
    weight = g1.total_mass * G
    wrenches = np.zeros((2, 6))
    wrenches[:, 2] = weight / 2
    level = (0.0, 0.0, 0.0, 1.0)
    for k in range(50):
        cmd = wc.step_sensors(1e-3 * (k + 1), joints, rates, level, (0, 0, 0), (0, 0, G), wrenches)
        assert np.all(np.isfinite(cmd["tau"]))
    q, v = wc.estimated_state()
    assert q.shape == (g1.nq,) and v.shape == (g1.nv,)
    # The standing posture's base is level: the estimate keeps it, at rest.
    assert np.abs(q[:3] - q0[:3]).max() < 1e-3
    assert np.abs(v[:6]).max() < 1e-3
    assert np.allclose(q[7:], joints)
    with pytest.raises(poise.ModelError, match="imu_angular_velocity"):
        wc.step_sensors(0.051, joints, rates, level, (np.nan, 0, 0), (0, 0, G), wrenches)
    with pytest.raises(ValueError, match="joint_positions"):
        wc.step_sensors(0.051, joints[:-1], rates, level, (0, 0, 0), (0, 0, G), wrenches)
    with pytest.raises(poise.ModelError, match="imu_quat"):
        wc.step_sensors(0.051, joints, rates, (0, 0, 0, 0.5), (0, 0, 0), (0, 0, G), wrenches)
    with pytest.raises(ValueError, match="foot_wrenches"):
        wc.step_sensors(0.051, joints, rates, level, (0, 0, 0), (0, 0, G), wrenches[:1])
    nan_wrench = wrenches.copy()
    nan_wrench[1, 2] = np.nan
    with pytest.raises(poise.ModelError, match="foot_wrenches"):
        wc.step_sensors(0.051, joints, rates, level, (0, 0, 0), (0, 0, G), nan_wrench)
    wc.step_sensors(0.051, joints, rates, level, (0, 0, 0), (0, 0, G), wrenches)
