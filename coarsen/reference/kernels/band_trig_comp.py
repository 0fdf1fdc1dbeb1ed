"""The remeshed band stepped by Suzuki's 4th-order composition of the trigonometric step: a
band kernel that did not pay in the work-precision study (kept for the record).

``coarsen.engine.kernels.coupled.advance_band_trig`` takes any symmetric composition; the engine uses
one stage (``[remesh] kernel = "trig"``). With Suzuki's five stages the k* error at t = 10 is
of 4th order only for h k^(5/2) -> 0: at the band's steps (h K^(5/2) ~ 0.3-2) it falls like
h^2, and five passes a step cost more than they save (analysis/benchmarks/work_precision.py).
"""

from __future__ import annotations

import numpy as np

from coarsen import remesh

_P4 = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
SUZUKI = np.array([_P4, _P4, 1.0 - 4.0 * _P4, _P4, _P4])
"""Stage fractions (p, p, 1 - 4p, p, p), p = 1 / (4 - 4^(1/3)); the middle one is -0.658."""


def stepper(grid, constraint) -> remesh.BandStepper:
    """A BandStepper whose steps are the Suzuki composition of the trigonometric band step."""
    st = remesh.BandStepper(grid, constraint, "trig")
    st.stages = SUZUKI
    return st
