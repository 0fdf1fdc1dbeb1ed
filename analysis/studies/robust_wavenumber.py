"""The robust dominant wavenumber (coarsen.engine.wavenumber) on real runs.

    python analysis/studies/robust_wavenumber.py [--seeds 1,2] [--out study_out/robust]

Runs the paper set-up to t = 1e10 with remeshing (uniform start and random phases, correlation
1, 10 spectra per decade; ~10 s each) and prints
  * uniform start: max |kstar_robust / kstar - 1| over every output t >= 1, and the largest
    second lobe (its height over the tallest) over the spectra t >= 1;
  * random starts: the zeros of the initial amplitude A(k) = cos phi(k) and the times they cross
    the peak (k0 t^(2/5) = k* t^(2/5)); the largest jump of kstar and of kstar_robust between two
    outputs (20 per decade), in ln(k t^(2/5));
  * the alternatives that do not jump, on the uniform start: the peak of |a|^2 smoothed by a
    Gaussian in ln k (sigma 0.1, 0.3) and the |a|^(2p)-weighted mean of ln k (p = 2, 4, 8),
    each as a ratio to k* at t = 1, 1e2, ..., 1e10 (why kstar_robust is not one of them);
  * convergence under refinement: kstar_robust t^(2/5) at 1e2 ... 1e10 of the random starts
    with the band's spacing halved and its step halved (relative changes).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def config(kind, seed=None, remesh=None, t_end=1e10, spectra=10):
    from coarsen.config import legacy_config, parse_config
    ini = {"kind": kind, "k_cut": 15.0}
    if kind == "random_phase":
        ini.update(seed=seed, correlation=1.0)
    # the band of its time (RATTLE at h omega 0.1, top from beta, ...) unless set
    return parse_config(legacy_config({"grid": {"dk": 1 / 400, "k_max": 15.0}, "initial": ini,
                                       "time": {"t0": 0.0, "t_end": t_end},
                                       "output": {"per_decade": 20, "spectra_per_decade": spectra},
                                       "remesh": remesh or {}}))


def run(cfg, path):
    from coarsen.workflow.job import run_to_file
    if not Path(path).exists():
        run_to_file(cfg, path, progress=False)
    from coarsen.io.runfile import read_series, read_spectra
    return read_series(path), read_spectra(path)


def smoothed_peak(k, a, sigma):
    u = np.log(k)
    uu = np.linspace(u[-1] - 12.0, u[-1], 8000)
    p = np.interp(uu, u, a * a)
    du = uu[1] - uu[0]
    x = np.arange(-int(4 * sigma / du), int(4 * sigma / du) + 1) * du
    s = np.convolve(p, np.exp(-0.5 * (x / sigma) ** 2), "same")
    return float(np.exp(uu[np.argmax(s)]))


def power_mean(k, a, p):
    w = np.gradient(k) * (np.abs(a) / np.abs(a).max()) ** (2 * p)
    return float(np.exp(np.sum(w * np.log(k)) / np.sum(w)))


def decade_rows(s, key):
    t = s["t"]
    return {d: float(s[key][np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - d * np.log(10)))] * 10.0 ** (0.4 * d))
            for d in range(0, 11) if t[-1] >= 10.0 ** d * 0.999}


def main():
    from coarsen.engine.modes import initial
    from coarsen.engine.modes.grid import ModeGrid
    from coarsen.engine.wavenumber import lobes
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--out", default=str(ROOT / "study_out" / "robust"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = {}
    s, sp = run(config("uniform"), out / "uniform.h5")
    late = s["t"] >= 1.0
    rel = float(np.max(np.abs(s["kstar_robust"][late] / s["kstar"][late] - 1)))
    second = 0.0
    for x in sp:
        if x["t"] >= 1.0:
            h = np.sort(lobes(x["k"], x["a"], floor=0.3)[1])[::-1]
            second = max(second, float(h[1] / h[0]) if h.size > 1 else 0.0)
    print(f"uniform: max |kstar_robust/kstar - 1| over t >= 1: {rel:.1e}; largest second lobe {second:.3f}")
    alt = {}
    for x in sp:
        d = np.log10(max(x["t"], 1e-300))
        if abs(d - round(d)) < 0.01 and round(d) % 2 == 0 and round(d) >= 0:
            k, a, ks = x["k"], x["a"], x["kstar"]
            alt[int(round(d))] = {"smooth 0.1": smoothed_peak(k, a, 0.1) / ks, "smooth 0.3": smoothed_peak(k, a, 0.3) / ks,
                                  **{f"power {p}": power_mean(k, a, p) / ks for p in (2, 4, 8)}}
    for name in next(iter(alt.values())):
        print(f"  alternative {name:10s} / k*: " + " ".join(f"1e{d}: {v[name]:.4f}" for d, v in sorted(alt.items())))
    res["uniform"] = {"max_rel_robust_vs_kstar": rel, "largest_second_lobe": second, "alternatives": alt}
    for seed in (int(x) for x in args.seeds.split(",")):
        s, sp = run(config("random_phase", seed), out / f"random_phase-{seed}.h5")
        g = ModeGrid.from_nodes(np.geomspace(1e-6, 15.0, 200000))
        A = initial.random_phase(g, 15.0, seed, correlation=1.0)[0]
        zeros = g.k[np.flatnonzero(np.diff(np.sign(A)))]
        t = s["t"]
        m = t >= 1.0
        kap, kr = s["kstar"][m] * t[m] ** 0.4, s["kstar_robust"][m] * t[m] ** 0.4
        crossings = []
        for z in zeros:
            c = np.flatnonzero(np.diff(np.sign(z * t[m] ** 0.4 - kap)))
            crossings += [(float(z), float(t[m][i])) for i in c[:1]]
        ja, jr = np.abs(np.diff(np.log(kap))), np.abs(np.diff(np.log(kr)))
        print(f"random_phase-{seed}: zeros of A at k = {', '.join(f'{z:.4g}' for z in zeros[:6])}; "
              f"crossing the peak at t = {', '.join(f'{c[1]:.3g} (k0 {c[0]:.3g})' for c in crossings)}")
        print(f"  largest jump between outputs (20/decade) of ln(k t^0.4): kstar {ja.max():.3f} at "
              f"t = {t[m][1 + ja.argmax()]:.3g}, kstar_robust {jr.max():.3f} at t = {t[m][1 + jr.argmax()]:.3g}")
        conv = {}
        base = decade_rows(s, "kstar_robust")
        for name, tab in (("spacing/2", {"phase": 0.25, "ppd": 400.0, "dk_max": 1 / 800}),
                          ("step/2", {"h_omega": 0.05})):
            s2, _ = run(config("random_phase", seed, tab, spectra=0), out / f"random_phase-{seed}_{name.replace('/', '')}.h5")
            r2 = decade_rows(s2, "kstar_robust")
            conv[name] = {d: r2[d] / base[d] - 1 for d in base if d >= 2}
            print(f"  {name:9s} kstar_robust t^0.4 rel. change: " + " ".join(f"1e{d}: {v:+.1e}" for d, v in conv[name].items()))
        res[f"random_phase-{seed}"] = {"zeros": zeros[:10].tolist(), "crossings": crossings,
                                       "max_jump_kstar": float(ja.max()), "max_jump_robust": float(jr.max()),
                                       "convergence": conv}
    (out / "robust.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
