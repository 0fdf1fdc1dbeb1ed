"""The out-band check: what a remeshed run's own remeshes say about the out-band's error.

What. At each remesh the moved state is corrected onto the band's target of (A2) and onto its
rate; the rate correction is logged as ``projection`` (the velocity change along the
constraint force k^3 a, relative to the band's velocities; ``coarsen.remesh.remesher``). The
indicator of a run is max |projection| over its remeshes (``outband_indicator``), and a run
whose indicator exceeds ``OUTBAND_TOL`` says so (``outband_warning``: a line on stderr at the
end of ``coarsen run`` / ``resume``, a line of ``coarsen inspect``, ``Run.outband_indicator``,
a per-seed value in an ensemble's summary).

Why it measures the out-band. The modes handed to the out-band keep their actions (the
adiabatic out-band, ``coarsen.remesh.outband``) but not their coherent oscillation: what they
carried of the rate of (A2) beyond its phase average is put onto the band by the projection.
For a smooth start that part has dephased when the modes leave, and the indicator stays far
below ``OUTBAND_TOL``; a rough start (random phases) keeps narrow, coherent lines in its high-k
spectrum, the indicator exceeds it, and the remeshed k* is off brute force by a number of the
order of the indicator. It is an indicator, not a bound: the ratio of k* error to indicator
varies from start to start. It also detects a band top that does not move (it would hand the
same window out at every remesh; ``remesher._tapered`` hands nothing out there). The
measurements (uniform and random-phase starts against brute force, the ratios, the held-top
case) are in docs/science/random_starts.md, "The out-band check", made by
``python analysis/studies/random_phase_study.py indicator`` and ``python analysis/studies/held_top.py``.
"""

from __future__ import annotations

import math

OUTBAND_TOL = 1e-3
"""Above this max |projection| a run is told that its out-band is not exact. Why this value:
k* is off brute force by about the indicator, so this is the k* error (relative) a run may carry
without a word; smooth starts stay well below it, rough ones above it (the measured
indicators and k* errors: docs/science/random_starts.md, "The out-band check")."""


def outband_indicator(remeshes) -> tuple[float, float]:
    """(max |projection|, the remesh time where it was reached) over a run's remesh log (a list
    of info dicts, as in ``RunRecord.remeshes``); (nan, nan) without remeshes or projections
    (a fixed grid; the source's schedule, which does not project)."""
    best, when = math.nan, math.nan
    for info in remeshes or ():
        x = abs(float(info.get("projection", math.nan)))
        if math.isfinite(x) and not x <= best:
            best, when = x, float(info.get("t", math.nan))
    return best, when


def outband_warning(remeshes, tol: float = OUTBAND_TOL) -> str | None:
    """The warning for a run whose indicator exceeds ``tol``, or None."""
    value, when = outband_indicator(remeshes)
    if not value > tol:
        return None
    return (f"the remesh at t = {when:.4g} had to correct the band's rate of (A2) by "
            f"{value:.1e} (out-band indicator, above {tol:g}): the modes it moved out were "
            f"still coherent (a rough start, or a band top close to k*), which the adiabatic "
            f"out-band does not follow; "
            f"expect k* off a brute-force run by about that much (docs/science/random_starts.md, 'Random initial "
            f"wrinkles')")


def top_warning(remeshes) -> str | None:
    """The warning for a run whose band top was not where ``remesh.kappa_top`` put it: remeshes
    whose K lies above kappa_top t^(-2/5) (``K_kappa`` of the remesh log), raised there by
    ``remesh.beta_min`` k* or by the out-band's stability bound 2 taper sqrt(|P|)
    (``coarsen.remesh.band.band_top``); None if there were none (or the log predates
    ``K_kappa``)."""
    over = [r for r in remeshes or () if float(r.get("K_kappa", math.nan)) > 0
            and float(r.get("K", math.nan)) > float(r["K_kappa"]) * (1 + 1e-9)]
    if not over:
        return None
    return (f"the band top was above remesh.kappa_top t^(-2/5) at {len(over)} of "
            f"{len(remeshes)} remeshes (from t = {float(over[0]['t']):.4g}): remesh.beta_min k* "
            f"or the out-band's stability bound 2 taper sqrt(|P|) set it there, not kappa_top "
            f"(raise kappa_top, or lower beta_min or taper)")
