"""Tests of the first correction and of the impactor deceleration.

No result numbers are hard-coded: every expected value is another computation (another
resolution and truncation, the 2-D finite-difference solver of :mod:`fd2d_correction`, the
leading-order solver, the point-impactor limit, another quadrature route, an ODE integration)
or an analytic constant derived in the module docstrings.
"""

import math

import numpy as np
import pytest
from scipy import integrate

from coarsen.similarity import SimilarityError
from coarsen.similarity.correction import (
    CHECK_RESOLUTION,
    linear_solve,
    solve_correction,
)
from coarsen.similarity.leading import leading_fields
from coarsen.similarity.summary import correction_summary
from coarsen.similarity.deceleration import (
    bracket_routes,
    deceleration,
    deceleration_time,
    impactor_height,
    speed_lost,
)
from coarsen.reference.fd2d_correction import (
    solve_point_correction_fd,
    solve_sphere_correction_fd,
)

ALPHA = 1.408  # the example experiment of docs/model.md part C
RHO = 1000.0 / 7720.0


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.fixture(scope="module")
def sphere():
    lf = leading_fields(ALPHA)
    return lf, solve_correction(ALPHA, lf=lf)


@pytest.fixture(scope="module")
def point():
    return solve_correction(0.0)


# ---------------------------------------------------------------------------------------------
# convergence under refinement (more nodes per panel and per wavelength, longer wave zone)
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_sphere_correction_five_digits(sphere):
    _, c = sphere
    f = solve_correction(ALPHA, CHECK_RESOLUTION)
    assert f.n_nodes > 1.3 * c.n_nodes and f.L > c.L  # a genuinely different discretisation
    for key in ("xi_c1", "xi_m1", "H1_prime_c"):
        assert _rel(getattr(c, key), getattr(f, key)) < 1e-5, key


@pytest.mark.slow
def test_point_correction_five_digits(point):
    f = solve_correction(0.0, CHECK_RESOLUTION)
    for key in ("xi_m1", "H1_prime_c"):
        assert _rel(getattr(point, key), getattr(f, key)) < 1e-5, key
    assert math.isnan(point.xi_c1)


# ---------------------------------------------------------------------------------------------
# the correction operator's assembly, at m = 1, is the leading-order problem
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("alpha", [ALPHA, 0.0])
def test_general_m_assembly_reproduces_leading_order(alpha, sphere):
    lf = sphere[0] if alpha > 0 else leading_fields(0.0)
    n = lf.grid.n
    qd = -np.ones(len(lf.y)) if alpha > 0 else None  # disc data by quadrature, not closed form
    s, b, B3, B5, H, Hp = linear_solve(lf, np.zeros(n), qd, np.zeros(n), m=1.0, hc=lf.hc)
    assert abs(b - lf.result.H_prime_0) < 1e-9
    dH = np.max(np.abs(H - lf.H0))
    assert dH < 1e-9
    # A3 is read off the far tail, where H ~ A3 xi^-3 for xi up to L: H equal to dH lets A3
    # differ by up to ~dH L^3 (measured at alpha = 1.408: dH = 2.0e-11, |B3 - A3| = 2.0e-8,
    # dH L^3 = 1.3e-6 since the layer fix 058fe27; before it 1.1e-10, 1.9e-7, 6.6e-6; an earlier
    # NumPy/OpenBLAS gave < 1e-8 for both)
    assert abs(B3 - lf.A3) < max(1e-8, dH * lf.result.L ** 3)


# ---------------------------------------------------------------------------------------------
# independent check: 2-D finite differences (f0_zetazeta from the 2-D field, q in the
# non-divergence form, box Robin far field) converge at second order toward the BIE values
# ---------------------------------------------------------------------------------------------
def test_fd_point_wavefront_correction(point):
    coarse, fine = solve_point_correction_fd(scale=2.0), solve_point_correction_fd(scale=1.0)
    ref = point.xi_m1
    e2, e1 = coarse.xi_m1 - ref, fine.xi_m1 - ref
    assert 3.0 < e2 / e1 < 5.5, (e2, e1)
    rich = fine.xi_m1 + (fine.xi_m1 - coarse.xi_m1) / 3.0
    assert abs(rich - ref) < 0.1 * abs(e1), (rich, ref)


def test_fd_sphere_contact_and_wavefront_corrections(sphere):
    _, c = sphere
    coarse = solve_sphere_correction_fd(ALPHA, c.xi_c0, scale=2.0)
    fine = solve_sphere_correction_fd(ALPHA, c.xi_c0, scale=1.0)
    # the FD leading order sees the BIE contact radius as its contact radius (2nd order)
    assert 3.0 < coarse.slope_mismatch / fine.slope_mismatch < 5.0
    assert abs(fine.slope_mismatch) < 5e-3
    for key, lo in (("xi_c1", 1.8), ("xi_m1", 2.5)):
        ref = getattr(c, key)
        e2, e1 = getattr(coarse, key) - ref, getattr(fine, key) - ref
        assert lo < e2 / e1 < 5.0, (key, e2, e1)  # log singularity at contact: order 1.5-2
        assert abs(e1) < 0.07 * abs(ref), key
        rich = getattr(fine, key) + (getattr(fine, key) - getattr(coarse, key)) / 3.0
        assert abs(rich - ref) < 0.5 * abs(e1), (key, rich, ref)


def test_small_sphere_tends_to_point(point):
    # linear extrapolation in alpha of the sphere correction to alpha = 0 gives the point one
    a1, a2 = 0.02, 0.05
    c1, c2 = solve_correction(a1), solve_correction(a2)
    for key in ("xi_m1", "H1_prime_c"):
        v1, v2 = getattr(c1, key), getattr(c2, key)
        extrap = v1 - a1 * (v2 - v1) / (a2 - a1)
        assert abs(extrap - getattr(point, key)) < 2e-4 * max(1.0, abs(getattr(point, key))), key


# ---------------------------------------------------------------------------------------------
# deceleration
# ---------------------------------------------------------------------------------------------
def test_bracket_three_routes(sphere):
    lf, _ = sphere
    r = bracket_routes(lf)
    # integration by parts on another disc grid (no derivative) vs the formula
    assert _rel(r["parts"], r["direct"]) < 1e-9
    # far-field tail: B = (15/4) A3 (momentum balance + multipole closure); limited by the
    # absorbing layer and the truncation of the leading solve, not by the disc quadrature
    assert _rel(r["momentum"], r["direct"]) < 3e-4


def test_trajectory_is_newtons_law(sphere):
    lf, _ = sphere
    grav = 0.007
    d = deceleration(ALPHA, RHO, grav, lf=lf)
    B = d.B

    def rhs(t, y):  # z'' = force / mass = 2 pi t^(1/2) B / ((4/3) pi alpha^3 rho_s/rho) - g
        return [y[1], 2 * math.pi * math.sqrt(t) * B / (4 / 3 * math.pi * ALPHA ** 3 / RHO)
                - grav]

    ts = np.array([0.1, 0.5, 1.0, 2.0, 5.0])
    sol = integrate.solve_ivp(rhs, (0, ts[-1]), [ALPHA, -1.0], t_eval=ts, rtol=1e-11,
                              atol=1e-13)
    assert np.allclose(sol.y[0], impactor_height(ts, ALPHA, RHO, B, grav), rtol=0, atol=1e-8)
    assert np.allclose(sol.y[1] + 1, speed_lost(ts, ALPHA, RHO, B, grav), rtol=0, atol=1e-8)
    assert np.allclose(d.z(ts), impactor_height(ts, ALPHA, RHO, B, grav))
    # at t_dec the deceleration displacement equals the constant-speed one
    td = deceleration_time(ALPHA, RHO, B)
    assert td == pytest.approx(d.t_dec)
    assert 0.4 * ALPHA ** -3 * RHO * B * td ** 2.5 == pytest.approx(td, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# the summary used by `coarsen predict`
# ---------------------------------------------------------------------------------------------
def test_summary_sphere(sphere):
    lf, c = sphere
    s = correction_summary(ALPHA, RHO, 0.007, estimate_error=False)
    assert s["xi_c1"] == pytest.approx(c.xi_c1, rel=1e-12)
    assert s["xi_m1"] == pytest.approx(c.xi_m1, rel=1e-12)
    assert s["B"] == pytest.approx(bracket_routes(lf)["direct"], rel=1e-12)
    assert s["t_dec"] == pytest.approx(deceleration_time(ALPHA, RHO, s["B"]))
    assert s["speed_coefficient"] == pytest.approx(ALPHA ** -3 * RHO * s["B"])
    assert s["convergence"] is None
    t = np.array([0.1, 1.0])
    assert np.allclose(c.wavefront(t), c.xi_m0 * np.sqrt(t) + c.xi_m1 * t)


def test_summary_point_and_bad_input():
    s = correction_summary(0.0, RHO, 0.0, estimate_error=False)
    assert s["xi_c1"] is None and s["B"] is None and s["t_dec"] is None
    assert s["xi_m1"] > 0
    with pytest.raises(SimilarityError):
        correction_summary(-1.0, RHO, 0.0)
    with pytest.raises(SimilarityError):
        correction_summary(ALPHA, 0.0, 0.0)
    with pytest.raises(SimilarityError):
        correction_summary(ALPHA, RHO, -1.0)
    with pytest.raises(SimilarityError):
        deceleration(0.0, RHO, 0.0)


def test_forcing_q_is_a_divergence(sphere):
    # q = (1/xi)(xi H0 f0_xi)': its flux int q xi dxi over (0, inf) is [xi H0 f0_xi] = 0
    from coarsen.similarity.correction import forcing

    lf, _ = sphere
    q, qd, _ = forcing(lf)
    w, x, wy, y = lf.grid.weights, lf.x, lf.dgrid.weights, lf.y
    flux = w @ (q * x) + wy @ (qd * y)
    scale = w @ np.abs(q * x) + wy @ np.abs(qd * y)
    assert abs(flux) < 1e-5 * scale
