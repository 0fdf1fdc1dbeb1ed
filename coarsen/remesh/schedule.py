"""The source's own procedure (``[remesh] treatment = "schedule"``), kept for comparison.

The source integrated on uniform grids that it shrank and refined as k* fell, once per decade:
on (10^m, 10^(m+1)] (m >= 1) the grid is k_max = 2 s, dk = s / 4000 with s = 10^(-0.4 (m - 3))
(so k <= 2 with spacing 1/4000 for 1e3 < t <= 1e4), starting from the paper set-up's uniform
grid (``first_grid``). At each change (``due``) (a, a') are interpolated linearly onto the new
grid (``coarsen.remesh.transfer.plain_interp``), the modes outside it are dropped (and with them
their share of (A2) and most of the energy: a schedule run does not conserve energy, and the
runner does not check it), then the state is rescaled onto (A2), projected onto its rate, and P
recomputed from the index-reduced formula (``move``).

These are functions of grids and arrays; ``coarsen.remesh.remesher.Remesher`` calls them and
keeps the result as a band state with an empty out-band.
"""

from __future__ import annotations

import math

import numpy as np

from coarsen import diagnostics
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.remesh.transfer import onto_rate, plain_interp


def scale(t: float) -> float | None:
    """The decade's scale s = 10^(-0.4 (m - 3)) for t in (10^m, 10^(m+1)], None up to t = 10."""
    if t <= 10.0 * (1 + 1e-9):
        return None
    m = math.floor(math.log10(t) - 1e-9)
    return 10.0 ** (-0.4 * (m - 3))


def due(t: float, t_last: float) -> bool:
    """A new grid is due when t has entered another decade than the last remesh's (after t = 10)."""
    return scale(t) != scale(t_last) and t > 10.0 * (1 - 1e-12)


def first_grid(dk: float, k_cut: float) -> ModeGrid:
    """The grid up to t = 10: uniform with spacing dk on 0 < k <= k_cut."""
    return ModeGrid.uniform(dk, k_cut)


def move(grid_old: ModeGrid, a: np.ndarray, v: np.ndarray, base: Constraint, t: float):
    """The state (grid, a, a', P, K) on the decade's grid at t, on (A2) and its rate, and the
    remesh info (scale_minus_1, projection, moved)."""
    s = scale(t)
    K = min(2.0 * s, grid_old.k_max)
    grid = ModeGrid.uniform(s / 4000.0, K)
    a_n, v_n = plain_interp(grid_old.k, a, v, grid.k)
    C = base.value(t)
    sc = math.sqrt(C / diagnostics.constraint_value(grid, a_n))
    a_n *= sc
    v_n *= sc
    beta = onto_rate(grid, a_n, v_n, base.rate(t))
    P = diagnostics.multiplier_index_reduced(grid, a_n, v_n, base, t)
    return grid, a_n, v_n, P, K, dict(scale_minus_1=sc - 1.0, projection=beta, moved=0.0)
