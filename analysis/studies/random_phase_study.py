"""Issue 17 study: remeshed random-phase runs against brute force, and why they differ.

The random-phase start of the paper set-up (n = 0, at rest, a_k = cos phi(k) on 0 < k <= 15,
phases a smooth field of k with correlation length ``corr``), integrated

  * on a fixed uniform grid dk = 1/DK, k <= 15 (the brute-force reference; RATTLE at
    h omega_max = 0.35, the engine's fixed-grid default), and
  * with the engine's remeshing ([remesh] table: any RemeshParams key),

with outputs at the check times 1, 3, 10, 30, 100, 300 and ``per_decade`` log-spaced times
(for running means of P), and spectra at the check times. Results: study_out/random/*.npz.

    python analysis/studies/random_phase_study.py brute --seed 1 --corr 1 --dk 1600 [--t-end 300] [--h-omega 0.35]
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
        quantities as compare)
    python analysis/studies/random_phase_study.py lines [--seed 2 --corr 1 --t0 3 --t1 5 --dt 5e-4 --dk 800]
        P's fluctuation spectrum in a brute force: rms, power per frequency band, sharpest lines
    python analysis/studies/random_phase_study.py slab [--seed 2 --corr 1 --K 10.688 --t-end 10 --dk 800]
        the modes above K in a brute force: summed action and share of (A2) over time
    python analysis/studies/random_phase_study.py indicator
        the out-band check (coarsen.remesh.check): for every start with a reference, the
        default band's max |projection| over its remeshes against its largest k* error
    python analysis/studies/random_phase_study.py late --seed 1 --corr 1 [--set t_first=32 ...]
        does the early error survive? k* t^(2/5) at 1e2 .. 1e10 of the default band against a
        variant (default: t_first = 32, exact to 2e-5 up to t = 30), relative differences

Heavy: a reference at dk = 1/6400 to t = 300 is ~7e10 mode-steps (minutes). Run one at a time.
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


def cmd_brute(args):
    cfg = config(args.seed, args.corr, args.t_end, dk=args.dk, h_omega=args.h_omega, kind=args.kind)
    out = integrate(cfg)
    name = OUT / f"brute_{case_name(args.seed, args.corr, args.kind)}_dk{args.dk}_h{args.h_omega:g}_t{args.t_end:g}.npz"
    np.savez(name, **out)
    print(f"wrote {name}: wall {out['wall']:.1f} s, cpu {out['cpu']:.1f} s", flush=True)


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


def cmd_remeshed(args):
    table = parse_sets(args.set)
    cfg = config(args.seed, args.corr, args.t_end, remesh=table, kind=args.kind)
    out = integrate(cfg)
    tag = args.tag or ("base" if not table else "_".join(f"{k}{v}" for k, v in table.items()))
    name = OUT / f"rem_{case_name(args.seed, args.corr, args.kind)}_{tag}.npz"
    np.savez(name, table=json.dumps(table), **out)
    print(f"wrote {name}: wall {out['wall']:.1f} s, cpu {out['cpu']:.2f} s, "
          f"{out.get('n_remesh', 0)} remeshes", flush=True)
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


def cmd_late(args):
    table = parse_sets(args.set) or {"t_first": 32.0}
    res = {}
    ref = best_ref(case_name(args.seed, args.corr))
    early = {}
    for name, tab in (("base", {}), ("variant", table)):
        out = integrate(config(args.seed, args.corr, 1.0e10, remesh=tab), per_decade=20, spectra=False)
        res[name] = {d: at(out["t"], out["kstar"], 10.0 ** d) * 10.0 ** (0.4 * d) for d in range(2, 11)}
        res[name]["cpu"] = out["cpu"]
        if ref is not None:
            early[name] = errors(out, ref[1])
            print(f"{case_name(args.seed, args.corr)} {name:7s} {tab}: vs brute force " +
                  " ".join(f"{tc:g}:{e:+.1e}" for tc, e in early[name].items()) + f" | cpu to 1e10 {out['cpu']:.1f} s")
    rel = {d: res["variant"][d] / res["base"][d] - 1 for d in range(2, 11)}
    print(f"{case_name(args.seed, args.corr)} {table} vs base (cpu {res['variant']['cpu']:.0f} s vs "
          f"{res['base']['cpu']:.1f} s): " + " ".join(f"1e{d}:{v:+.1e}" for d, v in rel.items()), flush=True)
    path = OUT / "late.json"
    allres = json.loads(path.read_text()) if path.exists() else {}
    allres[f"{case_name(args.seed, args.corr)} {json.dumps(table, sort_keys=True)}"] = {
        "late_rel": {str(d): v for d, v in rel.items()},
        "early_vs_brute": {name: {f"{tc:g}": v for tc, v in e.items()} for name, e in early.items()},
        "cpu": {name: res[name]["cpu"] for name in res}}
    path.write_text(json.dumps(allres, indent=1))


def cmd_indicator(args):
    """The out-band check (coarsen.remesh.check) against brute force: for every start with a
    reference, the default band to the reference's t_end, its max |projection| over the remeshes
    and its largest k* error at the check times; their ratio."""
    from coarsen.io.results_page import ResultsPage
    from coarsen.remesh.check import OUTBAND_TOL, outband_indicator

    page = ResultsPage("python analysis/studies/random_phase_study.py indicator (after `refs`: the "
                       "brute-force references it reads)")
    rows = []
    cases = sorted({"uniform" if p.stem.startswith("brute_uniform") else "_".join(p.stem.split("_")[1:3])
                    for p in OUT.glob("brute_*.npz")})
    ratios = []
    for case in cases:
        key, ref = best_ref(case)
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
        page.note("Every start with a brute-force reference (study_out/random/brute_*.npz; case sS_cC: "
                  "seed S, correlation C), the default band to the reference's t_end; the indicator "
                  f"is the largest |projection| over the remeshes (flagged above OUTBAND_TOL = "
                  f"{OUTBAND_TOL:g}); the k* error is the largest at the check times t >= 2.")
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


def cmd_lines(args):
    """P's fluctuation spectrum over (t0, t1): rms, the share of its power per frequency band
    (with the k whose 2 omega it is) and its sharpest lines; a brute force on dk = 1/DK."""
    rec = []
    times = np.concatenate(([0.0, 0.5 * args.t0], np.arange(args.t0, args.t1 + 1e-12, args.dt)))
    _brute_outputs(args.seed, args.corr, args.kind, args.t1, args.dk, times,
                   lambda st, row: rec.append((st.t, row["P"])))
    r = np.array(rec)
    r = r[r[:, 0] >= args.t0 - 1e-9]
    t, P = r[:, 0], r[:, 1]
    dP = P - np.polyval(np.polyfit(t, P, 2), t)
    F = np.abs(np.fft.rfft(dP * np.hanning(t.size))) ** 2
    nu = 2 * np.pi * np.fft.rfftfreq(t.size, d=float(np.median(np.diff(t))))
    print(f"{case_name(args.seed, args.corr, args.kind)}, t = {args.t0:g}-{args.t1:g}: P mean "
          f"{P.mean():+.3f}, fluctuation rms {dP.std():.3f}")
    edges = [0, 2, 5, 10, 20, 50, 100, 200, 400, 800, 1600, 3200]
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (nu >= lo) & (nu < hi)
        print(f"  nu in [{lo}, {hi}) (2 omega of k in [{(lo / 2) ** 0.4:.2f}, {(hi / 2) ** 0.4:.2f})):"
              f" {F[m].sum() / F.sum():.3f} of the power")
    seen = []
    for i in np.argsort(F)[::-1]:
        if all(abs(nu[i] - x) > 3 for x in seen):
            seen.append(nu[i])
        if len(seen) >= 8:
            break
    print("  sharpest lines nu (k with 2 omega = nu): "
          + " ".join(f"{x:.1f} ({(x / 2) ** 0.4:.3f})" for x in seen))
    ref = best_ref(case_name(args.seed, args.corr, args.kind))
    if ref is None or args.kind == "uniform":
        return
    # the modes of the lines in the reference's stored spectra: action over the start's a_0^2,
    # against its median over 3 < k < 12 (the start is at rest: J0 ~ omega a_0^2 / 2)
    from coarsen.engine.modes.initial import random_phase
    d = ref[1]
    for tc in CHECK_TIMES:
        if f"k_{tc:g}" not in d:
            continue
        k, a, v = d[f"k_{tc:g}"], d[f"a_{tc:g}"], d[f"v_{tc:g}"]
        om = np.sqrt(np.maximum(k ** 5 + at(d["t"], d["P_mean"], tc) * k ** 3, 1e-300))
        a0 = random_phase(type("Nodes", (), {"k": k, "size": k.size})(), 15.0, args.seed, 1.0, args.corr)[0]
        ratio = (v ** 2 + om ** 2 * a ** 2) / (om * np.maximum(a0 ** 2, 1e-300) * k ** 2.5)
        med = np.median(ratio[(k > 3) & (k < 12)])
        parts = []
        for x in seen:
            k0 = (x / 2) ** 0.4
            if k0 > 3:
                near = np.abs(k - k0) < 0.05
                parts.append(f"k = {k0:.2f}: {ratio[near].max() / med:.1f}x")
        print(f"  t = {tc:g} (reference dk = 1/{ref[0][0]}): largest action / start near the lines, "
              "over its median: " + ", ".join(parts))


def cmd_slab(args):
    """The modes above K in a brute force: their summed action (adiabatic invariant) and share of
    (A2), instantaneous and phase-averaged, over windows of t (from t = 1.9 to t_end)."""
    rec = []

    def record(st, row):
        k, a, v = st.grid.k, st.a, st.v
        w = st.grid.w
        m = k >= args.K
        om = np.sqrt(np.maximum(k[m] ** 5 + row["P_mean"] * k[m] ** 3, 1e-300))
        J = (v[m] ** 2 + om ** 2 * a[m] ** 2) / (2 * om)
        rec.append((st.t, np.sum(w[m] * k[m] ** 2 * a[m] ** 2), np.sum(w[m] * k[m] ** 2 * J / om),
                    np.sum(w[m] * J), np.sum(w * k ** 2 * a ** 2)))

    from coarsen.engine.outputs import log_times
    times = np.unique(np.concatenate(([0.0], log_times(0.01, args.t_end, 2000))))
    _brute_outputs(args.seed, args.corr, args.kind, args.t_end, args.dk, times, record)
    r = np.array(rec)
    print(f"{case_name(args.seed, args.corr, args.kind)}: modes k >= {args.K:g} (brute force dk = 1/{args.dk})")
    for lo in (1.9, 2.9, 4.5, 9.0):
        q = (r[:, 0] >= lo) & (r[:, 0] <= lo * 1.1 + 0.1)
        if np.any(q):
            inst, ad, J, C = r[q, 1], r[q, 2], r[q, 3], r[q, 4].mean()
            print(f"  t in [{lo:g}, {lo * 1.1 + 0.1:.3g}]: share {inst.mean() / C:.5f} (rms {inst.std() / C:.1e}),"
                  f" phase-averaged {ad.mean() / C:.5f}; sum of actions {J.mean():.6g} (rms {J.std() / J.mean():.1e})")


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
            b.add_argument("--h-omega", type=float, default=0.35)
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
    ind.set_defaults(func=cmd_indicator)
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
