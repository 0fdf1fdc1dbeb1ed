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
    [output]      first (first output time after t0), per_decade, spectra_per_decade
    [remesh]      optional: enabled (default true when the table is present), treatment and
                  the band parameters of coarsen.remesh.RemeshParams

``load_config`` raises ``ConfigError`` with a one-line message naming the key and the value.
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

from coarsen.errors import ConfigError
from coarsen.kernels.steps import DEFAULT_H_OMEGA, MAX_H_OMEGA

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class GridConfig(BaseModel):
    model_config = _STRICT
    kind: Literal["uniform", "geometric"] = "uniform"
    dk: Optional[float] = Field(default=None, gt=0)
    k_max: float = Field(default=15.0, gt=0)
    k_min: Optional[float] = Field(default=None, gt=0)
    n_modes: Optional[int] = Field(default=None, ge=2, le=50_000_000)

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "uniform":
            if self.dk is None:
                raise ValueError("grid.dk is required for a uniform grid")
            if self.dk > self.k_max:
                raise ValueError(f"grid.dk = {self.dk} must not exceed grid.k_max = {self.k_max}")
            if self.k_min is not None or self.n_modes is not None:
                raise ValueError("grid.k_min and grid.n_modes belong to kind = \"geometric\"")
            if self.k_max / self.dk > 50_000_000:
                raise ValueError(f"grid.k_max / grid.dk = {self.k_max / self.dk:.3g} modes is too many")
        else:
            if self.k_min is None or self.n_modes is None:
                raise ValueError("a geometric grid needs grid.k_min and grid.n_modes")
            if self.k_min >= self.k_max:
                raise ValueError(f"grid.k_min = {self.k_min} must be < grid.k_max = {self.k_max}")
            if self.dk is not None:
                raise ValueError("grid.dk belongs to kind = \"uniform\"")
        return self


class InitialConfig(BaseModel):
    model_config = _STRICT
    kind: Literal["uniform", "random_phase", "file", "continue"] = "uniform"
    k_cut: float = Field(default=15.0, gt=0)
    amplitude: float = Field(default=1.0, gt=0)
    velocity: Literal["rest", "consistent", "oscillator", "keep"] = "rest"
    seed: Optional[int] = Field(default=None, ge=0)
    correlation: Optional[float] = Field(default=None, gt=0)  # random_phase: phase correlation length in k
    file: Optional[str] = None
    snapshot: int = -1  # with an .h5 run file as initial.file: which spectrum (-1 = last)

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "random_phase" and self.seed is None:
            raise ValueError("initial.seed is required for kind = \"random_phase\"")
        if self.correlation is not None and self.kind != "random_phase":
            raise ValueError("initial.correlation belongs to kind = \"random_phase\"")
        if self.kind in ("file", "continue") and not self.file:
            raise ValueError(f"initial.file is required for kind = \"{self.kind}\"")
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
    n: float = Field(default=0.0, ge=0)
    c0: float = Field(default=1.0, gt=0)


class TimeConfig(BaseModel):
    model_config = _STRICT
    t0: float = Field(default=0.0, ge=0)
    t_end: float = Field(gt=0)
    h_omega: float = Field(default=DEFAULT_H_OMEGA, gt=0, lt=MAX_H_OMEGA)


class OutputConfig(BaseModel):
    model_config = _STRICT
    first: float = Field(default=1e-2, gt=0)
    per_decade: int = Field(default=20, ge=1, le=10_000)
    spectra_per_decade: int = Field(default=1, ge=0, le=1000)


class RemeshConfig(BaseModel):
    """[remesh]: a band of modes that follows k* (coarsen.remesh). Unset keys take the
    defaults of ``coarsen.remesh.RemeshParams``, chosen by the remeshing study."""

    model_config = _STRICT
    enabled: bool = True
    treatment: Optional[Literal["adiabatic", "frozen", "plain", "schedule"]] = None
    beta: Optional[float] = Field(default=None, gt=1)
    follow: Optional[Literal["similarity", "kstar"]] = None
    kappa_top: Optional[float] = Field(default=None, ge=0)
    beta_min: Optional[float] = Field(default=None, gt=1)
    taper: Optional[float] = Field(default=None, gt=1)
    growth: Optional[float] = Field(default=None, gt=1)
    phase: Optional[float] = Field(default=None, gt=0)
    ppd: Optional[float] = Field(default=None, gt=0)
    k_min: Optional[float] = Field(default=None, gt=0)
    bottom: Optional[Literal["frozen", "fixed"]] = None
    frozen_tol: Optional[float] = Field(default=None, gt=0, lt=0.1)
    dk_max: Optional[float] = Field(default=None, gt=0)
    h_omega: Optional[float] = Field(default=None, gt=0, lt=MAX_H_OMEGA)
    early_h_omega: Optional[float] = Field(default=None, gt=0, lt=MAX_H_OMEGA)
    early_until: Optional[float] = Field(default=None, ge=0)
    kernel: Optional[Literal["rattle", "trig"]] = None
    tau_omega: Optional[float] = Field(default=None, gt=0)
    t_first: Optional[float] = Field(default=None, gt=0)
    n_moments: Optional[int] = Field(default=None, ge=1, le=200)

    def table(self) -> dict:
        """The keys that were set, as coarsen.remesh.params_from_config takes them."""
        return {k: v for k, v in self.model_dump().items() if v is not None and k != "enabled"}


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

    @model_validator(mode="after")
    def _consistent(self):
        if self.time.t_end <= self.time.t0:
            raise ValueError(f"time.t_end = {self.time.t_end} must be > time.t0 = {self.time.t0}")
        if self.constraint.n > 0 and self.time.t0 <= 0:
            raise ValueError(f"time.t0 = {self.time.t0}: with constraint.n = {self.constraint.n} "
                             "C(t0) = 0 would force a = 0; start at t0 > 0")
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


def _describe(err) -> str:
    loc = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "extra_forbidden":
        return f"unknown key {loc!r}" + (f" (= {err['input']!r})" if not isinstance(err['input'], dict) else "")
    if err["type"] == "missing":
        return f"missing required key {loc!r}"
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
        first = _describe(errors[0])
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ConfigError(f"config: {first}{more}") from None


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
