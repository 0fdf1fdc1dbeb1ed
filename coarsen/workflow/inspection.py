"""``coarsen inspect``: one screen on a run file, from its newest valid version."""

from __future__ import annotations

import json
import math
from pathlib import Path

from coarsen.errors import RunFileLocked
from coarsen.io import checkpoint as ckpt
from coarsen.io.lock import describe_holder, holder
from coarsen.io.runfile import SCHEMA, checkpoint_time, load_latest
from coarsen.remesh.check import OUTBAND_TOL, outband_indicator
from coarsen.engine.resolution import PHASE_TOL, largest_phase_step


def _phase_line(cfg: dict, s: dict) -> str:
    """The fixed grid's neighbour phase step at k* (coarsen.engine.resolution), largest so far."""
    from coarsen.config import parse_config

    ph = largest_phase_step(parse_config(cfg), s)  # cfg: migrated (describe)
    if not math.isfinite(ph):
        return "resolution no output yet"
    verdict = ("above the tolerance: the grid may no longer resolve the peak (k* errors > 1e-2 "
               "were measured from 0.43 on)" if ph > PHASE_TOL else "within the tolerance")
    return (f"resolution neighbour phase step at k* {ph:.2f} rad (largest; tolerance "
            f"{PHASE_TOL:g}): {verdict}")


def _kstar_text(s: dict, t: float) -> str:
    """k* and k* t^(2/5) of the last row, or why that row has no k* (``kstar_status``)."""
    from coarsen.engine.diagnostics import KSTAR_STATUS

    k = s["kstar"][-1]
    if math.isfinite(k):
        return f"k* = {k:.6g}, k* t^(2/5) = {k * t ** 0.4:.6g}"
    code = s.get("kstar_status", [math.nan])[-1]
    why = KSTAR_STATUS[int(code)] if math.isfinite(code) and 0 <= code < len(KSTAR_STATUS) else "not recorded"
    return f"k* undefined ({why}: the spectrum has no interior peak)"


def _estimate_line(rec, path) -> str:
    """The error estimate of a run that asks for one at its last output (absolute and
    relative), or that it is still to be made."""
    import numpy as np

    names = ", ".join(r["name"] for r in json.loads(rec.error_estimate)["refinements"])
    s = rec.series
    if "kstar_error" not in s:
        return (f"error est. pending (refinements {names}: 'coarsen resume {path}' runs them; "
                f"files in {Path(path).stem}.refined/)")
    t = np.asarray(s["t"])
    parts = []
    for q, label in (("kstar", "k*"), ("kstar_compensated", "k* t^(2/5)"), ("P_mean", "P_mean"),
                     ("kstar_robust", "robust k*")):
        err = np.asarray(s[f"{q}_error"])
        val = np.asarray(s["kstar"]) * t ** 0.4 if q == "kstar_compensated" else np.asarray(s[q])
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = abs(err[-1] / val[-1])
        parts.append(f"{label} +- {err[-1]:.2g} ({rel:.1e})")
    return (f"error est. (from {names}; *_error series) at t = {t[-1]:.6g}: "
            + ", ".join(parts))


def describe(path) -> str:
    path = Path(path)
    lines = []
    versions = []
    for p in (path, ckpt.prev_path(path), ckpt.tmp_path(path)):
        if p.exists():
            try:
                versions.append(f"{p.name}: checkpoint #{ckpt.verify(p)}, valid")
            except ckpt.CorruptFile as exc:
                versions.append(f"{p.name}: DAMAGED ({exc})")
            except RunFileLocked as exc:
                return str(exc)
    if not versions:
        return f"{path}: no such run file"
    try:
        rec, source, _ = load_latest(path)
    except ckpt.CorruptFile as exc:
        return "\n".join([f"{path}: no readable version", *versions, str(exc)])
    from coarsen.config import RemeshConfig, migrate_stored

    cfg = migrate_stored(json.loads(rec.config_json))
    g, t, c, o = cfg["grid"], cfg["time"], cfg["constraint"], cfg["output"]
    grid = (f"uniform dk = {g['dk']:g}, k_max = {g['k_max']:g}" if g["kind"] == "uniform" else
            f"geometric {g['n_modes']} modes on [{g['k_min']:g}, {g['k_max']:g}]")
    if cfg.get("remesh") and cfg["remesh"].get("enabled"):
        rm = {k: v for k, v in cfg["remesh"].items() if k != "enabled"
              and v != RemeshConfig.model_fields[k].default}
        grid = "remeshing band" + (f" ({', '.join(f'{k} = {v}' for k, v in rm.items())})" if rm else
                                   " (default parameters)") + f", starting from {grid}"
    lines.append(f"run file   {path}  (read from {source.name}; schema {rec.schema}"
                 + ("" if rec.schema == SCHEMA else f", rewritten as {SCHEMA} when resumed") + ")")
    lines.append(f"status     {rec.status}" + (f": {rec.message}" if rec.message else ""))
    lines.append(f"config     n = {c['n']:g}, initial {cfg['initial']['kind']} (k_cut = "
                 f"{cfg['initial']['k_cut']:g}, velocity {cfg['initial']['velocity']}), {grid}")
    lines.append(f"           t0 = {t['t0']:g} -> t_end = {t['t_end']:g}, h_omega = {t['h_omega']:g}, "
                 f"{o['per_decade']} outputs/decade; hash {rec.config_hash[:12]}")
    s = rec.series
    if s["t"]:
        tr = s["t"][-1]
        frac = (tr - t["t0"]) / (t["t_end"] - t["t0"])
        lines.append(f"progress   t = {tr:.6g} of {t['t_end']:g} ({100 * min(frac, 1):.1f}% of the "
                     f"time span), {len(s['t'])} outputs, {len(rec.spectra)} spectra, "
                     f"{int(s['step'][-1])} steps on the current grid of {int(s['n_modes'][-1])} modes")
        lines.append(f"last       {_kstar_text(s, tr)}, "
                     f"P = {s['P'][-1]:.6g}, P t^(4/5) = {s['P'][-1] * tr ** 0.8:.6g}")
        lines.append(f"residuals  constraint {max(s['constraint_residual']):.1e} (max), "
                     f"energy balance {s['energy_balance_residual'][-1]:.1e} (last)")
        if not (cfg.get("remesh") and cfg["remesh"].get("enabled")):
            lines.append(_phase_line(cfg, s))
    if rec.error_estimate:
        lines.append(_estimate_line(rec, path))
    if rec.remeshes:
        last = rec.remeshes[-1]
        lines.append(f"remeshes   {len(rec.remeshes)}, last at t = {last.get('t', float('nan')):.4g}"
                     + (f" (energy change {last['energy_change']:.1e})" if "energy_change" in last else ""))
        value, when = outband_indicator(rec.remeshes)
        if math.isfinite(value):
            verdict = ("above the tolerance: the out-band was not exact for this start, k* may be "
                       "off by about that much" if value > OUTBAND_TOL else "within the tolerance")
            lines.append(f"out-band   indicator {value:.1e} (max |projection|, at t = {when:.4g}; "
                         f"tolerance {OUTBAND_TOL:g}): {verdict}")
    ck = rec.checkpoint
    if ck is not None:
        tck = checkpoint_time(ck)
        lines.append(f"checkpoint #{rec.sequence} at t = {tck:.6g}, after {ck['wall_seconds']:.1f} s "
                     f"of compute; next output index {ck['next_output']}")
        if rec.status == "running" and tck > t["t0"]:
            rate = ck["wall_seconds"] / (tck - t["t0"])
            lines.append(f"estimate   {rate * (t['t_end'] - tck):.0f} s of compute left "
                         "(fixed-grid cost per unit time)")
        starts = ck.get("sessions") or []
        if len(starts) > 1:
            lines.append(f"sessions   {len(starts)} processes wrote this run; resumed at output "
                         + ", ".join(str(x) for x in starts[1:]))
    writer = _writer(path)
    if writer:
        lines.append(f"writer     {writer}")
    lines.append("versions   " + "; ".join(versions))
    finished = rec.status == "finished"
    lines.append("finished   " + ("yes" if finished else f"no (coarsen resume {path})"
                                  if rec.status == "running" else "no (failed)"))
    return "\n".join(lines)


def _writer(path) -> str | None:
    """Who the lock file names as writing the run now, if that can be true (reading the lock
    file takes no lock, so this never disturbs the writer)."""
    import os
    import socket

    info = holder(path)
    if not info:
        return None
    if info.get("host") == socket.gethostname():
        try:
            os.kill(int(info["pid"]), 0)
        except (OSError, ValueError, KeyError):
            return None  # a stale lock file left by a killed writer
        return describe_holder(info)
    return describe_holder(info) + " (on another host: if it still runs)"
