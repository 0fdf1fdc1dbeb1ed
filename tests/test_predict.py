"""coarsen predict: bad inputs named before any work; the wrinkle prediction's consistency."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.cli import main
from coarsen.experiment.physical import Experiment
from coarsen.experiment.prediction import ensemble_rows, wrinkle_ensemble, wrinkle_kstar


@pytest.mark.parametrize("args,needle", [
    (["--Rf", "-0.01"], "R_f = -0.01"),
    (["--Rs", "0"], "R_s = 0"),
    (["--V", "0"], "V = 0"),
    (["--h", "450"], "h = 450"),
    (["--h", "2e-3"], "h = 0.002"),
    (["--times-ms", "1,x"], "--times-ms"),
    (["--t0", "-1"], "t0 = -1"),
])
def test_bad_input_is_named(args, needle):
    res = CliRunner().invoke(main, ["predict", *args])
    assert res.exit_code == 2
    assert needle in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_wrinkle_kstar_matches_a_direct_engine_run_and_coarsens():
    tt = np.array([3.0, 1.0, 2.0])  # any order
    k, t = wrinkle_kstar(tt, t0=0.1, dk=1 / 100, k_max=10.0)
    assert np.allclose(t, tt, rtol=1e-3)
    order = np.argsort(tt)
    assert np.all(np.diff(k[order]) < 0)  # coarsening
    # k* at t = 2 does not depend on the other times asked for (the trajectory does not depend
    # on the output schedule; only the last time, t_end, is landed on exactly by a short step)
    k2, _ = wrinkle_kstar(np.array([2.0, 2.5, 3.0]), t0=0.1, dk=1 / 100, k_max=10.0)
    assert k2[0] == pytest.approx(k[2], rel=1e-12)


def test_predict_json_is_consistent_with_the_scales():
    res = CliRunner().invoke(main, ["predict", "--json", "--times-ms", "0.5,2.5", "--t0", "0.1"])
    assert res.exit_code == 0, res.output
    p = json.loads(res.output)
    sc = Experiment().scales()
    r0, r1 = p["rows"]
    # lambda = 2 pi delta l* / k*, the wavefront r_m = xi_m (t)^(1/2) l*
    assert r0["wavelength_mm"] == pytest.approx(2 * np.pi * sc.delta * sc.l_star / r0["kstar"] * 1e3)
    assert r1["r_m_mm"] / r0["r_m_mm"] == pytest.approx(np.sqrt(5.0), rel=1e-9)
    assert r1["wavelength_mm"] > r0["wavelength_mm"]
    assert set(p["similarity"]) >= {"alpha", "xi_c", "xi_m", "retraction_wrap", "retraction_noslip"}
    # the two-term wavefront adds xi_m1 t l*, the correction solver's value, to the same xi_m0
    c = p["correction"]
    assert c["xi_m0"] == pytest.approx(p["similarity"]["xi_m"], rel=1e-6)
    for r in p["rows"]:
        assert r["r_m_two_term_mm"] - r["r_m_mm"] == pytest.approx(
            c["xi_m1"] * r["t"] * sc.l_star * 1e3, rel=1e-5, abs=1e-9)


@pytest.mark.parametrize("n", ["1", "0", "-4", "2.5", "2.0", "x", ""])
def test_ensemble_size_is_refused_with_one_line_before_any_work(n, monkeypatch):
    import importlib

    solve_mod = importlib.import_module("coarsen.similarity.solve")

    def no_work(*a, **k):
        raise AssertionError("work started")

    monkeypatch.setattr(solve_mod, "solve", no_work)
    monkeypatch.setattr("coarsen.experiment.prediction.wrinkle_kstar", no_work)
    res = CliRunner().invoke(main, ["predict", "--ensemble", n])
    assert res.exit_code == 2 and "ensemble" in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_wrinkle_ensemble_is_its_seeds_and_its_bands_contain_them():
    """Seeds 1..3 of random phases: each row is that seed's own engine run; the mean lies in the
    CI of the mean, the central 95% range lies within the seeds' extremes, and the random starts
    differ from each other and from the uniform start."""
    tt = np.array([1.0, 3.0])
    kr = wrinkle_ensemble(tt, 3, t0=0.1, dk=1 / 100, k_max=10.0)
    for s in (1, 2, 3):
        k, _ = wrinkle_kstar(tt, t0=0.1, dk=1 / 100, k_max=10.0, seed=s, key="kstar_robust")
        assert np.array_equal(kr[s - 1], k)
    uniform, _ = wrinkle_kstar(tt, t0=0.1, dk=1 / 100, k_max=10.0)
    assert np.all(np.ptp(kr, axis=0) > 1e-3) and np.all(np.abs(kr.mean(axis=0) / uniform - 1) > 1e-4)
    rows = ensemble_rows(kr, lambda k: 2 * np.pi / k * 1e-3, 1.0)
    lam = 2 * np.pi / kr
    for i, r in enumerate(rows):
        assert r["wavelength_mm_mean"] == pytest.approx(lam[:, i].mean(), rel=1e-12)
        lo, hi = r["wavelength_mm_ci"]
        assert lo <= r["wavelength_mm_mean"] <= hi
        q_lo, q_hi = r["wavelength_mm_range"]
        assert lam[:, i].min() <= q_lo <= q_hi <= lam[:, i].max()


def test_wavelengths_past_the_engine_grids_resolution_are_flagged(monkeypatch):
    """coarsen.engine.resolution in predict: rows whose neighbour phase step at k* (dk = 1/400) passes
    PHASE_TOL are marked kstar_resolved = False and a warning names the first such time; the
    default times are all resolved (measured: 0.055 rad at 3 ms, 0.15 at 30 ms)."""
    from coarsen.experiment import prediction
    from coarsen.engine.modes.grid import ModeGrid
    from coarsen.engine.resolution import PHASE_TOL, phase_step_at_kstar

    tt = Experiment().scales().seconds_to_wrinkle_time(np.array(prediction.DEFAULT_TIMES_MS) * 1e-3)
    k, _ = wrinkle_kstar(tt)  # what predict runs at its default times
    grid = ModeGrid.uniform(prediction.WRINKLE_DK, prediction.WRINKLE_K_MAX)
    assert np.max(phase_step_at_kstar(grid.k, tt, k)) <= PHASE_TOL
    # a k* held at 1 (a stand-in for an engine result at late wrinkle times): the phase step
    # 2.5 t~ / 400 passes PHASE_TOL at t~ = 48 PHASE_TOL
    monkeypatch.setattr(prediction, "wrinkle_kstar", lambda tt, t0=0.1, **kw: (np.ones_like(tt), tt))
    p = prediction.predict(Experiment(), times_ms=(0.5, 3.0, 30.0), t0_scan=())
    flags = [r["kstar_resolved"] for r in p["rows"]]
    assert flags == [2.5 * r["t_wrinkle"] / 400 <= PHASE_TOL for r in p["rows"]] == [True, True, False]
    assert any(w.startswith("from 30 ms the wrinkle engine's fixed grid") for w in p["warnings"])
