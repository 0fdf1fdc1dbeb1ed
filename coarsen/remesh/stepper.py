"""How the band is stepped between remeshes, and what it must satisfy while it is.

* Target (``EffectiveConstraint``): the band obeys (A2) with the target C(t) - S(Pbar), S the
  out-band's share (``coarsen.remesh.outband``) at the filtered multiplier Pbar, and the rate
  C'(t) - S'(Pbar) (P - Pbar) / tau. It stands in for ``Constraint`` wherever the run loop checks
  residuals, so the runner checks the band against its true target.
* Step (``BandStepper``, ``RemeshParams.kernel``, ``BAND_KERNELS``): RATTLE (default; the study's
  numbers) or the trigonometric RATTLE step (``"trig"``), whose k* error is ~14x smaller at the
  same h_omega: at h_omega = 0.35 it reaches t = 1e10 for 0.17-0.23 CPU-s per decade (RATTLE at
  0.1: 0.3-0.58) with k* t^(2/5) and P t^(4/5) within 2.2e-4 and 2.5e-4 of the RATTLE baseline
  at every decade 1 ... 1e10 (within the baseline's own refinement spread, 2.1e-4 and 7.8e-4;
  analysis/remesh_study.py late, variants "trig band ..."). Both kernels are numba code in
  ``coarsen/kernels/outband.py``.
* A band grid is designed for a time (``BandState.t_design``); the stepper refuses to take it
  beyond ``VALID_FACTOR`` times that (outputs, where remeshes are decided, were too sparse).
"""

from __future__ import annotations

import numpy as np

from coarsen.errors import NumericalFailure
from coarsen.kernels import outband as ob
from coarsen.kernels import rattle
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeArrays, ModeGrid
from coarsen.remesh.band import VALID_FACTOR

BAND_KERNELS = {"rattle": None, "trig": ob.TRIG_ONE}
"""How the band is stepped (``RemeshParams.kernel``), both 2nd order and symmetric, the same
band, out-band and target: RATTLE (``outband.advance_band``; its phase error (h omega)^2 / 24 in
the stiff band-top modes sets the k* error, -1.1e-2 h_omega^2 at t = 10), or the trigonometric
step, whose free flow is exact, so only the coupling P k^3 a is split (``advance_band_trig``;
-8e-4 h_omega^2, so 3.7 times the step for the same k* error: analysis/work_precision.py)."""


def band_stages(kernel: str) -> np.ndarray | None:
    """The stage fractions of a band kernel (None for RATTLE); a bad name is a ValueError that
    names it (RemeshParams and BandStepper both check through here)."""
    if kernel not in BAND_KERNELS:
        raise ValueError(f"remesh.kernel = {kernel!r} not one of {tuple(BAND_KERNELS)}")
    return BAND_KERNELS[kernel]


class EffectiveConstraint:
    """What the band must satisfy: C(t) - S(Pbar) and its rate. Duck-types ``Constraint`` for
    ``runner.diagnose`` (value, rate, accel, n, c0) once ``bind(state)`` has been called, so the
    runner's constraint residual checks the band against its true target."""

    def __init__(self, base: Constraint):
        self.base = base
        self.n, self.c0 = base.n, base.c0
        self.state = None

    def bind(self, state) -> EffectiveConstraint:
        """Follow ``state`` (its out-band series, Pbar, P and tau) from now on."""
        self.state = state
        return self

    def _S(self):
        st = self.state
        if st is None:
            return 0.0, 0.0
        s, d = ob.share(st.smom, st.Pbar)
        return s, d

    def value(self, t: float) -> float:
        return self.base.value(t) - self._S()[0]

    def rate(self, t: float) -> float:
        st = self.state
        r = self.base.rate(t)
        if st is None or st.tau <= 0:
            return r
        return r - self._S()[1] * (st.P - st.Pbar) / st.tau

    def accel(self, t: float) -> float:
        return self.base.accel(t)

    def check_start(self, t0: float) -> None:
        self.base.check_start(t0)


def base_constraint(constraint) -> Constraint:
    """The law C(t) itself, whether given as a ``Constraint`` or as a band's ``EffectiveConstraint``."""
    return constraint.base if isinstance(constraint, EffectiveConstraint) else constraint


class BandStepper:
    """``advance(state, nsteps)`` for a BandState: one of BAND_KERNELS on the band with the
    out-band target."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel: str = "rattle"):
        self.stages = band_stages(kernel)
        self.grid = grid
        self.constraint = base_constraint(constraint)
        self.coef = ModeArrays.of(grid)
        self._out = np.zeros(ob.N_OUT)

    def advance(self, state, nsteps: int) -> None:
        """Exactly ``nsteps`` steps of ``state`` (a BandState), or ``NumericalFailure`` with the
        state at the last good step."""
        if nsteps <= 0:
            return
        t_to = state.t + nsteps * state.h
        if state.t_design > 0 and t_to > VALID_FACTOR * state.t_design:
            raise NumericalFailure(
                f"band grid designed up to t = {state.t_design:.4g} asked to reach t = {t_to:.4g}: "
                "outputs (where the remesher is asked) must be at least every factor "
                f"{VALID_FACTOR:g} in t beyond the remesh growth factor")
        c = self.coef
        out = self._out
        out[:] = 0.0
        args = (state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t, int(nsteps),
                self.constraint.c0, self.constraint.n, state.P, state.Pbar, state.smom, state.tau)
        if self.stages is None:
            ob.advance_band(*args, out)
        else:
            ob.advance_band_trig(*args, self.stages, out)
        done = int(out[1])
        state.step += done
        if done > 0:
            state.P = float(out[2])
            state.Pbar = float(out[7])
            state.work += float(out[4])
            state.P_integral += float(out[8])
        status = int(out[0])
        if status == rattle.NO_REAL_ROOT:
            raise NumericalFailure(f"band: no real position multiplier at t = {out[6]:.10g} "
                                   f"(discriminant {out[5]:.3e})")
        if status == rattle.NOT_FINITE:
            raise NumericalFailure(f"band: non-finite multiplier or amplitudes at t = {out[6]:.10g}")
