"""Impactor deceleration on the similarity solution.

Newton's law for the sphere (mass ``(4/3) pi alpha^3 rho_s/rho`` in units ``rho l*^3``) under the
liquid pressure on the contact disc, ``p = -phi_t = -(1/2) t^(-1/2) (f0 - xi f0_xi)``, the
vertical pull of the sheet tension ``1/r`` at the contact line (slope ``t^(1/2) xi_c0/alpha``)
and gravity gives the upward force ``2 pi t^(1/2) B`` with the bracket

    B = xi_c0/alpha - (1/2) int_0^xi_c0 (f0 - xi f0_xi) xi dxi,

so ``z'' = (3/2) alpha^-3 (rho/rho_s) B t^(1/2) - g l*/V^2`` and, with ``z(0) = alpha``,
``z'(0) = -1``,

    z(t)  = alpha - t + (2/5) alpha^-3 (rho/rho_s) B t^(5/2) - (g l*/(2 V^2)) t^2,
    z'(t) + 1 = alpha^-3 (rho/rho_s) B t^(3/2) - (g l*/V^2) t        (speed lost, units of V).

The constant-speed assumption fails when the deceleration term is comparable to ``t``:
``t_dec = alpha^2 ((2/5)(rho/rho_s) B)^(-2/3)``.

Three routes to ``B`` (used as cross-checks in the tests):

* ``direct``: the formula, with ``f0`` on a disc grid graded toward ``xi_c0`` and ``f0_xi`` by
  panel differentiation;
* ``parts``: integration by parts, ``int_0^c (f - xi f') xi = 3 int_0^c f xi - c^2 f(c)``, on a
  differently graded disc grid with more nodes, no derivative;
* ``momentum``: outside the disc (B4) says ``(1/2)(f0 - xi f0_xi) xi = H0''``, whose integral is
  ``-H0'(xi_c0) = -xi_c0/alpha``; so ``B = -(1/2) int_0^inf (f0 - xi f0_xi) xi = -(3/2) F0`` with
  ``F0 = int_0^inf f0 xi``, and the multipole closure ``A3 = -(2/5) F0`` gives
  ``B = (15/4) A3``: the force on the sphere is read off the far-field tail of the sheet.
  (The absorbing layer modifies (B4) beyond ``xi_s`` slightly, so this route agrees to the
  solver's accuracy, not to rounding.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, asdict

import numpy as np

from .errors import SimilarityError
from .layout import Resolution, disc_grid
from .leading import LeadingFields, leading_fields, neumann_to_dirichlet

__all__ = [
    "DecelerationResult",
    "bracket",
    "bracket_routes",
    "deceleration",
    "impactor_height",
    "speed_lost",
    "deceleration_time",
]


def bracket_routes(lf: LeadingFields, parts_grade: int = None, parts_p: int = None) -> dict:
    """``B`` by the three routes of the module docstring, from :class:`~.leading.LeadingFields`.

    Parameters
    ----------
    lf : LeadingFields
        Leading-order fields of a sphere.
    parts_grade, parts_p : int, optional
        Geometric levels and nodes per panel of the second disc grid of the ``parts`` route
        (default: twice the levels plus 4, and 6 more nodes than ``lf``'s disc grid).

    Returns
    -------
    dict
        ``{"direct": B, "parts": B, "momentum": B}``.
    """
    if lf.alpha <= 0:
        raise SimilarityError("the deceleration bracket needs a sphere (alpha > 0)")
    xc, a = lf.xc, lf.alpha
    y, wy = lf.dgrid.nodes, lf.dgrid.weights
    direct = xc / a - 0.5 * wy @ ((lf.f0_disc - y * lf.f0x_disc) * y)
    # parts: another disc grid, f0 re-evaluated by the ring kernel there and at xi_c0
    p = parts_p or lf.dgrid.p + 6
    grade = parts_grade or 2 * (len(lf.dgrid.breaks) - 2) + 4
    dg2 = disc_grid(xc, p, grade)
    y2, w2 = dg2.nodes, dg2.weights
    tails = [(2.5 * lf.A3, 3.0), (3.5 * lf.A5, 5.0)]
    f2 = neumann_to_dirichlet(lf.grid, lf.g0, np.concatenate([y2, [xc]]), xc, -1.0, None,
                              tails, lf.prob.L)
    parts = xc / a - 0.5 * (3.0 * (w2 @ (f2[:-1] * y2)) - xc * xc * f2[-1])
    momentum = 15.0 / 4.0 * lf.A3
    return {"direct": float(direct), "parts": float(parts), "momentum": float(momentum)}


def bracket(lf: LeadingFields) -> float:
    """The deceleration bracket ``B`` (direct route)."""
    return bracket_routes(lf)["direct"]


def _check(alpha, rho_over_rho_s, gravity):
    if not (alpha > 0 and math.isfinite(alpha)):
        raise SimilarityError(f"deceleration needs a sphere: alpha > 0, got {alpha!r}")
    if not (rho_over_rho_s > 0 and math.isfinite(rho_over_rho_s)):
        raise SimilarityError(f"rho/rho_s must be > 0, got {rho_over_rho_s!r}")
    if not (gravity >= 0 and math.isfinite(gravity)):
        raise SimilarityError(f"gravity g l*/V^2 must be >= 0, got {gravity!r}")


def impactor_height(t, alpha, rho_over_rho_s, B, gravity=0.0):
    """``z(t) = alpha - t + (2/5) alpha^-3 (rho/rho_s) B t^(5/2) - (gravity/2) t^2``."""
    t = np.asarray(t, dtype=float)
    return (alpha - t + 0.4 * alpha ** -3 * rho_over_rho_s * B * t ** 2.5
            - 0.5 * gravity * t ** 2)


def speed_lost(t, alpha, rho_over_rho_s, B, gravity=0.0):
    """``dz/dt + 1 = alpha^-3 (rho/rho_s) B t^(3/2) - gravity t`` (in units of ``V``)."""
    t = np.asarray(t, dtype=float)
    return alpha ** -3 * rho_over_rho_s * B * t ** 1.5 - gravity * t


def deceleration_time(alpha, rho_over_rho_s, B) -> float:
    """``t_dec = alpha^2 ((2/5)(rho/rho_s) B)^(-2/3)`` (inf if ``B <= 0``)."""
    c = 0.4 * rho_over_rho_s * B
    return float(alpha ** 2 * c ** (-2.0 / 3.0)) if c > 0 else float("inf")


@dataclass
class DecelerationResult:
    """Deceleration bracket and trajectory of a sphere (scaled units, see the module docstring).

    Attributes
    ----------
    alpha, rho_over_rho_s, gravity : float
        ``R_s / l*``, liquid over sphere density, ``g l* / V^2``.
    B : float
        Bracket (direct route).
    B_routes : dict
        The three routes of :func:`bracket_routes`.
    t_dec : float
        Where the constant-speed assumption fails.
    """

    alpha: float
    rho_over_rho_s: float
    gravity: float
    B: float
    B_routes: dict
    t_dec: float

    def z(self, t):
        """Impactor height :func:`impactor_height`."""
        return impactor_height(t, self.alpha, self.rho_over_rho_s, self.B, self.gravity)

    def speed_lost(self, t):
        """Speed lost :func:`speed_lost` (units of ``V``)."""
        return speed_lost(t, self.alpha, self.rho_over_rho_s, self.B, self.gravity)

    def summary(self) -> dict:
        """JSON-ready dict of the fields."""
        return asdict(self)


def deceleration(alpha: float, rho_over_rho_s: float, gravity: float = 0.0,
                 res: Resolution = Resolution(), lf: LeadingFields = None) -> DecelerationResult:
    """Bracket ``B``, ``t_dec`` and the trajectory for a sphere (see the module docstring).

    Parameters
    ----------
    alpha, rho_over_rho_s, gravity : float
        ``R_s / l*`` (> 0), liquid over sphere density (> 0), ``g l*/V^2`` (>= 0).
    res : Resolution
        Resolution of the leading solve (if ``lf`` is not given).
    lf : LeadingFields, optional
        Precomputed leading-order fields.
    """
    _check(float(alpha), float(rho_over_rho_s), float(gravity))
    if lf is None:
        lf = leading_fields(alpha, res)
    routes = bracket_routes(lf)
    B = routes["direct"]
    return DecelerationResult(alpha=float(alpha), rho_over_rho_s=float(rho_over_rho_s),
                              gravity=float(gravity), B=B, B_routes=routes,
                              t_dec=deceleration_time(alpha, rho_over_rho_s, B))
