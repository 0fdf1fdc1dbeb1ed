"""Initial spectra (a_k, a_k') and their projection onto the constraint and its derivative.

Every start is projected onto both (A2) and its time derivative before the first step: the
state (a, a') is scaled so that sum w k^2 a^2 = C(t0), and the velocities are corrected along
the constraint-force direction k^3 a (the RATTLE projection) so that sum w k^2 a a' = C'(t0)/2.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coarsen.engine.modes.constraint import Constraint
from coarsen.engine.modes.grid import ModeGrid


def uniform(grid: ModeGrid, k_cut: float, amplitude: float = 1.0) -> np.ndarray:
    """a_k = amplitude on 0 < k <= k_cut, zero beyond (the source's set-ups)."""
    return np.where(grid.k <= k_cut * (1 + 1e-12), float(amplitude), 0.0)


def random_phase(grid: ModeGrid, k_cut: float, seed: int, amplitude: float = 1.0,
                 correlation: float | None = None):
    """a_k = amplitude cos(phi_k), phases from ``seed``.

    Without ``correlation`` the phases are independent and uniform on [0, 2 pi) node by node:
    a different grid gives a different start, and as dk -> 0 there is no continuum limit (nor
    can such a spectrum be interpolated onto a new grid). With ``correlation`` = l the phase is
    a field phi(k) of k alone: independent and uniform at the lattice points k = j l, joined by a
    cubic spline through the values unwrapped the shortest way round; any grid samples the same
    start, which therefore converges as dk -> 0 and survives remeshing.

    Returns (a, phi); a velocity -amplitude omega_k sin(phi_k), omega_k = k^(5/2), makes each
    mode a free oscillator caught at a random phase.
    """
    rng = np.random.default_rng(seed)
    inside = grid.k <= k_cut * (1 + 1e-12)
    if correlation is None:
        phi = rng.uniform(0.0, 2.0 * np.pi, grid.size)
    else:
        from scipy.interpolate import CubicSpline

        m = int(np.ceil(k_cut / correlation)) + 4
        step = rng.uniform(-np.pi, np.pi, m)
        lattice = np.cumsum(step)
        phi = CubicSpline(correlation * np.arange(m), lattice)(grid.k)
    return np.where(inside, amplitude * np.cos(phi), 0.0), np.where(inside, phi, 0.0)


def read_spectrum(path: Path, snapshot: int = -1):
    """Read k, a and optionally a' from a text file (columns k a [v]), an .npz (keys k, a, v),
    or a run file (.h5: the spectrum snapshot number ``snapshot``, by default the last)."""
    path = Path(path)
    if path.suffix in (".h5", ".hdf5"):
        import h5py

        with h5py.File(path, "r") as f:
            keys = sorted(f["spectra"]) if "spectra" in f else []
            if not keys:
                raise ValueError(f"{path}: no spectra in this run file")
            try:
                g = f["spectra"][keys[snapshot]]
            except IndexError:
                raise ValueError(f"{path}: snapshot {snapshot} out of range ({len(keys)} spectra)") from None
            k, a, v = g["k"][()], g["a"][()], g["v"][()]
    elif path.suffix == ".npz":
        with np.load(path) as data:
            k = np.asarray(data["k"], float)
            a = np.asarray(data["a"], float)
            v = np.asarray(data["v"], float) if "v" in data else None
    else:
        table = np.loadtxt(path, ndmin=2)
        if table.shape[1] not in (2, 3):
            raise ValueError(f"{path}: expected 2 or 3 columns (k a [v]), found {table.shape[1]}")
        k, a = table[:, 0], table[:, 1]
        v = table[:, 2] if table.shape[1] == 3 else None
    if k.size < 2 or not np.all(np.diff(k) > 0) or not np.all(np.isfinite(k)):
        raise ValueError(f"{path}: k must be finite and strictly increasing with >= 2 points")
    if not np.all(np.isfinite(a)) or (v is not None and not np.all(np.isfinite(v))):
        raise ValueError(f"{path}: the spectrum contains non-finite values")
    return k, a, v


def interpolate(grid: ModeGrid, k: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation onto the grid, zero outside the given range."""
    return np.interp(grid.k, k, values, left=0.0, right=0.0)


def project(grid: ModeGrid, a: np.ndarray, v: np.ndarray, constraint: Constraint, t0: float):
    """Scale (a, a') together onto (A2) at t0 (a symmetry of the linear system (A1)), then
    correct a' along k^3 a onto the derivative of (A2); returns copies."""
    q2 = grid.w * grid.k ** 2
    s = float(np.dot(q2, a * a))
    if not s > 0:
        raise ValueError("the initial spectrum is zero on the grid: nothing to scale onto C(t0)")
    scale = np.sqrt(constraint.value(t0) / s)
    a = a * scale
    v = v * scale
    k3a = grid.k ** 3 * a
    beta = (float(np.dot(q2, a * v)) - 0.5 * constraint.rate(t0)) / float(np.dot(q2, k3a * a))
    return a, v - beta * k3a
