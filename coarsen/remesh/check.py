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
For a smooth start that part has dephased when the modes leave (uniform start, paper set-up:
|projection| <= 1.7e-5 at every remesh to t = 300, k* within 1.2e-4 of brute force); a rough
start keeps narrow, coherent lines in its high-k spectrum (random phases: |projection|
2.7e-3 to 1.1e-2 at the first remeshes), and the remeshed k* is then off brute force by
0.12-2.6 times the indicator (12 random-phase starts, seeds 1-6, correlation 1 and 0.5,
t <= 300 or 30; ``analysis/studies/random_phase_study.py indicator``). It is an indicator, not a bound: on a
smaller set-up (k <= 6) it was 0.49-0.71 for seeds 1, 2 (0.06-2 over seeds 1-4 with the remeshes
at outputs, before the remesh clock). It saw the other way an out-band went wrong too, fixed
since (a top that does not move hands nothing out, ``remesher._tapered``): a uniform start on
k <= 3, whose band top stayed at k_cut = 3, within 3 k*, had indicator 1.7e-2 and k* 0.5-1.7%
off brute force at t = 3-1000; now 1.4e-4 and 9.7e-5.
"""

from __future__ import annotations

import math

OUTBAND_TOL = 1e-3
"""Above this max |projection| a run is told that its out-band is not exact (k* may be off by
about the indicator; below it the measured k* errors were <= 1.2e-4 on the paper set-up)."""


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
