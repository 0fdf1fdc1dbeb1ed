"""A fixed-grid run handed to the default band (initial.kind = "continue" with a [remesh] table):
the state carried over, the frozen modes below the grid from the run's own start, and the late
law it then follows."""

import copy

import numpy as np
import pytest

from coarsen.config import parse_config
from coarsen.io.runfile import read_record, read_series, read_spectra, restore_state
from coarsen.workflow.job import run_to_file
from coarsen.engine.modes.constraint import Constraint
from coarsen.remesh import reservoir
from coarsen.workflow.problem import start_model

# random phases with correlation 1 on k <= 6, at rest; seed 2 has cos phi(0) = 0.003, so its
# frozen amplitude a(k -> 0) is far from the value at the grid's lowest nodes
START = {"grid": {"kind": "uniform", "dk": 1 / 400, "k_max": 6.0},
         "initial": {"kind": "random_phase", "k_cut": 6.0, "seed": 2, "correlation": 1.0},
         "time": {"t0": 0.0, "t_end": 4.0, "h_omega": 0.35},
         "output": {"first": 0.01, "per_decade": 20, "spectra_per_decade": 1}}
T_END = 1e20


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("handover")
    fixed = d / "fixed.h5"
    run_to_file(parse_config(START), fixed, progress=False)
    band = copy.deepcopy(START)
    band["remesh"] = {}
    band["time"]["t_end"] = T_END
    run_to_file(parse_config(band), d / "default.h5", progress=False)
    handed = copy.deepcopy(band)
    handed["initial"] = {"kind": "continue", "file": str(fixed), "velocity": "keep"}
    handed["time"]["t0"] = float(read_series(fixed)["t"][-1])
    run_to_file(parse_config(handed), d / "handed.h5", progress=False)
    return d


def test_handover_keeps_constraint_energy_and_kstar(runs):
    """At the hand-over (t = 4, the fixed grid and the band agree there to the band's transfer
    error): the band is on (A2) and its rate to rounding (1e-12), its total energy within 2e-4
    of the fixed grid's (a remesh of the same run moves it by 1e-4 to 2e-4: the interpolation
    onto the band's nodes), k* within 1e-4."""
    fixed, handed = read_series(runs / "fixed.h5"), read_series(runs / "handed.h5")
    assert handed["t"][0] == pytest.approx(fixed["t"][-1], rel=1e-12)
    assert np.max(np.abs(handed["constraint_residual"][:5])) < 1e-12
    assert np.max(np.abs(handed["constraint_rate_residual"][:5])) < 1e-12
    assert abs(handed["energy"][0] / fixed["energy"][-1] - 1) < 2e-4
    assert abs(handed["kstar"][0] / fixed["kstar"][-1] - 1) < 1e-4


def test_frozen_model_is_the_fixed_runs_own_start(runs):
    """The frozen-mode model of the hand-over (``handover.start_model``) evaluated at the fixed
    grid's lowest nodes at t = 4 reproduces the fixed grid's state there (a to 1e-8, a' to 2e-5:
    the model's neglected O(k^5 t^2)); the fit on those nodes (``reservoir.flat``, the only
    model before) misses the k -> 0 amplitude by more than 30% for this start."""
    st = restore_state(read_record(runs / "fixed.h5").checkpoint)
    f, model = start_model(runs / "fixed.h5", Constraint(n=0.0, c0=1.0))
    k = st.grid.k[:2]
    a, v = reservoir.evaluate(model, k, st.t, f)
    assert np.max(np.abs(a / st.a[:2] - 1)) < 1e-8
    assert np.max(np.abs(v / st.v[:2] - 1)) < 2e-5
    a_lim = reservoir.start_values(model, np.array([1e-30]), f)[0][0]
    assert abs(reservoir.flat(st, st.t)["res_a0"] / a_lim - 1) > 0.3


def test_handed_run_follows_the_default_band_to_late_times(runs):
    """To t = 1e20 the handed run and the band run from t = 0 keep the same frozen amplitude
    (the lowest node's |a|, which sets the law's constant c) within 5e-3 and k* t^(2/5) within
    2e-3 at 1e10 and 1e20 (their difference is the default band's early error on this rough
    start, which the hand-over at t = 4 only partly removes)."""
    d, h = read_series(runs / "default.h5"), read_series(runs / "handed.h5")
    ad = abs(read_spectra(runs / "default.h5")[-1]["a"][0])
    ah = abs(read_spectra(runs / "handed.h5")[-1]["a"][0])
    assert abs(ah / ad - 1) < 5e-3
    for tc in (1e10, T_END):
        i, j = (int(np.argmin(np.abs(np.log(np.maximum(s["t"], 1e-300) / tc)))) for s in (d, h))
        assert d["t"][i] == pytest.approx(tc, rel=1e-3) and h["t"][j] == pytest.approx(tc, rel=1e-3)
        assert abs(h["kstar"][j] / d["kstar"][i] - 1) < 2e-3


def test_other_law_falls_back_to_the_fitted_model_at_rest(runs):
    """Continued under another law (c0 = 4: the state is rescaled at t0, so the start's
    projection no longer applies) the frozen modes are fitted on the lowest nodes, and for a run
    started at rest with their k -> 0 velocity exactly 0 (``coarsen.workflow.problem.started_at_rest``); a
    fitted one is not 0, and over a long run acts as a drift V0 t."""
    from coarsen.workflow.problem import build_remesher as from_config, started_at_rest
    data = copy.deepcopy(START)
    data["remesh"] = {}
    data["time"].update(t0=float(read_series(runs / "fixed.h5")["t"][-1]), t_end=T_END)
    data["initial"] = {"kind": "continue", "file": str(runs / "fixed.h5"), "velocity": "keep"}
    data["constraint"] = {"c0": 4.0}
    cfg = parse_config(data)
    assert started_at_rest(runs / "fixed.h5")
    assert start_model(runs / "fixed.h5", Constraint(n=0.0, c0=4.0)) is None
    rem = from_config(cfg)
    st = rem.initial_state(cfg.time.t0, cfg.initial.velocity)
    assert st.res_kind == 1 and st.res_v0 == 0.0
    fitted = reservoir.flat(restore_state(read_record(runs / "fixed.h5").checkpoint), cfg.time.t0)
    assert fitted["res_v0"] != 0.0
