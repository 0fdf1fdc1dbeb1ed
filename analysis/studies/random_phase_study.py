"""Remeshed random-phase runs against brute force, and why they differ.

The random-phase start of the paper set-up (n = 0, at rest, a_k = cos phi(k) on 0 < k <= 15,
phases a smooth field of k with correlation length ``corr``), integrated

  * on a fixed uniform grid dk = 1/DK, k <= 15 (the brute-force reference; RATTLE at
    h omega_max = 0.175, half the engine's fixed-grid default), and
  * with the engine's remeshing ([remesh] table: any RemeshParams key),

with outputs at the check times 1, 3, 10, 30, 100, 300 and ``per_decade`` log-spaced times
(for running means of P), and spectra at the check times. Results: study_out/random/*.npz.

    python analysis/studies/random_phase_study.py brute --seed 1 --corr 1 --dk 1600 [--t-end 300] [--h-omega 0.175]
    python analysis/studies/random_phase_study.py remeshed --seed 1 --corr 1 [--set beta=20 --set taper=3 ...] [--tag NAME]
    python analysis/studies/random_phase_study.py compare [--ref-dk 6400] [--tags a,b,...] [--p-window 0.1]
        every remeshed run against the reference of the same start, relative errors at the check
        times of: k* (argmax, series ``kstar``), the robust wavenumber (series ``kstar_robust``,
        and ``coarsen.engine.wavenumber.robust_wavenumber`` recomputed from both runs' stored spectra
        without the caller's k*, so both sides are refined by the same spline) and P averaged
        over the trailing window (t 10^-w, t] (w = --p-window decades, from P_integral); and the
        reference's second lobe over its tallest (robust = argmax where it is below 0.75)
    python analysis/studies/random_phase_study.py refs [--p-window 0.1]
        convergence of the references in dk (and h) for every start that has several (the same
        quantities as compare); references are made by brute, indicator and page
    python analysis/studies/random_phase_study.py lines [--seed 2 --corr 1 --t0 3 --t1 5 --dt 5e-4 --dk 800]
        P's fluctuation spectrum in a brute force: rms, power per frequency band, sharpest lines
    python analysis/studies/random_phase_study.py slab [--seed 2 --corr 1 --K 10.688 --t-end 10 --dk 800]
        the modes above K in a brute force: summed action and share of (A2) over time
    python analysis/studies/random_phase_study.py indicator [--ref-dk 1600]
        the out-band check (coarsen.remesh.check): the uniform start and seeds 1-6 at correlation
        1 and 0.5 (their references on dk = 1/1600 run if missing), the default band's max
        |projection| over its remeshes against its largest k* error; writes
        docs/results/outband_check.md
    python analysis/studies/random_phase_study.py late --seed 1 --corr 1 [--set t_first=32 ...]
        does the early error survive? k* t^(2/5) at 1e2 .. 1e10 of the default band against a
        variant (default: t_first = 32), relative differences; both runs cached in
        study_out/random/late.json
    python analysis/studies/random_phase_study.py page [--conv-dks 400,3200,6400,16000] [--runs-only]
        docs/results/random_phases.md: makes every run it reads that is not there yet (the
        references of seeds 1-3 and the uniform start, seed 1's at the --conv-dks spacings, the
        default band's runs, the band variants on seed 2, the late runs, the lines and slab
        brute forces), then writes the page from them

Heavy: a reference at dk = 1/6400 to t = 300 is ~1.4e11 mode-steps at h omega 0.175 (minutes).
Run one at a time.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from coarsen.engine.handlers import MemoryHandler

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "study_out" / "random"
CHECK_TIMES = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0)
REF_H_OMEGA = 0.175  # the references' step: h omega_max


def config(seed, corr, t_end, dk=400, remesh=None, h_omega=0.35, kind="random_phase"):
    """The paper set-up with a random-phase start (kind = "uniform": the uniform one)."""
    from coarsen.config import parse_config
    ini = {"kind": kind, "k_cut": 15.0, "velocity": "rest"}
    if kind == "random_phase":
        ini.update(seed=int(seed), correlation=float(corr))
    data = {"grid": {"kind": "uniform", "dk": 1.0 / dk, "k_max": 15.0},
            "initial": ini, "constraint": {"n": 0.0},
            "time": {"t0": 0.0, "t_end": float(t_end), "h_omega": h_omega},
            "output": {"first": 0.01, "per_decade": 20, "spectra_per_decade": 0}}
    if remesh is not None:
        from coarsen.config import legacy_config
        data["remesh"] = dict(remesh)
        data = legacy_config(data)  # the band of its time (RATTLE at h omega 0.1, ...) unless set
    return parse_config(data)


class Rows(MemoryHandler):
    """The rows and spectra at ``spectra_at`` (``MemoryHandler``)."""


def integrate(cfg, per_decade=100, spectra=True, callback=None):
    """Run cfg (remeshed if it has [remesh]) with dense outputs; a dict of arrays."""
    from coarsen.engine import loop as runner
    from coarsen.workflow.job import Engine
    from coarsen.engine.outputs import log_times
    t_end = cfg.time.t_end
    eng = Engine(cfg)
    st = eng.initial_state()
    ts = log_times(0.01, t_end, per_decade)
    ts = np.unique(np.concatenate(([0.0], ts, [t for t in CHECK_TIMES if t <= t_end])))
    rows = Rows(CHECK_TIMES if spectra else ())
    wall, cpu = time.perf_counter(), time.process_time()
    handlers = [rows] if callback is None else [rows, callback]
    runner.run(st, eng.constraint, ts, [False] * ts.size, handlers=handlers, remesher=eng.remesher,
               stepper_factory=eng.stepper_factory)
    out = {key: np.array([r[key] for r in rows.rows]) for key in rows.rows[0]}
    out["wall"] = time.perf_counter() - wall
    out["cpu"] = time.process_time() - cpu
    log = getattr(eng.remesher, "log", None)
    if log is not None:
        out["n_remesh"] = len(log)
        out["remesh_t"] = np.array([i["t"] for i in log])
        out["projection"] = np.array([i.get("projection", np.nan) for i in log])
    for tw, (k, a, v) in rows.spectra.items():
        out[f"k_{tw:g}"], out[f"a_{tw:g}"], out[f"v_{tw:g}"] = k, a, v
    return out


def case_name(seed, corr, kind="random_phase"):
    return "uniform" if kind == "uniform" else f"s{seed}_c{corr:g}"


def brute_path(seed, corr, kind, dk, t_end, h_omega):
    return OUT / f"brute_{case_name(seed, corr, kind)}_dk{dk}_h{h_omega:g}_t{t_end:g}.npz"


def ensure_brute(seed, corr, kind, dk, t_end, h_omega=REF_H_OMEGA):
    """The brute-force run of this start on dk = 1/DK to t_end (study_out/random/brute_*.npz):
    run and written if it is not there, else left as it is; its path."""
    path = brute_path(seed, corr, kind, dk, t_end, h_omega)
    if not path.exists():
        out = integrate(config(seed, corr, t_end, dk=dk, h_omega=h_omega, kind=kind))
        np.savez(path, **out)
        print(f"wrote {path}: wall {out['wall']:.1f} s, cpu {out['cpu']:.1f} s", flush=True)
    return path


def outband_references(dk=1600):
    """(seed, corr, kind, dk, t_end) of the out-band check's references: the uniform start and
    seeds 1-3 at correlation 1 and 0.5 to t = 300, seeds 4-6 to t = 30."""
    refs = [(1, 1.0, "uniform", dk, 300.0)]
    for seed in range(1, 7):
        for corr in (1.0, 0.5):
            refs.append((seed, corr, "random_phase", dk, 300.0 if seed <= 3 else 30.0))
    return refs


def cmd_brute(args):
    path = brute_path(args.seed, args.corr, args.kind, args.dk, args.t_end, args.h_omega)
    if path.exists():
        path.unlink()  # an explicit brute run replaces the file
    ensure_brute(args.seed, args.corr, args.kind, args.dk, args.t_end, args.h_omega)


def parse_sets(sets):
    table = {}
    for s in sets or ():
        key, val = s.split("=", 1)
        try:
            val = int(val) if val.isdigit() else float(val)
        except ValueError:
            pass
        table[key] = val
    return table


def ensure_remeshed(seed, corr, kind, table, t_end=300.0, tag=None):
    """The remeshed run of this start with [remesh] ``table`` to t_end
    (study_out/random/rem_CASE_TAG.npz; tag "base" for the default band, else from the table):
    run and written if it is not there, else read; (path, run)."""
    tag = tag or ("base" if not table else "_".join(f"{k}{v}" for k, v in table.items()))
    path = OUT / f"rem_{case_name(seed, corr, kind)}_{tag}.npz"
    if path.exists():
        return path, load(path)
    out = integrate(config(seed, corr, t_end, remesh=table, kind=kind))
    np.savez(path, table=json.dumps(table), **out)
    print(f"wrote {path}: wall {out['wall']:.1f} s, cpu {out['cpu']:.2f} s, "
          f"{out.get('n_remesh', 0)} remeshes", flush=True)
    return path, out


def cmd_remeshed(args):
    table = parse_sets(args.set)
    tag = args.tag or ("base" if not table else "_".join(f"{k}{v}" for k, v in table.items()))
    path = OUT / f"rem_{case_name(args.seed, args.corr, args.kind)}_{tag}.npz"
    if path.exists():
        path.unlink()  # an explicit run replaces the file
    _, out = ensure_remeshed(args.seed, args.corr, args.kind, table, args.t_end, tag)
    if args.compare:
        ref = best_ref(case_name(args.seed, args.corr, args.kind))
        if ref is not None:
            print(tag, " ".join(f"{tc:g}:{e:+.1e}" for tc, e in errors(out, ref[1]).items()))


def load(path):
    d = np.load(path, allow_pickle=False)
    return {k: d[k] for k in d.files}


def at(t, y, tc):
    i = int(np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - np.log(tc))))
    return float(y[i])


def errors(out, ref, times=CHECK_TIMES, key="kstar"):
    res = {}
    for tc in times:
        if out["t"][-1] >= tc * 0.999 and ref["t"][-1] >= tc * 0.999:
            res[tc] = at(out["t"], out[key], tc) / at(ref["t"], ref[key], tc) - 1
    return res


def robust_from_spectra(out, times=CHECK_TIMES):
    """{t: robust wavenumber of the stored spectrum at t}, by coarsen.engine.wavenumber alone (its own
    spline-refined argmax, not the run's k*), so a reference and a remeshed run are measured the
    same way."""
    from coarsen.engine.wavenumber import robust_wavenumber
    return {tc: robust_wavenumber(out[f"k_{tc:g}"], out[f"a_{tc:g}"])
            for tc in times if f"a_{tc:g}" in out}


def second_lobe(out, times=CHECK_TIMES):
    """{t: height of the second-tallest lobe of |a_k| over the tallest} of the stored spectra
    (0 when no other lobe reaches 0.4 of the tallest): below 1 - BLEND (0.75) the robust
    wavenumber is k* itself."""
    from coarsen.engine.wavenumber import lobes
    res = {}
    for tc in times:
        if f"a_{tc:g}" in out:  # floor 0.4: the lobes that matter (all of them: slow)
            h = np.sort(lobes(out[f"k_{tc:g}"], out[f"a_{tc:g}"], floor=0.4)[1])[::-1]
            res[tc] = float(h[1] / h[0]) if h.size > 1 else 0.0
    return res


def window_P(out, tc, width):
    """P averaged over the trailing window (tc 10^-width, tc], from P_integral at the outputs
    nearest its ends (both runs share the output schedule, so the same window)."""
    t, pi = out["t"], out["P_integral"]
    i1 = int(np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - np.log(tc))))
    i0 = int(np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - np.log(tc * 10.0 ** -width))))
    return float((pi[i1] - pi[i0]) / (t[i1] - t[i0]))


def all_errors(out, ref, p_window=0.1, times=CHECK_TIMES):
    """{quantity: {t: relative error of out against ref}}: argmax k*, the robust wavenumber
    (stored series and recomputed from the spectra) and the window-averaged P."""
    res = {"kstar": errors(out, ref, times), "kr_series": errors(out, ref, times, key="kstar_robust")}
    r_out, r_ref = robust_from_spectra(out, times), robust_from_spectra(ref, times)
    res["kr_spectra"] = {tc: r_out[tc] / r_ref[tc] - 1 for tc in times if tc in r_out and tc in r_ref}
    res[f"P_w{p_window:g}"] = {tc: window_P(out, tc, p_window) / window_P(ref, tc, p_window) - 1
                               for tc in errors(out, ref, times)}
    return res


def refs_of(case):
    """{(dk, h_omega): path} of the brute-force references of a start."""
    res = {}
    for p in OUT.glob(f"brute_{case}_dk*_h*_t*.npz"):
        parts = p.stem.split("_")
        dk = int([x for x in parts if x.startswith("dk")][0][2:])
        h = float([x for x in parts if x.startswith("h")][-1][1:])
        res[(dk, h)] = p
    return res


def best_ref(case, dk=None):
    refs = refs_of(case)
    if not refs:
        return None
    keys = [k for k in refs if dk is None or k[0] == dk] or list(refs)
    key = max(keys, key=lambda k: (k[0], -k[1]))
    return key, load(refs[key])


def cmd_refs(args):
    cases = sorted({p.stem.split("_dk")[0][len("brute_"):] for p in OUT.glob("brute_*.npz")})
    for case in cases:
        refs = refs_of(case)
        key, best = best_ref(case)
        print(f"# {case}: relative differences from the reference dk = 1/{key[0]}, h omega = {key[1]:g}")
        for k in sorted(refs):
            if k == key:
                continue
            for q, e in all_errors(load(refs[k]), best, args.p_window).items():
                print(f"  dk 1/{k[0]:<6d} h {k[1]:<5g} {q:10s}" + "".join(f" | t={tc:g}: {x:+.1e}" for tc, x in e.items()))


def cmd_compare(args):
    rows = {}
    for p in sorted(OUT.glob("rem_*.npz")):
        case = "uniform" if p.stem.startswith("rem_uniform") else "_".join(p.stem[4:].split("_", 2)[:2])
        tag = p.stem[len("rem_" + case + "_"):]
        if args.tags and tag not in args.tags.split(","):
            continue
        ref = best_ref(case, args.ref_dk)
        if ref is None:
            continue
        out = load(p)
        rows.setdefault(tag, {})[case] = (all_errors(out, ref[1], args.p_window), float(out["cpu"]), ref)
    for tag, cases in rows.items():
        print(f"## {tag}: relative errors against the reference (kr = robust wavenumber; "
              f"P_w = P averaged over the trailing {args.p_window:g} decade)")
        for case, (res, cpu, ref) in sorted(cases.items()):
            rk = ref[0]
            print(f"  {case} (ref dk 1/{rk[0]}, h omega {rk[1]:g}; cpu {cpu:.1f}s)")
            print(f"    {'ref h2/h1':10s} " + " ".join(f"{tc:g}:{x:.3f}" for tc, x in second_lobe(ref[1]).items()))
            for q, e in res.items():
                print(f"    {q:10s} " + " ".join(f"{tc:g}:{x:+.1e}" for tc, x in e.items())
                      + f" | max {max(abs(x) for x in e.values()):.1e}")


def late_run(seed, corr, table):
    """The default band (``table`` = {}) or a variant of it from the random-phase start to
    t = 1e10 with 20 outputs per decade, cached in study_out/random/late.json under
    "CASE TABLE": k* at the check times (for errors against any reference), k* t^(2/5) at
    t = 1e2 .. 1e10 (decade d as key "d") and the run's CPU-s. A cached entry is read, not rerun."""
    path = OUT / "late.json"
    cache = json.loads(path.read_text()) if path.exists() else {}
    key = f"{case_name(seed, corr)} {json.dumps(table, sort_keys=True)}"
    if key not in cache or "kstar_check" not in cache[key]:
        out = integrate(config(seed, corr, 1.0e10, remesh=table), per_decade=20, spectra=False)
        cache = json.loads(path.read_text()) if path.exists() else {}
        cache[key] = {"kstar_check": {f"{tc:g}": at(out["t"], out["kstar"], tc) for tc in CHECK_TIMES},
                      "kt25": {str(d): at(out["t"], out["kstar"], 10.0 ** d) * 10.0 ** (0.4 * d)
                               for d in range(2, 11)},
                      "cpu": float(out["cpu"])}
        path.write_text(json.dumps(cache, indent=1))
    return cache[key]


def check_errors(kstar_check, ref):
    """{t: relative k* error} of cached k* at the check times against a reference run."""
    return {tc: kstar_check[f"{tc:g}"] / at(ref["t"], ref["kstar"], tc) - 1
            for tc in CHECK_TIMES if ref["t"][-1] >= tc * 0.999}


def cmd_late(args):
    table = parse_sets(args.set) or {"t_first": 32.0}
    ref = best_ref(case_name(args.seed, args.corr))
    res = {"base": late_run(args.seed, args.corr, {}), "variant": late_run(args.seed, args.corr, table)}
    for name, tab in (("base", {}), ("variant", table)):
        if ref is not None:
            print(f"{case_name(args.seed, args.corr)} {name:7s} {tab}: vs brute force dk 1/{ref[0][0]} " +
                  " ".join(f"{tc:g}:{e:+.1e}" for tc, e in check_errors(res[name]["kstar_check"], ref[1]).items())
                  + f" | cpu to 1e10 {res[name]['cpu']:.1f} s")
    rel = {d: res["variant"]["kt25"][str(d)] / res["base"]["kt25"][str(d)] - 1 for d in range(2, 11)}
    print(f"{case_name(args.seed, args.corr)} {table} vs base (cpu {res['variant']['cpu']:.0f} s vs "
          f"{res['base']['cpu']:.1f} s): " + " ".join(f"1e{d}:{v:+.1e}" for d, v in rel.items()), flush=True)


def cmd_indicator(args):
    """The out-band check (coarsen.remesh.check) against brute force: for every start with a
    reference, the default band to the reference's t_end, its max |projection| over the remeshes
    and its largest k* error at the check times; their ratio."""
    from coarsen.io.results_page import ResultsPage
    from coarsen.remesh.check import OUTBAND_TOL, outband_indicator

    cmd = "python analysis/studies/random_phase_study.py indicator"
    if args.ref_dk != 1600:
        cmd += f" --ref-dk {args.ref_dk}"
    page = ResultsPage(cmd)
    rows = []
    refs = outband_references(args.ref_dk)
    for r in refs:
        ensure_brute(*r)
    cases = [case_name(seed, corr, kind) for seed, corr, kind, _, _ in refs]
    ratios = []
    for case in cases:
        key, ref = best_ref(case, args.ref_dk)
        kind = "uniform" if case == "uniform" else "random_phase"
        seed, corr = (1, 1.0) if kind == "uniform" else (int(case.split("_")[0][1:]), float(case.split("_")[1][1:]))
        t_end = float(ref["t"][-1])
        out = integrate(config(seed, corr, t_end, remesh={}, kind=kind), spectra=False)
        ind, when = outband_indicator([{"t": t, "projection": x} for t, x in zip(out["remesh_t"], out["projection"])])
        err = errors(out, ref)
        worst = max(abs(e) for tc, e in err.items() if tc >= 2)
        flag = "flagged" if ind > OUTBAND_TOL else "not flagged"
        if kind != "uniform":
            ratios.append(worst / ind)
        print(f"{case:8s} (ref dk 1/{key[0]}, t <= {t_end:g}): indicator {ind:.1e} (t = {when:.3g}, {flag}); "
              f"max |k* error| at t >= 2: {worst:.1e} (ratio {worst / ind:.2f}); "
              + " ".join(f"{tc:g}:{e:+.1e}" for tc, e in err.items()), flush=True)
        rows.append([case, f"1/{key[0]}", f"{t_end:g}", f"{ind:.1e} (t = {when:.3g})", flag,
                     f"{worst:.1e}", f"{worst / ind:.2f}"])
    if ratios:
        print(f"random starts: error / indicator {min(ratios):.2f} .. {max(ratios):.2f} over {len(ratios)}")
    if args.out != "-" and rows:
        page.note("The uniform start and random phases (case sS_cC: seed S, correlation C), each "
                  f"against its brute-force reference on dk = 1/{args.ref_dk} at h omega_max = "
                  f"{REF_H_OMEGA:g} (study_out/random/brute_*.npz, run if missing), the default band "
                  "to the reference's t_end; the indicator "
                  f"is the largest |projection| over the remeshes (flagged above OUTBAND_TOL = "
                  f"{OUTBAND_TOL:g}); the k* error is the largest at the check times t >= 2. The "
                  "reference's own high modes come back into the constraint sum from t ~ pi / (omega'(15) "
                  f"dk) = {np.pi * args.ref_dk / (2.5 * 15.0 ** 1.5):.0f}, so errors later than that include "
                  "the reference's.")
        page.table(["start", "reference dk", "to t", "indicator", "flagged", "max k* error",
                    "error / indicator"], rows)
        if ratios:
            page.text(f"Random starts: error / indicator {min(ratios):.2f} .. {max(ratios):.2f} over "
                      f"{len(ratios)} starts.")
        print("wrote", page.write(args.out))


def _brute_outputs(seed, corr, kind, t_end, dk, times, record):
    """A brute-force run (h omega 0.175) with outputs at ``times``; ``record(state, row)`` at each."""
    from coarsen.engine import loop as runner
    from coarsen.workflow.job import Engine

    cfg = config(seed, corr, t_end, dk=dk, h_omega=0.175, kind=kind)
    eng = Engine(cfg)

    class Hook:
        def on_output(self, state, row, spectrum):
            record(state, row)

        def after_output(self, *a):
            pass

        on_failure = on_finish = after_output

    runner.run(eng.initial_state(), eng.constraint, np.asarray(times), [False] * len(times),
               handlers=[Hook()], stepper_factory=eng.stepper_factory)


LINE_BANDS = [0, 2, 5, 10, 20, 50, 100, 200, 400, 800, 1600, 3200]


def lines_analysis(seed, corr, kind, t0, t1, dt, dk, n_lines=8):
    """P's fluctuation spectrum over (t0, t1) in a brute force on dk = 1/DK (h omega 0.175, P
    every dt): a dict with P's mean ("mean"), the rms of P less a quadratic fit ("rms"), the
    share of the fluctuation's power per frequency band ("bands": (lo, hi, share) over
    LINE_BANDS), its ``n_lines`` sharpest lines nu (at least 3 apart, tallest first: "lines"),
    and, for a random start with a reference, the action over the start's near each line k > 3
    over its median on 3 < k < 12 at the check times ("actions": [(t, [(k_line, ratio), ...]),
    ...], and "ref_dk"). A line at nu is 2 omega of k = (nu / 2)^(2/5)."""
    rec = []
    times = np.concatenate(([0.0, 0.5 * t0], np.arange(t0, t1 + 1e-12, dt)))
    _brute_outputs(seed, corr, kind, t1, dk, times, lambda st, row: rec.append((st.t, row["P"])))
    r = np.array(rec)
    r = r[r[:, 0] >= t0 - 1e-9]
    t, P = r[:, 0], r[:, 1]
    dP = P - np.polyval(np.polyfit(t, P, 2), t)
    F = np.abs(np.fft.rfft(dP * np.hanning(t.size))) ** 2
    nu = 2 * np.pi * np.fft.rfftfreq(t.size, d=float(np.median(np.diff(t))))
    res = {"mean": float(P.mean()), "rms": float(dP.std()), "bands": [], "lines": [], "actions": []}
    for lo, hi in zip(LINE_BANDS[:-1], LINE_BANDS[1:]):
        m = (nu >= lo) & (nu < hi)
        res["bands"].append((lo, hi, float(F[m].sum() / F.sum())))
    seen = res["lines"]
    for i in np.argsort(F)[::-1]:
        if all(abs(nu[i] - x) > 3 for x in seen):
            seen.append(float(nu[i]))
        if len(seen) >= n_lines:
            break
    ref = best_ref(case_name(seed, corr, kind))
    if ref is None or kind == "uniform":
        return res
    # the modes of the lines in the reference's stored spectra: action over the start's a_0^2,
    # against its median over 3 < k < 12 (the start is at rest: J0 ~ omega a_0^2 / 2)
    from coarsen.engine.modes.initial import random_phase
    d = ref[1]
    res["ref_dk"] = ref[0][0]
    for tc in CHECK_TIMES:
        if f"k_{tc:g}" not in d:
            continue
        k, a, v = d[f"k_{tc:g}"], d[f"a_{tc:g}"], d[f"v_{tc:g}"]
        om = np.sqrt(np.maximum(k ** 5 + at(d["t"], d["P_mean"], tc) * k ** 3, 1e-300))
        a0 = random_phase(type("Nodes", (), {"k": k, "size": k.size})(), 15.0, seed, 1.0, corr)[0]
        ratio = (v ** 2 + om ** 2 * a ** 2) / (om * np.maximum(a0 ** 2, 1e-300) * k ** 2.5)
        med = np.median(ratio[(k > 3) & (k < 12)])
        parts = []
        for x in seen:
            k0 = (x / 2) ** 0.4
            if k0 > 3:
                near = np.abs(k - k0) < 0.05
                parts.append((k0, float(ratio[near].max() / med)))
        res["actions"].append((tc, parts))
    return res


def cmd_lines(args):
    """P's fluctuation spectrum over (t0, t1): rms, the share of its power per frequency band
    (with the k whose 2 omega it is) and its sharpest lines; a brute force on dk = 1/DK."""
    res = lines_analysis(args.seed, args.corr, args.kind, args.t0, args.t1, args.dt, args.dk)
    print(f"{case_name(args.seed, args.corr, args.kind)}, t = {args.t0:g}-{args.t1:g}: P mean "
          f"{res['mean']:+.3f}, fluctuation rms {res['rms']:.3f}")
    for lo, hi, share in res["bands"]:
        print(f"  nu in [{lo}, {hi}) (2 omega of k in [{(lo / 2) ** 0.4:.2f}, {(hi / 2) ** 0.4:.2f})):"
              f" {share:.3f} of the power")
    print("  sharpest lines nu (k with 2 omega = nu): "
          + " ".join(f"{x:.1f} ({(x / 2) ** 0.4:.3f})" for x in res["lines"]))
    for tc, parts in res["actions"]:
        print(f"  t = {tc:g} (reference dk = 1/{res['ref_dk']}): largest action / start near the lines, "
              "over its median: " + ", ".join(f"k = {k0:.2f}: {x:.1f}x" for k0, x in parts))


SLAB_WINDOWS = (1.9, 2.9, 4.5, 9.0)


def slab_analysis(seed, corr, kind, K, t_end, dk):
    """The modes k >= K in a brute force on dk = 1/DK (2000 outputs per decade from t = 0.01):
    per window [lo, hi = 1.1 lo + 0.1] of SLAB_WINDOWS inside t_end, a dict of their share of
    (A2) (sum w k^2 a^2 over the whole sum C: mean "share" and rms "share_rms"), its phase
    average (sum w k^2 J / omega over C: "averaged"), and their summed action J (mean "J",
    relative rms "J_rms"); a list of these in window order, each with "lo" and "hi"."""
    rec = []

    def record(st, row):
        k, a, v = st.grid.k, st.a, st.v
        w = st.grid.w
        m = k >= K
        om = np.sqrt(np.maximum(k[m] ** 5 + row["P_mean"] * k[m] ** 3, 1e-300))
        J = (v[m] ** 2 + om ** 2 * a[m] ** 2) / (2 * om)
        rec.append((st.t, np.sum(w[m] * k[m] ** 2 * a[m] ** 2), np.sum(w[m] * k[m] ** 2 * J / om),
                    np.sum(w[m] * J), np.sum(w * k ** 2 * a ** 2)))

    from coarsen.engine.outputs import log_times
    times = np.unique(np.concatenate(([0.0], log_times(0.01, t_end, 2000))))
    _brute_outputs(seed, corr, kind, t_end, dk, times, record)
    r = np.array(rec)
    res = []
    for lo in SLAB_WINDOWS:
        q = (r[:, 0] >= lo) & (r[:, 0] <= lo * 1.1 + 0.1)
        if np.any(q):
            inst, ad, J, C = r[q, 1], r[q, 2], r[q, 3], r[q, 4].mean()
            res.append({"lo": lo, "hi": lo * 1.1 + 0.1, "share": float(inst.mean() / C), "share_rms": float(inst.std() / C),
                       "averaged": float(ad.mean() / C), "J": float(J.mean()), "J_rms": float(J.std() / J.mean())})
    return res


def cmd_slab(args):
    """The modes above K in a brute force: their summed action (adiabatic invariant) and share of
    (A2), instantaneous and phase-averaged, over windows of t (from t = 1.9 to t_end)."""
    res = slab_analysis(args.seed, args.corr, args.kind, args.K, args.t_end, args.dk)
    print(f"{case_name(args.seed, args.corr, args.kind)}: modes k >= {args.K:g} (brute force dk = 1/{args.dk})")
    for x in res:
        print(f"  t in [{x['lo']:g}, {x['hi']:.3g}]: share {x['share']:.5f} (rms {x['share_rms']:.1e}),"
              f" phase-averaged {x['averaged']:.5f}; sum of actions {x['J']:.6g} (rms {x['J_rms']:.1e})")


PAGE_STARTS = [(seed, corr) for corr in (1.0, 0.5) for seed in (1, 2, 3)]
CONV_DKS = "400,3200,6400,16000"
# the band variants on seed 2, correlation 1: (tag, [remesh] table, t_end, what it is)
VARIANTS = [("base", {}, 300.0, "default"),
            ("beta40_taper1.000001_t10", {"beta": 40, "taper": 1.000001}, 10.0,
             "nothing moved out to t = 10"),
            ("beta40_taper2_t10", {"beta": 40, "taper": 2}, 10.0, ""),
            ("tau_omega200", {"tau_omega": 200}, 300.0, "out-band filter {tau:g}x slower"),
            ("taper1.2", {"taper": 1.2}, 300.0, ""),
            ("beta20_taper1.05", {"beta": 20, "taper": 1.05}, 300.0, ""),
            ("beta20_taper1.3", {"beta": 20, "taper": 1.3}, 300.0, ""),
            ("beta30_taper1.05", {"beta": 30, "taper": 1.05}, 300.0, "")]
LATE_VARIANT = {"t_first": 32.0}
LATE_WIDE = (2, 1.0, {"beta": 20, "taper": 1.05})
LINES = [(2, 1.0, "random_phase", 3.0, 5.0), (2, 1.0, "random_phase", 8.0, 10.0),
         (1, 1.0, "random_phase", 3.0, 5.0), (1, 1.0, "uniform", 3.0, 5.0)]
LINES_DT, LINES_DK = 5e-4, 800
SLAB = dict(seed=2, corr=1.0, kind="random_phase", K=10.688, t_end=10.0, dk=800)


def cached(key, compute):
    """compute() cached in study_out/random/page_cache.json under key (JSON values): the
    page's short brute-force analyses, run once."""
    path = OUT / "page_cache.json"
    cache = json.loads(path.read_text()) if path.exists() else {}
    if key not in cache:
        cache[key] = json.loads(json.dumps(compute()))
        path.write_text(json.dumps(cache, indent=1))
    return cache[key]


def peak_error(out, ref, tc):
    """Relative error of the spectrum's peak amplitude max |a_k| at tc."""
    return float(np.max(np.abs(out[f"a_{tc:g}"])) / np.max(np.abs(ref[f"a_{tc:g}"])) - 1)


def _rng(xs, fmt="{:.1e}"):
    """'lo .. hi' of the magnitudes of xs (one value: itself)."""
    m = sorted(abs(x) for x in xs)
    return fmt.format(m[0]) if len(m) == 1 or fmt.format(m[0]) == fmt.format(m[-1]) else \
        f"{fmt.format(m[0])} .. {fmt.format(m[-1])}"


def _srng(xs, fmt="{:+.1e}"):
    """'lo .. hi' of the signed values of xs."""
    return f"{fmt.format(min(xs))} .. {fmt.format(max(xs))}"


def _k_of(nu):
    return (nu / 2) ** 0.4


def cmd_page(args):
    """docs/results/random_phases.md: every run the page reads (references, remeshed runs, band
    variants, the late runs; each skipped when its file or cache entry exists), then the page
    from them (the lines and slab brute forces are short and run each time)."""
    from coarsen.config import LEGACY_REMESH
    from coarsen.engine.wavenumber import BLEND
    from coarsen.io.results_page import ResultsPage

    cmd = "python analysis/studies/random_phase_study.py page"
    if args.conv_dks != CONV_DKS:
        cmd += f" --conv-dks {args.conv_dks}"
    page = ResultsPage(cmd)
    conv = sorted(int(x) for x in args.conv_dks.split(","))
    # --- the runs
    ensure_brute(1, 1.0, "uniform", 1600, 300.0)
    for seed, corr in PAGE_STARTS:
        ensure_brute(seed, corr, "random_phase", 1600, 300.0)
    for dk in conv:
        ensure_brute(1, 1.0, "random_phase", dk, 300.0)
    rem = {case_name(s, c): ensure_remeshed(s, c, "random_phase", {}, 300.0, "base")[1] for s, c in PAGE_STARTS}
    rem["uniform"] = ensure_remeshed(1, 1.0, "uniform", {}, 300.0, "base")[1]
    var = {tag: ensure_remeshed(2, 1.0, "random_phase", tab, t_end, tag)[1] for tag, tab, t_end, _ in VARIANTS}
    late = {case_name(s, c): (late_run(s, c, {}), late_run(s, c, LATE_VARIANT)) for s, c in PAGE_STARTS}
    wide = late_run(LATE_WIDE[0], LATE_WIDE[1], LATE_WIDE[2])
    refs = {case: best_ref(case) for case in rem}
    lines = [(seed, corr, kind, t0, t1, cached(f"lines {case_name(seed, corr, kind)} {t0:g} {t1:g} "
                                                f"{LINES_DT:g} {LINES_DK}", lambda: lines_analysis(
                                                    seed, corr, kind, t0, t1, LINES_DT, LINES_DK)))
             for seed, corr, kind, t0, t1 in LINES]
    slab = cached("slab " + json.dumps(SLAB, sort_keys=True), lambda: slab_analysis(**SLAB))
    if args.runs_only:
        return
    ref_note = ", ".join(f"{case} 1/{r[0][0]}" for case, r in refs.items())
    t_head = [f"t = {tc:g}" if i == 0 else f"{tc:g}" for i, tc in enumerate(CHECK_TIMES)]

    cpu_refs = sum(float(load(path)["cpu"]) for case in refs for path in refs_of(case).values())
    cpu_rem = sum(float(o["cpu"]) for o in list(rem.values()) + list(var.values()))
    cpu_late = sum(v[0]["cpu"] + v[1]["cpu"] for v in late.values()) + wide["cpu"]
    page.note(f"The runs it read (made by this command when missing, else reused) took {cpu_refs:.0f} CPU-s "
              f"(references), {cpu_rem:.0f} (remeshed runs to 300) and {cpu_late:.0f} (late runs to 1e10) when made.")
    page.note(f"References: brute force on a uniform grid at h omega_max = {REF_H_OMEGA:g}, the finest "
              f"of each start ({ref_note}). Errors are relative, run / reference - 1.")
    # --- the references
    om15 = 2.5 * 15.0 ** 1.5  # omega'(15) at P = 0
    dks = sorted({1600, *conv})
    page.text(
        "`analysis/studies/random_phase_study.py` compares remeshed random-phase runs with fixed-grid "
        f"references (h omega_max = {REF_H_OMEGA:g}). A uniform grid's high-k modes come back into the "
        "constraint sum at t ~ pi / (omega'(15) dk) (" + ", ".join(
            f"{np.pi * dk / om15:.0f}" for dk in dks) + " for dk = " + ", ".join(f"1/{dk}" for dk in dks)
        + "), which bounds a reference's accuracy (`refs`):")
    key, best = best_ref("s1_c1")
    rows = []
    for k, path in sorted(refs_of("s1_c1").items()):
        if k != key:
            e = errors(load(path), best)
            rows.append([f"1/{k[0]}", f"{k[1]:g}", f"{np.pi * k[0] / om15:.0f}"]
                        + [f"{e[tc]:+.1e}" if tc in e else "" for tc in CHECK_TIMES])
    page.heading(f"Seed 1, correlation 1: each reference's k* against the finest (dk = 1/{key[0]})")
    page.table(["dk", "h omega", "recurrence t"] + t_head, rows)
    if (1600, REF_H_OMEGA) in refs_of("s1_c1") and key[0] > 1600:
        e16 = errors(load(refs_of("s1_c1")[(1600, REF_H_OMEGA)]), best)
        page.text(f"The other starts' references are on dk = 1/1600: up to t = 30 within "
                  f"{max(abs(e16[tc]) for tc in CHECK_TIMES if tc <= 30):.0e} of the finer one, at t = 100-300 "
                  f"past their recurrence and {_rng([e16[tc] for tc in (100.0, 300.0)])} off (seed 1), so "
                  "differences of that size there are the reference's.")
    # --- the default band's error
    rows = []
    for corr in (1.0, 0.5):
        errs = [check_errors(late[case_name(s, corr)][0]["kstar_check"], refs[case_name(s, corr)][1])
                for s, c in PAGE_STARTS if c == corr]
        rows.append([f"{corr:g}"] + [_srng([e[tc] for e in errs]) for tc in CHECK_TIMES])
    page.heading("The default band's k* error, seeds 1, 2, 3 (runs to 1e10 with 20 outputs per decade, `late`)")
    page.table(["correlation"] + t_head, rows)
    # --- robust wavenumber, spectrum, P
    rows, pts = [], []
    for case, out in rem.items():
        ref = refs[case][1]
        ae = all_errors(out, ref, 0.1)
        lobe = second_lobe(ref)
        for tc in CHECK_TIMES:
            if tc not in ae["kstar"]:
                continue
            pk = peak_error(out, ref, tc)
            pts.append((case, tc, lobe[tc], ae["kstar"][tc], ae["kr_series"][tc], ae["kr_spectra"][tc], pk,
                        ae["P_w0.1"][tc]))
            rows.append([case, f"{tc:g}", f"{lobe[tc]:.2f}", f"{ae['kstar'][tc]:+.1e}",
                         f"{ae['kr_series'][tc]:+.1e}", f"{ae['kr_spectra'][tc]:+.1e}", f"{pk:+.1e}",
                         f"{ae['P_w0.1'][tc]:+.1e}"])
    rnd = [x for x in pts if x[0] != "uniform"]
    lead = [x for x in rnd if x[2] < 1 - BLEND]
    same = [x for x in lead if abs(x[4] - x[3]) <= 1e-12]
    close = [x for x in rnd if x[2] >= 1 - BLEND]
    late_pk = [x[6] for x in rnd if x[1] >= 10]
    uni_pk = [x[6] for x in pts if x[0] == "uniform" and x[1] >= 10]
    p_early = [x[7] for x in rnd if 3 <= x[1] <= 30]
    page.text(
        f"The robust wavenumber (`kstar_robust`) is no better: at {len(lead)} of these {len(rnd)} random-start "
        f"points the reference's second lobe is below {1 - BLEND:g} of the tallest and there the robust "
        f"wavenumber's error is k*'s at {len(same)}; where the second lobe is within {BLEND:.0%} "
        f"({len(close)} points, at t = " + ", ".join(f"{t:g}" for t in sorted({x[1] for x in close}))
        + ") its weights follow the lobes' heights, and the remeshed heights are off, so it is off by up to "
        + (f"{max(abs(x[4]) for x in close):.1e}" if close else "-") + " (the series; recomputed from the "
        "spectra: " + (f"{max(abs(x[5]) for x in close):.1e}" if close else "-") + "). So the error is not "
        "argmax's ill-conditioning: the remeshed spectrum itself is off, its peak amplitude by "
        f"{_rng(late_pk)} from t = 10 on (uniform start: <= {max(abs(x) for x in uni_pk):.1e}), P averaged "
        f"over 0.1 decade by {_rng(p_early)} at t = 3-30 (`compare --p-window 0.1`).")
    page.heading("The default band (100 outputs per decade) against the references: the reference's "
                 "second lobe over its tallest, the relative errors of k*, of the robust wavenumber "
                 "(stored series; recomputed from both spectra), of the peak amplitude and of P "
                 "averaged over the trailing 0.1 decade")
    page.table(["start", "t", "ref. h2/h1", "k*", "robust (series)", "robust (spectra)", "peak amplitude",
                "P (0.1 decade)"], rows)
    r100 = errors(rem["s2_c1"], refs["s2_c1"][1])
    r20 = check_errors(late["s2_c1"][0]["kstar_check"], refs["s2_c1"][1])
    page.text("Remeshes run on their own clock, so the error does not depend on the output schedule "
              "(seed 2, correlation 1, k* error):")
    page.table(["outputs per decade"] + t_head,
               [["100"] + [f"{r100[tc]:+.1e}" for tc in CHECK_TIMES],
                ["20"] + [f"{r20[tc]:+.1e}" for tc in CHECK_TIMES]])
    # --- the cause: lines in P
    s2 = lines[0][5]
    top = max(s2["bands"], key=lambda b: b[2])
    kl = [_k_of(x) for x in s2["lines"] if _k_of(x) > 3]
    ub = max(lines[3][5]["bands"], key=lambda b: b[2])
    page.text(
        "Measured cause: the modes handed to the adiabatic out-band while they are still coherent. A random "
        "start's P is rough, and made of sharp lines from its high-k modes (`python "
        f"analysis/studies/random_phase_study.py lines`, a brute force at dk = 1/{LINES_DK} with P every "
        f"{LINES_DT:g}): for seed 2 at t = 3-5 P's fluctuation is {s2['rms']:.2f} rms "
        f"({s2['rms'] / abs(s2['mean']):.1f}x its mean), {top[2]:.0%} of its power at nu = {top[0]}-{top[1]}, "
        f"its sharpest lines above k = 3 at 2 omega of k = {min(kl):.2f}-{max(kl):.2f} (table); for the uniform start it is "
        f"{lines[3][5]['rms']:.3f} rms, {ub[2]:.0%} of its power at nu = {ub[0]}-{ub[1]}, its sharpest line at "
        f"nu = {lines[3][5]['lines'][0]:.0f} (2 omega(15) = {2 * 15 ** 2.5:.0f} at P = 0, the grid's top).")
    rows = []
    for seed, corr, kind, t0, t1, res in lines:
        tb = max(res["bands"], key=lambda b: b[2])
        rows.append([case_name(seed, corr, kind), f"{t0:g}-{t1:g}", f"{res['mean']:+.3f}", f"{res['rms']:.3f}",
                     f"{tb[0]}-{tb[1]}: {tb[2]:.0%}",
                     ", ".join(f"{x:.1f} ({_k_of(x):.2f})" for x in res["lines"])])
    page.heading(f"P's fluctuation (P less a quadratic fit over the window) in brute force at dk = 1/{LINES_DK}")
    page.table(["start", "t", "P mean", "rms", "band of most power: share", "sharpest lines nu (k)"], rows)
    act = s2["actions"]
    if act:
        page.heading(f"Seed 2: the largest action over the start's near each line's k (|k - k_line| < 0.05), "
                     f"over its median on 3 < k < 12, in the reference (dk = 1/{s2['ref_dk']})")
        page.table(["line k"] + [f"t = {tc:g}" for tc, _ in act],
                   [[f"{k0:.2f}"] + [f"{parts[j][1]:.1f}" for _, parts in act]
                    for j, (k0, _) in enumerate(act[0][1])])
        first, last = act[0][1], act[-1][1]
        up = [j for j, (_, x) in enumerate(first) if x > 2]
        rest = [x for j, (_, x) in enumerate(first) if j not in up]
        if up and rest:
            page.text(f"{len(up)} of these {len(first)} lines sit on modes amplified before t = 1 (action over "
                      f"the start {_rng([first[j][1] for j in up], '{:.1f}')}x the median at t = {act[0][0]:g}, "
                      f"{_rng([last[j][1] for j in up], '{:.1f}')}x at t = {act[-1][0]:g}), the others on modes "
                      f"that were not ({_rng(rest, '{:.1f}')}x).")
    w = slab
    page.text(
        f"The modes above the first remesh's band top (k >= {SLAB['K']:g}, seed 2) keep their actions (`slab`, "
        f"brute force at dk = 1/{SLAB['dk']}): summed, constant to {max(x['J_rms'] for x in w):.0e} (rms) within "
        f"each window and to {(max(x['J'] for x in w) - min(x['J'] for x in w)) / w[0]['J']:.0e} from t = "
        f"{w[0]['lo']:g} to {SLAB['t_end']:g}, and their share of (A2) fluctuates by "
        f"{w[0]['share_rms']:.0e} of C at t = {w[0]['lo']:g}, {w[-1]['share_rms']:.0e} at {w[-1]['lo']:g}; the "
        "out-band keeps the actions; what it drops is their coherent part, and that is what matters.")
    page.table(["t window", "share of (A2)", "rms", "phase-averaged share", "summed action", "rel. rms"],
               [[f"{x['lo']:g}-{x['hi']:.3g}", f"{x['share']:.5f}", f"{x['share_rms']:.1e}",
                 f"{x['averaged']:.5f}", f"{x['J']:.6g}", f"{x['J_rms']:.1e}"] for x in slab])
    # --- the band variants
    ref2 = refs["s2_c1"][1]
    rows, verr = [], {}
    prev = None
    for tag, tab, t_end, what in VARIANTS:
        e = errors(var[tag], ref2)
        verr[tag] = e
        same = prev is not None and np.array_equal(var[tag]["kstar"], var[prev]["kstar"])
        prev = tag
        if not tab:
            label = f"default (beta {LEGACY_REMESH['beta']:g}, taper {LEGACY_REMESH['taper']:g})"
        else:
            label = ", ".join(f"{k} {v}" for k, v in tab.items())
            if what:
                label += f" ({what.format(tau=tab.get('tau_omega', 1) / LEGACY_REMESH['tau_omega']):s})"
        if same:
            label += " (the run above, bit for bit: the band top is held at the grid's top, so the taper hands nothing out)"
        rows.append([label] + [f"{e[tc]:+.1e}" if tc in e else "" for tc in CHECK_TIMES[1:]]
                    + [f"{float(var[tag]['cpu']):.1f} s to {t_end:g}"])
    page.text("On seed 2, correlation 1: the k* error of band variants (`python analysis/studies/"
              "random_phase_study.py remeshed --seed 2 --corr 1 --compare [--set KEY=VALUE ...]`; CPU-s on the "
              "shared machine):")
    page.table(["band"] + t_head[1:] + ["CPU"], rows)
    cpu0 = float(var["base"]["cpu"])
    cure = ["beta20_taper1.05", "beta30_taper1.05"]  # the wider bands with a sharp taper
    page.text(
        "Two more variants were measured before the remesh clock and not kept (the leaving actions taken from "
        "the instantaneous P instead of the filtered one; the remesh's corrections carried by the taper "
        "window's modes only): neither moved the error. So neither the out-band's share (the actions, its P "
        "filter) nor where the remesh's corrections land moves the error; which modes leave the resolved "
        "dynamics, and when, does. A wider band and a sharper taper cure the early times (to t = 10: "
        + _rng([verr[t][tc] for t in cure for tc in (3.0, 10.0)]) + ") for "
        + _rng([float(var[t]["cpu"]) / cpu0 for t in cure], "{:.0f}") + "x the CPU, but once the band top "
        "falls below the spectrum's top the error is back (" + _rng([verr[t][tc] for t in cure for tc in (100.0, 300.0)])
        + " at t = 100-300): the lines stay coherent past t = 300.")
    # --- t_first and the late bias
    tf_err = {case: check_errors(v[1]["kstar_check"], refs[case][1]) for case, v in late.items()}
    early = [e[tc] for e in tf_err.values() for tc in CHECK_TIMES if tc <= 30]
    later = [e[tc] for e in tf_err.values() for tc in CHECK_TIMES if tc > 30 and tc in e]
    cpu_b = [v[0]["cpu"] for v in late.values()]
    cpu_v = [v[1]["cpu"] for v in late.values()]
    # the default band's bias: its k* t^(2/5) over the variant's, less 1
    bias = [v[0]["kt25"][str(d)] / v[1]["kt25"][str(d)] - 1 for v in late.values() for d in range(3, 11)]
    wb = late_run(LATE_WIDE[0], LATE_WIDE[1], {})
    wbias = [wb["kt25"][str(d)] / wide["kt25"][str(d)] - 1 for d in range(3, 11)]
    spread = []
    for corr in (1.0, 0.5):
        for d in range(3, 11):
            x = np.array([late[case_name(s, corr)][0]["kt25"][str(d)] for s, c in PAGE_STARTS if c == corr])
            spread.append(float(x.std(ddof=1) / x.mean()))
    tab = ", ".join(f"{k} = {v:g}" for k, v in LATE_VARIANT.items())
    page.text(
        f"Keeping every mode resolved until P is smooth is the only cure found, and it costs what brute force "
        f"costs: `[remesh] {tab}` gives <= {max(abs(x) for x in early):.1e} up to t = 30 but {_rng(later)} at "
        f"t = 100-300 (seeds 1-3, correlation 1 and 0.5), for {np.mean(cpu_v):.0f} CPU-s instead of "
        f"{np.mean(cpu_b):.0f} to t = 1e10.")
    page.text(
        "A slab kept on its old nodes was tried too (a prototype, not kept: branch `slab`, f04f3a4; its "
        "measurements are in that branch, not regenerated here): at a remesh the old nodes above the new band's "
        "cut keep their (a, a'), untapered, and leave whole to the adiabatic out-band once their neighbour "
        "phase step passes a limit. While the coherent modes stay on their nodes k* is right, for several "
        "times the default's CPU. It fails later in two ways that pull against each other: a coarse slab "
        "recurs once its phase step passes ~pi, and the pieces that leave still carry coherent lines. And its "
        "step must be set by the slab's own top (omega h = 0.35): at the band's step the run blows up. Keeping "
        "the line-carrying nodes resolved to t = 300 cost what the brute force costs. What the measurements "
        "point to: the line-carrying modes must stay phase-resolved as long as their lines are coherent (past "
        "t = 300), and their node count grows like t; a multirate step (those modes at their own short step "
        "inside the band's) would cut the cost of stepping them, not their number. A closure for the lines' "
        "effect on the slow P is what is left; not built.")
    wt = ", ".join(f"{k} {v}" for k, v in LATE_WIDE[2].items())
    page.text(
        f"The early error survives to late times as a bias of the default band's k* t^(2/5) of {_srng(bias)} "
        f"(default / variant - 1, t = 1e3-1e10, "
        f"against `{tab}`, seeds 1-3 at correlation 1 and 0.5; `late`); seed {LATE_WIDE[0]} against {wt}: "
        f"{_srng(wbias)}, {wbias[-1]:+.1e} at 1e10 (`late --seed {LATE_WIDE[0]} --corr {LATE_WIDE[1]:g} "
        + " ".join(f"--set {k}={v}" for k, v in LATE_WIDE[2].items())
        + f"`, {wide['cpu']:.0f} CPU-s against {wb['cpu']:.1f} to 1e10). The seed-to-seed spread of k* t^(2/5) "
        f"over these seeds (relative standard deviation of seeds 1-3, per correlation, 1e3-1e10) is "
        f"{_rng(spread, '{:.1%}')}, {min(spread) / max(abs(x) for x in bias):.0f}x the largest bias or more. "
        "Ensembles therefore use the default band.")
    print("wrote", page.write(args.out))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    for name, func in (("brute", cmd_brute), ("remeshed", cmd_remeshed)):
        b = sub.add_parser(name)
        b.add_argument("--seed", type=int, default=1)
        b.add_argument("--corr", type=float, default=1.0)
        b.add_argument("--kind", default="random_phase", choices=("random_phase", "uniform"))
        b.add_argument("--t-end", type=float, default=300.0)
        b.set_defaults(func=func)
        if name == "brute":
            b.add_argument("--dk", type=int, default=1600, help="spacing 1/DK")
            b.add_argument("--h-omega", type=float, default=REF_H_OMEGA)
        else:
            b.add_argument("--set", action="append", help="a [remesh] key=value (repeatable)")
            b.add_argument("--tag", default=None)
            b.add_argument("--compare", action="store_true")
    c = sub.add_parser("compare")
    c.add_argument("--ref-dk", type=int, default=None)
    c.add_argument("--tags", default=None)
    c.add_argument("--p-window", type=float, default=0.1, help="decades of the trailing P window")
    c.set_defaults(func=cmd_compare)
    r = sub.add_parser("refs")
    r.add_argument("--p-window", type=float, default=0.1, help="decades of the trailing P window")
    r.set_defaults(func=cmd_refs)
    ln = sub.add_parser("lines")
    for name, val in (("--seed", 2), ("--dk", 800)):
        ln.add_argument(name, type=int, default=val)
    for name, val in (("--corr", 1.0), ("--t0", 3.0), ("--t1", 5.0), ("--dt", 5e-4)):
        ln.add_argument(name, type=float, default=val)
    ln.add_argument("--kind", default="random_phase", choices=("random_phase", "uniform"))
    ln.set_defaults(func=cmd_lines)
    sl = sub.add_parser("slab")
    for name, val in (("--seed", 2), ("--dk", 800)):
        sl.add_argument(name, type=int, default=val)
    for name, val in (("--corr", 1.0), ("--K", 10.688), ("--t-end", 10.0)):
        sl.add_argument(name, type=float, default=val)
    sl.add_argument("--kind", default="random_phase", choices=("random_phase", "uniform"))
    sl.set_defaults(func=cmd_slab)
    ind = sub.add_parser("indicator")
    ind.add_argument("--out", default="docs/results/outband_check.md", help="the results file ('-': none)")
    ind.add_argument("--ref-dk", type=int, default=1600, help="the references' spacing 1/DK (run if missing)")
    ind.set_defaults(func=cmd_indicator)
    pg = sub.add_parser("page")
    pg.add_argument("--conv-dks", default=CONV_DKS,
                    help="seed 1's references for the convergence table: spacings 1/DK, comma-separated")
    pg.add_argument("--out", default="docs/results/random_phases.md", help="the results file")
    pg.add_argument("--runs-only", action="store_true", help="make the runs the page reads, write no page")
    pg.set_defaults(func=cmd_page)
    lt = sub.add_parser("late")
    lt.add_argument("--seed", type=int, default=1)
    lt.add_argument("--corr", type=float, default=1.0)
    lt.add_argument("--set", action="append", help="the variant's [remesh] key=value")
    lt.set_defaults(func=cmd_late)
    args = p.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    args.func(args)


if __name__ == "__main__":
    main()
