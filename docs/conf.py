"""Sphinx configuration of the hybrid_pin documentation site (issue 27).

Build: ``python -m sphinx -W -n -b html docs docs/_build/html`` (``pip install -e '.[docs]'``).

Choices: furo (a clean, readable theme with a light/dark mode and a sidebar of the whole site,
used by pink, mink and much of the scientific Python world); myst-parser (the guide pages are
Markdown, as the README they came from); autodoc + napoleon (the docstrings are Google style)
+ autosummary (the summary tables of the reference, generated from each ``__all__`` by
``_ext/apigen.py``); sphinx-gallery (the examples run at build time, their figures are kept and
each is also a downloadable notebook); sphinx-copybutton (a copy button on every code block);
doctest (available to ``{doctest}`` blocks; the guide's ``python`` blocks are run by
tests/docs/test_guide.py).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import logging  # noqa: E402

import apigen  # noqa: E402

import hybrid_pin  # noqa: E402

# the examples' INFO lines (files written, points out of reach) are not the build's news
logging.getLogger("hybrid_pin").setLevel(logging.WARNING)

project = "hybrid_pin"
author = "the hybrid_pin authors"
copyright = "2026, the hybrid_pin authors"
release = hybrid_pin.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.doctest",
    "myst_parser",
    "sphinx_copybutton",
    "sphinx_gallery.gen_gallery",
    "xrefs",
    "navtree",  # furo's navigation tree once per build, not per page (_ext/navtree.py)
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "gallery", "cookbook",
                    "**.ipynb", "auto_examples/*.py", "auto_examples/*.ipynb",
                    "auto_examples/*.md5", "auto_examples/*.zip", "auto_examples/*.json",
                    "auto_examples/*.pickle", "auto_examples/*.codeobj.json"]

# a docstring's schema sketch (``<loop ... [hp:cut_joint=".." for 6d]>``) is not strict XML:
# Pygments then highlights it leniently, which is fine
suppress_warnings = ["misc.highlighting_failure"]

# no math extension: MathJax would load from a CDN (offline, a console error); the pages
# write equations in Unicode, as the docstrings do
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_preserve_defaults = True
autosummary_generate = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
add_module_names = False

html_theme = "furo"
html_title = f"hybrid_pin {release}"
html_static_path: list[str] = []
html_logo = None
html_theme_options = {"navigation_with_keys": True}

# Cross-references to other projects' objects: no inventory can be fetched offline, so their
# targets are named here (hybrid_pin's own names are never ignored: a broken one fails -n).
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|pinocchio|pin|pandas|pd|sympy|sp|matplotlib|mujoco|meshcat|yaml"
               r"|lxml|dask|distributed|numba|yourdfpy|xacro|pyarrow)(\..*)?"),
    (r"py:.*", r"(collections|typing|pathlib|os|io|enum|dataclasses|concurrent|subprocess"
               r"|threading|logging|argparse|ast|types|abc|re|json|collections\.abc)\..*"),
    (r"py:class", r"(NDArray|ArrayLike|Path|PathLike|Iterable|Iterator|Sequence|Mapping"
                  r"|Callable|Any|Self|Literal|Optional|Union|Generator|MutableMapping"
                  r"|Namespace|ArgumentParser|TextIO|ndarray|float64|Future|Client)"),
]

sphinx_gallery_conf = {
    "examples_dirs": ["gallery", "cookbook"],
    "gallery_dirs": ["auto_examples", "auto_cookbook"],
    "filename_pattern": r"/(plot|recipe)_",
    "download_all_examples": True,
    "remove_config_comments": True,
    "image_scrapers": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "plot_gallery": os.environ.get("HYBRID_PIN_DOCS_GALLERY", "True"),
}

doctest_global_setup = """
import numpy as np
import hybrid_pin
"""


def _write_api(app) -> None:  # noqa: ANN001 - Sphinx's application object
    apigen.write_pages(Path(app.srcdir) / "api")


def setup(app) -> None:  # noqa: ANN001
    app.connect("builder-inited", _write_api)
