"""Sphinx configuration of the granulargas manual (``make manual``: docs/manual → build/manual).

Why Sphinx: the package's docstrings cross-reference each other with Sphinx roles
(:func:`...`, :mod:`.x`, :class:`...`, :data:`...`, :attr:`...`). autodoc renders them, and the
nitpicky mode (``sphinx-build -n -W --keep-going``) resolves every one of those references, so a
reference to a name that is not documented (renamed, moved, private) fails the build, and with
it ``make test``. mkdocstrings would not resolve Sphinx roles. myst-parser brings the existing
Markdown pages of ``docs/`` into the manual where they are (``guide/*.md`` include them); napoleon
reads the docstrings' numpy-style sections where they have them (most are prose).

No network at build time: intersphinx inventories cannot be fetched, so references to other
projects' types (numpy, xarray, the standard library, ...) are ignored by pattern
(``nitpick_ignore_regex``) instead of resolved.
"""

from __future__ import annotations

import importlib
import inspect
import re
import typing
from pathlib import Path

from sphinx.ext import napoleon
from sphinx.ext.napoleon.docstring import NumpyDocstring

import granulargas

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

project = "granulargas"
author = "granulargas authors"
copyright = "granulargas authors"
release = granulargas.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
templates_path: list[str] = []

# --- autodoc ---------------------------------------------------------------------------------
# Each object is documented once, in the module that defines it (``ignore-module-all``: a name a
# module re-exports in its __all__ is documented where it is defined, not a second time).
autodoc_default_options = {
    "members": True,
    "undoc-members": False,
    "show-inheritance": True,
    "ignore-module-all": True,
    "member-order": "bysource",
}
autodoc_typehints = "signature"
add_module_names = False  # the page names the module
autodoc_preserve_defaults = True
autodoc_class_signature = "mixed"
autoclass_content = "class"

# napoleon (numpy style) reads only the docstrings that have a numpy section (a heading such as
# ``Parameters`` underlined with dashes): applied to prose, it would take any "words: more
# words" line of an attribute's comment for a type. Types are prose too ("int >= 2",
# "1-D array, τ_c(0)"), so they are set as text, not cross-referenced (use_param/use_rtype off),
# and an ``Attributes`` section is a field list like ``Parameters`` (not attribute entries that
# would describe a dataclass's fields a second time).
NAPOLEON = napoleon.Config(
    napoleon_google_docstring=False,
    napoleon_numpy_docstring=True,
    napoleon_use_param=False,
    napoleon_use_rtype=False,
    napoleon_use_keyword=False,
    napoleon_custom_sections=[("Attributes", "params_style")],
)
_SECTION = re.compile(r"^\s*-{3,}\s*$")

# --- MyST (the docs/*.md pages) ----------------------------------------------------------------
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

# --- nitpicky: every reference resolves, except other projects' (no intersphinx offline) -------
nitpicky = True
_OTHER_PROJECTS = (
    "numpy|np|npt|xarray|xr|scipy|matplotlib|mpl|plt|pandas|dask|distributed|gsd|freud"
)
_STANDARD_LIBRARY = "abc|argparse|collections|fractions|pathlib|typing"
nitpick_ignore_regex = [
    # other projects and the standard library: no inventory can be fetched here
    (r"py:.*", rf"({_OTHER_PROJECTS}|sympy|tqdm|jsonschema|netCDF4|threadpoolctl|mpmath)(\..*)?"),
    (r"py:.*", rf"({_STANDARD_LIBRARY})(\..*)?"),
]

# --- HTML ------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"granulargas {release}"
html_static_path: list[str] = []


# --- the docstrings as reStructuredText ----------------------------------------------------------
# The docstrings are written for ``help()`` too: a ``|`` in their prose is an absolute value or a
# norm (|a2|, |z|, |ε_pade − ε_exact|), never a substitution, so it is escaped outside literals,
# roles, literal blocks and directives before docutils reads it.
_VERBATIM = re.compile(r"``.+?``|:[\w:+-]+:`[^`]*`|`[^`]*`_{0,2}", re.S)


def escape_bars(lines: list[str]) -> list[str]:
    """``lines`` with every ``|`` of prose escaped (``\\|``); inline literals and roles (also
    across lines), literal blocks, directives, doctests, tables and line blocks untouched."""
    verbatim: list[bool] = []
    block_indent: int | None = None  # inside a literal block or a directive's body
    for line in lines:
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None and (not stripped or indent > block_indent):
            verbatim.append(True)
            continue
        block_indent = None
        directive = stripped.startswith(".. ")
        verbatim.append(
            directive
            or stripped.startswith((">>>", "+-", "+="))
            or re.match(r"\|[ -=]", stripped) is not None
        )
        if directive or line.rstrip().endswith("::"):
            block_indent = indent
    out = list(lines)
    start = 0
    while start < len(lines):  # each run of prose lines as one text
        if verbatim[start]:
            start += 1
            continue
        end = start
        while end < len(lines) and not verbatim[end]:
            end += 1
        parts = _VERBATIM.split("\n".join(lines[start:end]))
        spans = _VERBATIM.findall("\n".join(lines[start:end]))
        text = parts[0].replace("|", r"\|")
        for span, part in zip(spans, parts[1:], strict=True):
            text += span + part.replace("|", r"\|")
        out[start:end] = text.split("\n")
        start = end
    return out


def process_docstring(app, what, name, obj, options, lines):
    """autodoc-process-docstring: escape the bars, then napoleon where a numpy section is."""
    new = escape_bars(lines)
    if any(_SECTION.match(line) for line in new):
        new = NumpyDocstring(new, NAPOLEON, app, what, name, obj, options).lines()
    lines[:] = new


# --- the tutorials ------------------------------------------------------------------------------
# The notebooks of notebooks/ as pages, without executing them (the test suite does:
# tests/test_notebooks.py): each becomes tutorials/<name>.md (generated, git-ignored), its
# Markdown cells as they are and its code cells as Python blocks, with a link to the file.
NOTEBOOKS = ROOT / "notebooks"
TUTORIALS = HERE / "tutorials"


def notebook_page(path: Path) -> str:
    """The Markdown page of the notebook at ``path`` (its cells, no outputs)."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    rel = Path("..", "..", "..", "notebooks", path.name).as_posix()
    parts = []
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            parts.append(cell.source)
        elif cell.cell_type == "code":
            parts.append(f"```python\n{cell.source}\n```")
        if k == 0:  # after the title cell: where the notebook is
            parts.append(
                f"*This page shows the notebook {{download}}`notebooks/{path.name} <{rel}>` "
                "without its outputs: run it in Jupyter with the kernel of the project's "
                "`.venv`, or all three with `make test`.*"
            )
    return "\n\n".join(parts) + "\n"


def write_tutorials(app) -> None:
    """builder-inited: (re)write tutorials/<name>.md where a notebook changed."""
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        page = TUTORIALS / f"{path.stem}.md"
        text = notebook_page(path)
        if not page.exists() or page.read_text() != text:
            page.write_text(text)


# --- names re-exported by a package -------------------------------------------------------------
# A package that gathers its modules' API (granulargas: gg.Viscoelastic; granulargas.sweep: run,
# validate, ...; granulargas.theory.stability: critical, transport, ...) is documented where
# each object is defined, once. A reference to the re-exported name (``granulargas.Constant``,
# ``:func:`run``` in the sweep package's docstring) is resolved to that definition: what Python
# resolves it to is what it documents. A name that Python cannot find, or finds only where it
# is not documented (a private helper), still fails the build.


def lookup(path: str):
    """The object that the dotted ``path`` of the package names, or None."""
    parts = path.split(".")
    if parts[0] != "granulargas":
        return None
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def canonical(obj, name: str, domain) -> str | None:
    """Where ``obj``, found as ``name``, is documented: its module and qualified name, or for
    data (no ``__module__``) the one documented object of the same name that is ``obj``."""
    if inspect.ismodule(obj):
        return obj.__name__
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(module, str) and isinstance(qualname, str) and "<locals>" not in qualname:
        return f"{module}.{qualname}"
    last = name.rsplit(".", 1)[-1]
    same = [full for full in domain.objects if full.rsplit(".", 1)[-1] == last
            and full != name and lookup(full) is obj]  # fmt: skip
    return same[0] if len(same) == 1 else None


def resolve_reexport(app, env, node, contnode):
    """missing-reference: a re-exported name of the package, at its definition."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    module, cls = node.get("py:module"), node.get("py:class")
    candidates = [target]
    if module:
        candidates[:0] = (
            [f"{module}.{cls}.{target}", f"{module}.{target}"] if cls else [f"{module}.{target}"]
        )
    domain = env.get_domain("py")
    for name in candidates:
        obj = lookup(name)
        if obj is None:
            continue
        if isinstance(obj, typing.TypeVar):
            return contnode  # a type variable of a signature: no page of its own
        where = canonical(obj, name, domain)
        if where is None or where == name:
            return None
        return domain.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], where, node, contnode
        )
    return None


def setup(app):
    app.connect("missing-reference", resolve_reexport)
    app.connect("autodoc-process-docstring", process_docstring)
    app.connect("builder-inited", write_tutorials)
