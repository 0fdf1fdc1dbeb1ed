"""A band whose top is the spectrum's own top: the flat start on k <= 3 against brute force.

beta k* lies above k_cut = 3 at the first remeshes, so the band top stays at 3 until t ~ 35
(README "Random initial wrinkles", the out-band check). This runs the default band, a finer band
(phase 0.25, ppd 400, h omega 0.05) and two fixed grids (dk = 1/1600 at h omega 0.35, the
earlier reference, and dk = 1/3200 at h omega 0.1, the reference) to t = 1000 and prints each
run's k* error against the reference at t = 3 ... 1000, the out-band indicator and CPU seconds
(one core, numba compile included in the first run).

    python analysis/studies/held_top.py [--t-end 1000] [--out docs/results/held_top.md]

Writes the table to ``--out`` (the results file the random-starts page includes; ``-``: none).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import coarsen
from coarsen.io.results_page import ResultsPage

CHECK_TIMES = (3, 10, 30, 100, 300, 1000)


def config(dk, remesh=None, h_omega=0.35, t_end=1000.0):
    c = {"grid": {"kind": "uniform", "dk": dk, "k_max": 3.0},
         "initial": {"kind": "uniform", "k_cut": 3.0},
         "time": {"t_end": t_end, "h_omega": h_omega},
         "output": {"per_decade": 20, "spectra_per_decade": 0}}
    if remesh is not None:
        c["remesh"] = remesh
    from coarsen.config import legacy_config
    return legacy_config(c)  # the band of its time: RATTLE at h omega 0.1 unless set


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=1000.0)
    ap.add_argument("--out", default="docs/results/held_top.md")
    a = ap.parse_args()
    page = ResultsPage("python analysis/studies/held_top.py"
                       + (f" --t-end {a.t_end:g}" if a.t_end != 1000.0 else ""))
    runs = {"reference: fixed dk 1/3200, h omega 0.1": config(1 / 3200, None, 0.1, a.t_end),
            "fixed dk 1/1600, h omega 0.35": config(1 / 1600, None, 0.35, a.t_end),
            "default band": config(0.0025, {}, 0.35, a.t_end),
            "band phase 0.25, ppd 400, h omega 0.05": config(
                0.00125, {"phase": 0.25, "ppd": 400, "h_omega": 0.05, "dk_max": 1 / 800}, 0.35, a.t_end)}
    out = {}
    for name, cfg in runs.items():
        cpu = time.process_time()
        run = coarsen.run(cfg, progress=False)
        out[name] = (np.asarray(run.series["t"]), np.asarray(run.series["kstar"]),
                     run.outband_indicator, time.process_time() - cpu)
    tr, kr = next(iter(out.values()))[:2]
    times = [tc for tc in CHECK_TIMES if tr[-1] >= 0.999 * tc]
    rows = []
    for name, (t, k, ind, cpu) in out.items():
        errs = []
        for tc in times:
            i, j = np.argmin(np.abs(t - tc)), np.argmin(np.abs(tr - tc))
            errs.append(f"{k[i] / kr[j] - 1:+.1e}")
        print(f"{name:42s} {' '.join(f'{tc:g}:{e}' for tc, e in zip(times, errs))}  "
              f"| out-band indicator {ind:.1e}, {cpu:.1f} CPU-s")
        rows.append([name] + errs + [f"{ind:.1e}", f"{cpu:.1f}"])
    if a.out != "-":
        page.note("Flat start at rest on k <= 3 (n = 0), 20 outputs per decade; k* relative to the "
                  "reference (the first row); CPU seconds on one core, numba compilation included in "
                  "the first run.")
        page.table(["run"] + [f"k* error, t = {tc:g}" for tc in times]
                   + ["out-band indicator", "CPU s"], rows)
        print("wrote", page.write(a.out))


if __name__ == "__main__":
    main()
