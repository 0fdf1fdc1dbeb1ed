"""The run config: one schema, every key honoured by the method that runs it or refused in one
line before any work, the chosen band as the default, old run files' configs migrated, and a
run that ends at its t_end."""

import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from coarsen.engine import loop
from coarsen.config import (LEGACY_REMESH, RemeshConfig, RunConfig, migrate_stored, parse_config,
                            parse_stored)
from coarsen.errors import ConfigError
from coarsen.workflow.job import Engine, output_plan
from coarsen.remesh import RemeshParams

FIXED = {"grid": {"kind": "uniform", "dk": 0.1, "k_max": 3.0}, "initial": {"k_cut": 3.0},
         "time": {"t_end": 0.5}, "output": {"per_decade": 3}}
"""A tiny fixed-grid run: 30 modes, about 20 steps."""

REMESHED = {**FIXED, "grid": {"kind": "uniform", "dk": 0.05, "k_max": 3.0},
            "time": {"t_end": 20.0}, "remesh": {"kappa_top": 5.0, "t_first": 1.0}}
"""A tiny remeshed run with remeshes at t ~ 1, 2, 4, 8, 16: a flat start on k <= 3, whose band
top kappa_top t^(-2/5) falls below the first band's (3) from t ~ 4, where it stays above
beta_min k*."""

ONE_LINE_KEY = re.compile(r"[a-z_]+\.[a-z_0-9]+")


def _merge(base: dict, change: dict) -> dict:
    data = json.loads(json.dumps(base))
    for dotted, val in change.items():
        table, key = dotted.split(".")
        data.setdefault(table, {})[key] = val
    return data


class Rows(list):
    """The rows of a run and its spectrum flags (a runner handler)."""

    spectra = 0

    def on_output(self, state, row, spectrum):
        self.append(row)
        self.spectra += bool(spectrum)

    def after_output(self, *args):
        pass

    def on_failure(self, *args):
        pass

    def on_finish(self, state):
        self.final = state


def run_rows(cfg: RunConfig) -> Rows:
    engine = Engine(cfg)
    state = engine.initial_state()
    times, spectra = output_plan(cfg)
    rows = Rows()
    loop.integrate(state, engine.constraint, times, spectra, handlers=[rows], remesher=engine.remesher)
    return rows


def _answer(rows: Rows):
    return (np.array([r["t"] for r in rows]), np.array([r["kstar"] for r in rows]),
            np.array([r["energy"] for r in rows]), rows.spectra)


def _same(a, b) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a[:3], b[:3])) and a[3] == b[3]


def assert_refusal(exc: ConfigError):
    msg = str(exc)
    assert "\n" not in msg and msg and ONE_LINE_KEY.search(msg), msg


# -- hostile values for every key of every table ------------------------------------------------

HOSTILE = [0, -1, 1e300, -1e300, 1e-300, math.nan, math.inf, -math.inf, 1e30, 0.5, 2.5, 7,
           "x", [1.0], True, False, {"a": 1}]
KEYS = [(table, key) for table, model in
        (("grid", "GridConfig"), ("initial", "InitialConfig"), ("constraint", "ConstraintConfig"),
         ("time", "TimeConfig"), ("output", "OutputConfig"), ("remesh", "RemeshConfig"))
        for key in getattr(__import__("coarsen.config", fromlist=[model]), model).model_fields]

_BUDGET = 3e6
"""Mode-steps up to which a drawn config is actually run (the rest: parse and set-up only)."""


def _cheap(cfg: RunConfig, state) -> bool:
    if cfg.remeshing:
        return state.grid.size * (cfg.time.t_end - cfg.time.t0) / state.h < _BUDGET \
            and cfg.time.t_end < 50
    return state.grid.size * (cfg.time.t_end - cfg.time.t0) / state.h < _BUDGET


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(base="fixed", draws=[(("constraint", "n"), 1e-300), (("time", "t0"), 1e-300)])  # C'' overflowed
@example(base="remeshed", draws=[(("constraint", "n"), 7), (("time", "t_end"), 1e300)])  # C overflows
@given(base=st.sampled_from(["fixed", "remeshed"]),
       draws=st.lists(st.tuples(st.sampled_from(KEYS), st.sampled_from(HOSTILE)),
                      min_size=1, max_size=2))
def test_hostile_values_are_refused_in_one_line_or_run_cleanly(base, draws):
    """Any key of any table set to a hostile value (zero, negative, huge, tiny, NaN, inf, a
    string, a list, a boolean, a table, a fraction for an integer): the config is refused with
    one line naming a key (ConfigError, at parse or at the run's set-up, before a step), or it
    sets up and, where cheap, runs to t_end with finite rows. Never a traceback."""
    data = _merge(FIXED if base == "fixed" else REMESHED,
                  {f"{t}.{k}": v for (t, k), v in draws})
    try:
        cfg = parse_config(data)
        engine = Engine(cfg)
        state = engine.initial_state()
    except ConfigError as exc:
        assert_refusal(exc)
        return
    assert np.all(np.isfinite(state.a)) and np.all(np.isfinite(state.v)) and state.h > 0
    if _cheap(cfg, state):
        rows = run_rows(cfg)
        assert rows[-1]["t"] == cfg.time.t_end
        # k* is a number wherever the spectrum has an interior peak, NaN (with its reason)
        # where it has none (a flat start's first row)
        assert all(math.isfinite(r["P"]) for r in rows)
        assert all(math.isfinite(r["kstar"]) == (r["kstar_status"] == 0) for r in rows)


@pytest.mark.parametrize("text, key", [
    ("h_omega = true", "time.h_omega"), ("t_end = true", "time.t_end"),
    ("h_omega = 1e-300", "time.h_omega"), ("h_omega = \"0.3\"", "time.h_omega"),
])
def test_toml_types_are_kept(tmp_path, text, key):
    """A boolean is not a number and a string is not one either, read from TOML; a step count
    past 2^53 is refused with the reason."""
    from coarsen.config import load_config

    p = tmp_path / "c.toml"
    t_end = "" if text.startswith("t_end") else "t_end = 1.0\n"
    p.write_text(f"[grid]\ndk = 0.1\nk_max = 3.0\n[time]\n{t_end}{text}\n")
    with pytest.raises(ConfigError, match=re.escape(key)) as exc:
        load_config(p)
    assert_refusal(exc.value)


@pytest.mark.parametrize("data, says", [
    ({"initial": {"k_cut": 3.0, "amplitude": 1e300}}, "initial.amplitude"),
    ({"output": {"per_decade": 2.5}}, "integer"),
    ({"remesh": {"enabled": 0}}, "remesh.enabled"),
    ({"remesh": {"taper": 1e30}}, "remesh.taper"),
    ({"remesh": {"ticks_per_decade": 20.0}}, "remesh.ticks_per_decade"),
    ({"remesh": {"h_omega": 0.1}}, "time.h_omega"),
    ({"remesh": {"dk_max": 0.01}}, "grid.dk"),
    ({"initial": {"k_cut": 30.0}}, "grid.k_max"),
    ({"remesh": {"beta": 8.0}}, "kappa_top"),
    ({"remesh": {"treatment": "schedule", "taper": 2.0}}, "schedule"),
    ({"remesh": {"follow": "kstar", "beta_min": 4.0}}, "kstar"),
    ({"grid": {"kind": "geometric", "k_min": 0.01, "n_modes": 100, "k_max": 15.0}, "remesh": {}},
     "geometric"),
    ({"time": {"t_end": 1.0, "h_omega": 1e-300}, "remesh": {}}, "2^53"),
])
def test_refusals_name_the_key_and_why(data, says):
    base = {"grid": {"dk": 0.05, "k_max": 15.0}, "time": {"t_end": 1.0}}
    for table, val in data.items():
        base[table] = {**base.get(table, {}), **val}
    with pytest.raises(ConfigError, match=re.escape(says)) as exc:
        parse_config(base)
    assert_refusal(exc.value)


def test_every_documented_remesh_key_is_accepted():
    """Every [remesh] key, at its default, in one table; ticks_per_decade is one of them."""
    table = {k: f.default for k, f in RemeshConfig.model_fields.items()}
    assert "ticks_per_decade" in table
    cfg = parse_config({"grid": {"dk": 0.05, "k_max": 15.0}, "time": {"t_end": 1.0},
                        "remesh": table})
    assert cfg.remesh == RemeshConfig()
    assert set(table) - {"enabled"} <= {f for f in RemeshParams.__dataclass_fields__}


# -- each (change, method): the answer moves or the change is refused ---------------------------

CHANGES = [
    ("grid.dk", 0.025), ("grid.k_max", 4.0), ("initial.k_cut", 2.5),
    ({"initial.kind": "random_phase", "initial.seed": 3, "initial.correlation": 1.0}, None),
    ({"constraint.n": 0.5, "time.t0": 0.1}, None), ("constraint.c0", 2.0),
    ("time.t0", 0.05), ("time.t_end", 5.0), ("time.h_omega", 0.2),
    ("output.first", 0.1), ("output.per_decade", 7), ("output.spectra_per_decade", 3),
    ("initial.amplitude", 2.0),
    ({"grid.kind": "geometric", "grid.dk": None, "grid.k_min": 0.01, "grid.n_modes": 60}, None),
]
BAND_CHANGES = [
    ("remesh.enabled", False), ("remesh.treatment", "frozen"), ("remesh.treatment", "plain"),
    ({"remesh.treatment": "schedule", "remesh.kappa_top": 17.5, "remesh.t_first": 2.0}, None),
    ("remesh.beta", 5.0), ({"remesh.kappa_top": 0.0, "remesh.beta": 5.0}, None),
    ({"remesh.follow": "kstar", "remesh.kappa_top": 17.5}, None), ("remesh.kappa_top", 5.5),
    ("remesh.beta_min", 40.0), ("remesh.taper", 2.0), ("remesh.growth", 3.0),
    ("remesh.ticks_per_decade", 7), ("remesh.phase", 0.25), ("remesh.ppd", 100.0),
    ("remesh.k_min", 1e-5), ("remesh.bottom", "fixed"), ("remesh.frozen_tol", 1e-3),
    ({"remesh.bottom": "fixed", "remesh.frozen_tol": 1e-3}, None),
    ("remesh.kernel", "rattle"), ("remesh.tau_omega", 10.0), ("remesh.t_first", 1.5),
    ("remesh.n_moments", 18),
]


def _cases():
    for method, base in (("fixed", FIXED), ("remeshed", REMESHED)):
        for change, val in CHANGES + (BAND_CHANGES if method == "remeshed" else []):
            change = change if isinstance(change, dict) else {change: val}
            yield pytest.param(method, base, change, id=f"{method}-" + ",".join(
                f"{k}={v}" for k, v in change.items()))


_REFERENCE = {}


@pytest.mark.parametrize("method, base, change", list(_cases()))
def test_a_change_moves_the_answer_or_is_refused(method, base, change):
    """The answer (t, k*, energy series and the spectra written) of a tiny run with one key
    changed differs from the base run's, or the change is refused in one line. On both
    methods: [grid], [time] and [initial] mean the same problem on a fixed grid and on a band."""
    if method not in _REFERENCE:
        _REFERENCE[method] = _answer(run_rows(parse_config(base)))
    data = _merge(base, change)
    for table in data.values():  # None: remove the key
        for key in [k for k, v in table.items() if v is None]:
            del table[key]
    try:
        cfg = parse_config(data)
        Engine(cfg)
    except ConfigError as exc:
        assert_refusal(exc)
        return
    assert not _same(_answer(run_rows(cfg)), _REFERENCE[method]), change


def test_refused_changes_are_the_ones_that_cannot_mean_anything():
    """The changes the table above expects refused (so the table cannot pass by refusing
    everything): an amplitude (the start is scaled onto C), beta under a kappa_top band, a
    frozen tolerance under a fixed bottom, a geometric grid under a band."""
    refused = []
    for method, base in (("fixed", FIXED), ("remeshed", REMESHED)):
        for change, val in CHANGES + (BAND_CHANGES if method == "remeshed" else []):
            change = change if isinstance(change, dict) else {change: val}
            data = _merge(base, change)
            for table in data.values():
                for key in [k for k, v in table.items() if v is None]:
                    del table[key]
            try:
                parse_config(data)
            except ConfigError:
                refused.append((method, tuple(change)))
    assert sorted(refused) == sorted([
        ("fixed", ("initial.amplitude",)), ("remeshed", ("initial.amplitude",)),
        ("remeshed", ("grid.kind", "grid.dk", "grid.k_min", "grid.n_modes")),
        ("remeshed", ("remesh.beta",)), ("remeshed", ("remesh.bottom", "remesh.frozen_tol"))])


def test_k_cut_above_k_max_is_the_same_refusal_for_both_methods():
    data = _merge(REMESHED, {"initial.k_cut": 6.0})
    for d in (data, _merge(data, {"remesh.enabled": False}), {**data, "remesh": None}):
        with pytest.raises(ConfigError, match=r"initial.k_cut = 6.0 > grid.k_max = 3.0"):
            parse_config(d)


# -- the defaults are the chosen band -----------------------------------------------------------

STUDY_BAND = {"kernel": "trig", "kappa_top": 17.5, "beta_min": 3.0, "taper": 1.5}
"""What every study config in runs/ set in [remesh] before they shrank to the defaults
(with [time] h_omega = 0.35 and [grid] dk = 1/400)."""


def test_an_empty_remesh_table_is_the_study_band_bit_for_bit():
    base = {"grid": {"dk": 0.05, "k_max": 3.0}, "initial": {"k_cut": 3.0},
            "time": {"t_end": 6.0, "h_omega": 0.35}, "output": {"per_decade": 5}}
    empty = parse_config({**base, "remesh": {}})
    study = parse_config({**base, "remesh": dict(STUDY_BAND)})
    assert RemeshParams.from_config(empty) == RemeshParams.from_config(study)
    assert RemeshParams.from_config(empty) != RemeshParams(**{
        **LEGACY_REMESH, "h_omega": 0.35, "dk_max": 0.05, "k_cut": 3.0, "k_max": 3.0})
    a, b = run_rows(empty), run_rows(study)
    assert len(a) == len(b) > 5
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        assert all(np.array_equal(ra[k], rb[k], equal_nan=True) for k in ra)  # t0: k* NaN
    assert a.final.n_remesh >= 1 and np.array_equal(a.final.a, b.final.a)


def test_study_configs_set_only_what_differs_from_the_defaults():
    import tomllib
    from pathlib import Path

    defaults = {k: f.default for k, f in RemeshConfig.model_fields.items()}
    paths = sorted((Path(__file__).parent.parent / "runs").glob("*.toml"))
    assert len(paths) > 5
    for path in paths:
        data = tomllib.loads(open(path).read())
        for key, val in (data.get("remesh") or {}).items():
            assert val != defaults[key], (path, key)
        assert "issue" not in open(path).read().lower(), path


# -- old run files' configs -----------------------------------------------------------------------

def _old_stored(**remesh):
    """A config as an earlier version stored it: every [remesh] key, null where unset."""
    rem = {k: None for k in ("beta", "beta_min", "dk_max", "follow", "growth", "h_omega", "k_min",
                             "kappa_top", "kernel", "n_moments", "phase", "ppd", "t_first",
                             "taper", "tau_omega", "treatment", "bottom", "frozen_tol")}
    rem.update(enabled=True, **remesh)
    return {"constraint": {"c0": 1.0, "n": 0.0},
            "grid": {"dk": 0.0025, "k_max": 15.0, "k_min": None, "kind": "uniform", "n_modes": None},
            "initial": {"amplitude": 1.0, "correlation": None, "file": None, "k_cut": 30.0,
                        "kind": "uniform", "seed": None, "snapshot": -1, "velocity": "rest"},
            "output": {"first": 0.01, "per_decade": 20, "spectra_per_decade": 2},
            "remesh": rem, "time": {"h_omega": 0.35, "t0": 0.0, "t_end": 1e10}}


def test_an_old_stored_config_is_read_with_the_meaning_it_ran_with():
    """Unset [remesh] keys take the defaults of their time, the band's own step and spacing
    move to [time] and [grid], its first top (then k_cut) to grid.k_max."""
    cfg = parse_stored(_old_stored(kernel="trig", h_omega=0.35, kappa_top=17.5))
    p = RemeshParams.from_config(cfg)
    assert (p.kernel, p.h_omega, p.kappa_top, p.beta_min, p.taper, p.dk_max) == \
        ("trig", 0.35, 17.5, 4.0, 2.0, 0.0025)
    assert (cfg.grid.k_max, cfg.initial.k_cut, p.top) == (30.0, 30.0, 30.0)
    cfg = parse_stored(_old_stored())  # the old default band: RATTLE at 0.1, top from beta
    p = RemeshParams.from_config(cfg)
    assert (p.kernel, p.h_omega, p.kappa_top, p.beta) == ("rattle", 0.1, 0.0, 10.0)
    assert cfg.time.h_omega == 0.1
    fixed = _old_stored()
    fixed["remesh"] = None  # a fixed grid cut a k_cut = 30 start at its top, k_max = 15
    assert parse_stored(fixed).initial.k_cut == 15.0
    new = json.loads(parse_config(_merge(REMESHED, {})).canonical_json())
    assert migrate_stored(new) == new  # this version's stored configs are read as written
    with pytest.raises(ConfigError):
        parse_config(_old_stored())  # ... while a config that sets a moved key is refused


# -- a run ends at t_end ------------------------------------------------------------------------

@pytest.mark.parametrize("base", ["fixed", "remeshed"])
def test_a_run_ends_at_t_end_and_outputs_sit_within_half_a_step(base):
    """The last row and the final state are at t_end to the last bit (a final short step); the
    other outputs at the step time nearest the requested one (within half a step)."""
    data = _merge(FIXED if base == "fixed" else REMESHED, {"time.t_end": 5.123456789})
    cfg = parse_config(data)
    rows = run_rows(cfg)
    assert rows[-1]["t"] == 5.123456789 and rows.final.t == 5.123456789
    times, _ = output_plan(cfg)
    got = np.array([r["t"] for r in rows])
    h = max(rows.final.h, Engine(cfg).initial_state().h)  # the largest step of the run
    # each row at the step time nearest a requested one (two on one step: one row)
    assert np.all(np.min(np.abs(got[:, None] - times[None, :]), axis=1) <= 0.5 * h * (1 + 1e-9))
    assert got.size >= times.size - 3 and np.all(np.diff(got) > 0)


def test_a_band_top_that_kappa_top_did_not_set_is_said():
    """kappa_top below beta_min k* t^(2/5): the band top follows beta_min k*, and the run says
    that kappa_top did not set it; at the base's kappa_top it says nothing."""
    from coarsen.workflow.job import end_warnings

    for kappa_top, said in ((5.0, False), (0.02, True)):
        cfg = parse_config(_merge(REMESHED, {"remesh.kappa_top": kappa_top}))
        engine = Engine(cfg)
        state = engine.initial_state()
        times, spectra = output_plan(cfg)
        loop.integrate(state, engine.constraint, times, spectra, remesher=engine.remesher)
        log = engine.remesher.log
        assert len(log) >= 2
        warnings = end_warnings(True, log, None, None)
        assert any("kappa_top" in w for w in warnings) == said, warnings
