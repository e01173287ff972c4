"""poise.Mpc, poise.plan and the QP export, checked against numpy reimplementations."""

import numpy as np
import pytest

import poise

N = 100


def preview(tl, k, n=N, key="pref"):
    return tl[key][k + 1 : k + 1 + n], tl["pmin"][k + 1 : k + 1 + n], tl["pmax"][k + 1 : k + 1 + n]


@pytest.fixture(scope="module")
def timeline():
    return poise.walk_timeline(seconds=10.0, padding=N + 10)


def test_step_at_rest_takes_the_fast_path(timeline):
    mpc = poise.Mpc("D", "cop", poise.Params(n=N))
    cmd = mpc.step(0.0, 0.0, 0.0, 0.0, *preview(timeline, 0))
    assert cmd["source"] == "fast_path" and cmd["status"] == "fast_path"
    assert cmd["predicted_cop"].shape == (N,) and cmd["predicted_com"].shape == (N,)
    assert np.all(cmd["predicted_cop"] >= timeline["pmin"][1 : N + 1] - 1e-9)


def test_bad_input_raises_value_error_and_the_next_tick_works(timeline):
    mpc = poise.Mpc(params=poise.Params(n=N))
    ref, lo, hi = preview(timeline, 0)
    with pytest.raises(ValueError, match="not finite"):
        mpc.step(float("nan"), 0.0, 0.0, 0.0, ref, lo, hi)
    with pytest.raises(ValueError, match="length"):
        mpc.step(0.0, 0.0, 0.0, 0.0, ref[:-1], lo, hi)
    with pytest.raises(ValueError, match="inverted"):
        mpc.step(0.0, 0.0, 0.0, 0.0, ref, hi + 1.0, hi)
    cmd = mpc.step(0.0, 0.0, 0.0, 0.0, ref, lo, hi)
    fresh = poise.Mpc(params=poise.Params(n=N)).step(0.0, 0.0, 0.0, 0.0, ref, lo, hi)
    np.testing.assert_array_equal(cmd["predicted_cop"], fresh["predicted_cop"])


def test_bad_config_raises_value_error():
    with pytest.raises(ValueError):
        poise.Mpc(pd_max=-1.0)
    with pytest.raises(ValueError):
        poise.Mpc(backend="osqp")
    with pytest.raises(ValueError):
        poise.Mpc(constraints="maybe")


def condense(st):
    """Condense the stage-wise QP in numpy (DESIGN §3), independently of Rust."""
    a, b = st["a"], st["b"]
    nx, nu = b.shape
    n = st["r_lin"].shape[1]
    phi = [np.eye(nx)]
    gam = [np.zeros((nx, nu * n))]
    for k in range(n):
        phi.append(a @ phi[-1])
        g = a @ gam[-1]
        g[:, k * nu : (k + 1) * nu] += b
        gam.append(g)
    h = np.zeros((nu * n, nu * n))
    f = st["r_lin"].T.reshape(-1).copy()
    x0 = st["x0"]
    for k in range(1, n + 1):
        q = st["q_terminal"] if k == n else st["q"]
        h += gam[k].T @ q @ gam[k]
        f += gam[k].T @ (q @ phi[k] @ x0 + st["q_lin"][:, k])
    for k in range(n):
        sg = st["s"] @ gam[k]
        h[k * nu : (k + 1) * nu, :] += sg
        h[:, k * nu : (k + 1) * nu] += sg.T
        h[k * nu : (k + 1) * nu, k * nu : (k + 1) * nu] += st["r"]
        f[k * nu : (k + 1) * nu] += st["s"] @ phi[k] @ x0
    return h, f, phi, gam


@pytest.mark.parametrize("formulation,objective", [("D", "cop"), ("C", "cp"), ("A", "cp"), ("E", "cop")])
def test_condensed_export_matches_numpy_condensing(timeline, formulation, objective):
    mpc = poise.Mpc(formulation, objective, poise.Params(n=60))
    key = "cp_ref" if objective == "cp" else "pref"
    mpc.step(0.05, 0.3, 0.4, 0.02, *preview(timeline, 300, 60, key))
    st, cq = mpc.stage_qp(), mpc.condensed_qp()
    h, f, _, _ = condense(st)
    np.testing.assert_allclose(cq["H"], h, rtol=1e-10, atol=1e-12 * np.abs(h).max())
    np.testing.assert_allclose(cq["f"], f, rtol=1e-10, atol=1e-12 * np.abs(f).max())


def test_constrained_solution_is_optimal_for_the_exported_qp(timeline):
    """After a push the constraints are active; the returned plan must satisfy the
    KKT conditions of the exported condensed QP (multipliers of the active set by
    least squares in numpy), so it is the optimum, not just feasible."""
    params = poise.Params(n=N)
    w2 = params.omega**2
    mpc = poise.Mpc("D", "cop", params)
    x, xd, p = 0.1, 0.35, 0.05
    cmd = mpc.step(x, xd, w2 * (x - p) + 1.5, p, *preview(timeline, 120))
    assert cmd["source"] == "solver", cmd["source"]
    cq = mpc.condensed_qp()
    h, f, g, bnd = cq["H"], cq["f"], cq["G"], cq["b"]
    u = cmd["inputs"]
    slack = bnd - g @ u
    assert slack.min() > -1e-6, slack.min()
    active = slack < 1e-6
    assert active.any()
    # Stationarity: H u + f + G_A^T lam = 0 with lam >= 0 on the active set.
    ga = g[active]
    lam, *_ = np.linalg.lstsq(ga.T, -(h @ u + f), rcond=None)
    resid = h @ u + f + ga.T @ lam
    assert np.linalg.norm(resid) <= 1e-5 * (np.linalg.norm(h @ u) + np.linalg.norm(f)), np.linalg.norm(resid)
    assert lam.min() > -1e-6 * max(1.0, np.abs(lam).max()), lam.min()


@pytest.mark.parametrize("pd_max,status", [(2.0, "fast_path"), (0.8, "solved")])
def test_plan_holds_zmp_constraints_and_tracks(timeline, pd_max, status):
    # pd_max = 2: the nominal plan meets every constraint (exact fast path);
    # pd_max = 0.8 binds in every double support, where the ramp needs 1 m/s.
    res = poise.plan(duration=10.0, pd_max=pd_max)
    assert res["status"] == status and res["n"] == 1000
    assert res["max_zmp_violation"] <= 1e-6
    assert np.all(res["cop"][1:] >= res["pmin"][1:] - 1e-6) and np.all(res["cop"][1:] <= res["pmax"][1:] + 1e-6)
    assert res["rms_cop_error"] < 0.02
    assert np.max(np.abs(res["cop_rate"])) <= pd_max + 1e-6
    # The COM ends standing over the last foot.
    assert abs(res["com"][-1] - 1.6) < 0.01 and abs(res["com_velocity"][-1]) < 0.01


def test_plan_sparse_equals_clarabel():
    ours = poise.plan(duration=3.0, backend="riccati", pd_max=0.8)
    ref = poise.plan(duration=3.0, backend="clarabel-sparse", pd_max=0.8)
    assert ref["status"] == "solved"
    np.testing.assert_allclose(ours["cop"], ref["cop"], atol=1e-6 * np.abs(ref["cop"]).max())
    np.testing.assert_allclose(ours["com"], ref["com"], atol=1e-6 * np.abs(ref["com"]).max())
