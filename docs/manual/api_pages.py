"""Write the API reference's pages: one ``docs/manual/api/<module>.rst`` per public module of
the package (an ``automodule`` directive; a page that already has more than the directive is
kept as it is) and the toctrees of ``docs/manual/api/index.md`` by layer, each package first,
then its modules in the order its docstring names them. Pages of modules that no longer exist
are removed. Run it after adding, moving or removing a module::

    .venv/bin/python docs/manual/api_pages.py

``tests/test_manual.py`` fails, naming this script, when a public module has no page.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

API = Path(__file__).resolve().parent / "api"

#: The toctrees of the index, by layer (ARCHITECTURE.md): caption → the packages and modules
#: listed in it (a package brings its modules after it).
LAYERS = (
    ("Top", ("granulargas", "granulargas.sweep*", "granulargas.bench", "granulargas.cli*")),
    (
        "Foundation and mechanics",
        (
            "granulargas.checks",
            "granulargas.io",
            "granulargas.kinds",
            "granulargas.restitution",
            "granulargas.contact",
            "granulargas.models",
            "granulargas.forcing",
            "granulargas.mixture",
        ),
    ),
    ("Theory", ("granulargas.theory*",)),
    ("Engines", ("granulargas.engines*",)),
    ("Analysis", ("granulargas.analysis*",)),
    ("Report", ("granulargas.report*",)),
)


def modules(package: str) -> list[str]:
    """``package`` and its public modules, in the order its docstring names them
    (``:mod:`.name```), the others after them alphabetically."""
    pkg = importlib.import_module(package)
    found = [m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_")]
    order = re.findall(r":mod:`[~.]*(?:[\w.]*\.)?(\w+)`", pkg.__doc__ or "")
    ranked = sorted(found, key=lambda n: (order.index(n) if n in order else len(order), n))
    return [package, *(f"{package}.{n}" for n in ranked)]


def write_page(name: str) -> None:
    page = API / f"{name}.rst"
    title = f"``{name}``"
    text = f"{title}\n{'=' * len(title)}\n\n.. automodule:: {name}\n"
    if page.exists() and page.read_text().strip() != text.strip():
        return  # a page with more than the directive is kept
    page.write_text(text)


def toctree(caption: str, names: list[str]) -> str:
    body = "\n".join(names)
    return f"```{{toctree}}\n:caption: {caption}\n:maxdepth: 1\n\n{body}\n```\n"


def main() -> None:
    index = API / "index.md"
    head = index.read_text().split("```{toctree}")[0]
    trees, listed = [], []
    for caption, entries in LAYERS:
        names = []
        for entry in entries:
            names += modules(entry[:-1]) if entry.endswith("*") else [entry]
        for name in names:
            write_page(name)
        listed += names
        trees.append(toctree(caption, names))
    index.write_text(head + "\n".join(trees))
    for page in API.glob("*.rst"):
        if page.stem not in listed:
            print(f"removed {page.name} (no such module)")
            page.unlink()


if __name__ == "__main__":
    main()
