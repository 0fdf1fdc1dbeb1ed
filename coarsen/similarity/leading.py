"""Leading-order surface fields, shared by the first correction and the deceleration.

What: :func:`leading_fields` rebuilds the leading-order discrete problem of a solve on its own
grid and returns :class:`LeadingFields`: ``H0, H0', H0''``, the Neumann data
``g0 = H0 - xi H0'/2`` and its derivative, and the surface potential ``f0`` with ``f0_xi`` on
the outer grid ``(xi_c0, L)`` and on the contact disc ``(0, xi_c0)``. ``f0`` is obtained from
the Neumann data (disc ``-1``, outside ``g0``, multipole tail beyond ``L``) by the ring kernel,
:func:`neumann_to_dirichlet`; ``f0_xi`` without differentiating ``f0``: by the ring kernel of the
first azimuthal mode applied to ``g0'`` (:func:`radial_potential`; ``g0`` is continuous at
``xi_c0`` and at ``L``), and ``H0''(xi_c0+)`` from (B4) at the contact point itself (``H0pp_c``).
The leading-order solve and its ``H0, H0', H0''`` at the nodes are untouched.

Why a module of its own: the first correction (:mod:`.correction`, its forcing) and the
impactor deceleration (:mod:`.deceleration`, the pressure on the disc) both need these fields;
neither should import the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import check_alpha
from .layout import Resolution, disc_grid
from .result import SimilarityResult
from .solve import problem_of, solve
from .surface import PanelGrid, disc_potential, panel_matrices, potential_matrix, tail_potential
from .unit import ContactProblem

__all__ = ["LeadingFields", "contact_panel", "leading_fields", "neumann_to_dirichlet",
           "panel_diff", "radial_potential"]


def neumann_to_dirichlet(grid: PanelGrid, g_out, targets, xc: float, disc_g, dgrid: PanelGrid,
                         tails, L: float, M_out=None):
    """``f`` at ``targets`` from outer Neumann data, disc data and power tails beyond ``L``.

    Parameters
    ----------
    grid : PanelGrid
        Outer grid ``(xc, L)``; ``g_out`` its nodal Neumann data.
    targets : array_like
    xc : float
        Contact radius (0: no disc).
    disc_g : float or ndarray
        Uniform disc data (a number, closed form) or nodal values on ``dgrid``.
    dgrid : PanelGrid or None
    tails : list of (float, float)
        ``(coefficient, power)`` for Neumann data ``c xi^-power`` beyond ``L``.
    M_out : ndarray, optional
        ``potential_matrix(grid, targets)`` if already at hand.
    """
    M = potential_matrix(grid, targets) if M_out is None else M_out
    f = M @ g_out
    if xc > 0:
        if np.ndim(disc_g) == 0:
            f = f + disc_g * disc_potential(targets, xc)
        else:
            f = f + potential_matrix(dgrid, targets) @ disc_g
    for c, pw in tails:
        f = f + c * tail_potential(targets, L, pw)
    return f


@dataclass(eq=False)
class LeadingFields:
    """Leading-order surface fields on the outer grid ``(xi_c0, L)`` and the disc ``(0, xi_c0)``.

    Attributes
    ----------
    result : SimilarityResult
        The leading-order solve.
    prob : ContactProblem
        Its discrete problem (grid, layer, truncation).
    alpha, xc, hc : float
        Scaled radius, contact radius ``xi_c0`` and contact height ``H0(xi_c0)``.
    A3, A5 : float
        Tail ``H0 ~ A3 xi^-3 + A5 xi^-5`` beyond ``L``.
    x, H0, H0p, H0pp, g0, g0p, f0, f0x : ndarray
        Outer nodes and the fields there.
    dgrid, y, f0_disc, f0x_disc, H0_disc : PanelGrid, ndarray
        Disc grid, its nodes and the fields there (``None`` for the point impactor).
    M_out : ndarray
        Potential matrix of the outer grid at its own nodes.
    kink : float
        Jump ``J = g0'(xi_c0+) - g0'(xi_c0-)`` of the slope of the Neumann data at contact
        (0 for the point impactor).
    H0pp_c : float
        ``H0''(xi_c0+)`` from (B4) at the contact point (sphere; for the point impactor the
        panel polynomial's value at 0).
    """

    result: SimilarityResult
    prob: ContactProblem
    alpha: float
    xc: float
    hc: float
    A3: float
    A5: float
    x: np.ndarray
    H0: np.ndarray
    H0p: np.ndarray
    H0pp: np.ndarray
    g0: np.ndarray
    g0p: np.ndarray
    f0: np.ndarray
    f0x: np.ndarray
    dgrid: PanelGrid = None
    y: np.ndarray = None
    f0_disc: np.ndarray = None
    f0x_disc: np.ndarray = None
    H0_disc: np.ndarray = None
    M_out: np.ndarray = None
    kink: float = 0.0
    H0pp_c: float = float("nan")

    @property
    def grid(self) -> PanelGrid:
        """The outer grid."""
        return self.prob.grid

    @cached_property
    def D(self) -> np.ndarray:
        """Panel-wise spectral ``d/dxi`` on the outer grid."""
        return self.grid.diff_matrix()

    @property
    def tails(self):
        """Neumann data ``g0`` beyond ``L`` as ``(coefficient, power)`` pairs."""
        return [(2.5 * self.A3, 3.0), (3.5 * self.A5, 5.0)]

    def H0pp_at(self, xq) -> np.ndarray:
        """``H0''`` (outer side) at points of ``[xi_c0, L]`` from the panel polynomial."""
        return self.grid.interp_matrix(np.atleast_1d(xq)) @ self.H0pp


def leading_fields(alpha: float, res: Resolution = Resolution(),
                   result: SimilarityResult = None, disc_grade: int = None) -> LeadingFields:
    """Leading-order solution plus ``f0`` and its derivatives on the surface.

    Parameters
    ----------
    alpha : float
        Scaled sphere radius (0: point impactor).
    res : Resolution
        Resolution of the leading solve (and of ``result``, if given).
    result : SimilarityResult, optional
        An existing full ``solve(alpha, res)`` (saves one solve).
    disc_grade : int, optional
        Geometric panels of the disc grid toward ``xi_c0`` (default ``res.grade``).
    """
    alpha = check_alpha(alpha)
    r = result if result is not None else solve(alpha, res)
    xc = float(r.xi_c)
    prob = problem_of(r, res)  # the very grid the solver used
    s, b, A3, A5, H, Hp = prob.fields()
    hc = -1.0 + (0.5 * xc * xc * prob.mu if alpha > 0 else 0.0)
    grid = prob.grid
    x = grid.nodes
    g0 = H - 0.5 * x * Hp
    g0p = 0.5 * Hp - 0.5 * x * s
    tails = [(2.5 * A3, 3.0), (3.5 * A5, 5.0)]
    dg = disc_grid(xc, res.p, disc_grade or res.grade) if xc > 0 else None
    M_out = potential_matrix(grid, x)
    f0 = neumann_to_dirichlet(grid, g0, x, xc, -1.0, dg, tails, prob.L, M_out=M_out)
    out = LeadingFields(result=r, prob=prob, alpha=alpha, xc=xc, hc=hc, A3=float(A3),
                        A5=float(A5), x=x, H0=H, H0p=Hp, H0pp=s, g0=g0, g0p=g0p, f0=f0,
                        f0x=None, M_out=M_out)
    # f0_xi by the first-mode map of g0' (no differentiation of a computed potential: on the
    # graded contact panels that loses ~1e-5 of H0'' at xi_c0, and the panel derivative of
    # f0 ~ u^2 log|u| is inexact there)
    dtails = [(-pw * c, pw + 1.0) for c, pw in tails]
    out.f0x = radial_potential(grid, g0p, x, dtails, prob.L)
    # H0''(xi_c0+) from (B4) at the contact point itself: the panel polynomial of the solve's
    # s, extrapolated to xi_c0, is off by ~1e-5 relative (s ~ u log u there) and moves with the
    # grading; this one agrees to ~1e-8 across gradings 7..19
    if alpha > 0:
        f0c = neumann_to_dirichlet(grid, g0, [xc], xc, -1.0, dg, tails, prob.L)[0]
        f0xc = radial_potential(grid, g0p, [xc], dtails, prob.L)[0]
        out.H0pp_c = float(0.5 * xc * (f0c - xc * f0xc))
    else:
        out.H0pp_c = float((grid.interp_matrix([0.0]) @ s)[0])  # (not used)
    if xc > 0:
        y = dg.nodes
        f0d = neumann_to_dirichlet(grid, g0, y, xc, -1.0, dg, tails, prob.L)
        out.dgrid, out.y, out.f0_disc = dg, y, f0d
        out.f0x_disc = radial_potential(grid, g0p, y, dtails, prob.L)  # g0' = 0 on the disc
        out.H0_disc = -1.0 + y * y / (2 * alpha)
        # the kink of g0 at contact, J = g0'(xi_c0+) = (H0'(xi_c0) - xi_c0 H0''(xi_c0+)) / 2,
        # makes f0_xi ~ -(J/pi) u log|u| (u = xi - xi_c0) on both sides
        out.kink = float(0.5 * (xc * prob.mu - xc * out.H0pp_c))
    return out


def radial_potential(grid: PanelGrid, dg_out, targets, dtails, L: float) -> np.ndarray:
    """``d/dxi`` of the surface potential at ``targets``, from the derivative ``dg_out`` of
    continuous Neumann data on ``grid`` (zero on the contact disc) and the derivatives of its
    power tails beyond ``L`` (``(coefficient, power)`` pairs): the first-mode ring kernel
    (:func:`~.surface.radial_ring_kernel`)."""
    f = potential_matrix(grid, targets, radial=True) @ dg_out
    for c, pw in dtails:
        f = f + c * tail_potential(targets, L, pw, radial=True)
    return f


def contact_panel(grid: PanelGrid, which: str) -> slice:
    """Node slice of the first or last panel of ``grid`` (the one touching the contact)."""
    p = grid.p
    return slice(0, p) if which == "first" else slice(grid.n - p, grid.n)


def panel_diff(grid: PanelGrid, sl: slice) -> np.ndarray:
    """Spectral ``d/dxi`` on the single panel of node slice ``sl``."""
    _, _, Dref, _, _ = panel_matrices(grid.p)
    return Dref / grid.half[sl.start // grid.p]
