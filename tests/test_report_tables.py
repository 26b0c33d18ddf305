"""Every Markdown table of the package is built by :func:`granulargas.report.tables.markdown`:
no module but ``report/tables.py`` writes a table row ("| a | b |") or rule ("|---|") itself."""

from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "granulargas"
#: The start of a hand-built row or rule: "|---", "|:---", or "| " followed later by " |".
ROW = re.compile(r"^\s*\|(?::?-{3}|\s.*\s\|)")


def _leading_text(node: ast.AST) -> tuple[str, str] | None:
    """The text a string literal or f-string starts with, and the text to match: an f-string's
    with " |" added, since its row's end is formatted (None: no text, or it starts with a
    value)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value, node.value
    if isinstance(node, ast.JoinedStr) and node.values:
        first = node.values[0]
        if isinstance(first, ast.Constant) and isinstance(first.value, str):
            return first.value, first.value + " |"
    return None


def hand_built_rows(package: Path) -> list[str]:
    """``path:line: text`` of every string in ``package``'s modules (but ``report/tables.py``)
    that starts like a Markdown table's row or rule."""
    hits = []
    for path in sorted(package.rglob("*.py")):
        if path.relative_to(package).as_posix() == "report/tables.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            found = _leading_text(node)
            if found is not None and ROW.match(found[1]):
                text = found[0]
                hits.append(f"{path.relative_to(package.parent)}:{node.lineno}: {text[:60]!r}")
    return hits


def test_every_table_goes_through_the_one_helper():
    hits = hand_built_rows(PACKAGE)
    assert not hits, "tables built by hand (use report.tables.markdown):\n" + "\n".join(hits)


def test_the_scan_finds_a_hand_built_table(tmp_path):
    pkg = tmp_path / "granulargas"
    (pkg / "report").mkdir(parents=True)
    (pkg / "report" / "tables.py").write_text('RULE = "|---|---|"\n')  # the helper's own
    (pkg / "report" / "part.py").write_text(
        'HEAD = ["| a | b |", "|---|---|"]\n'
        "def row(x):\n"
        '    return f"| {x} | {x} |"\n'
        'NOT_A_TABLE = ["|z| <= 3", "(\\"max\\" | \\"min\\")", " | ".join]\n'
    )
    assert hand_built_rows(pkg) == [
        "granulargas/report/part.py:1: '| a | b |'",
        "granulargas/report/part.py:1: '|---|---|'",
        "granulargas/report/part.py:3: '| '",
    ]
