"""The per-run error estimate (coarsen.workflow.error_estimate) against brute force, on scenes it was not
tuned on: every scene's remeshed run (the default band) with ``error_estimate=True`` against a
fixed-grid reference refined until converged.

    python analysis/studies/error_estimate_validation.py [--out docs/results/error_estimate.md]
        [--scenes a,b] [--dir study_out/errest]

Scenes (n = 0 starts at rest from t0 = 0; n > 0 with consistent velocity from t0 = 0.1), each
at t = 1, 10, 100, 300, 1000:

    flat k_cut = 5
    flat k_cut = 20           the brute force of the k_cut = 5 scene read through the exact
                              cut-off symmetry (a flat start on k <= lam k_c at t is the k_c start
                              at s t, s = lam^(5/2) = 32, k scaled by lam, P by lam^2): t = 1,
                              10 and 31.25, the last time that reference reaches (for k*; the
                              P_mean interval of the row nearest 31.25 ends past it); t = 100
                              from the longer flat k_cut = 5 reference to t = 3300
                              (``LONG_FLAT5``); t = 300, 1000 would need it to 9600 and 32000
                              (the brute force's cost grows like (k_cut^(5/2) t_end)^2: up to
                              1000x), and are listed as not reached
                              (a fixed geometric grid does not reach them either: the modes
                              near the cut-off need the same 1/t spacing there;
                              analysis/studies/geometric_reference.py).
                              Scaled, the run's rows fall up to ~0.4 from the reference's rows,
                              where int P dt is read (``Reference.p_mean``'s uncertainty)
    flat k_cut = 5, n = 1/2   consistent velocity
    flat k_cut = 5, n = 2     consistent velocity
    random phase k_cut = 3    seeds 1 and 2, correlation 0.5

The reference: a uniform grid on k <= k_cut (modes above a flat or random start's cut-off stay
zero) with RATTLE at h omega = 0.1 and dk small enough that the top mode's neighbour phase
2.5 k_cut^1.5 dk t stays below 2 pi / 1.5 up to t_end (a uniform grid recurs when it reaches
2 pi), with 200 outputs per decade (the run's 20 nested in them), itself run with
``error_estimate=True``: its dk/2 and h/2 runs are the two refinements that check its
convergence. The reference value is Richardson-extrapolated in the step (RATTLE is second
order) and corrected by the dk/2 difference: ref = b + (4/3)(b_h/2 - b) + (b_dk/2 - b). Its
uncertainty u = |b_dk/2 - b| + |b_h/2 - b| / 3 + the reading's: k* between the reference's
rows as a power of t (``at``; estimated by reading it with every other row left out, divided
by 4), int P dt off the nearest row (``coarsen.workflow.error_estimate.integral_at``; ``Reference.p_mean``).

What is compared: k* at the output time t (the run's rows lie within half a step of it; both
read there by ``at``), and P_mean of the run's row nearest t, the mean of P over the run's own
interval [t_(i-1), t_i] between rows, against the reference's mean over the same interval (its
int P dt at both ends): runs with different steps place their rows up to half a step apart, and
comparing interval means over different intervals would read (P's change over the interval) x
(offset / interval), up to ~1e-3 at the start, as an error.

The criteria: the estimate of k* is at least the true error |k*_run - k*_ref| at >= 90% of the
points, and at most 10x it at >= 90% of them. A point is judged against the true error's range
|e| +- u: "holds" if the criterion holds for every value in it, "fails" if for none, and "cannot
be judged" if the reference's uncertainty straddles it (a true error below the reference's own
uncertainty cannot be told from zero); the fractions are of the judged points, and the counts
of each are printed, with the fractions that take |e| at face value beside them. A second table
breaks every point's estimate down by refinement (signed: f_r (q - q_r), whose sum is the
estimate the refinements make of the signed error) to show which one dominates.

Run files go to --dir (finished ones are reused; delete them to recompute); the tables are
written to --out and printed.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import coarsen
from coarsen.workflow.error_estimate import ErrorEstimate, integral_at, sidecar
from coarsen.io.runfile import read_series

ROOT = Path(__file__).resolve().parents[2]
TIMES = (1.0, 10.0, 100.0, 300.0, 1000.0)
BRUTE_H_OMEGA = 0.1
REF_PER_DECADE = 200


def start(k_cut, n=0.0, kind="uniform", seed=None, correlation=None, t_end=1000.0,
          per_decade=20, first=None):
    """A scene's config without its grid: a start on k <= k_cut, n = 0 at rest from t = 0 or
    n > 0 with consistent velocity from t = 0.1, outputs per_decade from 0.01 (0.1)."""
    ini = {"kind": kind, "k_cut": k_cut,
           "velocity": "consistent" if n > 0 else "rest"}
    if seed is not None:
        ini.update(seed=seed, correlation=correlation)
    return {"initial": ini, "constraint": {"n": n},
            "time": {"t0": 0.1 if n > 0 else 0.0, "t_end": t_end, "h_omega": 0.35},
            "output": {"first": first or (0.1 if n > 0 else 0.01), "per_decade": per_decade,
                       "spectra_per_decade": 0}}


def _rp(seed, **kw):
    return start(3.0, kind="random_phase", seed=seed, correlation=0.5, **kw)


SCENES = {
    "flat k_cut=5": (start(5.0), "flat5", 1.0, TIMES),
    "flat k_cut=20": (start(20.0), "flat5", 32.0,
                      (1.0, 10.0, 31.25, 100.0, 300.0, 1000.0)),
    "flat k_cut=5, n=1/2": (start(5.0, 0.5), "n05", 1.0, TIMES),
    "flat k_cut=5, n=2": (start(5.0, 2.0), "n2", 1.0, TIMES),
    "random k_cut=3 seed 1": (_rp(1), "rp1", 1.0, TIMES),
    "random k_cut=3 seed 2": (_rp(2), "rp2", 1.0, TIMES),
}
"""name -> (start, brute-force reference name, time factor s (reference at s t), times)."""
BRUTE = {"flat5": start(5.0, per_decade=REF_PER_DECADE),
         "n05": start(5.0, 0.5, per_decade=REF_PER_DECADE),
         "n2": start(5.0, 2.0, per_decade=REF_PER_DECADE),
         "rp1": _rp(1, per_decade=REF_PER_DECADE),
         "rp2": _rp(2, per_decade=REF_PER_DECADE)}
"""The references (their output lattice nests the scenes': rows within a few steps of the
scenes' rows, where int P dt is read)."""


def remeshed_config(s, remesh=None):
    """The scene's remeshed run: the default band on a first grid of spacing 0.0025 on
    k <= k_cut."""
    k = s["initial"]["k_cut"]
    return {**s, "grid": {"kind": "uniform", "dk": 0.0025, "k_max": k},
            "remesh": dict(remesh or {})}


def brute_config(s):
    k, t_end = s["initial"]["k_cut"], s["time"]["t_end"]
    dk = 2 * math.pi / 1.5 / (2.5 * k ** 1.5 * t_end)
    n = math.ceil(k / dk)
    return {**s, "grid": {"kind": "uniform", "dk": k / n, "k_max": k},
            "time": {**s["time"], "h_omega": BRUTE_H_OMEGA}}


def ensure(cfg: dict, path: Path, error_estimate=True):
    """The run file ``path`` of ``cfg`` (with its error estimate), finished (reused, resumed or
    run); returns the CPU seconds this call spent."""
    t0 = time.process_time()
    if path.exists():
        coarsen.resume(path, error_estimate=error_estimate, progress=False)
    else:
        coarsen.run(cfg, out=path, error_estimate=error_estimate, progress=False)
    return time.process_time() - t0


def at(t, y, T):
    """y at time T, interpolated between the neighbouring rows as a power of t (log |y| linear
    in log t, exact for y ~ t^a: k* and P fall like powers of t); linear in log t where the two
    rows differ in sign."""
    t = np.asarray(t)
    m = t > 0
    lt, y = np.log(t[m]), np.asarray(y)[m]
    x = math.log(T)
    j = int(np.clip(np.searchsorted(lt, x), 1, lt.size - 1))
    y0, y1 = y[j - 1], y[j]
    w = (x - lt[j - 1]) / (lt[j] - lt[j - 1])
    if y0 * y1 > 0:
        return float(np.sign(y0) * math.exp((1 - w) * math.log(abs(y0)) + w * math.log(abs(y1))))
    return float((1 - w) * y0 + w * y1)


def _every_other(s, i):
    """t and k* of the series ``s`` with row i and every other row around it dropped."""
    n = s["t"].size
    keep = np.array([j for j in range(n) if (j - i) % 2 == 1 or j == 0])
    return {"t": s["t"][keep], "kstar": s["kstar"][keep]}


class Reference:
    """A brute-force reference (its run file and its dk/2 and h/2 refined runs), read at any
    time within it with the Richardson combination and an uncertainty (module docstring)."""

    def __init__(self, d: Path, name: str):
        path = d / f"brute_{name}.h5"
        self.runs = [read_series(path)] + [read_series(path.with_name(path.stem + ".refined")
                                                       / f"{x}.h5") for x in ("dk_2", "h_2")]
        self.t_end = float(self.runs[0]["t"][-1])

    @staticmethod
    def _combine(vb, vd, vh):
        return vb + 4.0 / 3.0 * (vh - vb) + (vd - vb), abs(vd - vb) + abs(vh - vb) / 3.0

    def kstar(self, T):
        vals = [at(s["t"], s["kstar"], T) for s in self.runs]
        v, u = self._combine(*vals)
        b = self.runs[0]
        i = int(np.argmin(np.abs(np.log(b["t"][1:] / T)))) + 1
        thin = _every_other(b, i)
        u += abs(at(thin["t"], thin["kstar"], T) - vals[0]) / 4.0
        return v, u

    def p_mean(self, a, c):
        """The mean of P over [a, c] (times within a few steps of the reference's rows) and its
        uncertainty; the reading of int P dt off the nearest row (``integral_at``) adds
        |P_j - P_j~| |x - t_j| at each end, P_j~ the mean of the two interval means beside row j
        (how far the multiplier's oscillations could move the reading)."""
        vals = [float(np.diff(integral_at(np.array([a, c]), s["t"], s))[0] / (c - a))
                for s in self.runs]
        v, u = self._combine(*vals)
        b = self.runs[0]
        off = 0.0
        for x in (a, c):
            j = int(np.argmin(np.abs(b["t"] - x)))
            if 0 < j < b["t"].size - 1:
                smooth = 0.5 * (b["P_mean"][j] + b["P_mean"][j + 1])
                off += abs(b["P"][j] - smooth) * abs(x - b["t"][j])
            elif j > 0:
                off += abs(b["P"][j] - b["P_mean"][j]) * abs(x - b["t"][j])
        return v, u + off / (c - a)


LONG_FLAT5 = ((1600.0, 0.1), (3300.0, 0.2))
"""(t_end, h omega) of the longer flat k_cut = 5 references: the same construction as "flat5"
(``brute_config``: the spacing from the recurrence bound at t_end, so finer by 1000 / t_end),
the longest at a base step of h omega 0.2 (its h/2 run at 0.1) to halve its cost. A point read
beyond t = 1000 uses the first of them that reaches it, for k* only: near their ends their
refined runs' P_mean differs from the base run's by far more than the bands' errors (the top of
the grid nears its recurrence), so P_mean is not compared there."""


def long_config(t_end: float, h_omega: float) -> dict:
    cfg = brute_config(start(5.0, per_decade=REF_PER_DECADE, t_end=t_end))
    return {**cfg, "time": {**cfg["time"], "h_omega": h_omega}}


def flat5_references(d: Path) -> list:
    """[the "flat5" reference, then the ``LONG_FLAT5`` ones] (finished: run if missing)."""
    ensure(brute_config(BRUTE["flat5"]), d / "brute_flat5.h5")
    for t_end, h_omega in LONG_FLAT5:
        ensure(long_config(t_end, h_omega), d / f"brute_flat5_{t_end:g}.h5")
    return [Reference(d, "flat5")] + [Reference(d, f"flat5_{t:g}") for t, _ in LONG_FLAT5]


def reaching(refs, t, margin=1e-9):
    """The first reference of ``refs`` whose run reaches t, or None."""
    return next((x for x in refs if t <= x.t_end * (1 + margin)), None)


def judge(est, err, unc, bound):
    """'holds', 'fails' or 'cannot be judged': est >= |e| (bound 'lower') or est <= 10 |e|
    ('upper') for every |e| in [|err| - unc, |err| + unc], for none, or for some."""
    lo, hi = max(abs(err) - unc, 0.0), abs(err) + unc
    if bound == "lower":
        return "holds" if est >= hi else "fails" if est < lo else "cannot be judged"
    return "holds" if est <= 10 * lo else "fails" if est > 10 * hi else "cannot be judged"


def _mark(v):
    return {"holds": "yes", "fails": "**no**", "cannot be judged": "?"}[v]


def summary_line(label, rows, est_key, err_key, unc_key):
    pts = [r for r in rows if r.get(err_key) is not None]
    out = []
    for bound, text in (("lower", "estimate >= true error"), ("upper", "estimate <= 10x true")):
        v = [judge(r[est_key], r[err_key], r[unc_key], bound) for r in pts]
        judged = [x for x in v if x != "cannot be judged"]
        frac = np.mean([x == "holds" for x in judged]) if judged else math.nan
        naive = np.mean([(r[est_key] >= abs(r[err_key])) if bound == "lower"
                         else (r[est_key] <= 10 * abs(r[err_key])) for r in pts])
        out.append(f"{text}: holds at {v.count('holds')}, fails at {v.count('fails')}, cannot be "
                   f"judged at {v.count('cannot be judged')} of {len(pts)} points: {frac:.0%} of "
                   f"the judged (taking |e| at face value: {naive:.0%})")
    ratios = np.array([r[est_key] / abs(r[err_key]) for r in pts])
    return (f"{label}: " + "; ".join(out)
            + f"; ratio estimate / |e| median {np.median(ratios):.2f}, range "
              f"{ratios.min():.2f} .. {ratios.max():.2f}")


def breakdown(path: Path, cfg: dict, r: dict, T: float, i: int):
    """{refinement name: (f_r (k*_run - k*_r) at T, f_r (P_mean_run - P_mean_r) at row i)}."""
    from coarsen.workflow.error_estimate import interval_means

    est = ErrorEstimate(coarsen.load_config(cfg))
    out = {}
    for ref in est.refinements:
        s = read_series(sidecar(path, ref))
        k = at(s["t"], s["kstar"], T)
        pm = interval_means(r["t"][i - 1:i + 1], s["t"], s)[1]
        out[ref.name] = (ref.factor_for("kstar") * (at(r["t"], r["kstar"], T) - k),
                         ref.factor_for("P_mean") * (r["P_mean"][i] - pm))
    return out


def scene_points(d: Path, name: str, cpu: dict):
    s, ref_name, factor, times = SCENES[name]
    path = d / f"band_{_slug(name)}.h5"
    cfg = remeshed_config(s)
    cpu[name] = ensure(cfg, path)
    r = read_series(path)
    est = ErrorEstimate(coarsen.load_config(cfg))  # the estimate as this version makes it
    r.update(est.combine(r, {x.name: read_series(sidecar(path, x)) for x in est.refinements}))
    refs = flat5_references(d) if ref_name == "flat5" else [Reference(d, ref_name)]
    rows = []
    for T in times:
        row = {"scene": name, "t": T}
        ref = reaching(refs, factor * T)
        if ref is None:
            row["beyond"] = factor * T
            rows.append(row)
            continue
        if ref is not refs[0]:
            row["ref_end"] = ref.t_end
        k_ref, k_unc = ref.kstar(T * factor)
        k_ref, k_unc = k_ref * factor ** 0.4, k_unc * factor ** 0.4
        i = int(np.argmin(np.abs(np.log(r["t"][1:] / T)))) + 1
        a, c = r["t"][i - 1], r["t"][i]
        k_run = at(r["t"], r["kstar"], T)
        row.update(kstar=k_run, kstar_ref=k_ref, ref_unc=k_unc, err=k_run - k_ref,
                   est=at(r["t"], r["kstar_error"], T), parts=breakdown(path, cfg, r, T, i))
        if ref is refs[0] and c * factor <= ref.t_end * (1 + 1e-9):
            p_ref, p_unc = ref.p_mean(a * factor, c * factor)
            p_ref, p_unc = p_ref * factor ** 0.8, p_unc * factor ** 0.8
            dk2 = ref.runs[1]
            p_dk2 = float(np.diff(integral_at(np.array([a, c]) * factor, dk2["t"], dk2))[0]
                          / ((c - a) * factor)) * factor ** 0.8
            row.update(P=r["P_mean"][i], P_ref=p_ref, P_err=r["P_mean"][i] - p_ref,
                       P_est=r["P_mean_error"][i], P_unc=p_unc, P_dk2=r["P_mean"][i] - p_dk2)
        else:
            row.update(P_beyond=c * factor, s=factor)
        rows.append(row)
    return rows


def _slug(name):
    return name.replace(" ", "_").replace("=", "").replace(",", "").replace("/", "_")


def _seconds(path: Path) -> float:
    import h5py

    with h5py.File(path, "r") as f:
        return float(f["checkpoint"].attrs["wall_seconds"])


def _refined_files(path: Path):
    return sorted(path.with_name(path.stem + ".refined").glob("*.h5"))


def stored_seconds(d: Path, names) -> dict:
    """{file: (compute seconds of the run, of its refined runs)} as the run files record them."""
    out = {}
    for ref_name in sorted({SCENES[n][1] for n in names}):
        p = d / f"brute_{ref_name}.h5"
        out[f"brute {ref_name}"] = (_seconds(p), sum(_seconds(x) for x in _refined_files(p)))
    for n in names:
        p = d / f"band_{_slug(n)}.h5"
        out[n] = (_seconds(p), sum(_seconds(x) for x in _refined_files(p)))
    return out


def estimate_cost(d: Path, names) -> dict:
    """{scene: mode-steps of the refined runs / of the run} (the remesh logs' counts)."""
    import h5py

    def steps(p):
        with h5py.File(p, "r") as f:
            return float(f["remesh/mode_steps"][()][-1])

    out = {}
    for n in names:
        p = d / f"band_{_slug(n)}.h5"
        out[n] = sum(steps(x) for x in _refined_files(p)) / steps(p)
    return out


def tables(rows):
    lines = ["| scene | t | k* (run) | k* (reference) | reference uncertainty u | true error e = "
             "k*_run - k*_ref | estimate kstar_error | estimate / abs(e) | >= true | <= 10x true |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    plines = ["| scene | t | P_mean (run) | P_mean (reference) | u | true error e | "
              "estimate P_mean_error | estimate / abs(e) | >= true | <= 10x true | "
              "e against the reference's dk/2 run alone |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    names = None
    blines = []
    for x in rows:
        if "beyond" in x:
            cell = (f"| {x['scene']} | {x['t']:.4g} | not reached: the reference would be read at "
                    f"t = {x['beyond']:.4g}, beyond its end |" + " |" * 8)
            lines.append(cell)
            plines.append(cell)
            continue
        lines.append(
            f"| {x['scene']} | {x['t']:.4g} | {x['kstar']:.7f} | {x['kstar_ref']:.7f}"
            + (f" (reference to t = {x['ref_end']:g})" if "ref_end" in x else "") + " | "
            f"{x['ref_unc']:.1e} | {x['err']:+.2e} | {x['est']:.2e} | "
            f"{x['est'] / abs(x['err']):.2f} | {_mark(judge(x['est'], x['err'], x['ref_unc'], 'lower'))} | "
            f"{_mark(judge(x['est'], x['err'], x['ref_unc'], 'upper'))} |")
        if "P_beyond" in x:
            plines.append(f"| {x['scene']} | {x['t']:.4g} | not reached: the interval of the row "
                          f"nearest t ends at {x['P_beyond'] / x['s']:.4g}, read at "
                          f"{x['P_beyond']:.4g} in the reference"
                          + (" (the longer references serve k* only)" if "ref_end" in x else "")
                          + " |" + " |" * 8)
        else:
            plines.append(
                f"| {x['scene']} | {x['t']:.4g} | {x['P']:.7f} | {x['P_ref']:.7f} | "
                f"{x['P_unc']:.1e} | {x['P_err']:+.2e} | {x['P_est']:.2e} | "
                f"{x['P_est'] / abs(x['P_err']):.2f} | "
                f"{_mark(judge(x['P_est'], x['P_err'], x['P_unc'], 'lower'))} | "
                f"{_mark(judge(x['P_est'], x['P_err'], x['P_unc'], 'upper'))} | "
                f"{x['P_dk2']:+.1e} |")
        if names is None:
            names = list(x["parts"])
            blines = ["| scene | t | e (k*) | u | " + " | ".join(f"{n}" for n in names)
                      + " | signed sum | estimate (sum of abs) | e (P_mean) | "
                      + " | ".join(f"{n}" for n in names) + " | signed sum |",
                      "|---|---|---|---|" + "---|" * (2 * len(names) + 4)]
        kp = [x["parts"][n][0] for n in names]
        pp = [x["parts"][n][1] for n in names]
        blines.append(f"| {x['scene']} | {x['t']:.4g} | {x['err']:+.1e} | {x['ref_unc']:.0e} | "
                      + " | ".join(f"{v:+.1e}" for v in kp) + f" | {sum(kp):+.1e} | "
                      f"{x['est']:.1e} | {x.get('P_err', math.nan):+.1e} | "
                      + " | ".join(f"{v:+.1e}" for v in pp) + f" | {sum(pp):+.1e} |")
    return lines, plines, blines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "error_estimate.md"))
    ap.add_argument("--dir", default=str(ROOT / "study_out" / "errest"))
    ap.add_argument("--scenes", default=None)
    a = ap.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    names = a.scenes.split(",") if a.scenes else list(SCENES)
    cpu = {}
    for name in sorted({SCENES[n][1] for n in names}):
        cpu[f"brute {name}"] = ensure(brute_config(BRUTE[name]), d / f"brute_{name}.h5")
        print(f"reference {name}: {cpu[f'brute {name}']:.1f} CPU-s", flush=True)
    rows = []
    for n in names:
        rows += scene_points(d, n, cpu)
        print(f"scene {n}: {cpu[n]:.1f} CPU-s", flush=True)
    lines, plines, blines = tables(rows)
    summary = [summary_line("k*", rows, "est", "err", "ref_unc"),
               summary_line("P_mean", rows, "P_est", "P_err", "P_unc"),
               "CPU seconds (this process; reused files count 0): "
               + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items()),
               "Compute seconds stored in the run files (the run / its refined runs; wall clock "
               "of the computing process on the shared machine): "
               + ", ".join(f"{k} {v[0]:.1f} / {v[1]:.1f}" for k, v in stored_seconds(d, names).items()),
               "The estimate's cost in mode-steps (its refined runs' / the run's): "
               + ", ".join(f"{n} {v:.2f}" for n, v in estimate_cost(d, names).items())]
    text = ("# The per-run error estimate against brute force\n\n"
            "**Regenerate:** `python analysis/studies/error_estimate_validation.py` (this script writes "
            "this file; its docstring describes the scenes, the references and the criteria). "
            "The run: the default band (`[remesh]` empty) with `error_estimate=True` (refinements "
            "step/2, spacing/2 and remesh x2). True error e = run - reference; u = the "
            "reference's uncertainty. A criterion is marked yes / **no** when it holds / fails "
            "for every true error in e +- u, ? when the reference cannot tell (u straddles it). "
            "Points marked not reached need the uniform k_cut = 5 reference past the end of "
            "the longest one (t = 3300); a fixed geometric grid does not reach them either "
            "(docs/results/early_accuracy.md, 'Why not past the reference').\n\n"
            "## k*\n\n" + "\n".join(lines) + "\n\n"
            "## P_mean (the run's row nearest t: the mean over its interval)\n\n"
            "The last column is the run's P_mean less that of the reference's dk/2 run alone: "
            "where it and e disagree by more than u, the reference's combination is not to be "
            "trusted (its base run is not converged in dk there).\n\n"
            + "\n".join(plines) + "\n\n"
            + "\n".join(f"- {s}" for s in summary) + "\n\n"
            "## Every point's estimate by refinement\n\n"
            "f_r (q_run - q_r): refinement r's estimate of the signed error (f_r its Richardson "
            "factor); the run's estimate is the sum of their absolute values.\n\n"
            + "\n".join(blines) + "\n")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
