"""The figures' numbers (coarsen.plots), not their pixels, and the k* of a row without a peak.

* a row whose spectrum has no interior peak (the flat start's t0 row, a peak on a grid edge)
  stores k* = NaN with its reason (series ``kstar_status``); every other row is what it was;
* the x-range rule, NaN rows left out, the error band drawn only from error series, the
  residual against the late-time law, the local exponents: checked on synthetic series whose
  answer is known (a Run made in memory from a record, no run needed).
"""

from __future__ import annotations

import hashlib
import math

import h5py
import numpy as np
import pytest
import xarray as xr

import coarsen
from coarsen import plots
from coarsen.engine import diagnostics, loop
from coarsen.workflow import problem
from coarsen.science import theory
from coarsen.config import parse_config
from coarsen.science.drift import fit_laws
from coarsen.workflow.inspection import _kstar_text
from coarsen.io.runfile import SERIES, RunRecord
from coarsen.io.reader import Run

SMALL = {"grid": {"dk": 0.05, "k_max": 6.0}, "initial": {"kind": "uniform", "k_cut": 6.0},
         "constraint": {"n": 0.0}, "time": {"t0": 0.0, "t_end": 0.5},
         "output": {"first": 0.1, "per_decade": 4, "spectra_per_decade": 4}}


# -- k* of a row without a peak ----------------------------------------------------------------

def _bump(k, k0, width=0.3):
    return np.exp(-((k - k0) / width) ** 2)


def test_kstar_status_of_flat_edge_and_peaked_spectra():
    k = np.arange(1, 101) * 0.05
    flat = np.full(k.size, 0.3)
    assert diagnostics.kstar_status(k, flat) == diagnostics.KSTAR_FLAT
    assert diagnostics.kstar_status(k, np.where(k <= 3.0, 0.3, 0.0)) == diagnostics.KSTAR_FLAT
    assert diagnostics.kstar_status(k, np.zeros(k.size)) == diagnostics.KSTAR_FLAT
    assert diagnostics.kstar_status(k, _bump(k, k[1])) == diagnostics.KSTAR_BOTTOM
    assert diagnostics.kstar_status(k, _bump(k, k[-2])) == diagnostics.KSTAR_TOP
    assert diagnostics.kstar_status(k, -_bump(k, 2.0)) == diagnostics.KSTAR_PEAK  # |a| counts
    # EDGE_NODES from the end is inside, as for peak_inside
    e = diagnostics.EDGE_NODES
    assert diagnostics.kstar_status(k, _bump(k, k[e], 0.02)) == diagnostics.KSTAR_PEAK
    assert diagnostics.kstar_status(k, _bump(k, k[e - 1], 0.02)) == diagnostics.KSTAR_BOTTOM


class _Rows:
    def __init__(self):
        self.rows, self.spectra = [], []

    def on_output(self, state, row, spectrum):
        self.rows.append(row)
        self.spectra.append(state.a.copy())

    def after_output(self, state, index, remeshes):
        pass

    def on_failure(self, state, message):
        pass

    def on_finish(self, state):
        pass


def test_flat_start_row_has_nan_kstar_with_its_reason_and_later_rows_are_the_argmax():
    cfg = parse_config(SMALL)
    state = problem.build_state(cfg)
    keep = _Rows()
    times = np.array([0.0, 0.05, 0.2, 0.5])
    loop.integrate(state, problem.build_constraint(cfg), times, [False] * times.size, handlers=[keep])
    first, *later = keep.rows
    assert math.isnan(first["kstar"]) and math.isnan(first["kstar_robust"])
    assert first["kstar_status"] == diagnostics.KSTAR_FLAT
    assert diagnostics.KSTAR_STATUS[first["kstar_status"]] == "flat_maximum"
    k = state.grid.k
    for row, a in zip(later, keep.spectra[1:]):
        assert row["kstar_status"] == diagnostics.KSTAR_PEAK
        assert row["kstar"] == diagnostics.dominant_wavenumber(k, a)  # what it always was
        assert k[diagnostics.EDGE_NODES] <= row["kstar"] <= k[-1 - diagnostics.EDGE_NODES]


def test_run_file_stores_the_status_with_cf_flags(tmp_path):
    run = coarsen.run(parse_config(SMALL), out=tmp_path / "r.h5", progress=False)
    with h5py.File(tmp_path / "r.h5", "r") as f:
        ds = f["series/kstar_status"]
        assert list(ds.attrs["flag_values"]) == list(range(len(diagnostics.KSTAR_STATUS)))
        assert ds.attrs["flag_meanings"].split() == list(diagnostics.KSTAR_STATUS)
        status, ks = ds[()], f["series/kstar"][()]
    assert status[0] == diagnostics.KSTAR_FLAT and math.isnan(ks[0])
    assert np.all(status[1:] == diagnostics.KSTAR_PEAK) and np.all(np.isfinite(ks[1:]))
    assert math.isnan(run.spectra[0].attrs["kstar"])  # the t0 snapshot: no k* either
    with xr.open_dataset(tmp_path / "r.h5", group="series", engine="h5netcdf") as x:
        assert x["kstar_status"].attrs["flag_meanings"].startswith("interior_peak")
    assert "flat_maximum" in _kstar_text({"kstar": [np.nan], "kstar_status": [1.0]}, 0.0)
    assert "not recorded" in _kstar_text({"kstar": [np.nan]}, 0.0)  # a file from before


def test_drift_fits_leave_nan_rows_out():
    t = np.geomspace(20, 1e20, 40)
    y = 1.7 + 0.01 * np.log10(np.log10(t))
    with_nan = y.copy()
    with_nan[[0, 17]] = np.nan
    keep = np.isfinite(with_nan)
    a = fit_laws(t, with_nan, 1e-3, laws=("constant", "loglog_linear"))
    b = fit_laws(t[keep], y[keep], 1e-3, laws=("constant", "loglog_linear"))
    for name in ("constant", "loglog_linear"):
        assert a[name].params == b[name].params and a[name].n == keep.sum()


# -- the figures' rules ------------------------------------------------------------------------

def test_time_axis_rule():
    t = np.concatenate(([0.0], np.geomspace(0.01, 1e10, 241)))
    y = np.ones_like(t)
    y[0] = np.nan  # the flat start
    y[100] = np.nan  # a row without a peak later on
    ax = plots.time_axis(t, y, 0.0)
    assert ax.loglog and ax.t_from == 10.0 and ax.xscale == "linear"
    expect = (t >= 10 * (1 - 1e-3)) & np.isfinite(y)
    assert np.array_equal(ax.mask, expect) and not ax.mask[100] == (t[100] >= 10)
    assert np.array_equal(ax.x, np.log10(np.log10(t[expect])))
    assert "t = 10 = max(10, 100 t0)" in ax.rule
    # a start at t0 = 100 is left behind from 100 t0 = 1e4
    ax = plots.time_axis(t, np.ones_like(t), 100.0)
    assert ax.t_from == 1e4 and ax.x.min() == pytest.approx(np.log10(4.0), rel=1e-3)
    # an output time rounded a step short of 100 t_from still makes a late-time run
    assert plots.time_axis(np.array([1.0, 10.0, 999.9]), np.ones(3), 0.0).loglog
    # a short run: all rows after t0 against t (log scale)
    short = np.geomspace(0.1, 900.0, 30)
    ax = plots.time_axis(short, np.ones_like(short), 0.1)
    assert not ax.loglog and ax.xscale == "log" and np.array_equal(ax.x, short[1:])


def test_local_exponent_of_known_series():
    t = np.geomspace(10, 1e20, 400)
    power = plots.local_exponent(t, 3.0 * t ** -0.4)
    assert np.isnan(power[[0, -1]]).all()  # no centred window at the end rows
    assert np.allclose(power[1:-1], -0.4, rtol=0, atol=1e-12)
    beta = plots.local_exponent(t, t ** -0.4 * np.log(t) ** 0.16)
    inner = np.isfinite(beta)
    assert inner.sum() == t.size - 2
    # exact -0.4 + 0.16 / ln t, to the window's second order: halving it divides the error by 4
    dense = np.geomspace(10, 1e20, 4000)
    full = (dense > 100) & (dense < 1e18)  # both windows full
    err = [np.max(np.abs(plots.local_exponent(dense, dense ** -0.4 * np.log(dense) ** 0.16, w)[full]
                         - (-0.4 + 0.16 / np.log(dense[full])))) for w in (0.2, 0.1)]
    assert err[1] < 1e-4 and 3.7 < err[0] / err[1] < 4.3
    exact = -0.4 + 0.16 / np.log(t)
    assert np.max(np.abs(beta[inner] - exact[inner])) < 2e-4  # narrowed near the ends
    assert np.all(np.isnan(plots.local_exponent(t[:2], t[:2] ** -0.4)))  # < 3 rows in a window


def test_envelope_is_the_largest_value_per_log_bin():
    x = np.geomspace(0.01, 10, 5000)
    y = np.cos(40 * x) * np.exp(-x)
    xe, ye = plots.envelope(x, y, bins=50)
    edges = np.geomspace(x[0], x[-1] * (1 + 1e-12), 51)
    for xv, yv in zip(xe, ye):
        b = np.searchsorted(edges, xv, side="right") - 1
        inside = (x >= edges[b]) & (x < edges[b + 1])
        assert yv == np.max(np.abs(y[inside]))


# -- the figures of a run whose answer is known ------------------------------------------------

C_TRUE = 5.0


def synthetic_run(t_end=1e30, per_decade=8, n=0.0, t0=0.0, error=None):
    """A Run in memory whose compensated series is the late-time law with c = C_TRUE exactly
    (k* t^(2/5) = law_kappa(t, c), -P_mean t_mid^(4/5) = law_p(t_mid, c)) from t = 10 on,
    a flat start's t0 row (k* = NaN, kstar_status 1) and one later row without a peak."""
    # a remeshed config: a fixed grid to t_end = 1e30 is refused (more steps than a run can take)
    cfg = parse_config({**SMALL, "constraint": {"n": n}, "time": {"t0": t0, "t_end": t_end},
                        "remesh": {}})
    t = np.concatenate(([t0], np.geomspace(0.01 if t0 == 0 else 2 * t0, t_end,
                                           int(per_decade * math.log10(t_end / 0.01)) + 1)))
    t_mid = np.concatenate((t[:1], 0.5 * (t[:-1] + t[1:])))
    kappa = np.where(t >= 5, theory.law_kappa(np.maximum(t, 5), C_TRUE), 1.6)
    p = np.where(t_mid >= 5, theory.law_p(np.maximum(t_mid, 5), C_TRUE), 1.8)
    with np.errstate(divide="ignore"):
        kstar = kappa * t ** -0.4
        P_mean = -p * t_mid ** -0.8
    status = np.zeros(t.size)
    status[0] = 1
    kstar[0] = np.nan
    late_gap = min(int(np.searchsorted(t, 1e12)), t.size - 1)
    status[late_gap] = 1
    kstar[late_gap] = np.nan
    series = {name: np.zeros(t.size) for name in SERIES}
    series.update(t=t, kstar=kstar, kstar_robust=kstar, kstar_status=status, P=P_mean,
                  P_mean=P_mean, n_modes=np.full(t.size, 100.0))
    text = cfg.canonical_json()
    rec = RunRecord(config_json=text, config_hash=hashlib.sha256(text.encode()).hexdigest(),
                    status="finished", series={k: list(v) for k, v in series.items()})
    mid = min(int(np.searchsorted(t, 1e3)), t.size - 2)
    for tt, ks in ((t[mid], float(kstar[mid])), (t[-1], float(kstar[-1]))):
        k = ks * np.linspace(0.05, 6, 120)
        a = _bump(k / ks, 1.0)  # a spectrum with its peak at k*
        rec.spectra.append({"t": tt, "P": -1.0, "kstar": ks, "k": k, "a": a, "v": 0 * a})
    run = Run(rec)
    if error is not None:
        run.series["kstar_compensated_error"] = ("t", error * kappa)
    return run, late_gap


def test_law_fit_recovers_the_constant_and_a_known_residual():
    t = np.geomspace(20, 1e30, 120)
    y = theory.law_kappa(t, C_TRUE)
    err = 1e-3 * y
    exact = plots.law_fit(t, y, err, "kstar")
    assert exact.c == pytest.approx(C_TRUE, abs=1e-6) and exact.in_error_bars
    assert np.max(np.abs(exact.residual)) < 1e-4
    bumped = y.copy()
    bumped[60] += 2.0 * err[60]  # one row two error bars high: the fit hardly moves
    fit = plots.law_fit(t, bumped, err, "kstar")
    assert fit.residual[60] == pytest.approx(2.0, abs=0.05)
    assert np.max(np.abs(np.delete(fit.residual, 60))) < 0.05
    rel = plots.law_fit(t, y * (1 + 3e-3 * (np.arange(t.size) == 60)), None, "kstar")
    assert not rel.in_error_bars and rel.residual[60] == pytest.approx(3e-3, rel=2e-2)
    p = theory.law_p(t, C_TRUE)
    assert plots.law_fit(t, p, None, "P").c == pytest.approx(C_TRUE, abs=1e-6)


def test_kstar_figure_draws_the_late_rows_the_law_and_the_residual_in_error_bars():
    run, gap = synthetic_run(error=2e-4)
    fig = plots.kstar_figure(run)
    top, bottom = fig.axes[:2]
    t = run.series["t"].values
    ks = run.series["kstar"].values * t ** 0.4
    drawn = (t >= 10 * (1 - 1e-3)) & np.isfinite(ks)
    assert not drawn[gap] and not drawn[0]
    line = next(ln for ln in top.lines if ln.get_label() == "run")
    assert np.array_equal(line.get_xdata(), np.log10(np.log10(t[drawn])))
    assert np.array_equal(line.get_ydata(), ks[drawn])
    # the band: y -+ the error series at the drawn rows
    (band,) = top.collections
    verts = band.get_paths()[0].vertices
    e = run.series["kstar_compensated_error"].values[drawn]
    assert verts[:, 1].min() == pytest.approx((ks[drawn] - e).min(), rel=1e-12)
    assert verts[:, 1].max() == pytest.approx((ks[drawn] + e).max(), rel=1e-12)
    # the law: c recovered, drawn where the run is; the residual is (y - law) / error
    law_line = next(ln for ln in top.lines if ln.get_label().startswith("late-time law"))
    res = bottom.lines[-1].get_ydata()
    assert np.allclose(res, (ks[drawn] - law_line.get_ydata()) / e, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(res)) < 1e-2  # the series is the law: residual ~ 0 error bars
    assert bottom.get_ylabel() == "(run - law) / error bar"
    assert "c = 5" in law_line.get_label()
    text = fig.get_supxlabel()
    assert "t = 10 = max(10, 100 t0)" in text and "error series" in text


def test_without_error_series_no_band_and_a_relative_residual():
    run, _ = synthetic_run()
    fig = plots.kstar_figure(run)
    top, bottom = fig.axes[:2]
    assert not top.collections
    assert bottom.get_ylabel() == "run / law - 1"
    assert "No error band" in fig.get_supxlabel()
    m = plots.multiplier_figure(run)
    assert not m.axes[0].collections and m.axes[1].get_ylabel() == "run / law - 1"
    assert np.max(np.abs(m.axes[1].lines[-1].get_ydata())) < 1e-4  # P_mean t_mid^(4/5) is the law


def test_exponents_and_spectra_of_the_synthetic_run():
    run, gap = synthetic_run(t_end=1e12)
    fig = plots.exponents_figure(run)
    left = fig.axes[0]
    line = next(ln for ln in left.lines if ln.get_label() == "run")
    law = next(ln for ln in left.lines if ln.get_label().startswith("late-time law"))
    x = line.get_xdata()
    # the series is the law: its local exponent is the law's, -2/5 + d ln kappa / d ln ln t / ln t
    lx, ly = law.get_xdata(), law.get_ydata()
    inner = np.isfinite(line.get_ydata()) & (x > lx.min() + 0.05) & (x < lx.max() - 0.05)
    assert np.max(np.abs(line.get_ydata()[inner] - np.interp(x[inner], lx, ly))) < 2e-3
    assert [ln.get_ydata()[0] for ln in left.lines if "naive" in ln.get_label()] == [-0.4]
    assert run.series["t"].values[gap] == run.t  # the last row has no k*, nor its snapshot:
    assert plots.chosen_spectra(run) == [0]  # only the one at t = 1e3 is drawn
    s = plots.spectra_figure(run)
    assert len(s.axes[0].lines) == 1 + 1  # the spectrum and the zero line
    run, _ = synthetic_run()
    assert plots.chosen_spectra(run) == [0, 1]


def test_other_n_or_short_run_draws_kstar_against_t_instead_of_a_law():
    run, _ = synthetic_run(t_end=100.0, n=1.5, t0=0.1)
    fig = plots.kstar_figure(run)
    top, bottom = fig.axes[:2]
    assert top.get_xscale() == "log" and bottom.get_xscale() == "log"
    t = run.series["t"].values
    ok = (t > 0.1) & np.isfinite(run.series["kstar"].values)
    assert np.array_equal(top.lines[0].get_xdata(), t[ok])
    assert np.array_equal(bottom.lines[0].get_ydata(), run.series["kstar"].values[ok])
    assert "is for n = 0 (this run: n = 1.5)" in fig.get_supxlabel()
    assert list(plots.FIGURES) == ["kstar", "multiplier", "spectra", "exponents"]


def _drawn(fig):
    """Everything a figure shows, as comparable values: per axes its scales, limits, labels,
    lines (data, style, label), filled bands and texts; the title and caption."""
    out = [fig.get_suptitle(), fig.get_supxlabel()]
    for ax in fig.axes:
        out.append((ax.get_xscale(), ax.get_yscale(), ax.get_xlim(), ax.get_ylim(),
                    ax.get_xlabel(), ax.get_ylabel(), [t.get_text() for t in ax.texts]))
        for ln in ax.lines:
            out.append((ln.get_label(), ln.get_linestyle(), ln.get_color(),
                        np.asarray(ln.get_xdata(), float).tobytes(),
                        np.asarray(ln.get_ydata(), float).tobytes()))
        for c in ax.collections:
            out.append([p.vertices.tobytes() for p in c.get_paths()])
    return out


@pytest.mark.parametrize("kw", [dict(error=2e-4), dict(t_end=1e12), dict(t_end=100.0, n=1.5, t0=0.1)])
def test_file_run_draws_what_the_run_draws(kw):
    # coarsen plot reads the file with numpy alone (coarsen.io.plain.FileRun): every figure shows the
    # same data, labels and captions as the figures of the xarray Run of the same record
    run, _ = synthetic_run(**kw)
    rec = run._record
    if "error" in kw:
        rec.series["kstar_compensated_error"] = list(run.series["kstar_compensated_error"].values)
    from coarsen.io.plain import FileRun

    light = FileRun(rec, path="synthetic.h5")
    run.path = light.path
    for name, make in plots.FIGURES.items():
        assert _drawn(make(light)) == _drawn(make(run)), name
    comp, lc = run.compensated(), light.compensated()
    for key in ("t", "t_mid", "kstar_compensated", "P_mean_compensated"):
        assert np.array_equal(comp[key].values, lc[key].values, equal_nan=True)


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs os.fork")
def test_pngs_drawn_in_two_processes_are_the_bytes_of_one(tmp_path, monkeypatch):
    run, _ = synthetic_run(error=2e-4)
    one = plots.write_pngs(run, tmp_path / "one", jobs=1)
    two = plots.write_pngs(run, tmp_path / "two", jobs=2)
    assert [p.name for p in one] == [f"{n}.png" for n in plots.FIGURES]
    for a, b in zip(one, two):
        assert a.read_bytes() == b.read_bytes(), a.name
    # a figure that fails in the forked half fails the call, naming it, after both halves ended

    def broken(run):
        raise ValueError("no such spectrum")
    monkeypatch.setitem(plots.FIGURES, plots.SPLIT[0][0], broken)
    with pytest.raises(coarsen.CoarsenError, match="no such spectrum"):
        plots.write_pngs(run, tmp_path / "three", jobs=2)
    assert (tmp_path / "three" / f"{plots.SPLIT[1][-1]}.png").exists()  # this process's half
