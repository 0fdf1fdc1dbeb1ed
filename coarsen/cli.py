"""The ``coarsen`` command line: run, resume, inspect, sweep, similarity, predict.

Errors the user can act on (``CoarsenError``) print as one line on stderr, without a traceback,
and set the exit status:

    0  done
    2  refused before any work: bad input (config key or value, option, missing file), or the
       run file is being written by another process (``RunFileLocked``: the line names it)
    3  the run failed: a numerical failure (the file keeps every output before it, status
       "failed"), an unreadable run file, or sweep runs that did not finish
    4  a write was refused by the operating system (``WriteFailure``: disk full, file too
       large, I/O error, output folder removed): the line names the file and the error; the
       file keeps its last good checkpoint, and ``coarsen resume FILE`` continues it
   75  not finished, resumable: the --max-wall limit was reached; the line names the file and
       the t of the checkpoint written just before the limit (``coarsen resume FILE``; a
       sweep or ensemble: the same command again)
  128+N  stopped by signal N (130 SIGINT / Ctrl-C, 143 SIGTERM, 129 SIGHUP) during run, resume,
       sweep or ensemble: a checkpoint of the state reached was written (the line names the
       file and t); a second signal exits at once, the file keeping its previous checkpoint.
       Other commands: 130 on Ctrl-C.
"""

from __future__ import annotations

import math
import os
import sys
import time

import click

from coarsen.errors import CoarsenError, ConfigError, RunFileLocked, RunStopped, WriteFailure

EXIT_REFUSED, EXIT_FAILED, EXIT_WRITE, EXIT_INTERRUPTED = 2, 3, 4, 130
EXIT_UNFINISHED = 75  # coarsen.engine.stop.EXIT_UNFINISHED


def _process_start() -> float:
    """When this process started (``time.time()``; Linux: from /proc, else now)."""
    try:
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        now = time.time()
        return min(now, now - (uptime - ticks / os.sysconf("SC_CLK_TCK")))
    except (OSError, ValueError, IndexError):
        return time.time()


STARTED = _process_start()
"""When the command's process started (``--max-wall`` counts from here)."""

MAX_WALL_HELP = ("Stop, checkpointed, before this many seconds of wall time (from the command's "
                 "start); exit status 75, and 'coarsen resume' continues.")


LAZY_COMMANDS = {"similarity": "coarsen.similarity.command:similarity"}
"""Subcommands defined in their own subsystem, imported only when used (fast start-up)."""


def _own_process() -> bool:
    """Whether this process is the ``coarsen`` command (``coarsen ...`` or ``python -m
    coarsen``), not a Python session that called the CLI in-process (tests, notebooks)."""
    return os.path.basename(sys.argv[0]) in ("coarsen", "__main__.py")


def _leave(code) -> None:
    """End the ``coarsen`` process with exit status ``code`` without the interpreter's teardown.

    Why: with the kernels loaded, tearing the interpreter down (freeing numba's and LLVM's
    objects module by module) is paid by every command after its work is done. Nothing
    is lost by skipping it: the run file is written, fsynced and closed and its lock released
    before a command returns; the atexit handlers (logging, weakref finalizers such as temporary
    folders, multiprocessing) still run here, and the standard streams are flushed. Returns
    (the normal exit follows) when a non-daemon thread is still running, which Python's exit
    would wait for, or when ``code`` is a message rather than a status."""
    import threading

    if code is None:
        code = 0
    if not isinstance(code, int):
        return
    if any(t.is_alive() and not t.daemon for t in threading.enumerate()
           if t is not threading.main_thread()):
        return
    import atexit

    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)
    if run_exit_handlers is not None:
        run_exit_handlers()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said there
            pass
    os._exit(code)


class _Group(click.Group):
    def main(self, *args, **kwargs):
        try:
            return super().main(*args, **kwargs)
        except SystemExit as exc:  # every standalone command ends here, success or not
            if _own_process():
                _leave(exc.code)
            raise

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(LAZY_COMMANDS))

    def get_command(self, ctx, name):
        if name in LAZY_COMMANDS:
            import importlib

            module, attr = LAZY_COMMANDS[name].split(":")
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, name)

    def invoke(self, ctx):
        import signal

        if hasattr(signal, "SIGXFSZ"):  # past RLIMIT_FSIZE a write fails with EFBIG, not a kill
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        try:
            return super().invoke(ctx)
        except (ConfigError, RunFileLocked) as exc:
            click.echo(f"coarsen: error: {exc}", err=True)
            sys.exit(EXIT_REFUSED)
        except WriteFailure as exc:
            click.echo(f"coarsen: write failed: {exc}", err=True)
            sys.exit(EXIT_WRITE)
        except RunStopped as exc:
            click.echo(f"coarsen: {exc}", err=True)
            sys.exit(exc.exit_status)  # _Group.main leaves at once: a grace period is short
        except CoarsenError as exc:
            click.echo(f"coarsen: failed: {exc}", err=True)
            sys.exit(EXIT_FAILED)
        except KeyboardInterrupt:
            click.echo("coarsen: interrupted (a run file keeps its last checkpoint: "
                       "coarsen resume FILE continues it)", err=True)
            sys.exit(EXIT_INTERRUPTED)


@click.group(cls=_Group)
@click.version_option(package_name="coarsen")
def main():
    """Wrinkle coarsening in a floating elastic sheet after impact.

    The model (equations, similarity problem, scales) is described in docs/model.md of the
    repository; the documentation site (docs/, built by docs/build.sh) has the user guide, every
    config key and the run-file layout.
    """


class _stoppable:
    """SIGTERM, SIGINT and SIGHUP stop the runs of this command at a kernel-call boundary,
    checkpointed (``coarsen.engine.stop``); ``max_wall`` seconds from the command's start likewise."""

    def __init__(self, max_wall, share=None):
        from coarsen.workflow.job import check_max_wall

        self.max_wall = check_max_wall(max_wall)
        self.share = share
        self.deadline = None if self.max_wall is None else STARTED + self.max_wall

    @staticmethod
    def reason():
        """Why this command's runs were stopped (None: no signal and no limit reached)."""
        from coarsen.engine import stop

        return stop.requested()

    def __enter__(self):
        from coarsen.engine import stop
        from coarsen.workflow.job import wall_limit

        self._handling = stop.handling(self.share)
        self._handling.__enter__()
        self._limit = wall_limit(self.max_wall, since=STARTED)
        self._limit.__enter__()
        return self

    def __exit__(self, *exc):
        self._limit.__exit__(*exc)
        return self._handling.__exit__(*exc)


@main.command()
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="HDF5 run file to write.")
@click.option("--t-end", type=float, default=None, help="Override time.t_end.")
@click.option("--no-remesh", is_flag=True,
              help="Keep the initial grid for the whole run (brute-force reference); the "
                   "config's [remesh] table is stored as disabled.")
@click.option("--overwrite", is_flag=True, help="Replace an existing output file.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar (default: on when stderr is a terminal).")
@click.option("--checkpoint-every", type=float, default=60.0, show_default=True,
              help="Wall-clock seconds between checkpoints.")
@click.option("--max-wall", type=float, default=None, help=MAX_WALL_HELP)
@click.option("--error-estimate", is_flag=True,
              help="Also run the refinements that dominate the run's error (a fixed grid: dk/2 "
                   "and h/2; a band: step/2, spacing/2 and remeshing twice as often; 5-6x the "
                   "run's mode-steps) to run files in the folder <stem>.refined beside --out, and store "
                   "the error series (kstar_error, P_mean_error, ...) in --out.")
def run(config, out, t_end, no_remesh, overwrite, progress, checkpoint_every, max_wall,
        error_estimate):
    """Integrate CONFIG (TOML) and write series, spectra and checkpoints to --out.

    The equations and the set-ups are in docs/model.md part A.
    """
    from coarsen.config import check_t_end, load_config
    from coarsen.workflow.job import run_to_file

    if t_end is not None and not (math.isfinite(t_end) and t_end > 0):
        raise ConfigError(f"--t-end = {t_end!r} must be a finite positive time")
    cfg = check_t_end(load_config(config), t_end)
    with _stoppable(max_wall):
        state = run_to_file(cfg, out, overwrite=overwrite, progress=progress,
                            checkpoint_every=checkpoint_every, remesh=not no_remesh,
                            error_estimate=error_estimate)
    click.echo(f"wrote {out}: t = {state.t:.6g}, {state.step} steps, {state.grid.size} modes")


@main.command()
@click.argument("runfile", type=click.Path(dir_okay=False))
@click.option("--config", "config", type=click.Path(dir_okay=False), default=None,
              help="Check that the run was made with this config (refuse if it differs).")
@click.option("--progress/--no-progress", default=None)
@click.option("--checkpoint-every", type=float, default=60.0, show_default=True)
@click.option("--max-wall", type=float, default=None, help=MAX_WALL_HELP)
@click.option("--error-estimate", is_flag=True,
              help="Add an error estimate (as 'coarsen run --error-estimate') to a run that "
                   "was made without one; one that asks for it continues it in any case.")
def resume(runfile, config, progress, checkpoint_every, max_wall, error_estimate):
    """Continue RUNFILE from its last good checkpoint (bit for bit as if never stopped)."""
    from coarsen.config import load_config
    from coarsen.workflow.job import resume_file

    cfg = load_config(config) if config else None
    with _stoppable(max_wall):
        state = resume_file(runfile, cfg, progress=progress, checkpoint_every=checkpoint_every,
                            warn=lambda msg: click.echo(msg, err=True),
                            error_estimate=error_estimate)
    if state is None:
        click.echo(f"{runfile}: already finished, nothing to do")
    else:
        click.echo(f"wrote {runfile}: t = {state.t:.6g}, {state.grid.size} modes")


@main.command()
@click.argument("sweepfile", type=click.Path(dir_okay=False))
@click.option("--scheduler", default=None, help="Address of a dask.distributed scheduler.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local processes (default: from the sweep file, else the CPU count).")
@click.option("--dry-run", is_flag=True, help="List the runs and their files, do nothing.")
@click.option("--checkpoint-every", type=float, default=None,
              help="Wall-clock seconds between each run's checkpoints (default: from the sweep "
                   "file, else 60).")
@click.option("--max-wall", type=float, default=None,
              help="Stop every run, checkpointed, before this many seconds of wall time (from "
                   "the command's start; default: the sweep file's max_wall); exit status 75, "
                   "and the same command continues.")
def sweep(sweepfile, scheduler, workers, dry_run, checkpoint_every, max_wall):
    """Run every run of SWEEPFILE (skip finished, resume unfinished)."""
    import dataclasses
    import json
    import math

    from coarsen.config import parse_stored
    from coarsen.workflow.job import file_warnings, schedule_warnings
    from coarsen.workflow.sweep import SWEEP_DONE, SweepRun, load_sweep, run_sweep

    every = checkpoint_every
    if every is not None and not (every > 0 and math.isfinite(every)):
        raise ConfigError(f"--checkpoint-every = {every!r} must be a positive number of seconds")
    runs, file_workers = load_sweep(sweepfile)
    if checkpoint_every is not None:
        runs = [dataclasses.replace(r, checkpoint_every=checkpoint_every)
                if isinstance(r, SweepRun) else r for r in runs]
    if dry_run:
        for r in runs:
            click.echo(f"{r.name:30s} {r.out}")
        return
    for r in runs:
        if isinstance(r, SweepRun):
            for w in schedule_warnings(parse_stored(json.loads(r.config_json))):
                click.echo(f"coarsen: warning: run {r.name}: {w}", err=True)
    limits = [x for x in [max_wall] + [getattr(r, "max_wall", None) for r in runs[:1]]
              if x is not None]
    failed = warned = 0
    with _stoppable(min(limits) if limits else None) as stoppable:
        done = run_sweep(runs, workers=workers or file_workers, scheduler=scheduler,
                         deadline=stoppable.deadline)
        reason = stoppable.reason()
    for run_, what in done:
        click.echo(f"{run_.name:30s} {what}")
        failed += what.startswith(("failed", "refused", "locked"))
        if isinstance(run_, SweepRun) and what in SWEEP_DONE:
            said = file_warnings(run_.out)
            warned += bool(said)
            for w in said:
                click.echo(f"{'':30s} warning: {w}")
    if warned:
        click.echo(f"coarsen: warning: {warned} of {len(runs)} runs carry a warning about their "
                   "accuracy (under their lines above)", err=True)
    if failed:
        raise CoarsenError(f"{failed} of {len(runs)} runs did not finish")
    _stopped_sweep(done, reason, f"coarsen sweep {sweepfile}")


def _stopped_sweep(done, reason, again: str) -> None:
    """A sweep some of whose runs were stopped: one line, and the stop's exit status."""
    from coarsen.engine import stop
    from coarsen.workflow.sweep import NOT_STARTED, STOPPED

    stopped = sum(what.startswith(STOPPED) for _, what in done)
    left = sum(what == NOT_STARTED for _, what in done)
    if not (stopped or left):
        return
    if reason is None:
        reason = stop.Reason("wall", 0, "stopped by the wall-time limit")
    raise RunStopped(reason, text=f"{reason.text or 'stopped'}: {stopped} runs checkpointed, "
                                  f"{left} not started; '{again}' continues them")


@main.command()
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--seeds", required=True,
              help="Seeds: A:B (inclusive), a,b,c, or a mix (1:8,20); at least 2.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local processes (default: the CPU count).")
@click.option("--scheduler", default=None, help="Address of a dask.distributed scheduler.")
@click.option("--out-dir", type=click.Path(file_okay=False), default=None,
              help="Run files and summary.h5 (default: CONFIG's folder / <stem>_ensemble).")
@click.option("--plot", "plot_png", type=click.Path(dir_okay=False), default=None,
              help="Write a PNG of the three compensated series with their bands.")
@click.option("--max-wall", type=float, default=None,
              help="Stop every seed's run, checkpointed, before this many seconds of wall time "
                   "(from the command's start); exit status 75, and the same command continues.")
@click.option("--error-estimate", is_flag=True,
              help="Every seed with its error estimate (as 'coarsen run --error-estimate'); "
                   "the summary then holds each seed's numerical error beside the seed spread.")
def ensemble(config, seeds, workers, scheduler, out_dir, plot_png, max_wall, error_estimate):
    """Run a random-phase CONFIG for many seeds (skip finished, resume unfinished), then write
    summary.h5: mean, std and 95% bootstrap CI of k* t^(2/5), the robust k* t^(2/5) and
    P_mean t^(4/5) at every output time."""
    from pathlib import Path

    from coarsen.config import load_config
    from coarsen.workflow.ensemble import (Ensemble, check_config, outband_warning, parse_seeds,
                                  plot_summary, run_ensemble)

    seed_list = parse_seeds(seeds)
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers and --scheduler exclude each other (the scheduler's cluster "
                          "decides the workers)")
    cfg = load_config(config)
    check_config(cfg)
    out = Path(out_dir) if out_dir else Path(config).with_name(Path(config).stem + "_ensemble")
    ens = Ensemble(cfg, tuple(seed_list), out, error_estimate=error_estimate)
    with _stoppable(max_wall) as stoppable:
        done, summary = run_ensemble(ens, workers=workers, scheduler=scheduler,
                                     deadline=stoppable.deadline)
    counts = {}
    for _, what in done:
        counts[what] = counts.get(what, 0) + 1
    click.echo(f"{len(done)} seeds: " + ", ".join(f"{n} {w}" for w, n in counts.items())
               + f"; {ens.summary_path}: {summary}")
    if error_estimate:
        from coarsen.workflow.ensemble import error_line

        line = error_line(ens.summary_path)
        if line:
            click.echo(line)
    message = outband_warning(ens.summary_path)
    if message is not None:
        click.echo(f"coarsen: warning: {message}", err=True)
    if plot_png:
        plot_summary(ens.summary_path, plot_png)
        click.echo(f"wrote {plot_png}")


@main.command()
@click.option("--Rf", "R_f", type=float, default=13.30e-3, show_default=True, help="sheet radius [m]")
@click.option("--h", "h", type=float, default=450e-9, show_default=True, help="sheet thickness [m]")
@click.option("--Rs", "R_s", type=float, default=1.25e-3, show_default=True, help="sphere radius [m]")
@click.option("--V", "V", type=float, default=1.11, show_default=True, help="impact speed [m/s]")
@click.option("--rho-s", "rho_s", type=float, default=7720.0, show_default=True, help="sphere density [kg/m^3]")
@click.option("--E", "E", type=float, default=3.46e9, show_default=True, help="sheet modulus [Pa]")
@click.option("--gamma", "gamma", type=float, default=0.073, show_default=True, help="surface tension [N/m]")
@click.option("--times-ms", type=str, default="0.25,0.5,1,1.5,2,2.5,3", show_default=True,
              help="comma-separated times after impact [ms]")
@click.option("--radius", "r_frac", type=float, default=0.8, show_default=True,
              help="radius where wrinkles are counted, as a fraction of R_f")
@click.option("--t0", type=float, default=0.1, show_default=True, help="wrinkle start time t~0")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False), default=None,
              help="write PNGs of r_m(t) and lambda(t) here")
@click.option("--ensemble", "ensemble", default=None,
              help="N >= 2: also the wavelength and count over N random initial phases (mean, "
                   "95% CI of the mean, 95% range), beside the uniform start")
@click.option("--correlation", type=float, default=1.0, show_default=True,
              help="phase correlation length (in k) of the random starts of --ensemble")
@click.option("--law", "law", is_flag=True,
              help="also the late-time drift law's k*, wavelength and wrinkle count beside the model's")
def predict(R_f, h, R_s, V, rho_s, E, gamma, times_ms, r_frac, t0, as_json, plot_dir, ensemble,
            correlation, law):
    """Predictions in mm and ms for one impact experiment (SI inputs; the scales of
    docs/model.md part C)."""
    import json

    from coarsen.api import predict as run_predict
    from coarsen.experiment.physical import ParameterError
    from coarsen.experiment.prediction import check_ensemble_size

    if ensemble is not None:
        try:
            ensemble = check_ensemble_size(ensemble)
        except ParameterError as exc:
            raise ConfigError(str(exc)) from None

    try:
        times = [float(x) for x in times_ms.split(",") if x.strip()]
    except ValueError:
        raise ConfigError(f"--times-ms = {times_ms!r}: not a comma-separated list of numbers") from None
    from coarsen.similarity.blas import one_blas_thread

    with one_blas_thread():  # the similarity solver's many small dense solves
        p = run_predict(R_f, h, R_s, V, times_ms=times, r_frac=r_frac, t0=t0, rho_s=rho_s, E=E,
                        gamma=gamma, ensemble=ensemble, correlation=correlation, law=law)
    if plot_dir:
        p.plot(plot_dir)
    click.echo(json.dumps(p.as_dict()) if as_json else str(p))


@main.command()
@click.argument("runfile", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the PNG files (default: RUNFILE without .h5, plus _plots).")
def plot(runfile, out_dir):
    """Draw RUNFILE: kstar.png (k* t^(2/5) over the late decades and its residual against the
    late-time law), multiplier.png (-P_mean t^(4/5) likewise, P_mean at the interval
    midpoints), exponents.png (the local exponents of k* and P_mean) and spectra.png (a_k / a_k*
    against k / k*); each figure's caption says what it shows (coarsen.plots). The exponents
    are the naive similarity ones, the same for every n (docs/model.md part A)."""
    from pathlib import Path

    from coarsen.io.plain import open_for_plot
    from coarsen.plots import FIGURES, write_pngs

    run_ = open_for_plot(runfile)  # numpy only: no xarray to import
    out = Path(out_dir) if out_dir else Path(runfile).with_name(Path(runfile).stem + "_plots")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")

    write_pngs(run_, out)
    for w in run_.warnings:
        click.echo(f"coarsen: warning: {w}", err=True)
    click.echo(f"wrote {', '.join(str(out / f'{name}.png') for name in FIGURES)}"
               f" ({run_.status}, t = {run_.t:.6g})")


@main.command()
@click.argument("runfile", type=click.Path(dir_okay=False))
def inspect(runfile):
    """One screen on a run file: config, progress, last values, checkpoints, status."""
    from coarsen.workflow.inspection import describe

    click.echo(describe(runfile))


if __name__ == "__main__":  # pragma: no cover
    main()
