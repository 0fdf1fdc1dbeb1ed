"""Where a fixed uniform grid breaks down, and the neighbour phase step at k* there.

A flat start at rest (n = 0) on k <= KMAX on uniform grids dk, against a converged reference
(a finer fixed grid, --ref-dk, or the remeshed band), 40 outputs per decade: for each dk the
first time t > 1 where k* is off the reference by more than 1e-3, 1e-2, 1e-1, and the
neighbour phase step 2.5 k*^1.5 t dk at k* there (``coarsen.engine.resolution``). README "Guards".

    python analysis/studies/fixed_grid_breakdown.py --k-max 3 --t-end 1e4 --dks 0.04,0.02,0.01,0.005,0.0025 --ref-dk 0.000625
    python analysis/studies/fixed_grid_breakdown.py --k-max 15 --t-end 2e3 --dks 0.04,0.02,0.01     (band reference)
    python analysis/studies/fixed_grid_breakdown.py --table docs/results/fixed_grid.md   (both; writes the file)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coarsen.engine import loop
from coarsen.engine.handlers import MemoryHandler
from coarsen.config import parse_config
from coarsen.io.results_page import ResultsPage
from coarsen.workflow.job import Engine
from coarsen.engine.resolution import PHASE_TOL, phase_step_at_kstar
from coarsen.engine.outputs import output_times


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
    keep = MemoryHandler()
    rows = keep.rows

    try:
        loop.integrate(state, eng.constraint, times, spectra, handlers=[keep], remesher=eng.remesher,
                   stepper_factory=eng.stepper_factory)
    except Exception as exc:  # a guard stopping a coarse grid is a result here
        print(f"  dk = {dk:g}: stopped at t = {rows[-1]['t']:.4g}: {str(exc)[:100]}")
    series = keep.series()
    return series["t"], series["kstar"], grid_k


SETUPS = [  # (k_max, t_end, dks, ref_dk): the two set-ups of the results file
    (3.0, 1e4, "0.04,0.02,0.01,0.005,0.0025", 0.000625),
    (15.0, 2e3, "0.04,0.02,0.01", None),
]
TOLS = (1e-3, 1e-2, 1e-1)


def breakdown(k_max, t_end, dks, ref_dk):
    """Per dk: [(t, phase step) where k* first leaves the reference by > tol, or None, for each
    tol of TOLS], the first time the phase step passes PHASE_TOL (or None), the last t."""
    cpu = time.process_time()
    if ref_dk:
        t_ref, k_ref, _ = kstar_series(k_max, t_end, ref_dk)
        what = f"fixed grid dk = {ref_dk:g}"
    else:
        t_ref, k_ref, _ = kstar_series(k_max, t_end, 0.0025, remesh={})
        what = "the remeshed band"
    print(f"k <= {k_max:g}, to t = {t_end:g}, reference {what} ({time.process_time() - cpu:.1f} CPU-s)")
    keep = t_ref > 0
    out = {}
    for dk in (float(x) for x in dks.split(",")):
        t, ks, grid_k = kstar_series(k_max, t_end, dk)
        m = (t > 0) & (t <= t_ref[-1])
        t, ks = t[m], ks[m]
        kr = np.exp(np.interp(np.log(t), np.log(t_ref[keep]), np.log(k_ref[keep])))
        dev = np.abs(ks / kr - 1)
        ph = phase_step_at_kstar(grid_k, t, kr)
        firsts, parts = [], []
        for tol in TOLS:
            bad = np.flatnonzero((dev > tol) & (t > 1))
            firsts.append((t[bad[0]], ph[bad[0]]) if bad.size else None)
            parts.append(f"> {tol:g} from t = {t[bad[0]]:.3g} (phase step {ph[bad[0]]:.2f})" if bad.size
                         else f"<= {tol:g} to t = {t[-1]:.3g} (phase step {ph[-1]:.2f})")
        warn = np.flatnonzero(ph > PHASE_TOL)
        parts.append(f"warned (phase step > {PHASE_TOL:g}) at t = {t[warn[0]]:.3g}" if warn.size else "not warned")
        print(f"  dk = {dk:g}: k* " + "; ".join(parts), flush=True)
        out[dk] = (firsts, t[warn[0]] if warn.size else None, t[-1], what)
    return out, (t_ref[keep], k_ref[keep])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--k-max", type=float, default=3.0)
    p.add_argument("--t-end", type=float, default=1e4)
    p.add_argument("--dks", default="0.04,0.02,0.01,0.005,0.0025")
    p.add_argument("--ref-dk", type=float, default=None, help="finer fixed grid as reference (default: the band)")
    p.add_argument("--table", metavar="OUT", default=None,
                   help="run both set-ups of SETUPS and write the results file OUT "
                        "(docs/results/fixed_grid.md); the other options are then ignored")
    a = p.parse_args(argv)
    if a.table is None:
        breakdown(a.k_max, a.t_end, a.dks, a.ref_dk)
        return
    paper_dk = 1 / 400  # the paper set-up's spacing (runs/paper_coarsening.toml without [remesh])
    page = ResultsPage(f"python analysis/studies/fixed_grid_breakdown.py --table {a.table}")
    rows, refs = [], []
    for k_max, t_end, dks, ref_dk in SETUPS:
        got, (t_ref, k_ref) = breakdown(k_max, t_end, dks, ref_dk)
        for dk, (firsts, warned, t_last, what) in got.items():
            cells = [f"{f[0]:.3g} ({f[1]:.2f})" if f else f"not to {t_last:.3g}" for f in firsts]
            rows.append([f"k <= {k_max:g}", f"{dk:g}"] + cells
                        + [f"{warned:.3g}" if warned is not None else "not warned"])
        refs.append(f"k <= {k_max:g} to t = {t_end:g} against {what}")
        if k_max == 15.0:  # the paper set-up's own grid, its k* from the band
            ph = 2.5 * k_ref ** 1.5 * t_ref * paper_dk
            i300 = np.argmin(np.abs(t_ref - 300.0))
            over = np.flatnonzero(ph > PHASE_TOL)
            paper = (f"The paper set-up's fixed grid (dk = 1/400, k <= 15; k* from the band): phase "
                     f"step at k* {ph[i300]:.2f} rad at t = {t_ref[i300]:.3g}, "
                     + (f"{PHASE_TOL:g} rad from t = {t_ref[over[0]]:.3g}." if over.size
                        else f"below {PHASE_TOL:g} rad to t = {t_ref[-1]:.3g}."))
    page.note("Flat start at rest (n = 0), 40 outputs per decade; " + "; ".join(refs)
              + f". The first time t > 1 at which k* is off the reference by more than the tolerance, "
              f"with the neighbour phase step 2.5 k*^1.5 t dk at k* then (rad); warned: the first "
              f"time it passes PHASE_TOL = {PHASE_TOL:g}.")
    page.table(["set-up", "dk"] + [f"k* off by > {tol:g} from t (phase step)" for tol in TOLS]
               + ["warned at t"], rows)
    page.text(paper)
    print("wrote", page.write(a.table))


if __name__ == "__main__":
    main()
