"""The similarity solution for large alpha: the Wagner limit and its corrections.

What: :func:`solve_large_alpha` returns a :class:`~.result.SimilarityResult` (``method =
"large_alpha"``) for alpha beyond :data:`~.solve.FULL_SOLVE_MAX`, where the full surface solve
becomes expensive and then ill-conditioned (its wave zone shrinks like ``xi_c^-3`` and a nearly
free contact mode grows): contact radius, wavefront, ``H'(xi_c)``, ``H_min``, both retraction
prefactors and the far-field coefficient ``A3``, each with an error estimate. The profile and
the far-field fits (``A5``, wave envelope) are not given (``None``).

Why these forms (derived in ``docs/similarity_large_alpha.md``): as alpha -> infinity surface
tension acts only in an inner region of width ``delta = 4 / xi_c^3`` at the contact line, and
outside it the flow is classical Wagner impact (impulsively expanding disc), so

* ``xi_c = sqrt(3 alpha) (1 + y(alpha) / alpha^2)``, ``y ~ c0 + c1 ln alpha`` (the inner region
  moves the Wagner condition by a relative ``O(delta / xi_c) = O(alpha^-2)``, with the
  logarithm of the outer solution's square-root singularity matched across it);
* ``xi_m = xi_c + kappa delta``: the first minimum lies inside the inner region, ``kappa`` a
  constant of the inner problem with ``O(xi_c^-2) = O(alpha^-1)`` corrections;
* ``H_min = H(xi_c) - h xi_c^-2``: ``H' ~ xi_c`` over the inner width;
* ``R_noslip = xi_c^3 / (6 pi) (1 + O(alpha^-2 ln alpha))`` exactly at leading order: Wagner's
  splash energy (half the work of the impactor, ``(2/3) xi_c^3 t^(3/2)``) is radiated as tension
  waves, half of whose energy (equipartition) is the tension energy ``2 pi R t^(3/2)``;
* ``R_wrap = R_noslip + xi_c^3 / (6 alpha^2)`` (definition);
* ``A3 = (4 / (15 pi)) xi_c^3 (1 + O(alpha^-2 ln alpha))``: the force on the Wagner disc,
  ``2 pi t^(1/2) xi_c^3 / pi``, read off the far field (``B = (15/4) A3``).

The constants (``kappa``, ``h``) and the correction coefficients are fitted to full solves
where both run (alpha = 20..400, ``analysis/studies/similarity_large_alpha.py``, which also prints the
agreement table). Each quantity has a primary and an alternative correction model; the error
estimate is their difference plus the primary fit's largest relative residual (at least the
full solves' own accuracy), so it is honest inside the fit range and shrinks to the constants'
uncertainty as alpha grows (the fits' floors: ``COEFFICIENTS``; the agreement table:
docs/science/similarity_results.md).

The floors cover the disagreement with the full solves over the whole fit range from
alpha = 100 on, also beyond ``FULL_SOLVE_MAX`` where only the asymptotics answer, and the full
solves' rounding noise there: their ``R`` at large alpha moves under a relative change of
alpha far below any physical effect (``similarity_large_alpha.py noise``), by more than
``|fine - base|`` shows, and grows with alpha; the asymptotics, fitted to these solves, cannot
be shown closer to the truth than that.

Range: :func:`solve` uses this for ``FULL_SOLVE_MAX < alpha <= ALPHA_MAX``; beyond ``ALPHA_MAX``
(1e100, where ``xi_c^3`` is still far from overflow) :func:`check_range` refuses.
:func:`solve_large_alpha` also refuses ``alpha < ALPHA_MIN``, the smallest alpha of the fit
data from which on every reported quantity is within its error estimate of the full solve
(below it the correction models are too far from their asymptotic regime for their
difference to bound the error).
"""

from __future__ import annotations

import math

from .errors import SimilarityError, check_alpha
from .result import SimilarityResult

__all__ = ["ALPHA_MAX", "ALPHA_MIN", "BASES", "asymptotic_values_and_estimate", "basis",
           "COEFFICIENTS", "check_range", "large_alpha_values",
           "solve_large_alpha", "wagner_contact_constant"]

#: largest alpha answered (the asymptotic forms hold for any larger alpha; this bound keeps
#: every reported number far from floating-point overflow)
ALPHA_MAX = 1e100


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


def basis(name: str, a: float) -> float:
    """Value at ``a`` of the basis function ``name`` of :data:`BASES` (``ln`` = natural log)."""
    la = math.log(a)
    return {"1": 1.0, "1/a": 1 / a, "1/a2": a ** -2, "1/a3": a ** -3, "ln/a": la / a,
            "ln/a2": la / a ** 2, "ln": la}[name]


#: correction models (primary, alternative) of each fitted quantity, as basis names:
#: ``y = alpha^2 (xi_c / sqrt(3 alpha) - 1)``, ``kappa = (xi_m - xi_c) xi_c^3 / 4``,
#: ``h = (H(xi_c) - H_min) xi_c^2``, ``rho = R_noslip / xi_c^3 - 1/(6 pi)``,
#: ``a3 = 15 pi A3 / (4 xi_c^3) - 1``
BASES = {
    "y": (("1", "ln", "1/a", "ln/a"), ("1", "ln", "1/a")),
    "kappa": (("1", "1/a", "1/a2", "1/a3"), ("1", "1/a", "1/a2")),
    "h": (("1", "1/a", "ln/a2", "1/a2"), ("1", "1/a", "1/a2", "1/a3")),
    "rho": (("1/a2", "ln/a2"), ("1/a2", "ln/a2", "1/a3")),
    "a3": (("1/a2", "ln/a2"), ("1/a2", "ln/a2", "1/a3")),
}

#: fitted coefficients (primary, alternative) and the primary fit's largest relative residual
#: of the quantity it feeds; produced by ``python analysis/studies/similarity_large_alpha.py fit``
COEFFICIENTS = {
    'y': (
        (-0.1439747481, 0.2850283989, -0.6527637359, 0.2164019667),
        (-0.1084750756, 0.2786824079, -0.3342556954),
    ),
    'kappa': (
        (3.716418138, -0.8827506772, -3.653670979, -2.993836728),
        (3.716398047, -0.877846834, -3.89206228),
    ),
    'h': (
        (12.72015245, -14.81401403, -18.71173495, -13.40040833),
        (12.72082463, -15.13982818, -77.26920464, 281.2407345),
    ),
    'rho': (
        (-0.09412749803, -0.04533749449),
        (-0.09894092084, -0.04440471839, 0.04980577448),
    ),
    'a3': (
        (0.2254352942, -0.8670401398),
        (-0.02151530988, -0.8111848842, 1.607279709),
    ),
    "floor": {'xi_c': 2.1e-08, 'xi_m': 2.1e-08, 'H_min': 1.3e-07, 'H_prime_0': 2.1e-08,
              'retraction_wrap': 1.1e-06, 'retraction_noslip': 1.1e-06, 'tail_A3': 2.8e-06},
}

#: smallest alpha :func:`solve_large_alpha` answers (printed by
#: ``python analysis/studies/similarity_large_alpha.py fit`` with the coefficients)
ALPHA_MIN = 30.0

RHO_WAGNER = 1.0 / (6.0 * math.pi)
A3_WAGNER = 4.0 / (15.0 * math.pi)


def check_range(alpha: float) -> None:
    """Refuse alpha beyond :data:`ALPHA_MAX` (one line, naming the range)."""
    if alpha > ALPHA_MAX:
        raise SimilarityError(f"alpha = {alpha:g} is beyond the range this solver answers, "
                              f"0 <= alpha <= {ALPHA_MAX:g} (full solve up to 200, Wagner "
                              f"asymptotics beyond)")


def _model(q: str, which: int, a: float) -> float:
    return sum(c * basis(b, a) for b, c in zip(BASES[q][which], COEFFICIENTS[q][which]))


def large_alpha_values(alpha: float, which: int = 0) -> dict:
    """The reported quantities from model ``which`` (0 primary, 1 alternative)."""
    a = float(alpha)
    xc = math.sqrt(3 * a) * (1 + _model("y", which, a) / a ** 2)
    hc = -1 + xc * xc / (2 * a)
    noslip = xc ** 3 * (RHO_WAGNER + _model("rho", which, a))
    return {
        "xi_c": xc,
        "xi_m": xc + 4 * _model("kappa", which, a) / xc ** 3,
        "H_min": hc - _model("h", which, a) / xc ** 2,
        "H_prime_0": xc / a,
        "retraction_wrap": noslip + xc ** 3 / (6 * a * a),
        "retraction_noslip": noslip,
        "tail_A3": A3_WAGNER * xc ** 3 * (1 + _model("a3", which, a)),
    }


def asymptotic_values_and_estimate(alpha: float) -> tuple[dict, dict]:
    """The reported quantities of the primary models at ``alpha`` and their error estimates
    (absolute: the two models' difference plus the floor times the value), without range
    checks (for studies of where the asymptotics hold; :func:`solve_large_alpha` is the
    checked entry point)."""
    v0, v1 = large_alpha_values(alpha, 0), large_alpha_values(alpha, 1)
    floor = COEFFICIENTS["floor"]
    return v0, {k: abs(v0[k] - v1[k]) + floor.get(k, 0.0) * abs(v0[k]) for k in v0}


def solve_large_alpha(alpha: float) -> SimilarityResult:
    """The large-alpha asymptotic result with its error estimate (see the module docstring).

    Parameters
    ----------
    alpha : float
        ``ALPHA_MIN <= alpha <= ALPHA_MAX``; meant for ``alpha > FULL_SOLVE_MAX`` (valid,
        with larger error estimates, down to ``ALPHA_MIN``).

    Raises
    ------
    SimilarityError
        Bad alpha, or alpha outside ``[ALPHA_MIN, ALPHA_MAX]``.
    """
    a = check_alpha(alpha)
    check_range(a)
    if not a >= ALPHA_MIN:
        raise SimilarityError(f"alpha = {alpha!r} is below {ALPHA_MIN:g}, the smallest alpha the "
                              f"large-alpha asymptotics answer; use solve (the full solve)")
    v0, est = asymptotic_values_and_estimate(a)
    return SimilarityResult(alpha=a, xi_c=v0["xi_c"], xi_m=v0["xi_m"], H_min=v0["H_min"],
                            H_prime_0=v0["H_prime_0"], retraction_wrap=v0["retraction_wrap"],
                            retraction_noslip=v0["retraction_noslip"], tail_A3=v0["tail_A3"],
                            tail_A5=None, osc_amplitude=None, osc_exponent=None, L=None,
                            n_nodes=None, error_estimate=est, method="large_alpha")
