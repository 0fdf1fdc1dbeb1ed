"""The integrator's state and the RATTLE stepper that advances it.

``ModeState`` is everything needed to continue a run exactly: grid, (a, a'), time as start time
plus a whole number of steps of a fixed size, the current multiplier P, the accumulated work
int (P/2) C' dt of the energy balance, and any arrays a remesher keeps (``extra``). ``RattleStepper`` is the contract the runner relies on:
``advance(state, nsteps)`` either takes exactly nsteps steps or raises ``NumericalFailure``
leaving ``state`` at the last good step, or ``RunStopped`` (below).

Stretches and stops: a long ``advance`` is cut into kernel calls of about
``coarsen.stop.CALL_SECONDS`` each (sized from the measured time per step, ``CallClock``), and
between two calls the stepper asks ``coarsen.stop.requested()``. The calls of one stretch
hand each other the kernel loop's variables (the kernels' ``carry``) and the integrals count
from the stretch's start, so the result is that of one call, bit for bit, however the
stretch is cut. On a stop the stepper leaves that hand-over in ``state.extra``
(``STRETCH_KEYS``) and raises ``RunStopped`` with the state at the last call's end; the state
is then checkpointed, and the first ``advance`` of the restored state to the same step goes on
from it, bit for bit.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from coarsen import diagnostics, stop
from coarsen.errors import NumericalFailure, RunStopped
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
    extra: dict = field(default_factory=dict)  # arrays a remesher needs to continue exactly;
    # also, stopped between two kernel calls, the stepper's hand-over (STRETCH_KEYS)

    @property
    def t(self) -> float:
        return self.t_start + self.step * self.h


def step_size(grid: ModeGrid, h_omega: float) -> float:
    """h = h_omega / omega_max with omega_max = k_max^(5/2) (the P = 0 frequency of the stiffest
    mode; |P| << k_max^2 in every run of interest, and a P-independent h keeps the step schedule
    a function of the config alone)."""
    return h_omega / grid.k_max ** 2.5


CALL_SECONDS_ENV = "COARSEN_TEST_CALL_SECONDS"
"""Test hook: the wall time of one kernel call (default ``coarsen.stop.CALL_SECONDS``); a tiny
value cuts every stretch into many calls. Never set in normal use."""

PROBE_MODE_STEPS = 1_000_000
"""Mode-steps of a stepper's first call, before its speed is measured."""

STRETCH_KEYS = ("stretch", "carry", "carry_a", "carry_v")
"""``state.extra`` entries of a stretch stopped between two calls: [its end step, steps done,
the integrals at its start...], the kernel's carry, and (trigonometric band) the arrays it
restarts from."""


class CallClock:
    """Sizes the kernel calls of a stretch: about ``seconds`` each at the speed measured on
    the previous calls (at most 8x the previous call's steps)."""

    def __init__(self, size: int):
        self.size = max(1, int(size))
        self.rate = None  # steps per second
        self.seconds = float(os.environ.get(CALL_SECONDS_ENV, stop.CALL_SECONDS))

    def steps(self, left: int) -> int:
        if self.rate is None:
            m = max(1, PROBE_MODE_STEPS // self.size)
        else:
            m = max(1, int(self.rate * self.seconds))
        return min(int(left), m)

    def measured(self, steps: int, seconds: float) -> None:
        stop.note_call(seconds)
        cap = 8.0 * steps / self.seconds
        self.rate = min(steps / seconds, cap) if seconds > 0 else cap


class Stretch:
    """One ``advance`` of a stepper as a sequence of kernel calls: the kernel's carry, the
    integrals at the stretch's start (``base``) and the steps done; taken over from
    ``state.extra`` when a stopped stretch to the same end step was left there."""

    def __init__(self, state, nsteps: int, base, n_carry: int, arrays: bool = False):
        extra = state.extra
        saved = {key: extra.pop(key) for key in STRETCH_KEYS if key in extra}
        self.end = state.step + int(nsteps)
        self.left = int(nsteps)
        head = saved.get("stretch")
        carry = saved.get("carry")
        ok = (head is not None and carry is not None and int(head[0]) == self.end
              and carry.size == n_carry and len(head) == 2 + len(base)
              and (not arrays or ("carry_a" in saved and "carry_v" in saved)))
        if ok:  # the stretch a stop left: go on with it
            self.done = int(head[1])
            self.base = [float(x) for x in head[2:]]
            self.carry = np.array(carry, dtype=np.float64)
            self.pend = ((np.array(saved["carry_a"], dtype=np.float64),
                          np.array(saved["carry_v"], dtype=np.float64)) if arrays else None)
        else:
            self.done = 0
            self.base = [float(x) for x in base]
            self.carry = np.zeros(n_carry)
            self.pend = (np.empty_like(state.a), np.empty_like(state.v)) if arrays else None

    def after(self, done: int) -> None:
        self.done += done
        self.left -= done

    def call(self, state, clock: CallClock, out, kernel_call) -> int:
        """One kernel call of the stretch: ``kernel_call(m)`` for the m steps ``clock`` sizes
        (the kernel writes its status and steps done to ``out``), timed for the clock; the
        steps done are counted in ``state.step`` and the stretch. Returns them."""
        m = clock.steps(self.left)
        out[:] = 0.0
        t_wall = time.perf_counter()
        kernel_call(int(m))
        clock.measured(m, time.perf_counter() - t_wall)
        done = int(out[1])
        state.step += done
        self.after(done)
        return done

    def boundary(self, state) -> None:
        """Between two calls: ``RunStopped`` (the stretch left in ``state.extra``) if a stop
        was requested."""
        reason = stop.boundary()
        if reason is None:
            return
        state.extra["stretch"] = np.array([float(self.end), float(self.done), *self.base])
        state.extra["carry"] = self.carry.copy()
        if self.pend is not None:
            state.extra["carry_a"] = self.pend[0].copy()
            state.extra["carry_v"] = self.pend[1].copy()
        raise RunStopped(reason, state)


class RattleStepper:
    """Fixed-step RATTLE on one grid; ``kernel`` may be ``rattle.advance`` or ``advance_plain``
    (only ``rattle.advance`` is cut into calls; another kernel takes a stretch in one)."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel=rattle.advance):
        self.grid = grid
        self.constraint = constraint
        self.coef = ModeArrays.of(grid)
        compiled.ready(kernel)
        self.kernel = kernel
        self._out = np.zeros(rattle.N_OUT)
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
                state.P = float(out[2])
            state.work = run.base[0] + float(out[4])
            state.P_integral = run.base[1] + float(out[7])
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
        done = int(out[1])
        state.step += done
        if done > 0:
            state.P = float(out[2])
            state.work += float(out[4])
            state.P_integral += float(out[7])
        self._check(out, state.h)

    @staticmethod
    def _check(out, h: float) -> None:
        status = int(out[0])
        if status == rattle.NO_REAL_ROOT:
            raise NumericalFailure(
                f"no real position multiplier at t = {out[6]:.10g}: discriminant B^2 - A D = "
                f"{out[5]:.3e} < 0 (step h = {h:.3e} too large for this state?)")
        if status == rattle.NOT_FINITE:
            raise NumericalFailure(f"non-finite multiplier or amplitudes at t = {out[6]:.10g}")


def initial_state(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint,
                  t0: float, h: float) -> ModeState:
    """A state at t0 from amplitudes already projected onto the constraint."""
    P = diagnostics.multiplier_index_reduced(grid, a, v, constraint, t0)
    return ModeState(grid, np.array(a, dtype=np.float64), np.array(v, dtype=np.float64),
                     t_start=t0, h=h, step=0, P=P, work=0.0,
                     energy0=diagnostics.energy(grid, a, v))
