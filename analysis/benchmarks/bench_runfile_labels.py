"""What the netCDF labels of the run file (schema coarsen-run/3) cost: the paper coarsening run
(runs/paper_coarsening.toml, 30 checkpoints) with and without them, interleaved, in CPU seconds.

    python analysis/benchmarks/bench_runfile_labels.py [--repeats 2]

"Without" replaces the labelling calls of ``coarsen.io.netcdf`` by no-ops (the file is then the
schema-2 layout under the schema-3 name: for this measurement only). Prints, per run, the CPU
seconds of the whole run and of its checkpoint writes (build, digest, write, fsync).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from coarsen.io import recorder
from coarsen.api import load_config
from coarsen.io import netcdf, runfile
from coarsen.workflow.job import run_to_file

REPO = Path(__file__).resolve().parents[2]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    cfg = load_config(REPO / "runs" / "paper_coarsening.toml")
    labelled = (netcdf.coordinate, netcdf.variable, netcdf.state_array, netcdf.describe_file)
    bare = (lambda ds, kind, name: ds, lambda *a: None, lambda *a: None, lambda *a: None)
    spent = {"cpu": 0.0, "n": 0}
    write = runfile.write_record

    def timed_write(path, record):
        t = time.process_time()
        write(path, record)
        spent["cpu"] += time.process_time() - t
        spent["n"] += 1

    recorder.write_record = timed_write
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for name, funcs in (("labelled", labelled), ("bare", bare)):
                (netcdf.coordinate, netcdf.variable, netcdf.state_array,
                 netcdf.describe_file) = funcs
                spent.update(cpu=0.0, n=0)
                t = time.process_time()
                run_to_file(cfg, Path(tmp) / "paper.h5", overwrite=True, progress=False)
                print(f"{name:8s} run {time.process_time() - t:5.2f} s CPU; {spent['n']} checkpoint "
                      f"writes {spent['cpu']:5.2f} s CPU")
    netcdf.coordinate, netcdf.variable, netcdf.state_array, netcdf.describe_file = labelled


if __name__ == "__main__":
    main()
