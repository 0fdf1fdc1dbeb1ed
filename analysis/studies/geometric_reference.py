"""Can a fixed geometric grid be the flat k_cut = 5 brute-force reference past t = 1000?

    python analysis/studies/geometric_reference.py [--dir study_out/errest] [--modes 1000,2000,...]
        [--k-min 5e-4] [--t-end 1000]

What is measured: the plain fixed-grid run (RATTLE at h omega = 0.1, no remeshing) of the flat
start at rest with k_cut = 5, n = 0 (the start of analysis/studies/error_estimate_validation.py's
"flat5" reference) on a geometric grid [k_min, 5] of n_modes nodes, against that uniform
reference (``Reference``: converged, with its uncertainty) at t = 1 .. t_end, for n_modes
doubling, plus the checks that the difference is neither the bottom (k_min / 2, the ratio kept)
nor the step (h omega / 2).

Why a geometric grid was a candidate: its neighbour phase step at k* stays constant
(coarsen.engine.resolution), while a uniform grid's grows like t^(2/5), so a uniform reference
needs a spacing shrinking like 1/t (cost ~ t^2) and the early-time tables' points past
t = 1000 (k_cut = 5) are out of its reach.

Why it does not work on this start (what the table shows): the flat start puts its modes' energy
on all of 0 < k <= k_cut, and the modes well above k* keep a large share of the constraint
(``constraint_share`` measures it). Their sum in the constraint acts as a continuum only while
the neighbour phase step at the top, 2.5 k_cut^1.5 dk_top t, stays below about 2 pi (the
uniform reference keeps it below 2 pi / 1.5); past that the top of the grid recurs and k*
leaves the reference. That is the same 1/t spacing at k_cut as on a uniform grid, and a
geometric grid is coarser there (dk_top = k_max (ratio - 1), ratio = (k_max / k_min)^(1 /
(n_modes - 1))), so it needs ln(k_max / k_min) times the uniform grid's modes for the same
reach. The bracketed number in the table is that phase step at t; the breakdown comes at a top
phase step of a few rad, so its time grows like n_modes.

``rows`` returns the measurements; ``table`` formats them (the early-accuracy results file
includes it). Run files go to --dir as geo_*.h5 and are reused.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coarsen.io.runfile import read_series  # noqa: E402
from error_estimate_validation import Reference, at, ensure, start  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
K_CUT = 5.0
H_OMEGA = 0.1
K_MIN = 5e-4
CHECK_TIMES = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)


def geo_config(n_modes: int, k_min: float, h_omega: float = H_OMEGA, t_end: float = 1000.0):
    """The flat k_cut = 5 start at rest on the fixed geometric grid [k_min, k_cut]."""
    s = start(K_CUT, per_decade=200, t_end=t_end)
    return {**s, "grid": {"kind": "geometric", "k_min": k_min, "k_max": K_CUT,
                          "n_modes": int(n_modes)},
            "time": {**s["time"], "h_omega": h_omega}}


def top_phase(n_modes: int, k_min: float, t: float) -> float:
    """2.5 k_cut^1.5 dk_top t: the neighbour phase step of the grid's top node at t."""
    k = np.geomspace(k_min, K_CUT, int(n_modes))
    return 2.5 * K_CUT ** 1.5 * (k[-1] - k[-2]) * t


def rows(d: Path, modes, k_min: float, t_end: float):
    """[(label, n_modes, k_min, h_omega, {t: (relative difference from the reference, the
    reference's relative uncertainty, top phase at t)})] for every run of the study."""
    ref = Reference(d, "flat5")
    runs = [(f"n_modes = {n}", n, k_min, H_OMEGA) for n in modes]
    n_chk = modes[len(modes) // 2]
    n_low = int(round(n_chk * math.log(K_CUT / (k_min / 2)) / math.log(K_CUT / k_min)))
    runs += [(f"n_modes = {n_chk}, h omega / 2", n_chk, k_min, H_OMEGA / 2),
             (f"n_modes = {n_low}, k_min / 2 (same ratio)", n_low, k_min / 2, H_OMEGA)]
    out = []
    for label, n, km, ho in runs:
        path = d / f"geo_{n}_{km:g}_{ho:g}_{t_end:g}.h5"
        ensure(geo_config(n, km, ho, t_end), path, error_estimate=False)
        r = read_series(path)
        pts = {}
        for T in CHECK_TIMES:
            if T > min(t_end, ref.t_end):
                continue
            k_ref, u = ref.kstar(T)
            pts[T] = (at(r["t"], r["kstar"], T) / k_ref - 1, u / k_ref, top_phase(n, km, T))
        out.append((label, n, km, ho, pts))
    return out


def constraint_share(path: Path, k_above: float) -> tuple[float, float]:
    """(t, the share of sum_j w_j k_j^2 (a_j^2 + v_j^2 / omega_j^2) held by modes with
    k_j > k_above) in the last checkpoint of the run file ``path``: how much of the constraint
    the modes above k_above carry, by their oscillation envelopes (omega^2 = k^5 + P k^3)."""
    import h5py

    with h5py.File(path, "r") as f:
        st = f["checkpoint/state"].attrs
        k, w = f["checkpoint/k"][()], f["checkpoint/w"][()]
        a, v = f["checkpoint/state/a"][()], f["checkpoint/state/v"][()]
        t, P = float(st["step"] * st["h"] + st["t_start"]), float(st["P"])
    c = w * k ** 2 * (a ** 2 + v ** 2 / np.abs(k ** 5 + P * k ** 3))
    return t, float(c[k > k_above].sum() / c.sum())


def table(rs) -> str:
    times = sorted({T for r in rs for T in r[4]})
    head = "| grid (k_min) | " + " | ".join(f"t = {T:g}" for T in times) + " |"
    lines = [head, "|---|" + "---|" * len(times)]
    for label, n, km, ho, pts in rs:
        cells = [f"{pts[T][0]:+.1e} ({pts[T][2]:.2g} rad)" if T in pts else "" for T in times]
        lines.append(f"| {label} ({km:g}) | " + " | ".join(cells) + " |")
    unc = [max(r[4][T][1] for r in rs if T in r[4]) for T in times]
    lines.append("| reference's uncertainty | " + " | ".join(f"+-{u:.0e}" for u in unc) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dir", default=str(ROOT / "study_out" / "errest"))
    ap.add_argument("--modes", default="1000,2000,4000,8000,16000,32000")
    ap.add_argument("--k-min", type=float, default=K_MIN)
    ap.add_argument("--t-end", type=float, default=1000.0)
    a = ap.parse_args(argv)
    rs = rows(Path(a.dir), [int(x) for x in a.modes.split(",")], a.k_min, a.t_end)
    print(table(rs))


if __name__ == "__main__":
    main()
