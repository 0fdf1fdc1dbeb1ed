"""Axisymmetric transverse-wave similarity solver (``docs/model.md``, part B).

``solve(alpha)`` returns a :class:`SimilarityResult` (frozen) for a point impactor
(``alpha = 0``) or a sphere of scaled radius ``alpha``: contact radius, wavefront, ``H'(xi_c)``,
edge-retraction prefactors, far-field tail, the profile ``H(xi)`` and, on request, an error
estimate; beyond the full solve's range the large-alpha asymptotics. The modules, one idea each:

=================  ===========================================================================
``solve``          the entry points: ``solve``, ``solve_point``, ``solve_sphere``
``layout``         ``Resolution`` and the panel layout (wave zone, absorbing layer, far zone)
``unit``           the linear problem at a fixed contact radius, kernels computed once
``roots``          the contact radius: root search on the slope-matching residual
``farfield``       wave energy, envelope fit, retraction integral
``result``         ``SimilarityResult`` and how it is read off the solution
``large_alpha``    Wagner limit and its corrections, for alpha beyond the full solve
``surface``        ring kernel (Neumann-to-Dirichlet map), panels, quadrature
``leading``        leading-order surface fields shared by the correction and the deceleration
``correction``     first correction (``t^(3/2)`` terms): contact and wavefront corrections
``deceleration``   the impactor's deceleration bracket and trajectory
``summary``        correction and deceleration in one dict (what ``coarsen predict`` uses)
``fd2d``           independent 2-D finite-difference cross-checks (also ``fd2d_correction``)
``command``        the ``coarsen similarity`` command
=================  ===========================================================================
"""

from .errors import SimilarityError
from .large_alpha import wagner_contact_constant
from .layout import Resolution
from .result import FLAG_TOLERANCE, SimilarityResult
from .roots import contact_guess
from .solve import FULL_SOLVE_MAX, solve, solve_point, solve_sphere

__all__ = [
    "FLAG_TOLERANCE",
    "FULL_SOLVE_MAX",
    "Resolution",
    "SimilarityError",
    "SimilarityResult",
    "contact_guess",
    "solve",
    "solve_point",
    "solve_sphere",
    "wagner_contact_constant",
]
