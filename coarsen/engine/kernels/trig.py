"""Trigonometric (exponential) RATTLE: the stiff linear part k^5 a is integrated exactly.

Same contract as ``coarsen.engine.kernels.rattle.advance``. One step of size h splits (A1) into the
linear oscillator a'' = -Omega^2 a, integrated exactly, and the constraint force, applied as two
half kicks with the RATTLE multipliers (an impulse / Strang splitting, second order, symmetric):

    v+ = v - (h/2) (L - P_ref) psi k^3 a                  L: position multiplier, (A2) at t + h
    (a', v'') = exact flow of a'' = -Omega^2 a over h     Omega^2 = k^5 + P_ref k^3
    v' = v'' - (h/2) (M - P_ref) psi k^3 a'               M: velocity multiplier, d(A2)/dt at t + h

a' = b - L c is linear in L exactly as in ``rattle`` (b = cos(Omega h) a + sin(Omega h)/Omega v,
c = (h/2) sin(Omega h)/Omega psi k^3 a), so L is again the bounded root of a scalar quadratic and M
solves a linear equation; the nine sums are the same and the kernel is the same fused single pass
with other per-mode coefficients. The constraint (A2) and its rate hold to rounding at every step
whatever h is.

Two kernels, both with the contract of ``rattle.advance``:

* ``advance``: P_ref = 0, psi = 1 (the impulse method). Exact for the free oscillators; the only
  error is the splitting of the coupling P k^3 a. It has the impulse method's resonances: a mode
  with Omega h near a multiple of pi is unstable in a band of width ~ h |P| k^(1/2) (see
  analysis/benchmarks/stability_map.py).
* ``advance_composed``: Suzuki's 4th-order symmetric composition of ``advance`` (5 passes per
  step).

Flavours that did not pay in the work-precision study (a filtered force direction, a multiplier
frozen into the exact flow) are in ``coarsen.reference.kernels.trig_extra``, with their own copy
of the step loop; the engine's loop has no branch for them.

P reported in ``out[2]``: the index-reduced multiplier of the final state (one extra pass per
call). The velocity multiplier M of the last step is a poor estimate of the instantaneous P here:
P(t) carries the stiff modes' oscillation at 2 Omega_j, which a step of h omega_max of order 1
samples, not resolves, so M can be off the index-reduced value by a sizeable fraction of it.
The work integral still uses the steps' M (trapezoidal rule).

Status codes as in ``rattle``: 0 ok, 1 no real position multiplier, 2 non-finite values.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from coarsen.engine.kernels.rattle import NO_REAL_ROOT, NOT_FINITE, OK, N_OUT  # noqa: F401
from coarsen.engine.kernels.rattle import ZERO_SUMS, accumulate, store

_FM = {"reassoc", "contract", "nsz"}



@nb.njit(fastmath=_FM, inline="always")
def _targets(t, c0, n):
    if n == 0.0:
        return c0, 0.0
    return c0 * t ** n, n * c0 * t ** (n - 1.0)


@nb.njit(fastmath=_FM)
def _coefficients(k3, k5, q5, h, cs, sn, ws, c1, f1, kk, r5):
    """Per-mode coefficients of one step: the exact flow of the free oscillator a'' = -k^5 a
    over h, the kick directions and the weights of the velocity equation."""
    hh = 0.5 * h
    for j in range(k3.size):
        om2 = k5[j]
        if om2 > 0.0:
            om = np.sqrt(om2)
            th = om * h
            c = np.cos(th)
            s = np.sin(th) / om
        else:
            c = 1.0
            s = h
        cs[j] = c
        sn[j] = s
        ws[j] = om2 * s            # v(h) = -ws a + cs v for the free flow
        c1[j] = hh * s * k3[j]
        f1[j] = hh * c * k3[j]
        kk[j] = hh * k3[j]
        r5[j] = q5[j]


@nb.njit(fastmath=_FM)
def _update(a, v, cs, sn, ws, c1, f1, kk, lam, mu):
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        an = cs[j] * aj + sn[j] * vj - lam * c1[j] * aj
        a[j] = an
        v[j] = cs[j] * vj - ws[j] * aj - lam * f1[j] * aj - mu * kk[j] * an


@nb.njit(fastmath=_FM)
def _step_sums(a, v, cs, sn, ws, c1, f1, kk, q2, r5, lam, mu, pending, sums):
    """One pass: finish the pending step (multipliers lam, mu) and take the nine sums."""
    acc = ZERO_SUMS
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        if pending:
            an = cs[j] * aj + sn[j] * vj - lam * c1[j] * aj
            vj = cs[j] * vj - ws[j] * aj - lam * f1[j] * aj - mu * kk[j] * an
            aj = an
            a[j] = aj
            v[j] = vj
        b = cs[j] * aj + sn[j] * vj
        c = c1[j] * aj
        e = cs[j] * vj - ws[j] * aj
        f = f1[j] * aj
        acc = accumulate(acc, q2[j], r5[j], b, c, e, f)
    store(acc, sums)


@nb.njit
def _multipliers(sums, h, C, Cp, out):
    """Bounded root L of the quadratic and M of the linear equation (as in ``rattle``); here
    they are the kick strengths relative to P_ref."""
    A = sums[0]
    B = sums[1]
    D = sums[2] - C
    disc = B * B - A * D
    if not (disc >= 0.0):
        out[5] = disc
        return NO_REAL_ROOT, 0.0, 0.0
    root = np.sqrt(disc)
    if B >= 0.0:
        lam = D / (B + root)
    else:
        lam = D / (B - root)
    num = sums[3] - lam * sums[4] + lam * lam * sums[5] - 0.5 * Cp
    den = 0.5 * h * (sums[6] - 2.0 * lam * sums[7] + lam * lam * sums[8])
    mu = num / den
    if not (np.isfinite(lam) and np.isfinite(mu)):
        return NOT_FINITE, lam, mu
    return OK, lam, mu


@nb.njit(fastmath=_FM)
def _p_index_reduced(a, v, k3, k5, q2, q5, t, c0, n):
    """P = (sum q2 v^2 - sum w k^7 a^2 - C''/2) / sum w k^5 a^2 (diagnostics.multiplier_index_reduced)."""
    s_vv = 0.0
    s_7 = 0.0
    s_5 = 0.0
    for j in range(a.size):
        a2 = a[j] * a[j]
        s_vv += q2[j] * v[j] * v[j]
        s_7 += q5[j] * (k5[j] / k3[j]) * a2
        s_5 += q5[j] * a2
    cpp = 0.0
    if n != 0.0 and n != 1.0:
        cpp = n * (n - 1.0) * c0 * t ** (n - 2.0)
    return (s_vv - s_7 - 0.5 * cpp) / s_5


@nb.njit
def _run(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    N = a.size
    cs = np.empty(N)
    sn = np.empty(N)
    ws = np.empty(N)
    c1 = np.empty(N)
    f1 = np.empty(N)
    kk = np.empty(N)
    r5 = np.empty(N)
    sums = np.empty(9)
    _coefficients(k3, k5, q5, h, cs, sn, ws, c1, f1, kk, r5)
    lam = 0.0
    mu = 0.0
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    status = OK
    done = 0
    pending = False
    for s in range(nsteps):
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
        P = mu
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
    out[3] = lam
    out[4] = work


@nb.njit(cache=True)
def advance(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Impulse-type trigonometric RATTLE (P_ref = 0, no filter); contract of ``rattle.advance``."""
    _run(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out)


@nb.njit(fastmath=_FM)
def _pass2(a, v, cp, cn, q2, lam, mu, pending, sums):
    """As ``_step_sums`` with the pending substep's coefficients ``cp`` and the next one's ``cn``
    (rows cs, sn, ws, c1, f1, kk, r5)."""
    acc = ZERO_SUMS
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        if pending:
            an = cp[0, j] * aj + cp[1, j] * vj - lam * cp[3, j] * aj
            vj = cp[0, j] * vj - cp[2, j] * aj - lam * cp[4, j] * aj - mu * cp[5, j] * an
            aj = an
            a[j] = aj
            v[j] = vj
        b = cn[0, j] * aj + cn[1, j] * vj
        c = cn[3, j] * aj
        e = cn[0, j] * vj - cn[2, j] * aj
        f = cn[4, j] * aj
        acc = accumulate(acc, q2[j], cn[6, j], b, c, e, f)
    store(acc, sums)


@nb.njit
def _coef_set(k3, k5, q5, h):
    N = k3.size
    cset = np.empty((7, N))
    _coefficients(k3, k5, q5, h, cset[0], cset[1], cset[2], cset[3], cset[4], cset[5], cset[6])
    return cset


@nb.njit(cache=True)
def advance_composed(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Suzuki's 5-stage 4th-order composition of the impulse-type step (``advance``): g = (p, p,
    1 - 4p, p, p), p = 1 / (4 - 4^(1/3)); contract of ``rattle.advance``. The free oscillators
    are still exact; the resonance condition applies to the substeps (|1 - 4p| h = 0.658 h).
    P in ``out[2]`` is the index-reduced multiplier of the final state (as in ``compose``)."""
    p = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
    gam = np.array([p, p, 1.0 - 4.0 * p, p, p])
    cA = _coef_set(k3, k5, q5, p * h)
    cB = _coef_set(k3, k5, q5, (1.0 - 4.0 * p) * h)
    sums = np.empty(9)
    lam = 0.0
    mu = 0.0
    prevB = False
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    status = OK
    done = 0
    pending = False
    t_fail = 0.0
    for s in range(nsteps):
        t = t_start + s * h
        for i in range(5):
            hs = gam[i] * h
            t = t + hs
            if i == 4:
                t = t_start + (s + 1) * h
            C, Cp = _targets(t, c0, n)
            isB = i == 2
            cp = cB if prevB else cA
            cn = cB if isB else cA
            _pass2(a, v, cp, cn, q2, lam, mu, pending, sums)
            st, new_lam, new_mu = _multipliers(sums, hs, C, Cp, out)
            if st != OK:
                status = st
                t_fail = t
                pending = False
                break
            lam = new_lam
            mu = new_mu
            prevB = isB
            pending = True
            work += 0.25 * hs * (P_prev * Cp_prev + mu * Cp)
            P_prev = mu
            Cp_prev = Cp
        if status != OK:
            out[6] = t_fail
            break
        done = s + 1
    if pending:
        cp = cB if prevB else cA
        _update(a, v, cp[0], cp[1], cp[2], cp[3], cp[4], cp[5], lam, mu)
    if done > 0:
        P_prev = _p_index_reduced(a, v, k3, k5, q2, q5, t_start + done * h, c0, n)
    out[0] = status
    out[1] = done
    out[2] = P_prev
    out[3] = lam
    out[4] = work
