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

by weighted least squares with the numerical error bars sigma_i (from a convergence study) as
known standard deviations, and compare them by chi^2, AIC = chi^2 + 2p and BIC = chi^2 + p ln n.
The constant law is *rejected* when its chi^2 has p-value < 0.01: then the drift is larger than
the numerics can explain. Numerical errors are partly systematic (correlated in t), so chi^2
p-values are indicative; the AIC ranking and the residuals against the error bar carry the case.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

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
        dof = self.n - self.p
        return float(stats.chi2.sf(self.chi2, dof)) if dof > 0 else float("nan")


def _laws(gamma: float):
    return {
        "constant": (lambda t, A: A + 0 * t, ["A"]),
        "loglog_linear": (lambda t, A, B: A + B * np.log10(np.log10(t)), ["A", "B"]),
        "log_power": (lambda t, A, beta: A * np.log(t) ** beta, ["A", "beta"]),
        "viscous_log": (lambda t, A: A * np.log(t) ** gamma, ["A"]),
    }


def fit_laws(t, y, sigma, gamma: float = 0.4) -> dict[str, Fit]:
    """Weighted least-squares fits of every candidate law; t > 10 so that log10 log10 t > 0."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    sigma = np.broadcast_to(np.asarray(sigma, float), y.shape)
    if t.size < 4 or np.any(t <= 10) or np.any(sigma <= 0) or not np.all(np.isfinite(y)):
        raise ValueError("need >= 4 finite points at t > 10 with positive error bars")
    fits = {}
    for name, (f, names) in _laws(gamma).items():
        p0 = [float(np.mean(y))] + ([0.0] if len(names) == 2 else [])
        try:
            popt, pcov = optimize.curve_fit(f, t, y, p0=p0, sigma=sigma, absolute_sigma=True,
                                            maxfev=20000)
        except RuntimeError:
            continue
        r = (y - f(t, *popt)) / sigma
        err = np.sqrt(np.diag(pcov))
        fits[name] = Fit(name, dict(zip(names, map(float, popt))), dict(zip(names, map(float, err))),
                         float(r @ r), t.size, len(names))
    return fits


@dataclass
class Verdict:
    self_similar: bool
    best: str
    akaike_weights: dict
    constant_p_value: float
    fits: dict
    summary: str
    best_fits_error_bars: bool = True  # the best law's chi2 p-value >= alpha


def drift_test(t, y, sigma, gamma: float = 0.4, alpha: float = 0.01) -> Verdict:
    """Which law the data support and how strongly (see the module docstring)."""
    fits = fit_laws(t, y, sigma, gamma)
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
