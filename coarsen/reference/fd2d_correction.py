"""Finite-difference cross-check of the first correction.

What: the leading order and the first correction (:mod:`.correction`) for the point impactor
and for a sphere (at the ring-kernel contact radius ``xi_c0``, which the FD leading order then
confirms through its slope mismatch at contact), both solved on a 2-D stretched ``(xi, zeta)`` grid with second-order finite differences (grid
and far-field conditions as in :mod:`.fd2d`). It shares no code with the ring-kernel solver and
takes the correction's right-hand sides by a different route:

* ``f0_zetazeta`` on the surface is differenced from the 2-D field (not obtained from surface
  values by Laplace's equation), and ``q = -H0 f0_zz + H0' f0_xi`` is used in the issue's
  original (non-divergence) form;
* ``f0_zeta`` and ``f0_zetaxi`` are differenced from the 2-D field;
* the far field is a dipole Robin condition on the box, not a multipole closure;
* sphere: nodes graded toward ``xi_c0`` from both sides (``f0_xixi`` and ``H1''`` are
  log-singular there), the contact node carries the sheet's kinematic condition with a
  one-sided ``H'``; ``H1'(xi_c0)`` and ``H0''(xi_c0+)`` are one-sided differences. The
  contact singularity lowers the observed order for ``xi_c1`` to about 1-1.5; ``xi_m1``
  converges at second order.

The dynamic condition of exponent ``m`` is ``(m - 1/2) f - (xi/2) f_xi - H''/xi = R`` and the
kinematic ``f_zeta = m H - (xi/2) H' + q``; ``m = 1`` is the leading order, ``m = 3/2`` the
correction. The absorbing layer is the ring-kernel solver's dashpot ``+ (2 gamma ramp/xi^4) H'''``
(negligible on the smooth part). ``H(0) = -1`` (leading) or ``0`` (correction); at ``Lx`` the
smooth tail ``H ~ xi^-3`` (Robin ``xi H' + 3 H = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from .fd2d import fd_weights, xi_nodes, dipole_robin_row

__all__ = ["FDCorrection", "FDSphereCorrection", "solve_point_correction_fd",
           "solve_sphere_correction_fd"]


@dataclass
class FDCorrection:
    xi_m0: float
    xi_m1: float
    H1_prime_m: float
    H0_pp_m: float
    n_unknowns: int


def _grid(scale, xs, W, Lx, Lz):
    X = xi_nodes(scale, xs, W, Lx)
    d = scale * 0.002
    Z = [0.0]
    while Z[-1] > -Lz:
        Z.append(Z[-1] - d)
        d *= 1.0 + 0.08 * scale
    return X, np.array(Z)


def _assemble_solve(X, Z, m, hc, q, R, cdamp, ic=0, Hfix=None):
    """Sparse solve; nodes ``i < ic`` are the contact disc (``f_zeta = q``, ``H = Hfix``),
    ``X[ic]`` is the contact point (``H = hc``, sheet kinematic condition with one-sided ``H'``)."""
    nx, nz = len(X), len(Z)
    nf = nx * nz
    N = nf + nx
    fid = lambda i, j: j * nx + i  # noqa: E731
    hid = lambda i: nf + i  # noqa: E731
    rows, cols, vals = [], [], []
    rhs = np.zeros(N)

    def add(r, c, v):
        rows.append(r)
        cols.append(c)
        vals.append(v)

    wz = fd_weights(0.0, Z[:3], 1)
    wx1 = [None] + [fd_weights(X[i], X[i - 1:i + 2], 1) for i in range(1, nx - 1)]
    wx2 = [None] + [fd_weights(X[i], X[i - 1:i + 2], 2) for i in range(1, nx - 1)]
    for j in range(nz):
        ze = Z[j]
        wzz = fd_weights(ze, Z[j - 1:j + 2], 2) if 0 < j < nz - 1 else None
        for i in range(nx):
            r = fid(i, j)
            xi = X[i]
            if j == 0:
                if i == nx - 1:
                    add(r, r, 1.0)
                    continue
                for k in range(3):
                    add(r, fid(i, k), wz[k])
                rhs[r] = q[i]
                if i < ic:
                    continue
                add(r, hid(i), -m)
                if i > 0:
                    if i == ic:
                        wr = fd_weights(xi, X[i:i + 3], 1)
                        for k in range(3):
                            add(r, hid(i + k), 0.5 * xi * wr[k])
                    else:
                        for k in range(3):
                            add(r, hid(i - 1 + k), 0.5 * xi * wx1[i][k])
                continue
            if i == nx - 1 or j == nz - 1:
                dipole_robin_row(add, fid, r, i, j, X, Z)
                continue
            for k in range(3):
                add(r, fid(i, j - 1 + k), wzz[k])
            if i == 0:
                h = X[1]
                add(r, fid(0, j), -4.0 / h ** 2)
                add(r, fid(1, j), 4.0 / h ** 2)
            else:
                for k in range(3):
                    add(r, fid(i - 1 + k, j), wx2[i][k] + wx1[i][k] / xi)
    for i in range(nx):
        r = hid(i)
        xi = X[i]
        if i <= ic:
            add(r, hid(i), 1.0)
            rhs[r] = hc if i == ic else Hfix[i]
            continue
        if i == nx - 1:
            w1 = fd_weights(xi, X[i - 2:i + 1], 1)
            for k in range(3):
                add(r, hid(i - 2 + k), xi * w1[k])
            add(r, hid(i), 3.0)
            continue
        add(r, fid(i, 0), m - 0.5)
        for k in range(3):
            add(r, fid(i - 1 + k, 0), -0.5 * xi * wx1[i][k])
            add(r, hid(i - 1 + k), -wx2[i][k] / xi)
        if cdamp[i] > 0 and 2 <= i <= nx - 3:
            w3 = fd_weights(xi, X[i - 2:i + 3], 3)
            for k in range(5):
                add(r, hid(i - 2 + k), cdamp[i] / xi * w3[k])
        rhs[r] = R[i]
    A = sparse.csc_matrix((vals, (rows, cols)), shape=(N, N))
    sol = spsolve(A, rhs)
    return sol[:nf].reshape(nz, nx), sol[nf:], N


def _d1(X, u):
    """Second-order first derivative on the nonuniform nodes (one-sided at the ends)."""
    out = np.empty_like(u)
    for i in range(len(X)):
        sl = slice(0, 3) if i == 0 else (slice(len(X) - 3, len(X)) if i == len(X) - 1
                                         else slice(i - 1, i + 2))
        out[i] = fd_weights(X[i], X[sl], 1) @ u[sl]
    return out


def _d2(X, u):
    out = np.empty_like(u)
    for i in range(len(X)):
        sl = slice(0, 4) if i == 0 else (slice(len(X) - 4, len(X)) if i == len(X) - 1
                                         else slice(i - 1, i + 2))
        out[i] = fd_weights(X[i], X[sl], 2) @ u[sl]
    return out


def _first_minimum(X, H):
    dH = np.diff(H)
    k = int(np.argmax((dH[:-1] < 0) & (dH[1:] >= 0))) + 1
    cf = np.polyfit(X[k - 1:k + 2], H[k - 1:k + 2], 2)
    return float(-cf[1] / (2 * cf[0])), k


def solve_point_correction_fd(scale: float = 1.0, xs: float = 5.5, sponge: float = 0.25,
                              Lx: float = 40.0, Lz: float = 40.0) -> FDCorrection:
    """Point-impactor ``xi_m0`` and ``xi_m1`` by 2-D finite differences (second order)."""
    W = 16 * 8 * np.pi / xs ** 3
    X, Z = _grid(scale, xs, W, Lx, Lz)
    nx = len(X)
    u = np.clip((X - xs) / W, 0, 1)
    cdamp = 2.0 * sponge * u ** 3 * (10 - 15 * u + 6 * u * u) / np.maximum(X, 1e-9) ** 3
    zero = np.zeros(nx)
    f0, H0, N = _assemble_solve(X, Z, 1.0, -1.0, zero, zero, cdamp)
    # right-hand sides of the correction from the 2-D field
    fs = f0[0]
    f0x = _d1(X, fs)
    f0x[0] = 0.0  # symmetry axis
    wz1 = fd_weights(0.0, Z[:4], 1)
    wz2 = fd_weights(0.0, Z[:5], 2)
    f0z = wz1 @ f0[:4]
    f0zz = wz2 @ f0[:5]
    f0zx = _d1(X, f0z)
    H0p = _d1(X, H0)
    q = -H0 * f0zz + H0p * f0x
    R = 0.5 * X * H0 * f0zx - 0.5 * (f0x ** 2 + f0z ** 2)
    q[-1] = 0.0
    _, H1, _ = _assemble_solve(X, Z, 1.5, 0.0, q, R, cdamp)
    xm, k = _first_minimum(X, H0)
    H0pp = _d2(X, H0)
    H1p = _d1(X, H1)
    sl = slice(k - 2, k + 3)
    H1pm = float(np.polyval(np.polyfit(X[sl], H1p[sl], 2), xm))
    H0ppm = float(np.polyval(np.polyfit(X[sl], H0pp[sl], 2), xm))
    return FDCorrection(xi_m0=xm, xi_m1=-H1pm / H0ppm, H1_prime_m=H1pm, H0_pp_m=H0ppm,
                        n_unknowns=N)


def _xi_nodes_sphere(scale, xc, xs, W, Lx, hmax=0.05, hmin=0.002, grade=0.25):
    """Nodes with one at ``xc``, graded toward it from both sides (log singularities there)."""
    def h(x):
        lam = 8 * np.pi / max(x, 1e-9) ** 3 / 12.0
        return scale * min(hmax, lam, max(hmin, grade * abs(x - xc)))

    left = [xc]
    while left[-1] > 0:
        left.append(left[-1] - h(left[-1]))
    if left[-2] < 0.5 * h(left[-2]):
        left.pop()
    left[-1] = 0.0
    right = [xc]
    while right[-1] < xs + W:
        right.append(right[-1] + h(right[-1]))
    step = right[-1] - right[-2]
    while right[-1] < Lx:
        step *= 1.04
        right.append(right[-1] + step)
    X = np.array(left[::-1] + right[1:])
    return X, len(left) - 1


@dataclass
class FDSphereCorrection:
    alpha: float
    xi_c0: float
    slope_mismatch: float  # H0'(xi_c0+) - xi_c0/alpha of the FD leading order (its own error)
    xi_c1: float
    xi_m0: float
    xi_m1: float
    H1_prime_c: float
    H0_pp_c: float
    n_unknowns: int


def _piecewise_d1(X, u, ic):
    """Derivative on ``[0, xc]`` and ``[xc, Lx]`` separately (value at ``xc`` from outside)."""
    out = np.empty_like(u)
    out[:ic + 1] = _d1(X[:ic + 1], u[:ic + 1])
    out[ic:] = _d1(X[ic:], u[ic:])
    return out


def solve_sphere_correction_fd(alpha: float, xi_c0: float, scale: float = 1.0,
                               xs: float = 6.0, sponge: float = 0.25, Lx: float = 40.0,
                               Lz: float = 40.0) -> FDSphereCorrection:
    """Sphere: leading order and first correction by 2-D finite differences, for a given
    contact radius ``xi_c0`` (from the ring-kernel solver; the FD leading order's slope
    mismatch at contact is reported as a measure of its own error)."""
    W = 16 * 8 * np.pi / xs ** 3
    X, ic = _xi_nodes_sphere(scale, xi_c0, xs, W, Lx)
    d = scale * 0.002
    Z = [0.0]
    while Z[-1] > -Lz:
        Z.append(Z[-1] - d)
        d *= 1.0 + 0.08 * scale
    Z = np.array(Z)
    nx = len(X)
    u = np.clip((X - xs) / W, 0, 1)
    cdamp = 2.0 * sponge * u ** 3 * (10 - 15 * u + 6 * u * u) / np.maximum(X, 1e-9) ** 3
    hc = -1.0 + xi_c0 ** 2 / (2 * alpha)
    Hdisc = -1.0 + X ** 2 / (2 * alpha)
    disc = np.arange(nx) < ic
    q0 = np.where(disc, -1.0, 0.0)
    zero = np.zeros(nx)
    f0, H0, N = _assemble_solve(X, Z, 1.0, hc, q0, zero, cdamp, ic, Hdisc)
    H0 = np.where(disc, Hdisc, H0)
    fs = f0[0]
    f0x = _piecewise_d1(X, fs, ic)
    f0x[0] = 0.0
    wz1 = fd_weights(0.0, Z[:4], 1)
    wz2 = fd_weights(0.0, Z[:5], 2)
    f0z = wz1 @ f0[:4]
    f0zz = wz2 @ f0[:5]
    f0zx = _piecewise_d1(X, f0z, ic)
    H0p = _piecewise_d1(X, H0, ic)
    H0p[:ic] = X[:ic] / alpha
    q = -H0 * f0zz + H0p * f0x
    R = np.where(disc, 0.0, 0.5 * X * H0 * f0zx - 0.5 * (f0x ** 2 + f0z ** 2))
    q[-1] = 0.0
    _, H1, _ = _assemble_solve(X, Z, 1.5, 0.0, q, R, cdamp, ic, zero)
    H1[:ic] = 0.0
    w1 = fd_weights(X[ic], X[ic:ic + 3], 1)
    w2 = fd_weights(X[ic], X[ic:ic + 4], 2)
    H1pc = float(w1 @ H1[ic:ic + 3])
    H0ppc = float(w2 @ H0[ic:ic + 4])
    slope = float(w1 @ H0[ic:ic + 3]) - xi_c0 / alpha
    xm, k = _first_minimum(X[ic:], H0[ic:])
    k += ic
    H0pp = _d2(X, H0)
    H1p = _d1(X, H1)
    sl = slice(k - 2, k + 3)
    H1pm = float(np.polyval(np.polyfit(X[sl], H1p[sl], 2), xm))
    H0ppm = float(np.polyval(np.polyfit(X[sl], H0pp[sl], 2), xm))
    return FDSphereCorrection(alpha=float(alpha), xi_c0=float(xi_c0), slope_mismatch=slope,
                              xi_c1=H1pc / (1.0 / alpha - H0ppc), xi_m0=xm,
                              xi_m1=-H1pm / H0ppm, H1_prime_c=H1pc, H0_pp_c=H0ppc,
                              n_unknowns=N)
