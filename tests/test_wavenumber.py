"""The robust dominant wavenumber (coarsen.engine.wavenumber, series kstar_robust): equal to k* where
one lobe dominates, continuous where two lobes trade places, convergent under refinement."""

import numpy as np
import pytest

from coarsen.workflow import problem

from coarsen.engine import loop
from coarsen.config import parse_config
from coarsen.engine.diagnostics import dominant_wavenumber
from coarsen.engine.outputs import output_times
from coarsen.engine.wavenumber import BLEND, robust_wavenumber


def two_lobes(k, s, k1=1.0, k2=1.6, width=0.08):
    """|a| with two lobes separated by a zero, heights 1 + s and 1 - s."""
    g = lambda kc: np.exp(-0.5 * ((k - kc) / width) ** 2)  # noqa: E731
    return (1 + s) * g(k1) - (1 - s) * g(k2)


def test_no_jump_when_two_peaks_cross():
    """Heights of two lobes swept through each other: argmax jumps by ln(1.6) = 0.47 between two
    neighbouring sweep values, the robust wavenumber moves by a step that halves when the sweep
    step halves (continuous), and away from the crossing (one lobe lower by more than BLEND) it is
    argmax to 1e-9."""
    k = np.linspace(0.3, 2.5, 2201)
    steps = {}
    for n in (401, 801, 1601):
        s = np.linspace(-0.3, 0.3, n)
        kr = np.array([robust_wavenumber(k, two_lobes(k, x)) for x in s])
        ka = np.array([dominant_wavenumber(k, two_lobes(k, x)) for x in s])
        assert np.max(np.abs(np.diff(np.log(ka)))) > 0.4
        steps[n] = np.max(np.abs(np.diff(np.log(kr))))
        far = (1 - np.abs(s)) / (1 + np.abs(s)) < 1 - BLEND - 0.01
        assert np.allclose(kr[far], ka[far], rtol=1e-9)
        assert np.all(np.diff(kr) <= 1e-12)  # monotone from the k2 lobe to the k1 lobe
    assert steps[401] < 0.05
    assert 1.7 < steps[401] / steps[801] < 2.3 and 1.7 < steps[801] / steps[1601] < 2.3


def test_shoulder_enters_with_zero_weight():
    """A lobe born at a shoulder of the tallest one (a max-min pair appearing) does not move the
    estimate: its prominence is zero at birth."""
    k = np.linspace(0.5, 2.0, 3001)
    base = np.exp(-0.5 * ((k - 1.0) / 0.15) ** 2)
    vals = []
    for eps in np.linspace(0.0, 0.02, 41):  # a bump on the right flank grows into a local max
        bump = (0.3 + eps) * np.exp(-0.5 * ((k - 1.25) / 0.03) ** 2)
        vals.append(robust_wavenumber(k, base + bump))
    assert np.max(np.abs(np.diff(np.log(vals)))) < 1e-3


def _run(cfg, t):
    """kstar and kstar_robust rows of cfg at the outputs up to t."""
    class Rows(list):
        def on_output(self, state, row, spectrum):
            self.append(row)

        def after_output(self, *a):
            pass

        on_failure = on_finish = after_output

    state = problem.build_state(cfg)
    times, spectra = output_times(0.0, t, 0.01, 20, 0)
    rows = Rows()
    loop.integrate(state, problem.build_constraint(cfg), times, spectra, handlers=[rows])
    return rows


def _cfg(dk, t_end, **initial):
    return parse_config({"grid": {"dk": dk, "k_max": 6.0},
                         "initial": {"k_cut": 6.0, **initial},
                         "time": {"t0": 0.0, "t_end": t_end}})


def test_equals_kstar_on_the_uniform_start():
    """On the uniform start one lobe dominates at every output t >= 1 (the next one is below
    0.72 of it), so kstar_robust is the run's k* to rounding (far inside the error bar 2e-4)."""
    rows = _run(_cfg(0.01, 20.0), 20.0)
    late = [r for r in rows if r["t"] >= 1.0]
    rel = max(abs(r["kstar_robust"] / r["kstar"] - 1) for r in late)
    assert rel < 1e-12


def test_converges_under_refinement():
    """Random phases (correlation 1, seed 1) on k <= 6 at t = 3, where two lobes share the weight
    (kstar_robust is 16% above k*), on fixed grids dk = 1/50 ... 1/400: successive differences
    fall by more than 2x per halving of dk (measured 4.9x, 6.3x: the run's own convergence)."""
    ini = {"kind": "random_phase", "seed": 1, "correlation": 1.0}
    rows = [_run(_cfg(dk, 3.0, **ini), 3.0)[-1] for dk in (1 / 50, 1 / 100, 1 / 200, 1 / 400)]
    vals = [r["kstar_robust"] for r in rows]
    assert rows[-1]["kstar_robust"] > 1.1 * rows[-1]["kstar"]
    d = np.abs(np.diff(vals))
    assert d[1] < d[0] / 2 and d[2] < d[1] / 2


def test_spline_peak_is_the_maximum_of_scipys_not_a_knot_spline():
    """diagnostics.spline_peak against scipy.interpolate.CubicSpline (its default not-a-knot
    spline, maximised by its derivative's roots) on random non-uniform peaks: the same maximum
    to rounding, and None only where that spline has no maximum next to the node."""
    from scipy.interpolate import CubicSpline

    from coarsen.engine.diagnostics import spline_peak

    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(300):
        n = int(rng.integers(4, 10))
        x = np.cumsum(rng.uniform(0.2, 1.0, n))
        y = rng.random(n)
        i = int(np.argmax(y))
        lo, hi = max(0, i - 4), min(n, i + 5)  # the 2 half + 1 nodes around i
        if hi - lo < 4:
            continue
        cs = CubicSpline(x[lo:hi], y[lo:hi])
        left, right = x[max(i - 1, 0)], x[min(i + 1, n - 1)]
        roots = [r for r in cs.derivative().roots(extrapolate=False)
                 if left <= r <= right and cs(r, 2) <= 0]
        got = spline_peak(x, y, i, half=4)
        if not roots:
            assert got is None
            continue
        best = max(roots, key=lambda r: float(cs(r)))
        assert got[0] == pytest.approx(best, rel=1e-12, abs=1e-12)
        assert got[1] == pytest.approx(float(cs(best)), rel=1e-12)
        compared += 1
    assert compared > 150


def test_robust_wavenumber_refuses_weights_it_cannot_form():
    k = np.linspace(0.1, 10.0, 200)
    a = np.exp(-(k - 3.0) ** 2)
    for bad in ({"blend": 0.0}, {"blend": 1.0}, {"dip": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            robust_wavenumber(k, a, **bad)
    # a blend so wide that zero-height nodes count as lobes: they carry no weight
    a[:50] = 0.0
    assert robust_wavenumber(k, a, blend=0.99) == pytest.approx(3.0, abs=1e-3)
