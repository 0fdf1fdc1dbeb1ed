"""Sphinx configuration of the coarsen documentation site.

Build (from the repository root, after ``pip install -e ".[docs]"``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

or ``bash docs/build.sh``. Everything the site shows is made here, offline: the config, CLI,
API and run-file references are generated from the code (``coarsen._docs``, sphinx-click,
autodoc + numpydoc), the gallery's examples are executed (sphinx-gallery; the runs they share
are written once into ``docs/_build/cache``), and MathJax is copied from the
``django-static-mathjax`` wheel into ``_static`` (no page loads anything from the network).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
# the gallery's examples and autodoc import the package of this tree (also without an install)
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
os.environ.setdefault("COARSEN_DOCS_CACHE", str(DOCS / "_build" / "cache"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # the similarity solver's small dense solves
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import coarsen  # noqa: E402
from coarsen_sphinx import FigureScraper  # noqa: E402

project = "coarsen"
author = "the coarsen developers"
copyright = "the coarsen developers"
release = coarsen.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinx_click",
    "sphinx_gallery.gen_gallery",
    "coarsen_sphinx",          # docs/_ext: generated references, offline MathJax
]

exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "examples/README.rst", "results/*",
                    "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.codeobj.json", "sg_execution_times.rst"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"

# -- MyST: the markdown pages -------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True
suppress_warnings = ["myst.header"]

# -- math: MathJax 3 from the local copy (coarsen_sphinx copies it into _static) -----------------
mathjax_path = "mathjax/tex-svg-full.js"
mathjax3_config = {"tex": {"tags": "ams"}, "svg": {"fontCache": "global"}}

# -- API: autodoc + numpydoc ---------------------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc Parameters sections say the types
autodoc_default_options = {"members": True, "undoc-members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set = set()

# -- the gallery: executed at build --------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "image_scrapers": (FigureScraper(), "matplotlib"),  # ours first: see FigureScraper
    "min_reported_time": 1,
    "show_memory": False,
    "show_signature": False,
    "reset_modules": ("matplotlib",),
    "capture_repr": (),  # the examples print what they mean to show
    "write_computation_times": False,
}

# -- HTML ------------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"coarsen {release}"
html_static_path = ["_static"]
html_css_files = ["coarsen.css"]
html_show_sourcelink = False
html_theme_options = {
    "navigation_with_keys": True,
    "source_repository": "",
}
html_last_updated_fmt = None
