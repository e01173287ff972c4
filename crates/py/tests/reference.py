"""Independent numpy/scipy reference for the poise wheel tests.

Everything here is built directly from the equations of docs/DESIGN.md
(sections 2, 3 and 4), never from output of the Rust code, so that the tests
compare two implementations that share nothing but the specification.

Only numpy and scipy.linalg.expm are used.  Functions take plain floats (zc, g,
dt, q, r) rather than a ``poise.Params`` so this module has no dependency on the
wheel and can be run on its own (``python reference.py`` runs a smoke check).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

# --------------------------------------------------------------------------
# Parameters (defaults of DESIGN §2/§3; same names as poise.Params)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class RefParams:
    zc: float = 1.05  # COM height [m]                         (DESIGN §2)
    g: float = 9.81  # gravity [m/s^2]                          (DESIGN §2)
    dt: float = 0.01  # sampling period T [s]                   (DESIGN §2)
    n: int = 250  # horizon length N                            (DESIGN §5)
    q: float = 1.0  # tracking weight Q                         (DESIGN §3)
    r: float = 1e-6  # input weight R                           (DESIGN §3)

    @property
    def omega(self) -> float:
        """w = sqrt(g / zc) (DESIGN §2)."""
        return math.sqrt(self.g / self.zc)


DEFAULT = RefParams()

# Formulation ids as spelled in DESIGN §2 (and in poise's string API).
FORMULATIONS = ("A", "B", "C", "D'", "D", "E")
STATE_DIM = {"A": 2, "B": 2, "C": 3, "D'": 4, "D": 4, "E": 3}
OUTPUTS = ("cop", "cp", "com_velocity")

# Valid (formulation, output) pairs: A and B have no COP state (their COP is
# the input), so "A and B can only track CP" (DESIGN §2); COM velocity is a
# state output for all of them.
VALID_PAIRS = tuple(
    (f, o) for f in FORMULATIONS for o in OUTPUTS if not (f in ("A", "B") and o == "cop")
)
INVALID_PAIRS = (("A", "cop"), ("B", "cop"))

# Rows of the numerical study (DESIGN §4), in the order analyze() returns them.
ANALYSIS_ROWS = (
    ("A", "cp"),
    ("B", "cp"),
    ("C", "cp"),
    ("C", "cop"),
    ("D'", "cp"),
    ("D'", "cop"),
    ("D", "cp"),
    ("D", "cop"),
    ("E", "cp"),
    ("E", "cop"),
)


# --------------------------------------------------------------------------
# DESIGN §2: continuous models  xdot = A x + B u
# --------------------------------------------------------------------------


def continuous(form: str, p: RefParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of one formulation, B as an (nx, 1) column."""
    w2 = p.g / p.zc  # w^2 = g / zc
    k = p.zc / p.g  # zc / g = 1 / w^2, the COP-from-acceleration gain
    if form in ("A", "B"):
        # state [x, xd], input p:  xdd = w^2 (x - p)
        a = [[0.0, 1.0], [w2, 0.0]]
        b = [0.0, -w2]
    elif form == "C":
        # state [x, xd, p], input pd:  xdd = w^2 (x - p),  d/dt p = pd
        a = [[0.0, 1.0, 0.0], [w2, 0.0, -w2], [0.0, 0.0, 0.0]]
        b = [0.0, 0.0, 1.0]
    elif form == "D'":
        # state [x, xd, xdd, p], input pd:
        #   d/dt x = xd, d/dt xd = xdd, d/dt xdd = w^2 (xd - pd), d/dt p = pd
        a = [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, w2, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
        ]
        b = [0.0, 0.0, -w2, 1.0]
    elif form == "D":
        # state [x, xd, xdd, p], input jerk u:
        #   d/dt x = xd, d/dt xd = xdd, d/dt xdd = u, d/dt p = xd - (zc/g) u
        a = [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
        ]
        b = [0.0, 0.0, 1.0, -k]
    elif form == "E":
        # state [x, xd, xdd], input jerk: triple integrator (cart-table model)
        a = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
        b = [0.0, 0.0, 1.0]
    else:
        raise ValueError(f"unknown formulation {form!r}")
    return np.array(a, dtype=float), np.array(b, dtype=float).reshape(-1, 1)


# --------------------------------------------------------------------------
# DESIGN §2: discretisation at T = dt
# --------------------------------------------------------------------------


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order hold: expm([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]]."""
    nx, nu = b.shape
    m = np.zeros((nx + nu, nx + nu))
    m[:nx, :nx] = a
    m[:nx, nx:] = b
    e = expm(m * dt)
    return e[:nx, :nx].copy(), e[:nx, nx:].copy()


def euler(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward Euler: Ad = I + T A, Bd = T B (formulation B only)."""
    return np.eye(a.shape[0]) + dt * a, dt * b


def discretize(form: str, p: RefParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of one formulation: ZOH for all but B, which is forward Euler."""
    a, b = continuous(form, p)
    return euler(a, b, p.dt) if form == "B" else zoh(a, b, p.dt)


def _sinh_minus_arg(y: float) -> float:
    """sinh(y) - y without cancellation for small y (odd Taylor series)."""
    if abs(y) > 0.5:
        return math.sinh(y) - y
    term, total, k = y, 0.0, 1
    while True:
        term *= y * y / ((2 * k) * (2 * k + 1))  # y^(2k+1) / (2k+1)!
        total += term
        if abs(term) < 1e-18 * abs(total):
            return total
        k += 1


def discretize_closed_form(form: str, p: RefParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """Hand-derived exact ZOH (Ad, Bd), used only to cross-check the expm path.

    Written in cancellation-free forms (1 - cosh y = -2 sinh^2(y/2), sinh y - y by
    series), so they are accurate entry by entry, not only in norm.
    A, C: LIPM solution in cosh/sinh (C with a COP that moves linearly, p = p0 + u t:
          x - p solves the homogeneous LIPM with initial velocity xd0 - u).
    D':   the COM velocity obeys the LIPM, v'' = w^2 (v - u); x integrates v.
    D, E: triple-integrator polynomials; D's p integrates xd - (zc/g) u.
    """
    t = p.dt
    w = p.omega
    y = w * t
    ch, sh = math.cosh(y), math.sinh(y)
    ch_m1 = 2.0 * math.sinh(y / 2) ** 2  # cosh y - 1
    t_m_sh = -_sinh_minus_arg(y) / w  # T - sinh(y) / w
    k = p.zc / p.g
    if form == "A":
        ad = [[ch, sh / w], [w * sh, ch]]
        bd = [-ch_m1, -w * sh]
    elif form == "C":
        ad = [[ch, sh / w, -ch_m1], [w * sh, ch, -w * sh], [0.0, 0.0, 1.0]]
        bd = [t_m_sh, -ch_m1, t]
    elif form == "D'":
        ad = [
            [1.0, sh / w, ch_m1 / w**2, 0.0],
            [0.0, ch, sh / w, 0.0],
            [0.0, w * sh, ch, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
        bd = [t_m_sh, -ch_m1, -w * sh, t]
    elif form == "D":
        ad = [
            [1.0, t, t * t / 2, 0.0],
            [0.0, 1.0, t, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, t, t * t / 2, 1.0],
        ]
        bd = [t**3 / 6, t * t / 2, t, t**3 / 6 - k * t]
    elif form == "E":
        ad = [[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]]
        bd = [t**3 / 6, t * t / 2, t]
    else:
        raise ValueError(f"no ZOH closed form for {form!r} (B is forward Euler)")
    return np.array(ad), np.array(bd).reshape(-1, 1)


# --------------------------------------------------------------------------
# DESIGN §2: output matrices  y = C x
# --------------------------------------------------------------------------


def output_matrix(form: str, output: str, p: RefParams = DEFAULT) -> np.ndarray:
    """(1, nx) output row for COP, CP or COM velocity."""
    nx = STATE_DIM[form]
    c = np.zeros((1, nx))
    if output == "cop":
        if form in ("A", "B"):
            raise ValueError("A and B have no COP state (their COP is the input)")
        if form == "E":
            c[0, 0] = 1.0  # COP = x - (zc/g) xdd
            c[0, 2] = -p.zc / p.g
        else:
            c[0, nx - 1] = 1.0  # p is the last state of C, D', D
    elif output == "cp":
        c[0, 0] = 1.0  # CP xi = x + xd / w
        c[0, 1] = 1.0 / p.omega
    elif output == "com_velocity":
        c[0, 1] = 1.0  # xd
    else:
        raise ValueError(f"unknown output {output!r}")
    return c


# --------------------------------------------------------------------------
# DESIGN §3: prediction matrices  Z_{k+1} = At x_k + Bt U_k
# --------------------------------------------------------------------------


def prediction_from(
    ad: np.ndarray, bd: np.ndarray, c: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """(At, Bt) by the definition, from given (Ad, Bd, C).

    At row i (0-based) = C Ad^(i+1);  Bt[i, j] = C Ad^(i-j) Bd for j <= i, else 0.
    """
    nx = ad.shape[0]
    at = np.empty((n, nx))
    markov = np.empty(n)  # markov[k] = C Ad^k Bd
    cak = c.copy()  # C Ad^k, starting at k = 0
    for k in range(n):
        markov[k] = (cak @ bd).item()
        cak = cak @ ad
        at[k] = cak[0]  # C Ad^(k+1)
    bt = np.zeros((n, n))
    for i in range(n):
        bt[i, : i + 1] = markov[i::-1]  # Bt[i, j] = markov[i - j]
    return at, bt


def prediction_matrices(
    form: str, output: str, n: int, p: RefParams = DEFAULT
) -> tuple[np.ndarray, np.ndarray]:
    ad, bd = discretize(form, p)
    return prediction_from(ad, bd, output_matrix(form, output, p), n)


def simulate_outputs(
    ad: np.ndarray, bd: np.ndarray, c: np.ndarray, x0: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Step x_{k+1} = Ad x_k + Bd u_k and return Z = [C x_1, ..., C x_N]."""
    x = np.asarray(x0, dtype=float).copy()
    z = np.empty(len(u))
    for k, uk in enumerate(u):
        x = ad @ x + bd[:, 0] * uk
        z[k] = (c @ x).item()
    return z


# --------------------------------------------------------------------------
# DESIGN §3: condensed QP  min 1/2 U^T H U + f^T U
# --------------------------------------------------------------------------


def qp_from(
    at: np.ndarray, bt: np.ndarray, x: np.ndarray, zref: np.ndarray, q: float, r: float
) -> tuple[np.ndarray, np.ndarray]:
    """H = Bt^T Bt + (R/Q) I,  f = Bt^T (At x - Zref)."""
    h = bt.T @ bt + (r / q) * np.eye(bt.shape[1])
    f = bt.T @ (at @ x - zref)
    return h, f


def qp_matrices(
    form: str, output: str, n: int, x: np.ndarray, zref: np.ndarray, p: RefParams = DEFAULT
) -> tuple[np.ndarray, np.ndarray]:
    at, bt = prediction_matrices(form, output, n, p)
    return qp_from(at, bt, np.asarray(x, float), np.asarray(zref, float), p.q, p.r)


# --------------------------------------------------------------------------
# DESIGN §4: numerical study (CN, EV, last row of Bt)
# --------------------------------------------------------------------------


def horizon_steps(horizon_s: float, p: RefParams = DEFAULT) -> int:
    return int(round(horizon_s / p.dt))


def analyze_row(form: str, output: str, n: int, p: RefParams = DEFAULT) -> dict:
    """CN of H, EV of the unconstrained-MPC closed loop, last row of Bt."""
    ad, bd = discretize(form, p)
    at, bt = prediction_from(ad, bd, output_matrix(form, output, p), n)
    h = bt.T @ bt + (p.r / p.q) * np.eye(n)
    cn = float(np.linalg.cond(h))  # 2-norm: sigma_max / sigma_min (SVD)
    # Unconstrained optimum U = -H^-1 Bt^T (At x - Zref): u_0 = -K x + ...,
    # K = first row of H^-1 Bt^T At; closed loop x+ = (Ad - Bd K) x.
    k = np.linalg.solve(h, bt.T @ at)[0]
    acl = ad - np.outer(bd[:, 0], k)
    ev = float(np.max(np.abs(np.linalg.eigvals(acl))))
    return {
        "formulation": form,
        "output": output,
        "n": n,
        "cn": cn,
        "ev": ev,
        "past_inv_eps": cn > 1.0 / np.finfo(float).eps,
        "bt_last_row": bt[-1].copy(),
    }


def analyze(horizons=(1.5, 2.5, 3.5, 4.5, 5.5), p: RefParams = DEFAULT) -> list[dict]:
    """One dict per (row, horizon), rows in ANALYSIS_ROWS order, horizons inner."""
    out = []
    for form, output in ANALYSIS_ROWS:
        for hs in horizons:
            row = analyze_row(form, output, horizon_steps(hs, p), p)
            row["horizon_s"] = float(hs)
            out.append(row)
    return out


# --------------------------------------------------------------------------
# Standalone smoke check: python reference.py
# --------------------------------------------------------------------------

if __name__ == "__main__":

    def max_entry_rel(a, b):
        """Largest entrywise relative error (absolute where b is an exact 0)."""
        return np.max(np.abs(a - b) / np.where(b == 0, 1.0, np.abs(b)))

    # expm path against the closed forms
    for f in ("A", "C", "D'", "D", "E"):
        for pp in (DEFAULT, RefParams(zc=0.8, dt=0.005), RefParams(zc=0.9, g=9.80665, dt=0.02)):
            ad, bd = discretize(f, pp)
            ad2, bd2 = discretize_closed_form(f, pp)
            print(
                f"{f:2s} dt={pp.dt}: zoh vs closed form, max entrywise rel err "
                f"Ad {max_entry_rel(ad, ad2):.1e} Bd {max_entry_rel(bd, bd2):.1e}"
            )
    # prediction matrices against simulation
    rng = np.random.default_rng(0)
    for f, o in VALID_PAIRS:
        ad, bd = discretize(f)
        c = output_matrix(f, o)
        at, bt = prediction_from(ad, bd, c, 250)
        x0, u = rng.standard_normal(STATE_DIM[f]), rng.standard_normal(250)
        z = simulate_outputs(ad, bd, c, x0, u)
        zp = at @ x0 + bt @ u
        print(f"{f:2s} {o:12s} sim rel err {np.linalg.norm(zp - z) / np.linalg.norm(z):.2e}")
    eps = np.finfo(float).eps
    print(f"1/eps = {1 / eps:.3e}")
    for row in analyze(horizons=(1.5, 2.5)):
        print(
            f"{row['formulation']:2s} {row['output']:3s} {row['horizon_s']:.1f}s n={row['n']:3d} "
            f"cn={row['cn']:.3e} ev={row['ev']:.9f} past={row['past_inv_eps']}"
        )
