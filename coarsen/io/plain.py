"""A run file read with numpy alone, for its figures: ``coarsen plot`` draws a file without
importing xarray (and with it dask), which costs more than the drawing.

``FileRun`` offers what ``coarsen.plots`` reads of a ``coarsen.io.reader.Run`` (config, status,
path, t, series, compensated series, spectra) with the same arrays; ``open_for_plot`` reads the
newest valid version of a file as ``coarsen.open_run`` does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class _Values:
    """An array under ``.values``: the part of an xarray variable the figures read."""

    __slots__ = ("values",)

    def __init__(self, values):
        self.values = np.asarray(values)

    def __float__(self) -> float:
        return float(self.values)


class _Snapshot:
    """One spectrum as the figures read it: ``s["k"].values``, ``s["a"].values``,
    ``float(s["t"])``, ``s.attrs["kstar"]``."""

    def __init__(self, s: dict):
        self._s = s
        self.attrs = {"P": float(s["P"]), "kstar": float(s["kstar"])}

    def __getitem__(self, key: str) -> _Values:
        return _Values(float(self._s["t"]) if key == "t" else np.asarray(self._s[key]))


class FileRun:
    """What the figures read of a ``coarsen.io.reader.Run``, made from a run record: the same
    arrays, and ``compensated`` is ``Run.compensated``'s formula."""

    def __init__(self, record, path: Path, source: Path | None = None, warnings=()):
        from coarsen.config import stored_config
        from coarsen.errors import CoarsenError, RunFileError

        self.path = Path(path)
        self.source = Path(source) if source is not None else self.path
        self.warnings = list(warnings)
        try:
            self.config = stored_config(record, self.source)
        except CoarsenError as exc:
            raise RunFileError(str(exc)) from None
        self.status = record.status
        self.message = record.message
        self.series = {name: _Values(np.asarray(vals, dtype="f8"))
                       for name, vals in record.series.items()}
        self.spectra = [_Snapshot(s) for s in record.spectra]

    @property
    def t(self) -> float:
        t = self.series["t"].values
        return float(t[-1]) if t.size else float("nan")

    def compensated(self) -> dict:
        """k* t^(2/5), -P_mean t_mid^(4/5) and t_mid along t, as ``Run.compensated``."""
        from coarsen.io.reader import KSTAR_EXPONENT, P_EXPONENT

        t = self.series["t"].values
        t_mid = np.concatenate((t[:1], 0.5 * (t[:-1] + t[1:]))) if t.size else t
        with np.errstate(invalid="ignore", divide="ignore"):
            ks = self.series["kstar"].values * t ** KSTAR_EXPONENT
            ps = -self.series["P_mean"].values * t_mid ** P_EXPONENT
        return {"t": _Values(t), "t_mid": _Values(t_mid), "kstar_compensated": _Values(ks),
                "P_mean_compensated": _Values(ps)}


def open_for_plot(path: str | Path) -> FileRun:
    """The newest valid version of a run file (as ``coarsen.open_run`` reads it: checksum
    checked, damaged versions skipped with a warning), for ``plot_run``."""
    from coarsen.errors import RunFileError
    from coarsen.io import checkpoint as ckpt
    from coarsen.io.reader import _read_newest

    path = Path(path)
    if not any(p.exists() for p in (path, ckpt.prev_path(path), ckpt.tmp_path(path))):
        raise RunFileError(f"run file not found: {path}")
    record, source, warnings = _read_newest(path)
    return FileRun(record, path, source, warnings)
