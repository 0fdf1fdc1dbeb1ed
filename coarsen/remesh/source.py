"""The source's own procedure (``[remesh] treatment = "schedule"``), kept for comparison.

The source integrated on uniform grids that it shrank and refined as k* fell, once per decade:
on (10^m, 10^(m+1)] (m >= 1) the grid is k_max = 2 s, dk = s / 4000 with s = 10^(-0.4 (m - 3))
(so k <= 2 with spacing 1/4000 for 1e3 < t <= 1e4), starting from the paper set-up's uniform
grid (``first_grid``). At each change (``due``) (a, a') are interpolated linearly onto the new
grid (``coarsen.remesh.transfer.plain_interp``), the modes outside it are dropped (and with them
their share of (A2) and most of the energy: a schedule run does not conserve energy, and the
runner does not check it), then the state is rescaled onto (A2), projected onto its rate, and P
recomputed from the index-reduced formula (``move``).

``SourceProcedure`` is this procedure as a grid policy (``coarsen.engine.base.GridPolicy``),
a second implementation of the remesher's contract beside the band's ``Remesher``: its state is
a band state with an empty out-band, its rule ``due`` and its move ``move``, and it does not
conserve energy.
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine import diagnostics
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.remesh.remesher import Remesher
from coarsen.remesh.state import BandState, initial_band_state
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


class SourceProcedure(Remesher):
    """The source's grids, one per decade after t = 10, as a ``GridPolicy``: the remesh clock
    and the checks of ``Remesher``, with this module's rule (``due``) and move (``move``).

    ``conserves_energy`` is False: the procedure drops the modes outside its domain (and with
    them most of the energy) by design, so the run loop does not check the energy balance.
    """

    conserves_energy = False

    def _first_state(self, base: Constraint, t0: float, velocity: str, spectrum) -> BandState:
        """The start on the first grid (``first_grid``): uniform spacing up to the band's top."""
        p = self.params
        return initial_band_state(p, base, t0, velocity, spectrum,
                                  grid=first_grid(p.dk_max, p.top))

    def due(self, state: BandState, t: float | None = None) -> bool:
        return due(state.t if t is None else t, state.t_last)

    def _earliest(self, state: BandState) -> float:
        return 10.0 * (1 - 1e-12)

    def _move(self, state: BandState, base: Constraint, t: float, kstar: float):
        """The decade's grid (``move``) as a band state with an empty out-band."""
        p = self.params
        grid, a_n, v_n, P, K, info = move(state.grid, state.a, state.v, base, t)
        new = BandState(grid, a_n, v_n, t_start=t, h=p.band_h_omega(t) / K ** 2.5, step=0, P=P,
                        work=state.work, energy0=state.energy0, smom=np.zeros(1), Pbar=P, tau=0.0,
                        K=K, t_last=t, deficit=base.value(t), share0=0.0, t_ref=t,
                        mom_scale=K * K)
        return new, info

    def _design_time(self, t: float) -> float:
        return 0.0
