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
import atexit, json, runpy, sys
sys.argv = ["coarsen"] + json.loads(sys.argv[1])
atexit.register(lambda: print(json.dumps(sorted({m.split(".")[0] for m in sys.modules}))))
runpy.run_module("coarsen", run_name="__main__")
"""

PLOTTING_AND_CLUSTER = {"matplotlib", "xarray", "pandas", "dask", "distributed"}
"""What ``run`` never needs: figures, labelled reading, clusters."""

COMPUTING = {"scipy", "numba", "llvmlite", "xarray", "pandas", "dask", "distributed"}
"""What ``plot`` never needs: it reads a file and draws the late-time law, no stepping."""


def _imported(*argv: str) -> set[str]:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(list(argv))],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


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


EXIT_PROBE = """
import atexit, sys
from coarsen.cli import main

class Teardown:
    def __del__(self):
        print("teardown ran", flush=True)

kept = Teardown()  # freed only by the interpreter's teardown
atexit.register(lambda: print("atexit ran"))  # buffered: the exit must flush it
sys.argv = ["coarsen"] + sys.argv[1:]
main()
"""


def test_the_command_exits_with_its_status_after_atexit_but_without_teardown(tmp_path):
    # ~0.3 s of every command with the kernels loaded is the interpreter's teardown: the
    # command leaves without it (coarsen.cli._leave), its status and its output intact
    missing = ["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x.h5")]
    for argv, status in ((["--version"], 0), (missing, 2)):
        proc = subprocess.run([sys.executable, "-c", EXIT_PROBE, *argv], capture_output=True,
                              text=True, cwd=ROOT)
        assert proc.returncode == status, proc.stderr
        assert "atexit ran" in proc.stdout and "teardown ran" not in proc.stdout, proc.stdout
    # called in-process (a notebook, CliRunner) it never ends the interpreter
    from click.testing import CliRunner

    from coarsen.cli import main

    result = CliRunner().invoke(main, missing)
    assert result.exit_code == 2 and "config file not found" in result.output
