"""The run recorder: a runner handler that keeps the run's series and spectra and writes the run
file (with a checkpoint of the state) on a wall-clock interval, on failure and at the end. It
decides *when* to write; ``coarsen.io`` decides *how*.

Not at every remesh: a remesh is a deterministic function of the state, so a run resumed from a
checkpoint before it repeats it bit for bit, and each write is the whole file, so writing at
every remesh would make a long run's cost mostly writing (the late-time run's cost with and
without it: docs/science/late_time.md).

On a numerical failure the file is rewritten with the rows up to the failure and status
"failed", but the checkpoint inside stays the last good one taken before. A write the operating
system refuses (``WriteFailure``: disk full, I/O error, ...) stops the run at once and writes
nothing more: the file on disk stays the last good checkpoint, with status "running", so
``coarsen resume`` continues it.

On a requested stop (``on_stop``: a signal, a wall-time limit) the recorder writes a
checkpoint of the state reached, also between two outputs, with status "running" and a
message saying so; ``coarsen resume`` continues it bit for bit.

Each checkpoint records ``sessions``: the output index each writing process started from (0 for
the fresh run, one more entry per resume), so a file shows whether and where it was resumed.
"""

from __future__ import annotations

import time

import numpy as np

from coarsen.engine import stop
from coarsen.errors import WriteFailure
from coarsen.io import checkpoint as ckpt
from coarsen.io.runfile import SERIES, RunRecord, checkpoint_time, state_snapshot, write_record

DEFAULT_CHECKPOINT_EVERY = 60.0
"""Seconds of wall time between checkpoints (a run never loses more than this)."""


class RunRecorder:
    def __init__(self, path, record: RunRecord, every: float = DEFAULT_CHECKPOINT_EVERY,
                 wall_offset: float = 0.0, start: int = 0):
        self.path = path
        self.record = record
        c = record.checkpoint
        self.saved_t = checkpoint_time(c) if c is not None else None  # on disk, good
        self.sessions = ([int(x) for x in c.get("sessions", [0])] + [int(start)]
                         if c is not None else [int(start)])
        self.every = float(every)
        self.wall_offset = wall_offset  # compute seconds of earlier sessions of this run
        self.started = time.monotonic()
        self.last_write = self.started
        self.outputs = 0
        self.next_output = 0
        self._saved_at = None  # (next_output, step) of the last checkpoint this process wrote
        if self.saved_t is not None:
            stop.note_checkpoint(path, self.saved_t)  # what a second signal leaves

    def wall_seconds(self) -> float:
        return self.wall_offset + time.monotonic() - self.started

    def on_output(self, state, row, spectrum):
        for name in SERIES:
            self.record.series[name].append(float(row[name]))
        if spectrum:
            self.record.spectra.append({"t": row["t"], "P": row["P"], "kstar": row["kstar"],
                                        "k": state.grid.k.copy(), "a": state.a.copy(),
                                        "v": state.v.copy()})

    def after_output(self, state, index, remeshes):
        self.outputs += 1
        self.next_output = index + 1
        ckpt.crash_hook("output", self.outputs)  # test hook (no-op unless set)
        for info in remeshes:
            self.record.remeshes.append({k: float(v) for k, v in info.items()
                                         if isinstance(v, (int, float, np.floating, np.integer))})
        now = time.monotonic()
        if now - self.last_write >= self.every or index == 0:
            self.checkpoint(state, index + 1)

    def checkpoint(self, state, next_output: int):
        rec = self.record
        rec.checkpoint = state_snapshot(state, next_output, self.wall_seconds())
        rec.checkpoint.update(n_rows=rec.n_rows, n_spectra=len(rec.spectra),
                              n_remeshes=len(rec.remeshes), sessions=list(self.sessions))
        began = time.monotonic()
        self._write()
        self.saved_t = checkpoint_time(rec.checkpoint)
        self.last_write = time.monotonic()
        self._saved_at = (int(next_output), int(state.step))
        stop.note_write(self.last_write - began)
        stop.note_checkpoint(self.path, self.saved_t)

    def on_stop(self, state, next_output, remeshes, reason):
        """A stop was requested: a checkpoint of ``state`` (the remeshes since the last output
        recorded with it), unless this very state was just checkpointed."""
        for info in remeshes:
            self.record.remeshes.append({k: float(v) for k, v in info.items()
                                         if isinstance(v, (int, float, np.floating, np.integer))})
        self.record.message = (f"{reason.text or 'stopped'} at t = {state.t:.6g}; "
                               "'coarsen resume' continues it")
        if self._saved_at != (int(next_output), int(state.step)) or remeshes:
            self.checkpoint(state, next_output)

    def _write(self):
        try:
            write_record(self.path, self.record)
        except WriteFailure as exc:
            from pathlib import Path

            if self.saved_t is not None and Path(self.path).exists():
                left = (f"{self.path} keeps its last good checkpoint (t = {self.saved_t:.6g}): "
                        f"'coarsen resume {self.path}' continues from it")
            else:
                left = "no checkpoint of this run is left on disk"
            raise WriteFailure(f"{exc}; {left}") from None

    def on_failure(self, state, message):
        self.record.status = "failed"
        self.record.message = message
        self._write()

    def on_finish(self, state):
        self.record.status = "finished"
        self.record.message = ""
        self.checkpoint(state, self.next_output)
