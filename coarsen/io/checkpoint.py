"""Atomic, verifiable run files: the whole run (config, series, spectra, checkpoint state) is
rewritten into a temporary file in the same folder, flushed, fsynced and moved over the old one
with ``os.replace``; the previous version is kept beside it (``FILE.h5.prev``), so the last two
checkpoints always exist. A SHA-256 digest of every dataset and attribute is stored in the file
and checked on reading, so a file cut short or with a flipped byte is detected, not used.

Why not append in place: an HDF5 file that is open for writing when the process is killed can be
left unreadable; a file that is only ever replaced whole never is.

Why the file is built in memory (HDF5's core driver) and written with plain ``os.write``: the
HDF5 library does no disk I/O at all, so a write that the operating system refuses (disk full,
file too large, I/O error, folder removed) is an ``OSError`` with its errno in Python, never an
HDF5 file object left half-written (which makes h5py raise from its close and can then crash
the interpreter at exit, e.g. a segfault after a write past ``ulimit -f``). Such an error removes the partial
``FILE.h5.tmp`` and raises ``WriteFailure`` naming the file and the error; ``FILE.h5`` and
``FILE.h5.prev`` are left as they were.
"""

from __future__ import annotations

import errno
import hashlib
import os
from pathlib import Path

import h5py
import numpy as np

from coarsen.errors import RunFileLocked, WriteFailure
from coarsen.faults import CRASH_HOOK_ENV, crash_hook  # noqa: F401  (the hooks this module calls)

class CorruptFile(Exception):
    """A run file that cannot be read or whose digest does not match."""


def prev_path(path: Path) -> Path:
    return path.with_name(path.name + ".prev")


def tmp_path(path: Path) -> Path:
    return path.with_name(path.name + ".tmp")


def _by_name(f: h5py.File, value, paths: dict):
    """An attribute value with every HDF5 object reference replaced by the path of the object
    it points to (netCDF dimension scales link datasets by reference; a reference's repr is
    the same for every target, so hashing the repr would not cover the link). ``paths`` maps
    object addresses to paths (asking HDF5 for a referenced object's name is ~30x slower)."""
    if isinstance(value, h5py.Reference):
        if not value:
            return None
        addr = h5py.h5o.get_info(h5py.h5r.dereference(value, f.id)).addr
        return paths.get(addr, f"<unlisted object {addr}>")
    if isinstance(value, np.ndarray):
        return [_by_name(f, x, paths) for x in value.tolist()] if value.dtype.hasobject else value
    if isinstance(value, (list, tuple)):
        return [_by_name(f, x, paths) for x in value]
    return value


def digest(f: h5py.File) -> str:
    """SHA-256 over every attribute (except ``checksum``) and dataset, in sorted path order.
    Attributes holding object references are hashed by the paths they point to."""
    h = hashlib.sha256()
    names = []
    f.visit(names.append)
    objects = {name: f[name] for name in sorted(names)}
    paths = None

    def add_attrs(obj, name):
        nonlocal paths
        for key in sorted(obj.attrs):
            if name == "/" and key == "checksum":
                continue
            val = obj.attrs[key]
            if isinstance(val, np.ndarray) and val.dtype.hasobject:
                if paths is None:
                    paths = {h5py.h5o.get_info(o.id).addr: "/" + n for n, o in objects.items()}
                val = _by_name(f, val, paths)
            h.update(f"{name}@{key}={val!r};".encode())

    add_attrs(f, "/")
    for name, obj in objects.items():
        add_attrs(obj, name)
        if isinstance(obj, h5py.Dataset):
            data = np.ascontiguousarray(obj[()])
            h.update(f"{name}:{data.dtype.str}:{data.shape};".encode())
            h.update(data.tobytes())
    return h.hexdigest()


def image(path, fill, sequence: int) -> bytes:
    """The bytes of the run file that ``fill(h5py.File)`` makes, built in memory, with its
    ``sequence`` number and digest."""
    name = f"{path}.{os.getpid()}.image"  # a name only: the core driver touches no disk
    with h5py.File(name, "w", driver="core", backing_store=False) as f:
        fill(f)
        f.attrs["sequence"] = sequence
        f.attrs["checksum"] = digest(f)
        f.flush()
        return f.id.get_file_image()


def _write_all(fd: int, data: memoryview) -> None:
    while data:
        data = data[os.write(fd, data):]


def _write_file(tmp: Path, data: bytes, sequence: int) -> None:
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        view = memoryview(data)
        _write_all(fd, view[: len(data) // 2])
        crash_hook("checkpoint", sequence)  # test hook: die with a half-written temp file
        _write_all(fd, view[len(data) // 2:])
        os.fsync(fd)
    finally:
        os.close(fd)


def _keep_previous(path: Path) -> None:
    """Make the current ``path`` also ``FILE.h5.prev``, with ``path`` in place throughout."""
    if not path.exists():
        return
    prev = prev_path(path)
    link = prev.with_name(prev.name + ".link")
    if link.exists():
        link.unlink()
    try:
        os.link(path, link)
    except OSError:  # no hard links here (some network and FAT file systems): copy
        import shutil

        shutil.copy2(path, link)
    os.replace(link, prev)


def _discard(*paths: Path) -> None:
    for p in paths:
        try:
            p.unlink()
        except OSError:
            pass


def write_error(path: Path, exc: OSError) -> str:
    """One line naming the run file and what the operating system said."""
    if not path.parent.is_dir():
        return f"cannot write {path}: its folder {path.parent} was removed"
    code = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    return f"cannot write {path}: {exc.strerror or exc}" + (f" ({code})" if code else "")


def atomic_write(path, fill, sequence: int) -> None:
    """Write a new version of ``path``: ``fill(h5py.File)`` writes the content (in memory);
    then the bytes go to ``FILE.h5.tmp``, are fsynced, the old version is kept as ``.prev``
    and the new one moved into place. ``WriteFailure`` if the operating system refuses any
    of it; the old versions are then untouched and the partial temp file removed."""
    path = Path(path)
    tmp = tmp_path(path)
    data = image(path, fill, sequence)
    try:
        _write_file(tmp, data, sequence)
        _keep_previous(path)
        os.replace(tmp, path)
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError as exc:
        _discard(tmp, prev_path(path).with_name(prev_path(path).name + ".link"))
        raise WriteFailure(write_error(path, exc)) from None


def _read_failure(path, exc: Exception) -> Exception:
    """What a failure to open or read ``path`` means: another program holds HDF5's write lock
    (``RunFileLocked``: not damage, and not to be replaced under it), or damage
    (``CorruptFile``)."""
    if isinstance(exc, BlockingIOError) or "unable to lock file" in str(exc):
        return RunFileLocked(f"{path} is open for writing in another program (HDF5's file "
                             "lock refuses readers); close it there first")
    return CorruptFile(f"{path}: cannot be read ({type(exc).__name__}: {exc})")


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
        raise _read_failure(path, exc) from None


def _claimed_sequence(path) -> int | None:
    """The sequence number a version says it has, unchecked (None if it does not say)."""
    try:
        with h5py.File(path, "r") as f:
            return int(f.attrs["sequence"])
    except Exception as exc:  # noqa: BLE001 - damage is for verify to name
        failure = _read_failure(path, exc)
        if isinstance(failure, RunFileLocked):
            raise failure from None
        return None


def latest_valid(path):
    """(the newest valid version of a run file among FILE.h5, FILE.h5.prev and a complete
    FILE.h5.tmp, the warnings about the damaged versions passed over). ``CorruptFile`` if none.

    The versions are checked newest first by the sequence number each claims (one that claims
    none last), and the first whose digest holds is the answer; FILE.h5 itself is always
    checked (its damage is reported), an older backup is not read (its digest would cost as
    much as the answer's, on every read)."""
    path = Path(path)
    candidates = [c for c in (path, prev_path(path), tmp_path(path)) if c.exists()]
    claimed = {c: _claimed_sequence(c) for c in candidates}
    order = sorted(candidates, reverse=True,  # ties as before: .tmp, then .prev, then FILE.h5
                   key=lambda c: (-1 if claimed[c] is None else claimed[c], c))
    warnings = []
    for n, candidate in enumerate(order):
        try:
            verify(candidate)
        except CorruptFile as exc:
            if candidate != tmp_path(path):  # a half-written temp file is expected after a kill
                warnings.append(f"ignoring damaged {exc}")
            continue
        if candidate != path and path in order[n + 1:]:  # the file itself is always checked:
            try:                                          # its damage is news even when an
                verify(path)                              # older-claiming version is read
            except CorruptFile as exc:
                warnings.append(f"ignoring damaged {exc}")
        return candidate, warnings
    raise CorruptFile(f"{path}: no readable checkpoint" + (f" ({'; '.join(warnings)})" if warnings else ""))
