"""The state of a remeshed run: the band's modes plus the out-band, how a run starts and
continues, and what the state reports (total energy, k* on non-uniform nodes).

* ``BandState`` is a ``ModeState`` of the band with the out-band's P-series (``smom`` for the
  share of (A2), ``emom`` for the energy), the filtered multiplier Pbar and its time tau, and the
  remeshing bookkeeping (band top K, time of the last remesh and the grid's design time). Run
  files store it as ``coarsen.remesh:BandState`` (its public name), so a checkpoint resumes
  whichever module of the package the class is defined in.
* Starts: ``initial_band_state`` (the first band grid, phase-resolved to growth * t_first, with
  the paper set-up's uniform spectrum or a given one; a geometric low-k tail down to k_min is
  needed from t = 0: k*(1e10) ~ 2.5e-4 lies below the paper's first node 1/400),
  ``band_state_on`` (any grid's (a, a') projected onto (A2), no out-band yet) and ``continued``
  (a remeshed run's final state under another constraint law, band and out-band rescaled
  together by the linear symmetry of (A1)).
* Energy: the runner's band-level balance (``energy0``, ``work``) is kept continuous across
  remeshes; the physical check is ``total_energy(state)`` (band plus the out-band's
  phase-averaged energy) against ``state.energy_total0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline

from coarsen import diagnostics
from coarsen.kernels import outband as ob
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.remesh import schedule
from coarsen.remesh.band import band_nodes
from coarsen.remesh.params import RemeshParams
from coarsen.remesh.stepper import EffectiveConstraint, base_constraint
from coarsen.remesh.transfer import onto_rate
from coarsen.stepper import ModeState


@dataclass
class BandState(ModeState):
    """A ModeState of the band plus the out-band: moments of S(P), filtered P, bookkeeping."""
    smom: np.ndarray = field(default_factory=lambda: np.zeros(1))
    Pbar: float = 0.0
    tau: float = 0.0
    K: float = 0.0                 # band top (f(K) = 0)
    t_last: float = 0.0            # time of the last remesh
    out_k: np.ndarray = field(default_factory=lambda: np.zeros(0))   # last slab moved out
    out_wJ: np.ndarray = field(default_factory=lambda: np.zeros(0))  # its (1 - f^2) w J per node
    S_frozen: float = 0.0          # frozen/plain treatments: share held fixed
    emom: np.ndarray = field(default_factory=lambda: np.zeros(1))  # out-band energy series
    t_design: float = 0.0          # the grid keeps the phase step <= phase up to this time
    n_remesh: int = 0
    energy_total0: float = 0.0
    kappa_top: float = 0.0         # "similarity" band: K t^(2/5), fixed at the first remesh


BandState.__module__ = "coarsen.remesh"
"""The name run files store (``state_class = "coarsen.remesh:BandState"``), independent of the
file the class lives in."""


# ------------------------------------------------------------------------------------------
# what a band state reports

def total_energy(state: BandState) -> float:
    """Band energy plus the out-band's phase-averaged energy (its P-series at Pbar)."""
    return diagnostics.energy(state.grid, state.a, state.v) + ob.share(state.emom, state.Pbar)[0]


def kstar_refined(k: np.ndarray, a: np.ndarray, half: int = 4) -> float:
    """k* = argmax |a_k| refined by the maximum of a cubic spline through the 2*half+1 nodes
    around the discrete maximum (on the band's non-uniform nodes the three-point parabola of
    ``diagnostics.dominant_wavenumber`` is off by ~(dk/k*)^2)."""
    amp = np.abs(a)
    i = int(np.argmax(amp))
    lo, hi = max(0, i - half), min(k.size, i + half + 1)
    if hi - lo < 4:
        return diagnostics.dominant_wavenumber(k, a)
    cs = CubicSpline(k[lo:hi], amp[lo:hi])
    d = cs.derivative()
    roots = [r for r in d.roots(extrapolate=False) if k[max(i - 1, 0)] <= r <= k[min(i + 1, k.size - 1)]]
    if not roots:
        return float(k[i])
    return float(max(roots, key=lambda r: cs(r)))


# ------------------------------------------------------------------------------------------
# starts

def initial_band_state(params: RemeshParams, constraint: Constraint, t0: float = 0.0,
                       velocity: str = "rest", spectrum=None) -> BandState:
    """The first band grid (0 < k <= k_cut, phase-resolved to growth * t_first) with the paper
    set-up's uniform spectrum, or ``spectrum(grid) -> (a, a')`` (unprojected) if given."""
    from coarsen.modes import initial
    p = params
    constraint = base_constraint(constraint)
    if p.treatment == "schedule":
        grid = schedule.first_grid(p.dk_max, p.k_cut)
    else:
        nodes = band_nodes(p.k_min, p.k_cut, p.growth * max(p.t_first, t0), p.phase, p.ppd, p.dk_max)
        grid = ModeGrid.from_nodes(nodes)
    if spectrum is None:
        a = initial.uniform(grid, p.k_cut)
        v = np.zeros_like(a) if velocity == "rest" else a * constraint.rate(t0) / (2 * constraint.value(t0))
    else:
        a, v = spectrum(grid)
    st = band_state_on(grid, a, v, constraint, t0, p)
    st.tau = p.tau_omega / st.K ** 2.5
    st.t_design = p.growth * max(p.t_first, t0) if p.treatment != "schedule" else 0.0
    return st


def band_state_on(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint, t0: float,
                  params: RemeshParams) -> BandState:
    """(a, a') projected onto (A2) at t0 on any grid (the first band's, a file's, a fixed-grid
    run's) as a BandState with no out-band and no P filter yet."""
    from coarsen.modes import initial
    a, v = initial.project(grid, a, v, constraint, t0)
    K = grid.k_max
    P = diagnostics.multiplier_index_reduced(grid, a, v, constraint, t0)
    st = BandState(grid, a, v, t_start=t0, h=params.h_omega / K ** 2.5, step=0, P=P, work=0.0,
                   energy0=diagnostics.energy(grid, a, v), smom=np.zeros(1), Pbar=P, tau=0.0,
                   K=K, t_last=max(t0, 1e-300))
    st.energy_total0 = st.energy0
    return st


def continued(state: BandState, constraint: Constraint, t0: float) -> BandState:
    """A remeshed run's final state continued under another constraint law from t0: band and
    out-band scaled together onto C(t0) (the linear symmetry of (A1)), the band's velocities
    corrected along k^3 a onto the new rate, bookkeeping restarted at t0. (A start from rest
    zeroes the band's velocities before, ``problem.final_state``; the out-band's oscillators
    keep their actions.)"""
    st = replace(state, a=state.a.copy(), v=state.v.copy(), smom=state.smom.copy(),
                 emom=state.emom.copy(), out_wJ=state.out_wJ.copy())
    total = diagnostics.constraint_value(st.grid, st.a) + ob.share(st.smom, st.Pbar)[0]
    s2 = constraint.value(t0) / total
    s = math.sqrt(s2)
    st.a *= s
    st.v *= s
    st.smom *= s2
    st.emom *= s2
    st.out_wJ *= s2
    st.S_frozen *= s2
    onto_rate(st.grid, st.a, st.v, EffectiveConstraint(constraint).bind(st).rate(t0))
    st.t_start, st.step, st.work, st.P_integral = t0, 0, 0.0, 0.0
    st.kappa_top = 0.0  # the band's similarity scale restarts with the new law
    st.energy0 = diagnostics.energy(st.grid, st.a, st.v)
    st.energy_total0 = total_energy(st)
    return st
