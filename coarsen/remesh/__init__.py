"""Adaptive k-grid remeshing: a resolved band that follows k*, and an averaged out-band.

Why. The stiffest mode sets the RATTLE step (omega ~ k_max^(5/2)) while k* falls like t^(-2/5),
and a fixed grid recurs once neighbouring modes dephase (phase step 2.5 k^(3/2) dk t ~ 2 pi).
Both are cured by a band whose ends and spacing follow k* and t. But the modes above the band
hold most of (A2) (95% above 3 k* at t = 100) and enter P; they cannot simply be dropped.

The method, one file per part (each says what and why):

    band.py       where the band is: nodes (geometric at low k, phase-resolved above), the top K
                  that follows the similarity scale t^(-2/5) (or k*), the C-infinity taper
    transfer.py   how modes move onto new nodes: demodulated spline interpolation; the scale
                  onto (A2) and the velocity correction onto its rate
    outband.py    what happens to the modes that leave: adiabatic actions, the share of (A2)
                  S(P) and the out-band energy as power series in P
    stepper.py    how the band is stepped (RATTLE or trigonometric RATTLE, BAND_KERNELS) and what
                  it must satisfy meanwhile: C - S(Pbar) (EffectiveConstraint)
    state.py      BandState; how a run starts and continues; total energy and refined k*
    remesher.py   Remesher: when to remesh (t doubles) and the treatments (adiabatic, frozen, plain)
    schedule.py   the source's own shrink-and-refine procedure (treatment "schedule"), for comparison
    check.py      the out-band check: max |projection| of the remeshes as an error indicator,
                  and the warning of a run whose out-band is not exact (a rough start)
    params.py     RemeshParams: the [remesh] table (coarsen.config.RemeshConfig) and [time], [grid]
    config.py     from_config: a Remesher for a run config
    study.py      run(): the remeshing study's driver (analysis/studies/remesh_study.py)

Interface. ``from_config(cfg) -> Remesher`` (``RemeshParams.from_config(cfg)``: the [remesh]
table plus the step, spacing and first top the band shares with a fixed grid); ``Remesher.initial_state(t0, velocity)`` gives the first band state (a
geometric low-k tail down to k_min is needed from t = 0: k*(1e10) ~ 2.5e-4 lies below the
paper's first node 1/400); pass ``Remesher.constraint`` (the band's target C - S(Pbar), rebound
at every remesh) and the Remesher itself to ``runner.run``: it is what the run loop asks of
the grid (``coarsen.runner.Remesher``: next_remesh, remesh, energy, kstar, conserves_energy,
stepper_factory), as a fixed grid's ``runner.FixedGrid`` is. ``run(params, t_end, ...)`` is the
driver of the study. Energy: the runner's
band-level balance is kept continuous across remeshes; the physical check is
``total_energy(state)`` (band plus the out-band's phase-averaged energy) against
``state.energy_total0``; each remesh's change of it is ``info["energy_change"]`` (relative).

Every name below was importable from the single module ``coarsen.remesh`` this package
replaces, and still is; run files name the state class ``coarsen.remesh:BandState``.
"""

from coarsen.remesh.band import VALID_FACTOR, band_nodes, band_top, smooth_step, taper
from coarsen.remesh.check import OUTBAND_TOL, outband_indicator, outband_warning
from coarsen.remesh.config import from_config
from coarsen.remesh.outband import actions, energy_moments, moments, out_energy, share_exact
from coarsen.remesh.params import FOLLOW, TREATMENTS, RemeshParams, params_from_config
from coarsen.remesh.remesher import Remesher
from coarsen.remesh.state import (BandState, band_state_on, continued, initial_band_state,
                                  kstar_refined, similarity_image, total_energy)
from coarsen.remesh.stepper import (BAND_KERNELS, MAX_T_END, BandStepper, EffectiveConstraint,
                                    band_stages)
from coarsen.remesh.study import run
from coarsen.remesh.transfer import demod_interp, onto_rate, plain_interp

__all__ = [
    # the public surface
    "Remesher", "from_config", "RemeshParams", "BandState", "run",
    # the parts of the method
    "BAND_KERNELS", "MAX_T_END", "BandStepper", "EffectiveConstraint", "FOLLOW", "OUTBAND_TOL",
    "TREATMENTS", "VALID_FACTOR", "outband_indicator", "outband_warning",
    "actions", "band_nodes", "band_stages", "band_state_on", "band_top", "continued",
    "demod_interp", "energy_moments", "initial_band_state", "kstar_refined", "moments",
    "onto_rate", "out_energy", "params_from_config", "plain_interp", "share_exact",
    "similarity_image", "smooth_step", "taper", "total_energy",
]
