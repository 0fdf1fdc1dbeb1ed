"""The state of a remeshed run: the band's modes plus the out-band, how a run starts and
continues, and what the state reports (total energy, k* on non-uniform nodes).

* ``BandState`` is a ``ModeState`` of the band with the out-band's P-series (``smom`` for the
  share of (A2), ``emom`` for the energy), the filtered multiplier Pbar and its time tau, and the
  remeshing bookkeeping (band top K, time of the last remesh and the grid's design time).
  The band's share of (A2) falls like t^(-2/5) (docs/drift_theory.md, section 4): 6e-5 of C at
  t = 1e10, 1e-40 at 1e100. So its target is never formed as C - S(P), a difference of numbers
  equal to 40 digits, but carried as a number of its own, the deficit D = C(t_ref) - S(0)
  (``band_target``), updated at each remesh by what moves out (``share0`` = S(0) is kept for
  diagnostics and continuation); the P-dependent part of S and the out-band energy are series
  in P / mom_scale (mom_scale = K^2 of the band), so no term overflows when k ~ 1e-40. Run
  files store it under the tag ``"band"`` (``coarsen.io.tags``), so a checkpoint resumes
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

from coarsen.engine import diagnostics
from coarsen.engine.kernels import coupled as ob
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.remesh import reservoir
from coarsen.remesh.band import band_nodes
from coarsen.remesh.params import RemeshParams
from coarsen.remesh.target import EffectiveConstraint, base_constraint, out_share_dP
from coarsen.remesh.transfer import onto_rate
from coarsen.engine.state import ModeState
@dataclass
class BandState(ModeState):
    """A ModeState of the band plus the out-band: moments of S(P), filtered P, bookkeeping."""
    smom: np.ndarray = field(default_factory=lambda: np.zeros(1))
    Pbar: float = 0.0
    tau: float = 0.0
    M_last: float = math.nan       # the band kernel's last M and target rate (continue a call
    Cp_last: float = math.nan      #   exactly; NaN on a new band: from P)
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
    deficit: float = math.nan      # D = C(t_ref) - S(0): the band's target at P = 0 (band_target)
    share0: float = 0.0            # S(0): the out-band's share of (A2) at P = 0
    t_ref: float = 0.0             # the time D refers to (the last remesh)
    mom_scale: float = 1.0         # smom[j], emom[j] hold the P-series in (P / mom_scale)^j
    mode_steps: float = 0.0        # modes x steps integrated so far (the run's deterministic cost)
    res_t: float = math.nan        # the frozen modes below the band (coarsen.remesh.reservoir):
    res_kind: int = 0              #   the start's time (NaN: no model), "start" (0) or "flat" (1),
    res_scale: float = 1.0         #   the start's projection onto (A2): a_0 = scale a_raw,
    res_beta: float = 0.0          #   a_0' = scale v_raw - beta k^3 a_0,
    res_a0: float = 0.0            #   "flat": (a, a') below the lowest node ("start", default
    res_v0: float = 0.0            #   uniform spectrum: a_raw' = res_v0 a_raw),
    res_a3: float = 0.0            #   "flat": the k^3 terms of (a, a') below the lowest node,
    res_v3: float = 0.0
    res_I1: float = 0.0            #   int_{t0}^t P dt,
    res_I2: float = 0.0            #   int_{t0}^t (int P) dt


# ------------------------------------------------------------------------------------------
# what a band state reports

def total_energy(state: BandState) -> float:
    """Band energy plus the out-band's phase-averaged energy (its P-series at Pbar)."""
    return (diagnostics.energy(state.grid, state.a, state.v)
            + ob.share(state.emom, state.Pbar / state.mom_scale)[0])


def similarity_image(state: BandState, s: float) -> BandState:
    """The state mapped by the scaling symmetry of (A1)-(A2) at n = 0: t -> s t,
    k -> s^(-2/5) k, a -> s^(3/5) a (so a' -> s^(-2/5) a'), P -> s^(-4/5) P. Shares of (A2) are
    invariant, energies scale like s^(-4/5); a test of the engine at other magnitudes."""
    lk, la, lv, lP, lE = s ** -0.4, s ** 0.6, s ** -0.4, s ** -0.8, s ** -0.8
    st = replace(state, grid=ModeGrid(state.grid.k * lk, state.grid.w * lk),
                 a=state.a * la, v=state.v * lv, smom=state.smom.copy(),
                 emom=state.emom * lE, out_k=state.out_k * lk,
                 out_wJ=state.out_wJ * s ** -0.2, extra=dict(state.extra))
    st.t_start *= s
    st.h *= s
    st.P *= lP
    st.Pbar *= lP
    st.M_last *= lP
    st.Cp_last /= s  # C_band' (work ~ int P C' dt scales like an energy)
    st.tau *= s
    st.K *= lk
    st.t_last *= s
    st.t_design *= s
    st.t_ref *= s
    st.mom_scale *= lk * lk
    st.work *= lE
    st.energy0 *= lE
    st.energy_total0 *= lE
    st.P_integral *= s ** 0.2
    # the image of a start f(k) is s^(3/5) f(s^(2/5) k): exact here for a flat f (the test's)
    st.res_t *= s
    st.res_scale *= la
    st.res_beta *= s ** 0.2
    st.res_a0 *= la
    st.res_v0 *= lv if st.res_kind == 1 else 1.0 / s
    st.res_a3 *= la * lk ** -3
    st.res_v3 *= lv * lk ** -3
    st.res_I1 *= s ** 0.2
    st.res_I2 *= s ** 1.2
    return st


def kstar_refined(k: np.ndarray, a: np.ndarray, half: int = 4) -> float:
    """k* = argmax |a_k| refined by the maximum of a cubic spline through the 2*half+1 nodes
    around the discrete maximum (on the band's non-uniform nodes the three-point parabola of
    ``diagnostics.dominant_wavenumber`` is off by ~(dk/k*)^2)."""
    amp = np.abs(a)
    i = int(np.argmax(amp))
    if min(k.size, i + half + 1) - max(0, i - half) < 4:
        return diagnostics.dominant_wavenumber(k, a)
    peak = diagnostics.spline_peak(k, amp, i, half)
    return float(k[i]) if peak is None else peak[0]


# ------------------------------------------------------------------------------------------
# starts

def initial_band_state(params: RemeshParams, constraint: Constraint, t0: float = 0.0,
                       velocity: str = "rest", spectrum=None, grid: ModeGrid | None = None) -> BandState:
    """The first band grid (k_min <= k <= k_max, the run's grid.k_max, default k_cut;
    phase-resolved to growth * t_first) with the paper set-up's uniform spectrum on k <= k_cut,
    or ``spectrum(grid) -> (a, a')`` (unprojected) if given. ``grid``, if given, replaces the
    first band grid: a grid policy with grids of its own (``coarsen.remesh.source``), which then
    has no frozen-mode model below the grid and no design time."""
    from coarsen.engine.modes import initial
    p = params
    constraint = base_constraint(constraint)
    own = grid is None
    if own:
        nodes = band_nodes(p.k_min, p.top, p.growth * max(p.t_first, t0), p.phase, p.ppd, p.dk_max)
        grid = ModeGrid.from_nodes(nodes)
    vratio = 0.0
    if spectrum is None:
        a = initial.uniform(grid, p.k_cut)
        vratio = 0.0 if velocity == "rest" else constraint.rate(t0) / (2 * constraint.value(t0))
        v = a * vratio
    else:
        a, v = spectrum(grid)
    st = band_state_on(grid, a, v, constraint, t0, p)
    if p.bottom == "frozen" and own:
        model = reservoir.from_start(t0, *reservoir.projection(grid, a, v, constraint, t0), vratio)
        for name, val in model.items():
            setattr(st, name, val)
    st.tau = p.tau_omega / st.K ** 2.5
    st.t_design = p.growth * max(p.t_first, t0) if own else 0.0
    return st


def band_state_on(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint, t0: float,
                  params: RemeshParams) -> BandState:
    """(a, a') projected onto (A2) at t0 on any grid (the first band's, a file's, a fixed-grid
    run's) as a BandState with no out-band and no P filter yet."""
    from coarsen.engine.modes import initial
    a, v = initial.project(grid, a, v, constraint, t0)
    K = grid.k_max
    P = diagnostics.multiplier_index_reduced(grid, a, v, constraint, t0)
    st = BandState(grid, a, v, t_start=t0, h=params.band_h_omega(t0) / K ** 2.5, step=0, P=P, work=0.0,
                   energy0=diagnostics.energy(grid, a, v), smom=np.zeros(1), Pbar=P, tau=0.0,
                   K=K, t_last=max(t0, 1e-300), deficit=constraint.value(t0), share0=0.0,
                   t_ref=t0, mom_scale=K * K)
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
    if math.isnan(st.deficit):  # a state from a file made before the deficit existed
        st.share0, st.mom_scale = (float(st.smom[0]) if st.smom.size else 0.0), 1.0
        st.smom[:1] = 0.0
    band = diagnostics.constraint_value(st.grid, st.a)
    dS = out_share_dP(st)[0]
    total = band + st.share0 + dS
    s2 = constraint.value(t0) / total
    s = math.sqrt(s2)
    st.a *= s
    st.v *= s
    st.smom *= s2
    st.emom *= s2
    st.out_wJ *= s2
    st.S_frozen *= s2
    st.share0 *= s2
    st.deficit = s2 * (band + dS)  # the band's target at t0 is its own (scaled) share
    st.t_ref = t0
    st.res_t = math.nan  # the frozen modes are refitted from the continued band's bottom
    onto_rate(st.grid, st.a, st.v, EffectiveConstraint(constraint).bind(st).rate(t0))
    st.t_start, st.step, st.work, st.P_integral = t0, 0, 0.0, 0.0
    st.kappa_top = 0.0  # the band's similarity scale restarts with the new law
    st.energy0 = diagnostics.energy(st.grid, st.a, st.v)
    st.energy_total0 = total_energy(st)
    return st
