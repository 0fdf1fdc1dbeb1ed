"""The not-a-knot cubic spline of the remesh transfer, without importing ``scipy.interpolate``.

What. ``not_a_knot(x, y, x_new)`` is ``scipy.interpolate.CubicSpline(x, y)(x_new)`` (the default
not-a-knot ends, extrapolating the end pieces) for 1-D float64 data with at least 4 nodes, to the
last bit: the same linear system (the banded matrix and right side scipy builds, element by
element with the same float operations), solved by the same elimination as LAPACK's ``dgtsv``
(Gaussian elimination of a tridiagonal matrix with partial pivoting, the routine scipy's
``solve_banded`` calls for one sub- and one super-diagonal), then the same Hermite coefficients
and the same Horner-free evaluation order as scipy's ``PPoly`` (``res = c3 + c2 s + c1 s^2 +
c0 s^3``, summed in that order, s^2 = s s, s^3 = s^2 s).

Why. ``scipy.interpolate`` costs ~0.7 s to import (it pulls in scipy.special, scipy.optimize,
scipy.sparse and the array-API layer), more than all of a remeshed run's transfers together;
a run imports nothing else from it. The elimination is a sequential recurrence, so it is one
small numba function without fastmath flags (IEEE operations in source order: the code is fixed
by the source, compiled in the process or loaded from the cache alike).
Fewer than 4 nodes (never a band) go to scipy itself.
"""

from __future__ import annotations

import numpy as np

_solver = None


def _tridiagonal():
    """The compiled ``dgtsv`` elimination (made on first use: a run that never remeshes pays
    nothing)."""
    global _solver
    if _solver is None:
        import numba as nb

        _solver = nb.njit(cache=True)(_gtsv)
    return _solver


def _gtsv(dl, d, du, b):
    """Solve the tridiagonal system (sub-diagonal dl, diagonal d, super-diagonal du) for one
    right side b in place, as the reference LAPACK ``dgtsv`` does for NRHS = 1 (row interchange
    when |d_i| < |dl_i|; dl, d, du are overwritten by the factorization). Returns 0, or i + 1 if
    the i-th pivot is exactly zero (then b is not a solution)."""
    n = d.size
    for i in range(n - 2):
        if abs(d[i]) >= abs(dl[i]):
            if d[i] != 0.0:
                fact = dl[i] / d[i]
                d[i + 1] = d[i + 1] - fact * du[i]
                b[i + 1] = b[i + 1] - fact * b[i]
            else:
                return i + 1
            dl[i] = 0.0
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            dl[i] = du[i + 1]
            du[i + 1] = -fact * dl[i]
            du[i] = temp
            temp = b[i]
            b[i] = b[i + 1]
            b[i + 1] = temp - fact * b[i + 1]
    if n > 1:
        i = n - 2
        if abs(d[i]) >= abs(dl[i]):
            if d[i] != 0.0:
                fact = dl[i] / d[i]
                d[i + 1] = d[i + 1] - fact * du[i]
                b[i + 1] = b[i + 1] - fact * b[i]
            else:
                return i + 1
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            du[i] = temp
            temp = b[i]
            b[i] = b[i + 1]
            b[i + 1] = temp - fact * b[i + 1]
    if d[n - 1] == 0.0:
        return n
    b[n - 1] = b[n - 1] / d[n - 1]
    if n > 1:
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i]
    return 0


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
    du, dg, dl = A[0, 1:].copy(), A[1, :].copy(), A[2, :-1].copy()
    info = _tridiagonal()(dl, dg, du, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular spline system (pivot {info} is zero)")
    return b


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
    s = slopes(x, y)
    dx = np.diff(x)
    slope = np.diff(y) / dx
    t = (s[:-1] + s[1:] - 2 * slope) / dx
    c0, c1, c2, c3 = t / dx, (slope - s[:-1]) / dx - t, s[:-1], y[:-1]
    i = np.clip(np.searchsorted(x, x_new, side="right") - 1, 0, x.size - 2)
    u = x_new - x[i]
    u2 = u * u
    return ((0.0 + c3[i] + c2[i] * u) + c1[i] * u2) + c0[i] * (u2 * u)
