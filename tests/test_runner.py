"""The run loop's contract with the grid (``coarsen.engine.base.GridPolicy``): a fixed grid and the remeshing
band both satisfy it, the loop drives either through the same calls in the same order, and a
wrapper that offers nothing but those calls changes no result, bit for bit."""

import inspect

import numpy as np
import pytest

from coarsen import remesh

from coarsen.engine import loop
from coarsen.config import parse_config
from coarsen.engine.modes import initial
from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.outputs import output_times
from coarsen.engine.state import initial_state
from coarsen.engine.base import GridPolicy
from coarsen.engine.fixed import FixedGrid, step_size
from coarsen.workflow.problem import build_remesher
METHODS = ("next_remesh", "remesh", "energy", "kstar", "stepper_factory")
PER_OUTPUT = ["next_remesh", "energy", "kstar", "conserves_energy"]


class Recording:
    """Forwards the protocol's members, and nothing else, to ``inner``; records each call."""

    def __init__(self, inner):
        self.inner, self.calls = inner, []

    @property
    def conserves_energy(self):
        self.calls.append("conserves_energy")
        return self.inner.conserves_energy

    def next_remesh(self, state):
        self.calls.append("next_remesh")
        return self.inner.next_remesh(state)

    def remesh(self, state, constraint):
        self.calls.append("remesh")
        return self.inner.remesh(state, constraint)

    def energy(self, state):
        self.calls.append("energy")
        return self.inner.energy(state)

    def kstar(self, state):
        self.calls.append("kstar")
        return self.inner.kstar(state)

    def stepper_factory(self, grid, constraint):
        self.calls.append("stepper_factory")
        return self.inner.stepper_factory(grid, constraint)


class Rows(list):
    def on_output(self, state, row, spectrum):
        self.append(row)

    def after_output(self, state, index, remeshes):
        pass

    def on_failure(self, state, message):
        raise AssertionError(message)

    def on_finish(self, state):
        pass


def _fixed_grid_run(remesher):
    """n = 3/2 from t0 = 0.1, uniform start with consistent velocity, dk = 0.02, to t = 3."""
    c = Constraint(n=1.5)
    grid, t0 = ModeGrid.uniform(0.02, 15.0), 0.1
    a = initial.uniform(grid, 15.0)
    a, v = initial.project(grid, a, a * c.rate(t0) / (2 * c.value(t0)), c, t0)
    state = initial_state(grid, a, v, c, t0, step_size(grid, 0.35))
    times, spectra = output_times(t0, 3.0, t0, 20, 0)
    rows = Rows()
    state = loop.integrate(state, c, times, spectra, handlers=[rows], remesher=remesher)
    return rows, state


def _band():
    cfg = parse_config({"grid": {"kind": "uniform", "dk": 0.005, "k_max": 6.0},
                        "initial": {"kind": "uniform", "k_cut": 6.0},
                        "time": {"t0": 0.0, "t_end": 12.0}})
    return build_remesher(cfg, {"t_first": 1.0, "ppd": 60.0, "dk_max": 1 / 200, "beta": 8.0,
                                    "h_omega": 0.1, "kernel": "rattle", "kappa_top": 0.0,
                                    "beta_min": 4.0, "taper": 2.0})


def _band_run(wrap, per_decade=7):
    rem = _band()
    state = rem.initial_state(0.0, "rest")
    times, spectra = output_times(0.0, 12.0, 0.01, per_decade, 0)
    rows = Rows()
    used = wrap(rem)
    state = loop.integrate(state, rem.constraint, times, spectra, handlers=[rows], remesher=used)
    return rows, state, used


def test_fixed_grid_and_band_satisfy_the_protocol():
    """Both have every member of coarsen.engine.base.GridPolicy, with the protocol's parameters."""
    for impl in (FixedGrid(), _band()):
        assert isinstance(impl, GridPolicy)
        assert isinstance(impl.conserves_energy, bool)
        for name in METHODS:
            want = list(inspect.signature(getattr(GridPolicy, name)).parameters)[1:]
            have = list(inspect.signature(getattr(impl, name)).parameters)
            assert have == want, (type(impl).__name__, name)
    assert FixedGrid().next_remesh(None) == float("inf")
    with pytest.raises(RuntimeError):
        FixedGrid().remesh(None, None)


def _same_rows(a, b):
    assert len(a) == len(b) > 10
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for key in x:
            assert x[key] == y[key] or (np.isnan(x[key]) and np.isnan(y[key])), key


def test_runner_drives_fixed_grid_and_band_through_the_same_calls():
    """The loop calls, for either grid, stepper_factory once and then before each output
    next_remesh, energy, kstar and conserves_energy, plus remesh and a new stepper_factory at
    every remesh (between outputs: after a next_remesh, which is asked again; on an output's
    step: after its row); through the recording wrapper the rows and the final state are
    bit-identical to the plain run (the fixed grid's plain run: no remesher given, the
    default)."""
    plain_rows, plain_state = _fixed_grid_run(None)
    rec = Recording(FixedGrid())
    rows, state = _fixed_grid_run(rec)
    _same_rows(rows, plain_rows)
    assert np.array_equal(state.a, plain_state.a) and np.array_equal(state.v, plain_state.v)
    assert rec.calls == ["stepper_factory"] + PER_OUTPUT * len(rows)

    plain_rows, plain_state, rem = _band_run(lambda r: r)
    band_rows, band_state, brec = _band_run(Recording)
    _same_rows(band_rows, plain_rows)
    assert np.array_equal(band_state.grid.k, plain_state.grid.k)
    assert np.array_equal(band_state.a, plain_state.a) and np.array_equal(band_state.v, plain_state.v)
    n_remesh = brec.calls.count("remesh")
    assert n_remesh == len(rem.log) == len(brec.inner.log) >= 3
    # every remesh is followed by a stepper for the new grid; without them, the fixed grid's calls
    calls = " ".join(brec.calls)
    assert calls.count("remesh stepper_factory") == n_remesh
    between = calls.count("next_remesh remesh stepper_factory next_remesh")
    after_row = calls.count("conserves_energy remesh stepper_factory")
    assert between >= 1 and after_row >= 1 and between + after_row == n_remesh  # both kinds
    calls = calls.replace("next_remesh remesh stepper_factory ", "")
    calls = calls.replace(" remesh stepper_factory", "").split()
    assert calls == ["stepper_factory"] + PER_OUTPUT * len(band_rows)


def test_the_output_schedule_does_not_move_a_remesh():
    """The band remeshes at its own times and a run cut into more calls is the same run: with
    7, 20 and 50 outputs per decade the remeshes come at the same steps (times equal to 1e-13)
    and every output time the runs share has the same t, k*, energy and int P to 1e-12 and P to
    1e-9 (rounding: P is the difference of the sums that make it), but the last: t_end is
    reached by equal steps over the stretch since the previous output (``loop.land``), whose
    start the schedule sets, so the last row and the final state agree to the changed steps'
    error instead (k* to 1e-8, int P to 1e-7, measured 1.3e-8; a to 1e-7 of its scale). Before the remesher owned its times the
    first remesh came at the first output past 2 t_last (2.24 or 2.68 here); and before the
    band kernel carried its last multiplier across calls, k* differed by 4e-7."""
    runs = {pd: _band_run(lambda r: r, per_decade=pd) for pd in (7, 20, 50)}
    logs = {pd: rem.log for pd, (_, _, rem) in runs.items()}
    assert len(logs[20]) >= 3
    for pd in (7, 50):
        assert [x["n_modes"] for x in logs[pd]] == [x["n_modes"] for x in logs[20]]
        assert np.allclose([x["t"] for x in logs[pd]], [x["t"] for x in logs[20]], rtol=1e-13, atol=0)
    for a, b, shared in ((7, 20, 6), (20, 50, 25), (7, 50, 6)):
        pairs = [(x, y) for x in runs[a][0] for y in runs[b][0]
                 if abs(x["t"] - y["t"]) <= 1e-12 * max(y["t"], 1.0)]
        assert len(pairs) >= shared and pairs[-1][1]["t"] == pytest.approx(12.0, rel=1e-3)
        for i, (x, y) in enumerate(pairs):
            t = y["t"]
            last = i == len(pairs) - 1
            for key, rtol in (("t", 1e-13), ("kstar", 1e-8 if last else 1e-12),
                              ("energy", 1e-8 if last else 1e-12),
                              ("P_integral", 1e-7 if last else 1e-12), ("P", 1e-6 if last else 1e-9)):
                assert x[key] == pytest.approx(y[key], rel=rtol, abs=0, nan_ok=True), (a, b, t, key)
    fa, fb = runs[7][1], runs[50][1]
    scale = np.abs(fb.a).max()
    assert np.allclose(fa.a, fb.a, rtol=0, atol=1e-7 * scale)


def test_old_name_of_the_loop_warns_and_is_the_loop():
    """``loop.run`` was renamed ``loop.integrate`` (``coarsen.run`` is the user's call): the old
    name still resolves, to the same function, with a DeprecationWarning; other names do not."""
    import warnings

    from coarsen.engine import loop

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert loop.run is loop.integrate
    assert any(issubclass(w.category, DeprecationWarning) and "integrate" in str(w.message)
               for w in caught)
    with pytest.raises(AttributeError):
        loop.no_such_name  # noqa: B018
