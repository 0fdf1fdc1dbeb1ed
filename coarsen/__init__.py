"""coarsen: inertia-limited coarsening of wrinkles in a floating elastic sheet.

The engine integrates the constrained mode system of ``shared/spec/MODEL.md`` part A,
    a_k'' = -|k| (k^4 + P k^2) a_k,   sum_j w_j k_j^2 a_j^2 = C(t) = c0 t^n,
with a RATTLE scheme whose multipliers are solved in closed form each step.
The similarity solver (``coarsen.similarity``) treats the early axisymmetric transverse wave
(part B) and ``coarsen.physical`` the dimensional bridge to experiments (part C).
"""

__version__ = "0.1.0"
