"""A run's own error bars: the refinements that dominate its error budget, run beside it, and
the estimate made from them at every output.

What: for a run config, ``ErrorEstimate`` names the refined configs (``refinements``) and, from
the series of the run and of its refined runs, makes the ``*_error`` series (``combine``):

    kstar_error               error estimate of k*
    kstar_compensated_error   error estimate of k* t^(2/5)
    P_mean_error              error estimate of P_mean
    kstar_robust_error        error estimate of the robust k* (coarsen.wavenumber)

The estimate of a quantity q at an output time t is the sum over the refined runs r of
|q_r(t) - q(t)|: the l1 norm of the differences, never smaller than the largest one, so two
refinements whose changes have opposite signs do not cancel. Each refined run's series is read at
the run's own output times by linear interpolation between its neighbouring rows (the output
schedule is a function of the config, the same for every refinement; a row lies on the step
nearest its output time, so the row times of runs with different steps differ by up to half a
step, which would otherwise be read as an error of k*).

The refinements (``refinements``):

    fixed grid        "dk/2"       grid.dk / 2 (grid.n_modes x 2 on a geometric grid)
                      "h/2"        time.h_omega / 2
    remeshed band     "step/2"     remesh.h_omega / 2
                      "spacing/2"  remesh.ppd x 2, remesh.phase / 2, remesh.dk_max / 2

Each costs about twice the run (twice the steps, or twice the modes), so an estimated run costs
about five times a plain one. The band's other refinements of the late-time error budget (a band
twice as wide, a lower bottom, remeshing twice as often) are left out: a band twice as wide
costs ~11x (twice the modes, a step 2^(5/2) shorter), and the others change k* far less than
the step and the spacing.

Why a module of its own: the run loop does not know that it is being estimated. The job layer
(``coarsen.job``) runs the refined configs to run files of their own beside the run file
(``sidecar``), checkpointed and resumed like any run, and writes the combined series into the run
file once they are all finished; a run file that asks for an estimate records its refinements
(``RunRecord.error_estimate``, ``to_json``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

KSTAR_EXPONENT = 0.4

QUANTITIES = ("kstar", "kstar_compensated", "P_mean", "kstar_robust")
"""What is estimated; ``<name>_error`` is its series in the run file."""
ERROR_SERIES = tuple(f"{q}_error" for q in QUANTITIES)


@dataclass(frozen=True)
class Refinement:
    """One refined run: a name ("step/2"), a file-name slug and the dotted config overrides."""

    name: str
    overrides: dict

    @property
    def slug(self) -> str:
        return self.name.replace("/", "_").replace(" ", "_")


def refinements(cfg) -> tuple[Refinement, ...]:
    """The refined runs that estimate ``cfg``'s error (see the module docstring), with their
    overrides computed from the effective parameters of ``cfg`` (a key left unset refines its
    default)."""
    if cfg.remeshing:
        from coarsen.remesh.params import params_from_config

        p = params_from_config(cfg.remesh.table())
        return (Refinement("step/2", {"remesh.h_omega": p.h_omega / 2}),
                Refinement("spacing/2", {"remesh.ppd": p.ppd * 2, "remesh.phase": p.phase / 2,
                                         "remesh.dk_max": p.dk_max / 2}))
    g = cfg.grid
    space = ({"grid.dk": g.dk / 2} if g.kind == "uniform" else {"grid.n_modes": 2 * g.n_modes})
    return (Refinement("dk/2", space), Refinement("h/2", {"time.h_omega": cfg.time.h_omega / 2}))


def refined_config(cfg, refinement: Refinement):
    """``cfg`` with the refinement's overrides (validated as any config)."""
    from coarsen.config import with_overrides

    return with_overrides(cfg, refinement.overrides, where="error estimate")


def sidecar(out, refinement: Refinement) -> Path:
    """The run file of a refined run of the run file ``out``: ``<stem>.refined/<slug>.h5``
    beside it (``run.h5`` -> ``run.refined/step_2.h5``)."""
    out = Path(out)
    return out.with_name(out.stem + ".refined") / f"{refinement.slug}.h5"


def _on_times(t, t_ref, y_ref):
    """``y_ref`` (on the increasing times ``t_ref``) at the times ``t``, linearly interpolated
    (exact at a shared time); NaN outside ``t_ref``'s span."""
    t_ref = np.asarray(t_ref, dtype="f8")
    if t_ref.size == 0:
        return np.full(np.shape(t), np.nan)
    return np.interp(np.asarray(t, dtype="f8"), t_ref, np.asarray(y_ref, dtype="f8"),
                     left=np.nan, right=np.nan)


def quantities(series: dict) -> dict:
    """The estimated quantities (``QUANTITIES``) of a run's series, as float arrays along t."""
    t = np.asarray(series["t"], dtype="f8")
    nan = np.full(t.shape, np.nan)
    kstar = np.asarray(series.get("kstar", nan), dtype="f8")
    return {"kstar": kstar, "kstar_compensated": kstar * t ** KSTAR_EXPONENT,
            "P_mean": np.asarray(series.get("P_mean", nan), dtype="f8"),
            "kstar_robust": np.asarray(series.get("kstar_robust", nan), dtype="f8")}


class ErrorEstimate:
    """The error estimate of one run config: its refinements and how their rows combine."""

    def __init__(self, cfg, names: tuple[str, ...] | None = None):
        self.cfg = cfg
        found = refinements(cfg)
        if names is not None:
            known = {r.name: r for r in found}
            unknown = [n for n in names if n not in known]
            if unknown:
                from coarsen.errors import CoarsenError

                raise CoarsenError(f"error estimate: refinements {unknown} are not known to this "
                                   f"version (it knows {sorted(known)})")
            found = tuple(known[n] for n in names)
        self.refinements = found

    def configs(self) -> dict:
        """{refinement name: refined RunConfig}."""
        return {r.name: refined_config(self.cfg, r) for r in self.refinements}

    def to_json(self) -> str:
        """What a run file records (``RunRecord.error_estimate``): the refinements by name and
        their overrides."""
        return json.dumps({"refinements": [{"name": r.name, "overrides": r.overrides}
                                           for r in self.refinements]}, sort_keys=True)

    @classmethod
    def from_json(cls, cfg, text: str) -> "ErrorEstimate":
        names = tuple(r["name"] for r in json.loads(text)["refinements"])
        return cls(cfg, names)

    def combine(self, series: dict, refined: dict) -> dict:
        """The ``*_error`` series (``ERROR_SERIES``, float arrays along the run's t) from the
        run's series and {refinement name: its series}: at each output, sum over the refined
        runs of |q_r(t) - q(t)|, q_r read at the run's t (``_on_times``). The first row of a run
        from t0 (the start itself) has error 0 when every refined run starts from the same
        state; NaN where a refined run does not reach t."""
        t = np.asarray(series["t"], dtype="f8")
        base = quantities(series)
        total = {q: np.zeros(t.shape) for q in QUANTITIES}
        for r in self.refinements:
            s = refined[r.name]
            tr = np.asarray(s["t"], dtype="f8")
            other = quantities(s)
            for q in QUANTITIES:
                total[q] = total[q] + np.abs(_on_times(t, tr, other[q]) - base[q])
        return {f"{q}_error": total[q] for q in QUANTITIES}


def relative_cost(cfg) -> float:
    """The estimated run's compute relative to the run alone, by counting: each refinement
    doubles either the steps or the modes of the run (1 + 2 + 2 = 5)."""
    return 1.0 + 2.0 * len(refinements(cfg))


__all__ = ["ErrorEstimate", "Refinement", "refinements", "refined_config", "sidecar",
           "QUANTITIES", "ERROR_SERIES", "relative_cost"]

