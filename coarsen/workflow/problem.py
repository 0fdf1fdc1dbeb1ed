"""From a validated config to the objects the engine integrates: grid, constraint, initial
state, and for a remeshed config its grid policy (``build_remesher``)."""

from __future__ import annotations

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
                  its velocities); a remeshed one keeps its band and out-band

    random_phase without ``correlation`` is refused: node-by-node phases are not a function of k,
    so no interpolation can carry them to a new band. Use with the runner::

        rem = problem.build_remesher(cfg, table)
        state = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
        coarsen.engine.loop.run(state, rem.constraint, times, spectra, handlers, remesher=rem)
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
            rem.start = ("grid", (old.grid, old.a, old.v))
    return rem
