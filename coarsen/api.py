"""The public Python API: what a notebook calls, and what the command line does underneath.

    cfg = coarsen.load_config("runs/paper_coarsening.toml", **{"time.t_end": 1e6})
    run = coarsen.run(cfg, out="paper.h5")          # a coarsen.Run
    run.series.kstar                                # xarray, coordinate t, units, long_name
    run = coarsen.open_run("paper.h5")              # also while another process writes it
    coarsen.similarity.solve(1.4).xi_m              # the transverse wave (docs/model.md part B)
    coarsen.predict(R_f=13.3e-3, h=450e-9, R_s=1.25e-3, V=1.11).rows   # pandas, mm and ms

Every bad input raises ``ConfigError`` (a ``ValueError``) with the one-line message the CLI
prints; a missing or damaged run file ``RunFileError`` (a ``ConfigError``); a numerical failure
``NumericalFailure`` after the run file was written up to the failure; a run stopped by its
``max_wall`` limit (or a stop request, ``coarsen.engine.stop``) ``RunStopped`` after a checkpoint of
the state reached was written: ``coarsen.resume(path)`` continues it bit for bit.

    try:
        run = coarsen.run(cfg, out="long.h5", max_wall=3500)
    except coarsen.RunStopped as stopped:      # stopped.t, stopped.path, stopped.run
        ...                                    # later: coarsen.resume("long.h5", max_wall=3500)
"""

from __future__ import annotations

import copy
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from coarsen.config import (RunConfig, check_t_end, load_config as _load_toml, parse_config,
                            resolve_initial_file, with_overrides)
from coarsen.errors import ConfigError, NumericalFailure, RunStopped
from coarsen.io.reader import Run, open_run as _open_run

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

def load_config(source: str | os.PathLike | Mapping[str, Any] | RunConfig,
                overrides: Mapping[str, Any] | None = None, /, **dotted: Any) -> RunConfig:
    """A validated run config from a TOML file, a mapping or a config, with overrides.

    Parameters
    ----------
    source : path, mapping or RunConfig
        A TOML file (a relative ``initial.file`` in it is relative to the file), a mapping of
        the same tables (``{"grid": {"dk": 0.01}, "time": {"t_end": 10.0}}``; a relative
        ``initial.file`` is relative to the working folder), or a config to change.
    overrides : mapping, optional
        Dotted keys as in a sweep file, ``{"grid.dk": 0.005, "initial.seed": 3}``; a mapping
        value is merged into its table (``{"remesh": {}}`` turns remeshing on with its defaults,
        ``{"remesh": None}`` off).
    **dotted
        More overrides, e.g. ``load_config(path, **{"time.t_end": 100.0})`` or, for whole
        tables, ``load_config(path, time={"t_end": 100.0})``.

    Returns
    -------
    RunConfig
        Validated and immutable; ``cfg.model_dump()`` gives its tables.

    Raises
    ------
    ConfigError
        One line naming the bad key and value (the same message ``coarsen run`` prints).
    """
    if isinstance(source, RunConfig):
        cfg, base = source, None
    elif isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
        cfg = parse_config(data)
        if cfg.initial.kind in ("file", "continue"):
            cfg = resolve_initial_file(data, Path.cwd())
        base = None
    elif isinstance(source, (str, os.PathLike)):
        cfg = _load_toml(source)
        base = Path(source).parent
    else:
        raise ConfigError(f"config source {source!r}: expected a TOML path, a mapping or a RunConfig")
    merged = {**(overrides or {}), **dotted}
    return with_overrides(cfg, merged, base_dir=base)


def _config(config) -> RunConfig:
    return config if isinstance(config, RunConfig) else load_config(config)


def run(config: str | os.PathLike | Mapping[str, Any] | RunConfig, out: str | os.PathLike | None = None,
        t_end: float | None = None, progress: bool | None = None, *, remesh: bool = True,
        overwrite: bool = False, checkpoint_every: float = 60.0,
        max_wall: float | None = None, error_estimate: bool = False) -> Run:
    """Integrate a config and return the run (what ``coarsen run`` does).

    Parameters
    ----------
    config : path, mapping or RunConfig
        Anything :func:`load_config` takes.
    out : path, optional
        The run file to write (checkpointed: ``coarsen.resume(out)`` continues it after a
        crash). Without it the run goes to a temporary file that is read back and deleted:
        the returned ``Run`` is the same, with ``path = None``.
    t_end : float, optional
        Run to this time instead of ``time.t_end``.
    progress : bool, optional
        A progress bar on stderr (default: when stderr is a terminal).
    remesh : bool
        False keeps the initial grid throughout (the brute-force reference; the config's
        [remesh] table is stored as disabled), like ``--no-remesh``.
    overwrite : bool
        Replace an existing ``out`` (otherwise that is an error).
    checkpoint_every : float
        Wall-clock seconds between checkpoints.
    max_wall : float, optional
        Stop, with a checkpoint of the state reached, before this many seconds of wall time
        (from this call) have passed.
    error_estimate : bool
        Also run the refinements that dominate the run's error (``coarsen.workflow.error_estimate``:
        a fixed grid at dk/2 and at h/2, a band at step/2, at spacing/2 and remeshed twice as
        often; 5-6 times the run's mode-steps) and store the series ``kstar_error``, ``kstar_compensated_error``,
        ``P_mean_error`` and ``kstar_robust_error`` in the run. With ``out``, the refined runs
        are kept as run files in ``<stem>.refined/`` beside it (``coarsen.resume(out)``
        continues them too).

    Returns
    -------
    Run
        Read back from the file as written (``coarsen.open_run(out)`` gives the same).

    Raises
    ------
    ConfigError
        Bad input, before any work (nothing is written).
    NumericalFailure
        The integration failed; the file keeps every output before the failure, with
        ``status = "failed"``; the exception's ``run`` attribute is that ``Run``.
    RunStopped
        ``max_wall`` was reached (or a stop requested): the file holds a checkpoint at
        ``exc.t``, status "running"; ``exc.run`` is the run so far, ``coarsen.resume(out)``
        continues it (without ``out`` there is nothing to continue: the temporary file is gone).
    """
    from coarsen.workflow.job import run_to_file

    cfg = check_t_end(_config(config), t_end)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="coarsen-run-") as tmp:
            return _run_and_read(run_to_file, cfg, Path(tmp) / "run.h5", progress, remesh, True,
                                 checkpoint_every, keep_path=False, max_wall=max_wall,
                                 error_estimate=error_estimate)
    return _run_and_read(run_to_file, cfg, Path(out), progress, remesh, overwrite, checkpoint_every,
                         max_wall=max_wall, error_estimate=error_estimate)


def _run_and_read(run_to_file, cfg, path, progress, remesh, overwrite, checkpoint_every,
                  keep_path=True, max_wall=None, error_estimate=False) -> Run:
    def read():
        result = _open_run(path)
        if not keep_path:  # the temporary file is about to go
            result.path = result.source = None
        return result

    try:
        run_to_file(cfg, path, overwrite=overwrite, progress=progress,
                    checkpoint_every=checkpoint_every, remesh=remesh, max_wall=max_wall,
                    error_estimate=error_estimate)
    except (NumericalFailure, RunStopped) as exc:
        exc.run = read()
        if isinstance(exc, RunStopped) and not keep_path:
            exc.path = None
        raise
    return read()


def resume(path: str | os.PathLike, config: str | os.PathLike | Mapping[str, Any] | RunConfig | None = None,
           progress: bool | None = None, *, checkpoint_every: float = 60.0,
           max_wall: float | None = None, error_estimate: bool = False) -> Run:
    """Continue a run file from its last good checkpoint (what ``coarsen resume`` does).

    Parameters
    ----------
    path : path
        The run file; a damaged newest version is kept as ``FILE.h5.damaged`` and the previous
        checkpoint used.
    config : path, mapping or RunConfig, optional
        Refuse to continue unless the run was made with this config.
    progress : bool, optional
        A progress bar on stderr (default: when stderr is a terminal).
    checkpoint_every : float
        Wall-clock seconds between checkpoints.
    max_wall : float, optional
        As for :func:`run`: ``RunStopped`` (``exc.run``, ``exc.t``) after a checkpoint taken
        before this many seconds; call ``resume`` again to go on.
    error_estimate : bool
        Add an error estimate (as ``run(..., error_estimate=True)``) to a run made without one;
        a run that asks for one has it continued in any case.

    Returns
    -------
    Run
        The finished run (also when it had finished before: nothing is recomputed).
    """
    import warnings

    from coarsen.workflow.job import resume_file

    cfg = _config(config) if config is not None else None
    try:
        resume_file(path, cfg, progress=progress, checkpoint_every=checkpoint_every,
                    warn=lambda msg: warnings.warn(msg, stacklevel=3), max_wall=max_wall,
                    error_estimate=error_estimate)
    except RunStopped as exc:
        exc.run = _open_run(path)
        raise
    return _open_run(path)


def open_run(path: str | os.PathLike) -> Run:
    """Read a run file as labelled arrays.

    The newest version whose checksum holds is read whole and the file closed again, so this
    works while another process is writing the run (it then gives the last checkpoint written,
    at most one checkpoint interval behind) and after a crash. Files of the previous schema
    (``coarsen-run/2``) read the same way.

    Parameters
    ----------
    path : path
        The run file.

    Returns
    -------
    Run
        ``series``, ``spectra``, ``remeshes`` (xarray), ``config``, ``status``, ``plot()``.

    Raises
    ------
    RunFileError
        No such file, or no version of it that opens and passes its checksum (one line).
    RunFileLocked
        The file is open for writing in another program (h5py ``"r+"``/``"a"``), whose HDF5
        lock refuses readers.
    """
    return _open_run(path)


@dataclass(frozen=True)
class Prediction:
    """The predictions for one impact experiment, in mm and ms (``coarsen predict``).

    Attributes
    ----------
    rows : pandas.DataFrame
        One row per time after impact (index ``t_ms``): wavefront ``r_m_mm`` (one term) and
        ``r_m_two_term_mm``, contact radius, edge retraction ``u_r_wrap_mm`` and
        ``u_r_noslip_mm``, ``speed_lost_fraction``, scaled times ``t`` and ``t_wrinkle``,
        ``kstar``, ``wavelength_mm``, ``n_wrinkles`` and ``similarity_valid``.
    wavelength_by_t0 : pandas.DataFrame
        Wavelength [mm] at the same times (index ``t_ms``) for other wrinkle start times t~0
        (one column each): how much the unknown start time matters.
    scales : dict
        l*, l*/V, alpha, delta, the wrinkle length and time scales and the neglected effects.
    similarity : dict
        The similarity solution for this alpha (xi_c, xi_m, retraction prefactors, ...).
    correction : dict or None
        The first correction (None for a point impactor).
    experiment : dict
        The SI inputs.
    warnings : tuple of str
        Neglected effects that are not small for this input.
    validity_ms : dict
        Times [ms] below which the similarity solution holds.
    deceleration_ms : float or None
        Time [ms] where the constant-speed assumption fails.
    wrinkle_t0 : float
        The wrinkle model's start time t~0 used for ``rows``.
    radius_mm : float
        Where wrinkles are counted.
    ensemble : pandas.DataFrame or None
        With ``predict(..., ensemble=N)``: per time (index ``t_ms``) the mean robust k*, and the
        mean, std, 95% CI of the mean (``*_ci``) and central 95% range over the seeds
        (``*_range``) of ``wavelength_mm`` and ``n_wrinkles``.
    """

    rows: "pd.DataFrame"
    wavelength_by_t0: "pd.DataFrame"
    scales: dict
    similarity: dict
    correction: dict | None
    experiment: dict
    warnings: tuple
    validity_ms: dict
    deceleration_ms: float | None
    wrinkle_t0: float
    radius_mm: float
    ensemble: "pd.DataFrame | None" = None
    raw: dict = field(repr=False, default_factory=dict)

    def as_dict(self) -> dict:
        """The JSON object ``coarsen predict --json`` prints."""
        return copy.deepcopy(self.raw)

    def __str__(self) -> str:
        from coarsen.experiment.prediction import format_prediction

        return format_prediction(self.raw)

    def plot(self, out: str | os.PathLike) -> list[Path]:
        """PNGs of the wavefront and the wavelength against time in folder ``out``."""
        from coarsen.experiment.prediction import plot_prediction

        return plot_prediction(self.raw, out)


def predict(R_f: float = 13.30e-3, h: float = 450e-9, R_s: float = 1.25e-3, V: float = 1.11, *,
            times_ms: Sequence[float] = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0), r_frac: float = 0.8,
            t0: float = 0.1, similarity=None, ensemble: int | None = None, correlation: float = 1.0,
            law: bool = False, **materials: float) -> Prediction:
    """Predictions in mm and ms for one impact experiment (SI inputs; ``coarsen predict``).

    Parameters
    ----------
    R_f, h : float
        Sheet radius and thickness [m] (defaults: the example experiment, 13.30 mm, 450 nm).
    R_s, V : float
        Sphere radius [m] and impact speed [m/s] (1.25 mm, 1.11 m/s).
    times_ms : sequence of float
        Times after impact [ms].
    r_frac : float
        Radius where wrinkles are counted, as a fraction of R_f.
    t0 : float
        Start time t~0 of the wrinkle model (not fixed by the model; see ``wavelength_by_t0``).
    similarity : SimilarityResult, optional
        ``coarsen.similarity.solve(alpha)`` for this experiment's alpha, if already solved
        (it is checked to be for the same alpha); solved here otherwise.
    ensemble : int, optional
        N >= 2: also run seeds 1..N of random initial phases (``coarsen predict --ensemble``)
        and give their mean wavelength and count, the 95% CI of the mean and the central 95%
        range over the seeds (``Prediction.ensemble``).
    correlation : float
        Phase correlation length (in k) of those random starts.
    law : bool
        Also the late-time drift law's k*, wavelength and wrinkle count in every row
        (``coarsen predict --law``; ``coarsen.experiment.prediction.law_kstar``).
    **materials : float
        ``rho_s``, ``rho``, ``gamma``, ``E``, ``nu``, ``rho_e``, ``g`` (SI; defaults: steel sphere,
        water, the source's sheet; see docs/model.md part C).

    Returns
    -------
    Prediction
        ``rows`` and ``wavelength_by_t0`` as pandas DataFrames, the scales and the similarity
        solution as dicts; ``str(p)`` is the CLI's table.

    Raises
    ------
    ConfigError
        A parameter outside its physical range (unit slips such as ``h = 450`` are caught).
    """
    import pandas as pd

    from coarsen.experiment.physical import Experiment, ParameterError
    from coarsen.experiment.prediction import predict as _predict

    try:
        if not (t0 > 0):
            raise ParameterError("t0", t0, "must be > 0")
        exp = Experiment(R_f=R_f, h=h, R_s=R_s, V=V, **materials)
        if similarity is not None:
            alpha = exp.scales().alpha
            if not abs(similarity.alpha - alpha) <= 1e-12 * max(alpha, 1.0):
                raise ParameterError("similarity", f"alpha = {similarity.alpha!r}",
                                     f"is not this experiment's alpha = {alpha!r}")
        p = _predict(exp, list(times_ms), r_frac=r_frac, t0=t0, similarity=similarity,
                     ensemble=ensemble, correlation=correlation, law=law)
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    except TypeError as exc:
        raise ConfigError(f"predict: {exc}") from None
    rows = pd.DataFrame(p["rows"]).set_index("t_ms")
    by_t0 = pd.DataFrame({f"t0={k}": v for k, v in p["wavelength_mm_by_t0"].items()},
                         index=pd.Index([r["t_ms"] for r in p["rows"]], name="t_ms"))
    ens = None
    if p.get("ensemble"):
        ens = pd.DataFrame([{k: (tuple(v) if isinstance(v, list) else v) for k, v in r.items()}
                            for r in p["ensemble"]["rows"]],
                           index=pd.Index([r["t_ms"] for r in p["rows"]], name="t_ms"))
    return Prediction(rows=rows, wavelength_by_t0=by_t0, scales=p["scales"],
                      similarity=p["similarity"], correction=p["correction"],
                      experiment=p["experiment"], warnings=tuple(p["warnings"]),
                      validity_ms=p["validity_ms"], deceleration_ms=p["deceleration_ms"],
                      wrinkle_t0=p["wrinkle_t0"], radius_mm=p["radius_mm"], ensemble=ens, raw=p)


__all__ = ["load_config", "run", "resume", "open_run", "predict", "Prediction", "Run"]
