"""The remesher: when to move to a new band (the rule), and how (the treatments).

* Rule (``Remesher.due``): remesh when t >= growth * t_last (and t >= t_first). Between remeshes
  the phase step grows from phase / growth to phase. The source's procedure is a second
  implementation of the same contract, with its own rule and move
  (``coarsen.remesh.source.SourceProcedure``). When (``Remesher.next_remesh``): at the first
  time of the remesh clock 10^(j / ticks_per_decade) where the rule holds; the clock is the
  band's own, so the output schedule never moves a remesh. With the defaults (growth 2, 20 ticks
  per decade, t_first 2) the remeshes fall every 7 ticks, at 10^(0.35 m) (growth 2.24 in
  effect), and on the outputs of every config with ``per_decade = 20``.
* A move (``Remesher.remesh``) lays out the new band (``coarsen.remesh.band``), moves the modes
  onto it (``coarsen.remesh.transfer``), hands what leaves to the out-band
  (``coarsen.remesh.outband``) and makes the result satisfy the band's target of (A2) and its
  derivative exactly. The treatments (``RemeshParams.treatment``) differ in what leaves:

      "adiabatic"  taper + out-band share S(P) with its P-dependence (default; kept, see the study)
      "frozen"     taper + out-band share frozen at its value at removal
      "plain"      no taper: drop the modes above K, keep their instantaneous share of (A2)
                   frozen, no velocity re-projection

  (``treatment = "schedule"`` is not a treatment of this band: ``coarsen.remesh.build`` makes a
  ``SourceProcedure`` for it.)

  With the taper the part (1 - f^2) of every old mode's action goes to the out-band on the *old*
  grid, where it was resolved; the band keeps f times each mode's (a, a') on the new nodes.
* Each move returns an info dict (the run file's /remesh columns): k*, K, the top kappa_top
  t^(-2/5) asked for (``K_kappa``, 0 when the top follows k*), modes, step, the
  out-band's share of (A2), the total energy before and after and its relative change
  ``energy_change``, the residuals of (A2) and its rate, the scale and projection corrections,
  the share moved, the wall time.
* What the run loop asks of it (the contract ``coarsen.engine.base.GridPolicy``, which a fixed
  grid's ``coarsen.engine.fixed.FixedGrid`` implements too): ``next_remesh``, ``remesh``,
  ``energy`` (band plus out-band), ``kstar`` (spline-refined on the non-uniform nodes),
  ``conserves_energy`` and ``stepper_factory`` (the band's kernel).
"""

from __future__ import annotations

import math
import time

import numpy as np

from coarsen.engine import diagnostics
from coarsen.errors import NumericalFailure
from coarsen.engine.kernels import coupled as ob
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.remesh.band import band_bottom, band_nodes, band_top, taper
from coarsen.remesh.outband import actions, energy_moments, moments, share_exact
from coarsen.remesh.params import RemeshParams
from coarsen.remesh.state import (BandState, band_state_on, continued, initial_band_state,
                                  kstar_refined, total_energy)
from coarsen.remesh.band_stepper import BandStepper
from coarsen.remesh.target import (EffectiveConstraint, band_target, base_constraint,
                                   rescaled_moments)
from coarsen.remesh import reservoir
from coarsen.remesh.transfer import demod_interp, onto_rate



def remesh_clock(j: int, ticks_per_decade: int) -> float:
    """Tick j of the remesh clock, 10^(j / ticks_per_decade) (the output schedule's lattice,
    ``coarsen.engine.outputs.log_times``, for the same count per decade)."""
    return 10.0 ** (j / ticks_per_decade)


class Remesher:
    """A band that follows k*: ``next_remesh(state)`` and ``remesh(state, constraint) ->
    (new_state, info)``, with the band's energy, k* and stepper: a
    ``coarsen.engine.base.GridPolicy``.

    Parameters
    ----------
    params
        The band's parameters (the [remesh] table).
    constraint
        The law C(t); given, ``self.constraint`` is the band's target C - S(Pbar) to hand to the
        run loop, and ``initial_state`` can be called.
    """

    def __init__(self, params: RemeshParams, constraint: Constraint | None = None):
        self.params = params
        self.log: list[dict] = []
        self.constraint = EffectiveConstraint(constraint) if constraint is not None else None
        """The constraint to hand to ``coarsen.engine.loop.integrate``: (A2) of the band,
        C - S(Pbar), bound to the current state (rebound at each remesh), so the loop's
        residual checks are right."""

    start = None
    """None (the paper set-up's uniform spectrum), or ``(kind, payload)``: ("spectrum",
    f(grid) -> (a, a')) on the first band grid; ("grid", (grid, a, a')) put on a band by a
    remesh at t0; ("handover", (grid, a, a', f, model)) the same for a fixed-grid run's state,
    with the frozen modes below it from that run's start f and the ``reservoir`` model fields;
    ("continue", BandState) a remeshed run's final state (``continued``)."""

    start_at_rest: bool = False
    """For a ("grid", ...) start: True if its a' vanishes as k -> 0 although it is not zero (a
    state reached from a start at rest, ``coarsen.workflow.problem.started_at_rest``), so the frozen modes
    below its lowest node get the k -> 0 velocity 0; False: 0 only if every a' is."""

    def initial_state(self, t0: float = 0.0, velocity: str = "rest") -> BandState:
        """The first band state of a run (needs the constraint given at construction)."""
        base = self.constraint.base
        kind, payload = self.start or ("spectrum", None)
        if kind == "spectrum":
            st = self._first_state(base, t0, velocity, payload)
        elif kind in ("grid", "handover"):
            grid, a, v = payload[:3]
            first = band_state_on(grid, a, v, base, t0, self.params)
            if kind == "handover":  # a fixed-grid run's state, below it the run's own start
                _set_model(first, payload[4])
            else:  # the file's spectrum, flat below it (at rest if its velocities were all zero)
                _set_model(first, reservoir.flat(first, t0, at_rest=self.start_at_rest or not np.any(v)))
            st, _ = self.remesh(first, base)
            st.energy_total0 = total_energy(st)
            st.energy0 = diagnostics.energy(st.grid, st.a, st.v)
        else:
            st = continued(payload, base, payload.t)
            _set_model(st, reservoir.flat(st, payload.t, at_rest=not np.any(payload.v)))
        self.constraint.bind(st)
        return st

    def _first_state(self, base: Constraint, t0: float, velocity: str, spectrum) -> BandState:
        """The state on the first grid of a start given as a spectrum (None: uniform)."""
        return initial_band_state(self.params, base, t0, velocity, spectrum)

    def start_function(self):
        """f(grid) -> (a_raw, v_raw) of the run's start, or None (the default uniform start, or
        a start given on nodes); what the frozen modes below the band are made of."""
        kind, payload = self.start or ("spectrum", None)
        if kind == "handover":
            return payload[3]
        return payload if kind == "spectrum" else None

    def stepper_factory(self, grid, constraint) -> BandStepper:
        """The band's stepper (``coarsen.engine.loop.integrate`` makes one per grid)."""
        return BandStepper(grid, constraint, self.params.kernel)

    # what the run loop measures ------------------------------------------------------------
    conserves_energy = True
    """The band hands what leaves it to the out-band, so the total energy is checked."""

    @staticmethod
    def energy(state: BandState) -> tuple[float, float]:
        """(total energy now, at t0): band plus the out-band's phase-averaged energy."""
        return total_energy(state), state.energy_total0

    @staticmethod
    def kstar(state: BandState) -> float:
        """k* on the band's non-uniform nodes (spline-refined). Once the run has left its start
        (a flat start may have its maximum anywhere), a maximum within
        ``diagnostics.EDGE_NODES`` of either end of the band is a numerical failure
        (``diagnostics.peak_inside``): a fixed bottom reached by k*, or a top too low."""
        if state.n_remesh >= 1 or state.step > 0:
            diagnostics.peak_inside(state.grid.k, state.a, state.t, "band")
        return kstar_refined(state.grid.k, state.a)

    # the rule ------------------------------------------------------------------------------
    def due(self, state: BandState, t: float | None = None) -> bool:
        """Whether a remesh is due at time t (default: now): t has grown by ``growth`` since the
        last remesh (and is past ``t_first``)."""
        p = self.params
        t = state.t if t is None else t
        # one step of slack: a time rounded to the step grid may land just short of the mark
        return t >= p.t_first and t >= p.growth * state.t_last - state.h

    def next_remesh(self, state: BandState) -> float:
        """The next remesh: the first time of the remesh clock (``remesh_clock``) after the
        current step that is ``due`` once rounded to the step grid. It depends on the state
        alone, so outputs never move a remesh, and a resumed run remeshes where the
        uninterrupted one did."""
        p = self.params
        h, t0, step = state.h, state.t_start, state.step
        floor = self._earliest(state)
        j = math.floor(p.ticks_per_decade * math.log10(max(state.t, floor, 1e-300))) - 1
        for _ in range(100 * p.ticks_per_decade):
            tick = remesh_clock(j, p.ticks_per_decade)
            j += 1
            n = round((tick - t0) / h)
            if n <= step:
                continue
            if self.due(state, t0 + n * h):
                return tick
        raise NumericalFailure(f"no remesh due within 100 decades of t = {state.t:.6g} "
                               f"(remesh.growth = {p.growth:g})")

    def _earliest(self, state: BandState) -> float:
        """No remesh is due before this time (the search of ``next_remesh`` starts there)."""
        p = self.params
        return max(p.t_first, p.growth * state.t_last - state.h)

    # the move ------------------------------------------------------------------------------
    def remesh(self, state: BandState, constraint) -> tuple[BandState, dict]:
        """The state on a new band at the same t (t_start = t, step = 0, its own h) and the
        info of the move; the band's target (``self.constraint``) is rebound to it."""
        wall = time.perf_counter()
        base = base_constraint(constraint)
        t = state.t
        g_old = state.grid
        E_before = total_energy(state)
        kstar = diagnostics.dominant_wavenumber(g_old.k, state.a)
        new, transfer_info = self._move(state, base, t, kstar)
        new.t_last = t
        new.n_remesh = state.n_remesh + 1
        new.t_design = self._design_time(t)
        E_after = total_energy(new)
        Cb = band_target(new, base, t)
        if not Cb > 0:
            raise NumericalFailure(f"remesh at t = {t:.6g}: the band's share of (A2) is {Cb:.3e} "
                                   "(the out-band holds all of it)")
        new.mode_steps = state.mode_steps
        info = dict(
            t=t, kstar=kstar, K=new.K, k_bottom=float(new.grid.k[0]), n_modes=new.grid.size,
            h=new.h, share_out=1.0 - Cb / base.value(t), band_share=Cb / base.value(t),
            mode_steps=state.mode_steps,
            energy_before=E_before, energy_after=E_after,
            energy_change=(E_after - E_before) / abs(state.energy_total0),
            constraint_residual=abs(diagnostics.constraint_value(new.grid, new.a) - Cb) / Cb,
            rate_residual=diagnostics.constraint_rate_residual(
                new.grid, new.a, new.v, EffectiveConstraint(base).bind(new).rate(t)),
            wall=time.perf_counter() - wall,
        )
        info.update(transfer_info)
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


    def _move(self, state: BandState, base: Constraint, t: float,
              kstar: float) -> tuple[BandState, dict]:
        """The new band state and the treatment's part of the info."""
        p = self.params
        if p.treatment == "plain":
            return _plain(p, state, base, t, kstar, self.start_function())
        return _tapered(p, state, base, t, kstar, self.start_function())

    def _design_time(self, t: float) -> float:
        """The time the new band is laid out for (its phase resolution holds to there)."""
        return self.params.growth * t


# ------------------------------------------------------------------------------------------
# the treatments: each gives the new state and its part of the info

def _new_nodes(p: RemeshParams, state: BandState, t: float, K: float, start=None):
    """The new band's nodes, bottom (``band.band_bottom``) to K, (a, a') on them, and the
    frozen-mode model for below it: the demodulated transfer where the old band was, the model
    (``coarsen.remesh.reservoir``, fitted on the old band's low nodes the first time) below."""
    g_old = state.grid
    k_old = g_old.k
    k_bot = band_bottom(p, state, t)
    nodes = band_nodes(k_bot, K, p.growth * t, p.phase, p.ppd, p.dk_max)
    a_n, v_n = demod_interp(k_old, state.a, state.v, t, nodes)
    if p.bottom == "frozen" and not reservoir.has_model(state):
        _set_model(state, _migrated_model(state, t))
    res = reservoir.model_of(state)
    below = nodes < k_old[0] * (1 - 1e-12)
    if np.any(below):
        if p.bottom != "frozen":
            raise NumericalFailure(f"remesh at t = {t:.6g}: band bottom {k_bot:.4g} below the old "
                                   f"one {k_old[0]:.4g} with remesh.bottom = {p.bottom!r}")
        a_n[below], v_n[below] = reservoir.evaluate(res, nodes[below], t, start, p.k_cut)
    return nodes, a_n, v_n, res


def _set_model(state, model: dict) -> None:
    for name, val in model.items():
        setattr(state, name, val)


def _migrated_model(state, t):
    """A frozen-mode model for a state that has none (a run file from before the moving
    bottom): ``reservoir.flat`` from the band's lowest nodes now (their k -> 0 limits), at rest
    if the fitted k -> 0 velocity would move them by less than 1e-6 of their amplitude in the
    time elapsed (a start at rest; the lowest nodes then hold only the frozen correction)."""
    model = reservoir.flat(state, t)
    if abs(model["res_v0"]) * max(t, 1.0) <= 1e-6 * abs(model["res_a0"]):
        model = reservoir.flat(state, t, at_rest=True)
    return model


def _deficit_now(state: BandState, base: Constraint, t: float) -> float:
    """D carried to time t: D + C(t) - C(t_ref) (exact for n = 0: D itself)."""
    if base.n == 0.0:
        return state.deficit
    return state.deficit + base.value(t) - base.value(state.t_ref)


def _plain(p: RemeshParams, state: BandState, base: Constraint, t: float,
           kstar: float, start=None) -> tuple[BandState, dict]:
    """Sharp cut at K: the new band from interpolation below K, everything above dropped with
    its instantaneous share of (A2) frozen; no rescale of the velocities, no projection (the
    kernel's first step absorbs it)."""
    g_old = state.grid
    k_old, a_old, v_old = g_old.k, state.a, state.v
    K_old = state.K
    K, kappa_top = band_top(p, state, kstar, t)
    nodes, a_n, v_n, res = _new_nodes(p, state, t, K, start)
    inside = k_old <= K
    f_old = np.where(inside, 0.0, 1.0)  # fraction moved out, per old node
    removed = float(np.sum(g_old.w * k_old ** 2 * a_old ** 2 * f_old))
    S_new = state.S_frozen + removed
    grid = ModeGrid.from_nodes(nodes)
    out_k, out_wJ = state.out_k, state.out_wJ
    scale = K * K
    emom = rescaled_moments(state.emom, state.mom_scale, scale, p.n_moments)
    if K < K_old:
        sel = ~inside
        J = actions(k_old[sel], a_old[sel], v_old[sel], max(state.Pbar, -0.25 * K * K))
        out_k, out_wJ = k_old[sel], g_old.w[sel] * J
        emom += energy_moments(k_old[sel], g_old.w[sel] * J, p.n_moments, scale)
    deficit = _deficit_now(state, base, t) - removed
    sc = math.sqrt(deficit / diagnostics.constraint_value(grid, a_n))
    a_n = a_n * sc
    res = reservoir.scaled(res, sc, 0.0)
    new = BandState(grid, a_n, v_n, t_start=t, h=p.band_h_omega(t) / K ** 2.5, step=0, P=state.P,
                    work=state.work, energy0=state.energy0, smom=np.zeros(1), Pbar=state.Pbar,
                    tau=0.0, K=K, t_last=t, out_k=out_k, out_wJ=out_wJ, S_frozen=S_new,
                    emom=emom, kappa_top=kappa_top, deficit=deficit,
                    share0=state.share0 + removed, t_ref=t, mom_scale=scale, **res)
    return new, dict(scale_minus_1=sc - 1.0, projection=0.0, moved=removed / base.value(t),
                     K_kappa=kappa_top * t ** -0.4)


def _tapered(p: RemeshParams, state: BandState, base: Constraint, t: float,
             kstar: float, start=None) -> tuple[BandState, dict]:
    """"adiabatic" and "frozen": the band keeps f (a, a') on the new nodes, (1 - f^2) of every
    old mode's action leaves on the old grid, as moments of S(P) ("adiabatic") or as the share
    at removal ("frozen"); the P^0 part of what leaves comes off the band's deficit D. Then
    (a, a') are scaled onto the band's target and projected onto its rate."""
    g_old = state.grid
    k_old, a_old, v_old = g_old.k, state.a, state.v
    K, kappa_top = band_top(p, state, kstar, t)
    nodes, a_n, v_n, res = _new_nodes(p, state, t, K, start)
    # a top that has not moved (capped by the band's previous top: a spectrum whose own top is
    # within beta k*) hands nothing out: the band already carries whatever taper a remesh at this
    # K applied, and tapering again would move (1 - f^2) of the same window out at every remesh
    held = K >= state.K * (1 - 1e-12)
    f_n = np.ones_like(nodes) if held else taper(nodes, K, p.taper)
    a_n *= f_n
    v_n *= f_n
    # what leaves: (1 - f^2) of every old mode's action, on the old grid
    f_o = np.ones_like(k_old) if held else taper(k_old, K, p.taper)
    frac = 1.0 - f_o ** 2
    sel = frac > 0
    Pref = state.Pbar
    J = actions(k_old[sel], a_old[sel], v_old[sel], Pref)
    wJ = frac[sel] * g_old.w[sel] * J
    out_k, out_wJ = k_old[sel], wJ  # the slab moved now (diagnostics; the series carry the physics)
    moved_inst = float(np.sum(frac * g_old.w * k_old ** 2 * a_old ** 2))
    scale = K * K
    S_mean_moved = share_exact(k_old[sel], wJ, Pref)
    if p.treatment == "adiabatic":
        dmom = moments(k_old[sel], wJ, p.n_moments, scale)
        # series check against the direct sum (for the slab moved now), relative to the band's
        # share, which is what the series' error enters
        s_series = float(ob.share(dmom, Pref / scale)[0])
        if abs(s_series - S_mean_moved) > 1e-10 * max(S_mean_moved, 1e-300):
            raise NumericalFailure(f"out-band P-series not converged at t = {t:.6g}: "
                                   f"{s_series:.16g} vs {S_mean_moved:.16g} (the modes leaving "
                                   f"the band reach k^2 = {float(np.min(k_old[sel])) ** 2:.3g} "
                                   f"against P = {Pref:.3g}; raise remesh.n_moments, now "
                                   f"{p.n_moments}, or the band top K = {K:.3g}"
                                   + (", held at the first band's top (grid.k_max)" if K >= p.top * (1 - 1e-9) else "")
                                   + f"; k* = {kstar:.3g})")
        moved0 = float(dmom[0])
        dmom[0] = 0.0
        smom = rescaled_moments(state.smom, state.mom_scale, scale, p.n_moments) + dmom
        S_frozen = 0.0
    else:  # frozen: the phase-averaged share at removal, fixed
        moved0 = S_mean_moved
        S_frozen = state.S_frozen + S_mean_moved
        smom = np.zeros(1)
    emom = (rescaled_moments(state.emom, state.mom_scale, scale, p.n_moments)
            + energy_moments(k_old[sel], wJ, p.n_moments, scale))
    grid = ModeGrid.from_nodes(nodes)
    tau = p.tau_omega / K ** 2.5 if p.treatment == "adiabatic" else 0.0
    new = BandState(grid, a_n, v_n, t_start=t, h=p.band_h_omega(t) / K ** 2.5, step=0, P=state.P,
                    work=state.work, energy0=state.energy0, smom=smom, Pbar=state.Pbar,
                    tau=tau, K=K, t_last=t, out_k=out_k, out_wJ=out_wJ, S_frozen=S_frozen,
                    emom=emom, kappa_top=kappa_top, deficit=_deficit_now(state, base, t) - moved0,
                    share0=state.share0 + moved0, t_ref=t, mom_scale=scale, **res)
    # exact (A2) and its derivative
    target = EffectiveConstraint(base).bind(new)
    Cb = target.value(t)
    if not Cb > 0:
        raise NumericalFailure(f"remesh at t = {t:.6g}: nothing of (A2) is left for the band "
                               f"(target {Cb:.3e}); the out-band took it all")
    sc = math.sqrt(Cb / diagnostics.constraint_value(grid, new.a))
    new.a *= sc
    new.v *= sc
    beta = onto_rate(grid, new.a, new.v, target.rate(t))
    # the frozen modes below follow the band's corrections (a uniform scale, a' -= beta k^3 a),
    # so the spectrum stays continuous across the bottom
    _set_model(new, reservoir.scaled(reservoir.model_of(new), sc, beta))
    q2, k3a = grid.w * grid.k ** 2, grid.k ** 3 * new.a
    info = dict(scale_minus_1=sc - 1.0, K_kappa=kappa_top * t ** -0.4,
                projection=beta * math.sqrt(float(np.dot(q2, k3a * k3a))
                                            / max(float(np.dot(q2, new.v * new.v)), 1e-300)),
                moved=moved_inst / base.value(t),
                moved_mean_minus_inst=(S_mean_moved - moved_inst) / base.value(t))
    return new, info
