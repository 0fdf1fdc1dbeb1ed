"""Wavenumber grids and quadrature weights for the mode system.

Real data have a_{-k} = a_k, so we only store modes k_j > 0. Our convention (used everywhere in
the package) is the *one-sided* constraint

    sum_j w_j k_j^2 a_j^2 = C(t),

i.e. C is the integral over k > 0; the two-sided integral of docs/model.md (A2) is twice this. Because
(A1) is linear, this factor only rescales every a_k by sqrt(2) and changes neither P nor k*.

Weights are cell widths: w_j = (k_{j+1} - k_{j-1}) / 2 with k_0 = 0 and a last cell mirrored on
the last interval. On the uniform grid k_j = j dk this gives w_j = dk for every j (the rectangle
rule on cells centred on k_j), which integrates a spectrum with compact support on (0, k_max]
to first order at the jump and spectrally for smooth spectra that vanish at both ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ModeGrid:
    """Positive wavenumbers ``k`` (strictly increasing) with quadrature weights ``w``."""

    k: np.ndarray
    w: np.ndarray

    def __post_init__(self):
        k = np.ascontiguousarray(self.k, dtype=np.float64)
        w = np.ascontiguousarray(self.w, dtype=np.float64)
        if k.ndim != 1 or k.shape != w.shape or k.size == 0:
            raise ValueError(f"grid needs 1-D k and w of equal non-zero length, got {k.shape}, {w.shape}")
        if not (np.all(np.isfinite(k)) and k[0] > 0 and np.all(np.diff(k) > 0)):
            raise ValueError("grid wavenumbers must be finite, positive and strictly increasing")
        if not (np.all(np.isfinite(w)) and np.all(w > 0)):
            raise ValueError("grid weights must be finite and positive")
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "w", w)

    @property
    def size(self) -> int:
        return self.k.size

    @property
    def k_max(self) -> float:
        return float(self.k[-1])

    @classmethod
    def uniform(cls, dk: float, k_max: float) -> "ModeGrid":
        """k_j = j dk, j = 1..round(k_max/dk), all weights dk."""
        if not dk > 0:
            raise ValueError(f"dk = {dk!r} must be > 0")
        if not k_max >= dk:
            raise ValueError(f"k_max = {k_max!r} must be >= dk = {dk!r}")
        n = int(round(k_max / dk))
        k = dk * np.arange(1, n + 1, dtype=np.float64)
        return cls(k, np.full(n, float(dk)))

    @classmethod
    def geometric(cls, k_min: float, k_max: float, n_modes: int) -> "ModeGrid":
        """n_modes nodes with constant ratio from k_min to k_max (resolves the low-k tail)."""
        if not (k_min > 0 and k_max > k_min and n_modes >= 2):
            raise ValueError(f"geometric grid needs 0 < k_min < k_max and n_modes >= 2, got "
                             f"k_min={k_min!r}, k_max={k_max!r}, n_modes={n_modes!r}")
        return cls.from_nodes(np.geomspace(k_min, k_max, int(n_modes)))

    @classmethod
    def from_nodes(cls, k) -> "ModeGrid":
        """Any strictly increasing positive nodes, with cell-width weights."""
        k = np.asarray(k, dtype=np.float64)
        return cls(k, cell_weights(k))


def cell_weights(k: np.ndarray) -> np.ndarray:
    """Cell widths (k_{j+1} - k_{j-1})/2 with k_0 = 0 and the last cell mirrored."""
    k = np.asarray(k, dtype=np.float64)
    if k.size == 1:
        return np.array([k[0]])
    left = np.concatenate(([0.0], k[:-1]))
    right = np.concatenate((k[1:], [2.0 * k[-1] - k[-2]]))
    return 0.5 * (right - left)


@dataclass(frozen=True)
class ModeArrays:
    """The per-mode coefficients the kernels need, computed once per grid."""

    k3: np.ndarray
    k5: np.ndarray
    q2: np.ndarray  # w k^2: constraint weight
    q5: np.ndarray  # w k^5: constraint-force weight

    @classmethod
    def of(cls, grid: ModeGrid) -> "ModeArrays":
        k, w = grid.k, grid.w
        k3 = k ** 3
        k5 = k ** 5
        return cls(k3, k5, w * k * k, w * k5)
