"""The default band's k* against converged brute force on flat starts at rest (n = 0), with
k_cut = 5, 8, 15 (the paper set-up's start), 20 and 30 at t = 1, 10, 100, 300, 1000, and the cost
of its early step on runs/paper_coarsening.toml.

    python analysis/studies/early_accuracy.py [--out docs/results/early_accuracy.md]
        [--dir study_out/errest] [--repeats 3]

The reference is the k_cut = 5 brute force of analysis/studies/error_estimate_validation.py (a uniform
grid to t = 1000, refined until converged; ``Reference``), read through the exact cut-off
symmetry: a flat start at rest on k <= lam 5 at t is the k_cut = 5 start at s t, s = lam^(5/2),
with k scaled by lam. A point (k_cut, t) is reached when s t <= 1000, or when one of the longer
references of the same construction reaches it (``LONG_FLAT5``: grids finer by 1000 / t_end,
as the recurrence bound sets them; they add k_cut = 15 at t = 100, and k_cut = 8 at t = 1000 and
k_cut = 20 at t = 100; their agreement with the t = 1000 one is in the results file); the
brute force's cost grows like (k_cut^(5/2) t_end)^2, so k_cut = 30 at t = 1000 would take a
reference ~7700x the cost of the first one (to t = 88000), and the points past the longest are
listed as not reached, with the band's own error estimate there (``error_estimate=True``; its
coverage is in docs/results/error_estimate.md). A fixed geometric grid, whose neighbour phase
step at k* stays constant, does not reach further: on this start the modes well above k* keep a
large share of the constraint, and those near the cut-off need the uniform reference's 1/t
spacing at k_cut, where a geometric grid is coarser (analysis/studies/geometric_reference.py; its
measurements against the uniform reference are a section of the results file).

Every band run has its grid on k <= k_cut with the default spacing 0.0025 and the default
``[remesh]`` (its keys k_min, dk_max (= grid.dk) and early_until are absolute, not in the
start's scale). Whether that matters is measured by the band's own symmetry: the k_cut band at
t against the k_cut = 5 band at s t (run to 1000 x 6^(5/2)), k scaled by lam; a band that kept
the symmetry would make the same relative error at (k_cut, t) as at (5, s t).

Cost: the band with its default early step (remesh.early_h_omega = 0.1 for the bands made before
early_until = 10) against the same band without it (early_until = 0) on
runs/paper_coarsening.toml: mode-steps (deterministic: the remesh log's count at the last
remesh) and CPU seconds in this process (best of --repeats, interleaved; the machine is shared,
so CPU seconds move by +-15%).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import coarsen  # noqa: E402
from coarsen.workflow.error_estimate import ErrorEstimate, sidecar  # noqa: E402
from coarsen.io.runfile import read_series  # noqa: E402
from error_estimate_validation import (LONG_FLAT5, at, ensure, flat5_references,  # noqa: E402
                                       reaching, remeshed_config, start)
import geometric_reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CUTS = (5.0, 8.0, 15.0, 20.0, 30.0)
TIMES = (1.0, 10.0, 100.0, 300.0, 1000.0)
GOAL = 1e-4
PAPER = ROOT / "runs" / "paper_coarsening.toml"
GEO_MODES = (1000, 2000, 4000, 8000, 16000, 32000)


def band_file(d: Path, kc: float, variant: str, t_end: float, estimate: bool) -> Path:
    cfg = remeshed_config(start(kc, t_end=t_end),
                          {"early_until": 0.0} if variant == "off" else None)
    path = d / f"early_{kc:g}_{variant}_{t_end:g}.h5"
    ensure(cfg, path, error_estimate=estimate)
    band_file.cfg = cfg
    return path


def mode_steps(path) -> float:
    with h5py.File(path, "r") as f:
        return float(f["remesh/mode_steps"][()][-1])


def cost(d: Path, repeats: int):
    base = coarsen.load_config(PAPER)
    variants = {"early step off (early_until = 0)": {"remesh.early_until": 0.0},
                "default (early_h_omega 0.1 to t = 10)": {}}
    cpu = {n: [] for n in variants}
    steps = {}
    for _ in range(repeats):
        for name, ov in variants.items():
            out = d / f"paper_{'off' if ov else 'default'}.h5"
            t0 = time.process_time()
            coarsen.run(coarsen.load_config(base, ov), out=out, overwrite=True, progress=False)
            cpu[name].append(time.process_time() - t0)
            steps[name] = mode_steps(out)
    return steps, cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "early_accuracy.md"))
    ap.add_argument("--dir", default=str(ROOT / "study_out" / "errest"))
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    refs = flat5_references(d)
    pair = []
    for x in refs[1:]:
        cells = []
        for T in geometric_reference.CHECK_TIMES:
            (v0, u0), (v1, u1) = refs[0].kstar(T), x.kstar(T)
            cells.append(f"t = {T:g}: {v1 / v0 - 1:+.1e} (u {u0 / v0:.0e}, {u1 / v1:.0e})")
        pair.append(f"to t = {x.t_end:g}: " + "; ".join(cells))
    sym_end = 1000.0 * (max(CUTS) / 5.0) ** 2.5
    b5 = read_series(band_file(d, 5.0, "default", sym_end, False))
    head = "| k_cut | " + " | ".join(f"t = {T:g}" for T in TIMES) + " |"
    rule = "|---|" + "---|" * len(TIMES)
    acc, off_rows, sym_rows = [head, rule], [head, rule], [head, rule]
    worst, n_in, n_reached = 0.0, 0, 0
    for kc in CUTS:
        lam = kc / 5.0
        s = lam ** 2.5
        path = band_file(d, kc, "default", 1000.0, True)
        r = read_series(path)
        est_ = ErrorEstimate(coarsen.load_config(band_file.cfg))  # the estimate as this version makes it
        r.update(est_.combine(r, {x.name: read_series(sidecar(path, x))
                                  for x in est_.refinements}))
        r_off = read_series(band_file(d, kc, "off", min(1000.0, 1000.0 / s), False))
        cells, cells_off, cells_sym = [], [], []
        for T in TIMES:
            k = at(r["t"], r["kstar"], T)
            est = at(r["t"], r["kstar_error"], T) / k
            sym = k / (lam * at(b5["t"], b5["kstar"], s * T)) - 1
            cells_sym.append(f"{sym:+.1e}")
            ref = reaching(refs, s * T)
            if ref is None:
                cells.append(f"not reached (reference at t = {s * T:.3g}); estimate {est:.1e}")
                cells_off.append("")
                continue
            k_ref, unc = ref.kstar(s * T)
            k_ref, unc = k_ref * lam, unc * lam
            e = k / k_ref - 1
            n_reached += 1
            n_in += abs(e) + unc / k_ref <= GOAL
            worst = max(worst, abs(e))
            cells.append(f"{e:+.1e} (+-{unc / k_ref:.0e}; estimate {est:.1e})"
                         + (f"; reference to t = {ref.t_end:g}" if ref is not refs[0] else ""))
            cells_off.append(f"{at(r_off['t'], r_off['kstar'], T) / k_ref - 1:+.1e}"
                             if T <= r_off["t"][-1] * (1 + 1e-9) else "")
        acc.append(f"| {kc:g} | " + " | ".join(cells) + " |")
        off_rows.append(f"| {kc:g} | " + " | ".join(cells_off) + " |")
        sym_rows.append(f"| {kc:g} | " + " | ".join(cells_sym) + " |")
    geo = geometric_reference.table(geometric_reference.rows(
        d, GEO_MODES, geometric_reference.K_MIN, 1000.0))
    share = (geometric_reference.constraint_share(d / "brute_flat5.h5", 1.0)[0],
             [(kk, geometric_reference.constraint_share(d / "brute_flat5.h5", kk)[1])
              for kk in (1.0, 4.0)])
    steps, cpu = cost(d, a.repeats)
    (n_off, s_off), (n_on, s_on) = list(steps.items())
    c_off, c_on = min(cpu[n_off]), min(cpu[n_on])
    text = (
        "# The default band's early-time accuracy against brute force\n\n"
        "**Regenerate:** `python analysis/studies/early_accuracy.py` (this script writes this file; its "
        "docstring says how the reference is read and what is measured).\n\n"
        "## k*_band / k*_ref - 1, default band\n\n"
        "Flat starts at rest, n = 0, the default band (early step remesh.early_h_omega = 0.1 "
        "for the bands made before t = 10); in brackets the reference's uncertainty and the run's "
        "own error estimate (kstar_error / k*). The reference is the k_cut = 5 brute force read "
        "at s t, s = (k_cut / 5)^(5/2), a uniform grid to t = 1000; a point with s t past "
        "1000 is read from the first of the longer ones of the same construction that reaches "
        "it (" + ", ".join(f"to t = {t:g} at h omega {h:g}" for t, h in LONG_FLAT5)
        + "; marked). k_cut = 15 is the paper set-up's start "
        "(runs/paper_coarsening.toml: the same grid and band).\n\n"
        + "\n".join(acc) + "\n\n"
        "The longer references against the one to t = 1000, k* ratio - 1 (in brackets their "
        "relative uncertainties, the one to 1000 first):\n\n"
        + "\n".join(f"- {p}" for p in pair) + "\n\n"
        f"Within {GOAL:.0e} (|e| + u): {n_in} of the {n_reached} points the reference reaches; "
        f"largest |e| {worst:.1e}.\n\n"
        "## The same band without the early step (early_until = 0)\n\n"
        + "\n".join(off_rows) + "\n\n"
        "## The band's own symmetry: k*_band(k_cut, t) / (lam k*_band(5, s t)) - 1\n\n"
        "Both default bands (the k_cut = 5 one run to t = 1000 x 6^(5/2)). The exact solutions "
        "are the same after scaling, so this is the difference of the two bands' errors: the "
        "band's absolute keys (k_min, the spacing dk_max = grid.dk, early_until) do not scale "
        "with the start, and the k_cut = 5 band at s t is a late time for it. A band that kept "
        "the symmetry would show 0; it bounds how much the absolute keys can matter. The "
        "k_cut = 5 row is 0 by construction.\n\n"
        + "\n".join(sym_rows) + "\n\n"
        "## Why not past the reference: a fixed geometric grid as the k_cut = 5 reference\n\n"
        "k*_geometric / k*_ref - 1 on the flat k_cut = 5 start against the uniform reference, "
        "RATTLE at h omega 0.1 (one row at 0.05), no remeshing; in brackets the top node's "
        "neighbour phase step 2.5 k_cut^1.5 dk_top t (analysis/studies/geometric_reference.py, whose "
        "docstring says why). A geometric grid keeps the phase step at k* constant, but the "
        "modes well above k* keep a large share of the constraint, and those near the cut-off "
        "recur once the top's phase "
        "step nears 2 pi; the uniform reference keeps it below 2 pi / 1.5 to t = 1000, and a "
        "geometric grid, coarser at the top by ln(k_max / k_min), needs that many times its "
        "modes for the same reach. The share of the constraint (sum w k^2 of the squared "
        f"oscillation envelopes) on the uniform reference at t = {share[0]:.4g}: "
        + ", ".join(f"{x:.0%} in k > {kk:g}" for kk, x in share[1]) + ".\n\n"
        + geo + "\n\n"
        "## Cost of the early step: runs/paper_coarsening.toml to t = 1e10\n\n"
        "| band | mode-steps | CPU s (each repeat) |\n|---|---|---|\n"
        + "\n".join(f"| {n} | {steps[n]:.4e} | {', '.join(f'{c:.2f}' for c in cpu[n])} |"
                    for n in steps) + "\n\n"
        f"Ratio default / off: mode-steps {s_on / s_off:.3f}, CPU {c_on / c_off:.2f} (best of "
        f"{a.repeats}; target <= 1.5).\n")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
