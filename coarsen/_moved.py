"""The module paths of the flat layout, kept importable after the package was re-layered.

Notebooks, scripts and pickles written against ``coarsen.runner``, ``coarsen.theory`` and the
other modules of the flat package still import: ``MOVED`` maps each old path to its new one,
and a finder on ``sys.meta_path`` answers an old path with the new module itself (the same
object, so ``coarsen.theory is coarsen.science.theory``), with a ``DeprecationWarning`` that
names the new path. Nothing inside the package imports an old path (``tests/test_layers.py``).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {
    "coarsen.runner": "coarsen.engine.loop",
    "coarsen.stepper": "coarsen.engine.fixed",
    "coarsen.diagnostics": "coarsen.engine.diagnostics",
    "coarsen.schedule": "coarsen.engine.outputs",
    "coarsen.resolution": "coarsen.engine.resolution",
    "coarsen.wavenumber": "coarsen.engine.wavenumber",
    "coarsen.stop": "coarsen.engine.stop",
    "coarsen.modes": "coarsen.engine.modes",
    "coarsen.modes.grid": "coarsen.engine.modes.grid",
    "coarsen.modes.constraint": "coarsen.engine.modes.constraint",
    "coarsen.modes.initial": "coarsen.engine.modes.initial",
    "coarsen.kernels": "coarsen.engine.kernels",
    "coarsen.kernels.rattle": "coarsen.engine.kernels.rattle",
    "coarsen.kernels.trig": "coarsen.engine.kernels.trig",
    "coarsen.kernels.outband": "coarsen.engine.kernels.coupled",
    "coarsen.kernels.compiled": "coarsen.engine.kernels.compiled",
    "coarsen.kernels.steps": "coarsen.engine.kernels.steps",
    "coarsen.recorder": "coarsen.io.recorder",
    "coarsen.results": "coarsen.io.reader",
    "coarsen.job": "coarsen.workflow.job",
    "coarsen.problem": "coarsen.workflow.problem",
    "coarsen.sweep": "coarsen.workflow.sweep",
    "coarsen.ensemble": "coarsen.workflow.ensemble",
    "coarsen.inspect": "coarsen.workflow.inspection",
    "coarsen.error_estimate": "coarsen.workflow.error_estimate",
    "coarsen.dask_plugin": "coarsen.workflow.dask_plugin",
    "coarsen.drift": "coarsen.science.drift",
    "coarsen.theory": "coarsen.science.theory",
    "coarsen.physical": "coarsen.experiment.physical",
    "coarsen.prediction": "coarsen.experiment.prediction",
    "coarsen.similarity.fd2d": "coarsen.reference.fd2d",
    "coarsen.similarity.fd2d_correction": "coarsen.reference.fd2d_correction",
    "coarsen.remesh.stepper": "coarsen.remesh.band_stepper",
    "coarsen.remesh.config": "coarsen.remesh.build",
    "coarsen.remesh.schedule": "coarsen.remesh.source",
    "coarsen.remesh.spline": "coarsen.engine.spline",
}
"""Old module path -> the module it is now."""


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec):
        return importlib.import_module(self.new)

    def exec_module(self, module):
        pass


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        warnings.warn(f"{fullname} is now {new}", DeprecationWarning, stacklevel=3)
        spec = importlib.util.spec_from_loader(fullname, _Alias(new))
        return spec


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
