"""Many independent runs over a parameter list, each to its own run file: ``coarsen sweep``.

A sweep file (TOML) names a base config and the changes of each run:

    base = "quick.toml"          # relative to the sweep file
    out_dir = "sweep_out"        # relative to the sweep file; one FILE.h5 per run
    workers = 2                  # local processes (default: number of CPUs)
    checkpoint_every = 60.0      # wall-clock seconds between each run's checkpoints
    error_estimate = false       # true: every run with its error estimate (coarsen.error_estimate;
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
              "error_estimate"}

POOL_RESTARTS = 3
"""Times a local process pool whose worker died is rebuilt to finish the runs left."""


@dataclass(frozen=True)
class SweepRun:
    name: str
    config_json: str
    out: str
    checkpoint_every: float = 60.0  # recorder.DEFAULT_CHECKPOINT_EVERY
    error_estimate: bool = False  # run (or add) the run's error estimate (coarsen.error_estimate)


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
                             float(every), estimate))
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


def run_one(run) -> str:
    """Bring one run file to 'finished': run, resume or skip. Returns what was done."""
    if isinstance(run, SimilarityRun):
        return run_similarity(run)
    from coarsen.errors import RunFileLocked
    from coarsen.io import checkpoint as ckpt
    from coarsen.io.runfile import load_latest
    from coarsen.job import estimate_pending, resume_file, run_to_file, stored_config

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
    except CoarsenError as exc:
        return f"failed: {exc}"
    except ckpt.CorruptFile as exc:
        return f"failed: {exc}"


def run_sweep(runs: list[SweepRun], workers: int | None = None, scheduler: str | None = None):
    """Run all runs; returns [(run, what was done)] in the order given."""
    if scheduler:
        results = _run_on_dask(runs, scheduler)
    elif (workers or os.cpu_count() or 1) == 1 or len(runs) == 1:
        results = [run_one(r) for r in runs]
    else:
        results = _run_on_pool(runs, workers or os.cpu_count())
    return list(zip(runs, results))


def _run_on_dask(runs, scheduler: str) -> list[str]:
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'coarsen[dask]'") from None
    try:
        client = Client(scheduler, timeout="30s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {scheduler}: cannot reach it ({exc})") from None
    with client:
        # a task whose worker dies is rescheduled by dask itself (allowed-failures); the run
        # resumes from its file. retries covers an exception raised by a worker's own fault.
        futures = client.map(run_one, runs, pure=False, retries=1)
        results = []
        for fut in futures:
            try:
                results.append(fut.result())
            except Exception as exc:  # KilledWorker, a lost scheduler, ...: report, go on
                results.append(f"failed: {type(exc).__name__}: {exc}".splitlines()[0])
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


def _run_on_pool(runs, workers: int) -> list[str]:
    from concurrent.futures.process import BrokenProcessPool

    results: list[str | None] = [None] * len(runs)
    for round_ in range(1 + POOL_RESTARTS):
        left = [i for i, r in enumerate(results) if r is None]
        if not left:
            break
        with ProcessPoolExecutor(max_workers=min(workers, len(left))) as pool:
            futures = {i: pool.submit(run_one, runs[i]) for i in left}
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
