"""The run loop: step the kernel between output times, compute diagnostics, hand them to the
output handlers. The loop knows nothing of files; handlers (``coarsen.io``) do the writing.

A numerical failure stops the loop: handlers get ``on_failure`` with the message, so what was
written stays on disk, and the ``NumericalFailure`` propagates to the caller.
"""

from __future__ import annotations

from typing import Iterable, Protocol

from coarsen import diagnostics
from coarsen.errors import NumericalFailure
from coarsen.modes.constraint import Constraint
from coarsen.stepper import ModeState, RattleStepper

DRIFT_TOLERANCE = 1e-9
"""Relative constraint residual above which a run is stopped as drifting (RATTLE keeps it at
rounding level, ~1e-15; a larger value means the state is corrupt)."""


class Handler(Protocol):
    def on_output(self, state: ModeState, row: dict, spectrum: bool) -> None: ...
    def on_failure(self, state: ModeState, message: str) -> None: ...
    def on_finish(self, state: ModeState) -> None: ...


def diagnose(state: ModeState, constraint: Constraint) -> dict:
    """One row of the time series for the current state."""
    g, a, v, t = state.grid, state.a, state.v, state.t
    E = diagnostics.energy(g, a, v)
    C = constraint.value(t)
    rate = constraint.rate(t)
    return {
        "t": t,
        "P": state.P,
        "kstar": diagnostics.dominant_wavenumber(g.k, a),
        "energy": E,
        "energy_balance_residual": (E - state.energy0 + state.work) / abs(state.energy0),
        "constraint_residual": diagnostics.constraint_residual(g, a, C),
        "constraint_rate_residual": diagnostics.constraint_rate_residual(g, a, v, rate),
        "n_modes": g.size,
        "step": state.step,
    }


def run(state: ModeState, constraint: Constraint, steps: Iterable[int], spectra: Iterable[bool],
        handlers=(), progress=None, stepper: RattleStepper | None = None) -> ModeState:
    """Advance ``state`` through the output step counts ``steps`` (from ``state.t_start``)."""
    stepper = stepper or RattleStepper(state.grid, constraint)
    try:
        for target, spectrum in zip(steps, spectra):
            if target < state.step:
                continue
            before = state.step
            stepper.advance(state, target - state.step)
            row = diagnose(state, constraint)
            if not row["constraint_residual"] <= DRIFT_TOLERANCE:
                raise NumericalFailure(
                    f"constraint drifted at t = {state.t:.10g}: relative residual "
                    f"{row['constraint_residual']:.3e} > {DRIFT_TOLERANCE:g}")
            for hnd in handlers:
                hnd.on_output(state, row, spectrum)
            if progress is not None:
                progress(state, row, state.step - before)
    except NumericalFailure as exc:
        for hnd in handlers:
            hnd.on_failure(state, str(exc))
        raise
    for hnd in handlers:
        hnd.on_finish(state)
    return state
