"""
Reading a run with xarray, and the paper's figures
==================================================

A run file is HDF5 laid out as netCDF-4: every group opens with plain xarray (engine
``h5netcdf``), with its coordinate, units and long names. ``coarsen.open_run`` gives the same
datasets plus the derived views. The study's figures are drawn from the file by
``analysis/figures/figures.py``, which this example runs on the paper run of the first example.
"""

import os
import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import xarray as xr

import coarsen

ROOT = Path(coarsen.__file__).resolve().parents[1]
CACHE = Path(os.environ.get("COARSEN_DOCS_CACHE", "coarsen_examples"))
CACHE.mkdir(parents=True, exist_ok=True)
path = CACHE / "paper.h5"
cfg = coarsen.load_config(ROOT / "runs" / "paper_coarsening.toml")
try:
    ok = coarsen.open_run(path).finished
except coarsen.RunFileError:
    ok = False
if not ok:  # the first example makes it; made here when this one runs alone
    coarsen.run(cfg, out=path, overwrite=True, progress=False)

# %%
# The series group: one coordinate ``t``, every variable with ``units`` and ``long_name``
# ------------------------------------------------------------------------------------------

with xr.open_dataset(path, group="series", engine="h5netcdf") as ds:
    series = ds.load()
print(series)
print(series.kstar.attrs)

# %%
# A spectrum snapshot is a group of its own, with its own coordinate ``k`` (a remeshed run's
# grids differ from snapshot to snapshot). ``xr.open_datatree`` opens the whole file.

tree = xr.open_datatree(path, engine="h5netcdf")
names = sorted(tree["spectra"].children)
last = tree["spectra"][names[-1]].to_dataset()
print(f"{len(names)} snapshots; the last at t = {last.attrs['t']:.4g} with {last.sizes['k']} modes")

fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
for name in names[::4]:
    s = tree["spectra"][name].to_dataset()
    ax.loglog(s.k, abs(s.a), lw=0.8, label=f"t = {s.attrs['t']:.0e}")
ax.set(xlabel="k", ylabel="|a_k|", ylim=(1e-6, None), title="spectra as stored (xarray alone)")
ax.legend(fontsize=7, ncols=2)

# %%
# The same with ``coarsen.open_run``: ``spectra_on("kappa")`` puts every snapshot on one grid of
# kappa = k t^(2/5), the similarity variable.

run = coarsen.open_run(path)
on_kappa = run.spectra_on("kappa", normalise=True)
print(on_kappa)

# %%
# The paper's figures
# -------------------
# ``analysis/figures/figures.py`` reads the run file and writes the study's figures and their numbers
# (``figures.json``). The error bars here are the constant 1e-3 of its default; the study's
# per-decade budget comes from ``analysis/studies/late_study.py budget`` (about 25 minutes).

out = CACHE / "paper_figures"
subprocess.run([sys.executable, str(ROOT / "analysis" / "figures" / "figures.py"), "--coarsening", str(path),
                "--out", str(out)], check=True, capture_output=True, text=True)
for png in ("kstar.png", "exponents.png", "spectra.png"):
    image = plt.imread(out / png)
    h, w = image.shape[:2]
    fig = plt.figure(figsize=(w / 130, h / 130), dpi=130)
    fig.figimage(image)
