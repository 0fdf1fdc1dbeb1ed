"""``ModeState``: everything needed to continue a run exactly.

Grid, (a, a'), time as start time plus a whole number of steps of a fixed size (so a resumed run
takes the same steps), the current multiplier P, the accumulated work int (P/2) C' dt of the
energy balance, int P dt (whose differences give the time-averaged P of a row), and any arrays a
grid policy keeps to continue exactly (``extra``; also a stopped stretch's hand-over,
``coarsen.engine.stretch.STRETCH_KEYS``). Subclasses (the remeshing band's ``BandState``) add
fields; the run file stores every dataclass field under the class's tag
(``coarsen.io.tags``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coarsen.engine import diagnostics
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid


@dataclass
class ModeState:
    grid: ModeGrid
    a: np.ndarray
    v: np.ndarray
    t_start: float      # time of step 0 of the current grid segment
    h: float            # step size on this segment
    step: int           # steps taken since t_start
    P: float            # multiplier at time t
    work: float         # int_{t0}^{t} (P/2) C'(s) ds
    energy0: float      # E(t0), reference of the energy balance
    P_integral: float = 0.0  # int_{t0}^{t} P dt (its differences give the time-averaged P)
    extra: dict = field(default_factory=dict)  # arrays a remesher needs to continue exactly;
    # also, stopped between two kernel calls, the stepper's hand-over (STRETCH_KEYS)

    @property
    def t(self) -> float:
        return self.t_start + self.step * self.h


def initial_state(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint,
                  t0: float, h: float) -> ModeState:
    """A state at t0 from amplitudes already projected onto the constraint."""
    P = diagnostics.multiplier_index_reduced(grid, a, v, constraint, t0)
    return ModeState(grid, np.array(a, dtype=np.float64), np.array(v, dtype=np.float64),
                     t_start=t0, h=h, step=0, P=P, work=0.0,
                     energy0=diagnostics.energy(grid, a, v))
