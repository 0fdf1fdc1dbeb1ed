"""The integrator's state and the RATTLE stepper that advances it.

``ModeState`` is everything needed to continue a run exactly: grid, (a, a'), time as start time
plus a whole number of steps of a fixed size, the current multiplier P, the accumulated work
int (P/2) C' dt of the energy balance, and any arrays a remesher keeps (``extra``). ``RattleStepper`` is the contract the runner relies on:
``advance(state, nsteps)`` either takes exactly nsteps steps or raises ``NumericalFailure``
leaving ``state`` at the last good step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coarsen import diagnostics
from coarsen.errors import NumericalFailure
from coarsen.kernels import compiled, rattle
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeArrays, ModeGrid


@dataclass
class ModeState:
    grid: ModeGrid
    a: np.ndarray
    v: np.ndarray
    t_start: float      # time of step 0 of the current grid segment
    h: float            # step size on this segment
    step: int           # steps taken since t_start
    P: float            # multiplier at time t
    work: float         # int_{t0}^{t} (P/2) C'(s) ds
    energy0: float      # E(t0), reference of the energy balance
    P_integral: float = 0.0  # int_{t0}^{t} P dt (its differences give the time-averaged P)
    extra: dict = field(default_factory=dict)  # arrays a remesher needs to continue exactly

    @property
    def t(self) -> float:
        return self.t_start + self.step * self.h


def step_size(grid: ModeGrid, h_omega: float) -> float:
    """h = h_omega / omega_max with omega_max = k_max^(5/2) (the P = 0 frequency of the stiffest
    mode; |P| << k_max^2 in every run of interest, and a P-independent h keeps the step schedule
    a function of the config alone)."""
    return h_omega / grid.k_max ** 2.5


class RattleStepper:
    """Fixed-step RATTLE on one grid; ``kernel`` may be ``rattle.advance`` or ``advance_plain``."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel=rattle.advance):
        self.grid = grid
        self.constraint = constraint
        self.coef = ModeArrays.of(grid)
        compiled.ready(kernel)
        self.kernel = kernel
        self._out = np.zeros(rattle.N_OUT)

    def advance(self, state: ModeState, nsteps: int) -> None:
        if nsteps <= 0:
            return
        c = self.coef
        out = self._out
        out[:] = 0.0
        self.kernel(state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t,
                    int(nsteps), self.constraint.c0, self.constraint.n, state.P, out)
        done = int(out[1])
        state.step += done
        if done > 0:
            state.P = float(out[2])
            state.work += float(out[4])
            state.P_integral += float(out[7])
        status = int(out[0])
        if status == rattle.NO_REAL_ROOT:
            raise NumericalFailure(
                f"no real position multiplier at t = {out[6]:.10g}: discriminant B^2 - A D = "
                f"{out[5]:.3e} < 0 (step h = {state.h:.3e} too large for this state?)")
        if status == rattle.NOT_FINITE:
            raise NumericalFailure(f"non-finite multiplier or amplitudes at t = {out[6]:.10g}")


def initial_state(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint,
                  t0: float, h: float) -> ModeState:
    """A state at t0 from amplitudes already projected onto the constraint."""
    P = diagnostics.multiplier_index_reduced(grid, a, v, constraint, t0)
    return ModeState(grid, np.array(a, dtype=np.float64), np.array(v, dtype=np.float64),
                     t_start=t0, h=h, step=0, P=P, work=0.0,
                     energy0=diagnostics.energy(grid, a, v))
