"""The parameters of a remeshed run (the [remesh] table of a config), checked on construction.

The defaults are the remeshing study's choices (analysis/remesh_study.py); the treatments are

    "adiabatic"  taper + out-band share S(P) with its P-dependence (default; kept, see the study)
    "frozen"     taper + out-band share frozen at its value at removal
    "plain"      no taper: drop the modes above K, keep their instantaneous share of (A2) frozen,
                 no velocity re-projection (the issue's best simple treatment)
    "schedule"   the source's procedure (``coarsen.remesh.schedule``): uniform grids shrunk and
                 refined once per decade, modes outside dropped
"""

from __future__ import annotations

from dataclasses import dataclass

from coarsen.remesh.stepper import band_stages

TREATMENTS = ("adiabatic", "frozen", "plain", "schedule")
FOLLOW = ("similarity", "kstar")
BOTTOMS = ("frozen", "fixed")


@dataclass(frozen=True)
class RemeshParams:
    """How the band is laid out, moved and stepped (keys of the [remesh] table).

    The band top K is beta k* at the first remesh and then follows ``follow``; the window runs
    from K / taper to K; a remesh is due when t >= growth * t_last (not before t_first), and
    happens at the first time of the remesh clock 10^(j / ticks_per_decade) where it is due (the
    band's own times: outputs never move them); nodes
    keep the neighbour phase step below ``phase`` up to growth * t, with ``ppd`` geometric nodes
    per decade down to the bottom and spacing at most dk_max. The bottom is k_min on the first
    band; then ``bottom = "frozen"`` puts it where the modes below are still their initial
    state to ``frozen_tol`` (it falls like t^(-2/5), ``coarsen.remesh.band.band_bottom``), and
    ``"fixed"`` keeps k_min for the whole run. The band's step is h_omega / K^2.5 with
    ``kernel``, for a band made before ``early_until`` min(h_omega, early_h_omega) / K^2.5
    (``band_h_omega``: the start's transient needs a shorter step than the late bands, whose
    step the late-time error budget chose, and the error of a long early step stays in k*);
    the out-band's P filter has time tau_omega / K^2.5 and its share n_moments terms.
    A bad value is a ValueError that names it.
    """

    treatment: str = "adiabatic"
    beta: float = 10.0        # band top K = beta k* at the first remesh
    follow: str = "similarity"  # K then falls like t^(-2/5) ("similarity") or stays beta k* ("kstar")
    kappa_top: float = 0.0    # "similarity": K t^(2/5) for the whole run (0: beta k* t^(2/5) at the first remesh)
    beta_min: float = 4.0     # "similarity": K never below beta_min k* (then it follows k*)
    taper: float = 2.0        # window from K / taper (f = 1) to K (f = 0)
    growth: float = 2.0       # remesh when t >= growth * t_last
    ticks_per_decade: int = 20  # ... at the first time 10^(j / ticks_per_decade) where that holds (>= 5)
    phase: float = 0.5        # neighbour phase step 2.5 k^1.5 dk t_d at the design time t_d
    ppd: float = 200.0        # geometric nodes per decade at low k (sets the k* resolution: 1.1% of k*)
    k_min: float = 1e-7       # lowest node of the first band ("fixed": of every band)
    bottom: str = "frozen"    # the band bottom follows the frozen modes ("frozen") or stays k_min
    frozen_tol: float = 1e-4  # "frozen": the modes below the bottom differ from their start by < this
    dk_max: float = 1.0 / 400.0
    h_omega: float = 0.1      # h = h_omega / K^2.5 (0.35 leaves a 1e-3 error in k*; see study)
    early_h_omega: float = 0.1  # ... but min(h_omega, early_h_omega) for bands made before early_until
    early_until: float = 10.0   # (0: no early step)
    kernel: str = "rattle"    # how the band is stepped: BAND_KERNELS
    tau_omega: float = 20.0   # out-band filter time tau = tau_omega / K^2.5
    t_first: float = 2.0      # no remesh before this time
    n_moments: int = 24       # terms of the P-series of the out-band share
    k_cut: float = 15.0       # initial spectrum: uniform on 0 < k <= k_cut

    def __post_init__(self):
        if self.treatment not in TREATMENTS:
            raise ValueError(f"remesh treatment {self.treatment!r} not one of {TREATMENTS}")
        band_stages(self.kernel)
        if self.follow not in FOLLOW:
            raise ValueError(f"remesh.follow = {self.follow!r} not one of {FOLLOW}")
        if self.bottom not in BOTTOMS:
            raise ValueError(f"remesh.bottom = {self.bottom!r} not one of {BOTTOMS}")
        if not 0 < self.frozen_tol < 0.1:
            raise ValueError(f"remesh.frozen_tol = {self.frozen_tol!r} must be in (0, 0.1)")
        if not self.kappa_top >= 0:
            raise ValueError(f"remesh.kappa_top = {self.kappa_top!r} must be >= 0 (0: from beta)")
        for name in ("beta", "beta_min", "taper", "growth", "phase", "ppd", "k_min", "dk_max", "h_omega",
                     "t_first", "early_h_omega"):
            if not getattr(self, name) > 0:
                raise ValueError(f"remesh.{name} = {getattr(self, name)!r} must be > 0")
        if isinstance(self.ticks_per_decade, bool) or not isinstance(self.ticks_per_decade, int) \
                or not 5 <= self.ticks_per_decade <= 1000:
            raise ValueError(f"remesh.ticks_per_decade = {self.ticks_per_decade!r} must be an "
                             "integer in 5..1000 (a remesh comes up to 10^(1/ticks) after the "
                             "time its band was designed for, at most 1.6)")
        if not self.early_until >= 0:
            raise ValueError(f"remesh.early_until = {self.early_until!r} must be >= 0")
        if self.taper <= 1 or self.growth <= 1:
            raise ValueError("remesh.taper and remesh.growth must be > 1")


    def band_h_omega(self, t: float) -> float:
        """h omega of a band made at time t: min(h_omega, early_h_omega) before early_until,
        h_omega from then on."""
        return min(self.h_omega, self.early_h_omega) if t < self.early_until else self.h_omega


def params_from_config(table: dict | None) -> RemeshParams:
    """RemeshParams from a [remesh] table (keys = the RemeshParams fields; ``enabled`` ignored)."""
    table = dict(table or {})
    table.pop("enabled", None)
    unknown = set(table) - set(RemeshParams.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown [remesh] keys: {sorted(unknown)}")
    return RemeshParams(**table)
