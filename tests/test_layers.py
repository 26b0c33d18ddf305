"""The package's shape: layers that import one way, no circles, no private names across modules.

The imports are read from the source (``ast``), lazy ones inside functions included, so the
shape is checked without importing anything. The layers, lowest first:

0. foundation: ``_core`` (the compiled Rust core), ``checks``, ``io``, ``kinds``
1. mechanics: ``restitution``, ``contact``, ``models``, ``forcing``, ``mixture``
2. ``theory``
3. ``engines``
4. ``analysis``
5. ``report``
6. the top: ``sweep``, ``bench``, ``cli``, ``__main__`` and the package's ``__init__``

A module may import modules of its own layer and of lower ones, never of a higher one.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

import granulargas

PACKAGE = Path(granulargas.__file__).resolve().parent

LAYERS = (
    (
        "foundation",
        ("granulargas._core", "granulargas.checks", "granulargas.io", "granulargas.kinds"),
    ),
    (
        "mechanics",
        (
            "granulargas.restitution",
            "granulargas.contact",
            "granulargas.models",
            "granulargas.forcing",
            "granulargas.mixture",
        ),
    ),
    ("theory", ("granulargas.theory",)),
    ("engines", ("granulargas.engines",)),
    ("analysis", ("granulargas.analysis",)),
    ("report", ("granulargas.report",)),
    ("top", ("granulargas.sweep", "granulargas.bench", "granulargas.cli", "granulargas.__main__")),
)
#: The one private name other modules may import: the compiled core is private to the
#: package, and every layer that calls Rust goes through it.
PRIVATE_ALLOWED = {"granulargas._core"}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def package_modules(root: Path) -> dict[str, Path]:
    """Every module of the package at ``root``: dotted name → file (the compiled core, which
    has no source, as ``None``)."""
    out = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    out.update({f"{root.name}.{p.name.split('.')[0]}": None for p in root.glob("_core.*")})
    return out


def imports_of(path: Path, name: str, modules: dict) -> list[tuple[str, str | None, int]]:
    """``(module imported, name taken from it or None, line)`` for every import of the package
    in ``path`` (module ``name``), relative ones resolved, lazy ones included."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    top = next(iter(modules)).split(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names if a.name.split(".")[0] == top]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                src = ".".join(base + ([node.module] if node.module else []))
            else:
                src = node.module or ""
            if src.split(".")[0] != top:
                continue
            for a in node.names:
                sub = f"{src}.{a.name}"
                # `from pkg import module` imports the module; `from module import name` a name
                out.append(
                    (sub, None, node.lineno) if sub in modules else (src, a.name, node.lineno)
                )
    return out


def graph(root: Path) -> dict[str, set[str]]:
    modules = package_modules(root)
    return {
        m: {src for src, _, _ in imports_of(p, m, modules) if src in modules and src != m}
        for m, p in modules.items()
        if p is not None
    }


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of ``g`` (one per strongly connected component of two or more
    modules, or a module that imports itself), by Tarjan's algorithm."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in g.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def private_imports(root: Path) -> list[str]:
    """Private names (``_x``, not dunders) that a module takes from another module of the
    package: ``from m import _x``, ``import m._x``, or ``m._x`` on an imported module ``m``."""
    modules = package_modules(root)
    bad = []
    for me, path in modules.items():
        if path is None:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        bound = {}  # local name → module of the package
        for src, taken, line in imports_of(path, me, modules):
            leaf = (taken or src).rpartition(".")[2]
            if taken is None and src in modules:
                if src in PRIVATE_ALLOWED:
                    continue
                if any(p.startswith("_") and not p.startswith("__") for p in src.split(".")):
                    bad.append(f"{me}:{line} imports private module {src}")
            elif leaf.startswith("_") and not leaf.startswith("__") and src != me:
                bad.append(f"{me}:{line} imports {src}.{leaf}")
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                for a in node.names:
                    bound[a.asname or a.name] = a.name
            elif isinstance(node, ast.Import):
                for a in node.names:
                    bound[a.asname or a.name.split(".")[0]] = a.name
        module_leaves = {m.rpartition(".")[2] for m in modules}
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in bound
                and bound[node.value.id].rpartition(".")[2] in module_leaves
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                bad.append(f"{me}:{node.lineno} uses {node.value.id}.{node.attr}")
    return bad


def layer_of(module: str) -> int:
    if module == "granulargas":
        return len(LAYERS) - 1
    for k, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return k
    raise KeyError(module)


def upward_imports(root: Path) -> list[str]:
    return [
        f"{m} ({LAYERS[layer_of(m)][0]}) imports {d} ({LAYERS[layer_of(d)][0]})"
        for m, deps in graph(root).items()
        for d in sorted(deps)
        if layer_of(d) > layer_of(m)
    ]


#: What formats text for a report: the report layer (its table helper
#: ``granulargas.report.tables`` included) and the text-formatting libraries. The theory
#: computes numbers; the report writes them.
REPORT_FORMATTERS = (
    "granulargas.report",
    "granulargas.report.tables",
    "markdown",
    "tabulate",
    "rich",
    "jinja2",
)


def _formats(module: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in REPORT_FORMATTERS)


def report_text_in_theory(root: Path) -> list[str]:
    """Where a module of ``root``'s ``theory`` formats text for a report: an import of a
    :data:`REPORT_FORMATTERS` module (relative and lazy ones included), or a string constant
    (f-strings' literal parts included) holding a Markdown table rule ``|---`` or starting
    with ``| `` (a table row)."""
    modules = package_modules(root)
    bad = []
    for path in sorted((root / "theory").rglob("*.py")):
        me = module_name(path, root)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        imported = [(src, line) for src, _, line in imports_of(path, me, modules)]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                imported += [(a.name, node.lineno) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                imported.append((node.module, node.lineno))
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                if "|---" in node.value or node.value.startswith("| "):
                    bad.append(f"{me}:{node.lineno} has Markdown table text {node.value[:40]!r}")
        bad += sorted({f"{me}:{line} imports {src}" for src, line in imported if _formats(src)})
    return bad


def test_the_theory_never_formats_report_text():
    """Tables and other report text are written in the report layer, from the numbers the
    theory returns (stricter than the layers: no text-formatting library either)."""
    assert report_text_in_theory(PACKAGE) == []


def test_the_report_text_check_sees_imports_and_tables(tmp_path):
    """The check is not blind: each way of formatting report text in theory is caught, and
    numbers, pipes inside text and ordinary docstrings are not."""
    root = tmp_path / "granulargas"
    files = {
        "__init__.py": "",
        "report/__init__.py": "",
        "report/tables.py": "def markdown(h, r):\n    return []\n",
        "theory/__init__.py": "",
        "theory/a.py": "from granulargas.report.tables import markdown\n",
        "theory/b.py": "def f():\n    from ..report import tables\n",
        "theory/c.py": "import markdown\nfrom rich.table import Table\n",
        "theory/d.py": "def f(x):\n    return [f'| {x:g} |', '|---|']\n",
        "theory/e.py": '"""ε in (0, 1]: a | b is fine."""\nX = " | ".join(["1", "2"])\n',
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text))
    bad = report_text_in_theory(root)
    assert "granulargas.theory.a:1 imports granulargas.report.tables" in bad
    assert "granulargas.theory.b:2 imports granulargas.report.tables" in bad
    assert "granulargas.theory.c:1 imports markdown" in bad
    assert "granulargas.theory.c:2 imports rich.table" in bad
    assert sum(b.startswith("granulargas.theory.d:2 has Markdown") for b in bad) == 2
    assert not [b for b in bad if b.startswith("granulargas.theory.e")]


def test_every_module_has_a_layer():
    unplaced = []
    for m in package_modules(PACKAGE):
        if m == "granulargas":
            continue
        try:
            layer_of(m)
        except KeyError:
            unplaced.append(m)
    assert unplaced == []


def test_no_import_circles():
    assert cycles(graph(PACKAGE)) == []


def test_no_private_name_is_imported_across_modules():
    assert private_imports(PACKAGE) == []


def test_layers_import_one_way():
    assert upward_imports(PACKAGE) == []


@pytest.mark.parametrize("sub", ["theory", "engines", "analysis", "report"])
def test_each_layer_says_what_it_is_and_what_it_may_import(sub):
    doc = ast.get_docstring(ast.parse((PACKAGE / sub / "__init__.py").read_text()))
    assert doc and "May import" in doc and len(doc) > 200


def test_the_checks_see_a_circle_a_private_import_and_an_upward_import(tmp_path):
    """The checks are not blind: a small package with one of each fault is caught."""
    root = tmp_path / "granulargas"
    files = {
        "__init__.py": "",
        "checks.py": "from granulargas import restitution\n",  # foundation → mechanics
        "restitution.py": "def f():\n    from granulargas import contact\n",
        "contact.py": "from granulargas.restitution import f\nfrom granulargas.models import _p\n",
        "models.py": "_p = 1\nfrom granulargas import contact\nx = contact._hidden\n",
        "theory/__init__.py": "",
        "theory/sonine.py": "from . import moments\n",
        "theory/moments.py": "from .sonine import _c\n",
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text))
    g = graph(root)
    assert g["granulargas.theory.moments"] == {"granulargas.theory.sonine"}
    assert sorted(map(tuple, cycles(g))) == [
        ("granulargas.contact", "granulargas.models", "granulargas.restitution"),
        ("granulargas.theory.moments", "granulargas.theory.sonine"),
    ]
    bad = private_imports(root)
    assert any("imports granulargas.models._p" in b for b in bad)
    assert any("imports granulargas.theory.sonine._c" in b for b in bad)
    assert any("uses contact._hidden" in b for b in bad)
    assert upward_imports(root) == [
        "granulargas.checks (foundation) imports granulargas.restitution (mechanics)"
    ]


def test_the_public_api_users_script_against_keeps_working():
    """The names the README and the docs promise at the top of the package (issue 16 moved the
    modules into layers; these stay where users find them)."""
    import granulargas as gg
    from granulargas import cli, sweep
    from granulargas.engines import dsmc, edmd
    from granulargas.theory import kinetics

    assert gg.kinetics is kinetics and callable(gg.kinetics.solve)
    assert gg.dsmc is dsmc and callable(gg.dsmc.simulate) and callable(gg.dsmc.log_times)
    assert gg.edmd is edmd and callable(gg.edmd.simulate)
    assert gg.sweep is sweep and callable(gg.sweep.run)
    assert callable(gg.restitution.epsilon)
    for name in ("Material", "Contact", "Viscoelastic", "Constant"):
        assert name in gg.__all__ and isinstance(getattr(gg, name), type)
    assert gg.Viscoelastic is gg.models.Viscoelastic and gg.Contact is gg.contact.Contact
    assert cli.main(["restitution", "--beta", "0.1"]) == 0
