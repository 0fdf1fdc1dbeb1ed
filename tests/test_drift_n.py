"""The drift law for a growing excess length, C = c0 t^n (n > 0): the theory's new functions
against exact integration and their limits, the band for n = 3/2 against brute force, and the
law's column of ``coarsen predict``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.science import theory


@pytest.mark.parametrize("p", [10.0, 30.0, 100.0])
def test_second_solution_ratio_matches_integration_to_its_order(p):
    # R(p) = SECOND_SOLUTION p^(-25/12) against the two solutions integrated from their series;
    # the neglected Bessel-zone term is O(p^(-5/3))
    exact = theory.second_solution_ratio_exact(p)
    assert abs(exact / float(theory.second_solution_ratio(p)) - 1) < 0.1 * p ** (-5.0 / 3.0)


def test_second_solution_ratio_error_falls_like_p_to_minus_five_thirds():
    e = [abs(theory.second_solution_ratio_exact(p) / float(theory.second_solution_ratio(p)) - 1)
         for p in (10.0, 100.0)]
    order = math.log(e[0] / e[1]) / math.log(10.0)
    assert 1.5 < order < 1.9


@pytest.mark.parametrize("t", [1e10, 1e40])
def test_law_root_solves_the_balance_with_the_exactly_integrated_growth(t):
    # balance_n uses the tabulated Gamma; the root must satisfy the balance built from
    # theory.growth (the exact integration of the mode) with the closed-form bath ratio
    n, c = 1.5, 5.0
    p = float(theory.law_p_n(t, n, c, drift=False)[0])
    G = theory.growth(p)[0]
    lhs = G + math.log(float(theory.bath_ratio(p))) + 0.75 * math.log(p)
    assert lhs == pytest.approx(theory.mu_n(n) * (math.log(t) + c), abs=1e-5)


@pytest.mark.parametrize("v, bound", [(0.0, 0.2), (30.0, 3.2)])
def test_law_tends_to_its_leading_order(v, bound):
    # p^(5/4) C1 = m ln t + O(ln p): relative distance to the asymptote O(ln ln t / ln t);
    # m = mu_n at rest, mu_n - 1 with a low-k velocity
    rel = []
    for e in (50, 100, 200, 300):
        t = 10.0 ** e
        L = math.log(t)
        p = float(theory.law_p_n(t, 1.5, 5.0, v, drift=False)[0])
        pa = float(theory.law_asymptote_n(t, 1.5, v)[1])
        rel.append(abs(p / pa - 1))
        assert rel[-1] * L / math.log(L) < bound
    assert rel[-1] < rel[0] / 4


def test_free_drift_outgrows_the_constraint_for_small_n():
    # with a low-k velocity the balance's exponent is mu_n - 1 < 0 for n = 1/2: no root late
    assert np.all(np.isnan(theory.law_p_n([1e30, 1e60], 0.5, 5.0, 10.0 / 3.0)))
    assert np.all(np.isfinite(theory.law_p_n([1e30, 1e60], 1.0, 5.0, 10.0)))


def test_law_constant_is_independent_of_c0_for_a_uniform_start():
    # a = c a, C = c^2 C is a symmetry: the frozen level scales with sqrt(c0)
    a = lambda c0: (3 * c0 * 0.1 ** 1.5 / 15.0 ** 3) ** 0.5
    assert theory.law_constant_n(1.5, 1.0, a(1.0)) == pytest.approx(
        theory.law_constant_n(1.5, 1e-100, a(1e-100)), rel=1e-12)
    with pytest.raises(ValueError):
        theory.law_constant_n(0.0, 1.0, 1.0)


def test_band_for_n_three_halves_against_brute_force():
    # the late-time band (runs/drift_n15_check.toml's) on the experiment's start against a fixed
    # grid four times finer (dk = 1/1600, which agrees with 1/800 to 1e-5 here), t <= 10: k* t^(2/5)
    # within 3e-5 (measured <= 1.4e-5), P_mean t^(4/5) within 4e-4 at t <= 1 (the start band,
    # measured 1.8e-4) and 1.5e-4 after (measured <= 5.8e-5)
    import coarsen

    base = {"grid": {"dk": 1 / 400, "k_max": 15.0},
            "initial": {"kind": "uniform", "k_cut": 15.0, "velocity": "consistent"},
            "constraint": {"n": 1.5}, "time": {"t0": 0.1, "t_end": 10.0, "h_omega": 0.35},
            "output": {"first": 0.1, "per_decade": 20, "spectra_per_decade": 0},
            "remesh": {}}  # the default band

    def comp(r):
        s = r.series
        t = s.t.values
        tm = np.concatenate(([np.nan], 0.5 * (t[1:] + t[:-1])))
        return t, s.kstar.values * t ** 0.4, -s.P_mean.values * tm ** 0.8

    band = comp(coarsen.run(base, progress=False))
    ref = comp(coarsen.run(coarsen.load_config(base, **{"grid.dk": 1 / 1600, "time.h_omega": 0.7}),
                           remesh=False, progress=False))
    assert ref[0][-1] == pytest.approx(10.0, rel=1e-3)
    for tc in (0.5, 1.0, 2.0, 3.0, 10.0):
        i = int(np.argmin(abs(np.log(band[0] / tc))))
        j = int(np.argmin(abs(np.log(ref[0] / tc))))
        assert abs(np.log(band[0][i] / ref[0][j])) < 1e-3
        assert abs(band[1][i] / ref[1][j] - 1) < 3e-5
        assert abs(band[2][i] / ref[2][j] - 1) < (4e-4 if tc <= 1 else 1.5e-4)



REFERENCE = Path(__file__).parent / "data" / "drift_n15_reference.json"


@pytest.mark.parametrize("start", ["rest", "exp"])
def test_band_for_n_three_halves_within_its_error_estimate_of_brute_force_to_t_1000(start):
    """n = 3/2, k <= 15, t0 = 0.1: the default band with ``error_estimate=True`` against the
    converged brute force of ``analysis/studies/drift_n.py check`` (dk = 1/3200, stored by
    ``drift_n.py reference``: that run costs minutes), at t = 1, 10, 100, 316, 1000. At every
    point the band's relative difference from the reference is at most its own estimate plus
    the reference's uncertainty u (its change from dk = 1/1600, and under h/2 where that run
    reaches), for k* t^(2/5) and for P_mean t^(4/5) alike."""
    import coarsen

    ref = json.loads(REFERENCE.read_text())
    r = ref["starts"][start]
    run = coarsen.run(r["band_config"], error_estimate=True, progress=False)
    s = run.series
    t = s.t.values
    t_mid = np.concatenate(([np.nan], 0.5 * (t[1:] + t[:-1])))
    for i, tc in enumerate(ref["times"]):
        j = int(np.argmin(np.abs(np.log(t / tc))))
        assert abs(np.log(t[j] / tc)) < 1e-3
        for name, value, ref_value, u in (
                ("kstar", s.kstar.values[j] * t[j] ** 0.4, r["kstar_compensated"][i], r["kstar_u"][i]),
                ("P_mean", -s.P_mean.values[j] * t_mid[j] ** 0.8, r["P_mean_compensated"][i],
                 r["P_mean_u"][i])):
            e = value / ref_value - 1.0
            est = s[f"{name}_error"].values[j] / abs(s[name].values[j])
            assert np.isfinite(est) and est > 0, (name, tc)
            assert abs(e) <= est + u, f"{start} {name} t = {tc:g}: |e| = {abs(e):.2e} > est {est:.2e} + u {u:.2e}"

def test_predict_law_columns_are_the_theory_in_mm():
    from coarsen.cli import main
    from coarsen.experiment.physical import Experiment
    from coarsen.experiment.prediction import law_constant, law_velocity

    res = CliRunner().invoke(main, ["predict", "--json", "--law", "--times-ms", "0.5,2.5"])
    assert res.exit_code == 0, res.output
    p = json.loads(res.output)
    sc = Experiment().scales()
    assert p["law"]["c"] == pytest.approx(law_constant(0.1))
    assert p["law"]["v"] == pytest.approx(30.0)
    assert law_velocity(0.1) == pytest.approx(30.0)
    for r in p["rows"]:
        tt = r["t_wrinkle"]
        k = float(theory.law_kappa_n(tt, 1.5, law_constant(0.1), 30.0)[0]) * tt ** -0.4
        assert r["kstar_law"] == pytest.approx(k, rel=1e-12)
        assert r["wavelength_law_mm"] == pytest.approx(2 * np.pi * sc.delta * sc.l_star / k * 1e3, rel=1e-12)
        assert r["n_wrinkles_law"] == pytest.approx(2 * np.pi * p["radius_mm"] / r["wavelength_law_mm"], rel=1e-12)
    # the text table (what `coarsen predict --law` prints) holds the same law column
    from coarsen.experiment.prediction import format_prediction

    text = format_prediction(p)
    assert "law/model-1" in text
    line = [ln for ln in text.splitlines() if ln.strip().startswith("2.5 ")][-1].split()
    assert float(line[3]) == pytest.approx(p["rows"][1]["kstar_law"], rel=1e-3)
    assert float(line[4].rstrip("%")) == pytest.approx(
        100 * (p["rows"][1]["kstar_law"] / p["rows"][1]["kstar"] - 1), abs=0.01)
