"""Write the documentation's results tables from the study's own outputs.

    python analysis/studies/results_tables.py late [--budget study_out/late/error_budget.json]
        [--run study_out/late/baseline.h5] [--out docs/results/late_time_table.md]

``late``: the per-decade table of the late-time law (k* t^(2/5) and -P_mean t^(4/5) of the paper
set-up to t = 1e100 with their relative error bars) from the error budget that
``python analysis/studies/late_study.py run && python analysis/studies/late_study.py budget`` writes. Decades
1, 10, ..., 1e10 and then every tenth decade to 1e100; a decade the budget has no row for (the
last one: the refinements end before it) takes its values from the baseline run file and its
error bars from the last decade below it that has them, marked with that decade.
"""

from __future__ import annotations

import argparse
import json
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


def cmd_late(args) -> None:
    budget = json.loads(Path(args.budget).read_text())
    values = run_values(Path(args.run)) if Path(args.run).exists() else None
    table = late_table(budget, values)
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
    args = ap.parse_args(argv)
    {"late": cmd_late}[args.cmd](args)


if __name__ == "__main__":
    main()
