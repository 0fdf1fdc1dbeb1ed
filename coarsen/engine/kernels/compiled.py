"""Compiled once, loaded everywhere: every process runs the kernels' cached object code.

Why. The kernels vectorise their sums (fastmath ``reassoc``), so the machine code of a kernel is
not fixed by its source alone: a process that compiles a kernel itself and one that loads it
from numba's on-disk cache can run different code, whose P differs in the last bits after a few
steps. A run killed before the cache existed and resumed from the cache would then not repeat
itself bit for bit. Compiling in every process avoids that at the price of the compilation
(seconds per process). Here the cause is removed instead: no engine process ever executes code
it compiled itself. ``ready(kernel, ...)`` loads each entry point's object code from numba's
cache; on a miss, a child process (``python -m coarsen.engine.kernels.compiled NAME ...``) compiles
and caches it, and the caller then loads what the child wrote. Every process of every run
(first run, resume, sweep worker, test) therefore executes the same bytes.

Contract.
* ``ENTRY_POINTS`` names every kernel the engine calls from Python, with the one signature the
  engine calls it with (C-contiguous float64 arrays, float64 scalars, int64 step counts; the
  kernels' hand-over arrays, ``carry``, included). ``ready`` loads that overload; the engine's
  calls match it, so they run the loaded code (tests/test_compiled.py checks that a run adds
  no overload). A call with other arguments, from a test or a study script calling a kernel
  directly, is compiled in its process as numba does: it is not an engine run.
* Callees of the entry points are not cached (``cache=False``): the child compiles each entry
  point from source alone, so two children (two sweep workers on an empty cache) write the same
  code. A file lock in the cache folder lets one child compile while the others wait.
* Where numba cannot cache (no writable cache folder), the kernel is compiled in the process
  with one warning line: the run is right, its resume in another process may differ in the
  last bits.
"""

from __future__ import annotations

import fcntl
import importlib
import subprocess
import sys
from pathlib import Path

_A = "float64[::1]"
_STEP = f"({_A}, {_A}, {_A}, {_A}, {_A}, {_A}, float64, float64, int64, "
ENTRY_POINTS = {
    "rattle.advance": f"void{_STEP}float64, float64, float64, {_A}, {_A})",  # out, carry
    "rattle.advance_plain": f"void{_STEP}float64, float64, float64, {_A})",
    "trig.advance": f"void{_STEP}float64, float64, float64, {_A})",
    "trig.advance_composed": f"void{_STEP}float64, float64, float64, {_A})",
    "coupled.advance_band":  # target, P, M, C', Pbar, smom, out, carry
        f"void{_STEP}{_A}, float64, float64, float64, float64, {_A}, {_A}, {_A})",
    "coupled.advance_band_trig":  # ..., smom, stages, out, carry, pending a, pending a'
        f"void{_STEP}{_A}, float64, float64, float64, float64, {_A}, {_A}, {_A}, {_A}, {_A}, {_A})",
}
"""Entry point (module in ``coarsen.engine.kernels``, function) -> the numba signature it runs with."""

COMPILE_TIMEOUT = 900.0
"""Seconds the child compile may take before the caller gives up on it (and compiles itself)."""

_ready: set[int] = set()  # id() of the dispatchers made ready in this process


def dispatcher(name: str):
    """The numba dispatcher of an entry point, e.g. ``dispatcher("rattle.advance")``."""
    module, func = name.split(".")
    return getattr(importlib.import_module(f"coarsen.engine.kernels.{module}"), func)


def name_of(kernel) -> str:
    """The ``ENTRY_POINTS`` name of a dispatcher (``ValueError`` for one that is not listed)."""
    for name in ENTRY_POINTS:
        if dispatcher(name) is kernel:
            return name
    raise ValueError(f"{getattr(kernel, '__name__', kernel)!r} is not a kernel entry point")


def _load(disp, sig: str) -> bool:
    """Add the cached overload of ``sig`` to ``disp`` without compiling; False on a miss.

    The cache branch of numba's ``Dispatcher.compile``, without its fall-through to the
    compiler."""
    from numba.core import sigutils
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock:
        args, _ = sigutils.normalize_signature(sig)
        if disp.overloads.get(tuple(args)) is not None:
            return True
        cres = disp._cache.load_overload(sig, disp.targetctx)
        if cres is None:
            return False
        disp._cache_hits[sig] += 1
        if not cres.objectmode:
            disp.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        disp.add_overload(cres)
        return True


def _cache_folder(disp) -> Path:
    return Path(disp._cache._cache_path)


def _compile_in_child(names: list[str]) -> str:
    """Run the child compile of ``names``; '' on success, else what went wrong."""
    if sys.stderr.isatty():
        print("coarsen: compiling the kernels (once per installation; ~20-60 s) ...",
              file=sys.stderr, flush=True)
    try:
        proc = subprocess.run([sys.executable, "-m", "coarsen.engine.kernels.compiled", *names],
                              capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
    except (OSError, subprocess.SubprocessError) as err:
        return str(err)
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        return lines[-1] if lines else f"exit status {proc.returncode}"
    return ""


def ready(*kernels) -> None:
    """Make each kernel (an ``ENTRY_POINTS`` dispatcher) run its cached object code.

    Loads from numba's cache; what is missing is compiled by one child process (others wait on
    the cache folder's lock and then load). Idempotent and cheap once a kernel is ready."""
    if all(id(k) in _ready for k in kernels):
        return
    todo = [name_of(k) for k in kernels if id(k) not in _ready]
    missing = [n for n in todo if not _load(dispatcher(n), ENTRY_POINTS[n])]
    if missing:
        folder = _cache_folder(dispatcher(missing[0]))
        problem = ""
        try:
            folder.mkdir(parents=True, exist_ok=True)
            lock = open(folder / "coarsen-compile.lock", "a")
        except OSError as err:
            lock, problem = None, str(err)
        try:
            if lock is not None:
                fcntl.flock(lock, fcntl.LOCK_EX)  # a concurrent child may be writing them
            missing = [n for n in missing if not _load(dispatcher(n), ENTRY_POINTS[n])]
            if missing:
                problem = _compile_in_child(missing) or problem
                missing = [n for n in missing if not _load(dispatcher(n), ENTRY_POINTS[n])]
        finally:
            if lock is not None:
                lock.close()
        for n in missing:  # numba could not cache: compile here, and say what that costs
            print(f"coarsen: warning: kernel {n} could not be loaded from numba's cache "
                  f"({problem or 'not written'}); compiled in this process, so a resume in "
                  "another process may differ in the last bits", file=sys.stderr)
            dispatcher(n).compile(ENTRY_POINTS[n])
    for n in todo:
        _ready.add(id(dispatcher(n)))


def _main(names: list[str]) -> int:
    """The child: compile ``names`` (all entry points if none) into numba's cache."""
    for n in names or list(ENTRY_POINTS):
        if n not in ENTRY_POINTS:
            print(f"unknown kernel {n!r}", file=sys.stderr)
            return 2
        dispatcher(n).compile(ENTRY_POINTS[n])
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
