"""Convergence of the transverse-wave similarity solver (issue 5): error against truncation L
and against resolution, for the point impactor, plus timings of single alphas.

Run from the repository root: ``PYTHONPATH=. python analysis/similarity_convergence.py
[--quick]`` (the path makes sure this checkout's ``coarsen`` is used). Prints tables (no
timed test):

1. truncation: the absorbing layer start xi_s (hence L) varied at fixed resolution, with the
   multipole tail + absorbing layer (the method) and, for contrast, a bare truncation
   (no layer: H(L) = tail, oscillations reflected), which wanders at the 1e-4 level;
2. resolution: panels per wavelength and nodes per panel at fixed truncation;
3. the 2-D finite-difference cross-check at three grid scales with Richardson extrapolation;
4. wall time of one alpha.
Differences are against the most refined run of each table.
"""

from __future__ import annotations

import sys
import time

from coarsen.similarity import Resolution, solve, solve_point
from coarsen.similarity.fd2d import solve_point_fd

KEYS = ("xi_m", "retraction_noslip", "H_prime_0")


def _row(label, r, ref=None, dt=None):
    vals = " ".join(f"{getattr(r, k):.10f}" for k in KEYS)
    err = ""
    if ref is not None:
        err = " ".join(f"{abs(getattr(r, k) - getattr(ref, k)):9.2e}" for k in KEYS)
    t = f"{dt:6.2f}s" if dt is not None else ""
    print(f"{label:28s} n={r.n_nodes:5d} L={r.L:6.2f} {vals}  {err} {t}")


def main(quick=False):
    print("columns: xi_m  R_noslip  H'(0)  |diff vs reference| ...")
    print("\n1. truncation (absorbing layer start xi_s; L = end of layer)")
    xs_list = (4.0, 5.0, 6.0, 7.0) if quick else (4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0)
    runs = [(xs, solve_point(Resolution(xs_point=xs, ppw=0.8, p=20))) for xs in xs_list]
    ref = runs[-1][1]
    for xs, r in runs:
        _row(f"layer xi_s={xs}", r, ref)
    print("   bare truncation (no layer, H(L) = multipole tail):")
    for xs in xs_list:
        r = solve_point(Resolution(xs_point=xs, ppw=0.8, p=20, sponge=0.0))
        _row(f"bare L={r.L:.2f}", r, ref)

    print("\n2. resolution (xi_s = 6)")
    res_list = [(12, 0.4), (16, 0.4), (16, 0.6), (20, 0.8), (24, 1.0)]
    runs = [(p, q, solve_point(Resolution(p=p, ppw=q))) for p, q in res_list]
    ref = runs[-1][2]
    for p, q, r in runs:
        _row(f"p={p} ppw={q}", r, ref)

    print("\n3. 2-D finite differences (point impactor), error vs the surface solver")
    bie = solve_point()
    scales = (2.0, 1.0) if quick else (2.0, 1.0, 0.5)
    fds = [(s, solve_point_fd(scale=s)) for s in scales]
    for s, r in fds:
        print(f"   scale={s:4.2f} unknowns={r.n_unknowns:7d} xi_m={r.xi_m:.7f} "
              f"(err {r.xi_m - bie.xi_m:+.2e})  H'(0)={r.H_prime_0:.7f} "
              f"(err {r.H_prime_0 - bie.H_prime_0:+.2e})")
    (_, a), (_, b) = fds[-2], fds[-1]
    for k in ("xi_m", "H_prime_0"):
        rich = getattr(b, k) + (getattr(b, k) - getattr(a, k)) / 3
        print(f"   Richardson {k}: {rich:.8f}  surface solver {getattr(bie, k):.8f}  "
              f"diff {rich - getattr(bie, k):+.2e}")

    print("\n4. wall time per alpha (default resolution)")
    for a in (0.0, 0.1, 1.0, 5.0):
        t = time.perf_counter()
        r = solve(a)
        print(f"   alpha={a:5g} xi_c={r.xi_c:.8f} xi_m={r.xi_m:.8f} "
              f"R_wrap={r.retraction_wrap:.8f}  {time.perf_counter() - t:.2f}s")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
