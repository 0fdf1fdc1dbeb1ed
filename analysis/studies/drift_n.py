"""The drift law for a growing excess length, C = c0 t^n (n = 1/2, 1, 3/2): the band checked
against brute force, runs to t = 1e100, per-decade tables with error bars, the theory beside them.

    python analysis/studies/drift_n.py check [--only NAME,...]
        n = 3/2 to t = 1000: the band of runs/drift_n15_check.toml (the late-time study's band)
        and variants of it, against fixed-grid brute force (--no-remesh) on refined uniform grids,
        for the flat start at rest and the experiment's start (consistent velocity), t0 = 0.1;
        the default band also with its own error estimate (``coarsen run --error-estimate``);
        run files under study_out/drift_n/check/ (finished ones are skipped; one at a time,
        nice -n 5)
    python analysis/studies/drift_n.py late [--only NAME,...]
        runs/drift_n{05,1,15}[_exp]_late.toml to t = 1e100 (default band), and the refined bands
        (step/2, spacing/2) to t = REFINED_T_END, under study_out/drift_n/late/
    python analysis/studies/drift_n.py reference [--out tests/data/drift_n15_reference.json]
        the check's finest brute force at the check times (k* t^(2/5), -P_mean t_mid^(4/5)) and
        its uncertainty (the same u as analyze's estimate table), with the band's config: what
        tests/test_drift_n.py holds the band and its --error-estimate to, without re-running a
        brute force that costs minutes
    python analysis/studies/drift_n.py figure [--out study_out/figures/exponents_n.png]
        the local exponents of every n on one plot, from the analysis's JSON (run analyze
        first; the docs include docs/results/exponents_n.png)
    python analysis/studies/drift_n.py analyze [--out docs/results/drift_n.md]
        the tables: the band against brute force, and against its own error estimate; per decade k* t^(2/5), -P t^(4/5) with error
        bars (largest change under the refinements, floored by the band's brute-force error),
        local exponents, the fits of coarsen.science.drift, the n > 0 law of coarsen.science.theory beside them
        (c fitted, and c predicted from the start); written to the results file (markdown) and
        a JSON beside it, and printed

Why the brute force is not cheaper with a smaller cut-off: the cut-off symmetry (t -> s t,
k -> s^(-2/5) k, a -> s^(3/5 + n/2) a, with dk and t0 scaled alike) maps the k_cut = 15 set-up to
any other k_cut exactly, but the mode count (k_cut / dk) and the step count (t k_cut^(5/2)) are
invariants of it, so every image costs the same; the references are run on the k_cut = 15 set-up
itself, refined in dk (two refinements agree) and in the step.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "study_out" / "drift_n"
CHECK = OUT / "check"
LATE = OUT / "late"
CHECK_BASE = ROOT / "runs" / "drift_n15_check.toml"
CHECK_TIMES = (1.0, 10.0, 10.0 ** 2, 10.0 ** 2.5, 10.0 ** 3)
"""Comparison times (outputs of the 20-per-decade lattice; 10^2.5 = 316 stands for t ~ 300)."""

STARTS = {"rest": "rest", "exp": "consistent"}
NS = {"05": 0.5, "1": 1.0, "15": 1.5}

# brute force: (grid.dk, time.h_omega, time.t_end) on the fixed grid k <= 15
BRUTE = {"dk800_h07": (1 / 800, 0.7, 1000.0), "dk1600_h07": (1 / 1600, 0.7, 1000.0),
         "dk3200_h07": (1 / 3200, 0.7, 1000.0), "dk1600_h035": (1 / 1600, 0.35, 100.0)}
# band variants for the check (the [remesh] table of runs/drift_n15_check.toml changed); step/2
# and spacing/2 are the refinements of coarsen.workflow.error_estimate: step/2 halves the late
# step ([time] h_omega) and the early one ([remesh] early_h_omega), spacing/2 the node spacing
# and the band's largest spacing ([grid] dk)
BAND = {
    "default": {},
    "step/2": {"time.h_omega": 0.175, "remesh.early_h_omega": 0.05},
    "spacing/2": {"remesh.ppd": 400.0, "remesh.phase": 0.25, "grid.dk": 1 / 800},
    "band x2": {"remesh.kappa_top": 35.0},
    "remesh x2": {"remesh.growth": 2.0 ** 0.5},
}
ESTIMATED = {f"band_{st}_default" for st in STARTS}
"""The check's runs made with the engine's own error estimate (``--error-estimate``: the band's
step/2, spacing/2 and remesh x2 run beside it), which the check compares with the band's
difference from brute force."""
LATE_VARIANTS = {"default": {}, "step/2": {"time.h_omega": 0.175, "remesh.early_h_omega": 0.05},
                 "spacing/2": {"remesh.ppd": 400.0, "remesh.phase": 0.25, "grid.dk": 1 / 800}}
REFINED_T_END = 1e20
"""The refined bands run to here (the default to 1e100): their change at the decades they share
is the error bar, carried to later decades as the largest change seen (flat: the band is
self-similar, its per-decade error does not grow)."""


def _slug(name):
    return name.replace("/", "_").replace(" ", "_").replace(".", "p")


def _write_config(base: dict, over: dict, path: Path):
    cfg = copy.deepcopy(base)
    for key, val in over.items():
        table, k = key.split(".")
        if val is None:
            cfg.get(table, {}).pop(k, None)
        else:
            cfg.setdefault(table, {})[k] = val
    lines = []
    for table, vals in cfg.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in vals.items()]
    path.write_text("\n".join(lines) + "\n")


def _run(cfg: Path, out: Path, no_remesh=False, error_estimate=False):
    """One run from the command line, niced; skipped if its file is finished (and has its error
    estimate, if asked for), resumed if not."""
    if out.exists():
        from coarsen import open_run
        try:
            r = open_run(out)
            if r.status == "finished" and (not error_estimate or "kstar_error" in r.series):
                print(f"skip {out.name} (finished)", flush=True)
                return
        except Exception:
            pass
        cmd = [sys.executable, "-m", "coarsen", "resume", str(out), "--no-progress"]
    else:
        cmd = [sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out), "--no-progress"]
        if no_remesh:
            cmd.append("--no-remesh")
    if error_estimate:
        cmd.append("--error-estimate")
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.time()
    r = subprocess.run(["nice", "-n", "5", *cmd], env=env, capture_output=True, text=True)
    print(f"{out.name}: exit {r.returncode}, {time.time() - t0:.0f} s wall; "
          f"{(r.stdout + r.stderr).strip().splitlines()[-1:] }", flush=True)


def check_runs():
    """name -> (config path, run file, no_remesh) of the check (n = 3/2 to t = 1000)."""
    base = tomllib.loads(CHECK_BASE.read_text())
    runs = {}
    for st, vel in STARTS.items():
        for name, (dk, ho, te) in BRUTE.items():
            tag = f"bf_{st}_{name}"
            runs[tag] = (base, {"initial.velocity": vel, "grid.dk": dk, "time.h_omega": ho, "time.t_end": te,
                                "output.spectra_per_decade": 0}, True)
        for name, over in BAND.items():
            tag = f"band_{st}_{_slug(name)}"
            runs[tag] = (base, {"initial.velocity": vel, **dict(over)},
                         False)
    return runs


def late_runs():
    runs = {}
    base0 = tomllib.loads((ROOT / "runs" / "paper_late.toml").read_text())
    for name, over in LATE_VARIANTS.items():
        o = dict(over)
        if name != "default":
            o["time.t_end"] = REFINED_T_END
        runs[f"n0_rest_{_slug(name)}"] = (base0, o, False)
    for ntag in NS:
        for st in STARTS:
            path = ROOT / "runs" / f"drift_n{ntag}{'_exp' if st == 'exp' else ''}_late.toml"
            base = tomllib.loads(path.read_text())
            for name, over in LATE_VARIANTS.items():
                o = dict(over)
                if name != "default":
                    o["time.t_end"] = REFINED_T_END
                runs[f"n{ntag}_{st}_{_slug(name)}"] = (base, o, False)
    return runs


def cmd_run(runs: dict, folder: Path, only):
    folder.mkdir(parents=True, exist_ok=True)
    names = only.split(",") if only else list(runs)
    for name in names:
        base, over, no_remesh = runs[name]
        cfg = folder / f"{name}.toml"
        _write_config(base, over, cfg)
        _run(cfg, folder / f"{name}.h5", no_remesh, error_estimate=name in ESTIMATED)


# ------------------------------------------------------------------------------------------
# analysis

def _series(path: Path):
    """(t, k*, t_mid, P_mean, status, message) of a run file (the outputs it has)."""
    from coarsen import open_run

    r = open_run(path)
    s = r.series
    t = s.t.values
    tm = np.concatenate(([np.nan], 0.5 * (t[1:] + t[:-1])))
    d = {"t": t, "kstar": s.kstar.values, "t_mid": tm, "P_mean": s.P_mean.values,
         "status": r.status, "message": getattr(r, "message", ""), "t_last": float(t[-1])}
    for key in ("kstar_error", "P_mean_error"):
        if key in s:
            d[key] = s[key].values
    return d


def _at(d, tc, key):
    """k* t^(2/5) ("kstar") or -P_mean t_mid^(4/5) ("P_mean") at the output nearest tc (the
    compensated values: outputs of the band and of a fixed grid fall on slightly different step
    times)."""
    i = int(np.argmin(np.abs(np.log(d["t"]) - np.log(tc))))
    if abs(np.log(d["t"][i] / tc)) > 1e-3:
        return np.nan
    if key == "kstar":
        return float(d["kstar"][i] * d["t"][i] ** 0.4)
    if key in ("kstar_error", "P_mean_error"):  # relative: the estimate over |k*| or |P_mean|
        if key not in d:
            return np.nan
        return float(d[key][i] / abs(d[key.replace("_error", "")][i]))
    return float(-d["P_mean"][i] * d["t_mid"][i] ** 0.8)


def analyze_check():
    """The band against brute force at CHECK_TIMES: rows of relative differences."""
    res = {"times": list(CHECK_TIMES), "rows": []}
    for st in STARTS:
        have = {}
        for name in list(BRUTE) + [f"band_{_slug(b)}" for b in BAND]:
            f = CHECK / (f"bf_{st}_{name}.h5" if name in BRUTE else f"{name.replace('band_', f'band_{st}_', 1)}.h5")
            if f.exists():
                have[name] = _series(f)
        if not have:
            continue
        refs = [n for n in ("dk3200_h07", "dk1600_h07", "dk800_h07") if n in have]
        if not refs:
            continue
        ref = refs[0]
        for name, d in have.items():
            row = {"start": st, "run": name, "ref": ref, "kstar": [], "P": [],
                   "kstar_rel": [], "P_rel": [], "kstar_est": [], "P_est": []}
            for tc in CHECK_TIMES:
                k, P = _at(d, tc, "kstar"), _at(d, tc, "P_mean")
                kr, Pr = _at(have[ref], tc, "kstar"), _at(have[ref], tc, "P_mean")
                row["kstar"].append(k)
                row["P"].append(P)
                row["kstar_rel"].append(k / kr - 1)
                row["P_rel"].append(P / Pr - 1)
                row["kstar_est"].append(_at(d, tc, "kstar_error"))
                row["P_est"].append(_at(d, tc, "P_mean_error"))
            res["rows"].append(row)
    return res


# Where a run stops being clean: the n = 3/2 flat start at rest (c0 = 1e-140) has k* jumping by
# up to 1% between outputs and the remesh projection growing from 2e-6 to 4e-4 past t ~ 1e94 (likely its
# frozen bottom modes: a^2 ~ 1e-145 at k ~ 1e-42 puts w k^5 a^2 below 1e-300); fits, exponents and
# the table stop here. (With c0 = 1 the n = 3/2 band stops at t = 2e69 instead: the amplitudes'
# products leave double precision (c0 = 1e-140 passes there); the experiment's start, whose bottom modes drift
# up like v0 t, is clean to 1e100 with c0 = 1e-140.)
T_CLEAN = {"n15_rest": 1e93}

DECADES = tuple(10.0 ** m for m in (0, 1, 2, 3, 4, 5, 6, 8, 10, 15, 20, 30, 40, 50, 60, 70, 80, 90, 100))


def _compensated(d):
    t, tm = d["t"], d["t_mid"]
    return {"t": t, "kappa": d["kstar"] * t ** 0.4, "tm": tm, "p": -d["P_mean"] * tm ** 0.8}


def analyze_late(brute_floor: dict):
    """Per (n, start): decade table, error bars, local exponents, fits, theory."""
    from coarsen.science import drift, theory

    out = {}
    for ntag, n in {"0": 0.0, **NS}.items():
        for st in STARTS:
            if n == 0 and st == "exp":
                continue
            key = f"n{ntag}_{st}"
            f = LATE / f"{key}_default.h5"
            if not f.exists():
                continue
            base = _series(f)
            if key in T_CLEAN:
                keep = base["t"] <= T_CLEAN[key]
                for kk in ("t", "kstar", "t_mid", "P_mean"):
                    base[kk] = base[kk][keep]
            cb = _compensated(base)
            var = {}
            for vname in LATE_VARIANTS:
                if vname == "default":
                    continue
                fv = LATE / f"{key}_{_slug(vname)}.h5"
                if fv.exists():
                    var[vname] = _compensated(_series(fv))
            floor = brute_floor.get(st, 1e-4)
            rows = []
            for tc in DECADES:
                i = int(np.argmin(np.abs(np.log(cb["t"] / tc))))
                if abs(np.log(cb["t"][i] / tc)) > 1e-3:
                    continue
                kap, p = float(cb["kappa"][i]), float(cb["p"][i])
                ek, ep = [], []
                for vn, cv in var.items():
                    j = int(np.argmin(np.abs(np.log(cv["t"] / tc))))
                    if abs(np.log(cv["t"][j] / tc)) > 1e-3:
                        continue
                    ek.append(abs(cv["kappa"][j] / kap - 1))
                    ep.append(abs(cv["p"][j] / p - 1))
                rows.append({"t": tc, "kappa": kap, "p": p, "ek_ref": max(ek) if ek else np.nan,
                             "ep_ref": max(ep) if ep else np.nan})
            # error bars: the refinements' change, carried past their end as the largest seen,
            # floored by the brute-force agreement
            seen_k = np.nanmax([r["ek_ref"] for r in rows] + [0.0])
            seen_p = np.nanmax([r["ep_ref"] for r in rows] + [0.0])
            for r in rows:
                r["ek"] = max(floor, r["ek_ref"] if np.isfinite(r["ek_ref"]) else seen_k)
                r["ep"] = max(floor, r["ep_ref"] if np.isfinite(r["ep_ref"]) else seen_p)
            # dense series with error bars interpolated in ln ln t, for fits and local exponents
            t, kap = cb["t"], cb["kappa"]
            m = t > 10
            rt = np.array([r["t"] for r in rows])
            ek = np.array([r["ek"] for r in rows])
            ep = np.array([r["ep"] for r in rows])

            def bar(tt, e):
                return np.interp(np.log(np.log(tt)), np.log(np.log(np.maximum(rt, 10.0 + 1e-9))), e)
            tm, p = cb["tm"], cb["p"]
            mp = np.isfinite(tm) & (tm > 10) & (p > 0)
            lk = drift.local_exponents(t[m], kap[m], bar(t[m], ek))
            lp = drift.local_exponents(tm[mp], p[mp], bar(tm[mp], ep))
            # the n > 0 law: c fitted to k* t^(2/5) over t >= 1e3; v from the start
            v = _start_velocity(n, st)
            w = (t >= 1e3)
            if n > 0:
                fit = _fit_law(t[w], kap[w], kap[w] * bar(t[w], ek), n, v)
                cpred = _predicted_c(n, st)
                lk_f = lambda tt, c: theory.law_kappa_n(tt, n, c, v)
                lp_f = lambda tt, c: theory.law_p_n(tt, n, c, v)
                le_f = lambda tt, c: theory.law_local_exponents_n(tt, n, c, v)
            else:  # the n = 0 law of docs/drift_theory.md with its fitted next order gamma
                fit = _fit_law0(t[w], kap[w], kap[w] * bar(t[w], ek))
                cpred = np.nan
                g = fit["gamma"]
                lk_f = lambda tt, c: theory.law_kappa(tt, c, g)
                lp_f = lambda tt, c: theory.law_p(tt, c, g)
                le_f = lambda tt, c: theory.law_local_exponents(np.atleast_1d(tt), c, g)
            for r in rows:
                r["law_kappa"] = float(lk_f(r["t"], fit["c"])[0]) if r["t"] > 1 else np.nan
                r["law_p"] = float(lp_f(r["t"], fit["c"])[0]) if r["t"] > 1 else np.nan
                r["pred_kappa"] = float(lk_f(r["t"], cpred)[0]) if r["t"] > 1 and np.isfinite(cpred) else np.nan
                r["kappa_of_p"] = (float(_kappa_of_p_n(r["p"], n, v, r["t"], fit["c"])) if n > 0
                                   else float(theory.kappa_of_p(r["p"])) if 1.5 <= r["p"] <= 128 else np.nan)
                r["beta_k"] = next((x["beta_eff"] for x in lk if abs(np.log(x["t"] / r["t"])) < 1e-6), np.nan)
                r["beta_k_err"] = next((x["err"] for x in lk if abs(np.log(x["t"] / r["t"])) < 1e-6), np.nan)
                r["beta_p"] = next((x["beta_eff"] for x in lp if abs(np.log(x["t"] / r["t"])) < 1e-6), np.nan)
                r["beta_p_err"] = next((x["err"] for x in lp if abs(np.log(x["t"] / r["t"])) < 1e-6), np.nan)
                if r["t"] > 10:
                    bk, bp = le_f(r["t"], fit["c"])
                    r["law_beta_k"], r["law_beta_p"] = float(np.ravel(bk)[0]), float(np.ravel(bp)[0])
            wins = drift.fit_windows(t[m], kap[m], kap[m] * bar(t[m], ek),
                                     windows=((1e3, 1e100), (1e10, 1e100), (1e30, 1e100), (1e60, 1e100)))
            winsp = drift.fit_windows(tm[mp], p[mp], p[mp] * bar(tm[mp], ep), gamma=0.8,
                                      windows=((1e3, 1e100), (1e10, 1e100), (1e30, 1e100), (1e60, 1e100)))
            out[key] = {"n": n, "start": st, "status": base["status"], "t_last": base["t_last"],
                        "message": base["message"], "rows": rows, "law_fit": fit,
                        "c_predicted": cpred, "v": v,
                        "windows_kstar": _windows_json(wins), "windows_P": _windows_json(winsp),
                        "local_kstar": lk, "local_P": lp}
    return out


def _windows_json(rows):
    out = []
    for r in rows:
        d = {"window": r["window"], "n": r["n"], "best": r.get("best")}
        for name, fit in r.get("fits", {}).items():
            d[name] = {"params": fit.params, "errors": fit.errors,
                       "chi2_dof": fit.chi2 / max(fit.n - fit.p, 1)}
        out.append(d)
    return out


def _start_velocity(n, st):
    """v = v0 / a_f of the start: 0 at rest; consistent velocity v0 = a0 n / (2 t0) from t0,
    frozen level a_f = a0 - v0 t0 (the free modes are a_f + v0 t)."""
    if st == "rest":
        return 0.0
    t0 = 0.1
    v0 = n / (2 * t0)
    return v0 / (1.0 - v0 * t0)


def _predicted_c(n, st, c0=1.0, k_cut=15.0, t0=0.1):
    from coarsen.science import theory

    a0 = (3 * c0 * t0 ** n / k_cut ** 3) ** 0.5
    af = a0 * (1.0 - (n / 2 if st == "exp" else 0.0))
    return theory.law_constant_n(n, c0, af)


def _kappa_of_p_n(p, n, v, t, c):
    """k* t^(2/5) from the measured p: the peak kappa_pk(p) (1 + K1 eps) with the law's eps."""
    from coarsen.science import theory

    h = theory._hist()
    if not (h.lo <= p <= h.hi):
        return np.nan
    d = 1e-3
    pp = theory.law_p_n([t * np.exp(d), t * np.exp(-d)], n, c, v)
    eps = (pp[0] - pp[1]) / (2 * d)
    x = np.log(p)
    return float(np.sqrt(p) * h.r(x) * (1 + h.K1(x) * (eps if np.isfinite(eps) else 0.0)))


def _fit_law0(t, y, sigma):
    """(c, gamma) of the n = 0 law (coarsen.science.drift's "theory_gamma") fitted to k* t^(2/5)."""
    from coarsen.science import drift

    sel = np.unique(np.round(np.log10(t) * 4) / 4, return_index=True)[1]
    f = drift.fit_laws(t[sel], y[sel], sigma[sel], series="kstar", laws=["theory_gamma"])["theory_gamma"]
    from coarsen.science import theory
    dev = np.nanmax(np.abs(theory.law_kappa(t[sel], f.params["c"], f.params["gamma"]) / y[sel] - 1))
    return {"c": f.params["c"], "c_err": f.errors["c"], "gamma": f.params["gamma"],
            "gamma_err": f.errors["gamma"], "chi2_dof": f.chi2 / max(f.n - f.p, 1), "n_points": f.n,
            "max_rel_dev": float(dev)}


def _fit_law(t, y, sigma, n, v):
    """c of the n > 0 law fitted to k* t^(2/5) (weighted least squares, one parameter)."""
    from scipy import optimize

    from coarsen.science import theory

    sel = np.unique(np.round(np.log10(t) * 4) / 4, return_index=True)[1]  # ~4 points per decade
    t, y, sigma = t[sel], y[sel], sigma[sel]

    def res(c):
        return (theory.law_kappa_n(t, n, c[0], v) - y) / sigma
    best = None
    for c_start in (0.0, 5.0, 10.0, 20.0):
        try:
            r = optimize.least_squares(lambda c: np.nan_to_num(res(c), nan=1e6), [c_start])
        except ValueError:
            continue
        if best is None or r.cost < best.cost:
            best = r
    rr = res(best.x)
    J = best.jac
    cov = np.linalg.inv(J.T @ J) if np.all(np.isfinite(J)) and (J.T @ J)[0, 0] > 0 else np.array([[np.nan]])
    ok = np.isfinite(rr)
    return {"c": float(best.x[0]), "c_err": float(np.sqrt(cov[0, 0])),
            "chi2_dof": float(np.sum(rr[ok] ** 2) / max(ok.sum() - 1, 1)), "n_points": int(ok.sum()),
            "max_rel_dev": float(np.nanmax(np.abs(rr * sigma / y)))}


def _fmt(x, f="{:.3g}"):
    return "-" if x is None or not np.isfinite(x) else f.format(x)


def report(path: Path):
    """Run the analyses, write the markdown tables to ``path`` and a JSON beside it, print."""
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage("python analysis/studies/drift_n.py check && python analysis/studies/drift_n.py late"
                       " && python analysis/studies/drift_n.py analyze")
    page.note(f"The CPU-s are the analysis's; the run files' own wall time is {_wall_seconds(CHECK):.0f} s "
              f"(check) and {_wall_seconds(LATE):.0f} s (late), each run on one core under nice.")
    chk = analyze_check()
    L = ["## The band against brute force (n = 3/2, k <= 15, t0 = 0.1)", "",
          "Relative difference of k* t^(2/5) and of -P_mean t_mid^(4/5) (P averaged over the",
          "output interval) from the finest fixed-grid reference (dk = 1/DK, h omega = H).", ""]
    hdr = "| start | run | " + " | ".join(f"t = {t:.3g}" for t in CHECK_TIMES) + " |"
    L += [hdr, "|" + "---|" * (2 + len(CHECK_TIMES))]
    floor = {}
    for r in chk["rows"]:
        cells = [f"{_fmt(a, '{:+.1e}')} / {_fmt(b, '{:+.1e}')}" for a, b in zip(r["kstar_rel"], r["P_rel"])]
        L.append(f"| {r['start']} | {r['run']} (ref {r['ref']}) | " + " | ".join(cells) + " |")
        if r["run"] == "band_default":
            floor[r["start"]] = float(np.nanmax(np.abs(r["kstar_rel"])))
    L += ["", "Each cell: k* t^(2/5) / -P t^(4/5). Values of the references and the band:", ""]
    for r in chk["rows"]:
        if r["run"] in (r["ref"], "band_default"):
            L.append(f"- {r['start']} {r['run']}: k* t^(2/5) = " + ", ".join(_fmt(x, "{:.6f}") for x in r["kstar"])
                     + "; -P t^(4/5) = " + ", ".join(_fmt(x, "{:.5f}") for x in r["P"]))
    L += _estimate_lines(chk)
    late = analyze_late(floor)
    for key, d in late.items():
        fit = d["law_fit"]
        L += ["", f"## n = {d['n']:g}, {'flat start at rest' if d['start'] == 'rest' else 'experiment start (consistent velocity)'}"
              + (" (runs/paper_late.toml, t0 = 0)" if d["n"] == 0 else " (t0 = 0.1)"), "",
              f"Run: status {d['status']}, last output t = {d['t_last']:.4g}" + (f" ({d['message']})" if d["message"] else "") + ".",
              (f"Law (coarsen.science.theory.law_kappa_n, v = {d['v']:.4g}): c fitted to k* t^(2/5) on t >= 1e3 = "
               f"{fit['c']:.4g} +- {fit['c_err']:.2g}" if d["n"] > 0 else
               f"Law (coarsen.science.theory.law_kappa, n = 0, with its next order gamma): c, gamma fitted to k* t^(2/5) "
               f"on t >= 1e3 = {fit['c']:.4g} +- {fit['c_err']:.2g}, {fit['gamma']:.4g} +- {fit['gamma_err']:.2g}")
              + f" (chi^2/dof {fit['chi2_dof']:.3g}, largest relative "
              f"deviation {fit['max_rel_dev']:.2g}); c predicted from the start {d['c_predicted']:.4g}.", "",
              "| t | k* t^(2/5) | err | law | law (c predicted) | from P | -P t^(4/5) | err | law | "
              "d ln k*/d ln ln t | law | d ln P/d ln ln t | law |",
              "|" + "---|" * 14]
        for r in d["rows"]:
            L.append(f"| {r['t']:.0e} | {r['kappa']:.5f} | {_fmt(r['ek'], '{:.1e}')} | {_fmt(r['law_kappa'], '{:.5f}')} | "
                     f"{_fmt(r['pred_kappa'], '{:.4f}')} | {_fmt(r['kappa_of_p'], '{:.5f}')} | {r['p']:.4f} | "
                     f"{_fmt(r['ep'], '{:.1e}')} | {_fmt(r['law_p'], '{:.4f}')} | "
                     f"{_fmt(r['beta_k'], '{:.3f}')} +- {_fmt(r['beta_k_err'], '{:.3f}')} | {_fmt(r.get('law_beta_k'), '{:.3f}')} | "
                     f"{_fmt(r['beta_p'], '{:.3f}')} +- {_fmt(r['beta_p_err'], '{:.3f}')} | {_fmt(r.get('law_beta_p'), '{:.3f}')} |")
        L += ["", "Fits of coarsen.science.drift (k* t^(2/5); -P t^(4/5)), per window: best law by AIC, "
              "A (ln t + c)^beta's beta, chi^2/dof of the shifted logarithm:", ""]
        for wk, wp in zip(d["windows_kstar"], d["windows_P"]):
            def sl(w):
                f = w.get("shifted_log_power")
                return (f"beta = {f['params']['beta']:.4f} +- {f['errors']['beta']:.1g} (chi2/dof {f['chi2_dof']:.2g})"
                        if f else "-")
            L.append(f"- [{wk['window'][0]:.0e}, {wk['window'][1]:.0e}] ({wk['n']} points): k*: best {wk['best']}, {sl(wk)}; "
                     f"P: best {wp['best']}, {sl(wp)}")
    L += _prefactor_lines(late)
    page.text("\n".join(L))
    page.write(path)
    js = {"check": chk, "late": late}
    path.with_suffix(".json").write_text(json.dumps(js, indent=1, default=float))
    print(path.read_text())
    print(f"wrote {path} and {path.with_suffix('.json')}")


def _reference_uncertainty(rows: dict, rel: str) -> np.ndarray:
    """u of the check's finest brute force at CHECK_TIMES, relative: its difference from the
    next coarser one in dk (the error of a first-order-in-dk reference is at most that) plus,
    where the h/2 brute force reaches (t <= 100), the change of dk1600 under h/2. ``rows``:
    one start's rows of ``analyze_check`` by run name; zeros without a coarser reference."""
    order = [n for n in ("dk3200_h07", "dk1600_h07", "dk800_h07") if n in rows]
    u = (np.abs(np.asarray(rows[order[1]][rel], float)) if len(order) > 1
         else np.zeros(len(CHECK_TIMES)))
    if "dk1600_h035" in rows and "dk1600_h07" in rows:
        uh = np.abs(np.asarray(rows["dk1600_h035"][rel], float)
                    - np.asarray(rows["dk1600_h07"][rel], float))
        u = u + np.where(np.isfinite(uh), uh, 0.0)
    return u


def _estimate_lines(chk: dict) -> list[str]:
    """The default band's difference from the reference against its own error estimate
    (``--error-estimate``), with the reference's uncertainty (``_reference_uncertainty``)."""
    L = []
    for st in STARTS:
        rows = {r["run"]: r for r in chk["rows"] if r["start"] == st}
        b = rows.get("band_default")
        if b is None or not np.any(np.isfinite(b["kstar_est"])):
            continue
        u = {rel: _reference_uncertainty(rows, rel) for rel in ("kstar_rel", "P_rel")}
        if not L:
            L += ["", "## The default band's own error estimate against brute force", "",
                  "The band's difference from the reference (e), the reference's uncertainty (u: its "
                  "difference from the next coarser brute force, plus the change of dk1600 under h/2 "
                  "at t <= 100, where that run reaches) and the band's own estimate (est: "
                  "kstar_error / k*, P_mean_error / |P_mean| of `coarsen run --error-estimate`); "
                  "within: |e| <= est + u.", "",
                  "| start | t | k*: e | u | est | within | P_mean: e | u | est | within |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for i, tc in enumerate(CHECK_TIMES):
            cells = []
            for rel, est in (("kstar_rel", "kstar_est"), ("P_rel", "P_est")):
                e, uu, es = b[rel][i], float(u[rel][i]), b[est][i]
                ok = ("-" if not (np.isfinite(e) and np.isfinite(es)) else
                      "yes" if abs(e) <= es + (uu if np.isfinite(uu) else 0.0) else "NO")
                cells += [_fmt(e, "{:+.1e}"), _fmt(uu, "{:.1e}"), _fmt(es, "{:.1e}"), ok]
            L.append(f"| {st} | {tc:.3g} | " + " | ".join(cells) + " |")
    return L


def _wall_seconds(folder: Path) -> float:
    """The summed wall time the run files under ``folder`` record (checkpoint/wall_seconds)."""
    import h5py

    total = 0.0
    for f in sorted(folder.glob("*.h5")):
        try:
            with h5py.File(f, "r") as h:
                total += float(h["checkpoint"].attrs.get("wall_seconds", 0.0))
        except (OSError, KeyError):
            pass
    return total


def _prefactor_lines(late: dict) -> list[str]:
    """k* t^(2/5) of each n's start at rest over the n = 0 run's at the decades both reach,
    beside the leading law's ratio ((3/5 + n/2) / (2/5))^(2/5), and the largest deviation of the
    law with c predicted from the start, early (1e3 <= t <= 1e10) and late (t > 1e10)."""
    if "n0_rest" not in late:
        return []
    ref = {r["t"]: r["kappa"] for r in late["n0_rest"]["rows"]}
    L = ["", "## Against n = 0, and the law with c predicted", "",
         "k* t^(2/5) of the start at rest over the n = 0 run's at the same t; the leading law's ratio "
         "((3/5 + n/2) / (2/5))^(2/5) is its t -> oo limit. Last two columns: the largest |law (c predicted) "
         "/ run - 1| over 1e3 <= t <= 1e10 and over t > 1e10 (the decades of the table above).", "",
         "| n | start | ratio at 1e10 | at 1e50 | at 1e90 | leading law | c predicted, early | late |",
         "|---|---|---|---|---|---|---|---|"]
    for key, d in late.items():
        if d["n"] == 0:
            continue
        rows = {r["t"]: r for r in d["rows"]}
        cells = [_fmt(rows[t]["kappa"] / ref[t] if t in rows and t in ref else np.nan, "{:.4f}")
                 for t in (1e10, 1e50, 1e90)] if d["start"] == "rest" else ["-"] * 3
        lead = ((0.6 + d["n"] / 2) / 0.4) ** 0.4
        dev = [(r["t"], abs(r["pred_kappa"] / r["kappa"] - 1)) for r in d["rows"] if np.isfinite(r["pred_kappa"])]
        early = max([e for t, e in dev if 1e3 <= t <= 1e10], default=np.nan)
        late_ = max([e for t, e in dev if t > 1e10], default=np.nan)
        L.append(f"| {d['n']:g} | {d['start']} | " + " | ".join(cells) + f" | {lead:.4f} | "
                 f"{_fmt(early, '{:.1e}')} | {_fmt(late_, '{:.1e}')} |")
    return L


COLORS = {"n0_rest": "k", "n05_rest": "tab:blue", "n1_rest": "tab:green", "n15_rest": "tab:red",
          "n15_exp": "tab:orange", "n1_exp": "tab:olive"}


def figure(results: Path, path: Path):
    """Local exponents d ln(k* t^(2/5)) / d ln ln t and d ln(-P t^(4/5)) / d ln ln t for
    n = 0, 1/2, 1, 3/2 (flat starts at rest; n = 3/2 and 1 also from the experiment's start),
    with error bars, and the theory's curves (each law with its fitted constant)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from coarsen.science import theory

    late = json.loads(results.with_suffix(".json").read_text())["late"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    for key, d in late.items():
        if key not in COLORS:
            continue
        col = COLORS[key]
        n, fit = d["n"], d["law_fit"]
        lab = f"n = {n:g}" + (" (experiment start)" if d["start"] == "exp" else "")
        tt = np.logspace(3.5, min(100.0, np.log10(d["t_last"])), 60)
        if n > 0:
            bk, bp = theory.law_local_exponents_n(tt, n, fit["c"], d["v"])
        else:
            bk, bp = theory.law_local_exponents(tt, fit["c"], fit["gamma"])
        for a, loc, curve in ((ax[0], d["local_kstar"], bk), (ax[1], d["local_P"], bp)):
            rows = [r for r in loc if r["t"] >= 1e3]
            x = np.log10(np.log10([r["t"] for r in rows]))
            a.errorbar(x, [r["beta_eff"] for r in rows], yerr=[r["err"] for r in rows], fmt="o" if d["start"] == "rest" else "s",
                       ms=3, color=col, mfc=col if d["start"] == "rest" else "none", lw=0.8, capsize=1.5, label=lab)
            a.plot(np.log10(np.log10(tt)), curve, "--" if d["start"] == "rest" else ":", color=col, lw=0.9)
    for a, ref, name in ((ax[0], 0.4, "d ln(k* t^(2/5)) / d ln ln t"), (ax[1], 0.8, "d ln(-P t^(4/5)) / d ln ln t")):
        a.axhline(ref, color="gray", lw=0.5)
        a.set_xlabel("log10(log10 t)")
        a.set_ylabel(name)
    ax[0].set_title("local exponents: runs (markers, error bars) and the laws (lines)", fontsize=9)
    ax[1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def reference(path: Path) -> dict:
    """The brute-force reference of the check as a small JSON file (see the module docstring):
    per start, the finest reference's compensated values at CHECK_TIMES and their relative
    uncertainty u (``_reference_uncertainty``, as in the page's estimate table); the band's
    config (the check base with the start's velocity) so that a test runs exactly the band
    that was checked."""
    chk = analyze_check()
    base = tomllib.loads(CHECK_BASE.read_text())
    out = {"made_by": "python analysis/studies/drift_n.py check && "
                      "python analysis/studies/drift_n.py reference",
           "date": time.strftime("%Y-%m-%d"), "times": list(CHECK_TIMES), "starts": {}}
    for st, vel in STARTS.items():
        rows = {r["run"]: r for r in chk["rows"] if r["start"] == st}
        order = [n for n in ("dk3200_h07", "dk1600_h07", "dk800_h07") if n in rows]
        if len(order) < 2:
            raise SystemExit(f"reference: the {st} start needs two brute-force refinements in "
                             f"{CHECK} (have {order}); run 'drift_n.py check' first")
        ref = rows[order[0]]
        u = {rel: [float(x) for x in _reference_uncertainty(rows, rel)]
             for rel in ("kstar_rel", "P_rel")}
        cfg = copy.deepcopy(base)
        cfg.setdefault("initial", {})["velocity"] = vel
        out["starts"][st] = {"reference_run": order[0], "uncertainty_from": order[1],
                             "kstar_compensated": ref["kstar"], "P_mean_compensated": ref["P"],
                             "kstar_u": u["kstar_rel"], "P_mean_u": u["P_rel"], "band_config": cfg}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("check")
    a.add_argument("--only")
    a = sub.add_parser("late")
    a.add_argument("--only")
    a = sub.add_parser("analyze")
    a.add_argument("--out", default=str(ROOT / "docs" / "results" / "drift_n.md"))
    a = sub.add_parser("reference")
    a.add_argument("--out", default=str(ROOT / "tests" / "data" / "drift_n15_reference.json"))
    a = sub.add_parser("figure")
    a.add_argument("--results", default=str(ROOT / "docs" / "results" / "drift_n.md"))
    a.add_argument("--out", default=str(ROOT / "study_out" / "figures" / "exponents_n.png"))
    args = ap.parse_args(argv)
    if args.cmd == "check":
        cmd_run(check_runs(), CHECK, args.only)
    elif args.cmd == "late":
        cmd_run(late_runs(), LATE, args.only)
    elif args.cmd == "analyze":
        report(Path(args.out))
    elif args.cmd == "reference":
        reference(Path(args.out))
    else:
        figure(Path(args.results), Path(args.out))


if __name__ == "__main__":
    main()
