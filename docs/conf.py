"""Sphinx configuration of the segswarm documentation (MyST Markdown + furo).

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import segswarm

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))  # our own extension (segswarm_docs)

project = "segswarm"
author = "segswarm developers"
copyright = "2025, segswarm developers"
release = segswarm.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "segswarm_docs",
]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "_ext", "_templates", "Thumbs.db"]
templates_path = ["_templates"]
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3

# Google-style docstrings; Attributes as :ivar: fields, so dataclass fields are
# not documented twice (once by napoleon, once by autodoc).
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": True}

html_theme = "furo"
html_title = f"segswarm {release}"
html_static_path = ["_static"]
html_favicon = "_static/favicon.svg"
html_css_files = ["segswarm.css"]
html_js_files = ["viewer.js"]
html_theme_options = {
    "source_repository": "https://github.com/segswarm/segswarm",
    "source_branch": "main",
    "source_directory": "docs/",
}
suppress_warnings = ["myst.header"]  # generated result tables start at H3
