"""One run from a config to a run file, with a progress bar: what ``coarsen run`` does.

Everything that can be checked is checked before the output file is created, so a bad input
writes nothing.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from tqdm import tqdm

from coarsen import problem, runner
from coarsen.config import RunConfig
from coarsen.errors import ConfigError
from coarsen.io.runfile import RunFile, RunFileWriter
from coarsen.schedule import output_times


class ProgressBar:
    """tqdm over simulated time, showing t, k* and P; silent when stderr is not a terminal.

    Progress is measured in t on a fixed grid (cost per unit time is constant there) and in
    log10 t when remeshing (cost per decade is then about constant), so the ETA is honest.
    """

    def __init__(self, t0: float, t_end: float, log: bool = False, enabled=None,
                 t_first: float = 1e-2):
        disable = (not sys.stderr.isatty()) if enabled is None else not enabled
        self.log = log
        self.origin = math.log10(max(t0, t_first)) if log else t0
        total = (math.log10(t_end) - self.origin) if log else (t_end - t0)
        self.bar = tqdm(total=total, unit="decade" if log else "t", disable=disable,
                        dynamic_ncols=True, smoothing=0.05,
                        bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}")
        self.done = 0.0

    def __call__(self, state, row):
        t = row["t"]
        x = (math.log10(t) - self.origin) if self.log and t > 0 else (0.0 if self.log else t - self.origin)
        x = min(max(x, self.done), self.bar.total)
        self.bar.update(x - self.done)
        self.done = x
        self.bar.set_postfix_str(f"t={t:.4g} k*={row['kstar']:.4g} P={row['P']:.3g}",
                                 refresh=False)

    def close(self):
        self.bar.close()


def run_to_file(cfg: RunConfig, out, t_end: float | None = None, overwrite: bool = False,
                progress=None):
    """Integrate ``cfg`` (optionally to another t_end) and write the run file ``out``."""
    if t_end is not None:
        cfg = cfg.with_t_end(t_end)
    out = Path(out)
    if out.exists() and not overwrite:
        raise ConfigError(f"output file {out} exists (use --overwrite, or another --out)")
    if not out.parent.exists():
        raise ConfigError(f"output folder {out.parent} does not exist")
    try:
        state = problem.build_state(cfg)
    except ValueError as exc:
        raise ConfigError(f"config: {exc}") from None
    constraint = problem.build_constraint(cfg)
    o = cfg.output
    times, spectra = output_times(cfg.time.t0, cfg.time.t_end, o.first, o.per_decade,
                                  o.spectra_per_decade)
    bar = ProgressBar(cfg.time.t0, cfg.time.t_end, log=False, enabled=progress, t_first=o.first)
    with RunFile(out, cfg.canonical_json(), cfg.hash()) as rf:
        try:
            runner.run(state, constraint, times, spectra, handlers=[RunFileWriter(rf)], progress=bar)
        finally:
            bar.close()
    return state
