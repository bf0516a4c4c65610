"""Sphinx configuration of the dec-hodge documentation.

Build (warnings are errors; the test suite runs the same command in tests/test_docs.py)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

No network access is needed: no intersphinx, MathJax is loaded by the reader's browser.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))       # import dec, hodge, meshing from the checkout
os.environ.setdefault("MPLBACKEND", "Agg")

project = "dec-hodge"
author = "dec-hodge developers"
copyright = "dec-hodge developers"   # Sphinx reads this name
release = version = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "tutorials/*.py"]

# MyST: $...$ and $$...$$ maths, ``` fences, heading anchors for [text](page.md#anchor) links
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# autodoc / numpydoc
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "none"          # numpydoc shows the documented types
numpydoc_show_class_members = False  # no autosummary stub tables (they would warn)
numpydoc_validation_checks: set[str] = set()   # validation off
numpydoc_xref_param_type = False

# HTML
html_theme = "pydata_sphinx_theme"
html_title = "dec-hodge"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
}
html_static_path: list[str] = []
