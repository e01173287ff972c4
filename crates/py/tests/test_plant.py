"""poise.MultibodyPlant: the multibody plant of poise-sim through the wheel.

Closed forms and invariants: the settled feet carry the weight, each foot's COP is
the normal-force-weighted mean of its points, a push in flight changes the momentum
by its impulse (against an unpushed twin, as gravity acts on both), bad input
raises and leaves the plant unchanged.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import poise

G = 9.81


@pytest.mark.parametrize("robot", ["g1", "solo12"])
def test_dropped_robot_settles_on_its_feet(robot):
    plant = poise.MultibodyPlant(robot)
    plant.step_posture(4000)  # 2 s
    c = plant.contacts()
    s = plant.state()
    assert not s["non_foot_contact"]
    assert abs(c["normal_force"].sum() - plant.mass * G) < 0.02 * plant.mass * G
    assert c["force"].shape == (len(c["depth"]), 3)
    assert np.all(np.array(c["foot"]) >= 0)
    # Each loaded foot's COP is the normal-force-weighted mean of its points.
    for f, cop in enumerate(s["foot_cops"]):
        idx = np.array(c["foot"]) == f
        w = c["normal_force"][idx]
        expected = (c["position"][idx] * w[:, None]).sum(axis=0) / w.sum()
        assert np.allclose(cop, expected, atol=1e-12)
    assert s["t"] == pytest.approx(2.0)


def test_bad_torques_raise_and_change_nothing():
    plant = poise.MultibodyPlant("g1")
    twin = poise.MultibodyPlant("g1")
    tau = plant.posture_torque()
    bad = tau.copy()
    bad[4] = np.nan
    with pytest.raises(poise.ModelError):
        plant.step(bad)
    with pytest.raises(ValueError):
        plant.step(tau[:-1])
    plant.step(tau)
    twin.step(tau)
    assert np.array_equal(plant.state()["q"], twin.state()["q"])
    with pytest.raises(poise.ConfigError):
        plant.add_push("no_such_link", (1.0, 0.0, 0.0))
    with pytest.raises(poise.ConfigError):
        poise.MultibodyPlant("g1", dt=0.0)
    with pytest.raises(ValueError):
        poise.MultibodyPlant("atlas")


def test_push_changes_the_momentum_by_its_impulse():
    # Same drop, one plant pushed horizontally on the pelvis during 20 ms while
    # both are still in the air (0 to 20 ms: the 2 cm fall takes 64 ms).
    a, b = poise.MultibodyPlant("g1"), poise.MultibodyPlant("g1")
    f = 50.0
    b.add_push("pelvis", (f, 0.0, 0.0), start=0.00025, duration=0.02)
    a.step_posture(100)
    b.step_posture(100)
    assert np.all(~np.array(a.contacts()["in_contact"]))
    dp = (b.state()["com_velocity"] - a.state()["com_velocity"]) * a.mass
    assert dp[0] == pytest.approx(f * 0.02, rel=1e-3)
    assert abs(dp[1]) < 1e-6 and abs(dp[2]) < 1e-6


TAN5, TAN10 = math.tan(math.radians(5.0)), math.tan(math.radians(10.0))


@pytest.mark.parametrize(
    "terrain, height",
    [
        ("flat", lambda x, y: 0.0),
        ("pitch5", lambda x, y: TAN5 * x),
        ("roll10", lambda x, y: TAN10 * y),
        # The upper envelope of two planes: a 5 cm platform everywhere above z = 0.
        ([(0.0, 0.0, 0.0, 0.0, 0.0), (0.05, 0.0, 0.0, 5.0, 0.0)], lambda x, y: 0.05),
        # One plane pitched 0.1 rad and rolled -0.05 rad about (0.3, 0.2), 2 cm down.
        (
            [(-0.02, 0.1, -0.05, 0.3, 0.2)],
            lambda x, y: -0.02 + math.tan(0.1) * (x - 0.3) + math.tan(-0.05) * (y - 0.2),
        ),
    ],
)
def test_terrain_planes_and_presets(terrain, height):
    plant = poise.MultibodyPlant("solo12", terrain=terrain)
    plant.step_posture(4000)  # 2 s: dropped, landed and settled
    c = plant.contacts()
    on = [i for i, f in enumerate(c.in_contact) if f]
    assert len(on) == 4, c  # the four feet
    for i in on:
        x, y, z = c.position[i]
        below = height(x, y) - z
        # Each foot rests on its plane: a few millimetres into it, and the reported
        # depth (along the normal) is that vertical gap times the normal's z.
        assert 0.0 < below < 5e-3, (i, below)
        assert c.depth[i] <= below + 1e-12 and c.depth[i] > 0.5 * below
    # Standing still, the contact forces carry the weight: vertical, m g, friction
    # balancing the slope's pull.
    total = np.asarray(c.force)[on].sum(axis=0)
    weight = plant.mass * 9.81
    assert total[2] == pytest.approx(weight, rel=0.02), total
    assert abs(total[0]) < 0.02 * weight and abs(total[1]) < 0.02 * weight, total
    assert np.linalg.norm(plant.state().v) < 1e-2


def test_an_unknown_terrain_is_refused():
    with pytest.raises(ValueError, match="unknown terrain"):
        poise.MultibodyPlant("g1", terrain="moon")


def test_the_robot_log_is_what_foxglove_reads(tmp_path):
    from mcap.reader import make_reader

    plant = poise.MultibodyPlant("g1")
    path = tmp_path / "g1.mcap"
    assert plant.stop_log() is None
    plant.start_log(path, every=10)
    plant.step_posture(200)
    plant.step(plant.posture_torque())
    summary = plant.stop_log()
    assert summary["records"] == 21 and summary["dropped"] == 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        counts = {}
        description = None
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/robot_description":
                description = json.loads(message.data)["data"]
    assert counts == {
        "/robot_description": 1,
        "/tf": 21,
        "/joint_states": 21,
        "/contacts": 21,
        "/contact_forces": 21,
    }
    assert description.startswith("<") and "g1" in description and "package://" not in description
    with pytest.raises(ValueError):
        plant.start_log(path, every=0)
