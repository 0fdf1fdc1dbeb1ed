"""Stability map, trigonometric-variant resonances and constraint drift of the index-reduced ODE.

    python analysis/benchmarks/stability_map.py --out DIR [--quick] [--parts map,resonance,drift]

map        For N = 10 .. 1e4 modes (uniform grid on 0 < k <= 15, the coarsening start: n = 0,
           at rest, uniform spectrum) and each method, a ladder of step sizes h*omega_max
           (omega_max = 15^2.5) integrated to t = 1 (139 periods of the stiffest mode) in 10
           calls. A step size passes when the run finishes, stays finite, keeps the relative
           (A2) residual <= 1e-8 after every call and keeps the energy (conserved for n = 0)
           within 50 % of E(0) (bounded; a symplectic method's energy error at large h omega is
           O((h omega)^2), not growth). Reported: the largest passing h*omega_max below the first
           failing one, and (for the non-monotone trigonometric variants) every passing value
           beyond. The explicit peers (scipy DOP853, RK45 on the index-reduced ODE, with and
           without Baumgarte) run with a fixed step (first_step = max_step = h, tolerances so
           loose that no step is rejected), which is their linear stability limit; the implicit
           peers are A-stable (accuracy, not stability, limits their step) and are left out;
           the explicit peers only up to N = 1000 (each ladder point costs minutes beyond).
resonance  The trigonometric flavours (trig.advance, advance_ref, advance_filtered,
           advance_composed) on a fine scan of h*omega_max in [0.2, 12] for N = 30 and N = 1500,
           from the developed state at t = 1 to t = 3: error of a(3) against a Suzuki reference,
           energy error, failures (the summary counts a step bad when it fails or the energy
           error exceeds 1e-2: for N = 30 the dynamics is so sensitive that the error of a(3)
           is O(1) at every step size, while the energy stays good); the steps where a mode has Omega_j h = m pi are marked (for
           N = 30 the top modes; for N = 1500 they are dense above pi), and m pi / 2.
drift      The index-reduced ODE with DOP853 at several rtol, with and without Baumgarte, on the
           coarsening set-up with N = 1500 to t = 10: the relative (A2) residual |g(t)|/C against t
           (and RATTLE's for comparison).

Writes DIR/stability_map.csv, DIR/trig_resonance.csv, DIR/constraint_drift.csv and a PNG each.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from coarsen.engine import diagnostics as dg  # noqa: E402
from coarsen.engine.kernels import rattle, trig  # noqa: E402
from coarsen.reference.kernels import compose_rattle as compose, trig_extra  # noqa: E402
from coarsen.engine.modes import initial  # noqa: E402
from coarsen.engine.modes.constraint import Constraint  # noqa: E402
from coarsen.engine.modes.grid import ModeArrays, ModeGrid  # noqa: E402

import peers  # noqa: E402  (same folder: the problem set-up and the peer solvers)
import work_precision as wp  # noqa: E402  (same folder)

KMAX = 15.0
KERNELS = {"rattle": rattle.advance, "trig": trig.advance, "trig_ref": trig_extra.advance_ref,
           "trig_filt": trig_extra.advance_filtered, "trig_comp": trig.advance_composed,
           "suzuki": compose.advance,
           "yoshida": compose.advance_yoshida}
MONOTONE = {"rattle", "suzuki", "yoshida", "dop853", "dop853_bg", "rk45", "rk45_bg"}


def problem(N, t_end=1.0, n=0.0):
    grid = ModeGrid.uniform(KMAX / N, KMAX)
    con = Constraint(n=n)
    t0 = 0.0 if n == 0 else 0.1
    a = initial.uniform(grid, KMAX)
    v = np.zeros_like(a) if n == 0 else a * con.rate(t0) / (2 * con.value(t0))
    a, v = initial.project(grid, a, v, con, t0)
    P0 = dg.multiplier_index_reduced(grid, a, v, con, t0)
    return peers.Problem(f"N={N}", grid, ModeArrays.of(grid), con, t0, t_end, a, v, P0)


def kernel_trial(method, prob, hw, calls=10):
    """(ok, max (A2) residual, energy ratio, reason, a)."""
    kern = KERNELS[method]
    nsteps = int(math.ceil((prob.t1 - prob.t0) * KMAX ** 2.5 / hw))
    h = (prob.t1 - prob.t0) / nsteps
    a = prob.a0.copy()
    v = prob.v0.copy()
    c = prob.coef
    out = np.zeros(rattle.N_OUT)
    E0 = dg.energy(prob.grid, a, v)
    P = prob.P0
    done = 0
    worst = 0.0
    per = max(1, nsteps // calls)
    while done < nsteps:
        m = min(per, nsteps - done)
        kern(a, v, c.k3, c.k5, c.q2, c.q5, h, prob.t0 + done * h, m, prob.con.c0, prob.con.n, P,
             out)
        if out[0] != 0:
            return False, worst, math.nan, f"status {int(out[0])} at t={out[6]:.3g}", a
        P = out[2]
        done += m
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(v))):
            return False, worst, math.nan, "non-finite", a
        worst = max(worst, dg.constraint_residual(prob.grid, a, prob.con.value(prob.t0 + done * h)))
    E = dg.energy(prob.grid, a, v)
    ratio = E / E0
    if worst > 1e-8:
        return False, worst, ratio, "(A2) > 1e-8", a
    if not abs(ratio - 1) < 0.5:
        return False, worst, ratio, f"energy ratio {ratio:.3g}", a
    return True, worst, ratio, "", a


def ivp_trial(method, prob, hw, calls=10):
    from scipy.integrate import solve_ivp
    scheme = {"dop853": "DOP853", "rk45": "RK45"}[method.split("_")[0]]
    h = hw / KMAX ** 2.5
    f, _, ncall = peers.ode_functions(prob, method.endswith("_bg"), time.process_time() + 120)
    N = prob.grid.size
    y0 = np.concatenate([prob.a0, prob.v0])
    ts = np.linspace(prob.t0, prob.t1, calls + 1)[1:]
    try:
        with np.errstate(all="ignore"):
            sol = solve_ivp(f, (prob.t0, prob.t1), y0, method=scheme, rtol=1e3, atol=1e30,
                            first_step=h, max_step=h, t_eval=ts)
    except peers.Timeout:
        return False, math.nan, math.nan, "timeout", None
    if not sol.success or sol.y.shape[1] < ts.size or not np.all(np.isfinite(sol.y)):
        return False, math.nan, math.nan, "diverged", None
    worst = max(dg.constraint_residual(prob.grid, sol.y[:N, i], prob.con.value(ts[i]))
                for i in range(ts.size))
    E0 = dg.energy(prob.grid, prob.a0, prob.v0)
    ratio = dg.energy(prob.grid, sol.y[:N, -1], sol.y[N:, -1]) / E0
    if not abs(ratio - 1) < 0.5:
        return False, worst, ratio, f"energy ratio {ratio:.3g}", None
    if worst > 1e-8:
        return True, worst, ratio, "(A2) > 1e-8", None  # stable, but the constraint drifted
    return True, worst, ratio, "", None


def stability_map(out, quick):
    sizes = [10, 30, 100, 300, 1000] if quick else [10, 30, 100, 300, 1000, 3000, 10000]
    ladder = np.round(np.geomspace(0.25, 24.0, 31 if quick else 41), 4)
    ladder_ivp = np.round(np.geomspace(0.1, 8.0, 13 if quick else 15), 4)
    ivp_max_n = 1000  # fixed-step scipy at N = 1e4 costs minutes per ladder point here
    methods = list(KERNELS) + ["dop853", "dop853_bg", "rk45", "rk45_bg"]
    rows = []
    for N in sizes:
        prob = problem(N)
        for m in methods:
            if m not in KERNELS and N > ivp_max_n:
                continue
            unstable = False
            for hw in (ladder if m in KERNELS else ladder_ivp):
                if m in MONOTONE and unstable:
                    break
                if m in KERNELS:
                    ok, res, er, why, _ = kernel_trial(m, prob, hw)
                    stable = ok or why == "(A2) > 1e-8"
                else:
                    stable, res, er, why, _ = ivp_trial(m, prob, hw)
                    ok = stable and why == ""
                rows.append(dict(method=m, N=N, h_omega=hw, stable=stable, a2_ok=ok,
                                 a2_residual=res, energy_ratio=er, reason=why))
                if not stable:
                    unstable = True
        print(f"  map N={N} done", flush=True)
    with open(out / "stability_map.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = ["largest h*omega_max passing (stable, (A2) <= 1e-8, energy bounded) below the first "
             "failure; [stable-only limit if different]; later passing windows"]
    lines.append(f"{'method':11s} " + " ".join(f"{'N=' + str(N):>14s}" for N in sizes))
    table = {}
    for m in methods:
        cells = []
        for N in sizes:
            rs = [r for r in rows if r["method"] == m and r["N"] == N]
            if not rs:
                table[(m, N)] = (math.nan, math.nan, [])
                cells.append(f"{'-':>14s}")
                continue
            best = 0.0
            best_stable = 0.0
            failed = False
            failed_s = False
            later = []
            for r in rs:
                if not failed and r["a2_ok"]:
                    best = r["h_omega"]
                elif r["a2_ok"]:
                    later.append(r["h_omega"])
                else:
                    failed = True
                if not failed_s and r["stable"]:
                    best_stable = r["h_omega"]
                elif not r["stable"]:
                    failed_s = True
            table[(m, N)] = (best, best_stable, later)
            cell = f"{best:g}" + (f" [{best_stable:g}]" if best_stable != best else "")
            if later:
                cell += f" +{len(later)}w"
            cells.append(f"{cell:>14s}")
        lines.append(f"{m:11s} " + " ".join(cells))
    lines.append("(+Kw: K more passing ladder values above the first failure; see stability_map.csv)")
    text = "\n".join(lines)
    (out / "stability_map.txt").write_text(text + "\n")
    print(text)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5))
    for m in methods:
        ax.semilogx(sizes, [table[(m, N)][0] for N in sizes], marker="o", label=m,
                    ls="-" if m in KERNELS else "--")
    ax.set_xlabel("modes N (k <= 15)")
    ax.set_ylabel("largest h omega_max: stable and (A2) <= 1e-8 to t = 1")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=110)


def resonance(out, quick):
    """Scan h*omega_max for the trigonometric flavours from a developed state: the reference
    (Suzuki, h omega = 0.05) at t = 1, where P ~ -1.4 is small against k^2 of the stiff modes
    (the impulse method's resonance picture applies), integrated to t = 3; energy (conserved)
    and error of a(3) against the reference, and failures. From t = 0 instead, the early
    P ~ -170 makes every method fail at large h before any resonance shows (see the map)."""
    rows = []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    methods = ("trig", "trig_ref", "trig_filt", "trig_comp")
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), squeeze=False)
    for row, N in enumerate((30, 1500)):
        prob0 = problem(N)
        a1, v1, _ = wp.run_kernel("suzuki", peers.Problem(prob0.name, prob0.grid, prob0.coef,
                                                       prob0.con, 0.0, 1.0, prob0.a0, prob0.v0,
                                                       prob0.P0), 0.05)
        P1 = dg.multiplier_index_reduced(prob0.grid, a1, v1, prob0.con, 1.0)
        prob = peers.Problem(f"N={N}", prob0.grid, prob0.coef, prob0.con, 1.0, 3.0, a1, v1, P1)
        ref = wp.run_kernel("suzuki", prob, 0.05)[0]
        E0 = dg.energy(prob.grid, a1, v1)
        scan = np.round(np.linspace(0.2, 12.0, 119 if quick else 473), 4)
        for m in methods:
            errs, ens = [], []
            for hw in scan:
                ok, res, er, why, a = kernel_trial(m, prob, hw, calls=1)
                fin = why == "" or why.startswith("energy")
                err = float(np.linalg.norm(a - ref) / np.linalg.norm(ref)) if fin else math.inf
                ee = abs(er - 1.0) if fin else math.inf
                rows.append(dict(method=m, N=N, h_omega=hw, ok=ok, spectrum_error=err,
                                 energy_error=ee, a2_residual=res, reason=why))
                errs.append(err)
                ens.append(ee)
            for col, vals in ((0, errs), (1, ens)):
                ax = axes[row, col]
                e = np.array(vals)
                f = np.isfinite(e)
                line, = ax.semilogy(scan[f], np.maximum(e[f], 1e-16), lw=0.8, label=m)
                ax.scatter(scan[~f], np.full((~f).sum(), 1e2), marker="x", s=14, color=line.get_color())
        k = prob.grid.k
        for col in (0, 1):
            ax = axes[row, col]
            if N == 30:
                for j in range(N - 4, N):
                    for mm in range(1, 8):
                        x = mm * math.pi * (KMAX / k[j]) ** 2.5
                        if x < 12:
                            ax.axvline(x, color="grey", lw=0.5, alpha=0.5)
            for mm in range(1, 4):
                ax.axvline(mm * math.pi, color="k", lw=0.8, ls=":")
                ax.axvline(mm * math.pi / 2, color="r", lw=0.5, ls=":")
            ax.set_xlabel("h omega_max")
            ax.set_ylabel(["relative error of a(3)", "|E(3)/E(1) - 1|"][col])
            ax.set_title(f"N = {N}, t = 1 -> 3 (x = failure; black: m pi, red: m pi/2"
                         + ("; grey: Omega_j h = m pi, top 4 modes)" if N == 30 else ")"), fontsize=8)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        print(f"  resonance N={N} done", flush=True)
    fig.tight_layout()
    fig.savefig(out / "trig_resonance.png", dpi=110)
    with open(out / "trig_resonance.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = []
    for N in (30, 1500):
        for m in methods:
            rs = [r for r in rows if r["N"] == N and r["method"] == m]
            bad = [r["h_omega"] for r in rs if not r["energy_error"] < 1e-2]
            lines.append(f"N={N:5d} {m:10s} energy error >= 1e-2 or failed at {len(bad)} of {len(rs)} "
                         f"points, first at {bad[0] if bad else 'none'}; windows: {_windows(bad, rs)}")
    (out / "trig_resonance.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _windows(bad, rs):
    """Contiguous runs of bad scan points as 'lo-hi' strings."""
    hs = [r["h_omega"] for r in rs]
    badset = set(bad)
    runs = []
    cur = None
    for h in hs:
        if h in badset:
            cur = [h, h] if cur is None else [cur[0], h]
        elif cur is not None:
            runs.append(cur)
            cur = None
    if cur is not None:
        runs.append(cur)
    return ", ".join(f"{lo:g}-{hi:g}" if lo != hi else f"{lo:g}" for lo, hi in runs[:25]) + (
        " ..." if len(runs) > 25 else "")


def drift(out, quick):
    from scipy.integrate import solve_ivp
    N = 1500
    prob = problem(N, t_end=10.0)
    ts = np.geomspace(1e-3, 10.0, 60)
    rows = []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5))
    rtols = [1e-6, 1e-9] if quick else [1e-5, 1e-7, 1e-9, 1e-11]
    for bg in (False, True):
        for rtol in rtols:
            f, _, ncall = peers.ode_functions(prob, bg, time.process_time() + 600)
            atol = prob.atol(rtol)
            t = time.perf_counter()
            sol = solve_ivp(f, (0.0, 10.0), np.concatenate([prob.a0, prob.v0]), method="DOP853",
                            rtol=rtol, atol=atol, t_eval=ts)
            sec = time.perf_counter() - t
            res = [dg.constraint_residual(prob.grid, sol.y[:N, i], 1.0) for i in range(sol.t.size)]
            name = f"DOP853{' + Baumgarte' if bg else ''} rtol={rtol:g}"
            for tt, r in zip(sol.t, res):
                rows.append(dict(method=name, t=tt, a2_residual=r))
            ax.loglog(sol.t, np.maximum(res, 1e-17), label=f"{name} ({sec:.1f} s)",
                      ls="--" if bg else "-")
            print(f"  drift {name}: residual at t=10 {res[-1]:.2e}, {sec:.1f} s", flush=True)
    # RATTLE for comparison, in the same 60 calls
    a = prob.a0.copy()
    v = prob.v0.copy()
    c = prob.coef
    out_k = np.zeros(rattle.N_OUT)
    h = 0.35 / KMAX ** 2.5
    tcur = 0.0
    P = prob.P0
    res = []
    step = 0
    for tt in ts:
        m = int(round(tt / h)) - step
        if m > 0:
            rattle.advance(a, v, c.k3, c.k5, c.q2, c.q5, h, step * h, m, 1.0, 0.0, P, out_k)
            P = out_k[2]
            step += m
        res.append(dg.constraint_residual(prob.grid, a, 1.0))
        rows.append(dict(method="rattle h_omega=0.35", t=step * h, a2_residual=res[-1]))
    ax.loglog(ts, np.maximum(res, 1e-17), "k", label="RATTLE h omega=0.35")
    ax.set_xlabel("t")
    ax.set_ylabel("|sum w k^2 a^2 - C| / C")
    ax.set_title(f"constraint drift of the index-reduced ODE (coarsening, N = {N})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "constraint_drift.png", dpi=110)
    with open(out / "constraint_drift.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--parts", default="map,resonance,drift")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    for part in args.parts.split(","):
        {"map": stability_map, "resonance": resonance, "drift": drift}[part](out, args.quick)
    print(f"total {time.perf_counter() - t:.0f} s")


if __name__ == "__main__":
    main()
