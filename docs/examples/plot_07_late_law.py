"""
The late-time law against the theory
====================================

Why :math:`k_* t^{2/5}` drifts (:doc:`/drift_theory`): the dominant mode is the one that has just passed
:math:`k^2 = -P`, amplified from its frozen start by parametric growth, and the constraint is held by
the bath of modes left behind. That ties the two compensated series together with no free
parameter: :math:`k_* t^{2/5}` = kappa(p), :math:`p = -P t^{4/5}` (``coarsen.science.theory.kappa_of_p``); and it gives
the late-time law p(t), :math:`k_* t^{2/5}(t)` up to one constant c, the memory of the start, and the
exponent gamma of its next order (``coarsen.science.theory.law_kappa``). Here both are held against the
paper run to :math:`t = 10^{10}` (the first example's file); the study's run to :math:`10^{100}` is
``runs/paper_late.toml``, and its comparison :doc:`/science/late_time`.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy import optimize

import coarsen
from coarsen.science import theory

ROOT = Path(coarsen.__file__).resolve().parents[1]
CACHE = Path(os.environ.get("COARSEN_DOCS_CACHE", "coarsen_examples"))
CACHE.mkdir(parents=True, exist_ok=True)
path = CACHE / "paper.h5"
try:
    run = coarsen.open_run(path)
    assert run.finished
except (coarsen.RunFileError, AssertionError):
    run = coarsen.run(ROOT / "runs" / "paper_coarsening.toml", out=path, overwrite=True,
                      progress=False)

comp = run.compensated().sel(t=slice(1e2, None))
t = comp.t.values
kappa = comp.kstar_compensated.values
p = np.interp(np.log(t), np.log(comp.t_mid.values), comp.P_mean_compensated.values)

# %%
# No parameter: the compensated wavenumber from the measured P alone
# ------------------------------------------------------------------

predicted = theory.kappa_of_p(p)
rel = predicted / kappa - 1
print(f"kappa(p) against k* t^(2/5), t = 1e2 .. 1e10: largest |relative difference| "
      f"{np.nanmax(abs(rel)):.1e}")

# %%
# Two constants: the law with c and gamma fitted on 1e3 .. 1e10
# -------------------------------------------------------------
# gamma measures the slow departure of the dominant amplitude from t^(2/5) that the theory's
# closure leaves open (a_k* ~ t^(2/5) p^(-gamma)); gamma = 0 is the law's leading form.

fit_window = t >= 1e3
fit = optimize.least_squares(
    lambda x: theory.law_kappa(t[fit_window], x[0], x[1]) / kappa[fit_window] - 1,
    [5.0, 0.2], bounds=([0.0, -1.0], [15.0, 2.0]))
c_fit, gamma_fit = fit.x
law = theory.law_kappa(t, c_fit, gamma_fit)
print(f"fitted c = {c_fit:.3f}, gamma = {gamma_fit:.3f}; largest |law / run - 1| on 1e3 .. 1e10: "
      f"{np.nanmax(abs(law[fit_window] / kappa[fit_window] - 1)):.1e}")
tt = np.geomspace(1e3, 1e100, 200)
ahead = theory.law_kappa(tt, c_fit, gamma_fit)

lglg = np.log10(np.log10(t))
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.5, 3.8), layout="constrained")
ax1.plot(lglg, kappa, "k.", ms=3, label="run: k* t^(2/5)")
ax1.plot(lglg, predicted, "C1-", label="theory from its P: kappa(p)")
ax1.plot(np.log10(np.log10(tt)), ahead, "C0--", label=f"law (c = {c_fit:.2f}, gamma = {gamma_fit:.2f}) to t = 1e100")
ax1.set(xlabel="log10 log10 t", ylabel="k* t^(2/5)", title="the drift and its law")
ax1.legend(fontsize=8)
ax2.plot(lglg, rel, "C1-", label="kappa(p) / run - 1")
ax2.plot(lglg, law / kappa - 1, "C0--", label="law / run - 1")
ax2.axhline(0, color="0.5", lw=0.5)
ax2.set(xlabel="log10 log10 t", ylabel="relative difference", title="theory minus run")
ax2.legend(fontsize=8)
plt.show()
