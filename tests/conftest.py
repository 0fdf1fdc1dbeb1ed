"""Shared small problems for the engine tests."""

import numpy as np
import pytest

from coarsen.modes import initial
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.stepper import RattleStepper, initial_state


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
