"""The frozen modes below the band: their state, from the run's start and P alone.

Why. The band's bottom falls like t^(-2/5) (``coarsen.remesh.band.band_bottom``): at every
remesh modes enter it from below. They are frozen (docs/drift_theory.md, section 2): a mode far
below k* obeys a'' = -k^3 (k^2 + P) a ~ -k^3 P a, so to first order in k^3

    a(k, t) = a_0(k) + a_0'(k) (t - t0) - k^3 a_0(k) I2(t),   a'(k, t) = a_0'(k) - k^3 a_0(k) I1(t),

with (a_0, a_0') the run's start at t0, I1 = int_{t0}^t P and I2 = int_{t0}^t I1 (the band
kernels return both integrals over each call, so they are exact to the step). The neglected
terms are O(k^5 t^2), O((k^3 I2)^2) and k^3 a_0' int int P (t - t0), below the band's
``frozen_tol`` (squared, or times a_0' t / a_0) at its bottom.

The start must be known below the band for all time, not extrapolated from the band's lowest
nodes: a frozen mode keeps its start for ~(k* / k)^(5/2) e-folds, so a fitted constant velocity
of relative size 1e-12 (what a cubic fit leaves) is amplified over those e-folds into an error
of the late-time k* itself. So:

* ``"start"``: the run's own initial spectrum (uniform, random phases with a correlation,
  any velocity), a function of k the Remesher holds (``Remesher.start``), evaluated at the
  new nodes with the projection onto (A2) that the first band got (``scale``, ``beta``:
  a_0 = scale a_raw, a_0' = scale v_raw - beta k^3 a_0, as ``modes.initial.project``);
* ``"flat"``: a start given on nodes (a file, a continued run): below its lowest node the
  spectrum is taken as frozen and flat, a_0 = A0 + A3 k^3, a_0' = V0 + V3 k^3 fitted on its
  lowest nodes (the k^3 terms are the frozen correction the start already carries; the
  constants are the k -> 0 limits, so a continued start at rest, whose lowest a' is the
  constraint's rate correction -beta k^3 a, gets V0 = 0 to rounding, not a drift; a file whose
  spectrum is not flat at its low end should reach lower).

The model lives in the BandState (``res_*`` fields, checkpointed with it); the start function
is rebuilt from the config on resume.
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine.modes.grid import ModeGrid

KINDS = ("start", "flat")
FIELDS = ("res_t", "res_kind", "res_scale", "res_beta", "res_a0", "res_v0", "res_a3", "res_v3",
          "res_I1", "res_I2")
"""The BandState fields of the model (res_kind indexes KINDS)."""


def has_model(state) -> bool:
    return not math.isnan(state.res_t)


def projection(grid: ModeGrid, a_raw, v_raw, constraint, t0: float) -> tuple[float, float]:
    """(scale, beta) of ``modes.initial.project`` for the raw start on ``grid``."""
    q2 = grid.w * grid.k ** 2
    scale = math.sqrt(constraint.value(t0) / float(np.dot(q2, a_raw * a_raw)))
    a, v = a_raw * scale, v_raw * scale
    k3a = grid.k ** 3 * a
    beta = (float(np.dot(q2, a * v)) - 0.5 * constraint.rate(t0)) / float(np.dot(q2, k3a * a))
    return scale, beta


def from_start(t0: float, scale: float, beta: float, vratio: float = 0.0) -> dict:
    """The model of a run that starts from its own spectrum function (kind "start");
    ``vratio``: for the default start (no function: uniform on (0, k_cut]) a_raw' = vratio a_raw
    (0 at rest, C'/(2C) for a consistent start)."""
    return dict(res_t=float(t0), res_kind=0, res_scale=float(scale), res_beta=float(beta),
                res_a0=0.0, res_v0=float(vratio), res_a3=0.0, res_v3=0.0, res_I1=0.0, res_I2=0.0)


FIT_MIN = 8
FIT_RANGE = 1.3


def flat(state, t0: float, at_rest: bool = False) -> dict:
    """The model of a run that starts from a spectrum on nodes (kind "flat"): (a, a') = (A0 + A3
    k^3, V0 + V3 k^3), least squares on the state's nodes below 1.3 times its lowest (at least
    FIT_MIN of them), at t0. ``at_rest``: the start's raw velocities were zero (the projection
    onto the constraint's rate then leaves a' = -beta k^3 a), so V0 = 0 exactly: a fitted V0
    is only the fit's error (small against a' there, but not zero), and over 1e100 time units a frozen mode would
    carry it as a drift V0 t."""
    k, a, v = state.grid.k, state.a, state.v
    m = min(k.size, max(FIT_MIN, int(np.searchsorted(k, FIT_RANGE * k[0], side="right"))))
    x3 = (k[:m] / k[0]) ** 3
    X = np.vstack([np.ones(m), x3]).T
    (A0, A3), *_ = np.linalg.lstsq(X, a[:m], rcond=None)
    if at_rest:
        V0, V3 = 0.0, float(np.dot(x3, v[:m]) / np.dot(x3, x3))
    else:
        (V0, V3), *_ = np.linalg.lstsq(X, v[:m], rcond=None)
    return dict(res_t=float(t0), res_kind=1, res_scale=1.0, res_beta=0.0,
                res_a0=float(A0), res_v0=float(V0), res_a3=float(A3) / k[0] ** 3,
                res_v3=float(V3) / k[0] ** 3, res_I1=0.0, res_I2=0.0)


def model_of(state) -> dict:
    return {name: getattr(state, name) for name in FIELDS}


def start_values(res: dict, k, start=None, k_cut: float = 15.0):
    """(a_0, a_0') of the model at the nodes k; ``start(grid) -> (a_raw, v_raw)`` for "start"
    (None: the default uniform start on (0, k_cut], a_raw' = res_v0 a_raw)."""
    k = np.asarray(k, float)
    if res["res_kind"] == 0:
        if start is None:
            a_raw = np.where(k <= k_cut * (1 + 1e-12), 1.0, 0.0)
            v_raw = res["res_v0"] * a_raw
        else:
            a_raw, v_raw = start(ModeGrid.from_nodes(k))
        a0 = res["res_scale"] * np.asarray(a_raw, float)
        v0 = res["res_scale"] * np.asarray(v_raw, float) - res["res_beta"] * k ** 3 * a0
        return a0, v0
    k3 = k ** 3
    return res["res_a0"] + res["res_a3"] * k3, res["res_v0"] + res["res_v3"] * k3


def evaluate(res: dict, k, t: float, start=None, k_cut: float = 15.0):
    """(a, a') of the frozen modes at the nodes k (below the band) at time t."""
    a0, v0 = start_values(res, k, start, k_cut)
    k3 = np.asarray(k, float) ** 3
    return (a0 + v0 * (t - res["res_t"]) - k3 * a0 * res["res_I2"],
            v0 - k3 * a0 * res["res_I1"])


def scaled(res: dict, scale: float, beta: float) -> dict:
    """The model after the band it continues was corrected at a remesh: (a, a') scaled by
    ``scale`` (onto the band's target of (A2)), then a' -= beta k^3 a (onto its rate); for the
    frozen modes the latter is I1 -> I1 + beta."""
    out = dict(res)
    if has_model_fields(out):
        out["res_scale"] *= scale
        for name in ("res_a0", "res_v0", "res_a3", "res_v3"):
            out[name] *= scale
        out["res_I1"] += beta
    return out


def has_model_fields(res: dict) -> bool:
    return not math.isnan(res["res_t"])


def advance(state, dt: float, i1: float, i2: float) -> None:
    """The model's integrals after a call of the band kernel that took dt and returned
    int P = i1 and int (int P) = i2 over the call (both from the call's start)."""
    if has_model(state):
        state.res_I2 += state.res_I1 * dt + i2
        state.res_I1 += i1
