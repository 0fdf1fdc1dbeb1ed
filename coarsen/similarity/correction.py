"""First correction to the transverse-wave similarity solution (issue 6, the source's appendix).

What: with ``w = t H0 + t^(3/2) H1``, ``phi = t^(1/2) f0 + t f1`` and
``xi_c = t^(1/2) xi_c0 + t xi_c1``, the neglected nonlinear terms (the surface conditions
transferred from ``z = w`` to ``z = 0`` by one Taylor step, the advective term of the kinematic
condition and the Bernoulli term ``|grad phi|^2 / 2``) give a linear problem for ``(H1, f1)``:
``f1`` harmonic in ``zeta < 0``, ``df1/dxi = 0`` at 0, ``H1, f1 -> 0`` far away, ``H1 = 0`` on the
contact disc and, on ``zeta = 0``,

    df1/dzeta = q                                         xi <= xi_c0   (body)
    df1/dzeta = (3/2) H1 - (1/2) xi H1' + q               xi >  xi_c0   (kinematic)
    f1 - (1/2) xi f1_xi - H1''/xi = R                     xi >  xi_c0   (dynamic)

with the known right-hand sides (from the leading order ``f0, H0``)

    q = -H0 f0_zz + H0' f0_xi = (1/xi) d/dxi (xi H0 f0_xi)    (both regions: H0' = xi/alpha on
                                                            the disc, H0 is C^1 at xi_c0)
    R = (1/2) xi H0 f0_zxi - (1/2) (f0_xi^2 + f0_zeta^2),   f0_zeta = g0 = H0 - xi H0'/2,
                                                            f0_zxi = g0'.

The divergence form of ``q`` is the surface Laplace identity ``f_zz = -(1/xi)(xi f_xi)_xi``
combined with the product rule; it needs only the first derivative of ``f0`` (which has a
``(xi - xi_c0) log`` behaviour at the contact edge, where ``g0`` has a kink).

Contact: continuity of height and slope at ``r_c`` to order ``t`` gives ``H1(xi_c0) = 0`` (an
input) and ``xi_c1 = H1'(xi_c0) / (1/alpha - H0''(xi_c0+))`` (an output); at the wavefront
``H0'(xi_m0) = 0`` and a Taylor step gives ``xi_m1 = -H1'(xi_m0) / H0''(xi_m0)``, so
``r_m = xi_m0 t^(1/2) + xi_m1 t``. Point impactor (``alpha = 0``): no contact disc; the body
position is exactly ``w(0) = -t``, so ``H1(0) = 0`` and only ``xi_m1`` is defined.

How: the same surface reduction as the leading order (:mod:`.solve`, on its
:data:`~.solve.LEGACY` set-up: contact-anchored, no far zone): the ring kernel of
:mod:`.surface` on the leading order's own panel grid (geometric toward ``xi_c0``, wavelength
resolved, absorbing layer, multipole tail), unknowns ``s1 = H1''``, ``b1 = H1'(xi_c0)`` and the
tail ``H1 ~ B3 xi^-3 + B5 xi^-5`` beyond ``L``. The correction operator is the leading one with
the similarity exponents shifted (``m = 3/2`` instead of 1): its far-field waves have the same
local wavenumber ``xi^3/4``, so the same dashpot absorbs them. The tail constants follow as in
the leading order: ``g1 ~ 3 B3 xi^-3 + 4 B5 xi^-5``, and the multipole relations
``g ~ -F0 xi^-3 - (9/4) F2 xi^-5`` (``F0, F2`` the first moments of ``f1``) give
``B3 = -F0/3``, ``B5 = -(9/16) F2``.

Caveat (not a bug, a property of the expansion): the forcing contains the leading-order waves
(``H0_osc ~ xi^-13/2 cos(xi^4/16)``) at their own wavenumber, so ``H1`` has a secularly growing
oscillatory part (the expansion of a phase shift); the correction is meant for the contact
region and the wavefront, not the far field. The absorbing layer removes it before ``L``; the
convergence estimate includes a change of ``L``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict, replace

import numpy as np
from scipy import linalg

from .solve import (
    LEGACY,
    Resolution,
    SimilarityError,
    SimilarityResult,
    _Problem,
    _check_alpha,
    problem_of,
    solve,
)
from .surface import PanelGrid, disc_potential, potential_matrix, tail_potential

__all__ = [
    "LeadingFields",
    "CorrectionResult",
    "leading_fields",
    "solve_correction",
    "wavefront",
    "correction_summary",
    "CHECK_RESOLUTION",
]


# ----------------------------------------------------------------------------------------------
# leading-order fields on the surface
# ----------------------------------------------------------------------------------------------
@dataclass
class LeadingFields:
    """Leading-order surface fields on the outer grid ``(xi_c0, L)`` and the disc ``(0, xi_c0)``.

    ``f0`` is obtained from the leading solution's Neumann data (disc ``-1``, outside
    ``g0 = H0 - xi H0'/2``, multipole tail) by the ring kernel; derivatives are panel-wise
    spectral.
    """

    result: SimilarityResult
    prob: _Problem
    alpha: float
    xc: float
    hc: float
    A3: float
    A5: float
    # outer grid
    x: np.ndarray
    H0: np.ndarray
    H0p: np.ndarray
    H0pp: np.ndarray
    g0: np.ndarray
    g0p: np.ndarray
    f0: np.ndarray
    f0x: np.ndarray
    # disc grid (None for the point impactor)
    dgrid: PanelGrid = None
    y: np.ndarray = None
    f0_disc: np.ndarray = None
    f0x_disc: np.ndarray = None
    H0_disc: np.ndarray = None

    @property
    def grid(self) -> PanelGrid:
        return self.prob.grid

    def H0pp_at(self, xq) -> np.ndarray:
        """``H0''`` (outer side) at points of ``[xi_c0, L]`` from the panel polynomial."""
        return self.grid.interp_matrix(np.atleast_1d(xq)) @ self.H0pp


def _disc_grid(xc: float, p: int, grade: int) -> PanelGrid:
    db = xc - xc * 2.0 ** (-np.arange(0, grade + 1, dtype=float))
    return PanelGrid(np.concatenate([db, [xc]]), p)


def _neumann_to_dirichlet(lf_grid, g_out, targets, xc, disc_g, dgrid, tails, L):
    """``f`` at ``targets`` from outer Neumann data, disc data and power tails beyond ``L``.

    ``disc_g`` is either a number (uniform disc data, closed form) or nodal values on
    ``dgrid``; ``tails`` is a list of ``(coefficient, power)`` for ``g = c xi^-power``.
    """
    f = potential_matrix(lf_grid, targets) @ g_out
    if xc > 0:
        if np.ndim(disc_g) == 0:
            f = f + disc_g * disc_potential(targets, xc)
        else:
            f = f + potential_matrix(dgrid, targets) @ disc_g
    for c, pw in tails:
        f = f + c * tail_potential(targets, L, pw)
    return f


def leading_fields(alpha: float, res: Resolution = LEGACY,
                   result: SimilarityResult = None, disc_grade: int = None) -> LeadingFields:
    """Leading-order solution plus ``f0`` and its derivatives on the surface.

    Parameters
    ----------
    alpha : float
        Scaled sphere radius (0: point impactor).
    res : Resolution
    result : SimilarityResult, optional
        An existing ``solve(alpha, res)`` (saves one solve).
    disc_grade : int, optional
        Geometric panels of the disc grid toward ``xi_c0`` (default ``res.grade``).
    """
    alpha = _check_alpha(alpha)
    r = result if result is not None else solve(alpha, res)
    xc = float(r.xi_c)
    # rebuild the leading problem on the very grid the solver used
    prob = problem_of(r, res)
    hc = -1.0 + (xc * xc / (2 * alpha) if alpha > 0 else 0.0)
    X = prob.combine(hc, 1.0 if alpha > 0 else 0.0)
    s, b, A3, A5, H, Hp = prob.fields(X, hc)
    grid = prob.grid
    x = grid.nodes
    D = grid.diff_matrix()
    g0 = H - 0.5 * x * Hp
    g0p = 0.5 * Hp - 0.5 * x * s
    tails = [(2.5 * A3, 3.0), (3.5 * A5, 5.0)]
    dg = _disc_grid(xc, res.p, disc_grade or res.grade) if xc > 0 else None
    f0 = _neumann_to_dirichlet(grid, g0, x, xc, -1.0, dg, tails, prob.L)
    f0x = D @ f0
    out = LeadingFields(result=r, prob=prob, alpha=alpha, xc=xc, hc=hc, A3=float(A3),
                        A5=float(A5), x=x, H0=H, H0p=Hp, H0pp=s, g0=g0, g0p=g0p, f0=f0,
                        f0x=f0x)
    if xc > 0:
        y = dg.nodes
        f0d = _neumann_to_dirichlet(grid, g0, y, xc, -1.0, dg, tails, prob.L)
        out.dgrid, out.y, out.f0_disc = dg, y, f0d
        out.f0x_disc = dg.diff_matrix() @ f0d
        out.H0_disc = -1.0 + y * y / (2 * alpha)
    return out


# ----------------------------------------------------------------------------------------------
# the linear correction problem
# ----------------------------------------------------------------------------------------------
@dataclass
class CorrectionResult:
    """First correction (see the module docstring).

    Attributes
    ----------
    alpha, xi_c0, xi_m0 : float
        Leading order.
    xi_c1 : float
        Contact-radius correction (nan for the point impactor).
    xi_m1 : float
        Wavefront correction: ``r_m = xi_m0 t^(1/2) + xi_m1 t``.
    H1_prime_c : float
        ``H1'(xi_c0)`` (point: ``H1'(0)``).
    H1_prime_m, H0_pp_m, H0_pp_c : float
        ``H1'(xi_m0)``, ``H0''(xi_m0)``, ``H0''(xi_c0+)``.
    tail_B3, tail_B5 : float
        ``H1 ~ B3 xi^-3 + B5 xi^-5`` beyond ``L``.
    error_estimate : dict
        Differences against a coarser solve with a shorter wave zone, if requested.
    xi, H1, H1_prime : ndarray
    """

    alpha: float
    xi_c0: float
    xi_m0: float
    xi_c1: float
    xi_m1: float
    H1_prime_c: float
    H1_prime_m: float
    H0_pp_m: float
    H0_pp_c: float
    tail_B3: float
    tail_B5: float
    L: float
    n_nodes: int
    error_estimate: dict = field(default_factory=dict)
    xi: np.ndarray = field(default=None, repr=False)
    H1: np.ndarray = field(default=None, repr=False)
    H1_prime: np.ndarray = field(default=None, repr=False)

    def summary(self) -> dict:
        d = asdict(self)
        for k in ("xi", "H1", "H1_prime"):
            d.pop(k)
        return d

    def wavefront(self, t):
        """Two-term wavefront ``r_m(t) = xi_m0 t^(1/2) + xi_m1 t`` (scaled units)."""
        t = np.asarray(t, dtype=float)
        return self.xi_m0 * np.sqrt(t) + self.xi_m1 * t

    def contact_radius(self, t):
        """Two-term contact radius ``r_c(t) = xi_c0 t^(1/2) + xi_c1 t``."""
        t = np.asarray(t, dtype=float)
        return self.xi_c0 * np.sqrt(t) + self.xi_c1 * t


def forcing(lf: LeadingFields):
    """Right-hand sides ``(q_out, q_disc, R)`` of the correction problem from the leading order."""
    x = lf.x
    D = lf.grid.diff_matrix()
    Q = lf.H0 * lf.f0x
    q_out = Q / x + D @ Q
    R = 0.5 * x * lf.H0 * lf.g0p - 0.5 * (lf.f0x ** 2 + lf.g0 ** 2)
    q_disc = None
    if lf.xc > 0:
        y = lf.y
        Qd = lf.H0_disc * lf.f0x_disc
        q_disc = Qd / y + lf.dgrid.diff_matrix() @ Qd
    return q_out, q_disc, R


def _linear_solve(lf: LeadingFields, q_out, q_disc, R, m: float = 1.5, hc: float = 0.0):
    """Solve the surface problem of similarity exponent ``m`` for given right-hand sides.

    ``w = t^m H``, ``phi = t^(m - 1/2) f``: kinematic ``df/dzeta = m H - (xi/2) H' + q``
    outside, ``df/dzeta = q_disc`` on the disc, dynamic ``(m - 1/2) f - (xi/2) f' - H''/xi = R``,
    ``H(xi_c0) = hc``. ``m = 3/2, hc = 0`` is the first correction; ``m = 1``, ``q = 0``,
    ``q_disc = -1``, ``R = 0``, ``hc = H0(xi_c0)`` is the leading order (a test of this
    assembly against :mod:`.solve`). Beyond ``L``: ``H = B3 xi^-3 + B5 xi^-5``, so
    ``g = (m + 3/2) B3 xi^-3 + (m + 5/2) B5 xi^-5`` and ``f = c3 xi^-6 + c5 xi^-8`` with
    ``c3 = 12 B3/(m + 5/2)``, ``c5 = 30 B5/(m + 7/2)``; closure ``(m + 3/2) B3 = -F0``,
    ``(m + 5/2) B5 = -(9/4) F2``. Returns ``(s, b, B3, B5, H, H')``.
    """
    prob, grid = lf.prob, lf.grid
    res, L, xc = prob.res, prob.L, lf.xc
    x, w = grid.nodes, grid.weights
    n = grid.n
    C, Hs = prob.C, prob.Hs
    D = grid.diff_matrix()
    gt3, gt5 = m + 1.5, m + 2.5
    c3, c5 = 12.0 / (m + 2.5), 30.0 / (m + 3.5)
    # H = Hs s + b (x - xc) + hc;  H' = b + C s ; g = m H - (x/2) H' + q
    Gs = m * Hs - 0.5 * x[:, None] * C
    Gb = m * (x - xc) - 0.5 * x
    qk = q_out + m * hc
    M = potential_matrix(grid, x)
    T3, T5 = tail_potential(x, L, 3.0), tail_potential(x, L, 5.0)
    F = np.zeros((n, n + 3))  # f on the outer nodes, columns (s, b, B3, B5)
    F[:, :n] = M @ Gs
    F[:, n] = M @ Gb
    F[:, n + 1] = gt3 * T3
    F[:, n + 2] = gt5 * T5
    f_known = M @ qk
    wr, wr3 = w * x, w * x ** 3
    row0 = wr @ F
    row2 = wr3 @ F
    # f beyond L implied by the tail
    row0[n + 1] += c3 * L ** -4 / 4.0
    row0[n + 2] += c5 * L ** -6 / 6.0
    row2[n + 1] += c3 * L ** -2 / 2.0
    row2[n + 2] += c5 * L ** -4 / 4.0
    if xc > 0:
        dg = lf.dgrid
        y, wy = dg.nodes, dg.weights
        f_known = f_known + potential_matrix(dg, x) @ q_disc
        Md = potential_matrix(grid, y)
        Fy = np.zeros((len(y), n + 3))
        Fy[:, :n] = Md @ Gs
        Fy[:, n] = Md @ Gb
        Fy[:, n + 1] = gt3 * tail_potential(y, L, 3.0)
        Fy[:, n + 2] = gt5 * tail_potential(y, L, 5.0)
        fy_known = Md @ qk + potential_matrix(dg, y) @ q_disc
        row0 = row0 + (wy * y) @ Fy
        row2 = row2 + (wy * y ** 3) @ Fy
        k0 = wr @ f_known + (wy * y) @ fy_known
        k2 = wr3 @ f_known + (wy * y ** 3) @ fy_known
    else:
        k0, k2 = wr @ f_known, wr3 @ f_known

    def P(A):  # (m - 1/2) f - (x/2) f'
        return (m - 0.5) * A - 0.5 * x.reshape((-1,) + (1,) * (A.ndim - 1)) * (D @ A)

    A = np.zeros((n + 3, n + 3))
    rhs = np.zeros(n + 3)
    A[:n, :] = -x[:, None] * P(F)
    A[:n, :n] += np.eye(n)
    rhs[:n] = x * P(f_known) - x * R
    if res.sponge > 0:
        W = prob.W
        u = np.clip((x - prob.xs) / W, 0.0, 1.0)
        ramp = u ** 3 * (10 - 15 * u + 6 * u * u)
        A[:n, :n] -= (2.0 * res.sponge * ramp / x ** 3)[:, None] * D
    # H(L) = B3 L^-3 + B5 L^-5
    A[n, :n] = w * (L - x)
    A[n, n] = L - xc
    A[n, n + 1] = -L ** -3
    A[n, n + 2] = -L ** -5
    rhs[n] = -hc
    # multipoles
    A[n + 1] = row0 / gt3
    A[n + 1, n + 1] += 1.0
    rhs[n + 1] = -k0 / gt3
    A[n + 2] = row2 * (2.25 / gt5)
    A[n + 2, n + 2] += 1.0
    rhs[n + 2] = -k2 * 2.25 / gt5
    Xs = linalg.solve(A, rhs)
    s1, b1, B3, B5 = Xs[:n], Xs[n], Xs[n + 1], Xs[n + 2]
    H1 = Hs @ s1 + b1 * (x - xc) + hc
    H1p = b1 + C @ s1
    return s1, float(b1), float(B3), float(B5), H1, H1p


def solve_correction(alpha: float, res: Resolution = LEGACY,
                     estimate_error: bool = False, lf: LeadingFields = None) -> CorrectionResult:
    """First correction for a sphere (``alpha > 0``) or the point impactor (``alpha = 0``).

    Parameters
    ----------
    alpha : float
    res : Resolution
        Discretisation of the leading order and of the correction (the same grid).
    estimate_error : bool
        Also solve on ``res.coarser()`` (fewer nodes and a shorter wave zone ``L``) and
        report absolute differences of ``xi_c1``, ``xi_m1``.
    lf : LeadingFields, optional
        Precomputed leading-order fields.

    Returns
    -------
    CorrectionResult
    """
    alpha = _check_alpha(alpha)
    if lf is None:
        lf = leading_fields(alpha, res)
    q_out, q_disc, R = forcing(lf)
    s1, b1, B3, B5, H1, H1p = _linear_solve(lf, q_out, q_disc, R)
    grid = lf.grid
    xm = float(lf.result.xi_m)
    if not np.isfinite(xm):
        raise SimilarityError(f"no wavefront found at leading order for alpha={alpha!r}")
    H1pm = float((grid.interp_matrix([xm]) @ H1p)[0])
    Hppm = float(lf.H0pp_at(xm)[0])
    Hppc = float(lf.H0pp_at(lf.xc)[0])
    xi_m1 = -H1pm / Hppm
    xi_c1 = b1 / (1.0 / alpha - Hppc) if alpha > 0 else float("nan")
    out = CorrectionResult(alpha=alpha, xi_c0=lf.xc, xi_m0=xm, xi_c1=float(xi_c1),
                           xi_m1=float(xi_m1), H1_prime_c=b1, H1_prime_m=H1pm, H0_pp_m=Hppm,
                           H0_pp_c=Hppc, tail_B3=B3, tail_B5=B5, L=float(lf.prob.L),
                           n_nodes=grid.n, xi=lf.x.copy(), H1=H1, H1_prime=H1p)
    if estimate_error:
        other = solve_correction(alpha, res.coarser())
        out.error_estimate = {k: abs(getattr(out, k) - getattr(other, k))
                              for k in ("xi_c1", "xi_m1", "H1_prime_c")}
    return out


def wavefront(corr: CorrectionResult, t, terms: int = 2):
    """``r_m(t)`` with one (``xi_m0 t^(1/2)``) or two terms, scaled units."""
    t = np.asarray(t, dtype=float)
    r = corr.xi_m0 * np.sqrt(t)
    return r + corr.xi_m1 * t if terms == 2 else r


# ----------------------------------------------------------------------------------------------
# summary for the predict scene
# ----------------------------------------------------------------------------------------------
#: finer and longer set-up used for the convergence estimate of :func:`correction_summary`:
#: more nodes per panel and per wavelength, a longer wave zone and three more geometric levels
#: toward the contact point (the forcing is log-singular there; its weight grows with alpha,
#: so for alpha >~ 2.5 the grading, not the wave zone, limits the digits). Much deeper grading
#: (>~ 18 levels) is counter-productive: the twice-differentiated f0 on panels of 1e-6 and
#: below is round-off dominated.
CHECK_RESOLUTION = replace(LEGACY, p=20, ppw=0.8, xs_point=7.0, grade=13)


def _digits(a, b):
    d = abs(a - b)
    return float("inf") if d == 0 else float(-math.log10(d / max(abs(a), 1e-300)))


def correction_summary(alpha: float, rho_over_rho_s: float, gravity: float,
                       res: Resolution = LEGACY, estimate_error: bool = True) -> dict:
    """First correction and impactor deceleration as a JSON-ready dict (scaled units).

    Parameters
    ----------
    alpha : float
        ``R_s / l*`` (0: point impactor; then only the wavefront correction is defined and the
        deceleration entries are ``None``).
    rho_over_rho_s : float
        Liquid over sphere density.
    gravity : float
        ``g l* / V^2`` (``coarsen.physical.Scales.gravity``).
    res : Resolution
        Discretisation.
    estimate_error : bool
        Repeat on :data:`CHECK_RESOLUTION` (more nodes per panel and per wavelength, longer wave
        zone) and report the differences and the number of agreeing digits.

    Returns
    -------
    dict with keys
        ``alpha, xi_c0, xi_m0, xi_c1, xi_m1`` (``r_m = xi_m0 t^(1/2) + xi_m1 t``,
        ``r_c = xi_c0 t^(1/2) + xi_c1 t``), ``H1_prime_c``, ``t_wavefront_correction_O1`` =
        ``(xi_m0/xi_m1)^2`` and ``t_contact_correction_O1`` = ``(xi_c0/xi_c1)^2`` (where the
        second term reaches the first: the two-term forms need ``t`` well below these),
        ``B`` (deceleration bracket), ``B_routes``, ``t_dec``, ``speed_coefficient`` =
        ``alpha^-3 (rho/rho_s) B`` (speed lost ``= speed_coefficient t^(3/2) - gravity t``, in
        units of V), ``gravity``, ``rho_over_rho_s``, ``convergence`` (differences against the
        check resolution, and digits), ``n_nodes``, ``L``.
    """
    from .deceleration import bracket_routes, deceleration_time

    alpha = _check_alpha(alpha)
    rho_over_rho_s, gravity = float(rho_over_rho_s), float(gravity)
    if not (rho_over_rho_s > 0 and math.isfinite(rho_over_rho_s)):
        raise SimilarityError(f"rho/rho_s must be > 0, got {rho_over_rho_s!r}")
    if not (gravity >= 0 and math.isfinite(gravity)):
        raise SimilarityError(f"gravity g l*/V^2 must be >= 0, got {gravity!r}")

    def one(r):
        lf = leading_fields(alpha, r)
        c = solve_correction(alpha, r, lf=lf)
        B = bracket_routes(lf) if alpha > 0 else None
        return c, B

    c, routes = one(res)
    B = routes["direct"] if routes else None
    out = {
        "alpha": alpha,
        "xi_c0": c.xi_c0,
        "xi_m0": c.xi_m0,
        "xi_c1": c.xi_c1 if alpha > 0 else None,
        "xi_m1": c.xi_m1,
        "H1_prime_c": c.H1_prime_c,
        "t_wavefront_correction_O1": (c.xi_m0 / c.xi_m1) ** 2 if c.xi_m1 != 0 else math.inf,
        "t_contact_correction_O1": ((c.xi_c0 / c.xi_c1) ** 2 if alpha > 0 and c.xi_c1 != 0
                                    else None),
        "B": B,
        "B_routes": routes,
        "t_dec": deceleration_time(alpha, rho_over_rho_s, B) if alpha > 0 else None,
        "speed_coefficient": alpha ** -3 * rho_over_rho_s * B if alpha > 0 else None,
        "gravity": gravity,
        "rho_over_rho_s": rho_over_rho_s,
        "n_nodes": c.n_nodes,
        "L": c.L,
        "convergence": None,
    }
    if estimate_error:
        c2, routes2 = one(CHECK_RESOLUTION)
        conv = {"check_resolution": asdict(CHECK_RESOLUTION),
                "xi_m1": abs(c.xi_m1 - c2.xi_m1), "xi_m1_digits": _digits(c.xi_m1, c2.xi_m1)}
        if alpha > 0:
            conv.update({"xi_c1": abs(c.xi_c1 - c2.xi_c1),
                         "xi_c1_digits": _digits(c.xi_c1, c2.xi_c1),
                         "B": abs(B - routes2["direct"]),
                         "B_digits": _digits(B, routes2["direct"]),
                         "B_momentum_route_rel": abs(B - routes["momentum"]) / abs(B)})
        out["convergence"] = conv
    return out
