"""Sphinx configuration of the sb3-prodvi documentation (built with ``sphinx-build -W``)."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))  # the checkout's package, installed or not
os.environ.setdefault("MUJOCO_GL", "disable")

import sb3_prodvi

project = "sb3-prodvi"
author = "sb3-prodvi contributors"
copyright = "2026, sb3-prodvi contributors"
version = release = sb3_prodvi.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
    "myst_parser",  # results.md includes results/README.md as it is
]

# The docstrings use reST fields (:param x:), which napoleon leaves alone; it adds Google/NumPy sections.
napoleon_google_docstring = True
napoleon_numpy_docstring = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_class_signature = "separated"
# Everything the API pages import is installed by the [test] extra: nothing is mocked.
autodoc_mock_imports: list[str] = []

exclude_patterns = ["_build"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
html_theme = "sphinx_rtd_theme"
html_title = f"sb3-prodvi {release}"
smartquotes = False  # keep "--resume" and quotes in generated CLI help as typed
