"""Convergence and cost of the transverse-wave similarity solver: error against the
truncation L and against resolution, for the point impactor and at large alpha, the Wagner
trend, and timings.

Run from the repository root (the path makes sure this checkout's ``coarsen`` is used; the
solver limits BLAS to one thread itself):
``PYTHONPATH=. python analysis/studies/similarity_convergence.py [--quick]`` prints tables 1-6 (no
timed test); ``PYTHONPATH=. python analysis/studies/similarity_convergence.py correction`` prints the
refinement study of the first correction (table 7, ~15 min; ``--alphas 4,10`` for a subset):

1. point impactor, truncation: the far-zone length L = far * xi_s and the wave-zone length
   (``waves`` wavelengths before the layer) varied at fixed resolution; for contrast the
   set-up without the absorbing layer (bare truncation);
2. point impactor, resolution (nodes per panel and panels per wavelength);
3. large alpha (50, 100): two resolutions x two truncations (the refinement study of the
   tests) with the spreads and xi_c against L;
4. the 2-D finite-difference cross-check at three grid scales with Richardson extrapolation;
5. Wagner limit: xi_c / sqrt(3 alpha) - 1 and its log-slope;
6. CPU (process) and wall time per alpha of the default set-up and of the sweep
   (``coarsen similarity --sweep``: with the error estimates).
7. first correction at alpha = 0, 0.1, 1, 4, 10: ``xi_c1``, ``xi_m1``, ``H1'(xi_c0)`` and the
   deceleration bracket ``B`` on the default set-up and on finer, more graded and longer ones;
   the spread over the refined set-ups gives the digits, compared with the values of the
   earlier layout (contact-anchored, L at the end of the layer; recorded with commit 21aeb4f by
   ``correction_summary(alpha, 1000/7720, 0.007)``), whose own check claimed 2.3 digits at
   alpha = 4 and 1.5 at alpha = 10.
Differences are against the most refined / longest run of each table (table 2: p=20).
"""

from __future__ import annotations

import math
import sys
import time

from coarsen.similarity import Resolution, solve, solve_point, wagner_contact_constant
from coarsen.reference.fd2d import solve_point_fd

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
    print("   bare truncation (no absorbing layer):")
    for far in (2.0, 5.0):
        _row(f"bare   far={far:g}", solve_point(Resolution(far=far, sponge=0.0)), ref)
    print(f"   reference: far=10, waves=60, sponge_waves=40, L={ref.L:.1f}")

    print("\n2. point impactor, resolution (default truncation)")
    res_list = [(12, 0.6), (16, 0.6), (16, 0.8), (20, 0.8), (20, 1.0), (24, 1.2)]
    runs = [(p, q, solve_point(Resolution(p=p, ppw=q))) for p, q in res_list]
    ref = runs[-2][2]
    for p, q, r in runs:
        _row(f"p={p} ppw={q}", r, ref)
    print("   reference p=20 ppw=1.0; p=16..24 (ppw >= 0.8) agree to <= 1e-10 (before the layer's")
    print("   upwind derivative and the far row on a long panel, commit 058fe27, p=24 was off by")
    print("   3e-7 in R and 1.4e-7 in H'(0))")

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


#: the first correction of the earlier layout (``LEGACY``, removed), recorded with commit 21aeb4f
OLD_LAYOUT = {0.0: {"xi_m1": 0.049254954276153215},
              0.1: {"xi_c1": -0.007686068178118402, "xi_m1": 0.051477981659563125},
              1.0: {"xi_c1": -0.2878235821374401, "xi_m1": 0.09664906263741957},
              4.0: {"xi_c1": -0.20660199384101202, "xi_m1": -0.05775444787904461},
              10.0: {"xi_c1": -0.11716357692115854, "xi_m1": -0.09405207516059332}}
#: the refined set-ups all have 13 contact levels (10 in the leading order's default): once the
#: leading order stopped drifting with p (the absorbing layer's upwind derivative), grade 10 was
#: the outlier, grade 10 -> 13 moving xi_c1 by 1.4e-5 relative at alpha = 10 (1.6e-6 at 4),
#: 13 -> 16 by 9e-8 (2e-7); the more graded set-up has 16
CORRECTION_SETUPS = {
    "default": {},
    "p20 ppw1.2 g13": dict(p=20, ppw=1.2, grade=13),
    "p24 ppw1.6 g13": dict(p=24, ppw=1.6, grade=13),
    "p20 ppw1.2 g16": dict(p=20, ppw=1.2, grade=16),
    "p20 ppw1.2 g13 long": dict(p=20, ppw=1.2, grade=13, waves=55, sponge_waves=40, far=6.5),
    "p20 ppw1.2 g13 waves80": dict(p=20, ppw=1.2, grade=13, waves=80),
}


def correction_study(alphas=(0.0, 0.1, 1.0, 4.0, 10.0), out=None, command=""):
    """Table 7 (see the module docstring); with ``out`` also written as the results file
    ``out`` (docs/results/correction.md), its header naming ``command``."""
    from coarsen.io.results_page import ResultsPage
    from coarsen.similarity.correction import correction_fields, correction_resolution
    from coarsen.similarity.deceleration import bracket_routes

    keys = ("xi_c1", "xi_m1", "H1_prime_c", "B")
    page = ResultsPage(command)
    rows, cpu_rows = [], []
    print("7. first correction: values on each set-up; digits = -log10(spread / |value|) over "
          "the refined set-ups (all but the default)")
    for a in alphas:
        vals = {}
        for name, kw in CORRECTION_SETUPS.items():
            t = time.process_time()
            lf, c = correction_fields(a, Resolution(**kw))
            v = {"xi_c1": c.xi_c1, "xi_m1": c.xi_m1, "H1_prime_c": c.H1_prime_c,
                 "B": bracket_routes(lf)["direct"] if a > 0 else float("nan")}
            vals[name] = v
            cpu = time.process_time() - t
            print(f"   alpha={a:<5g} {name:20s} n={c.n_nodes:5d} " + " ".join(
                f"{k}={v[k]:+.9f}" for k in keys) + f"  cpu {cpu:5.1f}s",
                flush=True)
            cpu_rows.append((a, name, c.n_nodes, cpu))
        refined = [v for n, v in vals.items() if n != "default"]
        for k in keys:
            if a == 0 and k in ("xi_c1", "B"):
                continue
            xs = [v[k] for v in refined]
            mid = 0.5 * (max(xs) + min(xs))
            spread = max(xs) - min(xs)
            dig = -math.log10(max(spread, 1e-16) / abs(mid))
            dflt = -math.log10(max(abs(vals["default"][k] - mid), 1e-16) / abs(mid))
            cres = correction_resolution(a)
            cname = next((n for n, kw in CORRECTION_SETUPS.items() if Resolution(**kw) == cres),
                         None)
            if cname is not None and cname != "default":
                cd = -math.log10(max(abs(vals[cname][k] - mid), 1e-16) / abs(mid))
                dflt_txt = f"; correction_resolution ({cname}) {cd:.1f} digits"
            else:
                dflt_txt = ""
                cd = None
            old = OLD_LAYOUT.get(a, {}).get(k)
            txt = ""
            od = None
            if old is not None:
                od = -math.log10(max(abs(old - mid), 1e-16) / abs(mid))
                txt = (f"; earlier layout {old:+.9f}: {od:.1f} digits "
                       f"(gained {min(dig, dflt) - od:+.1f})")
            print(f"   alpha={a:<5g} {k:10s} refined {mid:+.9f} +- {spread / 2:.1e} ({dig:.1f} "
                  f"digits); default set-up {dflt:.1f} digits{dflt_txt}{txt}", flush=True)
            if k in ("xi_c1", "xi_m1"):
                rows.append([f"{a:g}", k, f"{mid:.9f} +- {spread / 2:.1e}", f"{dig:.1f}",
                             f"{dflt:.1f}" + (f" ({cd:.1f} with {cname})" if cd is not None else ""),
                             f"{od:.1f}" if od is not None else ""])
    if out is None:
        return
    page.note("Digits = -log10(|difference| / |value|): of the refined set-ups' spread, and of each "
              "other set-up against the refined set-ups' midpoint. Set-ups (Resolution keywords, "
              "the rest the leading order's default): "
              + "; ".join(f"{n}: {kw or 'the default'}" for n, kw in CORRECTION_SETUPS.items())
              + ". The earlier layout: the first correction before it ran on the leading order's "
              "own grid (values recorded in OLD_LAYOUT of the script).")
    page.table(["alpha", "quantity", "value (refined set-ups)", "digits: refined",
                "default set-up (correction_resolution)", "earlier layout"], rows)
    page.heading("CPU seconds of each solve (one process; correction_fields with its leading order)")
    setups = list(CORRECTION_SETUPS)
    page.table(["alpha"] + setups,
               [[f"{a:g}"] + [f"{c:.1f}" for (b, _, _, c) in cpu_rows if b == a]
                for a in alphas])
    print("wrote", page.write(out))


if __name__ == "__main__":
    if "correction" in sys.argv:
        out = "docs/results/correction.md"
        if "--out" in sys.argv:
            out = sys.argv[sys.argv.index("--out") + 1]
        cmd = "PYTHONPATH=. python analysis/studies/similarity_convergence.py correction"
        if "--alphas" in sys.argv:
            sel = sys.argv[sys.argv.index("--alphas") + 1]
            cmd += f" --alphas {sel}"
            alphas = tuple(float(a) for a in sel.split(","))
        else:
            alphas = (0.0, 0.1, 1.0, 4.0, 10.0)
        correction_study(alphas, None if out == "-" else out, cmd)
    else:
        main(quick="--quick" in sys.argv)
