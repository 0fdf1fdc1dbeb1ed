"""Trigonometric RATTLE flavours that did not pay in the work-precision study (kept for the record).

Same contract as ``coarsen.engine.kernels.rattle.advance``; see ``coarsen.engine.kernels.trig`` for the method.

* ``advance_filtered``: force direction filtered by psi = sinc(Omega h / 2)^2. Less accurate than
  ``trig.advance`` at every step size measured and fails at the same h omega_max (~2).
* ``advance_ref``: the multiplier frozen in the exact flow (P_ref refreshed every
  ``trig.REFRESH`` steps). Slightly better than ``trig.advance`` at small steps on the
  coarsening spectrum, worse at large ones; never the fastest to 1e-3.
"""

from __future__ import annotations

import numba as nb

from coarsen.engine.kernels.trig import PSI_NONE, PSI_SINC2, REFRESH, _run


@nb.njit(cache=True)
def advance_filtered(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """As ``trig.advance`` with the force direction filtered by sinc(Omega h / 2)^2."""
    _run(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, PSI_SINC2, 0)


@nb.njit(cache=True)
def advance_ref(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Exponential RATTLE with the multiplier frozen in the exact flow (P_ref refreshed every
    ``REFRESH`` steps and from P_start at every call)."""
    _run(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, PSI_NONE, REFRESH)
