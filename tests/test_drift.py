"""The drift fitter on synthetic series with known answers."""

import numpy as np
import pytest

from coarsen.science.drift import drift_test, fit_laws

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


TL = np.logspace(3, 100, 98)  # one point a decade, as the late-time study


def test_shifted_logarithm_recovered_with_honest_errors():
    """A (ln t + c)^beta with known A, c, beta over 1e3 ... 1e100: the fit recovers them and
    its 1-sigma intervals cover beta about 68% of the time."""
    A, c, beta, rel = 0.9, 6.0, 0.42, 2e-4
    truth = A * (np.log(TL) + c) ** beta
    inside = 0
    for seed in range(30):
        rng = np.random.default_rng(300 + seed)
        y = truth * (1 + rel * rng.standard_normal(TL.size))
        f = fit_laws(TL, y, rel * truth, laws=("shifted_log_power",))["shifted_log_power"]
        for name, val in (("A", A), ("c", c), ("beta", beta)):
            assert abs(f.params[name] - val) < 4.5 * f.errors[name], name
        inside += abs(f.params["beta"] - beta) < f.errors["beta"]
    assert 0.5 < inside / 30 < 0.87


def test_fixed_exponent_shifted_law_rejects_a_wrong_exponent():
    """Data made with beta = 0.45: the law with beta fixed at 2/5 is rejected by chi^2 over a
    window where the error bars resolve the difference; the free-beta law is not."""
    rel = 2e-4
    y = 0.8 * (np.log(TL) + 4.0) ** 0.45
    fits = fit_laws(TL, y * (1 + rel * np.random.default_rng(5).standard_normal(TL.size)),
                    rel * y, gamma=0.4, laws=("shifted_log", "shifted_log_power"))
    assert fits["shifted_log"].p_value < 1e-6
    assert fits["shifted_log_power"].p_value > 0.01


def test_theory_law_recovers_its_constant_and_windows_and_limit():
    from coarsen.science import theory
    from coarsen.science.drift import beta_limit, fit_windows

    rel, c = 2e-4, 5.0
    t = TL[TL >= 1e4]
    y = theory.law_kappa(t, c)
    noisy = y * (1 + rel * np.random.default_rng(11).standard_normal(t.size))
    f = fit_laws(t, noisy, rel * y, series="kstar", laws=("theory",))["theory"]
    assert abs(f.params["c"] - c) < 4 * f.errors["c"]
    assert f.p_value > 0.01
    rows = fit_windows(t, noisy, rel * y, windows=((1e4, 1e100), (1e20, 1e100), (1e50, 1e100)),
                       series="kstar")
    assert all(r["fits"]["theory"].p_value > 1e-3 for r in rows)
    lim = beta_limit(rows)
    # a shifted logarithm fitted to the law finds an exponent within 1.5% of the law's 2/5 in
    # every window, but not 2/5 itself: the law's ln p corrections are not of that form (the
    # fitted beta is 0.3966 over [1e20, 1e100] for this law; docs/drift_theory.md)
    assert len(lim["beta"]) == 3
    assert all(abs(b - 0.4) < 0.006 for b in lim["beta"])
    assert abs(lim["limit"] - 0.4) < 0.006


def test_local_exponents_of_a_power_of_log():
    from coarsen.science.drift import local_exponents

    rel = 1e-4
    t = np.logspace(2, 60, 400)
    y = 1.3 * np.log(t) ** 0.37
    out = local_exponents(t, y, rel)
    assert len(out) > 40
    for r in out:
        assert abs(r["beta_eff"] - 0.37) < 1e-6 + 3 * r["err"]


@pytest.mark.parametrize("series", ["kstar", "P"])
def test_theory_law_fit_in_numpy_is_curve_fits_fit(series):
    # fit_laws fits the one-constant theory law by fit_one (Gauss-Newton, no scipy); scipy's
    # curve_fit on the same data, weights and start must land on the same c and error bar
    from scipy.optimize import curve_fit

    from coarsen.science import theory

    law = theory.law_kappa if series == "kstar" else theory.law_p
    tt = np.geomspace(1e3, 1e90, 60)
    for seed, (c_true, rel) in enumerate([(5.9, 1e-4), (3.2, 3e-3), (8.0, 1e-6)]):
        rng = np.random.default_rng(300 + seed)
        truth = law(tt, c_true)
        sig = rel * truth * rng.uniform(0.5, 2.0, tt.size)
        y = truth + rng.normal(0.0, 1.0, tt.size) * sig
        f = fit_laws(tt, y, sig, series=series, laws=("theory",))["theory"]
        popt, pcov = curve_fit(law, tt, y, p0=[5.0], sigma=sig, absolute_sigma=True,
                               xtol=1e-14, ftol=1e-14)
        # the same minimum to far below its error bar (chi^2 is flat there to rounding: a shift
        # of 1e-5 error bars changes it by 1e-10)
        assert abs(f.params["c"] - popt[0]) < 1e-5 * f.errors["c"]
        assert f.errors["c"] == pytest.approx(np.sqrt(pcov[0, 0]), rel=1e-5)
        assert abs(f.params["c"] - c_true) < 5 * f.errors["c"]


def test_theory_law_fit_is_left_out_where_the_law_is_undefined():
    # law_p is NaN below its table (p < 1.5: early times); a fit through such rows does not hold
    y = np.full(T.size, 0.5)
    assert "theory" not in fit_laws(T, y, 1e-3, series="P", laws=("theory",))
