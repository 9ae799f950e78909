"""Sphinx configuration of the filmflow documentation.

Build:  python -m sphinx -W -b html docs docs/_build/html
(``-D nb_execution_mode=off`` skips executing the notebooks for a quick look.)"""

from importlib import metadata

project = "filmflow"
author = "the filmflow developers"
copyright = "2026, the filmflow developers"
try:
    release = metadata.version("filmflow")
except metadata.PackageNotFoundError:  # building from a tree that was not installed
    release = "0+unknown"
version = release

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
exclude_patterns = ["_build", "records", "notebooks/.ipynb_checkpoints", "**/.ipynb_checkpoints"]

myst_enable_extensions = ["dollarmath", "colon_fence", "substitution"]
myst_substitutions = {"release": release}
myst_heading_anchors = 3

# The notebooks are executed at every build, so the site shows what the code does now and a
# notebook that fails fails the build. They run in their own directory (they read the
# committed figures from ../docs/figures and write their runs to temporary directories).
nb_execution_mode = "force"
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_merge_streams = True

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
autosummary_generate = False
napoleon_numpy_docstring = True
napoleon_google_docstring = False

html_theme = "pydata_sphinx_theme"
html_title = f"filmflow {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}
html_static_path = []
