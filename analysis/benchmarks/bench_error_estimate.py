"""Cost of the early band step and of the error estimate on runs/paper_coarsening.toml (to 1e10).

    python analysis/benchmarks/bench_error_estimate.py [--repeats 2] [--dir study_out/errest_bench]

1. The band with its default early step (remesh.early_h_omega 0.1 before early_until = 10) and
   without it (early_until = 0): mode-steps (deterministic, from the remesh log: cumulative at
   the last remesh) and CPU seconds in this process (NUMBA_NUM_THREADS=1 is advised), each
   repeated, interleaved.
2. The same config with error_estimate=True: the mode-steps of the run and of each refined run,
   and the CPU seconds of the whole estimated run in this process.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import h5py

import coarsen
from coarsen.workflow.error_estimate import ErrorEstimate, sidecar

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "runs" / "paper_coarsening.toml"


def mode_steps(path) -> float:
    with h5py.File(path, "r") as f:
        return float(f["remesh/mode_steps"][()][-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--dir", default=str(ROOT / "study_out" / "errest_bench"))
    a = ap.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    base = coarsen.load_config(CONFIG)
    variants = {"early step off": {"remesh.early_until": 0.0}, "default early step": {}}
    cpu = {n: [] for n in variants}
    steps = {}
    for _ in range(a.repeats):
        for name, ov in variants.items():
            out = d / f"{name.replace(' ', '_')}.h5"
            t0 = time.process_time()
            coarsen.run(coarsen.load_config(base, ov), out=out, overwrite=True, progress=False)
            cpu[name].append(time.process_time() - t0)
            steps[name] = mode_steps(out)
    for name in variants:
        print(f"{name:20s} mode-steps {steps[name]:.4e}  CPU s {[round(c, 2) for c in cpu[name]]}")
    off, on = steps["early step off"], steps["default early step"]
    print(f"early step: mode-steps x{on / off:.3f}; CPU x{min(cpu['default early step']) / min(cpu['early step off']):.2f} "
          "(best of the repeats)")
    out = d / "estimated.h5"
    t0 = time.process_time()
    coarsen.run(base, out=out, overwrite=True, error_estimate=True, progress=False)
    total = time.process_time() - t0
    m0 = mode_steps(out)
    parts = [f"run {m0:.4e}"]
    summed = m0
    for r in ErrorEstimate(base).refinements:
        m = mode_steps(sidecar(out, r))
        summed += m
        parts.append(f"{r.name} {m:.4e} ({m / m0:.2f}x)")
    print("error estimate: mode-steps " + ", ".join(parts) + f"; total {summed / m0:.2f}x the run")
    print(f"error estimate: CPU s of the estimated run {total:.2f} = "
          f"{total / min(cpu['default early step']):.1f}x the plain run's best")


if __name__ == "__main__":
    main()
