"""Checkpoints and resume: a run killed at any moment and resumed equals the uninterrupted run
bit for bit; damaged files are detected and the previous checkpoint used; changed configs are
refused."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from coarsen.cli import main
from conftest import band_run
from coarsen.io import checkpoint as ckpt
from coarsen.io.runfile import read_series, read_spectra

CONFIG = """
[grid]
kind = "uniform"
dk = {dk}
k_max = 15.0
[initial]
kind = "uniform"
[constraint]
n = 1.5
[time]
t0 = 0.1
t_end = {t_end}
[output]
per_decade = 20
spectra_per_decade = 4
"""


NUMBA_ENV = {}  # the numba cache of this module's reference run (set by ``reference``)


def coarsen_cmd(*args, env=None):
    full_env = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    full_env.update(NUMBA_ENV)
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "coarsen", *args], capture_output=True,
                          text=True, env=full_env)


def assert_same_run(a, b):
    sa, sb = read_series(a), read_series(b)
    assert sa.keys() == sb.keys()
    for name in sa:
        assert np.array_equal(sa[name], sb[name], equal_nan=True), name
    pa, pb = read_spectra(a), read_spectra(b)
    assert len(pa) == len(pb)
    for x, y in zip(pa, pb):
        assert x["t"] == y["t"]
        for key in ("k", "a", "v"):
            assert np.array_equal(x[key], y[key])
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert fa.attrs["status"] == fb.attrs["status"] == "finished"


def make_reference(tmp_path_factory):
    """The uninterrupted run, made by a process that starts on an empty numba cache (as on the
    first run after an install: a child process compiles the kernels, this one loads them); the
    runs it is compared with load the cache it left. Numba's cached object code can differ from
    code compiled and run in one process, which is why no engine process runs code it compiled
    itself (coarsen.engine.kernels.compiled).
    The ``reference`` fixture (conftest.py, one per test session) returns (config, file)."""
    d = tmp_path_factory.mktemp("ref")
    cfg = d / "c.toml"
    cfg.write_text(CONFIG.format(dk=0.01, t_end=10.0))
    out = d / "ref.h5"
    cache = d / "numba_cache"
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), env={"NUMBA_CACHE_DIR": str(cache)})
    assert proc.returncode == 0, proc.stderr
    assert any(cache.rglob("*.nbi"))  # the callees were cached by the reference run
    NUMBA_ENV["NUMBA_CACHE_DIR"] = str(cache)  # every later run of this module loads them
    return cfg, out


@pytest.mark.parametrize("hook", ["output:7", "output:25", "checkpoint:3", "checkpoint:8"])
def test_kill_then_resume_is_bit_for_bit(tmp_path, reference, hook):
    cfg, ref = reference
    out = tmp_path / "run.h5"
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), "--checkpoint-every", "1e-9",
                       env={ckpt.CRASH_HOOK_ENV: hook})
    assert proc.returncode == -signal.SIGKILL
    with h5py.File(out, "r") as f:  # plain h5py reads the file of a killed run
        assert f.attrs["status"] == "running"
    proc = coarsen_cmd("resume", str(out), "--checkpoint-every", "1e-9")
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0 and "already finished" in proc.stdout


def _start_run(cfg, out):
    """A ``coarsen run`` process and the time its run file appeared (its start-up, imports and
    loading the kernels, comes before that and is not part of the run)."""
    p = subprocess.Popen([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out),
                          "--checkpoint-every", "0.05"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    while not out.exists() and p.poll() is None:
        time.sleep(0.005)
    return p, time.perf_counter()


def test_sigkill_at_a_random_moment_then_resume(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.format(dk=0.005, t_end=60.0))
    ref = tmp_path / "ref.h5"
    p, t0 = _start_run(cfg, ref)
    assert p.wait() == 0
    wall = time.perf_counter() - t0  # from the first checkpoint to the end
    out = tmp_path / "run.h5"
    rng = np.random.default_rng(int(time.time()))
    delay = rng.uniform(0.1, 0.9) * wall
    p, _ = _start_run(cfg, out)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()
    if p.returncode == 0:
        pytest.skip("the run finished before the kill (machine faster than measured)")
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)


def _make_two_checkpoints(tmp_path, reference):
    cfg, ref = reference
    out = tmp_path / "run.h5"
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), "--checkpoint-every", "1e-9",
                       env={ckpt.CRASH_HOOK_ENV: "output:20"})
    assert proc.returncode == -signal.SIGKILL
    assert ckpt.verify(out) == ckpt.verify(ckpt.prev_path(out)) + 1
    return out, ref


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_damaged_checkpoint_is_detected_and_the_previous_used(tmp_path, reference, damage):
    out, ref = _make_two_checkpoints(tmp_path, reference)
    data = bytearray(out.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:  # flip a byte inside the last dataset written: the checkpoint's velocities
        with h5py.File(out, "r") as f:
            offset = f["checkpoint/state/v"].id.get_offset()
        data[offset + 17] ^= 0x10
    out.write_bytes(bytes(data))
    with pytest.raises(ckpt.CorruptFile):
        ckpt.verify(out)
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and "damaged" in proc.stderr
    assert_same_run(out, ref)
    assert out.with_name(out.name + ".damaged").exists()  # kept for the user, not deleted


def test_resume_with_a_changed_config_is_refused(tmp_path, reference):
    out, _ = _make_two_checkpoints(tmp_path, reference)
    changed = tmp_path / "changed.toml"
    changed.write_text(CONFIG.format(dk=0.02, t_end=10.0))
    before = out.read_bytes()
    proc = coarsen_cmd("resume", str(out), "--config", str(changed))
    assert proc.returncode == 2
    assert "grid.dk: 0.01 in the run, 0.02 given" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert out.read_bytes() == before


def test_inspect_reports_progress_and_checkpoints(tmp_path, reference):
    out, _ = _make_two_checkpoints(tmp_path, reference)
    res = CliRunner().invoke(main, ["inspect", str(out)])
    assert res.exit_code == 0
    text = res.output
    assert "status     running" in text and "coarsen resume" in text
    assert "run.h5.prev: checkpoint #" in text and "k* t^(2/5)" in text


def kill_at_output_then_resume(cfg, out, output, ref):
    """Run cfg to out with no checkpoint but those at remeshes, SIGKILL it at output number
    ``output``, resume, and require the same run as ref; returns out."""
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), "--checkpoint-every", "1e9",
                       env={ckpt.CRASH_HOOK_ENV: f"output:{output}"})
    assert proc.returncode == -signal.SIGKILL
    assert coarsen_cmd("resume", str(out)).returncode == 0
    assert_same_run(out, ref)
    return out


REMESH = CONFIG.replace("[output]", "[remesh]\nt_first = 0.3\ngrowth = 1.5\n[output]")


def test_file_from_before_a_new_config_field_still_resumes(tmp_path, reference):
    """A run file written before an optional config field existed (here: its stored config has
    no [remesh] kernel and no initial.correlation) resumes and finishes like the uninterrupted
    run: the stored hash is checked against the stored text, not against this version's
    re-serialisation (which has the new fields at their defaults)."""
    import hashlib
    import json
    cfg, ref = reference
    out = tmp_path / "run.h5"
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), env={ckpt.CRASH_HOOK_ENV: "output:7"})
    assert proc.returncode != 0
    with h5py.File(out, "r+") as f:
        old = json.loads(f.attrs["config"])
        del old["initial"]["correlation"]  # as an earlier version wrote it
        text = json.dumps(old, sort_keys=True, separators=(",", ":"))
        f.attrs["config"] = text
        f.attrs["config_hash"] = hashlib.sha256(text.encode()).hexdigest()
        f.attrs["checksum"] = ckpt.digest(f)
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)
    # a changed config is still refused against such a file
    changed = tmp_path / "c2.toml"
    changed.write_text(CONFIG.format(dk=0.01, t_end=20.0))
    proc = coarsen_cmd("resume", str(out), "--config", str(changed))
    assert proc.returncode != 0


def test_file_from_before_a_new_series_still_resumes(tmp_path, reference):
    """A run file written before the series kstar_robust existed resumes: its old rows read as
    NaN, the rows after the resume carry the values, every other series is the uninterrupted
    run's bit for bit."""
    cfg, ref = reference
    out = tmp_path / "run.h5"
    proc = coarsen_cmd("run", str(cfg), "--out", str(out), env={ckpt.CRASH_HOOK_ENV: "output:7"})
    assert proc.returncode != 0
    with h5py.File(out, "r+") as f:
        n_old = f["checkpoint"].attrs["n_rows"]
        del f["series/kstar_robust"]
        f.attrs["checksum"] = ckpt.digest(f)
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    sa, sb = read_series(out), read_series(ref)
    assert sa.keys() == sb.keys()
    for name in sa:
        if name != "kstar_robust":
            assert np.array_equal(sa[name], sb[name], equal_nan=True), name
    assert np.all(np.isnan(sa["kstar_robust"][:n_old]))
    assert np.array_equal(sa["kstar_robust"][n_old:], sb["kstar_robust"][n_old:])


@pytest.mark.slow
def test_remeshed_run_killed_and_resumed_is_bit_for_bit(tmp_path):
    """Same schedule of steps and remeshes after a resume: the band state is checkpointed whole.
    Two outputs per decade and a remesh every factor 1.5 in t: most remeshes fall between
    outputs (the band's own times), none is checkpointed on its own, and a run killed at an
    output and resumed still remeshes at the same steps and writes the same file."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(REMESH.format(dk=0.01, t_end=10.0).replace("per_decade = 20", "per_decade = 2"))
    ref = tmp_path / "ref.h5"
    assert coarsen_cmd("run", str(cfg), "--out", str(ref)).returncode == 0
    with h5py.File(ref, "r") as f:
        t_remesh, t_out = f["remesh/t"][()], f["series/t"][()]
        assert f["checkpoint"].attrs["state_class"] == "band"
    between = [t for t in t_remesh if np.min(np.abs(t_out - t)) > 1e-9 * t]
    assert len(t_remesh) >= 8 and len(between) >= 6 and len(t_out) <= 8
    out = kill_at_output_then_resume(cfg, tmp_path / "run.h5", 3, ref)
    with h5py.File(out, "r") as fa, h5py.File(ref, "r") as fb:
        for key in fb["remesh"]:
            if key != "wall":
                assert np.array_equal(fa["remesh"][key][()], fb["remesh"][key][()]), key


CONTINUED = """
[grid]
kind = "uniform"
dk = 0.01
k_max = 15.0
[initial]
kind = "continue"
file = "{file}"
velocity = "rest"
[constraint]
n = 0.0
[time]
t0 = {t0}
t_end = 12.0
[output]
first = {first}
per_decade = 20
spectra_per_decade = 4
[remesh]
t_first = 0.3
growth = 1.5
"""


def test_continued_remeshed_run_killed_and_resumed_is_bit_for_bit(tmp_path):
    """A run that continues another run file (band and out-band under a new law) resumes from
    its own checkpoints exactly like any other run."""
    cfg1 = tmp_path / "stage1.toml"
    cfg1.write_text(REMESH.format(dk=0.01, t_end=3.0))
    stage1 = tmp_path / "stage1.h5"
    assert coarsen_cmd("run", str(cfg1), "--out", str(stage1)).returncode == 0
    t0 = float(read_series(stage1)["t"][-1])
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONTINUED.format(file=stage1, t0=repr(t0), first=3.2))
    ref = tmp_path / "ref.h5"
    proc = coarsen_cmd("run", str(cfg), "--out", str(ref))
    assert proc.returncode == 0, proc.stderr
    with h5py.File(ref, "r") as f:
        assert f["remesh/t"].shape[0] >= 3
    kill_at_output_then_resume(cfg, tmp_path / "run.h5", 6, ref)


def test_band_state_checkpoint_keeps_its_tag_and_restores():
    """A remeshed state is stored under its tag "band" (``coarsen.io.tags``) and a checkpoint
    naming it so, or by any name earlier versions stored (``module:qualname`` of the flat
    package, of the single-module remesh, of the remesh package), restores to an equal state;
    a name that is not a coarsen state is refused with a message naming it."""
    import dataclasses
    import re

    from coarsen import remesh
    from coarsen.errors import CoarsenError
    from coarsen.io.runfile import restore_state, state_snapshot
    from coarsen.io.tags import LEGACY

    params = remesh.RemeshParams(k_cut=6.0, t_first=1.5, beta=8.0, ppd=60.0, dk_max=1 / 200,
                                 h_omega=0.1, kernel="rattle", kappa_top=0.0, beta_min=4.0, taper=2.0)
    state = band_run(params, 8.0, per_decade=20)["state"]
    assert state.n_remesh >= 3 and state.out_k.size > 0 and state.smom.size > 1
    c = state_snapshot(state, next_output=7, wall_seconds=1.0)
    assert c["state_class"] == "band"
    names = ["band"] + [name for name, tag in LEGACY.items() if tag == "band"]
    assert "coarsen.remesh:BandState" in names
    for name in names:
        back = restore_state({**c, "state_class": name})
        assert type(back) is remesh.BandState
        assert np.array_equal(back.grid.k, state.grid.k) and np.array_equal(back.grid.w, state.grid.w)
        for f in dataclasses.fields(state):
            if f.name != "grid":
                x, y = getattr(back, f.name), getattr(state, f.name)
                assert (x.keys() == y.keys()) if f.name == "extra" else np.array_equal(x, y), f.name
    for bad in ("coarsen.remesh:NoSuchState", "coarsen.remesh:Remesher", "os.path:join", "BandState",
                "coarsen.nosuchmodule:BandState", "fixed"):
        with pytest.raises(CoarsenError, match=re.escape(repr(bad))):
            restore_state({**c, "state_class": bad})
    with pytest.raises(CoarsenError, match="from_the_future"):
        restore_state({**c, "fields": {**c["fields"], "from_the_future": 1.0}})


def _versions(tmp_path, sequences):
    """FILE.h5 written len(sequences) times by atomic_write (so FILE.h5.prev is the one before),
    each holding its sequence number as data."""
    path = tmp_path / "v.h5"
    for s in sequences:
        ckpt.atomic_write(path, lambda f, s=s: f.create_dataset("x", data=np.full(50, s)), s)
    return path


def test_latest_valid_reads_the_newest_version_only_and_always_checks_the_file(tmp_path,
                                                                              monkeypatch):
    calls = []
    digest = ckpt.digest
    monkeypatch.setattr(ckpt, "digest", lambda f: calls.append(f.filename) or digest(f))
    path = _versions(tmp_path, [1, 2])
    calls.clear()
    assert ckpt.latest_valid(path) == (path, []) and calls == [str(path)]  # backup not read
    # the newest damaged: the backup is read, and the damage said
    with h5py.File(path, "r+") as f:
        f["x"][0] = -1.0
    calls.clear()
    source, warnings = ckpt.latest_valid(path)
    assert source == ckpt.prev_path(path) and len(warnings) == 1 and "v.h5:" in warnings[0]
    # a damaged file that claims to be older than its backup is still checked and reported
    (tmp_path / "b").mkdir()
    path = _versions(tmp_path / "b", [5, 6])
    with h5py.File(path, "r+") as f:
        f.attrs["sequence"] = 3  # the claim is damaged too: the digest no longer holds
    source, warnings = ckpt.latest_valid(path)
    assert source == ckpt.prev_path(path) and len(warnings) == 1 and "checksum" in warnings[0]
