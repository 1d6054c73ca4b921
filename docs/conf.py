"""Sphinx configuration of the hevpg_modes documentation site.

Build with ``tools/build_docs.sh`` (warnings are errors).  The pages are the
Markdown files of this folder (myst-parser); the API reference is generated
from the numpydoc docstrings of the package (autosummary + numpydoc).
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

project = "hevpg_modes"
author = "hevpg_modes authors"
copyright = "hevpg_modes authors, BSD-3-Clause"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# _build: the output; img: figures only, referenced from the pages.
exclude_patterns = ["_build", "img", "Thumbs.db", ".DS_Store"]

# Markdown: GitHub-style heading anchors, so that "[text](#heading-slug)" links
# work both on GitHub and in the site.
myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence", "dollarmath"]

# API reference: one generated page per public module (docs/api/generated/,
# not committed); a module's __all__ decides what is documented.
autosummary_generate = True
autosummary_ignore_module_all = False
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc sections carry the types and units
autodoc_member_order = "bysource"

# numpydoc: attributes and methods come from autodoc; listing the class members
# a second time in a numpydoc table would duplicate every entry.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "pydata_sphinx_theme"
html_title = "hevpg_modes"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}
