"""Whole-body QP tick peers: placo's DynamicsSolver against poise's
WholeBodyController (through the Python binding), same robot, state and tasks,
one run.

Run through scripts/bench_wbc.sh (a venv `.venv-wbc` with PyPI `placo` and the
freshly built wheel):

    ./scripts/bench_wbc.sh                       # table on stdout
    ./scripts/bench_wbc.sh --ticks 5000 --json wbc.json

Robot: the Unitree G1 (29 DoF) URDF vendored in crates/rbd/robots with a
free-flyer base (placo gets a copy without <visual>/<collision>, whose meshes are
not vendored). State: bent knees with flat feet, base at 0.75 m, a small generic
velocity (as the Rust tests and benches/wbc_tick.rs). Both feet in contact.

Tasks, both libraries: two planar foot contacts (friction μ = 0.7), COM
acceleration tracking with a command that changes every tick (a PD on the
current COM state, so the command itself), posture on every joint, torque limits
from the URDF. Differences that stay (each library's own formulation):

* poise: four corner forces per foot, one exact second-order friction cone per
  corner (eq. 25), the COP inside the sole by construction, our dense
  interior-point method (or Clarabel with --solver clarabel); the sole rectangle
  of the G1's collision spheres (x −0.05…0.12 m, y ±0.025…0.03 m).
* placo: one 6-D wrench per foot (`add_planar_contact`) with linearised friction
  pyramids and ZMP bounds, eiquadprog's dual active set; its rectangle (length
  0.17 m, width 0.05 m) is centred on the ankle frame.

Timing: `time.perf_counter_ns` around each tick. placo: `update_kinematics()` (its
dynamics and Jacobians) plus `solve()`; "solve only" is `solve()`. poise:
`WholeBodyController.solve(q, v, com_acc)`, which does everything (dynamics,
elimination, QP, extraction) and builds the result dict; "QP only" is the
solver's own time reported in that dict. The libraries alternate in rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import re
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
URDF = ROOT / "crates" / "rbd" / "robots" / "g1_29dof_rev_1_0.urdf"
FEET = ("left_ankle_roll_link", "right_ankle_roll_link")
MU = 0.7


def standing(robot):
    q = robot.neutral()
    q[2] = 0.75
    names = robot.joint_names
    for side in ("left", "right"):
        for joint, angle in (("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3)):
            q[7 + names.index(f"{side}_{joint}_joint") - 1] = angle
    v = 0.05 * np.sin(0.7 * np.arange(robot.nv))
    return q, v


def command(k):
    s = 0.01 * k
    return np.array([0.3 * np.sin(2.0 * s), 0.2 * np.cos(1.3 * s), 0.0])


def stats(us):
    a = np.sort(np.asarray(us))
    return {"median": float(np.median(a)), "p99": float(a[int(round(0.99 * (len(a) - 1)))]), "max": float(a[-1])}


class Poise:
    def __init__(self, solver):
        import poise

        self.robot = poise.Robot.builtin("g1")
        self.wbc = poise.WholeBodyController(self.robot, solver=solver)
        self.q, self.v = standing(self.robot)
        self.k = 0
        out = self.wbc.solve(self.q, self.v, command(0))
        assert out["status"] == "solved", out["status"]
        fz = out["wrench"][0][2] + out["wrench"][1][2]
        self.check = f"poise ({solver}): status {out['status']}, {out['iterations']} iterations, Σfz {fz:.1f} N"

    def tick(self):
        self.k += 1
        cmd = command(self.k)
        t0 = time.perf_counter_ns()
        out = self.wbc.solve(self.q, self.v, cmd)
        t1 = time.perf_counter_ns()
        if out["status"] not in ("solved", "almost_solved"):
            raise RuntimeError(f"poise tick {self.k}: {out['status']}")
        return (t1 - t0) / 1e3, out["solve_time"] * 1e6


class Placo:
    def __init__(self, q, v):
        import placo

        text = re.sub(r"<(visual|collision)\b.*?</\1>", "", URDF.read_text(), flags=re.S)
        fd, path = tempfile.mkstemp(suffix=".urdf")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        robot = placo.RobotWrapper(path, placo.Flags.ignore_collisions)
        os.unlink(path)
        robot.state.q = q.copy()
        robot.state.qd = v.copy()
        robot.update_kinematics()
        solver = placo.DynamicsSolver(robot)
        solver.mask_fbase(False)
        solver.enable_torque_limits(True)
        solver.enable_joint_limits(False)
        solver.enable_velocity_limits(False)
        self.contacts = []
        for foot in FEET:
            task = solver.add_frame_task(foot, robot.get_T_world_frame(foot))
            task.configure(foot, "hard", 1.0, 1.0)
            contact = solver.add_planar_contact(task)
            contact.length = 0.17
            contact.width = 0.05
            contact.mu = MU
            self.contacts.append(contact)
        self.com = solver.add_com_task(robot.com_world())
        self.com.configure("com", "soft", 1.0)
        self.com.dtarget_world = robot.com_jacobian() @ v
        joints = solver.add_joints_task()
        joints.set_joints({name: robot.get_joint(name) for name in robot.joint_names()})
        joints.configure("posture", "soft", 1e-4)
        self.robot, self.solver, self.q, self.v = robot, solver, q, v
        self.k = 0
        res = solver.solve(False)
        fz = sum(c.wrench[2] for c in self.contacts)
        self.check = f"placo: success {res.success}, Σfz {fz:.1f} N"

    def tick(self):
        self.k += 1
        cmd = command(self.k)
        t0 = time.perf_counter_ns()
        self.robot.update_kinematics()
        self.com.ddtarget_world = cmd
        t1 = time.perf_counter_ns()
        res = self.solver.solve(False)
        t2 = time.perf_counter_ns()
        if not res.success:
            raise RuntimeError(f"placo tick {self.k} failed")
        return (t2 - t0) / 1e3, (t2 - t1) / 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=3000, help="timed ticks per library and round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--solver", default="ipm", choices=["ipm", "clarabel"])
    ap.add_argument("--json", type=pathlib.Path, help="write the numbers here")
    args = ap.parse_args()

    ours = Poise(args.solver)
    peer = Placo(ours.q, ours.v)
    print(ours.check, file=sys.stderr)
    print(peer.check, file=sys.stderr)
    times = {"poise": ([], []), "placo": ([], [])}
    for _ in range(args.rounds):
        for name, lib in (("poise", ours), ("placo", peer)):
            for _ in range(args.warmup):
                lib.tick()
            for _ in range(args.ticks):
                whole, part = lib.tick()
                times[name][0].append(whole)
                times[name][1].append(part)
    res = {name: {"tick": stats(w), "solver": stats(p)} for name, (w, p) in times.items()}
    load = os.getloadavg()
    print(
        f"G1 both feet, {args.rounds} rounds x {args.ticks} ticks per library, µs; "
        f"poise solver {args.solver}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
        f"Python {platform.python_version()}"
    )
    print("| library | tick median | tick p99 | tick max | QP median | QP p99 |")
    print("|---|---|---|---|---|---|")
    for name, label in (("poise", "poise (Python binding)"), ("placo", "placo DynamicsSolver")):
        t, s = res[name]["tick"], res[name]["solver"]
        print(f"| {label} | {t['median']:.1f} | {t['p99']:.1f} | {t['max']:.1f} | {s['median']:.1f} | {s['p99']:.1f} |")
    r_med = res["poise"]["tick"]["median"] / res["placo"]["tick"]["median"]
    r_p99 = res["poise"]["tick"]["p99"] / res["placo"]["tick"]["p99"]
    print(f"ratio poise / placo: median {r_med:.2f}x, p99 {r_p99:.2f}x")
    if args.json:
        res["ratio"] = {"median": r_med, "p99": r_p99}
        res["load"] = load
        args.json.write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
