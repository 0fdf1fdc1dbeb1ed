"""A run's own error bars: the refinements that dominate its error budget, run beside it, and
the estimate made from them at every output.

What: for a run config, ``ErrorEstimate`` names the refined configs (``refinements``) and, from
the series of the run and of its refined runs, makes the ``*_error`` series (``combine``):

    kstar_error               error estimate of k*
    kstar_compensated_error   error estimate of k* t^(2/5)
    P_mean_error              error estimate of P_mean
    kstar_robust_error        error estimate of the robust k* (coarsen.engine.wavenumber)

The estimate of a quantity q at an output time t is the sum over the refined runs r of
|q_r(t) - q(t)| / (1 - 2^(-p_r)): each difference (which is the run's error less the refined
run's) scaled to the run's own error by Richardson's factor for the order p_r of the error the
refinement halves (2 for the step, whose methods are second order: 4/3, except P_mean under the
trigonometric band step, which integrates P from its velocity multiplier alone, O(h) off the
symmetric one: 1, factor 2; 1 for the spacing: 2, the order measured on a fixed grid's k*;
none for remeshing twice as often, a change of the out-band's hand-over without a known order:
1), then summed (an l1 norm, never smaller than
its largest term, so two refinements whose changes have opposite signs do not cancel) and
multiplied by ``SAFETY`` = 1.25. Each
refined run's series is read at the run's own output times by linear interpolation between its neighbouring rows (the output
schedule is a function of the config, the same for every refinement; a row lies on the step
nearest its output time, so the row times of runs with different steps differ by up to half a
step, which would otherwise be read as an error of k*). P_mean, the mean of P over the interval
since the previous row, is compared over the run's own intervals instead (``interval_means``:
each refined run's int P dt read at the run's row times): an interval whose ends are moved by
up to half a step changes its mean by about (P's change over the interval, and its oscillations)
x (offset / interval), which an interpolation of the P_mean series does not remove.

The refinements (``refinements``):

    fixed grid        "dk/2"       grid.dk / 2 (grid.n_modes x 2 on a geometric grid)
                      "h/2"        time.h_omega / 2
    remeshed band     "step/2"     time.h_omega / 2 (and remesh.early_h_omega / 2)
                      "spacing/2"  remesh.ppd x 2, remesh.phase / 2, grid.dk / 2 (the band's
                                   largest spacing)
                      "remesh x2"  remesh.growth -> sqrt(growth): remeshes twice as often

"dk/2", "h/2", "step/2" and "spacing/2" cost about twice the run each (twice the steps, or twice
the modes); "remesh x2" about the run's steps again, on bands of fewer nodes, plus twice its
remeshes. It is the one that sees the out-band's error (a start whose modes leave the band still
coherent, which the run's out-band check flags), which the step and the spacing do not change;
the coverage against brute force is in docs/results/error_estimate.md
(analysis/studies/error_estimate_validation.py). The late-time budget's other refinements are left out:
a band twice as wide costs an order of magnitude more (twice the modes, a step 2^(5/2) shorter)
and a lower bottom changes k* far less than these three.

Why a module of its own: the run loop does not know that it is being estimated. The job layer
(``coarsen.workflow.job``) runs the refined configs to run files of their own beside the run file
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

SAFETY = 1.25
"""The factor on the summed Richardson estimate (Roache's safety factor of the grid convergence
index for refinements whose order has been checked on three levels). A Richardson-scaled
difference estimates the error itself, not a bound: where one refinement dominates and is in
its asymptotic range, the sum equals the true error to a few per cent and falls below it about
half the time; the factor leaves the margin that the higher-order terms need."""

QUANTITIES = ("kstar", "kstar_compensated", "P_mean", "kstar_robust")
"""What is estimated; ``<name>_error`` is its series in the run file."""
ERROR_SERIES = tuple(f"{q}_error" for q in QUANTITIES)


def _factor(order: int) -> float:
    return 1.0 / (1.0 - 2.0 ** -order) if order > 0 else 1.0


@dataclass(frozen=True)
class Refinement:
    """One refined run: a name ("step/2"), the dotted config overrides, and the order of the
    error it halves (its difference is scaled by 1 / (1 - 2^-order); order 0: no known order,
    the difference counts once); ``orders``: (quantity, order) pairs for the quantities whose
    error it halves at another order (``factor_for``)."""

    name: str
    overrides: dict
    order: int
    orders: tuple = ()

    @property
    def factor(self) -> float:
        return _factor(self.order)

    def factor_for(self, quantity: str) -> float:
        """The Richardson factor of ``quantity``'s difference (``QUANTITIES``)."""
        return _factor(dict(self.orders).get(quantity, self.order))

    @property
    def slug(self) -> str:
        return self.name.replace("/", "_").replace(" ", "_")


def refinements(cfg) -> tuple[Refinement, ...]:
    """The refined runs that estimate ``cfg``'s error (see the module docstring), with their
    overrides computed from the effective parameters of ``cfg`` (a key left unset refines its
    default)."""
    if cfg.remeshing:
        from coarsen.remesh.params import RemeshParams

        p = RemeshParams.from_config(cfg)
        # the trigonometric band step integrates P from its velocity multiplier alone, which
        # is O(h) off the symmetric combination: int P dt, and P_mean, are first order in it
        step_orders = (("P_mean", 1),) if p.kernel == "trig" else ()
        return (Refinement("step/2", {"time.h_omega": p.h_omega / 2,
                                      "remesh.early_h_omega": p.early_h_omega / 2}, 2,
                           step_orders),
                Refinement("spacing/2", {"remesh.ppd": p.ppd * 2, "remesh.phase": p.phase / 2,
                                         "grid.dk": p.dk_max / 2}, 1),
                Refinement("remesh x2", {"remesh.growth": p.growth ** 0.5}, 0))
    g = cfg.grid
    space = ({"grid.dk": g.dk / 2} if g.kind == "uniform" else {"grid.n_modes": 2 * g.n_modes})
    return (Refinement("dk/2", space, 1),
            Refinement("h/2", {"time.h_omega": cfg.time.h_omega / 2}, 2))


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
    (exact at a shared time), and extrapolated from the two end rows for a time beyond an end by
    less than a tenth of the end interval (the last row of runs with different steps: each lies
    within half its step of the last output time); NaN further out."""
    t = np.asarray(t, dtype="f8")
    t_ref, y_ref = np.asarray(t_ref, dtype="f8"), np.asarray(y_ref, dtype="f8")
    if t_ref.size < 2:
        return np.where(t_ref.size == 1 and t == t_ref[:1], y_ref[:1], np.nan) if t_ref.size else \
            np.full(t.shape, np.nan)
    out = np.interp(t, t_ref, y_ref, left=np.nan, right=np.nan)
    for end, nb in ((0, 1), (-1, -2)):
        span = t_ref[end] - t_ref[nb]
        near = (np.abs(t - t_ref[end]) < 0.1 * abs(span)) & np.isnan(out)
        slope = (y_ref[end] - y_ref[nb]) / span
        out[near] = y_ref[end] + slope * (t[near] - t_ref[end])
    return out


def integral_at(t, t_ref, series):
    """int P dt of a run (``series``: its rows ``t_ref``, ``P_integral``, ``P``) at the times
    ``t``, each from the row nearest it: P_integral there plus the row's multiplier P times the
    offset. Meant for times within a few steps of a row (the rows of runs of one output
    schedule lie within half a step of the same output times): the error is of order
    P' offset^2 / 2, where a reading across whole output intervals would miss the multiplier's
    oscillations between rows. NaN before the first row or after the last by more than a tenth
    of the end interval."""
    t = np.asarray(t, dtype="f8")
    tr = np.asarray(t_ref, dtype="f8")
    out = np.full(t.shape, np.nan)
    if tr.size < 2 or "P_integral" not in series:
        return out
    y = np.asarray(series["P_integral"], dtype="f8")
    p = np.asarray(series["P"], dtype="f8")
    ok = (t >= tr[0] - 0.1 * (tr[1] - tr[0])) & (t <= tr[-1] + 0.1 * (tr[-1] - tr[-2]))
    j = np.clip(np.searchsorted(tr, t[ok]), 1, tr.size - 1)
    j = np.where(np.abs(t[ok] - tr[j - 1]) <= np.abs(tr[j] - t[ok]), j - 1, j)
    out[ok] = y[j] + p[j] * (t[ok] - tr[j])
    return out


def interval_means(t, t_ref, series):
    """A run's P_mean over the intervals between the rows ``t`` of another run of the same
    schedule: (int P dt at t_i - at t_(i-1)) / (t_i - t_(i-1)) from ``integral_at``; the first
    row (the start, where P_mean is the multiplier itself) reads P there. Runs with different
    steps place their rows up to half a step apart, which moves an interval mean by about
    (P's change over the interval, and its oscillations) x (offset / interval); reading the
    other run over the same interval removes that from the difference."""
    t = np.asarray(t, dtype="f8")
    integ = integral_at(t, t_ref, series)
    out = np.full(t.shape, np.nan)
    if t.size:
        out[0] = _on_times(t[:1], t_ref, np.asarray(series.get("P", series["P_mean"]),
                                                    dtype="f8"))[0]
    out[1:] = (integ[1:] - integ[:-1]) / (t[1:] - t[:-1])
    return out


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

    def __init__(self, cfg, refined: tuple[Refinement, ...] | None = None):
        self.cfg = cfg
        self.refinements = refinements(cfg) if refined is None else tuple(refined)

    def configs(self) -> dict:
        """{refinement name: refined RunConfig}."""
        return {r.name: refined_config(self.cfg, r) for r in self.refinements}

    def to_json(self) -> str:
        """What a run file records (``RunRecord.error_estimate``): the refinements by name and
        their overrides."""
        return json.dumps({"refinements": [{"name": r.name, "overrides": r.overrides,
                                            "order": r.order,
                                            "orders": [list(x) for x in r.orders]}
                                           for r in self.refinements]},
                          sort_keys=True)

    @classmethod
    def from_json(cls, cfg, text: str) -> "ErrorEstimate":
        """The estimate a run file recorded (``to_json``): its refinements as they were made,
        so a file resumed by a later version keeps its refined runs' configs."""
        now = {r.name: r for r in refinements(cfg)}
        out = []
        for r in json.loads(text)["refinements"]:
            cur = now.get(r["name"])
            order = int(r.get("order", cur.order if cur else 1))
            orders = (tuple((str(q), int(o)) for q, o in r["orders"]) if "orders" in r
                      else cur.orders if cur else ())
            out.append(Refinement(r["name"], dict(r["overrides"]), order, orders))
        return cls(cfg, tuple(out))

    def combine(self, series: dict, refined: dict) -> dict:
        """The ``*_error`` series (``ERROR_SERIES``, float arrays along the run's t) from the
        run's series and {refinement name: its series}: at each output, ``SAFETY`` times the
        sum over the refined runs of |q_r(t) - q(t)| / (1 - 2^-p_r), q_r read at the run's t (``_on_times``; P_mean
        over the run's intervals, ``interval_means``, when both series carry int P dt); the
        error of k* t^(2/5) at the run's t is that of k* times t^(2/5). The first row of a run
        from t0 (the start itself) has error 0 when every refined run starts from the same
        state; NaN where a refined run does not reach t."""
        t = np.asarray(series["t"], dtype="f8")
        base = quantities(series)
        direct = [q for q in QUANTITIES if q != "kstar_compensated"]
        total = {q: np.zeros(t.shape) for q in direct}
        for r in self.refinements:
            s = refined[r.name]
            tr = np.asarray(s["t"], dtype="f8")
            other = quantities(s)
            for q in direct:
                if q == "P_mean" and "P_integral" in s and "P" in s:
                    other_q = interval_means(t, tr, s)
                else:
                    other_q = _on_times(t, tr, other[q])
                total[q] = total[q] + r.factor_for(q) * np.abs(other_q - base[q])
        total = {q: SAFETY * v for q, v in total.items()}
        total["kstar_compensated"] = total["kstar"] * t ** KSTAR_EXPONENT
        return {f"{q}_error": total[q] for q in QUANTITIES}


def relative_cost(cfg) -> float:
    """The estimated run's mode-steps relative to the run alone, by counting: "remesh x2" takes
    the run's, every other refinement doubles the steps or the modes (fixed grid 1 + 2 + 2 = 5,
    band 1 + 2 + 2 + 1 = 6)."""
    return 1.0 + sum(1.0 if r.order == 0 else 2.0 for r in refinements(cfg))


__all__ = ["ErrorEstimate", "Refinement", "refinements", "refined_config", "sidecar",
           "QUANTITIES", "ERROR_SERIES", "relative_cost"]

