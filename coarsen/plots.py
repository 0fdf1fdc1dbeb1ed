"""The figures of a run (``coarsen plot`` and ``Run.plot``), made to be read.

    kstar.png        k* t^(2/5) over the decades that matter, the error band when the file has
                     one, and its residual against the late-time law (or k* against t)
    multiplier.png   -P_mean t_mid^(4/5) likewise
    spectra.png      a_k / a_k* against k / k* (the collapse), linear and log-log
    exponents.png    the local exponents d ln k* / d ln t and d ln(-P_mean) / d ln t_mid, with
                     the naive similarity's -2/5 and -4/5 (and the law's)

The compensations are those of the naive similarity scaling, k* ~ t^(-2/5) and P ~ t^(-4/5),
the same for every exponent n of the constraint C = c0 t^n (docs/model.md part A): a horizontal
line is self-similar coarsening and any slope is drift. ``P_mean`` (the time average of P over
each output interval) is placed at the interval midpoint t_mid, where it equals P to second
order. Each figure carries a title (what it shows, for which run) and a caption (how the range,
the band and the residual were chosen), so a saved PNG reads on its own.

The rules, as functions the tests check by their numbers:

* rows (``compensated_rows``): only rows with a k* (a row whose spectrum has no interior peak,
  a flat start, stores k* = NaN, ``diagnostics.kstar_status``) and after t0 (the t0 row's
  P_mean is the instantaneous P, not an average); NaN rows are dropped, not drawn as gaps.
* x axis (``time_axis``): a run that reaches 100 t_from, with t_from = max(10, 100 t0), is drawn
  against log10(log10 t) from t_from on: by then the start's transient is over (the first peak
  has formed and k* t^(2/5) changes by a few percent per decade), and the late decades, where
  the drift is judged, get the width. A shorter run is drawn against log10 t over all its
  rows after t0: it has no late decades, and its transient is what it shows.
* error band (``error_series``): drawn from the series ``kstar_compensated_error`` (or
  ``kstar_error`` times t^(2/5)) and ``P_mean_compensated_error`` (or ``P_mean_error`` times
  t_mid^(4/5)) when the file has them; none is drawn, and the caption says so, when it has not.
* law (``law_fit``): for n = 0 the late-time law of ``coarsen.science.theory`` (k* t^(2/5) =
  law_kappa(t, c), -P t^(4/5) = law_p(t, c)), its one constant c fitted to the drawn rows by
  ``coarsen.science.drift.fit_laws``; the residual is (y - law) / error in units of the error bar
  when there is one, else y / law - 1. The theory is for n = 0: for other n (or when the fit
  fails) the second panel is k* (or -P_mean) against t on log-log axes with the t^(-2/5)
  (t^(-4/5)) line instead.

Figures are made without pyplot (``matplotlib.figure.Figure``), so nothing depends on a display
or a global backend.
"""

from __future__ import annotations

import math
import os
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

# ``run`` arguments are ``coarsen.Run`` objects (``coarsen.io.reader``, a layer above this
# module, which calls it: the type is named here, not imported)

T_LATE = 10.0
"""The late-time axis starts at t_from = max(T_LATE, START_FACTOR t0)."""
START_FACTOR = 100.0
"""A start at t0 > 0 is left behind by t = START_FACTOR t0."""
LATE_DECADES = 2.0
"""A run is drawn against log10(log10 t) if it reaches 10^LATE_DECADES t_from, else against log10 t."""
EXPONENT = {"kstar": 0.4, "P": 0.8}
"""The naive similarity exponents: k* ~ t^(-2/5), P ~ t^(-4/5)."""
FIT_POINTS = 200
"""At most this many rows (evenly spread over the drawn ones) enter the fit of the law's c."""
SPECTRA_SHOWN = 6
"""Snapshots drawn in spectra.png: log-spaced in time over the drawn range, the last included."""
PEAK_WINDOW = (0.0, 3.0)
"""The k / k* range of the linear spectrum panel."""
LOG_FLOOR = 1e-8
"""Lowest |a_k / a_k*| of the log-log spectrum panel."""
LOG_K_FLOOR = 1e-3
"""Lowest k / k* of the log-log spectrum panel (an early band reaches 1e-7: a flat plateau)."""
EXPONENT_WINDOW = 0.1
"""Half-width (decades of t) of the window of ``local_exponent``."""
ENVELOPE_BINS = 120
"""Log-spaced bins in k / k* of the log-log spectrum panel's envelope."""
CAPTION_CHARS_PER_INCH = 17
"""Caption characters per line per inch of figure width."""

NAMES = {"kstar": ("k* t^(2/5)", "k*", "t"), "P": ("-P_mean t_mid^(4/5)", "-P_mean", "t_mid")}
"""(compensated label, raw label, time label) of each series."""


# -- the numbers ---------------------------------------------------------------------------------

@dataclass
class Axis:
    """The rows drawn and their abscissa (``time_axis``)."""

    mask: np.ndarray
    """Boolean over all rows: the rows drawn."""
    x: np.ndarray
    """The abscissa of the rows drawn: log10(log10 t), or t itself (on a log scale)."""
    loglog: bool
    """True for log10(log10 t)."""
    xscale: str
    """The axis scale to draw ``x`` on: "linear" for log10(log10 t), "log" for t."""
    t_from: float
    """The first time drawn on the late-time axis (max(10, 100 t0)); for log10 t, the first row's."""
    label: str
    rule: str
    """The rule, as a caption sentence."""


def time_axis(t, y, t0: float) -> Axis:
    """The rows of (t, y) to draw and their abscissa: rows after t0 with a finite y, from
    t_from = max(T_LATE, START_FACTOR t0) on against log10(log10 t) if the rows reach
    10^LATE_DECADES t_from, else all of them against t on a log scale (module docstring)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    ok = np.isfinite(y) & np.isfinite(t) & (t > max(t0, 0.0))
    t_from = max(T_LATE, START_FACTOR * t0)
    if ok.any() and t[ok].max() >= t_from * 10.0 ** LATE_DECADES * (1 - 1e-3):
        mask = ok & (t >= t_from * (1 - 1e-3))  # output times are rounded to the step grid
        x = np.log10(np.log10(t[mask]))
        rule = (f"drawn from t = {t_from:g} = max(10, 100 t0), past the start's transient, "
                "against log10(log10 t)")
        return Axis(mask, x, True, "linear", t_from, "log10(log10 t)", rule)
    first = float(t[ok][0]) if ok.any() else math.nan
    rule = (f"every output after t0 against t on a log scale (the run ends before 100 max(10, "
            f"100 t0) = {t_from * 10.0 ** LATE_DECADES:g}: no late decades to draw)")
    return Axis(ok, t[ok], False, "log", first, "t", rule)


def compensated_rows(run, which: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, raw, compensated) along every row: "kstar": (t, k*, k* t^(2/5)); "P": (t_mid,
    -P_mean, -P_mean t_mid^(4/5)). Rows without a k* are NaN in "kstar" (and left so)."""
    comp = run.compensated()
    if which == "kstar":
        t = comp["t"].values
        return t, run.series["kstar"].values, comp["kstar_compensated"].values
    t = comp["t_mid"].values
    return t, -run.series["P_mean"].values, comp["P_mean_compensated"].values


def error_series(run, which: str) -> np.ndarray | None:
    """The absolute error bar of the compensated series along every row, from the file's error
    series (module docstring), or None when the file carries none (or only NaN / zeros)."""
    s = run.series
    t, _, _ = compensated_rows(run, which)
    base = "kstar" if which == "kstar" else "P_mean"
    with np.errstate(invalid="ignore"):
        for name, factor in ((f"{base}_compensated_error", 1.0),
                             (f"{base}_error", t ** EXPONENT[which])):
            if name in s:
                e = np.abs(s[name].values) * factor
                if np.any(np.isfinite(e) & (e > 0)):
                    return e
    return None


@dataclass
class LawFit:
    """The late-time law fitted to a compensated series (``law_fit``)."""

    c: float
    """The law's constant (the memory of the start)."""
    c_error: float
    law: np.ndarray
    """The law at each of the given rows (NaN where it is not defined)."""
    residual: np.ndarray
    """(y - law) / error, or y / law - 1 without an error bar."""
    in_error_bars: bool
    """Whether ``residual`` is in units of the error bar."""


def law_fit(t, y, err, which: str) -> LawFit | None:
    """The law of ``coarsen.science.theory`` for "kstar" (law_kappa) or "P" (law_p), its constant c
    fitted to the rows (t, y) with t > 10 (at most ``FIT_POINTS`` of them, evenly spread), by
    weighted least squares with the error bar ``err`` (or a common relative weight without);
    retried over t >= 1e3 when the law is undefined on the early rows. None when no fit holds.
    The residual is evaluated on every row given."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    key = (t.tobytes(), y.tobytes(), None if err is None else np.asarray(err, float).tobytes(),
           which)
    if key not in _FITS:  # the exponents figure fits the rows the compensated figure fitted
        if len(_FITS) >= 4:
            _FITS.pop(next(iter(_FITS)))
        _FITS[key] = _law_fit(t, y, err, which)
    return _FITS[key]


_FITS: dict = {}
"""The last few ``law_fit`` results, by their arguments' bytes (a fit is deterministic)."""


def _law_fit(t: np.ndarray, y: np.ndarray, err, which: str) -> LawFit | None:
    from coarsen.science import theory
    from coarsen.science.drift import GAMMA, fit_laws

    sigma = np.abs(y) * 1e-3 if err is None else np.asarray(err, float)
    fit = None
    for t_min in (10.0, 1e3):
        m = np.flatnonzero((t > t_min) & np.isfinite(y) & np.isfinite(sigma) & (sigma > 0))
        if m.size < 4:
            continue
        m = m[np.unique(np.linspace(0, m.size - 1, min(m.size, FIT_POINTS)).round().astype(int))]
        fits = fit_laws(t[m], y[m], sigma[m], gamma=GAMMA[which], series=which, laws=("theory",))
        if "theory" in fits:
            fit = fits["theory"]
            break
    if fit is None:
        return None
    c = fit.params["c"]
    with np.errstate(invalid="ignore", divide="ignore"):  # rows at t = 0 have no law
        law = (theory.law_kappa if which == "kstar" else theory.law_p)(t, c)
        residual = (y - law) / err if err is not None else y / law - 1.0
    return LawFit(c, fit.errors["c"], law, residual, err is not None)


def exponent_window(t, half_width: float = EXPONENT_WINDOW) -> float:
    """The half-width (decades) ``local_exponent`` uses on the times t: ``half_width``, or the
    largest step between neighbouring rows if that is wider (so that an interior window always
    holds a row on each side)."""
    lt = np.log10(np.asarray(t, float))
    step = float(np.max(np.diff(lt))) if lt.size >= 2 else 0.0
    return max(half_width, step * (1 + 1e-9))


def local_exponent(t, y, half_width: float = EXPONENT_WINDOW) -> np.ndarray:
    """d ln y / d ln t at each row of (t, y) (t increasing, all t > 0, y > 0, finite): the
    slope of the least-squares line through ln y against ln t over the rows within a window
    centred on the row, ``exponent_window(t, half_width)`` decades to each side (narrowed near
    the ends so that it stays centred). Exact for a power law; for a slowly varying exponent it is the exponent to
    second order in the window's width. NaN where the window holds fewer than 3 rows (the end
    rows). A window, not neighbour differences: the remeshes leave a small saw-tooth from
    output to output in P_mean."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    lt, ly = np.log(t), np.log(y)
    out = np.full(t.shape, np.nan)
    if t.size < 3:
        return out
    w = np.minimum(exponent_window(t, half_width) * math.log(10.0),
                   np.minimum(lt - lt[0], lt[-1] - lt))
    lo = np.searchsorted(lt, lt - w * (1 + 1e-12), side="left")
    hi = np.searchsorted(lt, lt + w * (1 + 1e-12), side="right")
    for i, (a, b) in enumerate(zip(lo, hi)):
        if b - a >= 3:
            x = lt[a:b] - lt[a:b].mean()
            out[i] = float(np.dot(x, ly[a:b] - ly[a:b].mean()) / np.dot(x, x))
    return out


def envelope(x, y, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """(x, max |y|) over ``bins`` log-spaced bins of the positive x (bins without a node left
    out), each at the x of its largest |y|: the upper envelope of an oscillating spectrum."""
    x = np.asarray(x, float)
    y = np.abs(np.asarray(y, float))
    ok = (x > 0) & np.isfinite(x) & np.isfinite(y) & (y > 0)
    x, y = x[ok], y[ok]
    if x.size == 0:
        return x, y
    order = np.argsort(x)
    x, y = x[order], y[order]
    edges = np.geomspace(x[0], x[-1] * (1 + 1e-12), bins + 1)
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
    best = {}
    for i, (b, v) in enumerate(zip(which, y)):
        if b not in best or v > y[best[b]]:
            best[b] = i
    idx = np.array(sorted(best.values()))
    return x[idx], y[idx]


def chosen_spectra(run, count: int = SPECTRA_SHOWN) -> list[int]:
    """Indices of up to ``count`` snapshots with a k* in the range the k* figure draws
    (``time_axis``), log-spaced in t, the last included."""
    t, _, y = compensated_rows(run, "kstar")
    axis = time_axis(t, y, run.config.time.t0)
    times = np.array([float(s["t"]) for s in run.spectra])
    kst = np.array([float(s.attrs["kstar"]) for s in run.spectra])
    lo = axis.t_from if axis.loglog else max(run.config.time.t0, 0.0)
    inside = np.isfinite(kst) & (times >= lo * (1 - 1e-3)) & (times > max(run.config.time.t0, 0.0))
    later = np.flatnonzero(inside)
    if later.size <= count:
        return [int(i) for i in later]
    logt = np.log10(times[later])
    targets = np.linspace(logt[0], logt[-1], count)
    picked = [int(later[np.argmin(np.abs(logt - x))]) for x in targets]
    return sorted(dict.fromkeys(picked))


# -- the drawing ---------------------------------------------------------------------------------

def _figure(width: float, height: float) -> "Figure":
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _run_name(run) -> str:
    c = run.config
    grid = "remeshed" if c.remeshing else "fixed grid"
    name = run.path.name if run.path is not None else "run"
    return f"{name}: n = {c.constraint.n:g}, {grid}, t = {c.time.t0:g} to {run.t:.3g} ({run.status})"


def caption(fig: "Figure", title: str, text: str) -> None:
    """``title`` above the figure, ``text`` (wrapped to the figure's width) below it: a
    constrained-layout figure keeps room for both."""
    width = int(fig.get_figwidth() * CAPTION_CHARS_PER_INCH)
    fig.suptitle(title, fontsize=10)
    fig.supxlabel("\n".join(textwrap.wrap(text, width)), fontsize=7.5, ha="left", x=0.01)


def _decades_to_t(x):
    """log10 t -> t (the secondary axis' forward map; module-level so that a figure pickles)."""
    return 10.0 ** np.asarray(x, float)


def _t_to_decades(d):
    """t -> log10 t (its inverse)."""
    return np.log10(np.maximum(np.asarray(d, float), 1e-300))


def _decade_label(d, _pos):
    return f"1e{d:.0f}"


def _one_two_three_five(v, _pos):
    """A log axis' tick label at 1, 2, 3 and 5 of each decade, none elsewhere."""
    ok = v > 0 and round(v / 10 ** math.floor(math.log10(v) + 1e-9)) in (1, 2, 3, 5)
    return f"{v:g}" if ok else ""


def t_axis(ax, loglog: bool, x_lo: float, x_hi: float):
    """On a log10(log10 t) axis spanning [x_lo, x_hi], a secondary axis on top that reads it
    as t: ticks at t = 1e1, 1e2, 1e3, 1e5, 1e10, 1e20, ... (1-2-3-5 steps in the decade
    number), thinned to 1/12 of the axis apart. Nothing on a log10 t axis (it reads as t)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter

    if not loglog or not x_hi > x_lo:
        return
    top = ax.secondary_xaxis("top", functions=(_decades_to_t, _t_to_decades))
    nice = sorted({m * 10 ** e for e in range(0, 6) for m in (1, 2, 3, 5)})
    kept = []
    for d in nice:
        x = math.log10(d)
        tol = 0.01 * (x_hi - x_lo)  # the last output may fall a step short of its decade
        if x_lo - tol <= x <= x_hi + tol and (not kept or x - math.log10(kept[-1]) >= (x_hi - x_lo) / 12):
            kept.append(d)
    top.xaxis.set_major_locator(FixedLocator(kept))
    top.xaxis.set_major_formatter(FuncFormatter(_decade_label))
    top.set_xlabel("t", fontsize=8, labelpad=1)
    top.tick_params(labelsize=7)


def _frame(ax, y, pad: float = 0.08):
    """Frame the finite values of y (each set of rows drawn), with a margin."""
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if y.size:
        lo, hi = float(y.min()), float(y.max())
        d = (hi - lo) * pad or 0.05 * abs(hi) or 1.0
        ax.set_ylim(lo - d, hi + d)


def _no_rows(ax, what: str):
    ax.text(0.5, 0.5, f"no rows with {what} to draw", transform=ax.transAxes, ha="center")


def _compensated_figure(run, which: str) -> "Figure":
    comp_label, raw_label, t_label = NAMES[which]
    t, raw, y = compensated_rows(run, which)
    err = error_series(run, which)
    axis = time_axis(t, y, run.config.time.t0)
    m = axis.mask
    fit = law_fit(t[m], y[m], None if err is None else err[m], which) \
        if (run.config.constraint.n == 0 and axis.loglog) else None
    fig = _figure(7.5, 6.6)
    top, bottom = fig.subplots(2, 1, height_ratios=(3, 2), sharex=fit is not None or not axis.loglog)
    top.set_xscale(axis.xscale)
    words = []
    if m.any():
        if err is not None:
            top.fill_between(axis.x, y[m] - err[m], y[m] + err[m], color="C0", alpha=0.3, lw=0,
                             label="numerical error bar")
        top.plot(axis.x, y[m], ".-", color="C0", ms=2.5, lw=1, label="run")
        _frame(top, np.concatenate([y[m]] + ([y[m] - err[m], y[m] + err[m]] if err is not None else [])))
    else:
        _no_rows(top, comp_label)
    top.set_ylabel(comp_label)
    if fit is None and axis.loglog:
        top.set_xlabel(axis.label)
    words.append(f"{comp_label} (constant under the naive similarity scaling: a slope is drift); "
                 f"{axis.rule}.")
    words.append("Band: the run file's error series (where narrower than the line, the "
                 "residual panel shows it)." if err is not None else
                 "No error band: the run file carries no error series.")
    n_drop = int(np.count_nonzero(~np.isfinite(y) & (t > max(run.config.time.t0, 0.0))))
    if which == "kstar" and n_drop:
        words.append(f"{n_drop} row(s) without an interior spectral peak (k* = NaN) left out.")
    if fit is not None:
        top.plot(axis.x, fit.law, "k--", lw=1, label=f"late-time law, c = {fit.c:.4g}")
        bottom.axhline(0.0, color="k", lw=0.6)
        if fit.in_error_bars:
            bottom.axhspan(-1.0, 1.0, color="C0", alpha=0.15, lw=0)
        bottom.plot(axis.x, fit.residual, ".-", color="C3", ms=2.5, lw=1)
        bottom.set_ylabel("(run - law) / error bar" if fit.in_error_bars else "run / law - 1")
        bottom.set_xlabel(axis.label)
        top.legend(fontsize=8)
        words.append(f"Dashed: the late-time law of coarsen.science.theory (docs/drift_theory.md), its one "
                     f"constant c = {fit.c:.4g} +- {fit.c_error:.2g} fitted to these rows. Below: "
                     + ("the residual in units of the error bar (shaded: +-1)." if fit.in_error_bars
                        else "the relative residual run / law - 1 (no error bar in the file)."))
    else:
        p = (t > 0) & np.isfinite(raw) & (raw > 0) & (t > max(run.config.time.t0, 0.0))
        if np.count_nonzero(p) >= 2:
            from matplotlib.ticker import FuncFormatter

            bottom.loglog(t[p], raw[p], color="C0", lw=1.2, label=raw_label)
            ref = raw[p][-1] * (t[p] / t[p][-1]) ** -EXPONENT[which]
            bottom.loglog(t[p], ref, "k--", lw=0.8,
                          label=f"t^(-{'2' if which == 'kstar' else '4'}/5) through the last row")
            if raw[p].max() / raw[p].min() < 30:  # under 1.5 decades: label the minor ticks too
                plain = FuncFormatter(_one_two_three_five)
                bottom.yaxis.set_major_formatter(plain)
                bottom.yaxis.set_minor_formatter(plain)
            bottom.legend(fontsize=8)
        else:
            _no_rows(bottom, raw_label)
        bottom.set_xlabel(t_label)
        bottom.set_ylabel(raw_label)
        why = (f"the late-time law of coarsen.science.theory is for n = 0 (this run: n = "
               f"{run.config.constraint.n:g})" if run.config.constraint.n != 0 else
               "the run has no late decades to fit the late-time law to" if not axis.loglog else
               "the late-time law could not be fitted to these rows")
        words.append(f"Below: {raw_label} against {t_label} on log-log axes with the naive "
                     f"similarity slope ({why}).")
    if m.any():
        t_axis(top, axis.loglog, float(axis.x.min()), float(axis.x.max()))
    if which == "P":
        words.append("P_mean is the time average of P over each output interval, placed at its "
                     "midpoint t_mid.")
    title = {"kstar": "Compensated dominant wavenumber k* t^(2/5)",
             "P": "Compensated multiplier -P_mean t_mid^(4/5)"}[which]
    caption(fig, f"{title}: {_run_name(run)}", " ".join(words))
    return fig


def kstar_figure(run) -> "Figure":
    """k* t^(2/5) against log10(log10 t) over the late decades (``time_axis``), with the error
    band and the residual against the late-time law (``law_fit``)."""
    return _compensated_figure(run, "kstar")


def multiplier_figure(run) -> "Figure":
    """-P_mean t_mid^(4/5), as ``kstar_figure``."""
    return _compensated_figure(run, "P")


def exponents_figure(run) -> "Figure":
    """The local exponents d ln k* / d ln t and d ln(-P_mean) / d ln t_mid against the time
    axis of ``time_axis``, with the naive -2/5 and -4/5 and, for n = 0, the law's."""
    from coarsen.science import theory

    fig = _figure(11.0, 4.6)
    axes = fig.subplots(1, 2)
    window, rule = EXPONENT_WINDOW, ""
    for ax, which in zip(axes, ("kstar", "P")):
        comp_label, raw_label, t_label = NAMES[which]
        t, raw, y = compensated_rows(run, which)
        axis = time_axis(t, y, run.config.time.t0)
        m = axis.mask & (raw > 0)
        x = np.log10(np.log10(t[m])) if axis.loglog else t[m]
        ax.set_xscale(axis.xscale)
        beta = local_exponent(t[m], raw[m])
        if m.sum() >= 2:
            window = max(window, exponent_window(t[m]))
        ax.axhline(-EXPONENT[which], color="gray", lw=1,
                   label=f"naive similarity: -{'2' if which == 'kstar' else '4'}/5")
        if m.sum() >= 3:
            ax.plot(x, beta, ".-", color="C0", ms=2.5, lw=1, label="run")
            fit = law_fit(t[m], y[m], None, which) \
                if (run.config.constraint.n == 0 and axis.loglog) else None
            if fit is not None:
                tl = t[m][np.unique(np.linspace(0, m.sum() - 1, min(m.sum(), FIT_POINTS)).round().astype(int))]
                dk, dp = theory.law_local_exponents(tl, fit.c)
                ax.plot(np.log10(np.log10(tl)), -EXPONENT[which] + (dk if which == "kstar" else dp)
                        / np.log(tl), "k--", lw=1, label=f"late-time law (c = {fit.c:.3g})")
            _frame(ax, np.concatenate([beta, [-EXPONENT[which]]]))
        else:
            _no_rows(ax, raw_label)
        ax.set_xlabel(axis.label if axis.loglog else t_label)
        ax.set_ylabel(f"d ln({raw_label}) / d ln {t_label}")
        ax.legend(fontsize=8)
        if m.sum() >= 3:
            t_axis(ax, axis.loglog, float(x.min()), float(x.max()))
        if which == "kstar":
            rule = axis.rule
    text = (f"Local exponents of k* (left) and -P_mean (right): the slope of ln y against ln t "
            f"over +-{window:.3g} decade around each output; {rule}. The naive similarity "
            "solution has -2/5 and -4/5; the drift is the approach to them (like 1/ln t under "
            "the late-time law, dashed, for n = 0).")
    caption(fig, f"Local exponents: {_run_name(run)}", text)
    return fig


def spectra_figure(run) -> "Figure":
    """a_k / a_k* against k / k* of up to SPECTRA_SHOWN snapshots over the drawn range: linear
    around the peak and log-log."""
    from matplotlib import colormaps

    fig = _figure(11.0, 4.6)
    left, right = fig.subplots(1, 2)
    idx = chosen_spectra(run)
    cmap = colormaps["viridis"]
    for j, i in enumerate(idx):
        s = run.spectra[i]
        k, a = s["k"].values, s["a"].values
        peak = a[np.argmax(np.abs(a))]
        x, y = k / s.attrs["kstar"], a / peak
        color = cmap(j / max(len(idx) - 1, 1))
        label = f"t = {float(s['t']):.3g}"
        win = (x >= PEAK_WINDOW[0]) & (x <= PEAK_WINDOW[1])
        left.plot(x[win], y[win], color=color, lw=1, label=label)
        xe, ye = envelope(x, y)
        right.loglog(xe, ye, color=color, lw=1, label=label)
    if not idx:
        left.text(0.5, 0.5, "no snapshot with a k* in this run", transform=left.transAxes, ha="center")
    left.set_xlim(*PEAK_WINDOW)
    left.set_xlabel("k / k*")
    left.set_ylabel("a_k / a_k*")
    left.axhline(0.0, color="k", lw=0.5)
    right.set_ylim(LOG_FLOOR, 2.0)  # the band top's taper reaches 1e-20: not the physics
    if idx:  # below k / k* = 1e-3 the frozen modes' plateau is flat: nothing more to see
        lo, hi = right.get_xlim()
        right.set_xlim(max(lo, LOG_K_FLOOR), hi)
    right.set_xlabel("k / k*")
    right.set_ylabel("|a_k / a_k*|")
    if idx:
        left.legend(fontsize=7)
    t, _, y = compensated_rows(run, "kstar")
    axis = time_axis(t, y, run.config.time.t0)
    text = ("Spectra rescaled by their peak: a_k / a_k* against k / k* at snapshots log-spaced "
            f"in t over the range of kstar.png: {axis.rule}. A self-similar spectrum puts every "
            "curve on one; left: around the peak (linear), right: the whole band on log-log "
            f"axes from k / k* = {LOG_K_FLOOR:g}, as the upper envelope of |a_k / a_k*| (its largest value in each of "
            f"{ENVELOPE_BINS} log-spaced bins of k / k*: the oscillating tail is not drawn "
            "node by node).")
    caption(fig, f"Spectral collapse: {_run_name(run)}", text)
    return fig


FIGURES = {"kstar": kstar_figure, "multiplier": multiplier_figure,
           "spectra": spectra_figure, "exponents": exponents_figure}
"""Name (and PNG file stem) of each figure, and the function that draws it (in this order)."""


def plot_run(run, out: str | Path | None = None,
             dpi: int = 130) -> dict[str, "Figure"]:
    """All figures of ``run`` (a ``Run`` or a ``coarsen.io.plain.FileRun``); with ``out`` (a folder, made if
    missing) also ``out/<name>.png``."""
    figs = {name: make(run) for name, make in FIGURES.items()}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        for name, fig in figs.items():
            fig.savefig(out / f"{name}.png", dpi=dpi)
    return figs


SPLIT = (("spectra", "kstar"), ("multiplier", "exponents"))
"""How ``write_pngs`` shares the figures between a forked process and this one, chosen by
the CPU time each half takes (the spectra figure is the dearest; the exponents figure repeats
the k* law fit that the k* figure made in the other process)."""


def _can_fork() -> bool:
    if not hasattr(os, "fork"):
        return False
    try:
        return len(os.sched_getaffinity(0)) >= 2
    except AttributeError:  # no affinity call on this platform
        return (os.cpu_count() or 1) >= 2


def _save(run, names, out: Path, dpi: int) -> None:
    for name in names:
        FIGURES[name](run).savefig(out / f"{name}.png", dpi=dpi)


def write_pngs(run, out: str | Path, dpi: int = 130,
               jobs: int | None = None) -> list[Path]:
    """Write ``out/<name>.png`` of every figure (``FIGURES``), as ``plot_run(run, out)`` does,
    and return the paths. With ``jobs`` = 2 (default where the process may run on two CPUs
    and can fork) the figures are drawn in two processes at once (``SPLIT``): a forked child
    draws half of them while this process draws the rest, so the drawing, which is most of
    ``coarsen plot``, takes about half the wall time (the CPU time is the same). Each figure is
    drawn by the same code from the same numbers either way: the files are the same bytes.
    A figure that fails in the child raises here, after both are done."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png" for name in FIGURES]
    if jobs is None:
        jobs = 2 if _can_fork() else 1
    if jobs < 2:
        _save(run, FIGURES, out, dpi)
        return paths
    # what both halves need, imported once before the fork (the child shares it)
    import matplotlib.figure  # noqa: F401
    from matplotlib.backends import backend_agg  # noqa: F401

    from coarsen.science import drift, theory  # noqa: F401

    child, own = SPLIT
    r, w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    import warnings

    with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads running (a
        warnings.simplefilter("ignore", DeprecationWarning)  # BLAS pool): the child uses none
        pid = os.fork()
    if pid == 0:  # the child: draw its half, report a failure on the pipe, never return
        code = 1
        try:
            os.close(r)
            _save(run, child, out, dpi)
            code = 0
        except BaseException as exc:  # noqa: BLE001 - everything goes to the parent
            os.write(w, f"{type(exc).__name__}: {exc}".encode()[:4000])
        finally:
            os._exit(code)
    os.close(w)
    try:
        _save(run, own, out, dpi)
    finally:
        with os.fdopen(r, "rb") as pipe:
            message = pipe.read().decode(errors="replace")
        _, status = os.waitpid(pid, 0)
    if status != 0:
        from coarsen.errors import CoarsenError

        raise CoarsenError(f"drawing {', '.join(child)} failed: "
                           f"{message or f'exit status {os.waitstatus_to_exitcode(status)}'}")
    return paths
