"""The asymptotic theory of the drift (coarsen/science/theory.py, docs/drift_theory.md): its universal
functions against direct integration of the mode equation, and the exact symmetries it rests
on against the engine."""

import math

import numpy as np
import pytest

from coarsen.science import theory as th
from coarsen.engine.kernels import rattle
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.fixed import RattleStepper
from coarsen.engine.state import initial_state
from coarsen.engine import diagnostics


def test_frozen_modes_follow_the_bessel_series():
    """Far below k* a mode is its initial amplitude times 1 + (25/6) p kappa^3 (+ O(kappa^6))."""
    for p in (2.0, 8.0):
        for kap in (0.01, 0.03):
            y = math.exp(th.log_amplitude(kap, p))
            series = 1.0 + 25.0 / 6.0 * p * kap ** 3
            assert abs(y - series) < 0.5 * (25.0 / 6.0 * p * kap ** 3) ** 2 + 1e-9


def test_turning_point_law_converges_like_the_airy_estimate():
    """kappa_pk / sqrt(p) - 1 from the exact mode against the Airy estimate 0.439 p^(-5/6): the
    estimate's relative error in that excess falls with p (the next term is O(p^(-5/3)))."""
    errs = []
    for p in (5.0, 20.0, 80.0):
        exact = th.growth(p)[1] / math.sqrt(p) - 1.0
        airy = float(th.peak_kappa(p)) / math.sqrt(p) - 1.0
        errs.append(abs(exact / airy - 1.0))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 5e-3


def _growth_linear(p):
    """ln max a of a'' = (p t^(-4/5) - 1) a, a(0) = 1, a'(0) = 0 (k = 1), integrated in t as a
    linear system from its two-term series at t = 1e-8: independent of ``growth``'s Riccati form."""
    from scipy import integrate
    t0 = 1e-8
    c = 25.0 * p / 6.0

    def f(t, w):
        return [w[1], (p * t ** -0.8 - 1.0) * w[0]]

    def ev(t, w):
        return w[1] if t > p ** 1.25 else 1.0
    ev.terminal, ev.direction = True, -1
    sol = integrate.solve_ivp(f, (t0, 10 * p ** 1.25), [1 + c * t0 ** 1.2, 1.2 * c * t0 ** 0.2],
                              method="DOP853", rtol=1e-13, atol=1e-16, events=ev)
    return math.log(sol.y_events[0][0][0]), sol.t_events[0][0] ** 0.4


def test_growth_against_an_independent_integration():
    """``growth`` (Riccati, WKB-subtracted, from the exact double series) and the plain linear
    equation in t agree to 1e-8 in Gamma and 1e-9 in kappa_pk."""
    for p in (3.0, 10.0):
        g, k = th.growth(p)
        gl, kl = _growth_linear(p)
        assert g == pytest.approx(gl, abs=1e-8)
        assert k == pytest.approx(kl, rel=1e-9)


@pytest.fixture(scope="module")
def exact_growth():
    ps = np.geomspace(20.0, 3000.0, 9)
    return ps, np.array([th.growth(p)[0] for p in ps])


def test_growth_expansion_with_its_derived_coefficients(exact_growth):
    """Gamma(p) = C1 p^(5/4) + (5/8) ln p + C3 + C4 p^(-5/6) + C45 p^(-5/4) + C5 p^(-5/3) +
    O(p^(-25/12)), every coefficient derived (closed forms, the Bessel-zone constant): on
    p = 20 ... 3000 the remainder is below 1e-3 p^(-25/12) + 1e-9 (the integration's own error),
    and without the p^(-5/4) term it is ~ C45 p^(-5/4), i.e. 1e4 times larger at p = 20."""
    ps, g = exact_growth
    res = g - th.growth_wkb(ps)
    assert np.all(np.abs(res) < 1e-3 * ps ** (-25.0 / 12.0) + 1e-9)
    without = res + th.C45 * ps ** -1.25
    assert np.all(np.abs(without) > 0.9 * th.C45 * ps ** -1.25)


def test_a_free_fit_recovers_the_derived_coefficients(exact_growth):
    """Least squares of Gamma - C1 p^(5/4) on [ln p, 1, p^(-5/6), p^(-5/4), p^(-5/3)] over
    p = 20 ... 3000 returns 5/8 to 1e-6, the closed-form C3 to 2e-6, C4 to 2e-4, C45 to 3e-3 and
    C5 to 1e-2 (the unfitted O(p^(-25/12)) remainder is what limits the last)."""
    ps, g = exact_growth
    M = np.vstack([np.log(ps), np.ones_like(ps), ps ** (-5 / 6), ps ** -1.25, ps ** (-5 / 3)]).T
    co = np.linalg.lstsq(M, g - th.C1 * ps ** 1.25, rcond=None)[0]
    for got, want, tol in zip(co, (0.625, th.C3, th.C4, th.C45, th.C5), (1e-6, 2e-6, 2e-4, 3e-3, 1e-2)):
        assert got == pytest.approx(want, abs=tol)
    assert th.C3 == pytest.approx(1.0688883, abs=1e-7)  # the closed form's value, as quoted


def test_the_bessel_zone_constant_is_what_its_integral_gives():
    """BESSEL_ZONE against its defining inner problem, extrapolated from xi <= 1e4 and 1e5."""
    assert th.bessel_zone_constant(1e5) == pytest.approx(th.BESSEL_ZONE, abs=3e-6)
    assert th.bessel_zone_constant(1e4) == pytest.approx(th.BESSEL_ZONE, abs=3e-5)


def test_the_airy_square_integral_has_no_constant_term():
    """int_(-oo)^X Ai(-x)^2 dx = X Ai(-X)^2 + Ai'(-X)^2 (exact), which is sqrt(X)/pi + O(1/X):
    the integral of the mean tail 1/(2 pi sqrt x) over (0, X), with no constant left over, so
    the turning-point region adds nothing to the finite part at leading order."""
    from scipy import integrate, special
    tail = integrate.quad(lambda x: special.airy(x)[0] ** 2, 0.0, np.inf, epsabs=1e-14)[0]
    for X in (1.0, 5.0, 20.0, 100.0, 400.0):
        ai, aip, _, _ = special.airy(-X)
        closed = X * ai * ai + aip * aip
        num = tail + integrate.quad(lambda x: special.airy(x)[0] ** 2, -X, 0.0, limit=2000,
                                    epsabs=1e-13, epsrel=1e-13)[0]
        assert num == pytest.approx(closed, abs=1e-12)
        assert abs(closed - math.sqrt(X) / math.pi) < 0.1 / X


def test_the_bath_tail_finite_part_vanishes_only_at_two_fifths_on_its_window():
    """B((5 mu - 3)/2, 1/2), the finite part of the bath's mean tail, has on 1/5 < mu < 3/5 one
    zero, at mu = 2/5, and poles at both ends; outside the window it has other zeros (mu = 0)."""
    from scipy import special
    mu = np.linspace(0.2 + 1e-6, 0.6 - 1e-6, 4000)
    b = special.beta((5 * mu - 3) / 2, 0.5)
    sign = np.flatnonzero(np.diff(np.sign(b)))
    assert sign.size == 1 and abs(mu[sign[0]] - 0.4) < 2e-4
    assert abs(b[0]) > 1e4 and abs(b[-1]) > 1e4
    assert special.beta(-1.5 - 0.05, 0.5) * special.beta(-1.5 + 0.05, 0.5) < 0  # mu = -/+ 0.02


def test_second_kind_exponent_approaches_two_fifths_like_p_to_the_minus_five_halves():
    """(mu(p) - 2/5) p^(5/2) -> MU2 = -8/(125 pi) (second-order WKB of the bath's mean): within
    4% at p = 3 and closer than at p = 2 (the next order is p^(-5))."""
    r2 = (th.finite_part_mu(2.0) - 0.4) * 2.0 ** 2.5 / th.MU2
    r3 = (th.finite_part_mu(3.0) - 0.4) * 3.0 ** 2.5 / th.MU2
    assert abs(r3 - 1.0) < 0.06
    assert abs(r3 - 1.0) < 0.8 * abs(r2 - 1.0)
    assert float(th.mu_asymptotic(3.0)) == pytest.approx(0.4 + th.MU2 * 3.0 ** -2.5)


def test_the_table_is_what_history_computes():
    """The stored table against ``history`` recomputed: Gamma, kappa_pk and T to 1e-6; K1, a
    central difference over d = 0.01 of two peak positions that a Brent search locates only to
    ~sqrt(machine eps) of a flat maximum (~1e-8), to its own noise ~1e-8 / d = 1e-6 (abs 5e-6:
    the table was made with an earlier SciPy, and 1.1e-6 is what a later one gives)."""
    for row in (th._TABLE[4], th._TABLE[12]):
        again = th.history(row[0])
        assert again[:3] == pytest.approx(row[1:4], rel=1e-6, abs=1e-8)
        assert again[3] == pytest.approx(row[4], abs=5e-6)


def test_law_is_monotone_and_tends_to_its_asymptote():
    t = np.array([1e4, 1e10, 1e30, 1e100])
    p = th.law_p(t, 4.0)
    k = th.law_kappa(t, 4.0)
    assert np.all(np.diff(p) > 0) and np.all(np.diff(k) > 0)
    dk, dp = th.law_local_exponents(t, 4.0)
    assert np.all(np.diff(dk) > 0) and np.all(dk < 0.4)  # rising towards 2/5 from below
    assert dp[-1] == pytest.approx(0.8, abs=0.03)
    # the ratio of the exponents tends to 2 (k*^2 ~ -P): d ln p / d ln kappa
    assert np.all(np.abs(dp / dk - 2.0) < np.abs(dp[0] / dk[0] - 2.0) + 1e-12)


def test_the_laws_P_exponent_passes_four_fifths_and_comes_back_from_above():
    """d ln p / d ln ln t = (4/5) / (1 + (c + 5/4 - (5/2) C3 - (25/16) ln p) / ln t) + ...: below
    4/5 early, above it once (25/16) ln p exceeds the constant, then falling back towards 4/5;
    k*'s exponent stays below 2/5 (the turning-point shift, O(p^(-5/6)), dominates)."""
    t = np.array([1e10, 1e50, 1e150, 1e200, 1e300])
    for c, gamma in ((5.94, 0.28), (4.0, 0.0)):
        dk, dp = th.law_local_exponents(t, c, gamma)
        assert dp[0] < 0.8 and np.all(dp[1:] > 0.8)
        assert dp[2] > dp[3] > dp[4]
        assert np.all(dk < 0.4)


def _uniform_run(k_cut, dk, nsteps, h_omega=0.3):
    grid = ModeGrid.uniform(dk, k_cut)
    constraint = Constraint(n=0.0)
    a = initial.uniform(grid, k_cut)
    a, v = initial.project(grid, a, np.zeros_like(a), constraint, 0.0)
    state = initial_state(grid, a, v, constraint, 0.0, h_omega / k_cut ** 2.5)
    RattleStepper(grid, constraint).advance(state, nsteps)
    return state


def test_the_cut_off_of_a_flat_start_is_a_time_shift():
    """Exact symmetry: the flat start on (0, 2 k_c] at time t is the flat start on (0, k_c] at
    time 2^(5/2) t with k doubled and P times 4. The same number of steps (h ~ k_max^(-5/2))
    reaches corresponding times; the engine agrees to rounding."""
    n = 4000
    A = _uniform_run(6.0, 0.05, n)
    B = _uniform_run(12.0, 0.1, n)
    assert B.t * 2 ** 2.5 == pytest.approx(A.t, rel=1e-14)
    assert B.P == pytest.approx(4.0 * A.P, rel=1e-9)
    kA = diagnostics.dominant_wavenumber(A.grid.k, A.a)
    kB = diagnostics.dominant_wavenumber(B.grid.k, B.a)
    assert kB == pytest.approx(2.0 * kA, rel=1e-9)
    assert th.kcut_time_shift(6.0, 12.0) == pytest.approx(2.5 * math.log(2.0))


def test_bad_p_refused():
    with pytest.raises(ValueError, match="p = "):
        th.growth(-1.0)


def _flat_state_at(t0, k_cut, n, nodes=120, h_omega=0.3, c0=1.0):
    grid = ModeGrid.uniform(k_cut / nodes, k_cut)
    constraint = Constraint(n=n, c0=c0)
    a = initial.uniform(grid, k_cut)
    a, v = initial.project(grid, a, np.zeros_like(a), constraint, t0)
    return initial_state(grid, a, v, constraint, t0, h_omega / k_cut ** 2.5), constraint


def test_scaling_symmetry_for_growing_excess_length():
    """C = c0 t^n, n = 3/2: t -> s t, k -> s^(-2/5) k, P -> s^(-4/5) P, a -> s^(3/5 + n/2) a (same
    c0) maps solutions onto solutions, and so does a -> mu a, c0 -> mu^2 c0 (P is unchanged: the
    equations are linear in a for a given P, and (A2) fixes P by the spectrum's shape). Composed
    with mu = s^(-(3/5 + n/2)) the image keeps the amplitudes of the original, with c0 ->
    s^(-(6/5 + n)) c0, so no product in the kernel over- or underflows however large s is.
    A flat start on k <= 0.1 at t = 1e5 (kappa <= 10), advanced a decade by the fixed-grid
    engine, against the same start mapped to t = 1e85 (k ~ 1e-33) advanced by the same steps:
    t agrees to rounding (1e-13), every a_k to 1e-8 of max |a| after 9500 steps, k* t^(2/5) to
    1e-9, and the instantaneous multiplier, a closed form with cancellations, to 2e-6; the image
    holds its own (A2), C(s t) = s^n mu^2 C(t)."""
    n, s = 1.5, 1e80
    mu2 = s ** -(1.2 + n)
    A, cA = _flat_state_at(1e5, 0.1, n)
    B, cB = _flat_state_at(1e5 * s, 0.1 * s ** -0.4, n, c0=mu2)
    assert B.h == pytest.approx(A.h * s, rel=1e-13) and B.grid.k[0] < 1e-33
    np.testing.assert_allclose(B.a, A.a, rtol=1e-12)  # the images of the same start
    steps = int(math.ceil(9e5 / A.h))
    RattleStepper(A.grid, cA).advance(A, steps)
    RattleStepper(B.grid, cB).advance(B, steps)
    assert A.t >= 1e6 and B.t == pytest.approx(A.t * s, rel=1e-13)
    np.testing.assert_allclose(B.a, A.a, rtol=0, atol=1e-8 * np.abs(A.a).max())
    assert B.P * B.t ** 0.8 == pytest.approx(A.P * A.t ** 0.8, rel=2e-6)
    kA = diagnostics.dominant_wavenumber(A.grid.k, A.a)
    kB = diagnostics.dominant_wavenumber(B.grid.k, B.a)
    assert kB * B.t ** 0.4 == pytest.approx(kA * A.t ** 0.4, rel=1e-9)
    # the image holds C(s t) = s^n mu^2 C(t): with the n = 0 exponent 3/5 alone it would miss
    share = np.dot(B.grid.w * B.grid.k ** 2, B.a ** 2)
    assert share == pytest.approx(cB.value(B.t), rel=1e-8)
    assert cB.value(B.t) == pytest.approx(s ** n * mu2 * cA.value(A.t), rel=1e-12)
