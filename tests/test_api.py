"""The public Python API and the self-describing run file: coarsen.run / open_run give what the
CLI writes; xarray opens every group with no options; schema-2 files (written by the previous
version, kept in tests/data) open, inspect and resume bit for bit; coarsen plot draws fixed-grid
and remeshed runs and refuses missing or damaged files in one line."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import coarsen
from coarsen.cli import main
from coarsen.io import checkpoint as ckpt
from coarsen.io.runfile import SERIES, read_series, read_spectra

DATA = Path(__file__).parent / "data"

FIXED = """
[grid]
kind = "uniform"
dk = 0.05
k_max = 6.0
[initial]
kind = "uniform"
k_cut = 6.0
velocity = "consistent"
[constraint]
n = 1.5
[time]
t0 = 0.1
t_end = 3.0
[output]
per_decade = 10
spectra_per_decade = 4
"""
REMESHED = (DATA / "schema2_remeshed_now.toml").read_text()  # schema2_remeshed.toml in this version's keys


def coarsen_cmd(*args, env=None):
    full_env = {k: v for k, v in os.environ.items() if k != ckpt.CRASH_HOOK_ENV}
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "coarsen", *args], capture_output=True,
                          text=True, env=full_env)


def roundoff_equal(x, y, rel=0.0):
    """Bit for bit (rel = 0), or equal to round-off: |x - y| <= rel (max |y| + 1); a NaN
    (k* of a row without a peak) equals a NaN."""
    x, y = np.asarray(x), np.asarray(y)
    if rel == 0.0:
        return np.array_equal(x, y, equal_nan=True)
    both_nan = np.isnan(x) & np.isnan(y)
    return x.shape == y.shape and bool(np.all((np.abs(x - y) <= rel * (np.nanmax(np.abs(y)) + 1.0))
                                              | both_nan))


def old_kstar_rows(a, b, n):
    """Rows i < n where ``b`` (this version) has no k* (kstar_status != 0, k* = NaN) and ``a``
    (a file of an earlier version, which stored the flat start's first node as k*) has one:
    the only rows where k* and kstar_robust of the two may differ."""
    sa, sb = read_series(a), read_series(b)
    undefined = np.flatnonzero(sb["kstar_status"][:n] != 0)
    assert np.all(np.isnan(sb["kstar"][undefined])) and np.all(np.isfinite(sa["kstar"][undefined]))
    return undefined


def assert_same_series_and_spectra(a, b, remesh=False, new_series=None, rel=0.0):
    """``new_series`` = {name: n}: a series that ``a`` (a file of an earlier version, resumed)
    lacked: NaN in its first n rows, ``b``'s values after them; then k* and kstar_robust of
    the rows of ``old_kstar_rows`` are not compared. ``rel`` > 0: equal to that round-off
    instead of bit for bit (``roundoff_equal``)."""
    sa, sb = read_series(a), read_series(b)
    assert sa.keys() == sb.keys()
    new_series = new_series or {}
    keep = np.ones(sa["t"].size, bool)
    if new_series:
        keep[old_kstar_rows(a, b, max(new_series.values()))] = False
    for name in sa:
        if name in new_series:
            n = new_series[name]
            assert np.all(np.isnan(sa[name][:n])) and roundoff_equal(sa[name][n:], sb[name][n:], rel), name
            continue
        if name in ("kstar", "kstar_robust"):
            assert roundoff_equal(sa[name][keep], sb[name][keep], rel), name
            continue
        assert roundoff_equal(sa[name], sb[name], rel), name
    pa, pb = read_spectra(a), read_spectra(b)
    assert len(pa) == len(pb)
    for x, y in zip(pa, pb):
        assert x["t"] == y["t"]
        for key in ("k", "a", "v"):
            assert roundoff_equal(x[key], y[key], rel), key
    if remesh:
        with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
            for key in fb["remesh"]:
                if key != "wall":
                    assert np.array_equal(fa["remesh"][key][()], fb["remesh"][key][()]), key


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory):
    """A fixed-grid (n = 3/2) and a remeshed (n = 0) run written by the CLI."""
    d = tmp_path_factory.mktemp("cli")
    out = {}
    for name, text in (("fixed", FIXED), ("remeshed", REMESHED)):
        cfg = d / f"{name}.toml"
        cfg.write_text(text)
        proc = coarsen_cmd("run", str(cfg), "--out", str(d / f"{name}.h5"))
        assert proc.returncode == 0, proc.stderr
        out[name] = (cfg, d / f"{name}.h5")
    return out


# -- the API round trip ------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["fixed", "remeshed"])
def test_api_run_equals_what_the_cli_writes(tmp_path, cli_runs, name):
    cfg_path, cli_file = cli_runs[name]
    out = tmp_path / "api.h5"
    run = coarsen.run(coarsen.load_config(cfg_path), out=out, progress=False)
    assert run.status == "finished" and run.path == out
    assert_same_series_and_spectra(out, cli_file, remesh=(name == "remeshed"))
    cli = coarsen.open_run(cli_file)
    xr.testing.assert_identical(run.series, cli.series)   # same values, same t, same labels
    assert len(run.spectra) == len(cli.spectra)
    for a, b in zip(run.spectra, cli.spectra):
        xr.testing.assert_identical(a, b)
    assert run.config.hash() == cli.config.hash() == coarsen.load_config(cfg_path).hash()
    # without out: a temporary file, the same Run
    mem = coarsen.run(cfg_path, progress=False)
    assert mem.path is None
    xr.testing.assert_identical(mem.series, cli.series)
    # the Run's series is what xarray reads from the file itself
    with xr.open_dataset(cli_file, group="series", engine="h5netcdf") as ds:
        xr.testing.assert_identical(ds.load(), cli.series)
    if name == "remeshed":
        assert cli.remeshes.sizes["t"] >= 5
        with xr.open_dataset(cli_file, group="remesh", engine="h5netcdf") as ds:
            xr.testing.assert_identical(ds.load(), cli.remeshes)
    else:
        assert cli.remeshes.sizes["t"] == 0


def test_xarray_opens_every_group_with_t_and_k_coordinates_units_and_long_names(cli_runs):
    _, f = cli_runs["remeshed"]
    with xr.open_dataset(f, group="series", engine="h5netcdf") as ds:
        assert "t" in ds.coords and ds["t"].dims == ("t",)
        for name in ("kstar", "P_mean"):
            assert name in ds.data_vars and ds[name].dims == ("t",)
        for name, var in ds.variables.items():
            assert var.attrs.get("units") and var.attrs.get("long_name"), name
        assert np.array_equal(ds["t"].values, read_series(f)["t"])
    with h5py.File(f, "r") as h:
        snaps = sorted(h["spectra"])
        assert h.attrs["schema"] == "coarsen-run/3"
        assert h.attrs["Conventions"].startswith("CF-") and "coarsen" in h.attrs["source"]
    for snap in snaps:
        with xr.open_dataset(f, group=f"spectra/{snap}", engine="h5netcdf") as ds:
            assert ds["a"].dims == ds["v"].dims == ("k",) and "k" in ds.coords
            assert all(v.attrs.get("units") and v.attrs.get("long_name") for v in ds.variables.values())
    tree = xr.open_datatree(f, engine="h5netcdf")  # the whole file, checkpoint included
    try:
        n_vars = 0
        for node in tree.subtree:
            for name, var in node.dataset.variables.items():
                if name in node.dataset.coords and name not in node.dataset.dims:
                    continue  # a coordinate inherited from a parent group
                assert var.attrs.get("long_name"), (node.path, name)
                n_vars += 1
        assert n_vars > 30
    finally:
        tree.close()


def test_the_checksum_covers_which_scale_a_variable_is_attached_to(cli_runs, tmp_path):
    """Two spectra on the same grid swap their k coordinates: every dataset and every attribute's
    repr stay the same (object references print alike), only the links change."""
    _, src = cli_runs["fixed"]
    f = tmp_path / "swapped.h5"
    shutil.copy(src, f)
    assert ckpt.verify(f) > 0
    with h5py.File(f, "r+") as h:
        g1, g2 = h["spectra/000001"], h["spectra/000002"]
        assert g1["k"].shape == g2["k"].shape
        g1["a"].dims[0].detach_scale(g1["k"])
        g2["a"].dims[0].detach_scale(g2["k"])
        g1["a"].dims[0].attach_scale(g2["k"])
        g2["a"].dims[0].attach_scale(g1["k"])
    with pytest.raises(ckpt.CorruptFile, match="checksum"):
        ckpt.verify(f)


def test_a_numerical_failure_raises_with_the_run_written_up_to_it(tmp_path):
    cfg = coarsen.load_config(DATA / "schema2_fixed.toml",
                              **{"time.h_omega": 1.99, "time.t_end": 30.0})  # unstable step
    out = tmp_path / "failed.h5"
    # (the energy balance, relative to max(E0, E), stays below its tolerance:
    # coarsen.engine.loop.ENERGY_TOLERANCE)
    with pytest.raises(coarsen.NumericalFailure, match="no real position multiplier") as err:
        coarsen.run(cfg, out=out, progress=False)
    run = err.value.run
    assert run.status == "failed" and run.message == str(err.value)
    assert 3 < run.series.sizes["t"] and run.t < 30.0
    xr.testing.assert_identical(run.series, coarsen.open_run(out).series)
    with pytest.raises(coarsen.NumericalFailure) as err:
        coarsen.run(cfg, progress=False)  # in memory: the same run, no file left behind
    assert err.value.run.path is None
    xr.testing.assert_identical(err.value.run.series, run.series)


# -- load_config -------------------------------------------------------------------------------

def test_load_config_overrides_as_in_sweeps_and_the_clis_errors(tmp_path, cli_runs):
    cfg_path, _ = cli_runs["fixed"]
    a = coarsen.load_config(cfg_path, **{"grid.dk": 0.02, "time.t_end": 5.0})
    b = coarsen.load_config(cfg_path, {"grid.dk": 0.02}, time={"t_end": 5.0})
    c = coarsen.load_config(a.model_dump(mode="json"))
    assert a.grid.dk == 0.02 and a.time.t_end == 5.0 and a.constraint.n == 1.5
    assert a.hash() == b.hash() == c.hash()
    assert coarsen.load_config(cfg_path, remesh={}).remeshing
    assert not coarsen.load_config(cfg_path, remesh={}, **{"remesh.enabled": False}).remeshing
    # the same one-line message as coarsen run for the same bad value
    bad = tmp_path / "bad.toml"
    bad.write_text(FIXED.replace("dk = 0.05", "dk = -0.05"))
    proc = coarsen_cmd("run", str(bad), "--out", str(tmp_path / "x.h5"))
    assert proc.returncode == 2
    with pytest.raises(coarsen.ConfigError) as err:
        coarsen.load_config(cfg_path, **{"grid.dk": -0.05})
    assert proc.stderr.strip() == f"coarsen: error: {err.value}"
    with pytest.raises(coarsen.ConfigError, match="unknown key 'grid.dkk'"):
        coarsen.load_config(cfg_path, **{"grid.dkk": 0.1})
    with pytest.raises(coarsen.ConfigError, match="'grid.dk.x' is not a config key"):
        coarsen.load_config(cfg_path, **{"grid.dk.x": 0.1})
    with pytest.raises(coarsen.ConfigError, match="--t-end"):
        coarsen.run(cfg_path, t_end=0.05)  # before t0 = 0.1: refused before any work


# -- the schema-2 fixtures ---------------------------------------------------------------------

def _fixture_roundoff() -> float:
    """1e-11 of a series' scale. The schema-2 fixtures' rows were computed by kernels compiled
    in the process that ran them (the versions before ``coarsen.engine.kernels.compiled``); this
    version runs numba's cached object code, which rounds the vectorised sums differently even
    under the libraries that wrote the fixtures (tests/data/schema2_machine.json), as the
    kernels' machine code also differs between numba versions (measured with fixtures of numba
    < 0.68 under numba 0.68.1: 1e-13 in P at the first output, 4.5e-12 by the end, 1e-15
    elsewhere). The resumed file's old rows stay bit for bit: they are read, not recomputed."""
    return 1e-11


ROUNDOFF = _fixture_roundoff()


@pytest.mark.parametrize("name", ["fixed", "remeshed"])
def test_schema2_file_opens_inspects_and_resumes_bit_for_bit(tmp_path, name):
    """tests/data/schema2_*.h5 were written by the previous version (schema coarsen-run/2, see
    make_schema2_fixtures.sh) and killed part-way. This version reads them, inspects them and
    resumes them; the resumed file is schema 3 and keeps the old rows bit for bit. The
    fixed-grid file resumes to the same series and spectra as an uninterrupted run of the same
    config by this version, to round-off (``ROUNDOFF``: the fixtures' kernels were compiled in
    the process). The remeshed one was made before the band's bottom
    followed the frozen modes and its target was carried as a deficit (a deliberate change of the numerics from the first remesh
    on): its rows equal this version's to the first remesh, and the resumed run (its band state
    converted, ``remesh.target.migrate``) agrees with this version's uninterrupted run to 1e-2
    in k* and 1e-1 in P_mean (measured 6.9e-3 and 5.3e-2; 2e-6 and 3.2e-5 before a held band
    top stopped re-tapering its window: this fixture's top stays at k_cut = 8 for its three
    remeshes, and the old file's band carries the taper of each, which this version's run no
    longer applies, ``remesher._tapered``)."""
    old = tmp_path / "old.h5"
    shutil.copy(DATA / f"schema2_{name}.h5", old)
    with h5py.File(old, "r") as h:
        assert h.attrs["schema"] == "coarsen-run/2" and h.attrs["status"] == "running"
        n_rows = h["checkpoint"].attrs["n_rows"]
        added = [name for name in SERIES if name not in h["series"]]  # series added since
    assert added == ["kstar_robust", "kstar_status"]
    run = coarsen.open_run(old)
    assert run.schema == "coarsen-run/2" and run.status == "running"
    # the stored config, migrated on read, is the old config in this version's keys
    now = DATA / (f"schema2_{name}_now.toml" if name == "remeshed" else f"schema2_{name}.toml")
    assert run.config.hash() == coarsen.load_config(now).hash()
    assert run.series["kstar"].attrs["units"] == "1" and "t" in run.series.coords
    res = CliRunner().invoke(main, ["inspect", str(old)])
    assert res.exit_code == 0 and "status     running" in res.output and "coarsen resume" in res.output
    assert "schema coarsen-run/2, rewritten as coarsen-run/3 when resumed" in res.output
    ref = coarsen.run(run.config, out=tmp_path / "ref.h5", progress=False)
    written = run.series.sizes["t"]
    assert written >= n_rows > 3
    same = written
    if name == "remeshed":  # up to the first remesh
        t_remesh = ref.remeshes["t"].values[0]
        same = int(np.searchsorted(run.series["t"].values, t_remesh, side="right"))
        assert 3 < same < written
    # the old file's rows are this version's first rows, but for k* of the flat start (t0)
    flat = old_kstar_rows(old, ref.path, same)
    assert flat.tolist() == [0]
    for var in run.series.data_vars:
        if var in added:  # read as NaN
            assert np.all(np.isnan(run.series[var].values)), var
            continue
        x, y = run.series[var].values[:same], ref.series[var].values[:same]
        if var in ("kstar", "kstar_robust"):
            x, y = x[1:], y[1:]
        assert roundoff_equal(x, y, ROUNDOFF), var
    before = read_series(old)
    proc = coarsen_cmd("resume", str(old))
    assert proc.returncode == 0, proc.stderr
    after = read_series(old)
    for var in before:  # the old rows, bit for bit
        assert np.array_equal(after[var][:n_rows], before[var][:n_rows], equal_nan=True), var
    if name == "fixed":
        assert_same_series_and_spectra(old, ref.path, new_series={v: n_rows for v in added}, rel=ROUNDOFF)
    else:
        sa, sb = read_series(old), read_series(ref.path)
        assert roundoff_equal(sa["t"], sb["t"], ROUNDOFF)  # step times: h follows the band
        for var, rtol in (("kstar", 1e-2), ("P_mean", 1e-1)):
            assert np.allclose(sa[var][1:], sb[var][1:], rtol=rtol, atol=0), var  # not the flat t0
    done = coarsen.open_run(old)
    assert done.schema == "coarsen-run/3" and done.status == "finished"
    with xr.open_dataset(old, group="series", engine="h5netcdf") as ds:
        assert "t" in ds.coords and ds["kstar"].attrs["long_name"]


def test_a_newer_schema_is_refused_in_one_line(tmp_path, cli_runs):
    _, src = cli_runs["fixed"]
    f = tmp_path / "future.h5"
    shutil.copy(src, f)
    with h5py.File(f, "r+") as h:
        h.attrs["schema"] = "coarsen-run/9"
        h.attrs["checksum"] = ckpt.digest(h)
    with pytest.raises(coarsen.RunFileError, match="coarsen-run/9"):
        coarsen.open_run(f)
    res = CliRunner().invoke(main, ["plot", str(f)])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1


# -- spectra on one grid -----------------------------------------------------------------------

def test_spectra_on_a_common_grid(cli_runs):
    fixed = coarsen.open_run(cli_runs["fixed"][1])
    on_k = fixed.spectra_on("k")  # one grid already: no interpolation
    for i, s in enumerate(fixed.spectra):
        assert np.array_equal(on_k.values[i], s["a"].values)
    assert np.array_equal(on_k["t"].values, [float(s["t"]) for s in fixed.spectra])
    rem = coarsen.open_run(cli_runs["remeshed"][1])
    s = rem.spectra[-1]
    kappa = s["k"].values * float(s["t"]) ** 0.4
    on_kappa = rem.spectra_on("kappa", points=kappa)
    assert np.allclose(on_kappa.values[-1], s["a"].values, rtol=1e-12, atol=0)
    first = rem.spectra[1]  # an earlier band, on another grid: NaN where it does not reach
    lo = first["k"].values[0] * float(first["t"]) ** 0.4
    row = on_kappa.values[1]
    assert np.all(np.isnan(row[kappa < lo * (1 - 1e-12)]))
    peak = rem.spectra_on("k_over_kstar", normalise=True)
    has = np.isfinite(peak["kstar"].values)
    assert not has[0] and np.all(np.isnan(peak.values[0]))  # the flat start: no k*, no k / k*
    assert np.all(has[1:])
    top = np.nanmax(np.abs(peak.values[1:]), axis=1)  # each peak is 1, to the interpolation onto
    assert np.all(top <= 1 + 1e-12) and np.all(top > 1 - 1e-3)  # the default 512 points


# -- coarsen plot ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["fixed", "remeshed"])
def test_plot_writes_the_pngs(tmp_path, cli_runs, name):
    import matplotlib.image as mpimg

    _, f = cli_runs[name]
    res = CliRunner().invoke(main, ["plot", str(f), "--out", str(tmp_path / "plots")])
    assert res.exit_code == 0, res.output
    for stem in ("kstar", "multiplier", "exponents", "spectra"):
        png = tmp_path / "plots" / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(png)
        assert img.shape[0] > 300 and img.shape[1] > 800
        assert img[..., :3].std() > 0.05  # something is drawn
    # what is drawn is the compensated series of the file, every row after the start (a run
    # this short has no late decades: coarsen.plots.time_axis), the flat start's row (k* = NaN)
    # left out
    run = coarsen.open_run(f)
    figs = run.plot()
    s = read_series(f)
    t0 = run.config.time.t0
    assert s["kstar_status"][0] == 1 and np.isnan(s["kstar"][0])
    line = figs["kstar"].axes[0].lines[0]
    p = s["t"] > t0  # after the start
    assert np.array_equal(line.get_xdata(), s["t"][p])
    assert np.allclose(line.get_ydata(), s["kstar"][p] * s["t"][p] ** 0.4, rtol=1e-15, atol=0)
    t = s["t"]
    t_mid = np.concatenate((t[:1], 0.5 * (t[:-1] + t[1:])))
    mline = figs["multiplier"].axes[0].lines[0]
    q = t_mid > t0
    assert np.allclose(mline.get_ydata(), -s["P_mean"][q] * t_mid[q] ** 0.8, rtol=1e-15, atol=0)
    for fig in figs.values():  # each says what it shows
        assert fig.get_suptitle() and len(fig.get_supxlabel()) > 100


@pytest.mark.parametrize("damage", ["missing", "garbage", "truncated"])
def test_plot_of_a_missing_or_damaged_file_is_one_line_exit_2(tmp_path, cli_runs, damage):
    f = tmp_path / "run.h5"
    if damage == "garbage":
        f.write_bytes(b"not an HDF5 file\n" * 100)
    elif damage == "truncated":
        data = cli_runs["fixed"][1].read_bytes()
        f.write_bytes(data[: len(data) // 2])
    proc = coarsen_cmd("plot", str(f), "--out", str(tmp_path / "plots"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert str(f) in lines[0]
    assert not (tmp_path / "plots").exists()


# -- reading while a run writes ----------------------------------------------------------------

def test_open_run_while_another_process_writes_the_file(tmp_path):
    """A reader polling a file another process is writing always opens it, always sees the
    newest version and a consistent one (the first rows of what the writer ends with). The
    run is far longer than the test: the writer is stopped (SIGTERM) once it has been read
    running at three different sizes, so the test does not depend on the machine's speed."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(FIXED.replace("dk = 0.05", "dk = 0.01").replace("k_max = 6.0", "k_max = 15.0")
                   .replace("k_cut = 6.0", "k_cut = 15.0").replace("t_end = 3.0", "t_end = 1e4"))
    out = tmp_path / "live.h5"
    proc = subprocess.Popen([sys.executable, "-m", "coarsen", "run", str(cfg), "--out", str(out),
                             "--checkpoint-every", "0.02"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    seen = []
    deadline = time.monotonic() + 120
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if out.exists():
                run = coarsen.open_run(out)  # must never fail, whatever the writer is doing
                seen.append((run.status, run.series.sizes["t"], run.series))
                if len({n for status, n, _ in seen if status == "running"}) >= 3:
                    proc.send_signal(signal.SIGTERM)  # a stop: the writer checkpoints and exits
                    break
            time.sleep(0.01)
    finally:
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert proc.returncode == 128 + signal.SIGTERM, err
    final = coarsen.open_run(out)
    assert final.status == "running" and final.t < 1e4
    running = [s for s in seen if s[0] == "running"]
    assert len({n for _, n, _ in running}) >= 3, "the writer was not read at three sizes"
    sizes = [s[1] for s in seen]
    assert sizes == sorted(sizes)  # each read is the newest version, never an older one
    for _, n, series in running:  # and a consistent one: the final run's first rows
        for var in ("t", "kstar", "P_mean"):
            assert np.array_equal(series[var].values, final.series[var].values[:n], equal_nan=True)


# -- predict -----------------------------------------------------------------------------------

def test_predict_tables_and_bad_input():
    with pytest.raises(coarsen.ConfigError, match="h = 450"):
        coarsen.predict(h=450)  # a unit slip, refused before any work
    with pytest.raises(coarsen.ConfigError, match="t0 = -1"):
        coarsen.predict(t0=-1)


# -- the tour ----------------------------------------------------------------------------------

@pytest.mark.slow
def test_the_tour_runs_and_reports_what_the_file_holds(tmp_path):
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, str(root / "analysis" / "examples" / "tour.py"), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    run = coarsen.open_run(tmp_path / "paper.h5")
    assert run.finished and run.t >= 1e10 * (1 - 1e-3) and run.remeshes.sizes["t"] > 10
    comp = run.compensated()
    last = comp.sel(t=1e10, method="nearest")
    assert f"k* t^(2/5) = {float(last.kstar_compensated):.5f}" in proc.stdout
    for stem in ("kstar", "multiplier", "exponents", "spectra"):
        assert (tmp_path / "plots" / f"{stem}.png").stat().st_size > 10_000
    assert "similarity, alpha = 1.40" in proc.stdout and "wavelength_mm" in proc.stdout
