"""Issue 17, item 4: the science of random starts with statistics.

    python analysis/random_ensemble.py run [--seeds 1:64] [--workers 2]
        coarsen ensemble of runs/random_phase.toml (correlation 1) and runs/random_phase_c05.toml
        (0.5) into study_out/ensemble/{c1,c05}/, and the uniform paper run study_out/ensemble/uniform.h5
    python analysis/random_ensemble.py analyze [--t-fit 1e3]
        from the summaries (numbers to study_out/ensemble/science.json):
        * per decade 1 .. 1e10: ensemble mean and 95% CI of k* t^(2/5), the robust k* t^(2/5) and
          P_mean t^(4/5), the uniform start's value, and (mean - uniform) / CI half-width;
        * the late-time law: coarsen.drift's fits (t >= --t-fit) of the ensemble mean, with error
          bars sqrt(sem^2 + (SYS y)^2) (--sys-err SYS, default 3e-3: the early out-band error of
          random-phase runs that survives to late times, analysis/random_phase_study.py late), beside the same fits of the
          uniform run (error bars 2e-4 y); the points share their seeds, so they are correlated
          and chi^2 is indicative only;
        * the spread: relative standard deviation over seeds per decade, and its power law in t
          and in ln t over t >= --t-fit;
        * seeds for a 1% CI: the n with t_(0.975, n-1) s / sqrt(n) <= 0.01 mean, per decade.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "study_out" / "ensemble"
CASES = {"c1": ROOT / "runs" / "random_phase.toml", "c05": ROOT / "runs" / "random_phase_c05.toml"}


def cmd_run(args):
    import time

    from coarsen.config import load_config
    from coarsen.ensemble import Ensemble, parse_seeds, plot_summary, run_ensemble
    from coarsen.job import run_to_file

    OUT.mkdir(parents=True, exist_ok=True)
    uni = OUT / "uniform.h5"
    if not uni.exists():
        run_to_file(load_config(ROOT / "runs" / "paper_coarsening.toml"), uni, progress=False)
    for name, cfg_path in CASES.items():
        ens = Ensemble(load_config(cfg_path), tuple(parse_seeds(args.seeds)), OUT / name)
        wall = time.perf_counter()
        done, what = run_ensemble(ens, workers=args.workers)
        counts = {}
        for _, w in done:
            counts[w] = counts.get(w, 0) + 1
        print(f"{name}: {counts}, {what}, wall {time.perf_counter() - wall:.0f} s", flush=True)
        plot_summary(ens.summary_path, OUT / f"bands_{name}.png", reference=uni)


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
    from coarsen.drift import GAMMA, drift_test
    from coarsen.ensemble import read_summary
    from coarsen.io.runfile import read_series

    u = read_series(OUT / "uniform.h5")
    tu = u["t"]
    tu_mid = np.concatenate(([tu[0]], 0.5 * (tu[1:] + tu[:-1])))
    uni = {"kstar_t25": (tu, u["kstar"] * tu ** 0.4), "kstar_robust_t25": (tu, u["kstar_robust"] * tu ** 0.4),
           "P_mean_t45": (tu_mid, u["P_mean"] * tu_mid ** 0.8)}
    res = {}
    for name in CASES:
        path = OUT / name / "summary.h5"
        if not path.exists():
            continue
        s = read_summary(path)
        n = len(s["seed"])
        res[name] = {"n_seeds": n, "decades": {}, "fits": {}, "spread_law": {}}
        print(f"\n# {name}: {n} seeds ({path})")
        for q in ("kstar_t25", "kstar_robust_t25", "P_mean_t45"):
            axis = "t" if q != "P_mean_t45" else "t_mid"
            t = s[axis]
            st = s[q]
            print(f"  {q}: decade  mean [95% CI]  rel.std  uniform  (mean-uniform)/CI_half  seeds for 1% CI")
            rows = []
            for d in range(0, 11):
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
            # late-time law of the mean (and the uniform start's, for comparison)
            key = "P" if q == "P_mean_t45" else "kstar"
            sign = -1.0 if q == "P_mean_t45" else 1.0
            m = t >= args.t_fit
            y = sign * st["mean"][m]
            sig = np.sqrt(st["sem"][m] ** 2 + (args.sys_err * y) ** 2)
            v = drift_test(t[m], y, sig, gamma=GAMMA[key])
            tu_q, yu = uni[q]
            mu = tu_q >= args.t_fit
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
    (OUT / "science.json").write_text(json.dumps(res, indent=1, default=float))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", default="1:64")
    r.add_argument("--workers", type=int, default=2)
    r.set_defaults(func=cmd_run)
    a = sub.add_parser("analyze")
    a.add_argument("--t-fit", type=float, default=1e3)
    a.add_argument("--sys-err", type=float, default=3e-3,
                   help="relative systematic error of each random-phase run at late times")
    a.set_defaults(func=cmd_analyze)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
