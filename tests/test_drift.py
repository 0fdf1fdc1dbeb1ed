"""The drift fitter on synthetic series with known answers."""

import numpy as np
import pytest

from coarsen.drift import drift_test, fit_laws

T = np.logspace(2, 10, 33)


def test_recovers_loglog_linear_coefficients_within_their_error_bars():
    A, B, sig = 1.9, 0.35, 2e-3
    inside = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        y = A + B * np.log10(np.log10(T)) + rng.normal(0, sig, T.size)
        f = fit_laws(T, y, sig)["loglog_linear"]
        assert abs(f.params["A"] - A) < 4 * f.errors["A"]
        assert abs(f.params["B"] - B) < 4 * f.errors["B"]
        inside += abs(f.params["B"] - B) < f.errors["B"]
    assert 0.5 < inside / 40 < 0.9  # 1-sigma coverage near 68%: the error bars are honest


def test_recovers_a_known_log_correction():
    A, sig = 1.2, 1e-3
    wins, betas = 0, []
    for seed in range(20):
        rng = np.random.default_rng(100 + seed)
        y = A * np.log(T) ** 0.4 + rng.normal(0, sig, T.size)
        v = drift_test(T, y, sig, gamma=0.4)
        assert not v.self_similar
        wins += v.best in ("viscous_log", "log_power")
        lp = v.fits["log_power"]
        assert abs(lp.params["beta"] - 0.4) < 4 * lp.errors["beta"]
        betas.append(lp.params["beta"])
    assert wins >= 18
    assert np.mean(betas) == pytest.approx(0.4, abs=2e-3)


def test_accepts_an_exactly_self_similar_series():
    sig = 1e-3
    accepted = 0
    for seed in range(40):
        rng = np.random.default_rng(200 + seed)
        y = 1.7 + rng.normal(0, sig, T.size)
        v = drift_test(T, y, sig)
        accepted += v.self_similar
        assert abs(v.fits["constant"].params["A"] - 1.7) < 4 * v.fits["constant"].errors["A"]
    assert accepted >= 36  # the test's false-rejection rate is ~1%


def test_detects_a_small_drift_only_when_it_exceeds_the_error_bar():
    y = 1.7 + 0.01 * np.log10(np.log10(T))  # the drift is 0.006 over the window
    assert not drift_test(T, y, 1e-4).self_similar
    assert drift_test(T, y, 3e-2).self_similar


def test_bad_input():
    with pytest.raises(ValueError):
        fit_laws([1, 2, 3, 4], [1, 1, 1, 1], 0.1)
    with pytest.raises(ValueError):
        fit_laws(T, np.ones_like(T), 0.0)


def test_flags_a_law_outside_the_candidates():
    """A drift of a form none of the laws has (A + B / log10 t) is still detected, but the
    verdict says no candidate fits within the error bars; a candidate law's own series passes."""
    sig = 1e-4
    rng = np.random.default_rng(7)
    y = 2.6 - 3.0 / np.log10(T) + rng.normal(0, sig, T.size)
    v = drift_test(T, y, sig)
    assert not v.self_similar and not v.best_fits_error_bars
    assert "no candidate fits" in v.summary
    y = 1.2 * np.log(T) ** 0.25 + rng.normal(0, sig, T.size)
    assert drift_test(T, y, sig).best_fits_error_bars
