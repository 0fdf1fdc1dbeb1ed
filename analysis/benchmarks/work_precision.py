"""Work-precision of the engine's kernels against the solvers a user would otherwise pick.

    python analysis/benchmarks/work_precision.py [--quick] --out DIR [--problems coarsening,experiment]
                                      [--methods rattle,dop853,...] [--t-end 10] [--cap 60]

Problems (the repository's configs, integrated to t = --t-end, default 10):
  coarsening  runs/paper_coarsening.toml  n = 0, at rest, uniform on 0 < k <= 15, dk = 1/400
  experiment  runs/paper_experiment.toml  n = 3/2, t0 = 0.1, consistent uniform velocity
--quick uses dk = 1/100 (1500 modes instead of 6000; the same k_max, so the same stiffness
omega_max = 15^2.5 = 871 and the same step counts), fewer settings, an 8 s cap per run, one timed
repeat; it finishes in under 3 minutes on this machine.

Methods (each at several step sizes h*omega_max, omega_max = k_max^2.5, or tolerances rtol):
  rattle, rattle_plain     the engine (coarsen.engine.kernels.rattle.advance / advance_plain)
  trig                     trigonometric RATTLE (coarsen.engine.kernels.trig.advance)
  trig_ref, trig_filt      its frozen-P and filtered flavours (coarsen/reference/kernels/trig_extra.py)
  trig_comp                Suzuki 4th-order composition of the trigonometric step
                           (trig.advance_composed)
  suzuki, yoshida          4th-order compositions of RATTLE (coarsen/reference/kernels/compose_rattle.py)
  dop853, dop853_bg, rk45, rk45_bg   the peers (analysis/benchmarks/peers.py: one problem set-up, one driver
  radau_bg, bdf_bg, ida_bg           for all): scipy solve_ivp on the index-reduced ODE y = (a, a'),
                           P(a, a', t) = (sum q2 v^2 - sum w k^7 a^2 - C''/2) / sum w k^5 a^2,
                           "_bg" with Baumgarte stabilisation g'' + 2 alpha g' + beta^2 g = 0 of
                           g = sum q2 a^2 - C (alpha = beta = 10, critically damped at rate 10);
                           the implicit radau_bg, bdf_bg with an analytic sparse Jacobian (its
                           rank-one term through P dropped: a dense 2N x 2N one does not fit);
                           ida_bg: SUNDIALS IDA (scikit-sundae) on the index-1 DAE y = (a, a', P)
                           with the exact sparse Jacobian (arrowhead: 7N + 1 non-zeros)
  rattle_remesh            the engine's own method for k* (coarsen.remesh, the [remesh] table of
                           the configs): a band 0 < k <= K that follows k*, the modes above it
                           moved out into adiabatic oscillators (their share of (A2) as a series in
                           P), so the step h_omega / K^2.5 grows as k* falls. Settings are
                           (preset, h_omega); the presets (REMESH_PRESETS) override RemeshParams:
                             default       RemeshParams() (beta 10, taper 2, t_first 2, dk_max 1/400)
                             early         t_first 0.5
                             lean          t_first 0.5, dk_max 1/100, k_min 1e-3 (t <= 10 needs no
                                           nodes below 1e-3; k*(10) = 0.66)
                             narrow        lean + beta 7, taper 1.5 (K = 7 k*, resolved to 4.7 k*)
                             narrower      lean + beta 6, taper 1.5
                             mid           lean + beta 8, taper 1.5
                             narrow_kstar  narrow with follow = "kstar" (if coarsen.remesh has it)
                           It integrates another discretisation (its own band nodes, finer than
                           1/400 where the phase step asks for it), so only its k* is compared
                           (spline-refined on its nodes, Remesher.kstar); spectrum_error is NaN:
                           its spectrum is on other nodes, tapered to zero above K / taper, and
                           the out-band keeps actions, not phases. Timed like the others (solve
                           only: the ~1 ms band set-up excluded, every remesh included). Stops at
                           the remesh times t_first growth^j and at t_end; on each band the step is
                           shortened to a whole number of steps to the next stop. In the detail
                           CSV its "nfev" column is the number of mode-steps. Under --quick its
                           rows are not meaningful: the dk = 1/100 reference has a grid error of
                           ~1e-3 in k*, which the band (finer) does not share.
  trig_remesh              the same remeshing with the band stepped by the trigonometric RATTLE
                           step ([remesh] kernel = "trig", coarsen.engine.kernels.coupled.advance_band_trig)
  trig_comp_remesh         ... by Suzuki's 4th-order composition of it (coarsen/reference/kernels/
                           band_trig_comp.py; did not pay: 4th order only for h K^2.5 -> 0)
The right-hand sides and residuals of the peers are numba-compiled single passes (the fastest a
competent user would write); atol (peers.Problem.atol) is rtol x 1e-2 x the scale of each component (measured: atol =
rtol x scale is faster per run but needs a smaller rtol for the same k* error, no net gain; the
rtol scan of dop853_bg is dense near the 1e-4 crossing so the fastest peer run is found). Every
method runs on one core: the script sets NUMBA/OPENBLAS/OMP/MKL_NUM_THREADS=1 before numpy is
imported (scipy's stage sums are BLAS calls), IDA's SuperLU_MT uses its default of 1 thread.

Errors at t_end against a reference run (Suzuki composition at h omega_max = 0.05; its own error
is estimated by Richardson from the same method at 0.1 and written as method "reference"; an
independent check, trig_comp at 0.1 against it, is the row "reference_check"):
  kstar_error     |k*(t_end) / k*_ref - 1|, k* = diagnostics.dominant_wavenumber
  spectrum_error  ||a - a_ref||_2 / ||a_ref||_2 over the grid
Wall time: the solve only (no set-up), median of --repeats timed runs after a warm-up of every
compiled function, all in this one process; a run slower than 5 CPU-s (quick: 1) is timed once.
The CPU time of the process (time.process_time) is recorded as well (detail CSV, summary): on a
shared, oversubscribed machine it is the better estimate of the uncontended wall time of these
single-threaded runs, the time the chart shows and the speed-ups below use. The per-run cap
(--cap, default 40, quick 8) is on CPU time.

Failures (a kernel's missing real multiplier, non-finite values, a solver giving up, the wall-time
cap) are rows with kstar_error = spectrum_error = inf and the reason in ``setting``; the chart
marks them with a red x at the top of the panel. Outputs in DIR: work_precision.csv (the issue's
columns), work_precision_detail.csv (also CPU seconds, constraint residual, steps / RHS calls,
status),
work_precision.png and summary.txt (the fastest run of each method reaching relative error 1e-4
in k* and 1e-3 in the spectrum, and the speed-up of the best engine method over the best peer).
The summary also gives the fastest *robust* run: one that meets the target and whose every finer
run of the same family (method, and preset for the remeshed methods) that finished also does. Errors of
the remeshed runs need not be monotone in h: a model error of the out-band (h -> 0 limit, set by
beta and taper) and the step error can have opposite signs and cancel near some h, so a setting
can sit below the target only by that cancellation; the robust rule does not count it.
--replot DIR... redraws the chart and summary from detail CSVs. --interleave R times a few
deciding runs (--methods/--settings) round-robin R times, so that all see the same load; with
--deciding FULL_DIR it takes them from a full study's detail CSV (per problem and target the
fastest robust engine run and the fastest robust peer run) and writes
docs/results/work_precision_interleave.md: the full study runs the methods one after another,
so on a machine whose load changes its speed-ups compare runs made under different loads.

Results: docs/results/work_precision.md (the full study; this script writes it) and
docs/results/work_precision_interleave.md (--interleave with --deciding), both included in
docs/science/work_precision.md. Measured numbers live there, not here.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os

for _var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core for every method (set before numpy is imported)
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import peers  # analysis/benchmarks/peers.py: the problem set-up and the peer solvers
from coarsen.engine import diagnostics as dg
from coarsen import remesh
from coarsen.errors import ConfigError, NumericalFailure
from coarsen.engine.kernels import rattle, trig
from coarsen.reference.kernels import band_trig_comp, compose_rattle as compose, trig_extra  # did not pay
from coarsen.engine.modes.constraint import Constraint
from peers import Failure, load_problem

REMESHED = {"rattle_remesh": "rattle", "trig_remesh": "trig", "trig_comp_remesh": "suzuki"}
"""The remeshing methods and how their band is stepped (RemeshParams.kernel, or Suzuki's
composition of the trigonometric step, coarsen/reference/kernels/band_trig_comp.py)."""
ENGINE = {"rattle", "rattle_plain", "trig", "trig_ref", "trig_filt", "trig_comp", "suzuki",
          "yoshida"} | set(REMESHED)

REMESH_PRESETS = {
    # coarsen.remesh.RemeshParams overrides (the rest are its defaults)
    "default": {},
    "early": dict(t_first=0.5),
    "lean": dict(t_first=0.5, dk_max=0.01, k_min=1e-3),
    "narrow": dict(t_first=0.5, beta=7.0, taper=1.5, dk_max=0.01, k_min=1e-3),
    "narrower": dict(t_first=0.5, beta=6.0, taper=1.5, dk_max=0.01, k_min=1e-3),
    "mid": dict(t_first=0.5, beta=8.0, taper=1.5, dk_max=0.01, k_min=1e-3),
}
if "follow" in remesh.RemeshParams.__dataclass_fields__:  # band top K = beta k* at every remesh
    REMESH_PRESETS["narrow_kstar"] = dict(REMESH_PRESETS["narrow"], follow="kstar")

KERNELS = {"rattle": rattle.advance, "rattle_plain": rattle.advance_plain, "trig": trig.advance,
           "trig_ref": trig_extra.advance_ref, "trig_filt": trig_extra.advance_filtered,
           "trig_comp": trig.advance_composed,
           "suzuki": compose.advance, "yoshida": compose.advance_yoshida}

FULL = {
    "rattle": [2.0, 1.7, 1.55, 1.4, 1.2, 1.0, 0.85, 0.7, 0.5, 0.4, 0.35, 0.3, 0.25, 0.175, 0.125,
               0.088, 0.0625, 0.044, 0.031, 0.022, 0.0156, 0.011],
    "rattle_plain": [0.35, 0.125, 0.044],
    "trig": [4.0, 3.0, 2.0, 1.5, 1.0, 0.7, 0.5, 0.35, 0.25, 0.175, 0.125, 0.088, 0.0625],
    "trig_ref": [4.0, 2.0, 1.5, 1.0, 0.7, 0.5, 0.35, 0.25, 0.175, 0.125, 0.0625],
    "trig_filt": [4.0, 2.0, 1.5, 1.0, 0.5, 0.25, 0.125],
    "trig_comp": [2.5, 2.0, 1.4, 1.0, 0.85, 0.7, 0.6, 0.5, 0.42, 0.35, 0.25, 0.175],
    "suzuki": [3.0, 2.5, 2.0, 1.4, 1.0, 0.7, 0.5, 0.35, 0.25, 0.175, 0.125, 0.088],
    "yoshida": [1.4, 1.0, 0.7, 0.5, 0.35, 0.25, 0.175],
    "dop853": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9],
    "dop853_bg": [3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 3e-6, 2e-6, 1.5e-6, 1e-6, 1e-7, 1e-8, 1e-9],
    "rk45": [1e-3, 1e-4, 1e-5, 1e-6, 1e-7],
    "rk45_bg": [1e-3, 1e-4, 1e-5, 1e-6, 1e-7],
    "radau_bg": [1e-3, 1e-4, 1e-5],
    "bdf_bg": [1e-3, 1e-4, 1e-5],
    "ida_bg": [1e-3, 1e-4, 1e-5, 1e-7],
    "rattle_remesh": [("default", 0.1), ("default", 0.35), ("early", 0.05), ("early", 0.1),
                      ("early", 0.2), ("lean", 0.05), ("lean", 0.1), ("lean", 0.2),
                      ("narrow", 0.025), ("narrow", 0.05), ("narrow", 0.07), ("narrow", 0.1),
                      ("narrow", 0.12), ("narrow", 0.14), ("narrow", 0.2), ("narrow", 0.3),
                      ("narrower", 0.05), ("narrower", 0.1), ("narrower", 0.2),
                      ("narrow", 1.4), ("narrow", 2.0)]
    + ([("narrow_kstar", h) for h in (0.05, 0.1, 0.14)] if "narrow_kstar" in REMESH_PRESETS else []),
    "trig_remesh": [("default", 0.1), ("default", 0.35), ("default", 0.7)]
    + [("narrow", h) for h in (0.05, 0.1, 0.2, 0.3, 0.35, 0.4, 0.5, 0.7, 1.0, 1.4, 1.7, 2.0, 3.0)]
    + [("narrower", h) for h in (0.05, 0.1, 0.2, 0.35, 0.5)]
    + [("mid", h) for h in (0.05, 0.1, 0.2, 0.3, 0.35, 0.5, 0.7)],
    "trig_comp_remesh": [("narrow", h) for h in (0.1, 0.35, 0.7, 1.0, 1.4, 2.0)]
    + [("mid", h) for h in (0.1, 0.35, 0.7, 1.0, 1.4, 2.0)],
}
QUICK = {
    "rattle": [1.0, 0.35, 0.125, 0.044],
    "rattle_plain": [0.35],
    "trig": [2.0, 1.0, 0.35, 0.125],
    "trig_ref": [2.0, 0.35],
    "trig_filt": [2.0, 0.35],
    "trig_comp": [2.0, 1.0, 0.7, 0.5, 0.35],
    "suzuki": [2.5, 1.4, 0.7, 0.35, 0.175],
    "yoshida": [0.35],
    "dop853": [1e-7],
    "dop853_bg": [1e-2, 1e-5, 1e-7],
    "rk45": [1e-6],
    "rk45_bg": [1e-6],
    "radau_bg": [1e-4],
    "bdf_bg": [1e-4],
    "ida_bg": [1e-5],
    "rattle_remesh": [("early", 0.1), ("narrow", 0.05), ("narrow", 0.1), ("narrow", 0.2)],
    "trig_remesh": [("narrow", 0.1), ("narrow", 0.35)],
    "trig_comp_remesh": [("narrow", 1.0)],
}
REF_H_OMEGA = 0.05


# ---------------------------------------------------------------- engine kernels

def run_kernel(method, prob, h_omega):
    kern = KERNELS[method]
    nsteps = int(math.ceil((prob.t1 - prob.t0) * prob.grid.k_max ** 2.5 / h_omega))
    h = (prob.t1 - prob.t0) / nsteps
    a = prob.a0.copy()
    v = prob.v0.copy()
    out = np.zeros(rattle.N_OUT)
    c = prob.coef
    kern(a, v, c.k3, c.k5, c.q2, c.q5, h, prob.t0, nsteps, prob.con.c0, prob.con.n, prob.P0, out)
    info = {"steps": int(out[1])}
    if out[0] == rattle.NO_REAL_ROOT:
        raise Failure(f"no real multiplier at t={out[6]:.4g}")
    if out[0] == rattle.NOT_FINITE or not np.all(np.isfinite(a)):
        raise Failure(f"non-finite at t={out[6]:.4g}")
    return a, v, info


# ---------------------------------------------------------------- engine with remeshing

def remesh_params(prob, setting, dk_floor=None):
    """RemeshParams of a (preset, h_omega) setting; dk_floor (--quick) coarsens dk_max to the
    problem's grid spacing so that the band is not finer than the grid of the reference. The
    presets override the RemeshParams defaults of the time of this study
    (``coarsen.remesh.params.LEGACY``)."""
    from coarsen.remesh.params import LEGACY
    preset, h_omega = setting
    kw = dict({k: v for k, v in LEGACY.items() if k in remesh.RemeshParams.__dataclass_fields__},
              **REMESH_PRESETS[preset], h_omega=h_omega, k_cut=prob.k_cut)
    if dk_floor is not None:
        kw["dk_max"] = max(kw.get("dk_max", remesh.RemeshParams.dk_max), dk_floor)
    try:
        return remesh.RemeshParams(**kw)
    except ConfigError as exc:  # a setting the [remesh] table refuses is a failed run
        raise Failure(f"refused by RemeshParams: {str(exc).split(': ', 1)[-1]}") from None


def remesh_label(params):
    from coarsen.remesh.params import LEGACY
    base = remesh.RemeshParams(**{k: v for k, v in LEGACY.items()
                                  if k in remesh.RemeshParams.__dataclass_fields__})
    diff = [f"{f}={getattr(params, f):g}" for f in ("beta", "taper", "t_first", "growth", "phase",
                                                   "ppd", "k_min", "dk_max")
            if getattr(params, f) != getattr(base, f)]
    follow = getattr(params, "follow", None)  # newer coarsen.remesh: how K follows k*
    if follow is not None:
        diff.append(f"follow={follow}")
    return " ".join(diff)


def run_remesh(prob, setting, cap, dk_floor=None, method="rattle_remesh"):
    """The engine's remeshing (coarsen.remesh): a band that follows k*, the modes above it kept
    as adiabatic oscillators (the out-band). Stops at the remesh times t_first growth^j and at
    t1; on each band the step h_omega / K^2.5 is shortened to a whole number of steps to the
    next stop (so the run ends exactly at t1, like the fixed-step runs). The band grid and the
    first state are set-up (not timed); stepping and every remesh are timed."""
    p = remesh_params(prob, setting, dk_floor)
    kernel = REMESHED[method]
    if kernel != "suzuki":
        p = dataclasses.replace(p, kernel=kernel)
    con = Constraint(n=prob.con.n, c0=prob.con.c0)
    rem = remesh.Remesher(p, con)
    band_stepper = band_trig_comp.stepper if kernel == "suzuki" else rem.stepper_factory
    st = rem.initial_state(prob.t0, prob.velocity)
    stops = []
    t = p.t_first
    while t < prob.t1 * (1 - 1e-12):
        if t > prob.t0 * (1 + 1e-12):
            stops.append(t)
        t *= p.growth
    stops.append(prob.t1)
    wall, cpu = time.perf_counter(), time.process_time()
    deadline = cpu + cap
    mode_steps = 0
    steps = 0
    try:
        stepper = band_stepper(st.grid, rem.constraint)
        for ts in stops:
            nst = int(math.ceil((ts - st.t_start) / st.h * (1 - 1e-12)))
            st.h = (ts - st.t_start) / nst
            stepper.advance(st, nst - st.step)
            mode_steps += nst * st.grid.size
            steps += nst
            if time.process_time() > deadline:
                raise Failure(f"cap {cap:.0f} CPU-s reached at t={st.t:.4g}")
            if ts < prob.t1 and rem.due(st):
                st, _ = rem.remesh(st, rem.constraint)
                stepper = band_stepper(st.grid, rem.constraint)
        kstar = rem.kstar(st)
    except NumericalFailure as exc:
        raise Failure(str(exc).split(":")[0]) from None
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if not (np.all(np.isfinite(st.a)) and math.isfinite(kstar)):
        raise Failure("non-finite")
    info = {"steps": steps, "nfev": mode_steps, "n_remesh": len(rem.log), "kstar": kstar,
            "wall": wall, "cpu": cpu, "label": remesh_label(p), "n_modes": st.grid.size,
            "K": st.K, "constraint": abs(dg.constraint_value(st.grid, st.a)
                                         - rem.constraint.value(st.t)) / con.value(st.t)}
    return st.a, st.v, info


# ---------------------------------------------------------------- driver

def run_method(method, prob, setting, cap, dk_floor=None):
    if method in REMESHED:
        return run_remesh(prob, setting, cap, dk_floor, method)
    if method in KERNELS:
        return run_kernel(method, prob, setting)
    return peers.run(method, prob, setting, cap)


def warm_up(methods):
    """Compile every numba function on a tiny problem (numba caches to disk as well)."""
    prob = load_problem("experiment", 0.11, dk=0.5)
    for m in methods:
        if m in REMESHED:
            continue
        try:
            run_method(m, prob, 0.35 if m in KERNELS else 1e-3, 30.0)
        except Failure:
            pass
    # the out-band kernels are compiled in-process (not cached)
    REMESH_PRESETS["_warm"] = dict(t_first=0.25, dk_max=0.05, k_min=1e-2)
    try:
        for m in set(methods) & set(REMESHED):
            run_remesh(load_problem("coarsening", 1.0, dk=0.05), ("_warm", 0.35), 30.0, method=m)
    finally:
        del REMESH_PRESETS["_warm"]


def errors(prob, a, ref_a, ref_kstar, info=None):
    if info is not None and "kstar" in info:
        # remeshing: k* spline-refined on the band's own nodes (Remesher.kstar); its spectrum
        # lives on another grid and is tapered to zero above K / taper (the out-band has no
        # phases): no comparable spectrum error, written as NaN
        return abs(info["kstar"] / ref_kstar - 1.0), math.nan
    ks = dg.dominant_wavenumber(prob.grid.k, a)
    return abs(ks / ref_kstar - 1.0), float(np.linalg.norm(a - ref_a) / np.linalg.norm(ref_a))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", required=True)
    ap.add_argument("--problems", default="coarsening,experiment")
    ap.add_argument("--methods", default=None, help="comma list (default: all)")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--cap", type=float, default=None, help="CPU-time cap per run, s")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--settings", default=None,
                    help="override settings: 'method=v1,v2;method2=v3' (h_omega or rtol)")
    ap.add_argument("--interleave", type=int, default=0, metavar="ROUNDS",
                    help="only time the --settings runs of --problems round-robin ROUNDS times "
                         "(under a fluctuating load every method sees the same load); writes "
                         "DIR/interleave.csv and DIR/interleave.txt")
    ap.add_argument("--deciding", default=None, metavar="FULL_DIR",
                    help="with --interleave: time the deciding runs of the full study in FULL_DIR "
                         "(per problem and target the fastest robust engine run and the fastest "
                         "robust peer run, from its work_precision_detail.csv) instead of "
                         "--settings, and write docs/results/work_precision_interleave.md")
    ap.add_argument("--page", default=None,
                    help="the results file to write (default docs/results/work_precision.md for the "
                         "full study, none with --quick, --methods or --problems; '-': none)")
    ap.add_argument("--replot", nargs="*", default=None,
                    help="only redraw the chart and summary of DIR (or of these DIRs merged) "
                         "from work_precision_detail.csv")
    args = ap.parse_args(argv)
    page_given = args.page is not None
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage("python analysis/benchmarks/work_precision.py --out DIR")
    if args.page is None:
        full = not (args.quick or args.methods or args.settings or args.interleave
                    or args.problems != "coarsening,experiment" or args.t_end != 10.0)
        args.page = "docs/results/work_precision.md" if full else "-"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot is not None:
        dirs = [Path(d) for d in args.replot] or [out]
        rows = []
        for d in dirs:
            with open(d / "work_precision_detail.csv") as f:
                for r in csv.DictReader(f):
                    r.setdefault("cpu_seconds", "nan")
                    for k in ("kstar_error", "spectrum_error", "seconds", "cpu_seconds"):
                        r[k] = float(r[k] or "nan")
                    rows.append(r)
        problems = list(dict.fromkeys(r["problem"] for r in rows))
        if len(dirs) > 1 or dirs[0] != out:
            write(out, rows)
        summary = summarise(rows, problems)
        (out / "summary.txt").write_text(summary)
        print(summary)
        chart(out, rows, problems)
        return
    table = dict(QUICK if args.quick else FULL)
    if args.settings:
        for part in args.settings.split(";"):
            m, vals = part.split("=")
            table[m.strip()] = [(x.split(":")[0], float(x.split(":")[1])) if ":" in x else float(x)
                                for x in vals.split(",")]
    methods = args.methods.split(",") if args.methods else list(table)
    for m in [m for m in methods if m in peers.PEERS and peers.unavailable(m)]:
        print(f"{peers.unavailable(m)}: skipping {m}", file=sys.stderr)
        methods.remove(m)
    if args.interleave and args.deciding:
        if not page_given:
            args.page = "docs/results/work_precision_interleave.md"
        return interleave_deciding(out, args, Path(args.deciding))
    if args.interleave:
        return interleave(out, args, table, methods)
    cap = args.cap if args.cap is not None else (8.0 if args.quick else 40.0)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)
    slow = 1.0 if args.quick else 5.0
    dk = 0.01 if args.quick else None
    t_start = time.perf_counter()
    warm_up(methods + ["suzuki"])
    rows = []
    for pname in args.problems.split(","):
        prob = load_problem(pname, args.t_end, dk)
        print(f"== {pname}: N = {prob.grid.size}, t = {prob.t0} .. {prob.t1}, "
              f"omega_max = {prob.grid.k_max ** 2.5:.1f}", flush=True)
        t = time.perf_counter()
        ref_a, _, _ = run_kernel("suzuki", prob, REF_H_OMEGA)
        t_ref = time.perf_counter() - t
        chk_a, _, _ = run_kernel("suzuki", prob, 2 * REF_H_OMEGA)
        ref_k = dg.dominant_wavenumber(prob.grid.k, ref_a)
        ek, es = errors(prob, chk_a, ref_a, ref_k)
        ref_row = dict(method="reference", problem=pname,
                       setting=f"suzuki h_omega={REF_H_OMEGA} (error est. |x(h)-x(2h)|/15; "
                               f"k*={ref_k:.10g})",
                       kstar_error=ek / 15, spectrum_error=es / 15, seconds=t_ref,
                       cpu_seconds=math.nan,
                       status="ok", constraint=dg.constraint_residual(prob.grid, ref_a,
                                                                      prob.con.value(prob.t1)),
                       steps="", nfev="")
        rows.append(ref_row)
        chk2, _, _ = run_kernel("trig_comp", prob, 2 * REF_H_OMEGA)
        ek2, es2 = errors(prob, chk2, ref_a, ref_k)
        rows.append(dict(method="reference_check", problem=pname,
                         setting=f"trig_comp h_omega={2 * REF_H_OMEGA} against the reference",
                         kstar_error=ek2, spectrum_error=es2, seconds=math.nan,
                         cpu_seconds=math.nan, status="ok",
                         constraint=math.nan, steps="", nfev=""))
        print(f"   independent check (trig_comp at {2 * REF_H_OMEGA}): k* {ek2:.2e}, "
              f"spectrum {es2:.2e}", flush=True)
        print(f"   reference k*({prob.t1}) = {ref_k:.10g}, est. error k* {ek / 15:.2e}, "
              f"spectrum {es / 15:.2e}, {t_ref:.1f} s", flush=True)
        for m in methods:
            for s in table[m]:
                if m in REMESHED:
                    try:
                        extra = remesh_label(remesh_params(prob, s, dk)) or "RemeshParams defaults"
                    except Failure:
                        extra = f"preset {s[0]}"
                    label = f"{s[0]} h_omega={s[1]:g} ({extra})"
                else:
                    label = f"h_omega={s:g}" if m in KERNELS else f"rtol={s:g}"
                times = []
                cpus = []
                status = "ok"
                info = {}
                try:
                    for r in range(repeats):
                        t = time.perf_counter()
                        tc = time.process_time()
                        a, v, info = run_method(m, prob, s, cap, dk)
                        # remeshing times its own solve (its band set-up excluded)
                        times.append(info.get("wall", time.perf_counter() - t))
                        cpus.append(info.get("cpu", time.process_time() - tc))
                        if cpus[-1] > slow:
                            break
                    ek, es = errors(prob, a, ref_a, ref_k, info)
                    if not np.isfinite(ek) or np.isinf(es) or (np.isnan(es) and m not in REMESHED):
                        raise Failure("non-finite result")
                    cres = info["constraint"] if "constraint" in info else \
                        dg.constraint_residual(prob.grid, a, prob.con.value(prob.t1))
                except Failure as exc:
                    times.append(time.perf_counter() - t)
                    cpus.append(time.process_time() - tc)
                    status = f"FAILED: {exc}"
                    ek = es = math.inf
                    cres = math.nan
                sec = statistics.median(times)
                cpu = statistics.median(cpus)
                setting = label if status == "ok" else f"{label} {status}"
                rows.append(dict(method=m, problem=pname, setting=setting, kstar_error=ek,
                                 spectrum_error=es, seconds=sec, cpu_seconds=cpu, status=status,
                                 constraint=cres,
                                 steps=info.get("steps", ""), nfev=info.get("nfev", "")))
                print(f"   {m:12s} {label:16s} k* {ek:9.2e}  a {es:9.2e}  {sec:8.3f} s "
                      f"(cpu {cpu:8.3f})  "
                      f"(A2) {cres:8.1e}  {status if status != 'ok' else ''}", flush=True)
        write(out, rows)  # after every problem: a run stopped later keeps the finished problems
    write(out, rows)
    summary = summarise(rows, args.problems.split(","))
    (out / "summary.txt").write_text(summary)
    print(summary)
    chart(out, rows, args.problems.split(","))
    print(f"total {time.perf_counter() - t_start:.0f} s; wrote {out}/work_precision.csv, "
          f"work_precision_detail.csv, work_precision.png, summary.txt")
    if args.page != "-":
        write_page(page, rows, args.problems.split(","), args)


def write_page(page, rows, problems, args):
    """The results file: per problem and target the fastest robust run of every method (CPU
    seconds, its setting, its error) and the speed-up of the best engine method over the best
    peer, both robust."""
    page.note(f"CPU seconds on one core (time.process_time, median of the timed repeats), t = 0 to "
              f"{args.t_end:g}; 'robust': the run meets the target and so does every finer run of its "
              "family (no lucky cancellation of step error against the band's model error). The full "
              "table, the chart and every failure: DIR/work_precision.csv and .png.")
    clock = "cpu_seconds"
    summary = []
    for p in problems:
        for col, target, what in (("kstar_error", 1e-4, "k*(t_end)"), ("spectrum_error", 1e-3, "a(t_end)")):
            best = {}
            for r in rows:
                if r["problem"] != p or r["method"].startswith("reference") or r["status"] != "ok":
                    continue
                if robust(rows, r, col, target) and (r["method"] not in best
                                                     or r[clock] < best[r["method"]][clock]):
                    best[r["method"]] = r
            page.heading(f"{p}: {what} to {target:g}, fastest robust run of each method")
            methods = list(dict.fromkeys(r["method"] for r in rows if r["problem"] == p
                                         and not r["method"].startswith("reference")))
            page.table(["method", "engine or peer", "CPU s", "setting", "error"],
                       [[m, "engine" if m in ENGINE else "peer"]
                        + ([f"{best[m][clock]:.3g}", best[m]["setting"], f"{best[m][col]:.1e}"]
                           if m in best else ["not reached", "", ""]) for m in methods])
            eng = [b for m, b in best.items() if m in ENGINE]
            peer = [b for m, b in best.items() if m not in ENGINE]
            if eng and peer:
                e, q = min(eng, key=lambda b: b[clock]), min(peer, key=lambda b: b[clock])
                summary.append([f"{p}, {what} to {target:g}",
                                f"{e['method']} ({e['setting']}) {e[clock]:.3g} s",
                                f"{q['method']} ({q['setting']}) {q[clock]:.3g} s",
                                f"{q[clock] / e[clock]:.0f}x"])
    if summary:
        page.parts.insert(0, "**The engine against the best peer (fastest robust runs)**\n")
        from coarsen.io.results_page import markdown_table
        page.parts.insert(1, markdown_table(["target", "engine", "best peer", "speed-up"], summary))
    print("wrote", page.write(args.page))


def interleave(out, args, table, methods):
    """Round-robin timing of a few deciding runs (median, min, max of CPU seconds per run)."""
    cap = args.cap if args.cap is not None else 40.0
    runs = [(m, s) for m in methods for s in table[m]]
    warm_up(methods + ["suzuki"])
    lines = []
    with open(out / "interleave.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["problem", "method", "setting", "round", "kstar_error", "spectrum_error",
                    "seconds", "cpu_seconds", "load1"])
        for pname in args.problems.split(","):
            prob = load_problem(pname, args.t_end)
            ref_a, _, _ = run_kernel("suzuki", prob, REF_H_OMEGA)
            ref_k = dg.dominant_wavenumber(prob.grid.k, ref_a)
            cpu = {r: [] for r in runs}
            err = {}
            for rnd in range(args.interleave):
                for m, s in runs:
                    t, tc = time.perf_counter(), time.process_time()
                    a, v, info = run_method(m, prob, s, cap)
                    wall = info.get("wall", time.perf_counter() - t)
                    c = info.get("cpu", time.process_time() - tc)
                    err[(m, s)] = errors(prob, a, ref_a, ref_k, info)
                    cpu[(m, s)].append(c)
                    w.writerow([pname, m, s, rnd, f"{err[(m, s)][0]:.6g}", f"{err[(m, s)][1]:.6g}",
                                f"{wall:.6g}", f"{c:.6g}", f"{os.getloadavg()[0]:.2f}"])
                    f.flush()
            lines.append(f"{pname}: CPU seconds over {args.interleave} interleaved rounds "
                         f"(load avg at the end {os.getloadavg()[0]:.2f})")
            for r in runs:
                c = cpu[r]
                lines.append(f"  {r[0]:13s} {str(r[1]):18s} k* {err[r][0]:.2e}  median "
                             f"{statistics.median(c):.3f}  min {min(c):.3f}  max {max(c):.3f}")
            lines.append("  ratios of medians (row / column):")
            for r in runs:
                lines.append("    " + " ".join(f"{statistics.median(cpu[r]) / statistics.median(cpu[q]):9.2f}"
                                               for q in runs) + f"   {r[0]} {r[1]}")
    text = "\n".join(lines)
    (out / "interleave.txt").write_text(text + "\n")
    print(text)


TARGETS = (("kstar_error", 1e-4, "k*(t_end)"), ("spectrum_error", 1e-3, "a(t_end)"))


def read_detail(d):
    """The rows of ``d/work_precision_detail.csv`` (numbers as floats)."""
    rows = []
    with open(Path(d) / "work_precision_detail.csv") as f:
        for r in csv.DictReader(f):
            r.setdefault("cpu_seconds", "nan")
            for k in ("kstar_error", "spectrum_error", "seconds", "cpu_seconds"):
                r[k] = float(r[k] or "nan")
            rows.append(r)
    return rows


def _sci(x):
    return f"{x:.0e}".replace("e-0", "e-")


def deciding_runs(rows, problem):
    """Per target of ``problem`` (TARGETS), the fastest robust engine run and the fastest robust
    peer run of a full study's rows (CPU seconds): ``{(method, setting): [target labels]}``,
    ``setting`` as run_method takes it (h_omega, rtol or (preset, h_omega))."""
    out = {}
    for col, target, what in TARGETS:
        best = {}
        for r in rows:
            if r["problem"] != problem or r["method"].startswith("reference") or r["status"] != "ok":
                continue
            kind = "engine" if r["method"] in ENGINE else "peer"
            if robust(rows, r, col, target) and (kind not in best
                                                 or r["cpu_seconds"] < best[kind]["cpu_seconds"]):
                best[kind] = r
        for kind, r in best.items():
            fam, x = _family(r)
            setting = (fam.split(":", 1)[1], x) if r["method"] in REMESHED else x
            out.setdefault((r["method"], setting), []).append(f"{what} to {_sci(target)} ({kind})")
    return out


def interleave_deciding(out, args, full_dir):
    """Round-robin timing (``--interleave`` rounds) of the deciding runs of the full study in
    ``full_dir`` (:func:`deciding_runs`), so that the engine run and the peer run of each target
    see the same machine load; the page gives per run the median, min and max CPU seconds and
    the speed-up of the medians, engine against peer, per target."""
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage(f"python analysis/benchmarks/work_precision.py --out DIR --interleave "
                       f"{args.interleave} --deciding FULL_DIR (FULL_DIR: the full study's --out)")
    rows = read_detail(full_dir)
    cap = args.cap if args.cap is not None else 40.0
    plan = {p: deciding_runs(rows, p) for p in args.problems.split(",")}
    warm_up(sorted({m for runs in plan.values() for m, _ in runs} | {"suzuki"}))
    page.note(f"The deciding runs of the full study (per problem and target the fastest robust "
              f"engine and peer run), timed again round-robin, {args.interleave} rounds, all in "
              f"this one process, so that both of a pair see the same load; CPU seconds "
              f"(time.process_time), t = 0 to {args.t_end:g}.")
    for pname, runs in plan.items():
        prob = load_problem(pname, args.t_end)
        ref_a, _, _ = run_kernel("suzuki", prob, REF_H_OMEGA)
        ref_k = dg.dominant_wavenumber(prob.grid.k, ref_a)
        cpu = {r: [] for r in runs}
        err = {}
        loads = []
        for rnd in range(args.interleave):
            for m, s in runs:
                tc = time.process_time()
                a, v, info = run_method(m, prob, s, cap)
                cpu[(m, s)].append(info.get("cpu", time.process_time() - tc))
                err[(m, s)] = errors(prob, a, ref_a, ref_k, info)
            loads.append(os.getloadavg()[0])
        med = {r: statistics.median(c) for r, c in cpu.items()}
        label = lambda r: f"{r[0]} {r[1][0]} h_omega={r[1][1]:g}" if r[0] in REMESHED else \
            f"{r[0]} {'rtol' if r[0] not in KERNELS else 'h_omega'}={r[1]:g}"  # noqa: E731
        page.heading(f"{pname}: the deciding runs, interleaved (load average after each round "
                     f"{min(loads):.1f} to {max(loads):.1f})")
        page.table(["run", "decides", "k* error", "a error", "CPU s median", "min", "max"],
                   [[label(r), "; ".join(runs[r]), f"{err[r][0]:.1e}",
                     "" if math.isnan(err[r][1]) else f"{err[r][1]:.1e}",
                     f"{med[r]:.3g}", f"{min(cpu[r]):.3g}", f"{max(cpu[r]):.3g}"] for r in runs])
        pairs = []
        for col, target, what in TARGETS:
            tag = f"{what} to {_sci(target)}"
            eng = [r for r, t in runs.items() if f"{tag} (engine)" in t]
            peer = [r for r, t in runs.items() if f"{tag} (peer)" in t]
            if eng and peer:
                e, q = eng[0], peer[0]
                ratios = [cq / ce for ce, cq in zip(cpu[e], cpu[q])]
                pairs.append([tag, label(e), label(q), f"{med[q] / med[e]:.0f}x",
                              f"{min(ratios):.0f}x to {max(ratios):.0f}x"])
        if pairs:
            page.heading(f"{pname}: speed-up, engine against peer (ratio of the medians; range of "
                         "the per-round ratios)")
            page.table(["target", "engine", "peer", "speed-up", "per round"], pairs)
        print(page.render(), flush=True)
    if args.page != "-":
        print("wrote", page.write(args.page))


def write(out, rows):
    with open(out / "work_precision.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "problem", "setting", "kstar_error", "spectrum_error", "seconds"])
        for r in rows:
            w.writerow([r["method"], r["problem"], r["setting"], f"{r['kstar_error']:.6g}",
                        f"{r['spectrum_error']:.6g}", f"{r['seconds']:.6g}"])
    with open(out / "work_precision_detail.csv", "w", newline="") as f:
        keys = ["method", "problem", "setting", "kstar_error", "spectrum_error", "seconds",
                "cpu_seconds", "status", "constraint", "steps", "nfev"]
        w = csv.DictWriter(f, keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in keys})


def _family(r):
    """(family, step or tolerance) of a row: the runs of one method (of one remeshing preset)
    ordered by their accuracy knob (h_omega or rtol; smaller = more accurate)."""
    import re
    m = re.search(r"(h_omega|rtol)=([0-9.eE+-]+)", r["setting"])
    fam = r["method"] + (":" + r["setting"].split()[0] if r["method"] in REMESHED else "")
    return fam, (float(m.group(2)) if m else math.nan)


def robust(rows, r, col, target):
    """True if r meets the target and so does every finer run of its family that finished
    (its error is on the converged side of the target, not below it by a lucky cancellation
    of errors of opposite sign; runs stopped by the cap or failing do not count against it)."""
    fam, x = _family(r)
    return r[col] <= target and all(
        q[col] <= target for q in rows
        if q["problem"] == r["problem"] and q["status"] == "ok" and _family(q)[0] == fam
        and _family(q)[1] < x)


def summarise(rows, problems):
    lines = []
    for clock in ("cpu_seconds", "seconds"):
        if not any(math.isfinite(r.get(clock, math.nan)) for r in rows
                   if not r["method"].startswith("reference")):
            continue
        lines.append(f"=== times: {'wall' if clock == 'seconds' else 'CPU (process_time)'} seconds")
        for p in problems:
            for col, target, what in (("kstar_error", 1e-4, "k*"), ("spectrum_error", 1e-3, "a(t_end)")):
                lines.append(f"{p}: fastest run with relative error of {what} <= {target:g} "
                             f"[and fastest robust run: all finer runs of its family also <= {target:g}]")
                best, best_r = {}, {}
                for r in rows:
                    if r["problem"] != p or r["method"].startswith("reference") or r["status"] != "ok":
                        continue
                    if r[col] <= target and (r["method"] not in best
                                             or r[clock] < best[r["method"]][clock]):
                        best[r["method"]] = r
                    if robust(rows, r, col, target) and (r["method"] not in best_r
                                                         or r[clock] < best_r[r["method"]][clock]):
                        best_r[r["method"]] = r
                for m in dict.fromkeys(r["method"] for r in rows if not r["method"].startswith("reference")):
                    if m in best:
                        b = best[m]
                        line = f"  {m:13s} {b[clock]:9.3f} s  ({b['setting']}, error {b[col]:.2e})"
                        if m in best_r and best_r[m] is not b:
                            c = best_r[m]
                            line += f"  [robust: {c[clock]:.3f} s ({c['setting']}, error {c[col]:.2e})]"
                        elif m not in best_r:
                            line += "  [robust: none]"
                        lines.append(line)
                    else:
                        lines.append(f"  {m:13s}   not reached")
                for kind, sel in (("", best), ("robust ", best_r)):
                    eng = [b for m, b in sel.items() if m in ENGINE]
                    peer = [b for m, b in sel.items() if m not in ENGINE]
                    if eng and peer:
                        e = min(eng, key=lambda b: b[clock])
                        q = min(peer, key=lambda b: b[clock])
                        lines.append(f"  {kind}speed-up of the best engine method ({e['method']}, "
                                     f"{e[clock]:.3f} s) over the best peer ({q['method']}, "
                                     f"{q[clock]:.3f} s): {q[clock] / e[clock]:.1f}x")
                    elif eng:
                        e = min(eng, key=lambda b: b[clock])
                        lines.append(f"  {kind}best engine method {e['method']} {e[clock]:.3f} s; "
                                     "no peer reached it")
                lines.append("")
    return "\n".join(lines)


def _clock(r):
    """The chart's time: CPU seconds (the uncontended wall time of these single-threaded runs on
    a shared machine), wall seconds where no CPU time was recorded."""
    c = r.get("cpu_seconds", math.nan)
    return c if math.isfinite(c) else r["seconds"]


def chart(out, rows, problems):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    methods = list(dict.fromkeys(r["method"] for r in rows if not r["method"].startswith("reference")))
    cmap = plt.get_cmap("tab20")
    style = {m: (cmap(i % 20), "o^sDv<>ph*Xd8P"[i % 14]) for i, m in enumerate(methods)}
    fig, axes = plt.subplots(len(problems), 2, figsize=(13, 5.2 * len(problems)), squeeze=False)
    for i, p in enumerate(problems):
        for j, (col, target, what) in enumerate((("kstar_error", 1e-4, "k*(t_end)"),
                                                 ("spectrum_error", 1e-3, "spectrum a(t_end)"))):
            ax = axes[i, j]
            pr = [r for r in rows if r["problem"] == p]
            ok = [r for r in pr if r["status"] == "ok" and not r["method"].startswith("reference")]
            finite = [r[col] for r in ok if r[col] > 0]
            top = max(finite + [1.0]) * 3
            bottom = min(finite + [1e-12]) / 3
            for m in methods:
                fams = dict.fromkeys(_family(r)[0] for r in ok if r["method"] == m)
                for fam in fams:  # one line per family (per preset for the remeshed methods)
                    # in the order of the family's step or tolerance, so that a line is a
                    # refinement path even where the cost is not monotone in it
                    pts = sorted((_family(r)[1], _clock(r), max(r[col], bottom)) for r in ok
                                 if _family(r)[0] == fam and not math.isnan(r[col]))
                    if pts:
                        _, x, y = zip(*pts)
                        ax.loglog(x, y, marker=style[m][1], color=style[m][0], label=m,
                                  ls="-" if m in ENGINE else "--", ms=5)
                fails = [max(_clock(r), 1e-4) for r in pr
                         if r["method"] == m and r["status"] != "ok"]
                if fails:
                    ax.scatter(fails, [top] * len(fails), marker="x", color="red", s=60, zorder=5)
                    ax.scatter(fails, [top] * len(fails), marker=style[m][1], facecolor="none",
                               edgecolor=style[m][0], s=90, zorder=5)
            ref = [r for r in pr if r["method"] == "reference"]
            if ref:
                ax.axhline(max(ref[0][col], bottom), color="grey", lw=1, ls=":",
                           label="reference's own error (est.)")
            ax.axhline(target, color="k", lw=0.8, ls="-.")
            ax.set_ylim(bottom, top * 2)
            ax.set_xlabel("CPU time [s] (process_time, one core, median of repeats)")
            ax.set_ylabel(f"relative error of {what}")
            ax.set_title(f"{p}: {what}  (red x at top = failure)")
            ax.grid(True, which="both", alpha=0.3)
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=style[m][0], marker=style[m][1], ls="-" if m in ENGINE else "--",
                      label=m + ("" if m in ENGINE else " (peer)")) for m in methods]
    handles += [Line2D([], [], color="grey", ls=":", label="reference's own error (est.)"),
                Line2D([], [], color="k", ls="-.", label="target (1e-4 k*, 1e-3 spectrum)"),
                Line2D([], [], color="red", marker="x", ls="", label="failure (at its time)")]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(out / "work_precision.png", dpi=110)


if __name__ == "__main__":
    main()
