"""Kernel variants that were measured in the work-precision study and did not pay.

Each has the contract of ``coarsen.engine.kernels.rattle.advance`` (or, for ``band_trig_comp``, of a
``coarsen.remesh.BandStepper``). They are kept as independent reference methods: the tests check
the engine's kernels against them and ``analysis/benchmarks/work_precision.py`` and
``stability_map.py`` time them. Nothing in the engine imports them.
"""
