"""Ensembles of random initial wrinkles: ``coarsen ensemble CONFIG --seeds 1:64``.

One random-phase config run for many seeds, each to its own checkpointed run file
(``DIR/seed-NNNN.h5``, through ``coarsen.workflow.sweep``: finished runs are skipped, unfinished ones
resumed, on a local process pool or a dask.distributed scheduler), then a summary file
``DIR/summary.h5`` with, at every output time, the ensemble mean, standard deviation and a 95%
bootstrap confidence interval of the mean of

    kstar_t25         k* t^(2/5)              (argmax k*, series ``kstar``)
    kstar_robust_t25  k_r t^(2/5)             (series ``kstar_robust``, coarsen.engine.wavenumber)
    P_mean_t45        P_mean t_mid^(4/5)      (P averaged over each output interval, at its midpoint)

The confidence interval is the studentized bootstrap (bootstrap-t) of the mean, 9999 resamples
from a seeded numpy generator (``bootstrap_ci``), so a summary is a function of its run files
alone. Why not scipy.stats.bootstrap's BCa or percentile intervals: both use the plug-in
standard error and normal-like quantiles, so at the ensemble sizes of interest they are too
narrow for skewed data, while the bootstrap-t is second-order accurate for skewed data too (and
needs no t-table). The synthetic study that shows it draws lognormal ensembles (sigma = 0.5,
skewed like the seed-to-seed distribution, where a seed whose initial amplitude has a zero near
the peak sits far out; 2000 ensembles for each n = 8, 16, 32, 64) and counts how often each
interval covers the true mean; its coverages are in docs/science/random_starts.md, "The
ensemble's confidence interval", and tests/test_ensemble.py checks the coverage with a stated
tolerance.

With an error estimate (``coarsen ensemble --error-estimate``: every seed's run with
``coarsen.workflow.error_estimate``), each quantity's group also holds the per-seed numerical error
``values_error`` (the seed's ``*_error`` series, compensated like its values) and, at every
time, ``numerical_error`` (its mean over the seeds: a bound of the numerical error of the
ensemble mean, since |mean e_i| <= mean |e_i|) and ``numerical_error_max`` (the largest seed's),
beside ``std`` (the spread over seeds) and the confidence interval (the statistical error of the
mean): the seeds' spread and the numerics are told apart.

The summary (schema ``coarsen-ensemble/1``) is self-describing: every dataset has ``long_name``
and ``units``; ``t`` and ``t_mid`` are HDF5 dimension scales attached to the values they index;
the root attributes hold the config (with the seed left out), the seeds, the confidence level and
the bootstrap method. It is rewritten only when a run file changed (a re-run does nothing).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coarsen._version import __version__
from coarsen.config import RunConfig, parse_config
from coarsen.errors import CoarsenError, ConfigError
from coarsen.remesh.check import OUTBAND_TOL, outband_indicator

SCHEMA = "coarsen-ensemble/1"
CONFIDENCE = 0.95
N_RESAMPLES = 9999
MIN_BOOTSTRAP = 8
"""Fewer seeds than this: the Student-t interval instead of the bootstrap (``bootstrap_ci``)."""
BOOTSTRAP_SEED = 20260917
"""The bootstrap's generator seed: fixed, so the same run files give the same summary."""

QUANTITIES = {
    "kstar_t25": ("kstar", 0.4, "t", "compensated dominant wavenumber k* t^(2/5) (argmax |a_k|)"),
    "kstar_robust_t25": ("kstar_robust", 0.4, "t",
                         "compensated robust dominant wavenumber k_r t^(2/5) (coarsen.engine.wavenumber)"),
    "P_mean_t45": ("P_mean", 0.8, "t_mid",
                   "compensated multiplier P_mean t_mid^(4/5) (P averaged over each output interval)"),
}
"""name -> (run-file series, exponent of t, time axis, long name)."""


def parse_seeds(text: str) -> list[int]:
    """Seeds from "A:B" (A to B inclusive), "a,b,c" or a mix ("1:8,20"); at least two, distinct,
    non-negative integers. ConfigError with a one-line message otherwise."""
    seeds = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            bounds = [int(x) for x in part.split(":")] if ":" in part else [int(part)] * 2
        except ValueError:
            bounds = []
        if len(bounds) != 2:
            raise ConfigError(f"--seeds = {text!r}: {part!r} is not an integer or a range A:B")
        if bounds[1] < bounds[0]:
            raise ConfigError(f"--seeds = {text!r}: range {part!r} is empty (end before start)")
        seeds.extend(range(bounds[0], bounds[1] + 1))
    if any(s < 0 for s in seeds):
        raise ConfigError(f"--seeds = {text!r}: seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds = {text!r}: a seed is listed twice")
    if len(seeds) < 2:
        raise ConfigError(f"--seeds = {text!r}: an ensemble needs at least 2 seeds, got {len(seeds)}")
    return seeds


def seed_config(cfg: RunConfig, seed: int) -> RunConfig:
    data = cfg.model_dump(mode="json")
    data["initial"]["seed"] = int(seed)
    return parse_config(data)


def check_config(cfg: RunConfig) -> None:
    """An ensemble varies initial.seed: the config must be a random-phase start that the engine
    accepts (a remeshed one needs initial.correlation); checked before any work."""
    if cfg.initial.kind != "random_phase":
        raise ConfigError(f"initial.kind = {cfg.initial.kind!r}: an ensemble varies initial.seed "
                          "and needs kind = \"random_phase\"")
    from coarsen.workflow.job import Engine

    Engine(cfg)  # raises ConfigError for what only the engine checks (e.g. remeshing needs correlation)


@dataclass(frozen=True)
class Ensemble:
    cfg: RunConfig
    seeds: tuple
    out_dir: Path
    error_estimate: bool = False

    @property
    def summary_path(self) -> Path:
        return self.out_dir / "summary.h5"

    def runs(self):
        from coarsen.workflow.sweep import SweepRun

        return [SweepRun(f"seed-{s:04d}", seed_config(self.cfg, s).canonical_json(),
                         str(self.out_dir / f"seed-{s:04d}.h5"),
                         error_estimate=self.error_estimate) for s in self.seeds]


def nominal_times(cfg: RunConfig) -> np.ndarray:
    from coarsen.workflow.job import output_plan

    return np.asarray(output_plan(cfg)[0], float)


def _rows_at(t, t_nom):
    """Index of a seed's row at each nominal output time: the runner writes one row per output
    time, at the step nearest it (so within half a step of it), and one row for two outputs that
    round to the same step."""
    return np.abs(np.log(t)[None, :] - np.log(t_nom)[:, None]).argmin(axis=1)


def collect(ens: Ensemble):
    """(t, t_mid, {quantity: values[seed, time]}, {file: checksum}, out-band indicator per seed,
    {quantity: numerical error estimate[seed, time]} (empty unless every seed has one))
    from the finished run files: each seed's own rows at the nominal output times t > 0 (its
    row times differ from them by less than its step), compensated with the row's own time; the
    indicator is max |projection| of the seed's remeshes (``coarsen.remesh.check``; nan
    without remeshes)."""
    import h5py

    from coarsen.io.runfile import read_series

    t_nom = nominal_times(ens.cfg)
    t_nom = t_nom[t_nom > 0]
    tm_nom = 0.5 * (t_nom[:-1] + t_nom[1:])
    vals = {q: [] for q in QUANTITIES}
    errs = {q: [] for q in QUANTITIES}
    sums = {}
    indicator = []
    for run in ens.runs():
        with h5py.File(run.out, "r") as f:
            sums[Path(run.out).name] = str(f.attrs.get("checksum", ""))
            rem = f["remesh"] if "remesh" in f else {}
            log = ([{"t": t, "projection": x} for t, x in zip(rem["t"][()], rem["projection"][()])]
                   if "projection" in rem else [])
        indicator.append(outband_indicator(log)[0])
        s = read_series(run.out)
        t = s["t"]
        pos = np.flatnonzero(t > 0)
        rows = pos[_rows_at(t[pos], t_nom)]
        for q, (series, expo, axis, _) in QUANTITIES.items():
            if series not in s or not np.all(np.isfinite(s[series][pos])):
                raise CoarsenError(f"{run.out}: series {series} missing or not finite "
                                   "(a file from an earlier version?)")
            err = s.get(f"{series}_error")
            if axis == "t":
                vals[q].append(s[series][rows] * t[rows] ** expo)
                errs[q].append(None if err is None else err[rows] * t[rows] ** expo)
            else:  # P_mean of row i is the mean over (t_(i-1), t_i], placed at its midpoint
                r = rows[1:]
                vals[q].append(s[series][r] * (0.5 * (t[r - 1] + t[r])) ** expo)
                errs[q].append(None if err is None else err[r] * (0.5 * (t[r - 1] + t[r])) ** expo)
    errors = {q: np.array(e) for q, e in errs.items() if all(x is not None for x in e)}
    return (t_nom, tm_nom, {q: np.array(v) for q, v in vals.items()}, sums, np.array(indicator),
            errors)


def bootstrap_ci(values: np.ndarray, level: float = CONFIDENCE, n_resamples: int = N_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED) -> tuple[np.ndarray, np.ndarray]:
    """Studentized (bootstrap-t) confidence interval of the mean over axis 0 of ``values``
    (samples x columns), for every column at once, with a seeded numpy generator.

    Each resample (the same rows for every column) gives T* = (mean* - mean) / (s* / sqrt(n));
    the interval is mean - T*_(1-a/2) s / sqrt(n) .. mean - T*_(a/2) s / sqrt(n), a = 1 - level.
    A column without spread gets (mean, mean). Below MIN_BOOTSTRAP samples the resamples are too
    few and too coarse (n = 2 has only one resample with spread) and the Student-t interval
    mean +- t_(n-1) s / sqrt(n) is returned instead."""
    values = np.asarray(values, float)
    if values.ndim == 1:
        values = values[:, None]
    n, m = values.shape
    mean = values.mean(axis=0)
    s = values.std(axis=0, ddof=1)
    rng = np.random.default_rng(seed)
    xc = values - mean  # centred: the resampled variance has no cancellation
    xc2 = xc * xc
    tstar = np.empty((n_resamples, m))
    chunk = 2000
    for b0 in range(0, n_resamples, chunk):
        counts = rng.multinomial(n, np.full(n, 1.0 / n), size=min(chunk, n_resamples - b0))
        d = counts @ xc / n  # mean* - mean
        var = (counts @ xc2 / n - d * d) * (n / (n - 1.0))
        with np.errstate(divide="ignore", invalid="ignore"):  # var = 0 (one row drawn n times): +-inf
            tstar[b0:b0 + counts.shape[0]] = d / np.sqrt(np.maximum(var, 0.0) / n)
    a = 0.5 * (1.0 - level)
    with np.errstate(invalid="ignore"):
        q_lo, q_hi = np.quantile(tstar, [a, 1.0 - a], axis=0)
    se = s / math.sqrt(n)
    if n < MIN_BOOTSTRAP:  # too few distinct resamples for the bootstrap's quantiles: Student t
        from scipy.stats import t as student

        q_hi = student.ppf(1.0 - a, n - 1) * np.ones(m)
        q_lo = -q_hi
    lo, hi = mean - q_hi * se, mean - q_lo * se
    flat = ~(s > 1e-14 * np.maximum(np.abs(mean), 1e-300))
    lo[flat], hi[flat] = mean[flat], mean[flat]
    return lo, hi


def _checksums_of(path) -> dict | None:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return json.loads(str(f.attrs["run_checksums"]))
    except (OSError, KeyError, ValueError):
        return None


def write_summary(ens: Ensemble, path=None) -> str:
    """Write (or leave, if up to date) the summary of a finished ensemble; returns what was done."""
    import h5py

    path = Path(path or ens.summary_path)
    t, tm, vals, sums, indicator, errors = collect(ens)
    if path.exists() and _checksums_of(path) == sums:
        return "summary up to date"
    base = json.loads(ens.cfg.canonical_json())
    base["initial"]["seed"] = None
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["schema"] = SCHEMA
        f.attrs["title"] = "ensemble statistics over random initial phases"
        f.attrs["coarsen_version"] = __version__
        f.attrs["config"] = json.dumps(base, sort_keys=True)
        f.attrs["seeds"] = np.array(ens.seeds, dtype="i8")
        f.attrs["n_seeds"] = len(ens.seeds)
        f.attrs["confidence_level"] = CONFIDENCE
        f.attrs["bootstrap"] = (f"studentized bootstrap (bootstrap-t) of the mean, {N_RESAMPLES} "
                                f"resamples, numpy default_rng({BOOTSTRAP_SEED})"
                                if len(ens.seeds) >= MIN_BOOTSTRAP else
                                f"Student t interval of the mean (fewer than {MIN_BOOTSTRAP} seeds)")
        f.attrs["run_checksums"] = json.dumps(sums, sort_keys=True)
        f.attrs["run_files"] = json.dumps(sorted(sums))
        scales = {}
        for name, arr, desc in (("t", t, "output time (scaled, as in the run files' series t)"),
                                ("t_mid", tm, "midpoint of each output interval (P_mean's time)")):
            ds = f.create_dataset(name, data=arr)
            ds.attrs["long_name"] = desc
            ds.attrs["units"] = "1"
            ds.make_scale(name)
            scales[name] = ds
        sd = f.create_dataset("seed", data=np.array(ens.seeds, dtype="i8"))
        sd.attrs["long_name"] = "initial.seed of each run"
        sd.attrs["units"] = "1"
        sd.make_scale("seed")
        ds = f.create_dataset("outband_indicator", data=indicator)
        ds.attrs["long_name"] = ("out-band indicator of each run: max |projection| of its remeshes "
                                 f"(above {OUTBAND_TOL:g}: its k* may be off a brute-force run by "
                                 "about this much; coarsen.remesh.check)")
        ds.attrs["units"] = "1"
        ds.dims[0].attach_scale(sd)
        for q, (series, expo, axis, long_name) in QUANTITIES.items():
            v = vals[q]
            g = f.create_group(q)
            g.attrs["long_name"] = long_name
            g.attrs["units"] = "1"
            g.attrs["source_series"] = series
            g.attrs["time_axis"] = axis
            lo, hi = bootstrap_ci(v)
            stats = {"mean": (v.mean(axis=0), "ensemble mean"),
                     "std": (v.std(axis=0, ddof=1), "standard deviation over seeds (ddof = 1)"),
                     "sem": (v.std(axis=0, ddof=1) / math.sqrt(v.shape[0]), "standard error of the mean"),
                     "ci_low": (lo, f"lower end of the {CONFIDENCE:.0%} bootstrap-t CI of the mean"),
                     "ci_high": (hi, f"upper end of the {CONFIDENCE:.0%} bootstrap-t CI of the mean")}
            for key, (arr, desc) in stats.items():
                ds = g.create_dataset(key, data=arr)
                ds.attrs["long_name"] = f"{desc} of {long_name}"
                ds.attrs["units"] = "1"
                ds.dims[0].attach_scale(scales[axis])
            ds = g.create_dataset("values", data=v)
            ds.attrs["long_name"] = f"{long_name}, per seed"
            ds.attrs["units"] = "1"
            ds.dims[0].attach_scale(sd)
            ds.dims[1].attach_scale(scales[axis])
            if q in errors:
                e = errors[q]
                for key, arr, desc in (
                        ("numerical_error", e.mean(axis=0),
                         "numerical error estimate, mean over seeds (bounds that of the ensemble "
                         "mean)"),
                        ("numerical_error_max", e.max(axis=0),
                         "numerical error estimate, largest over seeds")):
                    ds = g.create_dataset(key, data=arr)
                    ds.attrs["long_name"] = f"{desc}, of {long_name} (coarsen.workflow.error_estimate)"
                    ds.attrs["units"] = "1"
                    ds.dims[0].attach_scale(scales[axis])
                ds = g.create_dataset("values_error", data=e)
                ds.attrs["long_name"] = (f"numerical error estimate of {long_name}, per seed "
                                         "(coarsen.workflow.error_estimate)")
                ds.attrs["units"] = "1"
                ds.dims[0].attach_scale(sd)
                ds.dims[1].attach_scale(scales[axis])
    os.replace(tmp, path)
    return "summary written"


def error_line(path) -> str | None:
    """At the last output of a summary with numerical errors: each quantity's spread over seeds
    (std) beside its numerical error (mean over seeds); None without them."""
    summary = read_summary(path)
    parts = []
    for q in QUANTITIES:
        st = summary[q]
        if "numerical_error" in st:
            parts.append(f"{q} std over seeds {st['std'][-1]:.2e}, numerical error "
                         f"{st['numerical_error'][-1]:.2e} (largest seed {st['numerical_error_max'][-1]:.2e})")
    if not parts:
        return None
    return f"at t = {summary['t'][-1]:.6g}: " + "; ".join(parts)


def read_summary(path) -> dict:
    """The summary as nested dicts of numpy arrays (and the root attributes under "attrs")."""
    import h5py

    with h5py.File(path, "r") as f:
        out = {"attrs": dict(f.attrs), "t": f["t"][()], "t_mid": f["t_mid"][()], "seed": f["seed"][()]}
        if "outband_indicator" in f:  # summaries written before it have none
            out["outband_indicator"] = f["outband_indicator"][()]
        for q in QUANTITIES:
            out[q] = {key: f[q][key][()] for key in f[q]}
    return out


def plot_summary(path, out_png, reference=None) -> None:
    """The three compensated series against log10(log10 t): mean, 95% CI band of the mean and
    the +-1 standard deviation band over seeds; optionally a single run file (e.g. the uniform
    start) for comparison."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = read_summary(path)
    ref = None
    if reference is not None:
        from coarsen.io.runfile import read_series

        ref = read_series(reference)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, q in zip(axes, QUANTITIES):
        series, expo, axis, long_name = QUANTITIES[q]
        t = s[axis]
        m = t > 1.0
        x = np.log10(np.log10(t[m]))
        st = s[q]
        ax.fill_between(x, (st["mean"] - st["std"])[m], (st["mean"] + st["std"])[m], color="C0",
                        alpha=0.15, lw=0, label="+-1 std over seeds")
        ax.fill_between(x, st["ci_low"][m], st["ci_high"][m], color="C0", alpha=0.45, lw=0,
                        label=f"{CONFIDENCE:.0%} CI of the mean (bootstrap-t)")
        ax.plot(x, st["mean"][m], color="C0", lw=1.2, label=f"mean of {len(s['seed'])} seeds")
        if ref is not None:
            tr = ref["t"] if axis == "t" else np.concatenate(([ref["t"][0]], 0.5 * (ref["t"][1:] + ref["t"][:-1])))
            mr = tr > 1.0
            ax.plot(np.log10(np.log10(tr[mr])), (ref[series] * tr ** expo)[mr], "k--", lw=1,
                    label=Path(reference).stem)
        ax.set_xlabel("log10(log10 t)")
        ax.set_title(long_name.split(" (")[0], fontsize=9)
        ax.set_ylabel(q)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_png, dpi=130)
    plt.close(fig)


def outband_warning(path, tol: float = OUTBAND_TOL) -> str | None:
    """The warning for a summary whose seeds' out-band indicators exceed ``tol`` (or None)."""
    summary = read_summary(path)
    ind = summary.get("outband_indicator")
    if ind is None or not np.any(ind > tol):
        return None
    worst = int(np.nanargmax(ind))
    return (f"out-band indicator above {tol:g} in {int(np.sum(ind > tol))} of {ind.size} seeds "
            f"(max {ind[worst]:.1e}, seed {int(summary['seed'][worst])}): their k* may be off a "
            f"brute-force run by about that much (coarsen.remesh.check; docs/science/random_starts.md, 'Random initial "
            f"wrinkles'); compare it with the spread between seeds before reading the mean")


def run_ensemble(ens: Ensemble, workers=None, scheduler=None, deadline=None):
    """Bring every seed's run file to finished (sweep semantics), then the summary.
    Returns ([(run name, what was done)], what was done with the summary). ``RunStopped``
    (no summary) if a stop request or ``deadline`` (``time.time()``) stopped some seeds'
    runs, checkpointed: the same call continues them."""
    from coarsen.engine import stop
    from coarsen.errors import RunStopped
    from coarsen.workflow.sweep import NOT_STARTED, STOPPED, run_sweep

    ens.out_dir.mkdir(parents=True, exist_ok=True)
    done = [(r.name, what) for r, what in run_sweep(ens.runs(), workers=workers, scheduler=scheduler,
                                                    deadline=deadline)]
    stopped = sum(what.startswith(STOPPED) for _, what in done)
    left = sum(what == NOT_STARTED for _, what in done)
    bad = [f"{name}: {what}" for name, what in done
           if what not in ("ran", "resumed", "skipped (finished)")
           and not what.startswith(STOPPED) and what != NOT_STARTED]
    if (stopped or left) and not bad:
        reason = stop.requested() or stop.Reason("wall", 0, "stopped by the wall-time limit")
        raise RunStopped(reason, text=f"{reason.text or 'stopped'}: {stopped} seeds checkpointed, "
                                      f"{left} not started, no summary written; the same "
                                      "command continues them")
    bad = [f"{name}: {what}" for name, what in done
           if what not in ("ran", "resumed", "skipped (finished)")]
    if bad:
        raise CoarsenError(f"{len(bad)} of {len(done)} runs did not finish, no summary written "
                           f"(a summary of the survivors would be biased): {bad[0]}"
                           + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""))
    return done, write_summary(ens)
