"""One run from a config to a run file, or a run resumed from its last good checkpoint: what
``coarsen run`` and ``coarsen resume`` do.

Everything that can be checked is checked before the output file is created, so a bad input
writes nothing. The run file is written at the start (so a checkpoint always exists), then on
the recorder's schedule. A process writes a run file only while it holds the file's writer
lock (``coarsen.io.lock``), taken before anything else is done to it: a second writer is refused
(``RunFileLocked``) with the file untouched.

A requested stop (``coarsen.engine.stop``: a signal while ``coarsen.engine.stop.handling`` is on, the
``max_wall`` limit) ends the run at a kernel-call boundary with a checkpoint of the state
reached and ``RunStopped`` naming the file and the time; ``resume_file`` continues it.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

from coarsen.workflow import problem

from coarsen.engine import loop, stop
from coarsen.config import RunConfig, stored_config  # noqa: F401  (stored_config: re-exported)
from coarsen.errors import ConfigError, CoarsenError, RunStopped, WriteFailure
from coarsen.io import checkpoint as ckpt
from coarsen.io.lock import writer_lock
from coarsen.io.runfile import (ERROR_SERIES, RunRecord, checkpoint_time, load_latest, restore_state,
                                write_record)
from coarsen.io.recorder import DEFAULT_CHECKPOINT_EVERY, RunRecorder
from coarsen.remesh.check import outband_warning, top_warning
from coarsen.engine.resolution import fixed_grid_warning
from coarsen.engine.fixed import FixedGrid
from coarsen.engine.outputs import output_times


class ProgressBar:
    """tqdm over simulated time, showing t, k* and P; silent when stderr is not a terminal.

    Progress is measured in t on a fixed grid (cost per unit time is constant there) and in
    log10 t when remeshing (cost per decade is then about constant), so the ETA is honest.
    """

    def __init__(self, t0: float, t_end: float, log: bool = False, enabled=None,
                 t_first: float = 1e-2, t_now: float | None = None):
        disable = (not sys.stderr.isatty()) if enabled is None else not enabled
        self.log = log
        self.origin = math.log10(max(t0, t_first)) if log else t0
        total = (math.log10(t_end) - self.origin) if log else (t_end - t0)
        self.bar = tqdm(total=total, unit="decade" if log else "t", disable=disable,
                        dynamic_ncols=True, smoothing=0.05,
                        bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}")
        self.done = 0.0
        if t_now is not None:
            self._advance(t_now)
            self.bar.reset(total=total)  # ETA from this session's speed only
            self.bar.update(self.done)

    def _advance(self, t):
        x = (math.log10(t) - self.origin) if self.log and t > 0 else (0.0 if self.log else t - self.origin)
        x = min(max(x, self.done), self.bar.total)
        self.bar.update(x - self.done)
        self.done = x

    def __call__(self, state, row):
        self._advance(row["t"])
        self.bar.set_postfix_str(f"t={row['t']:.4g} k*={row['kstar']:.4g} P={row['P']:.3g}",
                                 refresh=False)

    def close(self):
        self.bar.close()


def output_plan(cfg: RunConfig):
    """(times, spectra): a config's output times and which of them store a spectrum."""
    o = cfg.output
    return output_times(cfg.time.t0, cfg.time.t_end, o.first, o.per_decade, o.spectra_per_decade)


class Engine:
    """What integrates a config: the constraint the runner checks and the remesher
    (``coarsen.engine.base.GridPolicy``): the band of coarsen.remesh with a [remesh] table, else a
    ``coarsen.engine.fixed.FixedGrid``. The runner calls either the same way."""

    def __init__(self, cfg: RunConfig):
        self.cfg = cfg
        self.remeshing = cfg.remeshing
        if self.remeshing:
            from coarsen import remesh

            try:
                self.remesher = problem.build_remesher(cfg)
            except ValueError as exc:
                raise ConfigError(f"config: {exc}") from None
            self.constraint = self.remesher.constraint
            limit = remesh.MAX_T_END
            if self.remesher.params.bottom == "frozen" and cfg.time.t_end > limit:
                raise ConfigError(
                    f"time.t_end = {cfg.time.t_end:g} cannot be reached: beyond t ~ {limit:g} the "
                    "band's smallest coefficient w k^5 (falling like t^(-12/5)) leaves double "
                    "precision")
        else:
            self.remesher = FixedGrid()
            self.constraint = problem.build_constraint(cfg)

    @property
    def stepper_factory(self):
        """The remesher's stepper factory (what ``loop.integrate`` uses)."""
        return self.remesher.stepper_factory

    def initial_state(self):
        try:
            if self.remeshing:
                return self.remesher.initial_state(self.cfg.time.t0, self.cfg.initial.velocity)
            return problem.build_state(self.cfg)
        except ValueError as exc:
            raise ConfigError(f"config: {exc}") from None

    def adopt(self, state):
        """Continue from a restored state (binds the band's constraint view to it)."""
        if self.remeshing:
            self.remesher.constraint.bind(state)
        return state


def schedule_warnings(cfg: RunConfig) -> list[str]:
    """What in a valid config's output schedule is almost certainly not what was meant."""
    t, o = cfg.time, cfg.output
    if t.t0 == 0 and o.first >= t.t_end:
        return [f"output.first = {o.first!r} is not before time.t_end = {t.t_end!r}: the run "
                f"writes t = 0 and t = {t.t_end!r} only, no output in between"]
    return []


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _integrate(cfg, engine, state, path, record, start, progress, every, wall_offset=0.0,
               warn=_stderr):
    times, spectra = output_plan(cfg)
    recorder = RunRecorder(path, record, every=every, wall_offset=wall_offset, start=start)
    bar = ProgressBar(cfg.time.t0, cfg.time.t_end, log=engine.remeshing,
                      enabled=progress, t_first=cfg.output.first,
                      t_now=state.t if start > 0 else None)
    try:
        with stop.writing(path), stop.active():
            state = loop.integrate(state, engine.constraint, times, spectra, handlers=[recorder],
                               progress=bar, start=start, remesher=engine.remesher)
    except RunStopped as exc:
        raise exc.located(path, checkpoint_time(record.checkpoint)) from None
    finally:
        bar.close()
    for message in end_warnings(engine.remeshing, record.remeshes, state.grid.k, record.series):
        warn(f"coarsen: warning: {message}")
    return state


def end_warnings(remeshing: bool, remeshes, grid_k, series) -> list[str]:
    """What a finished (or stopped) run says about its own accuracy: the out-band check of a
    remeshed run and whether its band top was where remesh.kappa_top put it
    (``coarsen.remesh.check``), the resolution of a fixed grid
    (``coarsen.engine.resolution``). ``coarsen run`` / ``resume`` print them at the end, a sweep under
    each run's report line."""
    found = ([outband_warning(remeshes), top_warning(remeshes)] if remeshing
             else [fixed_grid_warning(grid_k, series)])
    return [m for m in found if m is not None]


def file_warnings(path) -> list[str]:
    """``end_warnings`` of the run in a run file, as written (its newest valid state)."""
    record, source, _ = load_latest(Path(path))
    cfg = stored_config(record, source)
    ckpt_state = record.checkpoint or {}
    grid_k = ckpt_state["k"] if "k" in ckpt_state else problem.build_grid(cfg).k
    return end_warnings(cfg.remeshing, record.remeshes, grid_k, record.series)


def run_to_file(cfg: RunConfig, out, t_end: float | None = None, overwrite: bool = False,
                progress=None, checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
                remesh: bool = True, warn=_stderr, writer: str = "coarsen run",
                max_wall: float | None = None, error_estimate: bool = False):
    """Integrate ``cfg`` (optionally to another t_end, or without its remeshing) and write the
    run file ``out``; the config stored in the file is the one that ran.

    With ``error_estimate``, the refined runs of ``coarsen.workflow.error_estimate`` are run after it,
    each to its own run file (``error_estimate.sidecar``), and the ``*_error`` series written
    into ``out`` (see ``estimate_to_file``); their configs are checked before any work, and an
    existing refined run file is refused like an existing ``out`` (``overwrite`` replaces it).

    ``RunFileLocked`` if another process is writing ``out`` (before any work; ``writer`` is
    what this process calls itself in the lock file); ``WriteFailure`` if the operating system
    refuses a write (the file keeps its last good checkpoint); ``RunStopped`` if a stop was
    requested or ``max_wall`` seconds (from this call) would have passed: the file then holds a
    checkpoint of the state reached, taken before the limit."""
    max_wall = check_max_wall(max_wall)
    with wall_limit(max_wall):
        return _run_to_file(cfg, out, t_end, overwrite, progress, checkpoint_every, remesh,
                            warn, writer, error_estimate)


def _run_to_file(cfg, out, t_end, overwrite, progress, checkpoint_every, remesh, warn, writer,
                 error_estimate=False):
    if t_end is not None:
        cfg = cfg.with_t_end(t_end)
    if not remesh:
        cfg = cfg.without_remesh()
    out = Path(out)
    _check_interval(checkpoint_every)
    if not out.parent.is_dir():
        raise ConfigError(f"output folder {out.parent} does not exist")
    with writer_lock(out, writer, warn=warn):
        if out.exists() and not overwrite:
            raise ConfigError(f"output file {out} exists (use --overwrite, or 'coarsen resume {out}')")
        for w in schedule_warnings(cfg):
            warn(f"coarsen: warning: {w}")
        engine = Engine(cfg)
        state = engine.initial_state()
        estimate = _new_estimate(cfg, out, overwrite) if error_estimate else None
        if overwrite:
            for old in (out, ckpt.prev_path(out), ckpt.tmp_path(out)):
                if old.exists():
                    old.unlink()
        record = RunRecord(cfg.canonical_json(), cfg.hash())
        if estimate is not None:
            record.error_estimate = estimate.to_json()
        state = _integrate(cfg, engine, state, out, record, 0, progress, checkpoint_every,
                           warn=warn)
        if estimate is not None:
            estimate_to_file(cfg, estimate, out, record, progress, checkpoint_every, writer)
        return state


def _versions(path: Path):
    return (path, ckpt.prev_path(path), ckpt.tmp_path(path))


def _new_estimate(cfg, out: Path, overwrite: bool):
    """The ``ErrorEstimate`` of a new run, its refined configs checked (each as an engine
    would take it); their old run files removed with ``overwrite``, else refused."""
    from coarsen.workflow.error_estimate import ErrorEstimate, sidecar

    estimate = ErrorEstimate(cfg)
    for r, rcfg in zip(estimate.refinements, estimate.configs().values()):
        Engine(rcfg)
        for old in _versions(sidecar(out, r)):
            if old.exists():
                if not overwrite:
                    raise ConfigError(f"error-estimate run file {old} exists (use --overwrite, "
                                      f"or 'coarsen resume {out}')")
                old.unlink()
    return estimate


def estimate_to_file(cfg, estimate, out: Path, record: RunRecord, progress, checkpoint_every,
                     writer: str) -> None:
    """Bring each refined run of ``estimate`` to finished (run, resume or reuse its run file
    ``error_estimate.sidecar(out, r)``), then write the ``*_error`` series combined from them
    (``ErrorEstimate.combine``) into the finished run file ``out``, whose lock the caller holds.
    Every step is a run or a resume of a deterministic run, so an estimate interrupted anywhere
    and resumed is the same to the bit. ``CoarsenError`` if a refined run failed or its file was
    made with another config."""
    from coarsen.workflow.error_estimate import sidecar

    refined = {}
    for r, rcfg in zip(estimate.refinements, estimate.configs().values()):
        path = sidecar(out, r)
        who = f"{writer}, error estimate {r.name} of {out.name}"
        if not any(p.exists() for p in _versions(path)):
            path.parent.mkdir(exist_ok=True)
            run_to_file(rcfg, path, progress=progress, checkpoint_every=checkpoint_every,
                        warn=lambda m: None, writer=who)
        else:
            rec, source, _ = load_latest(path)
            if stored_config(rec, source).hash() != rcfg.hash():
                raise CoarsenError(f"{path}: made with another config than the refinement "
                                   f"{r.name} of {out} (remove it to run it again)")
            if rec.status == "failed":
                raise CoarsenError(f"error estimate of {out}: the refined run {r.name} failed: "
                                   f"{rec.message} ({path})")
            if rec.status != "finished":
                resume_file(path, rcfg, progress=progress, checkpoint_every=checkpoint_every,
                            warn=lambda m: None, writer=who)
        rec, source, _ = load_latest(path)
        if rec.status != "finished":
            raise CoarsenError(f"error estimate of {out}: the refined run {r.name} did not "
                               f"finish: {rec.message} ({path})")
        refined[r.name] = rec.series
    for name, values in estimate.combine(record.series, refined).items():
        record.series[name] = [float(x) for x in values]
    write_record(out, record)


def estimate_pending(record: RunRecord) -> bool:
    """Whether a run file asks for an error estimate that is not yet in it."""
    return bool(record.error_estimate) and not all(n in record.series for n in ERROR_SERIES)


def _check_interval(seconds: float) -> None:
    if not (seconds > 0 and math.isfinite(seconds)):
        raise ConfigError(f"--checkpoint-every = {seconds!r} must be a positive number of seconds")


def check_max_wall(seconds) -> float | None:
    """A wall-time limit in seconds (None: none); ConfigError naming a bad value."""
    if seconds is None:
        return None
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) \
            or not (seconds > 0 and math.isfinite(seconds)):
        raise ConfigError(f"--max-wall = {seconds!r} must be a positive number of seconds")
    return float(seconds)


@contextmanager
def wall_limit(max_wall: float | None, since: float | None = None):
    """Stop the runs of this process ``max_wall`` seconds after ``since`` (``time.time()``;
    default now), checkpointed, before the limit (``coarsen.engine.stop.set_deadline``); None: no
    limit (an outer one stays)."""
    if max_wall is None:
        yield
        return
    old = stop.limit()
    end = (time.time() if since is None else since) + max_wall
    if old[0] is None or end < old[0]:
        stop.set_deadline(end, f"--max-wall {max_wall:g}")
    try:
        yield
    finally:
        stop.set_deadline(*old)


def _flatten(d, prefix=""):
    out = {}
    for key, val in d.items():
        name = f"{prefix}{key}"
        if isinstance(val, dict):
            out.update(_flatten(val, name + "."))
        else:
            out[name] = val
    return out


def config_differences(stored: RunConfig, given: RunConfig) -> list[str]:
    a = _flatten(json.loads(stored.canonical_json()))
    b = _flatten(json.loads(given.canonical_json()))
    return [f"{k}: {a.get(k)!r} in the run, {b.get(k)!r} given" for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k)]


def resume_file(path, config: RunConfig | None = None, progress=None,
                checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY, warn=print,
                writer: str = "coarsen resume", max_wall: float | None = None,
                error_estimate: bool = False):
    """Continue the run in ``path`` from its newest valid checkpoint; returns the final state,
    or None when the run had already finished (with its error estimate, if it asks for one).
    The error estimate the file asks for is continued, or made for a finished run; with
    ``error_estimate`` one is added to a run that did not ask for it. ``RunFileLocked`` if
    another process is writing it (before anything is read or touched); ``RunStopped`` as for
    ``run_to_file``."""
    path = Path(path)
    _check_interval(checkpoint_every)
    max_wall = check_max_wall(max_wall)
    if not any(p.exists() for p in (path, ckpt.prev_path(path), ckpt.tmp_path(path))):
        raise ConfigError(f"run file not found: {path}")
    with wall_limit(max_wall), writer_lock(path, writer, warn=warn):
        return _resume_locked(path, config, progress, checkpoint_every, warn, writer,
                              error_estimate)


def _resume_locked(path, config, progress, checkpoint_every, warn, writer="coarsen resume",
                   error_estimate=False):
    try:
        record, source, warnings = load_latest(path)
    except ckpt.CorruptFile as exc:
        raise CoarsenError(str(exc)) from None
    for w in warnings:
        warn(f"coarsen: warning: {w}")
    cfg = stored_config(record, source)
    if config is not None and config.hash() != cfg.hash():
        diff = "; ".join(config_differences(cfg, config))
        raise ConfigError(f"refusing to resume {path} with a changed config: {diff}")
    estimate = None
    if record.error_estimate or error_estimate:
        from coarsen.workflow.error_estimate import ErrorEstimate

        estimate = (ErrorEstimate.from_json(cfg, record.error_estimate) if record.error_estimate
                    else ErrorEstimate(cfg))
        record.error_estimate = estimate.to_json()
    if record.status == "finished":
        if estimate is None or not estimate_pending(record):
            return None
        estimate_to_file(cfg, estimate, path, record, progress, checkpoint_every, writer)
        return restore_state(record.checkpoint)
    if record.checkpoint is None:
        raise CoarsenError(f"{source}: no checkpoint to resume from")
    if source != path:
        try:
            if path.exists():
                damaged = path.with_name(path.name + ".damaged")
                os.replace(path, damaged)
                warn(f"coarsen: warning: kept the damaged {path} as {damaged}")
            os.replace(source, path)
        except OSError as exc:
            raise WriteFailure(ckpt.write_error(path, exc)) from None
        warn(f"coarsen: warning: resuming from the earlier checkpoint {source.name}")
    c = record.checkpoint
    record.series = {name: vals[: c["n_rows"]] for name, vals in record.series.items()}
    record.spectra = record.spectra[: c["n_spectra"]]
    record.status, record.message = "running", ""
    record.remeshes = record.remeshes[: c["n_remeshes"]]
    engine = Engine(cfg)
    state = engine.adopt(restore_state(c))
    state = _integrate(cfg, engine, state, path, record, c["next_output"], progress,
                       checkpoint_every, wall_offset=c["wall_seconds"], warn=warn)
    if estimate is not None:
        estimate_to_file(cfg, estimate, path, record, progress, checkpoint_every, writer)
    return state
