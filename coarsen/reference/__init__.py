"""Reference implementations, kept only to check others and never on a run's path: the
finite-difference solvers of the similarity problem (``fd2d``, ``fd2d_correction``) that the
tests compare the spectral solver with, and the kernel variants that did not pay
(``kernels``: compositions of RATTLE, trigonometric flavours) that the tests and the benchmarks
compare the engine's kernels with."""
