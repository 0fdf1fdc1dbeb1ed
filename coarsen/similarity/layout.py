"""Where the similarity solver puts its unknowns: the resolution and the panel layout.

What: :class:`Resolution` (the discretisation parameters, with the cheap ``search()`` set-up of
the root search and the ``coarser()`` one of the error estimate) and the composite
Gauss-Legendre panel breaks for a contact radius ``xi_c`` (:func:`make_breaks`,
:func:`count_panels`).

Why these scales: three lengths matter and each zone is sized by its own. The waves have the
local wavelength ``8 pi / xi^3`` (WKB phase ``xi^4 / 16``) and the contact boundary layer has
width ``~ 4 / xi_c^3``: the wave zone beyond contact is counted in wavelengths (``waves``), so its
cost does not depend on alpha, and graded geometrically toward the contact point. The absorbing
layer is a fixed number of wavelengths wide (``sponge_waves``). The smooth part of ``H`` varies
on the scale ``xi_c`` (near the Wagner limit its tail is a series in ``(xi_c / xi)^2``), so a far
zone of geometrically growing panels carries it to ``L = far * xi_s`` before the multipole tail
``A3 xi^-3 + A5 xi^-5`` takes over. The number of unknowns (~1000-1700) is then nearly
independent of alpha. A short far zone (a two-term tail just beyond contact) is not enough at
large alpha, where the smooth tail decays slowly in ``xi / xi_c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .surface import PanelGrid

__all__ = ["Resolution", "count_panels", "disc_grid", "make_breaks"]


@dataclass(frozen=True)
class Resolution:
    """Discretisation parameters of the similarity solve.

    The line is split into a wave zone ``(xi_c, xi_s)`` resolved at ``ppw`` panels per local
    wavelength ``8 pi / xi^3``, an absorbing layer ``(xi_s, xi_s + W)`` (same resolution) in
    which the oscillatory part is damped, and a smooth far zone ``(xi_s + W, L)`` of
    geometrically growing panels; beyond ``L`` the multipole tail ``A3 xi^-3 + A5 xi^-5``.

    Parameters
    ----------
    p : int
        Gauss nodes per panel.
    ppw : float
        Panels per local wavelength in the wave zone and the layer.
    hmax : float
        Largest panel in the wave zone.
    grade : int
        Geometric panels toward the contact point.
    xs_point : float
        Smallest start of the absorbing layer.
    waves : float
        ``xi_s = max(xs_point, (xi_c^4 + 32 pi waves)^(1/4))``: ``waves`` local wavelengths
        between contact and layer (the phase is ``xi^4/16``), > 0.
    sponge : float
        Damping strength gamma (0 switches the layer off).
    sponge_waves : float
        Layer width in local wavelengths; the default is wide enough that the layer's
        reflection moves the wave energy by less than the solve's error estimate
        (docs/science/similarity_results.md, "Why the discretisation is laid out as it is").
    far : float
        ``L = max(xi_s + W, far * xi_s)``.
    growth, hfar : float
        Far-zone panels grow by ``growth`` per unit length up to ``hfar * xi``.
    """

    p: int = 16
    ppw: float = 0.8
    hmax: float = 0.4
    grade: int = 10
    xs_point: float = 6.0
    waves: float = 40.0
    sponge: float = 0.25
    sponge_waves: float = 32.0
    far: float = 5.0
    growth: float = 0.4
    hfar: float = 0.15

    def __post_init__(self):
        if not self.waves > 0:
            raise ValueError(f"Resolution.waves must be > 0, got {self.waves!r}")

    def layout(self, xc: float):
        """``(xi_s, W, L)``: layer start, layer width and truncation for contact radius ``xc``."""
        xs = max(self.xs_point, (xc ** 4 + 32 * np.pi * self.waves) ** 0.25)
        W = self.sponge_waves * 8 * np.pi / xs ** 3
        return xs, W, max(xs + W, self.far * xs)

    def search(self) -> "Resolution":
        """A cheap set-up used to bracket and locate the contact root before polishing."""
        return replace(self, p=12, ppw=0.45)

    def coarser(self) -> "Resolution":
        """A coarser and shorter set-up for the error estimate: 20% fewer panels per
        wavelength, 30% fewer waves before the layer, a 20% thinner layer, 20% shorter ``L``.

        (Fewer nodes per panel, ``p - 4``, is in the pre-asymptotic range for ``R`` at large
        alpha and would overstate the error of the default many times over.)"""
        return replace(self, ppw=0.8 * self.ppw, xs_point=self.xs_point - 1.0,
                       waves=0.7 * self.waves, sponge_waves=0.8 * self.sponge_waves,
                       far=0.8 * self.far)


def _density(x, xw, res: Resolution):
    """Panels per unit length: wavelength-resolved up to ``xw``, coarse beyond."""
    x = np.asarray(x, dtype=float)
    h = np.minimum(res.hmax, 8 * np.pi / (res.ppw * np.maximum(x, 1e-12) ** 3))
    hw = min(res.hmax, 8 * np.pi / (res.ppw * xw ** 3))
    hf = np.minimum(res.hfar * x, hw + res.growth * np.maximum(x - xw, 0.0))
    return np.where(x <= xw, 1.0 / h, 1.0 / hf)


def _samples(x0, xw, L):
    """Points for integrating the panel density: dense in the wave zone, geometric beyond."""
    if L <= xw * (1 + 1e-12):
        return np.linspace(x0, L, 40001)
    return np.concatenate([np.linspace(x0, xw, 30001), np.geomspace(xw, L, 10001)[1:]])


def _first_length(xc, res):
    """Length of the first regular panel beyond the geometric ones."""
    return float(min(res.hmax, 8 * np.pi / (res.ppw * max(xc, 1e-12) ** 3)))


def count_panels(xc: float, res: Resolution) -> int:
    """Number of regular panels (beyond the geometric ones) that :func:`make_breaks` needs
    for contact radius ``xc``."""
    xs, W, L = res.layout(xc)
    x0 = xc + _first_length(xc, res)
    xx = _samples(x0, xs + W, L)
    d = _density(xx, xs + W, res)
    return int(math.ceil(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(xx)))) + 2


def make_breaks(xc: float, npan: int, res: Resolution):
    """Panel breaks on ``(xc, L)``: ``res.grade`` geometric panels toward ``xc``, then ``npan``
    panels equidistributing the density; the layer start ``xi_s`` is made a break.

    Returns
    -------
    breaks : ndarray
    xs, L : float
        Layer start and truncation radius.
    """
    xs, W, L = res.layout(xc)
    l0 = _first_length(xc, res)
    geo = xc + l0 * 2.0 ** (-np.arange(res.grade, 0, -1, dtype=float))
    x0 = xc + l0
    xx = _samples(x0, xs + W, L)
    d = _density(xx, xs + W, res)
    Phi = np.concatenate([[0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(xx))])
    reg = np.interp(np.linspace(0, Phi[-1], npan + 1), Phi, xx)
    j = int(np.argmin(np.abs(reg - xs)))  # make the layer start a panel break
    if 0 < j < len(reg) - 1:
        reg[j] = xs
    return np.concatenate([[xc], geo, reg]), xs, L


def disc_grid(xc: float, p: int, grade: int) -> PanelGrid:
    """Panels on the contact disc ``(0, xc)``: ``grade`` geometric levels toward ``xc``, ``p``
    nodes each."""
    db = xc - xc * 2.0 ** (-np.arange(0, grade + 1, dtype=float))
    return PanelGrid(np.concatenate([db, [xc]]), p)
