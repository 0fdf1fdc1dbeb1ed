"""Not-a-knot cubic splines without importing ``scipy.interpolate``.

What. Two solves of the same spline, for two uses:

* ``not_a_knot(x, y, x_new)`` (the remesh transfer, thousands of nodes) is ``scipy.interpolate.CubicSpline(x, y)(x_new)`` (the default
not-a-knot ends, extrapolating the end pieces) for 1-D float64 data with at least 4 nodes, to the
last bit: the same banded system (built element by element with the same float operations),
solved by the same call (``scipy.linalg.solve_banded``, LAPACK's tridiagonal ``dgtsv``), then
the same Hermite coefficients and the same evaluation order as scipy's ``PPoly``
(``res = c3 + c2 s + c1 s^2 + c0 s^3``, summed in that order, s^2 = s s, s^3 = s^2 s).
* ``small_slopes(x, y)`` and ``NotAKnot`` (a few dozen nodes at most: the peak refinement of
  ``coarsen.engine.diagnostics``, the law's table in ``coarsen.science.theory``): the same
  equations and the same pivoting elimination in plain Python floats, no numpy call and no scipy;
  equal to scipy's spline to rounding (a few ulps), not to the bit.

Why. Importing ``scipy.interpolate`` (scipy.special, scipy.optimize, scipy.sparse, the
array-API layer) costs more than all of a remeshed run's transfers together, and a
run needs nothing else from it; ``scipy.linalg`` is imported by numba in every engine process
anyway (its BLAS check), so the banded solve costs no import there. Fewer than 4 nodes (never a
band) go to scipy's CubicSpline itself. ``coarsen plot`` imports no numba and so no
``scipy.linalg``: the small spline it draws the law from uses ``small_slopes``.
"""

from __future__ import annotations

import numpy as np


def slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The node slopes of the not-a-knot cubic spline through (x, y), x increasing, n >= 4:
    scipy's system (``CubicSpline.__init__``) and its solution, operation for operation."""
    n = x.size
    dx = np.diff(x)
    slope = np.diff(y) / dx
    A = np.zeros((3, n))  # scipy's banded layout: rows super-diagonal, diagonal, sub-diagonal
    b = np.empty(n)
    A[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    A[0, 2:] = dx[:-1]
    A[-1, :-2] = dx[1:]
    b[1:-1] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    A[1, 0] = dx[1]
    A[0, 1] = x[2] - x[0]
    d = x[2] - x[0]
    b[0] = ((dx[0] + 2 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    A[1, -1] = dx[-2]
    A[-1, -2] = x[-1] - x[-3]
    d = x[-1] - x[-3]
    b[-1] = ((dx[-1] ** 2 * slope[-2] + (2 * d + dx[-1]) * dx[-2] * slope[-1]) / d)
    from scipy.linalg import solve_banded

    return solve_banded((1, 1), A, b.reshape(n, -1), overwrite_ab=True, overwrite_b=True,
                        check_finite=False).reshape(n)


def _pieces(x: np.ndarray, y: np.ndarray, s: np.ndarray):
    """(c0, c1, c2, c3) of the cubic Hermite pieces with node slopes s, scipy's operations: on
    node interval j, y_j + c2 u + c1 u^2 + c0 u^3 with u = x_new - x_j."""
    dx = np.diff(x)
    slope = np.diff(y) / dx
    t = (s[:-1] + s[1:] - 2 * slope) / dx
    return t / dx, (slope - s[:-1]) / dx - t, s[:-1], y[:-1]


def not_a_knot(x, y, x_new) -> np.ndarray:
    """``scipy.interpolate.CubicSpline(x, y)(x_new)`` bit for bit (module docstring): the
    not-a-knot cubic spline through (x, y), x strictly increasing, evaluated at x_new (the end
    pieces extended beyond the nodes)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    x_new = np.asarray(x_new, dtype=np.float64)
    if x.ndim != 1 or x.size != y.size or x.size < 4 or not np.all(np.diff(x) > 0) \
            or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        from scipy.interpolate import CubicSpline  # the general case, its checks and errors

        return CubicSpline(x, y)(x_new)
    c0, c1, c2, c3 = _pieces(x, y, slopes(x, y))
    i = np.clip(np.searchsorted(x, x_new, side="right") - 1, 0, x.size - 2)
    u = x_new - x[i]
    u2 = u * u
    return ((0.0 + c3[i] + c2[i] * u) + c1[i] * u2) + c0[i] * (u2 * u)


def small_slopes(x, y) -> list[float]:
    """The node slopes of the not-a-knot cubic spline through (x, y), len(x) >= 4, x increasing,
    as a list of floats: the equations of ``slopes`` (C2 at the interior nodes, a continuous
    third derivative at the second and the last but one node; the system is tridiagonal),
    solved by Gaussian elimination with partial pivoting (LAPACK ``dgtsv``'s algorithm, the one
    ``slopes`` calls) in plain Python floats. Meant for a few dozen nodes: a run refines a peak
    on 9 at every output, where the call overhead of a numpy solve would be most of the work."""
    x = [float(v) for v in x]
    y = [float(v) for v in y]
    n = len(x)
    dx = [x[j + 1] - x[j] for j in range(n - 1)]
    m = [(y[j + 1] - y[j]) / dx[j] for j in range(n - 1)]
    # row j: dl[j - 1] s[j - 1] + d[j] s[j] + du[j] s[j + 1] = b[j]
    d = [dx[1]] + [2.0 * (dx[j - 1] + dx[j]) for j in range(1, n - 1)] + [dx[-2]]
    du = [x[2] - x[0]] + [dx[j - 1] for j in range(1, n - 1)]
    dl = [dx[j + 1] for j in range(n - 2)] + [x[-1] - x[-3]]
    b = ([((dx[0] + 2.0 * du[0]) * dx[1] * m[0] + dx[0] ** 2 * m[1]) / du[0]]
         + [3.0 * (dx[j] * m[j - 1] + dx[j - 1] * m[j]) for j in range(1, n - 1)]
         + [(dx[-1] ** 2 * m[-2] + (2.0 * dl[-1] + dx[-1]) * dx[-2] * m[-1]) / dl[-1]])
    du2 = [0.0] * (n - 2)  # the second super-diagonal that row interchanges fill in
    for j in range(n - 1):
        if abs(d[j]) >= abs(dl[j]):  # no interchange
            f = dl[j] / d[j]
            d[j + 1] -= f * du[j]
            b[j + 1] -= f * b[j]
        else:  # interchange rows j and j + 1
            f = d[j] / dl[j]
            d[j], dl_j = dl[j], d[j + 1]
            d[j + 1] = du[j] - f * dl_j
            if j < n - 2:
                du2[j] = du[j + 1]
                du[j + 1] = -f * du2[j]
            du[j] = dl_j
            b[j], b[j + 1] = b[j + 1], b[j] - f * b[j + 1]
    s = [0.0] * n
    s[-1] = b[-1] / d[-1]
    s[-2] = (b[-2] - du[-1] * s[-1]) / d[-2]
    for j in range(n - 3, -1, -1):
        s[j] = (b[j] - du[j] * s[j + 1] - du2[j] * s[j + 2]) / d[j]
    return s


class NotAKnot:
    """The not-a-knot cubic spline through (x, y) (``small_slopes``), called like scipy's
    ``CubicSpline``: ``s(x_new)`` its values, ``s(x_new, 1)`` its first derivative; the end
    pieces are extended beyond the nodes. For tables of a few dozen nodes."""

    def __init__(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if x.ndim != 1 or x.size != y.size or x.size < 4 or not np.all(np.diff(x) > 0):
            raise ValueError(f"a not-a-knot spline needs >= 4 strictly increasing nodes with one "
                             f"value each (got {x.size} nodes, {y.size} values)")
        self.x = x
        self._inner = x[1:-1].copy()  # searchsorted on these is the piece, the ends extended
        self.c = _pieces(x, y, np.array(small_slopes(x, y)))

    def __call__(self, x_new, nu: int = 0):
        if nu not in (0, 1):
            raise ValueError(f"nu = {nu!r}: only values (0) and first derivatives (1)")
        x_new = np.asarray(x_new, dtype=np.float64)
        i = np.searchsorted(self._inner, x_new, side="right")
        u = x_new - self.x[i]
        c0, c1, c2, c3 = self.c
        if nu == 0:
            return c3[i] + u * (c2[i] + u * (c1[i] + u * c0[i]))
        return c2[i] + u * (2.0 * c1[i] + u * 3.0 * c0[i])
