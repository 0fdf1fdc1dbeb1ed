"""The step-size bounds of the kernels, importable without numba (the config schema needs them
before any kernel is loaded).

The free modes are oscillators of frequency omega_k, the stiffest omega_max ~ k_max^(5/2), and
a config gives the step as h omega_max. Stoermer-Verlet (RATTLE's unconstrained core) is
linearly stable for h omega < 2 with a phase error of about (h omega)^2 / 24 per period.
"""

DEFAULT_H_OMEGA = 0.35
"""Default h * omega_max: the stiffest mode's relative frequency error is (h omega)^2 / 24 to
leading order (Stoermer-Verlet's numerical frequency is 2 arcsin(h omega / 2) / h), a phase
error of about 0.5% of a period per period here, well inside the stability limit
``MAX_H_OMEGA``. Its accuracy on the study's set-ups: docs/science/work_precision.md
(``python analysis/benchmarks/work_precision.py``) and the late-time error budget,
docs/science/late_time.md."""

MAX_H_OMEGA = 2.0
"""Linear stability limit of Stoermer-Verlet for the stiffest mode. The constrained system is
less forgiving (analysis/benchmarks/stability_map.py maps where it fails): beyond its own limit a step
fails with no real multiplier, or (n = 3/2) gives wrong results that the runner's
energy-balance check stops."""
