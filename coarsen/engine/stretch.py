"""A long advance as a sequence of kernel calls that a stop can interrupt, bit for bit.

A long ``advance`` is cut into kernel calls of about ``coarsen.engine.stop.CALL_SECONDS`` each
(sized from the measured time per step, ``CallClock``), and between two calls the stepper asks
``coarsen.engine.stop.boundary()``. The calls of one stretch hand each other the kernel loop's
variables (the kernels' ``carry``) and the integrals count from the stretch's start, so the
result is that of one call, bit for bit, however the stretch is cut. On a stop the stepper
leaves that hand-over in ``state.extra`` (``STRETCH_KEYS``) and raises ``RunStopped`` with the
state at the last call's end; the state is then checkpointed, and the first ``advance`` of the
restored state to the same step goes on from it, bit for bit. Both the fixed grid's stepper
(``coarsen.engine.fixed``) and the band's (``coarsen.remesh.band_stepper``) are written on it.
"""

from __future__ import annotations

import os
import time

import numpy as np

from coarsen.engine import stop
from coarsen.engine.kernels.slots import FixedOut
from coarsen.errors import RunStopped


CALL_SECONDS_ENV = "COARSEN_TEST_CALL_SECONDS"
"""Test hook: the wall time of one kernel call (default ``coarsen.engine.stop.CALL_SECONDS``); a tiny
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
        done = int(out[FixedOut.DONE])  # the same slot in both families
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
