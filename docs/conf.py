"""Sphinx configuration of the auvblocks documentation (built by ``docs/build DIR``)."""

from __future__ import annotations

import re

import auvblocks

project = "auvblocks"
author = "the auvblocks developers"
copyright = "2026, the auvblocks developers"
version = release = auvblocks.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",  # Markdown pages (MyST) and the notebooks
]

# Markdown: $...$ and $$...$$ math, ::: fences, anchors for links to sections
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Notebooks are rendered as they are stored (outputs stripped): executing them here would
# take minutes; the test suite executes them.
nb_execution_mode = "off"

exclude_patterns = ["_build", "**/.ipynb_checkpoints"]
templates_path = ["_templates"]

# API reference: autosummary writes one page per module listed in api.md into generated/
autosummary_generate = True
autodoc_member_order = "bysource"
numpydoc_show_class_members = False  # members are listed by autodoc, not by numpydoc
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

html_theme = "pydata_sphinx_theme"
html_title = f"auvblocks {release}"
html_theme_options = {"show_toc_level": 2, "navigation_with_keys": False}
html_show_sourcelink = False
html_copy_source = False


# The docstrings write absolute values and norms as plain text (|s|^2, |theta|), which
# reStructuredText reads as substitution references. The project never uses substitutions,
# so a bar outside inline literals, literal blocks, doctests, line blocks and tables is
# escaped.
_LITERAL = re.compile(r"(``.+?``|`[^`]*`)")


def _escape_bars(text: str) -> str:
    parts = _LITERAL.split(text)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


def escape_plain_bars(app, what, name, obj, options, lines):
    """``autodoc-process-docstring`` handler: make ``|x|`` in a docstring literal text."""
    block_indent = None  # indentation of the line that opened a literal block (``::``)
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                continue
            block_indent = None
        table_or_block = stripped.startswith(("| ", "+-", "+=", ">>>", "...")) or stripped == "|"
        if "|" in line and not table_or_block:
            lines[i] = _escape_bars(line)
        if stripped.rstrip().endswith("::"):
            block_indent = indent


def setup(app):
    # before numpydoc (priority 500) rewrites the sections
    app.connect("autodoc-process-docstring", escape_plain_bars, priority=400)


# The top-level names (auvblocks.Vehicle ...) are the same objects as their modules'
# (auvblocks.model.params.Vehicle): a short type name in a signature finds both, which
# Sphinx reports as "more than one target". Either target is right.
suppress_warnings = ["ref.python"]
