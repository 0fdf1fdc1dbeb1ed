"""Write the documentation's results tables from the study's own outputs.

    python analysis/studies/results_tables.py late [--budget study_out/late/error_budget.json]
        [--run study_out/late/baseline.h5] [--out docs/results/late_time_table.md]

``late``: the per-decade table of the late-time law (k* t^(2/5) and -P_mean t^(4/5) of the paper
set-up to t = 1e100 with their relative error bars) from the error budget that
``python analysis/studies/late_study.py run && python analysis/studies/late_study.py budget`` writes. Decades
1, 10, ..., 1e10 and then every tenth decade to 1e100; a decade the budget has no row for (the
last one: the refinements end before it) takes its values from the baseline run file and its
error bars from the last decade below it that has them, marked with that decade. Written to
docs/results/late_time_table.md; and docs/results/late_time.md, the late run's cost and range
from the same study's files (the baseline's remesh log and final state, the "rattle 0.1"
variant's changes and compute time, and ``late_study.py bench``'s study_out/late/bench.json
when it exists).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
LATE = REPO / "study_out" / "late"
DECADES = list(range(0, 11)) + list(range(20, 101, 10))


def run_values(path: Path) -> dict[int, tuple[float, float]]:
    """decade -> (k* t^(2/5), -P_mean t_mid^(4/5)) at the output within 0.01 decades of 10^m."""
    import coarsen

    comp = coarsen.open_run(path).compensated()
    t = comp.t.values
    out = {}
    with np.errstate(divide="ignore"):
        lt = np.log10(t)
    for m in DECADES:
        i = int(np.argmin(abs(lt - m)))
        if abs(lt[i] - m) <= 0.01:
            out[m] = (float(comp.kstar_compensated[i]), float(comp.P_mean_compensated[i]))
    return out


def late_table(budget: dict, values: dict[int, tuple[float, float]] | None = None) -> str:
    rows = {int(round(np.log10(r["t"]))): r for r in budget["rows"]}
    values = values or {}
    lines = ["| t | k* t^(2/5) | rel. error | -P_mean t^(4/5) | rel. error |",
             "|---|---|---|---|---|"]
    for m in DECADES:
        label = "1" if m == 0 else "10" if m == 1 else f"1e{m}"
        if m in rows:
            r = rows[m]
            lines.append(f"| {label} | {r['kstar_t25']:.6g} | {r['kstar_err']:.1e} | "
                         f"{abs(r['P_t45']):.6g} | {r['P_err']:.1e} |")
        elif m in values and any(d < m for d in rows):
            below = max(d for d in rows if d < m)
            r = rows[below]
            k, p = values[m]
            lines.append(f"| {label} | {k:.6g} | {r['kstar_err']:.1e} (1e{below}) | "
                         f"{abs(p):.6g} | {r['P_err']:.1e} (1e{below}) |")
    return "\n".join(lines) + "\n"


def _mode_steps(path: Path) -> float:
    """A band run's mode-steps (its remesh log's count at the last remesh)."""
    import h5py

    with h5py.File(path, "r") as f:
        return float(f["remesh/mode_steps"][()][-1])


def late_text(budget: dict, run: Path, bench: Path) -> str:
    """docs/results/late_time.md: what the late run costs and how far it goes, every number
    read from the study's files."""
    import h5py

    sys.path.insert(0, str(REPO / "analysis"))
    from late_study import mode_steps_per_decade

    msd = mode_steps_per_decade(run)
    v = np.array([msd[m] for m in sorted(msd)])
    tail = np.array([msd[m] for m in sorted(msd) if m >= 1])
    tail2 = np.array([msd[m] for m in sorted(msd) if m >= 2])
    with h5py.File(run, "r") as f:
        k, w, a = (f["checkpoint/k"][()], f["checkpoint/w"][()], f["checkpoint/state/a"][()])
        n_remesh = int(f["checkpoint"].attrs["n_remeshes"])
    import coarsen

    s = coarsen.open_run(run).series
    t_last, k_last = float(s.t.values[-1]), float(s.kstar.values[-1])
    rat = [r["changes"]["rattle 0.1"] for r in budget["rows"] if "rattle 0.1" in r["changes"]]
    rattle = ""
    if rat:
        rfile = run.with_name("rattle_0p1.h5")
        cost = (f" ({_mode_steps(rfile) / _mode_steps(run):.2f}x the baseline's mode-steps)"
                if rfile.exists() else "")
        rattle = (f" Against RATTLE at h omega = 0.1{cost} it differs by <= "
                  f"{max(abs(c[0]) for c in rat):.1e} in k* t^(2/5) and <= "
                  f"{max(abs(c[1]) for c in rat):.1e} in P t^(4/5) at every decade of the "
                  "budget.")
    bench_text = ""
    if bench.exists():
        b = json.loads(bench.read_text())
        walls = b["walls"]
        c = np.array(list(b["cpu_per_decade"].values()))
        bench_text = (
            "\n\nBenchmark (`python analysis/studies/late_study.py bench`): wall time of `coarsen run "
            "runs/paper_late.toml` from the command line on one core, start-up included: "
            + ", ".join(f"{x:.1f}" for x in sorted(walls)) + f" s, median {np.median(walls):.1f} s "
            f"(compute {b['compute']:.1f} s); CPU per decade in-process: median "
            f"{np.median(c):.3f} s, {c.min():.2f}-{c.max():.2f} s on the shared machine.")
    return (
        "**Regenerate:** `python analysis/studies/late_study.py run && python analysis/studies/late_study.py "
        "budget && python analysis/studies/results_tables.py late` (the last writes this file and "
        "late_time_table.md from `study_out/late/`); `python analysis/studies/late_study.py bench` adds "
        "the benchmark\n\n"
        "    coarsen run runs/paper_late.toml --out late.h5        # the paper set-up to t = 1e100\n\n"
        "The band of `runs/paper_late.toml` follows the similarity scale at both ends: its top is "
        "fixed at `kappa_top = 17.5` in k t^(2/5), its bottom follows the frozen modes, so modes "
        f"and steps per decade are flat: {tail2.min():.3g} to {tail2.max():.3g} mode-steps per "
        f"decade from t = 1e2 to 1e{max(msd)} (within {tail2.max() / tail2.min() - 1:.1%}; "
        f"{tail.max() / tail.min() - 1:.1%} with 1e1 .. 1e2, {v.max() / v.min() - 1:.0%} with "
        "the first decade, 1 .. 10, whose bands step at the early step (remesh.early_h_omega = 0.1 to "
        "t = 10) and whose start band reaches down to k_min before the first remesh). The band "
        "is stepped by the trigonometric RATTLE step at h omega = 0.35." + rattle
        + f" The run remeshes {n_remesh} times and writes its file on the 60 s checkpoint "
        f"schedule. At t = {t_last:.3g}, k* = {k_last:.2e}; the smallest coefficient w k^5 of "
        f"its band is {np.min(w * k ** 5):.1e} and the largest amplitude {np.max(np.abs(a)):.1e} "
        "(a t_end beyond 1e110, where w k^5 would leave double precision, is refused before the "
        "run starts); tests/test_late.py checks the scaling symmetry t -> s t, k -> s^(-2/5) k, "
        "a -> s^(3/5) a for a state at 1e5 moved to 1e85." + bench_text + "\n")


def cmd_late(args) -> None:
    budget = json.loads(Path(args.budget).read_text())
    values = run_values(Path(args.run)) if Path(args.run).exists() else None
    table = late_table(budget, values)
    if Path(args.run).exists():
        text = late_text(budget, Path(args.run), Path(args.budget).with_name("bench.json"))
        Path(args.late_out).write_text(text)
        print(text)
    head = ("**Regenerate:** `python analysis/studies/late_study.py run && python analysis/studies/late_study.py "
            "budget && python analysis/studies/results_tables.py late` (this script writes this file)\n\n"
            "At every decade the error bar is the largest relative change under halving the "
            "spacing (ppd and phase), doubling the band (kappa_top 35), halving the step, "
            "remeshing twice as often and lowering the bottom (frozen_tol 1e-6), never below the "
            f"agreement with brute force at t <= 1000 ({budget.get('floor', float('nan')):.0e}).\n\n")
    Path(args.out).write_text(head + table)
    print(head + table)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    late = sub.add_parser("late", help="the late-time law's table from the error budget")
    late.add_argument("--budget", default=str(LATE / "error_budget.json"))
    late.add_argument("--run", default=str(LATE / "baseline.h5"))
    late.add_argument("--out", default=str(REPO / "docs" / "results" / "late_time_table.md"))
    late.add_argument("--late-out", default=str(REPO / "docs" / "results" / "late_time.md"))
    args = ap.parse_args(argv)
    {"late": cmd_late}[args.cmd](args)


if __name__ == "__main__":
    main()
