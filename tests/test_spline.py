"""The remesh transfer's cubic spline (coarsen.engine.spline) is scipy's CubicSpline to the bit:
the remeshed runs' numbers do not depend on which of the two computed them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from coarsen.engine.spline import NotAKnot, small_slopes, not_a_knot, slopes


def _nodes(rng, kind, n):
    if kind == "log":  # a band's ln k nodes
        return np.log(np.geomspace(1e-6, 20.0, n)) + rng.uniform(-1e-3, 1e-3, n) / n
    if kind == "jumps":  # spacing jumps by 500x: the elimination swaps rows
        return np.cumsum(rng.choice([0.01, 1.0, 5.0], n))
    return np.cumsum(rng.uniform(0.01, 1.0, n))


@pytest.mark.parametrize("kind", ["log", "jumps", "random"])
def test_not_a_knot_is_scipys_cubic_spline_bit_for_bit(kind):
    rng = np.random.default_rng(7)
    for n in (4, 5, 9, 57, 3001):
        x = _nodes(rng, kind, n)
        y = rng.normal(size=n) * 10.0 ** rng.uniform(-40, 40)
        x_new = np.concatenate([rng.uniform(x[0] - 1.0, x[-1] + 1.0, 400), x])
        want = CubicSpline(x, y)(x_new)
        got = not_a_knot(x, y, x_new)
        assert np.array_equal(got.view(np.int64), want.view(np.int64)), (kind, n)
        # the node slopes (scipy keeps all but the last as its linear coefficients)
        assert np.array_equal(slopes(x, y)[:-1].view(np.int64),
                              CubicSpline(x, y).c[2].view(np.int64))


def test_jumps_do_swap_rows():
    # the row interchange of the elimination is exercised (a diagonal smaller than the
    # sub-diagonal below it appears during the forward sweep)
    x = _nodes(np.random.default_rng(7), "jumps", 57)
    dx = np.diff(x)
    d = np.concatenate(([dx[1]], 2 * (dx[:-1] + dx[1:]), [dx[-2]]))
    du = np.concatenate(([x[2] - x[0]], dx[:-1]))
    dl = np.concatenate((dx[1:-1], [x[-1] - x[-3]]))
    swapped = False
    for i in range(x.size - 1):
        if abs(d[i]) < abs(dl[i]):
            swapped = True
            break
        d[i + 1] -= dl[i] / d[i] * du[i]
    assert swapped


@pytest.mark.parametrize("kind", ["log", "jumps", "random"])
def test_small_spline_is_scipys_cubic_spline_and_its_derivative_to_rounding(kind):
    rng = np.random.default_rng(11)
    for n in (4, 5, 9, 23, 57):
        x = _nodes(rng, kind, n)
        y = rng.normal(size=n)
        x_new = np.concatenate([rng.uniform(x[0] - 1.0, x[-1] + 1.0, 400), x])
        ref = CubicSpline(x, y)
        got = NotAKnot(x, y)
        scale = np.max(np.abs(ref(x_new))) + 1.0
        assert np.max(np.abs(got(x_new) - ref(x_new))) < 1e-11 * scale, (kind, n)
        dscale = np.max(np.abs(ref(x_new, 1))) + 1.0
        assert np.max(np.abs(got(x_new, 1) - ref(x_new, 1))) < 1e-11 * dscale, (kind, n)
        assert np.allclose(small_slopes(x, y), slopes(x, y), rtol=1e-11, atol=1e-11 * dscale)


def test_small_spline_refuses_what_it_cannot_fit():
    with pytest.raises(ValueError, match="3 nodes"):
        NotAKnot([0.0, 1.0, 2.0], [1.0, 2.0, 0.0])
    with pytest.raises(ValueError, match="nu = 2"):
        NotAKnot([0.0, 1.0, 2.0, 3.0], [1.0, 2.0, 0.0, 1.0])(0.5, 2)
