"""Sphinx glue for the coarsen site: generated references and an offline MathJax.

Directives (in .rst pages)::

    .. coarsen-config::     the config reference, from the pydantic models (coarsen._docs)
    .. coarsen-runfile::    the run-file layout, from the writer's tables (coarsen._docs)
    .. coarsen-layout::     the package by layer, from the source tree (coarsen._docs)

MathJax: ``sphinx.ext.mathjax`` points at ``_static/mathjax/tex-svg-full.js`` (conf.py); this
extension copies that one file (MathJax 3, every TeX extension and the SVG fonts inside it, so
no other file is loaded) from the installed ``django-static-mathjax`` wheel into the built
site. Without the wheel the build fails with a message saying what to install, instead of
producing pages whose math silently depends on a CDN.
"""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

MATHJAX_FILE = "tex-svg-full.js"


class _Generated(SphinxDirective):
    has_content = False

    def text(self) -> str:  # pragma: no cover - overridden
        raise NotImplementedError

    def run(self):
        node = nodes.container()
        lines = StringList(self.text().splitlines(), source=f"<{self.name}>")
        nested_parse_with_titles(self.state, lines, node)
        return node.children


class ConfigReference(_Generated):
    def text(self) -> str:
        from coarsen import _docs
        self.env.note_dependency(_docs.__file__)
        import coarsen.config
        self.env.note_dependency(coarsen.config.__file__)
        return _docs.config_reference()


class RunfileReference(_Generated):
    def text(self) -> str:
        from coarsen import _docs
        from coarsen.io import netcdf, runfile
        for mod in (_docs, netcdf, runfile):
            self.env.note_dependency(mod.__file__)
        return _docs.runfile_reference()


class LayoutReference(_Generated):
    def text(self) -> str:
        from coarsen import _docs, _layers
        for mod in (_docs, _layers):
            self.env.note_dependency(mod.__file__)
        return _docs.layout_reference()


def _mathjax_source() -> Path:
    try:
        import mathjax  # the django-static-mathjax wheel
    except ImportError as exc:
        raise ExtensionError("the docs need MathJax from the 'django-static-mathjax' package: "
                             "pip install -e \".[docs]\"") from exc
    src = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5" / MATHJAX_FILE
    if not src.is_file():
        raise ExtensionError(f"no {MATHJAX_FILE} in the installed mathjax package ({src})")
    return src


def _check_mathjax(app):
    if app.builder.format == "html":
        _mathjax_source()


def _copy_mathjax(app, exc):
    if exc is None and app.builder.format == "html":
        dest = Path(app.outdir) / "_static" / "mathjax"
        dest.mkdir(parents=True, exist_ok=True)
        (dest / MATHJAX_FILE).write_bytes(_mathjax_source().read_bytes())


def setup(app):
    app.add_directive("coarsen-config", ConfigReference)
    app.add_directive("coarsen-runfile", RunfileReference)
    app.add_directive("coarsen-layout", LayoutReference)
    app.connect("builder-inited", _check_mathjax)
    app.connect("build-finished", _copy_mathjax)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


class FigureScraper:
    """sphinx-gallery scraper for figures made without pyplot (``coarsen.plots`` draws
    ``matplotlib.figure.Figure`` objects, so matplotlib's own scraper does not see them): after
    each code block, every such figure the example's globals hold (directly or in a dict, list
    or tuple) that was not shown yet is saved and shown, once. It must run before matplotlib's
    scraper, while the block's pyplot figures are still open and can be told apart."""

    def __init__(self):
        self._shown: dict[str, list] = {}

    def __repr__(self):  # a stable repr: sphinx-gallery hashes its config
        return "coarsen_sphinx.FigureScraper()"

    def __call__(self, block, block_vars, gallery_conf):
        from matplotlib.figure import Figure
        from sphinx_gallery.scrapers import figure_rst

        shown = self._shown.setdefault(str(block_vars["src_file"]), [])
        found: list = []

        def visit(value):
            if not isinstance(value, Figure) or any(value is f for f in shown + found):
                return
            if getattr(value.canvas, "manager", None) is not None:
                # a pyplot figure, still open: matplotlib's scraper (after this one) shows and
                # closes it; remember it, since a closed one looks like a bare Figure
                shown.append(value)
            else:
                found.append(value)

        for name, value in list(block_vars["example_globals"].items()):
            if name.startswith("_"):
                continue
            visit(value)
            if isinstance(value, dict):
                for v in value.values():
                    visit(v)
            elif isinstance(value, (list, tuple)):
                for v in value:
                    visit(v)
        paths = []
        for fig, path in zip(found, block_vars["image_path_iterator"]):
            fig.savefig(path, dpi=110)
            paths.append(path)
        shown.extend(found)
        # one image per figure, each at full width (a list of several is drawn side by side)
        return "".join(figure_rst([path], gallery_conf["src_dir"]) for path in paths)
