"""Remeshing: the transfer keeps (A2) and its rate, a smooth spectrum survives a round
trip, the out-band share series is right, and a remeshed run matches brute force."""

import dataclasses
import math

import numpy as np
import pytest

from coarsen.engine import diagnostics
from coarsen import remesh as R
from coarsen.engine.kernels import coupled as ob
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.fixed import RattleStepper, step_size
from coarsen.engine.state import initial_state
from conftest import band_run
LEGACY_BAND = dict(kernel="rattle", kappa_top=0.0, beta_min=4.0, taper=2.0)
"""The band these tests were written for (the defaults before the late study's band)."""


def _small_params(**kw):
    base = dict(k_cut=6.0, t_first=1.0, beta=10.0, ppd=60.0, phase=0.5, dk_max=1 / 200, h_omega=0.1,
                **LEGACY_BAND)
    base.update(kw)
    return R.RemeshParams(**base)


class Rows(list):
    """A runner handler that keeps the output rows and fails the test on a numerical failure."""

    def on_output(self, s, row, sp):
        self.append(row)

    def after_output(self, *a):
        pass

    def on_remesh(self, *a):
        pass

    def on_failure(self, s, m):
        raise AssertionError(m)

    def on_finish(self, s):
        pass


def _state_at(params, t):
    c = Constraint()
    st = R.initial_band_state(params, c)
    stp = R.BandStepper(st.grid, c)
    stp.advance(st, int(round(t / st.h)))
    return st, c


@pytest.mark.parametrize("treatment", ["adiabatic", "frozen", "plain"])
def test_transfer_keeps_constraint_and_rate(treatment):
    p = _small_params(treatment=treatment)
    st, c = _state_at(p, 1.5)
    # force a real removal: pretend the band must shrink to 4 k*
    p2 = R.RemeshParams(**{**p.__dict__, "beta": 4.0})
    new, info = R.Remesher(p2).remesh(st, c)
    eff = R.EffectiveConstraint(c).bind(new)
    assert info["share_out"] > 0.05
    total = (diagnostics.constraint_value(new.grid, new.a) + new.share0
             + ob.share(new.smom, new.Pbar / new.mom_scale)[0])
    assert abs(total - c.value(new.t)) <= 1e-12 * c.value(new.t)
    assert info["constraint_residual"] <= 1e-12
    if treatment != "plain":  # plain removal deliberately leaves the rate to the first step
        assert abs(float(np.dot(new.grid.w * new.grid.k ** 2, new.a * new.v)) - 0.5 * eff.rate(new.t)) \
            <= 1e-12 * float(np.sum(np.abs(new.grid.w * new.grid.k ** 2 * new.a * new.v)))
    assert new.t == st.t and new.step == 0 and new.t_start == st.t
    assert abs(info["energy_change"]) < 1e-3


def test_smooth_spectrum_round_trip():
    """Phase-scrambled oscillators (phase step ~0.5 rad between neighbours) with a smooth envelope:
    demodulated interpolation to a finer grid and back is at interpolation accuracy."""
    t = 40.0
    k1 = R.band_nodes(1e-4, 4.0, t, 0.5, 80.0, 1 / 200)
    k2 = R.band_nodes(1e-4, 4.0, 1.7 * t, 0.5, 97.0, 1 / 200)
    env = np.exp(-((np.log(k1) - np.log(0.7)) ** 2))
    phi = 0.3 + 0.1 * k1
    w = k1 ** 2.5
    a1 = env * np.cos(w * t + phi)
    v1 = -w * env * np.sin(w * t + phi)
    a2, v2 = R.demod_interp(k1, a1, v1, t, k2)
    a3, v3 = R.demod_interp(k2, a2, v2, t, k1)
    assert np.max(np.abs(a3 - a1)) < 1e-5 * np.max(np.abs(a1))
    assert np.max(np.abs(v3 - v1) / w) < 1e-5 * np.max(np.abs(a1))
    # plain (non-demodulated) linear interpolation fails on the same data
    a_lin = np.interp(k1, k2, np.interp(k2, k1, a1))
    assert np.max(np.abs(a_lin - a1)) > 1e-2 * np.max(np.abs(a1))


def test_outband_series_matches_direct_sum():
    k = np.linspace(2.0, 5.0, 300)
    wJ = np.full(k.size, 0.01)
    s = R.moments(k, wJ, 24)
    for P in (-1.0, -0.1, 0.0, 0.5):
        S, dS = ob.share(s, P)
        assert S == pytest.approx(R.share_exact(k, wJ, P), rel=1e-12)
        eps = 1e-6
        num = (R.share_exact(k, wJ, P + eps) - R.share_exact(k, wJ, P - eps)) / (2 * eps)
        assert dS == pytest.approx(num, rel=1e-6)


def test_band_kernel_without_outband_is_rattle():
    """With no out-band the band kernel takes the engine's RATTLE steps (same P, same a)."""
    g = ModeGrid.uniform(1 / 100, 5.0)
    c = Constraint()
    a = initial.uniform(g, 5.0)
    a, v = initial.project(g, a, np.zeros_like(a), c, 0.0)
    h = step_size(g, 0.35)
    s1 = initial_state(g, a, v, c, 0.0, h)
    s2 = R.BandState(g, a.copy(), v.copy(), 0.0, h, 0, s1.P, 0.0, s1.energy0, Pbar=s1.P)
    RattleStepper(g, c).advance(s1, 500)
    R.BandStepper(g, c).advance(s2, 500)
    assert np.allclose(s1.a, s2.a, rtol=0, atol=1e-12)
    assert s2.P == pytest.approx(s1.P, rel=1e-10)


def test_trig_band_kernel_without_outband_is_trig():
    """kernel = "trig" with no out-band takes the fixed-grid trigonometric steps (trig.advance's
    own loop, multipliers and coefficients, not the band's; the per-mode pass is the same,
    ``trig._step_sums``, which the next test checks against the compositions' two-set pass)."""
    from coarsen.engine.kernels import trig
    g = ModeGrid.uniform(1 / 100, 5.0)
    c = Constraint(n=1.5)
    a = initial.uniform(g, 5.0)
    a, v = initial.project(g, a, a * c.rate(0.1) / (2 * c.value(0.1)), c, 0.1)
    h = step_size(g, 0.7)
    s1 = initial_state(g, a, v, c, 0.1, h)
    s2 = R.BandState(g, a.copy(), v.copy(), 0.1, h, 0, s1.P, 0.0, s1.energy0, Pbar=s1.P)
    RattleStepper(g, c, kernel=trig.advance).advance(s1, 500)
    R.BandStepper(g, c, "trig").advance(s2, 500)
    assert np.allclose(s1.a, s2.a, rtol=0, atol=1e-13 * np.abs(s1.a).max())
    assert np.allclose(s1.v, s2.v, rtol=0, atol=1e-12 * np.abs(s1.v).max())


def test_trig_band_one_set_pass_is_the_two_set_pass():
    """The band's single-stage step (kernel "trig": trig's one-set pass) against the general
    pass of the compositions (``trig._pass2``, the pending and the next coefficient sets apart),
    with an out-band: 2n steps of h/2, and n steps of h composed of two equal stages (gam =
    [1/2, 1/2]: one coefficient set, through the two-set pass) are the same arithmetic, the
    same filter and the same targets; equal to the rounding of the sums."""
    st, c = _band_with_outband("trig")
    half = dataclasses.replace(st, a=st.a.copy(), v=st.v.copy(), h=st.h / 2)
    R.BandStepper(half.grid, c, "trig").advance(half, 600)
    two = R.BandStepper(st.grid, c, "trig")
    two.stages = np.array([0.5, 0.5])
    two.advance(st, 300)
    assert st.t == pytest.approx(half.t, rel=1e-15)
    assert np.allclose(st.a, half.a, rtol=0, atol=1e-13 * np.abs(st.a).max())
    assert np.allclose(st.v, half.v, rtol=0, atol=1e-12 * np.abs(st.v).max())
    assert st.Pbar == pytest.approx(half.Pbar, rel=1e-12)
    assert st.P_integral == pytest.approx(half.P_integral, rel=1e-13)


def _band_with_outband(kernel):
    """A band state after a remesh that moved ~half of (A2) out (t = 1.5, band top 4 k*)."""
    p = _small_params()
    st, c = _state_at(p, 1.5)
    new, info = R.Remesher(R.RemeshParams(**{**p.__dict__, "beta": 4.0, "kernel": kernel})).remesh(st, c)
    assert info["share_out"] > 0.3
    return new, c


@pytest.mark.parametrize("kernel", ["rattle", "trig"])
def test_band_kernels_keep_band_target_and_resume_exactly(kernel):
    """Both band kernels keep (A2) of the band, C - S(Pbar), to rounding with an out-band. Two
    calls give the uninterrupted run: to rounding for "trig" (its P at a call's end is the M
    that drives the next step; the first pass of a call runs the loop without a pending update,
    which the compiler vectorises apart from the loop with one, so its sums may round
    differently: 4e-15 in a, 5e-12 in P measured on the cached kernels), to 1e-7 for "rattle"
    (its reported P, (M + L) / 2, an O(h^2) estimate, seeds the next call's look-ahead and
    filter; measured 3e-8). A resumed run is still bit-identical: the runner cuts it into the
    same calls and every process runs the same code (tests/test_checkpoint.py)."""
    st, c = _band_with_outband(kernel)
    st2 = dataclasses.replace(st, a=st.a.copy(), v=st.v.copy())
    R.BandStepper(st.grid, c, kernel).advance(st, 700)
    stp = R.BandStepper(st2.grid, c, kernel)
    stp.advance(st2, 300)
    stp.advance(st2, 400)
    if kernel == "trig":
        assert np.allclose(st.a, st2.a, rtol=0, atol=1e-13 * np.abs(st.a).max())
        assert np.allclose(st.v, st2.v, rtol=0, atol=1e-12 * np.abs(st.v).max())
        assert st2.P == pytest.approx(st.P, rel=1e-10)
        assert st2.Pbar == pytest.approx(st.Pbar, rel=1e-13)
        assert st2.P_integral == pytest.approx(st.P_integral, rel=1e-14)  # a sum cut in two
    else:
        assert np.allclose(st.a, st2.a, rtol=0, atol=1e-7 * np.abs(st.a).max())
        assert st2.Pbar == pytest.approx(st.Pbar, rel=1e-5)
    eff = R.EffectiveConstraint(c).bind(st)
    assert abs(diagnostics.constraint_value(st.grid, st.a) - eff.value(st.t)) <= 1e-13 * c.value(st.t)


def test_trig_band_is_second_order_with_outband():
    """Refinement study of the trigonometric band step with an out-band (target C - S(Pbar)):
    with the P-filter frozen (tau -> inf) halving h divides the error in a at a fixed time by 4;
    the filter's own update (exponential Euler, driven by the last step's M) adds a first-order
    term, measured below the second-order one down to h_omega = 0.05 (errors within 2.5x of the
    frozen-filter ones, observed order still > 1.5)."""
    st0, c = _band_with_outband("trig")
    t_end = st0.t + 0.05

    def errors(tau):
        def final(h_omega):
            st = dataclasses.replace(st0, a=st0.a.copy(), v=st0.v.copy(), tau=tau)
            n = int(round((t_end - st.t) * st.K ** 2.5 / h_omega))
            st.h = (t_end - st.t) / n
            R.BandStepper(st.grid, c, "trig").advance(st, n)
            return st.a
        ref = final(0.00625)
        return np.array([np.linalg.norm(final(h) - ref) for h in (0.4, 0.2, 0.1, 0.05)])

    frozen, filtered = errors(1e6 * st0.tau), errors(st0.tau)
    orders = np.log2(frozen[:-1] / frozen[1:])
    assert np.all((orders > 1.75) & (orders < 2.3)), orders
    assert np.all(filtered < 2.5 * frozen) and np.all(np.log2(filtered[:-1] / filtered[1:]) > 1.5)


def test_band_kernel_is_checked():
    with pytest.raises(ValueError, match="'rk4'"):
        R.RemeshParams(kernel="rk4")
    from coarsen.config import parse_config
    with pytest.raises(ValueError, match="rk4"):
        parse_config({"grid": {"kind": "uniform", "dk": 0.01, "k_max": 6.0},
                      "time": {"t0": 0.0, "t_end": 30.0}, "remesh": {"kernel": "rk4"}})


def test_remeshed_run_matches_brute_force():
    """Uniform on k <= 6 to t = 12: remeshed (three remeshes, ~40% of (A2) out-band) vs a fixed
    fine grid: k* within 0.1%, running-mean P within 1%."""
    k_cut, t_end = 6.0, 12.0
    p = _small_params(k_cut=k_cut, t_first=1.5, beta=8.0)
    out = band_run(p, t_end, per_decade=400, extra_times=(t_end,))
    assert len(out["remesh"]) >= 2
    assert out["remesh"][-1]["share_out"] > 0.25
    g = ModeGrid.uniform(1 / 2000, k_cut)
    c = Constraint()
    a = initial.uniform(g, k_cut)
    a, v = initial.project(g, a, np.zeros_like(a), c, 0.0)
    st = initial_state(g, a, v, c, 0.0, step_size(g, 0.35))
    stp = RattleStepper(g, c)
    ts, Ps = [], []
    for tt in out["t"]:
        stp.advance(st, max(0, int(round(tt / st.h)) - st.step))
        ts.append(st.t)
        Ps.append(st.P)
    ks_bf = diagnostics.dominant_wavenumber(g.k, st.a)
    ks_rm = out["kstar"][-1]
    assert abs(ks_rm / ks_bf - 1) < 1e-3
    sel = np.abs(np.log10(out["t"]) - math.log10(10.0)) < 0.05
    P_rm = np.mean(out["P"][sel])
    P_bf = np.mean(np.array(Ps)[sel])
    assert abs(P_rm / P_bf - 1) < 1e-2


@pytest.mark.parametrize("kernel", ["rattle", "trig"])
def test_runner_integration_from_config(kernel):
    """build_remesher + the run loop: the loop's residual checks pass across remeshes."""
    from coarsen.engine import loop
    from coarsen.workflow.problem import build_remesher
    from coarsen.config import parse_config
    from coarsen.engine.outputs import output_times
    cfg = parse_config({"grid": {"kind": "uniform", "dk": 0.005, "k_max": 6.0},
                        "initial": {"kind": "uniform", "k_cut": 6.0},
                        "time": {"t0": 0.0, "t_end": 30.0}})
    rem = build_remesher(cfg, {"t_first": 1.0, "ppd": 60.0, "dk_max": 1 / 200, "h_omega": 0.1,
                              **LEGACY_BAND, "kernel": kernel})
    st = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
    times, spectra = output_times(0.0, 30.0, 0.01, 10, 1)
    rows = Rows()
    st = loop.integrate(st, rem.constraint, times, spectra, handlers=[rows], remesher=rem,
                    stepper_factory=rem.stepper_factory)
    assert len(rem.log) >= 3 and st.t == pytest.approx(30.0, rel=1e-3)
    assert max(r["constraint_residual"] for r in rows) < 1e-12
    assert abs(R.total_energy(st) / st.energy_total0 - 1) < 5e-3  # coarse test grid


def test_outband_energy_series():
    k = np.linspace(2.0, 5.0, 300)
    wJ = np.full(k.size, 0.01)
    e = R.energy_moments(k, wJ, 24)
    for P in (-1.0, -0.1, 0.0, 0.5):
        assert ob.share(e, P)[0] == pytest.approx(R.out_energy(k, wJ, P), rel=1e-12)


def test_similarity_band_has_constant_cost_per_remesh():
    """follow = "similarity": the band top falls exactly like t^(-2/5) and each band has the same
    number of modes (to the geometric tail's slow change) and the same step times t; follow =
    "kstar" keeps K = beta k* instead, whose cost grows with kappa* = k* t^(2/5)."""
    p = _small_params(t_first=1.5, beta=8.0)
    out = band_run(p, 200.0, per_decade=20)
    later = [i for i in out["remesh"] if i["K"] < p.k_cut]  # the top has left the initial k_cut
    assert len(later) >= 4
    kappa_top = np.array([i["K"] * i["t"] ** 0.4 for i in later])
    assert np.allclose(kappa_top, kappa_top[0], rtol=1e-12)
    assert kappa_top[0] < 8.0 * later[0]["kstar"] * later[0]["t"] ** 0.4
    n = np.array([i["n_modes"] for i in later], float)
    assert np.all(np.diff(n) <= 0) and n.max() / n.min() < 1.1  # only the fixed-dk part shrinks
    steps_per_t = np.array([i["t"] / i["h"] for i in later])
    assert np.allclose(steps_per_t, steps_per_t[0], rtol=1e-9)
    ks = band_run(R.RemeshParams(**{**p.__dict__, "follow": "kstar"}), 200.0, per_decade=20)["remesh"]
    ks = [i for i in ks if i["K"] < p.k_cut]
    assert all(abs(i["K"] / i["kstar"] - 8.0) < 1e-9 for i in ks)
    assert np.all(np.diff([i["n_modes"] for i in ks]) > 0)
    assert np.all(np.diff([i["t"] / i["h"] for i in ks]) > 0)


def test_correlated_random_phases_are_a_function_of_k():
    """initial.random_phase with a correlation length samples one phase field phi(k): two grids
    agree where their nodes coincide, so the start has a continuum limit and can be remeshed."""
    g1, g2 = ModeGrid.uniform(1 / 100, 6.0), ModeGrid.uniform(1 / 300, 6.0)
    a1, p1 = initial.random_phase(g1, 6.0, seed=5, correlation=0.5)
    a2, p2 = initial.random_phase(g2, 6.0, seed=5, correlation=0.5)
    assert np.allclose(a2[2::3], a1, atol=1e-12) and np.allclose(p2[2::3], p1, atol=1e-12)
    # and not white noise: neighbouring phases differ by ~ dk / l, not by O(1)
    assert np.max(np.abs(np.diff(p2))) < 0.2
    b1, _ = initial.random_phase(g1, 6.0, seed=5)
    b2, _ = initial.random_phase(g2, 6.0, seed=5)
    assert np.max(np.abs(b2[2::3] - b1)) > 0.5  # node-by-node phases depend on the grid


def _cfg(**over):
    from coarsen.config import parse_config
    data = {"grid": {"kind": "uniform", "dk": 0.005, "k_max": 6.0},
            "initial": {"kind": "uniform", "k_cut": 6.0},
            "time": {"t0": 0.0, "t_end": 12.0, "h_omega": 0.1},
            "output": {"first": 0.01, "per_decade": 40, "spectra_per_decade": 1},
            "remesh": {"t_first": 1.0, "ppd": 60.0, "beta": 8.0, **LEGACY_BAND}}
    for key, val in over.items():
        table, name = key.split(".")
        data.setdefault(table, {})[name] = val
    return parse_config(data)


def test_remeshed_random_phase_run_matches_brute_force():
    """Correlated random phases (l = 1) on k <= 6 to t = 12: the remeshed run against a fixed
    fine grid: k* within 1e-3 and the exact time average of P over the last output within 1e-2."""
    from coarsen.workflow.job import Engine
    from coarsen.engine import loop
    from coarsen.engine.outputs import output_times
    rp = {"initial.kind": "random_phase", "initial.seed": 3, "initial.correlation": 1.0}
    res = {}
    for name, cfg in (("remesh", _cfg(**rp)), ("brute", _cfg(**rp, **{"grid.dk": 1 / 2000}).without_remesh())):
        eng = Engine(cfg)
        st = eng.initial_state()
        times, spectra = output_times(0.0, 12.0, 0.01, 40, 0)
        rows = Rows()
        loop.integrate(st, eng.constraint, times, spectra, handlers=[rows], remesher=eng.remesher,
                   stepper_factory=eng.stepper_factory)
        res[name] = rows[-1]
    assert abs(res["remesh"]["kstar"] / res["brute"]["kstar"] - 1) < 1e-3
    assert abs(res["remesh"]["P_mean"] / res["brute"]["P_mean"] - 1) < 1e-2


def test_continued_run_equals_uninterrupted_and_rescales(tmp_path):
    """initial.kind = "continue": continuing a remeshed run from its final state under the same
    law follows the uninterrupted run (to the remeshing's own sensitivity: the continued run
    starts a band of its own at t0, so its remeshes differ), and under c0 = 4 (C four times larger) gives the same k* and
    P to rounding, with amplitudes doubled (the mode equations are linear)."""
    from coarsen.io.runfile import read_series, read_spectra
    from coarsen.workflow.job import run_to_file
    whole, first = tmp_path / "whole.h5", tmp_path / "first.h5"
    run_to_file(_cfg(**{"time.t_end": 16.0}), whole, progress=False)
    run_to_file(_cfg(**{"time.t_end": 8.0}), first, progress=False)
    t_stop = float(read_series(first)["t"][-1])
    ref = read_series(whole)
    runs = {}
    for c0 in (1.0, 4.0):
        out = tmp_path / f"cont{c0:g}.h5"
        cfg = _cfg(**{"initial.kind": "continue", "initial.file": str(first), "initial.velocity": "keep",
                      "initial.k_cut": 15.0,  # the default: a continued start has no cut-off to set
                      "time.t0": t_stop, "time.t_end": 16.0, "output.first": 8.5,
                      "constraint.c0": c0})
        run_to_file(cfg, out, progress=False)
        runs[c0] = (read_series(out), read_spectra(out)[-1])
        assert runs[c0][0]["constraint_residual"].max() < 1e-12
    s1, s4 = runs[1.0][0], runs[4.0][0]
    i = int(np.argmin(np.abs(ref["t"] - s1["t"][-1])))
    assert abs(s1["t"][-1] - ref["t"][i]) < 1e-2
    assert abs(s1["kstar"][-1] / ref["kstar"][i] - 1) < 1e-3
    assert np.allclose(s4["kstar"], s1["kstar"], rtol=1e-9)
    assert np.allclose(s4["P"], s1["P"], rtol=1e-7, atol=1e-9)
    a1, a4 = runs[1.0][1]["a"], runs[4.0][1]["a"]
    assert np.allclose(a4, 2.0 * a1, rtol=1e-8, atol=1e-12 * np.abs(a1).max())


def test_remesh_is_due_within_one_step_of_the_mark():
    """A time that the step grid puts just short of growth * t_last still remeshes (else the
    band would be asked past the time its spacing was designed for)."""
    p = _small_params()
    st, _ = _state_at(p, 1.5)
    rem = R.Remesher(p)
    st.t_last = st.t / p.growth + 0.4 * st.h / p.growth  # the mark is 0.4 steps after now
    assert rem.due(st)
    st.t_last = st.t / p.growth + 1.5 * st.h / p.growth  # 1.5 steps after now: not yet
    assert not rem.due(st)


def test_next_remesh_is_the_first_due_time_of_the_remesh_clock():
    """The band names its own remesh times: the first tick 10^(j / ticks_per_decade) after now
    that is due (t >= growth * t_last, t >= t_first), whatever the outputs; the default clock
    (20 ticks) puts growth 2 at every 7th tick, 10^(0.35), a coarser one further; a clock too
    coarse for the band's design time (a remesh up to 10^(1/ticks) after it, at most 1.6) or
    not an integer is refused, naming the key."""
    st, _ = _state_at(_small_params(), 1.5)
    for ticks, t_last, want in ((20, 1.0, 10 ** (7 / 20)), (20, 1.2, 10 ** (8 / 20)),
                                (5, 1.0, 10 ** (2 / 5)), (20, 0.0, 10 ** (4 / 20))):
        rem = R.Remesher(_small_params(ticks_per_decade=ticks, t_first=1.5))
        st.t_last = t_last
        got = rem.next_remesh(st)
        assert got == pytest.approx(want, rel=1e-14), (ticks, t_last)
        n = round((got - st.t_start) / st.h)
        assert n > st.step and rem.due(st, st.t_start + n * st.h)
    for bad in (0, 4, 2.5, True, 1001):
        with pytest.raises(ValueError, match="ticks_per_decade"):
            _small_params(ticks_per_decade=bad)


def test_energy_balance_is_relative_to_the_energies_it_balances(tmp_path):
    """n = 3/2 (the experiment set-up, runs/experiment_remeshed.toml) taken to t = 1e4: E grows
    ~1000x with C; the energy balance relative to max(E0, E), which the run loop bounds, stays
    at the method's accuracy to the end (2e-3 at the first outputs, the step's O((h omega)^2),
    below 1e-3 after t = 10), while the stored residual, relative to E0, passes the stopping
    tolerance 0.1 (bounding that one stopped this run at t = 3548, with 1.9e-4 of E)."""
    from pathlib import Path

    import coarsen
    from coarsen.engine import loop

    cfg = Path(__file__).resolve().parents[1] / "runs" / "experiment_remeshed.toml"
    run = coarsen.run(cfg, t_end=1e4, progress=False)
    s = run.series
    t, E, res = (np.asarray(s[key]) for key in ("t", "energy", "energy_balance_residual"))
    assert run.status == "finished" and t[-1] == pytest.approx(1e4, rel=1e-3)
    assert E[-1] / E[0] > 500
    balance = res * abs(E[0]) / np.maximum(np.abs(E), abs(E[0]))
    assert np.max(np.abs(balance)) < 3e-3 and np.max(np.abs(balance[t > 10])) < 1e-3
    assert np.max(np.abs(res)) > loop.ENERGY_TOLERANCE
