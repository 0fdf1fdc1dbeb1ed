"""Kernel variants (trigonometric and composed RATTLE): constraint, convergence order, agreement."""

import numpy as np
import pytest

from coarsen.engine import diagnostics as dg
from coarsen.engine.kernels import rattle, trig
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeArrays, ModeGrid
from coarsen.reference.kernels import compose_rattle as compose, trig_extra

VARIANTS = {
    "trig": (trig.advance, 2),
    "trig_filtered": (trig_extra.advance_filtered, 2),
    "trig_ref": (trig_extra.advance_ref, 2),
    "trig_composed": (trig.advance_composed, 4),
    "suzuki": (compose.advance, 4),
    "yoshida": (compose.advance_yoshida, 4),
}


def _problem(n):
    grid = ModeGrid.uniform(0.05, 5.0)
    con = Constraint(n=n)
    t0 = 0.0 if n == 0 else 0.1
    a = initial.uniform(grid, 5.0)
    v = np.zeros_like(a) if n == 0 else a * con.rate(t0) / (2 * con.value(t0))
    a, v = initial.project(grid, a, v, con, t0)
    return grid, con, t0, a, v


def _run(kernel, grid, con, t0, a, v, t1, nsteps, chunks=1):
    c = ModeArrays.of(grid)
    a = a.copy()
    v = v.copy()
    h = (t1 - t0) / nsteps
    P = dg.multiplier_index_reduced(grid, a, v, con, t0)
    out = np.zeros(rattle.N_OUT)
    per = nsteps // chunks
    done = 0
    while done < nsteps:
        m = min(per, nsteps - done)
        kernel(a, v, c.k3, c.k5, c.q2, c.q5, h, t0 + done * h, m, con.c0, con.n, P, out)
        assert out[0] == 0 and out[1] == m
        P = out[2]
        done += m
    return a, v, out


@pytest.mark.parametrize("name", list(VARIANTS))
@pytest.mark.parametrize("n", [0.0, 1.5])
def test_constraint_to_rounding(name, n):
    kernel = VARIANTS[name][0]
    grid, con, t0, a, v = _problem(n)
    t1 = t0 + 1.0
    # a large step (h omega_max = 0.7; at 1.0 Yoshida, whose middle substep is then 1.7 h,
    # finds no real multiplier on the n = 0 start)
    # and an awkward count of calls
    nsteps = int(np.ceil((t1 - t0) * grid.k_max ** 2.5 / 0.7))
    a, v, out = _run(kernel, grid, con, t0, a, v, t1, nsteps, chunks=3)
    assert dg.constraint_residual(grid, a, con.value(t1)) < 1e-12
    assert dg.constraint_rate_residual(grid, a, v, con.rate(t1)) < 1e-12


@pytest.mark.parametrize("name", list(VARIANTS))
def test_convergence_order(name):
    kernel, order = VARIANTS[name]
    grid, con, t0, a0, v0 = _problem(1.5)
    t1 = t0 + 0.5
    ref, _, _ = _run(compose.advance, grid, con, t0, a0, v0, t1, 8000)
    base = int(np.ceil((t1 - t0) * grid.k_max ** 2.5 / 0.4))
    errs = []
    for m in (1, 2, 4):
        a, _, _ = _run(kernel, grid, con, t0, a0, v0, t1, base * m)
        errs.append(np.linalg.norm(a - ref) / np.linalg.norm(ref))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    if name == "trig_ref":
        # P_ref is refreshed every REFRESH steps, i.e. over a time that shrinks with h, so the
        # split part of the force shrinks too: at least second order, here about third
        assert np.all(rates > order - 0.35), (errs, rates)
    else:
        assert np.all(np.abs(rates - order) < 0.35), (errs, rates)


@pytest.mark.parametrize("name", list(VARIANTS))
def test_agrees_with_rattle_at_small_h(name):
    kernel = VARIANTS[name][0]
    grid, con, t0, a0, v0 = _problem(0.0)
    t1 = 0.5
    nsteps = int(np.ceil(t1 * grid.k_max ** 2.5 / 0.01))
    a_r, v_r, out_r = _run(rattle.advance, grid, con, t0, a0, v0, t1, nsteps)
    a, v, out = _run(kernel, grid, con, t0, a0, v0, t1, nsteps)
    assert np.linalg.norm(a - a_r) / np.linalg.norm(a_r) < 1e-4
    assert abs(dg.dominant_wavenumber(grid.k, a) / dg.dominant_wavenumber(grid.k, a_r) - 1) < 1e-5
    assert abs(out[2] / out_r[2] - 1) < 1e-3


def test_band_composition_without_outband_is_trig_composed():
    """The band's Suzuki composition (coarsen/reference/kernels/band_trig_comp.py, an entry of the
    work-precision) with no out-band takes the steps of trig.advance_composed, an independent
    implementation."""
    from coarsen.reference.kernels import band_trig_comp
    from coarsen import remesh as R
    from coarsen.engine.state import initial_state
    grid, con, t0, a0, v0 = _problem(1.5)
    h = 0.7 / grid.k_max ** 2.5
    a, v, _ = _run(trig.advance_composed, grid, con, t0, a0, v0, t0 + 300 * h, 300)
    s1 = initial_state(grid, a0, v0, con, t0, h)
    st = R.BandState(grid, a0.copy(), v0.copy(), t0, h, 0, s1.P, 0.0, s1.energy0, Pbar=s1.P)
    band_trig_comp.stepper(grid, con).advance(st, 300)
    assert np.allclose(st.a, a, rtol=0, atol=1e-13 * np.abs(a).max())
    assert np.allclose(st.v, v, rtol=0, atol=1e-12 * np.abs(v).max())
