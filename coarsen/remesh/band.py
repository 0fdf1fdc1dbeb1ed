"""Where the band is: its nodes, its top K, and the taper that closes it.

Why. The stiffest mode sets the step (omega ~ k_max^(5/2)) while k* falls like t^(-2/5), and a
fixed grid recurs once neighbouring modes dephase (phase step 2.5 k^(3/2) dk t ~ 2 pi). Both are
cured by a band whose ends and spacing follow k* and t.

* Bottom (``band_bottom``): the modes far below k* are frozen: a mode at rest obeys
  a'' ~ -k^3 P a, so it differs from its initial amplitude by k^3 |int int P| ~ (25/6) |P| t^2 k^3
  (docs/drift_theory.md, section 2). The bottom sits where that is ``frozen_tol`` at the next
  remesh, k_b = (tol / ((25/6) |P| t^(4/5) t_d^(6/5)))^(1/3): it falls like t^(-2/5) (times
  p^(-1/3) as p = -P t^(4/5) drifts), so the band is self-similar at both ends and its cost per
  decade flat. The modes that enter from below at a remesh are taken from the model of the
  frozen modes (``coarsen.remesh.reservoir``). With ``bottom = "fixed"`` it stays k_min.
* Nodes (``band_nodes``): the bottom to K, node density
  max(ppd / (k ln 10), 2.5 k^(3/2) t_d / phase, 1 / dk_max): geometric at low k (the low-k tail
  that matters for the drift), and above it the spacing that keeps the phase step between
  neighbours below ``phase`` radians up to the design time t_d = growth * t (the next remesh).
  A grid stays usable up to ``VALID_FACTOR`` times its design time.
* Top (``band_top``): K = kappa_top t^(-2/5) (``follow = "similarity"``, default), kappa_top =
  beta k* t^(2/5) at the first remesh: in kappa = k t^(2/5) the band is then self-similar, with
  constant modes and steps per decade. ``follow = "kstar"`` keeps K = beta k*; as kappa* drifts
  its cost per decade grows like kappa*^5, for no gain beyond the error bars (the comparison:
  docs/science/remeshing.md, ``python analysis/studies/remesh_study.py late``).
* Taper (``taper``, ``smooth_step``): the band's amplitudes are multiplied by a C-infinity window
  f(k), 1 below K/taper and 0 at K, so band and out-band split each mode's share of (A2) with
  weights f^2 and 1 - f^2 that are smooth in k: no truncation edge, whose oscillatory endpoint
  term would otherwise leak into (A2), its derivative and P.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from coarsen.remesh.params import RemeshParams

VALID_FACTOR = 1.6
"""A band grid may be used up to VALID_FACTOR times its design time (phase step <= 1.6 phase)."""


def band_nodes(k_min: float, K: float, t_design: float, phase: float, ppd: float,
               dk_max: float, k_floor_uniform=None) -> np.ndarray:
    """Nodes from k_min to K (both included) with density max(geometric, phase-resolved, 1/dk_max)."""
    u = np.linspace(math.log(k_min), math.log(K), 20000)
    k = np.exp(u)
    dens = np.maximum(ppd / (k * math.log(10.0)), 2.5 * k ** 1.5 * t_design / phase)
    dens = np.maximum(dens, 1.0 / dk_max)
    # nodes per unit ln k = dens * k; cumulative count by the trapezoidal rule in u
    g = dens * k
    N = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(u))))
    n = max(int(math.ceil(N[-1])), 8)
    targets = np.linspace(0.0, N[-1], n + 1)
    nodes = np.exp(np.interp(targets, N, u))
    nodes[0], nodes[-1] = k_min, K
    return nodes


FROZEN_COEF = 25.0 / 6.0
"""a = a0 (1 + (25/6) p kappa^3 + ...) for a mode started at rest under P = -p t^(-4/5)."""


def band_bottom(params: RemeshParams, state, t: float) -> float:
    """The lowest node of the band built at a remesh at time t (see the module docstring)."""
    p = params
    if p.bottom == "fixed":
        return p.k_min
    t_d = p.growth * t
    P = abs(state.Pbar)
    if not P > 0:
        return state.grid.k[0]
    return (p.frozen_tol / (FROZEN_COEF * P * t ** 0.8 * t_d ** 1.2)) ** (1.0 / 3.0)


def band_top(params: RemeshParams, state, kstar: float, t: float) -> tuple[float, float]:
    """(K, kappa_top): the band top at a remesh at time t, never above the current top.

    "kstar": K = beta k*, a fixed multiple of k*. Since kappa* = k* t^(2/5) drifts (slowly
    upwards, like (ln t)^(2/5) at late times), its cost per decade grows like kappa*^5 (modes ~ K^(5/2) t, steps ~ t K^(5/2)).
    "similarity": K = kappa_top t^(-2/5) with kappa_top = beta k* t^(2/5) at the first remesh (or
    the ``kappa_top`` given): the band is self-similar in kappa = k t^(2/5), so modes and steps
    per decade are constant (cost ~ kappa_top^5); K / k*
    falls from beta to beta kappa*(t_1) / kappa*(t) (t_1 the first remesh), and the
    rule falls back to K = beta_min k* if it would go below that (then the cost per decade grows
    like kappa*^5: kappa* drifts like (ln t)^(2/5), docs/drift_theory.md; a run to late times
    sets kappa_top >= beta_min kappa*(t_end) instead). Either way K >= 2 taper sqrt(|P|)."""
    p = params
    # the slab moved out (k >= K / taper) must be stable oscillators well clear of k^2 = |P|,
    # where the P-series of their share converges at least like 4^-j
    K_stable = 2.0 * p.taper * math.sqrt(abs(state.Pbar))
    if p.follow == "kstar":
        return min(state.K, max(p.beta * kstar, K_stable)), 0.0
    if state.kappa_top > 0:
        kappa_top = state.kappa_top
    else:
        kappa_top = p.kappa_top if p.kappa_top > 0 else p.beta * kstar * t ** 0.4
    K = max(kappa_top * t ** -0.4, p.beta_min * kstar, K_stable)
    return min(state.K, K), kappa_top


def smooth_step(x) -> np.ndarray:
    """C-infinity step: 0 for x <= 0, 1 for x >= 1."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    out = np.zeros_like(x)
    inner = (x > 0) & (x < 1)
    xi = x[inner]
    a = np.exp(-1.0 / xi)
    b = np.exp(-1.0 / (1.0 - xi))
    out[inner] = a / (a + b)
    out[x >= 1] = 1.0
    return out


def taper(k, K: float, ratio: float) -> np.ndarray:
    """Window f: 1 for k <= K/ratio, 0 for k >= K, f = cos(pi S / 2) between (S smooth step in ln k)."""
    x = np.log(np.asarray(k) / (K / ratio)) / math.log(ratio)
    return np.cos(0.5 * math.pi * smooth_step(x))
