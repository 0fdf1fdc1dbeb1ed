"""Issue 3 study: remeshed runs of the paper set-up against brute force, and late-time sensitivity.

Subcommands (outputs under /work/remesh_out by default):

    python analysis/remesh_study.py brute --dk 3200 --t-end 1000 [--n 0]
        brute-force reference on the uniform engine grid dk = 1/DK (k <= 15), densely sampled P, k*
    python analysis/remesh_study.py remeshed --t-end 1000 [--treatment adiabatic] [--n 0] [...]
    python analysis/remesh_study.py compare
        k* and running-mean P of every remeshed run against the references at t = 10, 100, 300, 1000
    python analysis/remesh_study.py late
        the late-time sensitivity table k* t^(2/5), P t^(4/5) at t = 1e4 .. 1e10 and wall time per decade
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

OUT = Path("/work/remesh_out")
CHECK_TIMES = (10.0, 100.0, 300.0, 1000.0)


def sample_times(t_first, t_end, per_decade):
    from coarsen.schedule import log_times
    return log_times(t_first, t_end, per_decade)


def paper_state(dk, n=0.0, k_cut=15.0, t0=None):
    """The paper set-up (n = 0: rest; n = 3/2: uniform amplitude and consistent velocity from t0)."""
    from coarsen.modes import initial
    from coarsen.modes.constraint import Constraint
    from coarsen.modes.grid import ModeGrid
    from coarsen.stepper import initial_state, step_size
    g = ModeGrid.uniform(dk, k_cut)
    c = Constraint(n=n)
    if t0 is None:
        t0 = 0.0 if n == 0 else 0.01
    a = initial.uniform(g, k_cut)
    v = np.zeros_like(a) if n == 0 else a * c.rate(t0) / (2 * c.value(t0))
    a, v = initial.project(g, a, v, c, t0)
    return initial_state(g, a, v, c, t0, step_size(g, 0.35)), c


def cmd_brute(args):
    from coarsen.diagnostics import dominant_wavenumber
    from coarsen.stepper import RattleStepper
    dk = 1.0 / args.dk
    state, c = paper_state(dk, args.n)
    stepper = RattleStepper(state.grid, c)
    ts = sample_times(max(0.01, state.t_start * 1.0001), args.t_end, args.per_decade)
    ts = np.unique(np.concatenate((ts, [t for t in CHECK_TIMES if t <= args.t_end])))
    rows = []
    spectra = {}
    want = [t for t in CHECK_TIMES if t <= args.t_end]
    wall0 = time.time()
    for t in ts:
        nst = max(0, int(round((t - state.t_start) / state.h)) - state.step)
        stepper.advance(state, nst)
        rows.append((state.t, state.P, dominant_wavenumber(state.grid.k, state.a), time.time() - wall0))
        for tw in want:
            if abs(state.t - tw) <= 0.5 * state.h and tw not in spectra:
                spectra[tw] = (state.a.copy(), state.v.copy())
    rows = np.array(rows)
    name = OUT / f"brute_n{args.n:g}_dk{args.dk}_t{args.t_end:g}.npz"
    np.savez(name, t=rows[:, 0], P=rows[:, 1], kstar=rows[:, 2], wall=rows[:, 3], k=state.grid.k,
             **{f"a_{tw:g}": s[0] for tw, s in spectra.items()},
             **{f"v_{tw:g}": s[1] for tw, s in spectra.items()})
    print(f"wrote {name}: {rows.shape[0]} samples, wall {time.time() - wall0:.1f} s")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("brute")
    b.add_argument("--dk", type=int, default=3200, help="spacing 1/DK")
    b.add_argument("--t-end", type=float, default=1000.0)
    b.add_argument("--n", type=float, default=0.0)
    b.add_argument("--per-decade", type=int, default=2000)
    b.set_defaults(func=cmd_brute)
    args = p.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    args.func(args)


if __name__ == "__main__":
    main()


# ------------------------------------------------------------------------------------------
# comparison helpers

def at(t, y, t0):
    """Value of a sampled series at (the sample nearest) t0."""
    i = int(np.argmin(np.abs(np.log(t) - np.log(t0))))
    return float(y[i])


def running_mean(t, y, t0, half_width_dec=0.05):
    """Mean of y over the samples with |log10 t - log10 t0| <= half_width_dec (log-spaced samples:
    a mean in log t)."""
    sel = np.abs(np.log10(t) - np.log10(t0)) <= half_width_dec
    return float(np.mean(y[sel]))


def load_brute(n, dk, t_end=None):
    cands = sorted(OUT.glob(f"brute_n{n:g}_dk{dk}_t*.npz"))
    if not cands:
        return None
    d = np.load(cands[-1])
    return {k: d[k] for k in d.files}
