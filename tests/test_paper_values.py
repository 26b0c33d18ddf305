"""The paper's printed values are data of the package (granulargas/data/paper_values.toml): the
report's printed columns are filled on every installation, and the stored strings are what
the paper's LaTeX source prints where the file says (checked where the source is available)."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from fractions import Fraction
from importlib import resources
from pathlib import Path

import pytest

import granulargas
from granulargas.report import equations, kinetics, paper

PLACE = ("section", "label", "where")


def _latex() -> str:
    src = paper.source()
    if src is None:
        pytest.skip(
            "the paper's LaTeX source is not available (../shared/paper/ beside the "
            "repository, or $GRANULARGAS_PAPER): the stored values are not checked against it"
        )
    return src.read_text(errors="replace")


def test_every_stored_value_is_what_the_latex_prints_where_the_file_says():
    stored = paper.records()
    parsed = paper.parse_latex(_latex())
    for name, entry in stored["values"].items():
        want = {k: v for k, v in entry.items() if k != "description"}
        assert parsed["values"].get(name) == want, name
    assert set(parsed["values"]) == set(stored["values"])
    for name, entry in stored["tables"].items():
        got = parsed["tables"][name]
        assert {k: got.get(k) for k in PLACE} == {k: entry.get(k) for k in PLACE}, name
        # the file leaves out the entries printed as 0, and only those
        assert {kn: v for kn, v in got["entries"].items() if v != "0"} == entry["entries"], name
    assert set(parsed["tables"]) == set(stored["tables"])


def test_the_checker_sees_a_changed_number_and_a_moved_one():
    tex = _latex()
    assert paper.parse_latex(tex.replace("=1.53445", "=1.53446"))["values"]["Q1"]["printed"] == (
        "1.53446"
    )
    moved = tex.replace(r"\label{u1asympsol}", "")  # U1's equation loses its label
    assert paper.parse_latex(moved)["values"]["U1_PREFACTOR"]["label"] == "a21tlargesol"
    b = paper.parse_latex(tex.replace(r"\frac{567}{12500}\omega_0", r"\frac{567}{12500}\omega_1"))
    assert b["tables"]["B"]["entries"]["12"] != paper.records()["tables"]["B"]["entries"]["12"]


def test_the_checker_on_a_small_source():
    """The rules of :func:`paper.parse_latex` without the paper: the section, the label of the
    equation holding a number or the last one before it, a tabular."""
    tex = "\n".join(
        [
            r"\section{One}",
            r"\begin{equation}\label{x}",
            r"C_1= \frac{a}{b} = 1.25 \end{equation}",
            r"text $C_3=-0.5$, and",
            r"\begin{align}",
            r"{\cal A}_{00}&=0; \quad &{\cal A}_{11}&=-\frac{6}{25}\omega_0 \nonumber\\",
            r"\label{tab} {\cal A}_{20}&=-\omega_1",
            r"\end{align}",
            r"\section*{Unnumbered} \section{Two}",
            r"\begin{tabular}{l} &$C_1=1.3$ \\ \end{tabular}",
        ]
    )
    got = paper.parse_latex(tex)
    assert got["values"] == {
        "C1": {"printed": "1.25", "section": 1, "label": "x", "where": "in"},
        "C3": {"printed": "-0.5", "section": 1, "label": "x", "where": "after"},
        "C1_conclusion": {"printed": "1.3", "section": 2, "where": "table"},
    }
    assert got["tables"] == {
        "A": {
            "entries": {"00": "0", "11": "-6/25", "20": "-1"},
            "section": 1,
            "label": "tab",
            "where": "in",
        }
    }


def test_without_the_latex_every_printed_value_is_there(tmp_path):
    """The fix of issue 16: a fresh process that cannot find the paper's source still has
    every printed value (they used to be None there, and the report's columns empty)."""
    env = {**os.environ, "GRANULARGAS_PAPER": str(tmp_path / "nonexistent")}
    probe = (
        "import json; from granulargas.report import paper; "
        "print(json.dumps([str(paper.source()), paper.printed_values(), "
        "{k: {f'{a}{b}': v for (a, b), v in t.items()} for k, t in paper.printed_tables().items()}"
        "]))"
    )
    res = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    src, values, tables = json.loads(res.stdout)
    assert src == "None"
    stored = paper.records()
    assert values == {name: e["printed"] for name, e in stored["values"].items()}
    assert all(isinstance(v, str) and v for v in values.values()), values
    assert tables == {name: e["entries"] for name, e in stored["tables"].items()}


def test_the_file_is_a_regular_file_of_the_package_with_its_header():
    data = resources.files("granulargas").joinpath("data", paper.DATA_FILE)
    assert not Path(str(data)).is_symlink()
    head = data.read_text(encoding="utf-8").split("\n\n")[0]
    for words in ("as printed", "for comparison only", "Never used as a constant", "errata"):
        assert words in head, words
    # every value parses as a number, every table entry as a fraction
    assert all(float(v) for v in paper.printed_values().values())
    assert all(Fraction(v) for t in paper.printed_tables().values() for v in t.values())


def _names_read_by_the_report() -> set[str]:
    """The constant keys the report's modules take from ``paper.printed_values()`` (read from
    the source, ``ast``), and the names of the constants it compares in a loop."""
    names = set(kinetics.COMPARED_CONSTANTS.values())
    for path in sorted((Path(granulargas.__file__).parent / "report").glob("*.py")):
        for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            bound = {
                t.id
                for node in ast.walk(fn)
                if isinstance(node, ast.Assign)
                and isinstance(node.value, ast.Call)
                and getattr(node.value.func, "attr", None) == "printed_values"
                for t in node.targets
                if isinstance(t, ast.Name)
            }
            names |= {
                node.slice.value
                for node in ast.walk(fn)
                if isinstance(node, ast.Subscript)
                and isinstance(node.value, ast.Name)
                and node.value.id in bound
                and isinstance(node.slice, ast.Constant)
            }
    return names


def test_the_stored_names_are_the_ones_the_report_uses():
    assert set(paper.printed_values()) == _names_read_by_the_report()
    assert set(paper.printed_values()) == set(paper.PATTERNS)  # and each has its checker
    assert set(paper.printed_tables()) == {"A", "B"}  # kinetics.section's two tables
    for kind in ("values", "tables"):
        for name, entry in paper.records()[kind].items():
            assert entry["where"] in ("in", "after", "table"), name
            assert entry["description"], name
            if "label" in entry:  # a label is an equation of the paper (with its number)
                assert equations.number(entry["label"]) > 0, name
            else:
                assert entry["where"] == "table", name
