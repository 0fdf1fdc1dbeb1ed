"""Make a run file self-describing in the netCDF-4 way: dimension scales, units and long names.

What: ``runfile._fill`` labels each dataset as it writes it (``coordinate``, ``variable``,
``state_array``), so each group is a netCDF-4 group that xarray (``engine="h5netcdf"``) and
the netCDF-C library open without options:

    /series               coordinate t; every series a variable along t
    /spectra/NNNNNN       coordinate k; a and v along k (t, P, kstar stay group attributes)
    /remesh               coordinate t (the remesh times); every column along t
    /checkpoint           coordinate k (the grid); w, state/a and state/v along k; every other
                          array of the state gets a dimension of its own, ``<name>_n``
    every variable        ``units`` and ``long_name``

A netCDF-4 dimension is an HDF5 dimension scale; a coordinate variable is a scale with the
dimension's name; a dimension without a coordinate is a scale whose NAME attribute starts with
``NOT_A_VARIABLE`` (the netCDF-C convention, which h5netcdf also follows). Scales are linked to
their variables by object references (``DIMENSION_LIST`` / ``REFERENCE_LIST``): the digest of
``io.checkpoint`` hashes those by the name of the object they point to.

Why here: the layout of the data (``runfile``) and its description for other tools are two
jobs; a new series or remesh column needs only a line in ``VARIABLES`` (a name missing there
still gets ``units = "1"`` and a long name made from its name, so nothing breaks).

Every quantity of the model is dimensionless (the scaled variables of docs/model.md part A),
so ``units`` is ``"1"`` (the UDUNITS spelling of a pure number) unless it counts something.
"""

from __future__ import annotations

import h5py
import numpy as np

from coarsen.engine.diagnostics import EDGE_NODES, KSTAR_STATUS

CONVENTIONS = "CF-1.10"
TITLE = "coarsen run: wrinkle-mode dynamics of a floating elastic sheet after impact"
MODEL = ("d^2 a_k/dt^2 = -k (k^4 + P k^2) a_k with sum_j w_j k_j^2 a_j^2 = C(t) = c0 t^n "
         "(docs/model.md part A, one-sided sums over k > 0)")
REFERENCES = ("O'Kiely, Box, Kodio, Whiteley & Vella, \"Impact on floating thin elastic sheets: "
              "a mathematical model\"")
NOT_A_VARIABLE = "This is a netCDF dimension but not a netCDF variable."

DIMENSIONLESS = "1"
COUNT = "1"

VARIABLES: dict[str, dict[str, dict]] = {
    "series": {
        "t": {"long_name": "time t (scaled)"},
        "P": {"long_name": "multiplier P at the output time (scaled hoop stress, P < 0 is "
                           "compression); carries the stiff modes' oscillation, use P_mean"},
        "P_mean": {"long_name": "time average of P over the interval since the previous output",
                   "cell_methods": "t: mean",
                   "comment": "the average over (t_prev, t]; it is P at the interval midpoint "
                              "(t_prev + t)/2 to second order, so compensate with that time"},
        "P_integral": {"long_name": "integral of P dt from t0 to t"},
        "kstar": {"long_name": "dominant wavenumber k* = argmax_k |a_k| (parabola-refined)"},
        "kstar_status": {
            "long_name": "why k* is or is not defined at this row (k* = NaN unless 0)",
            "flag_values": np.arange(len(KSTAR_STATUS), dtype="f8"),
            "flag_meanings": " ".join(KSTAR_STATUS),
            "comment": "interior_peak: the largest |a_k| is a strict peak inside the grid; "
                       "flat_maximum: it is shared with a neighbour (a flat start: no peak); "
                       "peak_at_bottom_edge / peak_at_top_edge: a strict peak within "
                       f"{EDGE_NODES} nodes of the grid's end. NaN: not recorded (a file "
                       "written before this series existed)"},
        "kstar_robust": {"long_name": "robust dominant wavenumber: k* made continuous where two "
                                      "lobes of |a_k| trade places (coarsen.engine.wavenumber)"},
        "energy": {"long_name": "energy E = sum w [(da/dt)^2/(2k) + k^4 a^2/2]"},
        "energy_balance_residual": {
            "long_name": "relative energy-balance residual (E - E0 + int (P/2) dC/dt dt) / E0"},
        "constraint_residual": {"long_name": "relative constraint residual |sum w k^2 a^2 - C| / C"},
        "constraint_rate_residual": {
            "long_name": "relative residual of the constraint's rate |sum w k^2 a da/dt - C'/2| / "
                         "sum w k^2 |a da/dt|"},
        "n_modes": {"long_name": "number of modes on the grid", "units": COUNT},
        "step": {"long_name": "steps taken on the current grid", "units": COUNT},
        "kstar_error": {"long_name": "error estimate of k*: sum over the refined runs of |k*_r - k*| "
                                     "/ (1 - 2^-order) (coarsen.workflow.error_estimate)"},
        "kstar_compensated_error": {
            "long_name": "error estimate of k* t^(2/5): sum over the refined runs of "
                         "|k*_r - k*| t^(2/5) / (1 - 2^-order) (coarsen.workflow.error_estimate)"},
        "P_mean_error": {"long_name": "error estimate of P_mean: sum over the refined runs of "
                                      "|P_mean_r - P_mean| / (1 - 2^-order) "
                                      "(coarsen.workflow.error_estimate)"},
        "kstar_robust_error": {"long_name": "error estimate of the robust k*: sum over the refined "
                                            "runs of |k_r,r - k_r| / (1 - 2^-order) "
                                            "(coarsen.workflow.error_estimate)"},
    },
    "spectrum": {
        "k": {"long_name": "wavenumber k"},
        "a": {"long_name": "mode amplitude a_k"},
        "v": {"long_name": "mode velocity da_k/dt"},
    },
    "remesh": {
        "t": {"long_name": "time of the remesh"},
        "kstar": {"long_name": "dominant wavenumber k* before the remesh"},
        "K": {"long_name": "band top K after the remesh"},
        "n_modes": {"long_name": "modes on the new band", "units": COUNT},
        "h": {"long_name": "time step on the new band"},
        "share_out": {"long_name": "out-band share of the constraint, relative to C"},
        "energy_before": {"long_name": "total energy (band and out-band) before the remesh"},
        "energy_after": {"long_name": "total energy (band and out-band) after the remesh"},
        "energy_change": {"long_name": "energy change of the remesh relative to E0"},
        "constraint_residual": {"long_name": "relative constraint residual after the remesh"},
        "rate_residual": {"long_name": "relative residual of the constraint's rate after the remesh"},
        "wall": {"long_name": "wall time of the remesh", "units": "s"},
        "moved": {"long_name": "share of the constraint moved out of the band, relative to C"},
        "moved_mean_minus_inst": {
            "long_name": "phase-averaged minus instantaneous share moved out, relative to C"},
        "scale_minus_1": {"long_name": "rescaling of the transferred band minus 1"},
        "projection": {"long_name": "relative size of the velocity re-projection"},
    },
    "checkpoint": {
        "k": {"long_name": "wavenumber k of the checkpoint's grid"},
        "w": {"long_name": "quadrature weight w of the checkpoint's grid"},
        "a": {"long_name": "mode amplitude a_k of the state to resume from"},
        "v": {"long_name": "mode velocity da_k/dt of the state to resume from"},
        "extra_stretch": {"long_name": "a stretch of steps stopped between two kernel calls: "
                                       "its end step, steps done, integrals at its start"},
        "extra_carry": {"long_name": "the kernel loop's variables handed to its next call"},
        "extra_carry_a": {"long_name": "mode amplitudes before the last stage's update"},
        "extra_carry_v": {"long_name": "mode velocities before the last stage's update"},
        "extra_last_output": {"long_name": "t and int P dt at the last output (for P_mean)"},
    },
}
"""units and long_name (and any other attribute) per variable, by the kind of group it is in.
Units default to ``"1"``."""

MODE_FIELDS = ("a", "v")
"""Arrays of a checkpointed state that live on its grid (dimension k)."""


def attributes(kind: str, name: str) -> dict:
    """The attributes of variable ``name`` in a group of ``kind`` ("series", "spectrum",
    "remesh", "checkpoint"); a name not in ``VARIABLES`` gets ``units = "1"`` and a long name
    made from the name."""
    attrs = dict(VARIABLES.get(kind, {}).get(name, {}))
    attrs.setdefault("long_name", name.replace("_", " ") if kind != "checkpoint"
                     else f"checkpoint state field {name}")
    attrs.setdefault("units", DIMENSIONLESS)
    return attrs


def global_attributes(version: str) -> dict[str, str]:
    """Root attributes that name the model, the package and the conventions."""
    return {"Conventions": CONVENTIONS, "title": TITLE, "model": MODEL,
            "source": f"coarsen {version}", "references": REFERENCES,
            "comment": "all quantities are dimensionless (scaled as in docs/model.md)"}


def describe_file(f: h5py.File, version: str) -> None:
    """The root attributes that name the model, the package and the conventions."""
    for key, val in global_attributes(version).items():
        f.attrs[key] = val


def _describe(ds: h5py.Dataset, kind: str, name: str) -> None:
    attrs = ds.attrs
    for key, val in attributes(kind, name).items():
        attrs[key] = val


def coordinate(ds: h5py.Dataset, kind: str, name: str) -> h5py.Dataset:
    """Make the 1-D dataset ``ds`` the coordinate variable of the dimension ``name`` (its own
    name in its group), with its units and long name; returns it, to attach variables to."""
    ds.make_scale(name)
    _describe(ds, kind, name)
    return ds


def variable(ds: h5py.Dataset, kind: str, name: str, *scales: h5py.Dataset | None) -> None:
    """Label ``ds`` (called ``name`` in its group) and attach one coordinate per axis."""
    for axis, scale in enumerate(scales):
        if scale is not None and ds.shape[axis] == scale.shape[0]:
            ds.dims[axis].attach_scale(scale)
    _describe(ds, kind, name)


def _pure_dimension(group: h5py.Group, name: str, size: int) -> h5py.Dataset:
    """A netCDF dimension without a coordinate variable (no data is stored for it)."""
    dim = group.create_dataset(name, shape=(size,), dtype="f4")
    dim.make_scale(f"{NOT_A_VARIABLE}{size:10d}")
    return dim


def state_array(ds: h5py.Dataset, dims_group: h5py.Group, label: str, k: h5py.Dataset) -> None:
    """An array of a checkpointed state: a mode array (``MODE_FIELDS``) lies along the grid k;
    any other gets a dimension of its own per axis, ``<label>_n`` (``_n0``, ``_n1``, ... for
    more than one axis), made in ``dims_group`` (the checkpoint group, which readers of the
    state never list)."""
    _describe(ds, "checkpoint", label)
    if ds.ndim == 0:
        return
    if label in MODE_FIELDS and ds.shape == k.shape:
        ds.dims[0].attach_scale(k)
        return
    for axis, size in enumerate(ds.shape):
        suffix = "_n" if ds.ndim == 1 else f"_n{axis}"
        ds.dims[axis].attach_scale(_pure_dimension(dims_group, f"{label}{suffix}", size))


def is_dimension_only(ds) -> bool:
    """True for a netCDF dimension without a coordinate variable (holds no data)."""
    name = ds.attrs.get("NAME", b"")
    if isinstance(name, bytes):
        name = name.decode(errors="replace")
    return isinstance(name, str) and name.startswith(NOT_A_VARIABLE)


__all__ = ["VARIABLES", "attributes", "global_attributes", "describe_file", "coordinate",
           "variable", "state_array", "is_dimension_only", "CONVENTIONS", "NOT_A_VARIABLE"]
