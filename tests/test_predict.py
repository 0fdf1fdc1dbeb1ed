"""coarsen predict: bad inputs named before any work; the wrinkle prediction's consistency."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.cli import main
from coarsen.physical import Experiment
from coarsen.prediction import wrinkle_kstar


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
    k2, _ = wrinkle_kstar(np.array([2.0]), t0=0.1, dk=1 / 100, k_max=10.0)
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
