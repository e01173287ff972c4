"""numpy habits at the edge: every array argument takes any array-like of numbers.

Lists, tuples, int and float32 arrays and non-contiguous views convert to float64
and give the same answer as a float64 array, bit for bit where the values are
exactly representable; a wrong shape or a non-numeric value raises ``ValueError``
naming the argument and the expected shape. Results are records: dicts whose keys
are also attributes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import poise
from support import g1_standing

N = 100


def kinds(a: np.ndarray) -> dict:
    """The same 1-D values as each array-like kind a user may pass."""
    wide = np.zeros((a.size, 3))
    wide[:, 1] = a
    return {
        "list": a.tolist(),
        "tuple": tuple(a.tolist()),
        "float32": a.astype(np.float32),
        "non_contiguous": wide[:, 1],
        "reversed_view": a[::-1].copy()[::-1],
        "fortran_column": np.asfortranarray(wide)[:, 1],
    }


@pytest.fixture(scope="module")
def preview():
    tl = poise.walk_timeline(seconds=10.0, padding=N + 10)
    # Values exactly representable in float32, so the float32 kind is exact too.
    return tuple(np.round(tl[k][40 : 40 + N] * 1024) / 1024 for k in ("pref", "pmin", "pmax"))


@pytest.mark.parametrize("kind", list(kinds(np.zeros(1))))
def test_mpc_step_takes_each_array_like_kind(preview, kind):
    ref, lo, hi = preview
    want = poise.Mpc("D", "cop", poise.Params(n=N)).step(0.01, 0.1, 0.0, 0.0, ref, lo, hi)
    got = poise.Mpc("D", "cop", poise.Params(n=N)).step(
        0.01, 0.1, 0.0, 0.0, kinds(ref)[kind], kinds(lo)[kind], kinds(hi)[kind]
    )
    assert got["u0"] == want["u0"]
    np.testing.assert_array_equal(got["predicted_cop"], want["predicted_cop"])


def test_mpc_step_takes_int_arrays():
    mpc = poise.Mpc("D", "cop", poise.Params(n=N))
    ints = mpc.step(0.0, 0.0, 0.0, 0.0, np.zeros(N, dtype=np.int64), -np.ones(N, dtype=np.int32), [1] * N)
    floats = poise.Mpc("D", "cop", poise.Params(n=N)).step(0.0, 0.0, 0.0, 0.0, np.zeros(N), -np.ones(N), np.ones(N))
    assert ints["u0"] == floats["u0"]


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((N, 2)), r"reference has shape \(100, 2\), expected a 1-D array"),
        ("0.0", r"reference is a string"),
        (object(), r"reference is not an array of numbers \(object"),
        ([[0.0], [1.0, 2.0]], r"reference is not an array of numbers"),
        (np.zeros(N - 1), r"length 99, expected the horizon 100"),
    ],
    ids=["2-D", "string", "object", "ragged", "short"],
)
def test_mpc_step_refuses_what_is_not_a_vector_and_stays_usable(preview, bad, message):
    ref, lo, hi = preview
    mpc = poise.Mpc("D", "cop", poise.Params(n=N))
    with pytest.raises(ValueError, match=message):
        mpc.step(0.0, 0.0, 0.0, 0.0, bad, lo, hi)
    assert np.isfinite(mpc.step(0.0, 0.0, 0.0, 0.0, ref, lo, hi)["u0"])


@pytest.fixture(scope="module")
def robot():
    return poise.Robot.builtin("g1")


@pytest.mark.parametrize("kind", list(kinds(np.zeros(1))))
def test_rnea_takes_each_array_like_kind(robot, kind):
    rng = np.random.default_rng(7)
    q = robot.neutral()
    q[7:] = np.round(rng.uniform(-0.5, 0.5, robot.nq - 7) * 256) / 256
    v = np.round(rng.uniform(-1, 1, robot.nv) * 256) / 256
    a = np.round(rng.uniform(-1, 1, robot.nv) * 256) / 256
    want = robot.rnea(q, v, a)
    np.testing.assert_array_equal(robot.rnea(kinds(q)[kind], kinds(v)[kind], kinds(a)[kind]), want)


def test_rnea_takes_int_arrays_and_names_a_wrong_shape(robot):
    q = robot.neutral()
    zeros = np.zeros(robot.nv, dtype=np.int64)
    np.testing.assert_array_equal(robot.rnea(q.astype(np.int64), zeros, zeros), robot.rnea(q, zeros * 1.0, zeros * 1.0))
    with pytest.raises(ValueError, match=r"v has shape \(36,\), expected \(35,\)"):
        robot.rnea(q, q, zeros)
    with pytest.raises(ValueError, match=r"a has shape \(35, 1\), expected a 1-D array"):
        robot.rnea(q, zeros, zeros[:, None])
    with pytest.raises(ValueError, match=r"q has shape \(\), expected a 1-D array"):
        robot.rnea(1.0, zeros, zeros)


def standing(robot):
    """G1 standing at angles exact in float32, so the float32 kind is exact too."""
    return g1_standing(robot, hip=-0.25, knee=0.5, ankle=-0.25)


@pytest.mark.parametrize("kind", list(kinds(np.zeros(1))))
def test_wbc_solve_takes_each_array_like_kind(robot, kind):
    q = standing(robot)
    v = np.zeros(robot.nv)
    com_acc = np.array([0.125, -0.0625, 0.0])
    place = robot.frame_placement(q, "left_ankle_roll_link")
    want = poise.WholeBodyController(robot).solve(q, v, com_acc=com_acc, left_foot=place)
    got = poise.WholeBodyController(robot).solve(
        kinds(q)[kind],
        kinds(v)[kind],
        com_acc=kinds(com_acc)[kind],
        left_foot=place.tolist() if kind in ("list", "tuple") else np.asfortranarray(place),
    )
    np.testing.assert_allclose(got["tau"], want["tau"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["forces"], want["forces"], rtol=0, atol=1e-9)


def test_wbc_solve_names_a_wrong_shape(robot):
    wbc = poise.WholeBodyController(robot)
    q, v = standing(robot), np.zeros(robot.nv)
    with pytest.raises(ValueError, match=r"com_acc has shape \(2,\), expected \(3,\)"):
        wbc.solve(q, v, com_acc=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"left_foot has shape \(3, 3\), expected \(4, 4\)"):
        wbc.solve(q, v, left_foot=np.eye(3))
    with pytest.raises(ValueError, match=r"posture is a string"):
        wbc.solve(q, v, posture="standing")
    assert wbc.solve(q, v)["status"] == "solved"


def test_results_are_records_with_attributes_and_dict_access(robot):
    wbc = poise.WholeBodyController(robot)
    out = wbc.solve(standing(robot), np.zeros(robot.nv))
    assert isinstance(out, dict) and isinstance(out, poise.WbcSolution)
    assert out.tau is out["tau"] and out.errors.posture == out["errors"]["posture"]
    assert type(out.errors).__name__ == "TaskErrors"
    text = repr(out)
    assert text.startswith("WbcSolution(tau=array(shape=(29,), dtype=float64)") and "status='solved'" in text
    assert "tau" in dir(out)
    with pytest.raises(AttributeError, match=r"WbcSolution has no field 'torque' \(fields: tau, qdd"):
        out.torque  # noqa: B018
    plain = out.to_dict()
    assert type(plain) is dict and type(plain["errors"]) is dict
    cmd = poise.Mpc("D", "cop", poise.Params(n=N)).step(0.0, 0.0, 0.0, 0.0, np.zeros(N), -np.ones(N), np.ones(N))
    assert isinstance(cmd, poise.MpcCommand) and cmd.status == cmd["status"]
    scalars = {k: v for k, v in cmd.items() if not isinstance(v, np.ndarray)}
    assert json.loads(json.dumps(scalars)) == scalars
    assert {**cmd}.keys() == cmd.keys()
