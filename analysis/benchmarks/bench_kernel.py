"""Nanoseconds per mode-step of the RATTLE kernels, their variants and the band kernels, against the machine's bounds.

    NUMBA_NUM_THREADS=1 python analysis/benchmarks/bench_kernel.py [--sizes 1e3,3e3,...] [--csv FILE]
    python analysis/benchmarks/bench_kernel.py --base CHECKOUT [--rounds 5] [--sizes 1e3,1e4] [--repeats 3]

With ``--base`` the bench runs as a child process on this checkout and on another one
(``PYTHONPATH``; the same bench code, so only the kernels differ), alternating the order from
round to round (this, base; base, this; ...), and reports for every kernel and N the median over
rounds of each side's median ns per mode-step and the ratio this / base of each round's pair:
its median and [min-max] over the rounds. A pair is taken close in time, so a ratio holds when
the machine's speed drifts between rounds; the spread of the ratios is the noise to quote.

For each N: the paper coarsening state (uniform spectrum on 0 < k <= 15, projected, at rest) on a
uniform grid of N modes, h omega_max = 0.35, n = 0. Each kernel is warmed up (compiled and run
once), then called ``--repeats`` times with as many steps as fill about ``--target`` seconds;
the table reports the median ns per mode-step (and the min-max range). The state is restored
from a copy before every repeat.

Bounds measured on the same core in the same run:

* ``traffic``: a numba loop with exactly the loads and stores of one fused RATTLE pass (reads
  a, v, k3, k5, q2, q5, writes a, v: 48 B in, 16 B out per mode) and trivial arithmetic; at each
  N this is the memory (cache-level) bound of a one-pass kernel.
* ``triad``: STREAM-like a = b + s c on three 32 MB arrays (beyond the 2 MB/core L2), reported
  as GB/s, and the fused pass's 64 B per mode-step converted to ns at that bandwidth (the bound
  for working sets that do not fit in L2: 64 B x N > 2 MB, i.e. N > 3e4).
* ``fma``: peak double-precision FMA throughput of a vectorised, L1-resident loop of chained
  FMAs (GFlop/s); the fused pass's flop count divided by it is the compute bound.

The band kernels (``coupled.advance_band``, ``advance_band_trig``: the remeshed band with an
out-band share of 5% of (A2) and the P-filter) should cost what the fixed-grid kernels do
(``rattle.advance``, ``trig.advance``): the band's work is its nine sums, and the target
C - S(Pbar) is per step, not per mode. The table shows whether they do.

Flop count of one fused mode-step (``rattle._step_sums`` with the pending update): the update
(s, b, c, e, f, a', v') is 21 flops, the next step's b, c, e, f 12 and the nine sums 26, so
59 flops (an FMA counts 2), as about 35 vector instructions.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

try:  # this layout
    from coarsen.engine.kernels import compiled, rattle, trig  # noqa: E402
    from coarsen.engine.kernels import coupled as outband  # noqa: E402
    from coarsen.engine.modes import initial  # noqa: E402
    from coarsen.engine.modes.constraint import Constraint  # noqa: E402
    from coarsen.engine.modes.grid import ModeArrays, ModeGrid  # noqa: E402
    from coarsen.reference.kernels import compose_rattle as compose, trig_extra  # noqa: E402
except ImportError:  # a --base checkout of the flat layout (before the package was re-layered)
    import coarsen as _base

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(_base.__file__)), "analysis"))
    from coarsen.kernels import compiled, rattle, trig  # noqa: E402
    from coarsen.kernels import outband  # noqa: E402
    from coarsen.modes import initial  # noqa: E402
    from coarsen.modes.constraint import Constraint  # noqa: E402
    from coarsen.modes.grid import ModeArrays, ModeGrid  # noqa: E402
    from variants import compose_rattle as compose, trig_extra  # noqa: E402

FLOPS_PER_MODE_STEP = 59
BYTES_PER_MODE_STEP = 64

def _band(kern, *stages):
    """A band kernel (coarsen.engine.kernels.coupled) called like ``rattle.advance``: an out-band share
    of 5% of (A2) with a P-dependent part and a P-filter, so the per-step target C - S(Pbar) is
    evaluated as in a run. The deficit D is set so that the band's target at P_start is the
    state's own (A2) value c0 (as a remesh leaves it): otherwise the first step has no real root
    and the kernel returns at once (status 1, no step: a time of ~0)."""
    smom = np.array([0.0, 0.05])
    out9 = np.zeros(outband.N_OUT)

    # [c0, n, deficit, t_ref, scale, tau]: moments scaled by scale = |P_start| (set per call)
    target = np.array([1.0, 0.0, 0.95, 0.0, 1.0, 0.0])

    carry = np.zeros(outband.CARRY)

    def advance(a, v, k3, k5, q2, q5, h, t_start, nsteps, c0, n, P_start, out):
        target[0], target[1], target[4], target[5] = c0, n, abs(P_start) or 1.0, 20 * h
        target[2] = c0 + outband.share(smom, P_start / target[4])[0]  # C_band(P_start) = c0
        carry[0] = 0.0  # a fresh call each time (the engine's signature: the loaded code)
        pend = (np.empty_like(a), np.empty_like(v)) if stages else ()
        kern(a, v, k3, k5, q2, q5, h, t_start, nsteps, target, P_start, math.nan, math.nan,
             P_start, smom, *stages, out9, carry, *pend)
        out[0], out[1] = out9[0], out9[1]
    return advance


def _with_carry(kern):
    """``rattle.advance`` called as the engine calls it (with its hand-over array, fresh)."""
    carry = np.zeros(rattle.CARRY)

    def advance(*args):
        carry[0] = 0.0
        kern(*args, carry)
    return advance


KERNELS = {
    "rattle.advance": (_with_carry(rattle.advance), 1),
    "rattle.advance_plain": (rattle.advance_plain, 1),
    "trig.advance": (trig.advance, 1),
    "trig_extra.advance_ref": (trig_extra.advance_ref, 1),
    "trig.advance_composed (per sub)": (trig.advance_composed, 5),
    "compose_rattle (per substep)": (compose.advance, 5),
    "coupled.advance_band": (_band(outband.advance_band), 1),
    "coupled.advance_band_trig": (_band(outband.advance_band_trig, outband.TRIG_ONE), 1),
}


@nb.njit(fastmath={"reassoc", "contract", "nsz"}, cache=True)
def traffic(a, v, k3, k5, q2, q5, nsteps):
    """Loads and stores of one fused pass per step, trivial arithmetic (a sum and two stores)."""
    acc = 0.0
    for s in range(nsteps):
        x = 1e-300 * s
        for j in range(a.size):
            t = a[j] + v[j] + k3[j] + k5[j] + q2[j] + q5[j]
            acc += t
            a[j] = a[j] + x
            v[j] = v[j] - x
    return acc


@nb.njit(fastmath={"reassoc", "contract", "nsz"}, cache=True)
def triad(a, b, c, s, reps):
    for r in range(reps):
        for j in range(a.size):
            a[j] = b[j] + s * c[j]
    return a[0]


@nb.njit(fastmath={"contract"}, cache=True)  # no reassoc: LLVM must not fold the chain
def fma_peak(y, reps):
    """Eight chained FMAs per element of an L1-resident array; independent across elements."""
    p = 0.999999
    q = 1e-7
    for r in range(reps):
        for j in range(y.size):
            x = y[j]
            x = x * p + q
            x = x * p + q
            x = x * p + q
            x = x * p + q
            x = x * p + q
            x = x * p + q
            x = x * p + q
            x = x * p + q
            y[j] = x
    return y[0]


def _state(N):
    dk = 15.0 / N
    grid = ModeGrid.uniform(dk, 15.0)
    con = Constraint(n=0.0)
    a = initial.uniform(grid, 15.0)
    a, v = initial.project(grid, a, np.zeros_like(a), con, 0.0)
    return grid, ModeArrays.of(grid), a, v


def _stats(ts):
    return statistics.median(ts), min(ts), max(ts)


def bench(sizes, repeats, target):
    """Round-robin: in each of ``repeats`` rounds every kernel, the traffic loop, the triad and
    the FMA loop run once, so that load from other processes hits all of them alike."""
    rows = []
    y = np.full(512, 1.0)
    fma_reps = 20_000
    nt = 4_000_000  # 3 arrays x 32 MB: far beyond the 2 MB/core L2
    ta, tb, tc = np.zeros(nt), np.ones(nt), np.ones(nt)
    bounds = {"triad": [], "fma": []}
    for N in sizes:
        grid, c, a0, v0 = _state(N)
        h = 0.35 / grid.k_max ** 2.5
        nsteps = max(20, int(target / (N * 2e-9)))
        out = np.zeros(rattle.N_OUT)
        a = a0.copy()
        v = v0.copy()
        calls = {}
        for name, (kern, passes) in KERNELS.items():
            ns_k = max(4, nsteps // passes)

            def call(kern=kern, ns_k=ns_k):
                a[:] = a0
                v[:] = v0
                kern(a, v, c.k3, c.k5, c.q2, c.q5, h, 0.0, ns_k, 1.0, 0.0, -168.0, out)
                if out[0] != 0 or out[1] != ns_k:  # a kernel that stopped early times nothing
                    print(f"# N={N}: {name} status {out[0]}, {out[1]:.0f} of {ns_k} steps",
                          file=sys.stderr)

            calls[name] = (call, 1e9 / (N * ns_k * passes))
        calls["bound: traffic loop"] = (lambda: traffic(a, v, c.k3, c.k5, c.q2, c.q5, nsteps),
                                        1e9 / (N * nsteps))
        times = {name: [] for name in calls}
        for name, (fn, _) in calls.items():
            fn()  # warm-up (compilation is cached; this also pages the arrays in)
        triad(ta, tb, tc, 0.5, 1)
        fma_peak(y, 10)
        for _ in range(repeats):
            for name, (fn, _) in calls.items():
                t = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t)
            t = time.perf_counter()
            triad(ta, tb, tc, 0.5, 3)
            bounds["triad"].append(3 * 3 * 8 * nt / (time.perf_counter() - t) / 1e9)
            t = time.perf_counter()
            fma_peak(y, fma_reps)
            bounds["fma"].append(16 * y.size * fma_reps / (time.perf_counter() - t) / 1e9)
        for name, (fn, per) in calls.items():
            med, lo, hi = _stats(times[name])
            rows.append((name, N, med * per, lo * per, hi * per))
    return rows, bounds


def _read_csv(path) -> dict:
    """{(kernel, N): median ns} of a CSV this script wrote (bounds left out)."""
    rows = {}
    with open(path) as f:
        next(f)
        for line in f:
            name, N, med, _, _ = line.rstrip("\n").rsplit(",", 4)
            if int(N) > 0:
                rows[(name, int(N))] = float(med)
    return rows


def compare(base: str, rounds: int, sizes: str, repeats: int, target: float) -> str:
    """The interleaved comparison of ``--base`` (module docstring): the table as text."""
    import subprocess
    import tempfile
    from pathlib import Path

    here = Path(__file__).resolve()
    roots = {"this": here.parents[1], "base": Path(base).resolve()}
    got = {label: [] for label in roots}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-kernel-") as d:
        for r in range(rounds):
            order = list(roots) if r % 2 == 0 else list(roots)[::-1]
            for label in order:
                csv = Path(d) / f"{label}-{r}.csv"
                env = dict(os.environ, NUMBA_NUM_THREADS="1",
                           PYTHONPATH=os.pathsep.join([str(roots[label]), str(here.parent)]))
                proc = subprocess.run([sys.executable, str(here), "--sizes", sizes, "--repeats",
                                       str(repeats), "--target", str(target), "--csv", str(csv)],
                                      env=env, cwd=roots[label], capture_output=True, text=True)
                if proc.returncode != 0:
                    raise SystemExit(f"{label} ({roots[label]}): "
                                     f"{(proc.stderr.strip().splitlines() or ['failed'])[-1]}")
                got[label].append(_read_csv(csv))
                print(f"# round {r + 1}/{rounds}: {label} done", file=sys.stderr, flush=True)
    keys = [k for k in got["this"][0] if all(k in g for g in got["this"] + got["base"])]
    lines = [f"interleaved: {rounds} rounds x (this, base), {repeats} repeats per kernel and "
             f"round; load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after, "
             f"{os.cpu_count()} cores; 'vs traffic': each round's ratio divided by that round's "
             "ratio of the traffic loop (the same code on both sides: what the machine did)",
             f"{'kernel':32s} {'N':>7s} {'this ns':>8s} {'base ns':>8s} {'ratio':>6s}  [min-max]"
             f"      {'vs traffic':>10s}  [min-max]"]

    def ratios(key):
        return [a[key] / b[key] for a, b in zip(got["this"], got["base"])]
    for key in keys:
        mine = [g[key] for g in got["this"]]
        theirs = [g[key] for g in got["base"]]
        r = ratios(key)
        line = (f"{key[0]:32s} {key[1]:7d} {statistics.median(mine):8.2f} "
                f"{statistics.median(theirs):8.2f} {statistics.median(r):6.3f}  "
                f"[{min(r):.3f}-{max(r):.3f}]")
        ref = ("bound: traffic loop", key[1])
        if ref in keys and key != ref:
            q = [x / y for x, y in zip(r, ratios(ref))]
            line += f"  {statistics.median(q):10.3f}  [{min(q):.3f}-{max(q):.3f}]"
        lines.append(line)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,3e3,1e4,3e4,1e5")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--target", type=float, default=0.2, help="seconds per timed call")
    ap.add_argument("--csv", default=None)
    ap.add_argument("--base", default=None, help="another checkout: interleave this and it")
    ap.add_argument("--rounds", type=int, default=5, help="with --base: rounds of the pair")
    args = ap.parse_args(argv)
    if args.base is not None:
        print(compare(args.base, args.rounds, args.sizes, args.repeats, args.target))
        return
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    print(f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS')}, numba {nb.__version__}")
    # the engine's entry points run the cached object code, as in a run (the variants compile)
    compiled.ready(*[compiled.dispatcher(n) for n in compiled.ENTRY_POINTS])
    rows, bounds = bench(sizes, args.repeats, args.target)
    # the bounds are best-case rates: take the best round (the medians are printed too)
    triad_gbs = max(bounds["triad"])
    gflops = max(bounds["fma"])
    print(f"(medians over all rounds: triad {statistics.median(bounds['triad']):.1f} GB/s, "
          f"FMA {statistics.median(bounds['fma']):.1f} GFlop/s; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores)")
    ns_bw = BYTES_PER_MODE_STEP / triad_gbs
    ns_fl = FLOPS_PER_MODE_STEP / gflops
    print(f"triad bandwidth (32 MB arrays, best round): {triad_gbs:.1f} GB/s -> {BYTES_PER_MODE_STEP} B/mode-step "
          f"= {ns_bw:.2f} ns")
    print(f"FMA peak (L1, chained 256-bit FMAs, best round): {gflops:.1f} GFlop/s -> {FLOPS_PER_MODE_STEP} flop/mode-step "
          f"= {ns_fl:.2f} ns")
    print()
    print(f"{'kernel':32s} " + " ".join(f"{'N=' + format(N, '.0e'):>10s}" for N in sizes)
          + "   (ns per mode-step, median; [min-max] in CSV)")
    names = list(dict.fromkeys(r[0] for r in rows))
    table = {(r[0], r[1]): r for r in rows}
    for name in names:
        print(f"{name:32s} " + " ".join(f"{table[(name, N)][2]:10.2f}" for N in sizes))
    print(f"{'bound: triad bandwidth':32s} " + " ".join(f"{ns_bw:10.2f}" for N in sizes))
    print(f"{'bound: FMA peak':32s} " + " ".join(f"{ns_fl:10.2f}" for N in sizes))
    print()
    for N in sizes:
        r = table[("rattle.advance", N)][2]
        tr = table[("bound: traffic loop", N)][2]
        rl = table[("rattle.advance", N)][3]
        trl = table[("bound: traffic loop", N)][3]
        print(f"N={N:>7d}: fused kernel median {r:.2f} ns (min {rl:.2f}) = {r / tr:.1f} x traffic "
              f"bound median {tr:.2f} (min/min {rl / trl:.1f} x), "
              f"{r / ns_fl:.1f} x FMA bound, {FLOPS_PER_MODE_STEP / r:.1f} GFlop/s achieved")
    if args.csv:
        with open(args.csv, "w") as f:
            f.write("kernel,N,ns_median,ns_min,ns_max\n")
            for r in rows:
                f.write(f"{r[0]},{r[1]},{r[2]:.4f},{r[3]:.4f},{r[4]:.4f}\n")
            f.write(f"bound: triad bandwidth,0,{ns_bw:.4f},,\nbound: FMA peak,0,{ns_fl:.4f},,\n")


if __name__ == "__main__":
    main()
