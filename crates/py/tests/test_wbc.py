"""poise.WholeBodyController: the whole-body inverse-dynamics QP through the wheel.

The physics is checked with the Robot's own rigid-body algorithms, not against
stored numbers: the equations of motion with the returned wrenches (CRBA and
nonlinear effects), ABA reproducing qdd, zero stance-foot acceleration (frame
Jacobians and drift), friction cones in the sole frame, torque limits, and the COM
acceleration with its drift by finite differences of ``Robot.com``.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise
from support import g1_standing

FEET = ("left_ankle_roll_link", "right_ankle_roll_link")


@pytest.fixture(scope="module")
def robot():
    return poise.Robot.builtin("g1")


def standing(robot):
    """Bent knees with flat feet (hip pitch + knee + ankle pitch = 0), base at
    0.75 m, and a small generic velocity (as the Rust tests)."""
    q = g1_standing(robot)
    v = 0.05 * np.sin(0.7 * np.arange(robot.nv))
    return q, v


def generalized_force(robot, q, out):
    """[0; tau] + Σ J_footᵀ wrench, with the LWA foot Jacobians."""
    g = np.zeros(robot.nv)
    g[6:] = out["tau"]
    for k, foot in enumerate(FEET):
        g += robot.frame_jacobian(q, foot).T @ out["wrench"][k]
    return g


def com_acceleration(robot, q, v, qdd, h=1e-4):
    """J_com qdd + J̇_com v, the drift by a central second difference of the COM
    along q(t) = integrate(q, v t)."""
    c0 = robot.com(q)
    cp = robot.com(robot.integrate(q, v, h))
    cm = robot.com(robot.integrate(q, v, -h))
    return robot.com_jacobian(q) @ qdd + (cp - 2 * c0 + cm) / h**2


def check_physics(robot, wbc, q, v, out, stance=FEET):
    gen = generalized_force(robot, q, out)
    m = robot.mass_matrix(q)
    h = robot.nonlinear_effects(q, v)
    assert np.abs(m @ out["qdd"] + h - gen).max() < 1e-8
    assert np.abs(robot.aba(q, v, gen) - out["qdd"]).max() < 1e-8
    for foot in stance:
        # The stance rows: J qdd + J̇v = −k J v (k = 0: rigid contact).
        jac = robot.frame_jacobian(q, foot)
        acc = jac @ out["qdd"] + robot.frame_acceleration_drift(q, v, foot) + wbc.contact_damping * (jac @ v)
        assert np.abs(acc).max() < 1e-8, foot
    mu = wbc.friction
    for k, foot in enumerate(FEET):
        rot = robot.frame_placement(q, foot)[:3, :3]
        for f in out["forces"][k]:
            fl = rot.T @ f
            assert np.hypot(fl[0], fl[1]) <= mu * fl[2] + 1e-7
            assert fl[2] >= -1e-7
    assert np.all(np.abs(out["tau"]) <= wbc.torque_limits + 1e-7)


def test_standing_two_feet_checks_the_whole_chain(robot):
    # Rigid stance rows: the feet of `standing` move, and the default velocity damping
    # would spend part of the COM command on their deceleration.
    wbc = poise.WholeBodyController(robot, contact_damping=0.0)
    assert wbc.contact_damping == 0.0 and poise.WholeBodyController(robot).contact_damping == 20.0
    assert (wbc.nq, wbc.nv, wbc.na, wbc.solver) == (36, 35, 29, "ipm")
    assert wbc.foot_frames == FEET
    q, v = standing(robot)
    cmd = np.array([0.1, 0.05, 0.0])
    out = wbc.solve(q, v, cmd)
    assert out["status"] == "solved" and not out["fallback"]
    assert out["tau"].shape == (29,) and out["qdd"].shape == (35,) and out["forces"].shape == (2, 4, 3)
    check_physics(robot, wbc, q, v, out)
    # The COM references default to the current COM state: the COM acceleration is
    # the command itself.
    assert np.abs(com_acceleration(robot, q, v, out["qdd"]) - cmd).max() < 1e-3
    assert np.abs(out["errors"]["com_acc"]).max() < 1e-3
    fz = out["wrench"][0][2] + out["wrench"][1][2]
    assert abs(fz - robot.total_mass * 9.81) < 0.05 * robot.total_mass * 9.81
    assert np.all(np.isfinite(out["cop"]))


def test_backends_agree(robot):
    """Our IPM and Clarabel on the same QP (regularisation 1e-3 so that the optimum is
    well determined, as in the Rust test `backends_agree`)."""
    q, v = standing(robot)
    weights = {"tau_reg": 1e-3, "force_reg": 1e-3}
    outs = [
        poise.WholeBodyController(robot, weights=weights, solver=s).solve(q, v, np.array([-2.0, 3.0, 1.0]))
        for s in ("ipm", "clarabel")
    ]
    for out in outs:
        assert out["status"] in ("solved", "almost_solved")
    a, b = outs
    for key in ("qdd", "tau", "forces"):
        assert np.abs(a[key] - b[key]).max() <= 5e-5 * (1 + np.abs(a[key]).max()), key


def test_infeasible_command_is_bounded_and_reported(robot):
    wbc = poise.WholeBodyController(robot)
    q, v = standing(robot)
    out = wbc.solve(q, v, np.array([0.0, 100.0, 0.0]))
    assert out["status"] in ("solved", "almost_solved")
    assert np.all(np.isfinite(out["tau"])) and np.all(np.isfinite(out["qdd"]))
    check_physics(robot, wbc, q, v, out)
    assert np.linalg.norm(out["errors"]["com_acc"]) > 50
    a = com_acceleration(robot, q, v, out["qdd"])
    assert abs(a[1]) <= wbc.friction * (9.81 + a[2]) + 1e-3


def test_single_stance(robot):
    wbc = poise.WholeBodyController(robot)
    q, v = standing(robot)
    out = wbc.solve(q, v, contacts="left")
    assert out["contacts"] == "left" and out["status"] in ("solved", "almost_solved")
    check_physics(robot, wbc, q, v, out, stance=FEET[:1])
    assert np.all(out["forces"][1] == 0) and np.all(np.isnan(out["cop"][1]))
    assert out["errors"]["swing"][0] == 0 and out["errors"]["swing"][1] > 0
    # A swing target 5 cm above the foot accelerates the foot up, toward it: the
    # foot origin's acceleration J qdd + J̇ v (the drift by a second difference, as
    # com_acceleration) gains an upward part, and far more than any sideways one.
    target = robot.frame_placement(q, FEET[1])
    target[2, 3] += 0.05
    lifted = wbc.solve(q, v, contacts="left", right_foot=target)
    check_physics(robot, wbc, q, v, lifted, stance=FEET[:1])

    def foot_acceleration(qdd, h=1e-4):
        p = lambda x: robot.frame_placement(x, FEET[1])[:3, 3]
        drift = (p(robot.integrate(q, v, h)) - 2 * p(q) + p(robot.integrate(q, v, -h))) / h**2
        return robot.frame_jacobian(q, FEET[1])[:3] @ qdd + drift

    up = foot_acceleration(lifted["qdd"]) - foot_acceleration(out["qdd"])
    assert up[2] > 1.0, f"the foot's acceleration changed by {up} m/s²"
    assert abs(up[2]) > 3 * np.hypot(up[0], up[1]), up


def test_cop_reference_moves_the_cop(robot):
    wbc = poise.WholeBodyController(robot, weights={"cop": 1.0})
    q, v = standing(robot)
    free = wbc.solve(q, v)
    target = free["cop"][0][:2] + np.array([0.03, 0.0])
    pulled = wbc.solve(q, v, cop=(target, None))
    assert np.linalg.norm(pulled["cop"][0][:2] - target) < np.linalg.norm(free["cop"][0][:2] - target)
    assert np.allclose(pulled["errors"]["cop"][0], pulled["cop"][0][:2] - target)


def test_failed_solve_returns_the_safe_output(robot):
    wbc = poise.WholeBodyController(robot, max_iter=1)
    q, v = standing(robot)
    out = wbc.solve(q, v)
    assert out["status"] == "max_iterations" and out["fallback"]
    assert np.all(out["qdd"] == 0)
    # No feasible solve yet: zero forces, clamped gravity torques.
    g = robot.gravity(q)[6:]
    assert np.allclose(out["tau"], np.clip(g, -wbc.torque_limits, wbc.torque_limits), atol=1e-12)


def test_bad_input_raises_and_the_controller_stays_usable(robot):
    wbc = poise.WholeBodyController(robot)
    q, v = standing(robot)
    with pytest.raises(poise.ModelError, match=r"q has shape \(35,\), expected \(36,\)"):
        wbc.solve(q[:-1], v)
    with pytest.raises(ValueError, match="non-finite"):
        wbc.solve(q, v, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="contact set"):
        wbc.solve(q, v, contacts="none")
    with pytest.raises(poise.ModelError, match="shape"):
        wbc.solve(q, v, contacts="left", right_foot=np.eye(3))
    assert wbc.solve(q, v)["status"] == "solved"
    with pytest.raises(poise.ConfigError, match="unknown weight"):
        poise.WholeBodyController(robot, weights={"speed": 1.0})
    with pytest.raises(poise.ConfigError, match="friction"):
        poise.WholeBodyController(robot, friction=-1.0)
    with pytest.raises(poise.ConfigError, match="does not exist"):
        poise.WholeBodyController(robot, feet=[("nope", [[0, 0, 0]] * 4), (FEET[1], [[0, 0, 0]] * 4)])
    with pytest.raises(poise.ConfigError, match="solver"):
        poise.WholeBodyController(robot, solver="qpoases")
    with pytest.raises(poise.ConfigError, match="floating"):
        poise.WholeBodyController(poise.Robot.builtin("g1", floating_base=False))
