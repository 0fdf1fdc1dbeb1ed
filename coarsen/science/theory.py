"""Asymptotic theory of the late-time drift (the derivation is in ``docs/drift_theory.md``).

What. The universal functions of one mode under a self-similar multiplier P = -p t^(-4/5)
(p constant), and the late-time law they give with the length constraint (A2) at n = 0:

* ``growth(p)``: the largest amplification ln max |a_k / a_k(0)| of a mode started at rest, and
  where (kappa = k t^(2/5)) it is reached. In the similarity variables s = ln t, kappa the mode
  equation is k-free, y'' - y' = (p kappa^3 - kappa^5) y, so both are functions of p alone.
  Bessel -> WKB -> Airy matching: Gamma(p) = C1 p^(5/4) + C2 ln p + C3 + C4 p^(-5/6) +
  C45 p^(-5/4) + C5 p^(-5/3) + O(p^(-25/12)), every coefficient derived (``growth_wkb``):
  C1 = (5/4) B(3/4, 3/2), C2 = 5/8, C3 = ln[Gamma(1/6) (5/6)^(1/3) (5/4)^(1/6) Ai(a'_1)].
* ``peak_kappa(p)``: the Airy (turning-point) estimate of where the amplification peaks,
  kappa_pk = sqrt(p) exp(AIRY p^(-5/6)), AIRY = (2/5) |a'_1| (4/5)^(-1/3): k* is the mode that
  has just passed k^2 = -P, a little beyond it.
* ``finite_part_mu(p)``: the amplitude exponent mu of the similarity solution of the second
  kind, a_k = t^mu F(kappa): the constraint's divergent part is the inert bath of modes that have
  grown and been left behind; what must vanish is the finite part of int kappa^(2 - 5 mu)
  Phi_p^2 d kappa. Its root is unique on 1/5 < mu < 3/5 and tends to 2/5 (not the naive 3/5)
  like 2/5 - (8 / (125 pi)) p^(-5/2) (``mu_asymptotic``): the dominant amplitude grows like
  t^(2/5) and the share of (A2) held near k* falls like t^(-2/5).
* ``law_p(t, c)``, ``law_kappa(t, c)``: the late-time law for a flat (frozen) initial spectrum:
  the dominant mode must be amplified from its frozen level a0 by Gamma(p) = (2/5) ln t + const,
  so p solves C1 p^(5/4) + C2 ln p = (2/5) (ln t + c) and k* t^(2/5) = peak_kappa(p). As
  t -> oo: k* t^(2/5) ~ (ln t)^(2/5), -P t^(4/5) ~ (ln t)^(4/5). The one constant c carries the
  memory of the start (ln a0 and the early transient).

Why here. The drift study (``coarsen.science.drift``, ``analysis/studies/drift_theory.py``) fits these laws
and tests every prediction against the runs; the tests check the functions against direct
integration of the mode equation.
"""

from __future__ import annotations

import math

import numpy as np

from coarsen.engine.spline import NotAKnot

# scipy (integrate, optimize, special) is imported where used: a law curve needs none of it, and
# ``coarsen plot`` draws one (importing any of scipy is a large part of its start)


def _beta(a: float, b: float) -> float:
    """Euler's Beta function Gamma(a) Gamma(b) / Gamma(a + b) (a, b, a + b not 0, -1, ...;
    negative arguments continue it analytically), from ``math.gamma``: within a few ulps of
    ``scipy.special.beta``."""
    return math.gamma(a) * math.gamma(b) / math.gamma(a + b)


def _airy_ai(x: float) -> float:
    """Ai(x) for |x| <= ~3 from its Maclaurin series, Ai = Ai(0) f - |Ai'(0)| g (DLMF 9.4.1;
    no cancellation there): within a few ulps of ``scipy.special.airy(x)[0]``."""
    ai0 = 1.0 / (3.0 ** (2.0 / 3.0) * math.gamma(2.0 / 3.0))
    dai0 = 1.0 / (3.0 ** (1.0 / 3.0) * math.gamma(1.0 / 3.0))
    f = g = 0.0
    tf, tg, k, x3 = 1.0, x, 0, x ** 3
    while abs(tf) + abs(tg) > 1e-18 * (abs(f) + abs(g)) or k == 0:
        f, g = f + tf, g + tg
        tf *= x3 / ((3 * k + 2) * (3 * k + 3))
        tg *= x3 / ((3 * k + 3) * (3 * k + 4))
        k += 1
    return ai0 * f - dai0 * g


C1 = 1.25 * _beta(0.75, 1.5)
"""WKB amplification exponent: (5/2) int_0^1 u^(1/2) (1 - u^2)^(1/2) du p^(5/4) = C1 p^(5/4)."""

AIRY_ZERO = 1.0187929716474710  # |a'_1|, the first zero of Ai'
AIRY = 0.4 * AIRY_ZERO * 0.8 ** (-1.0 / 3.0)
"""Turning-point shift: ln(kappa_pk / sqrt p) = AIRY p^(-5/6) (= 0.43898...)."""

C2 = 0.625
"""Coefficient of ln p in Gamma(p): 5/8, from the Bessel -> WKB -> Airy matching (the Bessel
prefactor gives p^(5/12), the Airy scale of the turning point p^(5/24))."""

AIRY_MAX = _airy_ai(-AIRY_ZERO)
"""Ai(a'_1): the largest value of Ai, reached at its first stationary point."""

C3 = math.log(math.gamma(1.0 / 6.0) * (5.0 / 6.0) ** (1.0 / 3.0)
              * 1.25 ** (1.0 / 6.0) * AIRY_MAX)
"""Constant of Gamma(p), in closed form: ln[Gamma(1/6) (5/6)^(1/3) (5/4)^(1/6) Ai(a'_1)]. The
regular Bessel solution's growth e^x / sqrt(2 pi x) (times Gamma(1/6) (x/2)^(5/6)), matched to
the WKB solution and on to Ai at the turning point, whose maximum is Ai(a'_1)."""

C4 = 0.18 * 1.25 ** (1.0 / 3.0) * AIRY_ZERO
"""Coefficient of p^(-5/6) (the Airy scale squared): (9/50) (5/4)^(1/3) |a'_1|, from the
Langer form (Z/f)^(1/4) Ai(lambda^(2/3) Z) at its maximum: d ln (Z/f)^(1/4) / dZ at the turning
point times a'_1 (f = u^(-4/5) - 1, lambda = p^(5/4), u = t / p^(5/4) at k = 1)."""

C45 = 1.25 * (0.18 * _beta(-0.75, -0.5) - 0.1 * _beta(-0.75, -1.5))
"""Coefficient of p^(-5/4) = 1/lambda: the second-order WKB term, the finite part of
int_0^1 [f''/(8 f^(3/2)) - 5 f'^2/(32 f^(5/2))] du = (5/4) [(9/50) B(-3/4, -1/2) - (1/10) B(-3/4, -3/2)]
(the Betas analytically continued; their endpoint singularities are what the Bessel zone's 1/x
and the Airy function's 1/zeta corrections match)."""

_B1 = 1.25 ** (1.0 / 3.0)
_B2 = -0.045 * 10.0 ** (2.0 / 3.0)
_G1 = -0.18 * _B1
_G2 = -0.18 * _B2 - 1611.0 / 17500.0 * _B1 ** 2
BESSEL_ZONE = -0.178677
"""The Bessel zone's share of the p^(-5/3) = lambda^(-4/3) term: in the inner variable
xi = u lambda^(5/3) the mode obeys a'' = (xi^(-4/5) - lambda^(-4/3)) a; the first correction
a1 / a0 = r(xi) = -int_0^xi a0^(-2) int_0^xi' a0^2 (a0 the regular solution, a0(0) = 1) grows like
-(5/14) xi^(7/5) + (1/4) xi^(4/5) + (1/10) xi^(1/5) (what the outer WKB terms already hold) plus a
constant, this one. Computed by integrating r; ``bessel_zone_constant`` recomputes it."""

C5 = _G2 * AIRY_ZERO ** 2 + _G1 ** 2 / (2.0 * AIRY_ZERO) + BESSEL_ZONE
"""Coefficient of p^(-5/3): the Langer maximum at second order in the Airy scale,
G2 a'_1^2 - G1^2 / (2 a'_1) (ln (Z/f)^(1/4) = const + G1 Z + G2 Z^2), plus ``BESSEL_ZONE``."""

MU2 = -8.0 / (125.0 * math.pi)
"""mu(p) = 2/5 + MU2 p^(-5/2) + O(p^(-5)): the root of the finite-part condition (see
``mu_asymptotic``)."""


def _rhs_riccati(p):
    def f(s, u):
        k = math.exp(0.4 * s)
        return [p * k ** 3 - k ** 5 + u[0] - u[0] * u[0], u[0]]
    return f


def _regular_series(lam: float, u: float, terms: int = 40) -> tuple[float, float]:
    """(a, u da/du) of the solution of a_uu = lam^2 (u^(-4/5) - 1) a with a(0) = 1, a'(0) = 0,
    as its double power series sum c_mn u^(6m/5 + 2n) (converges for every u; used at
    lam^2 u^(6/5) = 1, where it is exact to rounding with 40 orders)."""
    c = {(0, 0): 1.0}
    a, d = 1.0, 0.0
    for tot in range(1, terms):
        for m in range(tot + 1):
            n = tot - m
            b = 1.2 * m + 2 * n
            v = (c.get((m - 1, n), 0.0) - c.get((m, n - 1), 0.0)) * lam * lam / (b * (b - 1.0))
            c[(m, n)] = v
            a += v * u ** b
            d += b * v * u ** b
    return a, d


def growth(p: float) -> tuple[float, float]:
    """(Gamma, kappa_pk): ln max_t |a_k(t) / a_k(0)| of the mode started at rest under
    P = -p t^(-4/5), and the kappa = k t^(2/5) where it is reached (the first maximum, past the
    turning point kappa^2 = p). The selected solution is the regular one, a'(0) = 0 (in s = ln t:
    y_s = o(e^s); the other solution grows like t). With u = t / t0, t0 = p^(5/4) (k = 1), the
    mode is a_uu = lambda^2 (u^(-4/5) - 1) a, lambda = p^(5/4); it starts from its exact power
    series, and the Riccati equation for sigma = ln u is integrated (LSODA, rtol 1e-13) for
    d ln a / d sigma minus its WKB value lambda sqrt(u^(6/5) - u^2) up to u = 0.8, then for
    d ln a / d sigma itself; ln a is carried as ln a - lambda int sqrt(f_+) du, so that the large
    part C1 p^(5/4) is added exactly. Accurate to a few 1e-10 absolute for p <= 3000."""
    from scipy import integrate, special
    if not p > 0:
        raise ValueError(f"p = {p!r} must be > 0")
    lam = p ** 1.25
    u0 = lam ** (-5.0 / 3.0)
    a0, d0 = _regular_series(lam, u0)

    def g(u):
        return math.sqrt(u ** 1.2 - u * u)

    def rhs1(s, w):
        u = math.exp(s)
        G = lam * g(u)
        return [w[0] + G - 2.0 * G * w[0] - w[0] * w[0] - lam * (1.2 * u ** 1.2 - 2.0 * u * u) / (2.0 * g(u)),
                w[0]]

    u1 = 0.8
    sol = integrate.solve_ivp(rhs1, (math.log(u0), math.log(u1)),
                              [d0 / a0 - lam * g(u0), math.log(a0) - lam * C1 * float(special.betainc(0.75, 1.5, u0 ** 0.8))],
                              method="LSODA", rtol=1e-13, atol=1e-14)
    psi1, I1 = sol.y[:, -1]

    def rhs2(s, w):
        u = math.exp(s)
        f = u ** 1.2 - u * u
        return [w[0] + lam * lam * f - w[0] * w[0], w[0] - (lam * math.sqrt(f) if f > 0 else 0.0)]

    def past_peak(s, w):
        return w[0] if s > 0.0 else 1.0
    past_peak.terminal = True
    past_peak.direction = -1
    sol = integrate.solve_ivp(rhs2, (math.log(u1), 3.0), [psi1 + lam * g(u1), I1], method="LSODA",
                              rtol=1e-13, atol=1e-14, events=past_peak)
    if not sol.t_events[0].size:
        raise RuntimeError(f"no amplitude maximum found for p = {p}")
    return C1 * lam + float(sol.y_events[0][0][1]), math.sqrt(p) * math.exp(0.4 * float(sol.t_events[0][0]))


def bessel_zone_constant(xi_max: float = 1e5) -> float:
    """``BESSEL_ZONE`` recomputed: r(xi) + (5/14) xi^(7/5) - (1/4) xi^(4/5) - (1/10) xi^(1/5) on
    xi = 1e2 ... xi_max, extrapolated with its next terms xi^(-2/5), xi^(-1) (least squares)."""
    from scipy import integrate
    def rhs(s, w):
        xi = math.exp(s)
        chi, R, _ = w
        return [chi + xi ** 1.2 - chi * chi, R - xi * xi - 2.0 * chi * R, R]
    x0 = 1e-5
    e = 25.0 / 6.0 * x0 ** 1.2
    sol = integrate.solve_ivp(rhs, (math.log(x0), math.log(xi_max)), [1.2 * e / (1.0 + e), -x0 * x0, -0.5 * x0 * x0],
                              method="LSODA", rtol=1e-13, atol=1e-16, dense_output=True)
    xs = np.geomspace(1e2, xi_max, 16)
    v = np.array([sol.sol(math.log(x))[2] for x in xs]) + 5.0 / 14.0 * xs ** 1.4 - 0.25 * xs ** 0.8 - 0.1 * xs ** 0.2
    M = np.vstack([np.ones_like(xs), xs ** -0.4, xs ** -1.0]).T
    return float(np.linalg.lstsq(M, v, rcond=None)[0][0])


def log_amplitude(kappa: float, p: float, eps: float = 0.0, kappa0: float = 1e-3) -> float:
    """ln |a_k / a_k(0)| at the observation time (s = ln t = 0) of the mode whose kappa there
    is ``kappa``, started at rest long before, under the drifting multiplier
    -P t^(4/5) = p + eps s (eps = dp / d ln t; eps = 0 is the frozen-p problem). Riccati
    equation for the growth up to kappa^2 = 0.8 p, then the linear equation (the mode may
    oscillate through zero after its turning point)."""
    from scipy import integrate
    s0 = 2.5 * math.log(kappa0 * math.sqrt(p) / kappa)

    def pp(s):
        return p + eps * s

    def riccati(s, u):
        k = kappa * math.exp(0.4 * s)
        return [pp(s) * k ** 3 - k ** 5 + u[0] - u[0] * u[0], u[0]]

    k0 = kappa * math.exp(0.4 * s0)
    y0 = 1.0 + 25.0 / 6.0 * pp(s0) * k0 ** 3
    u0 = 5.0 * pp(s0) * k0 ** 3 / y0
    sc = min(0.0, 2.5 * math.log(math.sqrt(0.8 * p) / kappa))
    sol = integrate.solve_ivp(riccati, (s0, sc), [u0, math.log(y0)], method="DOP853",
                              rtol=1e-11, atol=1e-12)
    u_c, lg = float(sol.y[0, -1]), float(sol.y[1, -1])
    if sc >= 0.0:
        return lg

    def linear(s, w):
        k = kappa * math.exp(0.4 * s)
        return [w[1], w[1] + (pp(s) * k ** 3 - k ** 5) * w[0]]
    sol = integrate.solve_ivp(linear, (sc, 0.0), [1.0, u_c], method="DOP853", rtol=1e-11,
                              atol=1e-12)
    return lg + math.log(abs(float(sol.y[0, -1])))


def spatial_peak(p: float, eps: float = 0.0) -> tuple[float, float]:
    """(ln max_k |a_k / a_k(0)|, kappa at the maximum) over the modes at one time: the first
    maximum of the spectrum past the turning point, what k* = argmax |a_k| picks."""
    from scipy import optimize
    r = math.sqrt(p)
    ks = r * np.linspace(0.95, 1.4, 46)
    v = np.array([log_amplitude(k, p, eps) for k in ks])
    i = int(np.argmax(v))
    res = optimize.minimize_scalar(lambda k: -log_amplitude(k, p, eps),
                                   bracket=(ks[max(i - 1, 0)], ks[i], ks[min(i + 1, ks.size - 1)]),
                                   tol=1e-10)
    return float(-res.fun), float(res.x)


def history(p: float, d: float = 0.01) -> tuple[float, float, float, float]:
    """(Gamma, kappa_pk, T, K1) at p: the frozen-p peak and its first-order response to a drift
    eps = dp/d ln t: Gamma_eff = Gamma - T eps, kappa_eff = kappa_pk (1 + K1 eps). T is the lag
    (in e-folds of t) with which the peak mode's amplification follows p."""
    G0, k0 = spatial_peak(p, 0.0)
    Gp, kp = spatial_peak(p, d)
    Gm, km = spatial_peak(p, -d)
    return G0, k0, -(Gp - Gm) / (2 * d), (kp - km) / (2 * d) / k0


def growth_wkb(p):
    """Gamma(p) from its large-p expansion, every coefficient derived (docs/drift_theory.md):
    C1 p^(5/4) + (5/8) ln p + C3 + C4 p^(-5/6) + C45 p^(-5/4) + C5 p^(-5/3), error O(p^(-25/12))
    (the next terms are the Airy scale times 1/lambda, p^(-25/12), and p^(-5/2)). lambda = p^(5/4)
    is the WKB parameter, p^(-5/6) = lambda^(-2/3) the Airy scale."""
    p = np.asarray(p, float)
    return (C1 * p ** 1.25 + C2 * np.log(p) + C3 + C4 * p ** (-5.0 / 6.0) + C45 * p ** -1.25
            + C5 * p ** (-5.0 / 3.0))


def peak_kappa(p):
    """Airy estimate of the kappa of the amplitude peak: sqrt(p) exp(AIRY p^(-5/6))."""
    p = np.asarray(p, float)
    return np.sqrt(p) * np.exp(AIRY * p ** (-5.0 / 6.0))


def mode_profile(p: float, kappa_max: float, n: int = 400_001):
    """(kappa, Phi, dPhi/ds) of the mode started at rest, on points uniform in kappa^(5/2) (the
    phase of the oscillations beyond the turning point) up to kappa_max."""
    from scipy import integrate
    s0, s1 = 2.5 * math.log(1e-4), 2.5 * math.log(kappa_max)

    def f(s, u):
        k = math.exp(0.4 * s)
        return [u[1], u[1] + (p * k ** 3 - k ** 5) * u[0]]
    sol = integrate.solve_ivp(f, (s0, s1), [1.0, 0.0], rtol=1e-10, atol=1e-12, method="DOP853",
                              dense_output=True)
    th = np.linspace(0.0, kappa_max ** 2.5, n)[1:]
    kap = np.concatenate((np.geomspace(1e-4, th[0] ** 0.4, 400)[:-1], th ** 0.4))
    y, dy = sol.sol(2.5 * np.log(kap))
    return kap, y, dy


def bath_amplitude2(kap, y, dy, p):
    """A^2 of the oscillations beyond the turning point, <Phi^2> = (A^2/2) (1 - p/kappa^2)^(-1/2),
    from the adiabatic invariant of y'' - y' + Omega^2 y = 0 (median over kappa > 3 sqrt p)."""
    m = kap > 3.0 * math.sqrt(p)
    k = kap[m]
    om = np.sqrt(k ** 5 - p * k ** 3)
    z, zp = y[m] * k ** -1.25, (dy[m] - 0.5 * y[m]) * k ** -1.25
    J = (zp * zp + om * om * z * z) / om
    return float(np.median(k ** 2.5 * J / om * np.sqrt(1.0 - p / k ** 2)))


def finite_part(mu, kap, y, A2, p):
    """Finite part of int_0^oo kappa^(2 - 5 mu) Phi^2 d kappa: the integral to kappa minus the
    antiderivative of the bath's mean tail (A^2/2) kappa^(2-5mu) (1 + p / (2 kappa^2)),
    averaged over the outer 40% (the oscillating remainder decays like kappa^(1/2 - 5 mu))."""
    g = kap ** (2.0 - 5.0 * mu) * y * y
    I = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(kap))))
    tail = 0.5 * A2 * (kap ** (3 - 5 * mu) / (3 - 5 * mu) + 0.5 * p * kap ** (1 - 5 * mu) / (1 - 5 * mu))
    m = kap > 0.6 * kap[-1]
    return float(np.mean((I - tail)[m]))


def finite_part_mu(p: float, kappa_factor: float = 12.0, n: int = 200_001) -> float:
    """The exponent mu of a_k = t^mu F(kappa) for which the constraint's finite part vanishes
    (the similarity solution of the second kind at this p; see the module docstring), on the
    window 1/5 < mu < 3/5 where the root is unique. The finite part is read off the running
    integral I(kappa) = int_0^kappa kappa'^(2 - 5 mu) Phi^2 on the outer half of
    (0, kappa_factor sqrt p] as the constant of the least-squares fit I = FP + (A^2/2) T(kappa),
    T the antiderivative of the bath's mean tail kappa^(2 - 5 mu) (1 - p / kappa^2)^(-1/2) to
    three terms (A^2 fitted with it; the oscillating remainder averages out)."""
    from scipy import optimize
    kap, y, _ = mode_profile(p, kappa_factor * math.sqrt(p), n)
    m = kap > 0.5 * kap[-1]

    def fp(mu):
        g = kap ** (2.0 - 5.0 * mu) * y * y
        I = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(kap))))
        T = (kap ** (3 - 5 * mu) / (3 - 5 * mu) + 0.5 * p * kap ** (1 - 5 * mu) / (1 - 5 * mu)
             - 0.375 * p * p * kap ** (-1 - 5 * mu) / (1 + 5 * mu))
        M = np.vstack([np.ones(int(m.sum())), T[m]]).T
        return float(np.linalg.lstsq(M, I[m], rcond=None)[0][0])
    return float(optimize.brentq(fp, 0.3, 0.55, xtol=1e-10))


def mu_asymptotic(p):
    """The root of the finite-part condition for large p: 2/5 + MU2 p^(-5/2), MU2 = -8/(125 pi).
    In the Langer (uniform Airy) form the mode's square, integrated against any smooth weight,
    has the finite part of its adiabatic mean (the Airy moments FP int w^n Ai(w)^2 dw vanish), so
    the turning point adds nothing; the mean is (A^2/2) g^(-1/2) (1 - lambda^(-2) g^(-3/4)
    (g^(-1/4))'' / 2 + O(lambda^(-4))) (Milne's amplitude at second order, g = 1 - u^(-4/5),
    '' = d^2/du^2, lambda = p^(5/4)); the leading term's finite part is
    (A^2/4) p^((3 - 5 mu)/2) B((5 mu - 3)/2, 1/2) ~ -(5 pi / 4) A^2 sqrt(p) (mu - 2/5), the
    correction's is (A^2/2) sqrt(p) lambda^(-2) (1/100) [4 B(4, -5/2) - 9 B(3, -5/2)] =
    -(A^2/2) sqrt(p) lambda^(-2) (4/25)."""
    p = np.asarray(p, float)
    return 0.4 + MU2 * p ** -2.5


def tabulate(ps) -> list[tuple[float, float, float, float, float]]:
    """Rows (p, Gamma, kappa_pk, T, K1) of ``history`` (the table ``_TABLE`` was made with
    ``tabulate(np.geomspace(1.5, 128, 23))``, a few minutes of CPU)."""
    return [(float(p), *history(float(p))) for p in ps]


class _History:
    """Cubic splines in ln p through ``_TABLE``: Gamma - C1 p^(5/4), kappa_pk / sqrt(p), T, K1."""

    def __init__(self, table):
        tab = np.asarray(table, float)
        p = tab[:, 0]
        self.lo, self.hi = float(p[0]), float(p[-1])
        x = np.log(p)
        self.g = NotAKnot(x, tab[:, 1] - C1 * p ** 1.25)
        self.r = NotAKnot(x, tab[:, 2] / np.sqrt(p))
        self.T = NotAKnot(x, tab[:, 3])
        self.K1 = NotAKnot(x, tab[:, 4])

    def gamma(self, p):
        return C1 * p ** 1.25 + self.g(np.log(p))

    def gamma_prime(self, p):
        return 1.25 * C1 * p ** 0.25 + self.g(np.log(p), 1) / p

    def eps(self, p):
        """dp / d ln t of the law (first order): (2/5) / Gamma'(p)."""
        return 0.4 / self.gamma_prime(p)

    def gamma_eff(self, p):
        """ln(a_k* / a_0) under the drifting p of the law: Gamma - T eps."""
        return self.gamma(p) - self.T(np.log(p)) * self.eps(p)

    def kappa(self, p):
        """k* t^(2/5) under the drifting p of the law: kappa_pk (1 + K1 eps)."""
        x = np.log(p)
        return np.sqrt(p) * self.r(x) * (1.0 + self.K1(x) * self.eps(p))


_HIST = None


def _hist() -> _History:
    global _HIST
    if _HIST is None:
        _HIST = _History(_TABLE)
    return _HIST


def amplification(p):
    """Gamma_eff(p) = ln(a_k* / a_0): the dominant mode's amplification from its frozen level
    when -P t^(4/5) = p drifts at the rate of the law (``history``, first order)."""
    return _hist().gamma_eff(np.asarray(p, float))


def kappa_of_p(p):
    """k* t^(2/5) as a function of p = -P t^(4/5) (the turning-point peak with the drift's
    first-order correction): the relation between the two compensated series, no free
    parameter."""
    return _hist().kappa(np.asarray(p, float))


def law_p(t, c: float, gamma: float = 0.0):
    """-P t^(4/5) of the late-time law: the root p of Gamma_eff(p) + gamma ln p = (2/5)(ln t + c)
    (NaN where it falls outside the table, p < 1.5: the early, not yet asymptotic, times).
    gamma = 0 is the law of docs/drift_theory.md (7); gamma measures the slow departure of the
    dominant amplitude from t^(2/5) (a_k* ~ t^(2/5) p^(-gamma)) that the quasi-static closure
    leaves open (section 6)."""
    h = _hist()
    t = np.atleast_1d(np.asarray(t, float))
    rhs = 0.4 * (np.log(t) + c)
    out = np.full(rhs.shape, np.nan)

    def f(x):
        return h.gamma_eff(x) + gamma * np.log(x)
    lo, hi = f(np.array([h.lo, h.hi]))
    ok = (lo <= rhs) & (rhs <= hi)
    # every root at once, by bisection on [h.lo, h.hi] (f - rhs changes sign there): 64 halvings
    # bring the bracket to the last bits, as brentq's xtol = rtol = 1e-14 did point by point
    a = np.full(int(ok.sum()), h.lo)
    b = np.full(a.shape, h.hi)
    r = rhs[ok]
    for _ in range(64):
        m = 0.5 * (a + b)
        below = f(m) < r
        a = np.where(below, m, a)
        b = np.where(below, b, m)
    out[ok] = 0.5 * (a + b)
    return out


def law_kappa(t, c: float, gamma: float = 0.0):
    """k* t^(2/5) of the late-time law: kappa_of_p(law_p(t, c, gamma))."""
    p = law_p(t, c, gamma)
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    out[ok] = kappa_of_p(p[ok])
    return out


def law_local_exponents(t, c: float, gamma: float = 0.0):
    """(d ln kappa* / d ln ln t, d ln p / d ln ln t) of the law at t (central differences)."""
    t = np.asarray(t, float)
    h = 1e-4
    lt = np.log(np.log(t))
    up, dn = np.exp(np.exp(lt + h)), np.exp(np.exp(lt - h))
    dk = (np.log(law_kappa(up, c, gamma)) - np.log(law_kappa(dn, c, gamma))) / (2 * h)
    dp = (np.log(law_p(up, c, gamma)) - np.log(law_p(dn, c, gamma))) / (2 * h)
    return dk, dp


def law_asymptote(t, c: float = 0.0):
    """The leading order: (kappa*, p) = ((2 (ln t + c) / (5 C1))^(2/5), its square)."""
    x = (0.4 * (np.log(np.asarray(t, float)) + c) / C1) ** 0.8
    return np.sqrt(x), x


def kcut_time_shift(k_cut_from: float, k_cut_to: float) -> float:
    """Exact: a uniform start on (0, k_cut_to] is the scaling image of (0, k_cut_from], so its
    k* t^(2/5) and P t^(4/5) at time t are those of the other at t (k_cut_to/k_cut_from)^(5/2);
    in ln t the curves are shifted by (5/2) ln(k_cut_to / k_cut_from)."""
    return 2.5 * math.log(k_cut_to / k_cut_from)
_TABLE = (  # (p, Gamma, kappa_pk, T, K1) = (p, *history(p)) on geomspace(1.5, 128, 23)
    (1.5, 3.4235796950034123, 1.6273558509698574, 6.348730599708929, -0.25651587255956465),
    (1.835986, 4.117265638977364, 1.7283931644246049, 5.7028030154749665, -0.20504294455201982),
    (2.24723, 4.970683878112197, 1.845528767469362, 5.203765100590063, -0.16471934476679018),
    (2.750589, 6.033671718040518, 1.980363015417587, 4.817809701869713, -0.13149919920686715),
    (3.366695, 7.368807824798848, 2.134298245112025, 4.5191030553261236, -0.10395666570399976),
    (4.120803, 9.055241836904749, 2.3088401324277816, 4.2901512236878325, -0.08143847403484776),
    (5.043825, 11.194072506364618, 2.50574116795735, 4.119185865157959, -0.06332131599012482),
    (6.173595, 13.915120978621127, 2.727025545892252, 3.9976742175081625, -0.04892940910735896),
    (7.556423, 17.385404312742075, 2.9749908529188516, 3.919008073320107, -0.03761392736621249),
    (9.248991, 21.81990260635436, 3.2522190431237354, 3.877898868027607, -0.028788650803918802),
    (11.320679, 27.495390500426804, 3.561596926481969, 3.870047336964255, -0.021953785635538545),
    (13.856406, 34.76820999919522, 3.906342053506862, 3.891932270191134, -0.01668964528422816),
    (16.960113, 44.09715704825803, 4.2900341444430445, 3.9406631736031983, -0.012654002500437835),
    (20.759021, 56.07292547541668, 4.716649884433757, 4.0138716304426225, -0.009573654577377277),
    (25.408849, 71.45602949134911, 5.190603531426647, 4.109628188772518, -0.0072292964180401265),
    (31.100195, 91.2256062972764, 5.716791221448148, 4.2263764906145695, -0.00545073636201496),
    (38.066349, 116.64225304301318, 6.300640823065186, 4.3628801112348015, -0.0041045281686814825),
    (46.592858, 149.3289323360006, 6.948167379141079, 4.51817895419282, -0.0030872312260141936),
    (57.029226, 191.37510355085126, 7.666034395288016, 4.691552946444233, -0.002320922613891206),
    (69.803243, 245.47081527378313, 8.46162177743401, 4.882491844141157, -0.0017428428979087813),
    (85.438521, 315.0793312659674, 9.343101685066758, 5.090669875465892, -0.0013084464667446876),
    (104.575957, 404.6593704759719, 10.319521981778708, 5.315924437371677, -0.0009820153224103934),
    (128.0, 519.9512071075844, 11.400898629868848, 5.558238189320264, -0.0007364087903430757),
)


# ------------------------------------------------------------------------------------------
# growing excess length, C = c0 t^n (docs/drift_theory.md section 7)

BATH_RATIO = math.pi ** -0.5 * 0.8 ** (1.0 / 6.0) / AIRY_MAX
"""rho(p) = BATH_RATIO p^(-5/24): the amplitude A of a mode's oscillations long after its
turning point over its peak amplitude (Ai(-x) ~ pi^(-1/2) x^(-1/4) sin(...) on the Airy scale
lambda^(2/3) (4/5)^(1/3) of the turning point, against the peak Ai(a'_1))."""

SECOND_SOLUTION = (2.0 ** (5.0 / 3.0) * math.gamma(11.0 / 6.0)
                   / (math.gamma(1.0 / 6.0) * (5.0 / 3.0) ** (5.0 / 3.0)))
"""R(p) = SECOND_SOLUTION p^(-25/12): a mode started as a = t (the free drift of a mode with an
initial velocity) over one started at rest from a = 1, both once they grow (WKB zone) and at the
time of the same turning point t_turn; the peak of the first is R t_turn times the second's."""


def mu_n(n: float) -> float:
    """Amplitude exponent for C = c0 t^n, n > 0: 3/5 + n/2 (the scaling symmetry's)."""
    return 0.6 + 0.5 * float(n)


def bath_ratio(p):
    """rho(p) = BATH_RATIO p^(-5/24) (see ``BATH_RATIO``); relative error O(p^(-5/6))."""
    return BATH_RATIO * np.asarray(p, float) ** (-5.0 / 24.0)


def second_solution_ratio(p):
    """R(p) = SECOND_SOLUTION p^(-25/12) (see ``SECOND_SOLUTION``): the two regular Bessel-zone
    solutions x^(5/6) I_(-/+5/6)(x), x = (5/3) lambda u^(3/5), lambda = p^(5/4), normalised to
    a = 1 and a = u at u -> 0, share the growth e^x / sqrt(2 pi x), so their ratio in the growth
    zone is the constant 2^(5/3) Gamma(11/6) / (Gamma(1/6) (5/3)^(5/3)) lambda^(-5/3); relative
    error O(p^(-5/3)) (the Bessel zone's next order)."""
    return SECOND_SOLUTION * np.asarray(p, float) ** (-25.0 / 12.0)


def _series(lam: float, u: float, lead: float, terms: int = 40) -> tuple[float, float]:
    """(a, u da/du) of the solution of a_uu = lam^2 (u^(-4/5) - 1) a that is u^lead (1 + ...),
    lead = 0 (the regular one) or 1 (the second regular one), as its double power series."""
    c = {(0, 0): 1.0}
    a, d = u ** lead, lead * u ** lead
    for tot in range(1, terms):
        for m in range(tot + 1):
            k = tot - m
            b = lead + 1.2 * m + 2 * k
            v = (c.get((m - 1, k), 0.0) - c.get((m, k - 1), 0.0)) * lam * lam / (b * (b - 1.0))
            c[(m, k)] = v
            a += v * u ** b
            d += b * v * u ** b
    return a, d


def second_solution_ratio_exact(p: float, u_obs: float = 0.5) -> float:
    """R(p) by integration: ln of (the solution started as a = u) over (the one started as
    a = 1) at u = u_obs in the growth zone (0 < u_obs < 1), exponentiated, for
    a_uu = lambda^2 (u^(-4/5) - 1) a, lambda = p^(5/4) (k = 1, t = lambda u). Each is its
    power series at lambda^2 u^(6/5) = 1e-2, then the Riccati equation for d ln a / d ln u
    (LSODA, rtol 1e-12); the decaying branch has died out by u_obs for p >~ 1."""
    from scipy import integrate
    lam = p ** 1.25
    u0 = (1e-2 / lam ** 2) ** (1.0 / 1.2)

    def rhs(s, w):
        u = math.exp(s)
        return [lam * lam * (u ** 1.2 - u * u) + w[0] - w[0] * w[0], w[0]]
    out = []
    for lead in (0.0, 1.0):
        a, d = _series(lam, u0, lead)
        sol = integrate.solve_ivp(rhs, (math.log(u0), math.log(u_obs)), [d / a, math.log(a)],
                                  method="LSODA", rtol=1e-12, atol=1e-13)
        out.append(float(sol.y[1, -1]))
    return math.exp(out[1] - out[0])


def _gamma_any(p):
    """Gamma(p): the tabulated exact values (``history``) inside the table, ``growth_wkb``
    beyond (where the expansion is within 1e-9 of them)."""
    p = np.asarray(p, float)
    h = _hist()
    inside = (p >= h.lo) & (p <= h.hi)
    return np.where(inside, h.gamma(np.clip(p, h.lo, h.hi)), growth_wkb(np.maximum(p, 1e-300)))


def balance_n(p):
    """The left side of the n > 0 balance for a start at rest, ln(A / a_f) + (3/4) ln p:
    Gamma(p) + ln rho(p) + (3/4) ln p = C1 p^(5/4) + (7/6) ln p + const + O(p^(-5/6)),
    the bath amplitude A of the mode passing now in units of its frozen start a_f."""
    p = np.asarray(p, float)
    return _gamma_any(p) + np.log(bath_ratio(p)) + 0.75 * np.log(p)


def law_constant_n(n: float, c0: float, a_frozen: float) -> float:
    """The law's constant c_n predicted from the start: mu_n c_n =
    (1/2) ln[4 c0 / (a_f^2 B(5n/4, 1/2))], a_f the frozen level of the low-k modes (for a
    uniform start on k <= k_cut at t0: a_f = (3 c0 t0^n / k_cut^3)^(1/2) (1 - v0 t0 / a0), v0 the
    initial velocity), up to the early transient (P is not self-similar there)."""
    if not n > 0:
        raise ValueError(f"n = {n!r} must be > 0 (n = 0 is law_p)")
    B = _beta(1.25 * n, 0.5)
    return 0.5 * math.log(4.0 * c0 / (a_frozen ** 2 * B)) / mu_n(n)


def law_p_n(t, n: float, c: float, v: float = 0.0, drift: bool = True):
    """-P t^(4/5) of the late-time law for C = c0 t^n, n > 0 (docs/drift_theory.md section 7):
    the root p of

        balance_n(p) + ln(1 + v t R(p)) - T(p) eps = mu_n (ln t + c),    mu_n = 3/5 + n/2,

    the constraint held by the bath of modes passed in the last ~1/n e-folds of t, each with
    the amplitude A(t_pass) ~ t_pass^mu_n. ``v`` = v0 / a_f is the start's low-k velocity over
    its frozen level (0 for a start at rest, where the constraint's projection leaves a' ~ k^3):
    the free drift a_f + v0 t of a mode below k* is amplified like the second Bessel solution
    (``second_solution_ratio``), and for v t R(p) >> 1 the right side's exponent is
    effectively mu_n - 1 (no root, NaN, once that is <= 0 at late t: the free modes then outgrow
    the constraint, n <= 4/5). ``drift`` subtracts the lag T eps of ``history`` with
    eps = dp/d ln t of the law without it (first order). c is the constant (``law_constant_n``
    predicts it). NaN outside the tabulated p range [1.5, 128] when ``drift``, or where there is
    no root. Vectorised over t."""
    if not n > 0:
        raise ValueError(f"n = {n!r} must be > 0 (n = 0 is law_p)")
    h = _hist()
    mu = mu_n(n)
    t = np.atleast_1d(np.asarray(t, float))
    lo, hi = (h.lo, h.hi) if drift else (0.3, 1e6)
    grid = np.geomspace(lo, hi, 1200)
    bal = balance_n(grid)
    lr = np.log(second_solution_ratio(grid))
    Tg = h.T(np.log(np.clip(grid, h.lo, h.hi))) if drift else np.zeros_like(grid)

    def F(x, lt, lag, tcol):
        """The balance's residual at p = x (arrays broadcast against the times' columns)."""
        val = balance_n(x) if x is not grid else bal
        if v:
            lrx = lr if x is grid else np.log(second_solution_ratio(x))
            val = val + np.log1p(v * tcol * np.exp(lrx))
        if lag is not None:
            Tx = Tg if x is grid else h.T(np.log(np.clip(x, h.lo, h.hi)))
            val = val - Tx * lag
        return val - mu * (lt + c)

    def solve(tt, lag):
        """Vectorised: the first sign change of the residual on a log grid in p, then
        bisection in that cell to ~1e-13 relative."""
        out = np.full(tt.shape, np.nan)
        lt = np.log(tt)[:, None]
        tcol = tt[:, None]
        lg = None if lag is None else np.asarray(lag, float)[:, None]
        r = F(grid, lt, lg, tcol)  # (times, grid)
        up = (r[:, :-1] < 0.0) & (r[:, 1:] >= 0.0)
        has = up.any(axis=1)
        if not has.any():
            return out
        j = np.argmax(up, axis=1)[has]
        a, b = grid[j], grid[j + 1]
        lt1, tc1 = lt[has], tcol[has]
        lg1 = None if lg is None else lg[has]
        for _ in range(48):
            m = np.sqrt(a * b)
            fm = F(m[:, None], lt1, lg1, tc1)[:, 0]
            neg = fm < 0.0
            a = np.where(neg, m, a)
            b = np.where(neg, b, m)
        out[has] = np.sqrt(a * b)
        return out

    if not drift:
        return solve(t, None)
    d = 1e-3
    eps = (solve(t * math.exp(d), None) - solve(t * math.exp(-d), None)) / (2 * d)
    return solve(t, np.where(np.isfinite(eps), eps, 0.0))


def law_kappa_n(t, n: float, c: float, v: float = 0.0, drift: bool = True):
    """k* t^(2/5) of the n > 0 law: the turning-point peak at p = law_p_n(t, n, c, v, drift),
    kappa_pk(p) (1 + K1(p) eps) with eps = dp/d ln t of the law (``drift``; without it the Airy
    estimate ``peak_kappa``). As t -> oo, k* t^(2/5) ~ (mu_n ln t / C1)^(2/5) for a start at rest
    ((mu_n - 1) for v > 0, n > 4/5) and -P t^(4/5) ~ its square."""
    t = np.atleast_1d(np.asarray(t, float))
    p = law_p_n(t, n, c, v, drift)
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    if not ok.any():
        return out
    if not drift:
        out[ok] = peak_kappa(p[ok])
        return out
    d = 1e-3
    eps = (law_p_n(t * math.exp(d), n, c, v, drift) - law_p_n(t * math.exp(-d), n, c, v, drift)) / (2 * d)
    h = _hist()
    x = np.log(p[ok])
    out[ok] = np.sqrt(p[ok]) * h.r(x) * (1.0 + h.K1(x) * np.where(np.isfinite(eps[ok]), eps[ok], 0.0))
    return out


def law_local_exponents_n(t, n: float, c: float, v: float = 0.0, drift: bool = True):
    """(d ln kappa* / d ln ln t, d ln p / d ln ln t) of the n > 0 law at t (central differences,
    step 1e-3 in ln ln t)."""
    t = np.asarray(t, float)
    h = 1e-3
    lt = np.log(np.log(t))
    up, dn = np.exp(np.exp(lt + h)), np.exp(np.exp(lt - h))
    dk = (np.log(law_kappa_n(up, n, c, v, drift)) - np.log(law_kappa_n(dn, n, c, v, drift))) / (2 * h)
    dp = (np.log(law_p_n(up, n, c, v, drift)) - np.log(law_p_n(dn, n, c, v, drift))) / (2 * h)
    return dk, dp


def law_asymptote_n(t, n: float, v: float = 0.0):
    """The leading order of the n > 0 law: (kappa*, p) = ((m ln t / C1)^(2/5), its square), with
    m = mu_n for a start at rest and m = mu_n - 1 for one with a low-k velocity (v > 0)."""
    m = mu_n(n) - (1.0 if v else 0.0)
    x = (m * np.log(np.asarray(t, float)) / C1) ** 0.8
    return np.sqrt(x), x
