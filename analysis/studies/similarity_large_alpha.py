"""Large-alpha asymptotics of the similarity solution: fit and agreement with the full solve.

Run from the repository root (``PYTHONPATH=.`` so this checkout's ``coarsen`` is used)::

    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py collect   # full solves, ~1.5 min
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py fit       # constants and table
        (writes the table to docs/results/similarity_accuracy.md; --out PATH elsewhere, - nowhere)
    PYTHONPATH=. python analysis/studies/similarity_large_alpha.py orders    # the forms' orders checked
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
#: accuracy, over FLOOR_FROM <= alpha <= FULL_SOLVE_MAX (beyond, the full solve is less accurate
#: and its points only enter the fit, with their weights)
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
            if not FLOOR_FROM <= a <= FULL_SOLVE_MAX:
                continue
            f, b = data[f"{a:g}"]["fine"][k], data[f"{a:g}"]["base"][k]
            v = la.large_alpha_values(a)[k]
            worst = max(worst, abs(v - f) / abs(f), abs(f - b) / abs(f))
        floor[k] = float(f"{worst:.2g}")
    coef["floor"] = floor
    return coef


#: the order checks: each fitted correction model of ``large_alpha.BASES`` (primary,
#: alternative) with the terms its form leaves out set free, ``"1"`` (the derived limit) and,
#: for ``R_noslip / xi_c^3``, ``"1/a"`` (the order the form says is absent)
ORDERS = {"rho": ("1", "1/a"), "a3": ("1",)}
LIMITS = {"rho": ("R_noslip / xi_c^3", "1/(6 pi)", la.RHO_WAGNER),
          "a3": ("15 pi A3 / (4 xi_c^3)", "1", 1.0)}


def orders(data):
    """Fit ``c + d / alpha + (BASES' correction terms)`` to ``fine`` on the fit set, weights as
    in :func:`fit`, and print ``c`` against its derived limit and ``d`` against zero, each with
    its 1-sigma error: from the covariance ``(A^T A)^-1`` scaled by ``chi2 / dof`` (the
    residuals' scatter), and, in brackets, unscaled (the weights' ``|fine - base|`` taken as the
    points' standard errors)."""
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
            if "1/a" in names:
                i = names.index("1/a")
                print(f"  1/alpha coefficient d = {c[i]:+.2e} +- {err[i]:.1e} [{err0[i]:.1e}]"
                      f"  ({c[i] / err[i]:+.1f} sigma)")
            print("  all: " + ", ".join(f"{n}: {v:+.6g} +- {e:.1e}"
                                        for n, v, e in zip(names, c, err)))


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
        r = la.solve_large_alpha(a)
        cells = []
        for k in KEYS:
            v = getattr(r, k)
            cells.append(f"{(fine[k] - v) / abs(v):+9.1e} {r.relative_error(k):8.1e} "
                         f"{abs(fine[k] - base[k]) / abs(fine[k]):7.1e}")
        tag = " (held out)" if a in HELD_OUT else (" (not fitted)" if a in EXTRA else "")
        print(f"{a:6g} " + " ".join(f"{c:>26s}" for c in cells) + tag)
        rows.append([f"{a:g}{tag}"] + [
            f"{(fine[k] - getattr(r, k)) / abs(getattr(r, k)):+.1e} ({r.relative_error(k):.0e} / "
            f"{abs(fine[k] - base[k]) / abs(fine[k]):.0e})" for k in KEYS])
    if page is not None:
        page.note("Each cell: the full solve (the `fine` set-up) minus the asymptotics, relative, then "
                  "(the asymptotics' error estimate / the full solve's own accuracy |fine - base|); "
                  "the asymptotics with the constants just fitted (printed by this command).")
        page.table(["alpha"] + list(KEYS), rows)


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
        collect()
        return
    if cmd == "scan":
        scan()
        return
    data = json.loads((OUT / "data.json").read_text())
    if cmd == "orders":
        orders(data)
        return
    from coarsen.io.results_page import ResultsPage

    out = argv[argv.index("--out") + 1] if "--out" in argv else "docs/results/similarity_accuracy.md"
    page = ResultsPage("PYTHONPATH=. python analysis/studies/similarity_large_alpha.py collect && "
                       "PYTHONPATH=. python analysis/studies/similarity_large_alpha.py fit")
    page.note("`collect` (the full solves, ~2 CPU-min) writes study_out/large_alpha/data.json; `fit` "
              "reads it, fits the asymptotics' constants and writes this file.")
    coef = fit(data)
    print(format_coefficients(coef))
    la.COEFFICIENTS = coef
    print()
    table(data, page)
    if out != "-":
        print("wrote", page.write(out))


if __name__ == "__main__":
    main(sys.argv)
