"""coarsen: inertia-limited coarsening of wrinkles in a floating elastic sheet after impact.

The engine integrates the constrained mode system of docs/model.md part A,

    a_k'' = -|k| (k^4 + P k^2) a_k,   sum_j w_j k_j^2 a_j^2 = C(t) = c0 t^n,

with a RATTLE scheme whose multipliers are solved in closed form each step, and writes
checkpointed, netCDF-4 compatible run files. ``coarsen.similarity`` solves the early
axisymmetric transverse wave (part B) and ``coarsen.experiment.physical`` holds the dimensional bridge to
experiments (part C).

The public API (numpydoc docstrings on each):

    load_config(source, overrides=None, **dotted) -> RunConfig
    run(config, out=None, t_end=None, progress=None, *, remesh=True, overwrite=False) -> Run
    resume(path, config=None, progress=None) -> Run
    open_run(path) -> Run          # .series, .spectra, .remeshes (xarray), .config, .status,
                                   # .compensated(), .spectra_on(grid), .plot(out)
    similarity.solve(alpha) -> SimilarityResult
    predict(R_f, h, R_s, V, *, times_ms, r_frac, t0, **materials) -> Prediction (pandas tables)

Errors: ``ConfigError`` (bad input, a ``ValueError``), ``RunFileError`` (a missing or damaged
run file), ``NumericalFailure`` (the integration stopped; the file keeps what was written).

Names are imported on first use, so ``import coarsen`` (and the command line) stays fast.

The package, by layer (a module imports only from its own layer and those below it,
``tests/test_layers.py``): ``engine`` (the mode system, kernels, run loop; no files, no TOML),
``config`` (the one schema), ``remesh`` (the remeshing band, a grid policy of the engine),
``science`` (the late-time law and its fits) and ``plots``, ``io`` (run files, checkpoints,
locks, the ``Run`` reader), ``workflow`` (runs, sweeps, ensembles, error estimates, inspect),
``similarity`` (the transverse wave), ``experiment`` (an impact's parameters and predictions),
and at the top ``api`` and ``cli``. ``reference`` holds implementations kept only to check
others. The module paths of the earlier flat layout still import (``coarsen._moved``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from coarsen._version import __version__

from coarsen import _moved  # noqa: E402

_moved.install()

_API = {
    "load_config": "coarsen.api", "run": "coarsen.api", "resume": "coarsen.api",
    "open_run": "coarsen.api", "predict": "coarsen.api", "Prediction": "coarsen.api",
    "Run": "coarsen.io.reader",
    "RunConfig": "coarsen.config",
    "CoarsenError": "coarsen.errors", "ConfigError": "coarsen.errors",
    "RunFileError": "coarsen.errors", "NumericalFailure": "coarsen.errors",
    "RunStopped": "coarsen.errors",
}
_SUBPACKAGES = {"similarity": "coarsen.similarity", "physical": "coarsen.experiment.physical"}

__all__ = ["__version__", *_API, *_SUBPACKAGES]

if TYPE_CHECKING:  # pragma: no cover
    from coarsen import similarity
    from coarsen.experiment import physical
    from coarsen.api import Prediction, load_config, open_run, predict, resume, run
    from coarsen.config import RunConfig
    from coarsen.errors import CoarsenError, ConfigError, NumericalFailure, RunFileError, RunStopped
    from coarsen.io.reader import Run


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(_SUBPACKAGES[name])
    else:
        raise AttributeError(f"module 'coarsen' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
