"""Prediction matrices and the condensed QP (DESIGN.md §3).

At (n, nx): row i (0-based) = C Ad^(i+1);  Bt (n, n): Bt[i, j] = C Ad^(i-j) Bd, j <= i.
H = Bt^T Bt + (R/Q) I,  f = Bt^T (At x - Zref).

Comparisons are norm-relative (||a - b|| <= 1e-12 ||b||): C-CP and the other
CP rows grow like exp(w t) along the horizon, so entrywise tolerances would be
dominated by the largest entries anyway.
"""

from __future__ import annotations

import numpy as np
import pytest

import poise
import reference as ref
from support import as_float_array, assert_norm_close

RTOL = 1e-12
HORIZONS = (50, 250)


def _wheel_prediction(name, output, n, pp=None):
    at, bt = poise.prediction_matrices(name, output, n, pp)
    as_float_array(at, (n, ref.STATE_DIM[name]))
    as_float_array(bt, (n, n))
    return at, bt


# --------------------------------------------------------------------------
# At, Bt
# --------------------------------------------------------------------------


@pytest.mark.parametrize("n", HORIZONS)
@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_prediction_matrices_match_reference(name, output, n):
    at, bt = _wheel_prediction(name, output, n)
    at_ref, bt_ref = ref.prediction_matrices(name, output, n)
    assert_norm_close(at, at_ref, RTOL, f"{name}-{output} n={n} At")
    assert_norm_close(bt, bt_ref, RTOL, f"{name}-{output} n={n} Bt")
    # Structure: lower triangular exactly, Toeplitz along the diagonals.
    assert not np.any(np.triu(bt, 1)), "Bt has non-zero entries above the diagonal"
    assert_norm_close(bt[1:, 1:], bt[:-1, :-1], RTOL, "Bt is not Toeplitz")


@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_prediction_matrices_non_default_params(name, output, params_pair):
    pp, rp = params_pair
    n = 120
    at, bt = _wheel_prediction(name, output, n, pp)
    at_ref, bt_ref = ref.prediction_matrices(name, output, n, rp)
    assert_norm_close(at, at_ref, RTOL, f"{name}-{output} At")
    assert_norm_close(bt, bt_ref, RTOL, f"{name}-{output} Bt")


@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_prediction_matrices_consistent_with_wheel_model(name, output):
    # Built by the definition from the wheel's own (Ad, Bd, C): isolates the
    # stacking from the discretisation when the test above fails.
    n = 250
    ad, bd = poise.discretize(name)
    c = poise.output_matrix(name, output)
    at_def, bt_def = ref.prediction_from(ad, bd, c, n)
    at, bt = _wheel_prediction(name, output, n)
    assert_norm_close(at, at_def, RTOL, f"{name}-{output} At")
    assert_norm_close(bt, bt_def, RTOL, f"{name}-{output} Bt")


@pytest.mark.parametrize("n", HORIZONS)
@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_prediction_matches_simulation(name, output, n, rng):
    # Z = At x0 + Bt U must be the outputs C x_1..C x_N of the discrete system
    # stepped from x0 under U (reference Ad, Bd, C).
    nx = ref.STATE_DIM[name]
    x0 = rng.standard_normal(nx)
    u = rng.standard_normal(n)
    at, bt = _wheel_prediction(name, output, n)
    ad, bd = ref.discretize(name)
    z_sim = ref.simulate_outputs(ad, bd, ref.output_matrix(name, output), x0, u)
    assert_norm_close(at @ x0 + bt @ u, z_sim, RTOL, f"{name}-{output} n={n} simulation")
    # The free response alone (U = 0) too: At is not drowned out by Bt U.
    z_free = ref.simulate_outputs(ad, bd, ref.output_matrix(name, output), x0, np.zeros(n))
    assert_norm_close(at @ x0, z_free, RTOL, f"{name}-{output} n={n} free response")


@pytest.mark.parametrize("name", ["A", "B"])
def test_prediction_cop_on_a_b_raises(name):
    with pytest.raises(ValueError):
        poise.prediction_matrices(name, "cop", 10)
    with pytest.raises(ValueError):
        poise.qp_matrices(name, "cop", 10, np.zeros(2), np.zeros(10))


def test_prediction_zero_horizon_raises():
    with pytest.raises(ValueError):
        poise.prediction_matrices("D", "cop", 0)
    with pytest.raises(ValueError):
        poise.qp_matrices("D", "cop", 0, np.zeros(4), np.zeros(0))


def test_prediction_single_step():
    # n = 1: At = C Ad, Bt = C Bd.
    at, bt = _wheel_prediction("D", "cop", 1)
    ad, bd = ref.discretize("D")
    c = ref.output_matrix("D", "cop")
    assert_norm_close(at, c @ ad, RTOL, "At")
    assert_norm_close(bt, c @ bd, RTOL, "Bt")


# --------------------------------------------------------------------------
# QP: H, f
# --------------------------------------------------------------------------


def _random_qp_data(name, n, rng):
    x = rng.standard_normal(ref.STATE_DIM[name])
    zref = rng.standard_normal(n)
    return x, zref


@pytest.mark.parametrize("n", HORIZONS)
@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_qp_matrices_match_reference(name, output, n, rng):
    x, zref = _random_qp_data(name, n, rng)
    h, f = poise.qp_matrices(name, output, n, x, zref)
    as_float_array(h, (n, n))
    as_float_array(f, (n,))
    h_ref, f_ref = ref.qp_matrices(name, output, n, x, zref)
    assert_norm_close(h, h_ref, RTOL, f"{name}-{output} H")
    assert_norm_close(f, f_ref, RTOL, f"{name}-{output} f")
    np.testing.assert_array_equal(h, h.T, err_msg="H is not symmetric")


@pytest.mark.parametrize(("name", "output"), [("C", "cp"), ("D", "cop"), ("E", "cop"), ("A", "cp")])
def test_qp_matrices_non_default_params(name, output, params_pair, rng):
    # The third parameter set has q = 2, r = 1e-4: H must use R/Q, not R.
    pp, rp = params_pair
    n = 80
    x, zref = _random_qp_data(name, n, rng)
    h, f = poise.qp_matrices(name, output, n, x, zref, pp)
    h_ref, f_ref = ref.qp_matrices(name, output, n, x, zref, rp)
    assert_norm_close(h, h_ref, RTOL, f"{name}-{output} H")
    assert_norm_close(f, f_ref, RTOL, f"{name}-{output} f")
    # Regularisation checked on its own (it is tiny next to Bt^T Bt in norm).
    _, bt = poise.prediction_matrices(name, output, n, pp)
    reg = h - bt.T @ bt
    assert_norm_close(np.diag(reg), np.full(n, rp.r / rp.q), 1e-6, "R/Q on the diagonal")


def test_qp_optimum_tracks_reference():
    # Sign convention of f: U* = -H^-1 f minimises |Z - Zref|^2, so in a
    # well-conditioned case (D-COP) the predicted COP follows Zref (about 5 %
    # residual here, from the initial offset), while the opposite sign diverges.
    n = 150
    x = np.array([0.02, 0.05, 0.1, 0.0])
    zref = 0.1 * np.sin(np.linspace(0, 3, n))
    h, f = poise.qp_matrices("D", "cop", n, x, zref)
    at, bt = ref.prediction_matrices("D", "cop", n)
    u = -np.linalg.solve(h, f)
    err = np.linalg.norm(at @ x + bt @ u - zref)
    err_flipped = np.linalg.norm(at @ x - bt @ u - zref)
    assert err < 0.1 * np.linalg.norm(zref)
    assert err_flipped > 10 * err


@pytest.mark.parametrize(("name", "output"), [("A", "cp"), ("C", "cop"), ("D", "cop"), ("E", "cp")])
def test_qp_matrices_wrong_lengths_raise(name, output):
    n = 30
    nx = ref.STATE_DIM[name]
    good_x, good_z = np.zeros(nx), np.zeros(n)
    for bad_x in (np.zeros(nx - 1), np.zeros(nx + 1)):
        with pytest.raises(ValueError):
            poise.qp_matrices(name, output, n, bad_x, good_z)
    for bad_z in (np.zeros(n - 1), np.zeros(n + 1)):
        with pytest.raises(ValueError):
            poise.qp_matrices(name, output, n, good_x, bad_z)
    poise.qp_matrices(name, output, n, good_x, good_z)  # and the right lengths pass
