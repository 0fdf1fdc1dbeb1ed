"""Many independent runs over a parameter list, each to its own run file: ``coarsen sweep``.

A sweep file (TOML) names a base config and the changes of each run:

    base = "quick.toml"          # relative to the sweep file
    out_dir = "sweep_out"        # relative to the sweep file; one FILE.h5 per run
    workers = 2                  # local processes (default: number of CPUs)
    checkpoint_every = 60.0      # wall-clock seconds between each run's checkpoints
    max_wall = 3500              # optional: stop the sweep, checkpointed, before this many
                                 # seconds (or --max-wall); the same command continues it
    error_estimate = false       # true: every run with its error estimate (coarsen.workflow.error_estimate;
                                 # refined runs in out_dir/<name>.refined/, 5-6x the cost)

    [vary]                       # the cartesian product of these lists ...
    "initial.seed" = [1, 2]
    "constraint.n" = [0.0, 1.5]

    [[run]]                      # ... and/or explicit runs: dotted keys, optional name
    name = "fine"
    "grid.dk" = 0.005

A sweep of the similarity solver instead lists scaled sphere radii; each alpha writes
``out_dir/alpha-<A>.json`` (the solver's summary, written atomically):

    out_dir = "alpha_out"
    [similarity]
    alpha = [0.0, 0.5, 1.0, 2.0]

Every run's config is validated before any work starts. A run whose file is finished is
skipped; an unfinished one is resumed from its last checkpoint; a failed one is reported and
left alone; one whose file another process is writing (it holds the file's lock) is reported as
"locked" and not touched. Runs go to a local process pool, or with ``--scheduler ADDRESS`` to a
running dask.distributed scheduler.

A dying worker loses at most one checkpoint interval of a run: the run is started again (dask
reschedules a task whose worker died, up to its ``distributed.scheduler.allowed-failures``
times; the local pool is rebuilt up to ``POOL_RESTARTS`` times) and resumes from the last
checkpoint in its file. The dead process's lock went with it (the kernel releases it).

Stops (``coarsen.engine.stop``): SIGTERM, SIGINT or SIGHUP to the sweep's process, or its wall-time
limit, stops every run in progress at its next kernel-call boundary with a checkpoint of the
state reached ("stopped at t = ..."); runs not yet started are left ("not started"). A local
pool's workers get the stop from their parent (a shared event; they ignore the signals
themselves); on a dask cluster the driver asks the workers to stop the sweep's runs
(``stop.stop_paths``). A dask worker that is told to close (SIGTERM to ``dask worker``, a
retired worker) checkpoints its runs through the same path (``coarsen.workflow.dask_plugin.CheckpointOnClose``, which
the sweep registers) and the sweep runs them again elsewhere, from their files.
"""

from __future__ import annotations

import copy
import itertools
import json
import os
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from coarsen.config import load_config, parse_config, set_dotted
from coarsen.errors import CoarsenError, ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SWEEP_KEYS = {"base", "out_dir", "workers", "vary", "run", "similarity", "checkpoint_every",
              "max_wall", "error_estimate"}

POOL_RESTARTS = 3
"""Times a local process pool whose worker died is rebuilt to finish the runs left."""


@dataclass(frozen=True)
class SweepRun:
    name: str
    config_json: str
    out: str
    checkpoint_every: float = 60.0  # recorder.DEFAULT_CHECKPOINT_EVERY
    max_wall: float | None = None   # the sweep file's max_wall (seconds for the whole sweep)
    error_estimate: bool = False  # run (or add) the run's error estimate (coarsen.workflow.error_estimate)


@dataclass(frozen=True)
class SimilarityRun:
    name: str
    alpha: float
    out: str


def _similarity_runs(path: Path, spec: dict, out_dir: Path) -> list[SimilarityRun]:
    table = spec["similarity"]
    if not isinstance(table, dict) or set(table) - {"alpha"} or "alpha" not in table:
        raise ConfigError(f"{path}: [similarity] takes one key, alpha = [list of values >= 0]")
    alphas = table["alpha"]
    if not isinstance(alphas, list) or not alphas:
        raise ConfigError(f"{path}: similarity.alpha = {alphas!r} must be a non-empty list")
    runs = []
    for a in alphas:
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not (a >= 0) or a != a or a == float("inf"):
            raise ConfigError(f"{path}: similarity.alpha = {a!r} must be a finite number >= 0")
        runs.append(SimilarityRun(f"alpha-{a:g}", float(a), str(out_dir / f"alpha-{a:g}.json")))
    return runs


def _name(overrides: dict) -> str:
    parts = []
    for key, val in overrides.items():
        parts.append(f"{key.split('.')[-1]}-{val}")
    name = "_".join(parts) or "base"
    return re.sub(r"[^A-Za-z0-9_.+-]", "", name)


def load_sweep(path) -> tuple[list[SweepRun], int | None]:
    """The runs of a sweep file, all validated; ConfigError names the bad run and value."""
    path = Path(path)
    try:
        spec = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"sweep file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    unknown = set(spec) - SWEEP_KEYS
    if unknown:
        raise ConfigError(f"{path}: unknown sweep key {sorted(unknown)[0]!r}")
    if "similarity" in spec:
        if set(spec) & {"base", "vary", "run"}:
            raise ConfigError(f"{path}: a [similarity] sweep takes no base, [vary] or [[run]]")
        return _similarity_runs(path, spec, path.parent / spec.get("out_dir", path.stem + "_out")), \
            spec.get("workers")
    if "base" not in spec:
        raise ConfigError(f"{path}: missing required key 'base'")
    base = load_config(path.parent / spec["base"])
    out_dir = path.parent / spec.get("out_dir", path.stem + "_out")
    workers = spec.get("workers")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ConfigError(f"{path}: workers = {workers!r} must be a positive integer")
    every = spec.get("checkpoint_every", 60.0)
    if isinstance(every, bool) or not isinstance(every, (int, float)) \
            or not (0 < every < float("inf")):
        raise ConfigError(f"{path}: checkpoint_every = {every!r} must be a positive number "
                          "of seconds")
    max_wall = spec.get("max_wall")
    if max_wall is not None and (isinstance(max_wall, bool) or not isinstance(max_wall, (int, float))
                                 or not (0 < max_wall < float("inf"))):
        raise ConfigError(f"{path}: max_wall = {max_wall!r} must be a positive number of seconds")
    estimate = spec.get("error_estimate", False)
    if not isinstance(estimate, bool):
        raise ConfigError(f"{path}: error_estimate = {estimate!r} must be true or false")
    variations = []
    vary = spec.get("vary", {})
    if not isinstance(vary, dict):
        raise ConfigError(f"{path}: [vary] must be a table of lists")
    for key, values in vary.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{path}: vary.{key} = {values!r} must be a non-empty list")
    if vary:
        keys = list(vary)
        for combo in itertools.product(*(vary[k] for k in keys)):
            variations.append((None, dict(zip(keys, combo))))
    for i, run in enumerate(spec.get("run", [])):
        run = dict(run)
        variations.append((run.pop("name", None), run))
    if not variations:
        variations.append((None, {}))
    runs, names = [], set()
    for name, overrides in variations:
        name = name or _name(overrides)
        if name in names:
            raise ConfigError(f"{path}: two runs are named {name!r}")
        names.add(name)
        data = copy.deepcopy(base.model_dump(mode="json"))
        for key, val in overrides.items():
            set_dotted(data, key, val, f"{path}: run {name!r}")
        try:
            cfg = parse_config(data)
        except ConfigError as exc:
            raise ConfigError(f"{path}: run {name!r}: {exc}") from None
        runs.append(SweepRun(name, cfg.canonical_json(), str(out_dir / f"{name}.h5"),
                             float(every), None if max_wall is None else float(max_wall),
                             estimate))
    return runs, workers


def run_similarity(run: SimilarityRun) -> str:
    """Solve one alpha unless its result file exists; the file is written atomically."""
    out = Path(run.out)
    if out.exists():
        try:
            json.loads(out.read_text())
            return "skipped (finished)"
        except ValueError:
            pass  # damaged: solve again
    from coarsen.similarity.solve import solve

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"failed: cannot create {out.parent}: {exc.strerror}"
    try:
        summary = solve(run.alpha).summary()
    except (ValueError, ArithmeticError) as exc:
        return f"failed: {exc}"
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text(json.dumps(summary, default=float, indent=1))
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        return f"failed: cannot write {out}: {exc.strerror}"
    return "ran"


SWEEP_DONE = ("ran", "resumed", "skipped (finished)")
"""What ``run_one`` returns for a run whose file is finished (any other answer: not finished)."""
STOPPED = "stopped at t = "
NOT_STARTED = "not started (the sweep was stopped)"
"""What ``run_one`` returns for a run stopped by a stop request (checkpointed) and one not begun."""


def run_one(run, deadline: float | None = None) -> str:
    """Bring one run file to 'finished': run, resume or skip. Returns what was done.
    ``deadline`` (``time.time()``): stop, checkpointed, before it (``coarsen.engine.stop``)."""
    from coarsen.engine import stop

    old = stop.limit()
    if deadline is not None and (old[0] is None or deadline < old[0]):
        stop.set_deadline(deadline, "max_wall")
    try:
        if stop.requested() is not None or (not isinstance(run, SimilarityRun)
                                            and stop.path_stopped(run.out)):
            return NOT_STARTED
        if isinstance(run, SimilarityRun):
            return run_similarity(run)
        return _run_one(run)
    finally:
        stop.set_deadline(*old)


def _run_one(run) -> str:
    from coarsen.errors import RunStopped
    from coarsen.errors import RunFileLocked
    from coarsen.io import checkpoint as ckpt
    from coarsen.io.runfile import load_latest
    from coarsen.config import stored_config
    from coarsen.workflow.job import estimate_pending, resume_file, run_to_file

    cfg = parse_config(json.loads(run.config_json))
    out = Path(run.out)
    writer = f"coarsen sweep, run {run.name}"
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"failed: cannot create {out.parent}: {exc.strerror}"
    exists = any(p.exists() for p in (out, ckpt.prev_path(out), ckpt.tmp_path(out)))
    try:
        if not exists:
            run_to_file(cfg, out, progress=False, checkpoint_every=run.checkpoint_every,
                        warn=lambda m: None, writer=writer, error_estimate=run.error_estimate)
            return "ran"
        record, _, _ = load_latest(out)  # reading needs no lock
        if stored_config(record, out).hash() != cfg.hash():
            return "refused: the existing file was made with another config"
        wants = estimate_pending(record) or (run.error_estimate and not record.error_estimate)
        if record.status == "finished" and not wants:
            return "skipped (finished)"
        if record.status == "failed":
            return f"failed earlier: {record.message}"
        resume_file(out, cfg, progress=False, checkpoint_every=run.checkpoint_every,
                    warn=lambda m: None, writer=writer, error_estimate=run.error_estimate)
        return "resumed"
    except RunFileLocked as exc:
        return f"locked: {exc}"
    except RunStopped as exc:
        return f"{STOPPED}{exc.t:.6g} ({exc.reason.text or 'stopped'})"
    except CoarsenError as exc:
        return f"failed: {exc}"
    except ckpt.CorruptFile as exc:
        return f"failed: {exc}"


def run_sweep(runs: list[SweepRun], workers: int | None = None, scheduler: str | None = None,
              deadline: float | None = None):
    """Run all runs; returns [(run, what was done)] in the order given. ``deadline``
    (``time.time()``): every run stops, checkpointed, before it."""
    if scheduler:
        results = _run_on_dask(runs, scheduler, deadline)
    elif (workers or os.cpu_count() or 1) == 1 or len(runs) == 1:
        results = [run_one(r, deadline) for r in runs]
    else:
        results = _run_on_pool(runs, workers or os.cpu_count(), deadline)
    return list(zip(runs, results))


WORKER_RETRIES = 3
"""Times the dask driver starts again a run whose worker closed under it (checkpointed)."""


def _run_on_dask(runs, scheduler: str, deadline=None) -> list[str]:
    from coarsen.engine import stop

    try:
        from dask.distributed import Client, wait
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'coarsen[dask]'") from None
    try:
        client = Client(scheduler, timeout="30s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {scheduler}: cannot reach it ({exc})") from None
    with client:
        from coarsen.workflow.dask_plugin import CheckpointOnClose

        # a worker told to close checkpoints the runs it has
        client.register_plugin(CheckpointOnClose(), name=CheckpointOnClose.name)
        client.run(stop.unstop_paths, [r.out for r in runs])  # an earlier stopped sweep's
        # a task whose worker dies is rescheduled by dask itself (allowed-failures); the run
        # resumes from its file. retries covers an exception raised by a worker's own fault.
        futures = client.map(run_one, runs, deadline=deadline, pure=False, retries=1)
        results: list = [None] * len(runs)
        again = [0] * len(runs)
        told = False
        while any(r is None for r in results):
            if not told and stop.requested() is not None and stop.requested().kind == "signal":
                # this process was stopped: so are the sweep's runs, wherever they are
                client.run(stop.stop_paths, [r.out for r in runs])
                told = True
            try:
                wait([f for f, r in zip(futures, results) if r is None], timeout=0.5,
                     return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing new: look again (and at this process's stop)
                pass
            for i, fut in enumerate(futures):
                if results[i] is not None or not fut.done():
                    continue
                try:
                    what = fut.result()
                except Exception as exc:  # KilledWorker, a lost scheduler, ...: report, go on
                    what = f"failed: {type(exc).__name__}: {exc}".splitlines()[0]
                if (what.startswith(STOPPED) and stop.WORKER_CLOSING in what and not told
                        and again[i] < WORKER_RETRIES):
                    again[i] += 1  # its worker closed under it: on another one, from its file
                    futures[i] = client.submit(run_one, runs[i], deadline=deadline, pure=False,
                                               retries=1)
                    continue
                results[i] = what
    return results


def _finished_unreported(run) -> str:
    """What a run did that a rebuilt pool finds finished although it was unfinished when the
    sweep handed it to the pool that broke: it finished there, and the report of it was lost with
    that pool (a worker's result still in the pipe when another worker died). 'resumed' if its
    file was written by more than one process, else 'ran'."""
    if isinstance(run, SimilarityRun):
        return "ran"
    from coarsen.io import checkpoint as ckpt
    from coarsen.io.runfile import load_latest

    try:
        record, _, _ = load_latest(Path(run.out))
    except (ckpt.CorruptFile, OSError):  # unreadable now: say what the pool saw
        return "skipped (finished)"
    return "resumed" if len(record.checkpoint.get("sessions", [0])) > 1 else "ran"


def _run_on_pool(runs, workers: int, deadline=None) -> list[str]:
    import multiprocessing

    from coarsen.engine import stop

    ctx = multiprocessing.get_context()
    event = ctx.Event()  # set by this process's signal handler: the workers' runs stop
    stop.share(event)
    try:
        return _pool_rounds(runs, workers, deadline, ctx, event)
    finally:
        stop.unshare()


def _pool_rounds(runs, workers, deadline, ctx, event) -> list[str]:
    import signal
    from concurrent.futures.process import BrokenProcessPool

    from coarsen.engine import stop

    results: list[str | None] = [None] * len(runs)
    for round_ in range(1 + POOL_RESTARTS):
        left = [i for i, r in enumerate(results) if r is None]
        if not left:
            break
        if stop.requested() is not None:
            for i in left:
                results[i] = NOT_STARTED
            break
        with ProcessPoolExecutor(max_workers=min(workers, len(left)), mp_context=ctx,
                                 initializer=stop.pool_worker, initargs=(event,)) as pool:
            def kill_workers(pool=pool):  # a second signal: the workers exit at once too
                for proc in list((pool._processes or {}).values()):
                    os.kill(proc.pid, signal.SIGKILL)
            stop.on_abort(kill_workers)
            futures = {i: pool.submit(run_one, runs[i], deadline) for i in left}
            for i, fut in futures.items():
                try:
                    results[i] = fut.result()
                except BrokenProcessPool:
                    pass  # a worker died: this run is started again in a new pool
                else:
                    if round_ > 0 and results[i] == "skipped (finished)":
                        results[i] = _finished_unreported(runs[i])
    return [r if r is not None else "failed: its worker process died "
            f"{1 + POOL_RESTARTS} times" for r in results]
