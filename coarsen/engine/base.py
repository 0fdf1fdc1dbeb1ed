"""The run loop's seams, one small contract each (``coarsen.engine.loop`` relies on nothing else).

* ``Stepper``: advances a state on one grid by a whole number of steps.
* ``GridPolicy``: what the grid a run is on offers the loop: its energy and k* estimators (at
  every output), whether energy is to be checked, when it next moves to a new grid and the
  move, and the stepper for each grid. ``coarsen.engine.fixed.FixedGrid`` implements it
  trivially (never moves; the engine's RATTLE step); ``coarsen.remesh.Remesher`` is the
  remeshing band and ``coarsen.remesh.SourceProcedure`` the source's shrink-and-refine grids.
  The loop calls the same methods on any of them, in the same order, and never asks what a
  policy has. The policy owns its times: the loop steps to the remesh time it names, wherever
  the outputs are, so a run's trajectory does not depend on its output schedule (only the rows
  do).
* ``Handler``: where the rows go (``coarsen.io.recorder.RunRecorder`` writes the run file,
  ``coarsen.engine.handlers.MemoryHandler`` keeps them in memory).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.state import ModeState


class Handler(Protocol):
    """Output handler: gets each row, then a chance to checkpoint, with the info of every
    remesh since the previous output (``remeshes``: a list, oldest first, often empty)."""

    def on_output(self, state: ModeState, row: dict, spectrum: bool) -> None: ...
    def after_output(self, state: ModeState, index: int, remeshes: list[dict]) -> None: ...
    def on_failure(self, state: ModeState, message: str) -> None: ...
    def on_finish(self, state: ModeState) -> None: ...
    # optional: on_stop(state, next_output, remeshes, reason): a stop was requested; the state
    # (between outputs: with the stepper's hand-over in extra) resumes with start = next_output


class Stepper(Protocol):
    """Advances a state on one grid (``coarsen.engine.fixed.RattleStepper`` is the model)."""

    def advance(self, state: ModeState, nsteps: int) -> None:
        """Exactly ``nsteps`` steps, or ``NumericalFailure`` with the state at the last good step."""
        ...


@runtime_checkable
class GridPolicy(Protocol):
    """What the grid of a run gives the run loop (a fixed grid or a remeshing band).

    Before each stretch of steps the loop calls ``next_remesh``; if that time comes before the
    next output (and before the last), it steps there, calls ``remesh`` and then
    ``stepper_factory`` for the new grid, and asks again. At each output it calls, in this
    order: ``energy`` and ``kstar`` (for the row), ``conserves_energy`` (whether the energy
    balance is checked), then, if the remesh time falls on this output's step and it is not the
    last output, ``remesh`` and ``stepper_factory``. ``stepper_factory`` is also called once at
    the start.
    """

    conserves_energy: bool
    """Whether the loop stops the run when the energy balance fails (``coarsen.engine.loop.ENERGY_TOLERANCE``);
    False for a procedure that drops energy by design."""

    def next_remesh(self, state: ModeState) -> float:
        """The time of the next move to a new grid, after ``state.t`` (math.inf: none). The
        loop rounds it to the step grid like an output time; it must depend on the state only
        (not on the outputs), so that a run resumed from a checkpoint remeshes where the
        uninterrupted run did."""
        ...

    def remesh(self, state: ModeState, constraint: Constraint) -> tuple[ModeState, dict]:
        """A new state on a new grid at the same t (t_start = t, step = 0, its own h) and a dict
        of numbers describing the move (one row of the run file's /remesh)."""
        ...

    def energy(self, state: ModeState) -> tuple[float, float]:
        """(E now, E at the start) for the energy balance (a row's ``energy_balance`` and
        ``energy_balance_residual``)."""
        ...

    def kstar(self, state: ModeState) -> float:
        """The dominant wavenumber of the state."""
        ...

    def stepper_factory(self, grid: ModeGrid, constraint: Constraint) -> Stepper:
        """The stepper for a grid (called at the start and after every remesh)."""
        ...
