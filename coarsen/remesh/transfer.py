"""How the modes move onto new nodes: demodulated interpolation, and the corrections that make
the moved state satisfy (A2) and its derivative.

* Demodulated interpolation (``demod_interp``): Z = (a - i a'/w) exp(-i w t) with w = k^(5/2) is
  constant for a free oscillator, so Z is smooth in k even where the phases of neighbours are
  scrambled (a fixed-grid run at late times: phase step 2.5 k^(3/2) dk t between neighbours);
  cubic splines of Re Z and Im Z in ln k onto the new nodes, then back. Nothing is invented
  outside the old nodes.
* Plain interpolation (``plain_interp``): linear in k of (a, a') itself, as the source did (its
  shrink-and-refine procedure, ``coarsen.remesh.source``).
* Exactness: after the transfer the amplitudes are scaled onto the band's target of (A2) and the
  velocities corrected along the constraint force k^3 a onto its derivative (``onto_rate``);
  both corrections are recorded in the remesh info and are at interpolation accuracy for the
  tapered treatments.
"""

from __future__ import annotations

import numpy as np

from coarsen.engine.modes.grid import ModeGrid
from coarsen.engine.spline import not_a_knot


def demod_interp(k_old: np.ndarray, a: np.ndarray, v: np.ndarray, t: float,
                 k_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a, a') on k_new from k_old through the demodulated amplitude Z = (a - i a'/w) e^{-i w t}."""
    w_old = k_old ** 2.5
    ph = w_old * t
    c, s = np.cos(ph), np.sin(ph)
    # Z = (a - i v/w)(c - i s) = (a c - (v/w) s) - i (a s + (v/w) c)
    vw = v / w_old
    zr = a * c - vw * s
    zi = -(a * s + vw * c)
    u_old, u_new = np.log(k_old), np.log(k_new)
    outside = (k_new < k_old[0] * (1 - 1e-12)) | (k_new > k_old[-1] * (1 + 1e-12))
    # scipy's CubicSpline (not-a-knot) to the last bit, without importing scipy.interpolate
    zr_n = np.where(outside, 0.0, not_a_knot(u_old, zr, u_new))  # nothing is invented outside
    zi_n = np.where(outside, 0.0, not_a_knot(u_old, zi, u_new))
    w_new = k_new ** 2.5
    ph = w_new * t
    c, s = np.cos(ph), np.sin(ph)
    # a - i v/w = Z e^{+i w t} = (zr + i zi)(c + i s)
    a_n = zr_n * c - zi_n * s
    v_n = -w_new * (zr_n * s + zi_n * c)
    return a_n, v_n


def plain_interp(k_old: np.ndarray, a: np.ndarray, v: np.ndarray,
                 k_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a, a') on k_new by linear interpolation in k, zero outside the old nodes."""
    return np.interp(k_new, k_old, a, left=0.0, right=0.0), np.interp(k_new, k_old, v, left=0.0, right=0.0)


def onto_rate(grid: ModeGrid, a: np.ndarray, v: np.ndarray, rate: float) -> float:
    """Correct v in place along the constraint force k^3 a so that sum w k^2 a a' = rate / 2
    (the derivative of (A2)); returns the coefficient removed."""
    q2 = grid.w * grid.k ** 2
    k3a = grid.k ** 3 * a
    beta = (float(np.dot(q2, a * v)) - 0.5 * rate) / float(np.dot(q2, k3a * a))
    v -= beta * k3a
    return beta
