"""The RATTLE engine: constraint, energy, order, reversibility, multipliers, closed forms."""

import numpy as np
import pytest

from coarsen.engine import diagnostics as dg
from coarsen.errors import NumericalFailure
from coarsen.engine.kernels import rattle
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.fixed import RattleStepper
from coarsen.engine.state import initial_state
from conftest import integrate, make_state


def orders(errors):
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


@pytest.mark.parametrize("n,t0,velocity", [(0.0, 0.0, "rest"), (1.5, 0.1, "consistent")])
def test_constraint_residual_at_every_output(n, t0, velocity):
    state, c = make_state(n=n, t0=t0, velocity=velocity, dk=0.02)
    stepper = RattleStepper(state.grid, c)
    worst = 0.0
    worst_rate = 0.0
    for _ in range(60):
        stepper.advance(state, 200)
        worst = max(worst, dg.constraint_residual(state.grid, state.a, c.value(state.t)))
        worst_rate = max(worst_rate, dg.constraint_rate_residual(state.grid, state.a, state.v,
                                                                 c.rate(state.t)))
    assert state.t > 0.5
    assert worst <= 1e-12
    assert worst_rate <= 1e-12


def test_energy_bounded_over_1e5_steps_and_second_order():
    """n = 0: the energy error oscillates without secular growth over 1e5 steps, and its
    time average falls like h^2 (same physical time, twice the steps at each halving).

    The 40-mode system is chaotic: runs at different h, or the same run with the last bits of
    a sum changed, decorrelate after ~1e4 steps, so the long-time mean error at one pair of
    steps is a statistic (its ratio ranges over 2.7-4.9 between such variants); the order is
    fitted over three steps, which a first-order (slope 1) or fourth-order method fails."""
    means = []
    steps = (0.4, 0.2, 0.1)
    for h_omega in steps:
        chunk = int(round(400 / h_omega))
        state, c = make_state(dk=0.1, k_max=4.0, h_omega=h_omega)
        stepper = RattleStepper(state.grid, c)
        E0 = state.energy0
        err = []
        for _ in range(100):
            stepper.advance(state, chunk)
            err.append(abs(dg.energy(state.grid, state.a, state.v) - E0) / E0)
        err = np.array(err)
        assert state.step >= 100_000
        # bounded: the mean error over the second half is no larger than over the first
        # (a secular drift would double it); fluctuations are O(1) either way
        assert err[50:].mean() < 1.5 * err[:50].mean(), err
        means.append(err.mean())
    order = np.polyfit(np.log(steps), np.log(means), 1)[0]
    assert 1.6 < order < 2.4, (order, means)


def test_second_order_global_convergence_of_spectrum():
    T = 0.5
    ref, c = make_state(h_omega=0.2 / 64)
    ref = integrate(ref, c, T)
    errs = []
    for h_omega in (0.4, 0.2, 0.1, 0.05):
        s, c = make_state(h_omega=h_omega, h=None)
        # same final time exactly: choose h = T / m
        m = int(np.ceil(T * 6.0 ** 2.5 / h_omega))
        s.h = T / m
        s = integrate(s, c, T)
        errs.append(np.linalg.norm(s.a - ref.a) / np.linalg.norm(ref.a))
    p = orders(errs)
    assert np.all((p > 1.8) & (p < 2.3)), (errs, p)


def test_time_reversible():
    state, c = make_state(dk=0.05, h_omega=0.3)
    a0, v0 = state.a.copy(), state.v.copy()
    stepper = RattleStepper(state.grid, c)
    stepper.advance(state, 2000)
    assert np.linalg.norm(state.a - a0) > 1e-2 * np.linalg.norm(a0)  # it did move
    vscale = np.max(np.abs(state.v))
    state.v *= -1
    stepper.advance(state, 2000)
    # exact symmetry of the scheme: only rounding remains (~1e-10 after 4000 stiff steps)
    assert np.max(np.abs(state.a - a0)) / np.max(np.abs(a0)) < 2e-10
    assert np.max(np.abs(-state.v - v0)) / vscale < 2e-10


def test_multiplier_agrees_with_index_reduced_formula_to_second_order():
    T = 0.3
    diffs = []
    for h_omega in (0.4, 0.2, 0.1, 0.05):
        s, c = make_state(n=1.5, t0=0.1, velocity="consistent")
        m = int(np.ceil((T - 0.1) * 6.0 ** 2.5 / h_omega))
        s.h = (T - 0.1) / m
        s = integrate(s, c, T)
        diffs.append(abs(s.P - dg.multiplier_index_reduced(s.grid, s.a, s.v, c, s.t)))
    p = orders(diffs)
    assert np.all((p > 1.7) & (p < 2.4)), (diffs, p)


@pytest.mark.parametrize("n", [0.0, 1.5])
def test_single_mode_closed_form(n):
    """One mode: (A2) fixes a(t) = sqrt(C/(w k^2)), so a'' = -(k^5 + P k^3) a gives
    P(t) = -k^2 - a''/(k^3 a) = -k^2 - (n/2)(n/2 - 1) / (k^3 t^2)."""
    k, w, t0, T = 1.7, 0.3, 1.0, 3.0
    grid = ModeGrid(np.array([k]), np.array([w]))
    c = Constraint(n=n)
    a0 = np.array([np.sqrt(c.value(t0) / (w * k * k))])
    v0 = a0 * c.rate(t0) / (2 * c.value(t0))
    errs = []
    for m in (200, 400):
        s = initial_state(grid, a0, v0, c, t0, (T - t0) / m)
        RattleStepper(grid, c).advance(s, m)
        exact_a = np.sqrt(c.value(T) / (w * k * k))
        exact_P = -k * k - (n / 2) * (n / 2 - 1) / (k ** 3 * T ** 2)
        assert abs(s.a[0] - exact_a) < 1e-13 * exact_a
        errs.append(abs(s.P - exact_P))
    if n == 0:
        assert errs[-1] < 1e-12 * k * k * m  # a fixed point: rounding only
    else:
        assert 3.5 < errs[0] / errs[1] < 4.5


def test_energy_balance_second_order_for_growing_constraint():
    T = 0.5
    res = []
    for h_omega in (0.4, 0.2, 0.1):
        s, c = make_state(n=1.5, t0=0.1, velocity="consistent", h_omega=h_omega)
        m = int(np.ceil((T - 0.1) * 6.0 ** 2.5 / h_omega))
        s.h = (T - 0.1) / m
        s = integrate(s, c, T)
        E = dg.energy(s.grid, s.a, s.v)
        res.append(abs(E - s.energy0 + s.work) / s.energy0)
    p = orders(res)
    assert np.all(p > 1.7), (res, p)


def test_fused_kernel_equals_plain_kernel():
    s1, c = make_state(n=1.5, t0=0.1, velocity="consistent")
    s2, _ = make_state(n=1.5, t0=0.1, velocity="consistent")
    RattleStepper(s1.grid, c, kernel=rattle.advance).advance(s1, 3000)
    RattleStepper(s2.grid, c, kernel=rattle.advance_plain).advance(s2, 3000)
    assert np.max(np.abs(s1.a - s2.a)) < 1e-11 * np.max(np.abs(s1.a))
    assert abs(s1.P - s2.P) < 1e-9 * abs(s1.P)
    assert s1.step == s2.step == 3000


def test_no_real_root_stops_with_time_and_discriminant():
    s, c = make_state(dk=0.5, k_max=6.0, h_omega=50.0)  # far beyond the stability bound
    a_before = None
    with pytest.raises(NumericalFailure, match=r"t = .*discriminant") as info:
        stepper = RattleStepper(s.grid, c)
        for _ in range(100):
            a_before = s.a.copy()
            stepper.advance(s, 1)
    # the state is the last good one: it satisfies the constraint
    assert dg.constraint_residual(s.grid, s.a, c.value(s.t)) < 1e-12
    assert np.array_equal(s.a, a_before)
    assert "no real position multiplier" in str(info.value)


def test_nan_stops_the_run():
    s, c = make_state()
    s.a[3] = np.nan
    with pytest.raises(NumericalFailure):
        RattleStepper(s.grid, c).advance(s, 10)


def test_time_averaged_multiplier_matches_the_closed_form():
    """P_mean between outputs is int P dt / dt; for one mode with n = 3/2,
    int P dt = -k^2 dt + c (1/t2 - 1/t1) with c = (n/2)(n/2 - 1)/k^3."""
    from coarsen.engine import loop

    k, w, n, t0 = 1.3, 0.5, 1.5, 1.0
    grid = ModeGrid(np.array([k]), np.array([w]))
    c = Constraint(n=n)
    a0 = np.array([np.sqrt(c.value(t0) / (w * k * k))])
    v0 = a0 * c.rate(t0) / (2 * c.value(t0))
    rows = []

    class Keep:
        def on_output(self, s, row, spectrum):
            rows.append(row)

        def after_output(self, *args):
            pass

        on_failure = on_finish = after_output

    s = initial_state(grid, a0, v0, c, t0, 1e-3)
    loop.integrate(s, c, [1.0, 1.5, 2.5, 4.0], [False] * 4, handlers=[Keep()])
    cc = (n / 2) * (n / 2 - 1) / k ** 3
    for r0, r1 in zip(rows[:-1], rows[1:]):
        t1, t2 = r0["t"], r1["t"]
        exact = (-k * k * (t2 - t1) + cc * (1 / t2 - 1 / t1)) / (t2 - t1)
        assert r1["P_mean"] == pytest.approx(exact, rel=1e-6)


def test_runner_stops_a_run_whose_energy_balance_breaks():
    """A step far outside the stability region but with real multipliers: stopped, not kept."""
    from coarsen.engine import loop

    s, c = make_state(n=1.5, t0=0.1, velocity="consistent", dk=0.02, k_max=15.0, h_omega=1.99)
    times = np.linspace(0.1, 5.0, 60)

    class Keep:
        rows = []

        def on_output(self, st, row, spectrum):
            Keep.rows.append(row)

        def after_output(self, *a):
            pass

        on_failure = on_finish = after_output

    # (the garbage can show first as a peak at the top of the grid: diagnostics.peak_inside)
    with pytest.raises(NumericalFailure,
                       match="energy balance violated|no real position|cannot represent the spectral peak"):
        loop.integrate(s, c, times, [False] * times.size, handlers=[Keep()])
    assert all(abs(r["energy_balance_residual"]) <= loop.ENERGY_TOLERANCE for r in Keep.rows)


def test_named_result_slots_hold_what_they_name():
    """The kernels' ``out`` read by name (``coarsen.engine.kernels.slots``): on a real call of
    the fixed-grid kernel, DONE is the steps asked for, P the index-reduced multiplier of the
    final state (to the scheme's O(h^2)), WORK closes the energy balance E - E0 + WORK ~ 0,
    P_INTEGRAL / (steps h) lies between the smallest and largest P met; the band kernels'
    result array is as long as BandOut says."""
    from coarsen.engine.kernels import coupled
    from coarsen.engine.kernels.slots import BandOut, FixedOut

    assert rattle.N_OUT == FixedOut.SIZE and coupled.N_OUT == BandOut.SIZE
    s, c = make_state(n=1.5, t0=0.1, velocity="consistent")
    from coarsen.engine.modes.grid import ModeArrays
    co = ModeArrays.of(s.grid)
    out = np.zeros(FixedOut.SIZE)
    carry = np.zeros(rattle.CARRY)
    Ps = []
    a, v, t, P = s.a.copy(), s.v.copy(), s.t, s.P
    m = 50
    E0 = dg.energy(s.grid, a, v)
    for _ in range(m):  # the same steps one at a time, to see every P
        rattle.advance(a, v, co.k3, co.k5, co.q2, co.q5, s.h, t, 1, c.c0, c.n, P, out, np.zeros(rattle.CARRY))
        P, t = float(out[FixedOut.P]), t + s.h
        Ps.append(P)
    a2, v2 = s.a.copy(), s.v.copy()
    rattle.advance(a2, v2, co.k3, co.k5, co.q2, co.q5, s.h, s.t, m, c.c0, c.n, s.P, out, carry)
    assert out[FixedOut.STATUS] == rattle.OK and out[FixedOut.DONE] == m
    assert np.allclose(a2, a, rtol=1e-10, atol=0) and abs(out[FixedOut.P] - Ps[-1]) < 1e-8 * abs(Ps[-1])
    P_ir = dg.multiplier_index_reduced(s.grid, a2, v2, c, s.t + m * s.h)
    assert abs(out[FixedOut.P] - P_ir) < 1e-2 * abs(P_ir)
    E = dg.energy(s.grid, a2, v2)
    assert abs(E - E0 + out[FixedOut.WORK]) < 1e-3 * abs(E)
    mean = out[FixedOut.P_INTEGRAL] / (m * s.h)
    assert min(Ps) - 1e-12 <= mean <= max(Ps) + 1e-12
