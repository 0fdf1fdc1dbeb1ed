"""Unit tests of the ring-kernel surface operators (coarsen.similarity.surface)."""

import numpy as np
import pytest
from scipy import integrate

from coarsen.similarity.surface import (
    PanelGrid,
    disc_potential,
    disc_potential_combo,
    log_moments,
    potential_matrix,
    ring_kernel,
    tail_potential,
)


def test_potential_matrix_matches_adaptive_quadrature():
    grid = PanelGrid(np.linspace(0.0, 6.0, 25), 16)
    g = lambda r: np.exp(-r ** 2) * np.cos(3 * r)  # noqa: E731
    targets = np.array([0.7, 2.0, grid.breaks[3], grid.nodes[40]])  # off-node, break, node
    f = potential_matrix(grid, targets) @ g(grid.nodes)
    for t, val in zip(targets, f):
        ref = integrate.quad(lambda r: ring_kernel(t, r) * g(r), 0, 6, points=[t], limit=400,
                             epsabs=1e-14, epsrel=1e-13)[0]
        assert val == pytest.approx(ref, abs=1e-11)


def test_half_space_point_source_image():
    # f = (xi^2 + (1 - zeta)^2)^(-1/2) is harmonic below the source at zeta = 1:
    # df/dzeta on zeta = 0 is (1 + xi^2)^(-3/2), so N[(1 + rho^2)^(-3/2)] = (1 + xi^2)^(-1/2)
    L = 30.0
    # panels graded toward the origin (as the solver does: the log split of the kernel needs
    # comparable source and target radii on a panel)
    br = np.concatenate([[0.0], np.geomspace(1e-4, 0.25, 12), np.linspace(0.5, 4, 15),
                         np.geomspace(4.5, L, 12)])
    grid = PanelGrid(br, 16)
    x = grid.nodes[::7]
    f = potential_matrix(grid, x) @ (1 + grid.nodes ** 2) ** -1.5
    f += tail_potential(x, L, 3.0)  # (1 + rho^2)^(-3/2) ~ rho^-3 beyond L
    assert np.max(np.abs(f - (1 + x ** 2) ** -0.5)) < 3e-5  # limited by the rho^-5 tail term


def test_disc_potential_closed_forms():
    c = 1.3
    br = np.concatenate([[0.0], np.geomspace(1e-4, 0.5 * c, 14)[:-1],
                         c - 0.5 * c * 2.0 ** -np.arange(0, 30), [c]])
    grid = PanelGrid(br, 16)
    x = np.array([0.2, 0.9, 1.5, 3.0])
    f = potential_matrix(grid, x) @ np.ones(grid.n)
    assert np.max(np.abs(f - disc_potential(x, c))) < 1e-11
    xo = np.array([1.5, 3.0])
    h = 1e-5
    d = (disc_potential(xo + h, c) - disc_potential(xo - h, c)) / (2 * h)
    assert np.allclose(disc_potential(xo, c) - xo * d, disc_potential_combo(xo, c), atol=1e-8)


@pytest.mark.parametrize("x", [0.3, -0.97, 1.0, 1.2, -2.5])
def test_log_moments(x):
    M = log_moments([x], 8)[0]
    for k in (0, 3, 7):
        P = np.polynomial.legendre.Legendre.basis(k)
        ref = integrate.quad(lambda t: P(t) * np.log(abs(x - t)), -1, 1,
                             points=[x] if abs(x) < 1 else None, limit=200)[0]
        assert M[k] == pytest.approx(ref, abs=1e-10)
