"""poise.Robot: the rigid-body dynamics of poise-wbc through the wheel.

Properties, input validation, self-consistency (M from RNEA columns, ABA inverts
RNEA, integrate, Jacobians by finite differences) and, when the PyPI package `pin`
is importable, a live comparison with Pinocchio for every vendored robot at random
configurations, to 1e-9.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import poise

ROBOTS = pathlib.Path(__file__).resolve().parents[2] / "rbd" / "robots"
URDF = {
    "g1": "g1_29dof_rev_1_0.urdf",
    "simple_humanoid": "simple_humanoid.urdf",
    "solo12": "solo12.urdf",
}
FEET = {
    "g1": ["left_ankle_roll_link", "right_ankle_roll_link", "imu_in_torso", "left_rubber_hand"],
    "simple_humanoid": ["l_ankle", "r_ankle", "BODY", "torso"],
    "solo12": ["FL_FOOT", "HR_FOOT", "base_link"],
}
REFS = ["local", "world", "local_world_aligned"]
TOL = 1e-9


@pytest.fixture(scope="module", params=list(URDF), ids=list(URDF))
def robot(request):
    return request.param, poise.Robot.builtin(request.param)


def sample(r, rng, seed):
    q = r.random_configuration(seed)
    return q, rng.normal(size=r.nv), rng.normal(size=r.nv), rng.normal(size=r.nv)


# --- properties ---------------------------------------------------------------


def test_g1_properties():
    r = poise.Robot.builtin("g1")
    assert (r.nq, r.nv) == (36, 35)
    assert r.floating_base
    assert r.joint_names[0] == "root_joint"
    assert len(r.joint_names) == 30
    assert r.frame_names[0] == "universe"
    assert "left_ankle_roll_link" in r.frame_names
    assert r.frame_names[r.frame_id("left_ankle_roll_link")] == "left_ankle_roll_link"
    for lim, n in [
        (r.lower_position_limit, r.nq),
        (r.upper_position_limit, r.nq),
        (r.velocity_limit, r.nv),
        (r.effort_limit, r.nv),
    ]:
        assert lim.shape == (n,) and lim.dtype == np.float64
    assert np.all(r.lower_position_limit[7:] < r.upper_position_limit[7:])
    assert r.total_mass > 20.0
    q = r.neutral()
    assert q.shape == (36,) and q[6] == 1.0 and np.count_nonzero(q) == 1
    assert "nq=36" in repr(r)


def test_fixed_base_and_from_urdf():
    fixed = poise.Robot.builtin("solo12", floating_base=False)
    assert (fixed.nq, fixed.nv) == (12, 12) and not fixed.floating_base
    path = ROBOTS / URDF["solo12"]
    if path.exists():
        r = poise.Robot.from_urdf(path)
        assert (r.nq, r.nv) == (19, 18)
        r2 = poise.Robot.from_urdf_string(path.read_text(), floating_base=False)
        assert r2.nv == 12


def test_shapes(robot):
    _, r = robot
    q, v, a, _ = sample(r, np.random.default_rng(0), 1)
    frame = r.frame_names[-1]
    assert r.mass_matrix(q).shape == (r.nv, r.nv)
    assert r.rnea(q, v, a).shape == (r.nv,)
    assert r.nonlinear_effects(q, v).shape == (r.nv,)
    assert r.gravity(q).shape == (r.nv,)
    assert r.aba(q, v, a).shape == (r.nv,)
    assert r.integrate(q, v, 0.01).shape == (r.nq,)
    assert r.frame_placement(q, frame).shape == (4, 4)
    for ref in REFS:
        assert r.frame_jacobian(q, frame, ref).shape == (6, r.nv)
        assert r.frame_acceleration_drift(q, v, frame, ref).shape == (6,)
    assert r.com(q).shape == (3,)
    assert r.com_jacobian(q).shape == (3, r.nv)
    assert r.centroidal_map(q).shape == (6, r.nv)


# --- bad input ----------------------------------------------------------------


def test_bad_input_raises_value_error_and_robot_stays_usable():
    r = poise.Robot.builtin("g1")
    q, v = r.neutral(), np.zeros(r.nv)
    want = r.rnea(q, v, v)
    with pytest.raises(ValueError, match=r"q has shape \(35,\), expected \(36,\)"):
        r.rnea(q[:-1], v, v)
    with pytest.raises(ValueError, match=r"v has shape \(36,\), expected \(35,\)"):
        r.nonlinear_effects(q, np.zeros(36))
    with pytest.raises(ValueError, match=r"tau has shape"):
        r.aba(q, v, np.zeros(3))
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(poise.ModelError, match=r"q contains a non-finite value"):
        r.mass_matrix(bad)
    vbad = v.copy()
    vbad[0] = np.inf
    with pytest.raises(ValueError, match=r"v contains a non-finite"):
        r.integrate(q, vbad, 0.1)
    with pytest.raises(ValueError, match=r"dt"):
        r.integrate(q, v, float("nan"))
    with pytest.raises(ValueError, match=r"unknown frame `no_such_link`"):
        r.frame_jacobian(q, "no_such_link")
    with pytest.raises(ValueError, match=r"frame index 100000"):
        r.frame_placement(q, 100000)
    with pytest.raises(ValueError, match=r"unknown reference frame"):
        r.frame_jacobian(q, "left_ankle_roll_link", "body")
    with pytest.raises(ValueError, match=r"unknown builtin robot"):
        poise.Robot.builtin("atlas")
    np.testing.assert_array_equal(r.rnea(q, v, v), want)


def test_urdf_errors():
    with pytest.raises(poise.UrdfError, match="cannot read URDF"):
        poise.Robot.from_urdf("/nonexistent/robot.urdf")
    with pytest.raises(ValueError):
        poise.Robot.from_urdf_string("<robot name='x'><link name='a'/><link name='b'/></robot>")
    assert issubclass(poise.UrdfError, poise.PoiseError)


# --- self-consistency ---------------------------------------------------------


def test_mass_matrix_from_rnea_columns(robot):
    _, r = robot
    rng = np.random.default_rng(1)
    for seed in range(3):
        q, v, _, _ = sample(r, rng, seed)
        M = r.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        g = r.rnea(q, np.zeros(r.nv), np.zeros(r.nv))
        np.testing.assert_allclose(g, r.gravity(q), atol=1e-10)
        cols = np.column_stack([r.rnea(q, np.zeros(r.nv), e) - g for e in np.eye(r.nv)])
        np.testing.assert_allclose(cols, M, atol=1e-9)
        h = r.nonlinear_effects(q, v)
        np.testing.assert_allclose(r.rnea(q, v, np.zeros(r.nv)), h, atol=1e-10)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_aba_inverts_rnea(robot):
    _, r = robot
    rng = np.random.default_rng(2)
    for seed in range(3):
        q, v, a, tau = sample(r, rng, seed)
        np.testing.assert_allclose(r.aba(q, v, r.rnea(q, v, a)), a, atol=1e-8)
        np.testing.assert_allclose(r.rnea(q, v, r.aba(q, v, tau)), tau, atol=1e-8)
        ddq = np.linalg.solve(r.mass_matrix(q), tau - r.nonlinear_effects(q, v))
        np.testing.assert_allclose(r.aba(q, v, tau), ddq, atol=1e-8)


def test_jacobians_by_finite_differences(robot):
    name, r = robot
    rng = np.random.default_rng(3)
    q, v, _, _ = sample(r, rng, 7)
    eps = 1e-6
    qp, qm = r.integrate(q, v, eps), r.integrate(q, v, -eps)
    dcom = (r.com(qp) - r.com(qm)) / (2 * eps)
    np.testing.assert_allclose(r.com_jacobian(q) @ v, dcom, atol=1e-6)
    for frame in FEET[name]:
        dp = (r.frame_placement(qp, frame)[:3, 3] - r.frame_placement(qm, frame)[:3, 3]) / (2 * eps)
        J = r.frame_jacobian(q, frame, "local_world_aligned")
        np.testing.assert_allclose(J[:3] @ v, dp, atol=1e-6)
        # The drift: d/dt (J(q) v) at constant v, for zero joint acceleration.
        dJv = (r.frame_jacobian(qp, frame, "local_world_aligned") @ v
               - r.frame_jacobian(qm, frame, "local_world_aligned") @ v) / (2 * eps)
        np.testing.assert_allclose(r.frame_acceleration_drift(q, v, frame), dJv, atol=1e-5)
    # The linear rows of the centroidal map are the total mass times the COM Jacobian.
    np.testing.assert_allclose(r.centroidal_map(q)[:3], r.total_mass * r.com_jacobian(q), atol=1e-10)


def test_integrate_keeps_unit_quaternion():
    r = poise.Robot.builtin("g1")
    q = r.random_configuration(5)
    v = np.random.default_rng(4).normal(size=r.nv)
    q1 = r.integrate(q, v, 0.3)
    assert abs(np.linalg.norm(q1[3:7]) - 1.0) < 1e-12
    np.testing.assert_allclose(r.integrate(q, v, 0.0), q, atol=1e-15)


# --- live comparison with Pinocchio -------------------------------------------


@pytest.mark.parametrize("floating", [True, False], ids=["floating", "fixed"])
@pytest.mark.parametrize("name", list(URDF))
def test_matches_pinocchio(name, floating):
    # A test requirement (requirements-test.txt): missing, this fails, never skips.
    import pinocchio as pin
    path = ROBOTS / URDF[name]
    if not path.exists():
        pytest.skip(f"{path} not found (tests run outside the repository)")
    if floating:
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    else:
        model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    r = poise.Robot.builtin(name, floating_base=floating)
    assert (r.nq, r.nv) == (model.nq, model.nv)
    assert r.joint_names == list(model.names)[1:]
    # Frames by id and by name, Pinocchio's (universe, root_joint, then body and
    # joint frames in its URDF walk).
    assert r.frame_names == [f.name for f in model.frames]
    for f in model.frames:
        assert r.frame_id(f.name) == model.getFrameId(f.name), f.name
    np.testing.assert_allclose(r.neutral(), pin.neutral(model), atol=TOL)
    np.testing.assert_allclose(r.effort_limit, model.effortLimit, atol=TOL)
    np.testing.assert_allclose(r.velocity_limit, model.velocityLimit, atol=TOL)
    np.testing.assert_allclose(r.total_mass, pin.computeTotalMass(model), atol=TOL)

    def close(got, want, what):
        err = np.max(np.abs(np.asarray(got) - np.asarray(want)))
        assert err <= TOL, f"{name} {what}: max error {err:.3e}"

    rng = np.random.default_rng(20240605)
    for seed in range(5):
        q, v, a, tau = sample(r, rng, 100 + seed)
        close(r.rnea(q, v, a), pin.rnea(model, data, q, v, a), "rnea")
        close(r.nonlinear_effects(q, v), pin.nonLinearEffects(model, data, q, v), "nle")
        close(r.gravity(q), pin.computeGeneralizedGravity(model, data, q), "gravity")
        M = pin.crba(model, data, q)
        close(r.mass_matrix(q), np.triu(M) + np.triu(M, 1).T, "crba")
        close(r.aba(q, v, tau), pin.aba(model, data, q, v, tau), "aba")
        close(r.integrate(q, v, 0.1), pin.integrate(model, q, 0.1 * v), "integrate")
        close(r.com(q), pin.centerOfMass(model, data, q), "com")
        close(r.com_jacobian(q), pin.jacobianCenterOfMass(model, data, q), "com_jacobian")
        close(r.centroidal_map(q), pin.computeCentroidalMap(model, data, q), "centroidal_map")
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        for frame in FEET[name]:
            fid = model.getFrameId(frame)
            close(r.frame_placement(q, frame), data.oMf[fid].homogeneous, f"{frame} placement")
            for ref in REFS:
                rf = getattr(pin.ReferenceFrame, ref.upper())
                close(r.frame_jacobian(q, frame, ref), pin.getFrameJacobian(model, data, fid, rf), f"{frame} J {ref}")
                dJ = pin.getFrameJacobianTimeVariation(model, data, fid, rf)
                close(r.frame_acceleration_drift(q, v, frame, ref), dJ @ v, f"{frame} drift {ref}")
        # Every frame's placement, by id.
        for fid, f in enumerate(model.frames):
            close(r.frame_placement(q, fid), data.oMf[fid].homogeneous, f.name)
