"""Ensembles over random initial phases (coarsen.workflow.ensemble, ``coarsen ensemble``): a re-run does
nothing, a killed ensemble resumes to the same summary, a dask LocalCluster gives the same
summary, the summary's statistics are those of the run files, the bootstrap interval covers the
true mean at the stated rate, bad input is refused before any work."""

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.cli import main
from coarsen.config import load_config
from coarsen.workflow.ensemble import (QUANTITIES, Ensemble, bootstrap_ci, nominal_times, read_summary,
                              run_ensemble)
from coarsen.io import checkpoint as ckpt
from coarsen.io.runfile import read_series

CONFIG = """
[grid]
dk = 0.05
k_max = 6.0
[initial]
kind = "random_phase"
k_cut = 6.0
seed = 1
correlation = 1.0
[time]
t_end = 4.0
[output]
per_decade = 10
spectra_per_decade = 0
"""
SEEDS = (3, 4, 5)


def make(tmp_path, name):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(CONFIG)
    return cfg, Ensemble(load_config(cfg), SEEDS, tmp_path / f"{name}_ensemble")


def same_summary(a, b):
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        for q in QUANTITIES:
            for key in fa[q]:
                assert np.array_equal(fa[q][key][()], fb[q][key][()]), (q, key)
        assert np.array_equal(fa["t"][()], fb["t"][()])


def mtimes(ens):
    return [os.stat(r.out).st_mtime_ns for r in ens.runs()] + [os.stat(ens.summary_path).st_mtime_ns]


def test_summary_is_the_statistics_of_the_run_files_and_a_rerun_does_nothing(tmp_path):
    cfg, ens = make(tmp_path, "a")
    done, what = run_ensemble(ens, workers=1)
    assert [w for _, w in done] == ["ran"] * 3 and what == "summary written"
    s = read_summary(ens.summary_path)
    assert s["attrs"]["schema"] == "coarsen-ensemble/1" and list(s["seed"]) == list(SEEDS)
    # independently: each run file's k* t^(2/5) at its row nearest each nominal output time
    # t >= 0.1 (earlier, two outputs can fall on one step and share a row)
    t_nom = nominal_times(ens.cfg)
    late = s["t"] >= 0.1
    assert np.array_equal(s["t"], t_nom[t_nom > 0])
    per_seed = []
    for r in ens.runs():
        f = read_series(r.out)
        i = [int(np.argmin(np.abs(f["t"] - tn))) for tn in s["t"][late]]
        assert np.allclose(f["t"][i], s["t"][late], rtol=0, atol=0.01)  # within a step
        per_seed.append(f["kstar"][i] * f["t"][i] ** 0.4)
    per_seed = np.array(per_seed)
    got = s["kstar_t25"]
    assert np.allclose(got["mean"][late], per_seed.mean(axis=0), rtol=1e-12)
    assert np.allclose(got["std"][late], per_seed.std(axis=0, ddof=1), rtol=1e-10)
    assert np.all(got["ci_low"] <= got["mean"]) and np.all(got["mean"] <= got["ci_high"])
    assert np.any(got["ci_high"] > got["ci_low"])
    with h5py.File(ens.summary_path, "r") as f:  # self-describing
        assert f["kstar_t25/mean"].attrs["long_name"] and f["kstar_t25/mean"].attrs["units"] == "1"
        assert f["kstar_t25/values"].dims[1][0].name == "/t"
    before = mtimes(ens)
    done, what = run_ensemble(ens, workers=1)
    assert [w for _, w in done] == ["skipped (finished)"] * 3 and what == "summary up to date"
    assert mtimes(ens) == before


def test_killed_ensemble_resumes_to_the_same_summary(tmp_path):
    cfg, ref = make(tmp_path, "ref")
    run_ensemble(ref, workers=1)
    cfg, ens = make(tmp_path, "killed")
    env = dict(os.environ, **{ckpt.CRASH_HOOK_ENV: "output:7"})
    cmd = [sys.executable, "-m", "coarsen", "ensemble", str(cfg), "--seeds", "3:5", "--workers", "1"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert proc.returncode != 0 and not ens.summary_path.exists()
    with h5py.File(ens.runs()[0].out, "r") as f:
        assert f.attrs["status"] == "running"
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "1 resumed, 2 ran" in proc.stdout
    same_summary(ens.summary_path, ref.summary_path)


def test_dask_local_cluster_gives_the_same_summary(tmp_path):
    from dask import distributed  # a test dependency: missing it must fail, not skip
    cfg, serial = make(tmp_path, "serial")
    run_ensemble(serial, workers=1)
    cfg, ens = make(tmp_path, "dask")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        done, what = run_ensemble(ens, scheduler=cluster.scheduler_address)
    assert [w for _, w in done] == ["ran"] * 3
    same_summary(ens.summary_path, serial.summary_path)


def test_bootstrap_interval_covers_the_true_mean_at_the_stated_rate():
    """1000 synthetic ensembles of n = 32 skewed (lognormal, sigma 0.5) values, fixed seed: the
    95% interval contains the true mean exp(1/8) in 0.95 +- 0.025 of them (binomial sd 0.007,
    plus the method's O(1/n) coverage error, measured 0.937-0.962 for n = 8 ... 64); measured
    0.943. scipy's BCa interval gives 0.92 here, outside the tolerance."""
    rng = np.random.default_rng(12345)
    x = rng.lognormal(0.0, 0.5, size=(32, 1000))
    lo, hi = bootstrap_ci(x)
    cover = np.mean((lo <= np.exp(0.125)) & (np.exp(0.125) <= hi))
    assert abs(cover - 0.95) < 0.025, cover


@pytest.mark.parametrize("seeds, message", [
    ("1", "at least 2 seeds"), ("5:2", "is empty"), ("1:x", "not an integer"), ("1.5,2", "not an integer"),
    ("1,1", "listed twice"), ("-2:3", ">= 0")])
def test_bad_seeds_are_refused_before_any_work(tmp_path, seeds, message):
    cfg, ens = make(tmp_path, "bad")
    res = CliRunner().invoke(main, ["ensemble", str(cfg), "--seeds", seeds])
    assert res.exit_code == 2 and message in res.output and len(res.output.strip().splitlines()) == 1
    assert not ens.out_dir.exists()


def test_non_random_config_is_refused(tmp_path):
    cfg = tmp_path / "u.toml"
    cfg.write_text(CONFIG.replace('kind = "random_phase"', 'kind = "uniform"').replace("seed = 1\n", "")
                   .replace("correlation = 1.0\n", ""))
    res = CliRunner().invoke(main, ["ensemble", str(cfg), "--seeds", "1:4"])
    assert res.exit_code == 2 and "random_phase" in res.output
    res = CliRunner().invoke(main, ["ensemble", str(cfg), "--seeds", "1:4", "--workers", "2",
                                    "--scheduler", "tcp://x:1"])
    assert res.exit_code == 2
