"""poise on MuJoCo (crates/py/examples/walk_in_mujoco.py): the G1 model, the (q, v)
conversions, the foot wrenches, the WBC standing and poise.WalkingController
standing and walking on a plant we did not write.

Checked against MuJoCo's own physics, not stored numbers: poise's COM, frame
placements, frame velocities and joint-space inertia against MuJoCo's after the
conversion; the foot wrenches against MuJoCo's per-body external forces
(``cfrc_ext``) and against statics (Σ f = m g, overall COP under the COM); the
standing controller by survival, with a zero-torque twin that must fall.
"""

from __future__ import annotations

import importlib.util
import pathlib
import sys

import numpy as np
import pytest

import poise

mujoco = pytest.importorskip("mujoco")

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "walk_in_mujoco.py"
G = 9.81


def _load():
    spec = importlib.util.spec_from_file_location("walk_in_mujoco", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def wim():
    return _load()


@pytest.fixture(scope="module")
def robot():
    return poise.Robot.builtin("g1")


@pytest.fixture(scope="module")
def model(wim):
    return wim.build_model()


def random_state(robot, seed):
    q = robot.random_configuration(seed)
    v = np.random.default_rng(seed).normal(size=robot.nv)
    return q, v


# --- model -------------------------------------------------------------------------


def test_model_matches_poise(wim, robot, model):
    m = model
    assert wim.hinge_names(m) == robot.joint_names[1:]
    assert (m.nq, m.nv, m.nu) == (robot.nq, robot.nv, robot.nv - 6)
    assert np.array_equal(m.actuator_ctrlrange[:, 1], robot.effort_limit[6:])
    assert np.array_equal(m.actuator_ctrlrange[:, 0], -robot.effort_limit[6:])
    assert np.all(m.actuator_ctrllimited == 1)
    assert np.all(m.dof_armature == 0) and np.all(m.dof_damping == 0)
    assert abs(m.body_mass.sum() - robot.total_mass) < 1e-9
    # Only the 8 sole spheres and the plane can collide.
    spheres = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert len(spheres) == 9
    d = mujoco.MjData(m)
    for seed in range(3):
        assert wim.check_mass_matrix(m, d, robot, robot.random_configuration(seed)) < 1e-9


def test_joint_order_check_catches_a_permutation(wim, model, robot):
    class Swapped:
        """poise's G1 with two joints swapped."""

        def __init__(self, robot):
            names = list(robot.joint_names)
            names[4], names[5] = names[5], names[4]
            self.joint_names = names
            self.nq, self.nv = robot.nq, robot.nv
            self.effort_limit, self.total_mass = robot.effort_limit, robot.total_mass

    wim.check_model(model, robot)
    with pytest.raises(ValueError, match="joint order"):
        wim.check_model(model, Swapped(robot))


def test_sole_spheres_touch_at_the_corners(wim, model, robot):
    """Each sphere's lowest point is the controller's sole corner (world, via poise's
    frame placement)."""
    m = model
    d = mujoco.MjData(m)
    q = wim.standing_posture()
    wim.set_state(m, d, q, np.zeros(robot.nv))
    corners = wim.poise_sole_corners()
    for k, foot in enumerate(wim.FEET):
        pose = robot.frame_placement(q, foot)
        for c in range(4):
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{foot}_corner{c}")
            bottom = d.geom_xpos[g] - np.array([0.0, 0.0, m.geom_size[g][0]])
            expected = pose[:3, :3] @ corners[k, c] + pose[:3, 3]
            assert np.abs(bottom - expected).max() < 1e-12


# --- conversions -------------------------------------------------------------------


def test_conversion_round_trip(wim, robot):
    for seed in range(5):
        q, v = random_state(robot, seed)
        qpos, qvel = wim.pinocchio_to_mujoco(q, v)
        assert qpos[3] == q[6] and np.array_equal(qpos[4:7], q[3:6])  # wxyz vs xyzw
        assert np.array_equal(qpos[7:], q[7:]) and np.array_equal(qvel[6:], v[6:])
        assert np.array_equal(qvel[3:6], v[3:6])  # angular: body frame in both
        q2, v2 = wim.mujoco_to_pinocchio(qpos, qvel)
        assert np.abs(q2 - q).max() < 1e-15 and np.abs(v2 - v).max() < 1e-14
        qpos2, qvel2 = wim.pinocchio_to_mujoco(q2, v2)
        assert np.abs(qpos2 - qpos).max() < 1e-15 and np.abs(qvel2 - qvel).max() < 1e-14


def test_conversions_against_mujoco_physics(wim, robot, model):
    """After the conversion MuJoCo and poise agree on the COM, the foot and pelvis
    placements and their world velocities (LOCAL_WORLD_ALIGNED Jacobian @ v vs
    mj_objectVelocity at the frame origin); a conversion that forgot to rotate the
    base linear velocity would not."""
    m = model
    d = mujoco.MjData(m)
    for seed in range(4):
        q, v = random_state(robot, seed)
        d.qpos[:], d.qvel[:] = wim.pinocchio_to_mujoco(q, v)
        mujoco.mj_forward(m, d)
        assert np.abs(robot.com(q) - d.subtree_com[1]).max() < 1e-9
        naive_error = 0.0
        for frame in wim.FEET + (wim.PELVIS,):
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, frame)
            pose = robot.frame_placement(q, frame)
            assert np.abs(pose[:3, 3] - d.xpos[body]).max() < 1e-9
            assert np.abs(pose[:3, :3] - d.xmat[body].reshape(3, 3)).max() < 1e-9
            if frame == wim.PELVIS:
                continue
            twist = robot.frame_jacobian(q, frame, "local_world_aligned") @ v
            assert np.abs(twist - wim.frame_velocity(m, d, frame)).max() < 1e-9
            naive = v.copy()
            naive[:3] = d.qvel[:3]  # world linear velocity taken as base-frame
            naive_error = max(naive_error, np.abs(robot.frame_jacobian(q, frame) @ naive - twist).max())
        assert naive_error > 1e-3


@pytest.mark.skipif(not hasattr(poise, "from_mujoco"), reason="this wheel has no poise.from_mujoco yet")
def test_wheel_conversions_match_the_reference(wim, robot):
    for seed in range(5):
        q, v = random_state(robot, seed)
        qpos, qvel = wim.pinocchio_to_mujoco(q, v)
        wq, wv = poise.to_mujoco(q, v)
        assert np.abs(np.asarray(wq) - qpos).max() < 1e-14 and np.abs(np.asarray(wv) - qvel).max() < 1e-14
        pq, pv = poise.from_mujoco(qpos, qvel)
        assert np.abs(np.asarray(pq) - q).max() < 1e-14 and np.abs(np.asarray(pv) - v).max() < 1e-14


# --- foot wrenches -----------------------------------------------------------------


@pytest.fixture(scope="module")
def standing(wim, model):
    """MuJoCo's G1 after 1 s of StandingWbc from rest on the ground."""
    d = mujoco.MjData(model)
    r = wim.simulate(wim.StandingWbc(), duration=1.0, m=model, d=d)
    assert r.survived, r.reason
    mujoco.mj_forward(model, d)
    return d


def test_foot_wrenches_against_cfrc_ext(wim, model, standing):
    """The same wrenches from MuJoCo's own per-body contact forces (cfrc_ext: [torque;
    force] about the root's subtree COM, world axes), moved to the foot origin and
    into the foot frame."""
    m, d = model, mujoco.MjData(model)
    d.qpos[:], d.qvel[:], d.ctrl[:] = standing.qpos, standing.qvel, standing.ctrl
    mujoco.mj_forward(m, d)
    mujoco.mj_rnePostConstraint(m, d)
    ours = wim.foot_wrenches(m, d)
    centre = d.subtree_com[m.body_rootid[1]]
    for k, foot in enumerate(wim.FEET):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, foot)
        torque_c, force = d.cfrc_ext[b, :3], d.cfrc_ext[b, 3:]
        torque_o = torque_c + np.cross(centre - d.xpos[b], force)
        rot = d.xmat[b].reshape(3, 3)
        theirs = np.concatenate([rot.T @ force, rot.T @ torque_o])
        assert np.abs(ours[k] - theirs).max() < 1e-8 * (1 + np.abs(theirs).max()), foot
        assert ours[k][2] > 50  # both feet loaded, pushing up


def test_foot_wrenches_standing_statics(wim, model, robot, standing):
    """At rest: Σ fz = m g, no net horizontal force, the overall COP (world) under the
    COM, and each foot's COP inside its sole corners."""
    m, d = model, standing
    w = wim.foot_wrenches(m, d)
    mg = robot.total_mass * G
    fz = w[:, 2].sum()
    assert abs(fz - mg) < 5e-3 * mg, (fz, mg)
    corners = wim.poise_sole_corners()
    num, force = np.zeros(3), np.zeros(3)
    for k, foot in enumerate(wim.FEET):
        cop = wim.foot_cop(w[k], corners[k, 0, 2])
        assert wim.inside_convex(cop, corners[k]), (foot, cop)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, foot)
        rot = d.xmat[b].reshape(3, 3)
        world = rot @ np.array([cop[0], cop[1], corners[k, 0, 2]]) + d.xpos[b]
        f = rot @ w[k][:3]
        num += world * f[2]
        force += f
    assert np.hypot(force[0], force[1]) < 5e-3 * mg
    cop_world = num / force[2]
    com = robot.com(wim.mujoco_to_pinocchio(d.qpos, d.qvel)[0])
    assert np.abs(cop_world[:2] - com[:2]).max() < 2e-3, (cop_world, com)


# --- standing and a push -----------------------------------------------------------


def test_wbc_stands_and_survives_a_lateral_push(wim, model):
    d = mujoco.MjData(model)
    push = wim.Push(6.0, start=2.0, duration=0.1)
    r = wim.simulate(wim.StandingWbc(), duration=3.0, push=push, m=model, d=d, record=True)
    assert r.survived, r.reason
    assert r.max_consecutive_fallbacks == 0
    # The push nearly unloads the right foot (fz ~2 N), which then slides: its sole
    # centre 7 mm on MuJoCo (9 mm on poise's plant) with MuJoCo 4.1; a regression
    # bound, below the 5 cm failure test of `simulate`.
    assert r.min_pelvis_z > r.pelvis_z0 - 0.02 and r.max_foot_slip < 0.02
    com, t = r.trace["com"], r.trace["t"]
    before = t < 2.0
    # Stood still for 2 s: the COM within 2 mm of where it started.
    assert np.abs(com[before] - com[0]).max() < 2e-3
    # The push moved the COM sideways (+y) and the robot came back toward it.
    assert com[:, 1].max() - com[0, 1] > 2e-3
    assert abs(com[-1, 1] - com[0, 1]) < 0.5 * (com[:, 1].max() - com[0, 1])


def test_without_torques_the_robot_falls(wim, model):
    """The failure detection is live: zero joint torques collapse the G1."""

    class Limp:
        dt = 1e-3
        uses_foot_wrenches = False

        def reset(self, t, q, v):
            pass

        def step(self, t, q, v, foot_wrenches=None):
            return np.zeros(29)

    r = wim.simulate(Limp(), duration=2.0, m=model, d=mujoco.MjData(model))
    assert not r.survived and "pelvis" in r.reason


def test_walking_controller_walks_g1_walk_in_mujoco(wim):
    """g1-walk's plan (10 steps of 0.2 m, left first, then the closing step; 11.3 s) on
    MuJoCo's flat floor, the controller fed MuJoCo's contact wrenches: it stays up
    (pelvis, per-stance-phase slip), the COM travels the 2 m, and every touch-down is
    where walk() planned it."""
    r = wim.simulate(wim.WalkingControllerAdapter(steps=10, step_length=0.2), duration=11.3)
    assert r.survived, r.reason
    assert abs(r.distance - 2.0) < 0.15, r.distance
    assert [lnd[0] for lnd in r.landings] == [0, 1] * 5 + [0]
    # Measured 4.7 mm (MuJoCo 4.1.0, poise 694729f; 5.5 mm on poise's plant): a bound
    # within 2x of it.
    assert r.max_landing_error < 9e-3, [round(lnd[4], 4) for lnd in r.landings]


def test_walking_controller_walks_g1_walk_in_mujoco_from_its_sensors(wim):
    """The same walk with the controller fed MuJoCo's sensors only (the IMU site's
    framequat, gyro and accelerometer, the joint encoders, the ankle force/torque
    sensors) through ``step_sensors``: its state estimator makes the floating base.
    Measured (MuJoCo 4.1.0): survived, 2.016 m, landings within 1.6 cm, stance slip
    10.9 mm."""
    r = wim.simulate(wim.SensorWalkingControllerAdapter(steps=10, step_length=0.2), duration=11.3)
    assert r.survived, r.reason
    assert abs(r.distance - 2.0) < 0.15, r.distance
    assert [lnd[0] for lnd in r.landings] == [0, 1] * 5 + [0]
    assert r.max_landing_error < 0.04, [round(lnd[4], 4) for lnd in r.landings]


def test_walking_controller_stands_through_a_lateral_push(wim):
    """wc.stand() through a 6 N s lateral pelvis push (60 N for 0.1 s at 1 s): it stays
    up with both feet where they were, the COM is pushed sideways and comes back."""
    r = wim.simulate(wim.WalkingControllerAdapter(steps=0), duration=3.0, push=wim.Push(6.0, start=1.0),
                     record=True)
    assert r.survived, r.reason
    # Measured: the right foot's sole slides 9.0 mm toward the push between 1.1 and
    # 1.2 s, while the weight shift onto the left foot unloads it (its normal force
    # touches 0); without a push the feet creep 0.25 mm in 3 s. The COM goes 10 mm to
    # the left and ends 0.5 mm from where it started. DESIGN §11's failure is 5 cm.
    assert r.landings == [] and r.max_foot_slip < 0.02
    y = r.trace["com"][:, 1] - r.trace["com"][0, 1]
    assert y.max() > 5e-3
    assert abs(y[-1]) < 0.2 * y.max()


def test_wheel_conversions_reject_bad_sizes():
    good_q, good_v = np.r_[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, np.zeros(29)], np.zeros(35)
    poise.from_mujoco(good_q, good_v), poise.to_mujoco(good_q, good_v)
    for nq, nv in ((36, 36), (35, 35), (36, 34), (6, 5), (0, 0)):
        q, v = good_q[:nq], np.zeros(nv)
        with pytest.raises(ValueError):
            poise.from_mujoco(q, v)
        with pytest.raises(ValueError):
            poise.to_mujoco(q, v)


def test_pd_posture_command_holds_the_posture(wim, model, robot):
    """A joint command dict (q_des, v_des, kp, kd; poise's PdPosture gains) through the
    PD that `simulate` runs at the MuJoCo rate, the path of WalkingController's
    command: the G1 stands 2 s near the posture, at rest."""
    d = mujoco.MjData(model)
    pd = wim.PdPosture(robot)
    r = wim.simulate(pd, duration=2.0, m=model, d=d)
    assert r.survived, r.reason
    assert r.min_pelvis_z > r.pelvis_z0 - 0.005
    assert np.abs(d.qvel).max() < 0.05
    # The motors carry the PD (at rest the state moves ~1e-6 rad per step), and the
    # posture error is the static one of the stiffness (the ankles hold the COM
    # ahead of them: ~0.03 rad at Kp = 350; the cap is full torque at 0.1 rad).
    law = pd.kp * (pd.posture[7:] - d.qpos[7:]) - pd.kd * d.qvel[6:]
    assert np.abs(d.actuator_force - law).max() < 1e-2
    assert np.abs(d.qpos[7:] - pd.posture[7:]).max() < 0.05
