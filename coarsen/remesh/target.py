"""What the band must satisfy between remeshes: its share of (A2), and how it is carried.

* The band's target is C(t) - S(Pbar): C the law, S the out-band's phase-averaged share
  (``coarsen.remesh.outband``) at the filtered multiplier Pbar; its rate is
  C'(t) - S'(Pbar) (P - Pbar) / tau.
* The band's share falls like t^(-2/5) (docs/drift_theory.md, section 4): 6e-5 of C at
  t = 1e10, 1e-40 at 1e100. So the target is never formed as C - S(P), a difference of numbers
  equal to 40 digits at the end, but carried as a number of its own, the deficit
  D = C(t_ref) - S(0), updated at each remesh by what moves out; the P-dependent part of S is a
  series in P / mom_scale (mom_scale = K^2 of the band), so no term overflows when k ~ 1e-40
  (``band_target``, ``out_share_dP``; the band kernels evaluate the same expression,
  ``coarsen.engine.kernels.coupled._target``).
* ``EffectiveConstraint`` stands in for ``Constraint`` wherever the run loop checks residuals,
  so the runner checks the band against its true target; binding a state from a run file made
  before the deficit existed converts it (``migrate``).
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine.kernels import coupled as ob
from coarsen.engine.modes.constraint import Constraint


def out_share_dP(state) -> tuple[float, float]:
    """(S(Pbar) - S(0), dS/dP at Pbar): the P-dependent part of the out-band's share."""
    s, d = ob.share(state.smom, state.Pbar / state.mom_scale)
    return s, d / state.mom_scale


def band_target(state, base: Constraint, t: float) -> float:
    """The band's share of (A2) at time t: D + C(t) - C(t_ref) - (S(Pbar) - S(0)), the same
    expression as the band kernels' (``coarsen.engine.kernels.coupled._target``)."""
    C = state.deficit
    if base.n != 0.0:
        C += base.value(t) - base.value(state.t_ref)
    return C - out_share_dP(state)[0]


def rescaled_moments(m, old: float, new: float, size: int):
    """A P-series in (P / old)^j as one in (P / new)^j, cut or zero-padded to ``size`` terms."""
    out = np.zeros(size)
    n = min(size, m.size)
    out[:n] = m[:n] * (new / old) ** np.arange(n)
    return out


def migrate(state, base: Constraint):
    """A BandState from a run file written before the deficit existed (its smom[0] held S(0),
    unscaled) in the current representation, in place; a no-op for a current state."""
    if math.isnan(state.deficit):
        s0 = float(state.smom[0]) if state.smom.size else 0.0
        state.share0 = s0
        state.t_ref = state.t_last if state.t_last > 0 else state.t_start
        state.deficit = base.value(state.t_ref) - s0
        state.smom = state.smom.copy()
        if state.smom.size:
            state.smom[0] = 0.0
        state.mom_scale = 1.0
    return state


class EffectiveConstraint:
    """What the band must satisfy: C(t) - S(Pbar) and its rate. Duck-types ``Constraint`` for
    ``coarsen.engine.loop.diagnose`` (value, rate, accel, n, c0) once ``bind(state)`` has been
    called, so the loop's constraint residual checks the band against its true target."""

    def __init__(self, base: Constraint):
        self.base = base
        self.n, self.c0 = base.n, base.c0
        self.state = None

    def bind(self, state):
        self.state = migrate(state, self.base) if state is not None else None
        return self

    def value(self, t):
        if self.state is None:
            return self.base.value(t)
        return band_target(self.state, self.base, t)

    def rate(self, t):
        st = self.state
        r = self.base.rate(t)
        if st is None or st.tau <= 0:
            return r
        return r - out_share_dP(st)[1] * (st.P - st.Pbar) / st.tau

    def accel(self, t):
        return self.base.accel(t)

    def check_start(self, t0):
        self.base.check_start(t0)


def base_constraint(constraint) -> Constraint:
    """The law C(t) itself, whether given as a ``Constraint`` or as a band's ``EffectiveConstraint``."""
    return constraint.base if isinstance(constraint, EffectiveConstraint) else constraint
