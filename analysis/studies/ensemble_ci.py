"""How often the ensemble's confidence interval covers the true mean, on synthetic ensembles.

    python analysis/studies/ensemble_ci.py [--ensembles 2000] [--sizes 8,16,32,64]
        [--out docs/results/ensemble_ci.md]

For each ensemble size n, ``--ensembles`` synthetic ensembles of n lognormal values
(mu = 0, sigma = 0.5: skewed like the seed-to-seed distribution of k* t^(2/5), where a seed whose
initial amplitude has a zero near the peak sits far out), drawn from a fixed generator seed; the
true mean is exp(sigma^2 / 2). For each ensemble the 95% interval of the mean by

* the summary's interval, ``coarsen.workflow.ensemble.bootstrap_ci`` (studentized bootstrap, 9999
  resamples; Student t below ``MIN_BOOTSTRAP`` samples),
* scipy.stats.bootstrap's BCa and percentile intervals (9999 resamples),
* the Student-t interval mean +- t_(n-1) s / sqrt(n),

and the fraction of ensembles whose interval contains the true mean (its binomial standard
error sqrt(c (1 - c) / N) beside it), and the median interval width over the true mean.
Writes the table to ``--out`` (the results file the science page includes). About a minute of
CPU with the defaults.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
from scipy import stats

from coarsen.workflow.ensemble import CONFIDENCE, N_RESAMPLES, bootstrap_ci
from coarsen.io.results_page import ResultsPage

SIGMA = 0.5
SEED = 20261224


def intervals(x: np.ndarray, method: str, rng) -> tuple[np.ndarray, np.ndarray]:
    """The interval of every column of x (n x ensembles) by one method."""
    n = x.shape[0]
    if method == "bootstrap-t":
        return bootstrap_ci(x)
    if method == "student t":
        m, se = x.mean(axis=0), x.std(axis=0, ddof=1) / math.sqrt(n)
        q = stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)
        return m - q * se, m + q * se
    res = stats.bootstrap((x,), np.mean, axis=0, vectorized=True, n_resamples=N_RESAMPLES,
                          confidence_level=CONFIDENCE, method=method, batch=200, random_state=rng)
    return res.confidence_interval.low, res.confidence_interval.high


METHODS = {"bootstrap-t": "coarsen (bootstrap-t)", "BCa": "scipy BCa",
           "percentile": "scipy percentile", "student t": "Student t"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ensembles", type=int, default=2000)
    ap.add_argument("--sizes", default="8,16,32,64")
    ap.add_argument("--out", default="docs/results/ensemble_ci.md")
    a = ap.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",")]
    cmd = "python analysis/studies/ensemble_ci.py"
    if a.ensembles != 2000 or a.sizes != "8,16,32,64":
        cmd += f" --ensembles {a.ensembles} --sizes {a.sizes}"
    page = ResultsPage(cmd)
    truth = math.exp(SIGMA ** 2 / 2)
    rng = np.random.default_rng(SEED)
    cover = {m: {} for m in METHODS}
    width = {m: {} for m in METHODS}
    for n in sizes:
        x = rng.lognormal(0.0, SIGMA, size=(n, a.ensembles))
        for m in METHODS:
            lo, hi = intervals(x, m, rng)
            c = float(np.mean((lo <= truth) & (truth <= hi)))
            cover[m][n] = c
            width[m][n] = float(np.median(hi - lo) / truth)
            print(f"n = {n:3d}  {METHODS[m]:22s} coverage {c:.3f}  median width {width[m][n]:.3f}",
                  flush=True)
    page.note(f"Synthetic ensembles: {a.ensembles} per size of n lognormal values (sigma = {SIGMA}), "
              f"generator seed {SEED}; nominal level {CONFIDENCE:.0%}; {N_RESAMPLES} resamples per "
              "bootstrap interval.")
    se = {n: math.sqrt(CONFIDENCE * (1 - CONFIDENCE) / a.ensembles) for n in sizes}
    page.heading("Coverage of the true mean (fraction of ensembles whose interval contains it)")
    page.table(["interval"] + [f"n = {n}" for n in sizes],
               [[METHODS[m]] + [f"{cover[m][n]:.3f}" for n in sizes] for m in METHODS]
               + [["binomial s.e. at 95%"] + [f"{se[n]:.3f}" for n in sizes]])
    page.heading("Median width of the interval over the true mean")
    page.table(["interval"] + [f"n = {n}" for n in sizes],
               [[METHODS[m]] + [f"{width[m][n]:.3f}" for n in sizes] for m in METHODS])
    print("wrote", page.write(a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
