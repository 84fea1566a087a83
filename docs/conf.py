"""Sphinx configuration of twolink's documentation site (``make docs``).

Sphinx with pydata-sphinx-theme, numpydoc for the docstrings, MyST-NB for the markdown pages
and the tutorial notebooks (executed at build time: a cell that raises fails the build),
sphinx-argparse for the command line, and the API reference generated from the package by
``_ext/twolink_api.py``. The build is offline: no intersphinx, MathJax served from the site
itself (sphinx-mathjax-offline), no widget scripts from a CDN.
"""

from __future__ import annotations

import builtins
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import twolink  # noqa: E402

project = "twolink"
author = "the twolink developers"
copyright = "the twolink developers"
release = version = twolink.__version__

extensions = [
    "sphinx.ext.autodoc",
    "numpydoc",
    "myst_nb",
    "sphinxarg.ext",
    "sphinx_copybutton",
    "twolink_api",
    "twolink_cli",
    "twolink_repolinks",
    "twolink_notebooks",
]

exclude_patterns = ["_build", "scripts", "**.ipynb_checkpoints", "_ext", "cli/_*", "_notebooks"]
root_doc = "index"
smartquotes_action = "qe"   # curly quotes and ellipses, but "--json" stays two hyphens

# ------------------------------------------------------------------ references
# Every cross-reference must resolve: a broken one is a warning, and make docs runs with -W.
nitpicky = True
# Private modules (twolink._kernels, ...) are deliberately not documented, and the build is offline
# (no intersphinx): references to them, to the builtins and to other libraries render as code.
nitpick_ignore_regex = [
    ("py:.*", r"twolink(\.\w+)*\._\w+.*"),
    ("py:.*", r"(numpy|np|scipy|matplotlib|PIL|pygame|dask|gymnasium|mujoco|pinocchio|control|typing)(\..*)?"),
    ("py:.*", "|".join(sorted(n for n in dir(builtins) if not n.startswith("_")))),
]

# ------------------------------------------------------------------ API reference
api_package = "twolink"
api_exclude = ["twolink.app", "twolink.cli", "twolink.__main__"]   # front ends: see lab.md and cli.md
autodoc_typehints = "none"              # numpydoc sections carry the types, with shapes and units
autodoc_member_order = "bysource"
autodoc_inherit_docstrings = True
numpydoc_show_class_members = False     # autodoc :members: lists them
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True

# The command line's help strings are plain text written for a terminal, but sphinx-argparse reads
# them as reStructuredText, where "|det J|" is a substitution, "*" starts emphasis and "name_" is a
# link: escape those (its own "Default: ``value``" lines keep their literals).
import re  # noqa: E402

import sphinxarg.ext  # noqa: E402

_render_list = sphinxarg.ext.render_list


def _plain_text(text):
    text = re.sub(r"\b(tcp|tls|inproc)://", r"\1\\://", text)   # an address in a help string, not a link
    return re.sub(r"(\w)_(?=\W|$)", r"\1\\_", re.sub(r"([|*])", r"\\\1", text))


def _plain_text_render_list(items, markdown_help, settings=None):
    return _render_list([_plain_text(x) if isinstance(x, str) else x for x in items], markdown_help, settings)


sphinxarg.ext.render_list = _plain_text_render_list

# ------------------------------------------------------------------ markdown and notebooks
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
nb_execution_mode = "force"             # always run the tutorials: outputs never go stale
nb_execution_timeout = 300              # s per cell
nb_execution_raise_on_error = True      # a cell that raises fails the build
nb_execution_show_tb = True
nb_merge_streams = True
nb_ipywidgets_js = {}                   # no widget scripts from a CDN; the tutorials show static figures
nb_mime_priority_overrides = [("html", "application/vnd.jupyter.widget-view+json", None)]

# ------------------------------------------------------------------ HTML
html_theme = "pydata_sphinx_theme"
html_title = f"twolink {release}"
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    # One sidebar, on the left, with the section's pages and then this page's sections: a right-hand
    # "On this page" column would leave the content too narrow for 100-character code lines at 1280 px.
    "secondary_sidebar_items": [],
}
html_sidebars = {"**": ["sidebar-nav-bs", "page-toc"]}
html_static_path = ["_static"]
html_css_files = ["custom.css"]

# MathJax from the site itself: the files of the sphinx-mathjax-offline package, copied in here (its own
# extension does the same but does not declare itself safe for parallel reading).
mathjax_path = "mathjax/tex-chtml.js"


def _copy_mathjax(app, exc):
    import importlib.util

    from sphinx.util.fileutil import copy_asset

    if exc is None and app.builder.format == "html":
        spec = importlib.util.find_spec("sphinx-mathjax-offline")
        copy_asset(str(Path(spec.origin).parent / "static" / "mathjax"), str(Path(app.outdir) / "_static" / "mathjax"))


def _copy_web_lab(app, exc):
    """The browser lab (src/twolink/web: the page, its styles and modules, not its tests) at lab/ of the site."""
    import shutil

    if exc is None and app.builder.format == "html":
        src = Path(__file__).resolve().parent.parent / "src" / "twolink" / "web"
        out = Path(app.outdir) / "lab"
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        for f in sorted(src.iterdir()):
            if f.suffix in (".html", ".css", ".js") and not f.name.endswith(".test.js"):
                shutil.copy2(f, out / f.name)


def setup(app):
    app.connect("build-finished", _copy_mathjax)
    app.connect("build-finished", _copy_web_lab)
html_show_sourcelink = False
html_last_updated_fmt = None
