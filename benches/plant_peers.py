"""MuJoCo peer of the multibody-plant step: the same Unitree G1 URDF
(crates/rbd/robots, 29 DoF) loaded by MuJoCo with every visual and collision
geometry stripped, a free joint on the pelvis, the same 8 sole-corner contact
points as 5 mm spheres (centres at the URDF's foot collision spheres, so their
bottoms are poise's contact points) on a plane, mu = 0.8, dt = 0.5 ms, MuJoCo's
default solver settings (Newton, pyramidal cones, Euler integrator). Only
sphere-plane pairs can collide (contype/conaffinity).

The robot is dropped from 2 cm holding the same PD posture as poise's bench (same
posture, Kp = min(10 tau_max, m_i OMEGA^2), Kd = 2 sqrt(Kp m_i), m_i = 1/(M^-1)_ii),
settled for 1 s, then timed standing on its 8 spheres (Kd as MuJoCo joint damping,
see OMEGA below):

- "python loop": `mujoco.mj_step(m, d)` timed call by call with perf_counter_ns;
  "net" subtracts the median of a timed trivial binding call
  (`mujoco.mju_zero` on a 1-element array).
- "C loop": `mujoco.mj_step(m, d, nstep=100)` per chunk of 100 steps, divided by
  100: MuJoCo without Python overhead.

Run through scripts/bench_plant.sh (venv .venv-plant with `mujoco` from PyPI):

    ./scripts/bench_plant.sh
    .venv-plant/bin/python benches/plant_peers.py --steps 20000
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import re
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
URDF = ROOT / "crates" / "rbd" / "robots" / "g1_29dof_rev_1_0.urdf"
FEET = ("left_ankle_roll_link", "right_ankle_roll_link")
# poise's FootConfig::g1 corners (x, y) at z = -0.035 (sphere bottoms); centres at z = -0.03.
CORNERS = [(-0.05, 0.025), (-0.05, -0.025), (0.12, 0.03), (0.12, -0.03)]
POSTURE = {
    "left_hip_pitch_joint": -0.2, "right_hip_pitch_joint": -0.2,
    "left_knee_joint": 0.4, "right_knee_joint": 0.4,
    "left_ankle_pitch_joint": -0.2, "right_ankle_pitch_joint": -0.2,
}
DT = 5e-4
# PD cap frequency (rad/s), as poise's PdPosture. The PD is MuJoCo's passive joint
# spring (jnt_stiffness about qpos_spring = the posture) and joint damping (which its
# Euler integrator treats implicitly): with the PD in qfrc_applied, MuJoCo went
# unstable on a wrist at t = 3.9 s, and a C loop of several steps would hold stale
# torques. The PD only has to keep the robot standing on its 8 spheres while mj_step
# is timed; unlike poise's it is not clipped at the effort limits (small at rest).
OMEGA = 400.0


def stripped_urdf() -> str:
    text = URDF.read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    return text


def build(mujoco):
    spec = mujoco.MjSpec.from_string(stripped_urdf())
    spec.option.timestep = DT
    pelvis = spec.worldbody.first_body()
    pelvis.add_freejoint()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=0, conaffinity=1,
                            friction=[0.8, 0.005, 0.0001])
    for name in FEET:
        body = spec.body(name)
        for x, y in CORNERS:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], pos=[x, y, -0.03],
                          contype=1, conaffinity=0, condim=3, friction=[0.8, 0.005, 0.0001],
                          mass=0, density=0)
    m = spec.compile()
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000, help="timed steps (python loop); the C loop does the same")
    ap.add_argument("--json", type=pathlib.Path, help="also write the statistics here")
    args = ap.parse_args()

    import mujoco

    m = build(mujoco)
    d = mujoco.MjData(m)
    hinge = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in hinge]
    qadr = np.array([m.jnt_qposadr[j] for j in hinge])
    dadr = np.array([m.jnt_dofadr[j] for j in hinge])
    q_ref = np.array([POSTURE.get(n, 0.0) for n in names])
    lo, hi = m.jnt_range[hinge, 0], m.jnt_range[hinge, 1]
    q_ref = np.clip(q_ref, lo, hi)
    # URDF effort limits: MuJoCo keeps them as joint actfrcrange.
    effort = np.array([m.jnt_actfrcrange[j, 1] for j in hinge])
    if not np.all(effort > 0):
        raise SystemExit("URDF effort limits missing in the MuJoCo model")

    d.qpos[:] = 0
    d.qpos[3] = 1.0
    d.qpos[qadr] = q_ref
    # Effective joint inertias 1/(M^-1)_ii at the posture, as poise's PdPosture.
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    mi = 1.0 / np.diag(np.linalg.inv(full))[dadr]
    kp = np.minimum(10 * effort, mi * OMEGA**2)
    kd = 2 * np.sqrt(kp * mi)
    # The PD as MuJoCo's passive joint spring-damper about q_ref, computed inside
    # mj_step (so the C loop needs no Python between steps).
    m.jnt_stiffness[hinge] = kp
    m.qpos_spring[qadr] = q_ref
    m.dof_damping[dadr] = kd
    # Lowest sphere bottom 2 cm above the plane.
    sph = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    low = min(d.geom_xpos[g][2] - m.geom_size[g][0] for g in sph)
    d.qpos[2] += 0.02 - low
    mujoco.mj_forward(m, d)

    for _ in range(2000):
        mujoco.mj_step(m, d)
    if d.ncon != 8:
        raise SystemExit(f"expected 8 contacts standing, got {d.ncon}")
    z_settled = d.qpos[2]

    pc = time.perf_counter_ns
    buf = np.zeros(1)
    noop = np.empty(args.steps)
    for i in range(args.steps):
        t0 = pc()
        mujoco.mju_zero(buf)
        noop[i] = pc() - t0
    py = np.empty(args.steps)
    ncon = 0
    for i in range(args.steps):
        t0 = pc()
        mujoco.mj_step(m, d)
        py[i] = pc() - t0
        ncon += d.ncon
    if abs(d.qpos[2] - z_settled) > 0.02:
        raise SystemExit(f"the MuJoCo G1 fell during the python loop: base z {d.qpos[2]:.3f} vs {z_settled:.3f}")
    chunks = max(1, args.steps // 100)
    cl = np.empty(chunks)
    for i in range(chunks):
        t0 = pc()
        mujoco.mj_step(m, d, nstep=100)
        cl[i] = (pc() - t0) / 100
    if abs(d.qpos[2] - z_settled) > 0.02:
        raise SystemExit(f"the MuJoCo G1 fell during timing: base z {d.qpos[2]:.3f} vs {z_settled:.3f}")

    us = lambda x: (float(np.median(x)) / 1000.0, float(np.percentile(x, 99)) / 1000.0)
    (pm, p99), (nm, _), (cm, c99) = us(py), us(noop), us(cl)
    print(f"MuJoCo {mujoco.__version__}, Python {platform.python_version()}, {platform.machine()}; "
          f"G1 nq={m.nq} nv={m.nv}, dt={m.opt.timestep}, solver {mujoco.mjtSolver(m.opt.solver).name}, "
          f"cone {mujoco.mjtCone(m.opt.cone).name}, mean contacts {ncon / args.steps:.2f}")
    print(f"mj_step python loop: median {pm:.2f} us, p99 {p99:.2f} us (empty binding call {nm:.2f} us; "
          f"net median {pm - nm:.2f} us) over {args.steps} steps")
    print(f"mj_step C loop (nstep=100): median {cm:.2f} us, p99 {c99:.2f} us per step over {chunks} chunks")
    if args.json:
        args.json.write_text(json.dumps({"mujoco": mujoco.__version__, "python_median_us": pm, "python_p99_us": p99,
                                         "noop_median_us": nm, "c_loop_median_us": cm, "c_loop_p99_us": c99}))


if __name__ == "__main__":
    main()
