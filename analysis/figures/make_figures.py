"""Rebuild every figure of the study from the runs in runs/, skipping runs already finished.

    python analysis/figures/make_figures.py [--out study_out] [--workers 2] [--error-bar 2e-4]

Runs (each to study_out/<name>.h5; finished ones are skipped, unfinished ones resumed):
  late         runs/paper_late.toml          n = 0 to t = 1e100 (the study's coarsening run)
  experiment   runs/paper_experiment.toml    n = 3/2 to t = 100 (fixed grid)
  universality runs/universality_late.toml   to 1e100: other cut-offs k_cut = 8, 30, seeded random
                                             phases
  continued    runs/experiment_remeshed.toml then runs/continued.toml (n = 3/2 to 100, then n = 0
                                             to 1e100)
then analysis/figures/figures.py writes study_out/figures/*.png and figures.json, and
analysis/studies/drift_theory.py study_out/figures/theory.{png,json} (the theory against the runs).
  drift_n      analysis/studies/drift_n.py late, analyze, figure: n = 0, 1/2, 1, 3/2 to 1e100 with their
               refined bands (under study_out/drift_n/late/, one at a time; --no-drift-n skips
               it), the tables docs/results/drift_n.{md,json} and study_out/figures/exponents_n.png
               (the local exponents of every n with error bars and the laws' curves)
Error bars: per decade from --error-budget (analysis/studies/late_study.py budget, which runs the
refinements: ~25 min, not redone here), else the constant --error-bar (6e-4, the budget's
largest value for k* t^(2/5)). About 6 min on this machine with two workers.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from coarsen.config import load_config
from coarsen.workflow.sweep import SweepRun, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "study_out"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--error-bar", type=float, default=6e-4)
    ap.add_argument("--error-budget", default=str(ROOT / "study_out" / "late" / "error_budget.json"),
                    help="per-decade error bars (analysis/studies/late_study.py run, then budget); "
                         "--error-bar is used when this file does not exist")
    ap.add_argument("--no-drift-n", action="store_true", help="skip the n > 0 study (analysis/studies/drift_n.py)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = [SweepRun(name, load_config(ROOT / "runs" / cfg).canonical_json(), str(out / f"{name}.h5"))
            for name, cfg in (("late", "paper_late.toml"),
                              ("experiment", "paper_experiment.toml"))]
    runs.append(SweepRun("experiment_remeshed", load_config(ROOT / "runs" / "experiment_remeshed.toml")
                         .canonical_json(), str(out / "experiment_remeshed.h5")))
    univ, _ = load_sweep(ROOT / "runs" / "universality_late.toml")
    runs += [SweepRun(r.name, r.config_json, str(out / "universality_late" / f"{r.name}.h5")) for r in univ]
    for run, what in run_sweep(runs, workers=args.workers):
        print(f"{run.name:20s} {what}", flush=True)
    # the second stage needs the first one's file (runs/continued.toml reads ../study_out/...)
    cont = load_config(ROOT / "runs" / "continued.toml")
    stage1 = Path(cont.initial.file).resolve()
    if stage1 != (out / "experiment_remeshed.h5").resolve():
        raise SystemExit(f"runs/continued.toml continues {stage1}, not {out / 'experiment_remeshed.h5'}")
    second = [SweepRun("continued", cont.canonical_json(), str(out / "universality" / "continued.h5"))]
    for run, what in run_sweep(second, workers=1):
        print(f"{run.name:20s} {what}", flush=True)
    others = [r.out for r in runs[3:]] + [second[0].out]
    budget = ["--error-budget", args.error_budget] if Path(args.error_budget).exists() else []
    cmd = [sys.executable, str(ROOT / "analysis" / "figures" / "figures.py"), "--coarsening", runs[0].out,
           "--experiment", runs[1].out, "--universality", *others,
           "--error-bar", str(args.error_bar), "--out", str(out / "figures"), *budget]
    print(" ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    kcut = [f"{r.out}={load_config_value(r)}" for r in runs[3:] if r.name.startswith("k_cut")]
    rest = [r.out for r in runs[3:] if not r.name.startswith("k_cut")] + [second[0].out]
    cmd = [sys.executable, str(ROOT / "analysis" / "studies" / "drift_theory.py"), "--run", runs[0].out,
           "--kcut", *kcut, "--universality", *rest, "--out", str(out / "figures"), *budget,
           "--page", str(ROOT / "docs" / "results" / "drift_law.md")]
    print(" ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    if not args.no_drift_n:
        script = str(ROOT / "analysis" / "studies" / "drift_n.py")
        for cmd in ([sys.executable, script, "late"], [sys.executable, script, "analyze"],
                    [sys.executable, script, "figure", "--out", str(out / "figures" / "exponents_n.png")]):
            print(" ".join(cmd), flush=True)
            subprocess.run(cmd, check=True)


def load_config_value(run) -> float:
    import json

    return float(json.loads(run.config_json)["initial"]["k_cut"])


if __name__ == "__main__":
    main()
