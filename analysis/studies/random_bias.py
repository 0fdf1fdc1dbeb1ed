"""The random starts' bias bounded: brute force through the early phase, then the default band.

The default band (runs/random_phase_late.toml: random phases, correlation 1, at rest, to
t = 1e100) drops the coherent part of the modes it moves out early, while a random start's P is
still rough; that error survives as a shift of the late-time law's constant c. Here each seed is
run twice to t = 1e100:

  * default: runs/random_phase_late.toml from t0 = 0, as the ensemble study runs it;
  * handed:  a fixed uniform grid (dk = 1/DK, RATTLE at h omega_max = H, every mode resolved)
    from t0 = 0 to T_HAND, then that run file's final state continued by the same default band
    (``[initial] kind = "continue"``, ``velocity = "keep"``: the band is laid at T_HAND by a
    remesh of the fixed grid's state, the frozen modes below its lowest node taken as flat).

and the flat (uniform) start runs/paper_late.toml once. One refinement (dk/2, h/2) of the brute
force on --refine seeds compares the hand-over state (k*, P averaged over the last decade,
energy at T_HAND, the coherent part of the modes the hand-over moves) and the c it leads to;
--extra-seeds are also handed over at --extra-t-hand, and the runs handed at T_HAND compared
with that longer brute force over (T_HAND, --extra-t-hand].

The hand-over's own remesh moves most of (A2) to the out-band at once and rescales the band
onto (A2) by what the moved modes carried coherently; ``analyze`` recomputes that remesh
(``handover_remesh``) and fits each run's shift of c against its rescale, shift = A + B
(scale - 1): A is the shift a hand-over without rescale would give, the bound on the default
band's bias.

    python analysis/studies/random_bias.py run [--seeds 1:8] [--dk 3200] [--h-omega 0.35] [--t-hand 100]
                                       [--refine 1] [--extra-t-hand 300 --extra-seeds 1:2]
        run files to study_out/random_bias/, one run at a time; the CPU seconds of each
        (time.process_time of this process) to study_out/random_bias/cost.json
    python analysis/studies/random_bias.py analyze
        per seed: the theory's constant c (``coarsen.science.drift.fit_laws``, law "theory", t = 1e3 ..
        1e100, error bars 1e-3 y, as analysis/random_ensemble.py fits it) of -P_mean t^(4/5) and
        of k* t^(2/5), default and handed, and the shift; the brute force's roughness of P
        (rms of P / P_mean - 1 over each decade's outputs); the ensemble's mean k* t^(2/5) and
        -P_mean t^(4/5) per decade both ways, their offset from the flat start and the paired
        shift (handed - default), each with the studentized bootstrap 95% CI of
        ``coarsen.workflow.ensemble.bootstrap_ci``; writes docs/results/random_bias.md and
        study_out/random_bias/bias.json
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "study_out" / "random_bias"
CASE = ROOT / "runs" / "random_phase_late.toml"
FLAT = ROOT / "runs" / "paper_late.toml"
DOC = ROOT / "docs" / "results" / "random_bias.md"
DECADES = (3, 4, 6, 10, 20, 30, 50, 70, 100)


def _table(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def brute_name(dk, h_omega, t_hand):
    return f"brute_dk{dk}_h{h_omega:g}_t{t_hand:g}"


def brute_config(seed, dk, h_omega, t_hand):
    """The study's start (runs/random_phase_late.toml, this seed) on a fixed grid dk = 1/dk,
    RATTLE at h omega_max = h_omega, to t_hand."""
    from coarsen.config import parse_config
    d = copy.deepcopy(_table(CASE))
    d.pop("remesh")
    d["initial"]["seed"] = int(seed)
    d["grid"]["dk"] = 1.0 / dk
    d["time"].update(t_end=float(t_hand), h_omega=float(h_omega))
    return parse_config(d)


def handed_config(brute_file):
    """The default band of runs/random_phase_late.toml continued from the final state of the
    fixed-grid run file ``brute_file`` (velocities kept), to the case's t_end."""
    from coarsen.config import parse_config
    from coarsen.io.runfile import read_series
    d = copy.deepcopy(_table(CASE))
    d["initial"] = {"kind": "continue", "file": str(brute_file), "velocity": "keep"}
    d["time"]["t0"] = float(read_series(brute_file)["t"][-1])
    return parse_config(d)


def default_config(seed):
    from coarsen.config import load_config
    from coarsen.workflow.ensemble import seed_config
    return seed_config(load_config(CASE), int(seed))


def _cost_book():
    path = OUT / "cost.json"
    return path, (json.loads(path.read_text()) if path.exists() else {})


def timed_run(cfg, out, max_wall=None):
    """run_to_file(cfg, out) unless out exists; its CPU seconds into cost.json. A run that
    fails, or is stopped after max_wall seconds, is reported and left (status not finished)."""
    from coarsen.errors import CoarsenError
    from coarsen.workflow.job import run_to_file
    out = Path(out)
    path, book = _cost_book()
    if out.exists():
        return book.get(str(out.relative_to(OUT)), math.nan)
    out.parent.mkdir(parents=True, exist_ok=True)
    cpu, wall = time.process_time(), time.perf_counter()
    try:
        run_to_file(cfg, out, progress=False, max_wall=max_wall)
    except CoarsenError as e:  # a run that stops says so, and the others go on
        print(f"  {out.relative_to(OUT)}: FAILED: {e}", flush=True)
        return math.nan
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    path, book = _cost_book()
    book[str(out.relative_to(OUT))] = cpu
    path.write_text(json.dumps(book, indent=1, sort_keys=True))
    print(f"  {out.relative_to(OUT)}: {cpu:.1f} CPU-s, {wall:.1f} s wall", flush=True)
    return cpu


def parse_seeds(text):
    """"a:b" (a .. b inclusive) or "a,b,c"; "" is none."""
    out = []
    for part in filter(None, (text or "").split(",")):
        lo, _, hi = part.partition(":")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def cmd_run(args):
    OUT.mkdir(parents=True, exist_ok=True)
    from coarsen.config import load_config
    timed_run(load_config(FLAT), OUT / "uniform.h5")
    plan = [(s, args.dk, args.h_omega, args.t_hand) for s in parse_seeds(args.seeds)]
    plan += [(s, 2 * args.dk, args.h_omega / 2, args.t_hand) for s in parse_seeds(args.refine)]
    plan += [(s, args.dk, args.h_omega, args.extra_t_hand) for s in parse_seeds(args.extra_seeds)]
    for seed in parse_seeds(args.seeds):
        timed_run(default_config(seed), OUT / "default" / f"seed-{seed}.h5")
    for seed, dk, h, th in plan:
        name = brute_name(dk, h, th)
        brute = OUT / name / f"seed-{seed}.h5"
        timed_run(brute_config(seed, dk, h, th), brute)
        # a handed run takes about as long as a default one; one that runs for 5x that has
        # gone wrong (a band that cannot shed its nodes) and is stopped
        timed_run(handed_config(brute), OUT / f"handed_{name}" / f"seed-{seed}.h5",
                  max_wall=args.max_wall)


# analysis -------------------------------------------------------------------------------------

def law_c(t, y, key, t_min=1e3, thin=5):
    """The theory's constant c of the series y(t) (k* t^(2/5): key "kstar"; -P t^(4/5): "P"),
    fitted on t >= t_min, every thin-th output, error bars 1e-3 y (analysis/random_ensemble.py's
    fit, restricted to the one law)."""
    from coarsen.science.drift import fit_laws
    m = (t >= t_min) & np.isfinite(y) & (y > 0)
    idx = np.flatnonzero(m)[::thin]
    f = fit_laws(t[idx], y[idx], 1e-3 * y[idx], gamma=0.4 if key == "kstar" else 0.8, series=key,
                 laws=("theory",))
    return f["theory"].params["c"] if "theory" in f else math.nan


def compensated(series):
    """(t, k* t^(2/5)), (t_mid, -P_mean t_mid^(4/5)) of a run's series."""
    t = series["t"]
    tm = np.concatenate(([t[0]], 0.5 * (t[1:] + t[:-1])))
    return (t, series["kstar"] * t ** 0.4), (tm, -series["P_mean"] * tm ** 0.8)


def at(t, y, tc):
    i = int(np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - math.log(tc))))
    if abs(math.log(t[i] / tc)) > 0.06:  # half the 20-per-decade spacing (t_mid included)
        return math.nan
    return float(y[i])


def roughness(series, t_lo, t_hi):
    """P's roughness on the slow scale: the rms relative scatter of -P_mean t^(4/5) (P averaged
    over each output interval, 12% of t) about a quadratic in ln t over (t_lo, t_hi]."""
    _, (tm, p) = compensated(series)
    m = (tm > t_lo) & (tm <= t_hi)
    if m.sum() < 5:
        return math.nan
    x = np.log(tm[m])
    r = p[m] - np.polyval(np.polyfit(x, p[m], 2), x)
    return float(np.sqrt(np.mean(r * r)) / np.mean(p[m]))


def handover_remesh(brute_file):
    """The hand-over's own remesh (the band laid on the fixed grid's state at its end, which
    the handed run's remesh table does not hold), recomputed: the share of (A2) moved to the
    out-band, the moved modes' phase-mean minus instantaneous share (their coherent part, in
    units of C), the band's rescale onto its target (scale - 1) and the relative energy change."""
    from coarsen.remesh.build import from_config
    cfg = handed_config(brute_file)
    rem = from_config(cfg)
    rem.initial_state(cfg.time.t0, cfg.initial.velocity)
    info = rem.log[-1]
    return {key: float(info[key]) for key in ("moved", "moved_mean_minus_inst", "scale_minus_1",
                                               "energy_change", "K", "n_modes")}


def indicator(path):
    """The out-band indicator of a run file: max |projection| over its remeshes."""
    from coarsen.io.runfile import read_record
    from coarsen.remesh.check import outband_indicator
    return outband_indicator(read_record(path).remeshes)[0]


def at_hand(series):
    """k*, P averaged over the last decade (from P_integral) and energy at a run's last output."""
    t, I = series["t"], series["P_integral"]
    j = int(np.argmin(np.abs(np.log(np.maximum(t, 1e-300)) - math.log(t[-1] / 10))))
    return {"t": float(t[-1]), "kstar": float(series["kstar"][-1]),
            "P_decade": float((I[-1] - I[j]) / (t[-1] - t[j])), "energy": float(series["energy"][-1])}


def start_amplitude(path):
    """|a| at the band's lowest node in the last spectrum (the frozen amplitude a_0)."""
    from coarsen.io.runfile import read_spectra
    return float(abs(read_spectra(path)[-1]["a"][0]))


def ci(values):
    from coarsen.workflow.ensemble import bootstrap_ci
    v = np.asarray(values, float)
    lo, hi = bootstrap_ci(v)
    return float(v.mean()), float(lo[0]), float(hi[0])


def cmd_analyze(args):
    from coarsen.io.runfile import read_record, read_series
    _, cost = _cost_book()
    uni = read_series(OUT / "uniform.h5")
    (tu, ku), (tum, pu) = compensated(uni)
    flat = {"c_P": law_c(tum, pu, "P"), "c_kstar": law_c(tu, ku, "kstar"),
            "a0": start_amplitude(OUT / "uniform.h5"), "cpu": cost.get("uniform.h5", math.nan)}
    res = {"flat": flat, "sets": {}}
    sets = sorted(p.name for p in OUT.glob("handed_*") if p.is_dir())
    for name in sets:
        bname = name[len("handed_"):]
        rows = []
        for f in sorted((OUT / name).glob("seed-*.h5"), key=lambda p: int(p.stem.split("-")[1])):
            seed = int(f.stem.split("-")[1])
            dfile, bfile = OUT / "default" / f.name, OUT / bname / f.name
            if not dfile.exists():
                continue
            status = {str(p.relative_to(OUT)): read_record(p).status for p in (dfile, f, bfile)}
            if set(status.values()) != {"finished"}:
                print(f"  seed {seed}: left out, runs not finished: {status}")
                miss = {"set": name, "seed": seed, "status": status}
                if read_record(bfile).status == "finished":
                    miss["handover"] = handover_remesh(bfile)
                    hs = read_series(f)
                    miss["last"] = {"t": float(hs["t"][-1]), "n_modes": float(hs["n_modes"][-1]),
                                    "P": float(hs["P"][-1]), "kstar": float(hs["kstar"][-1])}
                res.setdefault("left_out", []).append(miss)
                continue
            row = {"seed": seed}
            for tag, path in (("default", dfile), ("handed", f)):
                (t, k), (tm, p) = compensated(read_series(path))
                row[tag] = {"c_P": law_c(tm, p, "P"), "c_kstar": law_c(t, k, "kstar"),
                            "a0": start_amplitude(path), "indicator": indicator(path),
                            "k": {d: at(t, k, 10.0 ** d) for d in DECADES},
                            "p": {d: at(tm, p, 10.0 ** d) for d in DECADES},
                            "cpu": cost.get(str(path.relative_to(OUT)), math.nan)}
            b = read_series(bfile)
            th = float(b["t"][-1])
            row["brute"] = {"at_hand": at_hand(b), "rough": roughness(b, th / 3.01, th),
                            "rough_early": roughness(b, 1.0, 10.0), "handover": handover_remesh(bfile),
                            "cpu": cost.get(str(bfile.relative_to(OUT)), math.nan)}
            rows.append(row)
        if rows:
            res["sets"][name] = rows
    write_doc(res, flat, args)
    (OUT / "bias.json").write_text(json.dumps(res, indent=1, default=float))


def _set_parts(name):
    """(dk, h_omega, t_hand) of a set name handed_brute_dk{dk}_h{h}_t{t}."""
    dk, rest = name[len("handed_brute_dk"):].split("_h", 1)
    h, th = rest.split("_t", 1)
    return int(dk), float(h), float(th)


def against(run, ref, t_from):
    """A run against a reference series over the reference's outputs in (t_from, T]: the
    largest |k* / k*_ref - 1|, that error at T, and the error of P averaged over (T/3, T]."""
    t, T = ref["t"], ref["t"][-1]
    errs = []
    for i in np.flatnonzero(t > t_from * (1 + 1e-9)):
        j = int(np.argmin(np.abs(run["t"] - t[i])))
        if abs(run["t"][j] / t[i] - 1) < 1e-4:  # the same nominal output, to a step
            errs.append(run["kstar"][j] / ref["kstar"][i] - 1)
    ta, tb = T / 3, T

    def pbar(s):  # P_integral counts from the run's own t0: a difference over [ta, tb]
        a, b = (int(np.argmin(np.abs(s["t"] - x))) for x in (ta, tb))
        return (s["P_integral"][b] - s["P_integral"][a]) / (s["t"][b] - s["t"][a])
    errs = np.array(errs) if errs else np.array([math.nan])
    return float(np.max(np.abs(errs))), float(errs[-1]), float(pbar(run) / pbar(ref) - 1)


def ols(x, y):
    """Least squares y = A + B x: (A, B, their standard errors, the correlation of x and y)."""
    X = np.vstack([np.ones_like(x), x]).T
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    s2 = float(r @ r) / max(x.size - 2, 1)
    cov = s2 * np.linalg.inv(X.T @ X)
    return (float(coef[0]), float(coef[1]), float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1])),
            float(np.corrcoef(x, y)[0, 1]))


def _fmt_ci(m, lo, hi, f="+.3f"):
    return f"{m:{f}} [{lo:{f}}, {hi:{f}}]"


def write_doc(res, flat, args):
    from coarsen.io.runfile import read_series
    lines = []
    L = lines.append
    L("**Regenerate:** `nice -n 10 python analysis/studies/random_bias.py run --seeds 1:16 --refine 1 "
      "--extra-seeds 1:3 --extra-t-hand 300 --max-wall 300` then `python analysis/studies/random_bias.py analyze` "
      "(writes this file and `study_out/random_bias/bias.json`; CPU seconds are "
      "`time.process_time` of one run on the shared 2-core machine)")
    L("")
    main_set = max(res["sets"], key=lambda n: (len(res["sets"][n]), -_set_parts(n)[0]))
    rows = res["sets"][main_set]
    dk, h, th = _set_parts(main_set)
    L(f"Each seed of `runs/random_phase_late.toml` (correlation 1, at rest) run twice to t = 1e100: "
      f"**default**, the default band from t = 0 (as the ensemble study); **handed**, a fixed grid "
      f"dk = 1/{dk}, h omega_max = {h:g} (every mode resolved) to t = {th:g}, then its state continued "
      f"by the same band (`[initial] kind = \"continue\"`, `velocity = \"keep\"`; the frozen modes "
      f"below the grid from the run's own start, `coarsen/workflow/problem.py (`start_model`)`). c is the theory's "
      f"constant (`coarsen.science.drift.fit_laws`, law \"theory\", t = 1e3 .. 1e100, every 5th output, error "
      f"bars 1e-3 y), of -P_mean t^(4/5) (c_P) and of k* t^(2/5) (c_k). a_0 is |a| at the band's "
      f"lowest node at 1e100 (the frozen amplitude that sets c). P rough: P's roughness on the slow "
      f"scale in the brute force, the rms relative scatter of -P_mean t^(4/5) (P averaged over "
      f"each output interval, 12% of t) about a quadratic in ln t, over t in (1, 10] and over the "
      f"hand-over's last factor 3, (T/3, T]. The out-band indicator is the largest correction "
      f"onto (A2)'s rate at a remesh (`coarsen.remesh.check`): what the modes moved out still "
      f"carried coherently.")
    L("")
    L(f"Flat start (`runs/paper_late.toml`): c_P = {flat['c_P']:.4f}, c_k = {flat['c_kstar']:.4f} "
      f"({flat['cpu']:.0f} CPU-s).")
    L("")
    for name in sorted(res["sets"], key=lambda n: (n != main_set, n)):
        rows_n = res["sets"][name]
        L(f"**{name[len('handed_'):]}**")
        L("")
        L("| seed | c_P default | c_P handed | shift | c_k default | c_k handed | shift | "
          "a_0 handed / default - 1 | P rough (1, 10] / (T/3, T] | out-band indicator default / handed | "
          "hand-over: moved / coherent / scale - 1 | CPU-s default / brute / handed |")
        L("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows_n:
            d, hh, b = r["default"], r["handed"], r["brute"]
            L(f"| {r['seed']} | {d['c_P']:.4f} | {hh['c_P']:.4f} | {hh['c_P'] - d['c_P']:+.4f} | "
              f"{d['c_kstar']:.4f} | {hh['c_kstar']:.4f} | {hh['c_kstar'] - d['c_kstar']:+.4f} | "
              f"{hh['a0'] / d['a0'] - 1:+.1e} | {b['rough_early']:.3f} / {b['rough']:.3f} | "
              f"{d['indicator']:.1e} / {hh['indicator']:.1e} | "
              f"{b['handover']['moved']:.2f} / {b['handover']['moved_mean_minus_inst']:+.4f} / "
              f"{b['handover']['scale_minus_1']:+.4f} | "
              f"{d['cpu']:.0f} / {b['cpu']:.0f} / {hh['cpu']:.0f} |")
        L("")
        if len(rows_n) >= 2:
            for key, label in (("c_P", "c_P"), ("c_kstar", "c_k")):
                dv = np.array([r["default"][key] for r in rows_n])
                hv = np.array([r["handed"][key] for r in rows_n])
                L(f"- {label}: mean shift handed - default {_fmt_ci(*ci(hv - dv), f='+.4f')}; the "
                  f"ensemble's offset from the flat start, mean c - c_flat: default "
                  f"{_fmt_ci(*ci(dv - flat[key]))}, handed {_fmt_ci(*ci(hv - flat[key]))} "
                  f"(95% CI, {len(rows_n)} seeds)")
            L("")
    # the shift against the hand-over's own rescale, every handed run of every set
    pts = [(r["brute"]["handover"]["scale_minus_1"], r["handed"][key] - r["default"][key], key)
           for rows_n in res["sets"].values() for r in rows_n for key in ("c_P", "c_kstar")]
    L("**The shift against the hand-over's rescale.** Least squares shift = A + B (scale - 1) over "
      "every handed run above (all sets); A, the shift a hand-over without rescale would give, "
      "with its 95% interval (Student t, n - 2 degrees of freedom):")
    L("")
    res["regression"] = {}
    for key, label in (("c_P", "c_P"), ("c_kstar", "c_k")):
        x = np.array([p[0] for p in pts if p[2] == key])
        y = np.array([p[1] for p in pts if p[2] == key])
        if x.size < 3:
            continue
        A, B, sA, sB, rr = ols(x, y)
        from scipy.stats import t as student
        q = student.ppf(0.975, x.size - 2)
        res["regression"][key] = {"A": A, "B": B, "sA": sA, "sB": sB, "r": rr, "n": int(x.size)}
        L(f"- {label}: A = {A:+.4f} [{A - q * sA:+.4f}, {A + q * sA:+.4f}], B = {B:+.2f} +- {sB:.2f}, "
          f"correlation {rr:+.3f}, {x.size} runs")
        # the main set's seeds with the rescale's part removed: shift - B (scale - 1)
        dv = np.array([r["default"][key] for r in rows])
        cv = np.array([r["handed"][key] - B * r["brute"]["handover"]["scale_minus_1"] for r in rows])
        res["regression"][key]["corrected"] = cv.tolist()
        L(f"  - per seed of `{main_set[len('handed_'):]}`, shift - B (scale - 1): "
          + ", ".join(f"{r['seed']}: {c - d:+.3f}" for r, c, d in zip(rows, cv, dv))
          + f"; mean {_fmt_ci(*ci(cv - dv), '+.3f')}; the ensemble's offset mean c - c_flat: default "
          f"{_fmt_ci(*ci(dv - flat[key]))}, handed and corrected {_fmt_ci(*ci(cv - flat[key]))}")
    L("")
    # hand-over time and refinement: the same seeds, other brute forces
    L("**The brute force's convergence** (the same seeds; differences of the handed runs' c, and "
      "of the state at the hand-over: k*, P averaged over the decade before it, total energy)")
    L("")
    L("| seed | against | c_P | c_k | k* | P (decade) | energy | CPU-s brute |")
    L("|---|---|---|---|---|---|---|---|")
    base = {r["seed"]: r for r in rows}
    for name, rows_n in sorted(res["sets"].items()):
        if name == main_set:
            continue
        for r in rows_n:
            c = base.get(r["seed"])
            if c is None:
                continue
            a, b = r["brute"]["at_hand"], c["brute"]["at_hand"]
            same_t = abs(a["t"] / b["t"] - 1) < 1e-6
            L(f"| {r['seed']} | {name[len('handed_brute_'):]} - {main_set[len('handed_brute_'):]} | "
              f"{r['handed']['c_P'] - c['handed']['c_P']:+.1e} | "
              f"{r['handed']['c_kstar'] - c['handed']['c_kstar']:+.1e} | "
              + (f"{a['kstar'] / b['kstar'] - 1:+.1e} | {a['P_decade'] / b['P_decade'] - 1:+.1e} | "
                 f"{a['energy'] / b['energy'] - 1:+.1e}" if same_t else "(t differs) | | ")
              + f" | {r['brute']['cpu']:.0f} |")
    L("")
    # the runs against a longer brute force over the time it adds: (T_main, T]
    longer = [n for n in res["sets"] if _set_parts(n)[2] > th and _set_parts(n)[:2] == (dk, h)]
    if longer:
        L(f"**Against the longer brute force** (over its outputs in ({th:g}, T]; k* relative error, "
          "largest and at T; P averaged over (T/3, T] from P_integral):")
        L("")
        L("| seed | brute force | default k* max / at T | handed at "
          f"{th:g}: k* max / at T | default P | handed P |")
        L("|---|---|---|---|---|---|")
        for name in longer:
            bn = name[len("handed_"):]
            for r in res["sets"][name]:
                ref = read_series(OUT / bn / f"seed-{r['seed']}.h5")
                cells = []
                for path in (OUT / "default" / f"seed-{r['seed']}.h5",
                             OUT / main_set / f"seed-{r['seed']}.h5"):
                    cells.append(against(read_series(path), ref, th) if path.exists() else None)
                if None in cells:
                    continue
                (dk_, dT, dP), (hk_, hT, hP) = cells
                L(f"| {r['seed']} | {bn} | {dk_:.1e} / {dT:+.1e} | {hk_:.1e} / {hT:+.1e} | "
                  f"{dP:+.1e} | {hP:+.1e} |")
        L("")
    L(f"**The ensemble's offset from the flat start, both ways** ({len(rows)} seeds of "
      f"`{main_set[len('handed_'):]}`): mean / flat - 1 with its 95% CI (studentized bootstrap, "
      "`coarsen.workflow.ensemble.bootstrap_ci`), and the paired shift (handed - default) / flat of the same "
      "seeds (no correction for the hand-over's rescale).")
    L("")
    L("| t | quantity | flat | default | handed | handed - default |")
    L("|---|---|---|---|---|---|")
    (tu, ku), (tum, pu) = compensated(read_series(OUT / "uniform.h5"))
    for d in DECADES:
        for q, (tf, yf) in (("k", (tu, ku)), ("p", (tum, pu))):
            fv = at(tf, yf, 10.0 ** d)
            dv = np.array([r["default"][q][d] for r in rows]) / fv - 1
            hv = np.array([r["handed"][q][d] for r in rows]) / fv - 1
            if not (np.all(np.isfinite(dv)) and np.all(np.isfinite(hv)) and math.isfinite(fv)):
                continue
            qn = "k* t^(2/5)" if q == "k" else "-P t^(4/5)"
            L(f"| 1e{d} | {qn} | {fv:.5f} | {_fmt_ci(*ci(dv), '+.2e')} | {_fmt_ci(*ci(hv), '+.2e')} | "
              f"{_fmt_ci(*ci(hv - dv), '+.2e')} |")
    L("")
    for miss in res.get("left_out", []):
        extra = ""
        if "handover" in miss:
            ho, last = miss["handover"], miss["last"]
            extra = (f" Its hand-over: moved {ho['moved']:.2f}, coherent {ho['moved_mean_minus_inst']:+.4f}, "
                     f"scale - 1 {ho['scale_minus_1']:+.4f}; the handed run's last output: t = "
                     f"{last['t']:.3g}, {last['n_modes']:.0f} band nodes, P = {last['P']:+.3g}, "
                     f"k* = {last['kstar']:.3f}.")
        L(f"Left out: seed {miss['seed']} of `{miss['set'][len('handed_'):]}`, runs not finished: "
          + ", ".join(f"`{k}` {v}" for k, v in miss["status"].items()) + "." + extra)
        L("")
    reg = res.get("regression", {})
    if "c_P" in reg and "c_kstar" in reg:
        from scipy.stats import t as student
        rp, rk = reg["c_P"], reg["c_kstar"]
        qp, qk = student.ppf(0.975, rp["n"] - 2), student.ppf(0.975, rk["n"] - 2)
        hi = max(abs(rp["A"]) + qp * rp["sA"], abs(rk["A"]) + qk * rk["sA"])
        L(f"**Reading.** The hand-over moves most of (A2) to the out-band at once, and its "
          f"correction of the band onto (A2) (scale - 1, from the coherent part of the moved modes) "
          f"shifts c by B = {rp['B']:+.1f} (c_P) and {rk['B']:+.1f} (c_k) per unit of scale - 1 "
          f"(correlation {rp['r']:+.2f}, {rk['r']:+.2f}): the raw shifts above are mostly the "
          f"hand-over's own error. Without that rescale the brute force through the early phase "
          f"would move c by A = {rp['A']:+.3f} (c_P) and {rk['A']:+.3f} (c_k), |A| below "
          f"{hi:.2f} at 95%: the default band's early error shifts c by at most that much, "
          f"i.e. k* t^(2/5) by at most (2/5) {hi:.2f} / (ln t + c) relative "
          f"({0.4 * hi / (math.log(1e100) + 5.8):.1e} at t = 1e100, "
          f"{0.4 * hi / (math.log(1e10) + 5.8):.1e} at 1e10).")
        for name, rows_n in res["sets"].items():
            pd, ph, pt = _set_parts(name)
            if (pd, ph, pt) != (2 * dk, h / 2, th):
                continue
            for r in rows_n:
                c = base.get(r["seed"])
                if c is None:
                    continue
                hf, hc = r["brute"]["handover"], c["brute"]["handover"]
                corr = [(x["handed"]["c_kstar"] - x["default"]["c_kstar"])
                        - rk["B"] * x["brute"]["handover"]["scale_minus_1"] for x in (r, c)]
                L(f"The refined brute force (seed {r['seed']}, dk = 1/{pd}, h omega_max = {ph:g}) agrees "
                  f"with dk = 1/{dk} at t = {th:g} in k* and P, but not in the coherent part of the "
                  f"modes the hand-over moves ({hc['moved_mean_minus_inst']:+.4f} against "
                  f"{hf['moved_mean_minus_inst']:+.4f} of C; past t ~ pi / (omega'(k) dk) a uniform "
                  f"grid's high modes recur), so its hand-over rescales by {hf['scale_minus_1']:+.4f} "
                  f"instead of {hc['scale_minus_1']:+.4f} and its c_k differs by "
                  f"{r['handed']['c_kstar'] - c['handed']['c_kstar']:+.3f}; with the rescale's part "
                  f"removed the two give {corr[0]:+.3f} and {corr[1]:+.3f}.")
                L("")
    DOC.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", default="1:8")
    r.add_argument("--dk", type=int, default=3200, help="the brute force's 1/dk")
    r.add_argument("--h-omega", type=float, default=0.35)
    r.add_argument("--t-hand", type=float, default=100.0)
    r.add_argument("--refine", default="1", help="seeds whose brute force is refined once")
    r.add_argument("--extra-t-hand", type=float, default=300.0)
    r.add_argument("--extra-seeds", default="", help="seeds also handed over at --extra-t-hand")
    r.add_argument("--max-wall", type=float, default=400.0,
                   help="wall seconds after which a handed run is stopped (default 400)")
    r.set_defaults(func=cmd_run)
    a = sub.add_parser("analyze")
    a.set_defaults(func=cmd_analyze)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
