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
    radial_ring_kernel,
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


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # the rho -> xi cases
def test_radial_ring_kernel_is_the_first_mode_angle_integral():
    """k1(xi, rho) = (rho / 2pi) int_0^2pi cos t / sqrt(xi^2 + rho^2 - 2 xi rho cos t) dt, on
    both branches of its evaluation (m < 0.6 by the hypergeometric series, above by K and E)
    and close to the log singularity rho -> xi."""
    for xi, rho in ((0.3, 2.0), (1.0, 1.7), (1.0, 1.01), (2.0, 0.5), (1.0, 0.999), (0.05, 3.0)):
        ref = rho / (2 * np.pi) * integrate.quad(
            lambda t: np.cos(t) / np.sqrt(xi * xi + rho * rho - 2 * xi * rho * np.cos(t)),
            0.0, 2 * np.pi, points=[np.pi], limit=400, epsabs=1e-15, epsrel=1e-13)[0]
        assert radial_ring_kernel(xi, rho) == pytest.approx(ref, rel=1e-11, abs=1e-14), (xi, rho)


def test_radial_potential_is_the_derivative_of_the_potential():
    """The first-mode map applied to g' is d/dxi of the axisymmetric map applied to g (the
    identity the first correction uses to get f0_xi without differentiation): the half-space
    image f = (1 + xi^2)^(-1/2) of g = (1 + rho^2)^(-3/2), so df/dxi = -xi (1 + xi^2)^(-3/2)."""
    L = 30.0
    br = np.concatenate([[0.0], np.geomspace(1e-4, 0.25, 12), np.linspace(0.5, 4, 15),
                         np.geomspace(4.5, L, 12)])
    grid = PanelGrid(br, 16)
    x = grid.nodes[5::7]
    dg = -3.0 * grid.nodes * (1 + grid.nodes ** 2) ** -2.5
    fx = potential_matrix(grid, x, radial=True) @ dg
    fx += -3.0 * tail_potential(x, L, 4.0, radial=True)  # g' ~ -3 rho^-4 beyond L
    assert np.max(np.abs(fx + x * (1 + x ** 2) ** -1.5)) < 3e-5  # the rho^-6 tail term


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


def test_log_moments_at_a_panel_end_exact_to_high_degree():
    """At x = +-1 (the contact point is a panel end) the moments have closed forms; the graded
    rule left 7e-11 there. Up to degree 27 (p = 28), and continuous from outside."""
    M = log_moments([1.0, -1.0, 1.0 + 1e-6], 28)
    k = np.arange(1, 28)
    ref = np.concatenate([[2 * np.log(2) - 2], -2.0 / (k * (k + 1.0))])
    assert np.abs(M[0] - ref).max() < 1e-15
    assert np.abs(M[1] - ref * (-1.0) ** np.arange(28)).max() < 1e-15
    assert np.abs(M[2] - ref).max() < 1e-4  # M_k(1 + e) - M_k(1) = O(e log e)


def test_upwind_diff_matrix_is_the_derivative_and_its_layer_blocks_are_well_conditioned():
    """The absorbing layer's derivative (panels coupled from the right) is spectrally accurate on
    smooth data, and ``I - c D`` with the layer's ``c = h ppw / (8 pi)`` (1.2 panels per
    wavelength) is well conditioned on a panel at any p: the panel-wise derivative is nilpotent
    and the same block had condition number 4e8 at p = 28 (the similarity solve drifted with p)."""
    from coarsen.similarity.surface import panel_matrices
    from numpy.polynomial import legendre as npleg

    grid = PanelGrid(np.concatenate([[0.0], np.cumsum(np.linspace(0.2, 0.5, 9))]), 28)
    x = grid.nodes
    Du = grid.upwind_diff_matrix()
    assert np.abs(Du @ np.sin(3 * x) - 3 * np.cos(3 * x)).max() < 1e-10
    assert np.abs(Du @ np.exp(x) - grid.diff_matrix() @ np.exp(x)).max() < 1e-10
    c = 1.2 / (8 * np.pi)  # c / half of a layer panel
    for p in (16, 28, 32):
        _, w, Dref, _, Vinv = panel_matrices(p)
        eR = npleg.legvander(np.array([1.0]), p - 1)[0] @ Vinv
        block = np.eye(p) - c * (Dref - np.outer(eR / w, eR))  # a panel block of Du
        assert np.linalg.cond(block) < 100, p
    _, _, Dref, _, _ = panel_matrices(28)
    assert np.linalg.cond(np.eye(28) - c * Dref) > 1e7  # what the panel-wise one had
