"""When a run writes: log-spaced output times, rounded to the fixed step grid.

Output times are t0 (always), then ``per_decade`` log-spaced times per decade from
``first`` (or from t0 if t0 > 0) up to t_end, and t_end itself. Each is rounded to the nearest
whole number of steps, so every recorded t is an exact step time t0 + m h. Spectra are written
at the outputs nearest to ``spectra_per_decade`` log-spaced times per decade, and at the ends.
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


def output_steps(t0: float, t_end: float, h: float, first: float, per_decade: int,
                 spectra_per_decade: int):
    """(steps, is_spectrum): strictly increasing step counts from t0 and a spectrum flag each."""
    start = t0 if t0 > 0 else min(first, t_end)
    times = log_times(start, t_end, per_decade)
    if t0 == 0:
        times = np.concatenate(([0.0], times))
    steps = np.unique(np.rint((times - t0) / h).astype(np.int64))
    n_end = int(np.rint((t_end - t0) / h))
    steps = steps[(steps >= 0) & (steps <= n_end)]
    if steps[-1] != n_end:
        steps = np.append(steps, n_end)
    spec = np.zeros(steps.size, dtype=bool)
    spec[0] = spec[-1] = True
    if spectra_per_decade > 0 and steps.size > 2:
        t = t0 + steps * h
        positive = t > 0
        targets = log_times(max(start, t[positive][0]), t_end, spectra_per_decade)
        logt = np.log10(t[positive])
        idx = np.flatnonzero(positive)
        for target in np.log10(targets):
            spec[idx[np.argmin(np.abs(logt - target))]] = True
    return steps, spec
