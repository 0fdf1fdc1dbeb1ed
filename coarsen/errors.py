"""Exceptions with messages meant for the user: each names the bad value or the failing time."""


class CoarsenError(Exception):
    """Base class: the CLI prints these as one line and exits non-zero, without a traceback."""


class ConfigError(CoarsenError, ValueError):
    """A configuration key or value is invalid (bad input); raised before any work starts."""


class RunFileError(ConfigError):
    """A run file that is missing, unreadable, damaged (no version passes its checksum) or of
    a schema this version does not read: bad input, reported before any work."""


class NumericalFailure(CoarsenError, RuntimeError):
    """The integration cannot continue (NaN, no real multiplier, constraint drift).

    The run stops, keeps what it has written so far, and the message says when and why.
    """


class RunFileLocked(CoarsenError):
    """Another process is writing this run file (it holds its lock, ``coarsen.io.lock``).

    Raised before any work and before the file is touched; the message names the holder.
    The CLI exits with status 2, like any input it refuses.
    """


class WriteFailure(CoarsenError):
    """The operating system refused a write of the run file (disk full, file too large, I/O
    error, folder removed).

    The run stops at once; the file on disk is the last good checkpoint, untouched and
    resumable. The message names the file and the OS error. The CLI exits with status 4.
    """


class RunStopped(CoarsenError):
    """The run was asked to stop (a signal, its wall-time limit, its dask worker closing) and
    stopped at a boundary between two kernel calls, with a checkpoint of the state reached
    written to its file (``status = "running"``): ``coarsen resume`` continues it, bit for bit
    as if never stopped.

    Attributes: ``reason`` (a ``coarsen.engine.stop.Reason``: ``kind`` "signal", "wall" or
    "worker"), ``path`` and ``t`` (the file and the time of its checkpoint, once written),
    ``exit_status`` (the CLI's: 75 for the wall-time limit, 128 + the signal for a signal),
    and, from ``coarsen.run`` / ``coarsen.resume``, ``run``: the file read back."""

    def __init__(self, reason, state=None, path=None, t=None, text=None):
        self.reason = reason
        self.state = state
        self.path = path
        self.t = t
        self.run = None
        self.text = text
        super().__init__(self._text())

    def _text(self) -> str:
        if self.text is not None:
            return self.text
        what = self.reason.text or "stopped"
        if self.path is None:
            return what
        return (f"{what} at t = {self.t:.6g}; checkpoint written to {self.path}: "
                f"'coarsen resume {self.path}' continues it")

    def located(self, path, t) -> "RunStopped":
        """The same stop, now that its checkpoint is on disk."""
        self.path, self.t = path, t
        self.args = (self._text(),)
        return self

    @property
    def exit_status(self) -> int:
        return self.reason.exit_status
