"""Every stateful object works from any Python thread, shared or not (issue: threads).

``Mpc``, ``WholeBodyController``, ``MultibodyPlant`` and ``WalkingController`` hold
their state behind a lock taken per call (waited for with the GIL released), so a
call from another thread neither panics nor raises pyo3's "Already borrowed", and
calls that release the GIL (a WBC solve, plant steps, a controller tick) overlap
with the other threads' Python code.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

import poise
from support import g1_standing

N = 100


def run_threads(targets):
    errors = []

    def wrap(f):
        def go():
            try:
                f()
            except BaseException as e:  # noqa: BLE001 - a PanicException is a BaseException
                errors.append(e)

        return go

    threads = [threading.Thread(target=wrap(f)) for f in targets]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads), "a thread hung"
    assert not errors, errors


def preview(k):
    tl = poise.walk_timeline(seconds=10.0, padding=N + 10)
    return tl.pref[k + 1 : k + 1 + N], tl.pmin[k + 1 : k + 1 + N], tl.pmax[k + 1 : k + 1 + N]


def test_an_mpc_made_in_one_thread_steps_in_another_with_the_same_answers():
    ticks = [(0.01 * k, 0.1, 0.0, 0.0, *preview(k)) for k in range(0, 200, 10)]
    want = [poise.Mpc("D", "cop", poise.Params(n=N)).step(*t).u0 for t in ticks]
    shared = poise.Mpc("D", "cop", poise.Params(n=N))
    got = []
    run_threads([lambda: got.extend(shared.step(*t).u0 for t in ticks)])
    assert len(got) == len(want) and np.all(np.isfinite(got))
    # A fresh controller per tick in the worker gives exactly the main thread's answers.
    fresh = []
    run_threads([lambda: fresh.extend(poise.Mpc("D", "cop", poise.Params(n=N)).step(*t).u0 for t in ticks)])
    assert fresh == want


def test_one_mpc_shared_by_four_threads_answers_every_call():
    mpc = poise.Mpc("D", "cop", poise.Params(n=N))
    ref, lo, hi = preview(0)
    results = []

    def work():
        for _ in range(50):
            results.append(mpc.step(0.0, 0.05, 0.0, 0.0, ref, lo, hi).u0)

    run_threads([work] * 4)
    assert len(results) == 200 and np.all(np.isfinite(results))
    assert len(set(results)) == 1  # the same tick from the same state: one answer


@pytest.fixture(scope="module")
def g1():
    return poise.Robot.builtin("g1")


def test_one_wbc_shared_by_four_threads_gives_every_thread_the_single_thread_answer(g1):
    q, v = g1_standing(g1), np.zeros(g1.nv)
    com_acc = np.array([0.2, 0.0, 0.0])
    want = poise.WholeBodyController(g1).solve(q, v, com_acc=com_acc).tau
    wbc = poise.WholeBodyController(g1)
    taus = []

    def work():
        for _ in range(25):
            taus.append(wbc.solve(q, v, com_acc=com_acc).tau)

    run_threads([work] * 4)
    assert len(taus) == 100
    for tau in taus:
        np.testing.assert_allclose(tau, want, rtol=0, atol=1e-6)


def test_a_plant_stepped_by_two_threads_while_a_third_reads_it():
    plant = poise.MultibodyPlant("g1")
    states = []

    def reader():
        for _ in range(200):
            states.append(plant.state().t)

    run_threads([lambda: plant.step_posture(400), lambda: plant.step_posture(400), reader])
    assert plant.time == pytest.approx(800 * plant.dt)
    assert states == sorted(states)  # each read sees a whole number of steps, in order


def test_a_walking_controller_ticks_in_one_thread_while_another_reads_it(g1):
    wc = poise.WalkingController("g1")
    q, v = wc.standing_posture(), np.zeros(g1.nv)
    seen = []

    def ticks():
        for k in range(300):
            wc.step(k * 1e-3, q, v)

    def reads():
        for _ in range(300):
            seen.append((wc.com.copy(), wc.stance, wc.time))

    run_threads([ticks, reads])
    assert wc.time == pytest.approx(0.299)
    assert all(np.all(np.isfinite(c)) for c, _, _ in seen)
