"""Exceptions with messages meant for the user: each names the bad value or the failing time."""


class CoarsenError(Exception):
    """Base class: the CLI prints these as one line and exits non-zero, without a traceback."""


class ConfigError(CoarsenError, ValueError):
    """A configuration key or value is invalid; raised before any work starts."""


class NumericalFailure(CoarsenError, RuntimeError):
    """The integration cannot continue (NaN, no real multiplier, constraint drift).

    The run stops, keeps what it has written so far, and the message says when and why.
    """
