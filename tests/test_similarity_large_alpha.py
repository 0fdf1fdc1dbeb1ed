"""Every alpha gets an answer or a one-line refusal; the large-alpha asymptotics.

Expected values are other computations (the full surface solve where both run) or analytic
limits derived in ``docs/similarity_large_alpha.md`` (Wagner's sqrt(3 alpha), the splash-energy
retraction xi_c^3/(6 pi), the Wagner force in A3 = 4 xi_c^3/(15 pi)); nothing is hard-coded.
"""

import json
import math
import os
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from coarsen.similarity import FLAG_TOLERANCE, FULL_SOLVE_MAX, Resolution, solve, solve_sphere
from coarsen.similarity import command as cmd
from coarsen.similarity.errors import SimilarityError
from coarsen.similarity.large_alpha import (
    A3_WAGNER,
    ALPHA_MAX,
    ALPHA_MIN,
    RHO_WAGNER,
    solve_large_alpha,
)
from coarsen.similarity.result import FAR_FIELD_KEYS, QUANTITY_KEYS

CORE = tuple(k for k in QUANTITY_KEYS if k not in FAR_FIELD_KEYS)
REPORTED = CORE + ("tail_A3",)  # what the asymptotics give


def _cli(alpha_text):
    env = dict(os.environ)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "coarsen", "similarity", "--alpha", alpha_text,
                        "--json"], capture_output=True, text=True, env=env, timeout=60)
    return p, time.perf_counter() - t


@pytest.mark.parametrize("alpha", ["1e3", "1e4", "1e6", "1e300"])
def test_extreme_alpha_answer_or_refusal_within_10s(alpha):
    p, wall = _cli(alpha)
    assert wall < 10.0, wall
    assert "Traceback" not in p.stderr
    if float(alpha) <= ALPHA_MAX:
        assert p.returncode == 0, p.stderr
        d = json.loads(p.stdout)
        assert d["method"] == "large_alpha" and d["alpha"] == float(alpha)
        for k in REPORTED:  # every reported quantity meets the error bar
            assert d[k] is not None and d["error_estimate"][k] < FLAG_TOLERANCE * abs(d[k]), k
        assert d["flagged"] == []
    else:
        assert p.returncode == 2 and p.stdout == ""
        line = p.stderr.strip()
        assert len(line.splitlines()) == 1 and "1e+300" in line and f"{ALPHA_MAX:g}" in line


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "-1", "1e400", "abc"])
def test_bad_alpha_one_line_exit_2(bad):
    p, wall = _cli(bad)
    assert p.returncode == 2 and p.stdout == "" and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and wall < 10.0


@pytest.fixture(scope="module")
def both():
    """Full solves (with their error estimates) at two alphas used neither in the fit nor in
    the error estimate of the asymptotics (`analysis/studies/similarity_large_alpha.py`)."""
    return {a: (solve_sphere(a, estimate_error=True), solve_large_alpha(a))
            for a in (170.0, 250.0)}


@pytest.mark.parametrize("key", REPORTED)
def test_asymptotics_agree_with_the_full_solve(both, key):
    for a, (full, asym) in both.items():
        v, w = getattr(full, key), getattr(asym, key)
        assert asym.relative_error(key) < FLAG_TOLERANCE
        bar = asym.error_estimate[key] + full.error_estimate[key]
        assert abs(v - w) <= 2 * bar, (a, key, v, w, bar)


def test_the_asymptotics_estimate_alone_covers_a_refined_full_solve():
    # held out (neither fitted nor in the floor), the alpha whose full-solve R is the noisiest
    # of the held-out points: the asymptotics' own estimate, without the full solve's, must
    # bound the difference to the refined set-up of analysis/studies/similarity_large_alpha.py
    a = 250.0
    fine = solve_sphere(a, Resolution(p=20, ppw=0.9, waves=55, sponge_waves=40, far=6.5))
    asym = solve_large_alpha(a)
    for key in REPORTED:
        v, w = getattr(fine, key), getattr(asym, key)
        assert abs(v - w) <= asym.error_estimate[key], (key, v, w, asym.error_estimate[key])


def test_below_the_asymptotics_range_is_refused():
    with pytest.raises(SimilarityError) as exc:
        solve_large_alpha(ALPHA_MIN / 2)
    text = str(exc.value)
    assert len(text.splitlines()) == 1 and f"{ALPHA_MIN:g}" in text
    assert solve_large_alpha(ALPHA_MIN).method == "large_alpha"


def test_retraction_and_far_field_tend_to_the_wagner_limits(both):
    # R_noslip / (xi_c^3 / 6 pi) - 1 vanishes like alpha^-2 ln alpha and 15 pi A3 / (4 xi_c^3)
    # tends to 1 (derived limits; the full solve alone; its A3 is good to ~1e-4 here)
    dev = {a: (f.retraction_noslip / (RHO_WAGNER * f.xi_c ** 3) - 1,
               f.tail_A3 / (A3_WAGNER * f.xi_c ** 3) - 1) for a, (f, _) in both.items()}
    (r1, t1), (r2, t2) = dev[170.0], dev[250.0]
    law = (170.0 / 250.0) ** 2 * math.log(250.0) / math.log(170.0)
    assert r1 < 0 and r2 < 0 and 0.7 * law < r2 / r1 < 1.3 * law, (r1, r2, law)
    assert abs(t1) < 1e-3 and abs(t2) < 1e-3


def test_solve_dispatches_beyond_the_full_range():
    r = solve(2 * FULL_SOLVE_MAX)
    assert r.method == "large_alpha" and r.xi is None and r.tail_A5 is None
    assert solve(FULL_SOLVE_MAX / 4).method == "full"


def test_a_core_estimate_above_the_bar_is_refused(monkeypatch):
    real = solve_large_alpha(1e3)
    bad = type(real)(**{**{f: getattr(real, f) for f in real.__dataclass_fields__},
                        "error_estimate": {**real.error_estimate,
                                           "retraction_wrap": 2.0 * real.retraction_wrap}})
    monkeypatch.setattr(cmd, "solve", lambda alpha, estimate_error: bad)
    res = CliRunner().invoke(cmd.similarity, ["--alpha", "1e3", "--json"])
    assert res.exit_code == 3
    text = (res.stderr if hasattr(res, "stderr") else res.output).strip()
    assert len(text.splitlines()) == 1 and "retraction_wrap" in text and "{" not in text


def _blas_threads():
    from threadpoolctl import threadpool_info

    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_the_commands_run_with_one_blas_thread(monkeypatch):
    from threadpoolctl import threadpool_limits

    seen = []
    real = cmd.solve

    def spy(alpha, estimate_error):
        seen.append(_blas_threads())
        return real(alpha, estimate_error=estimate_error)

    monkeypatch.setattr(cmd, "solve", spy)
    with threadpool_limits(limits=2, user_api="blas"):  # the tests run with one thread
        before = _blas_threads()
        res = CliRunner().invoke(cmd.similarity, ["--alpha", "1e3"])
        after = _blas_threads()
    if before == {1}:
        pytest.skip("this BLAS cannot be given a second thread here")
    assert res.exit_code == 0 and seen == [{1}]
    assert after == before  # the caller's setting is restored
