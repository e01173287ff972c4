"""poise's controllers on a plant we did not write: the Unitree G1 in MuJoCo.

The same vendored URDF (crates/rbd/robots/g1_29dof_rev_1_0.urdf) that poise's
``Robot.builtin("g1")`` embeds, loaded by MuJoCo (MjSpec) as a floating-base robot:

- every visual and collision geometry of the URDF stripped; the only collision
  geometry is a 5 mm sphere at each of the controller's sole corners (the sphere's
  bottom *is* the corner) and a ground plane, friction 0.8 (poise's plant default);
- a free joint on the pelvis; one torque (motor) actuator per joint, gear 1,
  ``ctrlrange`` = the URDF effort limit;
- a ``force`` and a ``torque`` sensor at each foot frame's origin (an ankle F/T
  sensor), and an ``imu`` site where poise's G1 has its IMU (``imu_in_pelvis``) with
  MuJoCo's ``framequat``, ``gyro`` and ``accelerometer`` sensors on it: with
  ``--from-sensors`` the walking controller reads those, the joint encoders and the
  foot force/torque sensors only (``SensorWalkingControllerAdapter``, ``step_sensors``);
- no joint armature and no joint damping: poise's own plant (crates/sim,
  ``PlantConfig::joint_damping = 0``) and its rigid-body model (CRBA, ABA) have no
  rotor inertia, so the controller's model and this plant agree on M(q) (checked
  by ``check_mass_matrix``); a real G1 has reflected rotor inertia the model lacks.
- MuJoCo at 0.5 ms (poise's plant step), semi-implicit Euler (MuJoCo's ``Euler``,
  the same scheme as poise's plant), elliptic friction cones (the WBC's cones are
  exact second-order cones), Newton solver, default soft-contact parameters;
  joint limits are MuJoCo's default soft limit constraints (poise's plant uses stiff
  one-sided springs).

Conventions (poise = Pinocchio): q = [base position (world), base quaternion xyzw,
joints], v = [base linear velocity (base frame), base angular velocity (base frame),
joint rates]. MuJoCo: qpos = [position, quaternion wxyz, joints], qvel = [linear
velocity (world frame), angular velocity (body frame), joint rates].
The loop converts with the wheel's ``poise.from_mujoco`` / ``poise.to_mujoco``;
``mujoco_to_pinocchio`` / ``pinocchio_to_mujoco`` here are their Python reference
(the test oracle).

The controller is pluggable: any object with ``dt`` (its period, s), ``reset(t, q,
v)`` and ``step(t, q, v, foot_wrenches) -> tau`` (29) or a command dict with
``tau`` and optionally ``q_des``, ``v_des``, ``kp``, ``kd`` (then the joint PD
``tau + kp (q_des - q) + kd (v_des - v)`` runs at the MuJoCo rate, as a robot's
low-level loop). ``StandingWbc`` is poise.WholeBodyController holding the standing
posture; ``WalkingControllerAdapter`` wraps ``poise.WalkingController`` (DESIGN §12),
which also gives the model its sole corners and the run its initial posture.

Failure rules (DESIGN §11, in ``simulate``): the pelvis below 60 % of its initial
height; a stance foot's sole centre sliding more than 5 cm from where it touched down
(per stance phase, stance from the controller); more than 10 consecutive WBC
fallbacks where the controller reports them (``StandingWbc``; ``WalkingController``
does not expose its WBC status). A non-foot link touching the ground cannot happen:
the sole spheres are the only collision geometry. Each touch-down (a foot's stance
turning on) is compared with ``walk``'s plan: step j at x0 + L j, the feet
alternating, left first, then the closing step (crates/humanoid/src/walking/mod.rs).

Measured (MuJoCo 4.1.0, poise 0.1.0, StandingWbc; `python walk_in_mujoco.py`):
conversions against MuJoCo's kinematics to 3e-15 (COM, foot twists), joint-space
M(q) to 2e-15; standing 5 s, Σ fz = 327.08 N = m g, sole spheres 0.7 mm into the
ground, feet creeping 0.3 mm in 5 s; largest lateral pelvis push (0.1 s) survived
17.0 N s on MuJoCo, 12.5 N s on poise's own plant (a foot's sole centre moving
5 cm; with the foot frame's origin, the rule before, 17.2 and 13.8 N s, and on
MuJoCo the same within 0.25 N s with pyramidal cones, implicitfast, solref 5 ms or
impratio 10; 22 N s with an unmodelled 0.01 kg m² armature). Every failure is a
foot moving 5 cm: the push unloads the right foot (from about 6 N s), which the
standing controller still treats as a rigid stance foot, and it slides or lifts and
lands elsewhere. WalkingController: RESULTS.md, "G1 walking controller on MuJoCo".

    python walk_in_mujoco.py                       # stand 5 s; bisect the largest lateral push (MuJoCo, poise)
    python walk_in_mujoco.py --push 8 --no-bisect
    python walk_in_mujoco.py --controller walk --compare    # g1-walk on MuJoCo, then poise.walk("g1-walk")
    python walk_in_mujoco.py --controller walk --steps 0 --push 6   # wc.stand(), 6 N s lateral at 1 s
    python walk_in_mujoco.py --bisect stand-y stand-x walk-y walk-x  # both plants (--plants mujoco poise)
"""

from __future__ import annotations

import argparse
import pathlib
import re
import time
from dataclasses import dataclass, field

import numpy as np

import poise

ROOT = pathlib.Path(__file__).resolve().parents[3]
URDF = ROOT / "crates" / "rbd" / "robots" / "g1_29dof_rev_1_0.urdf"
FEET = ("left_ankle_roll_link", "right_ankle_roll_link")
PELVIS = "pelvis"
IMU_FRAME = "imu_in_pelvis"  # poise's G1 IMU frame, fixed to the pelvis
G = 9.81
MU = 0.8
SPHERE_RADIUS = 0.005
# poise's G1 sole (crates/rbd/src/robots/mod.rs, G1_SOLE: the bottoms of the URDF's
# foot collision spheres), in each *_ankle_roll_link frame. Only a fallback: the
# corners come from the controller (WalkingController.sole_corners()) when it exists.
G1_SOLE = np.array([[-0.05, 0.025, -0.035], [-0.05, -0.025, -0.035], [0.12, 0.03, -0.035], [0.12, -0.03, -0.035]])


def _mujoco():
    import mujoco

    return mujoco


def poise_sole_corners() -> np.ndarray:
    """(2, 4, 3): per foot (left, right) its sole corners in the foot link frame, from
    ``poise.WalkingController.sole_corners()`` when the wheel has it, else poise's G1
    constants."""
    if hasattr(poise, "WalkingController"):
        wc = poise.WalkingController(robot="g1")
        return np.asarray(wc.sole_corners(), dtype=float).reshape(2, 4, 3)
    return np.stack([G1_SOLE, G1_SOLE])


def standing_posture() -> np.ndarray:
    """poise's G1 standing posture (Pinocchio layout, nq): the knees slightly bent,
    base level, the lowest sole corner on z = 0, as poise's MultibodyPlant places it
    (``drop=0``); ``WalkingController.standing_posture()`` when the wheel has it."""
    if hasattr(poise, "WalkingController"):
        return np.asarray(poise.WalkingController(robot="g1").standing_posture(), dtype=float)
    return np.asarray(poise.MultibodyPlant("g1", drop=0.0).state()["q"], dtype=float)


# --- the model ---------------------------------------------------------------------


def _stripped_urdf(urdf_path) -> str:
    text = pathlib.Path(urdf_path).read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    return text


def _quat_wxyz(r):
    """The unit quaternion (w, x, y, z) of rotation matrix ``r``."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(r))) / 2.0
    if w > 1e-6:
        return [w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)]
    return [1.0, 0.0, 0.0, 0.0]  # poise's IMU frames are unrotated; a half-turn is not expected here


def build_model(urdf_path=URDF, sole_corners=None, dt=5e-4, friction=MU, feet=FEET, robot=None):
    """The MuJoCo model (see the module docstring). ``sole_corners`` (2, 4, 3) in the
    foot frames (default ``poise_sole_corners()``). Checks the joint order against
    ``robot.joint_names`` (default poise's builtin G1) and the total mass; raises
    ``ValueError`` with the first mismatch."""
    mujoco = _mujoco()
    if sole_corners is None:
        sole_corners = poise_sole_corners()
    sole_corners = np.asarray(sole_corners, dtype=float)
    if sole_corners.shape != (len(feet), 4, 3):
        raise ValueError(f"sole_corners must be ({len(feet)}, 4, 3), got {sole_corners.shape}")
    robot = robot or poise.Robot.builtin("g1")

    spec = mujoco.MjSpec.from_string(_stripped_urdf(urdf_path))
    spec.modelname = "g1_poise"
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    pelvis = spec.worldbody.first_body()
    if pelvis.name != PELVIS:
        raise ValueError(f"the URDF's root link is {pelvis.name!r}, expected {PELVIS!r}")
    pelvis.add_freejoint(name="root")
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=0,
                            conaffinity=1, condim=3, friction=[friction, 0.005, 0.0001])
    for k, name in enumerate(feet):
        body = spec.body(name)
        if body is None:
            raise ValueError(f"no foot link {name!r} in {urdf_path}")
        # A site at the link frame's origin (mj_objectVelocity of a body is at its COM),
        # and a six-axis force/torque sensor there: what an ankle F/T sensor reads, the
        # wrench between the foot and the leg (the ground's wrench less the foot's
        # weight and inertia).
        body.add_site(name=f"{name}_frame", pos=[0.0, 0.0, 0.0])
        for suffix, kind in (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
            spec.add_sensor(name=f"{name}_{suffix}", type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE,
                            objname=f"{name}_frame")
        # Sphere bottoms on the corners (the sole's normal is the foot frame's z).
        for c, corner in enumerate(sole_corners[k]):
            body.add_geom(name=f"{name}_corner{c}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[SPHERE_RADIUS, 0, 0], pos=corner + [0.0, 0.0, SPHERE_RADIUS],
                          contype=1, conaffinity=0, condim=3, friction=[friction, 0.005, 0.0001],
                          mass=0, density=0)
    # The base IMU where poise's robot has it (G1's imu_in_pelvis: its placement in
    # the pelvis frame), and MuJoCo's own sensors on it: orientation (w, x, y, z),
    # angular velocity and specific force, both in the site frame.
    imu = robot.frame_placement(np.r_[np.zeros(3), 0.0, 0.0, 0.0, 1.0, np.zeros(robot.nq - 7)], IMU_FRAME)
    pelvis.add_site(name="imu", pos=imu[:3, 3], quat=_quat_wxyz(imu[:3, :3]))
    for name, kind in (("imu_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT), ("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO),
                       ("imu_acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER)):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_HINGE:
            j.armature = 0.0
            j.damping = np.zeros_like(np.asarray(j.damping))  # a 3-vector in MuJoCo 4, a scalar before
            j.frictionloss = 0.0
    m0 = spec.compile()
    hinges = [j for j in range(m0.njnt) if m0.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    for j in hinges:
        name = mujoco.mj_id2name(m0, mujoco.mjtObj.mjOBJ_JOINT, j)
        lo, hi = m0.jnt_actfrcrange[j]
        if not (m0.jnt_actfrclimited[j] and hi > 0 and lo == -hi):
            raise ValueError(f"joint {name}: no symmetric URDF effort limit ({lo}, {hi})")
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[1, 0, 0, 0, 0, 0], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                          ctrlrange=[lo, hi])
    m = spec.compile()
    check_model(m, robot, feet)
    return m


def hinge_names(m) -> list[str]:
    mujoco = _mujoco()
    return [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


def check_model(m, robot, feet=FEET):
    """The MuJoCo model lays out q and v as poise does after the base: the same joints in
    the same order at qpos[7 + k] / qvel[6 + k], one motor actuator per joint in that
    order with poise's effort limits, the same total mass."""
    mujoco = _mujoco()
    ours = robot.joint_names[1:]  # after the free-flyer "root_joint"
    theirs = hinge_names(m)
    if m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or m.nq != robot.nq + 0 or m.nv != robot.nv:
        raise ValueError(f"MuJoCo nq/nv {m.nq}/{m.nv} (first joint type {m.jnt_type[0]}) vs poise "
                         f"{robot.nq}/{robot.nv}: expected a free joint then one dof per joint")
    if theirs != ours:
        first = next(k for k, (a, b) in enumerate(zip(theirs + [None] * len(ours), ours + [None] * len(theirs)))
                     if a != b)
        raise ValueError(f"MuJoCo joint order differs from poise's at joint {first}: "
                         f"{theirs[first:first + 3]} vs {ours[first:first + 3]}")
    for k in range(len(ours)):
        j = k + 1
        if m.jnt_qposadr[j] != 7 + k or m.jnt_dofadr[j] != 6 + k:
            raise ValueError(f"joint {ours[k]} at qpos {m.jnt_qposadr[j]} / qvel {m.jnt_dofadr[j]}, "
                             f"expected {7 + k} / {6 + k}")
    acts = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)]
    if acts != ours or not np.array_equal(m.actuator_trnid[:, 0], np.arange(1, m.njnt)):
        raise ValueError(f"actuators {acts[:3]}... are not one per joint in poise's order")
    if not np.allclose(m.actuator_ctrlrange[:, 1], robot.effort_limit[6:], rtol=0, atol=1e-12):
        raise ValueError("actuator ctrlrange differs from poise's effort limits")
    if abs(m.body_mass.sum() - robot.total_mass) > 1e-9:
        raise ValueError(f"MuJoCo mass {m.body_mass.sum()} vs poise {robot.total_mass}")
    for name in (PELVIS,) + tuple(feet):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name) < 0:
            raise ValueError(f"no body {name!r} in the MuJoCo model (fused?)")


# --- conversions (the Python reference of poise.from_mujoco / poise.to_mujoco) -------


def _rot_xyzw(qx, qy, qz, qw):
    """Rotation matrix of a unit quaternion (x, y, z, w): body -> world."""
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def mujoco_to_pinocchio(qpos, qvel):
    """(qpos, qvel) of a MuJoCo free-joint robot -> poise's (q, v)."""
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.asarray(qvel, dtype=float)
    q = qpos.copy()
    w, x, y, z = qpos[3:7]
    q[3:7] = (x, y, z, w)
    v = qvel.copy()
    v[0:3] = _rot_xyzw(x, y, z, w).T @ qvel[0:3]  # world -> base frame
    return q, v


def pinocchio_to_mujoco(q, v):
    """poise's (q, v) -> MuJoCo's (qpos, qvel)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    qpos = q.copy()
    x, y, z, w = q[3:7]
    qpos[3:7] = (w, x, y, z)
    qvel = v.copy()
    qvel[0:3] = _rot_xyzw(x, y, z, w) @ v[0:3]  # base frame -> world
    return qpos, qvel


# The loop converts with the wheel's (Rust) functions; the two above are their test oracle.
from_mujoco = poise.from_mujoco
to_mujoco = poise.to_mujoco


def set_state(m, d, q, v):
    """Sets MuJoCo's state from poise's (q, v) (``poise.to_mujoco``) and runs mj_forward."""
    mujoco = _mujoco()
    d.qpos[:], d.qvel[:] = to_mujoco(q, v)
    mujoco.mj_forward(m, d)


def frame_velocity(m, d, link):
    """MuJoCo's world-aligned velocity [linear; angular] of ``link``'s frame origin (its
    ``<link>_frame`` site; MuJoCo's body velocity is about the body's COM), for
    comparison with poise's LOCAL_WORLD_ALIGNED ``frame_jacobian(q, link) @ v``."""
    mujoco = _mujoco()
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{link}_frame")
    if site < 0:
        raise ValueError(f"no site {link}_frame")
    res = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)  # [angular; linear]
    return np.concatenate([res[3:], res[:3]])


def conversion_errors(m, d, robot, seeds=range(5)):
    """Largest errors over random states (poise's ``random_configuration`` and normal
    velocities): the round trip, poise's COM vs MuJoCo's pelvis subtree COM, and the
    feet's world twists (poise's LOCAL_WORLD_ALIGNED Jacobian @ v vs MuJoCo's)."""
    mujoco = _mujoco()
    err = dict(round_trip=0.0, com=0.0, foot_velocity=0.0)
    for seed in seeds:
        q = robot.random_configuration(seed)
        v = np.random.default_rng(seed).normal(size=robot.nv)
        qpos, qvel = pinocchio_to_mujoco(q, v)
        q2, v2 = mujoco_to_pinocchio(qpos, qvel)
        err["round_trip"] = max(err["round_trip"], np.abs(q2 - q).max(), np.abs(v2 - v).max())
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        err["com"] = max(err["com"], np.abs(robot.com(q) - d.subtree_com[1]).max())
        for f in FEET:
            twist = robot.frame_jacobian(q, f, "local_world_aligned") @ v
            err["foot_velocity"] = max(err["foot_velocity"], np.abs(twist - frame_velocity(m, d, f)).max())
    return {k: float(x) for k, x in err.items()}


def check_mass_matrix(m, d, robot, q):
    """Largest |M_poise - M_mujoco| over the joint-joint block (independent of the two
    base-velocity conventions) at q; d is set to q."""
    mujoco = _mujoco()
    set_state(m, d, q, np.zeros(robot.nv))
    full = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, full)  # MuJoCo 4: (m, d, dst)
    except TypeError:
        mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3: (m, dst, M)
    return float(np.abs(robot.mass_matrix(q)[6:, 6:] - full[6:, 6:]).max())


# --- foot wrenches -----------------------------------------------------------------


def foot_wrenches(m, d, feet=FEET):
    """(len(feet), 6): per foot the ground's wrench on the foot, about the foot link's
    origin, in the foot link frame, [fx, fy, fz, tx, ty, tz] (poise's
    crates/sim/src/multibody/sensors.rs convention), summed over MuJoCo's contacts.

    ``mj_contactForce`` gives the contact's force and torque in the contact frame
    (rows of ``contact.frame``: normal first, the normal pointing from geom1 to
    geom2), as exerted by geom1 on geom2; a foot that is geom1 gets its opposite."""
    mujoco = _mujoco()
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f) for f in feet]
    out = np.zeros((len(feet), 6))
    n = d.ncon
    if n == 0:
        return out
    con = d.contact
    b1, b2 = m.geom_bodyid[con.geom1[:n]], m.geom_bodyid[con.geom2[:n]]
    axes = con.frame[:n].reshape(n, 3, 3)  # rows: the contact axes in world
    local = np.zeros((n, 6))
    for i in range(n):
        mujoco.mj_contactForce(m, d, i, local[i])
    force = np.einsum("ni,nij->nj", local[:, :3], axes)  # geom1 on geom2, world
    torque = np.einsum("ni,nij->nj", local[:, 3:], axes)
    for k, b in enumerate(ids):
        sign = np.where(b2 == b, 1.0, 0.0) - np.where(b1 == b, 1.0, 0.0)
        if not sign.any():
            continue
        f = sign[:, None] * force
        arm = con.pos[:n] - d.xpos[b]
        moment = np.stack([arm[:, 1] * f[:, 2] - arm[:, 2] * f[:, 1],
                           arm[:, 2] * f[:, 0] - arm[:, 0] * f[:, 2],
                           arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0]], axis=1)
        rot = d.xmat[b].reshape(3, 3)  # foot -> world
        out[k, :3] = f.sum(axis=0) @ rot
        out[k, 3:] = (moment.sum(axis=0) + (sign[:, None] * torque).sum(axis=0)) @ rot
    return out


def foot_cop(wrench, sole_z):
    """COP (x, y) in the foot frame on the sole plane z = sole_z, from a foot-frame
    wrench about the origin; NaN when unloaded (fz <= 0)."""
    fx, fy, fz, tx, ty, _ = wrench
    if fz <= 1e-9:
        return np.array([np.nan, np.nan])
    return np.array([(sole_z * fx - ty) / fz, (tx + sole_z * fy) / fz])


def inside_convex(point, corners, tol=0.0):
    """Whether a 2-D point lies in the convex hull of 4 corners (any order) by at least
    -tol (m)."""
    c = np.asarray(corners, dtype=float)[:, :2]
    centre = c.mean(axis=0)
    order = np.argsort(np.arctan2(c[:, 1] - centre[1], c[:, 0] - centre[0]))
    c = c[order]
    for a, b in zip(c, np.roll(c, -1, axis=0)):
        edge = b - a
        # Counter-clockwise polygon: the inside is on the left of each edge.
        dist = (edge[0] * (point[1] - a[1]) - edge[1] * (point[0] - a[0])) / np.linalg.norm(edge)
        if dist < -tol:
            return False
    return True


# --- controllers -------------------------------------------------------------------


class StandingWbc:
    """poise.WholeBodyController holding the standing posture on both feet at 1 kHz:
    zero COM acceleration command with the WBC's COM PD toward the COM latched at
    ``reset``, the posture (joints and base orientation) toward ``posture``. It reads
    only (q, v): the foot wrenches are not used."""

    uses_foot_wrenches = False

    def __init__(self, robot=None, posture=None, dt=1e-3, **wbc_options):
        self.robot = robot or poise.Robot.builtin("g1")
        self.wbc = poise.WholeBodyController(self.robot, **wbc_options)
        self.posture = np.array(standing_posture() if posture is None else posture, dtype=float)
        self.dt = dt
        self.com_ref = None
        self.fallbacks = 0
        self.max_consecutive_fallbacks = 0
        self.last = None

    def reset(self, t, q, v):
        self.com_ref = self.robot.com(q)
        self.fallbacks = 0
        self.max_consecutive_fallbacks = 0

    def step(self, t, q, v, foot_wrenches=None):
        if self.com_ref is None:
            self.reset(t, q, v)
        out = self.wbc.solve(q, v, np.zeros(3), contacts="both", com_pos=self.com_ref, com_vel=np.zeros(3),
                             posture=self.posture)
        self.last = out
        self.fallbacks = self.fallbacks + 1 if out["fallback"] else 0
        self.max_consecutive_fallbacks = max(self.max_consecutive_fallbacks, self.fallbacks)
        return out["tau"]


class PdPosture:
    """poise's PdPosture (crates/humanoid/src/posture.rs) as a joint command: q_des =
    the standing posture, v_des = 0, Kp = min(10 tau_max, m_i 400²), Kd = 2 √(Kp m_i),
    m_i = 1 / (M⁻¹)_ii at the posture (poise's ``effective_joint_inertia``), tau = 0.
    The PD runs at the MuJoCo rate in ``simulate``: the path a WalkingController's
    (q_des, v_des, kp, kd) takes."""

    uses_foot_wrenches = False
    omega = 400.0

    def __init__(self, robot=None, posture=None, dt=1e-3):
        robot = robot or poise.Robot.builtin("g1")
        self.posture = np.array(standing_posture() if posture is None else posture, dtype=float)
        mi = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(self.posture)))[6:]
        self.kp = np.minimum(10.0 * robot.effort_limit[6:], mi * self.omega**2)
        self.kd = 2.0 * np.sqrt(self.kp * mi)
        self.dt = dt
        self.command = dict(tau=np.zeros(robot.nv - 6), q_des=self.posture[7:].copy(),
                            v_des=np.zeros(robot.nv - 6), kp=self.kp, kd=self.kd)

    def reset(self, t, q, v):
        pass

    def step(self, t, q, v, foot_wrenches=None):
        return self.command


class WalkingControllerAdapter:
    """``poise.WalkingController`` behind the same interface: its command dict (tau,
    q_des, v_des, kp, kd) is applied as PD plus feed-forward at the MuJoCo rate, and it
    gets the foot wrenches from MuJoCo's contacts. ``steps`` = 0: it stands
    (``wc.stand()``). The model's sole corners and the initial state come from the
    controller (``sole_corners()``, ``standing_posture()``); ``stance`` (the
    controller's contact logic) and ``planned_landings`` (``walk``'s plan, anchored
    where the feet are at the first tick, as the controller anchors it) let
    ``simulate`` measure each touch-down and each stance phase's slip.

    The WBC's solve status is not exposed by ``poise.WalkingController``, so the
    "more than 10 unsolved WBC ticks" rule cannot be checked here."""

    uses_foot_wrenches = True  # simulate passes MuJoCo's contact wrenches (foot_wrenches)

    def __init__(self, steps=10, step_length=0.2, step_width=None, dt=1e-3, **options):
        self.wc = poise.WalkingController(robot="g1", control_period=dt, **options)
        self.robot = poise.Robot.builtin("g1")
        self.dt = dt
        self.plan = dict(steps=steps, step_length=step_length, step_width=step_width)
        self.planned_landings = None

    def sole_corners(self):
        return np.asarray(self.wc.sole_corners(), dtype=float)

    def standing_posture(self):
        return np.asarray(self.wc.standing_posture(), dtype=float)

    @property
    def stance(self):
        return tuple(self.wc.stance)

    def sole_centres(self, q):
        """(2, 3) world sole centres (the corners' mean, on the sole plane) at q, as the
        controller computes them."""
        corners = self.sole_corners()
        out = []
        for k, foot in enumerate(self.wc.foot_frames):
            c = corners[k].mean(axis=0)
            c[2] = corners[k, :, 2].min()
            pose = self.robot.frame_placement(q, foot)
            out.append(pose[:3, :3] @ c + pose[:3, 3])
        return np.array(out)

    def reset(self, t, q, v):
        n, length, width = self.plan["steps"], self.plan["step_length"], self.plan["step_width"]
        if not n:
            self.wc.stand()
            self.planned_landings = [[], []]
            return
        self.wc.walk(**self.plan)
        # crates/humanoid/src/walking/mod.rs `walk`: step j (1..n) of the swinging foot
        # (left first) at x0 + L j, then the other foot closes to x0 + L n; y = y0 +- width
        # / 2, width from the standing posture's soles, (x0, y0) the soles' midpoint.
        if width is None:
            s = self.sole_centres(self.standing_posture())
            width = s[0, 1] - s[1, 1]
        now = self.sole_centres(q)
        x0, y0 = now[:, 0].mean(), now[:, 1].mean()
        ys = (y0 + 0.5 * width, y0 - 0.5 * width)
        plan = [[], []]
        for j in range(1, n + 1):
            foot = (j - 1) % 2
            plan[foot].append((x0 + length * j, ys[foot]))
        plan[n % 2].append((x0 + length * n, ys[n % 2]))
        self.planned_landings = plan

    def step(self, t, q, v, foot_wrenches=None):
        return self.wc.step(t, q, v, foot_wrenches=foot_wrenches)


class SensorWalkingControllerAdapter(WalkingControllerAdapter):
    """``WalkingControllerAdapter`` fed MuJoCo's sensors instead of its state, through
    ``WalkingController.step_sensors``: the joint encoders (``qpos[7:]``,
    ``qvel[6:]``), the IMU site's ``framequat``, ``gyro`` and ``accelerometer``, and
    the ankle force/torque sensors of the feet. The floating base's pose and twist
    never reach the controller: its state estimator makes them.

    MuJoCo's force and torque sensors read the wrench the foot exerts on the leg at
    the foot frame's origin, in the foot frame: the ground's wrench on the foot less
    the foot's weight and inertia, negated. The adapter passes their negation, as an
    ankle F/T sensor's driver would; the estimator learns what it reads with the foot
    in the air (the foot's weight, 6 N) and takes it off in stance."""

    reads_sensors = True  # simulate calls step_mujoco with MuJoCo's data
    uses_foot_wrenches = False  # it reads the F/T sensors itself

    def step_mujoco(self, t, m, d, foot_wrenches=None):
        def sensor(name):
            i = m.sensor(name).id
            return d.sensordata[m.sensor_adr[i]:m.sensor_adr[i] + m.sensor_dim[i]]

        ft = np.stack([-np.r_[sensor(f"{foot}_force"), sensor(f"{foot}_torque")] for foot in FEET])
        w, x, y, z = sensor("imu_quat")
        return self.wc.step_sensors(t, d.qpos[7:].copy(), d.qvel[6:].copy(), (x, y, z, w), sensor("imu_gyro").copy(),
                                    sensor("imu_acc").copy(), ft)


# --- simulation --------------------------------------------------------------------


@dataclass
class Push:
    impulse: float  # N s
    start: float = 1.0
    duration: float = 0.1
    direction: tuple = (0.0, 1.0, 0.0)  # world; +y: lateral, toward the left


@dataclass
class SimResult:
    survived: bool
    reason: str | None
    t_end: float
    pelvis_z0: float
    min_pelvis_z: float
    max_foot_slip: float  # the largest slide of a stance foot from its touch-down place, m
    max_consecutive_fallbacks: int
    max_saturation: float
    controller_time_median_us: float
    wall_time_s: float
    distance: float = float("nan")  # the COM's travel in x, m
    landings: list = field(default_factory=list)  # (foot, t, planned xy, reached xy, error m)
    controller_time_p99_us: float = float("nan")
    saturation: dict = field(default_factory=dict)  # joint -> (max |tau|/limit, s at >= 99 %, first t, last t)
    trace: dict = field(default_factory=dict)

    @property
    def max_landing_error(self):
        return max((lnd[4] for lnd in self.landings), default=float("nan"))


def place_on_ground(m, d, q):
    """q with the base raised or lowered so the lowest contact sphere touches z = 0."""
    mujoco = _mujoco()
    q = np.array(q, dtype=float)
    set_state(m, d, q, np.zeros(m.nv))
    sph = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    low = min(d.geom_xpos[g][2] - m.geom_size[g][0] for g in sph)
    q[2] -= low
    return q


def _sole_centres_local(corners):
    c = corners.mean(axis=1)
    c[:, 2] = corners[:, :, 2].min(axis=1)
    return c


def simulate(controller, duration=5.0, push=None, m=None, d=None, q0=None, viewer=False, record=False,
             feet=FEET, max_foot_travel=0.05):
    """Runs ``controller`` on MuJoCo from ``q0`` (default: the controller's standing
    posture, else poise's, on the ground at rest) for ``duration`` s with an optional
    pelvis ``push``; the model (default) has the controller's sole corners. The state
    goes to the controller through ``poise.from_mujoco``.

    Fails as DESIGN §11 where MuJoCo can tell: the pelvis below 60 % of its initial
    height; a stance foot's sole centre sliding more than ``max_foot_travel`` (5 cm;
    None: off) horizontally from where it touched down, per stance phase (stance from
    the controller's ``stance`` when it has one, else both feet throughout, so a foot
    that lifts and lands elsewhere counts too); more than 10 consecutive WBC fallbacks
    when the controller reports them. A non-foot link cannot touch the ground: the
    sole spheres are the model's only collision geometry.

    Touch-downs (a foot's ``stance`` turning on) are compared with the controller's
    ``planned_landings`` (per foot, in order) when it has them."""
    mujoco = _mujoco()
    corners = (np.asarray(controller.sole_corners(), dtype=float) if hasattr(controller, "sole_corners")
               else poise_sole_corners())
    if m is None:
        m = build_model(sole_corners=corners)
    d = d or mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    if q0 is None:
        q0 = controller.standing_posture() if hasattr(controller, "standing_posture") else standing_posture()
    q0 = place_on_ground(m, d, q0)
    set_state(m, d, q0, np.zeros(m.nv))
    pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, PELVIS)
    foot_ids = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f) for f in feet])
    sole_local = _sole_centres_local(corners)

    def soles():
        return np.array([d.xmat[b].reshape(3, 3) @ c + d.xpos[b] for b, c in zip(foot_ids, sole_local)])[:, :2]

    z0 = float(d.xpos[pelvis][2])
    com_x0 = float(d.subtree_com[pelvis][0])
    sub = max(1, int(round(controller.dt / m.opt.timestep)))
    limit = m.actuator_ctrlrange[:, 1]
    names = hinge_names(m)
    q, v = from_mujoco(d.qpos, d.qvel)
    controller.reset(d.time, q, v)
    plan = [list(p) for p in getattr(controller, "planned_landings", None) or [[], []]]
    has_stance = hasattr(controller, "stance")
    was_stance = (True, True)
    touchdown = [None, None]
    landings = []
    cmd = None
    wants_wrenches = getattr(controller, "uses_foot_wrenches", True)
    times, trace = [], {k: [] for k in ("t", "com", "pelvis_z", "fz", "tau", "stance")} if record else None
    min_z, slip, reason = z0, 0.0, None
    joint_sat = np.zeros(m.nu)
    sat_time = np.zeros(m.nu)
    sat_first = np.full(m.nu, np.nan)
    sat_last = np.full(m.nu, np.nan)
    view = None
    if viewer:
        import mujoco.viewer

        view = mujoco.viewer.launch_passive(m, d)
    t_wall = time.perf_counter()
    nsteps = int(round(duration / m.opt.timestep))
    for i in range(nsteps):
        if i % sub == 0:
            q, v = from_mujoco(d.qpos, d.qvel)
            w = foot_wrenches(m, d, feet) if record or wants_wrenches else None
            t0 = time.perf_counter_ns()
            if getattr(controller, "reads_sensors", False):
                cmd = controller.step_mujoco(d.time, m, d, w if wants_wrenches else None)
            else:
                cmd = controller.step(d.time, q, v, w if wants_wrenches else None)
            times.append(time.perf_counter_ns() - t0)
            if record:
                trace["t"].append(d.time)
                trace["com"].append(d.subtree_com[pelvis].copy())
                trace["pelvis_z"].append(d.xpos[pelvis][2])
                trace["fz"].append(w[:, 2].copy())
                trace["stance"].append(controller.stance if has_stance else (True, True))
        if isinstance(cmd, dict):
            tau = np.asarray(cmd["tau"], dtype=float).copy()
            if "kp" in cmd and "q_des" in cmd:
                tau += np.asarray(cmd["kp"]) * (np.asarray(cmd["q_des"]) - d.qpos[7:])
            if "kd" in cmd and "v_des" in cmd:
                tau += np.asarray(cmd["kd"]) * (np.asarray(cmd["v_des"]) - d.qvel[6:])
        else:
            tau = np.asarray(cmd, dtype=float)
        if not np.all(np.isfinite(tau)):
            reason = f"non-finite torque at t = {d.time:.3f}"
            break
        ratio = np.abs(tau) / limit
        joint_sat = np.maximum(joint_sat, ratio)
        hot = ratio >= 0.99
        if hot.any():
            sat_time[hot] += m.opt.timestep
            sat_first[hot & np.isnan(sat_first)] = d.time
            sat_last[hot] = d.time
        d.ctrl[:] = tau
        if record and i % sub == 0:
            trace["tau"].append(np.clip(tau, -limit, limit))
        d.xfrc_applied[pelvis] = 0.0
        if push is not None and push.start <= d.time < push.start + push.duration:
            # xfrc_applied acts at the body's COM; the torque moves it to the pelvis
            # link origin, where poise's MultibodyPlant.add_push applies it.
            force = push.impulse / push.duration * np.asarray(push.direction, dtype=float)
            d.xfrc_applied[pelvis, :3] = force
            d.xfrc_applied[pelvis, 3:] = np.cross(d.xpos[pelvis] - d.xipos[pelvis], force)
        mujoco.mj_step(m, d)
        if view is not None:
            if not view.is_running():
                break
            view.sync()
        if not np.all(np.isfinite(d.qpos)):
            reason = f"MuJoCo state not finite at t = {d.time:.3f}"
            break
        z = float(d.xpos[pelvis][2])
        min_z = min(min_z, z)
        if z < 0.6 * z0:
            reason = f"pelvis at {z:.3f} m < 60 % of {z0:.3f} m at t = {d.time:.3f}"
            break
        # Per stance phase, as crates/sim/src/humanoid/walk.rs: a touch-down is where the
        # plan put the foot; the foot's slide is from there.
        stance = controller.stance if has_stance else (True, True)
        at = soles()
        for k in range(len(feet)):
            if stance[k] and not was_stance[k]:
                planned = np.array(plan[k].pop(0) if plan[k] else (np.nan, np.nan))
                landings.append((k, float(d.time), planned, at[k].copy(), float(np.hypot(*(at[k] - planned)))))
                touchdown[k] = at[k].copy()
            if stance[k]:
                if touchdown[k] is None:
                    touchdown[k] = at[k].copy()
                slip = max(slip, float(np.hypot(*(at[k] - touchdown[k]))))
            else:
                touchdown[k] = None
        was_stance = stance
        if max_foot_travel is not None and slip > max_foot_travel:
            reason = f"a stance foot slid {slip:.3f} m from its touch-down place at t = {d.time:.3f}"
            break
        if getattr(controller, "max_consecutive_fallbacks", 0) > 10:
            reason = f"more than 10 consecutive WBC fallbacks at t = {d.time:.3f}"
            break
    if view is not None:
        view.close()
    times = np.array(times) / 1e3
    return SimResult(
        survived=reason is None, reason=reason, t_end=float(d.time), pelvis_z0=z0, min_pelvis_z=min_z,
        max_foot_slip=slip, max_consecutive_fallbacks=getattr(controller, "max_consecutive_fallbacks", 0),
        max_saturation=float(joint_sat.max()),
        controller_time_median_us=float(np.median(times)) if len(times) else float("nan"),
        controller_time_p99_us=float(np.percentile(times, 99)) if len(times) else float("nan"),
        wall_time_s=time.perf_counter() - t_wall,
        distance=float(d.subtree_com[pelvis][0]) - com_x0,
        landings=landings,
        saturation={names[j]: (float(joint_sat[j]), float(sat_time[j]), float(sat_first[j]), float(sat_last[j]))
                    for j in range(m.nu) if joint_sat[j] >= 0.99},
        trace={k: np.array(val) for k, val in trace.items()} if record else {},
    )


def plant_foot_wrenches(plant, robot, q, feet=FEET):
    """(2, 6): the ground's wrench on each foot of poise's MultibodyPlant, from its
    contact points (world forces at world positions), about the foot frame's origin
    in the foot frame, as ``foot_wrenches`` gives MuJoCo's."""
    c = plant.contacts()
    pos, force, foot = np.asarray(c["position"]), np.asarray(c["force"]), np.asarray(c["foot"])
    out = np.zeros((len(feet), 6))
    for k, name in enumerate(feet):
        pose = robot.frame_placement(q, name)
        sel = foot == k
        f = force[sel].sum(axis=0)
        moment = np.cross(pos[sel] - pose[:3, 3], force[sel]).sum(axis=0)
        out[k, :3] = pose[:3, :3].T @ f
        out[k, 3:] = pose[:3, :3].T @ moment
    return out


def simulate_poise(controller, duration=5.0, push=None, q0=None, feet=FEET):
    """The same run on poise's own MultibodyPlant (compliant sticking contact, 0.5 ms),
    for comparison: same start (the standing posture, lowest corner on the ground),
    same controller rate, same push on the pelvis origin, the controller fed the
    plant's contact wrenches (``plant_foot_wrenches``) unless it does not use them,
    same failure tests, checked at the controller's ticks (the stance-phase slip, the
    touch-downs, plus the plant's non-foot-contact flag). A command dict's PD is
    applied at the plant rate."""
    robot = poise.Robot.builtin("g1")
    plant = poise.MultibodyPlant("g1", drop=0.0)
    if q0 is not None:
        plant.reset(np.asarray(q0, dtype=float))
    sub = max(1, int(round(controller.dt / plant.dt)))
    if push is not None:
        force = push.impulse / push.duration * np.asarray(push.direction, dtype=float)
        plant.add_push(PELVIS, tuple(force), start=push.start, duration=push.duration)
    st = plant.state()
    q, v = st["q"], st["v"]
    z0 = float(q[2])
    com_x0 = float(st["com"][0])
    corners = (np.asarray(controller.sole_corners(), dtype=float) if hasattr(controller, "sole_corners")
               else poise_sole_corners())
    sole_local = _sole_centres_local(corners)

    def soles(q):
        out = []
        for name, c in zip(feet, sole_local):
            pose = robot.frame_placement(q, name)
            out.append((pose[:3, :3] @ c + pose[:3, 3])[:2])
        return np.array(out)

    controller.reset(st["t"], q, v)
    plan = [list(p) for p in getattr(controller, "planned_landings", None) or [[], []]]
    has_stance = hasattr(controller, "stance")
    wants_wrenches = getattr(controller, "uses_foot_wrenches", True)
    was_stance, touchdown, landings = (True, True), [None, None], []
    min_z, slip, reason, times = z0, 0.0, None, []
    limit = robot.effort_limit[6:]
    joint_sat = np.zeros(len(limit))
    names = robot.joint_names[1:]
    cmd = None
    t_wall = time.perf_counter()
    for i in range(int(round(duration / plant.dt))):
        st = plant.state() if i % sub == 0 or isinstance(cmd, dict) else None
        if i % sub == 0:
            q, v = st["q"], st["v"]
            z = float(q[2])
            min_z = min(min_z, z)
            stance = controller.stance if has_stance else (True, True)
            at = soles(q)
            for k in range(len(feet)):
                if stance[k] and not was_stance[k]:
                    planned = np.array(plan[k].pop(0) if plan[k] else (np.nan, np.nan))
                    landings.append((k, float(st["t"]), planned, at[k].copy(), float(np.hypot(*(at[k] - planned)))))
                    touchdown[k] = at[k].copy()
                if stance[k]:
                    if touchdown[k] is None:
                        touchdown[k] = at[k].copy()
                    slip = max(slip, float(np.hypot(*(at[k] - touchdown[k]))))
                else:
                    touchdown[k] = None
            was_stance = stance
            if z < 0.6 * z0:
                reason = f"pelvis at {z:.3f} m < 60 % of {z0:.3f} m at t = {st['t']:.3f}"
            elif slip > 0.05:
                reason = f"a stance foot slid {slip:.3f} m from its touch-down place at t = {st['t']:.3f}"
            elif st["non_foot_contact"]:
                reason = f"a non-foot link touched the ground at t = {st['t']:.3f}"
            elif getattr(controller, "max_consecutive_fallbacks", 0) > 10:
                reason = f"more than 10 consecutive WBC fallbacks at t = {st['t']:.3f}"
            if reason:
                break
            w = plant_foot_wrenches(plant, robot, q, feet) if wants_wrenches else None
            t0 = time.perf_counter_ns()
            cmd = controller.step(st["t"], q, v, w)
            times.append(time.perf_counter_ns() - t0)
        if isinstance(cmd, dict):
            tau = (np.asarray(cmd["tau"], dtype=float) + np.asarray(cmd["kp"]) * (np.asarray(cmd["q_des"]) - st["q"][7:])
                   + np.asarray(cmd["kd"]) * (np.asarray(cmd["v_des"]) - st["v"][6:]))
        else:
            tau = np.asarray(cmd, dtype=float)
        joint_sat = np.maximum(joint_sat, np.abs(tau) / limit)
        plant.step(tau)
    times = np.array(times) / 1e3
    return SimResult(
        survived=reason is None, reason=reason, t_end=float(plant.time), pelvis_z0=z0, min_pelvis_z=min_z,
        max_foot_slip=slip, max_consecutive_fallbacks=getattr(controller, "max_consecutive_fallbacks", 0),
        max_saturation=float(joint_sat.max()),
        controller_time_median_us=float(np.median(times)) if len(times) else float("nan"),
        controller_time_p99_us=float(np.percentile(times, 99)) if len(times) else float("nan"),
        wall_time_s=time.perf_counter() - t_wall,
        distance=float(plant.state()["com"][0]) - com_x0,
        landings=landings,
        saturation={names[j]: (float(joint_sat[j]), float("nan"), float("nan"), float("nan"))
                    for j in range(len(limit)) if joint_sat[j] >= 0.99},
    )


def bisect_push(ok, hi=20.0, tol=0.25, log=print):
    """The largest impulse (N s) for which ``ok(impulse) -> (survived, reason)`` holds,
    by bisection between 0 and ``hi`` (doubled while it survives) to ``tol``; returns
    (largest survived, smallest failed). Each threshold is that of a chaotic closed
    loop: bisection assumes survival is monotonic in the impulse, which it need not be."""

    def test(impulse):
        survived, reason = ok(impulse)
        log(f"  push {impulse:7.3f} N s: {'survived' if survived else 'failed: ' + str(reason)}")
        return survived

    lo = 0.0
    while test(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e3:
            return lo, float("inf")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if test(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def max_push(make_controller, m=None, hi=20.0, tol=0.25, duration=3.0, start=1.0, direction=(0.0, 1.0, 0.0),
             plant="mujoco", log=print):
    """The largest pelvis impulse (N s, over 0.1 s) survived by ``make_controller()``'s
    controller, by bisection, on MuJoCo (``m``) or on poise's MultibodyPlant
    (``plant="poise"``, ``simulate_poise``); returns (survived, failed)."""
    d = _mujoco().MjData(m) if plant == "mujoco" else None

    def ok(impulse):
        push = Push(impulse, start=start, direction=direction)
        if plant == "mujoco":
            r = simulate(make_controller(), duration=duration, push=push, m=m, d=d)
        else:
            r = simulate_poise(make_controller(), duration=duration, push=push)
        return r.survived, r.reason

    return bisect_push(ok, hi=hi, tol=tol, log=log)


# --- WalkingController on MuJoCo and on poise's plant, one protocol -------------------

# poise's scenarios (DESIGN §11): g1-stand 4 s, pushed 1 s in; g1-walk 10 steps of 0.2 m,
# 11.3 s. The first single support (right foot in stance, the left swinging) is 1.0 s to
# about 1.57 s on both plants (the stance flags); a 0.1 s push from 1.25 s is centred on
# 1.30 s, the middle of it.
CASES = {
    "stand": dict(scenario="g1-stand", steps=0, duration=4.0, start=1.0),
    "walk": dict(scenario="g1-walk", steps=10, duration=11.3, start=1.25),
}
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0)}


def run_case(case, plant="mujoco", impulse=0.0, axis="y", m=None, d=None, record=False):
    """One run of ``case`` ("stand" or "walk") with ``poise.WalkingController``, pushed
    on the pelvis by ``impulse`` N s over 0.1 s along +``axis``: on MuJoCo (``simulate``
    with ``WalkingControllerAdapter``), on poise's plant (``poise.walk(scenario,
    push="F N:start:0.1:axis")``), or on poise's plant from this Python loop
    (``"poise-python"``, ``simulate_poise``). Returns a dict: survived, reason, distance,
    landing_errors, max_slip, tick_median_us, tick_p99_us (MuJoCo: ``wc.step`` in the
    Python loop; poise: the Rust runner's whole ``WalkingController::step``, no Python), and ``result``."""
    c = CASES[case]
    if plant in ("mujoco", "poise-python"):
        push = Push(impulse, start=c["start"], direction=AXES[axis]) if impulse else None
        if plant == "mujoco":
            r = simulate(WalkingControllerAdapter(steps=c["steps"]), duration=c["duration"], push=push, m=m, d=d,
                         record=record)
        else:
            r = simulate_poise(WalkingControllerAdapter(steps=c["steps"]), duration=c["duration"], push=push)
        return dict(survived=r.survived, reason=r.reason, distance=r.distance,
                    landing_errors=np.array([lnd[4] for lnd in r.landings]), max_slip=r.max_foot_slip,
                    tick_median_us=r.controller_time_median_us, tick_p99_us=r.controller_time_p99_us, result=r)
    spec = f"{impulse / 0.1:.6g}N:{c['start']}:0.1:{axis}" if impulse else None
    r = poise.walk(c["scenario"], push=spec)
    fail = r["failure"]
    return dict(survived=r["survived"], reason=None if fail is None else f"{fail['kind']} at t = {fail['time']:.3f}",
                distance=r["distance"], landing_errors=np.asarray(r["landings"]["error"]),
                max_slip=r["max_foot_slip"], tick_median_us=r["tick_time_us"]["controller"]["median"],
                tick_p99_us=r["tick_time_us"]["controller"]["p99"], result=r)


def case_max_push(case, axis, plant="mujoco", m=None, hi=20.0, tol=0.25, log=print):
    """The largest pelvis push (N s over 0.1 s) ``case`` survives on ``plant``."""
    d = _mujoco().MjData(m) if plant == "mujoco" else None

    def ok(impulse):
        r = run_case(case, plant, impulse, axis, m=m, d=d)
        return r["survived"], r["reason"]

    return bisect_push(ok, hi=hi, tol=tol, log=log)


def report_walk(r, plant, log=print):
    errs = r["landing_errors"]
    log(f"{plant}: {'survived' if r['survived'] else 'FAILED (' + str(r['reason']) + ')'}; COM moved "
        f"{r['distance']:.3f} m in x; {len(errs)} landings, max error {1e3 * errs.max() if len(errs) else float('nan'):.1f} mm; "
        f"max stance-foot slip {1e3 * r['max_slip']:.1f} mm; tick median {r['tick_median_us']:.0f} us, "
        f"p99 {r['tick_p99_us']:.0f} us")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=("wbc", "walk"), default="wbc",
                    help="wbc: poise.WholeBodyController standing (default); walk: poise.WalkingController")
    ap.add_argument("--steps", type=int, default=10, help="footsteps for --controller walk (0: it stands)")
    ap.add_argument("--from-sensors", action="store_true",
                    help="--controller walk: feed MuJoCo's sensors (IMU site, encoders, foot wrenches) through "
                         "WalkingController.step_sensors instead of its state")
    ap.add_argument("--push", type=float, default=0.0, help="pelvis impulse, N s, over 0.1 s")
    ap.add_argument("--push-axis", choices=tuple(AXES), default="y", help="the push along +x or +y (default)")
    ap.add_argument("--push-start", type=float, default=None,
                    help="s (default 1; walking 1.25, centred on the first single support)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated time, s (default 5; walking: 11.3 s, g1-walk's, or 4 s standing)")
    ap.add_argument("--viewer", action="store_true", help="MuJoCo's passive viewer (off: headless)")
    ap.add_argument("--no-bisect", action="store_true", help="wbc: skip the bisection of the largest survived push")
    ap.add_argument("--compare", action="store_true",
                    help="walk: also run poise.walk('g1-walk') (poise's plant, same push) and report both")
    ap.add_argument("--bisect", nargs="+", default=[], metavar="CASE-AXIS",
                    choices=[f"{c}-{a}" for c in CASES for a in AXES],
                    help="WalkingController: the largest survived pelvis push (0.1 s) by bisection, e.g. "
                         "stand-y stand-x walk-y walk-x (stand: pushed at 1 s; walk: at 1.25 s)")
    ap.add_argument("--plants", nargs="+", choices=("mujoco", "poise", "poise-python"), default=["mujoco", "poise"],
                    help="plants for --bisect (poise-python: poise's plant from this Python loop)")
    args = ap.parse_args(argv)
    walking = args.controller == "walk"
    if args.duration is None:
        args.duration = (CASES["walk"]["duration"] if args.steps else CASES["stand"]["duration"]) if walking else 5.0
    if args.push_start is None:
        args.push_start = CASES["walk"]["start"] if walking and args.steps else 1.0

    import mujoco

    corners = WalkingControllerAdapter(steps=0).sole_corners()
    m = build_model(sole_corners=corners)
    robot = poise.Robot.builtin("g1")
    d = mujoco.MjData(m)
    print(f"MuJoCo {mujoco.__version__}: G1 nq={m.nq} nv={m.nv} nu={m.nu}, dt={m.opt.timestep}, "
          f"{mujoco.mjtIntegrator(m.opt.integrator).name}, {mujoco.mjtCone(m.opt.cone).name}, "
          f"{mujoco.mjtSolver(m.opt.solver).name}; joint order and effort limits match poise's")
    print(f"max |M_poise - M_mujoco| (joint block) at the standing posture: "
          f"{check_mass_matrix(m, d, robot, standing_posture()):.2e}")
    err = conversion_errors(m, d, robot)
    print("conversions over 5 random states: " + ", ".join(f"{k} {x:.1e}" for k, x in err.items()))

    if args.bisect:
        found = {}
        for case_axis in args.bisect:
            case, axis = case_axis.split("-")
            for plant in args.plants:
                print(f"{case}, +{axis} pelvis push (0.1 s at t = {CASES[case]['start']} s) on {plant}, bisection:")
                found[(case_axis, plant)] = case_max_push(case, axis, plant, m=m)
        for (case_axis, plant), (lo, hi) in found.items():
            print(f"largest survived push, {case_axis:7s} on {plant:6s}: {lo:.2f} N s (fails at {hi:.2f} N s)")
        return

    if walking:
        adapter = SensorWalkingControllerAdapter if args.from_sensors else WalkingControllerAdapter
        make = lambda: adapter(steps=args.steps)  # noqa: E731
    else:
        make = StandingWbc
    push = Push(args.push, start=args.push_start, direction=AXES[args.push_axis]) if args.push else None
    r = simulate(make(), duration=args.duration, push=push, m=m, d=d, viewer=args.viewer, record=True)
    fz = r.trace["fz"].sum(axis=1)
    tail = fz[len(fz) // 2:] if push is None else fz[-200:]
    print(f"{args.controller}: {'survived' if r.survived else 'FAILED (' + r.reason + ')'} "
          f"{r.t_end:.2f} s, push {args.push} N s; pelvis z0 {r.pelvis_z0:.4f} m, min {r.min_pelvis_z:.4f} m; "
          f"max stance-foot slip {1e3 * r.max_foot_slip:.2f} mm; max |tau|/limit {r.max_saturation:.2f}; "
          f"controller median {r.controller_time_median_us:.0f} us, p99 {r.controller_time_p99_us:.0f} us; "
          f"wall {r.wall_time_s:.1f} s")
    print(f"sum fz (late) {tail.mean():.2f} N vs m g {robot.total_mass * G:.2f} N; COM moved {r.distance:.3f} m in x")
    for foot, t, planned, reached, error in r.landings:
        print(f"  touch-down {'LR'[foot]} at {t:6.3f} s: planned ({planned[0]:.3f}, {planned[1]:.3f}), "
              f"reached ({reached[0]:.3f}, {reached[1]:.3f}), error {1e3 * error:.1f} mm")
    for name, (peak, dur, first, last) in r.saturation.items():
        print(f"  {name}: |tau|/limit up to {peak:.3f}, >= 0.99 for {1e3 * dur:.1f} ms between {first:.3f} and "
              f"{last:.3f} s")
    if walking and args.compare:
        c = dict(survived=r.survived, reason=r.reason, distance=r.distance,
                 landing_errors=np.array([lnd[4] for lnd in r.landings]), max_slip=r.max_foot_slip,
                 tick_median_us=r.controller_time_median_us, tick_p99_us=r.controller_time_p99_us)
        report_walk(c, "mujoco")
        case = "walk" if args.steps else "stand"
        report_walk(run_case(case, "poise", args.push, args.push_axis), "poise")
        r = run_case(case, "poise-python", args.push, args.push_axis)
        report_walk(r, "poise (Python loop)")
        sat = ", ".join(f"{k} {x[0]:.3f}" for k, x in r["result"].saturation.items())
        print(f"  poise (Python loop): max |tau|/limit {r['result'].max_saturation:.3f}; >= 0.99: {sat or 'none'}")
        if args.steps != 10 or args.duration != CASES["walk"]["duration"] or args.push_start != CASES["walk"]["start"]:
            print("note: poise.walk runs g1-walk's 10 steps, 11.3 s, a push at 1.25 s (walking) / 1 s (standing)")
    if not walking and not args.no_bisect:
        found = {}
        for plant in ("mujoco", "poise"):
            print(f"largest lateral pelvis push (0.1 s at t = 1 s) on {plant}, bisection:")
            found[plant] = max_push(make, m, plant=plant)
        for plant, (lo, hi) in found.items():
            print(f"largest survived push on {plant:6s}: {lo:.2f} N s (fails at {hi:.2f} N s)")


if __name__ == "__main__":
    main()
