"""The fixed grid: the RATTLE stepper on one grid and the grid policy that never remeshes.

``RattleStepper`` is the contract the run loop relies on (``coarsen.engine.base.Stepper``):
``advance(state, nsteps)`` either takes exactly nsteps steps or raises ``NumericalFailure``
leaving ``state`` at the last good step, or ``RunStopped`` between two kernel calls
(``coarsen.engine.stretch``). ``FixedGrid`` is the fixed grid's side of the loop
(``coarsen.engine.base.GridPolicy``): never remeshed, the energy and k* of
``coarsen.engine.diagnostics`` on the grid, and this stepper.
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine import diagnostics
from coarsen.engine.state import ModeState
from coarsen.engine.stretch import CallClock, Stretch
from coarsen.errors import NumericalFailure
from coarsen.engine.kernels import compiled, rattle
from coarsen.engine.kernels.slots import FixedOut as S
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeArrays, ModeGrid


def step_size(grid: ModeGrid, h_omega: float) -> float:
    """h = h_omega / omega_max with omega_max = k_max^(5/2) (the P = 0 frequency of the stiffest
    mode; |P| << k_max^2 in every run of interest, and a P-independent h keeps the step schedule
    a function of the config alone)."""
    return h_omega / grid.k_max ** 2.5


class RattleStepper:
    """Fixed-step RATTLE on one grid; ``kernel`` may be ``rattle.advance`` or ``advance_plain``
    (only ``rattle.advance`` is cut into calls; another kernel takes a stretch in one)."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel=rattle.advance):
        self.grid = grid
        self.constraint = constraint
        self.coef = ModeArrays.of(grid)
        compiled.ready(kernel)
        self.kernel = kernel
        self._out = np.zeros(S.SIZE)
        self.clock = CallClock(grid.size)

    def advance(self, state: ModeState, nsteps: int) -> None:
        if nsteps <= 0:
            return
        if self.kernel is not rattle.advance:
            return self._advance_once(state, nsteps)
        c = self.coef
        out = self._out
        run = Stretch(state, nsteps, (state.work, state.P_integral), rattle.CARRY)
        while True:
            done = run.call(state, self.clock, out, lambda m: self.kernel(
                state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t, m,
                self.constraint.c0, self.constraint.n, state.P, out, run.carry))
            if done > 0:
                state.P = float(out[S.P])
            state.work = run.base[0] + float(out[S.WORK])
            state.P_integral = run.base[1] + float(out[S.P_INTEGRAL])
            self._check(out, state.h)
            if run.left <= 0:
                return
            run.boundary(state)

    def _advance_once(self, state: ModeState, nsteps: int) -> None:
        c = self.coef
        out = self._out
        out[:] = 0.0
        self.kernel(state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t,
                    int(nsteps), self.constraint.c0, self.constraint.n, state.P, out)
        done = int(out[S.DONE])
        state.step += done
        if done > 0:
            state.P = float(out[S.P])
            state.work += float(out[S.WORK])
            state.P_integral += float(out[S.P_INTEGRAL])
        self._check(out, state.h)

    @staticmethod
    def _check(out, h: float) -> None:
        status = int(out[S.STATUS])
        if status == rattle.NO_REAL_ROOT:
            raise NumericalFailure(
                f"no real position multiplier at t = {out[S.T_FAIL]:.10g}: discriminant B^2 - A D = "
                f"{out[S.DISCRIMINANT]:.3e} < 0 (step h = {h:.3e} too large for this state?)")
        if status == rattle.NOT_FINITE:
            raise NumericalFailure(f"non-finite multiplier or amplitudes at t = {out[S.T_FAIL]:.10g}")


class FixedGrid:
    """The grid a run starts on, kept for the whole run: never remeshed, the energy and k* of
    ``coarsen.engine.diagnostics`` (energy against ``state.energy0``, k* by the three-point parabola)
    and ``stepper`` (the engine's RATTLE step) on it.

    Parameters
    ----------
    stepper
        ``stepper(grid, constraint) -> Stepper``; default ``RattleStepper``.
    """

    conserves_energy = True

    def __init__(self, stepper=None):
        self.stepper = RattleStepper if stepper is None else stepper

    def next_remesh(self, state: ModeState) -> float:
        return math.inf

    def remesh(self, state: ModeState, constraint: Constraint) -> tuple[ModeState, dict]:
        raise RuntimeError("a fixed grid is never remeshed (FixedGrid.next_remesh is inf)")

    @staticmethod
    def energy(state: ModeState) -> tuple[float, float]:
        return diagnostics.energy(state.grid, state.a, state.v), state.energy0

    @staticmethod
    def kstar(state: ModeState) -> float:
        """k* by the parabola through the three nodes around argmax |a_k|; once the run has
        taken a step, a maximum within ``diagnostics.EDGE_NODES`` of either end of the grid is
        a numerical failure (k* has left the grid: a brute-force run taken too far)."""
        if state.step > 0:
            diagnostics.peak_inside(state.grid.k, state.a, state.t, "grid")
        return diagnostics.dominant_wavenumber(state.grid.k, state.a)

    def stepper_factory(self, grid: ModeGrid, constraint: Constraint) -> RattleStepper:
        return self.stepper(grid, constraint)
