"""The numerical study (DESIGN.md §4, paper Table II / Figs 4-5).

For each row (formulation, output) and horizon N T:
  cn  = 2-norm condition number of H = Bt^T Bt + (R/Q) I,
  ev  = spectral radius of Ad - Bd K, K = first row of H^-1 Bt^T At,
  bt_last_row = last row of Bt.

cn and ev are only compared to the reference where H is well conditioned
(cn < 1e10): there both computations are meaningful, and perturbing the
reference computation at rounding level moves cn by < 1e-7 relative and ev by
< 1e-8 (checked when these tests were written).  Past 1/eps the values are noise
by design ("reported as they come"); only the flag is checked there.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise
import reference as ref
from support import as_float_array, assert_norm_close, to_poise

INV_EPS = 1.0 / np.finfo(float).eps  # ~4.5e15
WELL_CONDITIONED = 1e10  # compare cn and ev only below this
CLEARLY_BELOW = 1e13  # reference cn below this: the wheel must not flag
SHORT = (1.5, 2.5)
DEFAULT_HORIZONS = (1.5, 2.5, 3.5, 4.5, 5.5)
KEYS = {"formulation", "output", "horizon_s", "n", "cn", "ev", "past_inv_eps", "bt_last_row"}


# One wheel call and one reference computation per horizon set, shared by the
# tests below (the reference for all five default horizons takes ~3 s).
@pytest.fixture(scope="module")
def short_run():
    return poise.analyze(horizons=SHORT), ref.analyze(horizons=SHORT)


@pytest.fixture(scope="module")
def default_run():
    return poise.analyze(), ref.analyze(horizons=DEFAULT_HORIZONS)


@pytest.fixture(params=["short", "default"])
def run(request, short_run, default_run):
    """(wheel rows, reference rows) for each horizon set."""
    return short_run if request.param == "short" else default_run


def _by_key(rows):
    return {(r["formulation"], r["output"], r["horizon_s"]): r for r in rows}


def _pairs(run):
    """(wheel row, reference row) matched on (formulation, output, horizon)."""
    wheel, refrows = run
    w = _by_key(wheel)
    return [(w[k], r) for k, r in _by_key(refrows).items()]


# --------------------------------------------------------------------------
# Shape of the result
# --------------------------------------------------------------------------


def test_rows_present_once_in_order(run):
    # For the "default" run this also checks analyze()'s default horizons.
    wheel, refrows = run
    assert isinstance(wheel, list)
    got = [(r["formulation"], r["output"], r["horizon_s"]) for r in wheel]
    want = [(r["formulation"], r["output"], r["horizon_s"]) for r in refrows]
    assert sorted(got) == sorted(want), "rows missing or extra"
    # Per horizon, the rows come in the DESIGN order A-CP, B-CP, C-CP, C-COP, ...
    horizons = sorted({h for _, _, h in want})
    for h in horizons:
        assert [(f, o) for f, o, hh in got if hh == h] == list(ref.ANALYSIS_ROWS)


def test_rows_are_row_major(run):
    # One dict per (row, horizon): all horizons of A-CP, then of B-CP, ...
    wheel, refrows = run
    got = [(r["formulation"], r["output"], r["horizon_s"]) for r in wheel]
    want = [(r["formulation"], r["output"], r["horizon_s"]) for r in refrows]
    assert got == want


def test_row_keys_and_types(run):
    for w, r in _pairs(run):
        assert set(w) == KEYS, f"keys {sorted(w)}"
        assert isinstance(w["formulation"], str) and isinstance(w["output"], str)
        assert isinstance(w["horizon_s"], float)
        assert isinstance(w["n"], int) and not isinstance(w["n"], bool)
        assert isinstance(w["cn"], float) and isinstance(w["ev"], float)
        assert isinstance(w["past_inv_eps"], (bool, np.bool_))
        as_float_array(w["bt_last_row"], (r["n"],))


def test_n_is_rounded_horizon_over_dt(run):
    for w, _ in _pairs(run):
        assert w["n"] == round(w["horizon_s"] / 0.01)


def test_bt_last_row_matches_reference(run):
    for w, r in _pairs(run):
        what = f"{w['formulation']}-{w['output']} {w['horizon_s']} s bt_last_row"
        assert_norm_close(w["bt_last_row"], r["bt_last_row"], 1e-12, what)


# --------------------------------------------------------------------------
# CN and EV
# --------------------------------------------------------------------------


def test_cn_matches_reference_where_well_conditioned(run):
    checked = 0
    for w, r in _pairs(run):
        if r["cn"] < WELL_CONDITIONED:
            assert w["cn"] == pytest.approx(r["cn"], rel=1e-6), (
                f"{w['formulation']}-{w['output']} {w['horizon_s']} s"
            )
            checked += 1
    assert checked >= 8


def test_ev_matches_reference_where_well_conditioned(run):
    for w, r in _pairs(run):
        if r["cn"] < WELL_CONDITIONED:
            assert w["ev"] == pytest.approx(r["ev"], abs=1e-6), (
                f"{w['formulation']}-{w['output']} {w['horizon_s']} s"
            )


def test_cn_is_at_least_one(run):
    # sigma_max / sigma_min >= 1 (inf allowed: a computed sigma_min of 0).
    for w, _ in _pairs(run):
        assert w["cn"] >= 1.0, f"{w['formulation']}-{w['output']} {w['horizon_s']} s"


def test_flag_is_cn_past_inv_eps_as_reported(run):
    # The flag is defined on the wheel's own cn.
    for w, _ in _pairs(run):
        assert bool(w["past_inv_eps"]) == (w["cn"] > INV_EPS)


def test_flag_matches_reference(run):
    for w, r in _pairs(run):
        what = f"{w['formulation']}-{w['output']} {w['horizon_s']} s (ref cn {r['cn']:.2e})"
        if r["cn"] > INV_EPS:
            assert w["past_inv_eps"], what
        elif r["cn"] < CLEARLY_BELOW:
            assert not w["past_inv_eps"], what


def test_default_horizons_reach_past_inv_eps(default_run):
    # The study exists to show breakdown: at 4.5-5.5 s the CP rows of A, B, C and
    # D' go past 1/eps (reference), and the wheel must report it, not hide it.
    wheel, refrows = default_run
    past_ref = {(r["formulation"], r["output"], r["horizon_s"]) for r in refrows if r["cn"] > INV_EPS}
    assert {("A", "cp", 5.5), ("B", "cp", 5.5), ("C", "cp", 5.5), ("D'", "cp", 5.5)} <= past_ref
    past_wheel = {(r["formulation"], r["output"], r["horizon_s"]) for r in wheel if r["past_inv_eps"]}
    assert past_ref <= past_wheel


def test_d_cop_far_better_conditioned_than_c_cp():
    # Paper's claim, reference alone: at 2.5 s, D-COP's H is orders of magnitude
    # better conditioned than C-CP's (1.7e6 vs 1.2e11 here).
    n = ref.horizon_steps(2.5)
    cn_c_cp = ref.analyze_row("C", "cp", n)["cn"]
    cn_d_cop = ref.analyze_row("D", "cop", n)["cn"]
    assert cn_d_cop * 1e4 < cn_c_cp


def test_d_cop_far_better_conditioned_than_c_cp_in_wheel(short_run):
    rows = _by_key(short_run[0])
    assert rows[("D", "cop", 2.5)]["cn"] * 1e4 < rows[("C", "cp", 2.5)]["cn"]


# --------------------------------------------------------------------------
# Parameters and bad input
# --------------------------------------------------------------------------


def test_analyze_uses_params():
    rp = ref.RefParams(zc=0.8, dt=0.005)
    wheel = poise.analyze(horizons=(0.5,), params=to_poise(rp))
    refrows = ref.analyze(horizons=(0.5,), p=rp)
    assert len(wheel) == len(ref.ANALYSIS_ROWS)
    for w, r in zip(wheel, refrows):
        what = f"{r['formulation']}-{r['output']}"
        assert (w["formulation"], w["output"]) == (r["formulation"], r["output"])
        assert w["n"] == 100
        assert_norm_close(w["bt_last_row"], r["bt_last_row"], 1e-12, what)
        assert r["cn"] < WELL_CONDITIONED
        assert w["cn"] == pytest.approx(r["cn"], rel=1e-6), what
        assert w["ev"] == pytest.approx(r["ev"], abs=1e-6), what


@pytest.mark.parametrize("horizons", [(0.0,), (-1.5,), (1.5, 0.001)], ids=repr)
def test_analyze_rejects_empty_horizon(horizons):
    # round(h / dt) = 0 (or negative) steps is a horizon of no steps: n = 0.
    with pytest.raises(ValueError):
        poise.analyze(horizons=horizons)
