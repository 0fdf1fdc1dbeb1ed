"""Stopping a run cleanly: on a signal, at a wall-time limit, or when its dask worker closes.

A stop is *requested* (``request``: by a signal handler, a worker plugin, a sweep's parent) and
*honoured* by the run loop at the next boundary between two kernel calls: the steppers cut a
long stretch of steps into calls of about ``CALL_SECONDS`` each (without changing a bit of the
result, ``coarsen.engine.fixed``), and ask ``requested()`` between them; the runner asks again after
every output. The run then writes a checkpoint of the state reached through its recorder and
raises ``RunStopped``; ``coarsen resume`` continues it bit for bit.

* Signals (``handling``, the CLI's run, resume, sweep and ensemble): SIGTERM, SIGINT and
  SIGHUP request a stop; a second one while stopping exits at once (status 128 + signal) with
  one line, leaving the file at its previous checkpoint (a checkpoint is written to a temporary
  file and moved into place, ``coarsen.io.checkpoint``: a file is never left half-written).
* A wall-time limit (``set_deadline``): the stop comes early enough that the checkpoint is
  on disk before the limit, with a reserve of twice the last kernel call and twice the
  longest checkpoint write measured so far, plus ``WALL_MARGIN``. The first kernel call of a
  process also compiles the kernels and cannot be cut.
* Processes of a local sweep pool share a ``multiprocessing`` event (``attach``): the parent's
  signal sets it and every worker's run stops and checkpoints; the workers themselves ignore
  the terminal's and the batch system's signals, which reach their parent too.
* Threads on a dask worker: ``coarsen.workflow.dask_plugin.CheckpointOnClose`` (a worker plugin that
  ``coarsen sweep --scheduler`` registers) requests a stop when its worker closes (SIGTERM to ``dask worker``,
  a retired worker); ``stop_paths`` stops the runs of given files in one process.

Exit statuses (``EXIT_UNFINISHED``, ``signal_status``) are the CLI's: 75 for a wall-time stop,
128 + the signal's number for a signal (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass

EXIT_UNFINISHED = 75
"""Exit status of a run stopped by its wall-time limit (``EX_TEMPFAIL``): not finished,
checkpointed, ``coarsen resume`` continues it."""

CALL_SECONDS = 0.25
"""Wall time a stepper aims at for one kernel call of a long stretch (the delay of a stop)."""

WALL_MARGIN = 0.5
"""Seconds kept free before a wall-time limit beyond the measured reserve (``set_deadline``)."""

SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGINT", "SIGHUP")
                if hasattr(signal, name))


@dataclass(frozen=True)
class Reason:
    """Why a run stops: ``kind`` is "signal", "wall" or "worker"; ``signum`` for a signal."""

    kind: str
    signum: int = 0
    text: str = ""

    @property
    def exit_status(self) -> int:
        return signal_status(self.signum) if self.kind == "signal" else EXIT_UNFINISHED


def signal_status(signum: int) -> int:
    """The shell's status for a process ended by signal ``signum``: 128 + signum."""
    return 128 + int(signum)


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


_lock = threading.Lock()
_reason: Reason | None = None
_deadline: float | None = None  # time.time() of the wall-time limit
_limit_text = ""
_event = None  # a multiprocessing event shared with a sweep's parent
_stopped_paths: set = set()
_local = threading.local()  # the run file this thread writes (``writing``)
_last_call = 0.0
_longest_write = 0.0
_abort_hooks: list = []


def request(reason: Reason) -> None:
    """Ask every run of this process to stop at its next kernel-call boundary (the first
    reason is kept)."""
    global _reason
    with _lock:
        if _reason is None:
            _reason = reason


def set_deadline(deadline: float | None, text: str = "") -> None:
    """Stop every run of this process before ``deadline`` (``time.time()`` seconds; None: no
    limit); ``text`` says where the limit came from (e.g. "--max-wall 3600")."""
    global _deadline, _limit_text
    _deadline, _limit_text = deadline, text


def deadline() -> float | None:
    return _deadline


def limit() -> tuple:
    """(deadline, text) as ``set_deadline`` was given them (to restore them after)."""
    return _deadline, _limit_text


def attach(event) -> None:
    """Share the stop with another process through a ``multiprocessing`` event (set: stop)."""
    global _event
    _event = event


def stop_paths(paths) -> None:
    """Stop the runs of these run files in this process (a dask client's ``client.run``)."""
    _stopped_paths.update(os.path.realpath(p) for p in paths)


def path_stopped(path) -> bool:
    return os.path.realpath(path) in _stopped_paths


def unstop_paths(paths) -> None:
    """Forget ``stop_paths`` for these files (a sweep that starts them again)."""
    _stopped_paths.difference_update(os.path.realpath(p) for p in paths)


def share(event) -> None:
    """A sweep's parent: this process's signal handler also sets ``event``, which the local
    workers poll (``pool_worker``)."""
    global _owns_event
    attach(event)
    _owns_event = True


def unshare() -> None:
    """Undo ``share`` (the pool is gone)."""
    global _owns_event, _event
    _event, _owns_event = None, False
    _abort_hooks.clear()


def reset() -> None:
    """Forget every request, limit and measurement (a new command; tests)."""
    global _reason, _deadline, _limit_text, _event, _last_call, _longest_write, _boundaries
    _reason, _deadline, _limit_text, _event = None, None, "", None
    _last_call = _longest_write = 0.0
    _boundaries = 0
    _stopped_paths.clear()


def note_call(seconds: float) -> None:
    """A stepper's measured wall time of one kernel call (for the wall-time reserve)."""
    global _last_call
    _last_call = min(seconds, 4 * CALL_SECONDS)


def note_write(seconds: float) -> None:
    """The recorder's measured wall time of one checkpoint write."""
    global _longest_write
    _longest_write = max(_longest_write, seconds)


def reserve() -> float:
    """Seconds before a wall-time limit at which a run stops (what a stop still costs)."""
    return 2 * _last_call + 2 * _longest_write + WALL_MARGIN


def requested() -> Reason | None:
    """Why this thread's run should stop now, or None."""
    if _reason is not None:
        return _reason
    if _event is not None and _event.is_set():
        request(Reason("signal", signal.SIGTERM, "the sweep was stopped"))
        return _reason
    if _deadline is not None and time.time() + reserve() >= _deadline:
        return Reason("wall", 0, f"stopped by the wall-time limit ({_limit_text})"
                      if _limit_text else "stopped by the wall-time limit")
    path = getattr(_local, "path", None)
    if path is not None and path in _stopped_paths:
        return Reason("worker", 0, "stopped by its sweep")
    return None


@contextmanager
def writing(path):
    """Mark ``path`` as the run file this thread writes (``stop_paths``, the line of a
    second signal)."""
    old = getattr(_local, "path", None)
    _local.path = os.path.realpath(path)
    _local.saved = None
    try:
        yield
    finally:
        _local.path = old


def note_checkpoint(path, t: float) -> None:
    """The recorder wrote a checkpoint of ``path`` at time t (named by a second signal)."""
    global _last_file
    _last_file = (str(path), float(t))


_last_file: tuple | None = None


def on_abort(hook) -> None:
    """Call ``hook()`` before exiting at once on a second signal (a sweep kills its workers)."""
    _abort_hooks.append(hook)


def _abort(signum: int) -> None:
    for hook in list(_abort_hooks):
        try:
            hook()
        except Exception:  # noqa: BLE001 - exiting anyway
            pass
    if _last_file is not None:
        path, t = _last_file
        left = (f"{path} keeps its last checkpoint (t = {t:.6g}): 'coarsen resume {path}' "
                "continues it")
    else:
        left = "each run file keeps its last checkpoint: resume continues it"
    msg = f"coarsen: second {signal_name(signum)}: exiting at once; {left}\n"
    try:
        os.write(2, msg.encode())
    finally:
        os._exit(signal_status(signum))


def _handler(signum, frame):
    if _reason is not None and _reason.kind == "signal":
        _abort(signum)
    request(Reason("signal", signum, f"stopped by {signal_name(signum)}"))
    if _event is not None and _owns_event:
        _event.set()


_owns_event = False


@contextmanager
def handling(share=None):
    """Signals request a stop while inside (main thread only; elsewhere a no-op). ``share``:
    a ``multiprocessing`` event the handler also sets (a sweep's workers poll it). On leaving,
    the old handlers and a clean state come back."""
    global _owns_event
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reset()
    if share is not None:
        attach(share)
        _owns_event = True
    old = {s: signal.signal(s, _handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _owns_event = False
        _abort_hooks.clear()
        reset()


def ignore_signals() -> None:
    """For a sweep's worker processes: the stop comes from the parent (``attach``)."""
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)


def pool_worker(event) -> None:
    """``ProcessPoolExecutor`` initializer of a sweep's local workers."""
    ignore_signals()
    reset()
    attach(event)


WORKER_CLOSING = "its dask worker is closing"
CLOSE_GRACE = 60.0
"""Seconds a closing dask worker waits for its coarsen runs to checkpoint
(``coarsen.workflow.dask_plugin.CheckpointOnClose``)."""


_active = 0


def running() -> int:
    """Runs in progress in this process."""
    return _active


@contextmanager
def active():
    """Count a run as in progress in this process (``CheckpointOnClose`` waits for them)."""
    global _active
    with _lock:
        _active += 1
    try:
        yield
    finally:
        with _lock:
            _active -= 1


_boundaries = 0


def boundary() -> Reason | None:
    """A stepper between two kernel calls of one stretch: ``requested()``, after the test hook
    ``call:N`` (``coarsen.faults.CRASH_HOOK_ENV``; N counts these boundaries)."""
    global _boundaries
    _boundaries += 1
    if os.environ.get("COARSEN_TEST_CRASH"):
        from coarsen.faults import crash_hook

        crash_hook("call", _boundaries)
    return requested()
