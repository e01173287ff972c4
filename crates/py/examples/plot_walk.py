"""Plot a G1 walk under MPC D + WBC, as the paper's figures do (DESIGN §11).

    python crates/py/examples/plot_walk.py [OUT_DIR] [SCENARIO] [PUSH]

Runs ``poise.walk`` (the same closed loop as ``poise walk``: plant at 2 kHz, WBC at
1 kHz, MPC at 100 Hz) and draws, per axis, the COM, the measured and commanded COP,
the capture point and the MPC's support polygon, plus the top view of the footsteps
(planned against reached). Notebook-style: each ``# %%`` cell runs on its own.
"""

# %% Imports
import os
import sys

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import poise  # noqa: E402


# %% Run one walk
def walk(scenario="g1-walk", push=None):
    r = poise.walk(scenario, push=push)
    f = r["failure"]
    verdict = "survived" if f is None else f"failed at {f['time']:.2f} s: {f['reason']}"
    print(f"{scenario}: {verdict}; walked {r['distance']:.2f} m, "
          f"largest landing error {1e2 * r['landings']['error'].max(initial=0):.1f} cm, "
          f"controller p99 {r['tick_time_us']['controller']['p99']:.0f} µs")
    return r


# %% Per-axis figure: COM, COP, CP, SP
def plot(r, title, path):
    t = r["t"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 9))
    for ax, axis, name in ((axes[0], 0, "x (sagittal)"), (axes[1], 1, "y (lateral)")):
        ax.fill_between(t, r["pmin"][:, axis], r["pmax"][:, axis], color="0.9", label="SP (MPC)")
        ax.plot(t, r["pref"][:, axis], "k:", lw=1, label="COP ref")
        ax.plot(t, r["cop"][:, axis], color="tab:green", lw=1, label="COP measured")
        ax.plot(t, r["cop_cmd"][:, axis], color="tab:olive", lw=1, ls="--", label="COP commanded")
        ax.plot(t, r["cp"][:, axis], color="tab:red", lw=1, label="CP")
        ax.plot(t, r["com"][:, axis], color="tab:blue", lw=1.5, label="COM")
        ax.set_ylabel(f"{name} (m)")
        ax.legend(loc="best", fontsize=7, ncol=3)
    axes[1].set_xlabel("t (s)")
    l = r["landings"]
    ax = axes[2]
    ax.plot(r["com"][:, 0], r["com"][:, 1], color="tab:blue", lw=1, label="COM")
    ax.plot(l["planned"][:, 0], l["planned"][:, 1], "ks", mfc="none", label="planned landing")
    ax.plot(l["reached"][:, 0], l["reached"][:, 1], "r.", label="reached")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# %% Main
def main(out_dir=".", scenario="g1-walk", push=None):
    os.makedirs(out_dir, exist_ok=True)
    r = walk(scenario, push)
    path = os.path.join(out_dir, f"{scenario}.png")
    plot(r, f"G1 {scenario}, D tracking the COP" + (f", push {push}" if push else ""), path)
    print(f"wrote {path}")
    return r


if __name__ == "__main__":
    argv = sys.argv[1:]
    main(argv[0] if argv else ".", argv[1] if len(argv) > 1 else "g1-walk", argv[2] if len(argv) > 2 else None)
