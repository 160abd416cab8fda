"""Sphinx configuration of sphkit's documentation (built by ``./dev docs``, warnings are errors)."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from make_reference import write_parameter_table  # noqa: E402

import sphkit  # noqa: E402

project = "sphkit"
author = "the sphkit developers"
release = sphkit.__version__
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
myst_enable_extensions = ["dollarmath"]
exclude_patterns = ["_build"]
html_theme = "furo"
html_title = f"sphkit {release}"
autodoc_member_order = "bysource"
autodoc_typehints = "none"
napoleon_numpy_docstring = True
nitpicky = False
# numpy-style types such as "array_like of dim floats" are prose, not cross-references
suppress_warnings = ["myst.header", "ref.python"]

# the parameter reference is generated from the schema, so it cannot drift from the code
write_parameter_table(HERE / "_generated" / "parameters.md")
