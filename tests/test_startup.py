"""Start-up that matches the work: a fresh ``coarsen`` process imports only what its command
needs. A fresh process is what is tested (``sys.modules`` of this one holds the whole suite's
imports), so each case is a subprocess: ``coarsen run`` of a small fixed-grid config, then ``coarsen
plot`` of its file. The measured cost of each library left out is on the start-up page
(``docs/results/startup.md``, ``analysis/benchmarks/bench_startup.py``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, runpy, sys
sys.argv = ["coarsen"] + json.loads(sys.argv[1])
code = 0
try:
    runpy.run_module("coarsen", run_name="__main__")
except SystemExit as exc:
    code = exc.code or 0
print(json.dumps([code, sorted({m.split(".")[0] for m in sys.modules})]))
"""

PLOTTING_AND_CLUSTER = {"matplotlib", "xarray", "pandas", "dask", "distributed"}
"""What ``run`` never needs: figures, labelled reading, clusters."""

COMPUTING = {"scipy", "numba", "llvmlite", "xarray", "pandas", "dask", "distributed"}
"""What ``plot`` never needs: it reads a file and draws the late-time law, no stepping."""


def _imported(*argv: str) -> set[str]:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(list(argv))],
                          capture_output=True, text=True, cwd=ROOT)
    code, modules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert code == 0, proc.stderr
    return set(modules)


SMALL = """
[grid]
kind = "uniform"
dk = 0.05
k_max = 15.0
[initial]
kind = "uniform"
k_cut = 15.0
[time]
t_end = 20.0
[output]
per_decade = 10
"""


def test_run_and_plot_import_only_what_they_use(tmp_path):
    cfg, out = tmp_path / "small.toml", tmp_path / "small.h5"
    cfg.write_text(SMALL)
    ran = _imported("run", str(cfg), "--out", str(out), "--no-progress")
    assert {"numba", "h5py"} <= ran  # the probe sees the imports (a run steps and writes)
    assert not ran & PLOTTING_AND_CLUSTER, sorted(ran & PLOTTING_AND_CLUSTER)
    drew = _imported("plot", str(out), "--out", str(tmp_path / "plots"))
    assert "matplotlib" in drew and (tmp_path / "plots" / "kstar.png").stat().st_size > 0
    assert not drew & COMPUTING, sorted(drew & COMPUTING)
