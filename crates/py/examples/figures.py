"""Reproduce the paper's Figs 7-9 (DESIGN §5) with poise.run and matplotlib.

    python crates/py/examples/figures.py [OUT_DIR]

Fig 7: constant 0.15 m/s² push, C, E and D tracking the COP.
Fig 8: 0.5 m/s² impulse at 2.4 s, E and D tracking the COP.
Fig 9: D tracking the COP against D tracking the CP after a 1 m/s² impulse.
Each run is the same closed loop as ``poise run``: MPC at 100 Hz, exact LIPM at 1 kHz.
"""

import os
import sys

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402

import poise  # noqa: E402

FIGURES = [
    ("fig7_constant_push.png", "Fig 7: constant 0.15 m/s² push, COP tracking", "const:0.15",
     [("C", "cop"), ("E", "cop"), ("D", "cop")]),
    ("fig8_impulse.png", "Fig 8: 0.5 m/s² impulse at 2.4 s, COP tracking", "imp:2.4:0.05:0.5",
     [("E", "cop"), ("D", "cop")]),
    ("fig9_cop_vs_cp.png", "Fig 9: COP vs CP tracking after a 1 m/s² impulse", "imp:2.4:0.05:1.0",
     [("D", "cop"), ("D", "cp")]),
]


def verdict(result):
    f = result["failure"]
    return "survives" if f is None else f"fails at {f['time']:.2f} s ({f['kind']})"


def plot(path, title, push, rows):
    fig, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(9, 2.8 * len(rows)), squeeze=False)
    for ax, (formulation, objective) in zip(axes[:, 0], rows):
        r = poise.run(formulation=formulation, objective=objective, push=push)
        t, x = r["t"], r["axes"]["x"]
        ax.fill_between(t, x["pmin"], x["pmax"], color="0.9", label="support polygon")
        ax.plot(t, x["p"], label="COP p*")
        ax.plot(t, x["x"], label="COM x")
        ax.plot(t, x["cp"], label="CP")
        ref = x["cp_ref"] if objective == "cp" else x["pref"]
        ax.plot(t, ref, "k--", lw=0.8, label=f"{objective.upper()} reference")
        ax.set_title(f"{formulation} tracking the {objective.upper()}: {verdict(r)}", fontsize=10)
        ax.set_ylabel("x [m]")
        push_ax = ax.twinx()
        push_ax.plot(t, x["a_ext"], color="tab:red", lw=0.8, alpha=0.6)
        push_ax.set_ylabel("push [m/s²]", color="tab:red")
        push_ax.set_ylim(0.0, 3.0 * max(x["a_ext"].max(), 1e-3))
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print("wrote", path)


def main(out_dir="figures"):
    os.makedirs(out_dir, exist_ok=True)
    for name, title, push, rows in FIGURES:
        plot(os.path.join(out_dir, name), title, push, rows)


if __name__ == "__main__":
    main(*sys.argv[1:])
