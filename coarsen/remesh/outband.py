"""What happens to the modes that leave the band: the out-band, kept as adiabatic oscillators.

Why. The modes above the band hold most of (A2) (docs/science/remeshing.md) and enter P; they
cannot simply be dropped. Above the band they are stable, nearly free oscillators with
Omega^2 = k^5 + P k^3 and P slow on their time scale, so their action J (``actions``) is an
adiabatic invariant and their phase-averaged share of (A2) is a function of P alone,

    S(P) = sum w k^2 J / Omega(P) = sum_j s_j P^j        (``moments``; ``share_exact`` directly),

kept as a power series in P / K^2 whose moments s_j add up over every slab moved out (s_0, the
P^0 part, goes into the band's deficit, ``coarsen.remesh.target``). The band then
obeys (A2) with target C - S(Pbar) (``coarsen.remesh.band_stepper.EffectiveConstraint``; the numba
band kernels that use it are in ``coarsen/engine/kernels/coupled.py``). The out-band's phase-averaged
energy is a series in P too (``energy_moments``; ``out_energy`` directly), so the total energy,
band plus out-band, can be checked (``coarsen.remesh.state.total_energy``).

This module is the Python side (per-slab sums, done once per remesh); the per-step evaluation
of the series is ``coarsen.engine.kernels.coupled.share``.
"""

from __future__ import annotations

import numpy as np

from coarsen.errors import NumericalFailure


def _binom_half(m: int) -> np.ndarray:
    """binom(-1/2, j) for j = 0..m-1."""
    c = np.empty(m)
    c[0] = 1.0
    for j in range(1, m):
        c[j] = c[j - 1] * (-0.5 - (j - 1)) / j
    return c


def actions(k: np.ndarray, a: np.ndarray, v: np.ndarray, P: float) -> np.ndarray:
    """J = (a'^2 + Omega^2 a^2) / (2 Omega), Omega^2 = k^5 + P k^3 (> 0 required)."""
    om2 = k ** 5 + P * k ** 3
    if np.any(om2 <= 0):
        raise NumericalFailure("a mode leaving the band is not a stable oscillator (k^2 < -P)")
    om = np.sqrt(om2)
    return (v * v + om2 * a * a) / (2.0 * om)


def _power_sums(coef, base, k, scale=1.0):
    """coef_j sum base (scale / k^2)^j, j = 0 .. len(coef) - 1: the P-series of a sum over
    modes in powers of P / scale (scale = K^2 keeps every term O(1) when k ~ 1e-40)."""
    inv = scale / (k * k)
    out = np.empty(coef.size)
    term = base.copy()
    for j in range(coef.size):
        out[j] = coef[j] * term.sum()
        term *= inv
    return out


def moments(k: np.ndarray, wJ: np.ndarray, m: int, scale: float = 1.0) -> np.ndarray:
    """s_j = binom(-1/2, j) sum wJ k^(-1/2) (scale / k^2)^j: S(P) = sum_j s_j (P / scale)^j
    = sum wJ k^2 / Omega(P)."""
    return _power_sums(_binom_half(m), wJ * k ** -0.5, k, scale)


def energy_moments(k: np.ndarray, wJ: np.ndarray, m: int, scale: float = 1.0) -> np.ndarray:
    """e_j with sum_j e_j (P / scale)^j = sum wJ (2 k^5 + P k^3) / (2 k Omega(P)) (the out-band
    energy)."""
    c = _binom_half(m)
    e = c.copy()
    e[1:] += 0.5 * c[:-1]
    return _power_sums(e, wJ * k ** 1.5, k, scale)


def share_exact(k: np.ndarray, wJ: np.ndarray, P: float) -> float:
    """Direct S(P) from the stored out-band nodes (check of the series)."""
    return float(np.sum(wJ * k * k / np.sqrt(k ** 5 + P * k ** 3)))


def out_energy(k: np.ndarray, wJ: np.ndarray, P: float) -> float:
    """Phase-averaged energy of the out-band: sum w J (2 k^5 + P k^3) / (2 k Omega)."""
    if k.size == 0:
        return 0.0
    om = np.sqrt(k ** 5 + P * k ** 3)
    return float(np.sum(wJ * (2 * k ** 5 + P * k ** 3) / (2 * k * om)))


