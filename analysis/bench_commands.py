"""Wall and CPU time of the commands a new user runs first; writes docs/results/commands.md.

    python analysis/bench_commands.py [--repeat 3] [--out docs/results/commands.md]

Times, each in a fresh subprocess (so start-up, imports and the numba kernels' compilation are
counted, as a user meets them), ``--repeat`` times, in this order: ``coarsen run
runs/paper_coarsening.toml`` (the README's first command, t = 1e10), ``coarsen plot`` of that
file, ``coarsen run runs/quick.toml`` (a fixed grid to t = 10) and ``coarsen similarity --alpha
1.4``. CPU is the children's user + system time (RUSAGE_CHILDREN after each is reaped); wall
time stretches on a loaded machine while CPU time does not, so the load average before and
after is written beside them. The results file is the table the documentation's performance
page includes: rerun this script to refresh it.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], env: dict) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    tic = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - tic
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(REPO / "docs" / "results" / "commands.md"))
    args = ap.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    coarsen = [sys.executable, "-m", "coarsen"]
    with tempfile.TemporaryDirectory(prefix="bench-commands-") as tmp:
        tmp = Path(tmp)
        commands = [
            ("coarsen run runs/paper_coarsening.toml --out paper.h5 --overwrite",
             coarsen + ["run", str(REPO / "runs" / "paper_coarsening.toml"), "--out",
                        str(tmp / "paper.h5"), "--overwrite", "--no-progress"]),
            ("coarsen plot paper.h5 --out paper_plots",
             coarsen + ["plot", str(tmp / "paper.h5"), "--out", str(tmp / "plots")]),
            ("coarsen run runs/quick.toml --out quick.h5 --overwrite",
             coarsen + ["run", str(REPO / "runs" / "quick.toml"), "--out", str(tmp / "quick.h5"),
                        "--overwrite", "--no-progress"]),
            ("coarsen similarity --alpha 1.4", coarsen + ["similarity", "--alpha", "1.4"]),
        ]
        load0 = os.getloadavg()[0]
        results = {name: [] for name, _ in commands}
        for _ in range(args.repeat):
            for name, cmd in commands:
                results[name].append(timed(cmd, env))
        load1 = os.getloadavg()[0]
    lines = [f"Measured {time.strftime('%Y-%m-%d')} on {platform.node() or 'this machine'} "
             f"({os.cpu_count()} cores; load average {load0:.1f} before, {load1:.1f} after), "
             f"{args.repeat} rounds, each command in a fresh process (kernel compilation "
             "included).", "",
             "| command | wall [s], median (min-max) | CPU [s], median (min-max) |", "|---|---|---|"]
    for name, rows in results.items():
        walls, cpus = [r[0] for r in rows], [r[1] for r in rows]
        lines.append(f"| `{name}` | {statistics.median(walls):.1f} ({min(walls):.1f}-{max(walls):.1f}) "
                     f"| {statistics.median(cpus):.1f} ({min(cpus):.1f}-{max(cpus):.1f}) |")
    text = ("**Regenerate:** `python analysis/bench_commands.py` (this script writes this file)\n\n"
            + "\n".join(lines) + "\n")
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
