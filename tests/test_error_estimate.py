"""The per-run error estimate (coarsen.workflow.error_estimate): its series are in the run file, labelled,
survive a kill anywhere (in the run or in a refined run) and a resume bit for bit, and on a
small fixed grid they bound the true error against a much finer reference."""

import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import coarsen
from coarsen.workflow.error_estimate import ERROR_SERIES, ErrorEstimate, _on_times, interval_means, sidecar
from coarsen.io import checkpoint as ckpt
from coarsen.io import runfile
from coarsen.io.runfile import read_series

BAND = """
[grid]
kind = "uniform"
dk = 0.01
k_max = 3.0
[initial]
kind = "uniform"
k_cut = 3.0
[time]
t_end = 20.0
h_omega = 0.35
[output]
per_decade = 10
spectra_per_decade = 1
[remesh]
"""


def cmd(*args, env=None):
    full = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    full.update(env or {})
    return subprocess.run([sys.executable, "-m", "coarsen", *args], capture_output=True,
                          text=True, env=full)


@pytest.mark.slow
def test_series_labelled_and_a_run_killed_twice_resumes_bit_for_bit(tmp_path):
    """A remeshed run with --error-estimate killed in the run, resumed and killed again in its
    first refined run, then resumed, equals the uninterrupted estimated run bit for bit: every
    series (the *_error ones included), spectra and the refined run files' series."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(BAND)
    ref = tmp_path / "ref.h5"
    proc = cmd("run", str(cfg), "--out", str(ref), "--error-estimate", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    s_ref = read_series(ref)
    n_rows = len(s_ref["t"])
    out = tmp_path / "run.h5"
    proc = cmd("run", str(cfg), "--out", str(out), "--error-estimate", "--checkpoint-every",
               "1e-9", env={ckpt.CRASH_HOOK_ENV: "output:7"})
    assert proc.returncode == -signal.SIGKILL
    # the resumed run writes fewer than n_rows - 3 rows, its first refined run more: the kill
    # lands in that refined run
    proc = cmd("resume", str(out), "--checkpoint-every", "1e-9",
               env={ckpt.CRASH_HOOK_ENV: f"output:{n_rows - 3}"})
    assert proc.returncode == -signal.SIGKILL
    rec, _, _ = runfile.load_latest(out)
    assert rec.status == "finished" and rec.error_estimate
    assert not any(n in rec.series for n in ERROR_SERIES)
    est = ErrorEstimate.from_json(coarsen.load_config(cfg), rec.error_estimate)
    first = sidecar(out, est.refinements[0])
    assert runfile.load_latest(first)[0].status == "running"
    assert "error est. pending" in cmd("inspect", str(out)).stdout
    proc = cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    s = read_series(out)
    assert set(ERROR_SERIES) <= set(s) and s.keys() == s_ref.keys()
    for name in s:
        assert np.array_equal(s[name], s_ref[name], equal_nan=True), name
    for r in est.refinements:
        a, b = read_series(sidecar(out, r)), read_series(sidecar(ref, r))
        for name in a:
            assert np.array_equal(a[name], b[name], equal_nan=True), (r.name, name)
    with h5py.File(out, "r") as f:
        for name in ERROR_SERIES:
            attrs = f["series"][name].attrs
            assert attrs["units"] == "1" and "error estimate" in attrs["long_name"]
    run = coarsen.open_run(out)
    assert run.series["kstar_compensated_error"].attrs["long_name"].startswith("error estimate")
    t = s["t"]
    late = t > 1
    assert np.all(s["kstar_error"][late] > 0)  # refinements that change nothing would be a bug
    np.testing.assert_allclose(s["kstar_compensated_error"], s["kstar_error"] * t ** 0.4,
                               rtol=1e-12)
    text = cmd("inspect", str(out)).stdout
    assert "error est. (from step/2, spacing/2" in text


def test_fixed_grid_estimate_bounds_the_true_error():
    """A coarse fixed grid (dk = 0.05, h omega = 0.35) against dk/8, h/8: the estimate of k* and
    of P_mean is at least the true error at >= 80% of the outputs from t = 0.1 to 30 and at most
    10x it at >= 80% (without the Richardson factors, plain differences, k* is covered at about
    half of them)."""
    base = {"grid": {"kind": "uniform", "dk": 0.05, "k_max": 3.0},
            "initial": {"kind": "uniform", "k_cut": 3.0},
            "time": {"t_end": 30.0, "h_omega": 0.35},
            "output": {"per_decade": 10, "spectra_per_decade": 0}}
    run = coarsen.run(base, error_estimate=True, progress=False)
    fine = coarsen.run(coarsen.load_config(base, **{"grid.dk": 0.05 / 8, "time.h_omega": 0.35 / 8}),
                       progress=False)
    t = run.series.t.values
    m = t >= 0.1
    fs = {k: fine.series[k].values for k in ("t", "P", "P_mean", "P_integral")}
    for q in ("kstar", "P_mean"):
        ref = (interval_means(t, fs["t"], fs) if q == "P_mean"
               else _on_times(t, fine.series.t.values, fine.series[q].values))
        true = np.abs(run.series[q].values - ref)[m]
        ratio = run.series[f"{q}_error"].values[m] / true
        assert np.mean(ratio >= 1) >= 0.8, (q, np.round(ratio, 2))
        assert np.mean(ratio <= 10) >= 0.8, (q, np.round(ratio, 2))


def test_p_mean_differences_over_common_intervals_show_the_steps_order():
    """P_mean of runs with steps h, h/2, h/4 read over the h run's row intervals
    (``interval_means``: rows of different steps lie up to half a step apart) converges like
    RATTLE, second order: the median over the rows t >= 1 of |d(h, h/2) / d(h/2, h/4)| is
    2^2 within 2^(+-0.4). Interpolating each run's P_mean series to the h run's row times
    instead, as a k* series is read, leaves the intervals' offsets in the differences and the
    ratio near 2.5."""
    base = {"grid": {"kind": "uniform", "dk": 0.05, "k_max": 3.0},
            "initial": {"kind": "uniform", "k_cut": 3.0},
            "time": {"t_end": 30.0, "h_omega": 0.35},
            "output": {"per_decade": 10, "spectra_per_decade": 0}}
    series = []
    for j in range(3):
        run = coarsen.run(coarsen.load_config(base, **{"time.h_omega": 0.35 / 2 ** j}),
                          progress=False)
        series.append({k: run.series[k].values for k in ("t", "P", "P_mean", "P_integral")})
    t = series[0]["t"]
    m = t >= 1
    apart = np.abs(t[m][:, None] - series[1]["t"][None, :]).min(axis=1)
    assert apart.max() > 1e-3  # the rows do lie apart
    v = [interval_means(t, s["t"], s)[m] for s in series]
    ratio = np.median(np.abs((v[0] - v[1]) / (v[1] - v[2])))
    assert 2 ** 1.6 <= ratio <= 2 ** 2.4, ratio


def test_band_step_orders_are_the_ones_the_estimate_uses():
    """The default band (trigonometric step) with steps h, h/2, h/4 on a small n = 2 start with
    consistent velocity: the median over the rows t >= 1 of |d(h, h/2) / d(h/2, h/4)| is 2^p
    within 2^(+-0.5), p = 2 for k* and p = 1 for P_mean (read over common intervals: the step
    integrates P from its velocity multiplier alone), and p is the order the "step/2"
    refinement declares for each quantity."""
    from coarsen.workflow.error_estimate import refinements

    base = {"grid": {"kind": "uniform", "dk": 0.01, "k_max": 3.0},
            "initial": {"kind": "uniform", "k_cut": 3.0, "velocity": "consistent"},
            "constraint": {"n": 2.0},
            "time": {"t0": 0.1, "t_end": 20.0, "h_omega": 0.35},
            "output": {"first": 0.1, "per_decade": 10, "spectra_per_decade": 0}, "remesh": {}}
    series = []
    for j in range(3):
        cfg = coarsen.load_config(base, **{"time.h_omega": 0.35 / 2 ** j,
                                           "remesh.early_h_omega": 0.1 / 2 ** j})
        run = coarsen.run(cfg, progress=False)
        series.append({k: run.series[k].values for k in ("t", "P", "P_mean", "P_integral",
                                                          "kstar")})
    step = next(r for r in refinements(coarsen.load_config(base)) if r.name == "step/2")
    t = series[0]["t"]
    m = t >= 1
    for q, p in (("kstar", 2), ("P_mean", 1)):
        v = [(interval_means(t, s["t"], s) if q == "P_mean"
              else _on_times(t, s["t"], s["kstar"]))[m] for s in series]
        ratio = np.median(np.abs((v[0] - v[1]) / (v[1] - v[2])))
        assert 2 ** (p - 0.5) <= ratio <= 2 ** (p + 0.5), (q, ratio)
        assert dict(step.orders).get(q, step.order) == p, q


def test_a_file_without_an_estimate_has_no_error_series(tmp_path):
    """Old files (and runs without --error-estimate) open as before: no *_error series, no
    error_estimate attribute, nothing pending."""
    fixture = os.path.join(os.path.dirname(__file__), "data")
    files = sorted(f for f in os.listdir(fixture) if f.endswith(".h5"))
    assert files
    for name in files:
        rec, _, _ = runfile.load_latest(os.path.join(fixture, name))
        assert rec.error_estimate == "" and not set(ERROR_SERIES) & set(rec.series)
    assert runfile.ERROR_SERIES == ERROR_SERIES


def test_ensemble_summary_separates_seed_spread_from_numerical_error(tmp_path):
    """An ensemble with error estimates: each quantity's numerical_error is the mean over seeds
    of the seeds' own *_error series (compensated like the values), numerical_error_max their
    largest, beside the std over seeds; a sweep file's error_estimate key is what carries it
    (the ensemble's runs are a sweep's)."""
    from coarsen.workflow.ensemble import Ensemble, error_line, read_summary, run_ensemble
    from coarsen.workflow.sweep import load_sweep

    cfg = coarsen.load_config({"grid": {"dk": 0.05, "k_max": 4.0},
                               "initial": {"kind": "random_phase", "k_cut": 4.0, "seed": 1,
                                           "correlation": 1.0},
                               "time": {"t_end": 3.0},
                               "output": {"per_decade": 10, "spectra_per_decade": 0}})
    ens = Ensemble(cfg, (3, 4), tmp_path / "ens", error_estimate=True)
    done, _ = run_ensemble(ens, workers=1)
    assert [w for _, w in done] == ["ran", "ran"]
    s = read_summary(ens.summary_path)
    got = s["kstar_t25"]
    per_seed = []
    for r in ens.runs():
        f = read_series(r.out)
        i = [int(np.argmin(np.abs(f["t"] - tn))) for tn in s["t"]]
        per_seed.append(f["kstar_error"][i] * f["t"][i] ** 0.4)
    per_seed = np.array(per_seed)
    late = s["t"] >= 0.1
    np.testing.assert_allclose(got["numerical_error"][late], per_seed.mean(axis=0)[late], rtol=1e-12)
    np.testing.assert_allclose(got["numerical_error_max"][late], per_seed.max(axis=0)[late],
                               rtol=1e-12)
    assert np.all(got["numerical_error"][late] > 0) and np.all(got["std"][late] > 0)
    assert "numerical error" in error_line(ens.summary_path)
    sweep = tmp_path / "s.toml"
    sweep.write_text('base = "b.toml"\nerror_estimate = true\n[vary]\n"time.t_end" = [1.0]\n')
    (tmp_path / "b.toml").write_text('[grid]\ndk = 0.1\n[time]\nt_end = 1.0\n')
    runs, _ = load_sweep(sweep)
    assert runs[0].error_estimate
    sweep.write_text('base = "b.toml"\nerror_estimate = "yes"\n')
    try:
        load_sweep(sweep)
    except coarsen.ConfigError as exc:
        assert "error_estimate" in str(exc)
    else:
        raise AssertionError("a non-boolean error_estimate was accepted")


def test_default_early_step_keeps_a_flat_start_within_1e4_of_brute_force():
    """A flat start at rest (k_cut = 3, n = 0) on the study's band (trigonometric step at
    h omega 0.35, with the default early step) is within 1e-4 (relative) of a converged fixed
    grid in k* at t = 1 .. 30; the reference's own estimate (dk/2, h/2) is below a quarter of
that, 2.5e-5. Without
    the early step (early_until = 0) the same band is further off than 1e-4."""
    start = {"initial": {"kind": "uniform", "k_cut": 3.0},
             "time": {"t_end": 30.0, "h_omega": 0.35},
             "output": {"per_decade": 10, "spectra_per_decade": 0}}
    band = {}  # the default band (the study's: trigonometric step, kappa_top 17.5, ...)
    brute = coarsen.run({**start, "grid": {"kind": "uniform", "dk": 2.5e-4, "k_max": 3.0},
                         "time": {"t_end": 30.0, "h_omega": 0.05}},
                        error_estimate=True, progress=False)
    runs = {until: coarsen.run({**start, "grid": {"kind": "uniform", "dk": 0.0025, "k_max": 3.0},
                                "remesh": {**band, **({} if until is None else
                                                      {"early_until": until})}},
                                progress=False)
            for until in (None, 0.0)}
    tb, kb = brute.series.t.values, brute.series.kstar.values
    check = (1.0, 3.0, 10.0, 30.0)
    for T in check:
        i = int(np.argmin(np.abs(tb - T)))
        assert brute.series.kstar_error.values[i] / kb[i] < 2.5e-5, (T, brute.series.kstar_error.values[i])
    off = {}
    for until, run in runs.items():
        k = _on_times(tb, run.series.t.values, run.series.kstar.values)
        off[until] = [abs(k[i] / kb[i] - 1) for i in (int(np.argmin(np.abs(tb - T))) for T in check)]
    assert max(off[None]) < 1e-4, off
    assert max(off[0.0]) > 1e-4, off


def test_an_estimate_added_to_a_finished_run_is_the_one_made_with_it(tmp_path):
    """coarsen.resume(path, error_estimate=True) on a finished run without an estimate gives
    the same *_error series as the run made with --error-estimate."""
    base = {"grid": {"kind": "uniform", "dk": 0.1, "k_max": 3.0},
            "initial": {"kind": "uniform", "k_cut": 3.0}, "time": {"t_end": 3.0},
            "output": {"per_decade": 10, "spectra_per_decade": 0}}
    with_it = coarsen.run(base, out=tmp_path / "a.h5", error_estimate=True, progress=False)
    coarsen.run(base, out=tmp_path / "b.h5", progress=False)
    assert "kstar_error" not in coarsen.open_run(tmp_path / "b.h5").series
    added = coarsen.resume(tmp_path / "b.h5", error_estimate=True)
    for name in ERROR_SERIES:
        assert np.array_equal(added.series[name].values, with_it.series[name].values, equal_nan=True), name
