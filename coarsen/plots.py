"""The three figures of a run (``coarsen plot`` and ``Run.plot``), as the source draws them.

    kstar.png        k* t^(2/5) against log10(log10 t) (t > 1) and against t
    multiplier.png   -P_mean t_mid^(4/5) against log10(log10 t_mid) (t_mid > 1) and against t_mid
    spectra.png      a_k / a_k* against k / k*: linear axes around the peak, and log-log axes

The compensations are those of the naive similarity scaling, k* ~ t^(-2/5) and P ~ t^(-4/5),
which are the same for every exponent n of the constraint C = c0 t^n (docs/model.md part A), so
a horizontal line means self-similar coarsening and any slope is drift; an n = 3/2 run gets the
same figures. ``P_mean`` (the time average of P over each output interval) is placed at the
interval midpoint t_mid, where it equals P to second order. Figures are made without pyplot
(``matplotlib.figure.Figure``), so nothing depends on a display or a global backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from coarsen.results import Run

SPECTRA_SHOWN = 6
"""Snapshots drawn in spectra.png: log-spaced in time, always including the last one."""
PEAK_WINDOW = (0.0, 3.0)
"""The k / k* range of the linear spectrum panel."""
LOG_FLOOR = 1e-8
"""Lowest |a_k / a_k*| of the log-log spectrum panel."""


def _figure(ncols: int) -> "Figure":
    from matplotlib.figure import Figure

    return Figure(figsize=(5.0 * ncols, 4.0), layout="constrained")


def _title(run: "Run") -> str:
    c = run.config
    grid = "remeshed" if c.remeshing else "fixed grid"
    return f"n = {c.constraint.n:g}, {grid}, t = {run.config.time.t0:g} to {run.t:.3g} ({run.status})"


def _loglog_axis(ax, t, y, label=None, **style):
    """y against log10(log10 t) for t > 1; a note when the run has no such times."""
    m = t > 1.0
    if np.count_nonzero(m) >= 2:
        ax.plot(np.log10(np.log10(t[m])), y[m], label=label, **style)
    else:
        ax.text(0.5, 0.5, "no outputs after t = 1", transform=ax.transAxes, ha="center")
    ax.set_xlabel("log10(log10 t)")


def _robust_ylim(ax, y):
    """Frame the bulk of y (2nd-98th percentile, widened), not an early transient."""
    y = y[np.isfinite(y)]
    if y.size >= 5:
        lo, hi = np.percentile(y, [2, 98])
        pad = 0.5 * (hi - lo) or 0.05 * abs(hi) or 1.0
        ax.set_ylim(lo - pad, hi + pad)


def kstar_figure(run: "Run") -> "Figure":
    """k* t^(2/5) against log10(log10 t) and against t."""
    comp = run.compensated()
    t = comp["t"].values
    y = comp["kstar_compensated"].values
    fig = _figure(2)
    left, right = fig.subplots(1, 2)
    _loglog_axis(left, t, y, marker=".", ms=3, lw=1)
    left.set_ylabel("k* t^(2/5)")
    late = t > 1.0
    if np.count_nonzero(late) >= 5:
        _robust_ylim(left, y[late])
    p = t > max(run.config.time.t0, 0.0)  # the start: k* of a flat spectrum means nothing
    right.semilogx(t[p], y[p], ".-", ms=3, lw=1)
    right.set_xlabel("t")
    right.set_ylabel("k* t^(2/5)")
    fig.suptitle("compensated dominant wavenumber: " + _title(run), fontsize=10)
    return fig


def multiplier_figure(run: "Run") -> "Figure":
    """-P_mean t_mid^(4/5) against log10(log10 t_mid) and against t_mid."""
    comp = run.compensated()
    tm = comp["t_mid"].values
    y = comp["P_mean_compensated"].values
    fig = _figure(2)
    left, right = fig.subplots(1, 2)
    _loglog_axis(left, tm, y, marker=".", ms=3, lw=1)
    left.set_ylabel("-P_mean t_mid^(4/5)")
    late = tm > 1.0
    if np.count_nonzero(late) >= 5:
        _robust_ylim(left, y[late])
    p = tm > max(run.config.time.t0, 0.0)
    right.semilogx(tm[p], y[p], ".-", ms=3, lw=1)
    _robust_ylim(right, y[p])
    right.set_xlabel("t_mid (midpoint of the output interval)")
    right.set_ylabel("-P_mean t_mid^(4/5)")
    fig.suptitle("compensated multiplier (time average over each output interval): "
                 + _title(run), fontsize=10)
    return fig


def chosen_spectra(run: "Run", count: int = SPECTRA_SHOWN) -> list[int]:
    """Indices of up to ``count`` snapshots after t0, log-spaced in t, the last included."""
    times = np.array([float(s["t"]) for s in run.spectra])
    later = np.flatnonzero(times > max(run.config.time.t0, 0.0))
    if later.size == 0:
        return list(range(len(times)))[-1:]
    if later.size <= count:
        return [int(i) for i in later]
    logt = np.log10(times[later])
    targets = np.linspace(logt[0], logt[-1], count)
    picked = [int(later[np.argmin(np.abs(logt - x))]) for x in targets]
    return sorted(dict.fromkeys(picked))


def spectra_figure(run: "Run") -> "Figure":
    """a_k / a_k* against k / k*: linear around the peak (as the source plots it) and log-log."""
    from matplotlib import colormaps

    fig = _figure(2)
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
        pos = np.abs(y) > 0
        right.loglog(x[pos], np.abs(y[pos]), color=color, lw=1, label=label)
    if not idx:
        left.text(0.5, 0.5, "no spectra in this run", transform=left.transAxes, ha="center")
    left.set_xlim(*PEAK_WINDOW)
    left.set_xlabel("k / k*")
    left.set_ylabel("a_k / a_k*")
    left.axhline(0.0, color="k", lw=0.5)
    right.set_ylim(LOG_FLOOR, 2.0)  # the band top's taper reaches 1e-20: not the physics
    right.set_xlabel("k / k*")
    right.set_ylabel("|a_k / a_k*|")
    if idx:
        left.legend(fontsize=7)
    fig.suptitle("spectra rescaled by k*: " + _title(run), fontsize=10)
    return fig


FIGURES = {"kstar": kstar_figure, "multiplier": multiplier_figure, "spectra": spectra_figure}
"""Name (and PNG file stem) of each figure, and the function that draws it."""


def plot_run(run: "Run", out: str | Path | None = None, dpi: int = 130) -> dict[str, "Figure"]:
    """All figures of ``run``; with ``out`` (a folder, made if missing) also ``out/<name>.png``."""
    figs = {name: make(run) for name, make in FIGURES.items()}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        for name, fig in figs.items():
            fig.savefig(out / f"{name}.png", dpi=dpi)
    return figs
