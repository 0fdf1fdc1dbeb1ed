"""The run loop's contract with the grid (``runner.Remesher``): a fixed grid and the remeshing
band both satisfy it, the loop drives either through the same calls in the same order, and a
wrapper that offers nothing but those calls changes no result, bit for bit."""

import inspect

import numpy as np
import pytest

from coarsen import remesh, runner
from coarsen.config import parse_config
from coarsen.modes import initial
from coarsen.modes.constraint import Constraint
from coarsen.modes.grid import ModeGrid
from coarsen.schedule import output_times
from coarsen.stepper import initial_state, step_size

METHODS = ("due", "remesh", "energy", "kstar", "stepper_factory")
PER_OUTPUT = ["energy", "kstar", "conserves_energy", "due"]


class Recording:
    """Forwards the protocol's members, and nothing else, to ``inner``; records each call."""

    def __init__(self, inner):
        self.inner, self.calls = inner, []

    @property
    def conserves_energy(self):
        self.calls.append("conserves_energy")
        return self.inner.conserves_energy

    def due(self, state, row):
        self.calls.append("due")
        return self.inner.due(state, row)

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

    def after_output(self, state, index, remeshed):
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
    state = runner.run(state, c, times, spectra, handlers=[rows], remesher=remesher)
    return rows, state


def _band():
    cfg = parse_config({"grid": {"kind": "uniform", "dk": 0.005, "k_max": 6.0},
                        "initial": {"kind": "uniform", "k_cut": 6.0},
                        "time": {"t0": 0.0, "t_end": 12.0}})
    return remesh.from_config(cfg, {"t_first": 1.0, "ppd": 60.0, "dk_max": 1 / 200, "beta": 8.0})


def _band_run(wrap):
    rem = _band()
    state = rem.initial_state(0.0, "rest")
    times, spectra = output_times(0.0, 12.0, 0.01, 20, 0)
    rows = Rows()
    used = wrap(rem)
    state = runner.run(state, rem.constraint, times, spectra, handlers=[rows], remesher=used)
    return rows, state, used


def test_fixed_grid_and_band_satisfy_the_protocol():
    """Both have every member of runner.Remesher, with the protocol's parameters."""
    for impl in (runner.FixedGrid(), _band()):
        assert isinstance(impl, runner.Remesher)
        assert isinstance(impl.conserves_energy, bool)
        for name in METHODS:
            want = list(inspect.signature(getattr(runner.Remesher, name)).parameters)[1:]
            have = list(inspect.signature(getattr(impl, name)).parameters)
            assert have == want, (type(impl).__name__, name)
    assert not runner.FixedGrid().due(None, {})
    with pytest.raises(RuntimeError):
        runner.FixedGrid().remesh(None, None)


def _same_rows(a, b):
    assert len(a) == len(b) > 10
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for key in x:
            assert x[key] == y[key] or (np.isnan(x[key]) and np.isnan(y[key])), key


def test_runner_drives_fixed_grid_and_band_through_the_same_calls():
    """The loop calls, for either grid, stepper_factory once and then at each output energy,
    kstar, conserves_energy and (but at the last) due, plus remesh and a new stepper_factory
    when due; through the recording wrapper the rows and the final state are bit-identical to
    the plain run (the fixed grid's plain run: no remesher given, the default)."""
    plain_rows, plain_state = _fixed_grid_run(None)
    rec = Recording(runner.FixedGrid())
    rows, state = _fixed_grid_run(rec)
    _same_rows(rows, plain_rows)
    assert np.array_equal(state.a, plain_state.a) and np.array_equal(state.v, plain_state.v)
    assert rec.calls == ["stepper_factory"] + PER_OUTPUT * (len(rows) - 1) + PER_OUTPUT[:-1]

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
    calls = calls.replace(" remesh stepper_factory", "").split()
    assert calls == ["stepper_factory"] + PER_OUTPUT * (len(band_rows) - 1) + PER_OUTPUT[:-1]
