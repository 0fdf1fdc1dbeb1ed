"""Random-phase starts against brute force on a small set-up: remeshes that move
nothing to the out-band (band top held at the start's top, taper -> 1) reproduce the fixed grid
to the transfer's accuracy, so what the default band gets wrong for rough spectra is the
out-band, not the transfer (docs/science/random_starts.md, analysis/studies/random_phase_study.py)."""

import numpy as np
import pytest

from coarsen.engine import loop
from coarsen.config import parse_config
from coarsen.workflow.job import Engine
from coarsen.engine.outputs import output_times


class Rows(list):
    def on_output(self, state, row, spectrum):
        self.append(row)

    def after_output(self, *a):
        pass

    on_failure = on_finish = after_output


def _run(cfg):
    eng = Engine(cfg)
    st = eng.initial_state()
    times, spectra = output_times(0.0, cfg.time.t_end, 0.01, 40, 0)
    rows = Rows()
    loop.integrate(st, eng.constraint, times, spectra, handlers=[rows], remesher=eng.remesher)
    return rows, getattr(eng.remesher, "log", [])


LEGACY_BAND = {"kernel": "rattle", "kappa_top": 0.0, "beta_min": 4.0, "taper": 2.0}
"""The band these tests were measured on (the defaults before the late study's band)."""


def _cfg(dk, remesh=None):
    data = {"grid": {"kind": "uniform", "dk": dk, "k_max": 6.0},
            "initial": {"kind": "random_phase", "k_cut": 6.0, "seed": 3, "correlation": 1.0},
            "time": {"t0": 0.0, "t_end": 12.0, "h_omega": 0.1},  # the band's step: same step times
            "output": {"first": 0.01, "per_decade": 40, "spectra_per_decade": 0}}
    if remesh is not None:
        data["remesh"] = remesh if "follow" in remesh else {**LEGACY_BAND, **remesh}
    return parse_config(data)


def test_remeshes_that_move_nothing_out_equal_brute_force():
    """Correlated random phases on k <= 6 to t = 12, band top held at k_cut = 6 (follow = "kstar",
    beta = 100) and taper 1 + 1e-6 (so a remesh moves out only the top node, where the taper is
    0: 1.8e-4 of (A2)): four remeshes, and at the last outputs (the same step times: both step
    with h = 0.1 / 6^(5/2)) k* and the exact time average of P over the output interval agree with
    a fixed grid dk = 1/2000 to 5e-5 and 3e-3 (measured 2.9e-5 and 1.5e-3; the fixed grid's own
    change to dk = 1/4000: 8e-7 and 2.6e-4)."""
    held, log = _run(_cfg(0.005, {"t_first": 1.0, "ppd": 60.0, "follow": "kstar", "kernel": "rattle",
                                  "beta": 100.0, "taper": 1.0 + 1e-6}))
    assert len(log) >= 3 and all(i["share_out"] < 3e-4 and i["K"] == 6.0 for i in log)
    brute, _ = _run(_cfg(1 / 2000))
    for r, b in zip(held[-5:], brute[-5:]):
        assert abs(r["t"] - b["t"]) < 1e-9 * r["t"]
        assert abs(r["kstar"] / b["kstar"] - 1) < 5e-5
        assert abs(r["P_mean"] / b["P_mean"] - 1) < 3e-3


def _start(kind, seed, t_end=40.0, dk=0.005, remesh=None):
    """The small set-up of ``_cfg`` for another start: random phases of ``seed`` or uniform."""
    import json

    d = json.loads(_cfg(dk, remesh).canonical_json())
    d["time"]["t_end"] = t_end
    if kind == "uniform":
        d["initial"] = {"kind": "uniform", "k_cut": 6.0}
    else:
        d["initial"]["seed"] = seed
    return parse_config(d)


def test_outband_indicator_flags_the_rough_starts_whose_kstar_is_off():
    """The out-band check (coarsen.remesh.check) against brute force (fixed grid dk = 1/2000) on
    the small set-up to t = 40: random phases (seeds 1, 2) have max |projection| above
    OUTBAND_TOL and a default band k* off brute force by more than the tolerance too, within a
    factor 10 of the indicator (measured 6.1e-3 / 8.6e-3, 6.1e-3 / 1.3e-2); the uniform start
    stays far below the tolerance (1.8e-4) and so does its error (2.1e-4)."""
    from coarsen.remesh.check import OUTBAND_TOL, outband_indicator

    for kind, seed in (("random_phase", 1), ("random_phase", 2), ("uniform", None)):
        band, log = _run(_start(kind, seed, remesh={}))
        brute, _ = _run(_start(kind, seed, dk=1 / 2000))
        err = max(abs(r["kstar"] / b["kstar"] - 1) for r, b in zip(band, brute) if r["t"] >= 2)
        ind, _ = outband_indicator(log)
        if kind == "uniform":
            assert ind < 0.2 * OUTBAND_TOL and err < OUTBAND_TOL, (ind, err)
        else:
            assert ind > OUTBAND_TOL and err > OUTBAND_TOL, (seed, ind, err)
            assert 0.1 < err / ind < 10, (seed, ind, err)


def test_a_run_whose_outband_is_not_exact_says_so(tmp_path):
    """coarsen run's end: one warning line for a rough start (none for the uniform one), the
    same number in Run.outband_indicator, coarsen inspect and an ensemble's summary."""
    from coarsen import open_run
    from coarsen.workflow.ensemble import Ensemble, outband_warning, read_summary, run_ensemble
    from coarsen.workflow.inspection import describe
    from coarsen.workflow.job import run_to_file
    from coarsen.remesh.check import OUTBAND_TOL

    said = {}
    for kind in ("random_phase", "uniform"):
        lines = said[kind] = []
        out = tmp_path / f"{kind}.h5"
        run_to_file(_start(kind, 2, remesh={}), out, progress=False, warn=lines.append)
        run = open_run(out)
        ind = run.outband_indicator
        assert ind == float(np.max(np.abs(run.remeshes["projection"].values)))
        flagged = [x for x in lines if "out-band indicator" in x]
        assert len(flagged) == (1 if ind > OUTBAND_TOL else 0)
        assert f"indicator {ind:.1e}" in describe(out)
    assert len(said["random_phase"]) == 1 and said["random_phase"][0].startswith("coarsen: warning:")
    assert said["uniform"] == []
    ens = Ensemble(_start("random_phase", 1, t_end=8.0, remesh={}), (1, 2), tmp_path / "ens")
    run_ensemble(ens, workers=1)
    s = read_summary(ens.summary_path)
    per_run = [open_run(r.out).outband_indicator for r in ens.runs()]
    assert np.array_equal(s["outband_indicator"], per_run)
    message = outband_warning(ens.summary_path)
    n_above = sum(x > OUTBAND_TOL for x in per_run)
    assert (message is None) == (n_above == 0)
    if message is not None:
        assert f"in {n_above} of 2 seeds" in message


def test_an_out_band_series_too_short_stops_the_run_naming_the_setting():
    """The out-band's P-series is checked against the direct sum at every remesh: too few terms
    for the modes leaving (k^2 = 8 against P = -0.22 at t = 11.2 on the small uniform set-up:
    4 terms are 4e-9 short) stop the run with a message that names remesh.n_moments and the band
    top; the default 24 runs. A config refuses fewer than 17 terms before any work (the series
    converges like 4^-j); the guard is reached here by a band whose params were changed after
    the config was checked. (Before a held top stopped re-tapering its window, the k <= 3 flat
    start tripped this with the default, and with n_moments = 80 was flagged by the out-band
    check at 1.7e-2: test_a_band_whose_top_is_the_spectrums_own_top_hands_nothing_out.)"""
    from coarsen.errors import ConfigError, NumericalFailure

    with pytest.raises(ConfigError, match=r"remesh.n_moments = 4"):
        _start("uniform", None, t_end=12.0, remesh={"n_moments": 4})
    cfg = _start("uniform", None, t_end=12.0, remesh={})
    eng = Engine(cfg)
    st = eng.initial_state()
    object.__setattr__(eng.remesher.params, "n_moments", 4)
    times, spectra = output_times(0.0, cfg.time.t_end, 0.01, 40, 0)
    with pytest.raises(NumericalFailure, match=r"raise remesh.n_moments, now 4, or the band top K = "):
        loop.integrate(st, eng.constraint, times, spectra, handlers=[Rows()], remesher=eng.remesher)
    rows, log = _run(_start("uniform", None, t_end=12.0, remesh={}))
    assert rows[-1]["t"] == pytest.approx(12.0, rel=1e-3)
    assert len(log) >= 3, len(log)


def test_a_band_whose_top_is_the_spectrums_own_top_hands_nothing_out():
    """A flat start on k <= 3: beta k* is above the spectrum's top, so the band top stays at
    k_cut = 3 until t ~ 35. A top that does not move hands nothing out (before, every remesh
    tapered the same window [1.5, 3] again, moving (1 - f^2) of it out each time: indicator
    1.7e-2, k* off brute force by 0.5-1.7% at t = 3-1000); the run now matches a brute force
    (dk = 1/3200, h omega 0.1) to 1e-4 where it holds its top, and is not flagged."""
    from coarsen.remesh.check import OUTBAND_TOL, outband_indicator

    def cfg(dk, remesh=None, h_omega=0.35):
        data = {"grid": {"kind": "uniform", "dk": dk, "k_max": 3.0},
                "initial": {"kind": "uniform", "k_cut": 3.0},
                "time": {"t0": 0.0, "t_end": 30.0, "h_omega": h_omega},
                "output": {"first": 0.01, "per_decade": 40, "spectra_per_decade": 0}}
        if remesh is not None:
            data["remesh"] = remesh
        return parse_config(data)

    band, log = _run(cfg(0.0025, remesh=LEGACY_BAND, h_omega=0.1))  # the band's step then
    brute, _ = _run(cfg(1 / 3200, h_omega=0.1))
    assert len(log) >= 3 and all(x["K"] == pytest.approx(3.0) for x in log)
    ind, _ = outband_indicator(log)
    assert ind < 0.2 * OUTBAND_TOL and all(x["share_out"] < 1e-12 for x in log)
    err = max(abs(r["kstar"] / b["kstar"] - 1) for r, b in zip(band, brute) if r["t"] >= 2)
    assert err < 1e-4, err
