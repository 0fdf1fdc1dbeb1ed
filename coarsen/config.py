"""The run configuration: TOML schema and validation, the one place for every bad-input message.

A config has five tables; every key is optional except where noted, and unknown keys are errors.

    [grid]        kind = "uniform" (dk, k_max) | "geometric" (k_min, k_max, n_modes)
    [initial]     kind = "uniform" | "random_phase" | "file" | "continue";  k_cut, amplitude,
                  seed, correlation (random_phase), file (text k a [v], .npz, or a run file .h5
                  with snapshot = index; "continue": the final state of a run file, on its
                  own grid ([grid] unused), rescaled onto this run's constraint at t0 = that
                  state's time),
                  velocity = "rest" | "consistent" | "oscillator" | "keep" (continue: a' as it was)
    [constraint]  n (exponent of C = c0 t^n), c0
    [time]        t0, t_end (required), h_omega (h * omega_max of the stiffest mode)
    [output]      first (first output time after t0 = 0), per_decade, spectra_per_decade
    [remesh]      optional: enabled (default true when the table is present), treatment and
                  the band's keys (``RemeshConfig``; its defaults are the chosen band)

One model per table is the only place where keys, defaults and bounds live
(``coarsen.remesh.RemeshParams`` is built from ``RemeshConfig`` and [time], [grid], [initial]).
The keys mean the same problem on either method: a remeshed band starts on [k_min, grid.k_max],
keeps grid.dk as its largest spacing and steps with time.h_omega, as a fixed grid does. A key
that the method chosen by the other keys does not read is refused when set away from its
default (``RemeshConfig.unused``); with ``remesh.enabled = false`` the table is read by nothing.
Types are TOML's (``strict``: a boolean is not a number, an integer key takes no fraction).

``load_config`` raises ``ConfigError`` with a one-line message naming the key and the value
(and, for a bound, why). A config stored in a run file is read with ``parse_stored``, which
first brings it to this version's keys with the meaning it ran with (``migrate_stored``).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from coarsen.errors import CoarsenError, ConfigError
from coarsen.engine.kernels.steps import DEFAULT_H_OMEGA, MAX_H_OMEGA

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)
"""TOML's types are kept: a boolean is not a number, an integer key takes no fraction (a float
key takes an integer), a string is not a number."""

MAX_STEPS = 2 ** 53
"""The most steps a run may need: step counts and step times t_start + j h are exact in a
double only up to 2^53 (and no run could take that many)."""

MAX_MODES = 50_000_000
"""The most modes a grid or band may hold (memory: a few GB of state and coefficients)."""


class GridConfig(BaseModel):
    """[grid]: the grid a run starts on. A fixed-grid run keeps it; a remeshed band starts on
    [k_min of the band, k_max] with spacing at most ``dk``, and keeps ``dk`` as its largest
    spacing at every remesh."""

    model_config = _STRICT
    kind: Literal["uniform", "geometric"] = "uniform"
    dk: Optional[float] = Field(default=None, gt=0, description="the spacing must be positive")
    k_max: float = Field(default=15.0, gt=0, le=1e6,
                         description="the top of the grid (omega_max = k_max^(5/2) sets the step)")
    k_min: Optional[float] = Field(default=None, gt=0)
    n_modes: Optional[int] = Field(default=None, ge=2, le=MAX_MODES)

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "uniform":
            if self.dk is None:
                raise ValueError("grid.dk is required for a uniform grid")
            if self.dk > self.k_max:
                raise ValueError(f"grid.dk = {self.dk} must not exceed grid.k_max = {self.k_max}")
            if self.k_min is not None or self.n_modes is not None:
                raise ValueError("grid.k_min and grid.n_modes belong to kind = \"geometric\"")
            if self.k_max / self.dk > MAX_MODES:
                raise ValueError(f"grid.k_max / grid.dk = {self.k_max / self.dk:.3g} modes is too many")
        else:
            if self.k_min is None or self.n_modes is None:
                raise ValueError("a geometric grid needs grid.k_min and grid.n_modes")
            if self.k_min >= self.k_max:
                raise ValueError(f"grid.k_min = {self.k_min} must be < grid.k_max = {self.k_max}")
            if self.dk is not None:
                raise ValueError("grid.dk belongs to kind = \"uniform\"")
        return self

    def build(self):
        """The fixed grid this table describes (a ``coarsen.engine.modes.grid.ModeGrid``)."""
        from coarsen.engine.modes.grid import ModeGrid

        if self.kind == "uniform":
            return ModeGrid.uniform(self.dk, self.k_max)
        return ModeGrid.geometric(self.k_min, self.k_max, self.n_modes)


class InitialConfig(BaseModel):
    model_config = _STRICT
    kind: Literal["uniform", "random_phase", "file", "continue"] = "uniform"
    k_cut: float = Field(default=15.0, gt=0, le=1e6,
                         description="the cut-off of the initial spectrum (unset: grid.k_max)")
    amplitude: float = Field(default=1.0, ge=1.0, le=1.0,
                             description="the start is scaled onto C(t0), so its amplitude "
                                         "cancels; set constraint.c0 instead")
    velocity: Literal["rest", "consistent", "oscillator", "keep"] = "rest"
    seed: Optional[int] = Field(default=None, ge=0, le=2 ** 63 - 1)
    correlation: Optional[float] = Field(default=None, gt=0, le=1e6,
                                         description="the phase correlation length in k")
    file: Optional[str] = None
    snapshot: int = Field(default=-1, ge=-1_000_000, le=1_000_000)  # with an .h5 initial.file: which spectrum

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "random_phase" and self.seed is None:
            raise ValueError("initial.seed is required for kind = \"random_phase\"")
        if self.seed is not None and self.kind != "random_phase":
            raise ValueError("initial.seed belongs to kind = \"random_phase\"")
        if self.correlation is not None and self.kind != "random_phase":
            raise ValueError("initial.correlation belongs to kind = \"random_phase\"")
        if self.kind in ("file", "continue") and not self.file:
            raise ValueError(f"initial.file is required for kind = \"{self.kind}\"")
        if self.file is not None and self.kind not in ("file", "continue"):
            raise ValueError(f"initial.file belongs to kind = \"file\" or \"continue\", not {self.kind!r}")
        if self.snapshot != -1 and not (self.kind == "file" and str(self.file).endswith((".h5", ".hdf5"))):
            raise ValueError("initial.snapshot belongs to kind = \"file\" with a run file (.h5)")
        if self.kind in ("file", "continue") and self.k_cut != 15.0:
            raise ValueError(f"initial.k_cut = {self.k_cut}: kind = {self.kind!r} takes the "
                             "file's spectrum, which has no cut-off to set")
        if self.kind == "continue" and not str(self.file).endswith((".h5", ".hdf5")):
            raise ValueError(f"initial.file = {self.file!r}: kind = \"continue\" needs a run file (.h5)")
        if self.velocity == "keep" and self.kind != "continue":
            raise ValueError("initial.velocity = \"keep\" needs kind = \"continue\"")
        if self.kind == "continue" and self.velocity not in ("rest", "keep"):
            raise ValueError(f"initial.velocity = {self.velocity!r}: a continued run starts from "
                             "\"rest\" or keeps its velocities (\"keep\")")
        if self.velocity == "oscillator" and self.kind != "random_phase":
            raise ValueError("initial.velocity = \"oscillator\" needs kind = \"random_phase\"")
        return self


class ConstraintConfig(BaseModel):
    model_config = _STRICT
    n: float = Field(default=0.0, ge=0, le=10, description="the exponent of C = c0 t^n")
    c0: float = Field(default=1.0, ge=1e-200, le=1e200,
                      description="C's scale (amplitudes go like sqrt(c0): keep them far from "
                                  "under- and overflow)")


class TimeConfig(BaseModel):
    model_config = _STRICT
    t0: float = Field(default=0.0, ge=0, le=1e100)
    t_end: float = Field(gt=0, le=1e300)
    h_omega: float = Field(default=DEFAULT_H_OMEGA, gt=0, lt=MAX_H_OMEGA,
                           description="h omega_max of the stiffest mode, on a fixed grid and "
                                       "on every band (RATTLE is unstable from 2)")


class OutputConfig(BaseModel):
    model_config = _STRICT
    first: float = Field(default=1e-2, gt=0, le=1e300)
    per_decade: int = Field(default=20, ge=1, le=10_000)
    spectra_per_decade: int = Field(default=1, ge=0, le=1000)


class RemeshConfig(BaseModel):
    """[remesh]: a band of modes that follows k* (coarsen.remesh). The defaults are the band the
    late-time study chose by its error budget (trigonometric band step, top kappa_top t^(-2/5)
    with kappa_top = 17.5, never below 3 k*, taper 1.5; the step is [time] h_omega). The band's
    first grid, its largest spacing and its step come from [grid] and [time], like a fixed
    grid's (``coarsen.remesh.RemeshParams`` holds both). See ``coarsen.remesh.RemeshParams``
    for what each key does."""

    model_config = _STRICT
    enabled: bool = True
    treatment: Literal["adiabatic", "frozen", "plain", "schedule"] = "adiabatic"
    beta: float = Field(default=10.0, gt=1, le=1000,
                        description="the band top beta k* must lie above k*")
    follow: Literal["similarity", "kstar"] = "similarity"
    kappa_top: float = Field(default=17.5, ge=0, le=1e6,
                             description="K t^(2/5) of the band top (0: beta k* t^(2/5) at the "
                                         "first remesh)")
    beta_min: float = Field(default=3.0, gt=1, le=1000,
                            description="the band top beta_min k* must lie above k*")
    taper: float = Field(default=1.5, gt=1, le=10,
                         description="the window from K / taper to K; wider than a decade "
                                     "(taper > 10) its stability bound 2 taper sqrt(|P|) would "
                                     "set the band top instead of kappa_top")
    growth: float = Field(default=2.0, gt=1, le=10,
                          description="a band is laid out for growth * t; more than a decade "
                                      "ahead is not a band that follows k*")
    ticks_per_decade: int = Field(default=20, ge=5, le=1000,
                                  description="a remesh comes up to 10^(1/ticks) after the time "
                                              "its band was designed for, at most 1.6")
    phase: float = Field(default=0.5, gt=0, le=math.pi,
                         description="the neighbour phase step; above pi the band aliases")
    ppd: float = Field(default=200.0, ge=1, le=100_000, description="geometric nodes per decade")
    k_min: float = Field(default=1e-7, ge=1e-30, le=1e6,
                         description="the lowest node of the first band (w k^5 there must stay "
                                     "a normal double)")
    bottom: Literal["frozen", "fixed"] = "frozen"
    frozen_tol: float = Field(default=1e-4, ge=1e-10, lt=0.1,
                              description="the modes below the bottom differ from their start "
                                          "by less than this; the bottom goes like its cube "
                                          "root, and below 1e-10 sinks to where w k^5 leaves "
                                          "double precision")
    kernel: Literal["rattle", "trig"] = "trig"
    tau_omega: float = Field(default=20.0, ge=2 * math.pi, le=1e4,
                             description="the out-band's P filter time tau_omega / K^(5/2) must "
                                         "average P over at least one period 2 pi / K^(5/2) of "
                                         "the band's stiffest mode")
    t_first: float = Field(default=2.0, ge=0.1, le=1e300,
                           description="no remesh before this time (k* is not formed on a "
                                       "flat start before t ~ 1)")
    n_moments: int = Field(default=24, ge=17, le=200,
                           description="terms of the out-band's P-series, which converges like "
                                       "4^-j (the band top keeps K >= 2 taper sqrt(|P|)): 17 "
                                       "terms reach the 1e-10 the remesh checks")
    early_h_omega: float = Field(default=0.1, gt=0, lt=MAX_H_OMEGA,
                                 description="h omega of the bands made before early_until (the "
                                             "smaller of it and time.h_omega): a long early step's "
                                             "error stays in k*")
    early_until: float = Field(default=10.0, ge=0, le=1e300,
                               description="bands made before this time step at early_h_omega "
                                           "(0: never)")

    def table(self) -> dict:
        """The band's keys (everything but ``enabled``), as ``coarsen.remesh.RemeshParams``
        takes them."""
        return {k: v for k, v in self.model_dump().items() if k != "enabled"}

    def unused(self) -> list[tuple[str, str]]:
        """(key, why) of the keys set away from their defaults that the band chosen by the
        other keys does not read (a remeshed run refuses them)."""
        out = []
        default = {k: f.default for k, f in RemeshConfig.model_fields.items()}

        def off(key, why):
            if getattr(self, key) != default[key]:
                out.append((key, why))
        if self.treatment == "schedule":
            for key in ("beta", "follow", "kappa_top", "beta_min", "taper", "growth", "phase",
                        "ppd", "k_min", "bottom", "frozen_tol", "tau_omega", "t_first",
                        "n_moments"):
                off(key, "treatment = \"schedule\" lays out its own grids once per decade")
            return out
        if self.follow == "kstar":
            off("kappa_top", "follow = \"kstar\" puts the band top at beta k*")
            off("beta_min", "follow = \"kstar\" puts the band top at beta k*")
        elif self.kappa_top > 0:
            off("beta", f"the band top is kappa_top t^(-2/5) (kappa_top = {self.kappa_top:g}); "
                        "beta sets it only with kappa_top = 0 or follow = \"kstar\"")
        if self.bottom == "fixed":
            off("frozen_tol", "bottom = \"fixed\" keeps k_min")
        return out


MOVED = {("remesh", "h_omega"): "time.h_omega", ("remesh", "dk_max"): "grid.dk"}
"""Keys that moved: a remeshed band's step is [time] h_omega and its largest spacing [grid] dk,
as on a fixed grid. A config that still sets them is refused; a stored config is migrated."""

LEGACY_REMESH = dict(treatment="adiabatic", beta=10.0, follow="similarity", kappa_top=0.0,
                     beta_min=4.0, taper=2.0, growth=2.0, phase=0.5, ppd=200.0, k_min=1e-7,
                     bottom="frozen", frozen_tol=1e-4, kernel="rattle", tau_omega=20.0,
                     t_first=2.0, n_moments=24, ticks_per_decade=20, h_omega=0.1,
                     dk_max=1.0 / 400.0, early_h_omega=0.1, early_until=0.0)
"""What an unset [remesh] key meant in a run file written before the study's band became the
default (a stored config with null [remesh] values, or one that holds a moved key)."""


class RunConfig(BaseModel):
    """A whole run: validated, immutable, hashable through ``canonical_json``."""

    model_config = _STRICT
    grid: GridConfig
    initial: InitialConfig = InitialConfig()
    constraint: ConstraintConfig = ConstraintConfig()
    time: TimeConfig
    output: OutputConfig = OutputConfig()
    remesh: Optional[RemeshConfig] = None

    @property
    def remeshing(self) -> bool:
        return self.remesh is not None and self.remesh.enabled

    def without_remesh(self) -> "RunConfig":
        """The same run on the initial grid throughout (the brute-force reference)."""
        if not self.remeshing:
            return self
        data = self.model_dump()
        data["remesh"]["enabled"] = False
        return parse_config(data)

    @model_validator(mode="before")
    @classmethod
    def _k_cut_from_grid(cls, data):
        """An unset initial.k_cut of a uniform or random_phase start is the grid's top: the
        start fills the grid (both methods start on it)."""
        if isinstance(data, dict) and isinstance(data.get("grid", {}), dict) \
                and isinstance(data.get("initial", {}), dict):
            ini = dict(data.get("initial") or {})
            k_max = (data.get("grid") or {}).get("k_max", GridConfig.model_fields["k_max"].default)
            if "k_cut" not in ini and ini.get("kind", "uniform") in ("uniform", "random_phase") \
                    and isinstance(k_max, (int, float)) and not isinstance(k_max, bool):
                ini["k_cut"] = k_max
                data = {**data, "initial": ini}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        t, g, ini, r = self.time, self.grid, self.initial, self.remesh
        if t.t_end <= t.t0:
            raise ValueError(f"time.t_end = {t.t_end} must be > time.t0 = {t.t0}")
        if self.constraint.n > 0 and t.t0 <= 0:
            raise ValueError(f"time.t0 = {t.t0}: with constraint.n = {self.constraint.n} "
                             "C(t0) = 0 would force a = 0; start at t0 > 0")
        if self.constraint.n > 0:  # C, C', C'' in double precision over the run (t0 to t_end)
            from coarsen.engine.modes.constraint import Constraint

            con = Constraint(n=self.constraint.n, c0=self.constraint.c0)
            for key, when in (("time.t0", t.t0), ("time.t_end", t.t_end)):
                bad = con.unrepresentable(when)
                if bad:
                    raise ValueError(f"{key} = {when}: with constraint.n = {self.constraint.n} "
                                     f"and c0 = {self.constraint.c0}, {bad} in double "
                                     "precision; start later or end sooner")
        if ini.kind in ("uniform", "random_phase") and ini.k_cut > g.k_max * (1 + 1e-12):
            raise ValueError(f"initial.k_cut = {ini.k_cut} > grid.k_max = {g.k_max}: the start "
                             "would be cut at k_max; raise grid.k_max (both methods start on "
                             "that grid)")
        first = g.dk if g.kind == "uniform" else g.k_min
        if ini.kind in ("uniform", "random_phase") and ini.k_cut < first * (1 - 1e-12):
            raise ValueError(f"initial.k_cut = {ini.k_cut} is below the grid's first node "
                             f"{first}: the start would be zero on it")
        if self.remeshing:
            if g.kind != "uniform":
                raise ValueError("grid.kind = \"geometric\": a remeshed band lays out its own "
                                 "nodes; give a uniform grid (grid.dk is the band's largest "
                                 "spacing, grid.k_max its first top)")
            for key, why in r.unused():
                raise ValueError(f"remesh.{key} = {getattr(r, key)!r} has no effect: {why}")
            if r.k_min > g.dk * (1 + 1e-12):
                raise ValueError(f"remesh.k_min = {r.k_min} is above grid.dk = {g.dk}: the first "
                                 "band must hold every mode of the grid the problem starts on")
            if r.treatment == "adiabatic" and r.tau_omega < t.h_omega:
                raise ValueError(f"remesh.tau_omega = {r.tau_omega}: the out-band's P filter "
                                 f"time must span at least one band step (time.h_omega = "
                                 f"{t.h_omega})")
            if ini.kind == "random_phase" and ini.correlation is None:
                raise ValueError("initial.correlation is required to remesh a random_phase "
                                 "start: phases drawn node by node are not a function of k and "
                                 "cannot be moved to a new band")
        _check_cost(self)
        return self

    def canonical_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    def hash(self) -> str:
        """SHA-256 of the canonical JSON: identifies the physics and numerics of a run."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    def with_t_end(self, t_end: float) -> "RunConfig":
        data = self.model_dump()
        data["time"]["t_end"] = t_end
        return parse_config(data)


def _check_cost(cfg: RunConfig) -> None:
    """Refuse a run whose step count or band size no run can take (``MAX_STEPS``,
    ``MAX_MODES``), estimated from the config alone."""
    t, g = cfg.time, cfg.grid
    if cfg.initial.kind == "continue" and not cfg.remeshing:
        return  # the continued run's own grid sets the step
    omega = g.k_max ** 2.5
    if not cfg.remeshing:
        steps = (t.t_end - t.t0) * omega / t.h_omega
        span = "time.t_end - time.t0"
    else:
        r = cfg.remesh
        first = max(r.t_first, t.t0)
        # the first band (top k_max) runs to the first remesh; then, for a band that follows
        # the similarity scale, steps per remesh are flat: growth * kappa_top^(5/2) / h_omega
        steps = (min(t.t_end, 1.6 * r.growth * first) - t.t0) * omega / t.h_omega
        if r.kappa_top > 0 and r.follow == "similarity" and t.t_end > first:
            steps = max(steps, r.growth * r.kappa_top ** 2.5 / t.h_omega)
        span = "the first band's time (to remesh.growth * remesh.t_first)"
        modes = (g.k_max ** 2.5 * r.growth * first / r.phase + g.k_max / g.dk
                 + r.ppd * math.log10(g.k_max / r.k_min))
        if not modes <= MAX_MODES:
            raise ValueError(f"the first band would hold ~{modes:.3g} modes (more than "
                             f"{MAX_MODES:g}): raise remesh.phase or grid.dk, or lower remesh.ppd")
    if not steps <= MAX_STEPS:
        raise ValueError(f"time.h_omega = {t.h_omega!r}: {span} takes ~{steps:.3g} steps of "
                         f"h = h_omega / k_max^(5/2), more than 2^53 (no run can take them)")


_TABLES = {"grid": GridConfig, "initial": InitialConfig, "constraint": ConstraintConfig,
           "time": TimeConfig, "output": OutputConfig, "remesh": RemeshConfig}

_TYPES = {"float_type": "must be a number (a boolean or a string is not)",
          "float_parsing": "must be a number", "int_type": "must be an integer (no fraction, "
          "no boolean)", "int_from_float": "must be an integer (no fraction)",
          "bool_type": "must be true or false", "string_type": "must be a string",
          "finite_number": "must be finite", "model_type": "must be a table",
          "dict_type": "must be a table"}


def _describe(err) -> str:
    loc = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "extra_forbidden":
        moved = MOVED.get(tuple(err["loc"]))
        if moved:
            return (f"{loc!r} has moved to {moved}: a remeshed band takes its step and largest "
                    f"spacing from [time] and [grid], like a fixed grid")
        return f"unknown key {loc!r}" + (f" (= {err['input']!r})" if not isinstance(err['input'], dict) else "")
    if err["type"] == "missing":
        return f"missing required key {loc!r}"
    msg = _TYPES.get(err["type"], msg)
    if len(err["loc"]) == 2 and err["loc"][0] in _TABLES:
        field = _TABLES[err["loc"][0]].model_fields.get(err["loc"][1])
        if field is not None and field.description and err["type"] in (
                "greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            msg = f"{msg} ({field.description})"
    if loc:
        return f"{loc} = {err.get('input')!r}: {msg}"
    return msg


def parse_config(data: dict) -> RunConfig:
    """Validate a mapping (as read from TOML); raise ConfigError with a one-line message."""
    if not isinstance(data, dict):
        raise ConfigError(f"config must be a table, got {type(data).__name__}")
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = _describe(errors[0]).replace("\n", " ")
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ConfigError(f"config: {first}{more}") from None


def migrate_stored(data: dict) -> dict:
    """A config as stored in a run file, brought to this version's schema with the same
    meaning (a copy). Run files of earlier versions store every [remesh] key, null where unset:
    those take the defaults of their time (``LEGACY_REMESH``); the moved keys go to where they
    live now (a remeshed run's band step to time.h_omega, its largest spacing to grid.dk, its
    first top, k_cut, to grid.k_max); keys that had no effect (a cut-off above a fixed grid's
    top, an amplitude, a band key the band did not read) take the values that say so."""
    data = copy.deepcopy(data)
    if not isinstance(data, dict):
        return data
    ini = data.get("initial")
    rem = data.get("remesh")
    if isinstance(rem, dict) and (any(v is None for v in rem.values())
                                  or any(key in rem for _, key in MOVED)):
        for key, val in LEGACY_REMESH.items():
            if rem.get(key) is None:
                rem[key] = val
        h_omega, dk_max = rem.pop("h_omega"), rem.pop("dk_max")
        if rem.get("enabled", True) and isinstance(data.get("time"), dict):
            data["time"]["h_omega"] = h_omega
            kind = (ini or {}).get("kind", "uniform")
            k_top = (ini or {}).get("k_cut", 15.0) if kind in ("uniform", "random_phase") \
                else (data.get("grid") or {}).get("k_max", 15.0)
            data["grid"] = {"kind": "uniform", "dk": min(dk_max, k_top), "k_max": k_top,
                            "k_min": None, "n_modes": None}
        try:
            unused = RemeshConfig.model_validate(
                {**rem, **{k: v for k, v in LEGACY_REMESH.items() if k not in rem}}).unused()
        except ValidationError:
            unused = []
        for key, _ in unused:
            rem[key] = RemeshConfig.model_fields[key].default
    if isinstance(ini, dict):
        grid = data.get("grid") or {}
        if ini.get("amplitude") is not None:
            ini["amplitude"] = 1.0
        if ini.get("kind") in ("uniform", "random_phase") and isinstance(grid.get("k_max"), float) \
                and isinstance(ini.get("k_cut"), float) and ini["k_cut"] > grid["k_max"]:
            ini["k_cut"] = grid["k_max"]  # a fixed grid cut the start at its top
        if ini.get("kind") != "random_phase":
            ini["seed"] = None
    return data


def legacy_config(data: dict) -> dict:
    """A config written in the keys and defaults of the versions before the study's band became
    the default (its [remesh] table may set h_omega and dk_max; what it leaves unset means
    ``LEGACY_REMESH``), in this version's keys with the same meaning (``migrate_stored``): for
    the study scripts that measured that band."""
    data = copy.deepcopy(data)
    rem = data.get("remesh") if isinstance(data, dict) else None
    if isinstance(rem, dict):
        for key in LEGACY_REMESH:
            rem.setdefault(key, None)
    return migrate_stored(data)


def parse_stored(data: dict) -> RunConfig:
    """``parse_config`` of a config read back from a run file (``migrate_stored`` first)."""
    return parse_config(migrate_stored(data))


def set_dotted(data: dict, dotted: str, value, where: str = "config") -> None:
    """Set ``data["a"]["b"] = value`` for ``dotted = "a.b"`` (tables made as needed, a table
    that is None, e.g. an absent [remesh], becomes one); a mapping value is merged key by key
    (an empty one makes an empty table: ``remesh = {}`` turns remeshing on with its defaults)."""
    parts = dotted.split(".")
    node = data
    for p in parts[:-1]:
        if not isinstance(node, dict):
            break
        if node.get(p) is None:
            node[p] = {}
        node = node[p]
    if not isinstance(node, dict) or not all(parts):
        raise ConfigError(f"{where}: {dotted!r} is not a config key")
    last = parts[-1]
    if isinstance(value, Mapping):
        if not isinstance(node.get(last), dict):
            node[last] = {}
        for key, val in value.items():
            set_dotted(data, f"{dotted}.{key}", val, where)
    else:
        node[last] = value


def with_overrides(cfg: RunConfig, overrides: Mapping, where: str = "config",
                   base_dir: Path | None = None) -> RunConfig:
    """``cfg`` with dotted-key overrides (``{"grid.dk": 0.005, "time": {"t_end": 100.0}}``),
    validated as a whole; ConfigError (one line) names the bad key or value. A relative
    ``initial.file`` given here is taken relative to ``base_dir`` (default: the working folder)."""
    if not overrides:
        return cfg
    data = copy.deepcopy(cfg.model_dump(mode="json"))
    for key, val in overrides.items():
        if not isinstance(key, str) or not key:
            raise ConfigError(f"{where}: override key {key!r} is not a dotted config key")
        set_dotted(data, key, val, where)
    out = parse_config(data)
    if out.initial.kind in ("file", "continue") and out.initial.file != cfg.initial.file:
        out = resolve_initial_file(data, base_dir or Path.cwd())
    return out


def check_t_end(cfg: RunConfig, t_end) -> RunConfig:
    """``cfg`` run to ``t_end`` instead (None: unchanged); the option's one-line errors."""
    if t_end is None:
        return cfg
    if isinstance(t_end, bool) or not isinstance(t_end, (int, float)) or not (
            math.isfinite(t_end) and t_end > 0):
        raise ConfigError(f"--t-end = {t_end!r} must be a finite positive time")
    if t_end <= cfg.time.t0:
        raise ConfigError(f"--t-end = {t_end!r} must be > time.t0 = {cfg.time.t0!r}")
    return cfg.with_t_end(float(t_end))


def resolve_initial_file(data: dict, base_dir: Path) -> RunConfig:
    """The config ``data`` (kind "file" or "continue") with initial.file made absolute
    (relative to ``base_dir``) and checked to exist."""
    given = data["initial"]["file"]
    spec = Path(given)
    if not spec.is_absolute():
        spec = (base_dir / spec).resolve()
    if not spec.exists():
        raise ConfigError(f"initial.file = {given!r}: file not found ({spec})")
    data["initial"]["file"] = str(spec)
    return parse_config(data)


def load_config(path) -> RunConfig:
    """Read and validate a TOML config file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    cfg = parse_config(data)
    if cfg.initial.kind in ("file", "continue"):
        cfg = resolve_initial_file(data, path.parent)
    return cfg


def stored_config(record, source="run file") -> RunConfig:
    """The config a run file was made with (``record``: a ``coarsen.io.runfile.RunRecord``, or
    anything with its ``config_json`` and ``config_hash``). The stored hash is checked against the stored text
    (what was written), not against the text re-made by this version: a file written before an
    optional config field existed re-serialises with that field at its default, and must still
    resume; and it is migrated to this version's keys (``coarsen.config.migrate_stored``: a key
    that moved, a default that changed). Compare configs by ``stored_config(record).hash()``,
    never by the stored hash."""
    if hashlib.sha256(record.config_json.encode()).hexdigest() != record.config_hash:
        raise CoarsenError(f"{source}: stored config does not match its hash")
    try:
        return parse_stored(json.loads(record.config_json))
    except (ValueError, ConfigError) as exc:
        raise CoarsenError(f"{source}: stored config is unreadable: {exc}") from None
