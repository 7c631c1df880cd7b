"""Sphinx configuration of the tisph documentation site (built by `.ci/run` with warnings as errors).

Build: `python -m sphinx -W --keep-going -b html docs docs/_build/html` (the README's docs command).
Sphinx with the pydata theme and MyST (the numpy / pyvista stack): the pages are Markdown, the API reference comes
from the docstrings (autodoc), the lesson notebook is rendered without being run (myst-nb), and the parameter,
CLI and result tables are generated at build time from the code and the committed JSON (_ext/tisph_docs.py).
"""
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path[:0] = [str(ROOT), str(DOCS / "_ext")]
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
os.environ.setdefault("MPLBACKEND", "Agg")

import tisph  # noqa: E402

project = "tisph"
author = "the tisph developers"
copyright = "2026, the tisph developers"
release = version = tisph.__version__

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "tisph_docs"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # the lesson is shown as committed, never run at build time
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
suppress_warnings = ["myst.header"]  # the moved README sections start at level 2
smartquotes = False  # --res stays --res, not an en dash

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"

html_theme = "pydata_sphinx_theme"
html_title = f"tisph {version}"
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "navbar_align": "left",
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
}
html_static_path = ["_static"]
html_css_files = ["tisph.css"]
