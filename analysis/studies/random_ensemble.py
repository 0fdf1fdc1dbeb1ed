"""The science of random starts with statistics: ensembles of random-phase runs.

    python analysis/studies/random_ensemble.py run [--seeds 1:64] [--workers 2] [--late]
        coarsen ensemble of runs/random_phase.toml (correlation 1) and runs/random_phase_c05.toml
        (0.5) into study_out/ensemble/{c1,c05}/, and the uniform paper run study_out/ensemble/uniform.h5;
        with --late the same to t = 1e100 on the late-time band (runs/random_phase_late.toml,
        runs/random_phase_c05_late.toml, runs/paper_late.toml) into study_out/ensemble_late/
    python analysis/studies/random_ensemble.py analyze [--t-fit 1e3] [--late]
        from the summaries (numbers to study_out/ensemble/science.json):
        * per decade 1 .. 1e10 (and 1e20 .. 1e100 with --late): ensemble mean and 95% CI of k* t^(2/5), the robust k* t^(2/5) and
          P_mean t^(4/5), the uniform start's value, and (mean - uniform) / CI half-width;
        * the late-time law: coarsen.science.drift's fits (t >= --t-fit) of the ensemble mean, with error
          bars sqrt(sem^2 + (SYS y)^2) (--sys-err SYS, default 3e-3: the early out-band error of
          random-phase runs that survives to late times, analysis/studies/random_phase_study.py late), beside the same fits of the
          uniform run (error bars 2e-4 y); the points share their seeds, so they are correlated
          and chi^2 is indicative only;
        * the spread: relative standard deviation over seeds per decade, and its power law in t
          and in ln t over t >= --t-fit;
        * seeds for a 1% CI: the n with t_(0.975, n-1) s / sqrt(n) <= 0.01 mean, per decade;
        * the memory of the start (docs/drift_theory.md): each seed's constant c of the theory's
          law (coarsen.science.drift "theory" fit of -P_mean t^(4/5) and of k* t^(2/5), t = 1e3 .. t_end,
          error bars 1e-3 y) against the c predicted from its frozen amplitude a_0 at k -> 0,
          c_uniform - (5/2) ln(a_0 / a_0,uniform); and (mean / uniform - 1) ln t per decade,
          constant if the ensemble mean's offset decays like 1/ln t.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "study_out" / "ensemble"
CASES = {"c1": ROOT / "runs" / "random_phase.toml", "c05": ROOT / "runs" / "random_phase_c05.toml"}
UNIFORM = ROOT / "runs" / "paper_coarsening.toml"
DECADES = list(range(0, 11))


def use_late():
    """Switch to the to-1e100 study (--late)."""
    global OUT, CASES, UNIFORM, DECADES
    OUT = ROOT / "study_out" / "ensemble_late"
    CASES = {"c1": ROOT / "runs" / "random_phase_late.toml",
             "c05": ROOT / "runs" / "random_phase_c05_late.toml"}
    UNIFORM = ROOT / "runs" / "paper_late.toml"
    DECADES = list(range(0, 11)) + list(range(20, 101, 10))


def cmd_run(args):
    import time

    from coarsen.config import load_config
    from coarsen.workflow.ensemble import Ensemble, parse_seeds, plot_summary, run_ensemble
    from coarsen.workflow.job import run_to_file

    OUT.mkdir(parents=True, exist_ok=True)
    uni = OUT / "uniform.h5"
    if not uni.exists():
        run_to_file(load_config(UNIFORM), uni, progress=False)
    for name, cfg_path in CASES.items():
        ens = Ensemble(load_config(cfg_path), tuple(parse_seeds(args.seeds)), OUT / name)
        wall = time.perf_counter()
        done, what = run_ensemble(ens, workers=args.workers)
        counts = {}
        for _, w in done:
            counts[w] = counts.get(w, 0) + 1
        print(f"{name}: {counts}, {what}, wall {time.perf_counter() - wall:.0f} s", flush=True)
        plot_summary(ens.summary_path, OUT / f"bands_{name}.png", reference=uni)


def seeds_option(seed_lists):
    """The run command's --seeds for the seeds the summaries hold ("" when they are the default
    1:64 for every case; "1:N" for a contiguous range, else the list)."""
    if not seed_lists:
        return ""
    seeds = seed_lists[0]
    if any(x != seeds for x in seed_lists):
        return " --seeds " + "/".join(",".join(map(str, x)) for x in seed_lists)  # cases differ
    if seeds == list(range(seeds[0], seeds[-1] + 1)):
        text = f"{seeds[0]}:{seeds[-1]}"
    else:
        text = ",".join(map(str, seeds))
    return "" if text == "1:64" else f" --seeds {text}"


def every(n, thin):
    """Mask of every thin-th of n outputs (the fits' points; --thin)."""
    return np.arange(n) % thin == 0


def seeds_for(std, mean, rel=0.01):
    """Smallest n >= 2 with t_(0.975, n-1) std / sqrt(n) <= rel |mean|."""
    from scipy.stats import t as student
    n = 2
    while student.ppf(0.975, n - 1) * std / math.sqrt(n) > rel * abs(mean):
        n = max(n + 1, int(n * 1.05))
        if n > 10 ** 7:
            return math.inf
    return n


def at(t, y, tc):
    return float(y[int(np.argmin(np.abs(np.log(t) - math.log(tc))))])


def cmd_analyze(args):
    from coarsen.science.drift import GAMMA, drift_test
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage("")  # the command is set below from the seeds the summaries hold
    if args.out is None:
        args.out = "docs/results/ensembles_late.md" if args.late else "docs/results/ensembles.md"
    from coarsen.workflow.ensemble import read_summary
    from coarsen.io.runfile import read_series

    u = read_series(OUT / "uniform.h5")
    tu = u["t"]
    tu_mid = np.concatenate(([tu[0]], 0.5 * (tu[1:] + tu[:-1])))
    uni = {"kstar_t25": (tu, u["kstar"] * tu ** 0.4), "kstar_robust_t25": (tu, u["kstar_robust"] * tu ** 0.4),
           "P_mean_t45": (tu_mid, u["P_mean"] * tu_mid ** 0.8)}
    res, seeds_run = {}, []
    for name in CASES:
        path = OUT / name / "summary.h5"
        if not path.exists():
            continue
        s = read_summary(path)
        n = len(s["seed"])
        seeds_run.append(sorted(int(x) for x in s["seed"]))
        res[name] = {"n_seeds": n, "decades": {}, "fits": {}, "spread_law": {}}
        print(f"\n# {name}: {n} seeds ({path})")
        for q in ("kstar_t25", "kstar_robust_t25", "P_mean_t45"):
            axis = "t" if q != "P_mean_t45" else "t_mid"
            t = s[axis]
            st = s[q]
            print(f"  {q}: decade  mean [95% CI]  rel.std  uniform  (mean-uniform)/CI_half  seeds for 1% CI")
            rows = []
            for d in DECADES:
                tc = 10.0 ** d
                if t[-1] < tc * 0.999:
                    continue
                i = int(np.argmin(np.abs(np.log(t) - math.log(tc))))
                m, lo, hi, sd = st["mean"][i], st["ci_low"][i], st["ci_high"][i], st["std"][i]
                uv = at(*uni[q], t[i])
                half = 0.5 * (hi - lo)
                need = seeds_for(sd, m)
                rows.append({"t": float(t[i]), "mean": float(m), "ci": [float(lo), float(hi)],
                             "rel_std": float(sd / abs(m)), "uniform": uv,
                             "offset_in_ci": float((m - uv) / half) if half > 0 else math.nan,
                             "seeds_for_1pct": need})
                print(f"    1e{d:<2d} {m:9.5f} [{lo:9.5f}, {hi:9.5f}]  {sd / abs(m):6.2%}  {uv:9.5f}  "
                      f"{(m - uv) / half if half > 0 else math.nan:+7.2f}  {need}")
            res[name]["decades"][q] = rows
            print("    (mean / uniform - 1) ln t: " + " ".join(
                f"1e{round(math.log10(r['t']))}: {(r['mean'] / r['uniform'] - 1) * math.log(r['t']):+.3f}"
                for r in rows if r["t"] >= 1e2))
            # late-time law of the mean (and the uniform start's, for comparison)
            key = "P" if q == "P_mean_t45" else "kstar"
            sign = -1.0 if q == "P_mean_t45" else 1.0
            m = (t >= args.t_fit) & every(t.size, args.thin)
            y = sign * st["mean"][m]
            sig = np.sqrt(st["sem"][m] ** 2 + (args.sys_err * y) ** 2)
            v = drift_test(t[m], y, sig, gamma=GAMMA[key])
            tu_q, yu = uni[q]
            mu = (tu_q >= args.t_fit) & every(tu_q.size, args.thin)
            vu = drift_test(tu_q[mu], sign * yu[mu], 2e-4 * np.abs(yu[mu]), gamma=GAMMA[key])
            lp, lpu = v.fits["log_power"], vu.fits["log_power"]
            res[name]["fits"][q] = {"ensemble": {"best": v.best, "summary": v.summary,
                                                 "log_power": [lp.params, lp.errors, lp.chi2 / max(lp.n - 2, 1)]},
                                    "uniform": {"best": vu.best, "summary": vu.summary,
                                                "log_power": [lpu.params, lpu.errors, lpu.chi2 / max(lpu.n - 2, 1)]}}
            print(f"  law of the mean (t >= {args.t_fit:g}): {v.summary}")
            print(f"    A (ln t)^beta: ensemble A = {lp.params['A']:.4f} +- {lp.errors['A']:.1e}, beta = "
                  f"{lp.params['beta']:.4f} +- {lp.errors['beta']:.1e} (chi2/dof {lp.chi2 / max(lp.n - 2, 1):.2g}); "
                  f"uniform A = {lpu.params['A']:.4f}, beta = {lpu.params['beta']:.4f}")
            # spread law: rel std ~ t^-a and ~ (ln t)^-b over t >= t_fit
            rs = st["std"][m] / np.abs(st["mean"][m])
            a = -np.polyfit(np.log(t[m]), np.log(rs), 1)[0]
            b = -np.polyfit(np.log(np.log(t[m])), np.log(rs), 1)[0]
            res[name]["spread_law"][q] = {"t_power": float(a), "lnt_power": float(b)}
            print(f"  spread: rel. std ~ t^(-{a:.3f}) ~ (ln t)^(-{b:.2f}) over t >= {args.t_fit:g}")
        res[name]["memory"] = memory(name, u, args.thin, seeds=seeds_run[-1])
    (OUT / "science.json").write_text(json.dumps(res, indent=1, default=float))
    page.command = ("python analysis/studies/random_ensemble.py run" + (" --late" if args.late else "")
                    + seeds_option(seeds_run) + " && python analysis/studies/random_ensemble.py analyze"
                    + (" --late" if args.late else ""))
    if args.out != "-" and res:
        write_page(res, args, page)


QUANTITY = {"kstar_t25": "k* t^(2/5)", "kstar_robust_t25": "k_r t^(2/5) (robust)",
            "P_mean_t45": "P_mean t^(4/5)"}


def write_page(res, args, page):
    """The numbers of ``analyze`` as the results file (docs/results/ensembles.md, or
    ensembles_late.md with --late): per case and quantity the per-decade statistics, then the
    fits of the late-time law and of the spread, then the memory of the start."""
    page.note(f"Ensembles in {OUT.relative_to(ROOT)}/ (" + ", ".join(
        f"{name}: {r['n_seeds']} seeds" for name, r in res.items()) + "); 95% CI by the studentized "
        "bootstrap of the summary; 'uniform' is the uniform start's run; offset = (mean - uniform) / "
        "CI half-width; seeds for 1% = the ensemble size whose Student-t 95% interval is 1% of the "
        f"mean at this spread. Law fits over t >= {args.t_fit:g}, every {args.thin}-th output, error "
        f"bars sqrt(sem^2 + ({args.sys_err:g} y)^2).")
    for name, r in res.items():
        for q, rows in r["decades"].items():
            page.heading(f"{name}: {QUANTITY[q]}")
            page.table(["t", "mean [95% CI]", "rel. std", "uniform", "offset / CI half", "seeds for 1%",
                        "(mean / uniform - 1) ln t"],
                       [[f"{x['t']:.0e}", f"{x['mean']:.5f} [{x['ci'][0]:.5f}, {x['ci'][1]:.5f}]",
                         f"{x['rel_std']:.2%}", f"{x['uniform']:.5f}", f"{x['offset_in_ci']:+.2f}",
                         f"{x['seeds_for_1pct']}",
                         f"{(x['mean'] / x['uniform'] - 1) * math.log(x['t']):+.3f}" if x["t"] >= 1e2 else ""]
                        for x in rows])
    page.heading("The late-time law A (ln t)^beta of the mean and of the uniform start; the spread")
    rows = []
    for name, r in res.items():
        for q, f in r["fits"].items():
            (pe, ee, chi), (pu, _, _) = f["ensemble"]["log_power"], f["uniform"]["log_power"]
            sl = r["spread_law"][q]
            rows.append([name, QUANTITY[q], f"{pe['A']:.4f} +- {ee['A']:.1e}",
                         f"{pe['beta']:.4f} +- {ee['beta']:.1e}", f"{chi:.2g}", f"{pu['A']:.4f}",
                         f"{pu['beta']:.4f}", f["ensemble"]["best"],
                         f"t^(-{sl['t_power']:.3f}), (ln t)^(-{sl['lnt_power']:.2f})"])
    page.table(["case", "quantity", "A (mean)", "beta (mean)", "chi2/dof", "A (uniform)", "beta (uniform)",
                "best law (mean)", "rel. std ~"], rows)
    page.heading("Memory of the start: each seed's constant c of the theory's law, fitted and predicted "
                 "from its frozen amplitude a_0")
    rows = []
    for name, r in res.items():
        m = r["memory"]
        for key in ("P", "kstar"):
            x = m[key]
            rows.append([name, key, f"{m['uniform_c'][key]:.3f}",
                         f"{x['mean_fit']:.3f} +- {x['std_fit']:.3f}",
                         f"{x['mean_pred']:.3f} +- {x['std_pred']:.3f}", f"{x['corr']:.4f}",
                         f"{x['mean_fit_minus_pred']:+.3f} +- {x['std_fit_minus_pred']:.3f}", x["n"]])
    page.table(["case", "series", "c (uniform)", "c fitted (mean +- std over seeds)", "c predicted",
                "correlation", "fitted - predicted", "seeds"], rows)
    print("wrote", page.write(args.out))


def start_amplitude(path):
    """|a| at the band's lowest node in the last spectrum: the start's frozen amplitude a_0."""
    from coarsen.io.runfile import read_spectra
    return float(abs(read_spectra(path)[-1]["a"][0]))


def theory_c(t, y, key, t_min=1e3, thin=1):
    from coarsen.science.drift import fit_laws
    m = (t >= t_min) & np.isfinite(y) & (y > 0) & every(t.size, thin)
    f = fit_laws(t[m], y[m], 1e-3 * y[m], gamma=0.4 if key == "kstar" else 0.8, series=key)
    return f["theory"].params["c"] if "theory" in f else math.nan


def memory(name, uniform_series, thin=1, seeds=None):
    """Per seed (those of ``seeds``, default every seed-*.h5 of the case): the theory's c from
    its run, and predicted from its a_0 (see the docstring)."""
    from coarsen.io.runfile import read_series

    def cs(s):
        t = s["t"]
        tm = np.concatenate(([t[0]], 0.5 * (t[1:] + t[:-1])))
        return {"P": theory_c(tm, -s["P_mean"] * tm ** 0.8, "P", thin=thin),
                "kstar": theory_c(t, s["kstar"] * t ** 0.4, "kstar", thin=thin)}
    cu = cs(uniform_series)
    a0u = start_amplitude(OUT / "uniform.h5")
    rows = []
    for f in sorted((OUT / name).glob("seed-*.h5")):
        if seeds is not None and int(f.stem.split("-")[1]) not in seeds:
            continue
        c = cs(read_series(f))
        a0 = start_amplitude(f)
        rows.append({"seed": int(f.stem.split("-")[1]), "a0_ratio": a0 / a0u,
                     "c_P": c["P"], "c_kstar": c["kstar"],
                     "c_predicted_P": cu["P"] - 2.5 * math.log(a0 / a0u),
                     "c_predicted_kstar": cu["kstar"] - 2.5 * math.log(a0 / a0u)})
    out = {"uniform_c": cu, "seeds": rows}
    print(f"  memory of the start (theory's c, t = 1e3..{uniform_series['t'][-1]:.0e}): uniform c_P = {cu['P']:.3f}, "
          f"c_kstar = {cu['kstar']:.3f}")
    for key in ("P", "kstar"):
        fit = np.array([r[f"c_{key}"] for r in rows])
        pred = np.array([r[f"c_predicted_{key}"] for r in rows])
        ok = np.isfinite(fit) & np.isfinite(pred)
        r = float(np.corrcoef(fit[ok], pred[ok])[0, 1])
        d = fit[ok] - pred[ok]
        out[key] = {"mean_fit": float(fit[ok].mean()), "std_fit": float(fit[ok].std(ddof=1)),
                    "mean_pred": float(pred[ok].mean()), "std_pred": float(pred[ok].std(ddof=1)),
                    "corr": r, "mean_fit_minus_pred": float(d.mean()), "std_fit_minus_pred": float(d.std(ddof=1)),
                    "n": int(ok.sum())}
        print(f"    {key}: fitted c {fit[ok].mean():.3f} +- {fit[ok].std(ddof=1):.3f} (std over {ok.sum()} "
              f"seeds), predicted from a_0 {pred[ok].mean():.3f} +- {pred[ok].std(ddof=1):.3f}; "
              f"correlation {r:.3f}; fitted - predicted {d.mean():+.3f} +- {d.std(ddof=1):.3f}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", default="1:64")
    r.add_argument("--workers", type=int, default=2)
    r.add_argument("--late", action="store_true", help="the study to t = 1e100")
    r.set_defaults(func=cmd_run)
    a = sub.add_parser("analyze")
    a.add_argument("--t-fit", type=float, default=1e3)
    a.add_argument("--sys-err", type=float, default=3e-3,
                   help="relative systematic error of each random-phase run at late times")
    a.add_argument("--late", action="store_true", help="the study to t = 1e100")
    a.add_argument("--out", default=None, help="the results file (default docs/results/ensembles.md, "
                   "ensembles_late.md with --late; '-': none)")
    a.add_argument("--thin", type=int, default=None,
                   help="fit every THIN-th output (default 1; 5 with --late: 4 per decade, the "
                        "fits of 2000 outputs take minutes each)")
    a.set_defaults(func=cmd_analyze)
    args = ap.parse_args()
    if args.late:
        use_late()
    if getattr(args, "thin", 1) is None:  # analyze without --thin
        args.thin = 5 if args.late else 1
    args.func(args)


if __name__ == "__main__":
    main()
