"""Sphinx configuration: the project's docs (Markdown, via MyST) and an API reference
from the numpydoc docstrings.  Built by ``make docs`` with warnings as errors."""

project = "mascert"
author = "the mascert developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "img/README*"]
myst_heading_anchors = 3
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
autodoc_member_order = "bysource"
html_theme = "alabaster"
suppress_warnings = ["myst.xref_missing"]
nitpicky = False
