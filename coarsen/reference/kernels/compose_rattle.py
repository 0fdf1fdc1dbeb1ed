"""Fourth-order symmetric compositions of the RATTLE step (same contract as ``rattle.advance``).

Kept in coarsen.reference and not in coarsen.engine.kernels because it does not pay (work-precision study):
on k*(10) plain RATTLE at h omega_max = 0.35 is as fast at 1e-4, and on the spectrum the
trigonometric kernels (coarsen.engine.kernels.trig.advance / advance_composed) are 4x faster at 1e-3.
It is the independent reference method of analysis/benchmarks/work_precision.py.

A step of size h is the composition Phi_{g_s h} o ... o Phi_{g_1 h} of RATTLE steps (each one
imposing (A2) at its own end time, so the constraint holds to rounding after every substep) with
symmetric coefficients that cancel the h^3 local error:

* ``advance``: Suzuki's fractal 5-stage composition, g = (p, p, 1 - 4p, p, p),
  p = 1 / (4 - 4^(1/3)). The largest substep |1 - 4p| h = 0.658 h, so it is linearly stable
  for h omega_max < 2 / 0.658 = 3.04 at 5 RATTLE passes per step.
* ``advance_yoshida``: Yoshida's triple jump, g = (x1, x0, x1), x1 = 1/(2 - 2^(1/3)),
  x0 = 1 - 2 x1; stable for h omega_max < 2 / 1.351 = 1.48 at 3 passes per step.

The kernel is fused as in ``rattle``: each pass finishes the pending substep (its own size and
multipliers) and takes the nine sums of the next, so a step of s substeps costs s passes.
The internal stages of a composition are not accurate approximations of the solution, and the M of
the last substep is a poor estimate of P (errors of tens of per cent at h omega_max = 0.35), so
the P reported in ``out[2]`` is the index-reduced multiplier of the final state (one extra pass
per call), accurate to the method's order. The work integral is still the trapezoidal rule over
the substeps' M (backward substeps count with their sign), so it is only second-order accurate.
On a failure inside a step, (a, v) hold the last good substep, not a whole step.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from coarsen.engine.kernels.rattle import NO_REAL_ROOT, NOT_FINITE, OK, N_OUT, _multipliers  # noqa: F401
from coarsen.engine.kernels.rattle import ZERO_SUMS, accumulate, store
from coarsen.engine.kernels.trig import _p_index_reduced  # the final state's P (same formula)

_FM = {"reassoc", "contract", "nsz"}

_P4 = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
SUZUKI = np.array([_P4, _P4, 1.0 - 4.0 * _P4, _P4, _P4])
_X1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
YOSHIDA = np.array([_X1, 1.0 - 2.0 * _X1, _X1])


@nb.njit(fastmath=_FM, cache=True, inline="always")
def _targets(t, c0, n):
    if n == 0.0:
        return c0, 0.0
    return c0 * t ** n, n * c0 * t ** (n - 1.0)


@nb.njit(fastmath=_FM, cache=True)
def _update(a, v, k3, k5, h, lam, mu):
    g = 0.5 * h * h
    hh = 0.5 * h
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        s = 1.0 - g * k5[j]
        b = aj * s + h * vj
        c = g * k3[j] * aj
        e = vj - hh * k5[j] * (aj + b)
        f = hh * k3[j] * aj * s
        an = b - lam * c
        a[j] = an
        v[j] = e - lam * f - hh * mu * k3[j] * an


@nb.njit(fastmath=_FM, cache=True)
def _pass(a, v, k3, k5, q2, q5, hp, lam, mu, pending, h, sums):
    """Finish the pending substep of size hp (multipliers lam, mu), then the nine sums of a
    RATTLE substep of size h."""
    gp = 0.5 * hp * hp
    hhp = 0.5 * hp
    g = 0.5 * h * h
    hh = 0.5 * h
    acc = ZERO_SUMS
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        if pending:
            sp = 1.0 - gp * k5[j]
            b = aj * sp + hp * vj
            c = gp * k3[j] * aj
            e = vj - hhp * k5[j] * (aj + b)
            f = hhp * k3[j] * aj * sp
            aj = b - lam * c
            vj = e - lam * f - hhp * mu * k3[j] * aj
            a[j] = aj
            v[j] = vj
        s = 1.0 - g * k5[j]
        b = aj * s + h * vj
        c = g * k3[j] * aj
        e = vj - hh * k5[j] * (aj + b)
        f = hh * k3[j] * aj * s
        acc = accumulate(acc, q2[j], q5[j], b, c, e, f)
    store(acc, sums)


@nb.njit(cache=True)
def _composed(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, gam):
    sums = np.empty(9)
    m = gam.size
    lam = 0.0
    mu = 0.0
    hp = 0.0
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    status = OK
    done = 0
    pending = False
    t_fail = 0.0
    for s in range(nsteps):
        t = t_start + s * h
        # snapshot is not kept: on a failure inside a step, (a, v) hold the last good substep
        for i in range(m):
            hs = gam[i] * h
            t = t + hs
            if i == m - 1:
                t = t_start + (s + 1) * h  # land exactly on the step's grid time
            C, Cp = _targets(t, c0, n)
            _pass(a, v, k3, k5, q2, q5, hp, lam, mu, pending, hs, sums)
            st, new_lam, new_mu = _multipliers(sums, hs, C, Cp, out)
            if st != OK:
                status = st
                t_fail = t
                pending = False
                break
            lam = new_lam
            mu = new_mu
            hp = hs
            pending = True
            work += 0.25 * hs * (P_prev * Cp_prev + mu * Cp)
            P_prev = mu
            Cp_prev = Cp
        if status != OK:
            out[6] = t_fail
            break
        done = s + 1
    if pending:
        _update(a, v, k3, k5, hp, lam, mu)
    if done > 0:
        P_prev = _p_index_reduced(a, v, k3, k5, q2, q5, t_start + done * h, c0, n)
    out[0] = status
    out[1] = done
    out[2] = P_prev
    out[3] = lam
    out[4] = work


@nb.njit(cache=True)
def advance(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Suzuki 5-stage 4th-order composition of RATTLE; contract of ``rattle.advance``."""
    _composed(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, SUZUKI)


@nb.njit(cache=True)
def advance_yoshida(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Yoshida triple-jump 4th-order composition of RATTLE; contract of ``rattle.advance``."""
    _composed(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, YOSHIDA)
