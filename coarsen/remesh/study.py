"""The remeshing study's driver: the paper set-up with remeshing, outside the run loop and
without files (analysis/studies/remesh_study.py; the tests' brute-force comparisons).

It steps a band from output to output itself, records a row at each and remeshes at the
band's own times (``Remesher.next_remesh``, between outputs or right after one, as the run
loop does), with the same Remesher, stepper and target as a ``coarsen run``; rows also carry the wall and
process (CPU) time, so the study can measure cost per decade.
"""

from __future__ import annotations

import time

import numpy as np

from coarsen import diagnostics
from coarsen.modes.constraint import Constraint
from coarsen.remesh.params import RemeshParams
from coarsen.remesh.remesher import Remesher
from coarsen.remesh.state import initial_band_state, kstar_refined, total_energy
from coarsen.remesh.stepper import BandStepper, EffectiveConstraint
from coarsen.runner import remeshes_before


def run(params: RemeshParams, t_end: float, n: float = 0.0, t0: float | None = None,
        per_decade: int = 200, t_first_out: float = 1e-2, extra_times=(), callback=None,
        spectra_at=()) -> dict:
    """Integrate the paper set-up with remeshing from t0 to t_end. Returns a dict of arrays:
    t, P, Pbar, kstar, n_modes, wall, cpu (process seconds), energy (total, n = 0), residual,
    and ``remesh`` (infos), ``spectra`` {t: (k, a, v)} at the requested times."""
    from coarsen.schedule import log_times
    constraint = Constraint(n=n)
    if t0 is None:
        t0 = 0.0 if n == 0 else 0.01
    state = initial_band_state(params, constraint, t0, velocity="rest" if n == 0 else "consistent")
    rem = Remesher(params)
    ts = log_times(max(t_first_out, t0 * 1.0001), t_end, per_decade)
    ts = np.unique(np.concatenate((ts, [x for x in extra_times if t0 < x <= t_end],
                                   [x for x in spectra_at if t0 < x <= t_end])))
    stepper = BandStepper(state.grid, constraint, params.kernel)
    eff = EffectiveConstraint(constraint)
    rows = []
    spectra = {}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    def make_stepper(grid, con):
        return BandStepper(grid, con, params.kernel)

    for i, tt in enumerate(ts):
        state, stepper, nst, remesh_after = remeshes_before(state, tt, ts[-1], stepper, rem,
                                                            constraint, make_stepper, [])
        stepper.advance(state, nst)
        eff.bind(state)
        res = diagnostics.constraint_residual(state.grid, state.a, eff.value(state.t)) * \
            eff.value(state.t) / constraint.value(state.t)
        E = total_energy(state)
        rows.append((state.t, state.P, state.Pbar, kstar_refined(state.grid.k, state.a),
                     state.grid.size, time.perf_counter() - wall0, E, res, state.K, state.h,
                     time.process_time() - cpu0))
        for ts_ in spectra_at:
            if abs(state.t - ts_) <= 0.5 * state.h and ts_ not in spectra:
                spectra[ts_] = (state.grid.k.copy(), state.a.copy(), state.v.copy())
        if callback is not None:
            callback(state, rows[-1])
        if remesh_after and i < len(ts) - 1:
            state, info = rem.remesh(state, constraint)
            stepper = BandStepper(state.grid, constraint, params.kernel)
    r = np.array(rows)
    keys = ("t", "P", "Pbar", "kstar", "n_modes", "wall", "energy", "residual", "K", "h", "cpu")
    out = {kk: r[:, i] for i, kk in enumerate(keys)}
    out["remesh"] = rem.log
    out["spectra"] = spectra
    out["state"] = state
    return out
