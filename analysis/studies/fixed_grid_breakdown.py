"""Where a fixed uniform grid breaks down, and the neighbour phase step at k* there.

A flat start at rest (n = 0) on k <= KMAX on uniform grids dk, against a converged reference
(a finer fixed grid, --ref-dk, or the remeshed band), 40 outputs per decade: for each dk the
first time t > 1 where k* is off the reference by more than 1e-3, 1e-2, 1e-1, and the
neighbour phase step 2.5 k*^1.5 t dk at k* there (``coarsen.resolution``). README "Guards".

    python analysis/studies/fixed_grid_breakdown.py --k-max 3 --t-end 1e4 --dks 0.04,0.02,0.01,0.005,0.0025 --ref-dk 0.000625
    python analysis/studies/fixed_grid_breakdown.py --k-max 15 --t-end 2e3 --dks 0.04,0.02,0.01     (band reference)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coarsen import runner
from coarsen.config import parse_config
from coarsen.job import Engine
from coarsen.resolution import PHASE_TOL, phase_step_at_kstar
from coarsen.schedule import output_times


def kstar_series(k_max, t_end, dk, remesh=None):
    """(t, k*, grid nodes) of the flat start on k <= k_max, uniform dk (remeshed if ``remesh``)."""
    data = {"grid": {"kind": "uniform", "dk": dk, "k_max": k_max},
            "initial": {"kind": "uniform", "k_cut": k_max}, "constraint": {"n": 0.0},
            "time": {"t_end": t_end},
            "output": {"first": 0.01, "per_decade": 40, "spectra_per_decade": 0}}
    if remesh is not None:
        from coarsen.config import legacy_config
        data["remesh"] = remesh
        data = legacy_config(data)  # the band of its time (RATTLE at h omega 0.1, ...)
    cfg = parse_config(data)
    eng = Engine(cfg)
    state = eng.initial_state()
    grid_k = state.grid.k.copy()
    times, spectra = output_times(0.0, t_end, 0.01, 40, 0)
    rows = []

    class Keep:
        def on_output(self, s, row, spectrum):
            rows.append((row["t"], row["kstar"]))

        def after_output(self, *a):
            pass

        on_failure = on_finish = after_output

    try:
        runner.run(state, eng.constraint, times, spectra, handlers=[Keep()], remesher=eng.remesher,
                   stepper_factory=eng.stepper_factory)
    except Exception as exc:  # a guard stopping a coarse grid is a result here
        print(f"  dk = {dk:g}: stopped at t = {rows[-1][0]:.4g}: {str(exc)[:100]}")
    r = np.array(rows)
    return r[:, 0], r[:, 1], grid_k


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--k-max", type=float, default=3.0)
    p.add_argument("--t-end", type=float, default=1e4)
    p.add_argument("--dks", default="0.04,0.02,0.01,0.005,0.0025")
    p.add_argument("--ref-dk", type=float, default=None, help="finer fixed grid as reference (default: the band)")
    a = p.parse_args(argv)
    cpu = time.process_time()
    if a.ref_dk:
        t_ref, k_ref, _ = kstar_series(a.k_max, a.t_end, a.ref_dk)
        what = f"fixed grid dk = {a.ref_dk:g}"
    else:
        t_ref, k_ref, _ = kstar_series(a.k_max, a.t_end, 0.0025, remesh={})
        what = "the remeshed band"
    print(f"k <= {a.k_max:g}, to t = {a.t_end:g}, reference {what} ({time.process_time() - cpu:.1f} CPU-s)")
    keep = t_ref > 0
    for dk in (float(x) for x in a.dks.split(",")):
        t, ks, grid_k = kstar_series(a.k_max, a.t_end, dk)
        m = (t > 0) & (t <= t_ref[-1])
        t, ks = t[m], ks[m]
        kr = np.exp(np.interp(np.log(t), np.log(t_ref[keep]), np.log(k_ref[keep])))
        dev = np.abs(ks / kr - 1)
        ph = phase_step_at_kstar(grid_k, t, kr)
        parts = []
        for tol in (1e-3, 1e-2, 1e-1):
            bad = np.flatnonzero((dev > tol) & (t > 1))
            parts.append(f"> {tol:g} from t = {t[bad[0]]:.3g} (phase step {ph[bad[0]]:.2f})" if bad.size
                         else f"<= {tol:g} to t = {t[-1]:.3g} (phase step {ph[-1]:.2f})")
        warn = np.flatnonzero(ph > PHASE_TOL)
        parts.append(f"warned (phase step > {PHASE_TOL:g}) at t = {t[warn[0]]:.3g}" if warn.size else "not warned")
        print(f"  dk = {dk:g}: k* " + "; ".join(parts), flush=True)


if __name__ == "__main__":
    main()
