"""The study's figures and their numbers, from run files.

    python analysis/figures/figures.py --coarsening RUN.h5 [--experiment RUN.h5]
        [--universality A.h5 B.h5 ...] [--error-bar 1e-3 | --error-budget FILE] [--t-fit 1e3] --out DIR

Writes DIR/*.png and DIR/figures.json:
  kstar.png         k* t^(2/5) against log10(log10 t) from t = max(10, 100 t0) on (the rule of
                    coarsen.plots.time_axis), its error band and the theory's law
                    (docs/drift_theory.md, fitted), and below the residual against the law in
                    units of the error bar
  multiplier.png    -P_mean t_mid^(4/5) likewise (P_mean: the exact time average of P over each
                    output interval; the instantaneous P carries the stiff modes' oscillation)
  exponents.png     local exponents d ln y / d ln ln t of k* t^(2/5) and -P t^(4/5) with error
                    bars, against the law's (theory: -> 2/5 and 4/5)
  spectra.png       a_k / a_k* against k / k* at the snapshots nearest t = 1e2, 1e4, ..., 1e10,
                    around the peak and (upper envelope) over the whole band
  wavelength.png    2 pi / k* against t for the n = 3/2 run, with the t^(2/5) slope, and
                    compensated by t^(2/5)
  conservation.png  n = 0 energy error and the constraint residual over the run
  universality.png  robust k* t^(2/5) (series kstar_robust) of several runs (different initial
                    spectra) on one plot, argmax k* dotted where it differs
Every figure carries a title and a caption that says what it shows. Rows without a k* (a
spectrum without an interior peak, the flat start's t0 row: series kstar_status) are left out.
P_mean (the time average of P over each output interval) is placed at the interval midpoint.
figures.json holds k* t^(2/5) and P_mean t_mid^(4/5) at each decade (with the error bar), the
drift test's verdict (coarsen.science.drift) for both over t >= --t-fit, the local exponents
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

from coarsen.science import theory  # noqa: E402
from coarsen.science.drift import GAMMA, WINDOWS, beta_limit, drift_test, fit_windows  # noqa: E402
from coarsen.science.drift import local_exponents as windowed_exponents  # noqa: E402
from coarsen.io.runfile import read_series, read_spectra  # noqa: E402
from coarsen.plots import T_LATE, caption, envelope, t_axis, time_axis  # noqa: E402


def _save(fig, path):
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _figure(w, h, *args, **kw):
    """plt.subplots with the constrained layout (room for the title and the caption)."""
    return plt.subplots(*args, figsize=(w, h), layout="constrained", **kw)


def mid_times(s):
    """P_mean is the time average of P over (t_{i-1}, t_i]: it is P at the interval's midpoint
    to second order, so compensated P_mean uses t_mid = (t_{i-1} + t_i)/2."""
    t = s["t"]
    return np.concatenate(([t[0]], 0.5 * (t[:-1] + t[1:])))


class ErrorBars:
    """Relative numerical error of k* t^(2/5) and P t^(4/5) as functions of t: a constant, or a
    budget from the remeshing study (analysis/studies/remesh_study.py budget: at each decade the largest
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

    def caption(self):
        """The error bar in words, for a figure's caption."""
        if self.table is None:
            return f"a constant {self.constant:g} relative"
        return ("the convergence study's per-decade budget (analysis/studies/late_study.py), at least "
                f"{self.floor:g} relative")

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


LAW_FROM = WINDOWS[0][0]
"""The law's constants are fitted from here on (the first window of coarsen.science.drift.WINDOWS)."""


def fig_compensated(s, key, path, rel_err, law=None, t0=0.0, name="run"):
    """k* t^(2/5) (key "kstar") or -P_mean t_mid^(4/5) (key "P") over the late decades
    (``coarsen.plots.time_axis``: from max(10, 100 t0) on log10 log10 t), its error band, the
    theory's law (``law``: (c, gamma), fitted by ``window_fits``) and below the residual
    against the law in units of the error bar. Rows without a k* (NaN) are left out."""
    key_t, tt, y = dict((k, (k, a, b)) for k, a, b in compensated(s))[key]
    axis = time_axis(tt, y, t0)
    m = axis.mask
    label = "k* t^(2/5)" if key == "kstar" else "-P_mean t_mid^(4/5)"
    fig, (ax, bx) = _figure(7.5, 6.6, 2, 1, height_ratios=(3, 2), sharex=True)
    ax.set_xscale(axis.xscale)
    e = rel_err(key, tt[m]) * np.abs(y[m])
    ax.fill_between(axis.x, y[m] - e, y[m] + e, color="C0", alpha=0.3, lw=0, label="error bar")
    ax.plot(axis.x, y[m], ".-", color="C0", ms=2, lw=0.8, label="run")
    words = [f"{label} of {name} (constant under the naive similarity scaling: a slope is drift); "
             f"{axis.rule}. Band: the numerical error bar ({rel_err.caption()})."]
    if law is not None and axis.loglog:
        f = theory.law_kappa if key == "kstar" else theory.law_p
        ly = f(tt[m], *law)
        ax.plot(axis.x, ly, "k--", lw=1, label=f"law: c = {law[0]:.3f}, gamma = {law[1]:.4f}")
        with np.errstate(invalid="ignore"):
            r = (y[m] - ly) / e
        bx.axhspan(-1, 1, color="C0", alpha=0.15, lw=0)
        bx.axhline(0.0, color="k", lw=0.6)
        bx.plot(axis.x, r, ".-", color="C3", ms=2, lw=0.8)
        bx.axvline(np.log10(np.log10(LAW_FROM)), color="gray", ls=":", lw=1)
        bx.set_ylabel("(run - law) / error bar")
        words.append("Dashed: the late-time law of docs/drift_theory.md with its constants c and "
                     "gamma fitted over t >= 1e3 (coarsen.science.drift, theory_gamma; dotted line). Below: "
                     "the residual in units of the error bar (shaded: +-1).")
    else:
        bx.text(0.5, 0.5, "no law fitted (run too short)", transform=bx.transAxes, ha="center")
    ax.set_ylabel(label)
    ax.legend(fontsize=8)
    bx.set_xlabel(axis.label)
    if axis.loglog and m.any():
        t_axis(ax, True, float(axis.x.min()), float(axis.x.max()))
    if key == "P":
        words.append("P_mean is the exact time average of P over each output interval, placed at "
                     "its midpoint (the instantaneous P carries the stiff modes' oscillation).")
    title = "Compensated dominant wavenumber" if key == "kstar" else "Compensated multiplier"
    caption(fig, f"{title} {label}", " ".join(words))
    _save(fig, path)


def fig_exponents(s, rel_err, path, law=None):
    """Local exponents over windows of fixed width in ln ln t, with error bars; the law's."""
    fig, ax = _figure(11, 4.6, 1, 2)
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
        if tx.size >= 2:
            t_axis(a, True, float(np.log10(np.log10(tx[0]))), float(np.log10(np.log10(tx[-1]))))
    caption(fig, "Local exponents of the compensated series",
            "d ln y / d ln ln t of y = k* t^(2/5) (left) and -P_mean t_mid^(4/5) (right), each a "
            "weighted straight-line fit over +-0.1 in ln ln t around each decade from t = 1e3 "
            "(coarsen.science.drift.local_exponents), error bars from the numerical error bar "
            f"({rel_err.caption()}). A law y ~ (ln t)^beta is a horizontal line; the naive "
            "similarity solution has 0 (no drift), the viscous analogue's logarithm 2/5 and 4/5 "
            "(grey). Dashed: the late-time law of docs/drift_theory.md.")
    _save(fig, path)
    return out


def fig_spectra(spectra, path, name="run"):
    """a_k / a_k* against k / k* at the snapshots nearest t = 1e2, 1e4, ..., 1e10 (those with a
    k*): linear around the peak, and the upper envelope on log-log axes."""
    fig, (lx, ax) = _figure(11, 4.6, 1, 2)
    spectra = [s for s in spectra if np.isfinite(s["kstar"]) and s["t"] > 0]
    times = np.array([s["t"] for s in spectra])
    chosen = [int(np.argmin(np.abs(np.log10(times) - d)))
              for d in (2, 4, 6, 8, 10) if times.size and times.max() >= 10.0 ** d * 0.5]
    picked = list(dict.fromkeys(chosen or ([len(spectra) - 1] if spectra else [])))
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(picked):  # the last snapshot if none reach 1e2
        s = spectra[i]
        x, y = s["k"] / s["kstar"], s["a"] / s["a"][np.argmax(np.abs(s["a"]))]
        color = cmap(j / max(len(picked) - 1, 1))
        win = x <= 3.0
        lx.plot(x[win], y[win], color=color, lw=1, label=f"t = {s['t']:.3g}")
        xe, ye = envelope(x, y)
        ax.loglog(xe, ye, color=color, lw=1)
    lx.axhline(0.0, color="k", lw=0.5)
    lx.set_xlim(0, 3)
    lx.set_xlabel("k / k*")
    lx.set_ylabel("a_k / a_k*")
    lx.legend(fontsize=8)
    ax.set_ylim(1e-8, 2)
    ax.set_xlabel("k / k*")
    ax.set_ylabel("|a_k / a_k*| (upper envelope)")
    caption(fig, f"Spectral collapse: {name}",
            "Spectra rescaled by their peak, a_k / a_k* against k / k*, at the snapshots nearest "
            "t = 1e2, 1e4, ..., 1e10. A self-similar spectrum puts every curve on one. Left: around "
            "the peak; right: the whole band on log-log axes as the upper envelope of |a_k / a_k*| "
            "(its largest value in each of 120 log-spaced bins of k / k*), where the bath of frozen "
            "modes below the peak falls as the peak grows.")
    _save(fig, path)


def fig_wavelength(s, path, t0=0.1, name="run"):
    """The n = 3/2 run: 2 pi / k* against t with the t^(2/5) slope, and 2 pi / k* t^(-2/5)
    (the compensated wavelength) against t. Rows without a k* (the flat start) are left out."""
    t = s["t"]
    ok = np.isfinite(s["kstar"]) & (t > t0)
    t, lam = t[ok], 2 * np.pi / s["kstar"][ok]
    fig, (ax, bx) = _figure(11, 4.6, 1, 2)
    ax.loglog(t, lam, label="2 pi / k*")
    ax.loglog(t, lam[-1] * (t / t[-1]) ** 0.4, "k--", lw=0.8, label="t^(2/5) through the last row")
    ax.set_xlabel("t")
    ax.set_ylabel("wavelength 2 pi / k*")
    ax.legend(fontsize=8)
    bx.semilogx(t, lam * t ** -0.4, ".-", ms=2, lw=0.8)
    bx.set_xlabel("t")
    bx.set_ylabel("2 pi / (k* t^(2/5))")
    caption(fig, f"Wavelength of the wrinkles: {name}",
            f"The dominant wavelength 2 pi / k* against t (left, log-log, with the naive "
            f"similarity slope 2/5) and compensated by t^(2/5) (right), every output after t0 = "
            f"{t0:g} (the t0 row, a flat spectrum, has no peak and no k*). A horizontal line on "
            "the right is self-similar growth: the rise over the first half decade is the start's "
            "transient, the slow fall after it the drift.")
    _save(fig, path)


def fig_conservation(s, path, name="run"):
    t = s["t"]
    p = t > t[0]
    fig, ax = _figure(7.5, 5.0)
    ax.loglog(t[p], np.abs(s["energy_balance_residual"][p]) + 1e-300, label="|energy balance| / E0")
    ax.loglog(t[p], s["constraint_residual"][p] + 1e-300, label="constraint residual")
    ax.set_xlabel("t")
    ax.legend()
    caption(fig, f"Conservation: {name}",
            "The energy-balance residual (E - E0 + int (P/2) dC/dt dt) / E0 and the relative "
            "constraint residual |sum w k^2 a^2 - C| / C at every output after t0: what the run "
            "conserves, over the whole run.")
    _save(fig, path)


def robust(s):
    """The series kstar_robust (coarsen.engine.wavenumber: k* made continuous where two lobes trade
    places; k* itself where one lobe dominates), or kstar for a file written before it existed."""
    kr = s.get("kstar_robust")
    if kr is None or not np.all(np.isfinite(kr[s["t"] > 1.0])):
        return s["kstar"]
    return kr


def fig_universality(files, path):
    """Left: the robust k* t^(2/5) of every run (solid; argmax k*, dotted, where it differs);
    right: its relative difference from the first run (the paper set-up) at the same t: a spread
    that shrinks at late times is a drift that forgets the initial spectrum."""
    fig, (ax, bx) = _figure(11, 4.8, 1, 2)
    first = read_series(files[0])
    m0 = late_rows(first, files[0])
    ref_t, ref = first["t"][m0], robust(first)[m0] * first["t"][m0] ** 0.4
    for i, f in enumerate(files):
        s = read_series(f)
        m = late_rows(s, f)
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
    spread_max = max([np.nanmax(np.abs(ln.get_ydata())) for ln in bx.lines[:-1]] or [0.0])  # the runs, not the zero line
    bx.set_ylim(*(np.array([-1, 1]) * min(max(1.2 * spread_max, 1e-3), 0.15)))  # a run that blows up leaves the frame
    bx.set_xlabel("log10(log10 t)")
    bx.set_ylabel(f"robust k* t^(2/5) / ({Path(files[0]).stem}) - 1")
    bx.legend(fontsize=8)
    caption(fig, "Universality: the drift forgets the initial spectrum",
            "Left: the robust k* t^(2/5) (series kstar_robust; argmax k* dotted where it differs) "
            "of runs from different initial spectra, each from t = max(10, 100 t0) on "
            "(coarsen.plots.time_axis), against log10 log10 t. Right: each run's relative "
            f"difference from {Path(files[0]).stem} at the same t: a spread that shrinks at late "
            "times is a drift that forgets its start.")
    _save(fig, path)


def fig_universality_law(files, path, law, rel_err):
    """k* t^(2/5) of every run (to their latest time) with the theory's law over it: gamma from
    the paper run, c fitted to each run over t >= 1e3 (the law's one constant is the memory of
    the start, docs/drift_theory.md section 5); the right panel is each run against its law."""
    from coarsen.science.drift import fit_laws

    c0, g = law
    fig, (ax, bx) = _figure(11, 4.8, 1, 2)
    res = {}
    for i, f in enumerate(files):
        s = read_series(f)
        t = s["t"]
        m = (t >= 1e3) & np.isfinite(s["kstar"])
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
    caption(fig, "Universality of the late-time law",
            f"Left: k* t^(2/5) of every run from t = 1e3 on, with the late-time law of "
            f"docs/drift_theory.md (dashed), gamma = {g:.4f} from the paper run and the one "
            "constant c (the memory of the start) fitted to each run. Right: each run against its "
            "own law, run / law - 1.")
    _save(fig, path)
    return res


def late_rows(s, path):
    """The rows of a run file's series that the figures draw (``coarsen.plots.time_axis`` with
    the run's t0: from max(10, 100 t0) on a run that reaches 100 times that, else every row
    after t0; rows without a k* are left out), and never before t = 10 (log10 log10 t < 0)."""
    return time_axis(s["t"], s["kstar"], t0_of(path)).mask & (s["t"] >= T_LATE * (1 - 1e-3))


def t0_of(path):
    """The start time t0 of a run file's config."""
    import h5py

    with h5py.File(path, "r") as f:
        return float(json.loads(f.attrs["config"])["time"]["t0"])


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
    """Every candidate law (with the theory's) over the windows of coarsen.science.drift.WINDOWS, and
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


def law_of(fits, key="kstar"):
    """(c, gamma) of the theory's law fitted over the first window to k* t^(2/5) (key "kstar")
    or -P_mean t^(4/5) ("P"), or None."""
    try:
        f = fits[key]["windows"][0]["fits"]["theory_gamma"]["params"]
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
                    help="JSON of per-decade relative errors (analysis/studies/remesh_study.py budget)")
    ap.add_argument("--t-fit", type=float, default=1e3, help="fit the drift over t >= this")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    s = read_series(args.coarsening)
    err = ErrorBars(args.error_bar, args.error_budget)
    fits = window_fits(s, err) if s["t"][-1] > 1e5 else {}
    law = law_of(fits)
    name = Path(args.coarsening).name
    t0 = t0_of(args.coarsening)
    fig_compensated(s, "kstar", out / "kstar.png", err, law, t0=t0, name=name)
    fig_compensated(s, "P", out / "multiplier.png", err, law_of(fits, "P"), t0=t0, name=name)
    fig_spectra(read_spectra(args.coarsening), out / "spectra.png", name=name)
    fig_conservation(s, out / "conservation.png", name=name)
    numbers = {"coarsening": args.coarsening, "error_bar": err.describe(),
               "decades": at_decades(s, err),
               "drift": verdicts(s, args.t_fit, err), "windows": fits, "law": law,
               "local_exponents": local_exponents(s),
               "local_exponents_windowed": fig_exponents(s, err, out / "exponents.png", law)}
    if args.experiment:
        e = read_series(args.experiment)
        fig_wavelength(e, out / "wavelength.png", t0=t0_of(args.experiment),
                       name=Path(args.experiment).name)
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
