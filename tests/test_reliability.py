"""Faults of the machine lose nothing and print one line: a second writer is refused while a run
is in progress, a killed run leaves no lock that blocks its resume, a write the operating system
refuses (file too large, I/O error, output folder removed) stops the run with exit status 4 and
the last good checkpoint, from which the run resumes to the uninterrupted result bit for bit."""

import os
import resource
import shutil
import signal
import subprocess
import sys

import h5py
import pytest
from click.testing import CliRunner

from coarsen.cli import EXIT_REFUSED, EXIT_WRITE, main
from coarsen.io import checkpoint as ckpt
from coarsen.io.lock import holder, lock_path
from coarsen.io.runfile import read_series
from test_checkpoint import NUMBA_ENV, assert_same_run, coarsen_cmd


def start_run(cfg, out, hook, preexec_fn=None):
    env = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    env.update(NUMBA_ENV)
    env[ckpt.CRASH_HOOK_ENV] = hook
    return subprocess.Popen([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out),
                             "--checkpoint-every", "1e-9"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=preexec_fn)


def wait_until_stopped(proc):
    """Block until the child stops itself (the ``stop`` test hook); it then holds its lock."""
    _, status = os.waitpid(proc.pid, os.WUNTRACED)
    assert os.WIFSTOPPED(status), f"the run ended instead of stopping: {proc.stderr.read()}"


def one_line(stderr):
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def sessions(path):
    with h5py.File(path, "r") as f:
        return list(f["checkpoint"].attrs["sessions"])


def test_second_writer_is_refused_while_a_run_is_in_progress(tmp_path, reference):
    cfg, ref = reference
    out = tmp_path / "run.h5"
    first = start_run(cfg, out, "output:12:stop")
    try:
        wait_until_stopped(first)
        before = out.read_bytes()
        link = tmp_path / "link.h5"  # another name of the same file: the same lock
        link.symlink_to(out)
        files = sorted(os.listdir(tmp_path))
        for args in (["resume", str(out)], ["run", str(cfg), "--out", str(out), "--overwrite"],
                     ["resume", str(link)]):
            proc = coarsen_cmd(*args)
            assert proc.returncode == EXIT_REFUSED, proc.stderr
            line = one_line(proc.stderr)
            assert f"pid {first.pid} on host" in line and "coarsen run" in line
            name = args[1] if args[0] == "resume" else str(out)
            assert line.startswith(f"coarsen: error: {name} is being written by pid")
        # readers are never blocked; inspect names the writer
        proc = coarsen_cmd("inspect", str(out))
        assert proc.returncode == 0 and f"writer     pid {first.pid} on host" in proc.stdout
        assert read_series(out)["t"].size == 11
        assert out.read_bytes() == before and sorted(os.listdir(tmp_path)) == files
    finally:
        first.send_signal(signal.SIGCONT)
        first.wait(timeout=300)
    assert first.returncode == 0, first.stderr.read()
    assert_same_run(out, ref)
    assert sessions(out) == [0] and not lock_path(out).exists()


def test_killed_run_leaves_no_lock_that_blocks_its_resume(tmp_path, reference):
    cfg, ref = reference
    out = tmp_path / "run.h5"
    killed = start_run(cfg, out, "output:12")
    killed.wait(timeout=300)
    assert killed.returncode == -signal.SIGKILL
    assert holder(out)["pid"] == killed.pid  # the lock file is left, but nobody holds the lock
    with h5py.File(out, "r+"):  # a notebook has it open for writing: refused, not "damaged"
        proc = coarsen_cmd("resume", str(out))
        assert proc.returncode == EXIT_REFUSED
        assert one_line(proc.stderr) == (f"coarsen: error: {out} is open for writing in another "
                                         "program (HDF5's file lock refuses readers); close it "
                                         "there first")
    assert not out.with_name(out.name + ".damaged").exists()
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)
    assert sessions(out) == [0, 11]  # resumed at output 11, the last checkpoint: not started over
    assert sessions(ref) == [0]
    text = coarsen_cmd("inspect", str(out)).stdout
    assert "sessions   2 processes wrote this run; resumed at output 11" in text
    assert "writer" not in text  # the lock file is gone, the run is finished


@pytest.mark.parametrize("fault", ["fsize", "eio"])
def test_write_refused_by_the_os_is_one_line_and_resumes_bit_for_bit(tmp_path, reference, fault):
    """RLIMIT_FSIZE (what ``ulimit -f`` sets: the write fails with EFBIG, SIGXFSZ ignored) and
    an I/O error injected into the 9th checkpoint's write."""
    cfg, ref = reference
    out = tmp_path / "run.h5"
    if fault == "fsize":
        limit = ref.stat().st_size // 2  # the file grows with the run: fails mid-way

        def preexec():
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        proc = start_run(cfg, out, "", preexec_fn=preexec)
        needle = "File too large (EFBIG)"
    else:
        proc = start_run(cfg, out, "checkpoint:9:eio")
        needle = "Input/output error (EIO)"
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == EXIT_WRITE, stderr
    line = one_line(stderr)
    assert line.startswith(f"coarsen: write failed: cannot write {out}: {needle}")
    assert f"coarsen resume {out}" in line
    assert not ckpt.tmp_path(out).exists()  # the partial temp file is removed
    assert ckpt.verify(out) == ckpt.verify(ckpt.prev_path(out)) + 1  # the last two checkpoints
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "running"
        n_rows = f["series/t"].shape[0]
    assert 3 < n_rows < read_series(ref)["t"].size
    proc = coarsen_cmd("resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, ref)


def test_output_folder_removed_during_the_run(tmp_path, reference):
    cfg, _ = reference
    folder = tmp_path / "gone"
    folder.mkdir()
    out = folder / "run.h5"
    proc = start_run(cfg, out, "output:8:stop")
    try:
        wait_until_stopped(proc)
        shutil.rmtree(folder)
    finally:
        proc.send_signal(signal.SIGCONT)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == EXIT_WRITE, stderr
    assert one_line(stderr) == (f"coarsen: write failed: cannot write {out}: its folder {folder} "
                                "was removed; no checkpoint of this run is left on disk")


SHORT = """
[grid]
dk = 0.05
k_max = 6.0
[time]
t_end = 2.0
[output]
first = {first}
per_decade = 10
"""


@pytest.mark.parametrize("first,warned", [(5.0, True), (2.0, True), (0.5, False)])
def test_output_first_not_before_t_end_is_warned(tmp_path, first, warned):
    cfg = tmp_path / "c.toml"
    cfg.write_text(SHORT.format(first=first))
    out = tmp_path / "r.h5"
    res = CliRunner().invoke(main, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    t = read_series(out)["t"]
    if warned:
        assert one_line(res.stderr) == (
            f"coarsen: warning: output.first = {first!r} is not before time.t_end = 2.0: the "
            "run writes t = 0 and t = 2.0 only, no output in between")
        assert t.size == 2  # what the warning says
    else:
        assert res.stderr == "" and t.size > 5


def test_interrupted_run_is_one_line_and_resumes_bit_for_bit(tmp_path, reference):
    """Ctrl-C (SIGINT, delivered while the run is stopped at its 9th output): the run stops
    after that output with a checkpoint of it, exit 130, one line naming the file and t, and
    resumes from there to the uninterrupted run."""
    cfg, ref = reference
    out = tmp_path / "run.h5"
    # SIGINT at its default in the child: a shell starts background jobs with it ignored
    proc = start_run(cfg, out, "output:9:stop",
                     preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        wait_until_stopped(proc)
        proc.send_signal(signal.SIGINT)
    finally:
        proc.send_signal(signal.SIGCONT)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 130, stderr
    t9 = read_series(out)["t"][8]
    assert one_line(stderr) == (f"coarsen: stopped by SIGINT at t = {t9:.6g}; checkpoint written "
                                f"to {out}: 'coarsen resume {out}' continues it")
    assert not lock_path(out).exists()
    with h5py.File(out, "r") as f:
        assert f["checkpoint"].attrs["next_output"] == 9
    assert coarsen_cmd("resume", str(out)).returncode == 0
    assert_same_run(out, ref)
    assert sessions(out) == [0, 9]
