"""The similarity solver's one exception and the check of its one input, ``alpha``.

Why a module of its own: every solver module (leading order, first correction, deceleration,
large-alpha asymptotics, the command) refuses the same bad input with the same message, and none
of them should import another just for that.
"""

from __future__ import annotations

import math

__all__ = ["SimilarityError", "check_alpha"]


class SimilarityError(ValueError):
    """Bad input to, or failure of, the similarity solver (one line, names the value)."""


def check_alpha(alpha) -> float:
    """``alpha`` as a float, or :class:`SimilarityError` naming the bad value.

    Parameters
    ----------
    alpha : float-like
        Scaled sphere radius ``R_s / l*``; ``0`` is the point impactor.

    Returns
    -------
    float

    Raises
    ------
    SimilarityError
        Not a number, not finite, or negative.
    """
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise SimilarityError(f"alpha must be a number, got {alpha!r}") from None
    if not math.isfinite(a):
        raise SimilarityError(f"alpha must be finite, got {alpha!r}")
    if a < 0:
        raise SimilarityError(f"alpha must be >= 0 (0 = point impactor), got {alpha!r}")
    return a
