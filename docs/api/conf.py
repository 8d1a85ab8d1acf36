"""Sphinx configuration for the API reference (built by .ci/run with warnings as errors)."""

import robotraj_gym

project = "robotraj-gym"
author = "the robotraj-gym contributors"
copyright = "2026, " + author
release = version = robotraj_gym.__version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax", "sphinx.ext.viewcode"]
# The docstrings are written for the terminal and IDEs: ``code``, numpy-style sections.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
default_role = "code"  # `x` in a docstring is code, not a cross-reference to guess
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []
