"""The parameters of a remeshed run, checked on construction: the [remesh] table
(``coarsen.config.RemeshConfig``, the one place its keys, defaults and bounds live) plus the
numbers the band shares with a fixed grid ([time] h_omega, [grid] dk and k_max, [initial] k_cut).

The treatments are

    "adiabatic"  taper + out-band share S(P) with its P-dependence (default)
    "frozen"     taper + out-band share frozen at its value at removal
    "plain"      no taper: drop the modes above K, keep their instantaneous share of (A2) frozen,
                 no velocity re-projection
    "schedule"   the source's procedure (``coarsen.remesh.source``): uniform grids shrunk and
                 refined once per decade, modes outside dropped
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Optional

from pydantic import ValidationError

from coarsen.config import LEGACY_REMESH, GridConfig, InitialConfig, RemeshConfig, TimeConfig

TREATMENTS = ("adiabatic", "frozen", "plain", "schedule")
FOLLOW = ("similarity", "kstar")
BOTTOMS = ("frozen", "fixed")

_D = {name: f.default for name, f in RemeshConfig.model_fields.items()}

SHARED = {"h_omega": ("time", "h_omega"), "dk_max": ("grid", "dk"), "k_cut": ("initial", "k_cut"),
          "k_max": ("grid", "k_max")}
"""The RemeshParams fields that are not [remesh] keys: where a run config holds them."""


@dataclass(frozen=True)
class RemeshParams:
    """How the band is laid out, moved and stepped.

    The band top K is beta k* at the first remesh and then follows ``follow``; the window runs
    from K / taper to K; a remesh is due when t >= growth * t_last (not before t_first), and
    happens at the first time of the remesh clock 10^(j / ticks_per_decade) where it is due (the
    band's own times: outputs never move them); nodes keep the neighbour phase step below
    ``phase`` up to growth * t, with ``ppd`` geometric nodes per decade down to the bottom and
    spacing at most dk_max. The first band runs from k_min to k_max (default: k_cut), the
    initial spectrum uniform up to k_cut. The bottom is k_min on the first band; then
    ``bottom = "frozen"`` puts it where the modes below are still their initial state to
    ``frozen_tol`` (it falls like t^(-2/5), ``coarsen.remesh.band.band_bottom``), and
    ``"fixed"`` keeps k_min for the whole run. The band's step is h_omega / K^2.5 with
    ``kernel``, for a band made before ``early_until`` min(h_omega, early_h_omega) / K^2.5
    (``band_h_omega``: the start's transient needs a shorter step than the late bands, whose
    step the late-time error budget chose, and the error of a long early step stays in k*);
    the out-band's P filter has time tau_omega / K^2.5 and its share n_moments terms.

    Defaults and bounds are those of ``coarsen.config.RemeshConfig`` (and of [time] h_omega,
    [grid] dk and k_max, [initial] k_cut for the shared fields); a bad value is a ValueError
    with the config's one-line message. ``from_config`` builds it from a run config.
    """

    treatment: str = _D["treatment"]
    beta: float = _D["beta"]          # band top K = beta k* ("kstar"; "similarity" with kappa_top = 0)
    follow: str = _D["follow"]        # K falls like t^(-2/5) ("similarity") or stays beta k* ("kstar")
    kappa_top: float = _D["kappa_top"]  # "similarity": K t^(2/5) for the whole run (0: from beta)
    beta_min: float = _D["beta_min"]  # "similarity": K never below beta_min k* (then it follows k*)
    taper: float = _D["taper"]        # window from K / taper (f = 1) to K (f = 0)
    growth: float = _D["growth"]      # remesh when t >= growth * t_last
    ticks_per_decade: int = _D["ticks_per_decade"]  # ... at the first 10^(j / ticks) where that holds
    phase: float = _D["phase"]        # neighbour phase step 2.5 k^1.5 dk t_d at the design time t_d
    ppd: float = _D["ppd"]            # geometric nodes per decade at low k (sets the k* resolution)
    k_min: float = _D["k_min"]        # lowest node of the first band ("fixed": of every band)
    bottom: str = _D["bottom"]        # the band bottom follows the frozen modes ("frozen") or stays k_min
    frozen_tol: float = _D["frozen_tol"]  # "frozen": the modes below the bottom differ from their start by < this
    dk_max: float = 1.0 / 400.0       # largest node spacing of every band ([grid] dk)
    h_omega: float = TimeConfig.model_fields["h_omega"].default  # h = h_omega / K^2.5 ([time] h_omega)
    early_h_omega: float = _D["early_h_omega"]  # min(h_omega, this) for bands made before early_until
    early_until: float = _D["early_until"]      # (0: no early step)
    kernel: str = _D["kernel"]        # how the band is stepped: BAND_KERNELS
    tau_omega: float = _D["tau_omega"]  # out-band filter time tau = tau_omega / K^2.5
    t_first: float = _D["t_first"]    # no remesh before this time
    n_moments: int = _D["n_moments"]  # terms of the P-series of the out-band share
    k_cut: float = InitialConfig.model_fields["k_cut"].default  # initial spectrum: uniform on 0 < k <= k_cut
    k_max: Optional[float] = None     # top of the first band ([grid] k_max; None: k_cut)

    def __post_init__(self):
        from coarsen.errors import ConfigError
        from coarsen.config import _describe

        band = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in SHARED}
        checks = [(RemeshConfig, band, "remesh"),
                  (TimeConfig, {"t_end": 1.0, "h_omega": self.h_omega}, "time"),
                  (GridConfig, {"dk": self.dk_max, "k_max": self.top}, "grid"),
                  (InitialConfig, {"k_cut": self.k_cut}, "initial")]
        for model, values, table in checks:
            try:
                model.model_validate(values)
            except ValidationError as exc:
                err = exc.errors()[0]
                err = {**err, "loc": (table, *err["loc"])}
                msg = _describe(err)
                for name, (tab, key) in SHARED.items():
                    msg = msg.replace(f"{tab}.{key} =", f"remesh params {name} =")
                raise ConfigError(msg) from None
        if self.k_cut > self.top * (1 + 1e-12):
            raise ConfigError(f"k_cut = {self.k_cut} above the first band's top k_max = {self.top}")

    @property
    def top(self) -> float:
        """The top of the first band (``k_max``, default ``k_cut``)."""
        return self.k_cut if self.k_max is None else self.k_max

    def band_h_omega(self, t: float) -> float:
        """h omega of a band made at time t: min(h_omega, early_h_omega) before early_until,
        h_omega from then on."""
        return min(self.h_omega, self.early_h_omega) if t < self.early_until else self.h_omega

    @classmethod
    def from_config(cls, cfg) -> "RemeshParams":
        """The band of a run config (``coarsen.config.RunConfig`` with a [remesh] table): its
        [remesh] keys, [time] h_omega, [grid] dk and k_max, [initial] k_cut."""
        table = cfg.remesh.table() if cfg.remesh is not None else RemeshConfig().table()
        return cls(**table, **shared_from_config(cfg))


def shared_from_config(cfg) -> dict:
    """The RemeshParams fields a run config holds outside [remesh] (``SHARED``); a start from a
    file has no cut-off of its own (k_cut: the grid's top)."""
    ini = cfg.initial
    k_cut = ini.k_cut if ini.kind in ("uniform", "random_phase") else cfg.grid.k_max
    return dict(h_omega=cfg.time.h_omega, dk_max=cfg.grid.dk, k_cut=k_cut, k_max=cfg.grid.k_max)


LEGACY = {k: v for k, v in LEGACY_REMESH.items()}
"""The RemeshParams defaults of run files written before the study's band became the default
(``coarsen.config.LEGACY_REMESH``): ``RemeshParams(**LEGACY)`` is that band."""

def params_from_config(table: dict | None) -> RemeshParams:
    """RemeshParams from a [remesh]-like table (keys: the RemeshParams fields; ``enabled``
    ignored); unset keys take the defaults."""
    table = dict(table or {})
    table.pop("enabled", None)
    unknown = set(table) - {f.name for f in fields(RemeshParams)}
    if unknown:
        raise ValueError(f"unknown [remesh] keys: {sorted(unknown)}")
    return RemeshParams(**table)
