#!/usr/bin/env python3
"""Peer comparison: poise's per-tick MPC QPs solved by peer QP solvers.

Runs the walk-10s closed loop (exact LIPM plant at 1 kHz, poise's D/COP MPC at
100 Hz, N = 250, one axis) under pushes, exports the QP of every tick on which
poise ran its solver ("hard" ticks: constraints active) and of a sample of
fast-path ("easy") ticks, and solves each exported QP with

  * PIQP       sparse (stage-wise variables, dynamics as equalities)
  * OSQP       sparse, cold (setup + solve per tick) and warm-started across
               consecutive ticks (update vectors + solve, as a controller runs it)
  * Clarabel   sparse, and condensed (~0.3 s a solve; --skip clarabel-condensed)
  * DAQP       condensed (dense): one-shot daqp.solve per tick on two-sided rows and on
               the exported one-sided rows (twice as many), and a
               daqp.Model workspace updated per tick (warm from the last working set)
  * proxsuite  condensed (proxqp dense backend, two-sided rows)
  * quadprog   condensed (dense, one-sided rows): exact active set, the reference

each at its default settings and at tightened ones. It reports each solver's own
solve time and its error against the reference solution U_ref (quadprog on the
condensed QP, checked against Clarabel at tol 1e-12 and by the KKT conditions),
next to poise's tick time (cmd["solve_time_s"], Rust-side).

    scripts/bench_peers.sh [--max-ticks 60] [--easy-ticks 20] [--json out.json]

Error metrics: err_inf = ||U - U_ref||_inf / max(1, ||U_ref||_inf) and
err_2 = ||U - U_ref||_2 / ||U_ref||_2. A tick "meets 1e-6" when the solver
reported success and both metrics are <= 1e-6. A peer that raises or reports
failure on a tick counts as a failure on that tick, not as a crash.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import importlib.metadata
import json
import math
import platform
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

import poise

PEER_MODULES = ["piqp", "osqp", "daqp", "proxsuite", "quadprog", "clarabel"]
PEERS: dict[str, object] = {}
MISSING: dict[str, str] = {}
for _name in PEER_MODULES:
    try:
        PEERS[_name] = importlib.import_module(_name)
    except Exception as _exc:  # noqa: BLE001 - any import failure means "skip this peer"
        MISSING[_name] = f"{type(_exc).__name__}: {_exc}"

SUBSTEPS = 10  # plant substeps per MPC tick (1 ms at dt = 10 ms)
PD_MAX = 2.0
ACCURACY = 1e-6

SCENARIOS = {
    "pushes-3x1.0": [(2.40, 1.0), (2.60, 1.0), (2.80, 1.0)],
    "push-0.5": [(2.40, 0.5)],
}


# ----------------------------------------------------------------------------- closed loop


def push(t: float, impulses) -> float:
    """Impulses of `accel` m/s^2 over [start, start + 0.05)."""
    return sum(a for (s, a) in impulses if s - 1e-9 <= t < s + 0.05 - 1e-9)


class Plant:
    """LIPM with a COP moving linearly at the commanded rate, integrated exactly."""

    def __init__(self, omega: float):
        self.w = omega
        self.x = self.xd = self.p = 0.0

    def measure(self, a_ext: float):
        return self.x, self.xd, self.w**2 * (self.x - self.p) + a_ext, self.p

    def advance(self, pd: float, a_ext: float, h: float):
        w = self.w
        off = a_ext / (w * w)
        e0 = self.x - (self.p - off)
        ed0 = self.xd - pd
        s, c = math.sinh(w * h), math.cosh(w * h)
        p1 = self.p + pd * h
        self.x = p1 - off + e0 * c + ed0 / w * s
        self.xd = pd + e0 * w * s + ed0 * c
        self.p = p1


@dataclass
class Tick:
    k: int
    t: float
    kind: str  # "hard" / "easy" / "" (only part of the OSQP warm chain)
    cmd: dict
    step_wall_s: float
    stage: dict
    # What poise.Mpc.step took: the measurement (x, xd, xdd, p) and the preview.
    step_args: tuple = ()
    cond: dict | None = None
    sparse_vec: dict | None = None
    cond_vec: tuple | None = None  # (f, l, u) of CondensedForm
    cond_two_sided: tuple | None = None  # (C, l, u) paired from poise's export
    ref: np.ndarray | None = None
    ref_info: dict = field(default_factory=dict)


def run_closed_loop(impulses, n: int, seconds: float, max_hard: int, easy_target: int, log):
    params = poise.Params(n=n)
    tl = poise.walk_timeline(seconds=seconds, padding=n + 10, params=params)
    mpc = poise.Mpc("D", "cop", params, backend="riccati", fast_path=True)
    plant = Plant(params.omega)
    dt = params.dt
    h = dt / SUBSTEPS
    ticks_total = int(round(seconds / dt))
    easy_stride = max(1, ticks_total // max(1, easy_target))
    ticks: list[Tick] = []
    sources: dict[str, int] = {}
    hard = easy = 0
    for k in range(ticks_total):
        t = k * dt
        x, xd, xdd, p = plant.measure(push(t, impulses))
        sl = slice(k + 1, k + 1 + n)
        ref, lo, hi = tl["pref"][sl], tl["pmin"][sl], tl["pmax"][sl]
        t0 = time.perf_counter()
        cmd = mpc.step(x, xd, xdd, p, ref, lo, hi)
        wall = time.perf_counter() - t0
        src = cmd["source"]
        sources[src] = sources.get(src, 0) + 1
        kind = ""
        if src == "solver" and hard < max_hard:
            kind, hard = "hard", hard + 1
        elif src == "fast_path" and k % easy_stride == easy_stride // 2 and easy < easy_target:
            kind, easy = "easy", easy + 1
        # The stage QP of every tick feeds the OSQP warm chain (vectors only, cheap);
        # the condensed export (H, G dense) only for the ticks that are compared.
        tick = Tick(k, t, kind, dict(cmd), wall, mpc.stage_qp(), (x, xd, xdd, p, ref, lo, hi))
        if kind:
            tick.cond = mpc.condensed_qp()
        ticks.append(tick)
        pd = float(np.clip(cmd["cop_rate"], -PD_MAX, PD_MAX))
        for s in range(SUBSTEPS):
            plant.advance(pd, push(t + s * h, impulses), h)
    log(f"  closed loop: {ticks_total} ticks, sources {sources}; compared: {hard} hard, {easy} easy")
    return ticks, sources


# ----------------------------------------------------------------------------- QP forms


class SparseForm:
    """The stage-wise QP as one sparse QP over z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N]:

        min 1/2 z'Pz + q'z  s.t.  Aeq z = beq,  l <= C z <= u.

    The matrices depend only on the model (constant across ticks, checked); q, beq,
    l, u on x0 and the previews. Rows are structural (fixed across ticks): every
    constraint row of stages 1..N-1, the rows of stage 0 that involve u_0 and the
    terminal rows; a bound that is infinite at a tick stays +-inf in l/u.
    """

    MATS = ("a", "b", "q", "s", "r", "q_terminal", "d", "e", "d_terminal")

    def __init__(self, st: dict):
        self.mats = {k: np.array(st[k]) for k in self.MATS}
        a, b, q, s, r = (self.mats[k] for k in ("a", "b", "q", "s", "r"))
        qn, d, e, dn = (self.mats[k] for k in ("q_terminal", "d", "e", "d_terminal"))
        nx, nu = b.shape
        n = st["r_lin"].shape[1]
        ng = d.shape[0]
        self.nx, self.nu, self.n, self.ng, self.ngn = nx, nu, n, ng, dn.shape[0]
        blk = nx + nu
        self.nz = n * blk
        self.iu = lambda k: k * blk  # noqa: E731
        self.ix = lambda k: (k - 1) * blk + nu  # noqa: E731  (x_k, k = 1..N)
        self.u_index = np.concatenate([np.arange(self.iu(k), self.iu(k) + nu) for k in range(n)])

        P = sp.lil_matrix((self.nz, self.nz))
        for k in range(n):
            iu = self.iu(k)
            P[iu : iu + nu, iu : iu + nu] = r
            if k >= 1:
                ix = self.ix(k)
                P[ix : ix + nx, ix : ix + nx] = q
                P[iu : iu + nu, ix : ix + nx] = s
                P[ix : ix + nx, iu : iu + nu] = s.T
        ixn = self.ix(n)
        P[ixn : ixn + nx, ixn : ixn + nx] = qn
        P = sp.csc_matrix(P)
        P.eliminate_zeros()
        self.P = P
        self.P_triu = sp.triu(P, format="csc")

        eq = sp.lil_matrix((n * nx, self.nz))
        for k in range(n):
            rows = slice(k * nx, (k + 1) * nx)
            eq[rows, self.iu(k) : self.iu(k) + nu] = -b
            eq[rows, self.ix(k + 1) : self.ix(k + 1) + nx] = np.eye(nx)
            if k >= 1:
                eq[rows, self.ix(k) : self.ix(k) + nx] = -a
        self.Aeq = sp.csc_matrix(eq)
        self.Aeq.eliminate_zeros()

        self.rows = []  # (stage, row)
        for k in range(n):
            for i in range(ng):
                if k == 0 and not np.any(e[i]):
                    continue  # a function of x0 alone: not a constraint on z
                self.rows.append((k, i))
        for i in range(self.ngn):
            self.rows.append((n, i))
        C = sp.lil_matrix((len(self.rows), self.nz))
        for j, (k, i) in enumerate(self.rows):
            if k == n:
                C[j, ixn : ixn + nx] = dn[i]
                continue
            C[j, self.iu(k) : self.iu(k) + nu] = e[i]
            if k >= 1:
                C[j, self.ix(k) : self.ix(k) + nx] = d[i]
        self.C = sp.csc_matrix(C)
        self.C.eliminate_zeros()

    def check_constant(self, st: dict):
        for k in self.MATS:
            if not np.array_equal(self.mats[k], st[k]):
                raise RuntimeError(f"stage matrix {k} changed between ticks: the sparse form must be rebuilt")

    def vectors(self, st: dict) -> dict:
        nx, nu, n = self.nx, self.nu, self.n
        a, s, d = self.mats["a"], self.mats["s"], self.mats["d"]
        x0 = np.asarray(st["x0"], dtype=float)
        q = np.zeros(self.nz)
        r_lin, q_lin = st["r_lin"], st["q_lin"]
        for k in range(n):
            q[self.iu(k) : self.iu(k) + nu] = r_lin[:, k]
            q[self.ix(k + 1) : self.ix(k + 1) + nx] = q_lin[:, k + 1]
        q[0:nu] += s @ x0  # u_0' S x_0
        beq = np.zeros(n * nx)
        beq[:nx] = a @ x0
        lo, hi = st["lower"], st["upper"]
        l = np.empty(len(self.rows))
        u = np.empty(len(self.rows))
        for j, (k, i) in enumerate(self.rows):
            if k == n:
                l[j], u[j] = st["lower_terminal"][i], st["upper_terminal"][i]
            elif k == 0:
                shift = d[i] @ x0
                l[j], u[j] = lo[i, 0] - shift, hi[i, 0] - shift
            else:
                l[j], u[j] = lo[i, k], hi[i, k]
        return {"q": q, "beq": beq, "l": l, "u": u}

    def finite_rows(self, v: dict):
        """C, l, u without the rows infinite on both sides."""
        keep = np.isfinite(v["l"]) | np.isfinite(v["u"])
        return self.C[keep], v["l"][keep], v["u"][keep]


class CondensedForm:
    """The condensed QP rebuilt in numpy from the stage QP (x_k = Phi_k x0 + Gamma_k U),
    with the same structural rows as SparseForm, two-sided: l - Cx x0 <= C U <= u - Cx x0.

    Gives f, l, u for every tick of the loop without poise's (dense, ~20 ms) condensed
    export: the DAQP workspace chain runs on it. Checked against the export (H, f and
    the paired rows of G, b) on every compared tick."""

    def __init__(self, form: SparseForm, n_u: int):
        m = form.mats
        a, b, q, s, r = (m[k] for k in ("a", "b", "q", "s", "r"))
        qn, d, e, dn = (m[k] for k in ("q_terminal", "d", "e", "d_terminal"))
        nx, nu, n = form.nx, form.nu, form.n
        nv = nu * n
        assert nv == n_u
        phi = [np.eye(nx)]
        gam = [np.zeros((nx, nv))]
        for k in range(n):
            phi.append(a @ phi[-1])
            g = a @ gam[-1]
            g[:, k * nu : (k + 1) * nu] += b
            gam.append(g)
        H = np.zeros((nv, nv))
        fx = np.zeros((nv, nx))
        for k in range(1, n + 1):
            qk = qn if k == n else q
            H += gam[k].T @ qk @ gam[k]
            fx += gam[k].T @ qk @ phi[k]
        for k in range(n):
            sg = s @ gam[k]
            H[k * nu : (k + 1) * nu, :] += sg
            H[:, k * nu : (k + 1) * nu] += sg.T
            H[k * nu : (k + 1) * nu, k * nu : (k + 1) * nu] += r
            fx[k * nu : (k + 1) * nu] += s @ phi[k]
        self.H, self.fx = H, fx
        self.gam_stack = np.vstack(gam[1:])  # (N nx) x nv, x_1..x_N
        C = np.zeros((len(form.rows), nv))
        cx = np.zeros((len(form.rows), nx))
        for j, (k, i) in enumerate(form.rows):
            if k == n:
                C[j], cx[j] = dn[i] @ gam[n], dn[i] @ phi[n]
            else:
                C[j] = d[i] @ gam[k]
                C[j, k * nu : (k + 1) * nu] += e[i]
                cx[j] = d[i] @ phi[k]
        self.C, self.cx, self.form = np.ascontiguousarray(C), cx, form

    def vectors(self, st: dict):
        form = self.form
        x0 = np.asarray(st["x0"], dtype=float)
        q_stack = np.asarray(st["q_lin"])[:, 1:].T.reshape(-1)
        f = np.asarray(st["r_lin"]).T.reshape(-1) + self.fx @ x0 + self.gam_stack.T @ q_stack
        lo, hi = st["lower"], st["upper"]
        l = np.empty(len(form.rows))
        u = np.empty(len(form.rows))
        for j, (k, i) in enumerate(form.rows):
            if k == form.n:
                l[j], u[j] = st["lower_terminal"][i], st["upper_terminal"][i]
            else:
                l[j], u[j] = lo[i, k], hi[i, k]
        shift = self.cx @ x0
        return f, l - shift, u - shift


def two_sided(cond: dict):
    """Pairs the condensed rows G U <= b of one constraint (upper side, then lower
    side with G_lower = -G_upper, as poise exports them) into l <= C U <= u."""
    G, b = cond["G"], cond["b"]
    rows, lo, hi = [], [], []
    s, m = 0, G.shape[0]
    while s < m:
        if s + 1 < m and np.array_equal(G[s + 1], -G[s]):
            rows.append(G[s]), hi.append(b[s]), lo.append(-b[s + 1])
            s += 2
        else:
            rows.append(G[s]), hi.append(b[s]), lo.append(-np.inf)
            s += 1
    return np.ascontiguousarray(np.array(rows)), np.array(lo), np.array(hi)


# ----------------------------------------------------------------------------- peers


def run_chain(make, ticks, compared, repeats: int, record):
    """A warm chain: a fresh workspace from `make()` steps every tick of the loop up to
    the last compared one, `repeats` times over; each compared tick is recorded with the
    first run's solution and the median of its times over the runs (this VM's noise is
    ±30 % from one second to the next, more than the differences measured)."""
    last = compared[-1].k if compared else -1
    runs: dict[int, list] = {tk.k: [] for tk in compared}
    for _ in range(max(1, repeats)):
        chain = make()
        for tk in ticks[: last + 1]:
            r = guarded(chain.step, tk)
            if tk.kind:
                runs[tk.k].append(r)
            if r["x"] is None and r["status"].startswith("error"):
                chain = make()  # a crashed workspace is rebuilt
    for tk in compared:
        rs = runs[tk.k]
        med = lambda key: float(np.median([r[key] for r in rs]))  # noqa: E731
        record(tk, dict(rs[0], solve_s=med("solve_s"), setup_s=med("setup_s"), wall_s=med("wall_s")))


def result(x=None, ok=False, status="", solve_s=math.nan, setup_s=math.nan, wall_s=math.nan, iters=-1):
    return {"x": x, "ok": ok, "status": status, "solve_s": solve_s, "setup_s": setup_s, "wall_s": wall_s, "iters": iters}


def solve_quadprog(tk: Tick, settings: dict):
    qp = PEERS["quadprog"]
    H = np.ascontiguousarray(tk.cond["H"])
    G, b = tk.cond["G"], tk.cond["b"]
    keep = np.isfinite(b)
    C = np.ascontiguousarray(-G[keep].T)
    bb = np.ascontiguousarray(-b[keep])
    a = np.ascontiguousarray(-tk.cond["f"])
    t0 = time.perf_counter()
    out = qp.solve_qp(H, a, C, bb, 0)
    dt = time.perf_counter() - t0
    lam = np.zeros(G.shape[0])
    lam[keep] = out[4]
    res = result(out[0], True, "solved", dt, math.nan, dt, int(out[3][0]))
    res["lam"] = lam
    return res


def solve_daqp(tk: Tick, settings: dict, one_sided: bool = False):
    daqp = PEERS["daqp"]
    if one_sided:  # G U <= b exactly as exported: twice the rows
        keep = np.isfinite(tk.cond["b"])
        C, hi = np.ascontiguousarray(tk.cond["G"][keep]), tk.cond["b"][keep]
        lo = np.full(len(hi), -np.inf)
    else:
        C, lo, hi = tk.cond_two_sided
    H = np.ascontiguousarray(tk.cond["H"])
    f = np.ascontiguousarray(tk.cond["f"])
    lo = np.where(np.isfinite(lo), lo, -1e30)
    hi = np.where(np.isfinite(hi), hi, 1e30)
    sense = np.zeros(len(lo), dtype=np.int32)
    t0 = time.perf_counter()
    x, _fval, flag, info = daqp.solve(H, f, C, hi, lo, sense, **settings)
    wall = time.perf_counter() - t0
    return result(np.array(x), flag == 1, f"exitflag {flag}", info["solve_time"], info["setup_time"], wall, int(info["iterations"]))


def solve_proxsuite(tk: Tick, settings: dict):
    proxqp = PEERS["proxsuite"].proxqp
    C, lo, hi = tk.cond_two_sided
    lo = np.where(np.isfinite(lo), lo, -1e20)
    hi = np.where(np.isfinite(hi), hi, 1e20)
    H = np.ascontiguousarray(tk.cond["H"])
    n = H.shape[0]
    t0 = time.perf_counter()
    qp = proxqp.dense.QP(n, 0, C.shape[0])
    qp.settings.compute_timings = True
    qp.settings.verbose = False
    for key, val in settings.items():
        setattr(qp.settings, key, val)
    qp.init(H, np.ascontiguousarray(tk.cond["f"]), None, None, C, lo, hi)
    qp.solve()
    wall = time.perf_counter() - t0
    info = qp.results.info
    ok = info.status == proxqp.PROXQP_SOLVED
    # proxsuite reports microseconds.
    return result(np.array(qp.results.x), ok, str(info.status).split(".")[-1], info.solve_time * 1e-6, info.setup_time * 1e-6, wall, int(info.iter))


def solve_piqp(tk: Tick, settings: dict, form: SparseForm):
    piqp = PEERS["piqp"]
    v = tk.sparse_vec
    t0 = time.perf_counter()
    s = piqp.SparseSolver()
    s.settings.compute_timings = True
    s.settings.verbose = False
    s.settings.num_threads = 1
    for key, val in settings.items():
        setattr(s.settings, key, val)
    C, l, u = form.finite_rows(v)
    s.setup(form.P_triu, v["q"], form.Aeq, v["beq"], sp.csc_matrix(C), l, u)
    status = s.solve()
    wall = time.perf_counter() - t0
    info = s.result.info
    ok = status == piqp.PIQP_SOLVED
    return result(np.array(s.result.x)[form.u_index], ok, str(status).split(".")[-1], info.solve_time, info.setup_time, wall, int(info.iter))


def clarabel_settings(settings: dict):
    clarabel = PEERS["clarabel"]
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.max_threads = 1
    for key, val in settings.items():
        setattr(st, key, val)
    return st


def clarabel_run(P, q, A, b, cones, settings):
    clarabel = PEERS["clarabel"]
    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(P, q, A, b, cones, clarabel_settings(settings))
    t1 = time.perf_counter()
    sol = solver.solve()
    t2 = time.perf_counter()
    status = str(sol.status)
    ok = status in ("Solved", "SolverStatus.Solved")
    return sol, ok, status.split(".")[-1], sol.solve_time, t1 - t0, t2 - t0, int(sol.iterations)


def solve_clarabel_sparse(tk: Tick, settings: dict, form: SparseForm):
    clarabel = PEERS["clarabel"]
    v = tk.sparse_vec
    C, l, u = form.finite_rows(v)
    fu, fl = np.isfinite(u), np.isfinite(l)
    A = sp.vstack([form.Aeq, C[fu], -C[fl]], format="csc")
    b = np.concatenate([v["beq"], u[fu], -l[fl]])
    cones = [clarabel.ZeroConeT(form.Aeq.shape[0]), clarabel.NonnegativeConeT(int(fu.sum() + fl.sum()))]
    sol, ok, status, solve_s, setup_s, wall, iters = clarabel_run(form.P_triu, v["q"], A, b, cones, settings)
    return result(np.array(sol.x)[form.u_index], ok, status, solve_s, setup_s, wall, iters)


def solve_clarabel_condensed(tk: Tick, settings: dict):
    clarabel = PEERS["clarabel"]
    G, b = tk.cond["G"], tk.cond["b"]
    keep = np.isfinite(b)
    P = sp.triu(sp.csc_matrix(tk.cond["H"]), format="csc")
    A = sp.csc_matrix(G[keep])
    cones = [clarabel.NonnegativeConeT(int(keep.sum()))]
    sol, ok, status, solve_s, setup_s, wall, iters = clarabel_run(P, tk.cond["f"], A, b[keep], cones, settings)
    return result(np.array(sol.x), ok, status, solve_s, setup_s, wall, iters)


def osqp_status_ok(info) -> bool:
    return info.status_val == 1  # OSQP_SOLVED (not "solved inaccurate")


def osqp_status(o, info) -> str:
    if not o.settings.polishing:
        return info.status
    return f"{info.status}, polish {'ok' if info.status_polish == 1 else 'failed' if info.status_polish < 0 else 'not run'}"


def solve_osqp_cold(tk: Tick, settings: dict, form: SparseForm):
    osqp = PEERS["osqp"]
    v = tk.sparse_vec
    A = sp.vstack([form.Aeq, form.C], format="csc")
    l = np.concatenate([v["beq"], v["l"]])
    u = np.concatenate([v["beq"], v["u"]])
    t0 = time.perf_counter()
    o = osqp.OSQP()
    o.setup(form.P_triu, v["q"], A, l, u, verbose=False, **settings)
    r = o.solve()
    wall = time.perf_counter() - t0
    info = r.info
    # run_time = setup + solve (+ polish) of this first solve.
    return result(np.array(r.x)[form.u_index], osqp_status_ok(info), osqp_status(o, info), info.run_time, info.setup_time, wall, int(info.iter))


class OsqpWarm:
    """One OSQP workspace for the whole closed loop, as a controller would hold it:
    set up once, then per tick update(q, l, u) and solve, warm-started from the
    previous tick's primal-dual solution (OSQP's warm_starting, unshifted)."""

    def __init__(self, form: SparseForm, settings: dict):
        self.form, self.settings, self.o = form, settings, None

    def step(self, tk: Tick):
        osqp = PEERS["osqp"]
        form, v = self.form, tk.sparse_vec
        l = np.concatenate([v["beq"], v["l"]])
        u = np.concatenate([v["beq"], v["u"]])
        t0 = time.perf_counter()
        if self.o is None:
            self.o = osqp.OSQP()
            A = sp.vstack([form.Aeq, form.C], format="csc")
            self.o.setup(form.P_triu, v["q"], A, l, u, verbose=False, warm_starting=True, **self.settings)
        else:
            self.o.update(q=v["q"], l=l, u=u)
        r = self.o.solve()
        wall = time.perf_counter() - t0
        info = r.info
        # run_time = update + solve (+ polish) after the first tick.
        return result(np.array(r.x)[form.u_index], osqp_status_ok(info), osqp_status(self.o, info), info.run_time, info.update_time, wall, int(info.iter))


class DaqpChain:
    """One daqp.Model workspace for the whole closed loop (H and the rows set up once,
    per tick update(f, bupper, blower) and solve): DAQP then starts each tick from the
    previous tick's working set, as a controller holding the workspace would."""

    def __init__(self, cform: CondensedForm, settings: dict):
        self.cform, self.settings, self.m = cform, settings, None

    def step(self, tk: Tick):
        daqp = PEERS["daqp"]
        f, l, u = tk.cond_vec
        lo = np.where(np.isfinite(l), l, -1e30)
        hi = np.where(np.isfinite(u), u, 1e30)
        t0 = time.perf_counter()
        if self.m is None:
            self.m = daqp.Model()
            self.m.setup(self.cform.H, f, self.cform.C, hi, lo, np.zeros(len(lo), dtype=np.int32))
            if self.settings:
                self.m.settings = dict(self.settings)
            upd = 0.0
        else:
            self.m.update(f=f, bupper=hi, blower=lo)
            upd = time.perf_counter() - t0
        x, _fval, flag, info = self.m.solve()
        wall = time.perf_counter() - t0
        return result(np.array(x), flag == 1, f"exitflag {flag}", upd + info["solve_time"], upd, wall, int(info["iterations"]))


# (solver, form, settings label, settings, timing note)
OSQP_TIGHT = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000, "polishing": True}
OSQP_POLISH = {"polishing": True}
CONFIGS = [
    ("piqp", "sparse", "default", {}, "solve (setup excl.)"),
    ("piqp", "sparse", "eps 1e-10", {"eps_abs": 1e-10, "eps_rel": 1e-10, "eps_duality_gap_abs": 1e-10, "eps_duality_gap_rel": 1e-10}, "solve (setup excl.)"),
    ("osqp", "sparse", "default", {}, "setup+solve (cold)"),
    ("osqp", "sparse", "polish", OSQP_POLISH, "setup+solve+polish (cold)"),
    ("osqp", "sparse", "eps 1e-9+polish", OSQP_TIGHT, "setup+solve+polish (cold)"),
    ("osqp-warm", "sparse", "default", {}, "update+solve (warm chain)"),
    ("osqp-warm", "sparse", "polish", OSQP_POLISH, "update+solve+polish (warm chain)"),
    ("osqp-warm", "sparse", "eps 1e-9+polish", OSQP_TIGHT, "update+solve+polish (warm chain)"),
    ("clarabel", "sparse", "default", {}, "solve (setup excl.)"),
    ("clarabel", "sparse", "tol 1e-12", {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10, "max_iter": 400}, "solve (setup excl.)"),
    ("clarabel", "condensed", "default", {}, "solve (setup excl.)"),
    ("clarabel", "condensed", "tol 1e-12", {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10, "max_iter": 400}, "solve (setup excl.)"),
    ("daqp", "condensed", "default", {}, "solve (setup excl.)"),
    ("daqp", "condensed", "primal_tol 1e-10", {"primal_tol": 1e-10, "dual_tol": 1e-14}, "solve (setup excl.)"),
    ("daqp", "condensed 1-sided", "default", {}, "solve (setup excl.)"),
    ("daqp-model", "condensed", "default", {}, "update+solve (warm chain)"),
    ("daqp-model", "condensed", "primal_tol 1e-10", {"primal_tol": 1e-10, "dual_tol": 1e-14}, "update+solve (warm chain)"),
    ("proxsuite", "condensed", "default", {}, "solve (setup excl.)"),
    ("proxsuite", "condensed", "eps_inf 1e-14", {"eps_primal_inf": 1e-14, "eps_dual_inf": 1e-14}, "solve (setup excl.)"),
    ("proxsuite", "condensed", "eps 1e-9, eps_inf 1e-14", {"eps_abs": 1e-9, "eps_rel": 0.0, "eps_primal_inf": 1e-14, "eps_dual_inf": 1e-14}, "solve (setup excl.)"),
    ("proxsuite", "condensed", "eps 1e-12, eps_inf 1e-14", {"eps_abs": 1e-12, "eps_rel": 0.0, "eps_primal_inf": 1e-14, "eps_dual_inf": 1e-14}, "solve (setup excl.)"),
    ("quadprog", "condensed", "exact (reference)", {}, "perf_counter: whole call"),
]


def errors(x, ref):
    if x is None or not np.all(np.isfinite(x)) or x.shape != ref.shape:
        return math.inf, math.inf
    d = x - ref
    return float(np.max(np.abs(d)) / max(1.0, np.max(np.abs(ref)))), float(np.linalg.norm(d) / np.linalg.norm(ref))


def guarded(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001 - a failing peer is a failure on this tick
        return result(None, False, f"error: {type(exc).__name__}: {exc}"[:200])


# ----------------------------------------------------------------------------- reference


def reference(tk: Tick, clarabel_tight: dict | None):
    """U_ref = quadprog on the condensed QP (Goldfarb-Idnani dual active set: exact up
    to rounding), with its KKT residuals; checked against Clarabel tol 1e-12 sparse."""
    H, f, G, b = tk.cond["H"], tk.cond["f"], tk.cond["G"], tk.cond["b"]
    info = {}
    if "quadprog" in PEERS:
        r = guarded(solve_quadprog, tk, {})
        if r["x"] is not None:
            u, lam = r["x"], r["lam"]
            scale = max(1.0, np.abs(H @ u).max(), np.abs(f).max())
            info["kkt_stationarity"] = float(np.abs(H @ u + f + G.T @ lam).max() / scale)
            info["kkt_primal_violation"] = float(max(0.0, np.max(G @ u - b)))
            info["kkt_complementarity"] = float(np.max(np.abs(lam * (b - G @ u))))
            info["kkt_min_multiplier"] = float(lam.min())
            info["active"] = int(np.sum(lam > 0))
            info["source"] = "quadprog"
            tk.ref_info = info
            return u
        info["quadprog_error"] = r["status"]
    if clarabel_tight is not None:
        why = "quadprog failed" if "quadprog" in PEERS else "quadprog unavailable"
        tk.ref_info = {**info, "source": f"clarabel tol 1e-12 sparse ({why})"}
        return clarabel_tight["x"]
    tk.ref_info = {**info, "source": "none"}
    return None


# ----------------------------------------------------------------------------- report


def pct(vals, q):
    """Nearest-rank percentile of a non-empty list."""
    s = sorted(vals)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def fmt_ms(v):
    return "—" if v is None or not math.isfinite(v) else f"{v * 1e3:.3f}" if v < 0.01 else f"{v * 1e3:.2f}" if v < 1 else f"{v * 1e3:.0f}"


def fmt_err(v):
    return "—" if v is None else "fail" if not math.isfinite(v) else "0" if v == 0 else f"{v:.1e}"


def table(rows, kind, scenario, log):
    sel = [r for r in rows if r["kind"] == kind and r["scenario"] == scenario]
    if not sel:
        return
    keys = []
    for r in sel:
        key = (r["solver"], r["form"], r["settings"], r["timing"])
        if key not in keys:
            keys.append(key)
    print(f"\n### {scenario}: {kind} ticks\n")
    print("| solver | form | settings | time measured | ticks | fail | median ms | p99 ms | max ms | setup med ms | wall med ms | median err∞ | max err∞ | median err2 | max err2 | meets 1e-6 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for key in keys:
        rs = [r for r in sel if (r["solver"], r["form"], r["settings"], r["timing"]) == key]
        times = [r["solve_s"] for r in rs if r["solve_s"] is not None and math.isfinite(r["solve_s"])]
        setups = [r["setup_s"] for r in rs if r["setup_s"] is not None and math.isfinite(r["setup_s"])]
        walls = [r["wall_s"] for r in rs if r["wall_s"] is not None and math.isfinite(r["wall_s"])]
        ei = [r["err_inf"] for r in rs]
        e2 = [r["err_2"] for r in rs]
        fails = sum(not r["ok"] for r in rs)
        meets = sum(r["ok"] and r["err_inf"] <= ACCURACY and r["err_2"] <= ACCURACY for r in rs)
        med = lambda v: pct(v, 0.5) if v else None  # noqa: E731
        print(
            f"| {key[0]} | {key[1]} | {key[2]} | {key[3]} | {len(rs)} | {fails} | {fmt_ms(med(times))} | "
            f"{fmt_ms(pct(times, 0.99) if times else None)} | {fmt_ms(max(times) if times else None)} | {fmt_ms(med(setups))} | {fmt_ms(med(walls))} | "
            f"{fmt_err(med(ei))} | {fmt_err(max(ei))} | {fmt_err(med(e2))} | {fmt_err(max(e2))} | {meets}/{len(rs)} |"
        )


# ----------------------------------------------------------------------------- main


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max-ticks", type=int, default=60, help="hard (solver) ticks compared per scenario (default 60)")
    ap.add_argument("--easy-ticks", type=int, default=20, help="fast-path ticks sampled per scenario (default 20)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS), help=f"comma-separated, of {list(SCENARIOS)}")
    ap.add_argument("--seconds", type=float, default=10.0, help="closed-loop length (default 10 s)")
    ap.add_argument("--n", type=int, default=250, help="horizon N (default 250)")
    ap.add_argument("--chain-repeats", type=int, default=5, help="runs of each warm chain (poise replay, daqp-model, osqp-warm); per-tick median (default 5)")
    ap.add_argument("--skip", default="", help="comma-separated solvers to skip (e.g. clarabel-condensed,osqp-warm)")
    ap.add_argument("--json", metavar="FILE", help="dump raw per-tick results to FILE")
    args = ap.parse_args(argv)
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    versions = {"python": platform.python_version()}
    for name in ["numpy", "scipy", "poise", *PEERS]:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = getattr(sys.modules.get(name), "__version__", "?")
    log(f"versions: {versions}")
    for name, why in MISSING.items():
        log(f"peer {name} unavailable, skipped: {why}")

    configs = []
    for c in CONFIGS:
        mod = c[0].split("-")[0]
        label = f"{c[0]}-{c[1]}" if c[0] == "clarabel" else c[0]
        if mod not in PEERS or c[0] in skip or label in skip:
            continue
        configs.append(c)

    rows = []
    meta = {"versions": versions, "missing": MISSING, "args": vars(args), "scenarios": {}}
    t_start = time.perf_counter()
    for scenario in [s.strip() for s in args.scenarios.split(",") if s.strip()]:
        impulses = SCENARIOS[scenario]
        log(f"scenario {scenario}: impulses {impulses}")
        ticks, sources = run_closed_loop(impulses, args.n, args.seconds, args.max_ticks, args.easy_ticks, log)
        form = SparseForm(ticks[0].stage)
        for tk in ticks:
            form.check_constant(tk.stage)
            tk.sparse_vec = form.vectors(tk.stage)
        compared = [tk for tk in ticks if tk.kind]
        if not compared:
            log("  no tick to compare")
            continue
        h0 = compared[0].cond["H"]
        g0 = compared[0].cond["G"]
        h_const = all(np.array_equal(tk.cond["H"], h0) for tk in compared)
        g_const = all(tk.cond["G"].shape == g0.shape and np.array_equal(tk.cond["G"], g0) for tk in compared)
        cform = CondensedForm(form, h0.shape[0])
        for tk in ticks:
            tk.cond_vec = cform.vectors(tk.stage)
        export_diff = {"H": float(np.abs(cform.H - h0).max() / np.abs(h0).max()), "f": 0.0, "C": 0.0, "l,u": 0.0, "rows_match": True}
        for tk in compared:
            tk.cond_two_sided = two_sided(tk.cond)
            f, l, u = tk.cond_vec
            export_diff["f"] = max(export_diff["f"], float(np.abs(f - tk.cond["f"]).max() / max(1e-300, np.abs(tk.cond["f"]).max())))
            C2, l2, u2 = tk.cond_two_sided
            if C2.shape != cform.C.shape:
                export_diff["rows_match"] = False
                continue
            export_diff["C"] = max(export_diff["C"], float(np.abs(C2 - cform.C).max() / np.abs(C2).max()))
            bl = np.isfinite(l) & np.isfinite(l2)
            bu = np.isfinite(u) & np.isfinite(u2)
            if not (np.array_equal(np.isfinite(l), np.isfinite(l2)) and np.array_equal(np.isfinite(u), np.isfinite(u2))):
                export_diff["rows_match"] = False
            export_diff["l,u"] = max(export_diff["l,u"], float(max(np.abs(l[bl] - l2[bl]).max(initial=0.0), np.abs(u[bu] - u2[bu]).max(initial=0.0))))
        smeta = {
            "sources": sources,
            "hard": sum(tk.kind == "hard" for tk in compared),
            "easy": sum(tk.kind == "easy" for tk in compared),
            "sparse": {"nz": form.nz, "eq": form.Aeq.shape[0], "ineq": form.C.shape[0], "nnz_P": int(form.P_triu.nnz), "nnz_A": int(form.Aeq.nnz + form.C.nnz)},
            "condensed": {"n": int(h0.shape[0]), "rows_one_sided": int(g0.shape[0]), "rows_two_sided": int(compared[0].cond_two_sided[0].shape[0]), "cond_H": float(np.linalg.cond(h0))},
            "H_constant_across_ticks": h_const,
            "G_constant_across_ticks": g_const,
            "numpy_condensing_vs_export": export_diff,
        }
        meta["scenarios"][scenario] = smeta
        log(f"  sparse form {smeta['sparse']}, condensed {smeta['condensed']}, H const {h_const}, G const {g_const}")

        # Reference solutions, and the build check: one solver (Clarabel, tol 1e-12) on both forms.
        tight = next(c[3] for c in CONFIGS if c[0] == "clarabel" and c[2] == "tol 1e-12")
        build_diffs, ref_vs_clarabel = [], []
        check_ticks = {tk.k for tk in [t for t in compared if t.kind == "hard"][:3] or compared[:3]}
        for tk in compared:
            ct = guarded(solve_clarabel_sparse, tk, tight, form) if "clarabel" in PEERS else None
            tk.ref = reference(tk, ct)
            if ct is not None and ct["x"] is not None and tk.ref is not None:
                ref_vs_clarabel.append(errors(ct["x"], tk.ref)[0])
            if "clarabel" in PEERS and tk.k in check_ticks:
                cc = guarded(solve_clarabel_condensed, tk, tight)
                if ct["x"] is not None and cc["x"] is not None:
                    build_diffs.append(errors(cc["x"], ct["x"])[0])
        kkt = [tk.ref_info for tk in compared if "kkt_stationarity" in tk.ref_info]
        smeta["reference"] = {
            "source": sorted({tk.ref_info.get("source", "none") for tk in compared}),
            "max_kkt_stationarity": max((k["kkt_stationarity"] for k in kkt), default=None),
            "max_kkt_primal_violation": max((k["kkt_primal_violation"] for k in kkt), default=None),
            "max_kkt_complementarity": max((k["kkt_complementarity"] for k in kkt), default=None),
            "min_multiplier": min((k["kkt_min_multiplier"] for k in kkt), default=None),
            "active_rows_hard_max": max((tk.ref_info.get("active", 0) for tk in compared if tk.kind == "hard"), default=0),
            "max_err_clarabel_tight_sparse_vs_ref": max(ref_vs_clarabel, default=None),
            "build_check_sparse_vs_condensed_clarabel_tight": build_diffs,
        }
        log(f"  reference: {smeta['reference']}")

        def record(tk, solver, formname, setname, timing, r):
            ei, e2 = errors(r["x"], tk.ref) if tk.ref is not None else (math.nan, math.nan)
            rows.append({
                "scenario": scenario, "kind": tk.kind, "tick": tk.k, "t": round(tk.t, 2), "solver": solver, "form": formname,
                "settings": setname, "timing": timing, "ok": bool(r["ok"]), "status": r["status"], "solve_s": r["solve_s"],
                "setup_s": r["setup_s"], "wall_s": r["wall_s"], "iters": r["iters"], "err_inf": ei, "err_2": e2,
                "uref_inf": float(np.abs(tk.ref).max()) if tk.ref is not None else None,
                "uref_2": float(np.linalg.norm(tk.ref)) if tk.ref is not None else None,
            })

        # poise itself: its tick time (Rust-side) and its plan against the reference.
        for tk in compared:
            c = tk.cmd
            r = result(np.asarray(c["inputs"]), c["status"] in ("solved", "fast_path"), f"{c['source']}/{c['status']}", c["solve_time_s"], math.nan, tk.step_wall_s, int(c["iterations"]))
            record(tk, "poise", "riccati", "default (fast_path)", "tick solve_time_s (Rust)", r)
            r2 = dict(r, solve_s=tk.step_wall_s)
            record(tk, "poise", "riccati", "default (fast_path)", "step() wall (Python)", r2)

        # poise as a warm chain too, timed as daqp-model is: a fresh controller replays
        # the recorded measurements and previews in a tight loop. In the closed loop
        # above each tick ran between the plant's Python steps and the QP exports
        # (~2.5 MB of dense condensed matrices on compared ticks), with cold caches. The
        # replay must give the very same plans: the controller is deterministic.
        class PoiseChain:
            def __init__(self):
                self.mpc = poise.Mpc("D", "cop", poise.Params(n=args.n), backend="riccati", fast_path=True)

            def step(self, tk: Tick):
                t0 = time.perf_counter()
                c = self.mpc.step(*tk.step_args)
                wall = time.perf_counter() - t0
                if tk.kind and not np.array_equal(np.asarray(c["inputs"]), np.asarray(tk.cmd["inputs"])):
                    raise SystemExit(f"poise replay differs from the closed loop at tick {tk.k}")
                return result(np.asarray(c["inputs"]), c["status"] in ("solved", "fast_path"), f"{c['source']}/{c['status']}", c["solve_time_s"], math.nan, wall, int(c["iterations"]))

        run_chain(PoiseChain, ticks, compared, args.chain_repeats, lambda tk, r: record(tk, "poise", "riccati", "default (fast_path)", "tick solve_time_s, replay chain (as daqp-model)", r))

        for solver, formname, setname, settings, timing in configs:
            t0 = time.perf_counter()
            if solver in ("osqp-warm", "daqp-model"):
                make = (lambda: OsqpWarm(form, settings)) if solver == "osqp-warm" else (lambda: DaqpChain(cform, settings))
                run_chain(make, ticks, compared, args.chain_repeats, lambda tk, r: record(tk, solver, formname, setname, timing, r))
            else:
                for j, tk in enumerate([compared[0], *compared]):
                    gc.collect()
                    if solver == "piqp":
                        r = guarded(solve_piqp, tk, settings, form)
                    elif solver == "osqp":
                        r = guarded(solve_osqp_cold, tk, settings, form)
                    elif solver == "clarabel" and formname == "sparse":
                        r = guarded(solve_clarabel_sparse, tk, settings, form)
                    elif solver == "clarabel":
                        r = guarded(solve_clarabel_condensed, tk, settings)
                    elif solver == "daqp":
                        r = guarded(solve_daqp, tk, settings, formname == "condensed 1-sided")
                    elif solver == "proxsuite":
                        r = guarded(solve_proxsuite, tk, settings)
                    else:
                        r = guarded(solve_quadprog, tk, settings)
                    if j > 0:  # call 0 is an untimed warm-up (first-call costs of the library)
                        record(tk, solver, formname, setname, timing, r)
            log(f"  {solver} {formname} {setname}: {time.perf_counter() - t0:.1f} s")

    elapsed = time.perf_counter() - t_start
    meta["elapsed_s"] = elapsed
    print("# Peer comparison: poise's per-tick QPs (walk-10s, D/COP, one axis)\n")
    print(f"versions: {', '.join(f'{k} {v}' for k, v in versions.items())}")
    if MISSING:
        print(f"unavailable peers (skipped): {', '.join(MISSING)}")
    for scenario, sm in meta["scenarios"].items():
        rf = sm["reference"]
        print(f"\n## {scenario} (impulses {SCENARIOS[scenario]})\n")
        print(f"- closed-loop sources: {sm['sources']}; compared {sm['hard']} hard (source == solver) and {sm['easy']} easy (fast-path) ticks")
        print(f"- sparse QP: {sm['sparse']['nz']} variables, {sm['sparse']['eq']} equalities, {sm['sparse']['ineq']} two-sided rows; condensed: {sm['condensed']['n']} variables, {sm['condensed']['rows_one_sided']} one-sided rows ({sm['condensed']['rows_two_sided']} two-sided), cond(H) = {sm['condensed']['cond_H']:.2e}; H constant across ticks: {sm['H_constant_across_ticks']}, G: {sm['G_constant_across_ticks']}")
        fe = lambda v: "—" if v is None else f"{v:.1e}"  # noqa: E731
        ed = sm["numpy_condensing_vs_export"]
        print(f"- numpy condensing of the stage QP vs poise's condensed export (relative, max over compared ticks): H {ed['H']:.1e}, f {ed['f']:.1e}, rows {ed['C']:.1e}, bounds {ed['l,u']:.1e} (abs), same rows: {ed['rows_match']}")
        print(f"- reference U_ref: {', '.join(rf['source'])}; KKT over the compared ticks: stationarity ≤ {fe(rf['max_kkt_stationarity'])} (relative), primal violation ≤ {fe(rf['max_kkt_primal_violation'])}, complementarity ≤ {fe(rf['max_kkt_complementarity'])}, min multiplier {fe(rf['min_multiplier'])}; up to {rf['active_rows_hard_max']} active rows on hard ticks")
        print(f"- Clarabel tol 1e-12 (sparse) vs U_ref: max err∞ {fe(rf['max_err_clarabel_tight_sparse_vs_ref'])}; build check, Clarabel tol 1e-12 sparse vs condensed on the first 3 hard ticks: err∞ {', '.join(f'{d:.1e}' for d in rf['build_check_sparse_vs_condensed_clarabel_tight']) or '—'}")
        un = [tk_norm for tk_norm in {(r["tick"], r["uref_2"]) for r in rows if r["scenario"] == scenario and r["kind"] == "easy" and r["uref_2"] is not None}]
        if un:
            lo_t = min(un, key=lambda v: v[1])
            print(f"- ‖U_ref‖₂ on easy ticks: {min(v[1] for v in un):.2g} (tick {lo_t[0]}) … {max(v[1] for v in un):.2g}: err2 is large wherever ‖U_ref‖₂ is small (standing still after the walk)")
        table(rows, "hard", scenario, log)
        table(rows, "easy", scenario, log)
    print(
        "\nmedian/p99/max ms: the time named in 'time measured' (the solver's own report where it has one);"
        " setup: the solver's reported setup (for warm chains: update); wall: perf_counter around the whole"
        " Python call (setup + solve, or update + solve; poise: step()). err∞ = ‖U − U_ref‖∞ / max(1, ‖U_ref‖∞),"
        " err2 = ‖U − U_ref‖₂ / ‖U_ref‖₂; 'meets 1e-6': reported success and both errors ≤ 1e-6."
        " p99 is nearest-rank (with < 100 ticks it is the max)."
    )
    print(f"total run time {elapsed:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "rows": rows}, fh, indent=1, default=float)
        log(f"raw results: {args.json}")


if __name__ == "__main__":
    main()
