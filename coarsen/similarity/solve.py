"""Similarity solution of the axisymmetric transverse wave (docs/model.md part B, (B1)-(B4)).

What: for a point impactor (``alpha = 0``) or a sphere of scaled radius ``alpha > 0`` this
module computes the sheet shape ``H(xi)``, the contact radius ``xi_c``, the wavefront ``xi_m``
(first local minimum of ``H`` beyond contact), ``H'(0)`` (point case), the edge-retraction
prefactors ``R_wrap`` and ``R_noslip``, the far-field tail and an error estimate.

Method (why it is accurate and fast):

* The half-space potential is eliminated with the ring kernel of :mod:`.surface`
  (``f = N g``, the inverse of the Dirichlet-to-Neumann map ``|k|``), so only the line
  ``zeta = 0`` is discretised, on composite Gauss-Legendre panels graded geometrically toward
  the contact point and sized to the local wavelength ``2 pi / kappa``, ``kappa = xi^3 / 4``
  (WKB: the waves behave like ``cos(xi^4/16 + ...)``).
* Three scales, three zones (:class:`Resolution`): the waves (wavelength ``8 pi / xi^3``, the
  contact boundary layer ``~ 4 / xi_c^3``) are resolved over a fixed number of wavelengths
  beyond contact, then damped in an absorbing layer; the smooth part of ``H`` varies on the
  scale ``xi_c`` (near the Wagner limit its tail is a series in ``(xi_c/xi)^2``), so a far
  zone of geometrically growing panels carries it to ``L = 5 xi_s`` before the multipole
  tail ``A3 xi^-3 + A5 xi^-5`` takes over. The number of unknowns (~1000-1300) is then nearly
  independent of alpha. (The earlier layout ended at ``L ~ 1.1 xi_c`` for large alpha and its
  two-term tail biased ``xi_c`` by 1-3% at alpha = 50-100.)
* Unknowns are ``s = H''`` and ``A3, A5``; ``H`` and ``H'`` are integrated inward from ``L``
  where they equal the tail (spectrally accurate cumulative integration), so decay is built in.
  Rows: ``s = (xi/2) (f - xi f')`` (B4) with ``f = N[H - xi H'/2]`` (B2) plus the disc (B3);
  ``H(xi_c) = hc``; the multipole closure ``A3 = -(2/5) int f rho d rho``. At the first far
  node (B4) is replaced by its integral from infinity, ``f/xi = int 2 H'' rho^-3``: it fixes the
  null space ``f = c xi`` of ``f - xi f'`` that a long smooth zone otherwise excites. (Integrating
  outward from contact, the earlier formulation, kept as :data:`LEGACY` for the first
  correction, goes singular for ``L >~ 1.6 xi_s``.) For the point impactor the multipole
  relations give ``A3 = (4/15) H'(0)`` (a test, ~1e-6).
* Far field, oscillatory part: WKB gives ``H_osc ~ C xi^-13/2 cos(xi^4/16 + ...)`` (energy
  conservation along rays ``xi ~ t^(1/4)``). The absorbing layer (a dashpot acting only on the
  oscillatory part, ``sigma xi g_osc = 2 gamma ramp s' / xi^3``, negligible on the smooth part)
  removes it. The radiated part of ``int H'^2`` beyond the layer start is restored from
  ``E = <H'_osc^2> xi^7`` measured by a phase fit (smooth polynomial plus
  ``a cos(xi^4/16) + b sin(xi^4/16)``; constant across the wave zone to ~1e-5) plus the
  end-point terms of the cut integral. At large alpha the waves carry ~85% of ``R``.
* Sphere: for fixed ``xi_c`` both contact conditions, ``H(xi_c) = -1 + xi_c^2 mu/2`` and
  ``H'(xi_c) = xi_c mu``, are rows of one linear system with ``mu = 1/alpha`` an unknown, so
  each trial ``xi_c`` gives the ``alpha`` for which it is the contact radius. (Near the Wagner
  limit a contact mismatch excites a nearly free mode; forming ``alpha`` from the separate
  responses to the contact height and the disc velocity, as :data:`LEGACY` does, divides two
  numbers of size ~1e5.) The ring kernel is homogeneous of degree 0, so on a grid fixed in
  ``u = xi/xi_c`` all kernel matrices are computed once per root search and each trial
  ``xi_c`` costs one rescaling and one LU (:class:`_Unit`); the root is found by secant
  iteration from the asymptotic guess (bracketed Brent fallback, residual checked at the
  result), first on a cheap grid, then on the requested one.
* Cost and accuracy (2-core machine, single thread): 0.3-0.8 s of CPU per alpha over
  0.01..100; ``xi_c``, ``xi_m`` to ~1e-7 and ``R`` to ~3e-6 against finer and longer set-ups
  (``analysis/similarity_convergence.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict, replace

import numpy as np
from scipy import linalg, optimize
from numpy.polynomial import legendre as npleg

from .surface import (
    PanelGrid,
    _panel_matrices,
    disc_potential,
    potential_matrix,
    tail_potential,
)

__all__ = [
    "LEGACY",
    "SimilarityError",
    "SimilarityResult",
    "Resolution",
    "solve_point",
    "solve_sphere",
    "solve",
    "wagner_contact_constant",
]


class SimilarityError(ValueError):
    """Bad input to, or failure of, the similarity solver."""


def wagner_contact_constant() -> float:
    """Classical 3-D Wagner constant ``lim xi_c / sqrt(alpha) = sqrt(3)`` for a paraboloid.

    Derivation (no surface tension, ``alpha -> inf``): the free surface then carries no
    pressure, so ``f = 0`` on ``xi > xi_c`` while ``df/dzeta = -1`` on the disc. This is the
    impulsively moving disc, ``f = -(2/pi) sqrt(xi_c^2 - xi^2)``, whose surface velocity outside is
    ``g = (2/pi) [xi_c / sqrt(xi^2 - xi_c^2) - arcsin(xi_c/xi)]``. The kinematic condition
    ``H - xi H'/2 = g`` with ``H -> 0`` integrates to ``H(xi) = xi^2 int_xi^inf 2 g(s) s^-3 ds``;
    at the contact edge, substituting ``s = xi_c/x``,
    ``H(xi_c) = 2 int_0^1 g x dx = (4/pi) (pi/4 - pi/8) = 1/2``.
    The Wagner condition (free surface meets the body) ``H(xi_c) = -1 + xi_c^2/(2 alpha)``
    then gives ``xi_c^2 = 3 alpha``, i.e. the dimensional ``c^2 = 3 R V t``.
    """
    return math.sqrt(3.0)


@dataclass(frozen=True)
class Resolution:
    """Discretisation parameters.

    The line is split into a wave zone ``(xi_c, xi_s)`` resolved at ``ppw`` panels per local
    wavelength ``8 pi / xi^3``, an absorbing layer ``(xi_s, xi_s + W)`` (same resolution) in
    which the oscillatory part is damped, and (``anchor = "tail"``) a smooth far zone
    ``(xi_s + W, L)`` of geometrically growing panels; beyond ``L`` the multipole tail
    ``A3 xi^-3 + A5 xi^-5``.

    Why these scales: the waves have the local wavelength ``8 pi / xi^3`` everywhere, the
    contact boundary layer has width ``~ 4 / xi_c^3``, but the smooth part of ``H`` varies on
    the scale ``xi_c`` (near the Wagner limit its tail is a series in ``(xi_c/xi)^2``). So the
    wave zone is counted in wavelengths (``waves``: cost independent of alpha) while the
    truncation ``L = far * xi_s`` scales with the contact radius (a two-term tail at
    ``L ~ 1.1 xi_c``, the old layout, biased xi_c by ~1% at alpha = 50-100).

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
        between contact and layer (the phase is ``xi^4/16``). ``0``: the relative layout below.
    xs_margin, xs_ref : float
        Only with ``waves = 0`` (the layout of :data:`LEGACY`): ``xi_s = max(xs_point,
        xi_c (1 + m))``, ``m = xs_margin min(1, (xs_ref/xi_c)^2)``.
    sponge : float
        Damping strength gamma (0 switches the layer off).
    sponge_waves : float
        Layer width in local wavelengths (16 leaves a reflection that moves the wave energy
        by ~3e-4 at alpha = 50; 32 by < 1e-5).
    far : float
        ``L = max(xi_s + W, far * xi_s)``.
    growth, hfar : float
        Far-zone panels grow by ``growth`` per unit length up to ``hfar * xi``.
    anchor : {"tail", "contact"}
        ``"tail"``: ``H`` integrated inward from the tail at ``L`` (decay built in; needed for
        a long far zone). ``"contact"``: the earlier formulation, ``H`` integrated outward from
        the contact point with ``H(L)`` matched (unstable beyond ``L ~ 1.6 xi_s``; kept for
        :data:`LEGACY`).
    """

    p: int = 16
    ppw: float = 0.8
    hmax: float = 0.4
    grade: int = 10
    xs_point: float = 6.0
    waves: float = 40.0
    xs_margin: float = 0.35
    xs_ref: float = 8.0
    sponge: float = 0.25
    sponge_waves: float = 32.0
    far: float = 5.0
    growth: float = 0.4
    hfar: float = 0.15
    anchor: str = "tail"

    def layout(self, xc: float):
        """(xi_s, W, L) for contact radius ``xc``."""
        if self.waves > 0:
            xs = max(self.xs_point, (xc ** 4 + 32 * np.pi * self.waves) ** 0.25)
        else:
            m = self.xs_margin * (min(1.0, (self.xs_ref / xc) ** 2) if xc > 0 else 1.0)
            xs = max(self.xs_point, xc * (1.0 + m))
        W = self.sponge_waves * 8 * np.pi / xs ** 3
        return xs, W, max(xs + W, self.far * xs)

    def search(self) -> "Resolution":
        """A cheap set-up used to bracket and locate the contact root before polishing."""
        return replace(self, p=12, ppw=0.45)

    def coarser(self) -> "Resolution":
        """A coarser and shorter set-up for the error estimate: 20% fewer panels per
        wavelength, 30% fewer waves before the layer, a 20% thinner layer, 20% shorter ``L``.

        (Fewer nodes per panel, ``p - 4``, is in the pre-asymptotic range for ``R`` at large
        alpha and overstates the error of the default by ~30x; the legacy set-up keeps its old
        coarsening ``p - 4, 0.75 ppw, xs_point - 1``.)"""
        if self.anchor == "contact":
            return replace(self, p=self.p - 4, ppw=self.ppw * 0.75, xs_point=self.xs_point - 1.0)
        return replace(self, ppw=0.8 * self.ppw, xs_point=self.xs_point - 1.0,
                       waves=0.7 * self.waves, sponge_waves=0.8 * self.sponge_waves,
                       far=0.8 * self.far)


#: the set-up of the earlier releases (relative wave zone, no far zone, contact-anchored); the
#: first correction (:mod:`.correction`) is assembled on this grid
LEGACY = Resolution(ppw=0.6, waves=0.0, sponge_waves=16.0, far=0.0, anchor="contact")


@dataclass
class SimilarityResult:
    """Outputs of one similarity solve (see docs/model.md part B).

    Attributes
    ----------
    alpha : float
        Scaled sphere radius (0 = point impactor).
    xi_c : float
        Contact radius (0 for the point impactor).
    xi_m : float
        Wavefront: first local minimum of ``H`` beyond contact.
    H_min : float
        ``H(xi_m)``.
    H_prime_0 : float
        ``H'(xi_c)`` (for the point impactor ``H'(0)``; for a sphere equal to ``xi_c/alpha``).
    retraction_wrap, retraction_noslip : float
        Edge-retraction prefactors ``R`` (sheet wraps the sphere / no slip).
    tail_A3, tail_A5 : float
        Far-field smooth tail ``H ~ A3 xi^-3 + A5 xi^-5``.
    osc_amplitude, osc_exponent : float
        Fit of the oscillation envelope ``|H - tail| ~ C xi^-beta`` (WKB: ``beta = 6.5``).
    error_estimate : dict
        Differences against a coarser solve (absolute), if requested.
    xi, H, H_prime : ndarray
        Nodes on ``(xi_c, L)`` and the solution there.
    """

    alpha: float
    xi_c: float
    xi_m: float
    H_min: float
    H_prime_0: float
    retraction_wrap: float
    retraction_noslip: float
    tail_A3: float
    tail_A5: float
    osc_amplitude: float
    osc_exponent: float
    L: float
    n_nodes: int
    error_estimate: dict = field(default_factory=dict)
    xi: np.ndarray = field(default=None, repr=False)
    H: np.ndarray = field(default=None, repr=False)
    H_prime: np.ndarray = field(default=None, repr=False)

    def summary(self) -> dict:
        """Scalar outputs as a JSON-ready dict."""
        d = asdict(self)
        for k in ("xi", "H", "H_prime"):
            d.pop(k)
        return d

    def H_at(self, x):
        """``H`` anywhere: contact paraboloid inside, solution, smooth tail beyond ``L``."""
        x = np.asarray(x, dtype=float)
        out = np.interp(x, self.xi, self.H)
        if self.alpha > 0:
            out = np.where(x <= self.xi_c, -1 + x ** 2 / (2 * self.alpha), out)
        xl = np.maximum(x, self.L)
        return np.where(x > self.L, self.tail_A3 * xl ** -3.0 + self.tail_A5 * xl ** -5.0, out)


# ----------------------------------------------------------------------------------------------
# grid
# ----------------------------------------------------------------------------------------------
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


def _count_panels(xc, res: Resolution):
    xs, W, L = res.layout(xc)
    x0 = xc + _first_length(xc, res)
    xx = _samples(x0, xs + W, L)
    d = _density(xx, xs + W, res)
    return int(math.ceil(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(xx)))) + 2


def _first_length(xc, res):
    return float(min(res.hmax, 8 * np.pi / (res.ppw * max(xc, 1e-12) ** 3)))


def _make_breaks(xc, npan, res: Resolution):
    """Breaks: geometric toward ``xc``, then ``npan`` panels equidistributing the density."""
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


# ----------------------------------------------------------------------------------------------
# linear problem for fixed contact radius
# ----------------------------------------------------------------------------------------------
def _pop(F, grid):
    """``F - x dF/dx`` (panel-wise spectral derivative); invariant under ``x -> sigma x``."""
    p = grid.p
    _, _, Dref, _, _ = _panel_matrices(p)
    x = grid.nodes
    F2 = F.reshape(grid.npanel, p, -1) if F.ndim == 2 else F.reshape(grid.npanel, p)
    dF = np.einsum("ij,kj...->ki...", Dref, F2) / grid.half.reshape((-1, 1) + (1,) * (F.ndim - 1))
    dF = dF.reshape(F.shape)
    return F - (x.reshape((-1,) + (1,) * (F.ndim - 1))) * dF


class _Unit:
    """The expensive, contact-radius independent part of :class:`_Problem` on a scaled grid.

    Why: the ring kernel is homogeneous of degree 0, ``k(s xi, s rho) = k(xi, rho)``, so on
    the grid ``xi = sigma u`` (``sigma = xi_c``; panel breaks fixed in ``u``) every potential
    matrix is a power of ``sigma`` times its value at ``sigma = 1``: ``N`` scales like
    ``sigma``, the tails ``int_L^inf k rho^-p`` like ``sigma^(1-p)``, the disc like ``sigma``,
    and ``F - xi F'`` is scale invariant. The contact root search therefore evaluates the
    kernels (elliptic integrals, near-panel product rules, cumulative integrals) once and each
    trial ``xi_c`` only rescales and refactors (``O(n^2)`` + one LU). For the point impactor
    (``xi_c = 0``) ``sigma = 1``.
    """

    def __init__(self, ubreaks, cu: float, us: float, uW: float, uL: float, res: Resolution):
        self.res, self.cu, self.us, self.uW, self.uL = res, cu, us, uW, uL
        grid = PanelGrid(ubreaks, res.p)
        self.grid = grid
        u, w = grid.nodes, grid.weights
        n = grid.n
        self.C = grid.cumint_matrix()
        M = potential_matrix(grid, u)
        self.anchor = res.anchor
        if res.anchor == "tail":
            self._init_tail(grid, M, res)
            return
        Gb = (u - cu) - 0.5 * u
        Fs = grid.right_cumint(M * (0.5 * u)[None, :]) - grid.right_cumint(M) * u[None, :]
        self.Fs, self.Fb, self.Fh = Fs, M @ Gb, M @ np.ones(n)
        self.Fd = -disc_potential(u, cu) if cu > 0 else np.zeros(n)
        self.F3, self.F5 = 2.5 * tail_potential(u, uL, 3.0), 3.5 * tail_potential(u, uL, 5.0)
        self.PFs = _pop(Fs, grid)
        self.PFb, self.PFh, self.PFd = _pop(self.Fb, grid), _pop(self.Fh, grid), _pop(self.Fd, grid)
        self.PF3, self.PF5 = _pop(self.F3, grid), _pop(self.F5, grid)
        # disc contributions to the moments int f rho and int f rho^3 (rho < xi_c)
        self.disc = None
        if cu > 0:
            y, wy, Md = self._disc_nodes(grid, res)
            Fsd = grid.right_cumint(Md * (0.5 * u)[None, :]) - grid.right_cumint(Md) * u[None, :]
            parts = []
            for wgt in (wy * y, wy * y ** 3):
                parts.append((wgt @ Fsd, wgt @ (Md @ Gb), 2.5 * (wgt @ tail_potential(y, uL, 3.0)),
                              3.5 * (wgt @ tail_potential(y, uL, 5.0)), wgt @ Md.sum(axis=1),
                              -(wgt @ disc_potential(y, cu))))
            self.disc = parts
        self.S = self._sponge(grid, res)

    def _disc_nodes(self, grid, res):
        """Quadrature nodes and weights on the contact disc (graded towards xi_c) and the
        potential matrix from the grid's densities to them."""
        cu = self.cu
        db = cu - cu * 2.0 ** (-np.arange(0, res.grade + 1, dtype=float))
        dgrid = PanelGrid(np.concatenate([db, [cu]]), res.p)
        return dgrid.nodes, dgrid.weights, potential_matrix(grid, dgrid.nodes)

    def _sponge(self, grid, res):
        """The absorbing layer (in u: ramp fixed; coefficient 2 gamma ramp / x^3 times d/dx),
        or None."""
        if res.sponge <= 0:
            return None
        u = grid.nodes
        r = np.clip((u - self.us) / self.uW, 0.0, 1.0)
        ramp = r ** 3 * (10 - 15 * r + 6 * r * r)
        return (2.0 * res.sponge * ramp / u ** 3)[:, None] * grid.diff_matrix()

    def _init_tail(self, grid, M, res):
        """Pieces of the tail-anchored formulation (``H`` integrated inward from ``L``)."""
        u, w = grid.nodes, grid.weights
        cu, uL = self.cu, self.uL
        n = grid.n
        ones = np.ones(n)

        def right_CL(Mx):  # Mx @ CL, CL = int_u^L
            return np.outer(Mx @ ones, w) - grid.right_cumint(Mx)

        def g_from_s(Mx):  # Mx @ Gs, g = H - u H'/2 from s (tail part excluded)
            return right_CL(Mx) * u[None, :] - 0.5 * right_CL(Mx * u[None, :])

        g3 = uL ** -3 + 3 * uL ** -4 * (uL - u) + 1.5 * u * uL ** -4
        g5 = uL ** -5 + 5 * uL ** -6 * (uL - u) + 2.5 * u * uL ** -6
        self.Fs = g_from_s(M)
        self.F3 = M @ g3 + 2.5 * tail_potential(u, uL, 3.0)
        self.F5 = M @ g5 + 3.5 * tail_potential(u, uL, 5.0)
        self.Fd = -disc_potential(u, cu) if cu > 0 else np.zeros(n)
        self.PFs = _pop(self.Fs, grid)
        self.PF3, self.PF5, self.PFd = _pop(self.F3, grid), _pop(self.F5, grid), _pop(self.Fd, grid)
        self.disc = None
        if cu > 0:
            y, wy, Md = self._disc_nodes(grid, res)
            Fsd = g_from_s(Md)
            F3d = Md @ g3 + 2.5 * tail_potential(y, uL, 3.0)
            F5d = Md @ g5 + 3.5 * tail_potential(y, uL, 5.0)
            Fdd = -disc_potential(y, cu)
            self.disc = [(wgt @ Fsd, wgt @ F3d, wgt @ F5d, wgt @ Fdd)
                         for wgt in (wy * y, wy * y ** 3)]
        self.S = self._sponge(grid, res)


def _unit_for(xc: float, npan: int, res: Resolution) -> _Unit:
    """Grid for contact radius ``xc`` (:func:`_make_breaks`), stored in ``u = xi / xc``."""
    breaks, xs, L = _make_breaks(xc, npan, res)
    W = res.layout(xc)[1]
    sig = xc if xc > 0 else 1.0
    return _Unit(breaks / sig, 1.0 if xc > 0 else 0.0, xs / sig, W / sig, L / sig, res)


class _Problem:
    """Discrete linear problem for a fixed contact radius ``xc`` (point impactor: ``xc = 0``).

    ``unit`` (a :class:`_Unit`) fixes the grid in ``u = xi/xc``; without it one is built for
    ``xc`` itself (breaks from :func:`_make_breaks` with ``npan`` panels).
    """

    def __init__(self, xc: float, npan: int, res: Resolution, unit: _Unit = None):
        if unit is None:
            unit = _unit_for(xc, npan, res)
        self.unit, self.res, self.xc = unit, res, xc
        sig = xc if xc > 0 else 1.0
        self.sigma = sig
        ug = unit.grid
        self.grid = grid = PanelGrid(sig * ug.breaks, ug.p)
        self.xs, self.W, self.L = sig * unit.us, sig * unit.uW, sig * unit.uL
        L = self.L
        x, w = grid.nodes, grid.weights
        n = grid.n
        if unit.anchor == "tail":
            self._init_tail()
            return
        # f = Fs s + Fb b + F3 A3 + F5 A5 + hc Fh + gd Fd  (exact rescaling of the unit parts)
        Fs, Fb, Fh, Fd = sig ** 3 * unit.Fs, sig ** 2 * unit.Fb, sig * unit.Fh, sig * unit.Fd
        F3, F5 = sig ** -2 * unit.F3, sig ** -4 * unit.F5
        wr, wr3 = w * x, w * x ** 3
        rowF0 = [wr @ Fs, wr @ Fb, wr @ F3 + 6 / 7 * L ** -4, wr @ F5 + 10 / 9 * L ** -6,
                 wr @ Fh, wr @ Fd]
        rowF2 = [wr3 @ Fs, wr3 @ Fb, wr3 @ F3 + 12 / 7 * L ** -2, wr3 @ F5 + 5 / 3 * L ** -4,
                 wr3 @ Fh, wr3 @ Fd]
        if unit.disc is not None:
            pw = (3, 2, -2, -4, 1, 1)  # powers of sigma of (Fs, Fb, F3, F5, Fh, Fd)
            for row, part, wpow in ((rowF0, unit.disc[0], 2), (rowF2, unit.disc[1], 4)):
                for k in range(6):
                    row[k] = row[k] + sig ** (wpow + pw[k]) * part[k]
        half_x = 0.5 * x
        A = np.empty((n + 3, n + 3))
        A[:n, :n] = -(half_x * sig ** 3)[:, None] * unit.PFs
        A[:n, :n][np.diag_indices(n)] += 1.0
        A[:n, n] = -half_x * sig ** 2 * unit.PFb
        A[:n, n + 1] = -half_x * sig ** -2 * unit.PF3
        A[:n, n + 2] = -half_x * sig ** -4 * unit.PF5
        rhs_h = half_x * sig * unit.PFh
        rhs_d = half_x * sig * unit.PFd
        # BC at L: H(L) - A3 L^-3 - A5 L^-5 = 0, H(L) = hc + b (L - xc) + sum w (L - x) s
        A[n, :n] = w * (L - x)
        A[n, n] = L - xc
        A[n, n + 1] = -L ** -3
        A[n, n + 2] = -L ** -5
        # multipole closure rows: A3 + 2/5 F0 = 0 ; A5 + 9/14 F2 = 0
        for r, (row, c) in enumerate(((rowF0, 0.4), (rowF2, 9 / 14))):
            A[n + 1 + r, :n] = c * row[0]
            A[n + 1 + r, n] = c * row[1]
            A[n + 1 + r, n + 1] = c * row[2] + (1.0 if r == 0 else 0.0)
            A[n + 1 + r, n + 2] = c * row[3] + (1.0 if r == 1 else 0.0)
        rh = np.concatenate([rhs_h, [-1.0, -0.4 * rowF0[4], -9 / 14 * rowF2[4]]])
        rd = np.concatenate([rhs_d, [0.0, -0.4 * rowF0[5], -9 / 14 * rowF2[5]]])
        if unit.S is not None:
            # Absorbing layer beyond xi_s: a dashpot on the oscillatory part only. For the WKB
            # waves g_osc = -g''/kappa^2 = (xi/2) s'/kappa^2 (kappa = xi^3/4), so the damping
            # term sigma xi g_osc, sigma = gamma (xi/4) ramp, becomes 2 gamma ramp s' / xi^3,
            # negligible on the smooth part (relative (kappa xi)^-2).
            A[:n, :n] -= sig ** -4 * unit.S
        self.lu = linalg.lu_factor(A, overwrite_a=True, check_finite=False)
        X = linalg.lu_solve(self.lu, np.column_stack([rh, rd]), check_finite=False)
        self.Xh, self.Xd = X[:, 0], X[:, 1]  # responses to hc = 1 and to the disc (gd = 1)

    def _init_tail(self):
        """Tail-anchored system: unknowns ``(s, A3, A5)``; ``H`` and ``H'`` integrated inward
        from ``L`` where they equal the tail ``A3 xi^-3 + A5 xi^-5`` (so the far field decays by
        construction); rows: (B4) at the nodes (integrated form at the first far node),
        ``H(xi_c) = hc``, the ``A3`` multipole closure. Point impactor: ``hc = -1`` (``Xh``).
        Sphere: ``mu = 1/alpha`` is a further unknown with ``hc = -1 + xi_c^2 mu / 2`` and the
        slope row ``H'(xi_c) = xi_c mu`` (``Xs``, ``mu``).
        """
        unit, sig, grid, L, xc = self.unit, self.sigma, self.grid, self.L, self.xc
        x, w = grid.nodes, grid.weights
        n = grid.n
        Fs, F3, F5, Fd = sig ** 3 * unit.Fs, sig ** -2 * unit.F3, sig ** -4 * unit.F5, sig * unit.Fd
        wr = w * x
        row = [wr @ Fs, wr @ F3 + 6 / 7 * L ** -4, wr @ F5 + 10 / 9 * L ** -6, wr @ Fd]
        if unit.disc is not None:
            pw = (3, -2, -4, 1)
            for k in range(4):
                row[k] = row[k] + sig ** (2 + pw[k]) * unit.disc[0][k]
        half_x = 0.5 * x
        A = np.empty((n + 2, n + 2))
        A[:n, :n] = -(half_x * sig ** 3)[:, None] * unit.PFs
        A[:n, :n][np.diag_indices(n)] += 1.0
        A[:n, n] = -half_x * sig ** -2 * unit.PF3
        A[:n, n + 1] = -half_x * sig ** -4 * unit.PF5
        if unit.S is not None:
            A[:n, :n] -= sig ** -4 * unit.S
        rd_far = None
        far = np.nonzero(x > self.xs + self.W * (1 + 1e-9))[0][:1]
        if len(far):
            # at the first node beyond the layer, (B4) integrated from infinity,
            # f / x = int_x^inf 2 H'' rho^-3, replaces (B4): it fixes the constant c of the
            # null space f = c x of f - x f', which the long smooth far zone otherwise excites
            # (integrating (B4) at every far node instead leaves grid-scale modes unconstrained)
            CLw = w[None, :] - self.C[far]  # rows of int_x^L
            A[far, :] = 0.0
            A[far, :n] = Fs[far] / x[far, None] - CLw * (2.0 / x ** 3)[None, :]
            A[far, n] = F3[far] / x[far] - 24.0 / 7.0 * L ** -7
            A[far, n + 1] = F5[far] / x[far] - 60.0 / 9.0 * L ** -9
            rd_far = -Fd[far] / x[far]
        # H(xc) = int_xc^L (rho - xc) s + A3 h3(xc) + A5 h5(xc)
        A[n, :n] = w * (x - xc)
        A[n, n] = L ** -3 + 3 * L ** -4 * (L - xc)
        A[n, n + 1] = L ** -5 + 5 * L ** -6 * (L - xc)
        # A3 + (2/5) int f rho = 0
        A[n + 1, :n] = 0.4 * row[0]
        A[n + 1, n] = 1.0 + 0.4 * row[1]
        A[n + 1, n + 1] = 0.4 * row[2]
        rh = np.zeros(n + 2)
        rh[n] = 1.0
        rd = np.concatenate([half_x * sig * unit.PFd, [0.0, -0.4 * row[3]]])
        if rd_far is not None:
            rd[far] = rd_far
        self.mu = None
        if xc > 0:
            # sphere: both contact conditions as rows, with mu = 1/alpha an unknown:
            # H(xc) - (xc^2/2) mu = -1,  H'(xc) - xc mu = 0  (disc velocity gd = 1). Solving for
            # mu directly avoids the ratio of the two large responses to hc and gd (near the
            # Wagner limit a contact mismatch excites a nearly free mode, ~1e5 at alpha = 150,
            # whose discrete eigenvalue can cross zero near the root: a pole of alpha(xi_c))
            Aa = np.zeros((n + 3, n + 3))
            Aa[: n + 2, : n + 2] = A
            Aa[n, n + 2] = -0.5 * xc * xc
            Aa[n + 2, :n] = -w
            Aa[n + 2, n] = -3 * L ** -4
            Aa[n + 2, n + 1] = -5 * L ** -6
            Aa[n + 2, n + 2] = -xc
            ra = np.concatenate([rd, [0.0]])
            ra[n] = -1.0
            # (LU without the condition warning of linalg.solve: the columns of A3, A5 and mu
            # carry powers of L and xi_c, so rcond is tiny although the solve is accurate)
            Xa = linalg.lu_solve(linalg.lu_factor(Aa, overwrite_a=True, check_finite=False), ra,
                                 check_finite=False)
            self.mu = float(Xa[n + 2])
            self.Xs = Xa[: n + 2]
            return
        self.lu = linalg.lu_factor(A, overwrite_a=True, check_finite=False)
        X = linalg.lu_solve(self.lu, np.column_stack([rh, rd]), check_finite=False)
        self.Xh, self.Xd = X[:, 0], X[:, 1]

    def slope(self, X) -> float:
        """``H'(xi_c)`` of a solution vector."""
        n = self.grid.n
        if self.unit.anchor == "tail":
            L = self.L
            return float(-3 * X[n] * L ** -4 - 5 * X[n + 1] * L ** -6 - self.grid.weights @ X[:n])
        return float(X[n])

    @property
    def C(self):
        """Cumulative integration matrix on the physical grid."""
        return self.sigma * self.unit.C

    @property
    def Hs(self):
        """``H = Hs s + b (x - xc) + hc``."""
        x, C = self.grid.nodes, self.C
        return x[:, None] * C - C * x[None, :]

    def combine(self, hc: float, gd: float):
        """Solution for contact height ``hc`` and disc velocity ``gd``. (Tail-anchored sphere:
        the solution with both contact conditions at ``alpha = 1/mu``; ``hc, gd`` are then
        those of that solution.)"""
        if getattr(self, "mu", None) is not None:
            return self.Xs
        return hc * self.Xh + gd * self.Xd

    def fields(self, X, hc):
        n = self.grid.n
        if self.unit.anchor == "tail":
            s, A3, A5 = X[:n], X[n], X[n + 1]
            x, w, L = self.grid.nodes, self.grid.weights, self.L
            C = self.C
            CL = lambda v: w @ v - C @ v  # noqa: E731  (int_x^L)
            Ss = CL(s)
            H = (A3 * (L ** -3 + 3 * L ** -4 * (L - x)) + A5 * (L ** -5 + 5 * L ** -6 * (L - x))
                 + CL(x * s) - x * Ss)
            Hp = -3 * A3 * L ** -4 - 5 * A5 * L ** -6 - Ss
            return s, self.slope(X), A3, A5, H, Hp
        s, b, A3, A5 = X[:n], X[n], X[n + 1], X[n + 2]
        x = self.grid.nodes
        C = self.C
        Cs = C @ s
        H = x * Cs - C @ (x * s) + b * (x - self.xc) + hc
        Hp = b + Cs
        return s, b, A3, A5, H, Hp


# ----------------------------------------------------------------------------------------------
# post-processing
# ----------------------------------------------------------------------------------------------
def _first_minimum(grid: PanelGrid, Hp, s, xc):
    """First zero of H' (from - to +) beyond ``xc``, located on the panel polynomial."""
    p = grid.p
    _, _, _, _, Vinv = _panel_matrices(p)
    neg_seen = False
    for j in range(grid.npanel):
        seg = Hp[j * p:(j + 1) * p]
        coef = Vinv @ seg
        roots = npleg.legroots(coef)
        roots = np.sort(roots[np.isreal(roots)].real)
        roots = roots[(roots >= -1) & (roots <= 1)]
        # classify sign changes inside this panel
        for r in roots:
            dval = npleg.legval(r, npleg.legder(coef))
            if dval > 0 and (neg_seen or npleg.legval(max(r - 1e-6, -1), coef) < 0):
                xr = grid.mid[j] + grid.half[j] * r
                if xr > xc + 1e-14:
                    return float(xr)
        if np.any(seg < 0):
            neg_seen = True
    return float("nan")


def _wave_window(xs, xc):
    """Width of the fitting window just inside ``xs``: 12 local wavelengths, at most half the
    wave zone ``(xc, xs)`` and ``xs / 10`` (so the WKB form holds across it)."""
    return min(12 * 8 * np.pi / xs ** 3, 0.5 * (xs - xc), 0.1 * xs)


def _oscillation_energy(x, w, Hp, xs, xc=0.0, deg_s=4, deg_w=2, smooth=False):
    """``E = <H'_osc^2> xi^7`` just inside ``xs`` (WKB: constant), from a phase fit.

    On a window of :func:`_wave_window` width, ``H'`` is fitted (weighted least squares) by a
    polynomial (smooth part) plus ``a(xi) cos(xi^4/16) + b(xi) sin(xi^4/16)`` with slowly varying
    polynomial amplitudes ``a, b`` (the WKB phase is ``int kappa = xi^4/16``; its slow
    corrections go into ``a, b``). ``E = (a^2 + b^2) xi^7 / 2`` at the window centre. Measured
    this way ``E`` is constant across the wave zone to ~1e-5 (alpha = 50); a windowed mean
    square of ``H'`` minus a polynomial fluctuates by ~1%. With ``smooth`` also returns the
    window nodes, the fitted smooth part of ``H'`` there and the end-point terms of
    ``int_xs^inf H'^2`` that the average ``E xs^-6 / 6`` misses (the direct integral stops at an
    arbitrary phase: ``O(E xs^-7 / kappa)``, ~1e-4 of ``R`` at alpha = 50).
    """
    ext = _wave_window(xs, xc)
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


def _envelope_fit(x, w, Hp, xs, xc):
    """Fit ``H_osc ~ C xi^-beta cos(...)`` from phase-fitted wave energies across the outer
    half of the wave zone (:func:`_oscillation_energy` on four windows).

    WKB: ``H'_osc ~ (xi^3/4) C xi^-beta cos``, so ``<H'_osc^2> = (C^2/32) xi^(6 - 2 beta)``
    (``beta = 13/2``: ``E = <H'_osc^2> xi^7`` constant).
    """
    ext = _wave_window(xs, xc)
    ends = np.linspace(max(xc + 0.5 * (xs - xc), xc + 2 * ext), xs, 4)
    xm, ms = [], []
    for e in ends:
        E = _oscillation_energy(x, w, Hp, e, xc)
        c = e - 0.5 * _wave_window(e, xc)
        if np.isfinite(E) and E > 0:
            xm.append(c)
            ms.append(E * c ** -7)
    if len(xm) < 3 or max(xm) / min(xm) < 1 + 1e-9:
        return float("nan"), float("nan")
    slope, icpt = np.polyfit(np.log(xm), np.log(ms), 1)
    beta = 3.0 - 0.5 * slope
    return float(math.sqrt(32 * math.exp(icpt))), float(beta)


def _windowed_energy(x, w, Hp, xs, deg=4):
    """:data:`LEGACY` estimate of ``<H'_osc^2 xi^7>`` inside ``xs``: tapered mean square of
    ``H'`` minus a polynomial (~1% scatter; kept so the legacy set-up reproduces its numbers)."""
    lam = 8 * np.pi / xs ** 3
    a = xs - max(1.0, 12 * lam)
    sel = (x > a) & (x < xs)
    xw, hw, ww = x[sel], Hp[sel], w[sel]
    if len(xw) < 3 * deg:
        return float("nan")
    t = (xw - 0.5 * (a + xs)) / (0.5 * (xs - a))
    V = npleg.legvander(t, deg)
    cf, *_ = np.linalg.lstsq(V * np.sqrt(ww)[:, None], hw * np.sqrt(ww), rcond=None)
    r = hw - V @ cf
    taper = ww * np.sin(np.pi * (xw - a) / (xs - a)) ** 2
    return float(np.sum(taper * r * r * xw ** 7) / np.sum(taper))


def _layer_legacy(prob, x, w, Hp, lay):
    """:data:`LEGACY` set-up (no far zone): the smooth part of ``H'`` on the layer nodes by a
    polynomial fit of ``H'`` itself across the layer, and the waves' windowed energy."""
    xs, W, L = prob.xs, prob.W, prob.L
    E = _windowed_energy(x, w, Hp, xs)
    lam = 8 * np.pi / xs ** 3
    a, bnd = xs - max(1.0, 12 * lam), min(xs + W + max(1.0, 12 * lam), L)
    fit = (x > a) & (x < bnd)
    t = (x[fit] - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    cf, *_ = np.linalg.lstsq(npleg.legvander(t, 8), Hp[fit], rcond=None)
    tl = (x[lay] - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    return npleg.legvander(tl, 8) @ cf, E * xs ** -6 / 6.0


def _layer_phase_fit(prob, x, w, Hp, lay):
    """The smooth part of ``H'`` on the layer nodes: a polynomial through the smooth part fitted
    inside (phase fit) and ``H'`` beyond the layer (waves absorbed there); the undamped waves'
    energy ``E xs^-6 / 6`` plus the end-point terms (:func:`_oscillation_energy`)."""
    xs, W, L = prob.xs, prob.W, prob.L
    E, xin, smin, endpoint = _oscillation_energy(x, w, Hp, xs, prob.xc, smooth=True)
    ext = _wave_window(xs, prob.xc)
    a, bnd = xs - ext, min(xs + W + ext, L)
    out = (x > xs + W) & (x < bnd)
    xf = np.concatenate([xin, x[out]])
    yf = np.concatenate([smin, Hp[out]])
    t = (xf - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    cf, *_ = np.linalg.lstsq(npleg.legvander(t, 6), yf, rcond=None)
    tl = (x[lay] - 0.5 * (a + bnd)) / (0.5 * (bnd - a))
    return npleg.legvander(tl, 6) @ cf, E * xs ** -6 / 6.0 + endpoint


def _retraction(prob, Hp, A3, A5):
    """``(1/2) int_{xi_c}^inf H'^2`` with the damped oscillation restored.

    Direct quadrature up to the layer start ``xs`` and beyond the layer; in the layer the smooth
    part only, plus the energy of the waves it absorbs (by a phase fit, or on the LEGACY set-up a
    windowed estimate); the multipole tail beyond ``L``.
    """
    layer = _layer_legacy if prob.unit.anchor == "contact" else _layer_phase_fit
    grid, L, xs = prob.grid, prob.L, prob.xs
    x, w = grid.nodes, grid.weights
    W = prob.W
    inner = x < xs
    tot = w[inner] @ Hp[inner] ** 2
    if prob.res.sponge > 0:
        lay = (x >= xs) & (x < xs + W)
        sm, waves = layer(prob, x, w, Hp, lay)
        tot += w[lay] @ sm ** 2
        rest = x >= xs + W
        tot += w[rest] @ Hp[rest] ** 2
        tot += waves
    else:
        tot = w @ Hp ** 2
    tot += 9 * A3 ** 2 / 7 * L ** -7 + 30 * A3 * A5 / 9 * L ** -9 + 25 * A5 ** 2 / 11 * L ** -11
    return 0.5 * tot


def _result(prob: _Problem, X, hc, alpha, xc):
    grid = prob.grid
    s, b, A3, A5, H, Hp = prob.fields(X, hc)
    x = grid.nodes
    noslip = _retraction(prob, Hp, A3, A5)
    wrap = noslip + (xc ** 3 / (6 * alpha ** 2) if alpha > 0 else 0.0)
    xm = _first_minimum(grid, Hp, s, xc)
    Hm = float((grid.interp_matrix([xm]) @ H)[0]) if np.isfinite(xm) else float("nan")
    C, beta = _envelope_fit(x, grid.weights, Hp, prob.xs, xc)
    out = SimilarityResult(alpha=float(alpha), xi_c=float(xc), xi_m=xm, H_min=Hm,
                            H_prime_0=float(b), retraction_wrap=float(wrap),
                            retraction_noslip=float(noslip), tail_A3=float(A3),
                            tail_A5=float(A5), osc_amplitude=C, osc_exponent=beta,
                            L=float(prob.L), n_nodes=grid.n, xi=x.copy(), H=H.copy(),
                            H_prime=Hp.copy())
    un = prob.unit
    out._unit_spec = (un.grid.breaks.copy(), un.cu, un.us, un.uW, un.uL)  # see problem_of
    return out


# ----------------------------------------------------------------------------------------------
# public solvers
# ----------------------------------------------------------------------------------------------
def _check_alpha(alpha):
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise SimilarityError(f"alpha must be a number, got {alpha!r}") from None
    if not math.isfinite(a):
        raise SimilarityError(f"alpha must be finite, got {alpha!r}")
    if a < 0:
        raise SimilarityError(f"alpha must be >= 0 (0 = point impactor), got {alpha!r}")
    return a


def solve_point(res: Resolution = Resolution(), estimate_error: bool = False) -> SimilarityResult:
    """Point impactor: ``xi_c = 0``, ``H(0) = -1``; no free parameter.

    Parameters
    ----------
    res : Resolution
        Discretisation.
    estimate_error : bool
        Also solve on ``res.coarser()`` and store the differences in ``error_estimate``.

    Returns
    -------
    SimilarityResult
    """
    prob = _Problem(0.0, _count_panels(0.0, res), res)
    out = _result(prob, prob.combine(-1.0, 0.0), -1.0, 0.0, 0.0)
    if estimate_error:
        _attach_error(out, solve_point(res.coarser()))
    return out


def _attach_error(out, other):
    keys = ("xi_c", "xi_m", "H_prime_0", "retraction_wrap", "retraction_noslip", "tail_A3")
    out.error_estimate = {k: abs(getattr(out, k) - getattr(other, k)) for k in keys}


def contact_guess(alpha: float) -> float:
    """Asymptotic estimate of ``xi_c``: ``H'_p(0) alpha (1 + alpha/3)`` capped by ``sqrt(3 alpha)``.

    Small alpha: the sheet leaves the sphere where its slope matches the point-impactor cone,
    ``xi_c ~ H'_p(0) alpha`` (``H'_p(0) ~ 0.8655``); large alpha: Wagner, ``sqrt(3 alpha)``.
    Only used to start the bracket.
    """
    return min(0.8655 * alpha * (1 + alpha / 3), math.sqrt(3 * alpha))


def _alpha_of(prob: "_Problem") -> float:
    """The alpha for which ``prob.xc`` is the contact radius (slope condition, exact)."""
    if getattr(prob, "mu", None) is not None:
        return 1.0 / prob.mu if prob.mu > 0 else float("inf")
    xc = prob.xc
    bh, bd = prob.slope(prob.Xh), prob.slope(prob.Xd)
    # b = bd + hc bh with hc = -1 + xc^2/(2 alpha); slope condition b = xc / alpha
    beta = (bd - bh) / (xc - 0.5 * xc * xc * bh)
    return 1.0 / beta if beta > 0 else float("inf")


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


def _contact_root(alpha, res, lx0, lo, hi, xtol, npan=None):
    """Root in ``log xi_c`` of the slope residual on one grid (fixed in ``u = xi/xi_c0``).

    The grid and its kernels are built once for ``xi_c0 = exp(lx0)``; each trial only rescales
    and refactors (see :class:`_Unit`). Secant from ``lx0`` (the residual
    ``log alpha(xi_c) - log alpha`` is smooth and nearly linear in ``log xi_c``, slope ~ 2),
    bracketed Brent as fallback. A discrete grid can have an isolated, very sharp resonance
    (a pole of ``alpha(xi_c)``; seen at alpha = 150 on the coarser check grid) that Brent would
    return as a "root": the residual at the result is checked and, if it is not small, the
    search is repeated on a grid with one more panel (which moves the resonance).
    Returns ``(lx, problem at lx)``.
    """
    npan = npan or _count_panels(math.exp(lx0), res)
    for attempt in range(3):
        unit = _unit_for(math.exp(lx0), npan + attempt, res)
        last = {}

        def residual(lx):
            prob = _Problem(math.exp(lx), 0, res, unit=unit)
            last.clear()  # keep only the latest problem (dense matrices are large)
            last[lx] = (prob, None)
            a = _alpha_of(prob)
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


def solve_sphere(alpha: float, res: Resolution = Resolution(), estimate_error: bool = False,
                 xtol: float = 1e-12) -> SimilarityResult:
    """Sphere of scaled radius ``alpha``: contact radius from the slope condition.

    For fixed ``xi_c`` the discrete problem gives, in closed form, the ``alpha(xi_c)`` for which
    a trial ``xi_c`` is the contact radius (height and slope continuity at ``xi_c``; see
    :meth:`_Problem._init_tail`; :data:`LEGACY`: two right-hand sides, unit contact height and
    unit disc velocity, the slope being affine in the height). The root
    of ``log alpha(xi_c) - log alpha`` (the slope-matching residual in a nearly linear
    variable) is found in ``log xi_c`` in two stages, each on a grid fixed in ``u = xi/xi_c``
    whose kernels are computed once (:class:`_Unit`): (1) on the cheap ``res.search()`` grid
    built at :func:`contact_guess`, (2) on ``res`` built at the stage-1 root. Each stage is a
    secant iteration (2-4 refactorisations) with a bracketed Brent fallback.

    Parameters
    ----------
    alpha : float
        Scaled sphere radius, ``> 0`` (0 dispatches to :func:`solve_point`).
    res : Resolution
    estimate_error : bool
        Also solve on ``res.coarser()`` and report differences.
    xtol : float
        Tolerance on ``log xi_c``.

    Returns
    -------
    SimilarityResult

    Raises
    ------
    SimilarityError
        ``alpha`` negative or not finite, or no sign change of the residual found.
    """
    alpha = _check_alpha(alpha)
    if alpha == 0:
        return solve_point(res, estimate_error)
    g = contact_guess(alpha)
    lo, hi = math.log(0.6 * g), math.log(1.5 * g)
    lx1, _ = _contact_root(alpha, res.search(), math.log(g), lo, hi, 1e-9)
    lx, prob = _contact_root(alpha, res, lx1, lo, hi, xtol,
                             npan=_count_panels(1.05 * g, res))
    xc = prob.xc
    hc = -1.0 + xc * xc / (2 * alpha)
    out = _result(prob, prob.combine(hc, 1.0), hc, alpha, xc)
    if estimate_error:
        _attach_error(out, solve_sphere(alpha, res.coarser(), xtol=xtol))
    return out


def problem_of(result: SimilarityResult, res: Resolution) -> _Problem:
    """Rebuild the discrete problem that produced ``result`` (same grid), for post-processing
    such as the first correction. ``res`` must be the resolution of that solve."""
    u = result._unit_spec
    return _Problem(result.xi_c, 0, res, unit=_Unit(*u, res))


def solve(alpha: float, res: Resolution = Resolution(), estimate_error: bool = False):
    """Dispatch: ``alpha = 0`` point impactor, ``alpha > 0`` sphere (see the two solvers)."""
    alpha = _check_alpha(alpha)
    if alpha == 0:
        return solve_point(res, estimate_error)
    return solve_sphere(alpha, res, estimate_error)
