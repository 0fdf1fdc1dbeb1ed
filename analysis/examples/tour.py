"""A tour of coarsen from Python, using only the public API (run by the tests, ~20 s).

    python analysis/examples/tour.py [--out DIR] [--t-end T]

1. Run the source's coarsening set-up (runs/paper_coarsening.toml: n = 0, uniform spectrum on
   0 < k <= 15 at rest, remeshed band) to t = 1e10 (``--t-end`` for a shorter run).
2. Open the run file with xarray alone (it is netCDF-4: coordinate t, units, long names), and
   through ``coarsen.open_run``: the series, the spectra on the similarity grid kappa = k t^(2/5).
3. Plot it: the compensated k* t^(2/5) and P_mean t^(4/5) and the spectra rescaled by k*.
4. Solve the transverse-wave similarity problem for one scaled sphere radius alpha.
5. Predict the example experiment (R_f = 13.30 mm, h = 450 nm, R_s = 1.25 mm, V = 1.11 m/s) in
   mm and ms.
Writes DIR/paper.h5 and DIR/plots/*.png; prints what it found.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

# the similarity solver does many small dense solves: a threaded BLAS only adds contention
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import xarray as xr

import coarsen

REPO = Path(__file__).resolve().parents[2]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "study_out" / "tour"), help="output folder")
    ap.add_argument("--t-end", type=float, default=1e10, help="end time of the paper run")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # 1. the paper's coarsening run ---------------------------------------------------------
    cfg = coarsen.load_config(REPO / "runs" / "paper_coarsening.toml",
                              **{"time.t_end": args.t_end})
    tic = time.perf_counter()
    run = coarsen.run(cfg, out=out / "paper.h5", overwrite=True, progress=False)
    print(f"1. {run}  ({time.perf_counter() - tic:.1f} s)")

    # 2. the file is netCDF-4: xarray opens its groups without options ------------------------
    with xr.open_dataset(out / "paper.h5", group="series", engine="h5netcdf") as ds:
        series = ds.load()
    kstar = series["kstar"]
    print(f"2. xarray: {dict(series.sizes)}, kstar is '{kstar.attrs['long_name']}' "
          f"[{kstar.attrs['units']}]")
    assert series["t"].equals(run.series["t"]) and series["kstar"].equals(run.series["kstar"])
    comp = run.compensated()
    for decade in range(0, int(np.floor(np.log10(run.t) + 1e-3)) + 1, 2):  # t_end rounded to the step
        row = comp.sel(t=10.0 ** decade, method="nearest")
        print(f"   t = {float(row.t):9.3g}:  k* t^(2/5) = {float(row.kstar_compensated):.5f}"
              f"   -P_mean t^(4/5) = {float(row.P_mean_compensated):.5f}")
    on_kappa = run.spectra_on("kappa", normalise=True)
    print(f"   {on_kappa.sizes['t']} spectra on one kappa grid of {on_kappa.sizes['kappa']} points"
          f" ({float(on_kappa.kappa[0]):.2g} to {float(on_kappa.kappa[-1]):.3g})")

    # 3. figures ------------------------------------------------------------------------------
    figures = coarsen.open_run(out / "paper.h5").plot(out / "plots")
    print(f"3. figures {sorted(figures)} in {out / 'plots'}")

    # 4. the transverse wave, for the example experiment's sphere -----------------------------
    experiment = dict(R_f=13.30e-3, h=450e-9, R_s=1.25e-3, V=1.11)  # SI
    alpha = coarsen.physical.Experiment(**experiment).scales().alpha  # R_s / l*
    tic = time.perf_counter()
    wave = coarsen.similarity.solve(alpha)
    print(f"4. similarity, alpha = {wave.alpha:.6g}: contact xi_c = {wave.xi_c:.6f}, wavefront "
          f"xi_m = {wave.xi_m:.6f}, retraction R = {wave.retraction_wrap:.6f} (wrap), "
          f"{wave.retraction_noslip:.6f} (no slip)  ({time.perf_counter() - tic:.1f} s)")

    # 5. that experiment in mm and ms -----------------------------------------------------------
    tic = time.perf_counter()
    p = coarsen.predict(**experiment, times_ms=(0.5, 1.0, 2.5), similarity=wave)
    cols = ["r_m_mm", "u_r_wrap_mm", "wavelength_mm", "n_wrinkles"]
    print(f"5. prediction (l* = {p.scales['l_star'] * 1e3:.4g} mm, delta = {p.scales['delta']:.3g})"
          f"  ({time.perf_counter() - tic:.1f} s)")
    print(p.rows[cols].to_string(float_format=lambda x: f"{x:.4g}"))


if __name__ == "__main__":
    main()
