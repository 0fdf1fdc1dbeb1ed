"""RATTLE and trigonometric RATTLE for the resolved band coupled to an averaged (adiabatic) out-band.

The modes above the resolved band are stable, nearly free oscillators a_k'' = -Omega_k^2 a_k with
Omega_k^2 = k^5 + P k^3 and P slowly varying on their time scale. Their action
J_k = (a_k'^2 + Omega_k^2 a_k^2) / (2 Omega_k) is an adiabatic invariant, so their phase-averaged
share of the constraint is

    S(P) = sum_out w k^2 <a^2> = sum_out w k^2 J_k / Omega_k(P)
         = sum_m P^m s_m,   s_m = binom(-1/2, m) sum_out w k^2 J_k k^(-5/2 - 2m)

(the series converges for |P| < min k_out^2; ``coarsen.remesh`` stores the moments s_m for
m >= 1, scaled by K^(2m), and the P^0 part inside the band's share deficit D = C - s_0, see
``_target``). The band then obeys (A2) with the effective target C_band(t) = C(t) - S(Pbar(t)),
where Pbar is P
low-pass filtered over a time tau (a few periods of the band's stiffest mode): the out-band
responds adiabatically to the slow part of P; feeding it the raw multiplier would give P a
spurious fast dynamics of its own. dC_band/dt = C'(t) - S'(Pbar) (P - Pbar) / tau.

``advance_band`` is ``coarsen.engine.kernels.rattle.advance`` (same fused single pass, same closed-form
multipliers, same status codes) with that per-step target. With all moments 0 it is a band with
a frozen out-band share C - D; with D = C as well it is the engine's RATTLE step for step.
``advance_band_trig`` is the same with ``coarsen.engine.kernels.trig``'s step (the free flow exact);
without an out-band it is ``trig.advance`` step for step.

out = [status, steps done, P at the end, L of the last step, work int (P/2) C_band' dt,
       discriminant (on failure), t of failure, Pbar at the end, int P dt,
       int (int P dt') dt, M of the last step, C_band' at the last step] (the integrals over
       the call, from its start; the double one drives the frozen modes below the band,
       ``coarsen.remesh.reservoir``; the last two are what the next call continues from)
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from coarsen.engine.kernels.rattle import OK
from coarsen.engine.kernels.rattle import _multipliers  # the same closed-form multipliers
from coarsen.engine.kernels.rattle import _step_sums as _sums  # the same fused pass
from coarsen.engine.kernels.trig import _coefficients as _trig_coefficients
from coarsen.engine.kernels.trig import _multipliers as _trig_multipliers
from coarsen.engine.kernels.trig import _pass2 as _trig_pass2
from coarsen.engine.kernels.trig import _step_sums as _trig_step_sums
from coarsen.engine.kernels.trig import _update as _trig_update

N_OUT = 12  # the layout above: slots.BandOut


@nb.njit
def _share(smom, P):
    """S(P) = sum_m s_m P^m and dS/dP (Horner)."""
    m = smom.size
    s = 0.0
    d = 0.0
    for i in range(m - 1, -1, -1):
        d = d * P + s
        s = s * P + smom[i]
    return s, d


share = _share.py_func
"""``_share`` for callers in Python: the same float64 operations in the same order (the kernels
use no fastmath here), so the same bits, without a compiled entry point to load."""


@nb.njit
def _target(t, target, smom, Pbar, Pin):
    """C_band(t) = D + c0 (t^n - t_ref^n) - dS(Pbar) and its rate C'(t) - S'(Pbar) (Pin - Pbar) / tau.

    ``target`` = [c0, n, D, t_ref, scale, tau] (``TARGET_FIELDS``): D = C(t_ref) - S(0) is the
    band's share deficit, carried as a number of its own (for n = 0 it is the band's target
    exactly; never C - S, which at late times is the difference of two numbers equal to 40
    digits); dS(P) = S(P) - S(0) = sum_{m >= 1} smom_m (P / scale)^m, the moments scaled by
    scale = K^2 of the band top so that none overflows when k ~ 1e-40 (smom[0] is 0)."""
    c0 = target[0]
    n = target[1]
    C = target[2]
    scale = target[4]
    tau = target[5]
    if n == 0.0:
        Cp = 0.0
    else:
        C += c0 * (t ** n - target[3] ** n)
        Cp = n * c0 * t ** (n - 1.0)
    S0, S1 = _share(smom, Pbar / scale)
    C -= S0
    if tau > 0.0:
        Cp -= S1 / scale * (Pin - Pbar) / tau
    return C, Cp


TARGET_FIELDS = ("c0", "n", "deficit", "t_ref", "scale", "tau")
"""The layout of the band kernels' ``target`` array (see ``_target``)."""


@nb.njit(inline="always")
def _report(out, status, done, P, lam, work, Pbar, P_int, P_int2):
    """The band kernels' ``out`` (the layout in the module docstring; out[5], out[6] are
    written where a step fails)."""
    out[0] = status
    out[1] = done
    out[2] = P
    out[3] = lam
    out[4] = work
    out[7] = Pbar
    out[8] = P_int
    out[9] = P_int2


CARRY = 16
"""Length of the band kernels' ``carry`` array (``advance_band``, ``advance_band_trig``)."""


@nb.njit(cache=True)
def advance_band(a, v, k3, k5, q2, q5, h, t_start, nsteps, target, P_start, M_start, Cp_start,
                 Pbar_start, smom, out, carry=None):
    """``nsteps`` RATTLE steps of the band with target C - S(Pbar), in place.

    Same fused single pass and look-ahead as ``rattle.advance``: P at a step time is reported
    as (M_{s-1} + L_s)/2. The filter Pbar is driven by the velocity multiplier M of the last
    step (its O(h) bias is far below the filter's own lag tau).

    A call continues the previous one exactly when given what it left: ``M_start`` = out[10]
    (M of the last step, which drives the filter) and ``Cp_start`` = out[11] (the target's rate
    at the last step, for the work integral); a run cut into calls is then the uninterrupted
    run to rounding. NaN for either (a first call): P_start, and C_band' from P_start.

    ``carry`` (optional, ``CARRY`` floats) makes the cut bit for bit, as in ``rattle.advance``:
    on return [1, steps of the stretch so far, t at its start, the look-ahead's L and M, its
    status, P, C_band' at the last step, work, int P and int int P since the stretch's start,
    the look-ahead's discriminant and time, its filtered P and target rate]; given back with
    carry[0] = 1 the next call goes on from there (t_start, P_start, M_start, Cp_start and
    Pbar_start ignored; ``out``'s integrals count from the stretch's start)."""
    sums = np.empty(9)
    lam = 0.0
    mu = M_start if M_start == M_start else P_start
    P_prev = P_start
    Pbar = Pbar_start
    tau = target[5]
    relax = 1.0 - math.exp(-h / tau) if tau > 0.0 else 1.0
    if Cp_start == Cp_start:
        Cp_prev = Cp_start
    else:
        Cp_prev = _target(t_start, target, smom, Pbar, P_start)[1]
    Cp_cur = Cp_prev
    work = 0.0
    P_int = 0.0
    P_int2 = 0.0
    status = OK
    done = 0
    t0 = t_start
    off = 0
    first = 0
    look = OK
    new_lam = 0.0
    new_mu = 0.0
    Pbar_next = Pbar
    Cp = Cp_cur
    t_next = t_start
    if carry is not None:
        if carry[0] != 0.0:  # go on with the stretch the previous call left
            off = int(carry[1])
            t0 = carry[2]
            lam = carry[3]
            mu = carry[4]
            P_prev = carry[6]
            Cp_prev = carry[7]
            work = carry[8]
            P_int = carry[9]
            P_int2 = carry[10]
            Pbar = carry[13]
            Cp_cur = carry[14]
            first = 1
            if carry[5] != OK:  # its look-ahead step failed: so does this call's first
                status = int(carry[5])
                out[5] = carry[11]
                out[6] = carry[12]
                first = nsteps + 1
    for s in range(first, nsteps + 1):
        t_s = t0 + (off + s) * h
        t_next = t_s + h
        _sums(a, v, k3, k5, q2, q5, h, lam, mu, s > 0, sums)
        Pbar_next = Pbar + relax * (mu - Pbar)
        C, Cp = _target(t_next, target, smom, Pbar_next, mu)
        status, new_lam, new_mu = _multipliers(sums, h, C, Cp, out)
        if s > 0:
            P_s = 0.5 * (mu + new_lam) if status == OK else mu
            Cp_s = Cp_cur
            work += 0.25 * h * (P_prev * Cp_prev + P_s * Cp_s)
            P_int_before = P_int
            P_int += 0.5 * h * (P_prev + P_s)
            P_int2 += 0.5 * h * (P_int_before + P_int)
            P_prev = P_s
            Cp_prev = Cp_s
            done = s
        if s == nsteps:
            look = status
            status = OK
            break
        if status != OK:  # _multipliers wrote the discriminant to out[5]
            out[6] = t_next
            break
        lam = new_lam
        mu = new_mu
        Pbar = Pbar_next
        Cp_cur = Cp
    _report(out, status, done, P_prev, lam, work, Pbar, P_int, P_int2)
    out[10] = mu
    out[11] = Cp_prev
    if carry is not None:
        carry[0] = 1.0
        carry[1] = off + done
        carry[2] = t0
        carry[3] = new_lam
        carry[4] = new_mu
        carry[5] = look
        carry[6] = P_prev
        carry[7] = Cp_prev
        carry[8] = work
        carry[9] = P_int
        carry[10] = P_int2
        carry[11] = out[5]
        carry[12] = t_next
        carry[13] = Pbar_next
        carry[14] = Cp


TRIG_ONE = np.array([1.0])
"""A single stage: the 2nd-order impulse-type trigonometric step itself."""


@nb.njit
def _stage_sets(k3, k5, q5, h, gam):
    """Trigonometric coefficients (rows cs, sn, ws, c1, f1, kk, r5 of ``trig._coefficients``) of
    each distinct stage length gam_i h, and the set each stage uses."""
    ns = gam.size
    which = np.empty(ns, dtype=np.int64)
    uniq = np.empty(ns)
    nu = 0
    for i in range(ns):
        found = -1
        for j in range(nu):
            if uniq[j] == gam[i]:
                found = j
        if found < 0:
            uniq[nu] = gam[i]
            found = nu
            nu += 1
        which[i] = found
    cset = np.empty((nu, 7, k3.size))
    for j in range(nu):
        c = cset[j]
        _trig_coefficients(k3, k5, q5, uniq[j] * h, c[0], c[1], c[2], c[3], c[4], c[5],
                           c[6])
    return cset, which


@nb.njit(cache=True)
def advance_band_trig(a, v, k3, k5, q2, q5, h, t_start, nsteps, target, P_start, M_start,
                      Cp_start, Pbar_start, smom, gam, out, carry=None, pend_a=None, pend_v=None):
    """``nsteps`` steps of the band, each a symmetric composition (stage fractions ``gam``) of
    the trigonometric RATTLE step of ``coarsen.engine.kernels.trig``, with target C - S(Pbar), in place.

    The free flow a'' = -k^5 a is exact, so only the coupling P k^3 a is split: with
    ``gam = TRIG_ONE`` (the engine's ``kernel = "trig"``) its k* error is ~14 times smaller
    than RATTLE's at the same step. A composition (e.g. Suzuki's, coarsen/reference/kernels) is of 4th
    order only for h k^(5/2) -> 0; at the band's steps it did not pay. Pbar is filtered over
    each stage (the exact relaxation over the stage's signed length, driven by the last M, as
    in ``advance_band``: a first-order term, below the second-order one down to
    h K^(5/2) = 0.05, tests/test_remesh.py).

    The contract and ``out`` are those of ``advance_band``: on failure the state is left at the
    last whole step. P in out[2] is the last step's mean kick sum_i gam_i M_i (for one stage:
    M of the last step); out[10] is the last stage's M, out[11] its target rate, which, given
    back as ``M_start``, ``Cp_start``, make a run cut into calls the uninterrupted run to
    rounding for any composition (NaN: P_start, and C_band' from it).

    ``carry`` (``CARRY`` floats) with ``pend_a``, ``pend_v`` (arrays like a) makes the cut bit
    for bit: on return carry = [1, steps of the stretch so far, t at its start, the last stage's
    L and M, its coefficient set, 1, P, C_band' at the last stage, Pbar, work, int P and
    int int P since the stretch's start, P of the last step] and pend_a, pend_v hold (a, a')
    before the last stage's update (which the next step's first pass would apply; the
    returned a, v have it applied by a separate loop, which the compiler may round
    differently). Given back with carry[0] = 1, the next call restarts from pend_a, pend_v
    and the loop's variables (t_start, P_start, M_start, Cp_start, Pbar_start ignored;
    ``out``'s integrals count from the stretch's start)."""
    ns = gam.size
    cset, which = _stage_sets(k3, k5, q5, h, gam)
    relax = np.empty(ns)
    tau = target[5]
    for i in range(ns):
        relax[i] = 1.0 - math.exp(-gam[i] * h / tau) if tau > 0.0 else 1.0
    a_keep = np.empty_like(a) if ns > 1 else a[:0]
    v_keep = np.empty_like(v) if ns > 1 else v[:0]
    sums = np.empty(9)
    lam = 0.0
    # the kick strength (P_ref = 0) drives the filter like RATTLE's M
    mu = M_start if M_start == M_start else P_start
    prev = 0
    pending = False
    P_prev = mu
    P_step = P_start
    Pbar = Pbar_start
    if Cp_start == Cp_start:
        Cp_prev = Cp_start
    else:
        Cp_prev = _target(t_start, target, smom, Pbar, P_start)[1]
    work = 0.0
    P_int = 0.0
    P_int2 = 0.0
    status = OK
    done = 0
    t0 = t_start
    off = 0
    if carry is not None and pend_a is not None and pend_v is not None:
        if carry[0] != 0.0:  # go on with the stretch the previous call left
            off = int(carry[1])
            t0 = carry[2]
            lam = carry[3]
            mu = carry[4]
            prev = int(carry[5])
            pending = carry[6] != 0.0
            P_prev = carry[7]
            Cp_prev = carry[8]
            Pbar = carry[9]
            work = carry[10]
            P_int = carry[11]
            P_int2 = carry[12]
            P_step = carry[13]
            a[:] = pend_a
            v[:] = pend_v
    for s in range(nsteps):
        # what the last whole step left (its last stage pending), kept for a failure in a
        # later stage; with one stage the failing pass has only finished the last whole step
        if ns > 1:
            a_keep[:] = a
            v_keep[:] = v
        keep = (lam, mu, prev, pending, P_prev, Cp_prev, Pbar, work, P_int, P_int2)
        t = t0 + (off + s) * h
        mean = 0.0
        for i in range(ns):
            hs = gam[i] * h
            t = t + hs if i < ns - 1 else t0 + (off + s + 1) * h
            Pbar_next = Pbar + relax[i] * (mu - Pbar)
            C, Cp = _target(t, target, smom, Pbar_next, mu)
            if ns == 1:  # one coefficient set, the pending update's and the next step's:
                # trig's own pass on its rows, 7 coefficient loads a mode where the two-set
                # pass makes 12 (analysis/benchmarks/bench_kernel.py times the two)
                c = cset[0]
                _trig_step_sums(a, v, c[0], c[1], c[2], c[3], c[4], c[5], q2, c[6], lam, mu,
                                pending, sums)
            else:
                _trig_pass2(a, v, cset[prev], cset[which[i]], q2, lam, mu, pending, sums)
            status, new_lam, new_mu = _trig_multipliers(sums, hs, C, Cp, out)
            if status != OK:
                out[6] = t
                break
            lam = new_lam
            mu = new_mu
            prev = which[i]
            pending = True
            Pbar = Pbar_next
            work += 0.25 * hs * (P_prev * Cp_prev + mu * Cp)
            P_int_before = P_int
            P_int += 0.5 * hs * (P_prev + mu)
            P_int2 += 0.5 * hs * (P_int_before + P_int)
            P_prev = mu
            Cp_prev = Cp
            mean += gam[i] * mu
        if status != OK:
            if ns > 1:
                a[:] = a_keep
                v[:] = v_keep
                lam, mu, prev, pending, P_prev, Cp_prev, Pbar, work, P_int, P_int2 = keep
            else:
                pending = False  # the failing pass applied the last step's update
            break
        P_step = mean
        done = s + 1
    if carry is not None and pend_a is not None and pend_v is not None:
        pend_a[:] = a
        pend_v[:] = v
        carry[0] = 1.0
        carry[1] = off + done
        carry[2] = t0
        carry[3] = lam
        carry[4] = mu
        carry[5] = prev
        carry[6] = 1.0 if pending else 0.0
        carry[7] = P_prev
        carry[8] = Cp_prev
        carry[9] = Pbar
        carry[10] = work
        carry[11] = P_int
        carry[12] = P_int2
        carry[13] = P_step
    if pending:
        c = cset[prev]
        _trig_update(a, v, c[0], c[1], c[2], c[3], c[4], c[5], lam, mu)
    _report(out, status, done, P_step, lam, work, Pbar, P_int, P_int2)
    out[10] = mu
    out[11] = Cp_prev
