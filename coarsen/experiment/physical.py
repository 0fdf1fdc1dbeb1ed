"""Dimensional bridge: from an experiment's SI parameters to the model's scales.

What
----
The wrinkle engine (docs/model.md part A) and the similarity solver (part B) work in scaled
variables.  An experimentalist has a sheet (radius ``R_f``, thickness ``h``), a sphere
(radius ``R_s``, speed ``V``, density ``rho_s``) and a camera, and wants answers in
millimetres and milliseconds.  This module holds the formulas of docs/model.md part C that
connect the two, and nothing else (no solver is called here):

    l*     = sqrt(gamma R_f / (rho V^2))        length scale
    l*/V                                         time scale of the global problem (t)
    gamma R_f / l*                               tension scale
    alpha  = R_s / l*                            scaled sphere radius
    B      = E h^3 / (12 (1 - nu^2))             bending stiffness
    delta  = (B / (gamma R_f l*))^(1/4)          wrinkle-to-global length ratio
    t = delta^(1/2) t~                           wrinkle time (t~ is the time of (A1)),
                                                 so one unit of t~ is delta^(1/2) l*/V seconds
    lambda = delta l* lambda~ = 2 pi delta l* / k~   wrinkle length
    sheet inertia  rho_e h / (rho l*)            neglected effects, all should be << 1
    gravity        g l* / V^2
    stretching     rho V^2 l* / (E h)
    t_edge    ~ (gamma R_f / (l* E h))^(2/3)     wrinkles reach the sheet edge (scaled by l*/V)
    t_wrinkle ~ (gamma / (E h))^(3/2) l* / R_f   wrinkling starts (scaled by l*/V)
    validity of the similarity solution: t << 1 and t << (alpha / xi_c)^2.

Why
---
Keeping these in one small, tested module means the CLI, the analysis scripts and the
note all use the same definitions; input validation catches unit slips (``h = 450``
meaning 450 m) before they turn into nonsense predictions, and :func:`warnings` says
when one of the effects the model neglects is not actually small for the given input.

Usage::

    from coarsen.experiment.physical import Experiment
    exp = Experiment()                       # docs/model.md part C example experiment
    s = exp.scales()
    s.l_star, s.alpha, s.delta, s.wrinkle_time_scale
    s.wavelength(1.4)                        # metres, for wrinkle wavenumber k~ = 1.4
    s.validity_limits(xi_c=1.2).seconds()    # needs xi_c from coarsen.similarity

All inputs and outputs are SI unless a name says otherwise (``*_mm``, ``*_ms``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

__all__ = [
    "ParameterError",
    "Experiment",
    "Scales",
    "ValidityLimits",
    "PLAUSIBLE_RANGES",
    "THIN_SHEET_RATIO",
    "NEGLECT_THRESHOLD",
    "DELTA_THRESHOLD",
    "scales",
    "warnings",
]


class ParameterError(ValueError):
    """An experiment parameter is invalid; ``.name`` and ``.value`` say which."""

    def __init__(self, name: str, value, reason: str):
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"invalid {name} = {value!r}: {reason}")


# Plausible range of each input, (low, high, unit, where it comes from).
# The docs/model.md part C table (the source's experiments) is widened generously -- by about
# two orders of magnitude or to hard physical bounds -- so that any real floating-sheet
# experiment passes while a slip of a factor 1e3 (mm <-> m, nm <-> um, GPa <-> Pa, ...)
# on the example values is caught.
PLAUSIBLE_RANGES: dict[str, tuple[float, float, str, str]] = {
    "R_f": (1e-4, 1.0, "m", "source: 5.5-17.7 mm"),
    "h": (1e-9, 1e-4, "m", "source: 150-530 nm"),
    "R_s": (1e-5, 0.1, "m", "source: 0.5-1.75 mm"),
    "V": (1e-2, 1e2, "m/s", "source: 0.78-2.85 m/s"),
    "rho_s": (1e2, 3e4, "kg/m^3", "source: steel 7720; foam to osmium"),
    "rho": (1e2, 2e4, "kg/m^3", "source: water 1000; up to mercury"),
    "gamma": (1e-3, 1.0, "N/m", "source: water 0.073; up to liquid metals"),
    "E": (1e4, 2e12, "Pa", "source: 3.46 GPa; soft gel to diamond"),
    "nu": (-1.0, 0.5, "", "source: 0.33; isotropic bound -1 < nu <= 1/2"),
    "rho_e": (1e2, 3e4, "kg/m^3", "source: 1050"),
    "g": (0.0, 1e2, "m/s^2", "standard 9.81; 0 switches gravity off"),
}

#: the sheet must be thin: h <= THIN_SHEET_RATIO * R_f
THIN_SHEET_RATIO = 1e-2
#: a neglected effect larger than this is reported by :func:`warnings`
NEGLECT_THRESHOLD = 0.1
#: delta above this is reported too (the source's own experiments reach delta ~ 0.15)
DELTA_THRESHOLD = 0.3

_STRICTLY_POSITIVE = ("R_f", "h", "R_s", "V", "rho_s", "rho", "gamma", "E", "rho_e")


@dataclass(frozen=True)
class Experiment:
    """SI parameters of one impact experiment; defaults are docs/model.md part C.

    The sheet/sphere geometry defaults to the example experiment (R_f = 13.30 mm,
    h = 450 nm, R_s = 1.25 mm, V = 1.11 m/s); materials to water, the source's sheet
    and a steel sphere.  Construction validates (see :meth:`check`) and raises
    :class:`ParameterError` on bad input.
    """

    R_f: float = 13.30e-3  # sheet radius [m]
    h: float = 450e-9  # sheet thickness [m]
    R_s: float = 1.25e-3  # sphere radius [m]
    V: float = 1.11  # impact speed [m/s]
    rho_s: float = 7720.0  # sphere density [kg/m^3]
    rho: float = 1000.0  # liquid density [kg/m^3]
    gamma: float = 0.073  # liquid surface tension [N/m]
    E: float = 3.46e9  # sheet Young's modulus [Pa]
    nu: float = 0.33  # sheet Poisson ratio [-]
    rho_e: float = 1050.0  # sheet density [kg/m^3]
    g: float = 9.81  # gravitational acceleration [m/s^2]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                raise ParameterError(f.name, v, "must be a number, not a bool")
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f.name, v, "must be a real number") from None
            object.__setattr__(self, f.name, fv)
        self.check()

    # ------------------------------------------------------------------ validation
    def check(self) -> "Experiment":
        """Raise :class:`ParameterError` unless every parameter is physically sensible.

        Checks, in order: finite; radii, thickness, speed, densities, surface tension and
        modulus strictly positive (V = 0 or V < 0 is rejected: V is the impact speed);
        inside :data:`PLAUSIBLE_RANGES` (catches unit slips); thin sheet
        h <= 1e-2 R_f; sphere smaller than the sheet (R_s < R_f).  Returns ``self``.
        """
        for f in dataclasses.fields(self):
            name, v = f.name, getattr(self, f.name)
            lo, hi, unit, src = PLAUSIBLE_RANGES[name]
            u = f" {unit}" if unit else ""
            if not math.isfinite(v):
                raise ParameterError(name, v, "must be finite")
            if name in _STRICTLY_POSITIVE and v <= 0:
                raise ParameterError(name, v, f"must be > 0{u}")
            if name == "g" and v < 0:
                raise ParameterError(name, v, "must be >= 0 (magnitude of gravity)")
            if name == "nu":
                if not (-1.0 < v <= 0.5):
                    raise ParameterError(name, v, f"must satisfy -1 < nu <= 0.5 ({src})")
                continue
            if not (lo <= v <= hi):
                raise ParameterError(
                    name,
                    v,
                    f"outside plausible range [{lo:g}, {hi:g}]{u} ({src}); check units",
                )
        if self.h > THIN_SHEET_RATIO * self.R_f:
            raise ParameterError(
                "h",
                self.h,
                f"sheet not thin: need h <= {THIN_SHEET_RATIO:g} R_f = "
                f"{THIN_SHEET_RATIO * self.R_f:g} m (R_f = {self.R_f:g} m)",
            )
        if self.R_s >= self.R_f:
            raise ParameterError(
                "R_s", self.R_s, f"sphere must be smaller than the sheet (R_f = {self.R_f:g} m)"
            )
        return self

    def replace(self, **changes) -> "Experiment":
        """A copy with some parameters changed (validated)."""
        return dataclasses.replace(self, **changes)

    def scales(self) -> "Scales":
        return scales(self)

    def warnings(self, threshold: float = NEGLECT_THRESHOLD) -> list[str]:
        return self.scales().warnings(threshold)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ValidityLimits:
    """Upper limits on the scaled time t of the similarity solution (docs/model.md part B).

    ``t_global`` = 1 (t << 1: early time, linearisation), ``t_contact`` = (alpha/xi_c)^2
    (contact radius << R_s), or ``None`` when xi_c was not given.  Both are *scales*: the
    solution is good for t well below them, not up to them.
    """

    t_global: float
    t_contact: Optional[float]
    time_scale: float  # l*/V [s]

    @property
    def t_max(self) -> float:
        """The more restrictive of the known limits (scaled)."""
        return self.t_global if self.t_contact is None else min(self.t_global, self.t_contact)

    def seconds(self) -> dict[str, Optional[float]]:
        """The limits in seconds: keys ``t_global``, ``t_contact``, ``t_max``."""
        ts = self.time_scale
        return {
            "t_global": self.t_global * ts,
            "t_contact": None if self.t_contact is None else self.t_contact * ts,
            "t_max": self.t_max * ts,
        }


@dataclass(frozen=True)
class Scales:
    """Derived scales of one :class:`Experiment` (SI; scaled times are dimensionless)."""

    experiment: Experiment = field(repr=False)
    l_star: float  # length scale l* [m]
    time_scale: float  # l*/V [s]
    tension_scale: float  # gamma R_f / l* [N/m]
    alpha: float  # R_s / l*
    B: float  # bending stiffness [N m]
    delta: float  # wrinkle-to-global length ratio
    wrinkle_time_scale: float  # delta^(1/2) l*/V [s] per unit t~
    wrinkle_length_scale: float  # delta l* [m] per unit lambda~
    sheet_inertia: float  # rho_e h / (rho l*)
    gravity: float  # g l* / V^2
    stretching: float  # rho V^2 l* / (E h)
    t_wrinkle: float  # wrinkling onset, scaled by l*/V
    t_edge: float  # wrinkles reach the edge, scaled by l*/V
    t_wrinkle_s: float  # [s]
    t_edge_s: float  # [s]

    # -------------------------------------------------------------- conversions
    def to_seconds(self, t):
        """Scaled global time t -> seconds."""
        return _scale(t, self.time_scale)

    def to_scaled_time(self, seconds):
        """Seconds -> scaled global time t."""
        return _scale(seconds, 1.0 / self.time_scale)

    def to_mm(self, x):
        """Scaled global length (in units of l*) -> millimetres."""
        return _scale(x, self.l_star * 1e3)

    def from_mm(self, mm):
        """Millimetres -> scaled global length (units of l*)."""
        return _scale(mm, 1e-3 / self.l_star)

    def wrinkle_time_to_seconds(self, t_tilde):
        """Wrinkle time t~ of (A1) -> seconds (t = delta^(1/2) t~)."""
        return _scale(t_tilde, self.wrinkle_time_scale)

    def seconds_to_wrinkle_time(self, seconds):
        """Seconds -> wrinkle time t~."""
        return _scale(seconds, 1.0 / self.wrinkle_time_scale)

    def wavelength(self, k_tilde):
        """Wrinkle wavenumber k~ -> physical wavelength lambda = 2 pi delta l* / k~ [m]."""
        lam = 2.0 * math.pi * self.wrinkle_length_scale / np.asarray(k_tilde, dtype=float)
        return float(lam) if np.ndim(lam) == 0 else lam

    def wavenumber(self, wavelength):
        """Physical wavelength [m] -> wrinkle wavenumber k~ = 2 pi delta l* / lambda."""
        return self.wavelength(wavelength)  # the map is its own inverse

    def n_wrinkles(self, k_tilde, r):
        """Number of wrinkles around a circle of radius r [m]: 2 pi r / lambda."""
        n = 2.0 * math.pi * np.asarray(r, dtype=float) / self.wavelength(k_tilde)
        return float(n) if np.ndim(n) == 0 else n

    # -------------------------------------------------------------- validity
    def validity_limits(self, xi_c: Optional[float] = None) -> ValidityLimits:
        """Limits of the similarity solution: t << 1 and t << (alpha/xi_c)^2.

        ``xi_c`` is the scaled contact radius from the similarity solver for this alpha
        (``None``: only the t << 1 limit is known).
        """
        t_contact = None
        if xi_c is not None:
            xi_c = float(xi_c)
            if not (math.isfinite(xi_c) and xi_c > 0):
                raise ParameterError("xi_c", xi_c, "must be finite and > 0")
            t_contact = (self.alpha / xi_c) ** 2
        return ValidityLimits(1.0, t_contact, self.time_scale)

    def validity_limits_seconds(self, xi_c: Optional[float] = None) -> dict:
        """:meth:`validity_limits` converted to seconds."""
        return self.validity_limits(xi_c).seconds()

    # -------------------------------------------------------------- neglected effects
    def neglected_effects(self) -> dict[str, float]:
        """Sizes of the effects the model neglects (each should be << 1)."""
        return {
            "sheet_inertia": self.sheet_inertia,
            "gravity": self.gravity,
            "stretching": self.stretching,
        }

    def warnings(
        self, threshold: float = NEGLECT_THRESHOLD, delta_threshold: float = DELTA_THRESHOLD
    ) -> list[str]:
        """One message per neglected effect larger than ``threshold``; also one if
        delta > ``delta_threshold`` (the wrinkle scale is then not well separated from l*)."""
        text = {
            "sheet_inertia": "sheet inertia rho_e h/(rho l*)",
            "gravity": "gravity g l*/V^2",
            "stretching": "sheet stretching rho V^2 l*/(E h)",
        }
        out = [
            f"{text[k]} = {v:.3g} is not small (> {threshold:g}); the model neglects it"
            for k, v in self.neglected_effects().items()
            if v > threshold
        ]
        if self.delta > delta_threshold:
            out.append(
                f"delta = {self.delta:.3g} is not small (> {delta_threshold:g}); wrinkles are not "
                "much finer than l*"
            )
        return out

    def as_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "experiment"}
        d["experiment"] = self.experiment.as_dict()
        return d


def _scale(x, factor: float):
    """x * factor, returning a float for scalar input and an ndarray otherwise."""
    if np.ndim(x):
        return np.asarray(x, dtype=float) * factor
    return float(x) * factor


def scales(exp: Experiment) -> Scales:
    """All docs/model.md part C scales for ``exp`` (validated first)."""
    exp.check()
    l_star = math.sqrt(exp.gamma * exp.R_f / (exp.rho * exp.V**2))
    time_scale = l_star / exp.V
    B = exp.E * exp.h**3 / (12.0 * (1.0 - exp.nu**2))
    delta = (B / (exp.gamma * exp.R_f * l_star)) ** 0.25
    Eh = exp.E * exp.h
    t_edge = (exp.gamma * exp.R_f / (l_star * Eh)) ** (2.0 / 3.0)
    t_wrinkle = (exp.gamma / Eh) ** 1.5 * l_star / exp.R_f
    return Scales(
        experiment=exp,
        l_star=l_star,
        time_scale=time_scale,
        tension_scale=exp.gamma * exp.R_f / l_star,
        alpha=exp.R_s / l_star,
        B=B,
        delta=delta,
        wrinkle_time_scale=math.sqrt(delta) * time_scale,
        wrinkle_length_scale=delta * l_star,
        sheet_inertia=exp.rho_e * exp.h / (exp.rho * l_star),
        gravity=exp.g * l_star / exp.V**2,
        stretching=exp.rho * exp.V**2 * l_star / Eh,
        t_wrinkle=t_wrinkle,
        t_edge=t_edge,
        t_wrinkle_s=t_wrinkle * time_scale,
        t_edge_s=t_edge * time_scale,
    )


def warnings(exp: Experiment, threshold: float = NEGLECT_THRESHOLD) -> list[str]:
    """Messages for the neglected effects of ``exp`` that are not small."""
    return scales(exp).warnings(threshold)
