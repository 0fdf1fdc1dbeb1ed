"""Large-alpha asymptotics of the similarity solution: fit and agreement with the full solve.

Run from the repository root (``PYTHONPATH=.`` so this checkout's ``coarsen`` is used)::

    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py collect   # full solves, ~1.5 min
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py fit       # constants and table
        (writes the table to docs/results/similarity_accuracy.md; --out PATH elsewhere, - nowhere)
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py orders    # the forms' orders checked
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py noise     # the full solve's rounding noise
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py scan      # the full solve's range

``collect`` solves the full problem (``solve_sphere``) at alpha = 20..400 (the fit set), 150
(not fitted, but in the error estimate's floor) and 170, 250 (held out) with three set-ups,
``base`` (the default), ``fine`` (p = 20, ppw = 0.9, longer wave zone, layer and far zone: the
refinement study of the tests) and ``coarser`` (the error estimate's), caching them in
``study_out/large_alpha/data.json``.

``fit`` fits the correction models of ``coarsen/similarity/large_alpha.py`` (``BASES``: a
primary and an alternative model per quantity) to the ``fine`` values on the fit set, weighted
by the data's own accuracy (``|fine - base|``), prints the ``COEFFICIENTS`` literal that the
module holds, and the agreement table: for every alpha, the relative difference between the full
solve and the asymptotics (with the module's constants), the asymptotics' own error estimate and
the full solve's (``|fine - base|``).

``orders`` checks the orders of the forms (``docs/similarity_large_alpha.md``, section 3): the
same weighted fit with the terms the forms leave out set free (``ORDERS``: a constant, and a
``1/alpha`` term in ``R_noslip / xi_c^3``), on both models of ``BASES``; it prints the constant
against its derived limit (``1/(6 pi)``, ``1``) and the ``1/alpha`` coefficient, with 1-sigma
errors (scaled by ``chi2/dof``; unscaled in brackets).

``noise`` (also run by ``collect``) re-solves the ``fine`` set-up at ``alpha (1 + eps)``,
``eps`` = 1e-12 and 3e-12, at the alphas of the error estimate's floor and caches each
quantity's largest relative change: the full solve's rounding noise, which ``|fine - base|``
does not bound and which ``fit`` puts into the floor (~1 CPU-min).

``scan`` runs ``solve(alpha, estimate_error=True)`` (what ``coarsen similarity`` does) on 48
log-spaced alphas from 1e-3 to ``FULL_SOLVE_MAX`` and 12 from there to 1e6 and prints each
one's largest relative error estimate over the core quantities, the quantity it belongs to,
the method and the CPU time: the validation of ``FULL_SOLVE_MAX`` and of the hand-over.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from coarsen.similarity import FULL_SOLVE_MAX, Resolution, solve_sphere
from coarsen.similarity import large_alpha as la

OUT = Path("study_out/large_alpha")
FIT_ALPHAS = (20.0, 30.0, 50.0, 70.0, 100.0, 140.0, 200.0, 280.0, 400.0)
#: not in the fit, but in the floor of the error estimate (before commit 058fe27 both full
#: set-ups sat 1.5e-7 off the smooth trend in xi_c here, a resonance of the discrete problem
#: nearby; since, 1.7e-9 from the asymptotics, like its neighbours)
EXTRA = (150.0,)
#: neither in the fit nor in the floor: the test's comparison points
HELD_OUT = (170.0, 250.0)
SETUPS = {"base": Resolution(),
          "fine": Resolution(p=20, ppw=0.9, waves=55, sponge_waves=40, far=6.5),
          "coarser": Resolution().coarser()}
KEYS = ("xi_c", "xi_m", "H_min", "H_prime_0", "retraction_wrap", "retraction_noslip", "tail_A3")
#: the floor of the error estimate is the largest primary-fit residual, or the full solve's own
#: accuracy (``|fine - base|`` and its rounding noise, :func:`noise`), over the fitted and EXTRA
#: alphas from FLOOR_FROM on, up to the largest fitted one: the asymptotics answer beyond
#: FULL_SOLVE_MAX, so the points there, whose ``R`` is the noisiest, must be covered too
FLOOR_FROM = 100.0


def collect(alphas=FIT_ALPHAS + EXTRA + HELD_OUT):
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "data.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    for a in alphas:
        row = data.setdefault(f"{a:g}", {})
        for name, res in SETUPS.items():
            if name in row:
                continue
            t = time.process_time()
            r = solve_sphere(a, res)
            row[name] = {k: getattr(r, k) for k in KEYS}
            print(f"alpha={a:g} {name:8s} xi_c={r.xi_c:.10f} R={r.retraction_noslip:.8g} "
                  f"cpu {time.process_time() - t:.1f}s", flush=True)
            path.write_text(json.dumps(data, indent=1))
    return data


def _targets(a, r):
    """The fitted quantities of one full solve (see ``large_alpha.BASES``)."""
    xc = r["xi_c"]
    hc = -1 + xc * xc / (2 * a)
    return {"y": a * a * (xc / math.sqrt(3 * a) - 1),
            "kappa": (r["xi_m"] - xc) * xc ** 3 / 4,
            "h": (hc - r["H_min"]) * xc ** 2,
            "rho": r["retraction_noslip"] / xc ** 3 - la.RHO_WAGNER,
            "a3": la.A3_WAGNER ** -1 * r["tail_A3"] / xc ** 3 - 1}


def _fit_targets(data):
    """alphas, the fit-set mask and, per fitted quantity, its ``fine`` values and their
    accuracy ``|fine - base|`` (the fit's data and weights)."""
    alphas = np.array([float(a) for a in data])
    sel = np.isin(alphas, FIT_ALPHAS)
    fine = [_targets(a, data[f"{a:g}"]["fine"]) for a in alphas]
    base = [_targets(a, data[f"{a:g}"]["base"]) for a in alphas]
    ys = {}
    for q in la.BASES:
        y = np.array([f[q] for f in fine])
        ys[q] = (y, np.abs(y - np.array([b[q] for b in base])))
    return alphas, sel, ys


def _wls(alphas, sel, y, dy, names):
    """Weighted least squares of ``y`` on the basis ``names`` over ``sel``, weights
    ``1 / |fine - base|``: the coefficients and the weighted system ``(A, b)``."""
    wgt = 1.0 / np.maximum(dy, 1e-9 * np.abs(y).max())
    V = np.array([[la.basis(n, a) for n in names] for a in alphas])
    A, b = V[sel] * wgt[sel, None], y[sel] * wgt[sel]
    c, *_ = np.linalg.lstsq(A, b, rcond=None)
    return c, A, b


def fit(data):
    alphas, sel, ys = _fit_targets(data)
    missing = [f"{a:g}" for a in alphas[sel | np.isin(alphas, EXTRA)]
               if a >= FLOOR_FROM and "noise" not in data[f"{a:g}"]]
    if missing:
        raise SystemExit(f"{OUT / 'data.json'} has no rounding noise at alpha = "
                         f"{', '.join(missing)}: run `collect` (or `noise`) first")
    coef = {}
    for q, models in la.BASES.items():
        y, dy = ys[q]
        coef[q] = tuple(tuple(float(v) for v in _wls(alphas, sel, y, dy, names)[0])
                        for names in models)
    la.COEFFICIENTS = dict(coef, floor={})
    floor = {}
    for k in KEYS:
        worst = 0.0
        for a in alphas[sel | np.isin(alphas, EXTRA)]:
            if a < FLOOR_FROM:
                continue
            row = data[f"{a:g}"]
            f, b = row["fine"][k], row["base"][k]
            v = la.large_alpha_values(a)[k]
            worst = max(worst, abs(v - f) / abs(f), abs(f - b) / abs(f), row["noise"][k])
        floor[k] = _round_up(worst)
    coef["floor"] = floor
    return coef


def _round_up(x: float) -> float:
    """``x`` rounded up to two significant digits (a floor must not shrink by rounding)."""
    if x <= 0:
        return 0.0
    q = 10.0 ** (math.floor(math.log10(x)) - 1)
    return float(f"{math.ceil(x / q * (1 - 1e-12)) * q:.2g}")


def alpha_min(data) -> float:
    """The smallest alpha of ``data`` from which on, at every alpha of ``data`` (fitted, extra and
    held out), every reported quantity of the asymptotics (with the constants in
    ``la.COEFFICIENTS``) is within its error estimate of the ``fine`` full solve: the lower end
    of the range the asymptotics answer (``large_alpha.ALPHA_MIN``)."""
    alphas = sorted(float(a) for a in data)
    ok = []
    for a in alphas:
        vals, est = la.asymptotic_values_and_estimate(a)
        fine = data[f"{a:g}"]["fine"]
        ok.append(all(abs(fine[k] - vals[k]) <= est[k] for k in KEYS))
    lo = alphas[-1]
    for a, good in zip(reversed(alphas), reversed(ok)):
        if not good:
            break
        lo = a
    return lo


#: the order checks: each fitted correction model of ``large_alpha.BASES`` (primary,
#: alternative) with the terms its form leaves out set free, ``"1"`` (the derived limit) and,
#: for ``R_noslip / xi_c^3``, ``"1/a"`` (the order the form says is absent)
ORDERS = {"rho": ("1", "1/a"), "a3": ("1",)}
LIMITS = {"rho": ("R_noslip / xi_c^3", "1/(6 pi)", la.RHO_WAGNER),
          "a3": ("15 pi A3 / (4 xi_c^3)", "1", 1.0)}


def orders(data, page=None):
    """Fit ``c + d / alpha + (BASES' correction terms)`` to ``fine`` on the fit set, weights as
    in :func:`fit`, and print ``c`` against its derived limit and ``d`` against zero, each with
    its 1-sigma error: from the covariance ``(A^T A)^-1`` scaled by ``chi2 / dof`` (the
    residuals' scatter), and, in brackets, unscaled (the weights' ``|fine - base|`` taken as the
    points' standard errors). With ``page`` (a ResultsPage) also add them as a table."""
    rows = []
    alphas, sel, ys = _fit_targets(data)
    print(f"fit set alpha = {', '.join(f'{a:g}' for a in FIT_ALPHAS)} ({sel.sum()} points), "
          f"fine values, weights 1/|fine - base|")
    for q, free in ORDERS.items():
        label, lim_txt, lim = LIMITS[q]
        y, dy = ys[q]            # the fit's target: label - lim
        for which, terms in zip(("primary", "alternative"), la.BASES[q]):
            names = free + terms
            c, A, b = _wls(alphas, sel, y, dy, names)
            dof = A.shape[0] - A.shape[1]
            chi2 = float(np.sum((b - A @ c) ** 2))
            cov0 = np.linalg.inv(A.T @ A)
            err = np.sqrt(np.diag(cov0) * chi2 / dof)
            err0 = np.sqrt(np.diag(cov0))
            print(f"\n{label} = " + " + ".join(f"[{n}]" for n in names)
                  + f"  ({which} model + free {', '.join(free)}; chi2/dof = {chi2 / dof:.3g}, "
                  f"dof = {dof})")
            print(f"  constant c = {lim + c[0]:.10f} +- {err[0]:.1e} [{err0[0]:.1e}]  "
                  f"c - {lim_txt} = {c[0]:+.2e}  ({c[0] / err[0]:+.1f} sigma)")
            d_txt = "-"
            if "1/a" in names:
                i = names.index("1/a")
                print(f"  1/alpha coefficient d = {c[i]:+.2e} +- {err[i]:.1e} [{err0[i]:.1e}]"
                      f"  ({c[i] / err[i]:+.1f} sigma)")
                d_txt = f"{c[i]:+.2e} +- {err[i]:.1e} [{err0[i]:.1e}]"
            rows.append([label, which, f"{chi2 / dof:.3g}", f"c - {lim_txt}",
                         f"{c[0]:+.2e} +- {err[0]:.1e} [{err0[0]:.1e}]",
                         f"{c[0] / lim:+.1e}" if lim else "-", d_txt])
            print("  all: " + ", ".join(f"{n}: {v:+.6g} +- {e:.1e}"
                                        for n, v, e in zip(names, c, err)))
    if page is not None:
        page.text(f"Fit set alpha = {', '.join(f'{a:g}' for a in FIT_ALPHAS)} ({sel.sum()} "
                  "points), the `fine` values, weights 1/|fine - base|; each quantity with the "
                  "terms its form leaves out set free (a constant and, for R_noslip / xi_c^3, "
                  "a 1/alpha term), on both correction models of `large_alpha.BASES`. Errors: "
                  "1-sigma from the residuals' scatter, [unscaled] in brackets.")
        page.table(["quantity", "correction model", "chi2/dof", "constant", "its offset",
                    "offset / limit", "1/alpha coefficient d"], rows)


def format_coefficients(coef) -> str:
    """The ``COEFFICIENTS`` literal of ``large_alpha.py`` (10 significant digits)."""
    g = lambda v: f"{v:.10g}"  # noqa: E731
    lines = ["COEFFICIENTS = {"]
    for q, models in coef.items():
        if q == "floor":
            continue
        lines.append(f"    {q!r}: (")
        for m in models:
            lines.append("        (" + ", ".join(g(v) for v in m) + ("," if len(m) == 1 else "")
                         + "),")
        lines.append("    ),")
    lines.append('    "floor": {' + ", ".join(f"{k!r}: {v:.2g}" for k, v in coef["floor"].items())
                 + "},")
    out = "\n".join(lines + ["}"])
    # wrap the floor line
    return out.replace(", 'retraction_wrap'", ",\n              'retraction_wrap'")


def table(data, page=None):
    """Print the full solve against the asymptotics at every alpha of ``data``; with ``page``
    (a ResultsPage) also add it as a table."""
    rows = []
    print(f"{'alpha':>6} " + " ".join(f"{k:>26s}" for k in KEYS))
    print(f"{'':6s} " + " ".join(f"{'full-asym  est(asym) est(full)':>26s}" for _ in KEYS))
    for a_txt in sorted(data, key=float):
        a = float(a_txt)
        fine, base = data[a_txt]["fine"], data[a_txt]["base"]
        vals, est = la.asymptotic_values_and_estimate(a)
        cells = []
        for k in KEYS:
            v = vals[k]
            cells.append(f"{(fine[k] - v) / abs(v):+9.1e} {est[k] / abs(v):8.1e} "
                         f"{abs(fine[k] - base[k]) / abs(fine[k]):7.1e}")
        tag = " (held out)" if a in HELD_OUT else (" (not fitted)" if a in EXTRA else "")
        if a < la.ALPHA_MIN:
            tag += " (below ALPHA_MIN: refused)"
        print(f"{a:6g} " + " ".join(f"{c:>26s}" for c in cells) + tag)
        rows.append([f"{a:g}{tag}"] + [
            f"{(fine[k] - vals[k]) / abs(vals[k]):+.1e} ({est[k] / abs(vals[k]):.0e} / "
            f"{abs(fine[k] - base[k]) / abs(fine[k]):.0e})" for k in KEYS])
    if page is not None:
        page.note("Each cell: the full solve (the `fine` set-up) minus the asymptotics, relative, then "
                  "(the asymptotics' error estimate / the full solve's own accuracy |fine - base|); "
                  "the asymptotics with the constants just fitted (printed by this command). "
                  f"`solve_large_alpha` refuses alpha < ALPHA_MIN = {la.ALPHA_MIN:g}, the smallest "
                  "alpha from which on every cell's difference is within the asymptotics' estimate.")
        page.table(["alpha"] + list(KEYS), rows)
        noisy = [a for a in sorted(data, key=float) if "noise" in data[a]]
        if noisy:
            page.heading("Rounding noise of the full solve (`fine`): the largest relative change "
                         "of each quantity under alpha -> alpha (1 + eps), eps = "
                         + ", ".join(f"{e:g}" for e in NOISE_EPS)
                         + " (in the floor of the asymptotics' error estimate)")
            page.table(["alpha"] + list(KEYS),
                       [[a] + [f"{data[a]['noise'][k]:.1e}" for k in KEYS] for a in noisy])


NOISE_EPS = (1e-12, 3e-12)


def noise(data, alphas=None):
    """The full solve's sensitivity to rounding: the ``fine`` set-up at ``alpha (1 + eps)`` for
    the tiny ``NOISE_EPS`` (which move every quantity by far less than 1e-10 analytically)
    against the cached ``fine`` value at ``alpha``; stores, per quantity, the largest relative
    change as ``data[alpha]["noise"]`` (computed once, cached like the solves) and prints it.
    A change far above ``eps`` is the solve's rounding noise, which ``|fine - base|`` (two
    set-ups, each with its own noise, that may agree by chance) does not bound. ``alphas``:
    default the points of the error estimate's floor (fitted and EXTRA, from FLOOR_FROM on)."""
    if alphas is None:
        alphas = [a for a in FIT_ALPHAS + EXTRA if a >= FLOOR_FROM]
    print("relative change of the fine full solve under alpha -> alpha (1 + eps), "
          f"eps = {', '.join(f'{e:g}' for e in NOISE_EPS)}; largest over eps")
    for a in alphas:
        row = data[f"{a:g}"]
        if "noise" not in row:
            worst = {k: 0.0 for k in KEYS}
            for eps in NOISE_EPS:
                r = solve_sphere(a * (1 + eps), SETUPS["fine"])
                for k in KEYS:
                    worst[k] = max(worst[k], abs(getattr(r, k) / row["fine"][k] - 1))
            row["noise"] = worst
            (OUT / "data.json").write_text(json.dumps(data, indent=1))
        print(f"alpha={a:g} " + "  ".join(f"{k} {v:.1e}" for k, v in row["noise"].items()),
              flush=True)
    return data


def scan():
    from coarsen.similarity import solve
    from coarsen.similarity.result import FAR_FIELD_KEYS, QUANTITY_KEYS

    core = [k for k in QUANTITY_KEYS if k not in FAR_FIELD_KEYS]
    alphas = list(np.geomspace(1e-3, FULL_SOLVE_MAX, 48)) + list(np.geomspace(FULL_SOLVE_MAX,
                                                                              1e6, 13)[1:])
    worst = {}
    for a in alphas:
        t = time.process_time()
        r = solve(float(a), estimate_error=True)
        rel = {k: r.relative_error(k) for k in core}
        k = max(rel, key=lambda q: rel[q])
        a3 = r.relative_error("tail_A3")
        worst.setdefault(r.method, []).append((rel[k], a3))
        print(f"alpha={a:10.4g} {r.method:11s} largest relative estimate {rel[k]:8.1e} ({k}), "
              f"A3 {a3:8.1e}, flagged {list(r.flagged)}  cpu {time.process_time() - t:5.1f}s",
              flush=True)
    for m, v in worst.items():
        print(f"{m}: over {len(v)} alphas the largest relative error estimate of a core quantity "
              f"is {max(x for x, _ in v):.1e}, of A3 {max(y for _, y in v):.1e}")


def main(argv):
    cmd = argv[1] if len(argv) > 1 else "fit"
    if cmd == "collect":
        noise(collect())
        return
    if cmd == "scan":
        scan()
        return
    data = json.loads((OUT / "data.json").read_text())
    if cmd == "orders":
        from coarsen.io.results_page import ResultsPage

        out = (argv[argv.index("--out") + 1] if "--out" in argv
               else "docs/results/similarity_orders.md")
        page = ResultsPage("PYTHONPATH=. python analysis/studies/similarity_large_alpha.py collect && "
                           "PYTHONPATH=. python analysis/studies/similarity_large_alpha.py orders")
        orders(data, page)
        page.write(out)
        print(f"wrote {out}")
        return
    if cmd == "noise":
        noise(data)
        return
    from coarsen.io.results_page import ResultsPage

    out = argv[argv.index("--out") + 1] if "--out" in argv else "docs/results/similarity_accuracy.md"
    page = ResultsPage("PYTHONPATH=. python analysis/studies/similarity_large_alpha.py collect && "
                       "PYTHONPATH=. python analysis/studies/similarity_large_alpha.py fit")
    page.note("`collect` (the full solves and their rounding noise, ~3 CPU-min) writes "
              "study_out/large_alpha/data.json; `fit` reads it, fits the asymptotics' constants and "
              "writes this file.")
    coef = fit(data)
    print(format_coefficients(coef))
    la.COEFFICIENTS = coef
    la.ALPHA_MIN = alpha_min(data)
    print(f"\nALPHA_MIN = {la.ALPHA_MIN!r}")
    print()
    table(data, page)
    if out != "-":
        print("wrote", page.write(out))


if __name__ == "__main__":
    main(sys.argv)
