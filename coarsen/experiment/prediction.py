"""The experiment scene: from SI parameters to predictions in mm and ms (docs/model.md parts B, C).

For one impact (``physical.Experiment``) this combines
  * the dimensional scales and the neglected-effect checks (``coarsen.experiment.physical``),
  * the similarity wave for alpha = R_s / l* (``coarsen.similarity``): wavefront
    r_m = xi_m t^(1/2) l*, contact radius xi_c t^(1/2) l*, edge retraction
    -u_r = R t^(3/2) l* for both contact models, valid for t << 1 and t << (alpha/xi_c)^2,
  * the first correction (``similarity.correction``): two-term wavefront
    r_m = (xi_m0 t^(1/2) + xi_m1 t) l*, and the impactor's deceleration and the time where the
    constant-speed assumption fails (``similarity.deceleration``),
  * the wrinkle engine for the n = 3/2 set-up (uniform amplitude and consistent velocity from
    t~0, docs/model.md part A), whose k*(t~) gives the wavelength lambda = 2 pi delta l* / k* at
    wrinkle time t~ = t / delta^(1/2), and the number of wrinkles 2 pi r / lambda.
The start time t~0 of the wrinkle model is not fixed by the model; ``t0_scan`` reports how the
wavelength at the requested times depends on it.
"""

from __future__ import annotations

import numpy as np

from coarsen.workflow import problem

from coarsen.engine import loop
from coarsen.config import parse_config
from coarsen.engine.handlers import MemoryHandler
from coarsen.engine.modes.grid import ModeGrid
from coarsen.experiment.physical import Experiment, ParameterError
from coarsen.engine.resolution import PHASE_TOL, phase_step_at_kstar

WRINKLE_DK, WRINKLE_K_MAX = 1 / 400, 15.0
"""The wrinkle engine's fixed grid (``wrinkle_kstar``): uniform dk on 0 < k <= k_max."""

DEFAULT_TIMES_MS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
T0_SCAN = (0.01, 0.03, 0.1, 0.3, 1.0)


def wrinkle_kstar(t_tilde, t0: float = 0.1, dk: float = WRINKLE_DK, k_max: float = WRINKLE_K_MAX,
                  seed: int | None = None, correlation: float = 1.0, key: str = "kstar"):
    """k*(t~) of the n = 3/2 engine set-up at the wrinkle times ``t_tilde`` (> t0): uniform
    amplitude and consistent velocity, or with ``seed`` random phases of that correlation length
    (a_k = cos phi(k), consistent velocity). ``key`` = "kstar_robust" gives the robust dominant
    wavenumber instead (coarsen.engine.wavenumber)."""
    t_tilde = np.atleast_1d(np.asarray(t_tilde, float))
    if np.any(t_tilde <= t0):
        raise ParameterError("t0", t0, f"wrinkle start time must precede the times asked "
                             f"(earliest t~ = {t_tilde.min():.3g})")
    initial = {"kind": "uniform", "k_cut": k_max, "velocity": "consistent"}
    if seed is not None:
        initial.update(kind="random_phase", seed=int(seed), correlation=float(correlation))
    cfg = parse_config({"grid": {"dk": dk, "k_max": k_max}, "initial": initial,
                        "constraint": {"n": 1.5},
                        "time": {"t0": t0, "t_end": float(t_tilde.max())}})
    state = problem.build_state(cfg)
    keep = MemoryHandler()
    times = np.concatenate(([t0], np.sort(t_tilde)))
    loop.integrate(state, problem.build_constraint(cfg), times, [False] * times.size, handlers=[keep])
    got_t = np.array([r["t"] for r in keep.rows[1:]])
    got_k = np.array([r[key] for r in keep.rows[1:]])
    order = np.argsort(np.argsort(t_tilde))
    return got_k[order], got_t[order]


LAW_N = 1.5
"""The experiment's growth exponent of the excess length, C = c0 t~^(3/2)."""


def law_velocity(t0: float = 0.1, n: float = LAW_N) -> float:
    """v = v0 / a_f of the engine's start (uniform amplitude a0, consistent velocity
    v0 = a0 n / (2 t0)): the modes far below k* drift freely as a_f + v0 t~ with the frozen level
    a_f = a0 - v0 t0 = a0 (1 - n/2); v is what ``coarsen.science.theory.law_p_n`` takes."""
    return (n / (2.0 * t0)) / (1.0 - n / 2.0)


def law_constant(t0: float = 0.1, n: float = LAW_N, k_max: float = WRINKLE_K_MAX) -> float:
    """The drift law's constant c for the engine's start at t0 (``coarsen.science.theory.law_constant_n``
    with c0 = 1 and the frozen level a_f = (3 t0^n / k_max^3)^(1/2) (1 - n/2) of the uniform
    start on k <= k_max): the theory's value, not fitted to any run."""
    from coarsen.science import theory

    a_f = (3.0 * t0 ** n / k_max ** 3) ** 0.5 * (1.0 - n / 2.0)
    return theory.law_constant_n(n, 1.0, a_f)


def law_kstar(t_tilde, t0: float = 0.1, c: float | None = None) -> np.ndarray:
    """k*(t~) of the late-time drift law for the experiment's set-up (n = 3/2, uniform amplitude
    and consistent velocity from t~0 = t0): k* = kappa(t~) t~^(-2/5), kappa from
    ``coarsen.science.theory.law_kappa_n`` with v = ``law_velocity(t0)`` and c = ``law_constant(t0)``
    unless given. Closed form apart from a root in p; NaN where the law has no root (p below
    the tabulated 1.5, early t~)."""
    from coarsen.science import theory

    t_tilde = np.atleast_1d(np.asarray(t_tilde, float))
    c = law_constant(t0) if c is None else float(c)
    return theory.law_kappa_n(t_tilde, LAW_N, c, law_velocity(t0)) * t_tilde ** -0.4


def check_ensemble_size(n) -> int:
    """The --ensemble size: an integer >= 2 (a spread needs two samples), else ParameterError."""
    value = None
    if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
        value = int(n)
    elif isinstance(n, str):
        try:
            value = int(n.strip())
        except ValueError:
            value = None
    if value is None or value < 2:
        raise ParameterError("ensemble", n, "must be an integer >= 2 (number of random starts)")
    return value


def wrinkle_ensemble(t_tilde, n: int, t0: float = 0.1, correlation: float = 1.0,
                     dk: float = WRINKLE_DK, k_max: float = WRINKLE_K_MAX) -> np.ndarray:
    """Robust dominant wavenumber at the wrinkle times for seeds 1 .. n of random initial phases
    (``wrinkle_kstar`` with a seed): array (n, len(t_tilde))."""
    n = check_ensemble_size(n)
    return np.array([wrinkle_kstar(t_tilde, t0=t0, dk=dk, k_max=k_max, seed=s,
                                   correlation=correlation, key="kstar_robust")[0]
                     for s in range(1, n + 1)])


def ensemble_rows(kr: np.ndarray, to_wavelength, r: float) -> list:
    """Per time: mean, 95% CI of the mean (coarsen.workflow.ensemble.bootstrap_ci) and the central 95%
    range over the seeds (where one experiment's value falls; for fewer than 40 seeds these
    empirical quantiles are close to the extremes) of the wavelength [mm] and wrinkle count."""
    from coarsen.workflow.ensemble import bootstrap_ci

    lam = to_wavelength(kr) * 1e3  # mm, per seed and time
    count = 2 * np.pi * r * 1e3 / lam
    out = []
    for name, v in (("wavelength_mm", lam), ("n_wrinkles", count)):
        lo, hi = bootstrap_ci(v)
        q_lo, q_hi = np.quantile(v, [0.025, 0.975], axis=0)
        out.append({f"{name}_mean": v.mean(axis=0), f"{name}_ci": (lo, hi),
                    f"{name}_range": (q_lo, q_hi), f"{name}_std": v.std(axis=0, ddof=1)})
    rows = []
    for i in range(kr.shape[1]):
        row = {"kstar_robust_mean": float(kr[:, i].mean())}
        for d in out:
            for key, val in d.items():
                row[key] = [float(val[0][i]), float(val[1][i])] if isinstance(val, tuple) else float(val[i])
        rows.append(row)
    return rows


def predict(exp: Experiment, times_ms=DEFAULT_TIMES_MS, r_frac: float = 0.8, t0: float = 0.1,
            t0_scan=T0_SCAN, similarity=None, ensemble: int | None = None,
            correlation: float = 1.0, law: bool = False) -> dict:
    """Everything ``coarsen predict`` prints, as a JSON-ready dict (lengths in mm, times in ms).
    With ``ensemble`` = N (>= 2), also the wrinkle wavelength and count over N random initial
    phases (seeds 1 .. N, phase correlation length ``correlation``): mean, 95% CI of the mean
    and central 95% range over the seeds, under "ensemble". With ``law``, every row also has
    the late-time drift law's k* (``law_kstar``: n = 3/2, the engine's start at t0, the theory's
    constant ``law_constant(t0)``), its wavelength and wrinkle count (None where the law has no
    root), and "law" holds its constants."""
    if ensemble is not None:
        ensemble = check_ensemble_size(ensemble)
        if not (correlation > 0 and np.isfinite(correlation)):
            raise ParameterError("correlation", correlation, "must be a finite length > 0")
    times_ms = np.asarray(times_ms, float)
    if times_ms.size == 0 or not np.all(np.isfinite(times_ms)) or np.any(times_ms <= 0):
        raise ParameterError("times_ms", times_ms.tolist(), "must be finite and > 0")
    if not 0 < r_frac <= 1:
        raise ParameterError("r_frac", r_frac, "must be in (0, 1] (radius as a fraction of R_f)")
    sc = exp.scales()
    from coarsen.similarity import SimilarityError

    try:
        if similarity is None:
            from coarsen.similarity.solve import solve

            similarity = solve(sc.alpha)
        sim = similarity
        corr = None
        # the first correction needs the full solve's grid (alpha <= FULL_SOLVE_MAX); beyond,
        # the similarity numbers come from the large-alpha asymptotics and it is left out
        if sc.alpha > 0 and sim.method == "full":
            from coarsen.similarity.summary import correction_summary

            corr = correction_summary(sc.alpha, exp.rho / exp.rho_s, sc.gravity,
                                      estimate_error=False)
    except SimilarityError as exc:
        raise ParameterError("alpha = R_s/l*", sc.alpha, str(exc)) from None
    t = sc.to_scaled_time(times_ms * 1e-3)
    tt = sc.seconds_to_wrinkle_time(times_ms * 1e-3)
    lim = sc.validity_limits(sim.xi_c if sim.xi_c > 0 else None)
    kstar, _ = wrinkle_kstar(tt, t0=t0)
    lam = sc.wavelength(kstar)
    warnings = sc.warnings()
    # the engine's fixed grid resolves the peak only so long (coarsen.engine.resolution)
    grid_k = ModeGrid.uniform(WRINKLE_DK, WRINKLE_K_MAX).k
    phase = phase_step_at_kstar(grid_k, tt, kstar)
    if np.any(phase > PHASE_TOL):
        first = float(times_ms[np.flatnonzero(phase > PHASE_TOL)].min())
        warnings.append(f"from {first:g} ms the wrinkle engine's fixed grid (dk = 1/400) no longer "
                        f"resolves the peak (neighbour phase step at k* {phase.max():.2f} rad > "
                        f"{PHASE_TOL:g}): wavelengths there are not reliable")
    r = r_frac * exp.R_f
    rows = []
    for i in range(times_ms.size):
        rows.append({
            "t_ms": float(times_ms[i]), "t": float(t[i]), "t_wrinkle": float(tt[i]),
            "r_m_mm": float(sc.to_mm(sim.xi_m * t[i] ** 0.5)),
            "r_m_two_term_mm": (float(sc.to_mm(corr["xi_m0"] * t[i] ** 0.5 + corr["xi_m1"] * t[i]))
                                if corr else None),
            "speed_lost_fraction": (float(corr["speed_coefficient"] * t[i] ** 1.5
                                          - corr["gravity"] * t[i]) if corr else None),
            "contact_radius_mm": float(sc.to_mm(sim.xi_c * t[i] ** 0.5)),
            "u_r_wrap_mm": float(sc.to_mm(sim.retraction_wrap * t[i] ** 1.5)),
            "u_r_noslip_mm": float(sc.to_mm(sim.retraction_noslip * t[i] ** 1.5)),
            "similarity_valid": bool(t[i] < 0.3 * lim.t_max),
            "kstar": float(kstar[i]), "wavelength_mm": float(lam[i] * 1e3),
            "n_wrinkles": float(2 * np.pi * r / lam[i]),
            "kstar_resolved": bool(phase[i] <= PHASE_TOL),
        })
    law_info = None
    if law:
        k_law = law_kstar(tt, t0=t0)
        for i, row in enumerate(rows):
            ok = bool(np.isfinite(k_law[i]))
            lam_law = float(sc.wavelength(k_law[i])) if ok else None
            row.update(kstar_law=float(k_law[i]) if ok else None,
                       wavelength_law_mm=lam_law * 1e3 if ok else None,
                       n_wrinkles_law=float(2 * np.pi * r / lam_law) if ok else None)
        law_info = {"n": LAW_N, "c": law_constant(t0), "v": law_velocity(t0),
                    "form": "k* t~^(2/5) = kappa(p), balance_n(p) + ln(1 + v t~ R(p)) - T eps = "
                            "(3/5 + n/2)(ln t~ + c) (coarsen.science.theory.law_kappa_n)"}
    ens = None
    if ensemble is not None:
        kr = wrinkle_ensemble(tt, ensemble, t0=t0, correlation=correlation)
        ens = {"n": ensemble, "seeds": [1, ensemble], "correlation": correlation,
               "statistic": "robust dominant wavenumber (kstar_robust); CI: bootstrap-t of the "
                            "mean; range: 2.5% and 97.5% quantiles over the seeds",
               "rows": ensemble_rows(kr, sc.wavelength, r)}
    scan = {}
    for t0_i in t0_scan:
        if t0_i < tt.min():
            k_i, _ = wrinkle_kstar(tt, t0=t0_i)
            scan[f"{t0_i:g}"] = [float(x * 1e3) for x in sc.wavelength(k_i)]
    return {
        "experiment": exp.as_dict(),
        "scales": sc.as_dict(),
        "warnings": warnings,
        "similarity": {k: v for k, v in sim.summary().items() if k != "error_estimate"},
        "validity_ms": {"t_global_ms": float(lim.t_global * sc.time_scale * 1e3),
                        "t_contact_ms": (float(lim.t_contact * sc.time_scale * 1e3)
                                         if lim.t_contact is not None else None)},
        "correction": ({k: v for k, v in corr.items() if k not in ("convergence", "B_routes")}
                       if corr else None),
        "deceleration_ms": float(corr["t_dec"] * sc.time_scale * 1e3) if corr and corr["t_dec"] else None,
        "wrinkle_t0": t0, "radius_mm": float(r * 1e3),
        "rows": rows,
        "wavelength_mm_by_t0": scan,
        "ensemble": ens,
        "law": law_info,
    }


def format_prediction(p: dict) -> str:
    sc, sim, v = p["scales"], p["similarity"], p["validity_ms"]
    c = p["correction"]
    lines = [
        f"scales     l* = {sc['l_star'] * 1e3:.4g} mm, l*/V = {sc['time_scale'] * 1e3:.4g} ms, "
        f"alpha = {sc['alpha']:.4g}, delta = {sc['delta']:.4g}, wrinkle length delta l* = "
        f"{sc['wrinkle_length_scale'] * 1e3:.4g} mm, wrinkle time delta^(1/2) l*/V = "
        f"{sc['wrinkle_time_scale'] * 1e3:.4g} ms",
        f"neglected  sheet inertia {sc['sheet_inertia']:.2g}, gravity {sc['gravity']:.2g}, "
        f"stretching {sc['stretching']:.2g}" + ("; WARNING: " + "; ".join(p["warnings"]) if p["warnings"] else ""),
        f"wave       xi_c = {sim['xi_c']:.6g}, xi_m = {sim['xi_m']:.6g}, R_wrap = "
        f"{sim['retraction_wrap']:.6g}, R_noslip = {sim['retraction_noslip']:.6g}",
        f"validity   similarity solution needs t << {v['t_global_ms']:.3g} ms"
        + (f" and t << {v['t_contact_ms']:.3g} ms (contact radius << R_s)" if v["t_contact_ms"] else ""),
        (f"correction xi_c1 = {c['xi_c1']:.6g}, xi_m1 = {c['xi_m1']:.6g} (r_m = xi_m0 t^(1/2) + xi_m1 t); "
         f"deceleration bracket B = {c['B']:.6g}, constant speed fails near {p['deceleration_ms']:.3g} ms"
         if c else "correction (point impactor: no contact correction, no deceleration)"),
        f"wrinkles   engine n = 3/2 from t~0 = {p['wrinkle_t0']:g}; count at r = {p['radius_mm']:.3g} mm",
        "",
        "  t [ms]  r_m [mm] 1-term 2-term  -u_r wrap  noslip [mm]  speed lost    t~     k*   lambda [mm]  wrinkles",
    ]
    for r in p["rows"]:
        flag = "" if r["similarity_valid"] else "  (similarity out of range)"
        two = f"{r['r_m_two_term_mm']:6.4g}" if r["r_m_two_term_mm"] is not None else "     -"
        lost = f"{100 * r['speed_lost_fraction']:8.3g}%" if r["speed_lost_fraction"] is not None else "        -"
        lines.append(f"  {r['t_ms']:6.3g}   {r['r_m_mm']:13.4g} {two}  {r['u_r_wrap_mm']:9.4g}  "
                     f"{r['u_r_noslip_mm']:11.4g}  {lost}   {r['t_wrinkle']:6.3g} {r['kstar']:6.4g}  "
                     f"{r['wavelength_mm']:10.4g}  {r['n_wrinkles']:8.4g}{flag}")
    if p.get("ensemble"):
        e = p["ensemble"]
        lines += ["", f"  wrinkles from random initial phases (seeds 1-{e['n']}, correlation "
                      f"{e['correlation']:g}, robust k*): mean, 95% CI of the mean, 95% range over "
                      "the seeds; uniform start beside",
                  "  t [ms]  lambda [mm]: uniform   mean  (CI of mean)        [95% range]      "
                  "wrinkles: uniform   mean  (CI)          [95% range]"]
        for r, q in zip(p["rows"], e["rows"]):
            lines.append(
                f"  {r['t_ms']:6.3g}  {r['wavelength_mm']:19.4g} {q['wavelength_mm_mean']:7.4g} "
                f"({q['wavelength_mm_ci'][0]:.4g}-{q['wavelength_mm_ci'][1]:.4g})  "
                f"[{q['wavelength_mm_range'][0]:.4g}-{q['wavelength_mm_range'][1]:.4g}]  "
                f"{r['n_wrinkles']:16.4g} {q['n_wrinkles_mean']:7.4g} "
                f"({q['n_wrinkles_ci'][0]:.4g}-{q['n_wrinkles_ci'][1]:.4g})  "
                f"[{q['n_wrinkles_range'][0]:.4g}-{q['n_wrinkles_range'][1]:.4g}]")
    if p.get("law"):
        lw = p["law"]
        lines += ["", f"  the late-time drift law (n = 3/2, c = {lw['c']:.4g} from the start, v = {lw['v']:.4g}; "
                      "asymptotic in ln t~) beside the model:",
                  "  t [ms]      t~   k* model  k* law  law/model-1  lambda [mm] model  law  wrinkles model  law"]
        for r in p["rows"]:
            if r.get("kstar_law") is None:
                lines.append(f"  {r['t_ms']:6.3g}  {r['t_wrinkle']:6.3g}  {r['kstar']:9.4g}      -  (no root: "
                             "too early for the law)")
                continue
            lines.append(f"  {r['t_ms']:6.3g}  {r['t_wrinkle']:6.3g}  {r['kstar']:9.4g} {r['kstar_law']:7.4g}  "
                         f"{r['kstar_law'] / r['kstar'] - 1:+11.2%}  {r['wavelength_mm']:17.4g} "
                         f"{r['wavelength_law_mm']:4.4g}  {r['n_wrinkles']:14.4g} {r['n_wrinkles_law']:4.4g}")
    if p["wavelength_mm_by_t0"]:
        lines.append("")
        lines.append("  lambda [mm] at these times for other wrinkle start times t~0:")
        for t0, lams in p["wavelength_mm_by_t0"].items():
            lines.append(f"    t~0 = {t0:>5s}: " + "  ".join(f"{x:.4g}" for x in lams))
    return "\n".join(lines)


def plot_prediction(p: dict, out_dir) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = [r["t_ms"] for r in p["rows"]]
    files = []
    for key, ylabel, name in (("r_m_mm", "wavefront r_m [mm]", "wavefront.png"),
                              ("wavelength_mm", "wrinkle wavelength [mm]", "wavelength.png")):
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.plot(t, [r[key] for r in p["rows"]], "o-",
                label="one term" if key == "r_m_mm" else "prediction")
        if key == "r_m_mm" and p["correction"]:
            ax.plot(t, [r["r_m_two_term_mm"] for r in p["rows"]], "s--", label="two terms")
        if key == "wavelength_mm":
            for t0, lams in p["wavelength_mm_by_t0"].items():
                ax.plot(t, lams, "--", lw=0.8, label=f"t~0 = {t0}")
        ax.set_xlabel("t [ms]")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=130)
        plt.close(fig)
        files.append(out / name)
    return files
