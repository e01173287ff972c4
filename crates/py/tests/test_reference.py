"""Self-checks of the reference implementation (no wheel needed).

These pin down the oracle the other test modules trust: its expm-based ZOH
against hand-derived closed forms, its prediction matrices against simulation,
and input-output identities that follow from DESIGN.md §2.
"""

from __future__ import annotations

import numpy as np
import pytest

import reference as ref
from support import PARAM_SETS, assert_close_scaled, assert_norm_close

INV_EPS = 1.0 / np.finfo(float).eps


@pytest.mark.parametrize("rp", list(PARAM_SETS.values()), ids=list(PARAM_SETS.keys()))
@pytest.mark.parametrize("name", ["A", "C", "D'", "D", "E"])
def test_expm_zoh_matches_closed_form(name, rp):
    ad, bd = ref.discretize(name, rp)
    ad_cf, bd_cf = ref.discretize_closed_form(name, rp)
    # Entrywise to a few ulps (the closed forms avoid cancellation).
    assert_close_scaled(ad, ad_cf, rtol=1e-14, atol=1e-17)
    assert_close_scaled(bd, bd_cf, rtol=1e-14, atol=1e-17)


@pytest.mark.parametrize("name", [f for f in ref.FORMULATIONS if f != "B"])  # Euler is no semigroup
def test_zoh_is_a_semigroup(name):
    # Ad(2T) = Ad(T)^2 and Bd(2T) = Ad(T) Bd(T) + Bd(T) for the exact ZOH.
    p1, p2 = ref.RefParams(dt=0.01), ref.RefParams(dt=0.02)
    ad1, bd1 = ref.discretize(name, p1)
    ad2, bd2 = ref.discretize(name, p2)
    assert_close_scaled(ad2, ad1 @ ad1, rtol=1e-13, atol=1e-16)
    assert_close_scaled(bd2, ad1 @ bd1 + bd1, rtol=1e-13, atol=1e-16)


def test_lipm_relation_holds_in_c_and_d_prime():
    # xdd = w^2 (x - p) (DESIGN §2): D' started consistent with C stays so.
    rng = np.random.default_rng(3)
    w2 = 9.81 / 1.05
    x, xd, p = rng.standard_normal(3)
    xc = np.array([x, xd, p])
    xdp = np.array([x, xd, w2 * (x - p), p])
    adc, bdc = ref.discretize("C")
    add, bdd = ref.discretize("D'")
    for u in rng.standard_normal(300):
        xc = adc @ xc + bdc[:, 0] * u
        xdp = add @ xdp + bdd[:, 0] * u
    assert_norm_close(xdp[[0, 1, 3]], xc, 1e-11)
    assert xdp[2] == pytest.approx(w2 * (xc[0] - xc[2]), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("output", ["cop", "cp", "com_velocity"])
def test_c_and_d_prime_share_input_output_map(output):
    # D' is C in other coordinates with the same input pd: equal Bt.
    _, bt_c = ref.prediction_matrices("C", output, 200)
    _, bt_dp = ref.prediction_matrices("D'", output, 200)
    assert_norm_close(bt_dp, bt_c, 1e-12)


@pytest.mark.parametrize("output", ["cop", "cp", "com_velocity"])
def test_d_and_e_share_input_output_map(output):
    # D's p - (x - (zc/g) xdd) is constant (d/dt = 0), so D-COP and E-COP have
    # the same Bt; CP and COM velocity only see the common triple integrator.
    _, bt_d = ref.prediction_matrices("D", output, 200)
    _, bt_e = ref.prediction_matrices("E", output, 200)
    assert_norm_close(bt_d, bt_e, 1e-12)


@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_prediction_matches_simulation(name, output):
    rng = np.random.default_rng(4)
    n = 250
    x0, u = rng.standard_normal(ref.STATE_DIM[name]), rng.standard_normal(n)
    at, bt = ref.prediction_matrices(name, output, n)
    ad, bd = ref.discretize(name)
    z = ref.simulate_outputs(ad, bd, ref.output_matrix(name, output), x0, u)
    assert_norm_close(at @ x0 + bt @ u, z, 1e-13)


def test_analysis_reference_values():
    # Regression guard on the oracle's study numbers (order of magnitude).
    rows = {(r["formulation"], r["output"], r["horizon_s"]): r for r in ref.analyze((1.5, 2.5))}
    assert rows[("C", "cp", 2.5)]["cn"] == pytest.approx(1.19e11, rel=0.01)
    assert rows[("D", "cop", 2.5)]["cn"] == pytest.approx(1.70e6, rel=0.01)
    assert all(r["cn"] < 1e12 for r in rows.values())  # nothing near 1/eps here
    # COP tracking with C or D' never sees the divergent mode: it stays e^(w T).
    w = np.sqrt(9.81 / 1.05)
    for f in ("C", "D'"):
        assert rows[(f, "cop", 2.5)]["ev"] == pytest.approx(np.exp(w * 0.01), rel=1e-9)
    assert ref.analyze_row("C", "cp", ref.horizon_steps(5.5))["cn"] > INV_EPS
