"""The HDF5 run file: config, time series, spectra snapshots and the checkpoint to resume from.

Layout (schema ``coarsen-run/3``; netCDF-4 compatible, see ``io.netcdf``):

    /                     attrs: schema, config (canonical JSON), config_hash, status
                          ("running" | "finished" | "failed"), message, coarsen_version,
                          sequence (checkpoint number), checksum (SHA-256, see io.checkpoint);
                          Conventions, title, model, source, references, comment;
                          error_estimate (only in a run asked for an error estimate: JSON of its
                          refinements, ``coarsen.workflow.error_estimate``)
    /series/<name>        1-D float64 along the coordinate t, one entry per output time; names
                          in SERIES, and in a run with an error estimate once its refined runs
                          are finished, ERROR_SERIES (kstar_error, kstar_compensated_error,
                          P_mean_error, kstar_robust_error)
    /spectra/<NNNNNN>     group per snapshot, attrs t, P, kstar; coordinate k, variables a, v
    /remesh/<name>        1-D along the coordinate t (remesh times): kstar, n_modes, ...
    /checkpoint           attrs state_class (module:Class of the state), next_output (index of
                          the next output time), n_rows, n_spectra, n_remeshes (rows, spectra
                          and remeshes written when it was taken), wall_seconds; coordinate k
                          and variable w (the grid)
    /checkpoint/state     every field of the state: scalars as attrs (t_start, h, step, P, work,
                          energy0, P_integral, ...), arrays as datasets (a, v, ...), extra/

Every variable has ``units`` and ``long_name``. Schema 2 (the previous one) is the same layout
without dimension scales and descriptive attributes: it reads, inspects and resumes the same
way (a resumed schema-2 file is rewritten as schema 3 at its next checkpoint).

The file is only ever replaced whole (``io.checkpoint.atomic_write``), so it is readable by
plain h5py at any moment, also after the process was killed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import h5py
import numpy as np

from coarsen._version import __version__
from coarsen.io import checkpoint as ckpt
from coarsen.io import netcdf, tags

SCHEMA = "coarsen-run/3"
READABLE_SCHEMAS = ("coarsen-run/2", SCHEMA)
"""Schemas this version reads (and resumes); it writes ``SCHEMA``."""
SERIES = ("t", "P", "P_mean", "P_integral", "kstar", "kstar_robust", "kstar_status", "energy",
          "energy_balance_residual", "constraint_residual", "constraint_rate_residual", "n_modes",
          "step")
"""A series missing from a file (one written before it existed, e.g. kstar_robust or
kstar_status) reads as NaN (for kstar_status: not recorded)."""
ERROR_SERIES = ("kstar_error", "kstar_compensated_error", "P_mean_error", "kstar_robust_error")
"""Series a file holds only when its run's error estimate is complete (``coarsen.workflow.error_estimate``);
absent otherwise, and absent from files of earlier versions."""
CHECKPOINT_ATTRS = ("state_class", "next_output", "n_rows", "n_spectra", "n_remeshes",
                    "wall_seconds")
OPTIONAL_CHECKPOINT_ATTRS = ("sessions",)
"""Checkpoint attributes that files of earlier versions lack: ``sessions`` (the output index
each writing process started from: [0] for an uninterrupted run, one more per resume)."""


@dataclass
class RunRecord:
    """Everything a run file holds, in memory."""

    config_json: str
    config_hash: str
    status: str = "running"
    message: str = ""
    series: dict = field(default_factory=lambda: {name: [] for name in SERIES})
    spectra: list = field(default_factory=list)
    remeshes: list = field(default_factory=list)  # one dict of numbers per remesh
    checkpoint: dict | None = None  # see state_snapshot; plus n_rows, n_spectra, n_remeshes
    sequence: int = 0
    schema: str = SCHEMA  # of the file it was read from (it is always written as SCHEMA)
    error_estimate: str = ""  # JSON of the refinements of an estimated run ("": none asked)

    @property
    def n_rows(self) -> int:
        return len(self.series["t"])


def state_snapshot(state, next_output: int, wall_seconds: float) -> dict:
    """A deep copy of a state (a ModeState or a dataclass subclass of it, e.g. a remesher's)
    as a checkpoint dict: every dataclass field, scalars and arrays alike."""
    fields = {}
    for f in dataclasses.fields(state):
        val = getattr(state, f.name)
        if f.name == "grid":
            continue
        if f.name == "extra":
            val = {key: np.array(x, copy=True) for key, x in val.items()}
        elif isinstance(val, np.ndarray):
            val = val.copy()
        fields[f.name] = val
    return {"state_class": tags.tag_of(type(state)), "fields": fields,
            "k": state.grid.k.copy(), "w": state.grid.w.copy(),
            "next_output": int(next_output), "wall_seconds": float(wall_seconds)}


def restore_state(c: dict):
    """The state a checkpoint dict describes, of the class it was saved from (``state_class``);
    a field this version's class does not have is a ``CoarsenError`` that names it."""
    from coarsen.errors import CoarsenError
    from coarsen.engine.modes.grid import ModeGrid

    cls = tags.class_of(c["state_class"])
    kwargs = dict(c["fields"])
    unknown = sorted(set(kwargs) - ({f.name for f in dataclasses.fields(cls)} - {"grid"}))
    if unknown:
        raise CoarsenError(f"checkpoint of {c['state_class']}: fields {unknown} unknown to coarsen "
                           f"{__version__}")
    for key in ("step",):
        kwargs[key] = int(kwargs[key])
    return cls(grid=ModeGrid(np.array(c["k"]), np.array(c["w"])), **kwargs)


def checkpoint_time(c: dict) -> float:
    f = c["fields"]
    return f["t_start"] + f["step"] * f["h"]


def _fill(record: RunRecord):
    """The function that writes ``record`` into an open h5py.File, labelled as netCDF-4 as
    it goes (``io.netcdf``: each dataset is made a coordinate or a variable along one)."""
    def fill(f: h5py.File):
        f.attrs["schema"] = SCHEMA
        f.attrs["config"] = record.config_json
        f.attrs["config_hash"] = record.config_hash
        f.attrs["coarsen_version"] = __version__
        f.attrs["status"] = record.status
        f.attrs["message"] = record.message
        if record.error_estimate:
            f.attrs["error_estimate"] = record.error_estimate
        netcdf.describe_file(f, __version__)
        grp = f.create_group("series")
        t = netcdf.coordinate(grp.create_dataset("t", data=np.asarray(record.series["t"], dtype="f8")),
                              "series", "t")
        for name in SERIES + tuple(n for n in ERROR_SERIES if n in record.series):
            if name != "t":
                ds = grp.create_dataset(name, data=np.asarray(record.series[name], dtype="f8"))
                netcdf.variable(ds, "series", name, t)
        spec = f.create_group("spectra")
        for i, s in enumerate(record.spectra):
            g = spec.create_group(f"{i:06d}")
            for key in ("t", "P", "kstar"):
                g.attrs[key] = s[key]
            k = netcdf.coordinate(g.create_dataset("k", data=s["k"]), "spectrum", "k")
            for key in ("a", "v"):
                netcdf.variable(g.create_dataset(key, data=s[key]), "spectrum", key, k)
        if record.remeshes:
            rem = f.create_group("remesh")
            keys = sorted(set().union(*record.remeshes))
            cols = {key: np.array([r.get(key, np.nan) for r in record.remeshes]) for key in keys}
            t = netcdf.coordinate(rem.create_dataset("t", data=cols.pop("t")), "remesh", "t") \
                if "t" in cols else None
            for key, col in cols.items():
                netcdf.variable(rem.create_dataset(key, data=col), "remesh", key, t)
        c = record.checkpoint
        if c is not None:
            g = f.create_group("checkpoint")
            for key in CHECKPOINT_ATTRS:
                g.attrs[key] = c[key]
            for key in OPTIONAL_CHECKPOINT_ATTRS:
                if key in c:
                    g.attrs[key] = np.asarray(c[key], dtype="i8")
            k = netcdf.coordinate(g.create_dataset("k", data=c["k"]), "checkpoint", "k")
            netcdf.variable(g.create_dataset("w", data=c["w"]), "checkpoint", "w", k)
            st = g.create_group("state")
            for key, val in c["fields"].items():
                if key == "extra":
                    extra = st.create_group("extra")
                    for name, arr in val.items():
                        netcdf.state_array(extra.create_dataset(name, data=arr), g, f"extra_{name}", k)
                elif isinstance(val, np.ndarray):
                    netcdf.state_array(st.create_dataset(key, data=val), g, key, k)
                else:
                    st.attrs[key] = val
    return fill


def write_record(path, record: RunRecord) -> None:
    """Atomically replace the run file with ``record`` (one more checkpoint)."""
    record.sequence += 1
    ckpt.atomic_write(path, _fill(record), record.sequence)


class SchemaError(ckpt.CorruptFile):
    """A run file of a schema this version cannot read (written by a newer version)."""


def check_schema(f: h5py.File, path) -> str:
    """The file's schema, if this version reads it; else ``SchemaError``."""
    schema = f.attrs.get("schema")
    schema = schema.decode() if isinstance(schema, bytes) else str(schema)
    if schema not in READABLE_SCHEMAS:
        raise SchemaError(f"{path}: schema {schema!r} is not one this version of coarsen "
                          f"({__version__}) reads ({', '.join(READABLE_SCHEMAS)})")
    return schema


def read_record(path) -> RunRecord:
    """Read a run file (no verification: see ``load_latest``)."""
    with h5py.File(path, "r") as f:
        schema = check_schema(f, path)
        rec = RunRecord(config_json=str(f.attrs["config"]), config_hash=str(f.attrs["config_hash"]),
                        status=str(f.attrs["status"]), message=str(f.attrs["message"]),
                        sequence=int(f.attrs.get("sequence", 0)), schema=schema,
                        error_estimate=str(f.attrs.get("error_estimate", "")))
        n = f["series"]["t"].shape[0]
        # a series added after the file was written (e.g. kstar_robust) reads as NaN
        rec.series = {name: list(f["series"][name][()]) if name in f["series"] else [np.nan] * n
                      for name in SERIES}
        rec.series.update({name: list(f["series"][name][()]) for name in ERROR_SERIES
                           if name in f["series"]})
        for key in sorted(f["spectra"]):
            g = f["spectra"][key]
            rec.spectra.append({"t": float(g.attrs["t"]), "P": float(g.attrs["P"]),
                                "kstar": float(g.attrs["kstar"]),
                                "k": g["k"][()], "a": g["a"][()], "v": g["v"][()]})
        if "remesh" in f:
            cols = {key: f["remesh"][key][()] for key in f["remesh"]}
            n = len(next(iter(cols.values()))) if cols else 0
            rec.remeshes = [{key: float(col[i]) for key, col in cols.items()} for i in range(n)]
        if "checkpoint" in f:
            g = f["checkpoint"]
            c = {key: g.attrs[key] for key in CHECKPOINT_ATTRS}
            c["state_class"] = str(c["state_class"])
            for key in ("next_output", "n_rows", "n_spectra", "n_remeshes"):
                c[key] = int(c[key])
            c["wall_seconds"] = float(c["wall_seconds"])
            for key in OPTIONAL_CHECKPOINT_ATTRS:
                if key in g.attrs:
                    c[key] = [int(x) for x in g.attrs[key]]
            c["k"], c["w"] = g["k"][()], g["w"][()]
            st = g["state"]
            fields = {key: st.attrs[key].item() for key in st.attrs}
            for key in st:
                if key == "extra":
                    fields["extra"] = {n: st["extra"][n][()] for n in st["extra"]}
                else:
                    fields[key] = st[key][()]
            c["fields"] = fields
            rec.checkpoint = c
    return rec


def load_latest(path):
    """(record, source path, warnings) from the newest valid version of a run file."""
    source, warnings = ckpt.latest_valid(path)
    return read_record(source), source, warnings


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
