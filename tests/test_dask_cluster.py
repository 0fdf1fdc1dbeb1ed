"""A sweep on a real dask.distributed cluster (a ``dask scheduler`` process and two ``dask
worker`` processes, started here) survives a worker process SIGKILLed in the middle of a run:
the sweep finishes, the killed run resumes from its last checkpoint on the other worker (its
file records the output it was resumed from), and every file equals the serial run bit for bit.

The kill is deterministic: worker "a" runs with the ``output:20:stop`` test hook, so the run it
takes stops itself (SIGSTOP) at its 20th output, holding its lock; the test then SIGKILLs that
process, named by the lock file, as a machine fault would. Or it sends it SIGTERM, as a batch
system ending the worker's job does: the worker closes, and its run first writes a checkpoint
of the state it reached (``coarsen.workflow.dask_plugin.CheckpointOnClose``), from which worker "b"
resumes it."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import h5py
import pytest

from coarsen.io import checkpoint as ckpt
from coarsen.io.lock import holder, lock_path
from coarsen.workflow.sweep import load_sweep, run_sweep
from test_sweep import same_content

BASE = """
[grid]
dk = 0.02
k_max = 10.0
[initial]
kind = "random_phase"
k_cut = 10.0
seed = 1
[time]
t_end = 10.0
[output]
per_decade = 10
"""
N_OUTPUTS = 32  # of each run: t = 0, then 0.01 .. 10 at 10 per decade
CLUSTER_BASE = BASE.replace("t_end = 10.0", "t_end = 1000.0")
"""The cluster test's runs: long after their 20th output (t = 0.79; the fixed step makes the
work grow as t), so that a worker told to close at it still has its run to hand over on any
machine (to t = 10 a fast one finished it first)."""
N_CLUSTER_OUTPUTS = 52  # t = 0, then 0.01 .. 1000 at 10 per decade


def sweep(tmp_path, out_dir):
    (tmp_path / "base.toml").write_text(CLUSTER_BASE)
    p = tmp_path / f"{out_dir}.toml"
    p.write_text(f'base = "base.toml"\nout_dir = "{out_dir}"\ncheckpoint_every = 1e-9\n'
                 '[vary]\n"initial.seed" = [1, 2]\n')
    return load_sweep(p)[0]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def state(pid) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def wait_for(condition, timeout, what):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["kill", "term"])
def test_sweep_survives_a_worker_killed_mid_run(tmp_path, fault):
    from dask import distributed  # a test dependency: missing it must fail, not skip

    serial = sweep(tmp_path, "serial")
    assert [w for _, w in run_sweep(serial, workers=1)] == ["ran", "ran"]
    runs = sweep(tmp_path, "cluster")
    address = f"tcp://127.0.0.1:{free_port()}"
    env = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    log = open(tmp_path / "cluster.log", "w")
    procs = []

    def start(*args, hook=None):
        e = dict(env, **({ckpt.CRASH_HOOK_ENV: hook} if hook else {}))
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", *args], env=e,
                                      stdout=log, stderr=subprocess.STDOUT))
        return procs[-1]

    worker_args = ("--nthreads", "1", "--no-nanny", "--no-dashboard", "--memory-limit", "0")
    try:
        start("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
              "--no-dashboard")
        victim_worker = start("worker", address, "--name", "a", *worker_args, hook="output:20:stop")
        start("worker", address, "--name", "b", *worker_args)
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=90)
        done = {}
        sweeping = threading.Thread(target=lambda: done.update(run_sweep(runs, scheduler=address)))
        sweeping.start()
        wait_for(lambda: state(victim_worker.pid) == "T", 120, "worker a to stop mid-run")
        victim = next(r for r in runs if (holder(r.out) or {}).get("pid") == victim_worker.pid)
        with h5py.File(victim.out, "r") as f:  # mid-run: 19 outputs checkpointed, of 52
            assert f.attrs["status"] == "running" and f["series/t"].shape[0] == 19
        if fault == "kill":
            victim_worker.send_signal(signal.SIGKILL)
        else:  # told to close: it checkpoints the run it has, then exits
            victim_worker.send_signal(signal.SIGTERM)
            victim_worker.send_signal(signal.SIGCONT)
        victim_worker.wait(timeout=120)
        sweeping.join(timeout=180)
        assert not sweeping.is_alive(), "the sweep did not finish"
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)
        log.close()
    what = {r.name: w for r, w in done.items()}
    assert what[victim.name] == "resumed", what  # started again on worker b, from its file
    assert [w for r, w in what.items() if r != victim.name] == ["ran"]
    for a, b in zip(serial, runs):
        same_content(a.out, b.out)
        with h5py.File(b.out, "r") as f:
            assert f.attrs["status"] == "finished" and f["series/t"].shape[0] == N_CLUSTER_OUTPUTS
            sessions = list(f["checkpoint"].attrs["sessions"])
        # the killed run went on from output 19 (its last checkpoint), it did not start over;
        # the closed worker's run checkpointed where the close reached it: at its 20th output
        # (written once SIGCONT let it go on) or later, as the worker's close and the run race
        if b is not victim:
            assert sessions == [0]
        elif fault == "kill":
            assert sessions == [0, 19]
        else:
            assert len(sessions) == 2 and sessions[0] == 0 and 20 <= sessions[1] < N_CLUSTER_OUTPUTS
        assert not lock_path(b.out).exists()
