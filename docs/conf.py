"""Sphinx configuration of the graspless documentation (``make docs``; tested by tests/test_docs.py).

Sphinx rather than MkDocs: the docstrings are reStructuredText (````literal````, ``:class:``
roles, ``::`` blocks), which autodoc reads as written, and sphinx-gallery runs the gallery's
scripts at build time. MyST lets the pages be Markdown. Nothing is fetched: MathJax is the copy
that ships with sphinx-mathjax-offline, there is no intersphinx, and the theme's assets are local.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

from docstring_check import PACKAGES as API_PACKAGES, public_modules  # noqa: E402 (docs/_ext is on the path now)

project = "graspless"
author = "the graspless engineers"
copyright = "2026, the graspless engineers"
release = version = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",
    "sphinx_gallery.gen_gallery",
    "docstring_check",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "gallery/README.txt", "gallery/*.py", "auto_gallery/*.ipynb",
                    "auto_gallery/*.py", "auto_gallery/*.zip", "auto_gallery/*.json"]
html_theme = "furo"
html_title = "graspless"
html_static_path: list[str] = []
nitpicky = False

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# ignore-module-all: a package's __all__ re-exports its modules' names, which their own modules document.
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True,
                           "member-order": "bysource", "ignore-module-all": True}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True  # a dataclass's "Attributes:" as fields of the class, not a second description of each
# Type hints name classes such as ``object`` that are also attribute names (Scenario.object): such
# ambiguous cross-references are not missing documentation.
suppress_warnings = ["ref.python"]

sphinx_gallery_conf = {
    "examples_dirs": "gallery",
    "gallery_dirs": "auto_gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "plot_gallery": "True",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "reset_modules": ("matplotlib",),
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "show_signature": False,
    # Its page of run times loads jQuery and DataTables from CDNs: the site fetches nothing.
    "write_computation_times": False,
}

# viewcode would otherwise link a name imported into a module (MotionCost in planner.models.modes) to
# an anchor of that module, which autodoc never makes.
viewcode_follow_imported_members = False


def write_api_pages(app=None) -> None:
    """docs/api/<package>.md for each of :data:`API_PACKAGES`: an ``automodule`` section per public
    module, written at every build, so a new module is in the reference without anyone listing it."""
    out = DOCS / "api"
    out.mkdir(exist_ok=True)
    for package in API_PACKAGES:
        head = importlib.import_module(package).__doc__.strip().splitlines()[0]
        lines = [f"# `{package}`", "", head, ""]
        for name in public_modules(package):
            lines += [f"## `{name}`", "", "```{eval-rst}", f".. automodule:: {name}", "```", ""]
        text = "\n".join(lines)
        path = out / f"{package}.md"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


def setup(app) -> None:
    """Write the API pages before the sources are read."""
    app.connect("builder-inited", write_api_pages)
