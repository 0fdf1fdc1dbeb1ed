"""Atomic, verifiable run files: the whole run (config, series, spectra, checkpoint state) is
rewritten into a temporary file in the same folder, flushed, fsynced and moved over the old one
with ``os.replace``; the previous version is kept beside it (``FILE.h5.prev``), so the last two
checkpoints always exist. A SHA-256 digest of every dataset and attribute is stored in the file
and checked on reading, so a file cut short or with a flipped byte is detected, not used.

Why not append in place: an HDF5 file that is open for writing when the process is killed can be
left unreadable; a file that is only ever replaced whole never is.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import h5py
import numpy as np

CRASH_HOOK_ENV = "COARSEN_TEST_CRASH"
"""Test hook: ``checkpoint:N`` kills the process (SIGKILL) half-way through writing the Nth
checkpoint; ``output:N`` kills it right after the Nth output row. Never set in normal use."""


class CorruptFile(Exception):
    """A run file that cannot be read or whose digest does not match."""


def prev_path(path: Path) -> Path:
    return path.with_name(path.name + ".prev")


def tmp_path(path: Path) -> Path:
    return path.with_name(path.name + ".tmp")


def digest(f: h5py.File) -> str:
    """SHA-256 over every attribute (except ``checksum``) and dataset, in sorted path order."""
    h = hashlib.sha256()

    def add_attrs(obj, name):
        for key in sorted(obj.attrs):
            if name == "/" and key == "checksum":
                continue
            h.update(f"{name}@{key}={obj.attrs[key]!r};".encode())

    add_attrs(f, "/")
    names = []
    f.visit(names.append)
    for name in sorted(names):
        obj = f[name]
        add_attrs(obj, name)
        if isinstance(obj, h5py.Dataset):
            data = np.ascontiguousarray(obj[()])
            h.update(f"{name}:{data.dtype.str}:{data.shape};".encode())
            h.update(data.tobytes())
    return h.hexdigest()


def crash_hook(stage: str, count: int) -> None:
    hook = os.environ.get(CRASH_HOOK_ENV)
    if hook and hook == f"{stage}:{count}":
        import signal

        os.kill(os.getpid(), signal.SIGKILL)


def atomic_write(path, fill, sequence: int) -> None:
    """Write a new version of ``path``: ``fill(h5py.File)`` writes the content; then the digest,
    fsync, keep the old version as ``.prev`` and move the new one into place."""
    path = Path(path)
    tmp = tmp_path(path)
    with h5py.File(tmp, "w") as f:
        fill(f)
        f.attrs["sequence"] = sequence
        f.flush()
        crash_hook("checkpoint", sequence)  # test hook: die with a half-written temp file
        f.attrs["checksum"] = digest(f)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    if path.exists():
        prev = prev_path(path)
        link = prev.with_name(prev.name + ".link")
        try:
            if link.exists():
                link.unlink()
            os.link(path, link)  # keep FILE.h5 in place while the old version becomes .prev
            os.replace(link, prev)
        except OSError:
            import shutil

            shutil.copy2(path, link)
            os.replace(link, prev)
    os.replace(tmp, path)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def verify(path) -> int:
    """The file's sequence number if it opens and its digest matches; else ``CorruptFile``."""
    try:
        with h5py.File(path, "r") as f:
            stored = f.attrs.get("checksum")
            if stored is None:
                raise CorruptFile(f"{path}: no checksum (incomplete write)")
            if digest(f) != stored:
                raise CorruptFile(f"{path}: checksum mismatch (file damaged)")
            return int(f.attrs["sequence"])
    except CorruptFile:
        raise
    except Exception as exc:  # h5py raises OSError, KeyError, RuntimeError... on damage
        raise CorruptFile(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from None


def latest_valid(path):
    """(the newest valid version of a run file among FILE.h5, FILE.h5.prev and a complete
    FILE.h5.tmp, the warnings about versions that were damaged). ``CorruptFile`` if none."""
    path = Path(path)
    found = []
    warnings = []
    for candidate in (path, prev_path(path), tmp_path(path)):
        if not candidate.exists():
            continue
        try:
            found.append((verify(candidate), candidate))
        except CorruptFile as exc:
            if candidate != tmp_path(path):  # a half-written temp file is expected after a kill
                warnings.append(f"ignoring damaged {exc}")
    if not found:
        raise CorruptFile(f"{path}: no readable checkpoint" + (f" ({'; '.join(warnings)})" if warnings else ""))
    found.sort()
    return found[-1][1], warnings
