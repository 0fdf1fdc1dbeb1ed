"""Adaptive k-grid remeshing: a resolved band that follows k*, and an averaged out-band (issue 3).

Why. The stiffest mode sets the RATTLE step (omega ~ k_max^(5/2)) while k* falls like t^(-2/5),
and a fixed grid recurs once neighbouring modes dephase (phase step 2.5 k^(3/2) dk t ~ 2 pi).
Both are cured by a band whose ends and spacing follow k* and t. But the modes above the band
hold most of (A2) (95% above 3 k* at t = 100) and enter P; they cannot simply be dropped.

The pieces (all documented where they are implemented):

* Band grid (``band_nodes``): k_min (fixed, tiny) to K (``band_top``), node density
  max(ppd / (k ln 10), 2.5 k^(3/2) t_d / phase, 1 / dk_max): geometric at low k (the low-k tail
  that matters for the drift), and above it the spacing that keeps the phase step between
  neighbours below ``phase`` radians up to the design time t_d = growth * t (the next remesh).
  The top K = kappa_top t^(-2/5) (``follow = "similarity"``, default), kappa_top = beta k* t^(2/5)
  at the first remesh: in kappa = k t^(2/5) the band is then self-similar, with constant modes and
  steps per decade. ``follow = "kstar"`` keeps K = beta k*; as kappa* drifts its cost per decade
  grows like kappa*^5 (x5.6 from t = 10 to 1e10), for no measurable gain (analysis/remesh_study.py).
* Rule (``Remesher.due``): remesh when t >= growth * t_last (and t >= t_first). Between remeshes
  the phase step grows from phase / growth to phase.
* Transfer of (a, a') (``transfer``): demodulated interpolation. Z = (a - i a'/w) exp(-i w t) with
  w = k^(5/2) is constant for a free oscillator, so Z is smooth in k even where the phases of
  neighbours are scrambled; cubic splines of Re Z and Im Z in ln k onto the new nodes, then back.
* Taper: the band's amplitudes are multiplied by a C-infinity window f(k), 1 below K/taper and 0
  at K. The part (1 - f^2) of every old mode's action goes to the out-band on the *old* grid, so
  band and out-band split each mode's share of (A2) with weights f^2 and 1 - f^2 that are
  smooth in k: no truncation edge, whose oscillatory endpoint term would otherwise leak into
  (A2), its derivative and P.
* Out-band (``kernels/outband.py``): adiabatic oscillators, share S(P) = sum w k^2 J / Omega(P),
  kept as a power series in P; the band obeys (A2) with target C - S(Pbar).
* Band step (``kernel``, ``BAND_KERNELS``): RATTLE (default; the study's numbers) or the
  trigonometric RATTLE step (``"trig"``), whose k* error is ~14x smaller at the same h_omega:
  at h_omega = 0.35 it reaches t = 1e10 for 0.17-0.23 CPU-s per decade (RATTLE at 0.1:
  0.3-0.58) with k* t^(2/5) and P t^(4/5) within 2.2e-4 and 2.5e-4 of the RATTLE baseline at
  every decade 1 ... 1e10 (within the baseline's own refinement spread, 2.1e-4 and 7.8e-4;
  analysis/remesh_study.py late, variants "trig band ...").
* Exactness: after the transfer the band's amplitudes are scaled onto C - S(Pbar) and the
  velocities corrected along k^3 a onto its derivative (both corrections are recorded in the
  info and are at interpolation accuracy for the tapered treatments).

Interface. ``from_config(cfg, table) -> Remesher`` (``table`` = the [remesh] table, keys = the
``RemeshParams`` fields); ``Remesher.initial_state(t0, velocity)`` gives the first band state (a
geometric low-k tail down to k_min is needed from t = 0: k*(1e10) ~ 2.5e-4 lies below the
paper's first node 1/400); pass ``Remesher.constraint`` (the band's target C - S(Pbar), rebound
at every remesh) and ``Remesher.stepper_factory`` to ``runner.run``. ``run(params, t_end, ...)``
is the driver of the study (analysis/remesh_study.py). Energy: the runner's band-level balance is
kept continuous across remeshes; the physical check is ``total_energy(state)`` (band plus the
out-band's phase-averaged energy) against ``state.energy_total0``; each remesh's change of it
is ``info["energy_change"]`` (relative).

Treatments (``RemeshParams.treatment``):
    "adiabatic"  taper + out-band share S(P) with its P-dependence (default; kept, see the study)
    "frozen"     taper + out-band share frozen at its value at removal
    "plain"      no taper: drop the modes above K, keep their instantaneous share of (A2) frozen,
                 no velocity re-projection (the issue's best simple treatment)
    "schedule"   the source's procedure: uniform grids shrunk and refined once per decade,
                 k_max = 2 s, dk = s / 4000, s = 10^(-0.4 (m - 3)) on (10^m, 10^(m+1)], linear
                 interpolation of (a, a'), modes outside dropped, rescaled onto (A2) and projected.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline

from coarsen import diagnostics
from coarsen.errors import NumericalFailure
from coarsen.kernels import outband as ob
from coarsen.kernels import rattle
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeArrays, ModeGrid
from coarsen.stepper import ModeState

TREATMENTS = ("adiabatic", "frozen", "plain", "schedule")
FOLLOW = ("similarity", "kstar")
BAND_KERNELS = {"rattle": None, "trig": ob.TRIG_ONE}
"""How the band is stepped (``RemeshParams.kernel``), both 2nd order and symmetric, the same
band, out-band and target: RATTLE (``outband.advance_band``; its phase error (h omega)^2 / 24 in
the stiff band-top modes sets the k* error, -1.1e-2 h_omega^2 at t = 10), or the trigonometric
step, whose free flow is exact, so only the coupling P k^3 a is split (``advance_band_trig``;
-8e-4 h_omega^2, so 3.7 times the step for the same k* error: analysis/work_precision.py)."""


def band_stages(kernel: str):
    """The stage fractions of a band kernel (None for RATTLE); a bad name is a ValueError that
    names it (RemeshParams and BandStepper both check through here)."""
    if kernel not in BAND_KERNELS:
        raise ValueError(f"remesh.kernel = {kernel!r} not one of {tuple(BAND_KERNELS)}")
    return BAND_KERNELS[kernel]


VALID_FACTOR = 1.6
"""A band grid may be used up to VALID_FACTOR times its design time (phase step <= 1.6 phase)."""


@dataclass(frozen=True)
class RemeshParams:
    treatment: str = "adiabatic"
    beta: float = 10.0        # band top K = beta k* at the first remesh
    follow: str = "similarity"  # K then falls like t^(-2/5) ("similarity") or stays beta k* ("kstar")
    beta_min: float = 4.0     # "similarity": K never below beta_min k* (then it follows k*)
    taper: float = 2.0        # window from K / taper (f = 1) to K (f = 0)
    growth: float = 2.0       # remesh when t >= growth * t_last
    phase: float = 0.5        # neighbour phase step 2.5 k^1.5 dk t_d at the design time t_d
    ppd: float = 200.0        # geometric nodes per decade at low k (sets the k* resolution: 1.1% of k*)
    k_min: float = 1e-7       # lowest node (fixed for the whole run)
    dk_max: float = 1.0 / 400.0
    h_omega: float = 0.1      # h = h_omega / K^2.5 (0.35 leaves a 1e-3 error in k*; see study)
    kernel: str = "rattle"    # how the band is stepped: BAND_KERNELS
    tau_omega: float = 20.0   # out-band filter time tau = tau_omega / K^2.5
    t_first: float = 2.0      # no remesh before this time
    n_moments: int = 24       # terms of the P-series of the out-band share
    k_cut: float = 15.0       # initial spectrum: uniform on 0 < k <= k_cut

    def __post_init__(self):
        if self.treatment not in TREATMENTS:
            raise ValueError(f"remesh treatment {self.treatment!r} not one of {TREATMENTS}")
        band_stages(self.kernel)
        if self.follow not in FOLLOW:
            raise ValueError(f"remesh.follow = {self.follow!r} not one of {FOLLOW}")
        for name in ("beta", "beta_min", "taper", "growth", "phase", "ppd", "k_min", "dk_max", "h_omega",
                     "t_first"):
            if not getattr(self, name) > 0:
                raise ValueError(f"remesh.{name} = {getattr(self, name)!r} must be > 0")
        if self.taper <= 1 or self.growth <= 1:
            raise ValueError("remesh.taper and remesh.growth must be > 1")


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


# ------------------------------------------------------------------------------------------
# grids

def band_nodes(k_min, K, t_design, phase, ppd, dk_max, k_floor_uniform=None):
    """Nodes from k_min to K (both included) with density max(geometric, phase-resolved, 1/dk_max)."""
    u = np.linspace(math.log(k_min), math.log(K), 20000)
    k = np.exp(u)
    dens = np.maximum(ppd / (k * math.log(10.0)), 2.5 * k ** 1.5 * t_design / phase)
    dens = np.maximum(dens, 1.0 / dk_max)
    # nodes per unit ln k = dens * k; cumulative count by the trapezoidal rule in u
    g = dens * k
    N = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(u))))
    n = max(int(math.ceil(N[-1])), 8)
    targets = np.linspace(0.0, N[-1], n + 1)
    nodes = np.exp(np.interp(targets, N, u))
    nodes[0], nodes[-1] = k_min, K
    return nodes


def smooth_step(x):
    """C-infinity step: 0 for x <= 0, 1 for x >= 1."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    out = np.zeros_like(x)
    inner = (x > 0) & (x < 1)
    xi = x[inner]
    a = np.exp(-1.0 / xi)
    b = np.exp(-1.0 / (1.0 - xi))
    out[inner] = a / (a + b)
    out[x >= 1] = 1.0
    return out


def taper(k, K, ratio):
    """Window f: 1 for k <= K/ratio, 0 for k >= K, f = cos(pi S / 2) between (S smooth step in ln k)."""
    x = np.log(np.asarray(k) / (K / ratio)) / math.log(ratio)
    return np.cos(0.5 * math.pi * smooth_step(x))


def demod_interp(k_old, a, v, t, k_new):
    """(a, a') on k_new from k_old through the demodulated amplitude Z = (a - i a'/w) e^{-i w t}."""
    w_old = k_old ** 2.5
    ph = w_old * t
    c, s = np.cos(ph), np.sin(ph)
    # Z = (a - i v/w)(c - i s) = (a c - (v/w) s) - i (a s + (v/w) c)
    vw = v / w_old
    zr = a * c - vw * s
    zi = -(a * s + vw * c)
    u_old, u_new = np.log(k_old), np.log(k_new)
    outside = (k_new < k_old[0] * (1 - 1e-12)) | (k_new > k_old[-1] * (1 + 1e-12))
    zr_n = np.where(outside, 0.0, CubicSpline(u_old, zr)(u_new))  # nothing is invented outside
    zi_n = np.where(outside, 0.0, CubicSpline(u_old, zi)(u_new))
    w_new = k_new ** 2.5
    ph = w_new * t
    c, s = np.cos(ph), np.sin(ph)
    # a - i v/w = Z e^{+i w t} = (zr + i zi)(c + i s)
    a_n = zr_n * c - zi_n * s
    v_n = -w_new * (zr_n * s + zi_n * c)
    return a_n, v_n


def kstar_refined(k, a, half=4):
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


def plain_interp(k_old, a, v, k_new):
    return np.interp(k_new, k_old, a, left=0.0, right=0.0), np.interp(k_new, k_old, v, left=0.0, right=0.0)


def band_top(params, state, kstar, t):
    """(K, kappa_top): the band top at a remesh at time t, never above the current top.

    "kstar": K = beta k*, a fixed multiple of k*. Since kappa* = k* t^(2/5) drifts (1.6 at t = 2
    to 2.5 at 1e10), its cost per decade grows like kappa*^5 (modes ~ K^(5/2) t, steps ~ t K^(5/2)).
    "similarity": K = kappa_top t^(-2/5) with kappa_top = beta k* t^(2/5) at the first remesh: the
    band is self-similar in kappa = k t^(2/5), so modes and steps per decade are constant; K / k*
    falls from beta to beta kappa*(t_1) / kappa*(t) (10 -> 6.2 on the paper set-up), and the rule
    falls back to K = beta_min k* if it would go below that. Either way K >= 2 taper sqrt(-P)."""
    p = params
    # the slab moved out (k >= K / taper) must be stable oscillators well clear of k^2 = -P,
    # where the P-series of their share converges at least like 4^-j
    K_stable = 2.0 * p.taper * math.sqrt(max(-state.Pbar, 0.0))
    if p.follow == "kstar":
        return min(state.K, max(p.beta * kstar, K_stable)), 0.0
    kappa_top = state.kappa_top if state.kappa_top > 0 else p.beta * kstar * t ** 0.4
    K = max(kappa_top * t ** -0.4, p.beta_min * kstar, K_stable)
    return min(state.K, K), kappa_top


# ------------------------------------------------------------------------------------------
# out-band

def _binom_half(m):
    """binom(-1/2, j) for j = 0..m-1."""
    c = np.empty(m)
    c[0] = 1.0
    for j in range(1, m):
        c[j] = c[j - 1] * (-0.5 - (j - 1)) / j
    return c


def actions(k, a, v, P):
    """J = (a'^2 + Omega^2 a^2) / (2 Omega), Omega^2 = k^5 + P k^3 (> 0 required)."""
    om2 = k ** 5 + P * k ** 3
    if np.any(om2 <= 0):
        raise NumericalFailure("a mode leaving the band is not a stable oscillator (k^2 < -P)")
    om = np.sqrt(om2)
    return (v * v + om2 * a * a) / (2.0 * om)


def _power_sums(coef, base, k):
    """coef_j sum base k^(-2j), j = 0 .. len(coef) - 1: the P-series of a sum over modes."""
    inv = k ** -2.0
    out = np.empty(coef.size)
    term = base.copy()
    for j in range(coef.size):
        out[j] = coef[j] * term.sum()
        term *= inv
    return out


def moments(k, wJ, m):
    """s_j = binom(-1/2, j) sum wJ k^2 k^(-2.5 - 2j): S(P) = sum_j s_j P^j = sum wJ k^2 / Omega(P)."""
    return _power_sums(_binom_half(m), wJ * k ** -0.5, k)


def energy_moments(k, wJ, m):
    """e_j with sum_j e_j P^j = sum wJ (2 k^5 + P k^3) / (2 k Omega(P)) (the out-band energy)."""
    c = _binom_half(m)
    e = c.copy()
    e[1:] += 0.5 * c[:-1]
    return _power_sums(e, wJ * k ** 1.5, k)


def share_exact(k, wJ, P):
    """Direct S(P) from the stored out-band nodes (check of the series)."""
    return float(np.sum(wJ * k * k / np.sqrt(k ** 5 + P * k ** 3)))


def out_energy(k, wJ, P):
    """Phase-averaged energy of the out-band: sum w J (2 k^5 + P k^3) / (2 k Omega)."""
    if k.size == 0:
        return 0.0
    om = np.sqrt(k ** 5 + P * k ** 3)
    return float(np.sum(wJ * (2 * k ** 5 + P * k ** 3) / (2 * k * om)))


# ------------------------------------------------------------------------------------------
# stepper

class BandStepper:
    """``advance(state, nsteps)`` for a BandState: one of BAND_KERNELS on the band with the
    out-band target."""

    def __init__(self, grid: ModeGrid, constraint: Constraint, kernel: str = "rattle"):
        self.stages = band_stages(kernel)
        self.grid = grid
        self.constraint = _base(constraint)
        self.coef = ModeArrays.of(grid)
        self._out = np.zeros(ob.N_OUT)

    def advance(self, state: BandState, nsteps: int) -> None:
        if nsteps <= 0:
            return
        t_to = state.t + nsteps * state.h
        if state.t_design > 0 and t_to > VALID_FACTOR * state.t_design:
            raise NumericalFailure(
                f"band grid designed up to t = {state.t_design:.4g} asked to reach t = {t_to:.4g}: "
                "outputs (where the remesher is asked) must be at least every factor "
                f"{VALID_FACTOR:g} in t beyond the remesh growth factor")
        c = self.coef
        out = self._out
        out[:] = 0.0
        args = (state.a, state.v, c.k3, c.k5, c.q2, c.q5, state.h, state.t, int(nsteps),
                self.constraint.c0, self.constraint.n, state.P, state.Pbar, state.smom, state.tau)
        if self.stages is None:
            ob.advance_band(*args, out)
        else:
            ob.advance_band_trig(*args, self.stages, out)
        done = int(out[1])
        state.step += done
        if done > 0:
            state.P = float(out[2])
            state.Pbar = float(out[7])
            state.work += float(out[4])
            state.P_integral += float(out[8])
        status = int(out[0])
        if status == rattle.NO_REAL_ROOT:
            raise NumericalFailure(f"band: no real position multiplier at t = {out[6]:.10g} "
                                   f"(discriminant {out[5]:.3e})")
        if status == rattle.NOT_FINITE:
            raise NumericalFailure(f"band: non-finite multiplier or amplitudes at t = {out[6]:.10g}")


class EffectiveConstraint:
    """What the band must satisfy: C(t) - S(Pbar) and its rate. Duck-types ``Constraint`` for
    ``runner.diagnose`` (value, rate, accel, n, c0) once ``bind(state)`` has been called, so the
    runner's constraint residual checks the band against its true target."""

    def __init__(self, base: Constraint):
        self.base = base
        self.n, self.c0 = base.n, base.c0
        self.state = None

    def bind(self, state):
        self.state = state
        return self

    def _S(self):
        st = self.state
        if st is None:
            return 0.0, 0.0
        s, d = ob.share(st.smom, st.Pbar)
        return s, d

    def value(self, t):
        return self.base.value(t) - self._S()[0]

    def rate(self, t):
        st = self.state
        r = self.base.rate(t)
        if st is None or st.tau <= 0:
            return r
        return r - self._S()[1] * (st.P - st.Pbar) / st.tau

    def accel(self, t):
        return self.base.accel(t)

    def check_start(self, t0):
        self.base.check_start(t0)


def _base(constraint):
    return constraint.base if isinstance(constraint, EffectiveConstraint) else constraint


# ------------------------------------------------------------------------------------------
# states

def total_energy(state: BandState) -> float:
    """Band energy plus the out-band's phase-averaged energy (its P-series at Pbar)."""
    return diagnostics.energy(state.grid, state.a, state.v) + ob.share(state.emom, state.Pbar)[0]


def initial_band_state(params: RemeshParams, constraint: Constraint, t0: float = 0.0,
                       velocity: str = "rest", spectrum=None) -> BandState:
    """The first band grid (0 < k <= k_cut, phase-resolved to growth * t_first) with the paper
    set-up's uniform spectrum, or ``spectrum(grid) -> (a, a')`` (unprojected) if given."""
    from coarsen.modes import initial
    p = params
    constraint = _base(constraint)
    if p.treatment == "schedule":
        grid = ModeGrid.uniform(p.dk_max, p.k_cut)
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


def onto_rate(grid: ModeGrid, a, v, rate: float) -> float:
    """Correct v in place along the constraint force k^3 a so that sum w k^2 a a' = rate / 2
    (the derivative of (A2)); returns the coefficient removed."""
    q2 = grid.w * grid.k ** 2
    k3a = grid.k ** 3 * a
    beta = (float(np.dot(q2, a * v)) - 0.5 * rate) / float(np.dot(q2, k3a * a))
    v -= beta * k3a
    return beta


def band_state_on(grid: ModeGrid, a, v, constraint, t0: float, params: RemeshParams) -> BandState:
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


# ------------------------------------------------------------------------------------------
# the remesher

class Remesher:
    """``due(state, row)`` and ``remesh(state, constraint) -> (new_state, info)``."""

    def __init__(self, params: RemeshParams, constraint: Constraint | None = None):
        self.params = params
        self.log: list[dict] = []
        self.constraint = EffectiveConstraint(constraint) if constraint is not None else None
        """The constraint to hand to ``runner.run``: (A2) of the band, C - S(Pbar), bound to the
        current state (rebound at each remesh), so the runner's residual checks are right."""

    start = None
    """None (the paper set-up's uniform spectrum), or ``(kind, payload)``: ("spectrum",
    f(grid) -> (a, a')) on the first band grid; ("grid", (grid, a, a')) put on a band by a
    remesh at t0; ("continue", BandState) a remeshed run's final state (``continued``)."""

    def initial_state(self, t0: float = 0.0, velocity: str = "rest") -> BandState:
        """The first band state of a run (needs the constraint given at construction)."""
        base = self.constraint.base
        kind, payload = self.start or ("spectrum", None)
        if kind == "spectrum":
            st = initial_band_state(self.params, base, t0, velocity, payload)
        elif kind == "grid":
            grid, a, v = payload
            st, _ = self.remesh(band_state_on(grid, a, v, base, t0, self.params), base)
            st.energy_total0 = total_energy(st)
            st.energy0 = diagnostics.energy(st.grid, st.a, st.v)
        else:
            st = continued(payload, base, payload.t)
        self.constraint.bind(st)
        return st

    def stepper_factory(self, grid, constraint) -> BandStepper:
        """The band's stepper (``runner.run`` makes one per grid)."""
        return BandStepper(grid, constraint, self.params.kernel)

    # diagnostics the runner asks of a remeshing run ----------------------------------------
    @property
    def conserves_energy(self) -> bool:
        """False for the source's schedule, which drops the modes outside its domain (and
        with them most of the energy) by design: the runner then does not check energy."""
        return self.params.treatment != "schedule"

    @staticmethod
    def energy(state: BandState) -> tuple[float, float]:
        """(total energy now, at t0): band plus the out-band's phase-averaged energy."""
        return total_energy(state), state.energy_total0

    @staticmethod
    def kstar(state: BandState) -> float:
        """k* on the band's non-uniform nodes (spline-refined)."""
        return kstar_refined(state.grid.k, state.a)

    # the rule ------------------------------------------------------------------------------
    def due(self, state: BandState, row=None) -> bool:
        p = self.params
        t = state.t
        if p.treatment == "schedule":
            return self._schedule_scale(t) != self._schedule_scale(state.t_last) and t > 10.0 * (1 - 1e-12)
        # one step of slack: an output rounded to the step grid may land just short of the mark
        return t >= p.t_first and t >= p.growth * state.t_last - state.h

    @staticmethod
    def _schedule_scale(t):
        if t <= 10.0 * (1 + 1e-9):
            return None
        m = math.floor(math.log10(t) - 1e-9)
        return 10.0 ** (-0.4 * (m - 3))

    # the move ------------------------------------------------------------------------------
    def remesh(self, state: BandState, constraint) -> tuple[BandState, dict]:
        wall = time.perf_counter()
        p = self.params
        base = _base(constraint)
        t = state.t
        g_old = state.grid
        E_before = total_energy(state)
        kstar = diagnostics.dominant_wavenumber(g_old.k, state.a)
        if p.treatment == "schedule":
            new = self._schedule(state, base, t)
        else:
            new = self._band(state, base, t, kstar)
        new.t_last = t
        new.n_remesh = state.n_remesh + 1
        new.t_design = p.growth * t if p.treatment != "schedule" else 0.0
        E_after = total_energy(new)
        Cb = base.value(t) - ob.share(new.smom, new.Pbar)[0]
        info = dict(
            t=t, kstar=kstar, K=new.K, n_modes=new.grid.size, h=new.h,
            share_out=float(ob.share(new.smom, new.Pbar)[0]) / base.value(t),
            energy_before=E_before, energy_after=E_after,
            energy_change=(E_after - E_before) / abs(state.energy_total0),
            constraint_residual=abs(diagnostics.constraint_value(new.grid, new.a) - Cb) / base.value(t),
            rate_residual=diagnostics.constraint_rate_residual(
                new.grid, new.a, new.v, EffectiveConstraint(base).bind(new).rate(t)),
            wall=time.perf_counter() - wall,
        )
        info.update(getattr(new, "_transfer_info", {}))
        # keep the runner's band-level energy balance continuous across the remesh
        new.energy0 = state.energy0 + (diagnostics.energy(new.grid, new.a, new.v)
                                       - diagnostics.energy(g_old, state.a, state.v))
        new.work = state.work
        new.P_integral = state.P_integral
        new.energy_total0 = state.energy_total0
        self.log.append(info)
        if self.constraint is not None:
            self.constraint.bind(new)
        return new, info

    def _band(self, state: BandState, base: Constraint, t: float, kstar: float) -> BandState:
        p = self.params
        g_old = state.grid
        k_old, a_old, v_old = g_old.k, state.a, state.v
        K_old = state.K
        K, kappa_top = band_top(p, state, kstar, t)
        nodes = band_nodes(p.k_min, K, p.growth * t, p.phase, p.ppd, p.dk_max)
        if p.treatment == "plain":
            # sharp cut at K: new band from interpolation below K, drop everything above
            inside = k_old <= K
            a_n, v_n = demod_interp(k_old, a_old, v_old, t, nodes)
            f_old = np.where(inside, 0.0, 1.0)  # fraction moved out, per old node
            removed = g_old.w * k_old ** 2 * a_old ** 2 * f_old
            S_new = state.S_frozen + float(removed.sum())
            grid = ModeGrid.from_nodes(nodes)
            smom = np.array([S_new])
            out_k, out_wJ = state.out_k, state.out_wJ
            if K < K_old:
                sel = ~inside
                J = actions(k_old[sel], a_old[sel], v_old[sel], max(state.Pbar, -0.25 * K * K))
                out_k, out_wJ = k_old[sel], g_old.w[sel] * J
            # instantaneous share moved: no rescale, no projection (the kernel's first step absorbs it)
            Cb = base.value(t) - S_new
            sc = math.sqrt(Cb / diagnostics.constraint_value(grid, a_n))
            a_n = a_n * sc
            emom = _pad(state.emom, p.n_moments)
            if K < K_old:
                emom += energy_moments(k_old[sel], g_old.w[sel] * J, p.n_moments)
            new = BandState(grid, a_n, v_n, t_start=t, h=p.h_omega / K ** 2.5, step=0, P=state.P,
                            work=state.work, energy0=state.energy0, smom=smom, Pbar=state.Pbar,
                            tau=0.0, K=K, t_last=t, out_k=out_k, out_wJ=out_wJ, S_frozen=S_new,
                            emom=emom, kappa_top=kappa_top)
            new._transfer_info = dict(scale_minus_1=sc - 1.0, projection=0.0,
                                      moved=float(removed.sum()) / base.value(t))
            return new
        # tapered treatments
        f_n = taper(nodes, K, p.taper)
        a_n, v_n = demod_interp(k_old, a_old, v_old, t, nodes)
        a_n *= f_n
        v_n *= f_n
        # what leaves: (1 - f^2) of every old mode's action, on the old grid
        f_o = taper(k_old, K, p.taper)
        frac = 1.0 - f_o ** 2
        sel = frac > 0
        Pref = state.Pbar
        J = actions(k_old[sel], a_old[sel], v_old[sel], Pref)
        wJ = frac[sel] * g_old.w[sel] * J
        out_k, out_wJ = k_old[sel], wJ  # the slab moved now (diagnostics; the series carry the physics)
        moved_inst = float(np.sum(frac * g_old.w * k_old ** 2 * a_old ** 2))
        if p.treatment == "adiabatic":
            smom = state.smom.copy() if state.smom.size == p.n_moments else _pad(state.smom, p.n_moments)
            dmom = moments(k_old[sel], wJ, p.n_moments)
            smom += dmom
            S_frozen = 0.0
            # series check against the direct sum (for the slab moved now)
            s_series = ob.share(dmom, Pref)[0]
            s_direct = share_exact(k_old[sel], wJ, Pref)
            if abs(s_series - s_direct) > 1e-10 * base.value(t):  # the share enters C - S
                raise NumericalFailure(f"out-band P-series not converged at t = {t:.6g}: "
                                       f"{s_series:.16g} vs {s_direct:.16g}")
        else:  # frozen: the phase-averaged share at removal, fixed
            S_frozen = state.S_frozen + share_exact(k_old[sel], wJ, Pref)
            smom = np.array([S_frozen])
        emom = _pad(state.emom, p.n_moments) + energy_moments(k_old[sel], wJ, p.n_moments)
        grid = ModeGrid.from_nodes(nodes)
        tau = p.tau_omega / K ** 2.5 if p.treatment == "adiabatic" else 0.0
        new = BandState(grid, a_n, v_n, t_start=t, h=p.h_omega / K ** 2.5, step=0, P=state.P,
                        work=state.work, energy0=state.energy0, smom=smom, Pbar=state.Pbar,
                        tau=tau, K=K, t_last=t, out_k=out_k, out_wJ=out_wJ, S_frozen=S_frozen,
                        emom=emom, kappa_top=kappa_top)
        # exact (A2) and its derivative
        target = EffectiveConstraint(base).bind(new)
        Cb = target.value(t)
        sc = math.sqrt(Cb / diagnostics.constraint_value(grid, new.a))
        new.a *= sc
        new.v *= sc
        beta = onto_rate(grid, new.a, new.v, target.rate(t))
        q2, k3a = grid.w * grid.k ** 2, grid.k ** 3 * new.a
        S_mean_moved = share_exact(k_old[sel], wJ, Pref)
        new._transfer_info = dict(scale_minus_1=sc - 1.0,
                                  projection=beta * math.sqrt(float(np.dot(q2, k3a * k3a)) / max(float(np.dot(q2, new.v * new.v)), 1e-300)),
                                  moved=moved_inst / base.value(t),
                                  moved_mean_minus_inst=(S_mean_moved - moved_inst) / base.value(t))
        return new

    def _schedule(self, state: BandState, base: Constraint, t: float) -> BandState:
        s = self._schedule_scale(t)
        g_old = state.grid
        K = min(2.0 * s, g_old.k_max)
        grid = ModeGrid.uniform(s / 4000.0, K)
        a_n, v_n = plain_interp(g_old.k, state.a, state.v, grid.k)
        C = base.value(t)
        sc = math.sqrt(C / diagnostics.constraint_value(grid, a_n))
        a_n *= sc
        v_n *= sc
        beta = onto_rate(grid, a_n, v_n, base.rate(t))
        P = diagnostics.multiplier_index_reduced(grid, a_n, v_n, base, t)
        new = BandState(grid, a_n, v_n, t_start=t, h=self.params.h_omega / K ** 2.5, step=0, P=P,
                        work=state.work, energy0=state.energy0, smom=np.zeros(1), Pbar=P, tau=0.0,
                        K=K, t_last=t)
        new._transfer_info = dict(scale_minus_1=sc - 1.0, projection=beta, moved=0.0)
        return new


def _pad(s, m):
    out = np.zeros(m)
    out[:min(m, s.size)] = s[:m]
    return out


# ------------------------------------------------------------------------------------------
# config and driver

def params_from_config(table: dict | None) -> RemeshParams:
    """RemeshParams from a [remesh] table (keys = the RemeshParams fields; ``enabled`` ignored)."""
    table = dict(table or {})
    table.pop("enabled", None)
    unknown = set(table) - set(RemeshParams.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown [remesh] keys: {sorted(unknown)}")
    return RemeshParams(**table)


def from_config(cfg, table: dict | None = None) -> Remesher:
    """A Remesher for a run config. ``table`` is the [remesh] table (keys: the RemeshParams
    fields; defaults are the study's); the band keeps its own h_omega (default 0.1: the config's
    0.35 leaves ~1e-3 in k* at the band top). The start, from [initial]:

    uniform, random_phase with ``correlation``  sampled on the first band grid (k_cut from [initial])
    file          the file's spectrum on its own nodes, put on a band by a remesh at t0
    continue      the final state of a run file (``problem.final_state``, from rest or with
                  its velocities); a remeshed one keeps its band and out-band

    random_phase without ``correlation`` is refused: node-by-node phases are not a function of k,
    so no interpolation can carry them to a new band. Use with the runner::

        rem = remesh.from_config(cfg, table)
        state = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
        runner.run(state, rem.constraint, times, spectra, handlers, remesher=rem,
                   stepper_factory=rem.stepper_factory)
    """
    from coarsen import problem
    from coarsen.modes import initial

    ini = cfg.initial
    if ini.kind == "random_phase" and ini.correlation is None:
        raise ValueError("initial.correlation is required to remesh a random_phase start: phases "
                         "drawn node by node are not a function of k and cannot be moved to a new band")
    p = params_from_config(table)
    p = replace(p, k_cut=ini.k_cut)
    constraint = Constraint(n=cfg.constraint.n, c0=cfg.constraint.c0)
    rem = Remesher(p, constraint)
    if ini.kind in ("uniform", "random_phase"):
        rem.start = ("spectrum", lambda grid: problem.initial_spectrum(cfg, grid, constraint))
    elif ini.kind == "file":
        k, a, v = initial.read_spectrum(ini.file, ini.snapshot)
        if not k[0] > 0:
            raise ValueError(f"initial.file = {ini.file!r}: remeshing needs k > 0 (first k = {k[0]!r})")
        grid = ModeGrid.from_nodes(k)
        v = np.zeros_like(a) if v is None else v
        if ini.velocity == "consistent":
            v = a * constraint.rate(cfg.time.t0) / (2.0 * constraint.value(cfg.time.t0))
        rem.start = ("grid", (grid, a, v))
    else:
        old = problem.final_state(cfg)
        if isinstance(old, BandState):
            rem.start = ("continue", old)
        else:
            rem.start = ("grid", (old.grid, old.a, old.v))
    return rem


def run(params: RemeshParams, t_end: float, n: float = 0.0, t0: float | None = None,
        per_decade: int = 200, t_first_out: float = 1e-2, extra_times=(), callback=None,
        spectra_at=()):
    """Integrate the paper set-up with remeshing from t0 to t_end. Returns a dict of arrays:
    t, P, Pbar, kstar, n_modes, wall, cpu (process seconds), energy (total, n = 0), residual,
    and ``remesh`` (infos), ``spectra`` {t: (k, a, v)} at the requested times."""
    from coarsen.schedule import log_times
    constraint = Constraint(n=n)
    if t0 is None:
        t0 = 0.0 if n == 0 else 0.01
    state = initial_band_state(params, constraint, t0, velocity="rest" if n == 0 else "consistent")
    rem = Remesher(params)
    ts = log_times(max(t_first_out, t0 * 1.0001), t_end, per_decade)
    ts = np.unique(np.concatenate((ts, [x for x in extra_times if t0 < x <= t_end],
                                   [x for x in spectra_at if t0 < x <= t_end])))
    stepper = BandStepper(state.grid, constraint, params.kernel)
    eff = EffectiveConstraint(constraint)
    rows = []
    spectra = {}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for tt in ts:
        nst = max(0, int(round((tt - state.t_start) / state.h)) - state.step)
        stepper.advance(state, nst)
        eff.bind(state)
        res = diagnostics.constraint_residual(state.grid, state.a, eff.value(state.t)) * \
            eff.value(state.t) / constraint.value(state.t)
        E = total_energy(state)
        rows.append((state.t, state.P, state.Pbar, kstar_refined(state.grid.k, state.a),
                     state.grid.size, time.perf_counter() - wall0, E, res, state.K, state.h,
                     time.process_time() - cpu0))
        for ts_ in spectra_at:
            if abs(state.t - ts_) <= 0.5 * state.h and ts_ not in spectra:
                spectra[ts_] = (state.grid.k.copy(), state.a.copy(), state.v.copy())
        if callback is not None:
            callback(state, rows[-1])
        if rem.due(state):
            state, info = rem.remesh(state, constraint)
            stepper = BandStepper(state.grid, constraint, params.kernel)
    r = np.array(rows)
    keys = ("t", "P", "Pbar", "kstar", "n_modes", "wall", "energy", "residual", "K", "h", "cpu")
    out = {kk: r[:, i] for i, kk in enumerate(keys)}
    out["remesh"] = rem.log
    out["spectra"] = spectra
    out["state"] = state
    return out
