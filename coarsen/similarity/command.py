"""``coarsen similarity``: the transverse-wave similarity solution from the command line.

What: a click command object ``similarity`` (wired into the main CLI elsewhere) that prints, for
one scaled sphere radius ``--alpha`` (0 = point impactor), the contact radius, wavefront,
retraction prefactors, tail fit and each quantity's error estimate (``--json`` for one JSON
object, :meth:`~.result.SimilarityResult.summary`), or with ``--sweep`` tabulates alpha over
0.01..100 (each row with its error estimate against a coarser, shorter set-up) and writes a CSV
table and PNG figures to ``--out``.

Every alpha >= 0 gets an answer or a one-line refusal (a thin layer over :func:`~.solve.solve`,
with one BLAS thread):

* exit 0: numbers; every quantity whose relative error estimate exceeds
  :data:`~.result.FLAG_TOLERANCE` is marked (``*`` in the text, ``"flagged"`` in JSON), and
  only the far-field coefficients (:data:`~.result.FAR_FIELD_KEYS`) can be;
* exit 2: bad input (not a number, NaN, inf, negative) or alpha beyond the validated range,
  refused before any work;
* exit 3: a numerical failure (failed root search, or an error estimate of a core quantity
  above the tolerance: no numbers are printed).

Why separate: keeps the solver importable without click/matplotlib and gives the CLI one job.
"""

from __future__ import annotations

import csv as csvmod
import json
import math
import os

import click
import numpy as np

from .blas import one_blas_thread
from .errors import SimilarityError, check_alpha
from .large_alpha import check_range
from .layout import Resolution
from .result import FAR_FIELD_KEYS, FLAG_TOLERANCE
from .solve import solve

SWEEP_ALPHAS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
CSV_KEYS = ("alpha", "xi_c", "xi_m", "H_min", "H_prime_0", "retraction_wrap",
            "retraction_noslip", "tail_A3", "tail_A5", "osc_amplitude", "osc_exponent",
            "rel_error_estimate", "status")
TEXT_KEYS = ("xi_c", "xi_m", "H_min", "H_prime_0", "retraction_wrap", "retraction_noslip",
             "tail_A3", "tail_A5", "osc_amplitude", "osc_exponent", "L", "n_nodes")


def _jsonable(d):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out[k] = _jsonable(v)
        elif isinstance(v, float) and not math.isfinite(v):
            out[k] = None
        else:
            out[k] = v
    return out


def _fail(msg: str, status: int = 2):
    click.echo(f"Error: {msg}", err=True)
    raise SystemExit(status)


#: a sweep row is "ok" when the coarser set-up agrees to this relative difference in xi_c,
#: xi_m and R_wrap (the error estimate, which overstates the default set-up's own error: the
#: default is closer to converged than the coarser set-up; docs/science/similarity_results.md)
SWEEP_TOL = 1e-5
EST_KEYS = ("xi_c", "xi_m", "retraction_wrap")


def _relative_estimate(r) -> float:
    """Largest relative difference against the coarser set-up over :data:`EST_KEYS`."""
    return max(r.relative_error(k) for k in EST_KEYS if getattr(r, k) != 0)


def sweep_table(alphas=SWEEP_ALPHAS, res: Resolution = Resolution(), max_alpha: float = 100.0):
    """Solve for each alpha with an error estimate; returns (rows, results).

    Failures are recorded, not raised. Each row carries ``rel_error_estimate`` (the largest
    relative difference of xi_c, xi_m, R_wrap against ``res.coarser()``) and is flagged when it
    exceeds :data:`SWEEP_TOL`.
    """
    rows, results = [], []
    for a in alphas:
        if a > max_alpha:
            rows.append({"alpha": a, "status": "skipped"})
            continue
        try:
            r = solve(a, res, estimate_error=True)
            d = r.summary()
            est = _relative_estimate(r)
            d["rel_error_estimate"] = est
            d["status"] = ("ok" if est < SWEEP_TOL
                           else f"ok (error estimate {est:.1e} > {SWEEP_TOL:g})")
            rows.append(d)
            results.append(r)
        except SimilarityError as exc:
            rows.append({"alpha": a, "status": f"failed: {exc}"})
    return rows, results


def _write_sweep(rows, results, out):
    os.makedirs(out, exist_ok=True)
    csv = os.path.join(out, "similarity_sweep.csv")
    with open(csv, "w", newline="") as fh:
        wr = csvmod.writer(fh)
        wr.writerow(CSV_KEYS)
        for r in rows:
            wr.writerow([r.get(k, "") for k in CSV_KEYS])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for r in results[:: max(1, len(results) // 5)]:
        xi = np.linspace(0, min(r.L, max(8.0, 1.25 * r.xi_c)), 20000)
        ax[0].plot(xi, r.H_at(xi), lw=0.8, label=f"alpha={r.alpha:g}")
    ax[0].set_xlabel("xi = r / t^1/2")
    ax[0].set_ylabel("H = w / t")
    ax[0].legend(fontsize=7)
    a = np.array([r.alpha for r in results])
    for key, lab in (("xi_c", "xi_c"), ("xi_m", "xi_m"), ("retraction_wrap", "R_wrap"),
                     ("retraction_noslip", "R_noslip")):
        ax[1].loglog(a, [getattr(r, key) for r in results], "o-", ms=3, label=lab)
    ax[1].loglog(a, np.sqrt(3 * a), "k:", lw=0.8, label="Wagner sqrt(3 alpha)")
    ax[1].set_xlabel("alpha")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    png = os.path.join(out, "similarity_sweep.png")
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return csv, png


def answer_or_refusal(alpha_text: str):
    """The result for ``alpha_text``, or ``(status, message)`` of the one-line refusal.

    Status 2: bad or out-of-range alpha (before any work); 3: numerical failure, including a
    core quantity whose relative error estimate exceeds :data:`~.result.FLAG_TOLERANCE`.
    """
    try:
        alpha = check_alpha(alpha_text)
        check_range(alpha)
    except SimilarityError as exc:
        return None, (2, str(exc))
    try:
        r = solve(alpha, estimate_error=True)
    except SimilarityError as exc:
        return None, (3, str(exc))
    except MemoryError:
        return None, (3, f"out of memory at alpha = {alpha:g}")
    bad = [k for k in (r.flagged or ()) if k not in FAR_FIELD_KEYS]
    if bad:
        k = bad[0]
        return None, (3, f"at alpha = {alpha:g} the error estimate of {k} is "
                         f"{r.relative_error(k):.1e} relative, above {FLAG_TOLERANCE:g}: "
                         f"no answer (this should not happen inside the validated range; "
                         f"please report it)")
    return r, None


@click.command("similarity")
@click.option("--alpha", "alpha_text", default="0", show_default=True,
              help="Scaled sphere radius R_s/l*; 0 = point impactor.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--sweep", is_flag=True, help="Tabulate alpha = 0.01..100 and plot (PNG, CSV).")
@click.option("--out", default="similarity_out", show_default=True, type=click.Path(),
              help="Directory for the sweep PNG/CSV.")
def similarity(alpha_text, as_json, sweep, out):
    """Early-time transverse-wave similarity solution (docs/model.md part B; alpha = R_s/l*).

    Every quantity comes with its error estimate (full solve: the difference against a coarser,
    shorter set-up; large alpha: the remainder of the asymptotic expansion); those above 1e-4
    relative are marked. Exit status 0: an answer; 2: bad or out-of-range alpha; 3: numerical
    failure.
    """
    with one_blas_thread():
        _similarity(alpha_text, as_json, sweep, out)


def _similarity(alpha_text, as_json, sweep, out):
    if sweep:
        rows, results = sweep_table()
        csv, png = _write_sweep(rows, results, out)
        if as_json:
            click.echo(json.dumps([_jsonable(r) for r in rows]))
        else:
            click.echo(f"{'alpha':>8} {'xi_c':>12} {'xi_m':>12} {'R_wrap':>12} {'R_noslip':>12}"
                       f" {'rel.err.est':>11}")
            for r in rows:
                if r["status"].startswith("ok"):
                    click.echo(f"{r['alpha']:8.3g} {r['xi_c']:12.7g} {r['xi_m']:12.7g} "
                               f"{r['retraction_wrap']:12.7g} {r['retraction_noslip']:12.7g} "
                               f"{r['rel_error_estimate']:11.1e}"
                               + ("" if r["status"] == "ok" else "  *"))
                else:
                    click.echo(f"{r['alpha']:8.3g}  {r['status']}")
            if any(r["status"].startswith("ok (") for r in rows):
                click.echo(f"* error estimate above {SWEEP_TOL:g} (coarser set-up differs more)")
            click.echo(f"wrote {csv} and {png}")
        return
    r, refusal = answer_or_refusal(alpha_text)
    if refusal:
        _fail(*refusal[::-1])
    d = _jsonable(r.summary())
    if as_json:
        click.echo(json.dumps(d))
        return
    flagged = set(r.flagged or ())
    kind = "point impactor" if r.alpha == 0 else f"sphere, alpha = {r.alpha:g}"
    how = "full solve" if r.method == "full" else "large-alpha asymptotics (Wagner limit)"
    click.echo(f"transverse-wave similarity solution ({kind}; {how})")
    for k in TEXT_KEYS:
        v = d[k]
        mark = " *" if k in flagged else ""
        if v is None:
            click.echo(f"  {k:18s} -")
        else:
            txt = f"  {k:18s} {v:.10g}" if isinstance(v, float) else f"  {k:18s} {v}"
            click.echo(txt + mark)
    for k, v in d.get("error_estimate", {}).items():
        if d.get(k) is None:
            continue
        txt = "-" if v is None else f"{v:.2e}"
        click.echo(f"  err({k}) {'':{max(0, 12 - len(k))}s}{txt}" + (" *" if k in flagged else ""))
    if flagged:
        click.echo(f"* relative error estimate above {FLAG_TOLERANCE:g} (or unknown): a far-field "
                   f"coefficient, not a converged number")
