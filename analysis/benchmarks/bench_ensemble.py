"""Benchmark: an ensemble of the paper set-up from random phases to t = 1e10 (cost target:
64 seeds in <= 10 min wall on this 2-core machine).

    python analysis/benchmarks/bench_ensemble.py [--seeds 1:64] [--workers 2] [--config runs/random_phase.toml]

Runs ``coarsen ensemble`` in a fresh output folder (a subprocess, so its workers' CPU time is
counted: RUSAGE_CHILDREN after they are reaped) and prints the wall time, the CPU seconds in
all, per run, and the machine's load average before and after (a loaded machine stretches wall
time, not CPU time: report CPU per run when the machine was not quiet).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1:64")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--config", default=str(ROOT / "runs" / "random_phase.toml"))
    args = ap.parse_args()
    from coarsen.workflow.ensemble import parse_seeds
    n = len(parse_seeds(args.seeds))
    tmp = Path(tempfile.mkdtemp(prefix="bench_ensemble_"))
    try:
        load0 = os.getloadavg()
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter()
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        proc = subprocess.run([sys.executable, "-m", "coarsen", "ensemble", args.config, "--seeds",
                               args.seeds, "--workers", str(args.workers), "--out-dir", str(tmp / "ens")],
                              env=env, capture_output=True, text=True)
        wall = time.perf_counter() - wall
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        load1 = os.getloadavg()
        if proc.returncode != 0:
            raise SystemExit(proc.stderr)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        print(proc.stdout.strip())
        print(f"{n} seeds, {args.workers} workers: wall {wall:.0f} s ({wall / 60:.1f} min), CPU {cpu:.0f} s "
              f"in all, {cpu / n:.1f} CPU-s per run (incl. the summary and each worker's numba compile); "
              f"load average before {load0[0]:.1f}, after {load1[0]:.1f} (cores: {os.cpu_count()})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
