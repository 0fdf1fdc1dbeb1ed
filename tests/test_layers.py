"""The package's layers (``coarsen._layers``), checked on the source: every import (at module level, inside functions,
and under ``TYPE_CHECKING``) points to the module's own layer or one below it, there is no
import cycle, and nothing inside the package uses a module path of the old flat layout."""

from __future__ import annotations

import ast
from pathlib import Path

import coarsen
from coarsen._layers import rank
from coarsen._moved import MOVED

PACKAGE = Path(coarsen.__file__).parent

def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path, modules) -> set[str]:
    """The coarsen modules ``name`` imports anywhere in its source."""
    is_pkg = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "coarsen"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[:len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            if base.split(".")[0] != "coarsen":
                continue
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in modules else base)
    found.discard(name)
    return found


def _rank(name: str) -> int:
    return rank(name)


def _graph():
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def test_every_import_points_down():
    graph = _graph()
    upward = sorted(f"{a} (layer {_rank(a)}) imports {b} (layer {_rank(b)})"
                    for a, targets in graph.items() for b in targets if _rank(b) > _rank(a))
    assert not upward, "\n".join(upward)


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in graph:
                continue
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not cycles, "\n".join(cycles)


def test_no_old_module_path_inside_the_package():
    graph = _graph()
    old = sorted(f"{a} imports {b}" for a, targets in graph.items() for b in targets if b in MOVED)
    assert not old, "\n".join(old)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The rank and import reading on a made-up module: an engine module naming the workflow
    inside a function and under TYPE_CHECKING is found twice, a relative import resolved."""
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                   "    from coarsen.workflow import job\n"
                   "def f():\n    from ..io import runfile\n    import coarsen.cli\n")
    modules = {"coarsen.workflow.job": src, "coarsen.io.runfile": src}
    found = _imports("coarsen.engine.loop", src, modules)
    assert found == {"coarsen.workflow.job", "coarsen.io.runfile", "coarsen.cli"}
    assert all(_rank(b) > _rank("coarsen.engine.loop") for b in found)
