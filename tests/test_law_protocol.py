"""The restitution law is one concept: outside ``granulargas.models`` no module branches on a
law's type. Checked on the syntax tree of every module: no ``isinstance``/``issubclass``
against a law class, no ``type(x) is ...``, and no comparison with a law's kind string
(``law.kind == "power"``, ``kind in ("constant", "viscoelastic")``, ``match`` on a kind)."""

import ast
import pathlib

import pytest

from granulargas import models

PACKAGE = pathlib.Path(models.__file__).parent
#: where a law may be taken apart by type: the laws' own module
ALLOWED = {"models.py"}
LAW_CLASSES = {
    name
    for name, obj in vars(models).items()
    if isinstance(obj, type) and issubclass(obj, models.RestitutionLaw)
} - {"RestitutionLaw"}
KINDS = set(models.kinds())


def _names(node) -> set[str]:
    """Class names an isinstance's second argument mentions (Name, models.X, tuples)."""
    if isinstance(node, ast.Name):
        return {node.id}
    if isinstance(node, ast.Attribute):
        return {node.attr}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return set().union(*(_names(e) for e in node.elts)) if node.elts else set()
    return set()


def _strings(node) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return set().union(*(_strings(e) for e in node.elts)) if node.elts else set()
    return set()


def violations(source: str, filename: str = "<string>") -> list[str]:
    """Every type switch on a law in ``source``: 'line: what'."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("isinstance", "issubclass")
            and len(node.args) == 2
            and _names(node.args[1]) & LAW_CLASSES
        ):
            found.append(f"{node.lineno}: {node.func.id} against a law class")
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if set().union(*(_strings(s) for s in sides)) & KINDS:
                found.append(f"{node.lineno}: comparison with a law kind")
            if any(isinstance(op, (ast.Is, ast.IsNot)) for op in node.ops) and any(
                _names(s) & LAW_CLASSES for s in sides
            ):
                found.append(f"{node.lineno}: identity test against a law class")
        if isinstance(node, ast.match_case):
            for sub in ast.walk(node.pattern):
                if isinstance(sub, ast.MatchValue) and _strings(sub.value) & KINDS:
                    found.append(f"{sub.lineno}: match on a law kind")
                if isinstance(sub, ast.MatchClass) and _names(sub.cls) & LAW_CLASSES:
                    found.append(f"{sub.lineno}: match on a law class")
    return found


def test_the_checker_sees_every_form_of_a_type_switch():
    bad = [
        "isinstance(r, models.Constant)",
        "isinstance(r, (int, Viscoelastic))",
        "issubclass(cls, models.PowerLaw)",
        "type(r) is models.Tabulated",
        "d['restitution'] == 'constant'",
        "kind in ('viscoelastic', 'x')",
        "match k:\n    case 'power':\n        pass",
        "match r:\n    case models.Constant(epsilon=e):\n        pass",
    ]
    for src in bad:
        assert violations(src), src
    fine = [
        "isinstance(r, models.RestitutionLaw)",
        "isinstance(x, float)",
        "law.constant_epsilon is not None",
        "model == 'paper'",
    ]
    for src in fine:
        assert not violations(src), src
    assert {"constant", "viscoelastic", "power", "table", "elastic_plastic"} <= KINDS


@pytest.mark.parametrize(
    "path",
    sorted(p for p in PACKAGE.rglob("*.py") if p.relative_to(PACKAGE).as_posix() not in ALLOWED),
    ids=lambda p: p.relative_to(PACKAGE).as_posix(),
)
def test_no_module_outside_models_branches_on_a_laws_type(path):
    found = violations(path.read_text(), str(path))
    assert not found, f"{path.relative_to(PACKAGE)} switches on a law's type:\n" + "\n".join(found)
