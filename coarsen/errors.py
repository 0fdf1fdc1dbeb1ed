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
