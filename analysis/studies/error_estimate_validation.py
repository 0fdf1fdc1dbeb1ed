"""The per-run error estimate (coarsen.workflow.error_estimate) against brute force, on scenes it was not
tuned on: every scene's remeshed run (the study's band, runs/paper_coarsening.toml's [remesh])
with ``error_estimate=True`` against a fixed-grid reference refined until converged.

    python analysis/studies/error_estimate_validation.py [--out docs/results/error_estimate.md]
        [--scenes a,b] [--dir study_out/errest]

Scenes (n = 0 starts at rest from t0 = 0; n > 0 with consistent velocity from t0 = 0.1):

    flat k_cut = 5            t = 1, 10, 100, 300, 1000
    flat k_cut = 19.905       (5 x 10^0.6) t = 1, 10, 31.6: the brute force of the k_cut = 5
                              scene read through the exact cut-off symmetry (a flat start on
                              k <= s^(-2/5) k_c at s t is the k_c start at t, k scaled by
                              s^(-2/5)); with s = 10^1.5 the times fall on the output lattice.
                              Brute force to t = 1000 at this cut-off is ~130x the cost.
    flat k_cut = 8, n = 1/2   consistent velocity, t = 1, 3, 10, 30, 100
    flat k_cut = 8, n = 2     consistent velocity, t = 1, 3, 10, 30, 100 (brute force to t = 1000
                              at k_cut = 8 is ~100x the cost; at k_cut = 3 the band fails its
                              energy check at its first remesh for n = 1/2, with or without the
                              early step, and past t ~ 400 the modes near k = 0, driven linearly
                              by the consistent start's velocity, overtake the peak)
    random phase k_cut = 3    seeds 1 and 2, correlation 0.5, t = 1, 10, 100, 300, 1000

The reference: a uniform grid on k <= k_cut (modes above a flat or random start's cut-off stay
zero) with RATTLE at h omega = 0.1 and dk small enough that the top mode's neighbour phase
2.5 k_cut^1.5 dk t stays below 2 pi / 1.5 up to t_end (a uniform grid recurs when it reaches
2 pi), itself run with ``error_estimate=True``: its dk/2 and h/2 runs are the two refinements
that check its convergence. The reference value is Richardson-extrapolated in the step (RATTLE
is second order) and corrected by the dk/2 difference:
ref = b + (4/3)(b_h/2 - b) + (b_dk/2 - b); its uncertainty |b_dk/2 - b| + |b_h/2 - b| / 3 is
in the table. Values between outputs (t = 300, and the reference's times s t of a scaled scene) are
interpolated as powers of t between the neighbouring outputs (``at``).

The criteria: the estimate of k* is at least the true error |k*_run - k*_ref| at >= 90% of the
points, and at most 10x it at >= 90% of them. Run files go to --dir (finished ones are reused;
delete them to recompute); the table is written to --out and printed.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import coarsen
from coarsen.io.runfile import read_series

ROOT = Path(__file__).resolve().parents[2]
BAND = {}  # the default band (trig step, kappa_top 17.5, beta_min 3, taper 1.5; [time] h_omega 0.35)
"""The study's band (runs/paper_coarsening.toml)."""
TIMES = (1.0, 10.0, 100.0, 300.0, 1000.0)
N_TIMES = (1.0, 3.0, 10.0, 30.0, 100.0)
SYM = 10.0 ** 1.5  # time factor of the symmetry between k_cut = 5 and 5 x 10^0.6
BRUTE_H_OMEGA = 0.1


def start(k_cut, n=0.0, kind="uniform", seed=None, correlation=None, t_end=1000.0):
    ini = {"kind": kind, "k_cut": k_cut,
           "velocity": "consistent" if n > 0 else "rest"}
    if seed is not None:
        ini.update(seed=seed, correlation=correlation)
    return {"initial": ini, "constraint": {"n": n},
            "time": {"t0": 0.1 if n > 0 else 0.0, "t_end": t_end, "h_omega": 0.35},
            "output": {"first": 0.1 if n > 0 else 0.01, "per_decade": 20,
                       "spectra_per_decade": 0}}


SCENES = {
    "flat k_cut=5": (start(5.0), "flat5", 1.0, TIMES),
    "flat k_cut=19.905": (start(5.0 * 10 ** 0.6), "flat5", SYM, (1.0, 10.0, 1000.0 / SYM)),
    "flat k_cut=8, n=1/2": (start(8.0, 0.5, t_end=100.0), "n05", 1.0, N_TIMES),
    "flat k_cut=8, n=2": (start(8.0, 2.0, t_end=100.0), "n2", 1.0, N_TIMES),
    "random k_cut=3 seed 1": (start(3.0, kind="random_phase", seed=1, correlation=0.5), "rp1",
                              1.0, TIMES),
    "random k_cut=3 seed 2": (start(3.0, kind="random_phase", seed=2, correlation=0.5), "rp2",
                              1.0, TIMES),
}
"""name -> (start, brute-force reference name, time factor s (reference at s t), times)."""
BRUTE = {"flat5": start(5.0), "n05": start(8.0, 0.5, t_end=100.0),
         "n2": start(8.0, 2.0, t_end=100.0),
         "rp1": start(3.0, kind="random_phase", seed=1, correlation=0.5),
         "rp2": start(3.0, kind="random_phase", seed=2, correlation=0.5)}


def remeshed_config(s):
    k = s["initial"]["k_cut"]
    return {**s, "grid": {"kind": "uniform", "dk": 0.0025, "k_max": k}, "remesh": dict(BAND)}


def brute_config(s):
    k, t_end = s["initial"]["k_cut"], s["time"]["t_end"]
    dk = 2 * math.pi / 1.5 / (2.5 * k ** 1.5 * t_end)
    n = math.ceil(k / dk)
    return {**s, "grid": {"kind": "uniform", "dk": k / n, "k_max": k},
            "time": {**s["time"], "h_omega": BRUTE_H_OMEGA}}


def ensure(cfg: dict, path: Path):
    """The run file ``path`` of ``cfg`` with its error estimate, finished (reused, resumed or
    run); returns the CPU seconds this call spent."""
    t0 = time.process_time()
    if path.exists():
        coarsen.resume(path, error_estimate=True, progress=False)
    else:
        coarsen.run(cfg, out=path, error_estimate=True, progress=False)
    return time.process_time() - t0


def at(t, y, T):
    """y at time T, interpolated between the neighbouring rows as a power of t (log |y| linear
    in log t, exact for y ~ t^a: k* and P fall like powers of t, and linear interpolation in
    log t would leave ~1e-4 of k* between outputs 10^(1/20) apart); linear in log t where the
    two rows differ in sign."""
    m = t > 0
    lt, y = np.log(t[m]), np.asarray(y)[m]
    x = math.log(T)
    j = int(np.clip(np.searchsorted(lt, x), 1, lt.size - 1))
    y0, y1 = y[j - 1], y[j]
    w = (x - lt[j - 1]) / (lt[j] - lt[j - 1])
    if y0 * y1 > 0:
        return float(np.sign(y0) * math.exp((1 - w) * math.log(abs(y0)) + w * math.log(abs(y1))))
    return float((1 - w) * y0 + w * y1)


def reference(d: Path, name: str):
    b = read_series(d / f"brute_{name}.h5")
    dk2 = read_series(d / f"brute_{name}.refined" / "dk_2.h5")
    h2 = read_series(d / f"brute_{name}.refined" / "h_2.h5")
    return b, dk2, h2


def ref_value(ref, key, T):
    b, dk2, h2 = ref
    vb, vd, vh = at(b["t"], b[key], T), at(dk2["t"], dk2[key], T), at(h2["t"], h2[key], T)
    return vb + 4.0 / 3.0 * (vh - vb) + (vd - vb), abs(vd - vb) + abs(vh - vb) / 3.0


EARLY_CUTS = (5.0, 15.0, 30.0)
EARLY_TIMES = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)


def early_step_table(d: Path) -> list[str]:
    """The default band (early step: remesh.early_h_omega 0.1 before early_until = 10) and the
    same band without it (early_until = 0) on flat starts at rest with k_cut = 5, 15 (the paper
    set-up) and 30, against the k_cut = 5 reference read through the cut-off symmetry
    (s = (k_cut / 5)^(5/2)), at every time of EARLY_TIMES the reference reaches (s t <= 1000)."""
    ref = reference(d, "flat5")
    lines = ["| k_cut | early step | " + " | ".join(f"t = {T:g}" for T in EARLY_TIMES) + " |",
             "|---|---|" + "---|" * len(EARLY_TIMES)]
    for kc in EARLY_CUTS:
        s = (kc / 5.0) ** 2.5
        for until in (None, 0.0):
            cfg = remeshed_config(start(kc, t_end=min(1000.0, 1000.0 / s)))
            if until is not None:
                cfg["remesh"] = {**cfg["remesh"], "early_until": until}
            path = d / f"early_{kc:g}_{'default' if until is None else 'off'}.h5"
            if not path.exists():
                coarsen.run(cfg, out=path, progress=False)
            r = read_series(path)
            cells = []
            for T in EARLY_TIMES:
                if T * s > 1000 * (1 + 1e-9):
                    cells.append("")
                    continue
                k_ref, unc = ref_value(ref, "kstar", T * s)
                k_ref, unc = k_ref * s ** 0.4, unc * s ** 0.4
                cells.append(f"{at(r['t'], r['kstar'], T) / k_ref - 1:+.1e} (+-{unc / k_ref:.0e})")
            lines.append(f"| {kc:g} | {'default (0.1 to t = 10)' if until is None else 'off'} | "
                         + " | ".join(cells) + " |")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "error_estimate.md"))
    ap.add_argument("--dir", default=str(ROOT / "study_out" / "errest"))
    ap.add_argument("--scenes", default=None)
    a = ap.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    names = a.scenes.split(",") if a.scenes else list(SCENES)
    cpu = {}
    for name in sorted({SCENES[n][1] for n in names}):
        cpu[f"brute {name}"] = ensure(brute_config(BRUTE[name]), d / f"brute_{name}.h5")
        print(f"reference {name}: {cpu[f'brute {name}']:.1f} CPU-s", flush=True)
    rows = []
    for n in names:
        s, ref_name, factor, times = SCENES[n]
        slug = n.replace(" ", "_").replace("=", "").replace(",", "").replace("/", "_")
        path = d / f"band_{slug}.h5"
        cpu[n] = ensure(remeshed_config(s), path)
        r = read_series(path)
        ref = reference(d, ref_name)
        for T in times:  # the scene at T is the reference at s T, k x s^(2/5), P x s^(4/5)
            k_ref, k_unc = ref_value(ref, "kstar", T * factor)
            k_ref, k_unc = k_ref * factor ** 0.4, k_unc * factor ** 0.4
            k_run, k_est = at(r["t"], r["kstar"], T), at(r["t"], r["kstar_error"], T)
            p_ref, p_unc = ref_value(ref, "P_mean", T * factor)
            p_ref, p_unc = p_ref * factor ** 0.8, p_unc * factor ** 0.8
            p_run, p_est = at(r["t"], r["P_mean"], T), at(r["t"], r["P_mean_error"], T)
            rows.append({"scene": n, "t": T, "kstar": k_run, "kstar_ref": k_ref, "ref_unc": k_unc,
                         "err": k_run - k_ref, "est": k_est, "P_err": p_run - p_ref,
                         "P_est": p_est, "P_unc": p_unc})
    lines = ["| scene | t | k* (run) | k* (reference) | reference uncertainty | true error "
             "k*_run - k*_ref | estimate kstar_error | estimate / true | P_mean error | "
             "P_mean_error | ratio |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        ratio = x["est"] / abs(x["err"]) if x["err"] != 0 else math.inf
        pr = x["P_est"] / abs(x["P_err"]) if x["P_err"] != 0 else math.inf
        lines.append(f"| {x['scene']} | {x['t']:.4g} | {x['kstar']:.7f} | {x['kstar_ref']:.7f} | "
                     f"{x['ref_unc']:.1e} | {x['err']:+.2e} | {x['est']:.2e} | {ratio:.2f} | "
                     f"{x['P_err']:+.2e} | {x['P_est']:.2e} | {pr:.2f} |")
    ratios = np.array([x["est"] / abs(x["err"]) for x in rows])
    pratios = np.array([x["P_est"] / abs(x["P_err"]) for x in rows])
    summary = [
        f"k*: estimate >= true error at {np.mean(ratios >= 1):.0%} of {ratios.size} points "
        f"(goal >= 90%), <= 10x it at {np.mean(ratios <= 10):.0%} (goal >= 90%); "
        f"ratio median {np.median(ratios):.2f}, range {ratios.min():.2f} .. {ratios.max():.2f}",
        f"P_mean: estimate >= true error at {np.mean(pratios >= 1):.0%}, <= 10x at "
        f"{np.mean(pratios <= 10):.0%}; ratio median {np.median(pratios):.2f}",
        "CPU seconds (this process; reused files count 0): "
        + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items()),
    ]
    early = early_step_table(d)
    text = ("# The per-run error estimate against brute force\n\n"
            "Made by `python analysis/studies/error_estimate_validation.py` (its docstring describes the "
            "scenes, the references and the criteria). The run: the study's band "
            f"({', '.join(f'{k} = {v}' for k, v in BAND.items())}) with `error_estimate=True` "
            "(refinements step/2, spacing/2 and remesh x2). True error = k*_run - k*_ref.\n\n"
            + "\n".join(lines) + "\n\n" + "\n".join(f"- {s}" for s in summary) + "\n\n"
            "## The default band's early step against brute force\n\n"
            "k*_band / k*_ref - 1 (reference uncertainty in brackets) of the study's band with "
            "its default early step and without it, flat starts at rest, n = 0; the reference is "
            "the k_cut = 5 brute force above, read at s t with s = (k_cut / 5)^(5/2) (so k_cut = "
            "15 reaches t = 64, k_cut = 30 t = 11).\n\n" + "\n".join(early) + "\n")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
