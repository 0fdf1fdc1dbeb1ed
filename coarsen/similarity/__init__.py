"""Axisymmetric transverse-wave similarity solver (docs/model.md part B).

``solve(alpha)`` returns a :class:`SimilarityResult` for a point impactor (``alpha = 0``) or a
sphere of scaled radius ``alpha``: contact radius, wavefront, ``H'(0)``, edge-retraction
prefactors, far-field tail and the profile ``H(xi)``. The method is a boundary-integral (ring
kernel) reduction of the half-space potential to the surface, see :mod:`.surface` and
:mod:`.solve`; :mod:`.fd2d` is an independent finite-difference cross-check.
"""

from .solve import (
    Resolution,
    SimilarityError,
    SimilarityResult,
    contact_guess,
    solve,
    solve_point,
    solve_sphere,
    wagner_contact_constant,
)

__all__ = [
    "Resolution",
    "SimilarityError",
    "SimilarityResult",
    "contact_guess",
    "solve",
    "solve_point",
    "solve_sphere",
    "wagner_contact_constant",
]
