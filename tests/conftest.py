"""Shared small problems for the engine tests."""

import os

# The similarity solvers do many small dense solves: on a 2-core machine a threaded BLAS only
# adds contention (measured ~30x slower under load). Must be set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from coarsen.engine.modes import initial  # noqa: E402
from coarsen.engine.modes.constraint import Constraint  # noqa: E402
from coarsen.engine.modes.grid import ModeGrid  # noqa: E402
from coarsen.engine.fixed import RattleStepper  # noqa: E402
from coarsen.engine.state import initial_state  # noqa: E402


def make_state(n=0.0, dk=0.05, k_max=6.0, t0=0.0, h=None, h_omega=0.2, velocity="rest"):
    """A uniform-spectrum problem on a small grid, projected onto the constraint."""
    grid = ModeGrid.uniform(dk, k_max)
    constraint = Constraint(n=n)
    a = initial.uniform(grid, k_max)
    if velocity == "consistent":
        v = a * constraint.rate(t0) / (2 * constraint.value(t0))
    else:
        v = np.zeros_like(a)
    a, v = initial.project(grid, a, v, constraint, t0)
    if h is None:
        h = h_omega / k_max ** 2.5
    return initial_state(grid, a, v, constraint, t0, h), constraint


def integrate(state, constraint, t_end):
    """Advance to the step nearest t_end and return the state."""
    n = int(round((t_end - state.t) / state.h))
    RattleStepper(state.grid, constraint).advance(state, n)
    return state


@pytest.fixture
def small_problem():
    return make_state


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """(config, run file) of the uninterrupted run that the kill/fault-then-resume tests of
    test_checkpoint.py and test_reliability.py compare with (made once per session)."""
    from test_checkpoint import make_reference

    return make_reference(tmp_path_factory)


def band_run(params, t_end, per_decade=200, extra_times=(), t_first_out=1e-2):
    """The paper set-up (n = 0, flat start at rest) on the band of ``params`` through the
    engine's run loop, in memory: the series as arrays (t, P, kstar, ...), ``remesh`` (the
    infos) and ``state`` (the final state)."""
    from coarsen import remesh
    from coarsen.engine import loop
    from coarsen.engine.handlers import MemoryHandler
    from coarsen.engine.outputs import log_times

    rem = remesh.Remesher(params, Constraint())
    times = log_times(t_first_out, t_end, per_decade)
    times = np.unique(np.concatenate((times, [t for t in extra_times if 0 < t <= t_end])))
    keep = MemoryHandler()
    loop.integrate(rem.initial_state(0.0), rem.constraint, times, [False] * times.size, [keep],
             remesher=rem)
    out = keep.series()
    out["remesh"], out["state"] = keep.remeshes, keep.final
    return out
