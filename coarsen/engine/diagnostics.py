"""What a run reports about a state: k*, energy, constraint residuals and the index-reduced P.

All sums use the one-sided convention of ``coarsen.engine.modes.grid`` (modes k > 0 only).
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.spline import small_slopes


def constraint_value(grid: ModeGrid, a: np.ndarray) -> float:
    """sum w k^2 a^2, the left side of (A2)."""
    return float(np.dot(grid.w * grid.k ** 2, a * a))


def constraint_rate(grid: ModeGrid, a: np.ndarray, v: np.ndarray) -> float:
    """sum w k^2 a a' = C'(t)/2 on the constraint manifold."""
    return float(np.dot(grid.w * grid.k ** 2, a * v))


def constraint_residual(grid: ModeGrid, a: np.ndarray, C: float) -> float:
    """Relative residual |sum w k^2 a^2 - C| / C."""
    return abs(constraint_value(grid, a) - C) / C


def constraint_rate_residual(grid: ModeGrid, a: np.ndarray, v: np.ndarray, rate: float) -> float:
    """|sum w k^2 a a' - C'/2|, relative to sum w k^2 |a a'| (the scale of its rounding error)."""
    q = grid.w * grid.k ** 2 * a * v
    scale = float(np.sum(np.abs(q)))
    return abs(float(np.sum(q)) - 0.5 * rate) / scale if scale > 0 else abs(0.5 * rate)


_HALF_K4: dict[int, tuple[np.ndarray, np.ndarray]] = {}
"""id(k) -> (k, 0.5 k^4) of the last few grids (a run asks for the energy of one grid at every
output; k^4 is a pow per mode). Keyed by the array object, which a ModeGrid never changes."""


def _half_k4(k: np.ndarray) -> np.ndarray:
    hit = _HALF_K4.get(id(k))
    if hit is not None and hit[0] is k:
        return hit[1]
    if len(_HALF_K4) >= 4:
        _HALF_K4.pop(next(iter(_HALF_K4)))
    val = 0.5 * k ** 4
    _HALF_K4[id(k)] = (k, val)
    return val


def energy(grid: ModeGrid, a: np.ndarray, v: np.ndarray) -> float:
    """E = sum w [ a'^2 / (2k) + k^4 a^2 / 2 ]; dE/dt = -(P/2) C'(t). (0.5 k^4 is kept per
    grid: the same floats as computing it each time.)"""
    k, w = grid.k, grid.w
    return float(np.sum(w * (0.5 * v * v / k + _half_k4(k) * a * a)))


def multiplier_index_reduced(grid: ModeGrid, a: np.ndarray, v: np.ndarray,
                             constraint: Constraint, t: float) -> float:
    """P from differentiating (A2) twice: (sum q2 v^2 - sum w k^7 a^2 - C''/2) / sum w k^5 a^2."""
    k, w = grid.k, grid.w
    k2 = k * k
    num = np.dot(w * k2, v * v) - np.dot(w * k2 ** 3 * k, a * a) - 0.5 * constraint.accel(t)
    den = np.dot(w * k2 * k2 * k, a * a)
    return float(num / den)


def omega_max(grid: ModeGrid, P: float = 0.0) -> float:
    """Largest free-mode frequency sqrt(|k| (k^4 + P k^2)) on the grid (P > 0 stiffens)."""
    k = grid.k
    return float(np.sqrt(np.max(k * np.abs(k ** 4 + P * k * k))))


def dominant_wavenumber(k: np.ndarray, a: np.ndarray) -> float:
    """k* = argmax |a_k|, refined by the vertex of the parabola through the three nodes around
    the discrete maximum (exact for a quadratic peak on any node spacing)."""
    amp = np.abs(a)
    i = int(np.argmax(amp))
    if i == 0 or i == k.size - 1:
        return float(k[i])
    x0, x1, x2 = k[i - 1], k[i], k[i + 1]
    y0, y1, y2 = amp[i - 1], amp[i], amp[i + 1]
    d01 = (y1 - y0) / (x1 - x0)
    d12 = (y2 - y1) / (x2 - x1)
    curv = (d12 - d01) / (x2 - x0)
    if not curv < 0:
        return float(x1)
    # vertex of y0 + d01 (x - x0) + curv (x - x0)(x - x1)
    xv = 0.5 * (x0 + x1) - 0.5 * d01 / curv
    return float(min(max(xv, x0), x2))


def spline_peak(k: np.ndarray, amp: np.ndarray, i: int, half: int = 4):
    """(position, height) of the highest maximum, within [k[i-1], k[i+1]], of the not-a-knot
    cubic spline through the 2 half + 1 nodes around node i; None when that spline has no
    maximum there or there are fewer than 4 nodes. The spline is 4th-order accurate, so on
    non-uniform nodes it refines a peak where the three-point parabola of
    ``dominant_wavenumber`` is off by ~(dk/k*)^2. A few small dense operations: it is called
    at every output of a run."""
    lo, hi = max(0, i - half), min(k.size, i + half + 1)
    if hi - lo < 4:
        return None
    x = np.asarray(k[lo:hi], float)
    y = np.asarray(amp[lo:hi], float)
    # the result depends on the window's values and i's place in it only: a run asks for the
    # same peak twice per output (k* and the robust wavenumber's tallest lobe)
    key = (x.tobytes(), y.tobytes(), i - lo)
    if key in _PEAKS:
        return _PEAKS[key]
    best = _spline_peak(x, y, i - lo)
    if len(_PEAKS) >= 8:
        _PEAKS.pop(next(iter(_PEAKS)))
    _PEAKS[key] = best
    return best


_PEAKS: dict = {}
"""The last few ``spline_peak`` results, by (window nodes, window values, node's place)."""


def _spline_peak(x: np.ndarray, y: np.ndarray, i: int):
    """``spline_peak`` on the window (x, y) around its node i (in Python floats: a window is
    9 nodes, and numpy's per-call cost would be most of the work)."""
    lo, hi = 0, x.size
    s = small_slopes(x, y)
    x, y = x.tolist(), y.tolist()
    best = None
    for j in range(max(i - 1, lo), min(i + 1, hi - 1)):  # the intervals either side of node i
        h = x[j + 1 - lo] - x[j - lo]
        y0, y1, s0, s1 = y[j - lo], y[j + 1 - lo], s[j - lo] * h, s[j + 1 - lo] * h
        c2, c3 = 3.0 * (y1 - y0) - 2.0 * s0 - s1, s0 + s1 - 2.0 * (y1 - y0)
        # p(u) = y0 + s0 u + c2 u^2 + c3 u^3 on u in [0, 1]; p'(u) = s0 + 2 c2 u + 3 c3 u^2
        qa, qb, qc = 3.0 * c3, 2.0 * c2, s0
        if qa == 0.0:
            roots = [-qc / qb] if qb != 0.0 else []
        else:
            disc = qb * qb - 4.0 * qa * qc
            if disc < 0.0:
                roots = []
            else:
                r = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))
                roots = [r / qa] + ([qc / r] if r != 0.0 else [])
        for u in roots:
            if 0.0 <= u <= 1.0 and 2.0 * c2 + 6.0 * c3 * u <= 0.0:  # a maximum
                val = y0 + u * (s0 + u * (c2 + u * c3))
                if best is None or val > best[1]:
                    best = (float(x[j - lo] + u * h), float(val))
    return best


KSTAR_STATUS = ("interior_peak", "flat_maximum", "peak_at_bottom_edge", "peak_at_top_edge")
"""Why a row has (status 0) or has not (1-3) a k*, by the code stored in the series
``kstar_status``: 0 the maximum of |a_k| is a strict peak inside the grid; 1 it is shared with
a neighbouring node (a flat start, or an all-zero spectrum: there is no peak); 2 and 3 it is a
strict peak within ``EDGE_NODES`` of the grid's bottom or top (the grid does not hold the peak).
A row of status 1-3 stores k* = NaN: the refined argmax would be a node of the grid, not a
wavenumber of the spectrum. The names are the run file's ``flag_meanings``."""
KSTAR_PEAK, KSTAR_FLAT, KSTAR_BOTTOM, KSTAR_TOP = range(len(KSTAR_STATUS))

EDGE_NODES = 3
"""k* within this many nodes of either end of the grid stops the run (``peak_inside``)."""


def kstar_status(k: np.ndarray, a: np.ndarray) -> int:
    """The code of ``KSTAR_STATUS`` for the spectrum a on the increasing nodes k: whether its
    largest |a_k| is a peak that k* can be read from. A maximum equal to a neighbour's (exactly:
    a flat start holds one amplitude on every node, and any step after it breaks the tie) is
    ``KSTAR_FLAT``; a strict maximum within ``EDGE_NODES`` of either end is ``KSTAR_BOTTOM`` /
    ``KSTAR_TOP``. Grids too small to have an interior (at most 4 ``EDGE_NODES`` nodes, as in
    ``peak_inside``) are checked for flatness only."""
    amp = np.abs(np.asarray(a, float))
    n = amp.size
    if n == 0 or not amp.max() > 0:
        return KSTAR_FLAT
    i = int(np.argmax(amp))  # the first of equal maxima: only a right neighbour can tie
    if i < n - 1 and amp[i + 1] >= amp[i]:
        return KSTAR_FLAT
    if n > 4 * EDGE_NODES:
        if i < EDGE_NODES:
            return KSTAR_BOTTOM
        if i >= n - EDGE_NODES:
            return KSTAR_TOP
    return KSTAR_PEAK


def peak_inside(k: np.ndarray, a: np.ndarray, t: float, where: str = "grid") -> int:
    """Index of argmax |a_k|, or a NumericalFailure if it lies within EDGE_NODES of either end
    of the nodes: the grid no longer holds the peak (k* has reached a fixed bottom, or the top is
    too low), and any k* reported would be the edge's, not the spectrum's. Call it once the run
    has left its start (a flat start has its maximum anywhere). Grids too small to have an
    interior (a few test modes) are not checked."""
    from coarsen.errors import NumericalFailure

    i = int(np.argmax(np.abs(a)))
    if k.size <= 4 * EDGE_NODES:
        return i
    if i < EDGE_NODES or i >= k.size - EDGE_NODES:
        edge, ke = ("bottom", k[0]) if i < EDGE_NODES else ("top", k[-1])
        raise NumericalFailure(
            f"k* = {k[i]:.6g} at t = {t:.6g} is within {EDGE_NODES} nodes of the {where}'s "
            f"{edge} k = {ke:.6g}: the {where} cannot represent the spectral peak")
    return i

