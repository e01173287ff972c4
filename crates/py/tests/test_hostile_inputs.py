"""Issue 21's hostile inputs from Python: each call that used to kill the
interpreter (an allocation abort, a capacity-overflow panic) or answer nonsense
raises ValueError with a message naming what is wrong, and the interpreter lives
on.

Each call runs in a child interpreter with its address space capped at 4 GB and
a timeout, so a regression shows up as a failed test, not a dead test run.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import resource, sys
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    import poise

    def link_urdf(mass="1.0", inertia=(0.01, 0.01, 0.01)):
        ixx, iyy, izz = inertia
        return (
            '<robot name="r"><link name="base"/><joint name="j" type="revolute">'
            '<parent link="base"/><child link="body"/><axis xyz="0 0 1"/>'
            '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'
            f'<link name="body"><inertial><mass value="{{mass}}"/>'
            f'<inertia ixx="{{ixx}}" ixy="0" ixz="0" iyy="{{iyy}}" iyz="0" izz="{{izz}}"/>'
            "</inertial></link></robot>"
        )

    try:
        {call}
    except ValueError as e:
        print("ValueError:", e)
        # The module still works after the refusal.
        poise.walk_timeline(1.0)
        sys.exit(0)
    print("no error")
    sys.exit(3)
    """
)


@pytest.mark.parametrize(
    ("call", "says"),
    [
        ("poise.plan(duration=1e7)", "steps"),
        ("poise.plan(duration=float('inf'))", "horizon"),
        ("poise.run(duration=1e8)", "longer than a run may be"),
        ("poise.walk_timeline(1e9)", "steps"),
        ("poise.walk_timeline(1.0, padding=10**12)", "padding"),
        ("poise.Mpc(params=poise.Params(n=10**7))", "horizon"),
        ("poise.write_synthetic_log('/tmp/poise-hostile.mcap', samples=10, horizon=10**9)", "GB"),
        # Silent wrong answers before: a drop from 1 m inside the ground threw G1 28 m
        # up, a push of negative duration was accepted.
        ("poise.MultibodyPlant('g1', drop=-1.0)", "clearance"),
        ("poise.MultibodyPlant('g1').add_push('pelvis', (10, 0, 0), start=0.1, duration=-1)", "push"),
        # A zero or unnormalised base quaternion was accepted (rnea, aba, the mass
        # matrix, a plant reset), scaling every rotation silently.
        ("r = poise.Robot.builtin('g1'); q = r.neutral(); q[3:7] = 0.0; r.rnea(q, q[:-1] * 0, q[:-1] * 0)", "norm"),
        ("r = poise.Robot.builtin('g1'); q = r.neutral(); q[6] = 1.01; r.mass_matrix(q)", "norm"),
        ("r = poise.Robot.builtin('g1'); q = r.neutral(); q[6] = 1.01; r.aba(q, q[:-1] * 0, q[:-1] * 0)", "norm"),
        ("p = poise.MultibodyPlant('g1'); q = p.state()['q'].copy(); q[3:7] *= 1.01; p.reset(q)", "norm"),
        # The WBC 'solved' such a q with 22x the torque.
        (
            "r = poise.Robot.builtin('g1'); q = r.neutral(); q[6] = 1.01; "
            "poise.WholeBodyController(r).solve(q, q[:-1] * 0, [0.0, 0.0, 0.0])",
            "norm",
        ),
        # Physically impossible links loaded: a negative mass, an inertia violating the
        # triangle inequality, a mass of 1e308. The error names the link.
        ("poise.Robot.from_urdf_string(link_urdf(mass='-1'))", "body"),
        ("poise.Robot.from_urdf_string(link_urdf(inertia=(1.0, 1.0, 3.0)))", "body"),
        ("poise.Robot.from_urdf_string(link_urdf(mass='1e308'))", "body"),
        # xd = 1e300 answered cop_rate = 1e300.
        (
            "t = poise.walk_timeline(3.0); poise.Mpc().step(0.0, 1e300, 0.0, 0.0, t['pref'][1:251], t['pmin'][1:251], t['pmax'][1:251])",
            "beyond",
        ),
    ],
)
def test_too_large_a_request_is_a_value_error_not_a_crash(call, says):
    out = subprocess.run(
        [sys.executable, "-c", CHILD.format(call=call)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, f"{call}: exit {out.returncode}\n{out.stdout}\n{out.stderr[-2000:]}"
    assert "ValueError:" in out.stdout and says in out.stdout, out.stdout


def test_a_ten_thousand_link_chain_loads_without_a_crash():
    # The recursive loader segfaulted the interpreter on this chain.
    call = textwrap.dedent(
        """
        links = ['<link name="l0"/>']
        for i in range(1, 10_000):
            links.append(f'<link name="l{i}"><inertial><mass value="0.1"/>'
                         '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>')
            links.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                         '<origin xyz="0 0 0.01"/><axis xyz="0 0 1"/>'
                         '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>')
        robot = poise.Robot.from_urdf_string('<robot name="chain">' + ''.join(links) + '</robot>', floating_base=False)
        print("loaded", robot.nv)
        """
    )
    out = subprocess.run([sys.executable, "-c", "import poise\n" + call], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "loaded 9999" in out.stdout, out.stdout


def test_a_fresh_soft_controller_with_a_fast_com_is_solved_within_the_rate_limit():
    # The Riccati IPM stopped at its iteration limit on these soft QPs from 2 m/s and
    # the controller fell to "hold"; Clarabel and the dual active set solved them.
    import numpy as np

    import poise

    n = 250
    for xd in (2.0, 5.0, 10.0):
        for backend in ("riccati", "clarabel-sparse"):
            mpc = poise.Mpc(constraints="soft", backend=backend)
            cmd = mpc.step(0.0, xd, 0.0, 0.0, np.zeros(n), np.full(n, -0.1), np.full(n, 0.1))
            assert (cmd.status, cmd.source) == ("solved", "solver"), (xd, backend, cmd.status, cmd.iterations)
            assert abs(cmd.cop_rate) <= 2.0 + 1e-6, (xd, backend, cmd.cop_rate)
