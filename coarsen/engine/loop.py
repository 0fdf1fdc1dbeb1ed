"""The run loop: step between output times, diagnose, hand rows to the output handlers.

The loop knows nothing of files; handlers (``coarsen.io.recorder``) do the writing. It relies
only on the contracts of ``coarsen.engine.base``: a ``GridPolicy`` (the fixed grid, or a
remeshing band, which owns its remesh times), the ``Stepper`` that policy makes for each grid,
and ``Handler`` objects. A remesh that falls on an output's step comes after that output's row.
The outputs before the last are at the step time nearest the requested one; the last, t_end,
is reached exactly, by equal steps over the stretch since the previous output or remesh
(``land``).

A numerical failure stops the loop: handlers get ``on_failure`` with the message, so what was
written stays on disk, and the ``NumericalFailure`` propagates to the caller.

A requested stop (``coarsen.engine.stop``: a signal, a wall-time limit) stops the loop at the
next boundary between two kernel calls (the stepper raises ``RunStopped`` between the calls of
a long stretch) or after an output: handlers get ``on_stop`` with the output index to go on
from, and a checkpoint taken there resumes bit for bit (between outputs the state carries the
stepper's hand-over and ``LAST_OUTPUT`` in ``extra``).
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine import diagnostics, stop, wavenumber
from coarsen.engine.base import GridPolicy, Stepper
from coarsen.engine.modes.constraint import Constraint
from coarsen.errors import NumericalFailure, RunStopped
from coarsen.engine.fixed import FixedGrid
from coarsen.engine.state import ModeState

ENERGY_TOLERANCE = 0.1
"""Energy-balance residual above which a run is stopped, relative to max(E0, E) (a row's
``energy_balance``).

Why this value: inside its stability region RATTLE keeps the residual at O((h omega_max)^2),
a fraction of a percent at the default step, while a step beyond the region can give garbage
that still meets the constraint, with an O(1) residual; 0.1 lies between the two, far above
the method's error at any stable step. Why relative to max(E0, E): the stored series
``energy_balance_residual`` is relative to E0, the same for n = 0, but for n > 0 E grows with
C, and a residual relative to E0 grows with it at a fixed accuracy, so a tolerance on it would
stop an accurate long run for E's growth alone. What the residual and the run do near the
stability edge (the n = 3/2 set-up of tests/data at a step close to the limit, with the
commands): docs/guide/reliability.md, "Guards on the numerics"."""

LAST_OUTPUT = "last_output"
"""``state.extra`` entry of a state stopped between outputs: (t, int P dt) at the last output,
from which the next row's P_mean is taken."""

DRIFT_TOLERANCE = 1e-9
"""Relative constraint residual above which a run is stopped as drifting. Why this value:
RATTLE meets the constraint to rounding (a few units in the last place of C), so a residual
many orders of magnitude above rounding means the state is corrupt, not inaccurate."""


def diagnose(state: ModeState, constraint: Constraint, last=None,
             remesher: GridPolicy | None = None) -> dict:
    """One row of the time series for the current state; ``last`` = (t, int P dt) at the
    previous output gives P_mean, the time average of P since then. k* and the energy are the
    remesher's (default: a ``FixedGrid``). A row whose spectrum has no interior peak
    (``diagnostics.kstar_status``, stored as ``kstar_status``) gets k* = kstar_robust = NaN."""
    remesher = FixedGrid() if remesher is None else remesher
    g, a, v, t = state.grid, state.a, state.v, state.t
    E, E0 = remesher.energy(state)
    kstar = remesher.kstar(state)
    status = diagnostics.kstar_status(g.k, a)
    if status != diagnostics.KSTAR_PEAK:  # no peak to read k* from (a flat start): no number
        kstar = math.nan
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
        "kstar_robust": (wavenumber.robust_wavenumber(g.k, a, kstar=kstar)
                         if status == diagnostics.KSTAR_PEAK else math.nan),
        "kstar_status": status,
        "energy": E,
        "energy_balance_residual": (E - E0 + state.work) / abs(E0),
        # what ENERGY_TOLERANCE bounds: relative to the energies balanced, not to E0 alone
        # (equal for n = 0; for n > 0 E grows with C, and so would a residual relative to E0)
        "energy_balance": (E - E0 + state.work) / max(abs(E0), abs(E)),
        "constraint_residual": diagnostics.constraint_residual(g, a, C),
        "constraint_rate_residual": diagnostics.constraint_rate_residual(g, a, v, rate),
        "n_modes": g.size,
        "step": state.step,
    }


def steps_to(state: ModeState, t_target: float, floor: bool = False) -> int:
    """Whole steps from the current state to the step time nearest t_target (``floor``: to the
    last step time not past it, to rounding); never negative."""
    x = (t_target - state.t_start) / state.h
    j = math.floor(x + 1e-9) if floor else round(x)
    return max(0, int(j) - state.step)


LAND_TINY = 1e-9
"""A remaining time below this fraction of a step is rounding: ``land`` takes no step for it."""


def land(state: ModeState, stepper: Stepper, t_target: float) -> None:
    """Bring ``state`` onto ``t_target`` (the last output, t_end): from the state's time, a new
    step lattice of m = ceil(gap / h) equal steps gap / m <= h that ends on ``t_target``
    (none if the gap is within rounding of zero; the step count goes on, ``t_start`` moves
    with the new step), then ``t_start`` nudged so that
    ``t_start + step h`` is ``t_target`` to the last bit. The state keeps that step for any
    continuation (a longer run's next remesh sets its own).

    Why equal steps over the whole last stretch, not the usual steps and one short one: the
    multiplier a run reports at a step time is the symmetric combination of the velocity
    multiplier of the step before and the position multiplier of the step after, which cancels
    the stiff modes' O(h) bias only between equal steps; a short last step (and a RATTLE-type
    step much shorter than h is ill-conditioned as well) leaves the final P off by O(1) and
    biases the last P_mean. A step at most h keeps the step's stability. A state already on a
    lattice that ends on ``t_target`` (a run stopped inside its landing and resumed) keeps it,
    so the resumed run takes the same steps as the uninterrupted one."""
    gap = t_target - state.t
    if gap > LAND_TINY * state.h:
        x = gap / state.h
        k = max(1, math.ceil(x - LAND_TINY))
        if abs(x - round(x)) > LAND_TINY:  # not yet on a lattice that ends on t_target
            t_now = state.t  # the step count goes on ("steps on the current grid")
            state.h = gap / k
            state.t_start = t_now - state.step * state.h
        stepper.advance(state, k)
    for _ in range(8):  # t_start + step h is t_target to rounding; make it the same double
        off = t_target - state.t
        if off == 0:
            break
        state.t_start += off


def remeshes_before(state: ModeState, t_target: float, t_final: float, stepper, remesher: GridPolicy,
                    constraint: Constraint, make_stepper, infos: list, floor: bool = False):
    """Step to, and do, every remesh that the remesher times before the step of ``t_target``
    (none at or after ``t_final``, the last output), appending their infos to ``infos``.
    Returns (state, stepper, n, at_output): the state and stepper after them, the steps left to
    ``t_target`` (``floor``: to the last step time not past it), and whether a remesh falls on
    that step (to be done after its output)."""
    n = steps_to(state, t_target, floor)
    while True:
        t_remesh = remesher.next_remesh(state)
        m = steps_to(state, t_remesh) if t_remesh < t_final else None
        if m is None or m > n:
            return state, stepper, n, False
        if m == n:
            return state, stepper, n, True
        stepper.advance(state, m)
        state, info = remesher.remesh(state, constraint)
        infos.append(info)
        stepper = make_stepper(state.grid, constraint)
        n = steps_to(state, t_target, floor)


def integrate(state: ModeState, constraint: Constraint, times, spectra, handlers=(), progress=None,
              remesher: GridPolicy | None = None, stepper_factory=None, start: int = 0) -> ModeState:
    """Advance ``state`` through the output times ``times[start:]`` (each rounded to the step
    grid of the current segment, but the last, t_end, reached exactly: ``land``), writing a row
    at each and a spectrum where flagged. The
    remesher moves the state to a new grid at the times it names (``GridPolicy.next_remesh``),
    between outputs or right after one, never after the last; then, after each output, handlers
    may checkpoint, so a checkpoint taken after output i resumes exactly with
    ``start = i + 1``.

    ``remesher`` is the grid's side of the loop (a ``GridPolicy``; default a ``FixedGrid``);
    ``stepper_factory``, if given, replaces its stepper (an instrumented or variant step).

    Named ``integrate``, not ``run``: ``coarsen.run`` is the user's call (a config to a run
    file); this is the loop under it (a state to a later state)."""
    remesher = FixedGrid() if remesher is None else remesher
    make_stepper = remesher.stepper_factory if stepper_factory is None else stepper_factory
    stepper = make_stepper(state.grid, constraint)
    last = (state.t, state.P_integral)
    if LAST_OUTPUT in state.extra:  # a checkpoint taken between two outputs
        t_l, p_l = state.extra.pop(LAST_OUTPUT)
        last = (float(t_l), float(p_l))
    t_last_output = times[-1] if len(times) else -math.inf
    infos: list[dict] = []
    i, at_output = start, False
    try:
        pending_spectrum = False
        for i in range(start, len(times)):
            t_target, spectrum = times[i], spectra[i] or pending_spectrum
            final = i == len(times) - 1
            if not final and t_target >= t_last_output - 0.5 * state.h:
                # an output within half a step of t_end is the last output's row (rounded to
                # the nearest step it would lie past t_end, and t must not run backwards)
                pending_spectrum = spectrum
                continue
            pending_spectrum = False
            state, stepper, n, remesh_after = remeshes_before(
                state, t_target, t_last_output, stepper, remesher, constraint, make_stepper, infos,
                floor=final)
            if n == 0 and i > 0 and not infos and not (final and state.t != t_target):
                continue  # two output times on the same step: one row
            if final:
                land(state, stepper, t_target)
            else:
                stepper.advance(state, n)
            row = diagnose(state, constraint, last, remesher)
            last = (state.t, state.P_integral)
            if not row["constraint_residual"] <= DRIFT_TOLERANCE:
                raise NumericalFailure(
                    f"constraint drifted at t = {state.t:.10g}: relative residual "
                    f"{row['constraint_residual']:.3e} > {DRIFT_TOLERANCE:g}")
            balance = row["energy_balance"]
            if remesher.conserves_energy and not abs(balance) <= ENERGY_TOLERANCE:
                raise NumericalFailure(
                    f"energy balance violated at t = {state.t:.10g}: residual "
                    f"{balance:.3e} of the energy (tolerance {ENERGY_TOLERANCE:g}); "
                    f"the step h = {state.h:.3e} is outside the method's stability region")
            for hnd in handlers:
                hnd.on_output(state, row, spectrum)
            if progress is not None:
                progress(state, row)
            if remesh_after and i < len(times) - 1:
                state, info = remesher.remesh(state, constraint)
                infos.append(info)
                stepper = make_stepper(state.grid, constraint)
            for hnd in handlers:
                hnd.after_output(state, i, infos)
            infos = []
            if i < len(times) - 1:
                reason = stop.requested()
                if reason is not None:
                    at_output = True
                    raise RunStopped(reason, state)
    except NumericalFailure as exc:
        for hnd in handlers:
            hnd.on_failure(state, str(exc))
        raise
    except RunStopped as exc:
        stopped = exc.state if exc.state is not None else state
        if not at_output:
            stopped.extra[LAST_OUTPUT] = np.array(last, dtype=np.float64)
        for hnd in handlers:
            if hasattr(hnd, "on_stop"):
                hnd.on_stop(stopped, i + 1 if at_output else i, infos, exc.reason)
        raise
    for hnd in handlers:
        hnd.on_finish(state)
    return state


def __getattr__(name: str):
    # ``run`` was this function's name: code written against it keeps working, with a warning
    if name == "run":
        import warnings

        warnings.warn("coarsen.engine.loop.run is now coarsen.engine.loop.integrate",
                      DeprecationWarning, stacklevel=2)
        return integrate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
