"""Surface operators for the half-space Laplace problem of the transverse wave.

(``docs/model.md``, part B.)

What: discretisations, on a line of composite Gauss-Legendre panels, of

* the Neumann-to-Dirichlet map of the lower half space (inverse of the Dirichlet-to-Neumann map
  ``|k|`` in Hankel space), written as the axisymmetric ring kernel
  ``f(xi) = int_0^inf k(xi, rho) g(rho) d rho``,  ``k = 2 rho K(m) / (pi (xi + rho))``,
  ``m = 4 xi rho / (xi + rho)^2``, with ``K`` the complete elliptic integral of the first kind;
* its closed forms for a uniformly moving disc and for power-law far-field tails;
* the same map for the first azimuthal mode (:func:`radial_ring_kernel`): ``d/dxi`` of a surface
  potential from the derivative of continuous Neumann data, with no numerical differentiation;
* panel-wise spectral differentiation and cumulative (Volterra) integration.

Why: reducing (B1)-(B3) to the surface ``zeta = 0`` turns the similarity problem into a 1-D
integro-differential equation.  The kernel has a logarithmic singularity at ``rho = xi``; it is
split exactly as ``k = A + B log|xi - rho|`` with ``A, B`` smooth (using
``K(m) = S(1-m) - K(1-m) log(1-m) / pi``, ``S`` analytic), and the log part is integrated against
the panel polynomial with exact Legendre moments, so the quadrature stays spectrally accurate for
targets on or near a panel.  Far panels use plain Gauss rules.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial import legendre as npleg
from scipy import special

__all__ = [
    "PanelGrid",
    "panel_matrices",
    "ring_kernel",
    "radial_ring_kernel",
    "potential_matrix",
    "disc_potential",
    "disc_potential_combo",
    "tail_potential",
    "log_density_potential",
    "log_moments",
]

LOG4 = np.log(4.0)


# ----------------------------------------------------------------------------------------------
# Gauss-Legendre panels
# ----------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _gauss(p: int):
    x, w = npleg.leggauss(p)
    return x, w


@lru_cache(maxsize=None)
def panel_matrices(p: int):
    """Reference-panel matrices on [-1, 1] for p Gauss nodes.

    Returns (x, w, Dref, Iref, Vinv) with Dref the spectral differentiation matrix, Iref the
    cumulative integration matrix ``(Iref u)_i = int_{-1}^{x_i} u`` and Vinv mapping nodal
    values to Legendre coefficients.
    """
    x, w = _gauss(p)
    V = npleg.legvander(x, p - 1)  # V[i, k] = P_k(x_i)
    Vinv = (V * w[:, None]).T * ((2 * np.arange(p) + 1) / 2.0)[:, None]
    # derivative
    Dref = np.zeros((p, p))
    for k in range(p):
        c = np.zeros(p)
        c[k] = 1.0
        Dref[:, :] += np.outer(npleg.legval(x, npleg.legder(c)), Vinv[k])
    Iref = np.zeros((p, p))
    for k in range(p):
        c = np.zeros(p)
        c[k] = 1.0
        Iref += np.outer(npleg.legval(x, npleg.legint(c, lbnd=-1)), Vinv[k])
    return x, w, Dref, Iref, Vinv


@dataclass
class PanelGrid:
    """Composite Gauss-Legendre discretisation of ``[breaks[0], breaks[-1]]``.

    Parameters
    ----------
    breaks : array_like
        Increasing panel end points.
    p : int
        Gauss nodes per panel.
    """

    breaks: np.ndarray
    p: int = 16

    def __post_init__(self):
        self.breaks = np.asarray(self.breaks, dtype=float)
        if np.any(np.diff(self.breaks) <= 0):
            raise ValueError("panel breaks must increase")
        x, w, _, _, _ = panel_matrices(self.p)
        a, b = self.breaks[:-1], self.breaks[1:]
        self.half = 0.5 * (b - a)
        self.mid = 0.5 * (a + b)
        self.nodes = (self.mid[:, None] + self.half[:, None] * x[None, :]).ravel()
        self.weights = (self.half[:, None] * w[None, :]).ravel()
        self.npanel = len(a)
        self.n = self.npanel * self.p

    @property
    def a(self) -> float:
        return float(self.breaks[0])

    @property
    def b(self) -> float:
        return float(self.breaks[-1])

    def diff_matrix(self) -> np.ndarray:
        """Block-diagonal spectral differentiation matrix (d/dxi on each panel)."""
        _, _, Dref, _, _ = panel_matrices(self.p)
        D = np.zeros((self.n, self.n))
        p = self.p
        for j in range(self.npanel):
            D[j * p:(j + 1) * p, j * p:(j + 1) * p] = Dref / self.half[j]
        return D

    def upwind_diff_matrix(self) -> np.ndarray:
        """d/dxi with the panels coupled from the right (discontinuous-Galerkin strong form,
        upwind flux from the next panel): on panel j,
        ``(D u)_i + (l_i(1) / w_i) (u_{j+1}(a_{j+1}) - u_j(b_j)) / half_j``, with ``l_i`` the
        Lagrange basis and ``w_i`` the Gauss weights on [-1, 1]; the last panel has no neighbour.

        For a smooth ``u`` it differs from :meth:`diff_matrix` by the (spectrally small) jumps
        of the panel polynomials. Why: the block-diagonal derivative is nilpotent on each panel,
        so a term ``u - c u'`` with ``c`` comparable to ``h / p^2`` has no well-posed panel-local
        inverse (condition number ~1e2 at p = 12, 8e4 at 20, 4e8 at 28 for the absorbing layer's
        ``c = h ppw / (8 pi)``); with the inflow value from the right neighbour (the direction in
        which ``u - c u' = r`` is well posed, ``c > 0``) the local blocks have condition ~4-30."""
        p = self.p
        _, w, _, _, Vinv = panel_matrices(p)
        eR = npleg.legvander(np.array([1.0]), p - 1)[0] @ Vinv  # l_i(1)
        eL = npleg.legvander(np.array([-1.0]), p - 1)[0] @ Vinv  # l_i(-1)
        D = self.diff_matrix()
        lift = eR / w
        for j in range(self.npanel - 1):
            sl, nx = slice(j * p, (j + 1) * p), slice((j + 1) * p, (j + 2) * p)
            D[sl, sl] -= np.outer(lift, eR) / self.half[j]
            D[sl, nx] += np.outer(lift, eL) / self.half[j]
        return D

    def cumint_matrix(self) -> np.ndarray:
        """Matrix ``C`` with ``(C u)_i = int_{a}^{xi_i} u``, spectrally accurate."""
        _, w, _, Iref, _ = panel_matrices(self.p)
        p = self.p
        C = np.zeros((self.n, self.n))
        for j in range(self.npanel):
            sl = slice(j * p, (j + 1) * p)
            C[sl, sl] = Iref * self.half[j]
            if j > 0:
                C[sl, : j * p] = self.weights[None, : j * p]
        return C

    def right_cumint(self, M: np.ndarray) -> np.ndarray:
        """``M @ C`` for the cumulative integration matrix ``C``, in O(rows * n * p)."""
        _, _, _, Iref, _ = panel_matrices(self.p)
        p, npan = self.p, self.npanel
        M3 = M.reshape(M.shape[0], npan, p)
        S = M3.sum(axis=2)  # (rows, npan)
        later = np.cumsum(S[:, ::-1], axis=1)[:, ::-1] - S  # sum over panels after j
        out = later[:, :, None] * self.weights.reshape(npan, p)[None, :, :]
        out += np.einsum("rki,ij->rkj", M3, Iref) * self.half[None, :, None]
        return out.reshape(M.shape[0], self.n)

    def interp_matrix(self, xq: np.ndarray) -> np.ndarray:
        """Matrix evaluating the panel interpolant at points ``xq`` (inside the grid)."""
        xq = np.atleast_1d(np.asarray(xq, dtype=float))
        _, _, _, _, Vinv = panel_matrices(self.p)
        j = np.clip(np.searchsorted(self.breaks, xq, side="right") - 1, 0, self.npanel - 1)
        t = (xq - self.mid[j]) / self.half[j]
        P = npleg.legvander(t, self.p - 1) @ Vinv  # (nq, p)
        M = np.zeros((len(xq), self.n))
        for i, jj in enumerate(j):
            M[i, jj * self.p:(jj + 1) * self.p] = P[i]
        return M

    def panel_of(self, xq):
        return np.clip(np.searchsorted(self.breaks, xq, side="right") - 1, 0, self.npanel - 1)


# ----------------------------------------------------------------------------------------------
# kernel
# ----------------------------------------------------------------------------------------------
def ring_kernel(xi, rho):
    """Ring kernel ``k(xi, rho) = 2 rho K(m) / (pi (xi + rho))`` of the Neumann-to-Dirichlet map.

    ``f(xi) = int_0^inf k(xi, rho) g(rho) d rho`` is the surface value of the harmonic function in
    ``zeta < 0`` that decays at infinity and has ``df/dzeta = g`` on ``zeta = 0``.

    Parameters
    ----------
    xi, rho : array_like
        Target and source radii (broadcast), ``xi + rho > 0``.

    Returns
    -------
    ndarray
        Kernel values (``+inf`` at ``xi == rho``).
    """
    xi = np.asarray(xi, dtype=float)
    rho = np.asarray(rho, dtype=float)
    s = xi + rho
    m1 = ((xi - rho) / s) ** 2
    with np.errstate(divide="ignore"):
        return 2.0 * rho / (np.pi * s) * special.ellipkm1(m1)


def _kernel_split(xi, rho):
    """Smooth parts ``A, B`` with ``k(xi, rho) = A + B log|xi - rho|`` (for rho ~ xi)."""
    s = xi + rho
    m1 = ((xi - rho) / s) ** 2
    c = 2.0 * rho / (np.pi * s)
    Km1 = special.ellipk(m1)  # K(1 - m) with 1 - m = m1
    with np.errstate(divide="ignore", invalid="ignore"):
        S = special.ellipkm1(m1) + Km1 * np.log(m1) / np.pi
    S = np.where(m1 < 1e-300, LOG4, S)
    A = c * (S + (2.0 / np.pi) * Km1 * np.log(s))
    B = -(2.0 / np.pi) * c * Km1
    return A, B


def radial_ring_kernel(xi, rho):
    """Ring kernel of the first azimuthal mode, ``k1 = (2 rho / (pi s)) ((2 - m) K - 2 E) / m``.

    ``s = xi + rho``, ``m = 4 xi rho / s^2``. If ``f = int k(xi, rho) g(rho) d rho`` (the
    axisymmetric map of :func:`ring_kernel`) and ``g`` is continuous, then
    ``df/dxi = int k1(xi, rho) g'(rho) d rho``: ``phi_r`` is the harmonic function of azimuthal
    mode 1 whose normal derivative on ``zeta = 0`` is ``g'``. So the radial derivative of a surface
    potential needs no differentiation of computed values (``k1 = (rho/2pi) int_0^2pi cos t /
    |x - y| dt``).

    Parameters
    ----------
    xi, rho : array_like
        Target and source radii (broadcast), ``xi, rho >= 0``, ``xi + rho > 0``.
    """
    xi = np.asarray(xi, dtype=float)
    rho = np.asarray(rho, dtype=float)
    s = xi + rho
    m = np.minimum(4.0 * xi * rho / (s * s), 1.0)  # (rounding can put it an ulp above 1)
    m1 = ((xi - rho) / s) ** 2
    out = np.empty(np.broadcast(xi, rho).shape)
    m, m1, s, rho = np.broadcast_arrays(m, m1, s, rho)
    lo = m < 0.6  # ((2 - m) K - 2 E) / m = (pi m / 16) 2F1(3/2, 3/2; 3; m): no cancellation
    out[lo] = np.pi / 16.0 * m[lo] * special.hyp2f1(1.5, 1.5, 3.0, m[lo])
    hi = ~lo
    with np.errstate(divide="ignore"):
        out[hi] = ((2.0 - m[hi]) * special.ellipkm1(m1[hi]) - 2.0 * special.ellipe(m[hi])) / m[hi]
    return 2.0 * rho / (np.pi * s) * out


def _radial_kernel_split(xi, rho):
    """Smooth parts ``A, B`` with ``k1(xi, rho) = A + B log|xi - rho|`` (for rho ~ xi).

    ``K(m) = S_K - K(m1) log(m1) / pi`` and ``E(m) = S_E - ((K(m1) - E(m1)) / pi) log(m1)``
    (``m1 = 1 - m``, ``S_K, S_E`` analytic in ``m1``), ``log m1 = 2 log|xi - rho| - 2 log s``."""
    s = xi + rho
    m1 = ((xi - rho) / s) ** 2
    m = 1.0 - m1  # = 4 xi rho / s^2, never above 1
    c = 2.0 * rho / (np.pi * s)
    Km1, Em1 = special.ellipk(m1), special.ellipe(m1)
    cE = (Km1 - Em1) / np.pi
    with np.errstate(divide="ignore", invalid="ignore"):
        lm = np.log(m1)
        SK = special.ellipkm1(m1) + Km1 * lm / np.pi
        SE = special.ellipe(m) + cE * lm
    SK = np.where(m1 < 1e-300, LOG4, SK)
    SE = np.where(m1 < 1e-300, 1.0, SE)
    beta = (-(2.0 - m) * Km1 / np.pi + 2.0 * cE) / m  # coefficient of log m1
    A = c * (((2.0 - m) * SK - 2.0 * SE) / m - 2.0 * beta * np.log(s))
    B = 2.0 * c * beta
    return A, B


# ----------------------------------------------------------------------------------------------
# Legendre log moments  M_k(x) = int_{-1}^{1} P_k(t) log|x - t| dt
# ----------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _graded_rule(q: int = 16, levels: int = 26):
    """Gauss rule on [-1, 1] graded dyadically toward t = 1."""
    xg, wg = _gauss(q)
    edges = [-1.0, 0.0] + [1.0 - 2.0 ** (-j) for j in range(1, levels)] + [1.0]
    edges = np.array(sorted(set(edges)))
    a, b = edges[:-1], edges[1:]
    t = (0.5 * (a + b))[:, None] + (0.5 * (b - a))[:, None] * xg[None, :]
    w = (0.5 * (b - a))[:, None] * wg[None, :]
    return t.ravel(), w.ravel()


def log_moments(x, kmax: int) -> np.ndarray:
    """Legendre moments of the logarithm, ``M_k(x) = int_{-1}^1 P_k(t) log|x - t| dt``.

    Exact recurrence (via Legendre functions of the second kind) for ``|x| < 1``, closed forms at
    ``x = +-1`` (a panel end: the contact point, where a graded rule loses digits), a dyadically
    graded Gauss rule toward the nearest end point for ``|x| > 1``.

    Parameters
    ----------
    x : array_like
        Points (local panel coordinate).
    kmax : int
        Number of moments (k = 0 .. kmax-1).

    Returns
    -------
    ndarray, shape (len(x), kmax)
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    M = np.empty((len(x), kmax))
    inside = np.abs(x) < 1.0
    if np.any(inside):
        xi = x[inside]
        Q = np.empty((len(xi), kmax + 1))
        Q[:, 0] = 0.5 * np.log((1 + xi) / (1 - xi))
        if kmax >= 1:
            Q[:, 1] = xi * Q[:, 0] - 1.0
        for n in range(1, kmax):
            Q[:, n + 1] = ((2 * n + 1) * xi * Q[:, n] - n * Q[:, n - 1]) / (n + 1)
        Mi = np.empty((len(xi), kmax))
        Mi[:, 0] = (xi + 1) * np.log(1 + xi) - (xi - 1) * np.log(1 - xi) - 2.0
        for k in range(1, kmax):
            Mi[:, k] = 2.0 * (Q[:, k + 1] - Q[:, k - 1]) / (2 * k + 1)
        M[inside] = Mi
    ends = np.abs(x) == 1.0  # M_0(1) = 2 log 2 - 2, M_k(1) = -2 / (k (k + 1)); M_k(-1) = (-1)^k M_k(1)
    if np.any(ends):
        k = np.arange(1, kmax)
        M1 = np.concatenate([[2.0 * np.log(2.0) - 2.0], -2.0 / (k * (k + 1.0))])[:kmax]
        M[ends] = np.where(x[ends, None] > 0, M1[None, :], M1[None, :] * (-1.0) ** np.arange(kmax))
    out = ~inside & ~ends
    if np.any(out):
        xo = x[out]
        t, w = _graded_rule()
        sgn = np.where(xo >= 0, 1.0, -1.0)  # reflect so the nearest end is t = +1
        P = npleg.legvander(t, kmax - 1)  # (nt, kmax)
        L = np.log(np.abs((sgn * xo)[:, None] - t[None, :]))  # (nx, nt)
        Mo = (L * w[None, :]) @ P
        # reflection t -> -t multiplies P_k by (-1)^k
        par = (-1.0) ** np.arange(kmax)
        Mo = np.where(sgn[:, None] > 0, Mo, Mo * par[None, :])
        M[out] = Mo
    return M


# ----------------------------------------------------------------------------------------------
# potential matrix
# ----------------------------------------------------------------------------------------------
def potential_matrix(grid: PanelGrid, targets, near: float = 1.0,
                     radial: bool = False) -> np.ndarray:
    """Matrix of the ring-kernel integral over the panels of ``grid``.

    ``(M g)_i ~ int_{grid} k(targets_i, rho) g(rho) d rho`` for ``g`` sampled at ``grid.nodes``.

    Parameters
    ----------
    grid : PanelGrid
    targets : array_like
        Target radii (> 0 or on the grid).
    near : float
        A panel is "near" a target closer than ``near`` panel lengths; near pairs use the
        log-split product rule, far pairs plain Gauss.
    radial : bool
        Use the first-mode kernel :func:`radial_ring_kernel` (``M g'`` is then ``d/dxi`` of the
        axisymmetric potential of ``g``).

    Returns
    -------
    ndarray, shape (len(targets), grid.n)
    """
    targets = np.atleast_1d(np.asarray(targets, dtype=float))
    p = grid.p
    xg, wg, _, _, Vinv = panel_matrices(p)
    rho = grid.nodes
    kernel, split = ((radial_ring_kernel, _radial_kernel_split) if radial
                     else (ring_kernel, _kernel_split))
    M = grid.weights[None, :] * kernel(targets[:, None], rho[None, :])
    # near pairs
    a, b = grid.breaks[:-1], grid.breaks[1:]
    h = b - a
    dist = np.maximum(np.maximum(a[None, :] - targets[:, None], targets[:, None] - b[None, :]), 0)
    ii, jj = np.nonzero(dist < near * h[None, :])
    if len(ii):
        xloc = (targets[ii] - grid.mid[jj]) / grid.half[jj]
        Mom = log_moments(xloc, p)  # (npair, p)
        # product weights for the Lagrange basis at Gauss nodes: Lam_q = sum_k Vinv[k,q] M_k
        Lam = Mom @ Vinv  # (npair, p)
        idx = jj[:, None] * p + np.arange(p)[None, :]
        r = rho[idx]
        A, B = split(targets[ii][:, None], r)
        hh = grid.half[jj][:, None]
        W = (hh * wg[None, :]) * (A + B * np.log(hh)) + hh * Lam * B
        M[ii[:, None], idx] = W
    return M


def disc_potential(xi, c: float):
    """Surface potential of a uniform unit source on the disc ``rho < c``.

    ``D(xi) = int_0^c k(xi, rho) d rho = (2 c / pi) E(xi^2/c^2)`` for ``xi <= c`` and
    ``(2 xi / pi) [E(m) - (1 - m) K(m)]``, ``m = c^2/xi^2`` for ``xi > c``.
    """
    xi = np.asarray(xi, dtype=float)
    out = np.empty_like(xi)
    ins = xi <= c
    out[ins] = 2 * c / np.pi * special.ellipe((xi[ins] / c) ** 2)
    m = (c / xi[~ins]) ** 2
    out[~ins] = 2 * xi[~ins] / np.pi * (special.ellipe(m) - (1 - m) * special.ellipk(m))
    return out


def disc_potential_combo(xi, c: float):
    """``D - xi D'`` for the uniform disc, ``xi > c``: ``(2 c^2 / (pi xi)) K(c^2/xi^2)``."""
    xi = np.asarray(xi, dtype=float)
    return 2 * c * c / (np.pi * xi) * special.ellipk((c / xi) ** 2)


@lru_cache(maxsize=64)
def _tail_rule(q: int = 12, levels: int = 24):
    t, w = _graded_rule(q, levels)
    u = 0.5 * (t + 1.0)  # (0, 1], graded toward u = 1
    return u, 0.5 * w


def tail_potential(targets, L: float, power: float, radial: bool = False) -> np.ndarray:
    """``int_L^inf k(xi, rho) rho^(-power) d rho`` for targets ``xi < L`` (power > 1).

    Uses ``rho = L / u`` with a Gauss rule graded toward ``u = 1``. ``radial``: the first-mode
    kernel :func:`radial_ring_kernel` instead.
    """
    targets = np.atleast_1d(np.asarray(targets, dtype=float))
    u, w = _tail_rule()
    rho = L / u
    K = (radial_ring_kernel if radial else ring_kernel)(targets[:, None], rho[None, :])
    return L ** (1 - power) * (K * (u ** (power - 2) * w)[None, :]).sum(axis=1)


def _two_sided_rule(p: float, q: float):
    """Nodes and weights on ``[p, q]`` graded dyadically toward both ends (log singularities)."""
    t, w = _graded_rule()  # graded toward t = +1 on [-1, 1]
    m, hh = 0.5 * (p + q), 0.25 * (q - p)
    right = m + hh * (1.0 + t)  # [m, q], graded toward q
    left = m - hh * (1.0 + t)  # [p, m], graded toward p
    return np.concatenate([left, right]), np.concatenate([hh * w, hh * w])


def log_density_potential(a: float, b: float, c: float, targets) -> np.ndarray:
    """``int_a^b k(xi, rho) log|rho - c| d rho`` for an end point ``c`` of ``[a, b]``.

    The potential of a logarithmically singular density on one panel (the first correction's
    forcing is ``~ log|xi - xi_c0|`` at the contact point), which the panel rules, exact for
    polynomial densities, integrate only to ``O(h / p^2)``. Gauss rules graded dyadically toward
    the singular points: toward ``c`` for targets beyond ``c`` or farther than one panel length
    from the other end; toward both ends of ``[a, x]`` and ``[x, b]`` for a target ``x`` on the
    panel, and of ``[a, b]`` for one close to its other end. Relative accuracy ~1e-12.

    Parameters
    ----------
    a, b : float
        The panel, ``a < b``.
    c : float
        ``a`` or ``b``: where the logarithm is singular.
    targets : array_like
        Target radii (> 0).
    """
    targets = np.atleast_1d(np.asarray(targets, dtype=float))
    if c not in (a, b):
        raise ValueError("c must be an end point of the panel")
    h = b - a
    t, w = _graded_rule()  # graded toward t = +1
    sgn = 1.0 if c == b else -1.0
    rho = 0.5 * (a + b) + sgn * 0.5 * h * t
    wr = 0.5 * h * w * np.log(0.5 * h * (1.0 - t))  # |rho - c|, without rounding rho onto c
    if c == b:
        near = (targets > a - h) & (targets < b)
    else:
        near = (targets > a) & (targets < b + h)
    out = np.empty(len(targets))
    far = ~near
    if np.any(far):
        out[far] = ring_kernel(targets[far][:, None], rho[None, :]) @ wr
    for i in np.nonzero(near)[0]:
        x = targets[i]
        pieces = [(a, x), (x, b)] if a < x < b else [(a, b)]
        val = 0.0
        for p, q in pieces:
            r, wq = _two_sided_rule(p, q)
            with np.errstate(divide="ignore", invalid="ignore"):
                g = ring_kernel(x, r) * np.log(np.abs(r - c))
            # nodes that round onto a singular point carry a negligible weight
            val += float(np.where(np.isfinite(g), g, 0.0) @ wq)
        out[i] = val
    return out
