"""The asymptotic theory of the drift (docs/drift_theory.md, coarsen/science/theory.py) against the runs.

    python analysis/studies/drift_theory.py --run late.h5 [--universality A.h5 ...] [--kcut A.h5=8 ...]
        [--error-budget B.json] --out DIR

Writes DIR/theory.json and DIR/theory.png and prints the tables:

* per decade: k* t^(2/5) and p = -P_mean t^(4/5) with error bars; the theory's k* t^(2/5) from
  the measured p alone (no parameter: turning-point peak with the first-order drift correction,
  ``theory.kappa_of_p``); the dominant amplitude ln(a_k* / a_0) against the theory's
  amplification Gamma_eff(p); the constant c(t) = Gamma_eff(p) / (2/5) - ln t that the law
  takes constant; the amplitude exponent d ln a_k* / d ln t (theory: 2/5) and the band's share
  of (A2) times t^(2/5) (theory: constant);
* the one-parameter law fitted over the windows of coarsen.science.drift.WINDOWS (chi^2 against the
  error bars) and its local exponents against the measured ones;
* the exact cut-off shift: a run with k_cut = k' against the k_cut = 15 run read at
  t (k'/15)^(5/2) (``--kcut FILE=K``);
* for other starts (``--universality``): the law's constant c fitted per run, and the
  prediction that a start with a low-k amplitude larger by r is the same law with c shifted by
  -(5/2) ln r;
* the spectral shape near k*: the slope of the bath, d ln |a| / d ln k beyond k* (theory -1:
  a_k ~ t^(2/5) F(kappa) with F ~ kappa^(-5/2 mu)), and the width of the peak (theory: shrinks
  like p^(-5/6)).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coarsen.science import theory  # noqa: E402
from coarsen.science.drift import WINDOWS, fit_windows, local_exponents  # noqa: E402
from coarsen.io.runfile import read_series, read_spectra  # noqa: E402


def compensated(path):
    s = read_series(path)
    t = s["t"]
    tm = np.concatenate(([t[0]], 0.5 * (t[:-1] + t[1:])))
    return t, s["kstar"] * t ** 0.4, tm, -s["P_mean"] * tm ** 0.8


def error_bars(budget, t, key):
    if budget is None:
        return np.full(np.shape(t), 2e-4)
    b = json.loads(Path(budget).read_text())
    return np.interp(np.log10(t), np.log10(b["t"]), b[key])


def start_amplitude(path):
    """a_0: the frozen amplitude at k -> 0 of the run's start, read off the band's lowest node
    in the last spectrum (frozen to 1e-4 there, and a smooth start is flat that far down)."""
    return float(abs(read_spectra(path)[-1]["a"][0]))


def per_decade(path, budget):
    t, ks, tm, p = compensated(path)
    spectra = read_spectra(path)
    a0 = start_amplitude(path)
    with h5py.File(path, "r") as f:
        r = f["remesh"]
        rt, share = r["t"][()], r["band_share"][()]
    rows = []
    for m in range(3, int(np.log10(t[-1]) + 1e-6) + 1):
        i = int(np.argmin(np.abs(np.log10(np.maximum(t, 1e-300)) - m)))
        j = int(np.argmin([abs(np.log10(max(s["t"], 1e-300)) - m) for s in spectra]))
        if abs(np.log10(t[i]) - m) > 0.01 or abs(np.log10(spectra[j]["t"]) - m) > 0.01:
            continue
        pm = p[i]  # at the interval midpoint t_mid: compare with kappa at t_mid too
        kap = ks[i]
        amax = float(np.max(np.abs(spectra[j]["a"])))
        q = int(np.argmin(np.abs(np.log(rt) - np.log(t[i]))))
        rows.append({"t": float(t[i]), "kappa": float(kap), "p": float(pm),
                     "kappa_err": float(kap * error_bars(budget, t[i], "kstar")),
                     "p_err": float(pm * error_bars(budget, t[i], "P")),
                     "kappa_theory": float(theory.kappa_of_p(pm)),
                     "ln_amp": float(np.log(amax / a0)),
                     "gamma_eff": float(theory.amplification(pm)),
                     "c": float(theory.amplification(pm) / 0.4 - np.log(tm[i])),
                     "band_share_t25": float(share[q] * rt[q] ** 0.4)})
    for a, b in zip(rows[:-1], rows[1:]):
        b["amp_exponent"] = (b["ln_amp"] - a["ln_amp"]) / (np.log(b["t"]) - np.log(a["t"]))
    return rows


def law_fits(path, budget):
    t, ks, tm, p = compensated(path)
    m = t >= 1e3
    out = {}
    for key, tt, y in (("kstar", t[m], ks[m]), ("P", tm[m], p[m])):
        err = error_bars(budget, tt, key) * y
        rows = fit_windows(tt, y, err, WINDOWS, gamma=0.4 if key == "kstar" else 0.8, series=key)
        out[key] = [{"window": r["window"], "n": r["n"], "best": r.get("best"),
                     "fits": {n: {"params": f.params, "errors": f.errors, "chi2": f.chi2,
                                  "dof": f.n - f.p, "p_value": f.p_value}
                              for n, f in r["fits"].items()}} for r in rows]
    return out


def kcut_shift(base, other, k_cut):
    """Relative difference of k* t^(2/5) and P t^(4/5) of the k_cut run from the k_cut = 15 run
    read at t (k_cut / 15)^(5/2) (exact symmetry: zero to the numerical error)."""
    tb, kb, tmb, pb = compensated(base)
    to, ko, tmo, po = compensated(other)
    shift = (k_cut / 15.0) ** 2.5
    rows = []
    for m in range(2, int(np.log10(to[-1])) + 1):
        i = int(np.argmin(np.abs(np.log10(to) - m)))
        tt = to[i] * shift
        if not tb[0] < tt < tb[-1] or abs(np.log10(to[i]) - m) > 0.01:
            continue
        kref = np.exp(np.interp(np.log(tt), np.log(tb), np.log(kb)))
        pref = np.exp(np.interp(np.log(tmo[i] * shift), np.log(tmb), np.log(pb)))
        rows.append({"t": float(to[i]), "kappa": float(ko[i]), "kappa_from_15": float(kref),
                     "rel": float(ko[i] / kref - 1), "P_rel": float(po[i] / pref - 1),
                     "offset_vs_15_same_t": float(ko[i] / np.exp(np.interp(np.log(to[i]), np.log(tb), np.log(kb))) - 1)})
    return rows


def shape(path, times=(1e4, 1e10, 1e20, 1e30, 1e60, 1e100)):
    """Bath slope d ln|a| / d ln k of the envelope (maxima of |a| per bin) from 1.5 k* to where
    the band's taper begins (0.9 K / taper; NaN when that is less than a factor 1.5 above, as at
    late times when K ~ 3 k*: the bath is then in the out-band), and the relative half-width of
    the peak at each time."""
    import tomllib  # noqa: F401  (the taper ratio is read from the stored config)

    with h5py.File(path, "r") as f:
        r = f["remesh"]
        rt, rK = r["t"][()], r["K"][()]
        taper = json.loads(f.attrs["config"]).get("remesh", {}).get("taper") or 2.0
    out = []
    for s in read_spectra(path):
        if s["t"] <= 0 or not any(abs(np.log10(s["t"]) - np.log10(tt)) < 0.01 for tt in times):
            continue
        k, a = s["k"], np.abs(s["a"])
        i = int(np.argmax(a))
        ks = k[i]
        q = max(0, int(np.searchsorted(rt, s["t"], side="right")) - 1)
        top = min(6.0 * ks, 0.9 * rK[q] / taper)
        edges = np.geomspace(1.5 * ks, top, 9) if top > 2.25 * ks else np.array([])
        xs, ys = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (k >= lo) & (k < hi)
            if sel.any():
                xs.append(np.log(np.sqrt(lo * hi)))
                ys.append(np.log(a[sel].max()))
        slope = float(np.polyfit(xs, ys, 1)[0]) if len(xs) > 3 else float("nan")
        half = a >= 0.5 * a[i]
        lo = i
        while lo > 0 and half[lo - 1]:
            lo -= 1
        hi = i
        while hi < k.size - 1 and half[hi + 1]:
            hi += 1
        p = -s["P"] * s["t"] ** 0.8
        out.append({"t": float(s["t"]), "bath_slope": slope, "half_width": float((k[hi] - k[lo]) / ks),
                    "p": float(p), "p^(-5/6)": float(p ** (-5 / 6))})
    return out


def figure(rows, fits, path_png, run):
    t = np.array([r["t"] for r in rows])
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    x = np.log10(np.log10(t))
    k = np.array([r["kappa"] for r in rows])
    ax[0, 0].errorbar(x, k, yerr=[r["kappa_err"] for r in rows], fmt=".", label="run")
    ax[0, 0].plot(x, [r["kappa_theory"] for r in rows], "-", label="theory from measured p (no parameter)")
    c = fits["kstar"][0]["fits"].get("theory", {}).get("params", {}).get("c")
    if c is not None:
        ax[0, 0].plot(x, theory.law_kappa(t, c), "--", label=f"law, c = {c:.2f} (fit 1e3..)")
    ax[0, 0].set_ylabel("k* t^(2/5)")
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].plot(x, [r["kappa"] / r["kappa_theory"] - 1 for r in rows], ".-")
    ax[0, 1].set_ylabel("run / theory(p) - 1")
    ax[1, 0].plot(x, [r["c"] for r in rows], ".-")
    ax[1, 0].set_ylabel("c(t) = Gamma_eff(p) / (2/5) - ln t")
    ax[1, 1].plot(x[1:], [r.get("amp_exponent", np.nan) for r in rows[1:]], ".-", label="d ln a_k* / d ln t")
    ax[1, 1].axhline(0.4, color="k", lw=0.5)
    ax[1, 1].legend(fontsize=8)
    for a in ax.flat:
        a.set_xlabel("log10(log10 t)")
    fig.suptitle(Path(run).name)
    fig.tight_layout()
    fig.savefig(path_png, dpi=130)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", required=True)
    ap.add_argument("--universality", nargs="*", default=[])
    ap.add_argument("--kcut", nargs="*", default=[], help="FILE=K_CUT")
    ap.add_argument("--error-budget", default=None)
    ap.add_argument("--out", required=True)
    ap.add_argument("--page", default="-", help="also write the tables as this results file "
                    "(docs/results/drift_law.md; default '-': none)")
    a = ap.parse_args()
    from coarsen.io.results_page import ResultsPage

    page = ResultsPage("python analysis/figures/make_figures.py")
    page.note("make_figures.py runs the study's runs (skipping finished ones), then "
              "analysis/studies/drift_theory.py on them with --page docs/results/drift_law.md.")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = per_decade(a.run, a.error_budget)
    fits = law_fits(a.run, a.error_budget)
    res = {"run": a.run, "per_decade": rows, "fits": fits, "shape": shape(a.run),
           "local_exponents": {}, "kcut": {}, "universality": {}}
    t, ks, tm, p = compensated(a.run)
    for key, tt, y in (("kstar", t, ks), ("P", tm, p)):
        m = tt > 1e3
        res["local_exponents"][key] = local_exponents(tt[m], y[m], error_bars(a.error_budget, tt[m], key))
    c_base = fits["kstar"][0]["fits"].get("theory", {}).get("params", {}).get("c")
    a0_base = start_amplitude(a.run)
    for spec in a.kcut:
        f, kc = spec.split("=")
        res["kcut"][f] = kcut_shift(a.run, f, float(kc))
    for f in a.universality:
        fu = law_fits(f, a.error_budget)
        cu = fu["kstar"][0]["fits"].get("theory", {}).get("params", {}).get("c")
        tg = fu["kstar"][0]["fits"].get("theory_gamma", {}).get("params", {})
        r = start_amplitude(f) / a0_base
        res["universality"][f] = {"c": cu, "c_gamma": tg, "a0_ratio": r,
                                  "c_predicted_from_a0": (c_base - 2.5 * np.log(r)) if c_base else None,
                                  "fits": fu}
    figure(rows, fits, out / "theory.png", a.run)
    (out / "theory.json").write_text(json.dumps(res, indent=1, default=float))
    print(" t        k*t^.4    +-      p=-Pt^.8   +-     k*(p) theory  rel     ln(a*/a0) Gamma_eff  c(t)   d ln a*/dln t  share t^.4")
    for r in rows:
        print(f"1e{np.log10(r['t']):<4.0f} {r['kappa']:.5f} {r['kappa_err']:.1e} {r['p']:9.4f} {r['p_err']:.1e} "
              f"{r['kappa_theory']:.5f} {r['kappa'] / r['kappa_theory'] - 1:+.1e}  {r['ln_amp']:8.3f} "
              f"{r['gamma_eff']:8.3f} {r['c']:6.3f}  {r.get('amp_exponent', float('nan')):.4f}  "
              f"{r['band_share_t25']:.4f}")
    for key in ("kstar", "P"):
        for w in fits[key]:
            line = f"{key:5s} window {w['window'][0]:.0e}..{w['window'][1]:.0e} ({w['n']} pts):"
            for n in ("shifted_log_power", "shifted_log", "theory", "theory_gamma", "log_power"):
                fz = w["fits"].get(n)
                if fz:
                    ps = ", ".join(f"{k}={v:.4g}+-{fz['errors'][k]:.1g}" for k, v in fz["params"].items())
                    line += f"  {n}: {ps} chi2/dof={fz['chi2'] / max(fz['dof'], 1):.3g};"
            print(line)
    for f, rr in res["kcut"].items():
        worst = max(abs(x["rel"]) for x in rr) if rr else float("nan")
        print(f"k_cut shift {f}: max |k* t^(2/5) / (15-run at shifted t) - 1| = {worst:.1e}; "
              "offset at the same t: " + ", ".join(f"{x['offset_vs_15_same_t']:+.2%} (1e{np.log10(x['t']):.0f})"
                                                  for x in rr[::max(1, len(rr) // 6)]))
    for f, u in res["universality"].items():
        print(f"universality {f}: c = {u['c']:.3f} (law, gamma = 0; paper run {c_base:.3f}), a0 ratio to the "
              f"paper run {u['a0_ratio']:.4g}, so predicted c {u['c_predicted_from_a0']:.3f}; free "
              f"(c, gamma) = ({u['c_gamma'].get('c', float('nan')):.3f}, {u['c_gamma'].get('gamma', float('nan')):.3f})")
    for s in res["shape"]:
        print(f"shape t = {s['t']:.0e}: bath slope {s['bath_slope']:.3f} (theory -1), peak half-width "
              f"{s['half_width']:.4f} of k*, p^(-5/6) = {s['p^(-5/6)']:.4f}")
    print(f"wrote {out / 'theory.json'}, {out / 'theory.png'}")
    if a.page != "-":
        write_page(page, a, res, c_base)


def write_page(page, a, res, c_base):
    """The tables of ``main`` as the results file ``a.page`` (docs/results/drift_law.md)."""
    name = Path(a.run).name
    page.note(f"The run {name}" + (f", error bars from {Path(a.error_budget).name}" if a.error_budget
                                    else ", error bars a constant 2e-4 relative (no --error-budget)")
              + "; k*(p): the theory's k* t^(2/5) from the measured p alone (no parameter); c(t) = "
              "Gamma_eff(p) / (2/5) - ln t; share: the band's share of (A2) times t^(2/5).")
    page.heading("Per decade")
    page.table(["t", "k* t^(2/5)", "p = -P t^(4/5)", "k*(p) theory", "run / theory - 1",
                "ln(a*/a0)", "Gamma_eff(p)", "c(t)", "d ln a* / d ln t", "share t^(2/5)"],
               [[f"{r['t']:.0e}", f"{r['kappa']:.5f} +- {r['kappa_err']:.1e}",
                 f"{r['p']:.4f} +- {r['p_err']:.1e}", f"{r['kappa_theory']:.5f}",
                 f"{r['kappa'] / r['kappa_theory'] - 1:+.1e}", f"{r['ln_amp']:.3f}",
                 f"{r['gamma_eff']:.3f}", f"{r['c']:.3f}", f"{r.get('amp_exponent', float('nan')):.4f}",
                 f"{r['band_share_t25']:.4f}"] for r in res["per_decade"]])
    le = res["local_exponents"]
    page.heading("Local exponents d ln y / d ln ln t (theory: 2/5 for k* t^(2/5), 4/5 for p)")
    by_t = {}
    for key in ("kstar", "P"):
        for x in le.get(key, []):
            by_t.setdefault(x["t"], {})[key] = f"{x['beta_eff']:.3f} +- {x['err']:.3f}"
    page.table(["t", "k* t^(2/5)", "p"], [[f"{t_:.0e}", v.get("kstar", ""), v.get("P", "")]
                                          for t_, v in sorted(by_t.items())])
    page.heading("Fits over the windows of coarsen.science.drift.WINDOWS")
    rows = []
    for key in ("kstar", "P"):
        for w in res["fits"][key]:
            for n in ("shifted_log_power", "shifted_log", "theory", "theory_gamma", "log_power"):
                fz = w["fits"].get(n)
                if fz:
                    rows.append([key, f"{w['window'][0]:.0e}..{w['window'][1]:.0e}", w["n"], n,
                                 ", ".join(f"{k} = {v:.4g} +- {fz['errors'][k]:.1g}"
                                           for k, v in fz["params"].items()),
                                 f"{fz['chi2'] / max(fz['dof'], 1):.3g}"])
    page.table(["series", "window", "points", "law", "parameters", "chi2/dof"], rows)
    if res["kcut"]:
        page.heading("Other cut-offs: the k_cut = 15 run read at t (k_cut / 15)^(5/2)")
        rows = []
        for f, rr in res["kcut"].items():
            worst = max(abs(x["rel"]) for x in rr) if rr else float("nan")
            rows.append([Path(f).name, f"{worst:.1e}", ", ".join(
                f"{x['offset_vs_15_same_t']:+.2%} (1e{np.log10(x['t']):.0f})"
                for x in rr[::max(1, len(rr) // 6)])])
        page.table(["run", "max rel. difference at the shifted t", "offset at the same t"], rows)
    if res["universality"]:
        page.heading(f"Other starts: the law's constant c (gamma = 0; the paper run's {c_base:.3f}) "
                     "and c predicted from the start's frozen amplitude a_0")
        page.table(["run", "c fitted", "a_0 / a_0 (paper run)", "c predicted", "free (c, gamma)"],
                   [[Path(f).name, f"{u['c']:.3f}", f"{u['a0_ratio']:.4g}",
                     f"{u['c_predicted_from_a0']:.3f}",
                     f"({u['c_gamma'].get('c', float('nan')):.3f}, "
                     f"{u['c_gamma'].get('gamma', float('nan')):.3f})"]
                    for f, u in res["universality"].items()])
    page.heading("Shape of the spectrum")
    page.table(["t", "bath slope (theory -1)", "peak half-width / k*", "p^(-5/6)"],
               [[f"{s['t']:.0e}", f"{s['bath_slope']:.3f}", f"{s['half_width']:.4f}",
                 f"{s['p^(-5/6)']:.4f}"] for s in res["shape"]])
    print("wrote", page.write(a.page))


if __name__ == "__main__":
    main()
