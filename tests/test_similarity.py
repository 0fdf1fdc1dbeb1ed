"""Tests of the transverse-wave similarity solver (docs/model.md part B).

Every expected value is either an analytic constant derived in the solver's docstrings
(Wagner's sqrt(3), the multipole relation A3 = (4/15) H'(0), the WKB exponent 13/2) or the
output of an independent computation (another resolution, another truncation, the point
problem, the finite-difference cross-check).
"""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import integrate

from coarsen.similarity import (
    Resolution,
    SimilarityError,
    solve,
    solve_point,
    solve_sphere,
    wagner_contact_constant,
)
from coarsen.similarity.command import similarity


@pytest.fixture(scope="module")
def point():
    return solve_point()


def _rel(a, b):
    return abs(a - b) / abs(b)


# ---------------------------------------------------------------------------------------------
# refinement studies: two resolutions x two truncations (point impactor and alpha = 100)
# ---------------------------------------------------------------------------------------------
FINE = dict(p=20, ppw=0.9)  # 25% more nodes per panel, 12% more panels per wavelength
LONG = dict(waves=55, sponge_waves=40, far=6.5)  # longer wave zone, layer and far zone


def _four(alpha):
    out = {}
    for res_name, kw in (("base", {}), ("fine", FINE)):
        for trunc_name, kt in (("short", {}), ("long", LONG)):
            out[res_name, trunc_name] = solve(alpha, Resolution(**kw, **kt))
    return out


@pytest.fixture(scope="module")
def refinement():
    return _four(0.0)


@pytest.fixture(scope="module")
def refinement_large():
    return _four(100.0)


def _spread(runs, key):
    vals = np.array([getattr(r, key) for r in runs.values()])
    return (vals.max() - vals.min()) / abs(vals.mean())


@pytest.mark.parametrize("key", ["xi_m", "retraction_noslip", "H_prime_0"])
def test_point_refinement_six_digits(refinement, key):
    assert _spread(refinement, key) < 1e-6, [getattr(r, key) for r in refinement.values()]


@pytest.mark.parametrize("key", ["xi_c", "xi_m", "retraction_wrap", "retraction_noslip"])
def test_large_alpha_refinement_five_digits(refinement_large, key):
    # alpha = 100 (xi_c ~ 17): the old relative layout (two-term tail at L ~ 1.1 xi_c) was off
    # by 3% in xi_c here and moved by 1% with the truncation
    assert _spread(refinement_large, key) < 1e-5, [getattr(r, key)
                                                    for r in refinement_large.values()]


@pytest.mark.parametrize("runs", ["refinement", "refinement_large"])
def test_refinement_actually_changes_the_grid(runs, request):
    # the four set-ups differ (node counts and truncation radius)
    rs = request.getfixturevalue(runs).values()
    assert len({(r.n_nodes, round(r.L, 6)) for r in rs}) == 4
    assert max(r.L for r in rs) > 1.3 * min(r.L for r in rs)


@pytest.fixture(scope="module")
def alpha50():
    return solve(50.0, estimate_error=True)


def test_error_estimate_is_small_and_nonzero(alpha50):
    r = alpha50
    for k in ("xi_c", "xi_m", "retraction_wrap"):
        rel = r.error_estimate[k] / abs(getattr(r, k))
        assert 0 < rel < 1e-5, (k, rel)


# ---------------------------------------------------------------------------------------------
# far field: multipole relation and WKB envelope
# ---------------------------------------------------------------------------------------------
def test_tail_multipole_relation(point):
    # integrating (B4) gives int f xi dxi = -(2/3) H'(0); the dipole far field then gives
    # H ~ A3 xi^-3 with A3 = -(2/5) int f xi dxi = (4/15) H'(0)
    assert _rel(point.tail_A3, 4.0 / 15.0 * point.H_prime_0) < 1e-5


def test_oscillation_envelope_wkb(point, refinement_large):
    # WKB (energy flux along rays xi ~ t^(1/4)): |H_osc| ~ C xi^(-13/2); the corrections are
    # O(1/(kappa xi)) = O(4 xi^-4): visible at the point impactor (xi ~ 6), tiny at xi ~ 17
    assert abs(point.osc_exponent - 6.5) < 0.3
    assert point.osc_amplitude > 0
    big = refinement_large["base", "short"]
    assert abs(big.osc_exponent - 6.5) < 0.01


def test_point_shape(point):
    # H(0) = -1: the first node sits just off the origin on the cone -1 + H'(0) xi
    assert point.H[0] == pytest.approx(-1.0 + point.H_prime_0 * point.xi[0], abs=1e-9)
    assert point.H_prime_0 > 0  # cone rising from the impact point
    assert point.H_min < point.H_at(point.xi_m - 0.05)
    assert point.H_min < point.H_at(point.xi_m + 0.05)


# ---------------------------------------------------------------------------------------------
# limits
# ---------------------------------------------------------------------------------------------
def test_alpha_to_zero_recovers_point(point):
    # inner region xi ~ xi_c: the free sheet is tension-dominated, H'' = O(xi), i.e. a cone
    # that must match the point-impactor cone: H'(xi_c) = xi_c/alpha -> H'_p(0)
    s1, s2 = solve_sphere(0.005), solve_sphere(0.01)
    c1, c2 = s1.xi_c / s1.alpha, s2.xi_c / s2.alpha
    extrap = 2 * c1 - c2  # linear in alpha
    assert _rel(extrap, point.H_prime_0) < 1e-4
    assert _rel(c1, point.H_prime_0) < _rel(c2, point.H_prime_0)
    assert _rel(s1.xi_m, point.xi_m) < 1e-4
    assert _rel(s1.retraction_noslip, point.retraction_noslip) < 2e-2


def test_wagner_constant_derivation():
    # the Wagner condition H(xi_c) = 2 int_0^1 g(x) x dx with the disc velocity field
    g = lambda x: 2 / np.pi * (x / np.sqrt(1 - x * x) - np.arcsin(x))
    val = 2 * integrate.quad(lambda x: g(x) * x, 0, 1, limit=200)[0]
    assert val == pytest.approx(0.5, abs=1e-9)
    # -1 + xi_c^2/(2 alpha) = 1/2  ->  xi_c / sqrt(alpha) = sqrt(3)
    assert wagner_contact_constant() == pytest.approx(math.sqrt(2 * (1 + val)), abs=1e-12)


def test_alpha_to_infinity_trend_to_wagner(alpha50, refinement_large):
    # xi_c / sqrt(3 alpha) -> 1 monotonically; the deviation (tension acts in a contact
    # boundary layer of width ~ 4/xi_c^3, the wave zone) falls like alpha^-(1.5..2)
    k = wagner_contact_constant()
    alphas = (10.0, 50.0, 100.0)
    runs = (solve_sphere(10.0), alpha50, refinement_large["base", "short"])
    dev = [r.xi_c / (k * math.sqrt(a)) - 1 for a, r in zip(alphas, runs)]
    assert all(d > 0 for d in dev) and dev[0] > dev[1] > dev[2]
    assert dev[2] < 2e-4
    slope = math.log(dev[2] / dev[1]) / math.log(alphas[2] / alphas[1])
    assert -2.2 < slope < -1.3, slope


# ---------------------------------------------------------------------------------------------
# sphere: consistency of the contact conditions
# ---------------------------------------------------------------------------------------------
def test_sphere_contact_conditions():
    a = 0.5
    r = solve_sphere(a)
    assert r.H_prime_0 == pytest.approx(r.xi_c / a, rel=1e-9)  # slope condition
    assert r.H[0] == pytest.approx(-1 + r.xi_c ** 2 / (2 * a), abs=1e-5)  # height continuity
    assert r.retraction_wrap - r.retraction_noslip == pytest.approx(r.xi_c ** 3 / (6 * a * a))


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x"])
def test_bad_alpha_raises(bad):
    with pytest.raises(SimilarityError) as exc:
        solve(bad)
    assert isinstance(exc.value, ValueError)
    assert repr(bad) in str(exc.value) or str(bad) in str(exc.value)


@pytest.mark.parametrize("bad", ["-1", "nan", "abc"])
def test_cli_bad_alpha_one_line(bad):
    res = CliRunner().invoke(similarity, ["--alpha", bad])
    assert res.exit_code != 0
    text = (res.stderr if hasattr(res, "stderr") else res.output).strip()
    assert len(text.splitlines()) == 1 and bad in text
    assert "Traceback" not in res.output


def test_cli_json_point():
    res = CliRunner().invoke(similarity, ["--alpha", "0", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    for k in ("alpha", "xi_c", "xi_m", "retraction_wrap", "retraction_noslip"):
        assert k in d
    assert d["xi_c"] == 0.0 and d["retraction_wrap"] == d["retraction_noslip"]
    assert 0 < d["error_estimate"]["xi_m"] < 1e-6 * d["xi_m"]  # coarser set-up agrees


def test_cli_text_point():
    res = CliRunner().invoke(similarity, ["--alpha", "0"])
    assert res.exit_code == 0, res.output
    assert "xi_m" in res.output and "retraction_wrap" in res.output and "err(" in res.output


def test_sweep_writes_table_and_figure(tmp_path, point):
    from coarsen.similarity.command import _write_sweep, sweep_table

    rows, results = sweep_table((0.02, -1.0))
    assert rows[0]["status"] == "ok" and rows[1]["status"].startswith("failed")
    csv, png = _write_sweep(rows, results + [point], str(tmp_path))
    lines = open(csv).read().splitlines()
    assert lines[0].startswith("alpha,xi_c,xi_m") and len(lines) == 3
    assert 0 < rows[0]["rel_error_estimate"] < 1e-5
    assert (tmp_path / "similarity_sweep.png").stat().st_size > 1000


# ---------------------------------------------------------------------------------------------
# independent 2-D finite-difference cross-check (point impactor)
# ---------------------------------------------------------------------------------------------
def test_fd_crosscheck_second_order(point):
    from coarsen.reference.fd2d import solve_point_fd

    coarse, fine = solve_point_fd(scale=2.0), solve_point_fd(scale=1.0)
    for key in ("xi_m", "H_prime_0"):
        ref = getattr(point, key)
        e2, e1 = getattr(coarse, key) - ref, getattr(fine, key) - ref
        assert 3.0 < e2 / e1 < 5.0, (key, e2, e1)  # second-order convergence toward the BIE value
        rich = getattr(fine, key) + (getattr(fine, key) - getattr(coarse, key)) / 3.0
        assert abs(rich - ref) < 0.2 * abs(e1), (key, rich, ref)


def test_root_search_skips_a_resonance_of_the_discrete_problem():
    # on this grid alpha(xi_c) has an isolated pole ~4e-5 from the root (a sharp resonance of the
    # discrete problem); a bare bracketed search returned the pole (R off by 1e9)
    coarse = solve_sphere(150.0, Resolution().coarser())
    assert coarse.H_prime_0 == pytest.approx(coarse.xi_c / 150.0, rel=1e-6)  # slope condition
    assert 0.9 * 506 < coarse.retraction_wrap < 1.1 * 506
    assert abs(coarse.xi_c / (wagner_contact_constant() * math.sqrt(150.0)) - 1) < 1e-4


def test_contact_problem_does_not_drift_with_nodes_per_panel():
    """At a fixed contact radius, ``alpha(xi_c)`` is the same for p = 16 and p = 28 (alpha = 10,
    1.2 panels per wavelength). With the panel-wise derivative in the absorbing layer and the
    integrated (B4) row on the first node beyond it, p = 28 was off by 6.7e-7 (p = 32 by 7e-6),
    and so was the first correction built on it."""
    from coarsen.similarity.layout import count_panels
    from coarsen.similarity.unit import ContactProblem, unit_for

    xc = 5.5043294
    al = []
    for p in (16, 28):
        res = Resolution(p=p, ppw=1.2)
        al.append(1.0 / ContactProblem(xc, 0, res, unit=unit_for(xc, count_panels(1.05 * xc, res),
                                                                  res)).mu)
    assert al[1] == pytest.approx(al[0], rel=1e-9)
