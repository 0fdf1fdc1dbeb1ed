"""From a validated config to the objects the engine integrates: grid, constraint, initial
state, and for a remeshed config its grid policy (``build_remesher``)."""

from __future__ import annotations

import json

import numpy as np

from coarsen.config import RunConfig
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.state import ModeState, initial_state
from coarsen.engine.fixed import step_size
def build_grid(cfg: RunConfig) -> ModeGrid:
    """The fixed grid of [grid] (``GridConfig.build``)."""
    return cfg.grid.build()


def build_constraint(cfg: RunConfig) -> Constraint:
    return Constraint(n=cfg.constraint.n, c0=cfg.constraint.c0)


def initial_spectrum(cfg: RunConfig, grid: ModeGrid, constraint: Constraint):
    """(a, a') at t0 before projection, as the [initial] table asks."""
    ini = cfg.initial
    t0 = cfg.time.t0
    if ini.kind == "uniform":
        a = initial.uniform(grid, ini.k_cut, ini.amplitude)
        v = np.zeros_like(a)
    elif ini.kind == "random_phase":
        a, phi = initial.random_phase(grid, ini.k_cut, ini.seed, ini.amplitude, ini.correlation)
        v = (-ini.amplitude * grid.k ** 2.5 * np.sin(phi) * (a != 0)
             if ini.velocity == "oscillator" else np.zeros_like(a))
    elif ini.kind == "file":
        k, a_file, v_file = initial.read_spectrum(ini.file, ini.snapshot)
        a = initial.interpolate(grid, k, a_file)
        v = initial.interpolate(grid, k, v_file) if v_file is not None else np.zeros_like(a)
    else:
        raise ValueError(f"initial.kind = {ini.kind!r} has no spectrum on a given grid")
    if ini.velocity == "consistent":
        # a' = a C'/(2C): uniform amplitude gives uniform velocity, exactly on the constraint rate
        v = a * constraint.rate(t0) / (2.0 * constraint.value(t0))
    return a, v


def final_state(cfg: RunConfig):
    """initial.kind = "continue": the last checkpointed state of the run file initial.file,
    which must have stopped at t0 to within its step (the constraint law changes there, the
    state does not; the continued run starts at the state's own time). With initial.velocity
    = "rest" its velocities are set to zero."""
    from coarsen.io.runfile import checkpoint_time, read_record, restore_state

    rec = read_record(cfg.initial.file)
    if rec.checkpoint is None:
        raise ValueError(f"initial.file = {cfg.initial.file!r}: the run file has no checkpoint")
    t_file = checkpoint_time(rec.checkpoint)
    t0 = cfg.time.t0
    if abs(t_file - t0) > max(1e-9 * abs(t0), rec.checkpoint["fields"]["h"]):
        raise ValueError(f"time.t0 = {t0!r}: a continued run starts where {cfg.initial.file} "
                         f"stopped, t = {t_file!r} (to within its step)")
    state = restore_state(rec.checkpoint)
    if cfg.initial.velocity == "rest":
        state.v[:] = 0.0
    return state


def build_state(cfg: RunConfig) -> ModeState:
    """The projected initial state of a run, with the step fixed by time.h_omega."""
    constraint = build_constraint(cfg)
    if cfg.initial.kind == "continue":
        old = final_state(cfg)
        if type(old) is not ModeState:
            raise ValueError(f"initial.file = {cfg.initial.file!r} is a remeshed run: "
                             "continue it with a [remesh] table")
        grid, a, v, t0 = old.grid, old.a, old.v, old.t
    else:
        grid, t0 = build_grid(cfg), cfg.time.t0
        a, v = initial_spectrum(cfg, grid, constraint)
    a, v = initial.project(grid, a, v, constraint, t0)
    return initial_state(grid, a, v, constraint, t0, step_size(grid, cfg.time.h_omega))


def build_remesher(cfg: RunConfig, table: dict | None = None):
    """The grid policy of a remeshed run config: a ``coarsen.remesh.Remesher`` (a band that
    follows k*), or for ``treatment = "schedule"`` a ``coarsen.remesh.SourceProcedure`` (the
    source's grids). Its parameters are ``coarsen.remesh.RemeshParams.from_config(cfg)``;
    ``table``, if given, replaces the [remesh] keys (RemeshParams fields; the shared ones, unless
    given, from [time], [grid] and [initial]). The start, from [initial]:

    uniform, random_phase with ``correlation``  sampled on the first band grid (k_cut from [initial])
    file          the file's spectrum on its own nodes, put on a band by a remesh at t0
    continue      the final state of a run file (``final_state``, from rest or with
                  its velocities); a remeshed one keeps its band and out-band; a fixed-grid
                  one with its velocities, started from a function of k under the same law,
                  gets the frozen modes below its grid from that start (``start_model``)

    random_phase without ``correlation`` is refused: node-by-node phases are not a function of k,
    so no interpolation can carry them to a new band. Use with the runner::

        rem = problem.build_remesher(cfg, table)
        state = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
        coarsen.engine.loop.integrate(state, rem.constraint, times, spectra, handlers, remesher=rem)
    """
    from coarsen import remesh

    ini = cfg.initial
    if ini.kind == "random_phase" and ini.correlation is None:
        raise ValueError("initial.correlation is required to remesh a random_phase start: phases "
                         "drawn node by node are not a function of k and cannot be moved to a new band")
    if table is None:
        p = remesh.RemeshParams.from_config(cfg)
    else:
        p = remesh.params_from_config({**remesh.params.shared_from_config(cfg), **table})
    constraint = Constraint(n=cfg.constraint.n, c0=cfg.constraint.c0)
    policy = remesh.SourceProcedure if p.treatment == "schedule" else remesh.Remesher
    rem = policy(p, constraint)
    if ini.kind in ("uniform", "random_phase"):
        rem.start = ("spectrum", lambda grid: initial_spectrum(cfg, grid, constraint))
    elif ini.kind == "file":
        k, a, v = initial.read_spectrum(ini.file, ini.snapshot)
        if not k[0] > 0:
            raise ValueError(f"initial.file = {ini.file!r}: remeshing needs k > 0 (first k = {k[0]!r})")
        grid = ModeGrid.from_nodes(k)
        v = np.zeros_like(a) if v is None else v
        if ini.velocity == "consistent":
            v = a * constraint.rate(cfg.time.t0) / (2.0 * constraint.value(cfg.time.t0))
        rem.start = ("grid", (grid, a, v))
    else:
        old = final_state(cfg)
        if isinstance(old, remesh.BandState):
            rem.start = ("continue", old)
        else:
            handed = start_model(ini.file, constraint) if ini.velocity == "keep" else None
            if handed is not None:  # the frozen modes from the fixed-grid run's own start
                rem.start = ("handover", (old.grid, old.a, old.v, *handed))
            else:
                rem.start = ("grid", (old.grid, old.a, old.v))
                rem.start_at_rest = started_at_rest(ini.file) or ini.velocity == "rest"
    return rem


def started_at_rest(path) -> bool:
    """Whether the run in the run file ``path`` started at rest (initial.velocity = "rest" of a
    uniform or random-phase start, or of a continued one): then every a' it reaches vanishes
    like k^3 as k -> 0 (a frozen mode's a' = a_0' - k^3 a_0 int P, and a_0' = -beta k^3 a_0 from
    the projection), so a band continuing its state takes the frozen modes' k -> 0 velocity as
    exactly zero (``reservoir.flat`` with ``at_rest``) instead of fitting one, which over a long
    run would act as a spurious drift."""
    import json

    from coarsen.io.runfile import read_record

    ini = json.loads(read_record(path).config_json).get("initial", {})
    return ini.get("velocity") == "rest" and ini.get("kind") in ("uniform", "random_phase", "continue")


def start_model(path, constraint):
    """For the fixed-grid run file ``path`` continued under ``constraint``: ``(start, model)``,
    the start function f(grid) -> (a_raw, v_raw) of the run and the frozen-mode model (the
    ``reservoir`` fields, kind "start") at the run's end; or None when the run's start is not a
    function of k that can be evaluated below its grid (a file, a continued run, node-by-node
    random phases), or the constraint law differs from the run's (then the state is rescaled
    at t0 and the fitted model of ``reservoir.flat`` applies).

    Why: a band continuing a fixed-grid run needs the frozen modes below that grid's lowest node
    for the rest of the run (by t = 1e100 the band's bottom is far below any grid, and k* there
    is set by the start's amplitude as k -> 0). Fitted on the lowest nodes (``reservoir.flat``)
    that limit is only as good as the start is flat there; a random-phase start a_k = cos phi(k)
    is not. A run started from a function of k has its exact start for every k, so the frozen
    modes are the "start" model of ``reservoir``: a_0 = scale a_raw(k), a_0' = scale v_raw(k) -
    beta k^3 a_0 (the fixed grid's projection at t0), a(k, t) = a_0 + a_0' (t - t0) - k^3 a_0
    I2(t), a'(k, t) = a_0' - k^3 a_0 I1(t), with I1 = int P dt (the run's ``P_integral``) and
    I2 = int I1 dt (the trapezoid rule over its outputs; it enters only as k^3 a_0 I2, below the
    band's ``frozen_tol`` where the model is used).
    """
    from coarsen.config import parse_stored
    from coarsen.io.runfile import read_record
    from coarsen.remesh import reservoir

    rec = read_record(path)
    src = parse_stored(json.loads(rec.config_json))
    ini = src.initial
    if src.remeshing or ini.kind not in ("uniform", "random_phase"):
        return None
    if ini.kind == "random_phase" and ini.correlation is None:
        return None
    if (src.constraint.n, src.constraint.c0) != (constraint.n, constraint.c0):
        return None
    t = np.asarray(rec.series["t"], float)
    I1 = np.asarray(rec.series["P_integral"], float)
    t0 = src.time.t0
    if t.size < 2 or abs(t[0] - t0) > 1e-12 * max(1.0, abs(t0)) or I1[0] != 0.0:
        return None  # the series must start at t0 for the integrals from t0
    src_constraint = build_constraint(src)

    def start(grid):
        return initial_spectrum(src, grid, src_constraint)

    grid = build_grid(src)
    a_raw, v_raw = start(grid)
    scale, beta = reservoir.projection(grid, a_raw, v_raw, src_constraint, t0)
    model = reservoir.from_start(t0, scale, beta)
    model["res_I1"] = float(I1[-1])
    model["res_I2"] = float(np.sum(0.5 * (I1[1:] + I1[:-1]) * np.diff(t)))
    return start, model
