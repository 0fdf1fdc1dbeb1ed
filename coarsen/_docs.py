"""Reference text generated from the code, for the documentation site (docs/_ext/coarsen_sphinx.py).

Two references are made here rather than typed by hand, so that they cannot drift from what the
program does:

``config_keys()`` / ``config_reference()``
    every key of a run config, walked from the pydantic models of ``coarsen.config`` (the
    ``RunConfig`` tables and any table nested in them): its type, default, bounds and
    description. A description is the field's ``description`` (pydantic's ``Field(description=
    ...)`` or an attribute docstring); a field without one falls back to the comment on its line
    in the model's source, and an unset ``[remesh]`` key shows the default of
    ``coarsen.remesh.RemeshParams`` that it takes.
``runfile_reference()``
    the run file's groups and variables, from the tables its writer uses
    (``coarsen.io.runfile``: schema, series, checkpoint attributes; ``coarsen.io.netcdf``:
    long names, units, root attributes).

Both return reStructuredText. Nothing here imports Sphinx; tests/test_docs.py compares the
generated text with the models directly, so a key added to the schema and missing from the page
(or the reverse) fails a test.
"""

from __future__ import annotations

import inspect
import re
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, Union

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

_BOUND_SYMBOLS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="),
                  ("multiple_of", "multiple of"), ("min_length", "length >="),
                  ("max_length", "length <="))


@dataclass(frozen=True)
class Key:
    """One config key: ``table`` is the dotted table name (``remesh``), ``name`` the key."""

    table: str
    name: str
    type: str
    default: str
    bounds: str
    description: str
    required: bool

    @property
    def dotted(self) -> str:
        return f"{self.table}.{self.name}"


def _models_in(annotation) -> list[type[BaseModel]]:
    """The pydantic models an annotation names (``Optional[RemeshConfig]`` -> [RemeshConfig])."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out = []
    for arg in typing.get_args(annotation):
        out.extend(_models_in(arg))
    return out


def _type_text(annotation) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is Literal:
        return " | ".join(f'"{a}"' if isinstance(a, str) else repr(a) for a in args)
    if origin in (Union, types.UnionType):
        parts = [_type_text(a) for a in args if a is not type(None)]
        return " | ".join(parts)
    if origin is typing.Annotated:
        return _type_text(args[0])
    if origin is not None:
        inner = ", ".join(_type_text(a) for a in args)
        return f"{getattr(origin, '__name__', str(origin))}[{inner}]"
    if isinstance(annotation, type):
        return {"str": "string", "float": "float", "int": "integer", "bool": "boolean"}.get(
            annotation.__name__, annotation.__name__)
    return str(annotation).replace("typing.", "")


def _bounds_text(field) -> str:
    parts = []
    for meta in field.metadata:
        for attr, sym in _BOUND_SYMBOLS:
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{sym} {value:g}" if isinstance(value, float) else f"{sym} {value}")
    return ", ".join(parts)


def _value_text(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.10g}"
    return repr(value)


def _source_comments(cls) -> dict[str, str]:
    """``name: ... # comment`` lines of a class body: name -> comment."""
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    out = {}
    for line in src.splitlines():
        m = re.match(r"\s+([A-Za-z_][A-Za-z0-9_]*)\s*:[^#]*#\s*(.+)$", line)
        if m:
            out[m.group(1)] = m.group(2).strip()
    return out


def _remesh_params():
    try:
        from coarsen.remesh import params as remesh_params
    except ImportError:  # pragma: no cover - the module may move
        return None
    return getattr(remesh_params, "RemeshParams", None)


def _walk(model: type[BaseModel], table: str) -> list[Key]:
    comments = _source_comments(model)
    params = _remesh_params() if table == "remesh" else None
    fallback_defaults: dict[str, Any] = {}
    if params is not None:
        comments = {**_source_comments(params), **comments}
        fallback_defaults = {f.name: f.default for f in params.__dataclass_fields__.values()}
    keys: list[Key] = []
    for name, field in model.model_fields.items():
        sub = _models_in(field.annotation)
        if sub:
            continue  # a nested table: walked by the caller
        required = field.is_required()
        if required:
            default = "required"
        elif field.default_factory is not None:
            default = _value_text(field.default_factory())
        elif field.default is None and name in fallback_defaults:
            default = f"unset: {_value_text(fallback_defaults[name])}"
        elif field.default is None or field.default is PydanticUndefined:
            default = "unset"
        else:
            default = _value_text(field.default)
        description = (field.description or comments.get(name, "")).strip()
        keys.append(Key(table, name, _type_text(field.annotation), default, _bounds_text(field),
                        " ".join(description.split()), required))
    return keys


def config_tables(root: type[BaseModel] | None = None) -> list[tuple[str, type[BaseModel], bool]]:
    """Every table of a run config: (dotted name, model, whether the table must be given)."""
    if root is None:
        from coarsen.config import RunConfig as root  # noqa: N813
    out = []

    def visit(model, prefix):
        for name, field in model.model_fields.items():
            for sub in _models_in(field.annotation):
                dotted = f"{prefix}.{name}" if prefix else name
                out.append((dotted, sub, field.is_required()))
                visit(sub, dotted)
    visit(root, "")
    return out


def config_keys(root: type[BaseModel] | None = None) -> list[Key]:
    """Every key of every table of a run config, in schema order."""
    return [k for table, model, _ in config_tables(root) for k in _walk(model, table)]


def _rst_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace("*", "\\*").replace("`", "\\`").replace("|", "\\|")


def _cell(text: str) -> str:
    return f"``{text}``" if text else ""


def _first_paragraph(doc: str | None) -> str:
    if not doc:
        return ""
    return " ".join(inspect.cleandoc(doc).split("\n\n")[0].split())


def config_reference(root: type[BaseModel] | None = None) -> str:
    """The config reference as reStructuredText: one section and one table per config table."""
    lines: list[str] = []
    for table, model, required in config_tables(root):
        title = f"[{table}]"
        lines += [f".. _config-{table}:", "", title, "~" * len(title), ""]
        doc = _first_paragraph(model.__doc__)
        if doc and not doc.startswith(("Usage docs", "A base class")):
            lines += [doc, ""]  # a docstring is reStructuredText already
        lines += ["This table is required." if required else "This table is optional.", ""]
        lines += [".. list-table::", "   :header-rows: 1", "   :widths: 18 18 12 14 38",
                  f"   :class: config-table config-{table}", "",
                  "   * - key", "     - type", "     - default", "     - bounds",
                  "     - description"]
        for key in _walk(model, table):
            lines += [f"   * - .. _config-{table}-{key.name}:", "",
                      f"       ``{key.dotted}``",
                      f"     - {_rst_escape(key.type)}",
                      f"     - {_cell(key.default) if not key.required else '**required**'}",
                      f"     - {_cell(key.bounds)}",
                      f"     - {_rst_escape(key.description)}"]
        lines.append("")
    return "\n".join(lines) + "\n"


def runfile_reference() -> str:
    """The run file's layout as reStructuredText, from the writer's own tables."""
    from coarsen.io import netcdf, runfile

    lines = [f"Schema ``{runfile.SCHEMA}``; this version also reads "
             + ", ".join(f"``{s}``" for s in runfile.READABLE_SCHEMAS if s != runfile.SCHEMA)
             + ". Every variable carries ``units`` and ``long_name``; units are "
             f'``"{netcdf.DIMENSIONLESS}"`` (a pure number: every quantity of the model is '
             "scaled) unless the table says otherwise.", ""]
    lines += ["Root attributes", "~~~~~~~~~~~~~~~", "",
              ".. list-table::", "   :header-rows: 1", "   :widths: 25 75", "",
              "   * - attribute", "     - value"]
    fixed = {"schema": f"``{runfile.SCHEMA}``",
             "config": "canonical JSON of the validated config",
             "config_hash": "SHA-256 of that JSON",
             "status": '``"running"``, ``"finished"`` or ``"failed"``',
             "message": "why the run stopped (empty while it runs)",
             "coarsen_version": "the package version that wrote the file",
             "sequence": "checkpoint number (one more at every write)",
             "checksum": "SHA-256 of every dataset and attribute, checked on resume"}
    for key, text in fixed.items():
        lines += [f"   * - ``{key}``", f"     - {text}"]
    for key, value in netcdf.global_attributes("X.Y.Z").items():
        lines += [f"   * - ``{key}``", f"     - {_rst_escape(value).replace('X.Y.Z', '<version>')}"]
    lines.append("")
    groups = (("series", "/series", f"one entry per output time along the coordinate ``t``; the "
                                    f"series are {', '.join(f'``{s}``' for s in runfile.SERIES)}"),
              ("spectrum", "/spectra/NNNNNN", "one group per snapshot, attributes ``t``, ``P``, "
                                              "``kstar``; its own coordinate ``k``"),
              ("remesh", "/remesh", "one entry per remesh along the coordinate ``t`` (the remesh "
                                    "times); remeshed runs only"),
              ("checkpoint", "/checkpoint", "the state to resume from: attributes "
               + ", ".join(f"``{a}``" for a in (*runfile.CHECKPOINT_ATTRS,
                                                 *runfile.OPTIONAL_CHECKPOINT_ATTRS))
               + "; coordinate ``k`` and variable ``w`` (the grid); ``state/`` holds every "
                 "field of the state (scalars as attributes, arrays along ``k`` or a dimension "
                 "``<name>_n`` of their own)"))
    for kind, path, what in groups:
        lines += [f"``{path}``", "~" * (len(path) + 4), "", what[0].upper() + what[1:] + ".", "",
                  ".. list-table::", "   :header-rows: 1", "   :widths: 18 46 6 30",
                  f"   :class: runfile-table runfile-{kind}", "",
                  "   * - variable", "     - long_name", "     - units", "     - other attributes"]
        for name, attrs in netcdf.VARIABLES[kind].items():
            attrs = netcdf.attributes(kind, name)
            other = "; ".join(f"{k}: {v}" for k, v in attrs.items() if k not in ("long_name", "units"))
            lines += [f"   * - ``{name}``", f"     - {_rst_escape(attrs['long_name'])}",
                      f"     - ``{attrs['units']}``", f"     - {_rst_escape(other)}"]
        lines.append("")
    return "\n".join(lines) + "\n"


def _summary(path) -> str:
    """The first sentence of a module's docstring (one line)."""
    import ast

    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    cut = re.search(r"(?<=[a-z0-9)`])\.(\s|$)", first)
    return first[:cut.start() + 1] if cut else first


def _prose(text: str) -> str:
    """Docstring prose as reStructuredText: its ````literal```` spans kept, every other character
    that reST would read as markup escaped."""
    parts = re.split(r"(``[^`]+``)", text)
    return "".join(x if x.startswith("``") and x.endswith("``") else _rst_escape(x)
                   for x in parts)


def layout_entries() -> list[tuple[int, str, int, str]]:
    """(layer index, module, lines, first sentence) of every module of the package, walked from
    the installed source, in layer order and then by name."""
    from pathlib import Path

    from coarsen._layers import rank

    root = Path(__file__).parent
    rows = []
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name == "coarsen":
            continue
        lines = len(path.read_text().splitlines())
        rows.append((rank(name), name, lines, _summary(path)))
    return sorted(rows)


def layout_reference() -> str:
    """The package layout by layer (``coarsen._layers``), with each module's size and the first
    sentence of its docstring, as reStructuredText."""
    from coarsen._layers import LAYERS

    rows = layout_entries()
    out = []
    for i, (name, what, prefixes) in enumerate(LAYERS):
        mine = [r for r in rows if r[0] == i]
        total = sum(r[2] for r in mine)
        out += [f"{name}", "-" * len(name), "", f"{what} ({len(mine)} modules, {total} lines; "
                f"{', '.join('``' + p + '``' for p in prefixes)}).", "",
                ".. list-table::", "   :header-rows: 1", "   :widths: 30 8 62", "",
                "   * - module", "     - lines", "     - what it is"]
        for _, module, lines, summary in mine:
            out += [f"   * - ``{module}``", f"     - {lines}", f"     - {_prose(summary) or ' '}"]
        out.append("")
    return "\n".join(out)
