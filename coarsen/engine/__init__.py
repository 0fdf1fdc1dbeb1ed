"""The engine: the constrained mode system integrated on a grid, knowing no files and no TOML.

What is here, one job per module:

    modes/          the mode system's data: grids (``ModeGrid``), the constraint law C(t),
                    initial spectra and their projection onto (A2)
    kernels/        the numba kernels (fixed-grid RATTLE, trigonometric steps, the band coupled
                    to its out-band) and ``compiled``, which makes every process run their cached
                    code; ``slots`` names the entries of their result array
    state.py        ``ModeState``: everything needed to continue a run exactly
    base.py         the contracts of the run loop's seams: ``Stepper``, ``GridPolicy``, ``Handler``
    stretch.py      a long advance cut into kernel calls that a stop can interrupt, bit for bit
    fixed.py        the fixed grid: its RATTLE stepper and its ``GridPolicy`` (never remeshed)
    loop.py         the run loop: step between output times, diagnose, hand rows to handlers
    handlers.py     ``MemoryHandler``: the rows of a run kept in memory (no file)
    outputs.py      output times (the logarithmic output lattice)
    diagnostics.py  constraint, energy, multiplier and k* of a state
    wavenumber.py   the robust wavenumber of a rough spectrum
    resolution.py   whether a fixed grid still resolves the modes near k*
    stop.py         stop requests (signals, wall-time limits) that the loop honours between calls

The layers above (``coarsen.config``, ``coarsen.remesh``, ``coarsen.io``, ...) build on this one;
a module here never imports one of them (``tests/test_layers.py``).
"""
