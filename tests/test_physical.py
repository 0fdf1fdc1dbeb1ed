"""Tests of the dimensional bridge (coarsen.experiment.physical, docs/model.md part C)."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from coarsen.experiment.physical import (
    PLAUSIBLE_RANGES,
    Experiment,
    ParameterError,
    scales,
    warnings,
)

# docs/model.md part C example experiment and materials, written out again here on purpose.
R_F, H, R_S, V = 13.30e-3, 450e-9, 1.25e-3, 1.11
RHO, GAMMA, E, NU, RHO_E, RHO_S, G = 1000.0, 0.073, 3.46e9, 0.33, 1050.0, 7720.0, 9.81


def _hand():
    """The part C formulas step by step with plain floats (independent of the module)."""
    V2 = V * V
    l = (GAMMA * R_F / (RHO * V2)) ** 0.5
    T = l / V
    h3 = H * H * H
    B = E * h3 / (12.0 * (1.0 - NU * NU))
    d4 = B / (GAMMA * R_F * l)
    delta = d4**0.25
    Eh = E * H
    return dict(
        l_star=l,
        time_scale=T,
        tension_scale=GAMMA * R_F / l,
        alpha=R_S / l,
        B=B,
        delta=delta,
        wrinkle_time_scale=delta**0.5 * T,
        wrinkle_length_scale=delta * l,
        sheet_inertia=RHO_E * H / (RHO * l),
        gravity=G * l / V2,
        stretching=RHO * V2 * l / Eh,
        t_edge=(GAMMA * R_F / (l * Eh)) ** (2.0 / 3.0),
        t_wrinkle=(GAMMA / Eh) ** 1.5 * l / R_F,
        t_edge_s=(GAMMA * R_F / (l * Eh)) ** (2.0 / 3.0) * T,
        t_wrinkle_s=(GAMMA / Eh) ** 1.5 * l / R_F * T,
    )


def test_defaults_are_model_md_part_c():
    exp = Experiment()
    assert (exp.R_f, exp.h, exp.R_s, exp.V) == (R_F, H, R_S, V)
    assert (exp.rho, exp.gamma, exp.E, exp.nu, exp.rho_e, exp.rho_s) == (
        RHO, GAMMA, E, NU, RHO_E, RHO_S)


@pytest.mark.parametrize("name", sorted(_hand()))
def test_example_experiment_matches_hand_values(name):
    s = Experiment().scales()
    assert getattr(s, name) == pytest.approx(_hand()[name], rel=1e-12)


def test_example_experiment_rough_magnitudes():
    # Order-of-magnitude sanity (numbers worked on paper): l* ~ 0.89 mm, alpha ~ 1.4,
    # delta ~ 0.076, wrinkle length delta l* ~ 0.068 mm, time scale ~ 0.80 ms.
    s = Experiment().scales()
    assert 0.88e-3 < s.l_star < 0.90e-3
    assert 1.40 < s.alpha < 1.42
    assert 0.075 < s.delta < 0.078
    assert 0.79e-3 < s.time_scale < 0.81e-3
    assert s.warnings() == [] and warnings(Experiment()) == []


CORNERS = list(itertools.product((150e-9, 530e-9), (5.5e-3, 17.7e-3), (0.78, 2.85),
                                 (0.5e-3, 1.75e-3)))


def test_delta_and_alpha_over_parameter_table_corners():
    # delta and alpha are products of powers of the inputs, hence monotone in each, so
    # their extremes over the source's parameter box (docs/model.md part C) are attained at its corners.
    deltas, alphas = [], []
    for h, R_f, v, R_s in CORNERS:
        s = Experiment(h=h, R_f=R_f, V=v, R_s=R_s).scales()
        assert 0 < s.delta < 1
        assert s.warnings() == [], (h, R_f, v, R_s)
        deltas.append(s.delta)
        alphas.append(s.alpha)
        # hand value of alpha at this corner
        assert s.alpha == pytest.approx(R_s / math.sqrt(GAMMA * R_f / (RHO * v * v)))
    # hand extremes: alpha smallest for small sphere, big sheet, slow impact, and v.v.
    a_min = 0.5e-3 / math.sqrt(GAMMA * 17.7e-3 / (RHO * 0.78**2))
    a_max = 1.75e-3 / math.sqrt(GAMMA * 5.5e-3 / (RHO * 2.85**2))
    assert min(alphas) == pytest.approx(a_min) and max(alphas) == pytest.approx(a_max)
    assert 0.3 < a_min < 0.4 and 7 < a_max < 8.5  # alpha = O(1): modified Weber number
    # delta ~ h^(3/4) R_f^(-3/8) V^(1/4): extremes at (thin, big, slow) and (thick, small, fast)
    def d(h, R_f, v):
        l = math.sqrt(GAMMA * R_f / (RHO * v * v))
        return (E * h**3 / (12 * (1 - NU**2)) / (GAMMA * R_f * l)) ** 0.25
    assert min(deltas) == pytest.approx(d(150e-9, 17.7e-3, 0.78))
    assert max(deltas) == pytest.approx(d(530e-9, 5.5e-3, 2.85))
    assert 0.02 < min(deltas) and max(deltas) < 0.2  # delta small throughout the table


def test_validity_limits_and_seconds():
    s = Experiment().scales()
    lim = s.validity_limits()
    assert lim.t_global == 1.0 and lim.t_contact is None and lim.t_max == 1.0
    assert s.validity_limits_seconds()["t_global"] == pytest.approx(s.time_scale)
    lim = s.validity_limits(xi_c=2.0)
    assert lim.t_contact == pytest.approx((s.alpha / 2.0) ** 2)
    assert lim.t_max == pytest.approx(min(1.0, (s.alpha / 2.0) ** 2))
    sec = s.validity_limits_seconds(2.0)
    assert sec["t_contact"] == pytest.approx((s.alpha / 2.0) ** 2 * s.time_scale)
    with pytest.raises(ParameterError, match="xi_c"):
        s.validity_limits(xi_c=0.0)


def test_onset_before_edge_before_validity_end():
    s = Experiment().scales()
    assert s.t_wrinkle < s.t_edge < 1.0


@given(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3))
@settings(max_examples=50, deadline=None)
def test_unit_conversion_round_trips(x, k):
    s = Experiment().scales()
    assert s.to_scaled_time(s.to_seconds(x)) == pytest.approx(x, rel=1e-12)
    assert s.from_mm(s.to_mm(x)) == pytest.approx(x, rel=1e-12)
    assert s.seconds_to_wrinkle_time(s.wrinkle_time_to_seconds(x)) == pytest.approx(x, rel=1e-12)
    assert s.wavenumber(s.wavelength(k)) == pytest.approx(k, rel=1e-12)
    lam = s.wavelength(k)
    assert lam == pytest.approx(2 * math.pi * s.delta * s.l_star / k, rel=1e-12)
    assert s.n_wrinkles(k, x * 1e-3) == pytest.approx(2 * math.pi * x * 1e-3 / lam, rel=1e-12)


def test_conversions_vectorise():
    s = Experiment().scales()
    t = np.array([0.5, 1.0, 2.0])
    assert isinstance(s.to_seconds(t), np.ndarray)
    np.testing.assert_allclose(s.to_seconds(t), t * s.time_scale)
    np.testing.assert_allclose(s.wavelength(t), 2 * np.pi * s.wrinkle_length_scale / t)
    assert isinstance(s.to_mm(1.0), float)


def test_warnings_when_neglected_effect_large():
    # slow impact: gravity g l*/V^2 large
    exp = Experiment(V=0.05)
    w = exp.warnings()
    assert any("gravity" in m for m in w)
    assert all("\n" not in m for m in w)
    assert exp.scales().gravity > 0.1
    assert Experiment(g=0.0).scales().gravity == 0.0


# ----------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(R_f=-1e-2), "R_f"),
        (dict(R_f=0.0), "R_f"),
        (dict(R_s=0.0), "R_s"),
        (dict(R_s=-1e-3), "R_s"),
        (dict(V=0.0), "V"),
        (dict(V=-1.0), "V"),
        (dict(h=450.0), "h"),  # 450 m instead of 450 nm
        (dict(h=450e-6), "h"),  # um instead of nm
        (dict(R_f=13.30), "R_f"),  # mm typed as m
        (dict(E=3.46), "E"),  # GPa typed as Pa
        (dict(gamma=73.0), "gamma"),  # mN/m typed as N/m
        (dict(nu=33.0), "nu"),
        (dict(h=float("nan")), "h"),
        (dict(V=float("inf")), "V"),
        (dict(h=1e-4, R_f=5e-3), "h"),  # not a thin sheet
        (dict(R_s=20e-3), "R_s"),  # sphere bigger than sheet
        (dict(g=-9.81), "g"),
        (dict(rho="water"), "rho"),
    ],
)
def test_bad_input_raises_parameter_error(kw, name):
    with pytest.raises(ParameterError) as ei:
        Experiment(**kw)
    e = ei.value
    assert isinstance(e, ValueError)
    assert e.name == name
    msg = str(e)
    assert "\n" not in msg and name in msg and repr(float(e.value) if name != "rho" else e.value) in msg


NAMES = list(PLAUSIBLE_RANGES)


def _bad_value(name):
    lo, hi, _, _ = PLAUSIBLE_RANGES[name]
    specials = st.sampled_from([float("nan"), float("inf"), float("-inf")])
    above = st.floats(min_value=hi * 1.0001 if hi > 0 else 1e-300, max_value=1e300)
    below_hi = -1.0 if lo <= 0 else lo * 0.9999
    below = st.floats(min_value=-1e300, max_value=below_hi)
    if name == "nu":
        below = st.floats(min_value=-1e300, max_value=-1.0)
    return st.one_of(specials, above, below)


@st.composite
def _bad(draw):
    name = draw(st.sampled_from(NAMES))
    return name, draw(_bad_value(name))


@given(_bad())
@settings(max_examples=300, deadline=None)
def test_property_bad_values_raise_named_error(case):
    name, value = case
    with pytest.raises(ParameterError) as ei:
        Experiment(**{name: value})
    msg = str(ei.value)
    assert ei.value.name == name
    assert msg.startswith(f"invalid {name} = {float(value)!r}:")
    assert "\n" not in msg


@given(st.sampled_from(NAMES), st.floats(0.0, 1.0))
@settings(max_examples=100, deadline=None)
def test_property_values_inside_ranges_of_table_are_accepted(name, u):
    # log-uniform within a decade of the source's value (docs/model.md part C) is always accepted
    base = Experiment()
    v0 = getattr(base, name)
    v = v0 * 10 ** (u - 0.5) if name not in ("nu", "g") else v0
    if name in ("h",):
        v = min(v, 1e-2 * base.R_f)
    if name == "R_s":
        v = min(v, 0.5 * base.R_f)
    exp = base.replace(**{name: v})
    s = scales(exp)
    assert math.isfinite(s.delta) and s.delta > 0
