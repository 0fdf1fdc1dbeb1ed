"""
A convergence check: halving the spacing and the step
=====================================================

The first thing to do with any numerical answer: halve what should not matter and see what
moves. Here the fixed-grid job ``runs/quick.toml`` (n = 0, a flat spectrum on k <= 15, dk =
0.01, to t = 10) is run four times, with the grid spacing ``grid.dk`` and the step
``time.h_omega`` (h times the stiffest mode's frequency) each halved. The differences say which
error dominates and at what order it falls.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import coarsen

ROOT = Path(coarsen.__file__).resolve().parents[1]
CACHE = Path(os.environ.get("COARSEN_DOCS_CACHE", "coarsen_examples"))
CACHE.mkdir(parents=True, exist_ok=True)

base = coarsen.load_config(ROOT / "runs" / "quick.toml")
dk, h_omega = base.grid.dk, base.time.h_omega
variants = {"base": {}, "dk / 2": {"grid.dk": dk / 2}, "h / 2": {"time.h_omega": h_omega / 2},
            "h / 4": {"time.h_omega": h_omega / 4}}
runs = {name: coarsen.run(coarsen.load_config(base, **change), progress=False)
        for name, change in variants.items()}

# %%
# Output times are step times, so they differ slightly between steps; compare on common times
# by interpolating log k* in log t (the series are smooth there, 20 outputs per decade).

t = np.geomspace(0.5, 10.0, 60)


def kstar_at(run):
    s = run.series
    keep = s.t.values > 0.1
    return np.exp(np.interp(np.log(t), np.log(s.t.values[keep]), np.log(s.kstar.values[keep])))


k = {name: kstar_at(r) for name, r in runs.items()}
d_space = k["dk / 2"] / k["base"] - 1
d_step = k["h / 2"] / k["base"] - 1
d_step2 = k["h / 4"] / k["h / 2"] - 1
for ti in (1.0, 3.0, 10.0):
    i = np.argmin(abs(t - ti))
    print(f"t = {t[i]:5.2f}: k* moves by {d_space[i]:+.2e} (dk/2), {d_step[i]:+.2e} (h/2), "
          f"{d_step2[i]:+.2e} (h/4 vs h/2)")
t_recur = np.pi / (2.5 * base.grid.k_max ** 1.5 * dk)  # see below
early = t < t_recur
order = np.log2(np.median(abs(d_step[early]) / np.maximum(abs(d_step2[early]), 1e-300)))
print(f"recurrence time of the base grid: t ~ {t_recur:.2f}")
print(f"observed order in the step before it: {order:.2f} (RATTLE is second order)")

# %%
# What it shows. Early on, the step error falls by about four for each halving (the method's
# second order) and the spacing barely matters. A uniform grid has a second clock: its
# highest modes come back into the constraint sum once neighbours dephase, at
# :math:`t \sim \pi / (\omega'(k_{max})\, \delta k)` with :math:`\omega = k^{5/2}`; after that the instantaneous P carries
# their recurrence noise and k* moves by a similar small amount under either refinement,
# without a clean order. Two refinements that agree are the check; one that does not fall at
# the method's order says which clock is running. Long runs therefore use the adaptive band
# (:doc:`/guide/long_runs`), whose same check is ``python analysis/studies/remesh_study.py late``; a
# fixed grid that is taken too far says so (``Run.kstar_phase_step`` above 0.3 rad).

fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
ax.semilogy(t, abs(d_space), label="spacing halved: |k*(dk/2) / k*(dk) - 1|")
ax.semilogy(t, abs(d_step), label="step halved: |k*(h/2) / k*(h) - 1|")
ax.semilogy(t, abs(d_step2), "--", label="step halved again: |k*(h/4) / k*(h/2) - 1|")
ax.axvline(t_recur, color="0.6", lw=0.8, ls=":", label="recurrence time of the base grid")
ax.set(xlabel="t", ylabel="relative change of k*", title="runs/quick.toml: what moves k*")
ax.legend(fontsize=8)
print(f"largest phase step at k* of the base run: {runs['base'].kstar_phase_step:.3f} rad")
