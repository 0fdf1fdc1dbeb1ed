"""Sweeps: a dask LocalCluster gives the same files as running one by one; reruns do nothing."""

import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.cli import main
from coarsen.errors import ConfigError
from coarsen.io.runfile import read_series, read_spectra
from coarsen.workflow.sweep import load_sweep, run_sweep

BASE = """
[grid]
dk = 0.05
k_max = 8.0
[initial]
kind = "random_phase"
k_cut = 8.0
seed = 1
[time]
t_end = 3.0
[output]
per_decade = 10
"""


def sweep_file(tmp_path, out_dir, extra=""):
    (tmp_path / "base.toml").write_text(BASE)
    p = tmp_path / f"{out_dir}.toml"
    p.write_text(f'base = "base.toml"\nout_dir = "{out_dir}"\n[vary]\n"initial.seed" = [1, 2]\n'
                 f'"constraint.n" = [0.0, 0.5]\n"time.t0" = [1.0]\n{extra}')
    return p


def same_content(a, b):
    sa, sb = read_series(a), read_series(b)
    assert all(np.array_equal(sa[k], sb[k], equal_nan=True) for k in sa)
    for x, y in zip(read_spectra(a), read_spectra(b), strict=True):
        assert np.array_equal(x["a"], y["a"]) and np.array_equal(x["v"], y["v"])


def test_dask_local_cluster_equals_serial_and_reruns_do_nothing(tmp_path):
    from dask import distributed  # a test dependency: missing it must fail, not skip
    serial_runs, _ = load_sweep(sweep_file(tmp_path, "serial"))
    assert len(serial_runs) == 4
    assert [w for _, w in run_sweep(serial_runs, workers=1)] == ["ran"] * 4
    dask_runs, _ = load_sweep(sweep_file(tmp_path, "dask"))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        done = run_sweep(dask_runs, scheduler=cluster.scheduler_address)
        assert [w for _, w in done] == ["ran"] * 4
        for a, b in zip(serial_runs, dask_runs):
            same_content(a.out, b.out)
        mtimes = [__import__("os").stat(r.out).st_mtime_ns for r in dask_runs]
        again = run_sweep(dask_runs, scheduler=cluster.scheduler_address)
        assert [w for _, w in again] == ["skipped (finished)"] * 4
        assert mtimes == [__import__("os").stat(r.out).st_mtime_ns for r in dask_runs]


def test_unfinished_run_is_resumed_by_the_sweep(tmp_path):
    import h5py

    runs, _ = load_sweep(sweep_file(tmp_path, "s"))
    run_sweep(runs[:1], workers=1)
    ref = tmp_path / "ref.h5"
    __import__("shutil").copy(runs[0].out, ref)
    # make the file look like a run killed half-way: take its .prev (an earlier checkpoint)
    prev = runs[0].out + ".prev"
    __import__("os").replace(prev, runs[0].out)
    with h5py.File(runs[0].out, "r") as f:
        assert f.attrs["status"] == "running"
    assert [w for _, w in run_sweep(runs[:1], workers=1)] == ["resumed"]
    same_content(runs[0].out, ref)


def test_sweep_report_carries_each_runs_accuracy_warning_also_when_skipped(tmp_path):
    """A sweep prints, under a run's line, the warnings its file carries (here a fixed grid
    taken past its resolution, coarsen.engine.resolution: the same line as ``coarsen run``'s) and
    counts the warned runs on stderr; a re-run, which skips the finished files, says the same;
    the run on a grid fine enough gets none."""
    from coarsen.workflow.job import file_warnings

    (tmp_path / "flat.toml").write_text(
        '[grid]\nkind = "uniform"\ndk = 0.01\nk_max = 3.0\n[initial]\nkind = "uniform"\nk_cut = 3.0\n'
        '[time]\nt_end = 60.0\n[output]\nper_decade = 10\n')
    p = tmp_path / "grids.toml"
    p.write_text('base = "flat.toml"\nout_dir = "grids"\nworkers = 1\n'
                 '[[run]]\nname = "coarse"\n"grid.dk" = 0.04\n'
                 '[[run]]\nname = "fine"\n"grid.dk" = 0.01\n')
    for attempt in ("ran", "skipped (finished)"):
        res = CliRunner().invoke(main, ["sweep", str(p)])
        assert res.exit_code == 0, res.output
        lines = res.stdout.splitlines()
        coarse = lines.index(next(x for x in lines if x.startswith("coarse ")))
        assert lines[coarse].split()[1:] == attempt.split()
        said = file_warnings(tmp_path / "grids" / "coarse.h5")
        assert len(said) == 1 and "phase step at k* passed 0.3 rad" in said[0]
        assert lines[coarse + 1].split() == ["warning:"] + said[0].split()
        fine = lines.index(next(x for x in lines if x.startswith("fine ")))
        assert fine == len(lines) - 1 or not lines[fine + 1].strip().startswith("warning:")
        assert file_warnings(tmp_path / "grids" / "fine.h5") == []
        assert "1 of 2 runs carry a warning" in res.stderr


def test_bad_sweep_is_refused_before_any_work(tmp_path):
    p = sweep_file(tmp_path, "bad", extra='[[run]]\nname = "x"\n"grid.dk" = -1.0\n')
    with pytest.raises(ConfigError, match=r"run 'x': config: grid.dk = -1.0"):
        load_sweep(p)
    res = CliRunner().invoke(main, ["sweep", str(p)])
    assert res.exit_code == 2 and not (tmp_path / "bad").exists()
    p.write_text('base = "base.toml"\nbogus = 1\n')
    with pytest.raises(ConfigError, match="unknown sweep key 'bogus'"):
        load_sweep(p)


def test_similarity_alpha_sweep_matches_direct_solves_and_reruns_nothing(tmp_path):
    import json

    from coarsen.similarity.solve import solve

    p = tmp_path / "alpha.toml"
    p.write_text('out_dir = "alpha_out"\n[similarity]\nalpha = [0.0, 0.3]\n')
    runs, _ = load_sweep(p)
    assert [w for _, w in run_sweep(runs, workers=2)] == ["ran", "ran"]
    for r in runs:
        got = json.loads(open(r.out).read())
        assert got["xi_m"] == solve(r.alpha).xi_m and got["alpha"] == r.alpha
    assert [w for _, w in run_sweep(runs, workers=1)] == ["skipped (finished)"] * 2
    p.write_text('[similarity]\nalpha = [-1.0]\n')
    with pytest.raises(ConfigError, match="similarity.alpha = -1.0"):
        load_sweep(p)


def test_a_run_another_process_is_writing_is_reported_locked_and_not_touched(tmp_path):
    import os

    from coarsen.errors import RunFileLocked
    from coarsen.io.lock import writer_lock

    runs, _ = load_sweep(sweep_file(tmp_path, "s"))
    os.mkdir(tmp_path / "s")
    with writer_lock(runs[0].out, "a test"):
        with pytest.raises(RunFileLocked, match=f"pid {os.getpid()} on host .* \\(a test\\)"):
            with writer_lock(runs[0].out, "a second writer in the same process"):
                pass
        done = [w for _, w in run_sweep(runs[:2], workers=1)]
        assert done[0].startswith(f"locked: {runs[0].out} is being written by pid {os.getpid()}")
        assert done[1] == "ran"
        assert not os.path.exists(runs[0].out)  # not run twice, nothing written
    assert [w for _, w in run_sweep(runs[:2], workers=1)] == ["ran", "skipped (finished)"]


def test_local_pool_whose_workers_die_is_rebuilt_and_the_runs_resume(tmp_path, monkeypatch):
    """Pool workers are SIGKILLed at the 4th output (of 6) of their session (test hook,
    inherited); the pool breaks (the executor also ends the other worker, wherever it is), is
    rebuilt, and each run resumes from its last checkpoint, never from the start."""
    import h5py

    from coarsen.io import checkpoint as ckpt

    serial, _ = load_sweep(sweep_file(tmp_path, "serial"))
    run_sweep(serial[:2], workers=1)
    p = sweep_file(tmp_path, "pool")
    p.write_text("checkpoint_every = 1e-9\n" + p.read_text())
    runs, _ = load_sweep(p)
    monkeypatch.setenv(ckpt.CRASH_HOOK_ENV, "output:4")
    assert [w for _, w in run_sweep(runs[:2], workers=2)] == ["resumed", "resumed"]
    for a, b in zip(serial[:2], runs[:2]):
        same_content(a.out, b.out)
        with h5py.File(b.out, "r") as f:
            starts = list(f["checkpoint"].attrs["sessions"])
        assert len(starts) >= 2 and starts[0] == 0 and all(np.diff(starts) > 0), starts
