"""Helpers shared by the test modules: parameter sets and comparisons."""

from __future__ import annotations

import dataclasses

import numpy as np

import reference as ref

# Parameter sets the model-level tests sweep over: the defaults, the brief's
# non-default set, and one that also changes g and the weights (catches a
# hard-coded 9.81, or R used in place of R/Q).
PARAM_SETS = {
    "default": ref.RefParams(),
    "zc0.8_dt0.005": ref.RefParams(zc=0.8, dt=0.005),
    "zc0.9_g9.80665_dt0.02_q2_r1e-4": ref.RefParams(zc=0.9, g=9.80665, dt=0.02, q=2.0, r=1e-4),
}


def to_poise(p: ref.RefParams):
    """The poise.Params with the same field values as a RefParams."""
    import poise

    return poise.Params(**dataclasses.asdict(p))


def as_float_array(a, shape) -> np.ndarray:
    """Check that the wheel returned a float64 ndarray of the given shape."""
    assert isinstance(a, np.ndarray), f"expected numpy.ndarray, got {type(a).__name__}"
    assert a.dtype == np.float64, f"expected float64, got {a.dtype}"
    assert a.shape == tuple(shape), f"expected shape {tuple(shape)}, got {a.shape}"
    return a


def assert_close_scaled(actual, expected, rtol=1e-12, atol=1e-14, what=""):
    """Entrywise |a - e| <= rtol |e| + atol * max|e|.

    The absolute part is scaled by the matrix's largest entry: a matrix
    exponential is accurate in norm, so a tiny entry (T^3/6 next to T) or an
    exact zero may carry an absolute error of order eps * ||M||.
    """
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = max(float(np.max(np.abs(expected), initial=0.0)), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=atol * scale, err_msg=what)


def rel_err(actual, expected) -> float:
    """Frobenius-norm relative error ||a - e|| / ||e||."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    denom = np.linalg.norm(expected)
    return float(np.linalg.norm(actual - expected) / (denom if denom > 0 else 1.0))


def assert_norm_close(actual, expected, rtol=1e-12, what=""):
    """||a - e|| <= rtol ||e||: the right test for C-CP-like matrices whose
    entries grow like exp(w t) along the horizon."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    assert np.all(np.isfinite(actual)), f"{what}: non-finite entries"
    err = rel_err(actual, expected)
    assert err <= rtol, f"{what}: relative error {err:.3e} > {rtol:.1e}"


def g1_standing(robot, hip=-0.3, knee=0.6, ankle=-0.3, height=0.75):
    """G1's q with bent knees and flat feet (hip pitch + knee + ankle pitch = 0) and
    the base at ``height``. Every G1 joint after the free flyer has one coordinate,
    at q index 7 + (joint index - 1)."""
    q = robot.neutral()
    q[2] = height
    names = robot.joint_names
    for side in ("left", "right"):
        for joint, angle in (("hip_pitch", hip), ("knee", knee), ("ankle_pitch", ankle)):
            q[7 + names.index(f"{side}_{joint}_joint") - 1] = angle
    return q
