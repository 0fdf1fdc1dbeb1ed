"""The named slots of the kernels' result array ``out``: readers index it by these names, never
by number (the same slot means different things in the two families of kernels).

``FixedOut`` is the layout of the fixed-grid kernels (``rattle.advance``, ``advance_plain``,
``trig.advance``, ``trig.advance_composed``), ``BandOut`` that of the band kernels
(``coupled.advance_band``, ``coupled.advance_band_trig``); the kernels write the slots in this order
(their module docstrings), and ``tests/test_rattle.py`` checks the layout on a real call.
The integrals are over the call, from its start.
"""

from __future__ import annotations

from enum import IntEnum


class FixedOut(IntEnum):
    STATUS = 0        # OK, NO_REAL_ROOT or NOT_FINITE (``rattle``)
    DONE = 1          # steps taken
    P = 2             # the multiplier at the end
    LAM = 3           # the position multiplier of the last step
    WORK = 4          # int (P/2) C' dt
    DISCRIMINANT = 5  # B^2 - A D of the failing step
    T_FAIL = 6        # time of the failing step
    P_INTEGRAL = 7    # int P dt
    SIZE = 8


class BandOut(IntEnum):
    STATUS = 0
    DONE = 1
    P = 2
    LAM = 3
    WORK = 4          # int (P/2) C_band' dt
    DISCRIMINANT = 5
    T_FAIL = 6
    PBAR = 7          # the filtered multiplier Pbar at the end
    P_INTEGRAL = 8    # int P dt
    P_INTEGRAL2 = 9   # int (int P dt') dt (drives the frozen modes below the band)
    M_LAST = 10       # M of the last step (the next call continues from it)
    CP_LAST = 11      # C_band' at the last step (likewise)
    SIZE = 12
