"""The package's layers, lowest first: the one table that ``tests/test_layers.py`` checks every
import against (a module imports only from its own layer and those below) and that the layout
page of the documentation is drawn from (``coarsen._docs.layout_reference``)."""

from __future__ import annotations

LAYERS = (
    ("base", "errors, fault hooks for the tests, the version, old module paths",
     ("coarsen.errors", "coarsen.faults", "coarsen._version", "coarsen._moved", "coarsen._layers")),
    ("engine", "the mode system on a grid: kernels, state, steppers, the run loop; no files, no TOML",
     ("coarsen.engine",)),
    ("schema", "the one config schema; everything a config builds is built from it",
     ("coarsen.config",)),
    ("remesh", "the remeshing band: a second grid policy of the engine",
     ("coarsen.remesh",)),
    ("science", "the late-time law and its fits, the figures of a run, the similarity wave",
     ("coarsen.science", "coarsen.plots", "coarsen.similarity")),
    ("io", "run files, netCDF labels, checkpoints, locks, the Run reader, state tags",
     ("coarsen.io",)),
    ("workflow", "a config made a run: jobs, sweeps, ensembles, error estimates, inspect",
     ("coarsen.workflow",)),
    ("experiment", "an impact's parameters and the model's predictions in mm and ms",
     ("coarsen.experiment",)),
    ("interface", "what users call: the Python API, the command line; and reference code",
     ("coarsen.api", "coarsen.cli", "coarsen._docs", "coarsen.__main__", "coarsen.reference")),
)
"""(name, what it holds, module prefixes). A module belongs to the layer of its longest
matching prefix; the package's ``__init__`` (the lazy public surface) sits above them all."""


def rank(module: str) -> int:
    """The index in ``LAYERS`` of a module's layer (``len(LAYERS)`` for the package itself)."""
    if module == "coarsen":
        return len(LAYERS)
    best, found = -1, None
    for i, (_, _, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, found = len(prefix), i
    if found is None:
        raise KeyError(f"{module} is in no layer of coarsen._layers.LAYERS")
    return found
