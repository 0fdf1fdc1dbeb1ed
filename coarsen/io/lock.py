"""One writer per run file: an exclusive ``flock`` on a sidecar file ``FILE.h5.lock``, held for
as long as a process writes ``FILE.h5`` (and its ``.prev``, ``.tmp``, ``.damaged``).

Why ``flock`` on a sidecar, taken with ``fcntl`` directly:

- the kernel drops the lock when the holder dies, however it dies (SIGKILL, OOM killer, a
  dask worker killed), so a killed run never leaves a lock that blocks its resume; a lock file
  that merely exists means nothing;
- a BSD ``flock`` belongs to the open file description, not to the process: a second writer in
  the same process (two threads, a notebook) is refused too, and closing some other descriptor
  of the file does not release it (POSIX ``fcntl`` record locks have both faults);
- the run file itself is never locked or opened for writing in place (it is only replaced
  whole, see ``io.checkpoint``), so readers (``coarsen inspect``, plain h5py) never wait;
- the holder writes who it is (pid, host, since when, what) into the lock file, so a refused
  writer can name it. The ``filelock`` package opens its lock file with ``O_TRUNC``, which
  would erase that record on every refused attempt, and it offers no way to read it; the dozen
  lines here do exactly what is needed.

The lock is advisory: it stops ``coarsen`` writers (run, resume, every run of a sweep), not a
user's own ``h5py.File(path, "w")``. The lock file is removed when the holder releases it; one
left behind by a killed process is stale and harmless (the next writer takes it over). On a
network file system the lock is as good as the client's ``flock``: Linux sends it to an NFS
server as a whole-file lock (NFSv4, or NFSv3 with lockd), so writers on different hosts
exclude each other; mounted with ``nolock`` or ``local_lock=all`` it only excludes writers on
the same host. Where the file system has no locks at all (``ENOLCK``, ``EOPNOTSUPP``) the run
goes on unguarded with a warning.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path

from coarsen.errors import RunFileLocked, WriteFailure

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no guard
    fcntl = None

_NO_LOCKS = {errno.ENOLCK, errno.EOPNOTSUPP, getattr(errno, "ENOTSUP", errno.EOPNOTSUPP)}


def lock_path(path) -> Path:
    """``FILE.h5.lock`` beside the file, after symbolic links are followed (two names of one
    file share one lock)."""
    path = Path(os.path.realpath(path))
    return path.with_name(path.name + ".lock")


def holder(path) -> dict | None:
    """What the lock file of ``path`` says about its writer (pid, host, since, what), or None
    when there is no lock file or it is empty. It does not say whether the lock is held."""
    try:
        text = lock_path(path).read_text()
        return json.loads(text) if text.strip() else None
    except (OSError, ValueError):
        return None


def describe_holder(info: dict | None) -> str:
    if not info:
        return "another process (it has not yet written who it is)"
    return (f"pid {info.get('pid')} on host {info.get('host')}, since {info.get('since')} "
            f"({info.get('what')})")


def _read(fd) -> dict | None:
    for _ in range(20):  # the holder writes its record right after taking the lock
        try:
            text = os.pread(fd, 4096, 0).decode(errors="replace")
            if text.strip():
                return json.loads(text)
        except (OSError, ValueError):
            pass
        time.sleep(0.01)
    return None


def _acquire(path: Path, what: str, warn):
    lp = lock_path(path)
    while True:
        try:
            fd = os.open(lp, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise WriteFailure(f"cannot create the lock file {lp}: {exc.strerror} "
                               f"[errno {exc.errno}]") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                info = _read(fd)
                os.close(fd)
                raise RunFileLocked(
                    f"{path} is being written by {describe_holder(info)}; refusing to write it "
                    f"too (reading it is fine: coarsen inspect {path})") from None
            os.close(fd)
            if exc.errno in _NO_LOCKS:
                warn(f"coarsen: warning: the file system of {path} has no file locks "
                     f"({exc.strerror}); nothing stops a second writer")
                return None
            raise WriteFailure(f"cannot lock {lp}: {exc.strerror} [errno {exc.errno}]") from None
        # the file may have been removed (and replaced) by a holder releasing it between our
        # open and our flock: then we hold a lock on a dead inode; take the new one instead
        try:
            same = os.fstat(fd).st_ino == os.stat(lp).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    record = {"pid": os.getpid(), "host": socket.gethostname(),
              "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "what": what}
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(record) + "\n").encode(), 0)
    except OSError:
        pass  # the record only names the holder; the lock itself is held
    return fd


def _release(path: Path, fd) -> None:
    lp = lock_path(path)
    try:
        if os.stat(lp).st_ino == os.fstat(fd).st_ino:
            os.unlink(lp)  # while still locked: a writer that opened it re-checks the inode
    except OSError:
        pass
    os.close(fd)  # closing the last descriptor releases the flock


@contextmanager
def writer_lock(path, what: str = "coarsen", warn=print):
    """Hold the one-writer lock of run file ``path`` for the ``with`` block.

    ``RunFileLocked`` (naming the holder) if another writer holds it; the caller must take it
    before it touches the run file or starts any work. ``what`` says who holds it
    ("coarsen run", "coarsen resume", "sweep run NAME"), for the refusal message.
    """
    path = Path(path)
    fd = _acquire(path, what, warn) if fcntl is not None else None
    try:
        yield
    finally:
        if fd is not None:
            _release(path, fd)
