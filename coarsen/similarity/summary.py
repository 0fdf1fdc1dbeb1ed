"""The first correction and the impactor deceleration in one JSON-ready dict.

What: :func:`correction_summary` is what ``coarsen predict`` (and
``analysis/examples/correction_example.py``) needs from the ``t^(3/2)`` theory: the contact and wavefront
corrections (:mod:`.correction`), the deceleration bracket and the time where the constant-speed
assumption fails (:mod:`.deceleration`), both on one leading-order solve, with an optional
convergence check on :data:`~.correction.CHECK_RESOLUTION`.

Why a module of its own: it is the one place that uses both the correction and the deceleration,
so neither of those imports the other.
"""

from __future__ import annotations

import math
from dataclasses import asdict

from .correction import check_resolution, correction_fields, correction_resolution
from .deceleration import bracket_routes, deceleration_time
from .errors import SimilarityError, check_alpha
from .layout import Resolution

__all__ = ["correction_summary"]


def _digits(a, b):
    d = abs(a - b)
    return float("inf") if d == 0 else float(-math.log10(d / max(abs(a), 1e-300)))


def correction_summary(alpha: float, rho_over_rho_s: float, gravity: float,
                       res: Resolution = None, estimate_error: bool = True) -> dict:
    """First correction and impactor deceleration as a JSON-ready dict (scaled units).

    Parameters
    ----------
    alpha : float
        ``R_s / l*`` (0: point impactor; then only the wavefront correction is defined and the
        deceleration entries are ``None``).
    rho_over_rho_s : float
        Liquid over sphere density.
    gravity : float
        ``g l* / V^2`` (``coarsen.experiment.physical.Scales.gravity``).
    res : Resolution, optional
        Discretisation (default :func:`~.correction.correction_resolution`).
    estimate_error : bool
        Repeat on :func:`~.correction.check_resolution` (more nodes per panel and per
        wavelength, deeper contact grading, longer wave zone and far zone) and report the
        differences and the number of agreeing digits.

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
    alpha = check_alpha(alpha)
    rho_over_rho_s, gravity = float(rho_over_rho_s), float(gravity)
    if not (rho_over_rho_s > 0 and math.isfinite(rho_over_rho_s)):
        raise SimilarityError(f"rho/rho_s must be > 0, got {rho_over_rho_s!r}")
    if not (gravity >= 0 and math.isfinite(gravity)):
        raise SimilarityError(f"gravity g l*/V^2 must be >= 0, got {gravity!r}")

    res = correction_resolution(alpha) if res is None else res
    check = check_resolution(alpha)

    def one(r):
        lf, c = correction_fields(alpha, r)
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
        c2, routes2 = one(check)
        conv = {"check_resolution": asdict(check),
                "xi_m1": abs(c.xi_m1 - c2.xi_m1), "xi_m1_digits": _digits(c.xi_m1, c2.xi_m1)}
        if alpha > 0:
            conv.update({"xi_c1": abs(c.xi_c1 - c2.xi_c1),
                         "xi_c1_digits": _digits(c.xi_c1, c2.xi_c1),
                         "B": abs(B - routes2["direct"]),
                         "B_digits": _digits(B, routes2["direct"]),
                         "B_momentum_route_rel": abs(B - routes["momentum"]) / abs(B)})
        out["convergence"] = conv
    return out
