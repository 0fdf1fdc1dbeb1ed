"""The late-time study: the paper set-up to t = 1e100, its refinements, an error bar
on every decade, and the benchmark.

    python analysis/studies/late_study.py run [--variants a,b,...] [--t-end 1e100]
        each variant of runs/paper_late.toml as a run file under study_out/late/ (skipped if
        finished; one at a time: the machine has two cores)
    python analysis/studies/late_study.py budget [--out study_out/late/error_budget.json]
        per-decade relative error bars of k* t^(2/5) and P t^(4/5): the largest change from the
        baseline under the refinements (spacing/2, band x2, step/2, remesh x2, bottom lower),
        floored by the remeshed run's agreement with brute force at t <= 1000 (7e-5,
        analysis/studies/remesh_study.py compare); the table of every variant's change per decade
    python analysis/studies/late_study.py bench [--repeats 3]
        wall time of ``coarsen run runs/paper_late.toml`` from the command line on one core
        (NUMBA_NUM_THREADS=1, OPENBLAS_NUM_THREADS=1), start-up included; CPU seconds and
        mode-steps per decade from the run file; written to study_out/late/bench.json, which
        ``python analysis/studies/results_tables.py late`` puts into docs/results/late_time.md

The variants change the [remesh] table of runs/paper_late.toml (the study's default: the band
stepped by the trigonometric RATTLE step at h omega = 0.35 (0.1 for the bands made before
t = 10, remesh.early_h_omega / early_until; "step/2" halves both), top fixed at kappa_top = 17.5 in
k t^(2/5), bottom following the frozen modes). "rattle 0.1" is the other candidate kernel.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "study_out" / "late"
BASE = ROOT / "runs" / "paper_late.toml"

VARIANTS = {
    "baseline": {},
    "spacing/2": {"ppd": 400.0, "phase": 0.25},
    "band x2": {"kappa_top": 35.0},
    "step/2": {"h_omega": 0.175, "early_h_omega": 0.05},
    "remesh x2": {"growth": 2.0 ** 0.5},
    "bottom lower": {"frozen_tol": 1e-6},
    "rattle 0.1": {"kernel": "rattle", "h_omega": 0.1},
}
REFINEMENTS = ("spacing/2", "band x2", "step/2", "remesh x2", "bottom lower")
BRUTE_FLOOR = 7e-5
"""The remeshed run's agreement with converged brute force at t = 10, 100, 300 (remesh study)."""


def _slug(name):
    return name.replace("/", "_").replace(" ", "_").replace(".", "p")


def variant_config(name, t_end=None) -> str:
    import tomllib

    cfg = tomllib.loads(BASE.read_text())
    variant = dict(VARIANTS[name])
    if "h_omega" in variant:  # the band's step is [time] h_omega
        cfg["time"]["h_omega"] = variant.pop("h_omega")
    cfg.setdefault("remesh", {}).update(variant)
    if t_end is not None:
        cfg["time"]["t_end"] = float(t_end)
    lines = []
    for table, vals in cfg.items():
        lines.append(f"[{table}]")
        for k, v in vals.items():
            lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


def cmd_run(args):
    OUT.mkdir(parents=True, exist_ok=True)
    names = args.variants.split(",") if args.variants else list(VARIANTS)
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    for name in names:
        cfg = OUT / f"{_slug(name)}.toml"
        cfg.write_text(variant_config(name, args.t_end))
        out = OUT / f"{_slug(name)}.h5"
        if out.exists():
            cmd = [sys.executable, "-m", "coarsen", "resume", str(out), "--no-progress"]
        else:
            cmd = [sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out), "--no-progress"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        print(f"{name:14s} {time.perf_counter() - t0:7.1f} s wall  {(proc.stdout + proc.stderr).strip()}",
              flush=True)


def decade_values(path):
    """{decade m: (k* t^(2/5), -P_mean t_mid^(4/5))} at the outputs nearest t = 10^m (P_mean is
    the time average over the output interval, placed at its midpoint)."""
    from coarsen.io.runfile import read_series

    s = read_series(path)
    t = s["t"]
    tm = np.concatenate(([t[0]], 0.5 * (t[:-1] + t[1:])))
    out = {}
    for m in range(0, int(np.floor(np.log10(t[-1]) + 1e-6)) + 1):
        i = int(np.argmin(np.abs(np.log10(np.maximum(t, 1e-300)) - m)))
        if abs(np.log10(t[i]) - m) > 0.01:
            continue
        out[m] = (float(s["kstar"][i] * t[i] ** 0.4), float(-s["P_mean"][i] * tm[i] ** 0.8))
    return out


def mode_steps_per_decade(path):
    """Deterministic cost per decade from the remesh log (cumulative mode-steps at each remesh)."""
    import h5py

    with h5py.File(path, "r") as f:
        r = f["remesh"]
        t, ms = r["t"][()], r["mode_steps"][()]
    lt = np.log10(t)
    res = {}
    for m in range(0, int(lt[-1])):
        i, j = np.searchsorted(lt, m), np.searchsorted(lt, m + 1)
        if j < lt.size and j > i:
            res[m] = float((ms[j] - ms[i]) / (lt[j] - lt[i]))
    return res


def cmd_budget(args):
    vals = {n: decade_values(OUT / f"{_slug(n)}.h5") for n in VARIANTS
            if (OUT / f"{_slug(n)}.h5").exists()}
    base = vals["baseline"]
    ts, ek, eP, rows = [], [], [], []
    for m in sorted(base):
        changes = {n: (v[m][0] / base[m][0] - 1, v[m][1] / base[m][1] - 1)
                   for n, v in vals.items() if n != "baseline" and m in v}
        refs = [changes[n] for n in REFINEMENTS if n in changes]
        if len(refs) < len(REFINEMENTS):
            continue
        ts.append(10.0 ** m)
        ek.append(max(BRUTE_FLOOR, max(abs(c[0]) for c in refs)))
        eP.append(max(BRUTE_FLOOR, max(abs(c[1]) for c in refs)))
        rows.append({"t": 10.0 ** m, "kstar_t25": base[m][0], "P_t45": base[m][1],
                     "kstar_err": ek[-1], "P_err": eP[-1], "changes": changes})
    Path(args.out).write_text(json.dumps({"t": ts, "kstar": ek, "P": eP, "from": list(REFINEMENTS),
                                          "floor": BRUTE_FLOOR, "rows": rows}, indent=1))
    names = [n for n in VARIANTS if n != "baseline" and n in vals]
    print("t       k* t^(2/5)  +- rel     -P t^(4/5)  +- rel    | change of k* t^(2/5) / P t^(4/5) under: "
          + ", ".join(names))
    for r in rows:
        ch = "  ".join(f"{r['changes'][n][0]:+.1e}/{r['changes'][n][1]:+.1e}" for n in names
                       if n in r["changes"])
        print(f"1e{np.log10(r['t']):<4.0f} {r['kstar_t25']:.6f} {r['kstar_err']:.1e}  "
              f"{r['P_t45']:10.5f} {r['P_err']:.1e} | {ch}")
    print(f"wrote {args.out}")


def cmd_bench(args):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = OUT / "bench.h5"
    walls = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        proc = subprocess.run(["taskset", "-c", "0", sys.executable, "-m", "coarsen", "run",
                               str(BASE), "--out", str(out), "--overwrite", "--no-progress"],
                              capture_output=True, text=True, env=env)
        walls.append(time.perf_counter() - t0)
        if proc.returncode:
            raise SystemExit(proc.stderr)
    import h5py

    with h5py.File(out, "r") as f:
        cpu = cpu_total = float(f["checkpoint"].attrs["wall_seconds"])
    msd = mode_steps_per_decade(out)
    v = np.array(list(msd.values()))
    print(f"coarsen run runs/paper_late.toml: wall {np.median(walls):.1f} s median of "
          f"{[round(w, 1) for w in walls]} (one core, start-up included); compute {cpu:.1f} s")
    print(f"mode-steps per decade: min {v.min():.4e} max {v.max():.4e} (max/min - 1 = "
          f"{v.max() / v.min() - 1:.2%}); without the first decade (the start's band before the "
          f"first remesh): max/min - 1 = {v[1:].max() / v[1:].min() - 1:.2%}")
    print("  by decade: " + " ".join(f"{m}:{x / 1e7:.3f}" for m, x in msd.items() if m % 10 == 0 or m < 3))
    cpu = cpu_per_decade()
    c = np.array(list(cpu.values()))
    (OUT / "bench.json").write_text(json.dumps({
        "walls": walls, "compute": cpu_total, "cpu_per_decade": {str(m): x for m, x in cpu.items()}},
        indent=1))
    print(f"CPU s per decade (in-process, one core): min {c.min():.3f} max {c.max():.3f} median "
          f"{np.median(c):.3f} (max/min - 1 = {c.max() / c.min() - 1:.1%}; decades 1 .. 99: "
          f"{c[1:].max() / c[1:].min() - 1:.1%})")
    print("  by decade: " + " ".join(f"{m}:{x:.3f}" for m, x in cpu.items() if m % 10 == 0 or m < 3))


def cpu_per_decade():
    """Process time per decade of the late run, in-process (the runner with a handler that
    reads time.process_time at each output; no file written)."""
    from coarsen.engine import loop
    from coarsen.config import load_config
    from coarsen.workflow.job import Engine, output_plan

    cfg = load_config(BASE)
    eng = Engine(cfg)
    st = eng.initial_state()
    times, spectra = output_plan(cfg)
    marks = {}

    class Clock:
        def on_output(self, state, row, spectrum):
            m = int(np.floor(np.log10(max(row["t"], 1e-300)) + 1e-9))
            marks.setdefault(m, time.process_time())

        def after_output(self, *a):
            pass

        def on_failure(self, *a):
            pass

        def on_finish(self, *a):
            pass

    loop.integrate(st, eng.constraint, times, spectra, handlers=[Clock()], remesher=eng.remesher)
    ms = sorted(m for m in marks if m >= 0)
    return {m: marks[m + 1] - marks[m] for m in ms if m + 1 in marks}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--variants", default=None)
    r.add_argument("--t-end", type=float, default=None)
    r.set_defaults(func=cmd_run)
    b = sub.add_parser("budget")
    b.add_argument("--out", default=str(OUT / "error_budget.json"))
    b.set_defaults(func=cmd_budget)
    c = sub.add_parser("bench")
    c.add_argument("--repeats", type=int, default=3)
    c.set_defaults(func=cmd_bench)
    args = p.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
