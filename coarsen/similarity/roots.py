"""The contact radius of a sphere: a root search on the slope-matching residual.

What: for a sphere of scaled radius ``alpha`` the contact radius ``xi_c`` is the one for which
the sheet leaves the paraboloid with continuous height and slope. :class:`~.unit.ContactProblem`
gives, for a trial ``xi_c``, the ``alpha(xi_c) = 1/mu`` for which it is the contact radius; the
root of ``log alpha(xi_c) - log alpha`` (smooth and nearly linear in ``log xi_c``, slope ~ 2) is
found here.

How and why: on a grid fixed in ``u = xi/xi_c`` the kernels are computed once
(:class:`~.unit.UnitKernels`), so each trial is one rescaling and one LU. Secant iteration from
the asymptotic guess :func:`contact_guess`, with a bracketed Brent fallback. A discrete grid can
have an isolated, very sharp resonance (a pole of ``alpha(xi_c)``; seen at alpha = 150 on the
coarser check grid) that a bracketing method would return as a "root": the residual at the
result is checked and, if it is not small, the search is repeated on a grid with one more panel
(which moves the resonance).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from .errors import SimilarityError
from .layout import Resolution, count_panels
from .unit import ContactProblem, unit_for

__all__ = ["alpha_of", "contact_guess", "contact_root"]


def contact_guess(alpha: float) -> float:
    """Asymptotic estimate of ``xi_c``: ``H'_p(0) alpha (1 + alpha/3)`` capped by ``sqrt(3 alpha)``.

    Small alpha: the sheet leaves the sphere where its slope matches the point-impactor cone,
    ``xi_c ~ H'_p(0) alpha`` (``H'_p(0) ~ 0.8655``); large alpha: Wagner, ``sqrt(3 alpha)``.
    Only used to start the search.
    """
    return min(0.8655 * alpha * (1 + alpha / 3), math.sqrt(3 * alpha))


def alpha_of(prob: ContactProblem) -> float:
    """The alpha for which ``prob.xc`` is the contact radius (both contact conditions hold)."""
    return 1.0 / prob.mu if prob.mu > 0 else float("inf")


def _bracketed_root(residual, a, b, xtol, alpha):
    """Brent's method after growing ``[a, b]`` until the residual changes sign."""
    ra, rb = residual(a), residual(b)
    k = 0
    while ra * rb > 0 and k < 8:
        if ra > 0:  # both alphas too large -> smaller xi_c
            b, rb = a, ra
            a = a - 0.2
            ra = residual(a)
        else:
            a, ra = b, rb
            b = b + 0.1
            rb = residual(b)
        k += 1
    if not (np.isfinite(ra) and np.isfinite(rb)) or ra * rb > 0:
        raise SimilarityError(f"contact root search failed for alpha={alpha!r}: no sign change "
                              f"of the slope residual for xi_c in [{math.exp(a):.4g}, "
                              f"{math.exp(b):.4g}]")
    return optimize.brentq(residual, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=60)


def _secant_root(residual, x1, f1, x2, xtol, lo, hi, maxit=12):
    """Secant iteration on a smooth, nearly linear residual; ``None`` if it leaves [lo, hi]."""
    f2 = residual(x2)
    for _ in range(maxit):
        if not (np.isfinite(f1) and np.isfinite(f2)) or f2 == f1:
            return None if f2 != 0 else x2
        x3 = x2 - f2 * (x2 - x1) / (f2 - f1)
        if not (lo <= x3 <= hi):
            return None
        x1, f1, x2 = x2, f2, x3
        if abs(x2 - x1) < xtol:
            return x2
        f2 = residual(x2)
    return None


def contact_root(alpha: float, res: Resolution, lx0: float, lo: float, hi: float, xtol: float,
                 npan: int = None):
    """Root in ``log xi_c`` of the slope residual on one grid (fixed in ``u = xi/xi_c0``).

    Parameters
    ----------
    alpha : float
        Scaled sphere radius (> 0).
    res : Resolution
    lx0 : float
        Start, ``log xi_c0``; the grid is built for ``xi_c0``.
    lo, hi : float
        Bounds of the search in ``log xi_c``.
    xtol : float
        Tolerance on ``log xi_c``.
    npan : int, optional
        Regular panels (default: what ``xi_c0`` needs).

    Returns
    -------
    (lx, ContactProblem)
        The root and the problem solved there.

    Raises
    ------
    SimilarityError
        No sign change, or a residual that does not vanish at the result on three grids.
    """
    npan = npan or count_panels(math.exp(lx0), res)
    for attempt in range(3):
        unit = unit_for(math.exp(lx0), npan + attempt, res)
        last = {}

        def residual(lx):
            prob = ContactProblem(math.exp(lx), 0, res, unit=unit)
            last.clear()  # keep only the latest problem (dense matrices are large)
            a = alpha_of(prob)
            f = math.log(a / alpha) if np.isfinite(a) and a > 0 else 50.0
            last[lx] = (prob, f)
            return f

        f0 = residual(lx0)
        lx = _secant_root(residual, lx0, f0, lx0 - f0 / 2.0, xtol, lo, hi)
        if lx is None:
            try:
                lx = _bracketed_root(residual, max(lo, lx0 - 0.05), min(hi, lx0 + 0.05), xtol,
                                     alpha)
            except SimilarityError:
                if attempt == 2:
                    raise
                continue
        if lx not in last:
            residual(lx)
        prob, f = last[lx]
        if abs(f) < 1e-7:
            return lx, prob
    raise SimilarityError(f"contact root search failed for alpha={alpha!r}: the slope residual "
                          f"does not vanish at xi_c = {math.exp(lx):.6g} (a resonance of the "
                          f"discrete problem); try another resolution")
