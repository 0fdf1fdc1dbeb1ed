"""How the band is stepped between remeshes, and what it must satisfy while it is.

* Target (``coarsen.remesh.target``): the band obeys (A2) with the target C(t) - S(Pbar), S the
  out-band's share at the filtered multiplier Pbar, carried as a deficit of its own; the kernels
  get it as the array [c0, n, D, t_ref, mom_scale, tau] (``kernels.coupled.TARGET_FIELDS``).
* Step (``BandStepper``, ``RemeshParams.kernel``, ``BAND_KERNELS``): RATTLE or the
  trigonometric RATTLE step (``"trig"``, the ``[remesh]`` default), whose free flow is exact, so
  its k* error at the same h_omega is much smaller than RATTLE's (``BAND_KERNELS``); the late-time
  error budget chose it at h_omega = 0.35 (docs/science/late_time.md, made by
  ``python analysis/studies/late_study.py budget``; the two kernels against each other:
  docs/science/remeshing.md, ``python analysis/studies/remesh_study.py late``). Both kernels are numba
  code in ``coarsen/engine/kernels/coupled.py``.
* A band grid is designed for a time (``BandState.t_design``); the stepper refuses to take it
  beyond ``VALID_FACTOR`` times that (a remesh comes at most 10^(1 / ticks_per_decade) after
  the design time, which ``RemeshParams`` keeps below it: a guard, not a rule).
* Magnitudes: in the physical variables the band's smallest coefficient w k^5 falls like
  t^(-12/5) (down to ~1e-255 at t = 1e100, docs/science/late_time.md); a grid whose smallest
  coefficient is below ``TINY`` (or whose amplitudes exceed ``HUGE``) is refused before a step
  is taken, so a run that would under- or overflow stops with a message instead of continuing
  on denormals (``MAX_T_END`` is the resulting bound on t_end, checked before a run starts).
"""

from __future__ import annotations


import numpy as np

from coarsen.errors import NumericalFailure
from coarsen.engine.kernels import compiled
from coarsen.engine.kernels import coupled as ob
from coarsen.engine.kernels import rattle
from coarsen.engine.kernels.slots import BandOut as S
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeArrays, ModeGrid
from coarsen.remesh import reservoir
from coarsen.remesh.band import VALID_FACTOR
from coarsen.remesh.target import EffectiveConstraint, base_constraint, migrate  # noqa: F401
from coarsen.engine.stretch import CallClock, Stretch
TINY = 1e-295
HUGE = 1e295
MAX_T_END = 1e110
"""The largest t_end a frozen-bottom band is allowed. Why this value: w k^5 at the band's bottom
node scales like t^(-12/5); from its value at t = 1e100 on the paper set-up (of order 1e-255,
docs/science/late_time.md) it reaches ``TINY`` near t = 1e117, and 1e110 keeps a margin of
about seven decades in t (some sixteen in w k^5)."""

BAND_KERNELS = {"rattle": None, "trig": ob.TRIG_ONE}
"""How the band is stepped (``RemeshParams.kernel``), both 2nd order and symmetric, the same
band, out-band and target: RATTLE (``coupled.advance_band``; its phase error (h omega)^2 / 24 in
the stiff band-top modes sets the k* error, c h_omega^2), or the trigonometric step, whose free
flow is exact, so only the coupling P k^3 a is split (``advance_band_trig``; the same form with
a much smaller c, so a longer step for the same k* error). The two coefficients are measured in
docs/science/work_precision.md (``python analysis/benchmarks/work_precision.py``)."""


def band_stages(kernel: str) -> np.ndarray | None:
    """The stage fractions of a band kernel (None for RATTLE); a bad name is a ValueError that
    names it (RemeshParams and BandStepper both check through here)."""
    if kernel not in BAND_KERNELS:
        raise ValueError(f"remesh.kernel = {kernel!r} not one of {tuple(BAND_KERNELS)}")
    return BAND_KERNELS[kernel]


class BandStepper:
    """``advance(state, nsteps)`` for a BandState: one of BAND_KERNELS on the band with the
    out-band target."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel: str = "rattle"):
        self.stages = band_stages(kernel)
        self._kernel = ob.advance_band if self.stages is None else ob.advance_band_trig
        compiled.ready(self._kernel)
        self.grid = grid
        self.constraint = base_constraint(constraint)
        self.coef = ModeArrays.of(grid)
        self._out = np.zeros(S.SIZE)
        self._target = np.zeros(len(ob.TARGET_FIELDS))
        self._checked = False
        self.clock = CallClock(grid.size)

    def _check_magnitudes(self, state) -> None:
        q5 = float(np.min(self.coef.q5))
        amax = float(np.max(np.abs(state.a)))
        if not (q5 > TINY and amax < HUGE):
            raise NumericalFailure(
                f"band at t = {state.t:.6g} cannot be represented in double precision: smallest "
                f"w k^5 = {q5:.3e}, largest |a| = {amax:.3e} (limits {TINY:g}, {HUGE:g}); "
                f"t_end must stay below ~{MAX_T_END:g}")
        self._checked = True

    def advance(self, state, nsteps: int) -> None:
        """Exactly ``nsteps`` steps of ``state`` (a BandState), or ``NumericalFailure`` with the
        state at the last good step, or ``RunStopped`` between two kernel calls (the stretch
        left in ``state.extra``, ``coarsen.engine.stretch.Stretch``: the result does not depend on how
        the steps are cut into calls, bit for bit)."""
        if nsteps <= 0:
            return
        t_to = state.t + nsteps * state.h
        if state.t_design > 0 and t_to > VALID_FACTOR * state.t_design:
            raise NumericalFailure(
                f"band grid designed up to t = {state.t_design:.4g} asked to reach t = {t_to:.4g}: "
                f"remeshes must come at least every factor {VALID_FACTOR:g} in t beyond the "
                "remesh growth factor (remesh.growth, remesh.ticks_per_decade)")
        if not self._checked:
            migrate(state, self.constraint)  # a state made by hand or read from an old file
            self._check_magnitudes(state)
        c = self.coef
        out = self._out
        tg = self._target
        tg[0], tg[1] = self.constraint.c0, self.constraint.n
        tg[2], tg[3], tg[4], tg[5] = state.deficit, state.t_ref, state.mom_scale, state.tau
        trig = self.stages is not None
        run = Stretch(state, nsteps, (state.work, state.P_integral, state.res_I1, state.res_I2,
                                      state.mode_steps), ob.CARRY, arrays=trig)
        def kernel_call(m):
            args = (state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t, m,
                    tg, state.P, state.M_last, state.Cp_last, state.Pbar, state.smom)
            if trig:
                ob.advance_band_trig(*args, self.stages, out, run.carry, *run.pend)
            else:
                ob.advance_band(*args, out, run.carry)

        while True:
            done = run.call(state, self.clock, out, kernel_call)
            if done > 0:
                state.P = float(out[S.P])
                state.Pbar = float(out[S.PBAR])
                state.M_last, state.Cp_last = float(out[S.M_LAST]), float(out[S.CP_LAST])
            state.work = run.base[0] + float(out[S.WORK])
            state.P_integral = run.base[1] + float(out[S.P_INTEGRAL])
            state.res_I1, state.res_I2 = run.base[2], run.base[3]
            state.mode_steps = run.base[4] + float(run.done) * self.grid.size
            if run.done > 0:
                reservoir.advance(state, run.done * state.h, float(out[S.P_INTEGRAL]), float(out[S.P_INTEGRAL2]))
            status = int(out[S.STATUS])
            if status == rattle.NO_REAL_ROOT:
                raise NumericalFailure(f"band: no real position multiplier at t = {out[S.T_FAIL]:.10g} "
                                       f"(discriminant {out[S.DISCRIMINANT]:.3e})")
            if status == rattle.NOT_FINITE:
                raise NumericalFailure(f"band: non-finite multiplier or amplitudes at t = {out[S.T_FAIL]:.10g}")
            if run.left <= 0:
                return
            run.boundary(state)
