"""The imposed excess length C(t) = c0 t^n of (A2) and its first two time derivatives.

n = 0 is constant confinement (the coarsening study); n = 3/2 is the excess length fed by the
sheet's radial retraction (experiment comparison). Only the time dependence matters: c0 scales
every a_k and leaves P and k* unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class Constraint:
    """C(t) = c0 t^n with c0 > 0 and n >= 0."""

    n: float = 0.0
    c0: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.n) and self.n >= 0):
            raise ValueError(f"constraint exponent n = {self.n!r} must be finite and >= 0")
        if not (math.isfinite(self.c0) and self.c0 > 0):
            raise ValueError(f"constraint prefactor c0 = {self.c0!r} must be finite and > 0")

    def check_start(self, t0: float) -> None:
        """C and C' must be finite and C > 0 at the start time."""
        if self.n > 0 and t0 <= 0:
            raise ValueError(f"t0 = {t0!r}: with n = {self.n} the constraint C(t0) = 0 forces a = 0; "
                             "start at t0 > 0")

    def unrepresentable(self, t: float) -> str | None:
        """Which of C, C', C'' at t double precision cannot hold (a power that overflows, or
        C that underflows to 0), as a phrase; None when all three are finite and C > 0. Each
        is monotone in t, so a run's start and end time bound them over the run."""
        for name, f in (("C", self.value), ("C'", self.rate), ("C''", self.accel)):
            try:
                x = f(t)
            except (OverflowError, ZeroDivisionError):
                return f"{name}(t) overflows"
            if not math.isfinite(x):
                return f"{name}(t) overflows"
            if name == "C" and not x > 0:
                return "C(t) underflows to 0"
        return None

    def value(self, t: float) -> float:
        return self.c0 if self.n == 0 else self.c0 * t ** self.n

    def rate(self, t: float) -> float:
        """dC/dt."""
        return 0.0 if self.n == 0 else self.n * self.c0 * t ** (self.n - 1.0)

    def accel(self, t: float) -> float:
        """d^2C/dt^2."""
        if self.n == 0 or self.n == 1:
            return 0.0
        return self.n * (self.n - 1.0) * self.c0 * t ** (self.n - 2.0)
