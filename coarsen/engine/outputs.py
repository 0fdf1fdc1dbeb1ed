"""When a run writes: log-spaced output times, rounded to the fixed step grid.

Output times are t0 (always), then ``per_decade`` log-spaced times per decade from
``first`` (from t0 if first <= t0) up to t_end, and t_end itself. The runner rounds each to the
nearest whole number of steps, so every recorded t is an exact step time. Spectra are written at
the outputs nearest to ``spectra_per_decade`` log-spaced times per decade, and at the ends.
"""

from __future__ import annotations

import math

import numpy as np


def log_times(start: float, end: float, per_decade: int) -> np.ndarray:
    """start, then the grid 10^(j/per_decade) strictly inside (start, end), then end."""
    if per_decade <= 0:
        return np.array([start, end])
    j0 = math.floor(per_decade * math.log10(start)) + 1
    j1 = math.ceil(per_decade * math.log10(end)) - 1
    inner = 10.0 ** (np.arange(j0, j1 + 1) / per_decade)
    inner = inner[(inner > start * (1 + 1e-9)) & (inner < end * (1 - 1e-9))]
    return np.concatenate(([start], inner, [end]))


def output_times(t0: float, t_end: float, first: float, per_decade: int,
                 spectra_per_decade: int):
    """(times, is_spectrum): output times from t0 to t_end and a spectrum flag for each."""
    start = min(max(first, t0), t_end) if t0 > 0 else min(first, t_end)
    times = log_times(start, t_end, per_decade)
    if start > t0:
        times = np.concatenate(([t0], times))
    spec = np.zeros(times.size, dtype=bool)
    spec[0] = spec[-1] = True
    if spectra_per_decade > 0:
        logt = np.log10(np.maximum(times, start))
        for target in np.log10(log_times(start, t_end, spectra_per_decade)):
            spec[np.argmin(np.abs(logt - target))] = True
    return times, spec
