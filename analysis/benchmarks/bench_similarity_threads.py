"""Benchmark: the similarity solve with the default BLAS threads against one thread.

Run from the repository root: ``PYTHONPATH=. python analysis/benchmarks/bench_similarity_threads.py
[--reps 3]``. For alpha = 0, 1, 100 it times, in fresh child processes (imports excluded), what
``coarsen similarity --alpha A --json`` computes (the solve and the coarser solve of its error
estimate), once with the BLAS threads the process starts with (OPENBLAS_NUM_THREADS and
OMP_NUM_THREADS removed from the environment) and once inside ``one_blas_thread()`` (what the
commands do), interleaved A B A B ... over ``--reps`` rounds. Prints the median wall and CPU
seconds (CPU = all threads of the child) of each, and their ratios, and writes them to
``--out`` (default docs/results/similarity_threads.md, the results file the work-precision page
includes; ``--out -`` writes nothing). On a machine shared with other work the wall times depend
on the load: compare only numbers from the same run (the file records the load average).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

from coarsen.io.results_page import ResultsPage

CHILD = r"""
import json, sys, time
from coarsen.similarity.blas import one_blas_thread
from coarsen.similarity.solve import solve_point, solve_sphere
from threadpoolctl import threadpool_info
alpha, mode = float(sys.argv[1]), sys.argv[2]
def run():
    return solve_point(estimate_error=True) if alpha == 0 else solve_sphere(alpha, estimate_error=True)
w, c = time.perf_counter(), time.process_time()
if mode == "one":
    with one_blas_thread():
        threads = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
        r = run()
else:
    threads = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    r = run()
print(json.dumps({"wall": time.perf_counter() - w, "cpu": time.process_time() - c,
                  "threads": threads, "xi_m": r.xi_m}))
"""


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--alphas", default="0,1,100")
    ap.add_argument("--out", default="docs/results/similarity_threads.md")
    args = ap.parse_args(argv)
    cmd = "PYTHONPATH=. python analysis/benchmarks/bench_similarity_threads.py"
    if args.reps != 3 or args.alphas != "0,1,100":
        cmd += f" --reps {args.reps} --alphas {args.alphas}"
    page = ResultsPage(cmd)
    rows = []
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS",
                                                             "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    alphas = [float(a) for a in args.alphas.split(",")]
    got = {(a, m): [] for a in alphas for m in ("default", "one")}
    for rep in range(args.reps):
        for a in alphas:
            for m in ("default", "one"):
                out = subprocess.run([sys.executable, "-c", CHILD, str(a), m], env=env,
                                     capture_output=True, text=True, check=True).stdout
                d = json.loads(out)
                got[a, m].append(d)
                print(f"round {rep + 1} alpha={a:g} {m:7s} BLAS threads {d['threads']} wall "
                      f"{d['wall']:.2f}s cpu {d['cpu']:.2f}s", flush=True)
    print(f"\n{'alpha':>6} {'threads':>8} {'wall [s]':>9} {'cpu [s]':>8}   (medians of "
          f"{args.reps}; ratio default/one)")
    for a in alphas:
        med = {m: (statistics.median(d["wall"] for d in got[a, m]),
                   statistics.median(d["cpu"] for d in got[a, m])) for m in ("default", "one")}
        for m in ("default", "one"):
            th = got[a, m][0]["threads"]
            print(f"{a:6g} {str(th):>8} {med[m][0]:9.2f} {med[m][1]:8.2f}")
        print(f"{'':6} {'ratio':>8} {med['default'][0] / med['one'][0]:9.2f} "
              f"{med['default'][1] / med['one'][1]:8.2f}")
        xm = [d["xi_m"] for d in got[a, "default"] + got[a, "one"]]
        spread = (max(xm) - min(xm)) / abs(xm[0])
        print(f"{'':6} xi_m spread over all runs {spread:.1e} (relative)")
        rows.append([f"{a:g}", f"{got[a, 'default'][0]['threads']} / {got[a, 'one'][0]['threads']}",
                     f"{med['default'][0]:.2f} / {med['one'][0]:.2f}",
                     f"{med['default'][1]:.2f} / {med['one'][1]:.2f}",
                     f"{med['default'][0] / med['one'][0]:.2f}x",
                     f"{med['default'][1] / med['one'][1]:.2f}x", f"{spread:.1e}"])
    if args.out != "-":
        page.note(f"The solve and the coarser solve of its error estimate, in fresh child processes "
                  f"(imports excluded), medians of {args.reps} interleaved rounds; CPU = all threads "
                  "of the child.")
        page.table(["alpha", "BLAS threads, default / one", "wall s, default / one",
                    "CPU s, default / one", "wall ratio", "CPU ratio", "xi_m spread (relative)"], rows)
        print("wrote", page.write(args.out))


if __name__ == "__main__":
    main()
