"""Fault injection for the tests: a process dies, stops, or meets a failing disk where a test asks.

Reliability is tested by faults at chosen points of a real run: half-way through a checkpoint
write, right after an output row, between two kernel calls. The hooks are read from one
environment variable and are no-ops unless it is set, so they cost nothing in normal use.
"""

from __future__ import annotations

import errno
import os

CRASH_HOOK_ENV = "COARSEN_TEST_CRASH"
"""Test hook, a comma-separated list of ``STAGE:N[:ACTION]``: at ``checkpoint:N`` half-way
through writing the Nth checkpoint's temporary file, at ``output:N`` right after the Nth output
row, at ``call:N`` at the Nth boundary between two kernel calls of one stretch of steps
(``coarsen.engine.stop.boundary``). ACTION is ``kill`` (default: SIGKILL), ``stop`` (SIGSTOP: the
process waits, holding its lock, until SIGCONT), ``eio`` (the write fails with EIO, as on a
failing disk), or ``term``, ``int``, ``hup`` (the process sends itself SIGTERM, SIGINT, SIGHUP
and goes on). Never set in normal use."""


def crash_hook(stage: str, count: int) -> None:
    """Act on the hook set for ``stage`` at its ``count``-th occurrence (a no-op unless
    ``CRASH_HOOK_ENV`` is set)."""
    hook = os.environ.get(CRASH_HOOK_ENV)
    if not hook:
        return
    import signal

    for item in hook.split(","):
        parts = item.split(":")
        if parts[:2] != [stage, str(count)]:
            continue
        action = parts[2] if len(parts) > 2 else "kill"
        if action == "eio":
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        sent = {"stop": signal.SIGSTOP, "term": signal.SIGTERM, "int": signal.SIGINT,
                "hup": signal.SIGHUP}.get(action, signal.SIGKILL)
        os.kill(os.getpid(), sent)
