r"""
The paper run and its compensated plot
======================================

The source's coarsening set-up (``runs/paper_coarsening.toml``): n = 0 (the confinement held
fixed), a flat spectrum on 0 < k <= 15 at rest, and the adaptive band of modes that follows the
dominant wavenumber k* to :math:`t = 10^{10}`. This is the README's first command, from Python.

The naive similarity scaling predicts :math:`k_* \sim t^{-2/5}` and :math:`P \sim t^{-4/5}`, so the compensated
:math:`k_* t^{2/5}` and :math:`-\bar P\, t^{4/5}` would be flat lines. They are not: both rise slowly, like a
power of ln t. That drift is the study's subject (:doc:`/drift_theory`).
"""

# %%
# Run it (or reuse the run file an earlier example of this build wrote)
# ----------------------------------------------------------------------
# ``coarsen.run`` writes a checkpointed run file and returns it read back as a ``coarsen.Run``.
# The gallery keeps its run files in one cache folder, so the examples that read the paper
# run share this one.

import os
from pathlib import Path

import coarsen

ROOT = Path(coarsen.__file__).resolve().parents[1]
CACHE = Path(os.environ.get("COARSEN_DOCS_CACHE", "coarsen_examples"))
CACHE.mkdir(parents=True, exist_ok=True)


def cached_run(config, name):
    """The run of ``config`` in CACHE/name, made unless a finished run of it is already there."""
    cfg = coarsen.load_config(config)
    path = CACHE / name
    try:
        run = coarsen.open_run(path)
        if run.finished and run.config.hash() == cfg.hash():
            return run
    except coarsen.RunFileError:
        pass
    return coarsen.run(cfg, out=path, overwrite=True, progress=False)


run = cached_run(ROOT / "runs" / "paper_coarsening.toml", "paper.h5")
print(run)

# %%
# The compensated series
# ----------------------
# ``Run.compensated()`` gives :math:`k_* t^{2/5}` and :math:`-\bar P\, t_{mid}^{4/5}` along t (P_mean is the exact
# time average of P over each output interval, placed at the interval's midpoint).

comp = run.compensated()
for t in (1e2, 1e4, 1e6, 1e8, 1e10):
    row = comp.sel(t=t, method="nearest")
    print(f"t = {float(row.t):9.3g}   k* t^(2/5) = {float(row.kstar_compensated):.5f}"
          f"   -P_mean t^(4/5) = {float(row.P_mean_compensated):.4f}")

# %%
# The figures of ``coarsen plot``
# -------------------------------
# ``Run.plot()`` returns the figures ``coarsen plot`` writes: the compensated k*, the
# compensated multiplier and the spectra rescaled by k*.

# The spectra panel rescales k by k* and a_k by its peak value: the spectrum's shape is nearly
# self-similar even though its scale drifts.

figures = run.plot()
print(sorted(figures))
