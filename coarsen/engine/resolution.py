"""Whether a fixed grid still resolves the modes near k*: the neighbour phase step at the peak.

What. Neighbouring modes at k, a spacing dk apart, drift apart in phase at the rate
omega'(k) dk = (5/2) k^(3/2) dk; by time t their phase step is ``phase_step = 2.5 k^1.5 t dk``.
On a fixed grid it grows without bound at the peak: on a uniform grid like t^(2/5) dk (k* falls
like t^(-2/5)), on a geometric grid (dk = k (ratio - 1)) it stays constant, since k*^(5/2) t is
(nearly) constant. ``phase_step_at_kstar`` evaluates it along a run's series with the grid's
local spacing at k*; ``fixed_grid_warning`` is the line a fixed-grid run prints (at the end of
``coarsen run`` / ``resume``; ``coarsen inspect`` shows the value) once it passed ``PHASE_TOL``.

Why this number. A uniform grid taken too far breaks down without reaching either end: k* wanders
up and k* t^(2/5) leaves the law, and nothing in the run fails. The phase step at k* is what
such a grid has passed when it breaks down: against converged references the k* error grows
past 1e-2 once the phase step is of order 1/2 rad, and stays at the grid's ordinary
discretisation error below ``PHASE_TOL``. The criterion is empirical, not derived: why the
peak's modes stop acting as a continuum at a phase step of order 1/2 rather than pi is not
worked out. The measurements (uniform grids on k <= 3 and k <= 15 against converged
references, the phase step where each broke down) are in docs/science/remeshing.md, "When a
fixed grid is enough", made by ``python analysis/studies/fixed_grid_breakdown.py``.
"""

from __future__ import annotations

import numpy as np

PHASE_TOL = 0.3
"""The neighbour phase step at k* (rad) beyond which a fixed grid's run is told that it may no
longer be right. Why this value: below the smallest phase step at which converged references
show a k* error above 1e-2, with a margin (docs/science/remeshing.md, "When a fixed
grid is enough")."""


def phase_step_at_kstar(grid_k: np.ndarray, t: np.ndarray, kstar: np.ndarray) -> np.ndarray:
    """2.5 k*^1.5 t dk(k*) along a series, dk(k) the grid's node spacing at k (interpolated
    between the midpoints of its nodes)."""
    k = np.asarray(grid_k, float)
    mid, dk = 0.5 * (k[1:] + k[:-1]), np.diff(k)
    ks = np.asarray(kstar, float)
    return 2.5 * ks ** 1.5 * np.asarray(t, float) * np.interp(ks, mid, dk)


def _series_phase(grid_k, series: dict):
    """(t, k*, phase step) over the rows of a series ("t", "kstar") with t > 0 and a k*."""
    t = np.asarray(series.get("t", ()), float)
    ks = np.asarray(series.get("kstar", ()), float)
    ok = (t > 0) & np.isfinite(ks) & (ks > 0)
    return t[ok], ks[ok], phase_step_at_kstar(grid_k, t[ok], ks[ok])


def largest_phase_step(cfg, series: dict) -> float:
    """The largest phase step at k* of a fixed-grid run of ``cfg`` (a RunConfig) over
    ``series``; nan for a remeshed run or before the first output."""
    if cfg.remesh is not None and cfg.remesh.enabled:
        return float("nan")
    ph = _series_phase(cfg.grid.build().k, series)[2]
    return float(ph.max()) if ph.size else float("nan")


def fixed_grid_warning(grid_k, series: dict, tol: float = PHASE_TOL) -> str | None:
    """The warning for a fixed-grid run whose phase step at k* passed ``tol`` (or None):
    ``series`` has "t" and "kstar" (a run file's series)."""
    t, ks, ph = _series_phase(grid_k, series)
    over = np.flatnonzero(ph > tol)
    if over.size == 0:
        return None
    i = over[0]
    return (f"the fixed grid's neighbour phase step at k* passed {tol:g} rad at t = {t[i]:.4g} "
            f"(k* = {ks[i]:.4g}; {ph.max():.2f} rad by the end): k* errors above 1e-2 were "
            f"measured from 0.43-0.75 rad on, and nothing else in the run fails; refine the grid "
            f"or remesh (coarsen.engine.resolution; docs/guide/reliability.md, 'Guards on the numerics')")
