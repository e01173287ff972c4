"""Models, discretisation, output matrices, Params and the enum/string API.

DESIGN.md §2, checked against the independent reference in reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import poise
import reference as ref
from support import PARAM_SETS, as_float_array, assert_close_scaled, to_poise

FORMULATION_ENUM = {
    "A": poise.Formulation.A,
    "B": poise.Formulation.B,
    "C": poise.Formulation.C,
    "D'": poise.Formulation.D_PRIME,
    "D": poise.Formulation.D,
    "E": poise.Formulation.E,
}
OUTPUT_ENUM = {
    "cop": poise.Output.COP,
    "cp": poise.Output.CP,
    "com_velocity": poise.Output.COM_VELOCITY,
}


def assert_bad_input(excinfo):
    """Bad input raises a ValueError that is also a poise.PoiseError."""
    assert isinstance(excinfo.value, poise.PoiseError), (
        f"{type(excinfo.value).__name__} is not a poise.PoiseError"
    )


# --------------------------------------------------------------------------
# Enums
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ref.FORMULATIONS)
def test_formulation_label_and_state_dim(name):
    f = FORMULATION_ENUM[name]
    assert f.label == name
    assert f.state_dim == ref.STATE_DIM[name]


def test_formulation_members_are_distinct():
    assert len(set(FORMULATION_ENUM.values())) == 6
    assert poise.Formulation.D != poise.Formulation.D_PRIME
    assert len(set(OUTPUT_ENUM.values())) == 3


# --------------------------------------------------------------------------
# Params
# --------------------------------------------------------------------------


def test_params_defaults():
    p = poise.Params()
    d = ref.DEFAULT
    assert (p.zc, p.g, p.dt, p.n, p.q, p.r) == (d.zc, d.g, d.dt, d.n, d.q, d.r)
    assert p.omega == pytest.approx(math.sqrt(9.81 / 1.05), rel=1e-15)


@pytest.mark.parametrize("rp", list(PARAM_SETS.values()), ids=list(PARAM_SETS.keys()))
def test_params_attributes_round_trip(rp):
    p = to_poise(rp)
    assert (p.zc, p.g, p.dt, p.n, p.q, p.r) == (rp.zc, rp.g, rp.dt, rp.n, rp.q, rp.r)
    assert p.omega == pytest.approx(math.sqrt(rp.g / rp.zc), rel=1e-15)


def test_params_are_keyword_only():
    with pytest.raises(TypeError):
        poise.Params(1.05)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"dt": -1.0},
        {"dt": 0.0},
        {"dt": float("nan")},
        {"dt": float("inf")},
        {"zc": 0.0},
        {"zc": -1.0},
        {"zc": float("nan")},
        {"g": 0.0},
        {"g": -9.81},
        {"n": 0},
    ],
    ids=repr,
)
def test_params_rejects_bad_model_values(kwargs):
    with pytest.raises(ValueError) as excinfo:
        poise.Params(**kwargs)
    assert_bad_input(excinfo)


@pytest.mark.parametrize(
    "kwargs",
    [{"q": 0.0}, {"q": -1.0}, {"r": -1e-6}, {"q": float("nan")}, {"r": float("nan")}],
    ids=repr,
)
def test_params_rejects_bad_weights(kwargs):
    # Q = 0 makes R/Q infinite; negative weights make the QP non-convex.
    with pytest.raises(ValueError) as excinfo:
        poise.Params(**kwargs)
    assert_bad_input(excinfo)


# --------------------------------------------------------------------------
# Continuous models (DESIGN §2 table)
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ref.FORMULATIONS)
def test_continuous_matches_reference(name, params_pair):
    pp, rp = params_pair
    a, b = poise.continuous(FORMULATION_ENUM[name], pp)
    nx = ref.STATE_DIM[name]
    as_float_array(a, (nx, nx))
    as_float_array(b, (nx, 1))
    a_ref, b_ref = ref.continuous(name, rp)
    assert_close_scaled(a, a_ref, what=f"{name} A")
    assert_close_scaled(b, b_ref, what=f"{name} B")


@pytest.mark.parametrize("name", ref.FORMULATIONS)
def test_params_none_means_defaults(name):
    for fn in (poise.continuous, poise.discretize):
        got_none = fn(name)
        got_explicit = fn(name, poise.Params())
        got_kw = fn(name, params=None)
        for x, y, z in zip(got_none, got_explicit, got_kw):
            np.testing.assert_array_equal(x, y)
            np.testing.assert_array_equal(x, z)
    a_ref, _ = ref.continuous(name)
    assert_close_scaled(poise.continuous(name)[0], a_ref, what=name)


def test_a_and_b_share_continuous_model(params_pair):
    pp, _ = params_pair
    a_a, b_a = poise.continuous("A", pp)
    a_b, b_b = poise.continuous("B", pp)
    np.testing.assert_array_equal(a_a, a_b)
    np.testing.assert_array_equal(b_a, b_b)


# --------------------------------------------------------------------------
# Discretisation (DESIGN §2: exact ZOH except B, forward Euler)
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ref.FORMULATIONS)
def test_discretize_matches_reference(name, params_pair):
    pp, rp = params_pair
    ad, bd = poise.discretize(FORMULATION_ENUM[name], pp)
    nx = ref.STATE_DIM[name]
    as_float_array(ad, (nx, nx))
    as_float_array(bd, (nx, 1))
    ad_ref, bd_ref = ref.discretize(name, rp)
    assert_close_scaled(ad, ad_ref, what=f"{name} Ad")
    assert_close_scaled(bd, bd_ref, what=f"{name} Bd")


@pytest.mark.parametrize("name", ["A", "C", "D'", "D", "E"])
def test_discretize_zoh_matches_closed_form(name, params_pair):
    # Second, expm-free oracle: hand-derived cosh/sinh and polynomial solutions.
    pp, rp = params_pair
    ad, bd = poise.discretize(name, pp)
    ad_cf, bd_cf = ref.discretize_closed_form(name, rp)
    assert_close_scaled(ad, ad_cf, what=f"{name} Ad (closed form)")
    assert_close_scaled(bd, bd_cf, what=f"{name} Bd (closed form)")


def test_discretize_b_is_forward_euler_and_differs_from_a(params_pair):
    pp, rp = params_pair
    a, b = poise.continuous("B", pp)
    ad_b, bd_b = poise.discretize("B", pp)
    # Forward Euler, from the wheel's own continuous model (to rounding).
    assert_close_scaled(ad_b, np.eye(2) + rp.dt * a, rtol=1e-15, atol=1e-16, what="B Ad")
    assert_close_scaled(bd_b, rp.dt * b, rtol=1e-15, atol=1e-16, what="B Bd")
    # ... which is not A's exact ZOH: they differ at order (w T)^2 / 2.
    ad_a, bd_a = poise.discretize("A", pp)
    w2t2 = rp.g / rp.zc * rp.dt**2
    assert abs(ad_a[0, 0] - ad_b[0, 0]) == pytest.approx(math.cosh(math.sqrt(w2t2)) - 1.0, rel=1e-6)
    assert np.linalg.norm(ad_a - ad_b) > 0.1 * w2t2
    assert np.linalg.norm(bd_a - bd_b) > 0.1 * w2t2


# --------------------------------------------------------------------------
# Output matrices (DESIGN §2: COP, CP, COM velocity)
# --------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_output_matrix_matches_reference(name, output, params_pair):
    pp, rp = params_pair
    c = poise.output_matrix(FORMULATION_ENUM[name], OUTPUT_ENUM[output], pp)
    as_float_array(c, (1, ref.STATE_DIM[name]))
    assert_close_scaled(c, ref.output_matrix(name, output, rp), what=f"{name}-{output}")


@pytest.mark.parametrize("name", ["A", "B"])
@pytest.mark.parametrize("output", ["cop", poise.Output.COP], ids=["str", "enum"])
def test_output_matrix_cop_on_a_b_raises(name, output):
    with pytest.raises(ValueError) as excinfo:
        poise.output_matrix(name, output)
    assert_bad_input(excinfo)
    with pytest.raises(ValueError) as excinfo:
        poise.output_matrix(FORMULATION_ENUM[name], output, poise.Params())
    assert_bad_input(excinfo)


# --------------------------------------------------------------------------
# Strings and enums are interchangeable everywhere
# --------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "output"), ref.VALID_PAIRS)
def test_string_and_enum_arguments_are_equivalent(name, output):
    fe, oe = FORMULATION_ENUM[name], OUTPUT_ENUM[output]
    n = 20
    nx = ref.STATE_DIM[name]
    x = np.linspace(-0.3, 0.4, nx)
    zref = np.linspace(0.0, 0.2, n)
    calls = [
        lambda f, o: poise.continuous(f),
        lambda f, o: poise.discretize(f),
        lambda f, o: (poise.output_matrix(f, o),),
        lambda f, o: poise.prediction_matrices(f, o, n),
        lambda f, o: poise.qp_matrices(f, o, n, x, zref),
    ]
    for call in calls:
        by_enum = call(fe, oe)
        for variant in ((name, output), (fe, output), (name, oe)):
            for u, v in zip(by_enum, call(*variant)):
                np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("bad", ["F", "", "DD", "cop"])
def test_unknown_formulation_string_raises(bad):
    with pytest.raises(ValueError):
        poise.continuous(bad)
    with pytest.raises(ValueError):
        poise.output_matrix(bad, "cp")


@pytest.mark.parametrize("bad", ["", "position", "C"])
def test_unknown_output_string_raises(bad):
    with pytest.raises(ValueError):
        poise.output_matrix("C", bad)
    with pytest.raises(ValueError):
        poise.prediction_matrices("C", bad, 10)
