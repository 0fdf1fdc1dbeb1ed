"""Start-up benchmark: wall and CPU seconds of the commands a user runs, cold and warm;
writes docs/results/startup.md (the table the performance page includes).

    python analysis/benchmarks/bench_startup.py [--repeats 3] [--base CHECKOUT] [--out docs/results/startup.md]

Cases (each a fresh process, as a user runs it):

* ``run paper``      ``coarsen run runs/paper_coarsening.toml`` (the README's main job, to 1e10)
* ``run late``       ``coarsen run runs/paper_late.toml`` (to 1e100)
* ``plot``           ``coarsen plot`` of the paper run's file
* ``api 1e4``        ``coarsen.run(load_config("runs/paper_coarsening.toml", **{"time.t_end": 1e4}))``
  from a fresh interpreter (imports included), and ``api 1e4 call``, the same call timed
  inside an interpreter that has made one short run already (what a notebook cell pays)
* ``run quick``      ``coarsen run runs/quick.toml`` (a fixed grid to t = 10)
* ``similarity``     ``coarsen similarity --alpha 1.4``

*cold* is the first run after an install: an empty numba cache (``NUMBA_CACHE_DIR`` set to a new
folder), so the kernels are compiled once; *warm* is every later run. Each checkout's package is
byte-compiled first (``python -m compileall``), as an install does: a process that finds no
``.pyc`` (and may not write one, ``PYTHONDONTWRITEBYTECODE``) compiles every module it imports
from source, ~0.2 s a process, which no installed copy pays. CPU is user + system time
of the process and its children (the child that compiles the kernels on a cold start included).
With ``--base`` the same cases run on another checkout (``PYTHONPATH``) in turn with this one,
case by case, and the table gives the ratio this / base of each pair's medians. The machine is
shared: quote medians and ratios. The table is written as markdown to ``--out``.

After the table, ``late_split``: where the warm late run's time goes (this checkout only), from
the same command run with its parts clocked: the kernel calls, loading the cached kernels, the
remeshes, the per-output diagnostics, the checkpoint writes, the imports and the rest. The
kernel's share is the floor that start-up work cannot lower.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

API = ("import coarsen; coarsen.run(coarsen.load_config({cfg!r}, **{{'time.t_end': 1e4}}))")
API_CALL = ("import time, resource, coarsen\n"
            "cfg = coarsen.load_config({cfg!r}, **{{'time.t_end': 1e4}})\n"
            "coarsen.run(cfg.with_t_end(1.0))\n"  # a first call pays the imports
            "r0 = resource.getrusage(resource.RUSAGE_SELF); t0 = time.perf_counter()\n"
            "coarsen.run(cfg)\n"
            "r1 = resource.getrusage(resource.RUSAGE_SELF)\n"
            "print(time.perf_counter() - t0, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)")


def cases(work: Path, root: Path = ROOT) -> dict[str, list[str]]:
    """The commands, with the configs of the checkout ``root`` (each version reads its own)."""
    py = sys.executable
    paper = str(root / "runs" / "paper_coarsening.toml")
    return {
        "run paper": [py, "-m", "coarsen", "run", paper, "--out", str(work / "paper.h5"),
                      "--overwrite"],
        "run late": [py, "-m", "coarsen", "run", str(root / "runs" / "paper_late.toml"), "--out",
                     str(work / "late.h5"), "--overwrite"],
        "plot": [py, "-m", "coarsen", "plot", str(work / "paper.h5"), "--out", str(work / "plots")],
        "api 1e4": [py, "-c", API.format(cfg=paper)],
        "api 1e4 call": [py, "-c", API_CALL.format(cfg=paper)],
        "run quick": [py, "-m", "coarsen", "run", str(root / "runs" / "quick.toml"), "--out",
                      str(work / "quick.h5"), "--overwrite"],
        "similarity": [py, "-m", "coarsen", "similarity", "--alpha", "1.4"],
    }


INSIDE = {"api 1e4 call"}
"""Cases that time themselves (wall and CPU printed on their last line), not the process."""


def timed(cmd: list[str], env: dict, inside: bool = False, cwd=None) -> tuple[float, float]:
    """(wall, CPU) seconds of one command: CPU from the kernel's accounting of the children;
    ``inside``: the two numbers the command printed last (it timed itself)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {proc.stderr.strip().splitlines()[-1:]}")
    if inside:
        wall, cpu = (float(x) for x in proc.stdout.strip().splitlines()[-1].split())
        return wall, cpu
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def measure(checkouts: dict[str, Path], repeats: int, work: Path) -> dict:
    """{(checkout, case, cold|warm): [(wall, cpu), ...]}, the checkouts interleaved per case."""
    results: dict = {}
    for label, root in checkouts.items():  # the plot reads the paper file of its own checkout
        (work / label).mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(root / "coarsen")],
                       check=True, stdout=subprocess.DEVNULL)
    for rep in range(repeats):
        for case in cases(work):
            for label, root in checkouts.items():
                # run in the checkout (python -m puts the working folder first on sys.path)
                env = dict(os.environ, PYTHONPATH=str(root))
                cmd = cases(work / label, root)[case]
                if case not in ("plot", "similarity"):  # no kernels to compile
                    cold = Path(tempfile.mkdtemp(prefix="numba-cold-", dir=work))
                    results.setdefault((label, case, "cold"), []).append(
                        timed(cmd, dict(env, NUMBA_CACHE_DIR=str(cold)), case in INSIDE, root))
                warm_env = dict(env, NUMBA_CACHE_DIR=str(work / label / "numba-warm"))
                if rep == 0:  # fill the warm cache with this case's kernels (not counted)
                    timed(cmd, warm_env, case in INSIDE, root)
                results.setdefault((label, case, "warm"), []).append(
                    timed(cmd, warm_env, case in INSIDE, root))
                print(f"# {rep + 1}/{repeats} {label} {case}", file=sys.stderr, flush=True)
    return results


def table(results: dict, labels: list[str]) -> str:
    lines = ["| case | start | " + " | ".join(f"{lb} wall s | {lb} CPU s" for lb in labels)
             + (" | wall ratio | CPU ratio |" if len(labels) == 2 else " |"),
             "|---|---|" + "---|---|" * len(labels) + ("---|---|" if len(labels) == 2 else "")]
    keys = sorted({(c, s) for (_, c, s) in results}, key=lambda k: (list(cases(Path("."))).index(k[0]), k[1]))
    for case, start in keys:
        med = {}
        row = f"| {case} | {start} |"
        for lb in labels:
            runs = results.get((lb, case, start), [])
            w = statistics.median(r[0] for r in runs)
            c = statistics.median(r[1] for r in runs)
            med[lb] = (w, c)
            row += f" {w:.2f} [{min(r[0] for r in runs):.2f}-{max(r[0] for r in runs):.2f}] | {c:.2f} |"
        if len(labels) == 2:
            a, b = med[labels[0]], med[labels[1]]
            row += f" {a[0] / b[0]:.2f} | {a[1] / b[1]:.2f} |"
        lines.append(row)
    return "\n".join(lines)


SPLIT = r"""
import json, sys, time
t_start = time.perf_counter()
import coarsen.cli as cli
import coarsen.engine.kernels.coupled as coupled
from coarsen.engine import loop
from coarsen.io.recorder import RunRecorder
from coarsen.remesh.band_stepper import BandStepper
from coarsen.remesh.remesher import Remesher
t_imported = time.perf_counter()
spent = {}

def clocked(key, f):
    def g(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            spent[key] = spent.get(key, 0.0) + time.perf_counter() - t
    return g

class Kernel:  # the dispatcher's attributes stay reachable (compiled.ready reads them)
    def __init__(self, f):
        self.f, self.call = f, clocked("kernel", f)
    def __call__(self, *a):
        return self.call(*a)
    def __getattr__(self, name):
        return getattr(self.f, name)

first = {}
init = BandStepper.__init__
def first_init(self, *a, **k):  # the run's first stepper (before any remesh) loads the kernels
    t = time.perf_counter()
    init(self, *a, **k)
    if "load" not in first:
        first["load"] = time.perf_counter() - t
BandStepper.__init__ = first_init
coupled.advance_band_trig = Kernel(coupled.advance_band_trig)
loop.diagnose = clocked("diagnostics per output", loop.diagnose)
Remesher.remesh = clocked("remesh", Remesher.remesh)
RunRecorder.checkpoint = clocked("checkpoint writes", RunRecorder.checkpoint)
sys.argv = ["bench"] + sys.argv[1:]  # not "coarsen": the command returns here
t0 = time.perf_counter()
try:
    cli.main()
except SystemExit as exc:
    assert not exc.code, exc.code
spent["loading the kernels"] = first.get("load", 0.0)
spent["imports"] = t_imported - t_start
spent["run"] = time.perf_counter() - t0
print(json.dumps(spent))
"""
"""A child that runs ``coarsen run`` with the time of its parts clocked (wrappers, ~1 us a
call): the kernel calls, the first stepper (which loads the cached kernels), the remeshes, the
per-output diagnostics, the checkpoint writes and the imports before the command."""


def late_split(work: Path, repeats: int) -> str:
    """Where the warm late run's time goes (this checkout): a table of the parts of
    ``SPLIT``'s clock, median over ``repeats`` runs, with the process's wall time."""
    cmd = cases(work)["run late"]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "this" / "numba-warm"))
    rows = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", SPLIT, *cmd[3:]], env=env, cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"the late split failed: {proc.stderr.strip().splitlines()[-1:]}")
        rows.append(dict(json.loads(proc.stdout.strip().splitlines()[-1]), process=wall))
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    parts = ["kernel", "loading the kernels", "remesh", "diagnostics per output",
             "checkpoint writes"]
    med["the rest of the run (loop, outputs, set-up)"] = med["run"] - sum(med[k] for k in parts)
    med["start and exit of the process"] = med["process"] - med["run"] - med["imports"]
    order = parts + ["the rest of the run (loop, outputs, set-up)", "imports",
                     "start and exit of the process"]
    lines = ["| part of `run late` (warm, this checkout) | wall s | share |", "|---|---|---|"]
    lines += [f"| {k} | {med[k]:.2f} | {med[k] / med['process']:.0%} |" for k in order]
    lines.append(f"| the process | {med['process']:.2f} | 100% |")
    lines.append(f"\nThe process takes {med['process'] / med['kernel']:.2f} times its kernel's time "
                 f"({med['process'] - med['kernel']:.2f} s beyond it).")
    return "\n".join(lines)


def commit(root: Path, results: Path | None = None) -> str:
    """The checkout's commit (short hash, ``+changes`` if its tracked files differ from it,
    the ``results`` file this script rewrites not counted)."""
    def git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                              text=True).stdout
    head = git("rev-parse", "--short", "HEAD").strip() or "unknown"
    changed = git("status", "--porcelain", "--untracked-files=no").splitlines()
    if results is not None:
        mine = Path(results).resolve()
        changed = [ln for ln in changed if (root / ln[3:]).resolve() != mine]
    return head + ("+changes" if changed else "")


def machine_speed(repeats: int = 3) -> float:
    """CPU seconds of a fixed pure-Python loop (best of ``repeats``): the machine's speed at the
    time, printed beside the table. A shared virtual machine's single-core speed drifts (by up
    to 2x within one session, seen here), so absolute times of two sessions compare only
    through this number; the this/base ratios, measured interleaved, do not need it."""
    best = math.inf
    for _ in range(repeats):
        t = time.process_time()
        s = 0
        for i in range(3_000_000):
            s += i * i
        best = min(best, time.process_time() - t)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--base", type=Path, default=None, help="another checkout to compare with")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "startup.md",
                    help="write the table (markdown) here")
    args = ap.parse_args(argv)
    checkouts = {"this": ROOT}
    if args.base is not None:
        checkouts["base"] = args.base.resolve()
    load0 = os.getloadavg()[0]
    speed0 = machine_speed()
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as d:
        results = measure(checkouts, args.repeats, Path(d))
        split = late_split(Path(d), args.repeats)
    speed1 = machine_speed()
    text = (f"**Regenerate:** `python analysis/benchmarks/bench_startup.py --repeats {args.repeats}"
            + (" --base BASE" if args.base else "") + "` (this script writes this file)\n\n"
            f"Measured {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load average "
            f"{load0:.2f} before and {os.getloadavg()[0]:.2f} after; medians over "
            f"{args.repeats} rounds, [min-max] of the wall time; cold = an empty numba cache "
            "(the first run after an install), warm = every later run. The machine's speed: "
            f"a fixed pure-Python loop (`machine_speed`) took {speed0:.3f} CPU-s before and "
            f"{speed1:.3f} after (compare absolute times of two pages through it; the ratios "
            "are interleaved and need no such correction). "
            + ", ".join(f"{lb} = commit {commit(root, args.out)}" for lb, root in checkouts.items())
            + ".\n\n"
            + table(results, list(checkouts))
            + "\n\nWhere the warm late run's time goes (`late_split`: the same command with its "
            "parts clocked; medians over the rounds; the rest is everything not clocked):\n\n"
            + split)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
