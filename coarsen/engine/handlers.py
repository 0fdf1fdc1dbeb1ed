"""``MemoryHandler``: the rows of a run kept in memory, for scripts, tests and the experiment's
predictions that need a run's series but no run file (Dedalus's ``DictionaryHandler``)."""

from __future__ import annotations

import numpy as np


class MemoryHandler:
    """A ``coarsen.engine.base.Handler`` that keeps every row (``rows``, a list of dicts as the
    loop diagnoses them), the info of every remesh (``remeshes``), and the spectrum
    (k, a, a') of the state at the outputs whose row time is within half a step of one of
    ``spectra_at`` (``spectra``: requested time -> arrays, copies).

    ``series()`` gives the rows as arrays, one per key (the run file's series, in memory).
    """

    def __init__(self, spectra_at=()):
        self.rows: list[dict] = []
        self.remeshes: list[dict] = []
        self.spectra: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._want = [float(t) for t in spectra_at]
        self.final = None
        self.failure: str | None = None

    def on_output(self, state, row: dict, spectrum: bool) -> None:
        self.rows.append(dict(row))
        for tw in self._want:
            if tw not in self.spectra and abs(state.t - tw) <= 0.5 * state.h:
                self.spectra[tw] = (state.grid.k.copy(), state.a.copy(), state.v.copy())

    def after_output(self, state, index: int, remeshes: list[dict]) -> None:
        self.remeshes.extend(remeshes)

    def on_failure(self, state, message: str) -> None:
        self.failure = message

    def on_finish(self, state) -> None:
        self.final = state

    def series(self) -> dict[str, np.ndarray]:
        """The rows as one float array per key (in the loop's row order)."""
        if not self.rows:
            return {}
        return {key: np.array([r[key] for r in self.rows], dtype=float) for key in self.rows[0]}
