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

import numpy as np

from coarsen.engine.kernels.rattle import OK
from coarsen.engine.kernels.trig import (_FM, _multipliers, _p_index_reduced, _step_sums, _targets,
                                         _update)

REFRESH = 64
"""Steps between refreshes of P_ref in ``advance_ref``."""

PSI_NONE, PSI_SINC2 = 0, 1


@nb.njit(fastmath=_FM)
def _coefficients_general(k3, k5, q5, h, p_ref, filt, cs, sn, ws, c1, f1, kk, r5):
    """Per-mode coefficients of one step: the exact flow of a'' = -(k^5 + p_ref k^3) a over h,
    the kick directions and the weights of the velocity equation."""
    hh = 0.5 * h
    for j in range(k3.size):
        om2 = k5[j] + p_ref * k3[j]
        if om2 > 0.0:
            om = np.sqrt(om2)
            th = om * h
            c = np.cos(th)
            s = np.sin(th) / om
        elif om2 < 0.0:
            om = np.sqrt(-om2)
            th = om * h
            c = np.cosh(th)
            s = np.sinh(th) / om
        else:
            th = 0.0
            c = 1.0
            s = h
        psi = 1.0
        if filt == PSI_SINC2 and om2 > 0.0:
            x = 0.5 * th
            if x > 1e-4:
                psi = np.sin(x) / x
                psi = psi * psi
            else:
                psi = 1.0 - x * x / 3.0
        cs[j] = c
        sn[j] = s
        ws[j] = om2 * s            # v(h) = -ws a + cs v for the free flow
        c1[j] = hh * s * psi * k3[j]
        f1[j] = hh * c * psi * k3[j]
        kk[j] = hh * psi * k3[j]
        r5[j] = q5[j] * psi


@nb.njit
def _run_general(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, filt, refresh):
    N = a.size
    cs = np.empty(N)
    sn = np.empty(N)
    ws = np.empty(N)
    c1 = np.empty(N)
    f1 = np.empty(N)
    kk = np.empty(N)
    r5 = np.empty(N)
    sums = np.empty(9)
    p_ref = P_start if refresh > 0 else 0.0
    _coefficients_general(k3, k5, q5, h, p_ref, filt, cs, sn, ws, c1, f1, kk, r5)
    lam = 0.0
    mu = 0.0
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    status = OK
    done = 0
    pending = False
    for s in range(nsteps):
        if refresh > 0 and s > 0 and s % refresh == 0:
            # finish the pending step with the old coefficients, then re-reference
            _update(a, v, cs, sn, ws, c1, f1, kk, lam, mu)
            p_ref = P_prev
            _coefficients_general(k3, k5, q5, h, p_ref, filt, cs, sn, ws, c1, f1, kk, r5)
            pending = False
        t_next = t_start + (s + 1) * h
        C, Cp = _targets(t_next, c0, n)
        _step_sums(a, v, cs, sn, ws, c1, f1, kk, q2, r5, lam, mu, pending, sums)
        status, new_lam, new_mu = _multipliers(sums, h, C, Cp, out)
        if status != OK:
            out[6] = t_next
            pending = False
            break
        lam = new_lam
        mu = new_mu
        pending = True
        P = mu + p_ref
        work += 0.25 * h * (P_prev * Cp_prev + P * Cp)
        P_prev = P
        Cp_prev = Cp
        done = s + 1
    if pending:
        _update(a, v, cs, sn, ws, c1, f1, kk, lam, mu)
    if done > 0:
        P_prev = _p_index_reduced(a, v, k3, k5, q2, q5, t_start + done * h, c0, n)
    out[0] = status
    out[1] = done
    out[2] = P_prev
    out[3] = lam + p_ref
    out[4] = work




@nb.njit(cache=True)
def advance_filtered(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """As ``trig.advance`` with the force direction filtered by sinc(Omega h / 2)^2."""
    _run_general(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, PSI_SINC2, 0)


@nb.njit(cache=True)
def advance_ref(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Exponential RATTLE with the multiplier frozen in the exact flow (P_ref refreshed every
    ``REFRESH`` steps and from P_start at every call)."""
    _run_general(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, PSI_NONE, REFRESH)
