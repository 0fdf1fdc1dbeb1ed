"""Is the coarsening self-similar? Fit late-time compensated series against candidate laws.

The naive similarity solution predicts that y = k* t^(2/5) (and y = -P t^(4/5)) tends to a
constant. The length constraint cannot be met by an exactly self-similar spectrum (docs/model.md
part A), so a slow drift is expected. We fit y(t) over a late-time window with

    constant          y = A
    loglog_linear     y = A + B log10(log10 t)
    log_power         y = A (ln t)^beta
    viscous_log       y = A (ln t)^gamma, gamma fixed: the logarithmic correction of the viscous
                      analogue (Kodio, Griffiths & Vella 2017), where the wavelength goes like
                      (t / ln t)^(1/6) instead of t^(1/6); translated to this problem's exponents,
                      k* ~ (t / ln t)^(-2/5) gives gamma = 2/5 for k* t^(2/5), and P ~ k*^2 gives
                      gamma = 4/5 for -P t^(4/5)
    shifted_log_power y = A (ln t + c)^beta: a logarithm whose origin is set by the start
    shifted_log       y = A (ln t + c)^gamma, gamma fixed (2/5, 4/5): the asymptotic law of
                      docs/drift_theory.md, whose exponents the theory predicts
    theory            the law of coarsen.science.theory with its one constant c: -P t^(4/5) = law_p(t, c),
                      k* t^(2/5) = law_kappa(t, c) (only with ``series`` given; no amplitude
                      parameter: a test of the theory, not a fit of a shape)
    theory_gamma      the same with the measured next order: a_k* ~ t^(2/5) p^(-gamma) (c, gamma)

by weighted least squares with the numerical error bars sigma_i (from a convergence study) as
known standard deviations, and compare them by chi^2, AIC = chi^2 + 2p and BIC = chi^2 + p ln n.
The constant law is *rejected* when its chi^2 has p-value < 0.01: then the drift is larger than
the numerics can explain. Numerical errors are partly systematic (correlated in t), so chi^2
p-values are indicative; the AIC ranking and the residuals against the error bar carry the case.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# scipy.optimize (curve_fit) is imported in fit_laws when a law needs it: the theory's one-constant
# law is fitted by ``fit_one`` in numpy, so that ``coarsen plot`` (which fits only that law) does
# not import scipy (a large part of its start: docs/results/startup.md)

GAMMA = {"kstar": 0.4, "P": 0.8}


@dataclass
class Fit:
    name: str
    params: dict
    errors: dict
    chi2: float
    n: int
    p: int
    aic: float = field(init=False)
    bic: float = field(init=False)

    def __post_init__(self):
        self.aic = self.chi2 + 2 * self.p
        self.bic = self.chi2 + self.p * np.log(self.n)

    @property
    def p_value(self) -> float:
        from scipy import stats  # here, not at import: a plot's law fit needs no p-value

        dof = self.n - self.p
        return float(stats.chi2.sf(self.chi2, dof)) if dof > 0 else float("nan")


SERIES = ("kstar", "P")
"""The two compensated series: "kstar" is k* t^(2/5), "P" is -P t^(4/5) (positive)."""


def _shifted(t, A, c, beta):
    return A * np.maximum(np.log(t) + c, 1e-300) ** beta


def _theory(series, with_gamma=False):
    from coarsen.science import theory

    law = theory.law_kappa if series == "kstar" else theory.law_p
    if with_gamma:
        return lambda t, c, g: law(t, c, g)
    return lambda t, c: law(t, c)


def _laws(gamma: float, series: str | None = None):
    """name -> (f(t, *params), parameter names, initial guess from (t, y))."""
    def guess_shift(t, y, beta):
        # A (ln t + c)^beta through the window's first and last points, c from a scan
        cs = np.linspace(-0.9 * np.log(t[0]), 40.0, 400)
        ratio = (np.log(t[-1]) + cs) / (np.log(t[0]) + cs)
        c = float(cs[np.argmin(np.abs(ratio ** beta - y[-1] / y[0]))])
        return [float(y[0] / (np.log(t[0]) + c) ** beta), c]

    laws = {
        "constant": (lambda t, A: A + 0 * t, ["A"], lambda t, y: [float(np.mean(y))]),
        "loglog_linear": (lambda t, A, B: A + B * np.log10(np.log10(t)), ["A", "B"],
                          lambda t, y: [float(np.mean(y)), 0.0]),
        "log_power": (lambda t, A, beta: A * np.log(t) ** beta, ["A", "beta"],
                      lambda t, y: [float(np.mean(y)), 0.0]),
        "viscous_log": (lambda t, A: A * np.log(t) ** gamma, ["A"],
                        lambda t, y: [float(np.mean(y))]),
        "shifted_log": (lambda t, A, c: _shifted(t, A, c, gamma), ["A", "c"],
                        lambda t, y: guess_shift(t, y, gamma)),
        "shifted_log_power": (_shifted, ["A", "c", "beta"],
                              lambda t, y: guess_shift(t, y, gamma) + [gamma]),
    }
    if series is not None:
        if series not in SERIES:
            raise ValueError(f"series = {series!r} not one of {SERIES}")
        laws["theory"] = (_theory(series), ["c"], lambda t, y: [5.0])
        laws["theory_gamma"] = (_theory(series, True), ["c", "gamma"], lambda t, y: [5.0, 0.1])
    return laws


def _finite_rows(t, y, sigma):
    """(t, y, sigma) as float arrays without the rows whose t or y is NaN (sigma broadcast)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    sigma = np.broadcast_to(np.asarray(sigma, float), y.shape)
    keep = ~(np.isnan(t) | np.isnan(y))
    return t[keep], y[keep], sigma[keep]


def fit_laws(t, y, sigma, gamma: float = 0.4, series: str | None = None,
             laws=None) -> dict[str, Fit]:
    """Weighted least-squares fits of every candidate law (or those named in ``laws``); t > 10
    so that log10 log10 t > 0. ``series`` ("kstar" or "P") adds the theory's law. A law whose
    fit does not converge is left out of the result. Rows whose y is NaN (k* of a row without
    a peak, ``diagnostics.kstar_status``) are left out; the rest must be >= 4 finite points
    with positive error bars."""
    t, y, sigma = _finite_rows(t, y, sigma)
    if (t.size < 4 or np.any(t <= 10) or np.any(sigma <= 0) or not np.all(np.isfinite(y))
            or not np.all(np.isfinite(sigma))):
        raise ValueError("need >= 4 finite points at t > 10 with positive error bars")
    fits = {}
    for name, (f, names, guess) in _laws(gamma, series).items():
        if laws is not None and name not in laws:
            continue
        if len(names) >= t.size:
            continue
        if name == "theory":
            fitted = fit_one(f, t, y, sigma, guess(t, y)[0])
            if fitted is None:
                continue
            popt, err = [fitted[0]], np.array([fitted[1]])
        else:
            from scipy import optimize

            try:
                with np.errstate(all="ignore"):
                    popt, pcov = optimize.curve_fit(f, t, y, p0=guess(t, y), sigma=sigma,
                                                    absolute_sigma=True, maxfev=20000)
            except (RuntimeError, ValueError, optimize.OptimizeWarning):
                continue
            err = np.sqrt(np.diag(pcov))
        r = (y - f(t, *popt)) / sigma
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(err))):
            continue
        fits[name] = Fit(name, dict(zip(names, map(float, popt))), dict(zip(names, map(float, err))),
                         float(r @ r), t.size, len(names))
    return fits


def fit_one(f, t, y, sigma, c0: float, rtol: float = 1e-12, max_iter: int = 200):
    """(c, its standard error) of the weighted least-squares fit of y = f(t, c) in one parameter
    c with known error bars sigma, by Gauss-Newton from c0, each step halved until chi^2 does
    not grow; the Jacobian by central differences (step 1e-6 max(1, |c|)). The error is
    (J^T J)^(-1/2) of the weighted residuals at the fit, as ``scipy.optimize.curve_fit`` with
    ``absolute_sigma=True`` gives it (``tests/test_drift.py`` holds the two together). None when
    chi^2 is not finite at c0 or the iteration does not settle to ``rtol``: the fit is then
    left out, like a curve_fit that fails."""
    def chi2(c):
        with np.errstate(all="ignore"):
            r = (y - f(t, c)) / sigma
        return float(r @ r) if np.all(np.isfinite(r)) else np.inf

    def jacobian(c):
        d = 1e-6 * max(1.0, abs(c))
        with np.errstate(all="ignore"):
            return (f(t, c + d) - f(t, c - d)) / (2.0 * d * sigma)  # d residual / dc, up to sign

    c, q = float(c0), chi2(float(c0))
    if not np.isfinite(q):
        return None
    for _ in range(max_iter):
        J = jacobian(c)
        jj = float(J @ J)
        if not (np.all(np.isfinite(J)) and jj > 0):
            return None
        with np.errstate(all="ignore"):
            step = float(J @ ((y - f(t, c)) / sigma)) / jj
        for _ in range(60):  # halve until chi^2 does not grow
            q_new = chi2(c + step)
            if q_new <= q:
                break
            step *= 0.5
        else:
            step = 0.0
        c, q = c + step, min(q, q_new)
        if abs(step) <= rtol * max(1.0, abs(c)):
            J = jacobian(c)
            jj = float(J @ J)
            return (c, 1.0 / np.sqrt(jj)) if np.all(np.isfinite(J)) and jj > 0 else None
    return None


@dataclass
class Verdict:
    self_similar: bool
    best: str
    akaike_weights: dict
    constant_p_value: float
    fits: dict
    summary: str
    best_fits_error_bars: bool = True  # the best law's chi2 p-value >= alpha


def drift_test(t, y, sigma, gamma: float = 0.4, alpha: float = 0.01,
               series: str | None = None) -> Verdict:
    """Which law the data support and how strongly (see the module docstring)."""
    fits = fit_laws(t, y, sigma, gamma, series)
    aic = {k: f.aic for k, f in fits.items()}
    best = min(aic, key=aic.get)
    rel = np.exp(-0.5 * (np.array(list(aic.values())) - aic[best]))
    weights = dict(zip(aic, rel / rel.sum()))
    pc = fits["constant"].p_value
    self_similar = bool(pc >= alpha)
    if self_similar:
        summary = (f"no drift beyond the error bars: constant law accepted (chi2 p = {pc:.3g}); "
                   f"A = {fits['constant'].params['A']:.6g} +- {fits['constant'].errors['A']:.2g}")
    else:
        fb = fits[best]
        ps = ", ".join(f"{k} = {v:.4g} +- {fb.errors[k]:.2g}" for k, v in fb.params.items())
        summary = (f"drift: constant law rejected (chi2 p = {pc:.2g}); best {best} ({ps}), "
                   f"Akaike weight {weights[best]:.2f}")
    adequate = bool(fits[best].p_value >= alpha)
    if not adequate:
        # the ranking then says which law misses least, not that it is the law; its parameter
        # errors (from the error bars alone) understate the uncertainty
        dof = fits[best].n - fits[best].p
        summary += (f"; but no candidate fits within the error bars (best chi2/dof = "
                    f"{fits[best].chi2 / max(dof, 1):.3g})")
    return Verdict(self_similar, best, weights, pc, fits, summary, adequate)


WINDOWS = ((1e3, 1e100), (1e10, 1e100), (1e30, 1e100), (1e60, 1e100))
"""The late-time windows of the drift study."""


def fit_windows(t, y, sigma, windows=WINDOWS, gamma: float = 0.4, series: str | None = None,
                min_points: int = 6) -> list[dict]:
    """The candidate laws fitted over each window [t_a, t_b] (clipped to the data; a window with
    fewer than ``min_points`` points is reported as such): a dict per window with the fits, the
    best law by AIC, and each law's chi^2 p-value. NaN rows are left out (``fit_laws``)."""
    t, y, sigma = _finite_rows(t, y, sigma)
    out = []
    for a, b in windows:
        m = (t >= a * (1 - 1e-9)) & (t <= b * (1 + 1e-9))
        row = {"window": (float(a), float(b)), "n": int(m.sum())}
        if m.sum() < min_points:
            row["fits"] = {}
            row["note"] = f"fewer than {min_points} points"
            out.append(row)
            continue
        fits = fit_laws(t[m], y[m], sigma[m], gamma, series)
        row["fits"] = fits
        row["best"] = min(fits, key=lambda k: fits[k].aic) if fits else None
        out.append(row)
    return out


def beta_limit(rows: list[dict], law: str = "shifted_log_power") -> dict:
    """Does the exponent of A (ln t + c)^beta tend to a limit as the window moves later? The
    windows' beta against x = 1 / ln(t_a) (their start), extrapolated to x = 0 by a weighted
    straight line (the leading correction to a shifted logarithm is O(1 / ln t)); returns the
    betas, the extrapolated limit and its standard error, and the trend's chi^2."""
    xs, bs, es = [], [], []
    for r in rows:
        f = r.get("fits", {}).get(law)
        if f is None:
            continue
        xs.append(1.0 / np.log(r["window"][0]))
        bs.append(f.params["beta"])
        es.append(f.errors["beta"])
    xs, bs, es = map(np.asarray, (xs, bs, es))
    res = {"x": xs.tolist(), "beta": bs.tolist(), "beta_err": es.tolist()}
    if xs.size >= 2:
        w = 1.0 / es ** 2
        X = np.vstack([np.ones_like(xs), xs]).T
        cov = np.linalg.inv(X.T @ (w[:, None] * X))
        coef = cov @ (X.T @ (w * bs))
        r = (bs - X @ coef) / es
        res.update(limit=float(coef[0]), limit_err=float(np.sqrt(cov[0, 0])),
                   slope=float(coef[1]), chi2=float(r @ r))
    return res


def local_exponents(t, y, rel_err, at=None, half_width: float = 0.1) -> list[dict]:
    """beta_eff = d ln y / d ln ln t at each decade (or at the times ``at``): a weighted
    straight-line fit of ln y against ln ln t over |ln ln t - ln ln t_0| <= half_width (a window
    of fixed width in ln ln t, so the late decades are not fitted over ever smaller ranges).
    The error is the larger of the fit's and the systematic one, sqrt(2) x (relative error
    bar) / (window's span in ln ln t): the numerical errors are smooth in t, not independent."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    rel = np.broadcast_to(np.asarray(rel_err, float), y.shape)
    ok = (t > 10) & (y > 0)
    t, y, rel = t[ok], y[ok], rel[ok]
    x = np.log(np.log(t))
    if at is None:
        at = 10.0 ** np.arange(np.ceil(np.log10(t[0])), np.floor(np.log10(t[-1]) + 1e-6) + 1)
    out = []
    for t0 in at:
        x0 = np.log(np.log(t0))
        m = np.abs(x - x0) <= half_width
        if m.sum() < 4 or np.ptp(x[m]) < 0.5 * half_width:
            continue
        X = np.vstack([np.ones(m.sum()), x[m] - x0]).T
        w = 1.0 / rel[m] ** 2
        cov = np.linalg.inv(X.T @ (w[:, None] * X))
        coef = cov @ (X.T @ (w * np.log(y[m])))
        sys = np.sqrt(2.0) * float(np.max(rel[m])) / float(np.ptp(x[m]))
        out.append({"t": float(t0), "beta_eff": float(coef[1]),
                    "err": float(max(np.sqrt(cov[1, 1]), sys)), "span": float(np.ptp(x[m]))})
    return out
