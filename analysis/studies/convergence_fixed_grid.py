"""Convergence of the fixed-grid (no remesh) paper coarsening run: k* t^(2/5) and P t^(4/5).

Runs the paper set-up (runs/paper_coarsening.toml: n = 0, uniform on 0 < k <= 15 at rest) at
the base spacing and step and at refined ones (factors on dk and h), and prints k* t^(2/5)
at t = 1, 10, 100, 300 with the relative change against the last (finest) variant.

    python analysis/studies/convergence_fixed_grid.py [--config runs/paper_coarsening.toml]
        [--times 1 10 100 300] [--variants 1,1 0.5,1 1,0.5 0.5,0.5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from coarsen.workflow import problem

from coarsen.engine import loop
from coarsen.engine.handlers import MemoryHandler
from coarsen.config import load_config, parse_config


def run_variant(cfg, dk_factor: float, h_factor: float, times):
    data = cfg.model_dump()
    data["grid"]["dk"] = cfg.grid.dk * dk_factor
    data["time"]["h_omega"] = cfg.time.h_omega * h_factor
    data["time"]["t_end"] = max(times)
    c = parse_config(data)
    state = problem.build_state(c)
    constraint = problem.build_constraint(c)
    keep = MemoryHandler()
    rows = keep.rows

    t0 = time.perf_counter()
    loop.integrate(state, constraint, list(times), [False] * len(times), handlers=[keep])
    wall = time.perf_counter() - t0
    return {
        "dk": c.grid.dk, "h_omega": c.time.h_omega, "n_modes": state.grid.size, "h": state.h,
        "seconds": wall,
        "t": [r["t"] for r in rows],
        "kstar_scaled": [r["kstar"] * r["t"] ** 0.4 for r in rows],
        "P_scaled": [r["P"] * r["t"] ** 0.8 for r in rows],
        "energy_error": [abs(r["energy_balance_residual"]) for r in rows],
        "constraint_residual": max(r["constraint_residual"] for r in rows),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="runs/paper_coarsening.toml")
    ap.add_argument("--times", type=float, nargs="+", default=[1.0, 10.0, 100.0, 300.0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--variants", nargs="+", default=["1,1", "0.5,1", "1,0.5", "0.5,0.5"],
                    help="spacing and step factors 'fdk,fh'; the last one is the reference")
    args = ap.parse_args()
    cfg = load_config(args.config)
    variants = {}
    for spec in args.variants:
        fd, fh = (float(x) for x in spec.split(","))
        variants[f"dk*{fd:g},h*{fh:g}"] = (fd, fh)
    results = {}
    for name, (fd, fh) in variants.items():
        results[name] = run_variant(cfg, fd, fh, args.times)
        r = results[name]
        print(f"{name:9s} N={r['n_modes']:6d} h={r['h']:.3e} {r['seconds']:7.1f} s  "
              f"max constraint residual {r['constraint_residual']:.1e}", flush=True)
    ref_name = list(variants)[-1]
    ref = np.array(results[ref_name]["kstar_scaled"])
    print(f"\nk* t^(2/5) (relative change against {ref_name} in brackets)")
    print("t        " + "".join(f"{n:>22s}" for n in variants))
    for i, t in enumerate(args.times):
        cells = []
        for name in variants:
            v = results[name]["kstar_scaled"][i]
            cells.append(f"{v:12.6f} [{(v - ref[i]) / ref[i]:+.1e}]")
        print(f"{t:<8g} " + "".join(f"{c:>22s}" for c in cells))
    print("\nP t^(4/5) (instantaneous; noisy on a uniform grid once high-k modes dephase)")
    for i, t in enumerate(args.times):
        print(f"{t:<8g} " + "".join(f"{results[n]['P_scaled'][i]:22.5f}" for n in variants))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
