"""Sphinx configuration of the forcenet documentation site (``make docs``).

The source directory is ``docs/`` (the user guides, Markdown through MyST) and this
folder holds the configuration and the API reference (``api/index.rst``)::

    python -m sphinx -W -b html -c docs/api docs docs/_build/html
"""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet._version import __version__  # noqa: E402

project = "forcenet"
author = "the forcenet developers"
copyright = "2026, the forcenet developers"  # as in LICENSE
release = version = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["api/_templates"]
# docs/data holds result files (claims tables), not pages
exclude_patterns = ["_build", "api/_templates", "data"]

# the guides link to files of the source tree outside docs/ (README.md, examples/...):
# MyST leaves those as plain links instead of warning about a missing document
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing"]

autosummary_generate = True
autosummary_imported_members = False
# a package's page documents the names of its __all__ (imported or not): the reference
# shows the public import path, forcenet.growth.hydrostatic_growth, not the module that
# happens to define it
autosummary_ignore_module_all = False
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# the engines are optional at import time of the reference: mock what may be absent
autodoc_mock_imports = ["numba", "pymunk", "dask", "distributed", "pymetis"]

html_theme = "alabaster"
html_title = f"forcenet {release}"
html_show_sourcelink = False

# The site's navigation: docs/index.md (the guides' index, also read on GitHub) gets a
# hidden toctree of every guide and the API reference when Sphinx reads it, so that the
# Markdown file itself stays plain.
_TOCTREE = """

```{toctree}
:hidden:
:glob:

*
api/index
```
"""


def _add_toctree(app, docname, source):
    if docname == root_doc:
        source[0] += _TOCTREE


def setup(app):
    app.connect("source-read", _add_toctree)
    return {"parallel_read_safe": True}
