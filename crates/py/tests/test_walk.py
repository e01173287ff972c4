"""poise.walk: G1 under the humanoid stack on the multibody plant.

The same closed loop as `poise walk`; checked for its physics, not just its shape:
a walk ends where its landings say, each landing near its plan, the COM travels the
plan's 2 m, a standing robot's COM comes back over its feet after a push, and bad
arguments raise ValueError.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise


def test_g1_walks_the_plan_and_lands_where_planned():
    r = poise.walk("g1-walk")
    assert r["survived"], r["failure"]
    assert r["failure"] is None
    n = len(r["t"])
    assert r["com"].shape == (n, 3) and r["cop"].shape == (n, 2)
    # 100 Hz traces over the run.
    assert np.allclose(np.diff(r["t"]), 0.01, atol=1e-9)
    landings = r["landings"]
    assert len(landings["error"]) == 11
    assert np.all(landings["error"] < 0.03)
    assert np.allclose(
        np.hypot(*(landings["reached"] - landings["planned"]).T), landings["error"], atol=1e-12
    )
    # The COM ends between the last two feet, 2 m ahead.
    assert abs(r["distance"] - 2.0) < 0.1
    last_feet = landings["reached"][-2:]
    assert abs(r["com"][-1, 0] - last_feet[:, 0].mean()) < 0.05
    # The commanded COP stays inside the MPC's support polygon but for the soft slack.
    inside = (r["cop_cmd"] >= r["pmin"] - 0.01) & (r["cop_cmd"] <= r["pmax"] + 0.01)
    assert inside.mean() > 0.97
    for key in ("mpc", "wbc", "controller", "plant"):
        assert 0 < r["tick_time_us"][key]["median"] <= r["tick_time_us"][key]["p99"]


def test_a_standing_push_is_survived_and_the_com_returns():
    r = poise.walk("g1-stand", push="160N:1.0:0.05:x")
    assert r["survived"], r["failure"]
    t, com = r["t"], r["com"]
    # The push moved the COM forward, and it came back over the feet.
    after = (t > 1.0) & (t < 2.0)
    assert com[after, 0].max() - com[0, 0] > 0.005
    assert abs(com[-1, 0] - com[0, 0]) < 0.02


def test_a_huge_push_is_a_fall_with_a_reason():
    r = poise.walk("g1-stand", push="400N:1.0:0.1:x")
    assert not r["survived"]
    f = r["failure"]
    # One of DESIGN §11's rules, never a controller or plant error.
    assert f["kind"] in ("pelvis_low", "non_foot_contact", "foot_slip", "wbc_unsolved")
    assert 1.0 < f["time"] < 4.0 and f["reason"]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scenario": "g1-fly"},
        {"formulation": "Z"},
        {"objective": "torque"},
        {"push": "60N:2.6"},
        {"push": "60N:2.6:0.1:up"},
        {"state": "guessed"},
        {"sensors": "perfect"},
        {"stepping": True, "step_weight": -1.0},
        {"stepping": True, "aim_threshold": float("nan")},
        {"step_weight": 10.0},
    ],
)
def test_bad_arguments_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        poise.walk(**kwargs)


def test_adapted_footsteps_step_out_of_a_lateral_push():
    """A 6 N·s lateral push toward the swing foot, which G1 falls from on the fixed
    footsteps, is survived with footstep adaptation: the left foot lands outward of
    its plan, where it was aimed."""
    push = "60N:2.6:0.1:y"
    fixed = poise.walk("g1-walk", push=push)
    assert not fixed["survived"]
    assert fixed["footstep_offsets"].shape == (0, 4)
    r = poise.walk("g1-walk", push=push, stepping=True)
    assert r["survived"], r["failure"]
    assert r["footstep_offsets"].shape == (len(r["t"]), 4)
    # The step after the push (the third, the left foot's) aimed and landed outward.
    nominal = poise.walk("g1-walk")["landings"]["planned"]
    aimed = r["landings"]["planned"]
    assert r["landings"]["foot"][2] == 0
    assert aimed[2, 1] > nominal[2, 1] + 0.05
    assert r["landings"]["error"][2] < 0.03


def test_g1_walks_blind_from_realistic_sensors():
    """The controller reads the plant's sensors through the state estimator, never
    the truth: G1 walks g1-walk's ten steps (2.02 m against the truth's 1.99 m here)."""
    r = poise.walk("g1-walk", state="estimated", sensors="realistic")
    assert r["survived"], r["failure"]
    assert r["distance"] > 1.8
    truth = poise.walk("g1-stand")
    blind = poise.walk("g1-stand", state="estimated", sensors="harsh", sensor_seed=3)
    assert truth["survived"] and blind["survived"], blind["failure"]


def test_a_log_from_sensors_has_the_estimate_beside_the_truth(tmp_path):
    """``/estimate``: per record the estimated and true COM (and base), and their
    difference; standing on realistic sensors the COM estimate stays within 1 cm."""
    path = tmp_path / "estimated.mcap"
    r = poise.walk("g1-stand", state="estimated", sensors="realistic", log=str(path))
    assert r["survived"], r["failure"]
    e = poise.read_log(str(path))["/estimate"]
    estimated, truth, error = e["estimated.com"], e["truth.com"], e["error.com"]
    assert estimated.shape == truth.shape == error.shape == (r["log"]["records"], 3)
    np.testing.assert_allclose(error, estimated - truth, atol=1e-12)
    assert np.abs(error[:, :2]).max() < 0.01
    assert e["error.tilt_deg"].max() < 1.0
    # On the truth there is no estimate to log.
    plain = tmp_path / "truth.mcap"
    poise.walk("g1-stand", log=str(plain))
    assert "/estimate" not in poise.read_log(str(plain))


def test_the_walk_plot_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    import runpy
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "plot_walk.py"
    module = runpy.run_path(str(example), run_name="plot_walk")
    r = module["main"](str(tmp_path), "g1-stand", "120N:1.0:0.05:x")
    assert r["survived"]
    assert (tmp_path / "g1-stand.png").stat().st_size > 10_000
