"""Rigid-body dynamics peers: Pinocchio's Python calls against poise's
Python-bound ones (poise.Robot), same robot and configurations, one run.

Run through scripts/bench_rbd.sh (a venv with `pin` and the freshly built wheel):

    ./scripts/bench_rbd.sh                      # table on stdout
    ./scripts/bench_rbd.sh --calls 50000 --json rbd.json

Robot: the Unitree G1 (29 DoF) URDF vendored in crates/rbd/robots, with a free-flyer
base (nq = 36, nv = 35), built by both libraries from the same file. Inputs: 16
configurations from poise's `random_configuration` (seeds 1..16) and N(0, 1)
velocities, accelerations and torques (numpy seed 0), cycled through call by call.

Timing: every call is timed on its own with `time.perf_counter_ns` around
`f(*args)`, so the distribution (median, p99) is per call. The libraries alternate
in rounds to spread any disturbance over both.

What is subtracted ("net" columns): the median of each library's own cheapest
binding call, timed exactly the same way: `pin.neutral(model)` for Pinocchio and
`robot.neutral()` for poise. Each is a binding call that takes the model, does
O(njoints) work and returns a fresh nq-vector, so it carries the timer, the
Python call, the argument dispatch (boost.python / pyo3) and the numpy result
allocation, but no dynamics. "raw" is what a Python user pays; "net" estimates
the algorithm alone (it also subtracts one result allocation, but not the
conversion of the extra input arrays, which stays in "net").
"""

from __future__ import annotations

import argparse
import functools
import json
import pathlib
import platform
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
URDF = ROOT / "crates" / "rbd" / "robots" / "g1_29dof_rev_1_0.urdf"
FOOT = "left_ankle_roll_link"
# Pinocchio through its Python binding on this machine kind (BENCHMARKS.md, rigid-body section), binding overhead included.
REFERENCE_PIN_US = {"rnea": 7.1, "crba": 5.5, "aba": 11.7}


def per_call(f, args_list, n):
    """Per-call times (ns) of n calls of f, cycling through args_list."""
    pc = time.perf_counter_ns
    k = len(args_list)
    out = np.empty(n)
    for i in range(n):
        args = args_list[i % k]
        t0 = pc()
        f(*args)
        out[i] = pc() - t0
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=20000, help="timed calls per function per round")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds")
    ap.add_argument("--criterion", type=pathlib.Path, default=ROOT / "target" / "criterion",
                    help="criterion output dir with the `cargo bench --bench rbd` medians (optional)")
    ap.add_argument("--json", type=pathlib.Path, help="also write the raw statistics here")
    args = ap.parse_args()

    import pinocchio as pin

    import poise

    model = pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())
    data = model.createData()
    robot = poise.Robot.from_urdf(URDF, floating_base=True)
    assert (robot.nq, robot.nv) == (model.nq, model.nv)
    fid = model.getFrameId(FOOT)

    rng = np.random.default_rng(0)
    qs = [robot.random_configuration(seed) for seed in range(1, 17)]
    vs = [rng.normal(size=model.nv) for _ in qs]
    as_ = [rng.normal(size=model.nv) for _ in qs]
    taus = [rng.normal(size=model.nv) for _ in qs]
    # Same answers before timing anything.
    for q, v, a, tau in zip(qs, vs, as_, taus):
        assert np.allclose(robot.rnea(q, v, a), pin.rnea(model, data, q, v, a), atol=1e-9)
        assert np.allclose(robot.aba(q, v, tau), pin.aba(model, data, q, v, tau), atol=1e-9)

    def pin_frame_jacobian(q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def poise_frame_jacobian(q):
        return robot.frame_jacobian(q, FOOT)

    qva = [(q, v, a) for q, v, a in zip(qs, vs, as_)]
    qvt = [(q, v, t) for q, v, t in zip(qs, vs, taus)]
    qv = [(q, v) for q, v in zip(qs, vs)]
    q1 = [(q,) for q in qs]
    # name -> (pinocchio (f, args), poise (f, args)). Pinocchio's model and data are
    # bound with functools.partial (a C-level call, no extra Python frame), so both
    # sides are one call from the timing loop into the binding.
    P = functools.partial
    cases = {
        "noop (neutral)": ((P(pin.neutral, model), [()]), (robot.neutral, [()])),
        "rnea": ((P(pin.rnea, model, data), qva), (robot.rnea, qva)),
        "crba": ((P(pin.crba, model, data), q1), (robot.mass_matrix, q1)),
        "aba": ((P(pin.aba, model, data), qvt), (robot.aba, qvt)),
        "nonlinear_effects": ((P(pin.nonLinearEffects, model, data), qv), (robot.nonlinear_effects, qv)),
        "com_jacobian": ((P(pin.jacobianCenterOfMass, model, data), q1), (robot.com_jacobian, q1)),
        "centroidal_map": ((P(pin.computeCentroidalMap, model, data), q1), (robot.centroidal_map, q1)),
        # Three Pinocchio calls from Python against one poise call: not like for like.
        "frame_jacobian": ((pin_frame_jacobian, q1), (poise_frame_jacobian, q1)),
    }

    samples = {name: ([], []) for name in cases}
    for _ in range(args.rounds):
        for name, ((pf, pa), (rf, ra)) in cases.items():
            per_call(pf, pa, min(2000, args.calls))  # warm-up
            samples[name][0].append(per_call(pf, pa, args.calls))
            per_call(rf, ra, min(2000, args.calls))
            samples[name][1].append(per_call(rf, ra, args.calls))

    def stats(x):
        x = np.concatenate(x) / 1000.0  # µs
        return float(np.median(x)), float(np.percentile(x, 99))

    table = {name: (stats(p), stats(r)) for name, (p, r) in samples.items()}
    pin_noop, poise_noop = table["noop (neutral)"][0][0], table["noop (neutral)"][1][0]

    rust = {}
    for name in cases:
        est = args.criterion / "rbd_g1-floating" / name / "new" / "estimates.json"
        if est.exists():
            rust[name] = json.loads(est.read_text())["median"]["point_estimate"] / 1000.0

    print(f"Machine: {platform.machine()} {platform.processor() or ''}, Python {platform.python_version()}, "
          f"pinocchio {pin.__version__}, poise {poise.__version__}; G1 floating base nq={model.nq} nv={model.nv}; "
          f"{args.rounds} rounds x {args.calls} calls per function. All times µs per call.")
    print(f"Subtracted binding overhead (median of the no-op): pin.neutral {pin_noop:.2f} µs, "
          f"poise Robot.neutral {poise_noop:.2f} µs.\n")
    print("| call | pin raw median | pin raw p99 | pin net median | poise-py raw median | poise-py raw p99 "
          "| poise-py net median | poise Rust (criterion median) | Rust / pin net | poise-py / pin raw |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    out = {}
    for name, ((pm, p99), (rm, r99)) in table.items():
        noop = name.startswith("noop")
        pnet = pm - pin_noop if not noop else float("nan")
        rnet = rm - poise_noop if not noop else float("nan")
        rs = rust.get(name)
        rs_s = f"{rs:.2f}" if rs is not None else "–"
        ratio = f"{rs / pnet:.2f}×" if (rs is not None and not noop and pnet > 0) else "–"
        print(f"| {name} | {pm:.2f} | {p99:.2f} | {'–' if noop else f'{pnet:.2f}'} | {rm:.2f} | {r99:.2f} | "
              f"{'–' if noop else f'{rnet:.2f}'} | {rs_s} | {ratio} | {rm / pm:.2f}× |")
        out[name] = {"pin_median_us": pm, "pin_p99_us": p99, "pin_net_median_us": pnet,
                     "poise_py_median_us": rm, "poise_py_p99_us": r99, "poise_py_net_median_us": rnet,
                     "poise_rust_median_us": rs}
    print("\nEarlier reference (Pinocchio via Python, binding overhead included): "
          + ", ".join(f"{k.upper()} {v} µs" for k, v in REFERENCE_PIN_US.items()))
    if args.json:
        args.json.write_text(json.dumps({"python": sys.version, "pinocchio": pin.__version__, "rows": out}, indent=1))


if __name__ == "__main__":
    main()
