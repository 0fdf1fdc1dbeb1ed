"""Random-phase starts against brute force on a small set-up (issue 17): remeshes that move
nothing to the out-band (band top held at the start's top, taper -> 1) reproduce the fixed grid
to the transfer's accuracy, so what the default band gets wrong for rough spectra is the
out-band, not the transfer (README "Random initial wrinkles", analysis/random_phase_study.py)."""

import numpy as np

from coarsen import runner
from coarsen.config import parse_config
from coarsen.job import Engine
from coarsen.schedule import output_times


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
    runner.run(st, eng.constraint, times, spectra, handlers=[rows], remesher=eng.remesher)
    return rows, getattr(eng.remesher, "log", [])


def _cfg(dk, remesh=None):
    data = {"grid": {"kind": "uniform", "dk": dk, "k_max": 6.0},
            "initial": {"kind": "random_phase", "k_cut": 6.0, "seed": 3, "correlation": 1.0},
            "time": {"t0": 0.0, "t_end": 12.0, "h_omega": 0.1},  # the band's step: same step times
            "output": {"first": 0.01, "per_decade": 40, "spectra_per_decade": 0}}
    if remesh is not None:
        data["remesh"] = remesh
    return parse_config(data)


def test_remeshes_that_move_nothing_out_equal_brute_force():
    """Correlated random phases on k <= 6 to t = 12, band top held at k_cut = 6 (follow = "kstar",
    beta = 100) and taper 1 + 1e-6 (so a remesh moves out only the top node, where the taper is
    0: 1.8e-4 of (A2)): four remeshes, and at the last outputs (the same step times: both step
    with h = 0.1 / 6^(5/2)) k* and the exact time average of P over the output interval agree with
    a fixed grid dk = 1/2000 to 5e-5 and 3e-3 (measured 2.9e-5 and 1.5e-3; the fixed grid's own
    change to dk = 1/4000: 8e-7 and 2.6e-4)."""
    held, log = _run(_cfg(0.005, {"t_first": 1.0, "ppd": 60.0, "dk_max": 1 / 200, "follow": "kstar",
                                  "beta": 100.0, "taper": 1.0 + 1e-6}))
    assert len(log) >= 3 and all(i["share_out"] < 3e-4 and i["K"] == 6.0 for i in log)
    brute, _ = _run(_cfg(1 / 2000))
    for r, b in zip(held[-5:], brute[-5:]):
        assert abs(r["t"] - b["t"]) < 1e-9 * r["t"]
        assert abs(r["kstar"] / b["kstar"] - 1) < 5e-5
        assert abs(r["P_mean"] / b["P_mean"] - 1) < 3e-3
