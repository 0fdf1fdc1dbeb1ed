"""Kernels compiled once and loaded everywhere (``coarsen.engine.kernels.compiled``): a process that
makes the kernels ready compiles nothing itself, whether numba's cache was there or not, and
two compilations from empty caches give the same code (the same run, bit for bit)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from coarsen.engine.kernels import compiled

PROBE = """
import json
from coarsen.engine.kernels import compiled
names = {names!r}
compiled.ready(*[compiled.dispatcher(n) for n in names])
stats = {{}}
for n in names:
    s = compiled.dispatcher(n).stats
    stats[n] = [sum(s.cache_hits.values()), sum(s.cache_misses.values())]
print(json.dumps(stats))
"""


def probe(names, cache=None):
    env = dict(os.environ)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    proc = subprocess.run([sys.executable, "-c", PROBE.format(names=list(names))],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_process_loads_every_kernel_without_compiling():
    # With the default cache (warm or cold): whatever was missing is compiled by a child; the
    # process itself only loads (one cache hit, no miss, per entry point).
    stats = probe(compiled.ENTRY_POINTS)
    assert stats == {n: [1, 0] for n in compiled.ENTRY_POINTS}
    stats = probe(compiled.ENTRY_POINTS)  # and a second process does the same from the cache
    assert stats == {n: [1, 0] for n in compiled.ENTRY_POINTS}


RUN = """
import numpy as np, sys
import coarsen
cfg = coarsen.load_config({path!r}, **{{"time.t_end": 2.0, "grid.dk": 0.05}})
run = coarsen.run(cfg, remesh=False)
np.save(sys.argv[1], np.stack([run.series["kstar"].values, run.series["P"].values]))
"""


@pytest.mark.slow
def test_two_compilations_from_empty_caches_run_the_same_code(tmp_path):
    """The child compiles an entry point from source alone (callees are not cached), so the code
    does not depend on what a cache held before: two empty caches, the same bits."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    script = RUN.format(path=os.path.join(root, "runs", "quick.toml"))
    results = []
    for name in ("c1", "c2"):
        cache = tmp_path / name
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
        out = tmp_path / f"{name}.npy"
        proc = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True,
                              text=True, env=env)
        assert proc.returncode == 0, proc.stderr
        assert any(cache.rglob("*.nbc"))  # the child wrote the kernel into this cache
        results.append(np.load(out))
    assert np.array_equal(results[0], results[1], equal_nan=True)  # t0's k*: NaN (no peak)
    assert np.isfinite(results[0][:, 1:]).all()


ENGINE = """
import json, coarsen
from coarsen.engine.kernels import compiled
root = {root!r}
for path, over in ((root + "/runs/quick.toml", {{"time.t_end": 0.5, "grid.dk": 0.05}}),
                   (root + "/runs/paper_coarsening.toml", {{"time.t_end": 30.0}}),
                   (root + "/runs/random_phase.toml", {{"time.t_end": 30.0}})):
    coarsen.run(coarsen.load_config(path, **over))
used = {{n: [len(compiled.dispatcher(n).overloads), sum(compiled.dispatcher(n).stats.cache_misses.values())]
        for n in compiled.ENTRY_POINTS if compiled.dispatcher(n).overloads}}
print(json.dumps(used))
"""


def test_the_engines_calls_run_the_loaded_code():
    """A fixed-grid run (RATTLE), the paper band (trigonometric) and a RATTLE band, in one
    process: each kernel they used holds the one overload ready() loaded, with no compilation
    in the process (a call that did not match the loaded signature would have added one)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.run([sys.executable, "-c", ENGINE.format(root=root)], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    used = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(used) == {"rattle.advance", "coupled.advance_band_trig", "coupled.advance_band"}
    assert all(v == [1, 0] for v in used.values()), used


def test_only_entry_points_are_made_ready():
    for n in compiled.ENTRY_POINTS:
        assert compiled.name_of(compiled.dispatcher(n)) == n
    from coarsen.engine.kernels import rattle
    with pytest.raises(ValueError, match="_multipliers"):
        compiled.ready(rattle._multipliers)  # a callee: compiled inside its entry points only
