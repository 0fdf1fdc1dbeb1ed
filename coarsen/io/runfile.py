"""The HDF5 run file: config, time series and spectra snapshots.

Layout (schema ``coarsen-run/1``):

    /                     attrs: schema, config (canonical JSON), config_hash, status
                          ("running" | "finished" | "failed"), message, coarsen_version
    /series/<name>        1-D float64, one entry per output time, extendible; names in SERIES
    /spectra/<NNNNNN>     group per snapshot, attrs t, P, kstar; datasets k, a, v

Series are flushed at every output, so a file stays readable by plain h5py while the run goes
on and after the process dies.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from coarsen import __version__

SCHEMA = "coarsen-run/1"
SERIES = ("t", "P", "kstar", "energy", "energy_balance_residual", "constraint_residual",
          "constraint_rate_residual", "n_modes", "step")


class RunFile:
    """Writer for one run file; use as a context manager."""

    def __init__(self, path, config_json: str, config_hash: str, mode: str = "w"):
        self.path = Path(path)
        self.f = h5py.File(self.path, mode)
        if mode == "w":
            self.f.attrs["schema"] = SCHEMA
            self.f.attrs["config"] = config_json
            self.f.attrs["config_hash"] = config_hash
            self.f.attrs["coarsen_version"] = __version__
            self.f.attrs["status"] = "running"
            self.f.attrs["message"] = ""
            grp = self.f.create_group("series")
            for name in SERIES:
                grp.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8", chunks=(256,))
            self.f.create_group("spectra")
            self.f.flush()

    def append(self, row: dict) -> None:
        grp = self.f["series"]
        for name in SERIES:
            ds = grp[name]
            n = ds.shape[0]
            ds.resize((n + 1,))
            ds[n] = row[name]
        self.f.flush()

    def truncate_series(self, n: int) -> None:
        """Drop series entries past n (used when a run resumes from an earlier state)."""
        for name in SERIES:
            self.f["series"][name].resize((n,))

    def add_spectrum(self, t: float, P: float, kstar: float, k, a, v) -> None:
        grp = self.f["spectra"]
        snap = grp.create_group(f"{len(grp):06d}")
        snap.attrs["t"] = t
        snap.attrs["P"] = P
        snap.attrs["kstar"] = kstar
        snap.create_dataset("k", data=np.asarray(k))
        snap.create_dataset("a", data=np.asarray(a))
        snap.create_dataset("v", data=np.asarray(v))
        self.f.flush()

    def set_status(self, status: str, message: str = "") -> None:
        self.f.attrs["status"] = status
        self.f.attrs["message"] = message
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_series(path) -> dict:
    """All series of a run file as numpy arrays."""
    with h5py.File(path, "r") as f:
        return {name: f["series"][name][()] for name in f["series"]}


def read_spectra(path) -> list:
    """All spectra snapshots as dicts with t, P, kstar, k, a, v, in time order."""
    with h5py.File(path, "r") as f:
        out = []
        for key in sorted(f["spectra"]):
            g = f["spectra"][key]
            out.append({"t": g.attrs["t"], "P": g.attrs["P"], "kstar": g.attrs["kstar"],
                        "k": g["k"][()], "a": g["a"][()], "v": g["v"][()]})
        return out


class RunFileWriter:
    """Runner handler that appends each output row (and snapshot) to a ``RunFile``."""

    def __init__(self, runfile: RunFile):
        self.runfile = runfile

    def on_output(self, state, row, spectrum):
        self.runfile.append(row)
        if spectrum:
            self.runfile.add_spectrum(row["t"], row["P"], row["kstar"], state.grid.k, state.a, state.v)

    def on_failure(self, state, message):
        self.runfile.set_status("failed", message)

    def on_finish(self, state):
        self.runfile.set_status("finished")
