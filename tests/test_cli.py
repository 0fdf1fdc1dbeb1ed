"""The run command and its input checks: one-line errors before any work, the HDF5 layout."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings, strategies as st

from coarsen.cli import main
from coarsen.config import RunConfig, parse_config
from coarsen.errors import ConfigError, NumericalFailure
from coarsen.io.runfile import SERIES, RunRecord, read_series
from coarsen.io.recorder import RunRecorder
from coarsen.workflow import problem
from coarsen.engine import loop
from coarsen.engine.outputs import output_times
from coarsen.engine.fixed import RattleStepper
SMALL = """
[grid]
kind = "uniform"
dk = 0.05
k_max = 6.0
[initial]
kind = "uniform"
k_cut = 6.0
[constraint]
n = {n}
[time]
t0 = {t0}
t_end = 2.0
[output]
per_decade = 10
spectra_per_decade = 1
"""


def write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_run_writes_the_documented_layout(tmp_path):
    cfg = write(tmp_path, SMALL.format(n=1.5, t0=0.1).replace('k_cut = 6.0', 'k_cut = 6.0\nvelocity = "consistent"'))
    out = tmp_path / "r.h5"
    res = CliRunner().invoke(main, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "finished"
        stored = parse_config(json.loads(f.attrs["config"]))
        assert stored.hash() == f.attrs["config_hash"]
        assert stored.constraint.n == 1.5
        lengths = {name: f["series"][name].shape[0] for name in SERIES}
        assert len(set(lengths.values())) == 1 and lengths["t"] > 10
        t = f["series/t"][()]
        assert np.all(np.diff(t) > 0) and t[0] == pytest.approx(0.1) and t[-1] == pytest.approx(2.0, rel=1e-3)
        assert np.max(f["series/constraint_residual"][()]) <= 1e-12
        snaps = sorted(f["spectra"])
        assert len(snaps) >= 3
        s = f["spectra"][snaps[-1]]
        assert s["k"].shape == s["a"].shape == s["v"].shape
        assert s.attrs["t"] == pytest.approx(t[-1])


def test_t_end_override_and_python_m(tmp_path):
    cfg = write(tmp_path, SMALL.format(n=0.0, t0=0.0))
    out = tmp_path / "r.h5"
    proc = subprocess.run([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out),
                           "--t-end", "0.5"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert read_series(out)["t"][-1] == pytest.approx(0.5, rel=1e-3)


BAD = [
    ("[grid]\nkind='uniform'\ndk=0.05\nk_max=6.0\nbogus=1\n[time]\nt_end=1.0\n", "grid.bogus"),
    ("[grid]\ndk=-0.05\nk_max=6.0\n[time]\nt_end=1.0\n", "grid.dk = -0.05"),
    ("[grid]\ndk=0.0\nk_max=6.0\n[time]\nt_end=1.0\n", "grid.dk = 0.0"),
    ("[grid]\ndk=0.05\nk_max=-1.0\n[time]\nt_end=1.0\n", "grid.k_max = -1.0"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[time]\nt0=2.0\nt_end=1.0\n", "t_end = 1.0"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[constraint]\nn=-0.5\n[time]\nt_end=1.0\n", "constraint.n = -0.5"),
    ("[grid]\ndk=nan\nk_max=6.0\n[time]\nt_end=1.0\n", "grid.dk = nan"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[time]\nt_end=1.0\nh_omega=3.0\n", "time.h_omega = 3.0"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\nkind='file'\nfile='nope.txt'\n[time]\nt_end=1.0\n", "nope.txt"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[constraint]\nn=1.5\n[time]\nt_end=1.0\n", "t0 = 0.0"),
    ("[grid\n", "not valid TOML"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\nkind='random_phase'\nseed=1\n[time]\nt_end=1.0\n[remesh]\n",
     "initial.correlation is required"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\ncorrelation=0.5\n[time]\nt_end=1.0\n",
     "initial.correlation belongs"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\nvelocity='keep'\n[time]\nt_end=1.0\n", "velocity = \"keep\""),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\nkind='continue'\nfile='gone.h5'\n[time]\nt0=1.0\nt_end=2.0\n",
     "gone.h5"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[time]\nt_end=1.0\n[remesh]\nfollow='k*'\n", "remesh.follow"),
    ("[grid]\ndk=0.05\nk_max=6.0\n[initial]\nkind='continue'\nfile='x.h5'\nvelocity='consistent'\n"
     "[time]\nt0=1.0\nt_end=2.0\n", "velocity = 'consistent'"),
]


@pytest.mark.parametrize("text,needle", BAD)
def test_bad_input_is_one_line_names_the_value_and_writes_nothing(tmp_path, text, needle):
    cfg = write(tmp_path, text)
    out = tmp_path / "r.h5"
    proc = subprocess.run([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0] and "Traceback" not in proc.stderr
    assert not out.exists()


def test_missing_config_file(tmp_path):
    res = CliRunner().invoke(main, ["run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "r.h5")])
    assert res.exit_code == 2 and "not found" in res.output


def test_bad_t_end_option(tmp_path):
    cfg = write(tmp_path, SMALL.format(n=0.0, t0=0.0))
    res = CliRunner().invoke(main, ["run", str(cfg), "--out", str(tmp_path / "r.h5"), "--t-end", "nan"])
    assert res.exit_code == 2 and "--t-end = nan" in res.output
    assert not (tmp_path / "r.h5").exists()


def test_numerical_failure_keeps_what_was_written(tmp_path):
    cfg = parse_config({"grid": {"dk": 0.05, "k_max": 6.0}, "time": {"t_end": 1.0}})
    state = problem.build_state(cfg)
    c = problem.build_constraint(cfg)
    times, spec = output_times(0.0, 1.0, 1e-2, 10, 1)

    class Poisoned(RattleStepper):
        calls = 0

        def advance(self, s, n):
            Poisoned.calls += 1
            if Poisoned.calls == 6:
                s.a[0] = np.nan
            super().advance(s, n)

    out = tmp_path / "f.h5"
    recorder = RunRecorder(out, RunRecord(cfg.canonical_json(), cfg.hash()), every=1e9)
    with pytest.raises(NumericalFailure, match="non-finite"):
        loop.integrate(state, c, times, spec, handlers=[recorder], stepper_factory=Poisoned)
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed" and "non-finite" in f.attrs["message"]
        assert f["series/t"].shape[0] == 5  # the outputs before the failure are all there
        # the checkpoint kept is the last good one (taken at the first output)
        assert f["checkpoint"].attrs["next_output"] == 1
        assert np.all(np.isfinite(f["checkpoint/state/a"][()]))


keys = st.sampled_from(["grid", "time", "initial", "constraint", "output", "dk", "k_max", "t_end",
                        "t0", "n", "kind", "seed", "h_omega", "per_decade", "bogus"])
leaf = st.one_of(st.floats(allow_nan=True), st.integers(-5, 10 ** 6), st.text(max_size=5),
                 st.booleans(), st.sampled_from(["uniform", "geometric", "file", "random_phase"]))
tree = st.recursive(leaf, lambda children: st.dictionaries(keys, children, max_size=5), max_leaves=12)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(keys, tree, max_size=5))
def test_config_reader_fuzz_only_valid_configs_or_one_line_errors(data):
    try:
        cfg = parse_config(data)
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("config")
    else:
        assert isinstance(cfg, RunConfig) and cfg.time.t_end > cfg.time.t0
