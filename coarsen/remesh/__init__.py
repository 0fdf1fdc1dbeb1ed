"""Adaptive k-grid remeshing: a resolved band that follows k*, and an averaged out-band.

Why. The stiffest mode sets the RATTLE step (omega ~ k_max^(5/2)) while k* falls like t^(-2/5),
and a fixed grid recurs once neighbouring modes dephase (phase step 2.5 k^(3/2) dk t ~ 2 pi).
Both are cured by a band whose ends and spacing follow k* and t. But the modes above the band
hold most of (A2) and enter P; they cannot simply be dropped.

The method, one file per part (each says what and why):

    band.py       where the band is: nodes (geometric at low k, phase-resolved above), the top K
                  that follows the similarity scale t^(-2/5) (or k*), the bottom that follows the
                  frozen modes, the C-infinity taper
    transfer.py   how modes move onto new nodes: demodulated spline interpolation; the scale
                  onto (A2) and the velocity correction onto its rate
    outband.py    what happens to the modes that leave: adiabatic actions, the share of (A2)
                  S(P) and the out-band energy as power series in P
    reservoir.py  the frozen modes below the band: their state from the run's start and P alone
    target.py     what the band must satisfy between remeshes: C - S(Pbar), carried as a deficit
                  of its own (EffectiveConstraint)
    band_stepper.py  how the band is stepped (RATTLE or trigonometric RATTLE, BAND_KERNELS; the
                  kernels are coarsen.engine.kernels.coupled) and the magnitude guards (MAX_T_END)
    state.py      BandState; how a run starts and continues; total energy and refined k*
    remesher.py   Remesher: when to remesh (the remesh clock, t grows by ``growth``) and the
                  treatments (adiabatic, frozen, plain)
    source.py     SourceProcedure: the source's own shrink-and-refine grids (treatment "schedule"),
                  a second implementation of the same contract, for comparison
    check.py      the out-band check: max |projection| of the remeshes as an error indicator,
                  and the warnings of a run whose out-band is not exact or whose band top was
                  not where kappa_top put it
    params.py     RemeshParams: the [remesh] table (coarsen.config.RemeshConfig) and the numbers
                  the band shares with [time], [grid] and [initial]

Interface. ``coarsen.workflow.problem.build_remesher(cfg)`` (the workflow layer, above this one)
gives the grid policy of a remeshed config: a ``Remesher``, or a ``SourceProcedure`` for
treatment "schedule", with parameters ``RemeshParams.from_config(cfg)`` (the [remesh] table plus
the step, spacing and first top the band shares with a fixed grid). Its ``initial_state(t0,
velocity)`` gives the first band state (a geometric low-k tail down to k_min is needed from t =
0: k* of a late time lies far below the paper's first node); pass its ``constraint`` (the band's
target C - S(Pbar), rebound at every remesh) and the policy itself to
``coarsen.engine.loop.integrate``: it is what the run loop asks of the grid
(``coarsen.engine.base.GridPolicy``), as a fixed grid's ``FixedGrid`` is. Energy: the loop's
band-level balance is kept continuous across remeshes; the physical check is
``total_energy(state)`` (band plus the out-band's phase-averaged energy) against
``state.energy_total0``; each remesh's change of it is ``info["energy_change"]`` (relative). Run
files store a band state under the tag ``"band"`` (``coarsen.io.tags``).
"""

from coarsen.remesh.band import VALID_FACTOR, band_nodes, band_top, smooth_step, taper
from coarsen.remesh.check import OUTBAND_TOL, outband_indicator, outband_warning
from coarsen.remesh.outband import actions, energy_moments, moments, out_energy, share_exact
from coarsen.remesh.params import FOLLOW, TREATMENTS, RemeshParams, params_from_config
from coarsen.remesh.remesher import Remesher
from coarsen.remesh.state import (BandState, band_state_on, continued, initial_band_state,
                                  kstar_refined, similarity_image, total_energy)
from coarsen.remesh.band_stepper import (BAND_KERNELS, MAX_T_END, BandStepper, EffectiveConstraint,
                                         band_stages)
from coarsen.remesh.source import SourceProcedure
from coarsen.remesh.transfer import demod_interp, onto_rate, plain_interp

__all__ = [
    # the public surface
    "Remesher", "SourceProcedure", "RemeshParams", "BandState",
    # the parts of the method
    "BAND_KERNELS", "MAX_T_END", "BandStepper", "EffectiveConstraint", "FOLLOW", "OUTBAND_TOL",
    "TREATMENTS", "VALID_FACTOR", "outband_indicator", "outband_warning",
    "actions", "band_nodes", "band_stages", "band_state_on", "band_top", "continued",
    "demod_interp", "energy_moments", "initial_band_state", "kstar_refined", "moments",
    "onto_rate", "out_energy", "params_from_config", "plain_interp", "share_exact",
    "similarity_image", "smooth_step", "taper", "total_energy",
]
