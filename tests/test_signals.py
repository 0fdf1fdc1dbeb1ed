"""Stops a batch system or a user asks for: SIGTERM, SIGINT and SIGHUP during a run, its resume
or a sweep, and the wall-time limit, stop at the next boundary between two kernel calls with a
checkpoint of the state reached, exit with their documented status and one line, and resume to
the uninterrupted run bit for bit; a second signal exits at once, leaving a valid file.

Kernel calls are cut into many short ones here (``COARSEN_TEST_CALL_SECONDS``) and the signals
are sent by the process to itself at a given call boundary (the ``call:N:ACTION`` test hook),
so every stop falls between two calls of one stretch, at a step that depends on timing."""

import os
import re
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from coarsen.engine import stop
from coarsen.cli import EXIT_UNFINISHED
from coarsen.errors import RunStopped
from coarsen.io import checkpoint as ckpt
from coarsen.io.lock import holder, lock_path
from coarsen.io.runfile import read_record
from coarsen.engine.stretch import CALL_SECONDS_ENV, STRETCH_KEYS
from test_checkpoint import NUMBA_ENV, assert_same_run
from test_dask_cluster import BASE as DASK_BASE

SHORT_CALLS = {CALL_SECONDS_ENV: "1e-4"}
LINE = re.compile(r"coarsen: (?P<what>.+) at t = (?P<t>\S+); checkpoint written to (?P<file>\S+): "
                  r"'coarsen resume (?P=file)' continues it$")


def coarsen(*args, hook=None, env=None):
    full = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    full.update(NUMBA_ENV)
    full.update(SHORT_CALLS)
    full.update(env or {})
    if hook:
        full[ckpt.CRASH_HOOK_ENV] = hook
    return subprocess.run([sys.executable, "-m", "coarsen", *args], capture_output=True,
                          text=True, env=full)


def checkpoint_of(path):
    """(t of the file's checkpoint, the checkpoint dict, the series' last t)."""
    rec = read_record(path)
    c = rec.checkpoint
    f = c["fields"]
    return f["t_start"] + f["step"] * f["h"], c, rec.series["t"][-1]


def stopped_line(proc, what):
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    m = LINE.match(lines[0])
    assert m and m["what"] == what, lines[0]
    return float(m["t"]), m["file"]


def test_signals_and_max_wall_stop_between_calls_and_resume_bit_for_bit(tmp_path, reference):
    """SIGINT during ``run``, then SIGTERM and SIGHUP during ``resume``, then ``--max-wall``:
    each stop writes a checkpoint between two kernel calls (after the last output row, at a t
    no output has), exits 130, 143, 129 and 75, and the last resume gives the uninterrupted
    run, every series and spectrum bit for bit."""
    cfg, ref = reference
    out = tmp_path / "run.h5"
    t_prev = 0.1  # t0: the only checkpoint before the first signal (--checkpoint-every 1e9)
    # each call:N counts the boundaries of its own process: a few, so that a fast machine,
    # whose calls of 1e-4 s are fewer, still has them
    steps = [(["run", str(cfg), "--out", str(out)], "call:10:int", 130, "stopped by SIGINT"),
             (["resume", str(out)], "call:15:term", 143, "stopped by SIGTERM"),
             (["resume", str(out)], "call:10:hup", 129, "stopped by SIGHUP"),
             (["resume", str(out), "--max-wall", "0.5"], None, EXIT_UNFINISHED,
              "stopped by the wall-time limit (--max-wall 0.5)")]
    for args, hook, status, what in steps:
        proc = coarsen(*args, "--checkpoint-every", "1e9", hook=hook)
        assert proc.returncode == status, proc.stderr
        t_line, name = stopped_line(proc, what)
        assert name == str(out)
        t, c, t_row = checkpoint_of(out)
        assert f"{t:.6g}" == f"{t_line:.6g}"
        assert t > t_prev  # taken after the signal
        if hook:  # the signal came between two calls of a stretch: no output has this t
            assert t > t_row
            assert set(STRETCH_KEYS) - {"carry_a", "carry_v"} <= set(c["fields"]["extra"])
        with h5py.File(out, "r") as f:
            assert f.attrs["status"] == "running"
        assert not lock_path(out).exists()
        t_prev = t
    proc = coarsen("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)
    with h5py.File(out, "r") as f:
        assert len(f["checkpoint"].attrs["sessions"]) == 5


def test_second_signal_exits_at_once_with_a_valid_file(tmp_path, reference):
    """SIGTERM, then a second SIGTERM half-way through writing the stop's checkpoint: the
    process exits at once (143) with one line naming the file and its last checkpoint, which
    is untouched and valid (the half-written temporary file is not used)."""
    cfg, ref = reference
    out = tmp_path / "run.h5"
    proc = coarsen("run", str(cfg), "--out", str(out), "--checkpoint-every", "1e9",
                   hook="call:10:term,checkpoint:2:term")
    assert proc.returncode == 128 + signal.SIGTERM, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"coarsen: second SIGTERM: exiting at once; {out} keeps its last checkpoint "
                     f"(t = 0.1): 'coarsen resume {out}' continues it"], proc.stderr
    assert ckpt.verify(out) == 1  # the checkpoint at t0; #2 was never moved into place
    assert ckpt.latest_valid(out) == (out, [])
    assert ckpt.tmp_path(out).exists()
    t, c, _ = checkpoint_of(out)
    assert t == 0.1 and c["next_output"] == 1


def test_stop_between_calls_resumes_bit_for_bit_on_every_kernel(tmp_path, monkeypatch):
    """In one process, for the fixed grid's RATTLE and both band kernels: a run cut into calls
    of ~1e-4 s (so at steps that depend on timing) and stopped twice between two calls of a
    stretch (the state checkpointed with the kernel's hand-over), then resumed, equals the run
    made with the default calls, bit for bit."""
    from coarsen.config import parse_config
    from coarsen.workflow.job import resume_file, run_to_file

    base = {"grid": {"kind": "uniform", "dk": 0.01, "k_max": 15.0},
            "initial": {"kind": "uniform", "k_cut": 15.0},
            "output": {"per_decade": 3, "spectra_per_decade": 3}}
    configs = {
        "fixed": {**base, "constraint": {"n": 1.5}, "time": {"t0": 0.1, "t_end": 3.0}},
        "rattle": {**base, "time": {"t_end": 30.0, "h_omega": 0.35},
                   "remesh": {"kernel": "rattle"}},
        "trig": {**base, "time": {"t_end": 30.0, "h_omega": 0.35},
                 "remesh": {"kernel": "trig"}},
    }
    quiet = {"warn": lambda m: None, "checkpoint_every": 1e9}
    for name, data in configs.items():
        cfg = parse_config(data)
        ref, out = tmp_path / f"{name}-ref.h5", tmp_path / f"{name}.h5"
        monkeypatch.delenv(CALL_SECONDS_ENV, raising=False)
        run_to_file(cfg, ref, **quiet)
        monkeypatch.setenv(CALL_SECONDS_ENV, "1e-4")
        ts = []
        # each hook counts the boundaries of its own call (the run, then the resume); a few
        # are enough, so that a fast machine, making fewer and longer calls, still has them
        for k, hook in enumerate(["call:5:term", "call:5:int"]):
            monkeypatch.setenv(ckpt.CRASH_HOOK_ENV, hook)
            with pytest.raises(RunStopped) as stopped, stop.handling():
                run_to_file(cfg, out, **quiet) if k == 0 else resume_file(out, **quiet)
            t, c, t_row = checkpoint_of(out)
            assert stopped.value.t == t > t_row and stopped.value.path == out
            assert stopped.value.exit_status == 128 + (signal.SIGTERM, signal.SIGINT)[k]
            keys = set(c["fields"]["extra"])
            assert {"stretch", "carry", "last_output"} <= keys
            assert ({"carry_a", "carry_v"} <= keys) == (name == "trig")
            ts.append(t)
        monkeypatch.delenv(ckpt.CRASH_HOOK_ENV)
        resume_file(out, **quiet)
        assert ts[0] < ts[1]
        assert_same_run(out, ref)


@pytest.mark.slow
def test_max_wall_from_python_stops_in_time_and_resumes(tmp_path):
    """``coarsen.run(..., max_wall=W)`` raises RunStopped (its ``run`` the file so far) after a
    checkpoint written less than W seconds after the call, past t0; ``coarsen.resume`` with
    the same limit continues it, and the result equals the run made without a limit."""
    import coarsen

    def config(t_end):
        return coarsen.load_config({"grid": {"kind": "uniform", "dk": 0.002, "k_max": 15.0},
                                    "initial": {"kind": "uniform"}, "constraint": {"n": 1.5},
                                    "time": {"t0": 0.1, "t_end": t_end},
                                    "output": {"per_decade": 5}})

    coarsen.run(config(2.0), tmp_path / "load.h5", checkpoint_every=1e9)  # loads the kernels
    began = time.monotonic()
    coarsen.run(config(20.0), tmp_path / "probe.h5", checkpoint_every=1e9)
    per_t = (time.monotonic() - began) / (20.0 - 0.1)  # a fixed step: work grows as t
    # a limit well above what a stop keeps in reserve (about two kernel calls and a margin),
    # and a run of about three limits' work on this machine, whatever its speed
    limit = 2.0
    cfg = config(0.1 + 3 * limit / per_t)
    ref = coarsen.run(cfg, tmp_path / "ref.h5", checkpoint_every=1e9)
    out = tmp_path / "run.h5"
    began = time.monotonic()
    with pytest.raises(coarsen.RunStopped) as stopped:
        coarsen.run(cfg, out, max_wall=limit, checkpoint_every=1e9)
    elapsed = time.monotonic() - began
    exc = stopped.value
    assert elapsed < limit and exc.reason.kind == "wall" and exc.exit_status == EXIT_UNFINISHED
    assert exc.t > 0.1 and exc.run.status == "running" and exc.run.t <= exc.t
    sessions = 1
    while True:
        try:
            coarsen.resume(out, max_wall=limit)
            break
        except coarsen.RunStopped:
            sessions += 1
            assert sessions < 20
    assert sessions >= 2  # the limit did cut the run more than once
    assert_same_run(out, ref.path)


SWEEP_BASE = DASK_BASE  # the random-phase sweep the dask-cluster tests run


def _proc_state(pid) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def test_sweep_stopped_by_sigterm_resumes_to_the_same_files(tmp_path):
    """SIGTERM to a sweep (local pool, two workers, each held at its 5th output): both runs stop
    and checkpoint (the workers get the stop from their parent), the sweep exits 143 with a
    line per run and one saying how to continue; running it again resumes both from their
    checkpoints to the files of a serial sweep, bit for bit."""
    from coarsen.workflow.sweep import load_sweep, run_sweep
    from test_sweep import same_content

    (tmp_path / "base.toml").write_text(SWEEP_BASE)
    files = {}
    for name in ("serial", "pool"):
        files[name] = tmp_path / f"{name}.toml"
        files[name].write_text(f'base = "base.toml"\nout_dir = "{name}"\ncheckpoint_every = 1e9\n'
                               '[vary]\n"initial.seed" = [1, 2]\n')
    serial = load_sweep(files["serial"])[0]
    assert [w for _, w in run_sweep(serial, workers=1)] == ["ran", "ran"]
    runs = load_sweep(files["pool"])[0]
    env = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    env.update(NUMBA_ENV)
    env[ckpt.CRASH_HOOK_ENV] = "output:5:stop"
    proc = subprocess.Popen([sys.executable, "-m", "coarsen", "sweep", str(files["pool"]),
                             "--workers", "2"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    pids = []
    try:
        end = time.monotonic() + 300
        while len(pids) < 2 or any(_proc_state(p) != "T" for p in pids):
            assert time.monotonic() < end and proc.poll() is None, "the workers did not stop"
            pids = [(holder(r.out) or {}).get("pid") for r in runs]
            pids = [p for p in pids if p]
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.5)  # the parent's handler sets the shared event
    finally:
        for p in pids:
            os.kill(p, signal.SIGCONT)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    lines = stdout.strip().splitlines()
    assert len(lines) == 2 and all(" stopped at t = " in x for x in lines), stdout
    assert stderr.strip().splitlines()[-1] == (
        f"coarsen: stopped by SIGTERM: 2 runs checkpointed, 0 not started; "
        f"'coarsen sweep {files['pool']}' continues them"), stderr
    for r in runs:
        with h5py.File(r.out, "r") as f:
            assert f.attrs["status"] == "running"
            assert list(f["checkpoint"].attrs["sessions"]) == [0]
            assert f["checkpoint"].attrs["next_output"] == 5  # after the 5th output row
        assert not lock_path(r.out).exists()
    again = run_sweep(load_sweep(files["pool"])[0], workers=1)
    assert [w for _, w in again] == ["resumed", "resumed"]
    for a, b in zip(serial, runs):
        same_content(a.out, b.out)
        with h5py.File(b.out, "r") as f:
            assert list(f["checkpoint"].attrs["sessions"]) == [0, 5]
