"""A Remesher for a run config: its parameters from the [remesh] table and the numbers it
shares with a fixed grid (``RemeshParams.from_config``: the step [time] h_omega, the largest
spacing [grid] dk, the first band's top [grid] k_max), its start from [initial].
"""

from __future__ import annotations

import numpy as np

from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.remesh.params import RemeshParams, params_from_config, shared_from_config
from coarsen.remesh.remesher import Remesher
from coarsen.remesh.state import BandState


def from_config(cfg, table: dict | None = None) -> Remesher:
    """A Remesher for a run config (``RemeshParams.from_config``; ``table``, if given, replaces
    the [remesh] keys: RemeshParams fields, the shared ones, unless given, from [time], [grid]
    and [initial]). The start, from [initial]:

    uniform, random_phase with ``correlation``  sampled on the first band grid (k_cut from [initial])
    file          the file's spectrum on its own nodes, put on a band by a remesh at t0
    continue      the final state of a run file (``problem.final_state``, from rest or with
                  its velocities); a remeshed one keeps its band and out-band; a fixed-grid
                  one with its velocities, started from a function of k under the same law,
                  gets the frozen modes below its grid from that start (``remesh.handover``)

    random_phase without ``correlation`` is refused: node-by-node phases are not a function of k,
    so no interpolation can carry them to a new band. Use with the runner::

        rem = remesh.from_config(cfg, table)
        state = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
        runner.run(state, rem.constraint, times, spectra, handlers, remesher=rem)
    """
    from coarsen import problem
    from coarsen.modes import initial

    ini = cfg.initial
    if ini.kind == "random_phase" and ini.correlation is None:
        raise ValueError("initial.correlation is required to remesh a random_phase start: phases "
                         "drawn node by node are not a function of k and cannot be moved to a new band")
    if table is None:
        p = RemeshParams.from_config(cfg)
    else:
        p = params_from_config({**shared_from_config(cfg), **table})
    constraint = Constraint(n=cfg.constraint.n, c0=cfg.constraint.c0)
    rem = Remesher(p, constraint)
    if ini.kind in ("uniform", "random_phase"):
        rem.start = ("spectrum", lambda grid: problem.initial_spectrum(cfg, grid, constraint))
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
        old = problem.final_state(cfg)
        if isinstance(old, BandState):
            rem.start = ("continue", old)
        else:
            from coarsen.remesh.handover import start_model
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
