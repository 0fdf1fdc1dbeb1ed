r"""
A small ensemble and its confidence band
========================================

One random-phase start is one sample: to say something about random initial wrinkles, run many
seeds and report the mean with a confidence interval. ``coarsen ensemble`` runs a
``random_phase`` config for every seed (each to its own checkpointed run file, on a local
process pool or a dask cluster) and writes ``summary.h5``: per output time the mean, standard
deviation and a 95% bootstrap-t confidence interval of the mean of :math:`k_* t^{2/5}` and
:math:`\bar P\, t^{4/5}`. Here: 8 seeds of ``runs/random_phase.toml`` to t = 1e4, a build-sized ensemble.
"""

import os
import subprocess
import sys
from pathlib import Path

import h5py
import matplotlib.pyplot as plt
import numpy as np

import coarsen

ROOT = Path(coarsen.__file__).resolve().parents[1]
CACHE = Path(os.environ.get("COARSEN_DOCS_CACHE", "coarsen_examples"))
folder = CACHE / "ensemble"
folder.mkdir(parents=True, exist_ok=True)

config = (ROOT / "runs" / "random_phase.toml").read_text()
config = config.replace("t_end = 1e10", "t_end = 1e4")
(folder / "random_phase_1e4.toml").write_text(config)
done = subprocess.run([sys.executable, "-m", "coarsen", "ensemble",
                       str(folder / "random_phase_1e4.toml"), "--seeds", "1:8", "--workers", "1",
                       "--out-dir", str(folder)], capture_output=True, text=True, check=True)
print(done.stdout.strip().splitlines()[-1])

# %%
# The summary is self-describing HDF5: every dataset has ``long_name`` and ``units``.

with h5py.File(folder / "summary.h5", "r") as f:
    print({name: f[name].attrs.get("long_name", "") for name in list(f)[:6]})
    g = f["kstar_t25"]
    t = f["t"][()]
    mean, lo, hi, std = (g[key][()] for key in ("mean", "ci_low", "ci_high", "std"))
    values = g["values"][()]
    print("confidence level:", f.attrs["confidence_level"], "  interval:", f.attrs["bootstrap"])
    indicator = f["outband_indicator"][()]

# %%
# The band: the mean with its 95% confidence interval, and the +-1 std spread of the seeds
# (each grey line is one seed). The interval is narrow where seeds agree; at early times they
# do not, and eight seeds give a wide interval.

ok = t > 1
fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
ax.semilogx(t[ok], values[:, ok].T, color="0.8", lw=0.6)
ax.fill_between(t[ok], (mean - std)[ok], (mean + std)[ok], color="C0", alpha=0.15, label="+-1 std")
ax.fill_between(t[ok], lo[ok], hi[ok], color="C0", alpha=0.45, label="95% CI of the mean")
ax.semilogx(t[ok], mean[ok], color="C0", label="mean of 8 seeds")
uniform = coarsen.open_run(CACHE / "paper.h5") if (CACHE / "paper.h5").exists() else None
if uniform is not None:
    c = uniform.compensated().sel(t=slice(1, t.max()))
    ax.semilogx(c.t, c.kstar_compensated, "k--", lw=1, label="flat start (paper run)")
ax.set(xlabel="t", ylabel="k* t^(2/5)", title="random phases, correlation 1")
ax.legend(fontsize=8)
i = np.argmin(abs(t - 1e4))
print(f"t = {t[i]:.3g}: mean k* t^(2/5) = {mean[i]:.4f}  95% CI [{lo[i]:.4f}, {hi[i]:.4f}]")

# %%
# Each seed's out-band indicator (``Run.outband_indicator``): random phases are the rough start
# for which the band's out-band is not exact, and the indicator says by about how much a seed's
# k* may be off a brute-force run; compare it with the spread between seeds.

print("out-band indicator per seed:", " ".join(f"{x:.1e}" for x in indicator))
print(f"relative std of k* t^(2/5) between seeds at t = {t[i]:.3g}: {std[i] / mean[i]:.1%}")
