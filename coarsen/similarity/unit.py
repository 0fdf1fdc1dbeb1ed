"""The linear problem at a fixed contact radius, assembled from kernels computed once.

What: :class:`ContactProblem` is the discrete form of (B1)-(B4) for a given contact radius
``xi_c`` (point impactor: ``xi_c = 0``): the unknowns are ``s = H''`` at the panel nodes and the
tail coefficients ``A3, A5`` (``H ~ A3 xi^-3 + A5 xi^-5`` beyond ``L``), and for a sphere also
``mu = 1/alpha``. ``H`` and ``H'`` are integrated inward from ``L``, where they equal the tail
(spectrally accurate cumulative integration), so decay is built in. Rows:
``s = (xi/2) (f - xi f')`` (B4) with ``f = N[H - xi H'/2]`` (B2) plus the disc (B3); at the first
node beyond the absorbing layer (B4) is replaced by its integral from infinity,
``f/xi = int 2 H'' rho^-3``, which fixes the null space ``f = c xi`` of ``f - xi f'`` that a long
smooth far zone otherwise excites; ``H(xi_c) = hc``; the multipole closure
``A3 = -(2/5) int f rho d rho``. For a sphere both contact conditions,
``H(xi_c) = -1 + xi_c^2 mu/2`` and ``H'(xi_c) = xi_c mu``, are rows, so each trial ``xi_c``
gives the ``alpha = 1/mu`` for which it is the contact radius. (Near the Wagner limit a contact
mismatch excites a nearly free mode; forming ``alpha`` from separate responses to the contact
height and the disc velocity divides two numbers of size ~1e5.)

Why "unit": the ring kernel is homogeneous of degree 0, ``k(s xi, s rho) = k(xi, rho)``, so on
the grid ``xi = sigma u`` (``sigma = xi_c``; panel breaks fixed in ``u``) every potential matrix
is a power of ``sigma`` times its value at ``sigma = 1`` (:class:`UnitKernels`). The contact root
search (:mod:`.roots`) therefore evaluates the kernels (elliptic integrals, near-panel product
rules, cumulative integrals) once, and each trial ``xi_c`` only rescales and refactors
(``O(n^2)`` plus one LU).

The absorbing layer beyond ``xi_s`` is a dashpot on the oscillatory part only: for the WKB waves
``g_osc = -g''/kappa^2 = (xi/2) s'/kappa^2`` (``kappa = xi^3/4``), so the damping term
``sigma xi g_osc``, ``sigma = gamma (xi/4) ramp``, becomes ``2 gamma ramp s' / xi^3``, negligible
on the smooth part (relative ``(kappa xi)^-2``). Its ``d/dxi`` couples the panels from the right
(:func:`layer_diff`): the panel-wise spectral derivative is nilpotent on each panel, and
``s - c s'`` with ``c`` a fixed fraction of the panel length has panel blocks of condition
number growing fast with p. That, and the integrated row of
(B4) on a panel that still resolves the waves (:meth:`ContactProblem.first_far_node`), make a
solve's numbers drift with the nodes per panel p; the right-coupled derivative and the far row
below remove the drift (the measurements: docs/science/similarity_results.md, "Why the
discretisation is laid out as it is").
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from .layout import Resolution, disc_grid, make_breaks
from .surface import PanelGrid, disc_potential, panel_matrices, potential_matrix, tail_potential

__all__ = ["ContactProblem", "UnitKernels", "layer_diff", "sponge_ramp", "unit_for"]


#: the absorbing layer's derivative couples the panels from the right (True) or is panel-wise
LAYER_UPWIND = True
#: the integrated (B4) row goes to the first panel beyond the layer at least this many local
#: wavelengths long (:meth:`ContactProblem.first_far_node`): up to p = 32 fewer than two nodes
#: per wavelength, so the waves are unresolved there
FAR_ROW_WAVES = 16.0


def layer_diff(grid: PanelGrid) -> np.ndarray:
    """The derivative of the absorbing layer's dashpot term, ``d/dxi`` with the panels coupled
    from the right (:meth:`~.surface.PanelGrid.upwind_diff_matrix`)."""
    return grid.upwind_diff_matrix() if LAYER_UPWIND else grid.diff_matrix()


def sponge_ramp(x, xs: float, W: float):
    """The layer's smooth ramp, 0 before ``xs`` and 1 beyond ``xs + W`` (C^2 quintic)."""
    r = np.clip((np.asarray(x, dtype=float) - xs) / W, 0.0, 1.0)
    return r ** 3 * (10 - 15 * r + 6 * r * r)


def _pop(F, grid):
    """``F - x dF/dx`` (panel-wise spectral derivative); invariant under ``x -> sigma x``."""
    p = grid.p
    _, _, Dref, _, _ = panel_matrices(p)
    x = grid.nodes
    F2 = F.reshape(grid.npanel, p, -1) if F.ndim == 2 else F.reshape(grid.npanel, p)
    dF = np.einsum("ij,kj...->ki...", Dref, F2) / grid.half.reshape((-1, 1) + (1,) * (F.ndim - 1))
    dF = dF.reshape(F.shape)
    return F - (x.reshape((-1,) + (1,) * (F.ndim - 1))) * dF


class UnitKernels:
    """The contact-radius independent part of :class:`ContactProblem`, on the grid in
    ``u = xi / xi_c`` (``xi_c = 0``: ``u = xi``).

    Parameters
    ----------
    ubreaks : array_like
        Panel breaks in ``u``.
    cu, us, uW, uL : float
        Contact radius (1, or 0 for the point impactor), layer start, layer width and
        truncation, all in ``u``.
    res : Resolution
    """

    def __init__(self, ubreaks, cu: float, us: float, uW: float, uL: float, res: Resolution):
        self.res, self.cu, self.us, self.uW, self.uL = res, cu, us, uW, uL
        grid = PanelGrid(ubreaks, res.p)
        self.grid = grid
        u, w = grid.nodes, grid.weights
        n = grid.n
        self.C = grid.cumint_matrix()
        M = potential_matrix(grid, u)
        ones = np.ones(n)

        def right_CL(Mx):  # Mx @ CL, CL = int_u^L
            return np.outer(Mx @ ones, w) - grid.right_cumint(Mx)

        def g_from_s(Mx):  # Mx @ Gs, g = H - u H'/2 from s (tail part excluded)
            return right_CL(Mx) * u[None, :] - 0.5 * right_CL(Mx * u[None, :])

        g3 = uL ** -3 + 3 * uL ** -4 * (uL - u) + 1.5 * u * uL ** -4
        g5 = uL ** -5 + 5 * uL ** -6 * (uL - u) + 2.5 * u * uL ** -6
        self.Fs = g_from_s(M)
        self.F3 = M @ g3 + 2.5 * tail_potential(u, uL, 3.0)
        self.F5 = M @ g5 + 3.5 * tail_potential(u, uL, 5.0)
        self.Fd = -disc_potential(u, cu) if cu > 0 else np.zeros(n)
        self.PFs = _pop(self.Fs, grid)
        self.PF3, self.PF5, self.PFd = _pop(self.F3, grid), _pop(self.F5, grid), _pop(self.Fd, grid)
        # disc contributions to the moment int f rho (rho < xi_c)
        self.disc = None
        if cu > 0:
            dg = disc_grid(cu, res.p, res.grade)
            y, wy = dg.nodes, dg.weights
            Md = potential_matrix(grid, y)
            Fsd = g_from_s(Md)
            F3d = Md @ g3 + 2.5 * tail_potential(y, uL, 3.0)
            F5d = Md @ g5 + 3.5 * tail_potential(y, uL, 5.0)
            Fdd = -disc_potential(y, cu)
            wgt = wy * y
            self.disc = (wgt @ Fsd, wgt @ F3d, wgt @ F5d, wgt @ Fdd)
        self.S = None
        if res.sponge > 0:  # coefficient 2 gamma ramp / u^3 times d/du (ramp fixed in u)
            ramp = sponge_ramp(u, us, uW)
            self.S = (2.0 * res.sponge * ramp / u ** 3)[:, None] * layer_diff(grid)

    def spec(self):
        """What rebuilds these kernels: ``(ubreaks, cu, us, uW, uL)``."""
        return (self.grid.breaks.copy(), self.cu, self.us, self.uW, self.uL)


def unit_for(xc: float, npan: int, res: Resolution) -> UnitKernels:
    """Kernels for contact radius ``xc`` (breaks from :func:`~.layout.make_breaks` with
    ``npan`` regular panels), stored in ``u = xi / xc``."""
    breaks, xs, L = make_breaks(xc, npan, res)
    W = res.layout(xc)[1]
    sig = xc if xc > 0 else 1.0
    return UnitKernels(breaks / sig, 1.0 if xc > 0 else 0.0, xs / sig, W / sig, L / sig, res)


class ContactProblem:
    """Discrete linear problem for a fixed contact radius ``xc`` (point impactor: ``xc = 0``).

    Parameters
    ----------
    xc : float
        Contact radius.
    npan : int
        Regular panels, used only when ``unit`` is not given.
    res : Resolution
    unit : UnitKernels, optional
        The grid fixed in ``u = xi/xc`` and its kernels; built for ``xc`` itself if omitted.

    Attributes
    ----------
    grid : PanelGrid
        The physical grid on ``(xc, L)``.
    xs, W, L : float
        Layer start, layer width, truncation.
    mu : float or None
        Sphere: ``1/alpha`` for which ``xc`` is the contact radius. ``None`` for the point.
    """

    def __init__(self, xc: float, npan: int, res: Resolution, unit: UnitKernels = None):
        if unit is None:
            unit = unit_for(xc, npan, res)
        self.unit, self.res, self.xc = unit, res, xc
        sig = xc if xc > 0 else 1.0
        self.sigma = sig
        ug = unit.grid
        self.grid = grid = PanelGrid(sig * ug.breaks, ug.p)
        self.xs, self.W, self.L = sig * unit.us, sig * unit.uW, sig * unit.uL
        L = self.L
        x, w = grid.nodes, grid.weights
        n = grid.n
        Fs, F3, F5, Fd = sig ** 3 * unit.Fs, sig ** -2 * unit.F3, sig ** -4 * unit.F5, sig * unit.Fd
        wr = w * x
        row = [wr @ Fs, wr @ F3 + 6 / 7 * L ** -4, wr @ F5 + 10 / 9 * L ** -6, wr @ Fd]
        if unit.disc is not None:
            pw = (3, -2, -4, 1)
            for k in range(4):
                row[k] = row[k] + sig ** (2 + pw[k]) * unit.disc[k]
        half_x = 0.5 * x
        A = np.empty((n + 2, n + 2))
        A[:n, :n] = -(half_x * sig ** 3)[:, None] * unit.PFs
        A[:n, :n][np.diag_indices(n)] += 1.0
        A[:n, n] = -half_x * sig ** -2 * unit.PF3
        A[:n, n + 1] = -half_x * sig ** -4 * unit.PF5
        if unit.S is not None:
            A[:n, :n] -= sig ** -4 * unit.S
        rd_far = None
        far = self.first_far_node()
        if far is not None:
            # at the first node beyond the layer, (B4) integrated from infinity,
            # f / x = int_x^inf 2 H'' rho^-3, replaces (B4): it fixes the constant c of the
            # null space f = c x of f - x f', which the long smooth far zone otherwise excites
            # (integrating (B4) at every far node instead leaves grid-scale modes unconstrained)
            CLw = w[None, :] - self.C[[far]]  # row of int_x^L
            A[far, :] = 0.0
            A[far, :n] = Fs[far] / x[far] - CLw[0] * (2.0 / x ** 3)
            A[far, n] = F3[far] / x[far] - 24.0 / 7.0 * L ** -7
            A[far, n + 1] = F5[far] / x[far] - 60.0 / 9.0 * L ** -9
            rd_far = -Fd[far] / x[far]
        # H(xc) = int_xc^L (rho - xc) s + A3 h3(xc) + A5 h5(xc)
        A[n, :n] = w * (x - xc)
        A[n, n] = L ** -3 + 3 * L ** -4 * (L - xc)
        A[n, n + 1] = L ** -5 + 5 * L ** -6 * (L - xc)
        # A3 + (2/5) int f rho = 0
        A[n + 1, :n] = 0.4 * row[0]
        A[n + 1, n] = 1.0 + 0.4 * row[1]
        A[n + 1, n + 1] = 0.4 * row[2]
        rd = np.concatenate([half_x * sig * unit.PFd, [0.0, -0.4 * row[3]]])
        if rd_far is not None:
            rd[far] = rd_far
        self.mu = None
        if xc > 0:
            # sphere: both contact conditions as rows, with mu = 1/alpha an unknown:
            # H(xc) - (xc^2/2) mu = -1,  H'(xc) - xc mu = 0  (disc velocity 1). Solving for
            # mu directly avoids the ratio of the two large responses to hc and the disc
            # (near the Wagner limit a contact mismatch excites a nearly free mode, ~1e5 at
            # alpha = 150, whose discrete eigenvalue can cross zero near the root: a pole of
            # alpha(xi_c))
            Aa = np.zeros((n + 3, n + 3))
            Aa[: n + 2, : n + 2] = A
            Aa[n, n + 2] = -0.5 * xc * xc
            Aa[n + 2, :n] = -w
            Aa[n + 2, n] = -3 * L ** -4
            Aa[n + 2, n + 1] = -5 * L ** -6
            Aa[n + 2, n + 2] = -xc
            ra = np.concatenate([rd, [0.0]])
            ra[n] = -1.0
            # (LU without the condition warning of linalg.solve: the columns of A3, A5 and mu
            # carry powers of L and xi_c, so rcond is tiny although the solve is accurate)
            Xa = linalg.lu_solve(linalg.lu_factor(Aa, overwrite_a=True, check_finite=False), ra,
                                 check_finite=False)
            self.mu = float(Xa[n + 2])
            self.X = Xa[: n + 2]
            return
        rh = np.zeros(n + 2)
        rh[n] = -1.0  # point impactor: H(0) = -1, no disc
        self.X = linalg.lu_solve(linalg.lu_factor(A, overwrite_a=True, check_finite=False), rh,
                                 check_finite=False)

    def first_far_node(self):
        """Index of the node whose (B4) row is replaced by its integral from infinity: the first
        node of the first panel beyond the absorbing layer on which the waves are unresolved, at
        least :data:`FAR_ROW_WAVES` local wavelengths ``8 pi / xi^3`` long (``None`` if there is
        no such panel).

        Why not simply the first node beyond the layer: there the panels still have about one
        wavelength each, so with many nodes per panel the (B4) rows that remain on that panel
        admit a local wave mode which the one integral row hardly constrains, and the result
        drifts with p. Much farther out (a long smooth far zone before the row) the null space
        ``f = c xi`` is excited again. The spreads over p with each choice:
        docs/science/similarity_results.md, "Why the discretisation is laid out as it is"."""
        g = self.grid
        a, h = g.breaks[:-1], np.diff(g.breaks)
        beyond = a >= self.xs + self.W * (1 - 1e-9)
        ok = np.nonzero(beyond & (h * np.where(beyond, a, 1.0) ** 3 >= FAR_ROW_WAVES * 8 * np.pi))[0]
        return int(ok[0]) * g.p if len(ok) else None

    @property
    def C(self):
        """Cumulative integration matrix ``int_xc^x`` on the physical grid."""
        return self.sigma * self.unit.C

    def slope(self, X) -> float:
        """``H'(xi_c)`` of a solution vector ``(s, A3, A5)``."""
        n, L = self.grid.n, self.L
        return float(-3 * X[n] * L ** -4 - 5 * X[n + 1] * L ** -6 - self.grid.weights @ X[:n])

    def fields(self, X=None):
        """``(s, H'(xi_c), A3, A5, H, H')`` of the solution (default: this problem's own)."""
        X = self.X if X is None else X
        n = self.grid.n
        s, A3, A5 = X[:n], X[n], X[n + 1]
        x, w, L = self.grid.nodes, self.grid.weights, self.L
        C = self.C
        Ss = w @ s - C @ s  # int_x^L s
        H = (A3 * (L ** -3 + 3 * L ** -4 * (L - x)) + A5 * (L ** -5 + 5 * L ** -6 * (L - x))
             + (w @ (x * s) - C @ (x * s)) - x * Ss)
        Hp = -3 * A3 * L ** -4 - 5 * A5 * L ** -6 - Ss
        return s, self.slope(X), A3, A5, H, Hp
