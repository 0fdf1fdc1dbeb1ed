"""A fixed-grid run handed to a band: the frozen modes below its grid from the run's own start.

Why. A band continuing a fixed-grid run file (``[initial] kind = "continue"`` with a [remesh]
table) lays its first band on the fixed grid's state at t0, and needs the frozen modes below
that grid's lowest node for the rest of the run: by t = 1e100 the band's bottom is ~1e-40, and
k* there is set by the start's amplitude as k -> 0. Fitted on the lowest nodes
(``reservoir.flat``) that limit is only as good as the start is flat there; a random-phase start
a_k = cos phi(k) is not, and near a zero of cos phi(0) the fit misses a(0) by O(1). A fixed-grid
run started from a function of k (a uniform start, random phases with a correlation length) has
its exact start for every k, so the frozen modes are the "start" model of ``reservoir``:

    a_0 = scale a_raw(k), a_0' = scale v_raw(k) - beta k^3 a_0   (the fixed grid's projection at t0)
    a(k, t) = a_0 + a_0' (t - t0) - k^3 a_0 I2(t),   a'(k, t) = a_0' - k^3 a_0 I1(t)

with I1 = int_{t0}^t P (the run's ``P_integral`` at its end) and I2 = int_{t0}^t I1 (the
trapezoid rule over its outputs; I2 enters only as k^3 a_0 I2, below the band's ``frozen_tol``
where the model is used, so its quadrature error of the outputs' spacing does not show).
"""

from __future__ import annotations

import json

import numpy as np


def start_model(path, constraint):
    """For the fixed-grid run file ``path`` continued under ``constraint``: ``(start, model)``,
    the start function f(grid) -> (a_raw, v_raw) of the run and the frozen-mode model (the
    ``reservoir`` fields, kind "start") at the run's end; or None when the run's start is not a
    function of k that can be evaluated below its grid (a file, a continued run, node-by-node
    random phases), or the constraint law differs from the run's (then the state is rescaled
    at t0 and the fitted model of ``reservoir.flat`` applies)."""
    from coarsen import problem
    from coarsen.config import parse_stored
    from coarsen.io.runfile import read_record
    from coarsen.remesh import reservoir

    rec = read_record(path)
    src = parse_stored(json.loads(rec.config_json))
    ini = src.initial
    if src.remeshing or ini.kind not in ("uniform", "random_phase"):
        return None
    if ini.kind == "random_phase" and ini.correlation is None:
        return None
    if (src.constraint.n, src.constraint.c0) != (constraint.n, constraint.c0):
        return None
    t = np.asarray(rec.series["t"], float)
    I1 = np.asarray(rec.series["P_integral"], float)
    t0 = src.time.t0
    if t.size < 2 or abs(t[0] - t0) > 1e-12 * max(1.0, abs(t0)) or I1[0] != 0.0:
        return None  # the series must start at t0 for the integrals from t0
    src_constraint = problem.build_constraint(src)

    def start(grid):
        return problem.initial_spectrum(src, grid, src_constraint)

    grid = problem.build_grid(src)
    a_raw, v_raw = start(grid)
    scale, beta = reservoir.projection(grid, a_raw, v_raw, src_constraint, t0)
    model = reservoir.from_start(t0, scale, beta)
    model["res_I1"] = float(I1[-1])
    model["res_I2"] = float(np.sum(0.5 * (I1[1:] + I1[:-1]) * np.diff(t)))
    return start, model
