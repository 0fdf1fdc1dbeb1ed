"""The generated references are complete: every config key of the schema is on the config page
and every key on the page is in the schema; every run-file variable the writer labels is on the
run-file page. No Sphinx build: the page source is what ``coarsen._docs`` generates."""

from __future__ import annotations

import re
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from coarsen import _docs
from coarsen.config import RunConfig
from coarsen.io import netcdf, runfile

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _schema_keys(model: type[BaseModel], prefix: str = "") -> set[str]:
    """Dotted keys of a model, walked independently of coarsen._docs: a field whose annotation
    names a model is a table, every other field a key of the table it is in."""
    keys = set()
    for name, field in model.model_fields.items():
        subs = [a for a in (field.annotation, *typing.get_args(field.annotation))
                if isinstance(a, type) and issubclass(a, BaseModel)]
        if subs:
            for sub in subs:
                keys |= _schema_keys(sub, f"{prefix}{name}.")
        elif prefix:
            keys.add(f"{prefix}{name}")
    return keys


def _page_keys(text: str) -> set[str]:
    """The keys the generated page lists: the first cell of each table row, ``table.key``."""
    return set(re.findall(r"^       ``([a-z_][a-z0-9_.]*)``$", text, flags=re.M))


def test_config_page_lists_every_schema_key_and_nothing_else():
    page = _page_keys(_docs.config_reference())
    schema = _schema_keys(RunConfig)
    assert len(schema) > 30  # the walk found the tables
    assert page - schema == set(), f"on the page, not in the schema: {sorted(page - schema)}"
    assert schema - page == set(), f"in the schema, not on the page: {sorted(schema - page)}"


def test_config_page_defaults_and_bounds_are_the_models():
    """Each row carries the field's own default and bounds (a changed default changes the page)."""
    keys = {k.dotted: k for k in _docs.config_keys()}
    t_end = keys["time.t_end"]
    assert t_end.required and t_end.default == "required"
    field = RunConfig.model_fields["output"].annotation.model_fields["per_decade"]
    row = keys["output.per_decade"]
    assert row.default == repr(field.default)
    checked = 0
    for meta in field.metadata:
        for sym, attr in ((">=", "ge"), ("<=", "le"), (">", "gt"), ("<", "lt")):
            value = getattr(meta, attr, None)
            if value is not None:
                assert f"{sym} {value}" in row.bounds.split(", ")
                checked += 1
    assert checked >= 1


def test_config_page_has_a_section_per_table():
    text = _docs.config_reference()
    for table, _, _ in _docs.config_tables():
        assert f".. _config-{table}:" in text


def test_a_new_key_appears_on_the_page():
    """The page is generated from whatever the models hold: a model with one more key gets one
    more row, in its table."""
    from pydantic import Field, create_model

    Extra = create_model("Extra", probe=(float, Field(default=2.5, gt=0, description="a probe")))
    Root = create_model("Root", extra=(Extra, ...))
    text = _docs.config_reference(Root)
    assert _page_keys(text) == {"extra.probe"}
    assert "a probe" in text and "``> 0``" in text and "``2.5``" in text


def test_runfile_page_lists_every_labelled_variable_and_series():
    text = _docs.runfile_reference()
    rows = set(re.findall(r"^   \* - ``([A-Za-z_0-9]+)``$", text, flags=re.M))
    for kind, variables in netcdf.VARIABLES.items():
        for name in variables:
            assert name in rows, f"{kind}/{name} missing from the run-file page"
    for name in runfile.SERIES:
        assert name in rows, f"series {name} missing from the run-file page"
    for name in (*runfile.CHECKPOINT_ATTRS, *runfile.OPTIONAL_CHECKPOINT_ATTRS):
        assert f"``{name}``" in text
    assert runfile.SCHEMA in text


@pytest.mark.parametrize("page", ["reference/config.rst", "reference/runfile.rst"])
def test_reference_pages_use_the_generators(page):
    text = (DOCS / page).read_text()
    assert re.search(r"^\.\. coarsen-(config|runfile)::", text, flags=re.M)


def test_no_issue_numbers_in_user_facing_docs():
    """Users read README.md and docs/: no references to the tracker's issue numbers there."""
    files = [DOCS.parent / "README.md", *DOCS.rglob("*.md"), *DOCS.rglob("*.rst"),
             *(DOCS / "examples").glob("*.py")]
    files = [f for f in files if "_build" not in f.parts and "auto_examples" not in f.parts]
    bad = [f"{f.relative_to(DOCS.parent)}:{i}" for f in files
           for i, line in enumerate(f.read_text().splitlines(), 1)
           if re.search(r"issue [0-9]", line, flags=re.I)]
    assert not bad, bad


def test_layout_page_lists_every_module_once():
    """The generated layout page names every module of the installed package exactly once,
    under the layer ``coarsen._layers`` puts it in."""
    import re
    from pathlib import Path

    import coarsen
    from coarsen._layers import LAYERS, rank

    root = Path(coarsen.__file__).parent
    want = set()
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name != "coarsen":
            want.add(name)
    text = _docs.layout_reference()
    listed = re.findall(r"^   \* - ``(coarsen[\w.]*)``$", text, re.M)
    assert sorted(listed) == sorted(want)
    sections = re.split(r"^(\w+)\n-+\n", text, flags=re.M)[1:]
    for title, body in zip(sections[::2], sections[1::2]):
        index = [name for name, _, _ in LAYERS].index(title)
        for module in re.findall(r"^   \* - ``(coarsen[\w.]*)``$", body, re.M):
            assert rank(module) == index, module
