"""The band at late times: the scaling symmetry at t ~ 1e85, flat cost per decade,
the frozen modes below the band, and the guards that stop a run that cannot be right."""

import math
import subprocess
import sys

import numpy as np
import pytest

from coarsen import remesh as R
from coarsen.engine import loop
from coarsen.engine.modes.constraint import Constraint
from coarsen.remesh import reservoir
from coarsen.engine.outputs import log_times


def small(**kw):
    """A small band (k <= 6, 40 nodes per decade) with the late study's geometry."""
    base = dict(k_cut=6.0, t_first=1.5, beta=8.0, ppd=40.0, phase=0.5, dk_max=1 / 100,
                kernel="trig", h_omega=0.35, kappa_top=12.0, beta_min=3.0, taper=1.5)
    base.update(kw)
    return R.RemeshParams(**base)


class Rows(list):
    def on_output(self, s, row, spectrum):
        self.append(row)

    def after_output(self, *a):
        pass

    def on_failure(self, s, m):
        raise AssertionError(m)

    def on_finish(self, *a):
        pass


def run_band(params, t_end, state=None, rem=None, per_decade=8, t_first=0.01):
    c = Constraint()
    rem = rem or R.Remesher(params, c)
    if state is None:
        state = rem.initial_state(0.0)
    else:
        rem.constraint.bind(state)
    times = log_times(max(t_first, state.t * 1.0001), t_end, per_decade)
    rows = Rows()
    state = loop.integrate(state, rem.constraint, times, [False] * len(times), handlers=[rows],
                       remesher=rem)
    return state, rows, rem


@pytest.fixture(scope="module")
def at_1e5():
    st, rows, rem = run_band(small(), 1e5)
    return st, rem


def _compensated(rows):
    r = rows[-1]
    return r["kstar"] * r["t"] ** 0.4, r["P_mean"] * r["t"] ** 0.8


def test_scaling_symmetry_1e5_and_1e85(at_1e5):
    """t -> s t, k -> s^(-2/5) k, a -> s^(3/5) a, P -> s^(-4/5) P maps solutions onto solutions
    at n = 0: the state at 1e5 advanced one decade and its image at 1e85 advanced one decade
    give the same k* t^(2/5) and P t^(4/5) to the method's rounding-level error (nothing under-
    or overflows at k ~ 1e-32, k^5 ~ 1e-160)."""
    st, rem = at_1e5
    s = 1e80
    img = R.similarity_image(st, s)
    assert img.grid.k[0] < 1e-33 and img.t == pytest.approx(st.t * s, rel=1e-15)
    p = rem.params
    a, ra, _ = run_band(p, st.t * 10, state=R.similarity_image(st, 1.0), rem=R.Remesher(p, Constraint()))
    b, rb, _ = run_band(p, img.t * 10, state=img, rem=R.Remesher(p, Constraint()))
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb):
        assert y["t"] == pytest.approx(x["t"] * s, rel=1e-12)
        assert y["kstar"] * y["t"] ** 0.4 == pytest.approx(x["kstar"] * x["t"] ** 0.4, rel=1e-9)
        assert y["P_mean"] * y["t"] ** 0.8 == pytest.approx(x["P_mean"] * x["t"] ** 0.8, rel=1e-7)
        assert y["constraint_residual"] < 1e-12
    assert b.grid.size == a.grid.size


def test_flat_mode_steps_per_decade():
    """With the top fixed in k t^(2/5) and the bottom following the frozen modes the band is
    self-similar: modes x steps per decade (deterministic) flat within 2% from 1e2 to 1e20."""
    st, rows, rem = run_band(small(), 1e20)
    t = np.array([i["t"] for i in rem.log])
    ms = np.array([i["mode_steps"] for i in rem.log])
    lt = np.log10(t)
    per = []
    for m in range(2, 19):
        i, j = np.searchsorted(lt, m), np.searchsorted(lt, m + 1)
        per.append((ms[j] - ms[i]) / (lt[j] - lt[i]))
    per = np.array(per)
    assert per.max() / per.min() - 1 < 0.02
    # and the bottom falls like t^(-2/5) (times the slow p^(-1/3)): k_bottom t^(2/5) within 2x
    kb = np.array([i["k_bottom"] for i in rem.log[3:]]) * t[3:] ** 0.4
    assert kb.max() / kb.min() < 2.0


def test_frozen_modes_below_the_band_are_the_evolved_modes():
    """The reservoir's first-order model of the modes below the band (the run's start driven by
    int P and int int P) against the same modes evolved by the kernel on a band whose bottom
    stays at k_min: at t = 1e4, for the modes where the model applies (k^3 |I2| <= 1e-4), the
    frozen correction in the shape (a / a at the lowest node, 1 - k^3 I2) agrees to 1% of itself
    (measured 0.1%), a' to 1e-6 of a / t;
    the overall scale (a symmetry: it moves neither P nor k*) to the two runs' own difference,
    set by their different remesh corrections, 1e-5."""
    fixed, rows, rem = run_band(small(bottom="fixed"), 1e4)
    moving, rows2, rem2 = run_band(small(), 1e4)
    k = fixed.grid.k
    sel = k < moving.grid.k[0]
    assert sel.sum() > 50
    res = reservoir.model_of(moving)
    a, v = reservoir.evaluate(res, k[sel], moving.t, None, 6.0)
    frozen = k[sel] ** 3 * abs(moving.res_I2) <= 1e-4
    assert frozen.sum() > 40
    af, vf = fixed.a[sel][frozen], fixed.v[sel][frozen]
    a, v = a[frozen], v[frozen]
    assert abs(a[0] / af[0] - 1) < 1e-5
    first = np.abs(k[sel][frozen] ** 3 * moving.res_I2)
    assert np.all(np.abs(a / a[0] - af / af[0]) <= 1e-2 * first + 1e-12)
    assert moving.t * np.max(np.abs(v / a[0] - vf / af[0])) < 1e-6
    # the two runs' k* agree (the bottom treatment does not move the peak) to their remeshes'
    # own differences: measured 2.7e-5 (with remeshes at outputs, as before the remesh clock:
    # -1.9e-5 with 8 outputs per decade, +2.7e-5 with 20)
    assert rows2[-1]["kstar"] == pytest.approx(rows[-1]["kstar"], rel=5e-5)


def test_reservoir_at_the_start_is_the_first_band():
    """At t0 the model of a random-phase start reproduces the first band's projected (a, a')."""
    from coarsen.config import parse_config
    from coarsen.workflow.job import Engine

    cfg = parse_config({
        "grid": {"kind": "uniform", "dk": 0.01, "k_max": 6.0},
        "initial": {"kind": "random_phase", "seed": 4, "correlation": 1.0, "k_cut": 6.0,
                    "velocity": "oscillator"},
        "time": {"t0": 0.0, "t_end": 10.0},
        "remesh": {"ppd": 40.0}})
    eng = Engine(cfg)
    st = eng.initial_state()
    res = reservoir.model_of(st)
    a, v = reservoir.evaluate(res, st.grid.k, st.t, eng.remesher.start_function(), 6.0)
    assert np.allclose(a, st.a, rtol=0, atol=1e-13 * np.max(np.abs(st.a)))
    assert np.allclose(v, st.v, rtol=0, atol=1e-12 * np.max(np.abs(st.v)))


CFG = """
[grid]
kind = "uniform"
dk = {dk}
k_max = {k_max}
[initial]
kind = "uniform"
k_cut = {k_max}
[time]
t0 = 0.0
t_end = {t_end}
[output]
per_decade = 10
spectra_per_decade = 0
"""


def _cli(tmp_path, text, *extra):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    out = tmp_path / "r.h5"
    proc = subprocess.run([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out),
                           "--no-progress", *extra], capture_output=True, text=True)
    return proc, out


def test_band_bottom_reached_by_kstar_stops_the_run(tmp_path):
    """A band whose bottom is fixed (as before the bottom followed the frozen modes) and reached by k*: exit 3, one line
    naming t, k* and the bottom; the file keeps its last good checkpoint, marked failed."""
    import h5py

    text = CFG.format(dk=0.01, k_max=6.0, t_end=1e12) + (
        '[remesh]\nbottom = "fixed"\nk_min = 0.001\nppd = 40.0\nkappa_top = 0.0\nbeta_min = 4.0\n'
        'taper = 2.0\n')
    proc, out = _cli(tmp_path, text)
    assert proc.returncode == 3, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert "within 3 nodes of the band's bottom k = 0.001" in line and "k* = " in line
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed"
        t_last = f["series/t"][-1]
    assert 1e5 < t_last < 1e12  # k* ~ 3 t^(-2/5) reaches 1e-3 near t ~ 1e8


def test_fixed_grid_run_past_its_bottom_stops(tmp_path):
    """A fixed grid whose bottom k* reaches while the run is still right: a geometric grid on
    0.3 <= k <= 3 (1.2% spacing, so the peak stays resolved down to the bottom), flat start on
    k <= 3: k* ~ 1.49 t^(-2/5) reaches the third node near t = 50 (measured 50.1), long before
    this grid's own breakdown (t ~ 500). Exit 3, one line naming the bottom; the outputs before
    it are kept. (A uniform grid is no test of this guard: its bottom is dk, and it breaks down,
    k* wandering up, before k* can reach dk.)"""
    import h5py

    text = CFG.format(dk=0.05, k_max=3.0, t_end=1e6).replace(
        'kind = "uniform"\ndk = 0.05\n', 'kind = "geometric"\nk_min = 0.3\nn_modes = 200\n', 1)
    assert 'kind = "geometric"' in text
    proc, out = _cli(tmp_path, text)
    assert proc.returncode == 3, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert "within 3 nodes of the grid's bottom k = 0.3" in line
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed"
        t, ks = f["series/t"][()], f["series/kstar"][()]
    assert 20 < t[-1] < 100
    # what was written before the stop is the physics (k* t^(2/5) ~ 1.4-1.5), not an edge value
    assert np.all(np.abs(ks[t > 5] * t[t > 5] ** 0.4 - 1.45) < 0.1)


def test_unreachable_t_end_refused_before_any_work(tmp_path):
    text = CFG.format(dk=0.01, k_max=6.0, t_end=1e200) + "[remesh]\n"
    proc, out = _cli(tmp_path, text)
    assert proc.returncode == 2
    assert "t_end = 1e+200" in proc.stderr and "1e+110" in proc.stderr
    assert not out.exists()


def test_late_config_validated():
    from coarsen.config import ConfigError, load_config

    cfg = load_config("runs/paper_late.toml")
    assert cfg.time.t_end == 1e100 and cfg.remesh.kappa_top == 17.5
    p = R.params_from_config(cfg.remesh.table())
    assert p.bottom == "frozen"
    with pytest.raises((ValueError, ConfigError), match="frozen_tol"):
        R.RemeshParams(frozen_tol=0.5)
    with pytest.raises((ValueError, ConfigError), match="bottom"):
        R.RemeshParams(bottom="moving")


def test_migrated_old_band_state_gets_a_flat_model_at_rest():
    """A band state from a file made before the moving bottom (no deficit, no model): bound to
    its constraint it gets the deficit from its smom[0]; at its next remesh a flat model from its
    lowest nodes whose k -> 0 velocity is zero to rounding (a start at rest: the lowest nodes'
    velocity is the frozen correction ~ k^3, which a constant would turn into a drift growing
    like t: 1e-17 at t = 100 was an O(1) error by t = 1e18)."""
    st, rows, rem = run_band(small(bottom="fixed"), 50.0)
    from coarsen.remesh.target import rescaled_moments

    old = R.similarity_image(st, 1.0)
    s0 = old.share0
    old.smom = rescaled_moments(st.smom, st.mom_scale, 1.0, st.smom.size)  # as P^j, unscaled
    old.smom[0] = s0
    old.deficit, old.share0, old.res_t = math.nan, 0.0, math.nan
    c = Constraint()
    eff = R.EffectiveConstraint(c).bind(old)
    assert old.deficit == pytest.approx(1.0 - s0, rel=1e-12)
    assert eff.value(old.t) == pytest.approx(rem.constraint.bind(st).value(st.t), rel=1e-9)
    new, info = R.Remesher(small(), c).remesh(old, c)
    assert new.res_kind == 1
    assert abs(new.res_v0) * new.t < 1e-10 * abs(new.res_a0)
    assert abs(old.v[0]) > 1e3 * abs(new.res_v0)  # the lowest node itself moves
    assert new.res_a0 == pytest.approx(old.a[0], rel=1e-4)  # (times the remesh's scale onto (A2))


def test_continued_start_at_rest_has_frozen_modes_at_rest():
    """A band state continued from rest (initial.kind = "continue", velocity = "rest"; as the
    study continues the n = 3/2 run with n = 0): the frozen modes below the band are at rest
    exactly (V0 = 0, not the fit's 1e-6 of the constraint's rate correction), so at t = 1e30
    the band's lowest mode is still its start to 1e-3 and k* is inside the band (with a
    fitted V0 of 1e-22 the lowest modes drifted past the peak by t ~ 1e36)."""
    p = small()
    st, _, _ = run_band(p, 50.0)
    st.v[:] = 0.0  # problem.final_state with initial.velocity = "rest"
    c0 = Constraint()
    rem2 = R.Remesher(p, c0)
    rem2.start = ("continue", st)
    cont = rem2.initial_state(st.t)
    assert cont.res_kind == 1 and cont.res_v0 == 0.0
    end, rows, _ = run_band(p, 1e30, state=cont, rem=rem2)
    assert end.grid.k[0] < 1e-10
    assert end.res_v0 == 0.0
    # (the model's a0 carries the remeshes' scale corrections onto (A2), as the band does)
    assert abs(end.a[0] / end.res_a0 - 1) < 1e-3
    assert rows[-1]["kstar"] > 10 * end.grid.k[0]


def test_uniform_fixed_grid_taken_too_far_says_so_before_kstar_leaves_the_law(tmp_path):
    """coarsen.engine.resolution: a flat start on k <= 3 at dk = 0.04 breaks down without failing (k* off
    a dk = 0.0025 reference by > 1e-2 from t ~ 34); the run's warning (neighbour phase step at k*
    past 0.3 rad) comes before that, and the reference itself, over the same span, stays below
    the tolerance and is not warned."""
    from coarsen.config import parse_config
    from coarsen.io.runfile import read_series
    from coarsen.workflow.job import run_to_file
    from coarsen.engine.resolution import PHASE_TOL

    def run(dk, name):
        cfg = parse_config({"grid": {"kind": "uniform", "dk": dk, "k_max": 3.0},
                            "initial": {"kind": "uniform", "k_cut": 3.0},
                            "time": {"t_end": 100.0}, "output": {"per_decade": 40}})
        said = []
        run_to_file(cfg, tmp_path / name, progress=False, warn=said.append)
        return read_series(tmp_path / name), said

    coarse, said_coarse = run(0.04, "coarse.h5")
    fine, said_fine = run(0.0025, "fine.h5")
    assert said_fine == []
    from coarsen import open_run
    from coarsen.workflow.inspection import describe

    for name, over in (("coarse.h5", True), ("fine.h5", False)):  # the file says the same
        ph = open_run(tmp_path / name).kstar_phase_step
        assert (ph > PHASE_TOL) == over and f"phase step at k* {ph:.2f} rad" in describe(tmp_path / name)
    assert len(said_coarse) == 1 and f"passed {PHASE_TOL:g} rad at t = " in said_coarse[0]
    t_warn = float(said_coarse[0].split("rad at t = ")[1].split(" ")[0])
    t = coarse["t"]
    m = t > 1
    off = np.abs(coarse["kstar"][m] / fine["kstar"][m] - 1)
    assert np.allclose(t[m], fine["t"][m], rtol=1e-3)
    t_off = float(t[m][np.flatnonzero(off > 1e-2)[0]])
    assert t_warn < t_off < 100.0, (t_warn, t_off)
