"""Convergence and cost of the transverse-wave similarity solver (issue 5): error against the
truncation L and against resolution, for the point impactor and at large alpha, the Wagner
trend, and timings.

Run from the repository root with single-threaded BLAS:
``OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 PYTHONPATH=. python analysis/similarity_convergence.py
[--quick]`` (the path makes sure this checkout's ``coarsen`` is used). Prints tables (no
timed test):

1. point impactor, truncation: the far-zone length L = far * xi_s and the wave-zone length
   (``waves`` wavelengths before the layer) varied at fixed resolution; for contrast the
   earlier short set-up (``LEGACY``: L = end of the layer) with and without the layer;
2. point impactor, resolution (nodes per panel and panels per wavelength);
3. large alpha (50, 100): two resolutions x two truncations (the refinement study of the
   tests) with the spreads, xi_c against L, and the ``LEGACY`` layout for contrast;
4. the 2-D finite-difference cross-check at three grid scales with Richardson extrapolation;
5. Wagner limit: xi_c / sqrt(3 alpha) - 1 and its log-slope;
6. CPU (process) and wall time per alpha of the default set-up and of the sweep
   (``coarsen similarity --sweep``: with the error estimates).
Differences are against the most refined / longest run of each table (table 2: p=20).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

from coarsen.similarity import Resolution, solve, solve_point, wagner_contact_constant
from coarsen.similarity.fd2d import solve_point_fd
from coarsen.similarity.solve import LEGACY

KEYS = ("xi_m", "retraction_noslip", "H_prime_0")
SKEYS = ("xi_c", "xi_m", "retraction_wrap")


def _row(label, r, ref=None, dt=None, keys=KEYS):
    vals = " ".join(f"{getattr(r, k):.10f}" for k in keys)
    err = ""
    if ref is not None:
        err = " ".join(f"{abs(getattr(r, k) - getattr(ref, k)) / abs(getattr(ref, k)):9.2e}"
                       for k in keys)
    t = f"{dt:6.2f}s" if dt is not None else ""
    print(f"{label:34s} n={r.n_nodes:5d} L={r.L:7.2f} {vals}  {err} {t}")


def _timed(alpha, res):
    t = time.process_time()
    r = solve(alpha, res)
    return r, time.process_time() - t


def main(quick=False):
    print("columns: values ... then |relative difference vs reference| ...; process time")
    print("\n1. point impactor, truncation (columns xi_m, R_noslip, H'(0))")
    fars = (2.0, 3.0, 5.0, 8.0) if quick else (2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0)
    ref = solve_point(Resolution(far=10.0, waves=60, sponge_waves=40))
    for far in fars:
        _row(f"far={far:g} (L = far xi_s)", solve_point(Resolution(far=far)), ref)
    for wv in (20, 30, 40, 60):
        _row(f"waves={wv} (xi_s={Resolution(waves=wv).layout(0)[0]:.2f})",
             solve_point(Resolution(waves=wv)), ref)
    print("   LEGACY (L = end of the layer, contact-anchored) and bare truncation (no layer):")
    for xs in (5.0, 6.0, 7.0, 8.0):
        _row(f"legacy xi_s={xs:g}", solve_point(replace(LEGACY, xs_point=xs)), ref)
        _row(f"bare   xi_s={xs:g}", solve_point(replace(LEGACY, xs_point=xs, sponge=0.0)), ref)
    print(f"   reference: far=10, waves=60, sponge_waves=40, L={ref.L:.1f}")

    print("\n2. point impactor, resolution (default truncation)")
    res_list = [(12, 0.6), (16, 0.6), (16, 0.8), (20, 0.8), (20, 1.0), (24, 1.2)]
    runs = [(p, q, solve_point(Resolution(p=p, ppw=q))) for p, q in res_list]
    ref = runs[-2][2]
    for p, q, r in runs:
        _row(f"p={p} ppw={q}", r, ref)
    print("   reference p=20 ppw=1.0; p=24 differs from all the others by ~2e-7 in R and")
    print("   ~1e-7 in H'(0) while p=12..20 agree to ~1e-8 (not investigated)")

    print("\n3. large alpha: two resolutions x two truncations (columns xi_c, xi_m, R_wrap)")
    fine, long_ = dict(p=20, ppw=0.9), dict(waves=55, sponge_waves=40, far=6.5)
    for alpha in ((100.0,) if quick else (50.0, 100.0)):
        four = {}
        for rn, kw in (("base", {}), ("fine", fine)):
            for tn, kt in (("short", {}), ("long", long_)):
                four[rn, tn] = _timed(alpha, Resolution(**kw, **kt))
        ref = four["fine", "long"][0]
        for (rn, tn), (r, dt) in four.items():
            _row(f"alpha={alpha:g} {rn}/{tn}", r, ref, dt, SKEYS)
        for k in SKEYS:
            v = [getattr(r, k) for r, _ in four.values()]
            print(f"   spread {k:16s} (max - min)/mean = {(max(v) - min(v)) / abs(sum(v) / 4):.1e}")
        print(f"   xi_c against the truncation L (alpha = {alpha:g}):")
        for far in (1.5, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0):
            r, dt = _timed(alpha, Resolution(far=far))
            _row(f"   far={far:g}", r, ref, dt, SKEYS)
        r, dt = _timed(alpha, LEGACY)
        _row("   LEGACY layout (old default)", r, ref, dt, SKEYS)
    print(f"   fine = {fine}, long = {long_}")

    print("\n4. 2-D finite differences (point impactor), error vs the surface solver")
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

    print("\n5. Wagner limit: xi_c / (sqrt(3) alpha^1/2) - 1")
    k = wagner_contact_constant()
    prev = None
    for alpha in (5.0, 10.0, 20.0, 50.0, 100.0):
        dev = solve(alpha).xi_c / (k * math.sqrt(alpha)) - 1
        slope = "" if prev is None else f"  log-slope {math.log(dev / prev[1]) / math.log(alpha / prev[0]):+.2f}"
        print(f"   alpha={alpha:6g}  deviation {dev:.4e}{slope}")
        prev = (alpha, dev)

    print("\n6. time per alpha (default set-up; process time = uncontended CPU estimate)")
    from coarsen.similarity.command import SWEEP_ALPHAS, sweep_table

    for a in (0.0,) + SWEEP_ALPHAS:
        t, w = time.process_time(), time.perf_counter()
        r = solve(a)
        print(f"   alpha={a:6g} xi_c={r.xi_c:.8f} xi_m={r.xi_m:.8f} R_wrap={r.retraction_wrap:.8f}"
              f"  n={r.n_nodes:5d}  cpu {time.process_time() - t:5.2f}s  wall "
              f"{time.perf_counter() - w:5.2f}s")
    t, w = time.process_time(), time.perf_counter()
    rows, _ = sweep_table()
    print(f"   sweep with error estimates ({len(rows)} alphas): cpu {time.process_time() - t:.1f}s"
          f"  wall {time.perf_counter() - w:.1f}s; flagged rows: "
          f"{sum(1 for r in rows if r['status'] != 'ok')}; largest relative estimate "
          f"{max(r['rel_error_estimate'] for r in rows):.1e}")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
