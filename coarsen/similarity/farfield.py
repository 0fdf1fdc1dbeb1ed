"""The far field of the similarity solution: wave energy, envelope and the retraction integral.

What: the edge retraction ``R = (1/2) int_{xi_c}^inf H'^2`` (:func:`retraction`) needs the
waves that the absorbing layer removes; this module measures them where they are still undamped
and puts them back.

Why it is done this way: WKB gives ``H_osc ~ C xi^-13/2 cos(xi^4/16 + ...)`` (energy conservation
along rays ``xi ~ t^(1/4)``), so ``E = <H'_osc^2> xi^7`` is constant across the wave zone. It is
measured just inside the layer start ``xi_s`` by a phase fit (:func:`oscillation_energy`: a
smooth polynomial plus ``a cos(xi^4/16) + b sin(xi^4/16)`` with slowly varying ``a, b``, not a
windowed mean square of ``H'`` minus a polynomial, which fluctuates with the phase; ``E``'s
constancy across the wave zone is the check). The radiated part of ``int H'^2`` beyond ``xi_s``
is then ``E xi_s^-6 / 6`` plus the end-point terms of the cut integral. In the layer only the smooth part of ``H'`` is
integrated (a polynomial through the fitted smooth part inside and ``H'`` beyond the layer); the
multipole tail covers ``xi > L``. At large alpha the waves carry most of ``R`` (Wagner's splash
energy, radiated as tension waves: docs/similarity_large_alpha.md).
:func:`envelope_fit` turns the wave energies of four windows into ``C`` and the exponent.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as npleg

__all__ = ["envelope_fit", "local_wave_energy", "oscillation_energy", "retraction", "wave_window"]


def wave_window(xs: float, xc: float) -> float:
    """Width of the fitting window just inside ``xs``: 12 local wavelengths, at most half the
    wave zone ``(xc, xs)`` and ``xs / 10`` (so the WKB form holds across it)."""
    return min(12 * 8 * np.pi / xs ** 3, 0.5 * (xs - xc), 0.1 * xs)


def oscillation_energy(x, w, Hp, xs, xc=0.0, deg_s=4, deg_w=2, smooth=False):
    """``E = <H'_osc^2> xi^7`` just inside ``xs`` (WKB: constant), from a phase fit.

    On a window of :func:`wave_window` width, ``H'`` is fitted (weighted least squares) by a
    polynomial (smooth part) plus ``a(xi) cos(xi^4/16) + b(xi) sin(xi^4/16)`` with slowly varying
    polynomial amplitudes ``a, b`` (the WKB phase is ``int kappa = xi^4/16``; its slow
    corrections go into ``a, b``). ``E = (a^2 + b^2) xi^7 / 2`` at the window centre.

    Parameters
    ----------
    x, w, Hp : ndarray
        Nodes, weights and ``H'`` there.
    xs, xc : float
        Window end (the layer start) and contact radius.
    deg_s, deg_w : int
        Degrees of the smooth part and of the wave amplitudes.
    smooth : bool
        Also return the window nodes, the fitted smooth part of ``H'`` there and the end-point
        terms of ``int_xs^inf H'^2`` that the average ``E xs^-6 / 6`` misses (the direct
        integral stops at an arbitrary phase: ``O(E xs^-7 / kappa)``).

    Returns
    -------
    float, or (float, ndarray, ndarray, float) with ``smooth``
    """
    ext = wave_window(xs, xc)
    a, b = xs - ext, xs
    sel = (x > a) & (x < b)
    xw, hw, ww = x[sel], Hp[sel], w[sel]
    if len(xw) < 2 * (deg_s + 2 * deg_w + 3):
        return (float("nan"), xw, np.zeros(0), 0.0) if smooth else float("nan")
    c = 0.5 * (a + b)
    t = (xw - c) / (0.5 * (b - a))
    P = npleg.legvander(t, deg_s)
    Q = npleg.legvander(t, deg_w)
    ph = xw ** 4 / 16.0
    V = np.hstack([P, Q * np.cos(ph)[:, None], Q * np.sin(ph)[:, None]])
    sw = np.sqrt(ww)
    cf, *_ = np.linalg.lstsq(V * sw[:, None], hw * sw, rcond=None)
    k, m = deg_s + 1, deg_w + 1
    ac, bc = npleg.legval(0.0, cf[k:k + m]), npleg.legval(0.0, cf[k + m:k + 2 * m])
    E = float(0.5 * (ac * ac + bc * bc) * c ** 7)
    if not smooth:
        return E
    # end-point terms of int_xs^inf H'^2 (one integration by parts, phase phi' = kappa):
    # oscillatory self term and smooth x oscillatory cross term, from the fit at t = 1 (xi = xs)
    ae, be = npleg.legval(1.0, cf[k:k + m]), npleg.legval(1.0, cf[k + m:k + 2 * m])
    se = npleg.legval(1.0, cf[:k])
    phe, kap = xs ** 4 / 16.0, xs ** 3 / 4.0
    endpoint = ((-(ae * ae - be * be) / 2 * math.sin(2 * phe) + ae * be * math.cos(2 * phe))
                / (2 * kap) + 2 * se * (-ae * math.sin(phe) + be * math.cos(phe)) / kap)
    return E, xw, P @ cf[:k], float(endpoint)


def local_wave_energy(x, w, Hp, centres, n_waves: float = 4.0) -> np.ndarray:
    """``<H'_osc^2> xi^7`` at each of ``centres`` from a phase fit over ``n_waves`` local
    wavelengths (cubic smooth part, quadratic wave amplitudes): resolves how the absorbing layer
    damps the waves, which :func:`oscillation_energy` (12 wavelengths) averages over."""
    out = np.empty(len(centres))
    for i, c in enumerate(centres):
        lam = 8 * np.pi / c ** 3
        a, b = c - 0.5 * n_waves * lam, c + 0.5 * n_waves * lam
        sel = (x > a) & (x < b)
        xw, hw, ww = x[sel], Hp[sel], w[sel]
        if len(xw) < 20:
            out[i] = np.nan
            continue
        t = (xw - c) / (0.5 * (b - a))
        P, Q = npleg.legvander(t, 3), npleg.legvander(t, 2)
        ph = xw ** 4 / 16.0
        V = np.hstack([P, Q * np.cos(ph)[:, None], Q * np.sin(ph)[:, None]])
        sw = np.sqrt(ww)
        cf, *_ = np.linalg.lstsq(V * sw[:, None], hw * sw, rcond=None)
        ac, bc = npleg.legval(0.0, cf[4:7]), npleg.legval(0.0, cf[7:10])
        out[i] = 0.5 * (ac * ac + bc * bc) * c ** 7
    return out


def envelope_fit(x, w, Hp, xs, xc):
    """Fit ``H_osc ~ C xi^-beta cos(...)`` from phase-fitted wave energies across the outer
    half of the wave zone (:func:`oscillation_energy` on four windows).

    WKB: ``H'_osc ~ (xi^3/4) C xi^-beta cos``, so ``<H'_osc^2> = (C^2/32) xi^(6 - 2 beta)``
    (``beta = 13/2``: ``E = <H'_osc^2> xi^7`` constant).

    Returns
    -------
    (C, beta) : tuple of float
        NaN when the wave zone is too short for three windows.
    """
    ext = wave_window(xs, xc)
    ends = np.linspace(max(xc + 0.5 * (xs - xc), xc + 2 * ext), xs, 4)
    xm, ms = [], []
    for e in ends:
        E = oscillation_energy(x, w, Hp, e, xc)
        c = e - 0.5 * wave_window(e, xc)
        if np.isfinite(E) and E > 0:
            xm.append(c)
            ms.append(E * c ** -7)
    if len(xm) < 3 or max(xm) / min(xm) < 1 + 1e-9:
        return float("nan"), float("nan")
    slope, icpt = np.polyfit(np.log(xm), np.log(ms), 1)
    beta = 3.0 - 0.5 * slope
    return float(math.sqrt(32 * math.exp(icpt))), float(beta)


def _layer_smooth_part(x, w, Hp, lay, xs, W, L, xc):
    """The smooth part of ``H'`` on the layer nodes ``lay``: a polynomial through the smooth
    part fitted inside (phase fit) and ``H'`` beyond the layer (waves absorbed there); and the
    undamped waves' share of ``int_xs^inf H'^2``, ``E xs^-6 / 6`` plus the end-point terms."""
    E, xin, smin, endpoint = oscillation_energy(x, w, Hp, xs, xc, smooth=True)
    ext = wave_window(xs, xc)
    a, bnd = xs - ext, min(xs + W + ext, L)
    out = (x > xs + W) & (x < bnd)
    xf = np.concatenate([xin, x[out]])
    yf = np.concatenate([smin, Hp[out]])
    t = (xf - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    cf, *_ = np.linalg.lstsq(npleg.legvander(t, 6), yf, rcond=None)
    tl = (x[lay] - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    return npleg.legvander(tl, 6) @ cf, E * xs ** -6 / 6.0 + endpoint


def retraction(x, w, Hp, A3, A5, xs, W, L, xc, sponge=True) -> float:
    """``(1/2) int_{xi_c}^inf H'^2`` with the damped oscillation restored.

    Direct quadrature up to the layer start ``xs`` and beyond the layer; in the layer the smooth
    part only, plus the energy of the waves it absorbs; the multipole tail
    ``A3 xi^-3 + A5 xi^-5`` beyond ``L``.

    Parameters
    ----------
    x, w, Hp : ndarray
        Nodes and weights on ``(xc, L)`` and ``H'`` there.
    A3, A5 : float
        Tail coefficients.
    xs, W, L, xc : float
        Layer start and width, truncation, contact radius.
    sponge : bool
        Whether the layer was switched on (otherwise plain quadrature).
    """
    if sponge:
        inner = x < xs
        tot = w[inner] @ Hp[inner] ** 2
        lay = (x >= xs) & (x < xs + W)
        sm, waves = _layer_smooth_part(x, w, Hp, lay, xs, W, L, xc)
        tot += w[lay] @ sm ** 2
        rest = x >= xs + W
        tot += w[rest] @ Hp[rest] ** 2
        tot += waves
    else:
        tot = w @ Hp ** 2
    tot += 9 * A3 ** 2 / 7 * L ** -7 + 30 * A3 * A5 / 9 * L ** -9 + 25 * A5 ** 2 / 11 * L ** -11
    return 0.5 * tot
