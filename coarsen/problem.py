"""From a validated config to the objects the engine integrates: grid, constraint, initial state."""

from __future__ import annotations

import numpy as np

from coarsen.config import RunConfig
from coarsen.modes import initial
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.stepper import ModeState, initial_state, step_size


def build_grid(cfg: RunConfig) -> ModeGrid:
    g = cfg.grid
    if g.kind == "uniform":
        return ModeGrid.uniform(g.dk, g.k_max)
    return ModeGrid.geometric(g.k_min, g.k_max, g.n_modes)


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
