"""The study's figures and their numbers, from run files.

    python analysis/figures.py --coarsening RUN.h5 [--experiment RUN.h5]
        [--universality A.h5 B.h5 ...] [--error-bar 1e-3 | --error-budget FILE] [--t-fit 1e3] --out DIR

Writes DIR/*.png and DIR/figures.json:
  kstar.png         k* t^(2/5) against log10(log10 t) with its error bars and the theory's law
                    (docs/drift_theory.md, fitted), and k* against t with the t^(-2/5) line
  exponents.png     local exponents d ln y / d ln ln t of k* t^(2/5) and -P t^(4/5) with error
                    bars, against the law's (theory: -> 2/5 and 4/5)
  multiplier.png    -P and -P t^(4/5) against t: raw (instantaneous, sampled at the outputs)
                    and smoothed (P_mean: the exact time average of P over each output interval)
  spectra.png       a_k / a_k* against k / k* at the snapshots nearest t = 1e2, 1e4, ..., 1e10
  wavelength.png    2 pi / k* against t for the n = 3/2 run, with the t^(2/5) slope
  conservation.png  n = 0 energy error and the constraint residual over the run
  universality.png  robust k* t^(2/5) (series kstar_robust) of several runs (different initial
                    spectra) on one plot, argmax k* dotted where it differs
P_mean (the time average of P over each output interval) is placed at the interval midpoint.
figures.json holds k* t^(2/5) and P_mean t_mid^(4/5) at each decade (with the error bar), the
drift test's verdict (coarsen.drift) for both over t >= --t-fit, the local exponents
d ln y / d ln ln t per decade, and the universality spread of the robust k* t^(2/5) per decade.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coarsen import theory  # noqa: E402
from coarsen.drift import GAMMA, WINDOWS, beta_limit, drift_test, fit_windows  # noqa: E402
from coarsen.drift import local_exponents as windowed_exponents  # noqa: E402
from coarsen.io.runfile import read_series, read_spectra  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def mid_times(s):
    """P_mean is the time average of P over (t_{i-1}, t_i]: it is P at the interval's midpoint
    to second order, so compensated P_mean uses t_mid = (t_{i-1} + t_i)/2."""
    t = s["t"]
    return np.concatenate(([t[0]], 0.5 * (t[:-1] + t[1:])))


class ErrorBars:
    """Relative numerical error of k* t^(2/5) and P t^(4/5) as functions of t: a constant, or a
    budget from the remeshing study (analysis/remesh_study.py budget: at each decade the largest
    change under halved spacing, doubled band, halved step and twice as many remeshes),
    interpolated linearly in log10 t, held constant beyond its ends, never below ``floor`` (the
    remeshed run's agreement with brute force at t <= 300, 7e-5)."""

    def __init__(self, constant=None, budget=None, floor=7e-5):
        self.constant, self.floor = constant, floor
        self.table = json.loads(Path(budget).read_text()) if budget else None

    def __call__(self, key, t):
        """Relative error of "kstar" (k* t^(2/5)) or "P" (P t^(4/5)) at the times t."""
        t = np.asarray(t, float)
        if self.table is None:
            return np.full(t.shape, float(self.constant))
        x = np.log10(np.asarray(self.table["t"], float))
        return np.maximum(np.interp(np.log10(t), x, np.asarray(self.table[key], float)), self.floor)

    def describe(self):
        if self.table is None:
            return {"relative": self.constant}
        return {"budget": self.table, "floor": self.floor}


def at_decades(s, rel_err):
    t = s["t"]
    out = []
    for d in range(0, int(np.floor(np.log10(t[-1]) + 1e-3)) + 1):
        if t[-1] < 10.0 ** d * 0.999:
            continue
        i = int(np.argmin(np.abs(np.log10(np.maximum(t, 1e-300)) - d)))
        ks = s["kstar"][i] * t[i] ** 0.4
        ps = s["P_mean"][i] * mid_times(s)[i] ** 0.8
        out.append({"t": float(t[i]), "kstar_t25": float(ks),
                    "kstar_robust_t25": float(robust(s)[i] * t[i] ** 0.4),
                    "kstar_t25_err": float(abs(ks) * rel_err("kstar", t[i])),
                    "P_mean_t45": float(ps), "P_mean_t45_err": float(abs(ps) * rel_err("P", t[i]))})
    return out


def fig_kstar(s, path, rel_err=None, law=None):
    """``law``: (c, gamma) of the theory's law fitted to the run (drawn over t >= 1e3)."""
    t, k = s["t"], s["kstar"]
    m = t > 1.0
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    x, y = np.log10(np.log10(t[m])), k[m] * t[m] ** 0.4
    ax[0].plot(x, y, ".-", ms=2, lw=0.8, label="run")
    if rel_err is not None:
        e = rel_err("kstar", t[m]) * y
        ax[0].fill_between(x, y - e, y + e, alpha=0.3, label="error bar")
    if law is not None:
        tl = t[m][t[m] >= 1e3]
        ax[0].plot(np.log10(np.log10(tl)), theory.law_kappa(tl, *law), "k--", lw=0.8,
                   label=f"law: c = {law[0]:.2f}, gamma = {law[1]:.3f}")
    ax[0].legend(fontsize=8)
    ax[0].set_xlabel("log10(log10 t)")
    ax[0].set_ylabel("k* t^(2/5)")
    ax[0].set_title("compensated dominant wavenumber")
    p = t > 0
    ax[1].loglog(t[p], k[p], label="k*")
    ref = k[p][-1] * (t[p] / t[p][-1]) ** -0.4
    ax[1].loglog(t[p], ref, "--", label="t^(-2/5)")
    ax[1].set_xlabel("t")
    ax[1].set_ylabel("k*")
    ax[1].legend()
    _save(fig, path)


def fig_exponents(s, rel_err, path, law=None):
    """Local exponents over windows of fixed width in ln ln t, with error bars; the law's."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    out = {}
    for a, (key, tt, y) in zip(ax, compensated(s)):
        m = (tt > 1e3) & (y > 0)
        rows = windowed_exponents(tt[m], y[m], rel_err(key, tt[m]))
        out[key] = rows
        tx = np.array([r["t"] for r in rows])
        a.errorbar(np.log10(np.log10(tx)), [r["beta_eff"] for r in rows], yerr=[r["err"] for r in rows],
                   fmt=".", ms=3, label="run")
        if law is not None and tx.size:
            dk, dp = theory.law_local_exponents(tx, *law)
            a.plot(np.log10(np.log10(tx)), dk if key == "kstar" else dp, "k--", lw=0.8, label="law")
        a.axhline(GAMMA[key], color="gray", lw=0.5)
        a.set_xlabel("log10(log10 t)")
        a.set_ylabel(("d ln(k* t^(2/5))" if key == "kstar" else "d ln(-P t^(4/5))") + " / d ln ln t")
        a.legend(fontsize=8)
    _save(fig, path)
    return out


def fig_multiplier(s, path):
    t = s["t"]
    p = t > 0
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    tm = mid_times(s)
    for y, tt, lab in ((-s["P"], t, "raw P (at outputs)"),
                       (-s["P_mean"], tm, "P_mean (time average over each output interval)")):
        ax[0].semilogx(tt[p], y[p], label=lab, lw=1)
        ax[1].semilogx(tt[p], y[p] * tt[p] ** 0.8, label=lab, lw=1)
    ax[0].set_ylabel("-P")
    ax[1].set_ylabel("-P t^(4/5)")
    for a in ax:
        a.set_xlabel("t")
        a.legend()
    lo, hi = np.percentile(-s["P_mean"][p] * tm[p] ** 0.8, [2, 98])
    ax[1].set_ylim(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo))
    _save(fig, path)


def fig_spectra(spectra, path):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    times = np.array([s["t"] for s in spectra])
    chosen = [int(np.argmin(np.abs(np.log10(np.maximum(times, 1e-300)) - d)))
              for d in (2, 4, 6, 8, 10) if times.max() >= 10.0 ** d * 0.5]
    for i in dict.fromkeys(chosen or [len(spectra) - 1]):  # the last snapshot if none reach 1e2
        s = spectra[i]
        a = np.abs(s["a"])
        ax.loglog(s["k"] / s["kstar"], a / a.max(), label=f"t = {s['t']:.3g}")
    ax.set_xlabel("k / k*")
    ax.set_ylabel("|a_k| / |a_k*|")
    ax.legend()
    _save(fig, path)


def fig_wavelength(s, path):
    t = s["t"]
    lam = 2 * np.pi / s["kstar"]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(t, lam, label="2 pi / k*")
    ax.loglog(t, lam[-1] * (t / t[-1]) ** 0.4, "--", label="t^(2/5)")
    ax.set_xlabel("t")
    ax.set_ylabel("wavelength")
    ax.legend()
    _save(fig, path)


def fig_conservation(s, path):
    t = s["t"]
    p = t > 0
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(t[p], np.abs(s["energy_balance_residual"][p]) + 1e-300, label="|energy balance| / E0")
    ax.loglog(t[p], s["constraint_residual"][p] + 1e-300, label="constraint residual")
    ax.set_xlabel("t")
    ax.legend()
    _save(fig, path)


def robust(s):
    """The series kstar_robust (coarsen.wavenumber: k* made continuous where two lobes trade
    places; k* itself where one lobe dominates), or kstar for a file written before it existed."""
    kr = s.get("kstar_robust")
    if kr is None or not np.all(np.isfinite(kr[s["t"] > 1.0])):
        return s["kstar"]
    return kr


def fig_universality(files, path):
    """Left: the robust k* t^(2/5) of every run (solid; argmax k*, dotted, where it differs);
    right: its relative difference from the first run (the paper set-up) at the same t: a spread
    that shrinks at late times is a drift that forgets the initial spectrum."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    first = read_series(files[0])
    m0 = first["t"] > 1.0
    ref_t, ref = first["t"][m0], robust(first)[m0] * first["t"][m0] ** 0.4
    for i, f in enumerate(files):
        s = read_series(f)
        m = s["t"] > 1.0
        x, y = s["t"][m], robust(s)[m] * s["t"][m] ** 0.4
        ya = s["kstar"][m] * x ** 0.4
        color = f"C{i % 10}"
        ax.plot(np.log10(np.log10(x)), y, color=color, label=Path(f).stem)
        if np.any(np.abs(ya / y - 1) > 1e-6):
            ax.plot(np.log10(np.log10(x)), ya, ":", color=color, lw=0.8)
        if i > 0:
            r = np.interp(np.log(x), np.log(ref_t), ref)
            bx.plot(np.log10(np.log10(x)), y / r - 1, color=color, label=Path(f).stem)
    ax.set_xlabel("log10(log10 t)")
    ax.set_ylabel("k* t^(2/5) (robust; dotted: argmax)")
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, 0.8 * ref.min()), min(hi, 1.25 * ref.max()))  # a run that blows up leaves the frame
    ax.legend(fontsize=8)
    bx.axhline(0.0, color="k", lw=0.5)
    bx.set_ylim(-0.15, 0.15)
    bx.set_xlabel("log10(log10 t)")
    bx.set_ylabel(f"robust k* t^(2/5) / ({Path(files[0]).stem}) - 1")
    bx.legend(fontsize=8)
    _save(fig, path)


def fig_universality_law(files, path, law, rel_err):
    """k* t^(2/5) of every run (to their latest time) with the theory's law over it: gamma from
    the paper run, c fitted to each run over t >= 1e3 (the law's one constant is the memory of
    the start, docs/drift_theory.md section 5); the right panel is each run against its law."""
    from coarsen.drift import fit_laws

    c0, g = law
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    res = {}
    for i, f in enumerate(files):
        s = read_series(f)
        t = s["t"]
        m = t >= 1e3
        y = s["kstar"][m] * t[m] ** 0.4
        tt = t[m]
        color = f"C{i % 10}"
        try:
            fit = fit_laws(tt, y, rel_err("kstar", tt) * y, series="kstar", laws=("theory_gamma",))
        except ValueError:
            continue
        # c alone with gamma held at the paper run's value
        from scipy import optimize
        cf, _ = optimize.curve_fit(lambda x, c: theory.law_kappa(x, c, g), tt, y, p0=[c0],
                                   sigma=rel_err("kstar", tt) * y)
        res[f] = {"c_with_paper_gamma": float(cf[0]),
                  "free": {k: v for k, v in fit["theory_gamma"].params.items()} if fit else None}
        x = np.log10(np.log10(tt))
        ax.plot(x, y, color=color, lw=0.8, label=Path(f).stem)
        law_y = theory.law_kappa(tt, cf[0], g)
        ax.plot(x, law_y, "--", color=color, lw=0.6)
        bx.plot(x, y / law_y - 1, color=color, lw=0.8, label=f"{Path(f).stem}: c = {cf[0]:.2f}")
    ax.set_xlabel("log10(log10 t)")
    ax.set_ylabel("k* t^(2/5) (dashed: law, own c)")
    ax.legend(fontsize=7)
    bx.axhline(0.0, color="k", lw=0.5)
    bx.set_xlabel("log10(log10 t)")
    bx.set_ylabel(f"run / law(c, gamma = {g:.3f}) - 1")
    bx.legend(fontsize=7)
    _save(fig, path)
    return res


def compensated(s):
    """The two series the drift is judged on, as (key, t, y): k* t^(2/5) at the output times and
    -P_mean t^(4/5) at the interval midpoints."""
    tm = mid_times(s)
    return (("kstar", s["t"], s["kstar"] * s["t"] ** 0.4), ("P", tm, -s["P_mean"] * tm ** 0.8))


def local_exponents(s):
    """beta_eff = d ln y / d ln ln t of y = k* t^(2/5) and -P_mean t^(4/5), by a straight-line fit
    over each decade (+-0.5): constant if y ~ (ln t)^beta; the viscous analogue would approach
    0.4 and 0.8. A trend in beta_eff is what a two-parameter law cannot follow."""
    out = []
    for key, tt, y in compensated(s):
        m = (tt > 10) & (y > 0)
        x, ly = np.log(np.log(tt[m])), np.log(y[m])
        for d in range(3, int(np.floor(np.log10(tt[-1]) + 1e-3)) + 1):
            sel = np.abs(np.log10(tt[m]) - d) <= 0.5
            if sel.sum() >= 4:
                out.append({"y": key, "t": 10.0 ** d, "beta_eff": float(np.polyfit(x[sel], ly[sel], 1)[0])})
    return out


def spread(numbers):
    """At each decade reached by every model run (the source's schedule, a numerical artefact,
    left out), the relative spread (max - min) / median of the robust k* t^(2/5) over the initial
    spectra: a spread that falls towards the error bar is a drift that forgets its start."""
    runs = {numbers["coarsening"]: numbers["decades"]}
    runs.update({f: u["decades"] for f, u in numbers["universality"].items() if "schedule" not in Path(f).stem})
    by_t = {}
    for f, decs in runs.items():
        for d in decs:
            by_t.setdefault(round(np.log10(d["t"])), {})[Path(f).stem] = d["kstar_robust_t25"]
    out = []
    for m, vals in sorted(by_t.items()):
        if len(vals) < len(runs):
            continue
        v = np.array(list(vals.values()))
        out.append({"t": 10.0 ** m, "min": float(v.min()), "max": float(v.max()),
                    "relative_spread": float((v.max() - v.min()) / np.median(v)),
                    "runs": vals})
    return out


def window_fits(s, rel_err):
    """Every candidate law (with the theory's) over the windows of coarsen.drift.WINDOWS, and
    whether the shifted logarithm's exponent tends to a limit as the window moves later."""
    out = {}
    for key, tt, y in compensated(s):
        m = tt >= 1e3
        rows = fit_windows(tt[m], y[m], rel_err(key, tt[m]) * np.abs(y[m]), WINDOWS,
                           gamma=GAMMA[key], series=key)
        out[key] = {"windows": [{"window": r["window"], "n": r["n"], "best": r.get("best"),
                                 "fits": {n: {"params": f.params, "errors": f.errors,
                                              "chi2": f.chi2, "dof": f.n - f.p, "p_value": f.p_value}
                                          for n, f in r["fits"].items()}} for r in rows],
                    "beta_limit": beta_limit(rows)}
    return out


def law_of(fits):
    """(c, gamma) of the theory's law fitted over the first window to k* t^(2/5), or None."""
    try:
        f = fits["kstar"]["windows"][0]["fits"]["theory_gamma"]["params"]
        return f["c"], f["gamma"]
    except (KeyError, IndexError):
        return None


def verdicts(s, t_fit, rel_err):
    if t_fit <= 10:
        raise SystemExit(f"--t-fit = {t_fit} must be > 10 (the laws use log10 log10 t > 0)")
    out = {}
    for key, tt, y in compensated(s):
        m = tt >= t_fit
        if m.sum() < 4:
            out[key] = "not enough late-time points"
            continue
        v = drift_test(tt[m], y[m], rel_err(key, tt[m]) * np.abs(y[m]), gamma=GAMMA[key], series=key)
        out[key] = {"summary": v.summary, "self_similar": v.self_similar, "best": v.best,
                    "best_fits_error_bars": v.best_fits_error_bars,
                    "akaike_weights": v.akaike_weights,
                    "fits": {k: {"params": f.params, "errors": f.errors, "chi2": f.chi2,
                                 "aic": f.aic, "bic": f.bic} for k, f in v.fits.items()}}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coarsening", required=True)
    ap.add_argument("--experiment")
    ap.add_argument("--universality", nargs="*", default=[])
    ap.add_argument("--error-bar", type=float, default=1e-3,
                    help="constant relative numerical error of k* and P_mean (without --error-budget)")
    ap.add_argument("--error-budget", default=None,
                    help="JSON of per-decade relative errors (analysis/remesh_study.py budget)")
    ap.add_argument("--t-fit", type=float, default=1e3, help="fit the drift over t >= this")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    s = read_series(args.coarsening)
    err = ErrorBars(args.error_bar, args.error_budget)
    fits = window_fits(s, err) if s["t"][-1] > 1e5 else {}
    law = law_of(fits)
    fig_kstar(s, out / "kstar.png", err, law)
    fig_multiplier(s, out / "multiplier.png")
    fig_spectra(read_spectra(args.coarsening), out / "spectra.png")
    fig_conservation(s, out / "conservation.png")
    numbers = {"coarsening": args.coarsening, "error_bar": err.describe(),
               "decades": at_decades(s, err),
               "drift": verdicts(s, args.t_fit, err), "windows": fits, "law": law,
               "local_exponents": local_exponents(s),
               "local_exponents_windowed": fig_exponents(s, err, out / "exponents.png", law)}
    if args.experiment:
        e = read_series(args.experiment)
        fig_wavelength(e, out / "wavelength.png")
        numbers["experiment_decades"] = at_decades(e, err)
    if args.universality:
        fig_universality([args.coarsening, *args.universality], out / "universality.png")
        if law is not None:
            numbers["universality_law"] = fig_universality_law(
                [args.coarsening, *args.universality], out / "universality_law.png", law, err)
        numbers["universality"] = {}
        for f in args.universality:
            u = read_series(f)
            numbers["universality"][f] = {"decades": at_decades(u, err),
                                          "drift": verdicts(u, args.t_fit, err),
                                          "local_exponents": local_exponents(u)}
        numbers["universality_spread"] = spread(numbers)
    (out / "figures.json").write_text(json.dumps(numbers, indent=1))
    for key in ("kstar", "P"):
        print(f"local exponent d ln y / d ln ln t of {key}: " + ", ".join(
            f"{d['beta_eff']:.3f} (1e{np.log10(d['t']):.0f})" for d in numbers["local_exponents"] if d["y"] == key))
    for d in numbers.get("universality_spread", []):
        print(f"t = {d['t']:<8.0e} robust k* t^(2/5) over {len(d['runs'])} initial spectra: "
              f"{d['min']:.4f} .. {d['max']:.4f}, spread {d['relative_spread']:.2%}")
    for d in numbers["decades"]:
        print(f"t = {d['t']:<10.3g} k* t^(2/5) = {d['kstar_t25']:.5f} +- {d['kstar_t25_err']:.1e}   "
              f"P_mean t^(4/5) = {d['P_mean_t45']:.5f}")
    for key, v in numbers["drift"].items():
        print(f"drift test ({key}): {v['summary'] if isinstance(v, dict) else v}")
    for key, v in fits.items():
        for w in v["windows"]:
            sl = w["fits"].get("shifted_log_power")
            tg = w["fits"].get("theory_gamma")
            print(f"{key} window {w['window'][0]:.0e}..{w['window'][1]:.0e}: best {w['best']}; "
                  + (f"A (ln t + c)^beta: beta = {sl['params']['beta']:.4f} +- {sl['errors']['beta']:.1g} "
                     f"(chi2/dof {sl['chi2'] / max(sl['dof'], 1):.3g}); " if sl else "")
                  + (f"theory law: c = {tg['params']['c']:.3f}, gamma = {tg['params']['gamma']:.4f} "
                     f"(chi2/dof {tg['chi2'] / max(tg['dof'], 1):.3g})" if tg else ""))
        bl = v["beta_limit"]
        if "limit" in bl:
            print(f"{key}: beta of the shifted logarithm by window {['%.4f' % b for b in bl['beta']]}, "
                  f"extrapolated to 1/ln t -> 0: {bl['limit']:.4f} +- {bl['limit_err']:.1g}")


if __name__ == "__main__":
    main()
