"""The run loop: step the kernel between output times, compute diagnostics, hand them to the
output handlers. The loop knows nothing of files; handlers (``coarsen.io``) do the writing.

A numerical failure stops the loop: handlers get ``on_failure`` with the message, so what was
written stays on disk, and the ``NumericalFailure`` propagates to the caller.
"""

from __future__ import annotations

from typing import Protocol

from coarsen import diagnostics
from coarsen.errors import NumericalFailure
from coarsen.modes.constraint import Constraint
from coarsen.stepper import ModeState, RattleStepper

ENERGY_TOLERANCE = 0.1
"""Relative energy-balance residual above which a run is stopped: RATTLE keeps it at
O((h omega_max)^2) (2e-3 at the default step); a step beyond the stability region can give
garbage that still meets the constraint (measured on the n = 3/2 set-up at h omega_max = 2)."""

DRIFT_TOLERANCE = 1e-9
"""Relative constraint residual above which a run is stopped as drifting (RATTLE keeps it at
rounding level, ~1e-15; a larger value means the state is corrupt)."""


class Handler(Protocol):
    """Output handler: gets each row, then (after any remesh) a chance to checkpoint."""

    def on_output(self, state: ModeState, row: dict, spectrum: bool) -> None: ...
    def after_output(self, state: ModeState, index: int, remeshed: dict | None) -> None: ...
    def on_failure(self, state: ModeState, message: str) -> None: ...
    def on_finish(self, state: ModeState) -> None: ...


def diagnose(state: ModeState, constraint: Constraint, last=None, remesher=None) -> dict:
    """One row of the time series for the current state; ``last`` = (t, int P dt) at the
    previous output gives P_mean, the time average of P since then. A remesher may supply
    its own energy (band plus out-band) and k* estimator."""
    g, a, v, t = state.grid, state.a, state.v, state.t
    if remesher is not None and hasattr(remesher, "energy"):
        E, E0 = remesher.energy(state)
    else:
        E, E0 = diagnostics.energy(g, a, v), state.energy0
    if remesher is not None and hasattr(remesher, "kstar"):
        kstar = remesher.kstar(state)
    else:
        kstar = diagnostics.dominant_wavenumber(g.k, a)
    C = constraint.value(t)
    rate = constraint.rate(t)
    if last is not None and t > last[0]:
        P_mean = (state.P_integral - last[1]) / (t - last[0])
    else:
        P_mean = state.P
    return {
        "t": t,
        "P": state.P,
        "P_mean": P_mean,
        "P_integral": state.P_integral,
        "kstar": kstar,
        "energy": E,
        "energy_balance_residual": (E - E0 + state.work) / abs(E0),
        "constraint_residual": diagnostics.constraint_residual(g, a, C),
        "constraint_rate_residual": diagnostics.constraint_rate_residual(g, a, v, rate),
        "n_modes": g.size,
        "step": state.step,
    }


class Remesher(Protocol):
    """Decides at each output whether to move to a new grid, and makes the move."""

    def due(self, state: ModeState, row: dict) -> bool: ...

    def remesh(self, state: ModeState, constraint: Constraint) -> tuple[ModeState, dict]:
        """A new state on a new grid at the same t (t_start = t, step = 0, its own h)."""
        ...


def steps_to(state: ModeState, t_target: float) -> int:
    """Whole steps from the current state to the step time nearest t_target (never negative)."""
    return max(0, int(round((t_target - state.t_start) / state.h)) - state.step)


def run(state: ModeState, constraint: Constraint, times, spectra, handlers=(), progress=None,
        remesher: Remesher | None = None, stepper_factory=RattleStepper, start: int = 0) -> ModeState:
    """Advance ``state`` through the output times ``times[start:]`` (each rounded to the step
    grid of the current segment), writing a row at each and a spectrum where flagged. After each
    output the remesher may move the state to a new grid; then handlers may checkpoint, so a
    checkpoint taken after output i resumes exactly with ``start = i + 1``."""
    stepper = stepper_factory(state.grid, constraint)
    last = (state.t, state.P_integral)
    try:
        for i in range(start, len(times)):
            t_target, spectrum = times[i], spectra[i]
            n = steps_to(state, t_target)
            if n == 0 and i > 0:
                continue  # two output times on the same step: one row
            stepper.advance(state, n)
            row = diagnose(state, constraint, last, remesher)
            last = (state.t, state.P_integral)
            if not row["constraint_residual"] <= DRIFT_TOLERANCE:
                raise NumericalFailure(
                    f"constraint drifted at t = {state.t:.10g}: relative residual "
                    f"{row['constraint_residual']:.3e} > {DRIFT_TOLERANCE:g}")
            energy_checked = getattr(remesher, "conserves_energy", True)
            if energy_checked and not abs(row["energy_balance_residual"]) <= ENERGY_TOLERANCE:
                raise NumericalFailure(
                    f"energy balance violated at t = {state.t:.10g}: relative residual "
                    f"{row['energy_balance_residual']:.3e} (tolerance {ENERGY_TOLERANCE:g}); "
                    f"the step h = {state.h:.3e} is outside the method's stability region")
            for hnd in handlers:
                hnd.on_output(state, row, spectrum)
            if progress is not None:
                progress(state, row)
            info = None
            if remesher is not None and i < len(times) - 1 and remesher.due(state, row):
                state, info = remesher.remesh(state, constraint)
                stepper = stepper_factory(state.grid, constraint)
            for hnd in handlers:
                hnd.after_output(state, i, info)
    except NumericalFailure as exc:
        for hnd in handlers:
            hnd.on_failure(state, str(exc))
        raise
    for hnd in handlers:
        hnd.on_finish(state)
    return state
