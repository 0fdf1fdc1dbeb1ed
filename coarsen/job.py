"""One run from a config to a run file, with a progress bar: what ``coarsen run`` does.

Everything that can be checked is checked before the output file is created, so a bad input
writes nothing.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from coarsen import problem, runner
from coarsen.config import RunConfig
from coarsen.errors import ConfigError
from coarsen.io.runfile import RunFile, RunFileWriter
from coarsen.schedule import output_steps


class ProgressBar:
    """tqdm over steps, showing t and k*; silent when stderr is not a terminal."""

    def __init__(self, total_steps: int, enabled=None):
        disable = (not sys.stderr.isatty()) if enabled is None else not enabled
        self.bar = tqdm(total=int(total_steps), unit="step", unit_scale=True, disable=disable,
                        dynamic_ncols=True, smoothing=0.05)

    def __call__(self, state, row, nsteps):
        self.bar.update(nsteps)
        self.bar.set_postfix_str(f"t={row['t']:.4g} k*={row['kstar']:.4g} P={row['P']:.3g}",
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
    steps, spectra = output_steps(cfg.time.t0, cfg.time.t_end, state.h, o.first, o.per_decade,
                                  o.spectra_per_decade)
    bar = ProgressBar(steps[-1], progress)
    with RunFile(out, cfg.canonical_json(), cfg.hash()) as rf:
        try:
            runner.run(state, constraint, steps, spectra, handlers=[RunFileWriter(rf)], progress=bar)
        finally:
            bar.close()
    return state
