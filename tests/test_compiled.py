"""Kernels compiled once and loaded everywhere (``coarsen.kernels.compiled``): a process that
makes the kernels ready compiles nothing itself, whether numba's cache was there or not, and
two compilations from empty caches give the same code (the same run, bit for bit)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from coarsen.kernels import compiled

PROBE = """
import json
from coarsen.kernels import compiled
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
    assert np.array_equal(results[0], results[1])
    assert np.isfinite(results[0][:, 1:]).all()


def test_a_call_with_other_argument_types_is_refused_not_compiled():
    k = compiled.dispatcher("rattle.advance")
    compiled.ready(k)
    a = np.ones(4, dtype=np.float32)  # float32 arrays: not the signature the engine runs with
    out = np.zeros(8)
    try:
        k(a, a, a, a, a, a, 0.1, 0.0, 1, 1.0, 0.0, 0.0, out)
    except TypeError as err:
        assert "float32" in str(err)
    else:  # pragma: no cover
        raise AssertionError("compiled a new specialisation in the process")
    assert len(k.overloads) == 1


def test_only_entry_points_are_made_ready():
    for n in compiled.ENTRY_POINTS:
        assert compiled.name_of(compiled.dispatcher(n)) == n
    from coarsen.kernels import rattle
    with pytest.raises(ValueError, match="_multipliers"):
        compiled.ready(rattle._multipliers)  # a callee: compiled inside its entry points only
