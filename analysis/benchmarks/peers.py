"""The peers of the work-precision study: the solvers a user would otherwise pick for the mode
system (A1)-(A2), on the same problem as the engine (analysis/benchmarks/work_precision.py,
analysis/benchmarks/stability_map.py).

One problem set-up (``Problem``, ``load_problem``: a config of runs/, its projected start),
two formulations of it, one driver (``run(method, problem, rtol, cap) -> (a, a', info)``):

  ODE  y = (a, a') with the index-reduced multiplier
           P(a, a', t) = (sum q2 v^2 - sum w k^7 a^2 - C''/2 + alpha g' + beta^2 g / 2) / sum w k^5 a^2
       where g = sum q2 a^2 - C; alpha = beta = 0 is plain index reduction, alpha = beta = 10
       Baumgarte stabilisation g'' + 2 alpha g' + beta^2 g = 0 (critically damped at rate 10),
       the "_bg" peers (``ode_functions``: right-hand side and sparse Jacobian).
  DAE  y = (a, a', P), index 1: the ODE's P as an algebraic equation (with Baumgarte),
       residual and its exact analytic Jacobian (arrowhead: 7N + 1 non-zeros).

PEERS, method name -> solver:

  dop853, dop853_bg, rk45, rk45_bg   scipy solve_ivp (explicit) on the ODE
  radau_bg, bdf_bg (radau, bdf)      scipy's implicit solvers on the ODE with an analytic *sparse*
                                     Jacobian: the exact one is diagonal 2x2 blocks plus a rank-one
                                     (dense) term through P; a dense 2N x 2N Jacobian (N = 6000)
                                     does not fit in a sensible budget, so the rank-one term is
                                     dropped (scipy accepts an approximate Jacobian: it only slows
                                     Newton's convergence)
  ida_bg                             SUNDIALS IDA (scikit-sundae, the ``peers`` extra) on the DAE,
                                     sparse direct solver (SuperLU_MT, its default of 1 thread),
                                     stepped one internal step at a time

A new peer is one entry of PEERS: a ``ScipyPeer(scheme, baumgarte)``, or an object with
``solve(problem, rtol, cap) -> (a, a', info)`` (``info``: steps, nfev) and ``requires`` (the
module it needs, or None).

The right-hand sides and residuals are numba-compiled single passes over the modes (the fastest
a competent user would write). atol is rtol x 1e-2 x the scale of each component (``Problem.atol``:
max |a0|, max |a0| omega_max, max(|P0|, 1)). A run that does not reach t1 (a solver giving up,
non-finite values, the CPU-time cap) raises ``Failure`` with the reason; a right-hand side past
its CPU deadline raises ``Timeout``.
"""

from __future__ import annotations

import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from coarsen.config import parse_config
from coarsen.engine.modes.grid import ModeArrays
from coarsen.workflow.problem import build_constraint, build_grid, build_state

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = {"coarsening": ROOT / "runs" / "paper_coarsening.toml",
           "experiment": ROOT / "runs" / "paper_experiment.toml"}
ALPHA = 10.0
BETA = 10.0
"""Baumgarte's g'' + 2 ALPHA g' + BETA^2 g = 0 for the "_bg" peers."""


class Failure(Exception):
    """A run that did not reach t1; the message is the reason."""


class Timeout(Exception):
    """Raised by a right-hand side called past its CPU-time deadline."""


# ---------------------------------------------------------------- the problem

@dataclass
class Problem:
    """The mode system on one grid from a projected start (a0, v0, P0) at t0 to t1."""

    name: str
    grid: object
    coef: ModeArrays
    con: object
    t0: float
    t1: float
    a0: np.ndarray
    v0: np.ndarray
    P0: float
    k_cut: float = 15.0
    velocity: str = "rest"

    @property
    def q7(self) -> np.ndarray:
        """w k^7, the weight of the sum w k^7 a^2 in P."""
        return self.coef.q5 * self.grid.k * self.grid.k

    def atol(self, rtol: float, multiplier: bool = False) -> np.ndarray:
        """Absolute tolerances for y = (a, a'[, P]): rtol x 1e-2 x max |a0|, x omega_max for a',
        x max(|P0|, 1) for P."""
        N = self.grid.size
        sa = float(np.max(np.abs(self.a0)))
        parts = [np.full(N, 1e-2 * rtol * sa), np.full(N, 1e-2 * rtol * sa * self.grid.k_max ** 2.5)]
        if multiplier:
            parts.append([1e-2 * rtol * max(abs(self.P0), 1.0)])
        return np.concatenate(parts)


def load_problem(name: str, t_end: float, dk: float | None = None) -> Problem:
    """The problem of the config CONFIGS[name] to t_end (optionally on another spacing dk)."""
    data = tomllib.loads(CONFIGS[name].read_text())
    data["time"]["t_end"] = t_end
    if dk is not None:
        data["grid"]["dk"] = dk
    cfg = parse_config(data)
    st = build_state(cfg)
    grid = build_grid(cfg)
    return Problem(name, grid, ModeArrays.of(grid), build_constraint(cfg), cfg.time.t0, t_end,
                   st.a.copy(), st.v.copy(), st.P, cfg.initial.k_cut, cfg.initial.velocity)


# ---------------------------------------------------------------- the sums both formulations use

@nb.njit(cache=True, fastmath={"contract"})
def _sums(y, q2, q5, q7):
    """(sum q2 v^2, sum q7 a^2, sum q5 a^2, sum q2 a^2, sum q2 a v) for y = (a, v, ...)."""
    N = q2.size
    svv = 0.0
    s7 = 0.0
    s5 = 0.0
    s2 = 0.0
    sav = 0.0
    for j in range(N):
        a = y[j]
        v = y[N + j]
        a2 = a * a
        svv += q2[j] * v * v
        s7 += q7[j] * a2
        s5 += q5[j] * a2
        s2 += q2[j] * a2
        sav += q2[j] * a * v
    return svv, s7, s5, s2, sav


@nb.njit(cache=True, fastmath={"contract"})
def _law(t, c0, n):
    """C(t) = c0 t^n and its first two derivatives."""
    if n == 0.0:
        return c0, 0.0, 0.0
    return c0 * t ** n, n * c0 * t ** (n - 1.0), n * (n - 1.0) * c0 * t ** (n - 2.0)


@nb.njit(cache=True, fastmath={"contract"})
def _numerator(t, y, q2, q5, q7, c0, n, alpha, beta):
    """(R, s5): P = R / s5, R = sum q2 v^2 - sum q7 a^2 - C''/2 + alpha g' + beta^2 g / 2."""
    svv, s7, s5, s2, sav = _sums(y, q2, q5, q7)
    C, Cp, Cpp = _law(t, c0, n)
    R = svv - s7 - 0.5 * Cpp + alpha * (2.0 * sav - Cp) + 0.5 * beta * beta * (s2 - C)
    return R, s5


# ---------------------------------------------------------------- ODE y = (a, a')

@nb.njit(cache=True, fastmath={"contract"})
def _ode_rhs(t, y, k3, k5, q2, q5, q7, c0, n, alpha, beta, out):
    N = k3.size
    R, s5 = _numerator(t, y, q2, q5, q7, c0, n, alpha, beta)
    P = R / s5
    for j in range(N):
        out[j] = y[N + j]
        out[N + j] = -(k5[j] + P * k3[j]) * y[j]
    return P


def ode_functions(prob: Problem, baumgarte: bool, deadline: float):
    """(f(t, y), jac(t, y), ncall): the right-hand side (raising ``Timeout`` past the CPU-time
    ``deadline``, checked every 64 calls), its sparse Jacobian without the rank-one term, and
    a one-element list counting the calls of f."""
    c = prob.coef
    q7 = prob.q7
    al, be = (ALPHA, BETA) if baumgarte else (0.0, 0.0)
    c0, n = prob.con.c0, prob.con.n
    N = prob.grid.size
    ncall = [0]

    def f(t, y):
        ncall[0] += 1
        if (ncall[0] & 63) == 0 and time.process_time() > deadline:
            raise Timeout()
        out = np.empty(2 * N)
        _ode_rhs(t, y, c.k3, c.k5, c.q2, c.q5, q7, c0, n, al, be, out)
        return out

    import scipy.sparse as sp
    rows = np.concatenate([np.arange(N), np.arange(N, 2 * N)])
    cols = np.concatenate([np.arange(N, 2 * N), np.arange(N)])
    tmp = np.empty(2 * N)

    def jac(t, y):
        P = _ode_rhs(t, y, c.k3, c.k5, c.q2, c.q5, q7, c0, n, al, be, tmp)
        vals = np.concatenate([np.ones(N), -(c.k5 + P * c.k3)])
        return sp.csc_matrix((vals, (rows, cols)), shape=(2 * N, 2 * N))

    return f, jac, ncall


@dataclass(frozen=True)
class ScipyPeer:
    """scipy.integrate.solve_ivp with ``scheme`` on the ODE (Baumgarte-stabilised or not);
    the implicit schemes get the sparse Jacobian."""

    scheme: str
    baumgarte: bool
    requires = None

    def solve(self, prob: Problem, rtol: float, cap: float):
        from scipy.integrate import solve_ivp
        deadline = time.process_time() + cap
        f, jac, ncall = ode_functions(prob, self.baumgarte, deadline)
        N = prob.grid.size
        kw = {"jac": jac} if self.scheme in ("Radau", "BDF") else {}
        try:
            sol = solve_ivp(f, (prob.t0, prob.t1), np.concatenate([prob.a0, prob.v0]),
                            method=self.scheme, rtol=rtol, atol=prob.atol(rtol),
                            t_eval=[prob.t1], **kw)
        except Timeout:
            raise Failure(f"cap {cap:.0f} CPU-s reached ({ncall[0]} RHS calls)") from None
        if not sol.success or sol.y.shape[1] == 0:
            raise Failure(f"solver gave up: {sol.message}")
        y = sol.y[:, -1]
        if not np.all(np.isfinite(y)):
            raise Failure("non-finite")
        return y[:N], y[N:], {"steps": int(sol.t.size), "nfev": int(sol.nfev)}


# ---------------------------------------------------------------- DAE y = (a, a', P)

@nb.njit(cache=True, fastmath={"contract"})
def _dae_res(t, y, yp, k3, k5, q2, q5, q7, c0, n, alpha, beta, res):
    N = k3.size
    P = y[2 * N]
    for j in range(N):
        res[j] = yp[j] - y[N + j]
        res[N + j] = yp[N + j] + (k5[j] + P * k3[j]) * y[j]
    R, s5 = _numerator(t, y, q2, q5, q7, c0, n, alpha, beta)
    res[2 * N] = P - R / s5


@nb.njit(cache=True, fastmath={"contract"})
def _dae_jac_values(t, y, cj, k3, k5, q2, q5, q7, c0, n, alpha, beta, vals):
    """Values in the COO order of ``_dae_pattern``."""
    N = k3.size
    P = y[2 * N]
    R, s5 = _numerator(t, y, q2, q5, q7, c0, n, alpha, beta)
    i = 0
    for j in range(N):  # d res_a / d a = cj, d res_a / d v = -1
        vals[i] = cj
        vals[i + 1] = -1.0
        i += 2
    for j in range(N):  # d res_v / d a, d res_v / d v, d res_v / d P
        vals[i] = k5[j] + P * k3[j]
        vals[i + 1] = cj
        vals[i + 2] = k3[j] * y[j]
        i += 3
    for j in range(N):  # last row: -d(R / s5)/d a_j, -d(R / s5)/d v_j
        a = y[j]
        v = y[N + j]
        dRa = -2.0 * q7[j] * a + 2.0 * alpha * q2[j] * v + beta * beta * q2[j] * a
        dRv = 2.0 * q2[j] * v + 2.0 * alpha * q2[j] * a
        vals[i] = -(dRa / s5 - R / (s5 * s5) * 2.0 * q5[j] * a)
        vals[i + 1] = -dRv / s5
        i += 2
    vals[i] = 1.0


def _dae_pattern(N):
    r = []
    cc = []
    ia = np.arange(N)
    r += [ia, ia]
    cc += [ia, N + ia]
    r += [N + ia, N + ia, N + ia]
    cc += [ia, N + ia, np.full(N, 2 * N)]
    last = np.full(N, 2 * N)
    r += [last, last]
    cc += [ia, N + ia]
    # interleave to match the value order of _dae_jac_values
    rows = np.concatenate([np.stack([r[0], r[1]], 1).ravel(), np.stack([r[2], r[3], r[4]], 1).ravel(),
                           np.stack([r[5], r[6]], 1).ravel(), [2 * N]])
    cols = np.concatenate([np.stack([cc[0], cc[1]], 1).ravel(),
                           np.stack([cc[2], cc[3], cc[4]], 1).ravel(),
                           np.stack([cc[5], cc[6]], 1).ravel(), [2 * N]])
    return rows, cols


class IdaPeer:
    """SUNDIALS IDA (scikit-sundae) on the Baumgarte DAE with the exact sparse Jacobian."""

    requires = "sksundae"

    def solve(self, prob: Problem, rtol: float, cap: float):
        import scipy.sparse as sp
        from sksundae.ida import IDA
        c = prob.coef
        q7 = prob.q7
        N = prob.grid.size
        c0, n = prob.con.c0, prob.con.n
        rows, cols = _dae_pattern(N)
        coo = sp.coo_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)),
                            shape=(2 * N + 1, 2 * N + 1))
        csc = coo.tocsc()
        csc.sort_indices()
        perm = (csc.data - 1).astype(np.int64)  # CSC position -> COO index
        pattern = sp.csc_matrix((np.ones(rows.size), csc.indices, csc.indptr), shape=csc.shape)
        vals = np.empty(rows.size)
        deadline = time.process_time() + cap
        ncall = [0]

        def resfn(t, y, yp, res):
            ncall[0] += 1
            _dae_res(t, y, yp, c.k3, c.k5, c.q2, c.q5, q7, c0, n, ALPHA, BETA, res)

        def jacfn(t, y, yp, res, cj, JJ):
            _dae_jac_values(t, y, cj, c.k3, c.k5, c.q2, c.q5, q7, c0, n, ALPHA, BETA, vals)
            JJ[:] = vals[perm]

        y0 = np.concatenate([prob.a0, prob.v0, [prob.P0]])
        yp0 = np.concatenate([prob.v0, -(c.k5 + prob.P0 * c.k3) * prob.a0, [0.0]])
        import warnings
        warnings.filterwarnings("ignore", message="Custom sparse Jacobian approximation")
        solver = IDA(resfn, jacfn=jacfn, sparsity=pattern, linsolver="sparse", rtol=rtol,
                     atol=prob.atol(rtol, multiplier=True), algebraic_idx=[2 * N],
                     max_num_steps=10 ** 7)
        # step by step (solve() with a 2-point span would store every internal step: GBs here),
        # checking the CPU-time cap between steps
        sol = solver.init_step(prob.t0, y0, yp0)
        steps = 0
        while True:
            sol = solver.step(prob.t1, method="onestep", tstop=prob.t1)
            steps += 1
            if not sol.success:
                raise Failure(f"IDA gave up at t={float(np.ravel(sol.t)[-1]):.4g}: {sol.message}")
            if float(np.ravel(sol.t)[-1]) >= prob.t1 * (1 - 1e-14) + 1e-300:
                break
            if time.process_time() > deadline:
                raise Failure(f"cap {cap:.0f} CPU-s reached at t={float(np.ravel(sol.t)[-1]):.4g} "
                              f"({steps} steps)")
        y = np.asarray(sol.y).reshape(-1)[-(2 * N + 1):]
        if not np.all(np.isfinite(y)):
            raise Failure("non-finite")
        return y[:N], y[N:2 * N], {"steps": steps, "nfev": ncall[0]}


# ---------------------------------------------------------------- the peers and their driver

PEERS = {
    **{f"{name}{'_bg' if bg else ''}": ScipyPeer(scheme, bg)
       for name, scheme in (("dop853", "DOP853"), ("rk45", "RK45"), ("radau", "Radau"), ("bdf", "BDF"))
       for bg in (False, True)},
    "ida_bg": IdaPeer(),
}


def unavailable(method: str) -> str | None:
    """Why the peer ``method`` cannot run here (the package it needs is not installed), or None."""
    need = PEERS[method].requires
    if need is None:
        return None
    import importlib.util
    if importlib.util.find_spec(need) is None:
        return {"sksundae": "scikit-sundae"}.get(need, need) + " not installed"
    return None


def run(method: str, prob: Problem, rtol: float, cap: float):
    """(a(t1), a'(t1), info) of the peer ``method`` at tolerance rtol, within ``cap`` CPU
    seconds; ``Failure`` with the reason otherwise."""
    return PEERS[method].solve(prob, rtol, cap)
