"""What one similarity solve returns, and how it is read off the discrete solution.

What: :class:`SimilarityResult` (a frozen dataclass whose scalar fields are exactly the JSON
object of ``coarsen similarity --json``), the relative flag threshold :data:`FLAG_TOLERANCE`,
and :func:`build_result`, which turns a solved :class:`~.unit.ContactProblem` into a result:
the wavefront (first local minimum of ``H`` beyond contact, located on the panel polynomial),
the two retraction prefactors (:func:`~.farfield.retraction`) and the envelope fit.

Why apart from the solver: the large-alpha asymptotics (:mod:`.large_alpha`) return the same
result type without any grid, and the first correction rebuilds the discrete problem from a
result (``unit_spec``) without solving again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Optional

import numpy as np
from numpy.polynomial import legendre as npleg

from .errors import SimilarityError
from .farfield import envelope_fit, retraction
from .surface import PanelGrid, panel_matrices

__all__ = ["FAR_FIELD_KEYS", "FLAG_TOLERANCE", "QUANTITY_KEYS", "SimilarityResult", "build_result",
           "first_minimum"]

#: a reported quantity whose relative error estimate exceeds this is flagged
FLAG_TOLERANCE = 1e-4
#: the quantities of a result that carry an error estimate
QUANTITY_KEYS = ("xi_c", "xi_m", "H_min", "H_prime_0", "retraction_wrap", "retraction_noslip",
                 "tail_A3", "tail_A5", "osc_amplitude", "osc_exponent")
#: of those, the far-field coefficients: ``A3`` (its accuracy: docs/science/similarity_results.md)
#: and the fits, effective coefficients of a truncated expansion (``A5``: the next term changes
#: it by ~(xi_c/L)^2) and of the WKB envelope; reported with their estimates and flagged when
#: these exceed :data:`FLAG_TOLERANCE`, never a reason to refuse an answer
FAR_FIELD_KEYS = ("tail_A3", "tail_A5", "osc_amplitude", "osc_exponent")


@dataclass(frozen=True, eq=False)
class SimilarityResult:
    """Outputs of one similarity solve (``docs/model.md``, part B), in similarity variables.

    ``xi = r / t^(1/2)``, sheet height ``w = t H(xi)``; lengths in units of ``l*``, times in
    ``l*/V``. The scalar fields are the JSON object of ``coarsen similarity --json``
    (:meth:`summary`); fields the method cannot give are ``None``.

    Attributes
    ----------
    alpha : float
        Scaled sphere radius ``R_s / l*`` (0 = point impactor).
    xi_c : float
        Contact radius: the sheet touches the sphere for ``r < xi_c t^(1/2)`` (0 for the point).
    xi_m : float
        Wavefront: first local minimum of ``H`` beyond contact (``r_m = xi_m t^(1/2)``).
    H_min : float or None
        ``H(xi_m)``.
    H_prime_0 : float
        ``H'(xi_c)``: for the point impactor ``H'(0)``; for a sphere ``xi_c / alpha``.
    retraction_wrap, retraction_noslip : float
        Edge-retraction prefactors ``R`` with ``-u_r(inf) = R t^(3/2)``: the sheet wraps the
        sphere (``xi_c^3/(6 alpha^2) + (1/2) int H'^2``) or does not slip on it.
    tail_A3, tail_A5 : float or None
        Far-field smooth tail ``H ~ A3 xi^-3 + A5 xi^-5`` (see :data:`FAR_FIELD_KEYS`).
    osc_amplitude, osc_exponent : float or None
        Fit of the wave envelope ``|H - tail| ~ C xi^-beta`` (WKB: ``beta = 6.5``).
    L : float or None
        Truncation radius of the grid (``None`` without a grid).
    n_nodes : int or None
        Unknowns on the grid.
    error_estimate : dict
        Absolute error estimate of each quantity of :data:`QUANTITY_KEYS` (full solve: the
        difference against a coarser and shorter set-up; large alpha: the asymptotic
        remainder); empty if not requested.
    method : str
        ``"full"`` (the surface solve) or ``"large_alpha"`` (Wagner limit with corrections,
        :mod:`.large_alpha`).
    xi, H, H_prime : ndarray or None
        Nodes on ``(xi_c, L)`` and the solution there (read-only; ``None`` for large alpha).
    unit_spec : tuple or None
        What rebuilds the discrete problem (:func:`~.solve.problem_of`).
    """

    alpha: float
    xi_c: float
    xi_m: float
    H_min: Optional[float]
    H_prime_0: float
    retraction_wrap: float
    retraction_noslip: float
    tail_A3: Optional[float]
    tail_A5: Optional[float]
    osc_amplitude: Optional[float]
    osc_exponent: Optional[float]
    L: Optional[float]
    n_nodes: Optional[int]
    error_estimate: dict = field(default_factory=dict)
    method: str = "full"
    xi: Optional[np.ndarray] = field(default=None, repr=False)
    H: Optional[np.ndarray] = field(default=None, repr=False)
    H_prime: Optional[np.ndarray] = field(default=None, repr=False)
    unit_spec: Optional[tuple] = field(default=None, repr=False)

    def __post_init__(self):
        for k in ("xi", "H", "H_prime"):
            a = getattr(self, k)
            if a is not None:
                a = np.array(a, dtype=float)
                a.flags.writeable = False
                object.__setattr__(self, k, a)

    def relative_error(self, key: str) -> float:
        """Relative error estimate of ``key`` (NaN if unknown; 0 for an exact zero)."""
        if key not in self.error_estimate:
            return float("nan")
        v, e = getattr(self, key), self.error_estimate[key]
        if v is None or e is None or not math.isfinite(e):
            return float("nan")
        if v == 0:
            return 0.0 if e == 0 else float("inf")
        return abs(e / v)

    @property
    def flagged(self):
        """Reported quantities whose relative error estimate exceeds :data:`FLAG_TOLERANCE` or is
        unknown (tuple of names); ``None`` when no error estimate was made."""
        if not self.error_estimate:
            return None
        out = []
        for k in QUANTITY_KEYS:
            if getattr(self, k) is None:
                continue
            r = self.relative_error(k)
            if not (r <= FLAG_TOLERANCE):
                out.append(k)
        return tuple(out)

    def summary(self) -> dict:
        """Scalar outputs as a JSON-ready dict (the CLI's ``--json`` object): every scalar
        field, ``error_estimate`` and ``flagged`` (a list, or ``None`` without an estimate)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)
             if f.name not in ("xi", "H", "H_prime", "unit_spec")}
        d["error_estimate"] = dict(self.error_estimate)
        fl = self.flagged
        d["flagged"] = None if fl is None else list(fl)
        return d

    def H_at(self, x):
        """``H`` anywhere: contact paraboloid inside, solution, smooth tail beyond ``L``."""
        if self.xi is None:
            raise SimilarityError(f"no profile H(xi) for method {self.method!r} "
                                  f"(alpha = {self.alpha:g})")
        x = np.asarray(x, dtype=float)
        out = np.interp(x, self.xi, self.H)
        if self.alpha > 0:
            out = np.where(x <= self.xi_c, -1 + x ** 2 / (2 * self.alpha), out)
        xl = np.maximum(x, self.L)
        return np.where(x > self.L, self.tail_A3 * xl ** -3.0 + self.tail_A5 * xl ** -5.0, out)


def first_minimum(grid: PanelGrid, Hp, xc: float) -> float:
    """First zero of ``H'`` (from - to +) beyond ``xc``, located on the panel polynomial
    (NaN if there is none)."""
    p = grid.p
    _, _, _, _, Vinv = panel_matrices(p)
    neg_seen = False
    for j in range(grid.npanel):
        seg = Hp[j * p:(j + 1) * p]
        coef = Vinv @ seg
        roots = npleg.legroots(coef)
        roots = np.sort(roots[np.isreal(roots)].real)
        roots = roots[(roots >= -1) & (roots <= 1)]
        for r in roots:  # classify sign changes inside this panel
            dval = npleg.legval(r, npleg.legder(coef))
            if dval > 0 and (neg_seen or npleg.legval(max(r - 1e-6, -1), coef) < 0):
                xr = grid.mid[j] + grid.half[j] * r
                if xr > xc + 1e-14:
                    return float(xr)
        if np.any(seg < 0):
            neg_seen = True
    return float("nan")


def build_result(prob, alpha: float) -> SimilarityResult:
    """The :class:`SimilarityResult` of a solved :class:`~.unit.ContactProblem`."""
    grid, xc = prob.grid, prob.xc
    s, b, A3, A5, H, Hp = prob.fields()
    x, w = grid.nodes, grid.weights
    noslip = retraction(x, w, Hp, A3, A5, prob.xs, prob.W, prob.L, xc,
                        sponge=prob.res.sponge > 0)
    wrap = noslip + (xc ** 3 / (6 * alpha ** 2) if alpha > 0 else 0.0)
    xm = first_minimum(grid, Hp, xc)
    Hm = float((grid.interp_matrix([xm]) @ H)[0]) if np.isfinite(xm) else float("nan")
    C, beta = envelope_fit(x, w, Hp, prob.xs, xc)
    return SimilarityResult(alpha=float(alpha), xi_c=float(xc), xi_m=xm, H_min=Hm,
                            H_prime_0=float(b), retraction_wrap=float(wrap),
                            retraction_noslip=float(noslip), tail_A3=float(A3),
                            tail_A5=float(A5), osc_amplitude=C, osc_exponent=beta,
                            L=float(prob.L), n_nodes=grid.n, xi=x, H=H, H_prime=Hp,
                            unit_spec=prob.unit.spec())
