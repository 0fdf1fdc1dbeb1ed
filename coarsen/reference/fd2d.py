"""Finite-difference cross-check of the point-impactor similarity solution.

(``docs/model.md``, part B.)

What: (B1)-(B4) for the point impactor solved directly on a 2-D stretched grid in
``(xi, zeta)`` with second-order finite differences, one sparse LU solve. This is the source's
kind of method and shares no code with the ring-kernel solver (:mod:`.solve`), so agreement is
an independent check of the formulation and of the far-field treatment.

How: nodes in ``xi`` are spaced at a fixed fraction of the local WKB wavelength ``8 pi / xi^3``
up to the end of an absorbing layer (the same dashpot on the oscillatory part of ``df/dzeta``
as in the main solver), then stretched geometrically to ``Lx``; nodes in ``zeta`` are geometric
from the surface down to ``-Lz``. Far boundaries use the dipole Robin condition
``R df/dR + 2 f = 0`` (the potential decays like ``zeta / R^3``), the axis uses the symmetric
Laplacian ``2 f_xixi + f_zetazeta``, and ``H(Lx)`` is the multipole tail
``A3 Lx^-3``, ``A3 = (4/15) H'(0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

__all__ = ["FDResult", "dipole_robin_row", "fd_weights", "solve_point_fd", "xi_nodes"]


def dipole_robin_row(add, fid, r, i, j, X, Z):
    """The far-boundary row r at node (i, j): xi f_xi + zeta f_zeta + 2 f = 0, the decay of a
    dipole (f ~ 1/rho^2), with one-sided differences at the grid's edges."""
    nx, nz = len(X), len(Z)
    xi, ze = X[i], Z[j]
    ii = np.arange(i - 2, i + 1) if i == nx - 1 else np.arange(max(i - 1, 0), i + 2)
    if i == 0:
        ii = np.array([0, 1, 2])
    wx = fd_weights(xi, X[ii], 1)
    jj = np.arange(j - 2, j + 1) if j == nz - 1 else np.arange(j - 1, j + 2)
    wzz = fd_weights(ze, Z[jj], 1)
    for k, ik in enumerate(ii):
        add(r, fid(ik, j), xi * wx[k])
    for k, jk in enumerate(jj):
        add(r, fid(i, jk), ze * wzz[k])
    add(r, r, 2.0)


def fd_weights(z, x, m):
    """Fornberg weights: derivative ``m`` at ``z`` from values at points ``x``."""
    n = len(x)
    c = np.zeros((n, m + 1))
    c1, c4 = 1.0, x[0] - z
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, m)
        c2, c5, c4 = 1.0, c4, x[i] - z
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[i, k] = c1 * (k * c[i - 1, k - 1] - c5 * c[i - 1, k]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for k in range(mn, 0, -1):
                c[j, k] = (c4 * c[j, k] - k * c[j, k - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c[:, m]


@dataclass
class FDResult:
    """Point-impactor outputs of the finite-difference solve."""

    xi_m: float
    H_prime_0: float
    retraction_noslip: float
    n_unknowns: int
    xi: np.ndarray
    H: np.ndarray


def xi_nodes(scale, xs, W, Lx, hmax=0.05):
    """Surface nodes from 0: ~12 per local wavelength ``8 pi / xi^3`` (at most ``hmax``, all
    times ``scale``) up to the end of the layer ``xs + W``, then growing by 4% per node to
    ``Lx``. Shared with :mod:`.fd2d_correction`."""
    nodes = [0.0]
    x = 0.0
    while x < xs + W:
        h = scale * min(hmax, 8 * np.pi / max(x, 1e-9) ** 3 / 12.0)
        x += h
        nodes.append(x)
    h = nodes[-1] - nodes[-2]
    while x < Lx:
        h *= 1.04
        x += h
        nodes.append(x)
    return np.array(nodes)


def solve_point_fd(scale: float = 1.0, xs: float = 5.5, sponge: float = 0.25,
                   Lx: float = 40.0, Lz: float = 40.0) -> FDResult:
    """Solve the point-impactor problem by 2-D finite differences.

    Parameters
    ----------
    scale : float
        Grid spacing factor (halving it should cut the error about fourfold).
    xs : float
        Start of the absorbing layer (width 16 local wavelengths).
    sponge : float
        Damping strength (as :class:`coarsen.similarity.Resolution`).
    Lx, Lz : float
        Extent of the grid in ``xi`` and depth.

    Returns
    -------
    FDResult
    """
    W = 16 * 8 * np.pi / xs ** 3
    X = xi_nodes(scale, xs, W, Lx)
    d0 = scale * 0.002
    Z = [0.0]
    d = d0
    while Z[-1] > -Lz:
        Z.append(Z[-1] - d)
        d *= 1.0 + 0.08 * scale
    Z = np.array(Z)
    nx, nz = len(X), len(Z)
    nf = nx * nz
    N = nf + nx  # f on the grid, then H on the surface
    fid = lambda i, j: j * nx + i  # noqa: E731
    hid = lambda i: nf + i  # noqa: E731
    rows, cols, vals = [], [], []
    rhs = np.zeros(N)

    def add(r, c, v):
        rows.append(r)
        cols.append(c)
        vals.append(v)

    # damping profile on the surface (oscillatory part of g = df/dzeta)
    u = np.clip((X - xs) / W, 0, 1)
    sig = sponge * (X / 4.0) * u ** 3 * (10 - 15 * u + 6 * u * u)
    # H'(0) one-sided (2nd order): weights for A3 = (4/15) H'(0)
    w0 = fd_weights(0.0, X[:3], 1)

    for j in range(nz):
        for i in range(nx):
            r = fid(i, j)
            xi, ze = X[i], Z[j]
            if j == 0:
                # (B2): f_zeta = H - xi H'/2 (f_zeta one-sided, H' central)
                wz = fd_weights(0.0, Z[:3], 1)
                if i == nx - 1:
                    add(r, r, 1.0)  # f = 0 far along the surface (f ~ xi^-6 there)
                    continue
                for k in range(3):
                    add(r, fid(i, k), wz[k])
                add(r, hid(i), -1.0)
                if i > 0:
                    wx = fd_weights(xi, X[i - 1:i + 2], 1)
                    for k in range(3):
                        add(r, hid(i - 1 + k), 0.5 * xi * wx[k])
                continue
            if i == nx - 1 or j == nz - 1:
                dipole_robin_row(add, fid, r, i, j, X, Z)
                continue
            wzz = fd_weights(ze, Z[j - 1:j + 2], 2)
            for k in range(3):
                add(r, fid(i, j - 1 + k), wzz[k])
            if i == 0:
                # symmetric axis: 2 f_xixi with f_{-1} = f_1
                h = X[1]
                add(r, fid(0, j), -4.0 / h ** 2)
                add(r, fid(1, j), 4.0 / h ** 2)
            else:
                w2 = fd_weights(xi, X[i - 1:i + 2], 2)
                w1 = fd_weights(xi, X[i - 1:i + 2], 1)
                for k in range(3):
                    add(r, fid(i - 1 + k, j), w2[k] + w1[k] / xi)
    # surface dynamic condition and H boundary values
    for i in range(nx):
        r = hid(i)
        xi = X[i]
        if i == 0:
            add(r, hid(0), 1.0)
            rhs[r] = -1.0
            continue
        if i == nx - 1:
            add(r, hid(i), 1.0)
            for k in range(3):
                add(r, hid(k), -(4.0 / 15.0) * w0[k] * xi ** -3)
            continue
        # (1/2)(f - xi f_xi) - H''/xi + sig*(g - g_tail) = 0 ; g = H - xi H'/2 (dashpot)
        w1 = fd_weights(xi, X[i - 1:i + 2], 1)
        w2 = fd_weights(xi, X[i - 1:i + 2], 2)
        add(r, fid(i, 0), 0.5)
        for k in range(3):
            add(r, fid(i - 1 + k, 0), -0.5 * xi * w1[k])
            add(r, hid(i - 1 + k), -w2[k] / xi - sig[i] * 0.5 * xi * w1[k])
        add(r, hid(i), sig[i])
        if sig[i] > 0:  # g_tail = (5/2) A3 xi^-3, A3 = (4/15) H'(0)
            for k in range(3):
                add(r, hid(k), -sig[i] * 2.5 * (4.0 / 15.0) * w0[k] * xi ** -3)
    A = sparse.csc_matrix((vals, (rows, cols)), shape=(N, N))
    sol = spsolve(A, rhs)
    H = sol[nf:]
    Hp0 = float(w0 @ H[:3])
    # wavefront: first local minimum of H (parabolic refinement)
    dH = np.diff(H)
    k = int(np.argmax((dH[:-1] < 0) & (dH[1:] >= 0))) + 1
    cf = np.polyfit(X[k - 1:k + 2], H[k - 1:k + 2], 2)
    xm = float(-cf[1] / (2 * cf[0]))
    # retraction on the undamped part (trapezoid on H' from central differences)
    Hp = np.gradient(H, X)
    sel = X < xs
    R = 0.5 * np.trapezoid(Hp[sel] ** 2, X[sel])
    return FDResult(xi_m=xm, H_prime_0=Hp0, retraction_noslip=float(R), n_unknowns=N,
                    xi=X, H=H)
