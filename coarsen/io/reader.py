"""A run as labelled arrays: the ``Run`` that ``coarsen.run`` returns and ``coarsen.open_run``
reads.

What: one consistent version of a run file (the newest whose checksum holds), read whole and
closed again, as xarray objects with the units and long names of ``io.netcdf``:

    Run.series     xarray.Dataset along the coordinate t (k*, P, P_mean, energy, residuals, ...)
    Run.spectra    list of xarray.Dataset, one per snapshot, along its own coordinate k
                   (a, v; scalar coordinate t; attributes P, kstar)
    Run.remeshes   xarray.Dataset along t (the remesh times; empty for a fixed grid)
    Run.config     the validated RunConfig the run was made with
    Run.status     "running" | "finished" | "failed" (and Run.message)

Why a snapshot and not a live view: a running job replaces its file whole at each checkpoint
(``io.checkpoint``); holding the file open would pin one version and, on Windows,
block its replacement. ``Run.reload()`` reads the newest version again.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal, Sequence

import numpy as np

from coarsen.errors import CoarsenError, RunFileError
from coarsen.io import checkpoint as ckpt
from coarsen.io import netcdf
from coarsen.io.runfile import RunRecord, read_record

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr
    from matplotlib.figure import Figure

    from coarsen.config import RunConfig

KSTAR_EXPONENT = 0.4
"""Naive similarity k* ~ t^(-2/5) (the same for every n: (A1) balances d^2/dt^2 with k^5)."""
P_EXPONENT = 0.8
"""Naive similarity P ~ t^(-4/5) (P k^2 balances k^4)."""

GRIDS = {"k": "wavenumber k", "kappa": "similarity variable kappa = k t^(2/5)",
         "k_over_kstar": "k / k*"}
"""The abscissae ``Run.spectra_on`` offers, with their long names."""


def _read_newest(path: Path, attempts: int = 3):
    """(record, source, warnings) of the newest valid version of ``path``. A version can be
    replaced between the check and the read (a running job moves FILE.h5.tmp into place):
    then look again."""
    for attempt in range(attempts):
        try:
            source, warnings = ckpt.latest_valid(path)
            return read_record(source), source, warnings
        except ckpt.CorruptFile as exc:
            raise RunFileError(str(exc)) from None
        except (OSError, KeyError) as exc:
            if attempt == attempts - 1:
                raise RunFileError(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from None
    raise AssertionError("unreachable")  # pragma: no cover


class Run:
    """One run, read whole from its file (or kept from a run just made), as labelled arrays.

    Attributes
    ----------
    path : pathlib.Path or None
        The run file (None for a run made without ``out``, whose temporary file is gone).
    source : pathlib.Path or None
        The version that was read: ``path``, or ``path.prev`` / ``path.tmp`` when the newest
        valid checkpoint is there (then ``warnings`` says why).
    config : RunConfig
        The validated config the run was made with.
    status : str
        ``"running"`` (unfinished: ``coarsen.resume`` continues it), ``"finished"`` or
        ``"failed"`` (``message`` says when and why).
    message : str
        Why the run failed ("" otherwise).
    series : xarray.Dataset
        The time series along the coordinate ``t``: ``kstar``, ``P``, ``P_mean`` (time average
        over each output interval, to be placed at its midpoint), ``P_integral``, ``energy``,
        the residuals, ``n_modes``, ``step``; every variable with ``units`` and ``long_name``.
        The same as ``xr.open_dataset(path, group="series", engine="h5netcdf")``.
    spectra : list of xarray.Dataset
        One per snapshot (grids differ between remeshes), each along its coordinate ``k`` with
        variables ``a`` and ``v``, a scalar coordinate ``t`` and attributes ``P``, ``kstar``.
        ``spectra_on`` puts them on one grid.
    remeshes : xarray.Dataset
        One entry per remesh along the coordinate ``t`` (band top ``K``, ``n_modes``, energy
        change, residuals, ...); no entries for a fixed grid.
    schema : str
        The file's schema (``coarsen-run/2`` files read the same way).
    warnings : list of str
        Damaged versions skipped while reading.
    """

    def __init__(self, record: RunRecord, path: Path | None = None, source: Path | None = None,
                 warnings: Sequence[str] = ()):
        from coarsen.config import stored_config

        self.path = Path(path) if path is not None else None
        self.source = Path(source) if source is not None else self.path
        self.warnings = list(warnings)
        try:
            self.config: RunConfig = stored_config(record, self.source or "run")
        except CoarsenError as exc:
            raise RunFileError(str(exc)) from None
        self.status: str = record.status
        self.message: str = record.message
        self.schema: str = record.schema
        self.sequence: int = record.sequence
        self._record = record
        self.series: xr.Dataset = series_dataset(record.series)
        self.spectra: list[xr.Dataset] = [spectrum_dataset(s, i) for i, s in enumerate(record.spectra)]
        self.remeshes: xr.Dataset = remesh_dataset(record.remeshes)

    # -- what a user asks first ----------------------------------------------------------------
    @property
    def t(self) -> float:
        """The last output time (nan before the first output)."""
        t = self.series["t"].values
        return float(t[-1]) if t.size else float("nan")

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def outband_indicator(self) -> float:
        """The largest abs(projection) over the remeshes (nan for a fixed grid): above
        ``coarsen.remesh.OUTBAND_TOL`` (1e-3) the out-band was not exact for this start and
        k* may be off a brute-force run by about this much (``coarsen.remesh.check``)."""
        from coarsen.remesh.check import outband_indicator

        return outband_indicator(self._record.remeshes)[0]

    @property
    def kstar_phase_step(self) -> float:
        """The largest neighbour phase step at k*, 2.5 k*^1.5 t dk (rad), of a fixed-grid run
        (nan for a remeshed one): above ``coarsen.engine.resolution.PHASE_TOL`` (0.3) the grid may no
        longer resolve the peak (``coarsen.engine.resolution``)."""
        from coarsen.engine.resolution import largest_phase_step

        return largest_phase_step(self.config, {"t": self.series["t"].values,
                                                "kstar": self.series["kstar"].values})

    def __repr__(self) -> str:
        where = str(self.path) if self.path else "in memory"
        return (f"<coarsen.Run {where}: {self.status}, t = {self.t:.6g} of "
                f"{self.config.time.t_end:g}, {self.series.sizes.get('t', 0)} outputs, "
                f"{len(self.spectra)} spectra, {self.remeshes.sizes.get('t', 0)} remeshes>")

    def reload(self) -> "Run":
        """The newest version of the same file, read again (for a run still going on)."""
        if self.path is None:
            raise RunFileError("this run was made without a file (coarsen.run(..., out=None))")
        return open_run(self.path)

    # -- derived views -------------------------------------------------------------------------
    def compensated(self) -> "xr.Dataset":
        """k* t^(2/5) and -P_mean t_mid^(4/5) along t: constant under the naive similarity
        scaling (for every n), so any trend is the drift the study measures.

        ``P_mean`` is the time average of P over (t_prev, t]; it is compensated with the
        interval midpoint ``t_mid`` (a non-index coordinate), where it equals P to second order.
        """
        import xarray as xr

        t = self.series["t"].values
        t_mid = np.concatenate((t[:1], 0.5 * (t[:-1] + t[1:]))) if t.size else t
        with np.errstate(invalid="ignore", divide="ignore"):
            ks = self.series["kstar"].values * t ** KSTAR_EXPONENT
            ps = -self.series["P_mean"].values * t_mid ** P_EXPONENT
        return xr.Dataset(
            {"kstar_compensated": ("t", ks, {"long_name": "k* t^(2/5)", "units": "1"}),
             "P_mean_compensated": ("t", ps, {"long_name": "-P_mean t_mid^(4/5)", "units": "1"})},
            coords={"t": self.series["t"],
                    "t_mid": ("t", t_mid, {"long_name": "midpoint of the output interval",
                                           "units": "1"})})

    def spectra_on(self, grid: Literal["k", "kappa", "k_over_kstar"] = "kappa",
                   points: Sequence[float] | np.ndarray | None = None, variable: str = "a",
                   normalise: bool = False, n_points: int = 512) -> "xr.DataArray":
        """Every snapshot on one grid, as a DataArray along (t, grid).

        Parameters
        ----------
        grid : {"kappa", "k", "k_over_kstar"}
            The abscissa: the similarity variable ``kappa = k t^(2/5)``, the wavenumber ``k``,
            or ``k / k*`` (k* of each snapshot).
        points : array_like, optional
            The common grid. Default: the snapshots' own grid if they all share it (a fixed-grid
            run with ``grid = "k"``), else ``n_points`` geometrically spaced over the range the
            snapshots cover together.
        variable : {"a", "v"}
            Amplitudes or velocities.
        normalise : bool
            Divide each snapshot by its value at the largest ``|a|`` (``a_k / a_k*``).
        n_points : int
            Size of the default grid when it is made.

        Returns
        -------
        xarray.DataArray
            Dimensions ``t`` (snapshot times, with ``kstar`` and ``P`` as coordinates along it)
            and ``grid``. Values are interpolated linearly in ``log(x)``; outside a snapshot's
            own range they are NaN (so is a snapshot at t = 0 on the kappa grid). Interpolation onto a grid coarser than a snapshot's own
            smooths (and may alias) a rough spectrum: pass ``points`` at least as fine.
        """
        import xarray as xr

        if grid not in GRIDS:
            raise ValueError(f"grid = {grid!r}: one of {', '.join(GRIDS)}")
        if variable not in ("a", "v"):
            raise ValueError(f"variable = {variable!r}: 'a' or 'v'")
        if not self.spectra:
            raise ValueError("this run has no spectra (output.spectra_per_decade = 0?)")
        xs, ys = [], []
        for s in self.spectra:
            k = s["k"].values
            t = float(s["t"])
            x = {"k": k, "kappa": k * t ** KSTAR_EXPONENT, "k_over_kstar": k / s.attrs["kstar"]}[grid]
            y = s[variable].values
            if normalise:
                y = y / s["a"].values[np.argmax(np.abs(s["a"].values))]
            xs.append(x)
            ys.append(y)
        usable = [x for x in xs if x[0] > 0]  # kappa = 0 for a snapshot at t = 0: left empty
        if not usable:
            raise ValueError(f"no snapshot after t = 0 to put on the {grid} grid")
        if points is None:
            same = all(x.shape == xs[0].shape and np.array_equal(x, xs[0]) for x in xs)
            if same and xs[0][0] > 0:
                points = xs[0]
            else:
                lo = min(float(x[0]) for x in usable)
                hi = max(float(x[-1]) for x in usable)
                points = np.geomspace(lo, hi, int(n_points))
        points = np.asarray(points, dtype=float)
        if points.ndim != 1 or not np.all(points > 0):
            raise ValueError("points must be a 1-D array of positive values")
        out = np.full((len(xs), points.size), np.nan)
        lp = np.log(points)
        for i, (x, y) in enumerate(zip(xs, ys)):
            if not x[0] > 0:
                continue
            if x.shape == points.shape and np.array_equal(x, points):
                out[i] = y
            else:
                out[i] = np.interp(lp, np.log(x), y, left=np.nan, right=np.nan)
        attrs = dict(netcdf.attributes("spectrum", variable))
        if normalise:
            attrs["long_name"] = f"{attrs['long_name']} / its value at k*"
        return xr.DataArray(
            out, dims=("t", grid), name=variable, attrs=attrs,
            coords={"t": ("t", [float(s["t"]) for s in self.spectra], netcdf.attributes("series", "t")),
                    "kstar": ("t", [float(s.attrs["kstar"]) for s in self.spectra],
                              netcdf.attributes("series", "kstar")),
                    "P": ("t", [float(s.attrs["P"]) for s in self.spectra],
                          netcdf.attributes("series", "P")),
                    grid: (grid, points, {"long_name": GRIDS[grid], "units": "1"})})

    def plot(self, out: str | Path | None = None) -> dict[str, "Figure"]:
        """The run's figures (``coarsen plot``): compensated k* and compensated P_mean over the
        late decades with their residuals against the late-time law, the local exponents, and
        the spectra rescaled by k*; each with a title and a caption saying what it shows and
        how its range was chosen (see :mod:`coarsen.plots` for the rules). Rows without a k*
        (``kstar_status`` != 0) are left out.

        Parameters
        ----------
        out : path, optional
            A folder: also write ``kstar.png``, ``multiplier.png``, ``spectra.png`` and
            ``exponents.png`` there.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            Keyed ``"kstar"``, ``"multiplier"``, ``"spectra"``, ``"exponents"``
            (``coarsen.plots.FIGURES``, in that order).
        """
        from coarsen.plots import plot_run

        return plot_run(self, out)


def series_dataset(series: dict) -> "xr.Dataset":
    """The series of a run record as a Dataset along t, labelled as in the file."""
    import xarray as xr

    t = np.asarray(series["t"], dtype="f8")
    data = {name: ("t", np.asarray(vals, dtype="f8"), netcdf.attributes("series", name))
            for name, vals in series.items() if name != "t"}
    return xr.Dataset(data, coords={"t": ("t", t, netcdf.attributes("series", "t"))})


def spectrum_dataset(s: dict, index: int) -> "xr.Dataset":
    """One snapshot as a Dataset along its k (scalar coordinate t, attributes P, kstar)."""
    import xarray as xr

    data = {key: ("k", np.asarray(s[key]), netcdf.attributes("spectrum", key)) for key in ("a", "v")}
    return xr.Dataset(data, coords={"k": ("k", np.asarray(s["k"]), netcdf.attributes("spectrum", "k")),
                                    "t": ((), float(s["t"]), netcdf.attributes("series", "t"))},
                      attrs={"P": float(s["P"]), "kstar": float(s["kstar"]), "snapshot": index})


def remesh_dataset(remeshes: list) -> "xr.Dataset":
    """The remesh log as a Dataset along the remesh times t."""
    import xarray as xr

    if not remeshes:
        return xr.Dataset(coords={"t": ("t", np.empty(0), netcdf.attributes("remesh", "t"))})
    keys = sorted(set().union(*remeshes))
    cols = {key: np.array([r.get(key, np.nan) for r in remeshes], dtype=float) for key in keys}
    t = cols.pop("t")
    return xr.Dataset({key: ("t", col, netcdf.attributes("remesh", key)) for key, col in cols.items()},
                      coords={"t": ("t", t, netcdf.attributes("remesh", "t"))})


def open_run(path: str | Path) -> Run:
    """Read a run file (see :func:`coarsen.open_run`)."""
    path = Path(path)
    if not any(p.exists() for p in (path, ckpt.prev_path(path), ckpt.tmp_path(path))):
        raise RunFileError(f"run file not found: {path}")
    record, source, warnings = _read_newest(path)
    return Run(record, path=path, source=source, warnings=warnings)
