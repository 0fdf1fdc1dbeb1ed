"""First correction to the transverse-wave similarity solution (the source's appendix).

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
``(xi - xi_c0) log`` behaviour at the contact edge, where ``g0`` has a kink), and that is computed
without differentiation, by the first-mode ring kernel applied to ``g0'``
(:func:`~.leading.radial_potential`).

Contact: continuity of height and slope at ``r_c`` to order ``t`` gives ``H1(xi_c0) = 0`` (an
input) and ``xi_c1 = H1'(xi_c0) / (1/alpha - H0''(xi_c0+))`` (an output; ``H0''(xi_c0+)`` from
(B4) at the contact point, :attr:`~.leading.LeadingFields.H0pp_c`); at the wavefront
``H0'(xi_m0) = 0`` and a Taylor step gives ``xi_m1 = -H1'(xi_m0) / H0''(xi_m0)``, so
``r_m = xi_m0 t^(1/2) + xi_m1 t``. Point impactor (``alpha = 0``): no contact disc; the body
position is exactly ``w(0) = -t``, so ``H1(0) = 0`` and only ``xi_m1`` is defined.

How: the leading order's own discretisation (:mod:`.layout`, :mod:`.unit`) on the leading
solve's very grid: the ring kernel of :mod:`.surface`, unknowns ``s1 = H1''`` at the nodes and
the tail ``H1 ~ B3 xi^-3 + B5 xi^-5`` beyond ``L``; ``H1`` and ``H1'`` integrated inward from
``L``, where they equal the tail. The correction operator is the leading one with the similarity
exponent shifted (``m = 3/2`` instead of 1): its far-field waves have the same local wavenumber
``xi^3/4``, so the same dashpot absorbs them, and the same far zone carries the smooth part to
``L = 5 xi_s``. As in the leading order, (B4) at the first node beyond the layer is replaced by
its integral from infinity, here ``f1 xi^(1 - 2m) = int_xi^inf 2 rho^-2m (H1''/rho + R)``, which
fixes the null space ``f = c xi^(2m - 1)`` of ``(m - 1/2) f - (xi/2) f'``. The tail constants
follow from the multipole relations ``g ~ -F0 xi^-3`` (``F0`` the first moment of ``f1``):
``(m + 3/2) B3 = -F0``.

Caveat (not a bug, a property of the expansion): the forcing contains the leading-order waves
(``H0_osc ~ xi^-13/2 cos(xi^4/16)``) at their own wavenumber, so ``H1`` has a secularly growing
oscillatory part (the expansion of a phase shift); the correction is meant for the contact
region and the wavefront, not the far field. The absorbing layer removes it before the far zone.
"""

from __future__ import annotations

from dataclasses import dataclass, field, asdict

import numpy as np
from scipy import linalg

from .errors import SimilarityError, check_alpha
from .farfield import local_wave_energy, oscillation_energy
from .layout import Resolution
from .leading import LeadingFields, contact_panel, leading_fields, panel_diff
from .surface import log_density_potential, potential_matrix, tail_potential
from .unit import layer_diff, sponge_ramp

__all__ = [
    "CHECK_RESOLUTION",
    "FINE_ABOVE",
    "check_resolution",
    "correction_resolution",
    "CorrectionResult",
    "correction_fields",
    "forcing",
    "linear_solve",
    "solve_correction",
    "wavefront",
]

#: finer and longer set-up for the convergence check at alpha <= 2: more nodes per panel and per
#: wavelength, three more geometric levels toward the contact point (the forcing is log-singular
#: there), a longer wave zone, layer and far zone
CHECK_RESOLUTION = Resolution(p=20, ppw=0.9, grade=13, waves=55.0, sponge_waves=40.0, far=6.5)
#: above this alpha the correction needs more resolution in the wave zone than the leading order
#: (its forcing holds products of the waves, at twice their wavenumber): more nodes per panel
#: and per wavelength, and three more geometric levels toward the contact point (the refinement
#: study that chose them: docs/science/similarity_results.md, "The first correction",
#: ``python analysis/studies/similarity_convergence.py correction``)
FINE_ABOVE = 2.0


def correction_resolution(alpha: float) -> Resolution:
    """The set-up :func:`~.summary.correction_summary` uses: the leading order's default up to
    :data:`FINE_ABOVE`, ``p = 20``, 1.2 panels per wavelength and 13 contact levels above."""
    return Resolution() if alpha <= FINE_ABOVE else Resolution(p=20, ppw=1.2, grade=13)


def check_resolution(alpha: float) -> Resolution:
    """A finer, more graded and longer set-up than :func:`correction_resolution` for the
    convergence check."""
    if alpha <= FINE_ABOVE:
        return CHECK_RESOLUTION
    return Resolution(p=24, ppw=1.4, grade=16, waves=55.0, sponge_waves=40.0, far=6.5)


@dataclass
class CorrectionResult:
    """First correction (see the module docstring), in similarity variables.

    Attributes
    ----------
    alpha, xi_c0, xi_m0 : float
        Leading order.
    xi_c1 : float
        Contact-radius correction, ``r_c = xi_c0 t^(1/2) + xi_c1 t`` (nan for the point).
    xi_m1 : float
        Wavefront correction: ``r_m = xi_m0 t^(1/2) + xi_m1 t``.
    H1_prime_c : float
        ``H1'(xi_c0)`` (point: ``H1'(0)``).
    H1_prime_m, H0_pp_m, H0_pp_c : float
        ``H1'(xi_m0)``, ``H0''(xi_m0)``, ``H0''(xi_c0+)``.
    tail_B3, tail_B5 : float
        ``H1 ~ B3 xi^-3 + B5 xi^-5`` beyond ``L``.
    L : float
        Truncation radius.
    n_nodes : int
    error_estimate : dict
        Differences against a coarser, shorter solve, if requested.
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
        """Scalar outputs as a JSON-ready dict."""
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


def restored_wave_flux(lf: LeadingFields):
    """What the absorbing layer removes from ``q``: ``(1/xi) d/dxi (xi dQ)`` with
    ``dQ = 2 E xi^-9 (1 - r(xi))``; returns ``(dq, E)``.

    The leading-order waves ``H0_osc = a cos(xi^4/16)``, ``a^2 = 32 E xi^-13``, have
    ``g0_osc = (xi a kappa / 2) sin``, ``f0_osc = g0_osc / kappa`` (``kappa = xi^3/4``), so the
    product ``Q = H0 f0_xi`` carries the mean ``<a cos * (xi a kappa / 2) cos> = xi a^2 kappa / 4
    = 2 E xi^-9`` (the mean of ``R`` cancels at this order). Where the layer damps the waves, by
    the measured fraction ``r`` of their energy (:func:`~.farfield.local_wave_energy`, 1 before
    the layer, 0 beyond it), this mean flux is missing, and ``xi_c1`` would depend on where the
    layer starts (the length of the wave zone); with it, it does not, to the solve's accuracy.
    """
    from scipy.interpolate import PchipInterpolator

    prob, x, w = lf.prob, lf.x, lf.grid.weights
    xs, W = prob.xs, prob.W
    E = oscillation_energy(x, w, lf.H0p, xs, lf.xc)
    if not (prob.res.sponge > 0 and np.isfinite(E) and E > 0):
        return np.zeros_like(x), 0.0
    lam = 8 * np.pi / xs ** 3
    cen = np.linspace(xs - 6 * lam, xs + W + 4 * lam, 60)
    r = np.clip(local_wave_energy(x, w, lf.H0p, cen) / E, 0.0, 1.0)
    r = np.where(np.isfinite(r), r, 0.0)
    r[0], r[-1] = 1.0, 0.0
    spl = PchipInterpolator(cen, r)
    inside = (x > cen[0]) & (x < cen[-1])
    rx = np.where(x <= cen[0], 1.0, 0.0)
    drx = np.zeros_like(x)
    rx[inside], drx[inside] = spl(x[inside]), spl.derivative()(x[inside])
    dQ = 2 * E * x ** -9.0 * (1 - rx)
    ddQ = 2 * E * (-9.0 * x ** -10.0 * (1 - rx) - x ** -9.0 * drx)
    return dQ / x + ddQ, float(E)


def forcing(lf: LeadingFields):
    """Right-hand sides ``(q_out, q_disc, R)`` of the correction problem from the leading order
    (with the waves' mean flux that the absorbing layer removes restored,
    :func:`restored_wave_flux`)."""
    x = lf.x
    Q = lf.H0 * lf.f0x
    q_out = Q / x + lf.D @ Q + restored_wave_flux(lf)[0]
    R = 0.5 * x * lf.H0 * lf.g0p - 0.5 * (lf.f0x ** 2 + lf.g0 ** 2)
    q_disc = None
    if lf.xc > 0:
        y = lf.y
        Qd = lf.H0_disc * lf.f0x_disc
        q_disc = Qd / y + lf.dgrid.diff_matrix() @ Qd
        # Q ~ H0 (-(J/pi)) u log|u| at contact (u = xi - xi_c0): subtracted before
        # differentiating on the two panels that touch xi_c0, its derivative added exactly
        for grid, sl, xx, QQ, H, Hp, tgt in (
                (lf.grid, contact_panel(lf.grid, "first"), x, Q, lf.H0, lf.H0p, q_out),
                (lf.dgrid, contact_panel(lf.dgrid, "last"), y, Qd, lf.H0_disc, y / lf.alpha,
                 q_disc)):
            u = xx[sl] - lf.xc
            lg = np.log(np.abs(u))
            c = -lf.kink / np.pi
            QS = H[sl] * c * u * lg
            dQS = Hp[sl] * c * u * lg + H[sl] * c * (lg + 1.0)
            tgt[sl] = QQ[sl] / xx[sl] + panel_diff(grid, sl) @ (QQ[sl] - QS) + dQS
    return q_out, q_disc, R


def _split_log(lf: LeadingFields, q_out, q_disc, q_log: float):
    """``q`` without ``q_log log|xi - xi_c0|`` on the two panels that touch the contact, and a
    function giving the potential of that logarithmic part at any targets (integrated exactly,
    :func:`~.surface.log_density_potential`; the panel rules are exact only for polynomial
    densities and would leave an error ~ h q_log / p^2)."""
    if lf.xc <= 0 or q_log == 0.0:
        return q_out, q_disc, (lambda t: 0.0)
    xc = lf.xc
    q_out, q_disc = np.array(q_out, dtype=float), np.array(q_disc, dtype=float)
    so, sd = contact_panel(lf.grid, "first"), contact_panel(lf.dgrid, "last")
    q_out[so] -= q_log * np.log(lf.x[so] - xc)
    q_disc[sd] -= q_log * np.log(xc - lf.y[sd])
    bo, bd = lf.grid.breaks[1], lf.dgrid.breaks[-2]

    def log_pot(t):
        return q_log * (log_density_potential(xc, bo, xc, t) + log_density_potential(bd, xc, xc, t))

    return q_out, q_disc, log_pot


def _jump_at_contact(lf: LeadingFields, q_out, q_disc, q_log: float) -> float:
    """``q(xi_c0+) - q(xi_c0-)`` of the parts left when ``q_log log|xi - xi_c0|`` is removed on
    both sides (each extrapolated to ``xi_c0`` by its panel polynomial)."""
    vals = []
    for grid, sl, xx, q in ((lf.grid, contact_panel(lf.grid, "first"), lf.x, q_out),
                            (lf.dgrid, contact_panel(lf.dgrid, "last"), lf.y, q_disc)):
        qq = np.broadcast_to(np.asarray(q, dtype=float), xx.shape)[sl]
        reg = qq - q_log * np.log(np.abs(xx[sl] - lf.xc))
        pm = np.zeros(grid.n)
        pm[sl] = reg
        vals.append(float((grid.interp_matrix([lf.xc]) @ pm)[0]))
    return vals[0] - vals[1]


def forcing_tail(lf: LeadingFields):
    """``R`` beyond ``L`` from the leading tail, ``R ~ R6 xi^-6 + R8 xi^-8 + R10 xi^-10``:
    ``(1/2) xi H0 g0' - g0^2/2`` with ``H0 = A3 xi^-3 + A5 xi^-5`` (``f0_xi^2 ~ xi^-14``
    dropped). It forces an ``xi^-3`` response of ``H1``, the same order as its multipole tail,
    so it enters the tail relations of :func:`linear_solve`."""
    A3, A5 = lf.A3, lf.A5
    return (-6.875 * A3 * A3, -21.25 * A3 * A5, -14.875 * A5 * A5)


def linear_solve(lf: LeadingFields, q_out, q_disc, R, m: float = 1.5, hc: float = 0.0,
                 q_log: float = 0.0, R_tail=(0.0, 0.0, 0.0)):
    """Solve the surface problem of similarity exponent ``m`` for given right-hand sides.

    ``w = t^m H``, ``phi = t^(m - 1/2) f``: kinematic ``df/dzeta = m H - (xi/2) H' + q``
    outside, ``df/dzeta = q_disc`` on the disc, dynamic ``(m - 1/2) f - (xi/2) f' - H''/xi = R``,
    ``H(xi_c0) = hc``. ``m = 3/2, hc = 0`` is the first correction; ``m = 1``, ``q = 0``,
    ``q_disc = -1``, ``R = 0``, ``hc = H0(xi_c0)`` is the leading order (a test of this
    assembly against :mod:`.unit`). Unknowns ``(s, B3, B5)``; ``H`` and ``H'`` integrated
    inward from ``L`` where they equal the tail ``B3 xi^-3 + B5 xi^-5``; beyond ``L``
    ``g = (m + 3/2) B3 xi^-3 + (m + 5/2) B5 xi^-5`` and ``f = c3 xi^-6 + c5 xi^-8`` with
    ``c3 = 12 B3/(m + 5/2)``, ``c5 = 30 B5/(m + 7/2)``; closure ``(m + 3/2) B3 = -F0``. ``R`` is
    taken as zero beyond ``L`` (it decays like ``xi^-6``). ``q_log`` is the coefficient of
    ``log|xi - xi_c0|`` in ``q`` on both sides of the contact (:func:`forcing`); ``R_tail`` the
    coefficients of ``R`` beyond ``L`` (:func:`forcing_tail`), which add
    ``R_2k / (m + 2k - 1/2)`` to the ``xi^-2k`` coefficients of ``f`` there.

    Returns
    -------
    (s, b, B3, B5, H, H')
        ``b = H'(xi_c0)``.
    """
    prob, grid = lf.prob, lf.grid
    res, L, xc = prob.res, prob.L, lf.xc
    x, w = grid.nodes, grid.weights
    n = grid.n
    C, D = prob.C, lf.D
    CL = w[None, :] - C  # (CL v)_i = int_{x_i}^L v
    gt3, gt5 = m + 1.5, m + 2.5
    c3, c5 = 12.0 / (m + 2.5), 30.0 / (m + 3.5)
    # H = Hs s + B3 h3 + B5 h5,  H' = -CL s - 3 B3 L^-4 - 5 B5 L^-6
    Hs = CL * x[None, :] - x[:, None] * CL
    h3, h5 = L ** -3 + 3 * L ** -4 * (L - x), L ** -5 + 5 * L ** -6 * (L - x)
    # g = m H - (x/2) H' + q; Gs = m CL diag(x) + (1/2 - m) diag(x) CL, applied to a potential
    # matrix as in the leading order (right_cumint: the same rounding, so m = 1 reproduces it)
    ones = np.ones(n)

    def right_CL(Mx):  # Mx @ CL
        return np.outer(Mx @ ones, w) - grid.right_cumint(Mx)

    def times_Gs(Mx):  # Mx @ Gs
        return m * right_CL(Mx) * x[None, :] + (0.5 - m) * right_CL(Mx * x[None, :])

    g3 = m * h3 + 1.5 * x * L ** -4
    g5 = m * h5 + 2.5 * x * L ** -6
    M = lf.M_out if lf.M_out is not None else potential_matrix(grid, x)
    T3, T5 = tail_potential(x, L, 3.0), tail_potential(x, L, 5.0)
    F = np.empty((n, n + 2))  # f on the outer nodes, columns (s, B3, B5)
    F[:, :n] = times_Gs(M)
    F[:, n] = M @ g3 + gt3 * T3
    F[:, n + 1] = M @ g5 + gt5 * T5
    q_out_r, q_disc_r, log_pot = _split_log(lf, q_out, q_disc, q_log)
    f_known = M @ q_out_r + log_pot(x)
    wr = w * x
    row0 = wr @ F
    row0[n] += c3 * L ** -4 / 4.0  # f beyond L implied by the tail
    row0[n + 1] += c5 * L ** -6 / 6.0
    if xc > 0:
        dg = lf.dgrid
        y, wy = dg.nodes, dg.weights
        f_known = f_known + potential_matrix(dg, x) @ q_disc_r
        Md = potential_matrix(grid, y)
        Fy = np.empty((len(y), n + 2))
        Fy[:, :n] = times_Gs(Md)
        Fy[:, n] = Md @ g3 + gt3 * tail_potential(y, L, 3.0)
        Fy[:, n + 1] = Md @ g5 + gt5 * tail_potential(y, L, 5.0)
        fy_known = Md @ q_out_r + potential_matrix(dg, y) @ q_disc_r + log_pot(y)
        row0 = row0 + (wy * y) @ Fy
        k0 = wr @ f_known + (wy * y) @ fy_known
    else:
        k0 = wr @ f_known
    # f beyond L forced by R's tail: (m - 1/2 + k) c_2k = R_2k, int_L^inf c rho^(1-2k)
    k0 += sum(r2k * L ** (2 - 2 * k) / ((2 * k - 2) * (m + k - 0.5))
              for k, r2k in zip((3, 4, 5), R_tail))

    def P(A):  # (m - 1/2) f - (x/2) f'
        return (m - 0.5) * A - 0.5 * x.reshape((-1,) + (1,) * (A.ndim - 1)) * (D @ A)

    A = np.empty((n + 2, n + 2))
    rhs = np.empty(n + 2)
    A[:n, :] = -x[:, None] * P(F)
    A[:n, :n][np.diag_indices(n)] += 1.0
    rhs[:n] = x * P(f_known) - x * R
    if res.sponge > 0:
        ramp = sponge_ramp(x, prob.xs, prob.W)
        A[:n, :n] -= (2.0 * res.sponge * ramp / x ** 3)[:, None] * layer_diff(grid)
    if xc > 0:
        # the Neumann data g jumps at contact by j = m hc - (xc/2) H'(xc) + [q] (the correction
        # moves the contact line), so f ~ -(j/pi) u log u (u = x - xc) and the panel derivative
        # of f on the first panel is corrected by j (sigma' - D sigma), sigma = -(1/pi) u log u
        sl = contact_panel(grid, "first")
        u = x[sl] - xc
        lg = np.log(u)
        sgm, dsgm = -u * lg / np.pi, -(lg + 1.0) / np.pi
        tau = dsgm - panel_diff(grid, sl) @ sgm
        bvec = np.zeros(n + 2)  # H'(xc) = bvec . X
        bvec[:n] = -w
        bvec[n], bvec[n + 1] = -3 * L ** -4, -5 * L ** -6
        dq = _jump_at_contact(lf, q_out, q_disc, q_log)
        coef = 0.5 * x[sl] ** 2 * tau
        A[sl] += coef[:, None] * (-0.5 * xc * bvec)[None, :]
        rhs[sl] -= coef * (m * hc + dq)
    far = prob.first_far_node()
    if far is not None:
        # (B4) integrated from infinity at the first node beyond the layer:
        # f x^(1-2m) = int_x^inf 2 rho^-2m (H''/rho + R)  (R beyond L neglected)
        e = 1.0 - 2.0 * m
        A[far, :] = x[far] ** e * F[far]
        A[far, :n] -= CL[far] * (2.0 * x ** (-2 * m - 1))
        A[far, n] -= 24.0 * L ** (-2 * m - 5) / (2 * m + 5)
        A[far, n + 1] -= 60.0 * L ** (-2 * m - 7) / (2 * m + 7)
        rhs[far] = (CL[far] @ (2.0 * x ** (-2 * m) * R) - x[far] ** e * f_known[far]
                    + sum(2 * r2k * L ** (1 - 2 * m - 2 * k) / (2 * m + 2 * k - 1)
                          for k, r2k in zip((3, 4, 5), R_tail)))
    # H(xc) = hc
    A[n, :n] = w * (x - xc)
    A[n, n] = L ** -3 + 3 * L ** -4 * (L - xc)
    A[n, n + 1] = L ** -5 + 5 * L ** -6 * (L - xc)
    rhs[n] = hc
    # multipole closure (m + 3/2) B3 + F0 = 0
    A[n + 1] = row0 / gt3
    A[n + 1, n] += 1.0
    rhs[n + 1] = -k0 / gt3
    X = linalg.lu_solve(linalg.lu_factor(A, overwrite_a=True, check_finite=False), rhs,
                        check_finite=False)
    s1, B3, B5 = X[:n], X[n], X[n + 1]
    H1 = Hs @ s1 + B3 * h3 + B5 * h5
    H1p = -(CL @ s1) - 3 * B3 * L ** -4 - 5 * B5 * L ** -6
    b1 = -(w @ s1) - 3 * B3 * L ** -4 - 5 * B5 * L ** -6  # H'(xc)
    return s1, float(b1), float(B3), float(B5), H1, H1p


def solve_correction(alpha: float, res: Resolution = Resolution(),
                     estimate_error: bool = False, lf: LeadingFields = None) -> CorrectionResult:
    """First correction for a sphere (``alpha > 0``) or the point impactor (``alpha = 0``).

    Parameters
    ----------
    alpha : float
    res : Resolution
        Discretisation of the leading order and of the correction (the same grid).
    estimate_error : bool
        Also solve on ``res.coarser()`` (fewer panels per wavelength, shorter wave zone, layer
        and far zone) and report absolute differences of ``xi_c1``, ``xi_m1``, ``H1_prime_c``.
    lf : LeadingFields, optional
        Precomputed leading-order fields (on ``res``).

    Returns
    -------
    CorrectionResult
    """
    alpha = check_alpha(alpha)
    if lf is None:
        lf = leading_fields(alpha, res)
    q_out, q_disc, R = forcing(lf)
    q_log = -lf.kink / np.pi * lf.hc
    s1, b1, B3, B5, H1, H1p = linear_solve(lf, q_out, q_disc, R, q_log=q_log,
                                           R_tail=forcing_tail(lf))
    grid = lf.grid
    xm = float(lf.result.xi_m)
    if not np.isfinite(xm):
        raise SimilarityError(f"no wavefront found at leading order for alpha={alpha!r}")
    H1pm = float((grid.interp_matrix([xm]) @ H1p)[0])
    Hppm = float(lf.H0pp_at(xm)[0])
    Hppc = lf.H0pp_c if alpha > 0 else float(lf.H0pp_at(lf.xc)[0])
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


def correction_fields(alpha: float, res: Resolution = Resolution()):
    """``(LeadingFields, CorrectionResult)`` on one grid (the leading fields are reused by the
    deceleration)."""
    lf = leading_fields(alpha, res)
    return lf, solve_correction(alpha, res, lf=lf)


def wavefront(corr: CorrectionResult, t, terms: int = 2):
    """``r_m(t)`` with one (``xi_m0 t^(1/2)``) or two terms, scaled units."""
    t = np.asarray(t, dtype=float)
    r = corr.xi_m0 * np.sqrt(t)
    return r + corr.xi_m1 * t if terms == 2 else r
