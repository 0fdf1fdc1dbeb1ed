"""Grids, weights, initial spectra and their projection; k* refinement."""

import numpy as np
import pytest

from coarsen.engine import diagnostics as dg
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid, cell_weights


def test_uniform_grid_weights_are_dk_and_integrate_smooth_spectra():
    g = ModeGrid.uniform(0.01, 15.0)
    assert g.size == 1500 and np.allclose(g.w, 0.01) and g.k[-1] == pytest.approx(15.0)
    # a smooth spectrum vanishing at both ends: int_0^pi k^2 sin^2(k) dk = pi^3/6 - pi/4
    g2 = ModeGrid.uniform(np.pi / 400, np.pi)
    val = np.sum(g2.w * g2.k ** 2 * np.sin(g2.k) ** 2)
    assert val == pytest.approx(np.pi ** 3 / 6 - np.pi / 4, rel=1e-5)


def test_geometric_grid_weights_converge_at_second_order():
    exact = 2.0 ** 3 / 3 - 1e-3 ** 3 / 3  # int k^2 dk on [1e-3, 2] (the tails are ~ w/2 k^2)
    errs = []
    for n in (200, 400, 800):
        g = ModeGrid.geometric(1e-3, 2.0, n)
        inner = np.sum(g.w[1:-1] * g.k[1:-1] ** 2) + 0.5 * (g.k[1] - g.k[0]) * g.k[0] ** 2 \
            + 0.5 * (g.k[-1] - g.k[-2]) * g.k[-1] ** 2
        errs.append(abs(inner - exact))
    p = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert min(p) > 1.8


def test_cell_weights_sum_to_the_covered_interval():
    """Cells run from k_1/2 (midpoint with k_0 = 0) to half a last interval beyond k_N."""
    k = np.sort(np.random.default_rng(1).uniform(0.1, 3.0, 50))
    w = cell_weights(k)
    assert np.all(w > 0)
    assert w.sum() == pytest.approx(k[-1] + 0.5 * (k[-1] - k[-2]) - 0.5 * k[0], rel=1e-14)


def test_bad_grids_are_refused():
    with pytest.raises(ValueError, match="dk"):
        ModeGrid.uniform(-0.1, 1.0)
    with pytest.raises(ValueError):
        ModeGrid(np.array([1.0, 0.5]), np.array([1.0, 1.0]))


@pytest.mark.parametrize("n,t0", [(0.0, 0.0), (1.5, 0.1), (0.5, 2.0)])
def test_projection_satisfies_both_constraints(n, t0):
    g = ModeGrid.uniform(0.05, 5.0)
    c = Constraint(n=n, c0=2.0)
    rng = np.random.default_rng(0)
    a, v = initial.project(g, rng.normal(size=g.size), rng.normal(size=g.size), c, t0)
    assert dg.constraint_residual(g, a, c.value(t0)) < 1e-14
    assert dg.constraint_rate(g, a, v) == pytest.approx(0.5 * c.rate(t0), abs=1e-12)


def test_consistent_uniform_velocity_needs_no_correction():
    g = ModeGrid.uniform(0.05, 5.0)
    c = Constraint(n=1.5)
    a = initial.uniform(g, 5.0)
    v = a * c.rate(0.1) / (2 * c.value(0.1))
    a2, v2 = initial.project(g, a, v, c, 0.1)
    assert np.allclose(v2, v2[0], rtol=1e-12)  # still uniform
    assert v2[0] / a2[0] == pytest.approx(1.5 / (2 * 0.1))


def test_random_phase_is_reproducible_and_seed_dependent():
    g = ModeGrid.uniform(0.1, 5.0)
    a1, _ = initial.random_phase(g, 4.0, seed=7)
    a2, _ = initial.random_phase(g, 4.0, seed=7)
    a3, _ = initial.random_phase(g, 4.0, seed=8)
    assert np.array_equal(a1, a2) and not np.array_equal(a1, a3)
    assert np.all(a1[g.k > 4.0 + 1e-9] == 0)


def test_dominant_wavenumber_is_exact_for_a_quadratic_peak_on_any_nodes():
    k = np.sort(np.random.default_rng(3).uniform(0.0, 4.0, 40)) + 0.1
    a = 5.0 - (k - 1.2345) ** 2  # peak between nodes
    assert dg.dominant_wavenumber(k, a) == pytest.approx(1.2345, rel=1e-12)
    # a sharper, non-quadratic peak: refined estimate beats the grid node
    k = np.linspace(0.1, 3, 30)
    a = np.exp(-(k - 1.03) ** 2 / 0.5)
    assert abs(dg.dominant_wavenumber(k, a) - 1.03) < 0.2 * abs(k[np.argmax(a)] - 1.03)


def test_constraint_derivatives_match_finite_differences():
    c = Constraint(n=1.5, c0=0.7)
    t, d = 2.0, 1e-5
    assert c.rate(t) == pytest.approx((c.value(t + d) - c.value(t - d)) / (2 * d), rel=1e-8)
    assert c.accel(t) == pytest.approx((c.rate(t + d) - c.rate(t - d)) / (2 * d), rel=1e-6)
    with pytest.raises(ValueError, match="n = -1"):
        Constraint(n=-1)


def test_config_initial_spectra_from_files_and_seeds(tmp_path):
    from coarsen.workflow import problem
    from coarsen.config import parse_config
    from coarsen.workflow.job import run_to_file

    base = {"grid": {"dk": 0.05, "k_max": 4.0}, "time": {"t_end": 1.0}}
    k = np.linspace(0.0, 3.0, 31)
    np.savetxt(tmp_path / "s.txt", np.column_stack([k, np.exp(-k), 0 * k]))
    cfg = parse_config({**base, "initial": {"kind": "file", "file": str(tmp_path / "s.txt")}})
    s = problem.build_state(cfg)
    inside = s.grid.k <= 3.0
    ratio = s.a[inside] / np.exp(-s.grid.k[inside])  # interpolated, then scaled onto (A2)
    assert np.allclose(ratio, ratio[0], rtol=2e-3) and np.all(s.a[~inside] == 0)
    # a run file's last spectrum continued with another constraint (the universality set-up)
    run_to_file(parse_config({**base, "constraint": {"n": 1.5}, "time": {"t0": 0.1, "t_end": 0.3},
                              "initial": {"velocity": "consistent"}}), tmp_path / "r.h5")
    cont = parse_config({**base, "time": {"t0": 0.3, "t_end": 1.0},
                         "initial": {"kind": "file", "file": str(tmp_path / "r.h5")}})
    s2 = problem.build_state(cont)
    last = __import__("coarsen.io.runfile", fromlist=["x"]).read_spectra(tmp_path / "r.h5")[-1]
    scale = s2.a[10] / last["a"][10]
    assert np.allclose(s2.a, scale * last["a"], rtol=1e-12, atol=1e-300)
    assert dg.constraint_rate(s2.grid, s2.a, s2.v) == pytest.approx(0.0, abs=1e-12)
    r1 = problem.build_state(parse_config({**base, "initial": {"kind": "random_phase", "seed": 3}}))
    r2 = problem.build_state(parse_config({**base, "initial": {"kind": "random_phase", "seed": 3}}))
    assert np.array_equal(r1.a, r2.a)
