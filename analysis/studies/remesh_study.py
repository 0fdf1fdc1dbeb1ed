"""Remeshed runs of the paper set-up against brute force, and late-time sensitivity.

Subcommands (outputs under study_out/remesh/ of the repository):

    python analysis/studies/remesh_study.py brute --dk 3200 --t-end 1000 [--n 0]
        brute-force reference on the uniform engine grid dk = 1/DK (k <= 15), densely sampled P, k*
    python analysis/studies/remesh_study.py remeshed --t-end 1000 [--treatment adiabatic] [--n 0] [...]
    python analysis/studies/remesh_study.py compare
        k* and running-mean P of every remeshed run against the references at t = 10, 100, 300, 1000
    python analysis/studies/remesh_study.py late [--out docs/results/remeshing.md]
        the late-time sensitivity table k* t^(2/5), P t^(4/5) at t = 1e4 .. 1e10 and wall time per
        decade (written to the results file; about 1 CPU-min)
    python analysis/studies/remesh_study.py budget [--out FILE]
        from it, per-decade error bars (largest change under the four refinements) for the figures
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[2] / "study_out" / "remesh"
CHECK_TIMES = (10.0, 100.0, 300.0, 1000.0)


def sample_times(t_first, t_end, per_decade):
    from coarsen.engine.outputs import log_times
    return log_times(t_first, t_end, per_decade)


def paper_state(dk, n=0.0, k_cut=15.0, t0=None):
    """The paper set-up (n = 0: rest; n = 3/2: uniform amplitude and consistent velocity from t0)."""
    from coarsen.engine.modes import initial
    from coarsen.engine.modes.constraint import Constraint
    from coarsen.engine.modes.grid import ModeGrid
    from coarsen.engine.state import initial_state
    from coarsen.engine.fixed import step_size
    g = ModeGrid.uniform(dk, k_cut)
    c = Constraint(n=n)
    if t0 is None:
        t0 = 0.0 if n == 0 else 0.01
    a = initial.uniform(g, k_cut)
    v = np.zeros_like(a) if n == 0 else a * c.rate(t0) / (2 * c.value(t0))
    a, v = initial.project(g, a, v, c, t0)
    return initial_state(g, a, v, c, t0, step_size(g, 0.35)), c


def cmd_brute(args):
    from coarsen.engine.diagnostics import dominant_wavenumber
    from coarsen.engine.fixed import RattleStepper
    dk = 1.0 / args.dk
    state, c = paper_state(dk, args.n)
    stepper = RattleStepper(state.grid, c)
    ts = sample_times(max(0.01, state.t_start * 1.0001), args.t_end, args.per_decade)
    ts = np.unique(np.concatenate((ts, [t for t in CHECK_TIMES if t <= args.t_end])))
    rows = []
    spectra = {}
    want = [t for t in CHECK_TIMES if t <= args.t_end]
    wall0 = time.time()
    for t in ts:
        nst = max(0, int(round((t - state.t_start) / state.h)) - state.step)
        stepper.advance(state, nst)
        rows.append((state.t, state.P, dominant_wavenumber(state.grid.k, state.a), time.time() - wall0))
        for tw in want:
            if abs(state.t - tw) <= 0.5 * state.h and tw not in spectra:
                spectra[tw] = (state.a.copy(), state.v.copy())
    rows = np.array(rows)
    name = OUT / f"brute_n{args.n:g}_dk{args.dk}_t{args.t_end:g}.npz"
    np.savez(name, t=rows[:, 0], P=rows[:, 1], kstar=rows[:, 2], wall=rows[:, 3], k=state.grid.k,
             **{f"a_{tw:g}": s[0] for tw, s in spectra.items()},
             **{f"v_{tw:g}": s[1] for tw, s in spectra.items()})
    print(f"wrote {name}: {rows.shape[0]} samples, wall {time.time() - wall0:.1f} s")




# ------------------------------------------------------------------------------------------
# remeshed runs

def remeshed(treatment="adiabatic", t_end=1000.0, n=0.0, per_decade=2000, **kw):
    """One remeshed run of the paper set-up; returns (series dict, params)."""
    from coarsen import remesh as R
    if treatment == "schedule":
        kw.setdefault("h_omega", 0.35)
    from coarsen.remesh.params import LEGACY
    # the band this study measured: the RemeshParams defaults of its time
    base = {k: v for k, v in LEGACY.items() if k in R.RemeshParams.__dataclass_fields__}
    p = R.RemeshParams(**{**base, "treatment": treatment, **kw})
    extra = [t for t in CHECK_TIMES if t <= t_end] + [10.0 ** m for m in range(1, 11) if 10.0 ** m <= t_end]
    out = band_run(p, t_end, n=n, per_decade=per_decade, extra_times=extra)
    return out, p


def band_run(params, t_end, n=0.0, per_decade=200, t_first_out=1e-2, extra_times=()):
    """The paper set-up on the band of ``params`` through the engine's run loop, without files:
    a dict of arrays t, P, Pbar, kstar, n_modes, wall, cpu (process seconds since the start),
    energy (band plus out-band), residual (of (A2), relative to C), K, h, and ``remesh``
    (the infos) and ``state`` (the final state)."""
    from coarsen import remesh as R
    from coarsen.engine import loop
    from coarsen.engine.handlers import MemoryHandler
    from coarsen.engine.modes.constraint import Constraint
    from coarsen.engine.outputs import log_times

    constraint = Constraint(n=n)
    t0 = 0.0 if n == 0 else 0.01
    rem = R.Remesher(params, constraint)
    state = rem.initial_state(t0, "rest" if n == 0 else "consistent")
    ts = log_times(max(t_first_out, t0 * 1.0001), t_end, per_decade)
    ts = np.unique(np.concatenate((ts, [x for x in extra_times if t0 < x <= t_end])))
    wall0, cpu0 = time.perf_counter(), time.process_time()

    class Columns(MemoryHandler):
        def on_output(self, st, row, spectrum):
            super().on_output(st, row, spectrum)
            self.rows[-1].update(Pbar=st.Pbar, K=st.K, h=st.h, energy=R.total_energy(st),
                                 wall=time.perf_counter() - wall0, cpu=time.process_time() - cpu0,
                                 residual=row["constraint_residual"]
                                 * rem.constraint.value(st.t) / constraint.value(st.t))

    keep = Columns()
    loop.integrate(state, rem.constraint, ts, [False] * ts.size, [keep], remesher=rem)
    out = keep.series()
    out["remesh"] = keep.remeshes
    out["state"] = keep.final
    return out


def summary(out):
    rm = out["remesh"]
    E = out["energy"]
    return dict(
        wall=float(out["wall"][-1]), n_remesh=len(rm),
        max_remesh_energy_change=max([abs(i["energy_change"]) for i in rm], default=0.0),
        max_remesh_constraint_residual=max([i["constraint_residual"] for i in rm], default=0.0),
        max_constraint_residual=float(np.max(out["residual"])),
        energy_drift=float((E[-1] - E[0]) / abs(E[0])),
        max_modes=int(np.max(out["n_modes"])))


def cmd_compare(args):
    """Remeshed treatments against the brute-force references (and the references' convergence)."""
    res = {}
    n = args.n
    t_end = args.t_end
    times = [t for t in CHECK_TIMES if t <= t_end]
    refs = {dk: load_brute(n, dk) for dk in (1600, 3200, 6400, 12800, 25600)}
    refs = {dk: r for dk, r in refs.items() if r is not None}
    finest = max(refs)

    def finest_at(tc):
        """The finest reference that reaches tc (past its +-0.05 decade P window where it can)."""
        ok = [dk for dk, r in refs.items() if r["t"][-1] >= tc * 0.999]
        return max(ok)
    print(f"# n = {n:g}: brute-force references (uniform dk = 1/DK, k <= 15, h omega_max = 0.35)")
    print("# k*(t) and running-mean P (+-0.05 decade) ; rel. difference to the finest reference reaching t")
    for dk, r in sorted(refs.items()):
        line = f"ref 1/{dk:<6d}"
        for tc in times:
            if r["t"][-1] < tc * 0.999:
                continue
            ks, P = at(r["t"], r["kstar"], tc), running_mean(r["t"], r["P"], tc)
            f = finest_at(tc)
            kf, Pf = at(refs[f]["t"], refs[f]["kstar"], tc), running_mean(refs[f]["t"], refs[f]["P"], tc)
            line += f" | t={tc:g}: k*={ks:.6f} ({ks / kf - 1:+.1e}) <P>={P:.5f} ({P / Pf - 1:+.1e})"
        print(line)
    treatments = args.treatments.split(",")
    for tr in treatments:
        kw = {}
        if args.h_omega:
            kw["h_omega"] = args.h_omega
        out, p = remeshed(tr, t_end, n=n, **kw)
        row = summary(out)
        line = f"{tr:10s}"
        for tc in times:
            ks, P = at(out["t"], out["kstar"], tc), running_mean(out["t"], out["P"], tc)
            f = finest_at(tc)
            kf, Pf = at(refs[f]["t"], refs[f]["kstar"], tc), running_mean(refs[f]["t"], refs[f]["P"], tc)
            row[f"ref_{tc:g}"] = f
            row[f"kstar_{tc:g}"] = ks
            row[f"P_{tc:g}"] = P
            row[f"kstar_rel_{tc:g}"] = ks / kf - 1
            row[f"P_rel_{tc:g}"] = P / Pf - 1
            line += f" | t={tc:g}: k*={ks:.6f} ({ks / kf - 1:+.1e}) <P>={P:.5f} ({P / Pf - 1:+.1e})"
        print(line + f" | wall {row['wall']:.1f}s, dE/E {row['energy_drift']:+.1e}, "
              f"max remesh res {row['max_remesh_constraint_residual']:.1e}")
        res[tr] = row
    (OUT / f"compare_n{n:g}.json").write_text(json.dumps(res, indent=1, default=float))


LATE_TIMES = (1e4, 1e6, 1e8, 1e10)
VARIANTS = {
    "baseline": {},
    "spacing/2": {"phase": 0.25, "ppd": 400.0, "dk_max": 1.0 / 800.0},
    "band x2": {"beta": 20.0},
    "step/2": {"h_omega": 0.05},
    "remesh x2": {"growth": 2.0 ** 0.5},
    "follow k*": {"follow": "kstar"},
    "band x0.7": {"beta": 7.0},
    "trig band": {"kernel": "trig"},
    "trig band step x3.5": {"kernel": "trig", "h_omega": 0.35},
}


DECADES = tuple(10.0 ** m for m in range(0, 11))
REFINEMENTS = ("spacing/2", "band x2", "step/2", "remesh x2")


def late_row(out):
    t, ks, P = out["t"], out["kstar"], out["P"]
    row = {}
    for tl in DECADES:  # (LATE_TIMES are among them)
        if t[-1] < tl * 0.999:
            continue
        row[f"kt_{tl:g}"] = at(t, ks, tl) * tl ** 0.4
        row[f"Pt_{tl:g}"] = running_mean(t, P * t ** 0.8, tl)
    for clock in ("wall", "cpu"):
        row[f"{clock}_per_decade"] = [at(t, out[clock], 10.0 ** (m + 1)) - at(t, out[clock], 10.0 ** m)
                                      for m in range(0, 10) if t[-1] >= 10.0 ** (m + 1) * 0.999]
    row["mode_steps_per_decade"] = mode_steps_per_decade(out)
    return row


def mode_steps_per_decade(out, t0=None):
    """Deterministic cost: sum over grid segments of (time in the decade / h) * modes."""
    rm = out["remesh"]
    t_end = float(out["t"][-1])
    segs = [(0.0, rm[0]["t"] if rm else t_end, float(out["h"][0]), int(out["n_modes"][0]))]
    for i, inf in enumerate(rm):
        segs.append((inf["t"], rm[i + 1]["t"] if i + 1 < len(rm) else t_end, inf["h"], inf["n_modes"]))
    res = []
    for m in range(0, 10):
        lo, hi = 10.0 ** m, 10.0 ** (m + 1)
        if t_end < hi * 0.999:
            break
        res.append(sum(max(0.0, min(b, hi) - max(a, lo)) / h * n for a, b, h, n in segs))
    return res


def cmd_late(args):
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage("python analysis/studies/remesh_study.py late"
                       + (f" --variants {args.variants}" if args.variants else ""))
    variants = args.variants.split(",") if args.variants else list(VARIANTS)
    path = OUT / "late.json"
    res = json.loads(path.read_text()) if path.exists() else {}
    for name in variants:
        if args.resume and name in res:
            print(name, "(kept from", path, ")", flush=True)
            continue
        kw = dict(VARIANTS[name]) if name in VARIANTS else {}
        tr = "schedule" if name == "schedule" else args.treatment
        out, p = remeshed(tr, args.t_end, per_decade=400, **kw)
        row = late_row(out)
        row.update(summary(out))
        res[name] = row
        path.write_text(json.dumps(res, indent=1, default=float))
        print(name, json.dumps({k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()
                                if not isinstance(v, list)}), flush=True)
    print_late(res)
    if args.out != "-":
        write_late(res, args.out, page)


def write_late(res, out, page):
    """The late-time sensitivity table as the results file ``out`` (docs/results/remeshing.md):
    per variant k* t^(2/5) and the running-mean P t^(4/5) at LATE_TIMES with the change from the
    baseline, the CPU seconds of the run and the mode-steps per decade; then the largest change
    under the refinements."""
    base = res["baseline"]
    page.note("The paper set-up (n = 0, flat start on k <= 15 at rest) remeshed to t = 1.3e10 with the "
              "band this study measured (the RemeshParams defaults of its time, coarsen.remesh.params."
              "LEGACY: RATTLE at h omega 0.1, fixed bottom), each variant changing the keys its name "
              "says (VARIANTS of the script), 400 outputs per decade; P t^(4/5) is the mean over "
              "+-0.05 decade; in brackets the change relative to the baseline.")
    rows = []
    for name, row in res.items():
        cells = [name]
        for tl in LATE_TIMES:
            k, P = row.get(f"kt_{tl:g}"), row.get(f"Pt_{tl:g}")
            if k is None:
                cells.append("")
                continue
            rk, rP = k / base[f"kt_{tl:g}"] - 1, P / base[f"Pt_{tl:g}"] - 1
            cells.append(f"{k:.6f} ({rk:+.1e}) / {P:.5f} ({rP:+.1e})")
        cpd = row.get("cpu_per_decade") or [0.0]
        msd = [x / 1e9 for x in row.get("mode_steps_per_decade") or [0.0]]
        cells += [f"{sum(cpd):.1f}", f"{min(msd[1:] or msd):.3f}-{max(msd[1:] or msd):.3f}"]
        rows.append(cells)
    page.table(["variant"] + [f"t = {tl:g}: k* t^(2/5) / P t^(4/5)" for tl in LATE_TIMES]
               + ["CPU s, t = 1 to 1e10", "1e9 mode-steps per decade (1e1 on)"], rows)
    refs = [v for v in REFINEMENTS if v in res]
    if refs:
        dk = max(abs(res[v][f"kt_{tl:g}"] / base[f"kt_{tl:g}"] - 1) for v in refs for tl in LATE_TIMES
                 if f"kt_{tl:g}" in res[v])
        dP = max(abs(res[v][f"Pt_{tl:g}"] / base[f"Pt_{tl:g}"] - 1) for v in refs for tl in LATE_TIMES
                 if f"Pt_{tl:g}" in res[v])
        page.text(f"Largest change at t = {LATE_TIMES[0]:g} .. {LATE_TIMES[-1]:g} under the refinements "
                  f"({', '.join(refs)}): {dk:.1e} in k* t^(2/5), {dP:.1e} in P t^(4/5).")
    print("wrote", page.write(out))


def print_late(res):
    base = res.get("baseline")
    print("\n# k* t^(2/5) and running-mean P t^(4/5); in brackets the change from the baseline")
    head = "variant       " + "".join(f"| t={tl:<8g} k*t^.4   (rel)     P t^.8   (rel)    " for tl in LATE_TIMES)
    print(head)
    for name, row in res.items():
        line = f"{name:13s} "
        for tl in LATE_TIMES:
            k = row.get(f"kt_{tl:g}")
            P = row.get(f"Pt_{tl:g}")
            if k is None:
                line += "| " + " " * 52
                continue
            rk = (k / base[f"kt_{tl:g}"] - 1) if base and f"kt_{tl:g}" in base else 0.0
            rP = (P / base[f"Pt_{tl:g}"] - 1) if base and f"Pt_{tl:g}" in base else 0.0
            line += f"| {k:9.6f} ({rk:+.1e}) {P:9.5f} ({rP:+.1e}) "
        wpd = row.get("wall_per_decade", [])
        line += f"| wall {row.get('wall', 0):.0f}s, per decade " + " ".join(f"{x:.1f}" for x in wpd)
        if row.get("cpu_per_decade"):
            line += " | CPU s per decade " + " ".join(f"{x:.2f}" for x in row["cpu_per_decade"])
        msd = row.get("mode_steps_per_decade")
        if msd:
            line += " | 1e9 mode-steps per decade " + " ".join(f"{x / 1e9:.2f}" for x in msd)
        print(line)


def error_budget(res, path):
    """Per-time relative error bars of k* t^(2/5) and P t^(4/5): at each decade the largest change
    from the baseline under the refinements (spacing/2, band x2, step/2, remesh x2). Written as
    JSON {t, kstar, P} for analysis/figures/figures.py --error-budget."""
    base = res["baseline"]
    ts, ek, eP = [], [], []
    for tl in DECADES:
        key = f"{tl:g}"
        if f"kt_{key}" not in base or not all(f"kt_{key}" in res.get(v, {}) for v in REFINEMENTS):
            continue
        ts.append(tl)
        ek.append(max(abs(res[v][f"kt_{key}"] / base[f"kt_{key}"] - 1) for v in REFINEMENTS))
        eP.append(max(abs(res[v][f"Pt_{key}"] / base[f"Pt_{key}"] - 1) for v in REFINEMENTS))
    Path(path).write_text(json.dumps({"t": ts, "kstar": ek, "P": eP, "from": list(REFINEMENTS)}, indent=1))
    for t_, a, b in zip(ts, ek, eP):
        print(f"t = {t_:<8g} rel. error k* t^(2/5) {a:.1e}   P t^(4/5) {b:.1e}")


def cmd_budget(args):
    error_budget(json.loads((OUT / "late.json").read_text()), args.out)


def cmd_show(args):
    path = OUT / "late.json"
    print_late(json.loads(path.read_text()))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("brute")
    b.add_argument("--dk", type=int, default=3200, help="spacing 1/DK")
    b.add_argument("--t-end", type=float, default=1000.0)
    b.add_argument("--n", type=float, default=0.0)
    b.add_argument("--per-decade", type=int, default=2000)
    b.set_defaults(func=cmd_brute)
    c = sub.add_parser("compare")
    c.add_argument("--n", type=float, default=0.0)
    c.add_argument("--t-end", type=float, default=1000.0)
    c.add_argument("--treatments", default="adiabatic,frozen,plain,schedule")
    c.add_argument("--h-omega", type=float, default=None)
    c.set_defaults(func=cmd_compare)
    lt = sub.add_parser("late")
    lt.add_argument("--t-end", type=float, default=1.3e10, help="past 1e10 so the P window is symmetric")
    lt.add_argument("--treatment", default="adiabatic")
    lt.add_argument("--variants", default=None, help="comma list from " + ",".join(VARIANTS) + ",schedule")
    lt.add_argument("--out", default="docs/results/remeshing.md", help="the results file ('-': none)")
    lt.add_argument("--resume", action="store_true",
                    help="keep the variants already in late.json (an interrupted study goes on)")
    lt.set_defaults(func=cmd_late)
    eb = sub.add_parser("budget", help="per-decade error bars from the late study -> JSON")
    eb.add_argument("--out", default=str(OUT / "error_budget.json"))
    eb.set_defaults(func=cmd_budget)
    sh = sub.add_parser("show")
    sh.set_defaults(func=cmd_show)
    args = p.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    args.func(args)






# ------------------------------------------------------------------------------------------
# comparison helpers

def at(t, y, t0):
    """Value of a sampled series at (the sample nearest) t0."""
    i = int(np.argmin(np.abs(np.log(t) - np.log(t0))))
    return float(y[i])


def running_mean(t, y, t0, half_width_dec=0.05):
    """Mean of y over the samples with |log10 t - log10 t0| <= half_width_dec (log-spaced samples:
    a mean in log t)."""
    sel = np.abs(np.log10(t) - np.log10(t0)) <= half_width_dec
    return float(np.mean(y[sel]))


def load_brute(n, dk, t_end=None):
    cands = sorted(OUT.glob(f"brute_n{n:g}_dk{dk}_t*.npz"))
    if not cands:
        return None
    d = np.load(cands[-1])
    return {k: d[k] for k in d.files}


if __name__ == "__main__":
    main()
