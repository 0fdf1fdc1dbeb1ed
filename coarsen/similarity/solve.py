"""Similarity solution of the axisymmetric transverse wave (``docs/model.md``, part B).

What: ``solve(alpha)`` gives the sheet shape ``H(xi)``, the contact radius ``xi_c``, the
wavefront ``xi_m``, ``H'(xi_c)``, the edge-retraction prefactors ``R_wrap`` and ``R_noslip``,
the far-field tail and an error estimate, for a point impactor (``alpha = 0``) or a sphere of
scaled radius ``alpha > 0``; beyond the range of the full solve it returns the large-alpha
asymptotics (:mod:`.large_alpha`) or refuses.

How (one idea per module):

* the half-space potential is eliminated with the ring kernel of :mod:`.surface`
  (``f = N g``, the inverse of the Dirichlet-to-Neumann map ``|k|``), so only the line
  ``zeta = 0`` is discretised, on composite Gauss-Legendre panels laid out by :mod:`.layout`
  (wave zone counted in local wavelengths, absorbing layer, smooth far zone to ``L = 5 xi_s``);
* :mod:`.unit`: the linear problem at a fixed contact radius, whose kernels are computed once on
  a grid fixed in ``u = xi/xi_c`` (the ring kernel is homogeneous of degree 0);
* :mod:`.roots`: the contact radius of a sphere, a secant search on the slope-matching residual,
  first on a cheap grid, then on the requested one;
* :mod:`.farfield`: the waves' energy that the absorbing layer removes, restored in the
  retraction integral; :mod:`.result`: the outputs read off the solution.

Cost and accuracy: a solve's cost does not depend on alpha (the unknowns are counted in local
wavelengths, :mod:`.layout`), and an error estimate doubles it (a second, coarser and shorter
solve). The accuracy of every quantity against finer and longer set-ups, and the CPU time per
alpha, are in docs/science/similarity_results.md (``python analysis/studies/similarity_convergence.py``,
``python analysis/studies/similarity_large_alpha.py collect``).
"""

from __future__ import annotations

import math
from dataclasses import replace

from .blas import one_blas_thread
from .errors import SimilarityError, check_alpha
from .layout import Resolution, count_panels
from .result import QUANTITY_KEYS, SimilarityResult, build_result
from .roots import contact_guess, contact_root
from .unit import ContactProblem, UnitKernels

__all__ = [
    "FULL_SOLVE_MAX",
    "problem_of",
    "solve",
    "solve_point",
    "solve_sphere",
    "with_error_estimate",
]

#: largest alpha of the full solve in :func:`solve`; beyond, :mod:`.large_alpha`. Why this
#: value: up to it every core quantity's error estimate stays well below the 1e-4 at which a
#: solve is refused, and above the start of the large-alpha fit range the asymptotics agree with
#: the full solve within both error estimates, so the hand-over loses nothing (the scan and the
#: agreement table: docs/science/similarity_results.md,
#: ``python analysis/studies/similarity_large_alpha.py scan`` and ``fit``)
FULL_SOLVE_MAX = 200.0


def with_error_estimate(out: SimilarityResult, other: SimilarityResult) -> SimilarityResult:
    """``out`` with ``error_estimate`` = the absolute differences against ``other`` (a coarser,
    shorter solve) of every quantity in :data:`~.result.QUANTITY_KEYS`."""
    est = {k: abs(getattr(out, k) - getattr(other, k)) for k in QUANTITY_KEYS}
    return replace(out, error_estimate=est)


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
    prob = ContactProblem(0.0, count_panels(0.0, res), res)
    out = build_result(prob, 0.0)
    if estimate_error:
        out = with_error_estimate(out, solve_point(res.coarser()))
    return out


def solve_sphere(alpha: float, res: Resolution = Resolution(), estimate_error: bool = False,
                 xtol: float = 1e-12) -> SimilarityResult:
    """Sphere of scaled radius ``alpha``: the full surface solve at any alpha.

    The contact radius is the root of ``log alpha(xi_c) - log alpha`` (:mod:`.roots`), found
    in ``log xi_c`` in two stages, each on a grid fixed in ``u = xi/xi_c`` whose kernels are
    computed once: (1) on the cheap ``res.search()`` grid built at
    :func:`~.roots.contact_guess`, (2) on ``res`` built at the stage-1 root. Each stage is a
    secant iteration (2-4 refactorisations) with a bracketed Brent fallback. No range check:
    :func:`solve` is the validated entry point.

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
    alpha = check_alpha(alpha)
    if alpha == 0:
        return solve_point(res, estimate_error)
    g = contact_guess(alpha)
    lo, hi = math.log(0.6 * g), math.log(1.5 * g)
    lx1, _ = contact_root(alpha, res.search(), math.log(g), lo, hi, 1e-9)
    lx, prob = contact_root(alpha, res, lx1, lo, hi, xtol, npan=count_panels(1.05 * g, res))
    out = build_result(prob, alpha)
    if estimate_error:
        out = with_error_estimate(out, solve_sphere(alpha, res.coarser(), xtol=xtol))
    return out


def problem_of(result: SimilarityResult, res: Resolution) -> ContactProblem:
    """Rebuild the discrete problem that produced ``result`` (same grid, solved again), for
    post-processing such as the first correction. ``res`` must be the resolution of that
    solve."""
    if result.unit_spec is None:
        raise SimilarityError(f"the {result.method!r} result at alpha = {result.alpha:g} has no "
                              f"grid to rebuild")
    return ContactProblem(result.xi_c, 0, res, unit=UnitKernels(*result.unit_spec, res))


def solve(alpha: float, res: Resolution = None, estimate_error: bool = False) -> SimilarityResult:
    """The similarity solution for any ``alpha >= 0``, with one BLAS thread.

    ``alpha = 0``: point impactor; ``0 < alpha <= FULL_SOLVE_MAX``: the full surface solve
    (:func:`solve_sphere`); beyond, unless a resolution is given, the large-alpha asymptotics
    (Wagner limit with corrections fitted where both run, :func:`~.large_alpha.solve_large_alpha`,
    error estimate always included), which refuse alpha beyond their range.

    Parameters
    ----------
    alpha : float
        Scaled sphere radius ``R_s / l*``.
    res : Resolution, optional
        Discretisation of the full solve (default ``Resolution()``); given explicitly, the full
        solve is used at every alpha.
    estimate_error : bool
        Full solve: also solve on ``res.coarser()`` and report the differences.

    Returns
    -------
    SimilarityResult

    Raises
    ------
    SimilarityError
        Bad ``alpha`` (negative, NaN, inf, not a number), ``alpha`` beyond the validated range,
        or a failed root search; the message is one line and names the value.
    """
    alpha = check_alpha(alpha)
    if res is None and alpha > FULL_SOLVE_MAX:
        from .large_alpha import solve_large_alpha

        return solve_large_alpha(alpha)
    res = Resolution() if res is None else res
    with one_blas_thread():
        if alpha == 0:
            return solve_point(res, estimate_error)
        return solve_sphere(alpha, res, estimate_error)
