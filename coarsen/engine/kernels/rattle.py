"""RATTLE for the constrained mode system (A1)-(A2), with closed-form multipliers.

The system is a mechanical one: mode j has mass w_j/k_j, stiffness w_j k_j^4 and the constraint
g(a) = sum_j w_j k_j^2 a_j^2 - C(t) = 0 with force -P w_j k_j^2 a_j, so that
a_j'' = -k_j^5 a_j - P k_j^3 a_j. One RATTLE step of size h (velocity v = a'):

    v+ = v - (h/2) (k^5 a + L k^3 a)            L: position multiplier
    a' = a + h v+                               chosen so that g(a', t + h) = 0
    v' = v+ - (h/2) (k^5 a' + M k^3 a')         M: velocity multiplier, chosen so that
                                                sum w k^2 a' v' = C'(t + h) / 2

a' = b - L c is linear in L, so g(a') = 0 is the quadratic  A L^2 - 2 B L + D = 0  with
A = sum q2 c^2, B = sum q2 b c, D = sum q2 b^2 - C (q2 = w k^2). Of its two roots we take the one
that stays bounded as h -> 0, L = D / (B + sign(B) sqrt(B^2 - A D)): it tends to P, while the
other grows like 2B/A ~ h^-2 and would reflect the amplitudes through the constraint surface.
This form also avoids cancellation. A negative discriminant B^2 - A D means no real multiplier
satisfies the constraint at this step size: the step fails with the discriminant reported.
The velocity multiplier solves a linear equation. Each multiplier alone is an O(h)-biased
estimate of P (L leans forward in time, M backward); the engine reports P at a step time as
(M of the step before + L of the step after) / 2, which is O(h^2) by the method's symmetry.

Step size. The free modes are oscillators with omega_j^2 = k_j (k_j^4 + P k_j^2). Stoermer-Verlet
(RATTLE's unconstrained core) is linearly stable for h omega < 2 and its phase error per period
is about (h omega)^2 / 24, so the bound on h omega_max sets both stability and the phase accuracy
of the stiffest mode. The engine's default is h omega_max = 0.35 (see ``DEFAULT_H_OMEGA``).

Speed. All nine sums that fix L and M are quadratic in the (a, v) of the *start* of the step,
so a step needs a single pass over the modes: that pass first finishes the previous step's
update (with the previous L, M), then accumulates the nine sums for the next one. A call of
``nsteps`` steps makes nsteps + 1 passes (the last one also gives the look-ahead L for P at the
end) and always returns the arrays fully updated.
``advance_plain`` is the straightforward three-pass version kept as a reference.

Status codes written to ``out[0]``: 0 ok, 1 no real position multiplier, 2 non-finite values.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from coarsen.engine.kernels.steps import DEFAULT_H_OMEGA, MAX_H_OMEGA  # noqa: F401  (re-exported)

OK, NO_REAL_ROOT, NOT_FINITE = 0, 1, 2
N_OUT = 8  # out = [status, steps_done, P, L, work, discriminant, t_fail, int P dt]: slots.FixedOut

_FM = {"reassoc", "contract", "nsz"}  # vectorise the sums; keep NaN/Inf semantics for checks

@nb.njit(fastmath=_FM, inline="always")
def _targets(t, c0, n):
    if n == 0.0:
        return c0, 0.0
    return c0 * t ** n, n * c0 * t ** (n - 1.0)


ZERO_SUMS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""The nine sums that fix a step's multipliers, before the pass: with (b, c, e, f) the
unconstrained position and velocity of a mode and their constraint-force coefficients,
sum q2 (c c, b c, b b, b e, b f + c e, c f) and sum q5 (b b, b c, c c)."""


@nb.njit(fastmath=_FM, inline="always")
def accumulate(acc, q2j, q5j, b, c, e, f):
    """One mode's terms added to the nine sums (shared by every fused RATTLE-type pass)."""
    s_cc, s_bc, s_bb, s_be, s_x, s_cf, r_bb, r_bc, r_cc = acc
    qb = q2j * b
    qc = q2j * c
    rb = q5j * b
    return (s_cc + qc * c, s_bc + qb * c, s_bb + qb * b, s_be + qb * e, s_x + (qb * f + qc * e),
            s_cf + qc * f, r_bb + rb * b, r_bc + rb * c, r_cc + q5j * c * c)


@nb.njit(inline="always")
def store(acc, sums):
    for i in range(9):
        sums[i] = acc[i]


@nb.njit(fastmath=_FM)
def _step_sums(a, v, k3, k5, q2, q5, h, lam, mu, pending, sums):
    """One pass: optionally finish the pending step, then the nine sums of the next one."""
    g = 0.5 * h * h
    hh = 0.5 * h
    acc = ZERO_SUMS
    for j in range(a.size):
        aj = a[j]
        vj = v[j]
        s = 1.0 - g * k5[j]
        if pending:
            b = aj * s + h * vj
            c = g * k3[j] * aj
            e = vj - hh * k5[j] * (aj + b)
            f = hh * k3[j] * aj * s
            aj = b - lam * c
            vj = e - lam * f - hh * mu * k3[j] * aj
            a[j] = aj
            v[j] = vj
        b = aj * s + h * vj
        c = g * k3[j] * aj
        e = vj - hh * k5[j] * (aj + b)
        f = hh * k3[j] * aj * s
        acc = accumulate(acc, q2[j], q5[j], b, c, e, f)
    store(acc, sums)


@nb.njit
def _multipliers(sums, h, C, Cp, out):
    """Closed-form L (quadratic, bounded root) and M (linear) from the nine sums."""
    A = sums[0]
    B = sums[1]
    D = sums[2] - C
    disc = B * B - A * D
    if not np.isfinite(disc):
        return NOT_FINITE, 0.0, 0.0
    if disc < 0.0:
        out[5] = disc
        return NO_REAL_ROOT, 0.0, 0.0
    root = np.sqrt(disc)
    lam = D / (B + root) if B >= 0.0 else D / (B - root)
    num = sums[3] - lam * sums[4] + lam * lam * sums[5] - 0.5 * Cp
    den = 0.5 * h * (sums[6] - 2.0 * lam * sums[7] + lam * lam * sums[8])
    mu = num / den
    if not (np.isfinite(lam) and np.isfinite(mu)):
        return NOT_FINITE, lam, mu
    return OK, lam, mu


CARRY = 12
"""Length of the ``carry`` array of ``advance`` (layout in ``advance``'s docstring)."""


@nb.njit(cache=True)
def advance(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out, carry=None):
    """Take ``nsteps`` RATTLE steps of size h from t_start, in place (fused single-pass form).

    ``P_start`` is P at t_start. On return ``out`` = [status, steps done, P at the end, L of
    the look-ahead step, work int (P/2) C' dt over the steps done (trapezoidal rule), the
    discriminant (on failure), t of failure, int P dt] and (a, v) hold the state after the last
    successful step. P at a step time t_s is reported as (M_{s-1} + L_s)/2, the symmetric
    combination that is second-order accurate (each multiplier alone is biased by O(h)).

    ``carry`` (optional, ``CARRY`` floats) cuts one stretch of steps into several calls with
    the numbers of a single call, bit for bit. On return it holds what the loop would carry
    into its next step: [1, steps of the stretch so far, t at its start, the look-ahead's L and
    M, its status, P, C' at the last step, work and int P since the stretch's start, the
    look-ahead's discriminant and time]. Given back with carry[0] = 1, the next call skips the
    fresh pass that starts a call (its sums come from (a, a') read back from memory, and the
    compiler may round them differently from the same sums of the fused pass) and goes on with
    the look-ahead's multipliers; t_start and P_start are then ignored, and ``out``'s integrals
    count from the stretch's start. carry[0] = 0: a fresh call, the same as no carry.
    """
    sums = np.empty(9)
    lam = 0.0
    mu = 0.0
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    P_int = 0.0
    status = OK
    done = 0
    t0 = t_start
    off = 0
    first = 0
    look = OK
    new_lam = 0.0
    new_mu = 0.0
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
            first = 1
            if carry[5] != OK:  # its look-ahead step failed: so does this call's first
                status = int(carry[5])
                out[5] = carry[10]
                out[6] = carry[11]
                first = nsteps + 1
    for s in range(first, nsteps + 1):
        t_s = t0 + (off + s) * h
        t_next = t_s + h
        # finishes step s-1 (if any) and prepares step s
        _step_sums(a, v, k3, k5, q2, q5, h, lam, mu, s > 0, sums)
        C, Cp = _targets(t_next, c0, n)
        status, new_lam, new_mu = _multipliers(sums, h, C, Cp, out)
        if s > 0:
            P_s = 0.5 * (mu + new_lam) if status == OK else mu
            Cp_s = _targets(t_s, c0, n)[1]
            work += 0.25 * h * (P_prev * Cp_prev + P_s * Cp_s)
            P_int += 0.5 * h * (P_prev + P_s)
            P_prev = P_s
            Cp_prev = Cp_s
            done = s
        if s == nsteps:
            look = status
            status = OK  # the look-ahead only serves P at the end; the next call will retry
            break
        if status != OK:
            out[6] = t_next
            break
        lam = new_lam
        mu = new_mu
    out[0] = status
    out[1] = done
    out[2] = P_prev
    out[3] = lam
    out[4] = work
    out[7] = P_int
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
        carry[10] = out[5]
        carry[11] = t_next


@nb.njit(fastmath=_FM, cache=True)
def advance_plain(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
    """Same contract as ``advance``; three passes per step, as one would first write it.
    (Reference only: on a non-finite velocity multiplier the arrays are left mid-step.)"""
    g = 0.5 * h * h
    hh = 0.5 * h
    P_prev = P_start
    Cp_prev = _targets(t_start, c0, n)[1]
    work = 0.0
    P_int = 0.0
    status = OK
    done = 0
    lam = 0.0
    mu = 0.0
    N = a.size
    for s in range(nsteps + 1):
        t_s = t_start + s * h
        t_next = t_s + h
        C, Cp = _targets(t_next, c0, n)
        A = 0.0
        B = 0.0
        D = 0.0
        for j in range(N):  # unconstrained drift-kick and the quadratic's coefficients
            b = a[j] + h * v[j] - g * k5[j] * a[j]
            c = g * k3[j] * a[j]
            A += q2[j] * c * c
            B += q2[j] * b * c
            D += q2[j] * b * b
        D -= C
        disc = B * B - A * D
        ok = disc >= 0.0
        new_lam = 0.0
        if ok:
            root = np.sqrt(disc)
            new_lam = D / (B + root) if B >= 0.0 else D / (B - root)
            ok = np.isfinite(new_lam)
        if s > 0:
            P_s = 0.5 * (mu + new_lam) if ok else mu
            Cp_s = _targets(t_s, c0, n)[1]
            work += 0.25 * h * (P_prev * Cp_prev + P_s * Cp_s)
            P_int += 0.5 * h * (P_prev + P_s)
            P_prev = P_s
            Cp_prev = Cp_s
            done = s
        if s == nsteps:
            break
        if not ok:
            status = NO_REAL_ROOT if disc < 0.0 else NOT_FINITE
            out[5] = disc
            out[6] = t_next
            break
        lam = new_lam
        num = 0.0
        den = 0.0
        for j in range(N):  # positions, half-kicked velocities, the linear equation for M
            vh = v[j] - hh * (k5[j] + lam * k3[j]) * a[j]
            an = a[j] + h * vh
            u = vh - hh * k5[j] * an
            a[j] = an
            v[j] = u
            num += q2[j] * an * u
            den += q5[j] * an * an
        mu = (num - 0.5 * Cp) / (hh * den)
        if not np.isfinite(mu):
            status = NOT_FINITE
            out[6] = t_next
            done = s  # arrays are past the last good state; report where it broke
            break
        for j in range(N):
            v[j] -= hh * mu * k3[j] * a[j]
    out[0] = status
    out[1] = done
    out[2] = P_prev
    out[3] = lam
    out[4] = work
    out[7] = P_int
