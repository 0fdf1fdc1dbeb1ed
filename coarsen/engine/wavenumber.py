"""The dominant wavenumber of a spectrum made continuous: ``robust_wavenumber`` (series
``kstar_robust``), next to the argmax k* (series ``kstar``).

Why. k* = argmax |a_k| jumps whenever two lobes of |a_k| trade places. On a uniform start the
tallest lobe leads its neighbours by far (the next lobe lies beyond the oscillation zero on the
right of the peak and stays well below it), so k* is a smooth function of t.
A random-phase start is different: its modes start at rest, so (A1) being linear in a_k with a
common P, a_k(t) = A(k) g_k(t) with A(k) = cos phi(k) the initial amplitude and g_k the response
to P. Wherever A has a zero, the zero, fixed in k, sweeps through the peak, which moves to lower
k like t^(-2/5): the peak splits into two lobes that trade heights within a small fraction of a
decade, and k* jumps (while P_mean t^(4/5) changes just as fast: the event itself is physical).

No smoothing can remove such a switch without averaging over the whole peak: the two lobes are
as far apart as the peak is wide. A smoothed peak or a moment ratio of the peak region does not
jump, but it is then a different functional, off argmax on the uniform start by an amount that
drifts with t (the main lobe is asymmetric: bounded by a zero on the right), which would change
the late-time law of k* t^(2/5) that the study fits. The measurements (the uniform start's side
lobes, the random starts' zeros and jumps, the smoothed alternatives against argmax) are in
docs/science/random_starts.md, "Why a robust wavenumber", made by
``python analysis/studies/robust_wavenumber.py``.

So ``robust_wavenumber`` keeps argmax where argmax is well posed and only blends where it is
not: the weighted mean of the log-positions of the lobes of |a_k| whose height is within
``blend`` (a fraction, ``BLEND``) of the tallest,

    ln k_r = sum_i w_i ln k_i / sum_i w_i,   w_i = S((h_i / h_max - 1 + blend) / blend) S(p_i / (dip h_i)),

with k_i, h_i each lobe's spline-refined position and height, p_i its topographic prominence
(how far |a| dips before a taller lobe or the end of the grid) and S the C-infinity step 0 -> 1.
It is k* exactly when the tallest lobe leads by more than ``blend`` (every output t >= 1 of the
uniform start), moves continuously from one lobe to the other as two lobes trade places (their
weights go to zero smoothly at 0.75 h_max), and a lobe born at a shoulder enters with zero weight
(zero prominence). It is continuous in the spectrum except where the lobe structure itself
changes between two lobes separated by a dip shallower than ``dip`` (then they are one lobe in
substance). It converges under refinement like k* (positions and heights are refined by a local
cubic spline through 2 ``half`` + 1 nodes, as ``coarsen.remesh.kstar_refined``).
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine import diagnostics

BLEND = 0.25
"""Lobes within this fraction of the tallest lobe's height share the weight (S(0) at 0.75 h_max
to S(1) at h_max). Why this value: the uniform start's largest side lobe stays below
1 - BLEND of the tallest at every output t >= 1, so there the robust wavenumber is k* exactly
(the side lobe's measured height: docs/science/random_starts.md, "Why a robust wavenumber")."""

DIP = 0.5
"""A lobe counts fully once |a| dips by this fraction of its height on the way to a taller lobe."""


def _smooth_step(x: float) -> float:
    """C-infinity step: 0 for x <= 0, 1 for x >= 1 (of one float: a spectrum has a few lobes)."""
    if not x > 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    a = math.exp(-1.0 / x)
    b = math.exp(-1.0 / (1.0 - x))
    return a / (a + b)


def prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """The topographic prominence of each peak index of x: its height above the higher of the
    two lowest points between it and the nearest strictly higher point on either side (or the
    end of x). The definition and the float operations of ``scipy.signal.peak_prominences``
    (without its window), here so that a run does not import scipy.signal."""
    x = np.asarray(x, float)
    out = np.empty(len(peaks))
    if len(peaks) == 0:
        return out
    # every point higher than some peak, found in one pass (a point higher than peak p is
    # among them): each peak then searches these few instead of all of x
    tall = np.flatnonzero(x > x[peaks].min())
    for j, p in enumerate(peaks):
        h = x[p]
        higher = tall[x[tall] > h]
        i = int(np.searchsorted(higher, p))  # higher[:i] lie left of p, higher[i:] right
        left = x[(higher[i - 1] + 1 if i > 0 else 0):p + 1].min()
        right = x[p:(higher[i] if i < higher.size else x.size)].min()
        out[j] = h - max(left, right)
    return out


def _refine(k: np.ndarray, amp: np.ndarray, i: int, half: int) -> tuple[float, float]:
    """(position, height) of the maximum of the cubic spline through the nodes around node i."""
    peak = diagnostics.spline_peak(k, amp, i, half)
    if peak is None:
        return float(k[i]), float(amp[i])
    return peak[0], max(peak[1], float(amp[i]))


def lobes(k: np.ndarray, a: np.ndarray, floor: float = 0.0, half: int = 4):
    """The local maxima of |a| with height >= floor * max |a|: arrays (position, height,
    prominence), positions and heights spline-refined. End nodes count if they are maxima."""
    amp = np.abs(np.asarray(a, float))
    n = amp.size
    # the nodes tall enough, then those of them that are maxima (strictly above the left
    # neighbour, not below the right one; beyond the ends is -inf)
    cand = np.flatnonzero(amp >= floor * amp.max())
    c = amp[cand]
    left = np.where(cand > 0, amp[np.maximum(cand - 1, 0)], -np.inf)
    right = np.where(cand < n - 1, amp[np.minimum(cand + 1, n - 1)], -np.inf)
    idx = cand[(c > left) & (c >= right)]
    if idx.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    base = np.concatenate(([0.0], amp, [0.0]))  # the ends are a dip to zero
    prom = prominences(base, idx + 1)  # a plateau's first node has prominence 0: weight 0
    pos = np.empty(idx.size)
    height = np.empty(idx.size)
    for j, i in enumerate(idx):
        pos[j], height[j] = _refine(k, amp, int(i), half) if 0 < i < n - 1 else (k[i], amp[i])
    return pos, height, prom


def robust_wavenumber(k: np.ndarray, a: np.ndarray, blend: float = BLEND, dip: float = DIP,
                      half: int = 4, kstar: float | None = None) -> float:
    """The dominant wavenumber of the spectrum a on the nodes k, continuous where argmax jumps.

    Parameters
    ----------
    k : increasing positive nodes.
    a : amplitudes on them (any sign).
    blend : lobes whose height is within this fraction of the tallest share the weight, in
        (0, 1).
    dip : prominence (as a fraction of a lobe's height) above which a lobe counts fully.
    half : nodes on each side of a maximum for its spline refinement.
    kstar : the caller's own refined argmax (the run's series ``kstar``), used as the tallest
        lobe's position, so that the result is that number exactly wherever one lobe dominates
        (on a fixed grid k* is refined by a parabola, second order in dk, which differs from
        the spline's refinement by a term of that order).

    Returns
    -------
    float
        exp of the weighted mean of the lobes' log-positions (module docstring); NaN for a zero
        spectrum.
    """
    if not (0.0 < blend < 1.0 and dip > 0.0):
        raise ValueError(f"robust_wavenumber: blend = {blend!r} must be in (0, 1) and dip = "
                         f"{dip!r} > 0")
    k = np.asarray(k, float)
    amp = np.abs(np.asarray(a, float))
    if amp.size == 0 or not amp.max() > 0:
        return math.nan
    pos, height, prom = lobes(k, amp, floor=1.0 - blend * 1.05, half=half)
    if pos.size == 0:
        return math.nan
    top = int(np.argmax(height))
    if kstar is not None:
        pos[top] = kstar
    hmax = height[top]
    w = [_smooth_step((h / hmax - 1.0 + blend) / blend) * _smooth_step(q / (dip * h))
         if h > 0.0 else 0.0 for h, q in zip(height.tolist(), prom.tolist())]
    total = math.fsum(w)
    if not total > 0:  # the tallest lobe always has w = 1 unless its prominence is tiny
        return float(pos[top])
    if total == w[top]:  # one lobe carries all the weight: its position, exactly
        return float(pos[top])
    return math.exp(math.fsum(wj * math.log(x) for wj, x in zip(w, pos.tolist())) / total)
