"""The asymptotic theory of the drift (coarsen/theory.py, docs/drift_theory.md): its universal
functions against direct integration of the mode equation, and the exact symmetries it rests
on against the engine."""

import math

import numpy as np
import pytest

from coarsen import theory as th
from coarsen.kernels import rattle
from coarsen.modes import initial
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.stepper import RattleStepper, initial_state
from coarsen import diagnostics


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


def test_growth_exponent_expansion_and_its_log_coefficient():
    """Gamma(p) = C1 p^(5/4) + (5/8) ln p + C3 + C4 p^(-5/6) + ...: within 1e-4 at p = 30, 150,
    and the coefficient of ln p measured between p = 50 and 400 is 5/8 to 1e-3 (C1 is exact)."""
    for p in (30.0, 150.0):
        assert th.growth(p)[0] == pytest.approx(float(th.growth_wkb(p)), abs=1e-4)
    g = {p: th.growth(p)[0] - th.C1 * p ** 1.25 - th.C4 * p ** (-5.0 / 6.0) - th.C5 * p ** (-5.0 / 3.0)
         for p in (50.0, 400.0)}
    slope = (g[400.0] - g[50.0]) / math.log(400.0 / 50.0)
    assert slope == pytest.approx(0.625, abs=1e-3)


def test_second_kind_exponent_tends_to_two_fifths():
    """The finite-part condition's root is within 2e-3 of 2/5 at p = 3 and moves towards it."""
    m3, m5 = th.finite_part_mu(3.0), th.finite_part_mu(5.0)
    assert abs(m3 - 0.4) < 2e-3
    assert abs(m5 - 0.4) < abs(m3 - 0.4)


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
