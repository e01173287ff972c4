"""poise.run and poise.bench_disturbance: the closed loop of DESIGN §5 from Python,
checked against the physics it must obey, and Table III against its committed results."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import poise

REPO = Path(__file__).resolve().parents[3]

OMEGA = np.sqrt(9.81 / 1.05)


def test_unpushed_walk_survives_and_obeys_the_lipm():
    r = poise.run()
    assert r["survived"] and r["outcome"] == "survived" and r["failure"] is None
    x = r["axes"]["x"]
    t = r["t"]
    assert t.shape == (1000,) and np.allclose(np.diff(t), 0.01)
    # The measured acceleration is the LIPM's, w²(x − p*), with no push.
    assert np.allclose(x["xdd"], OMEGA**2 * (x["x"] - x["p"]), atol=1e-9)
    assert np.allclose(x["cp"], x["x"] + x["xd"] / OMEGA)
    # COP inside the SP at every tick, and the walk ends standing at 1.6 m.
    assert np.all(x["p"] >= x["pmin"] - 1e-3) and np.all(x["p"] <= x["pmax"] + 1e-3)
    assert abs(x["x"][-1] - 1.6) < 0.01
    # The plant applies the saturated command: p* moves by pd* T per tick.
    assert np.allclose(np.diff(x["p"]), x["cop_rate_applied"][:-1] * 0.01, atol=1e-12)
    assert set(x["status"]) <= {"fast_path", "solved"}


def test_an_impulse_shows_in_the_measurement_and_a_big_one_fails():
    r = poise.run(push="imp:2.4:0.05:1.0")
    x = r["axes"]["x"]
    pushed = r["t"][x["a_ext"] != 0.0]
    assert np.allclose(pushed, [2.40, 2.41, 2.42, 2.43, 2.44])
    assert r["survived"]
    big = poise.run(push="imp:2.4:0.05:4.0")
    assert not big["survived"] and big["failure"]["kind"] == "qp_not_solved"
    assert 2.4 <= big["failure"]["time"] < 2.5
    soft = poise.run(push="imp:2.4:0.05:4.0", constraints="soft")
    assert soft["survived"]


def test_profile_push_equals_the_parsed_impulse():
    a = poise.run(push="imp:2.4:0.05:0.8")
    profile = np.zeros(10_000)
    profile[2400:2450] = 0.8
    b = poise.run(push_profile=profile, push_profile_dt=0.001)
    assert np.array_equal(a["axes"]["x"]["x"], b["axes"]["x"]["x"])


def test_two_axes_run_and_bad_arguments_raise_value_error():
    r = poise.run(scenario="walk-10s-2d", push_y="const:0.05")
    assert set(r["axes"]) == {"x", "y"} and r["survived"]
    assert np.all(r["axes"]["y"]["a_ext"] == 0.05)
    for kwargs in (
        {"scenario": "moonwalk"},
        {"formulation": "F"},
        {"push": "kick:1"},
        {"push_y": "const:0.1"},
        {"constraints": "squishy"},
        {"qp": "dense"},
        {"backend": "osqp"},
        {"pd_max": -1.0},
    ):
        with pytest.raises(ValueError):
            poise.run(**kwargs)


def test_bench_disturbance_rows_are_table_iii_and_keep_its_ranking():
    rep = poise.bench_disturbance(formulations=["D", "E"], objectives=["cop"], qp="sparse")
    cells = rep["cells"]
    pushes = ["const", "imp2.40", "imp2.60", "imp2.80"]
    assert [(c["formulation"], c["disturbance"]) for c in cells] == [(f, p) for f in "DE" for p in pushes]
    live = {(c["formulation"], c["disturbance"]): c["max_accel"] for c in cells}
    for c in cells:
        a = c["max_accel"]
        # The reported threshold is a bracket: a survives, a + 0.01 does not.
        assert c["fail_accel"] == pytest.approx(a + 0.01)
        assert c["ratio"] == pytest.approx(a / max(live[(f, c["disturbance"])] for f in "DE"))
    # The same cells as the committed Table III (`poise bench-disturbance --qp sparse`,
    # results/table3_hard_sparse.json): the wheel runs the protocol the CLI does.
    table = json.loads((REPO / "results" / "table3_hard_sparse.json").read_text())
    committed = {
        (c["formulation"], c["disturbance"]): c["max_accel"]
        for c in table["cells"]
        if c["objective"] == "cop" and c["formulation"] in ("D", "E")
    }
    assert live == committed
    # The paper's ranking: D COP survives the most, E fails early (D ≥ 3× E in
    # every column: 7.9× under the constant push, 3.1-3.5× under impulses).
    for p in pushes:
        assert live[("D", p)] >= 3.0 * live[("E", p)], p
    # The constant push against its closed form. The push a starts at t = 0 on the LIPM
    # at rest over the first foot (support c0 ± h, h = 0.12 m, 1 mm tolerance); the
    # capture point's offset e = ξ − c0 obeys ė = ω (e − (p − c0)) + a/ω, and no
    # controller can move the COP faster than pd_max to the front edge: p − c0 ≤
    # min(pd_max t, h + tol). At t1 = (h + tol)/pd_max, e(t1) = (a/ω²)(E − 1) −
    # (pd_max/ω)(E − 1 − ω t1), E = e^{ω t1}; the robot is held on that foot only if
    # e(t1) ≤ h + tol − a/ω², i.e. a ≤ a* = ω² [h + tol + (pd_max/ω)(E − 1 − ω t1)] / E
    # = 1.032 m/s². The walk's first step widens the support only 1.6 s later, when an
    # excess would have grown e^{ω·1.54} ≈ 110-fold: about 0.015 m/s² more can be caught.
    omega = math.sqrt(9.81 / 1.05)
    edge = 0.12 + 1e-3
    t1 = edge / 2.0
    big_e = math.exp(omega * t1)
    a_star = omega**2 * (edge + (2.0 / omega) * (big_e - 1.0 - omega * t1)) / big_e
    assert a_star == pytest.approx(1.032, abs=1e-3)
    # D COP reaches it to the bisection's 0.01; no row of the committed tables beats it
    # by more (adaptive footsteps reach 1.04: their first step lands 1.6 s in, too).
    assert a_star - 0.01 <= live[("D", "const")] <= a_star
    tables = ("hard_sparse", "soft_sparse", "soft_condensed", "hard_sparse_stepping", "soft_sparse_stepping")
    for name in tables:
        cells = json.loads((REPO / "results" / f"table3_{name}.json").read_text())["cells"]
        for c in cells:
            if c["disturbance"] == "const" and c["max_accel"] is not None:
                assert c["max_accel"] <= a_star + 0.02, (name, c["formulation"], c["objective"], c["max_accel"])
    const = live[("D", "const")]
    assert poise.run(push=f"const:{const}")["survived"]
    assert not poise.run(push=f"const:{const + 0.01}")["survived"]


def test_bench_disturbance_with_stepping_adds_pinned_and_adaptive_rows():
    rep = poise.bench_disturbance(
        formulations=["D", "Eclip"], objectives=["cop"], qp="sparse", constraints="soft", stepping=True
    )
    cells = rep["cells"]
    by = {(c["formulation"], c["footsteps"], c["disturbance"]): c for c in cells}
    # E clip has no footstep-adapting form: fixed rows only.
    assert {f for (s, f, _) in by if s == "E clip"} == {"fixed"}
    assert {f for (s, f, _) in by if s == "D"} == {"fixed", "pinned", "adaptive"}
    for push in ("imp2.40", "imp2.60"):
        pinned, adaptive = by[("D", "pinned", push)], by[("D", "adaptive", push)]
        # Adapting the footsteps never loses to pinning them, and the ratio is
        # within the group (the only adaptive row is its column's best).
        assert adaptive["max_accel"] >= pinned["max_accel"]
        assert adaptive["ratio"] == 1.0
    assert rep["params"]["footsteps"] == ["fixed", "pinned", "adaptive"]
    with pytest.raises(ValueError, match="step_weight"):
        poise.bench_disturbance(formulations=["D"], stepping=True, step_weight=0.0)


def test_the_figure_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    import runpy
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "figures.py"
    module = runpy.run_path(str(example), run_name="figures")
    module["main"](str(tmp_path))
    for name in ("fig7_constant_push.png", "fig8_impulse.png", "fig9_cop_vs_cp.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_a_logged_run_reads_back_equal_in_mcap_and_poise(tmp_path):
    mcap_reader = pytest.importorskip("mcap.reader")
    import json

    path = tmp_path / "run.mcap"
    r = poise.run(scenario="walk-10s-2d", push="imp:2.4:0.05:1.0", log=str(path))
    x = r["axes"]["x"]
    with open(path, "rb") as f:
        states = [json.loads(m.data) for _, _, m in mcap_reader.make_reader(f).iter_messages(topics=["/state"])]
    assert len(states) == len(r["t"])
    assert [s["x"]["p"] for s in states] == list(x["p"])
    assert [s["y"]["x"] for s in states] == list(r["axes"]["y"]["x"])
    log = poise.read_log(str(path))
    assert np.array_equal(log["/state"]["x.x"], x["x"])
    assert np.array_equal(log["/disturbance"]["x.a_ext"], x["a_ext"])
    assert log["/command"]["x.predicted_cop"].shape == (len(r["t"]), 250)
    assert np.array_equal(log["/command"]["x.predicted_cop"][:, 0], x["next_cop"])
    assert list(log["/solver"]["x.status"]) == x["status"]
