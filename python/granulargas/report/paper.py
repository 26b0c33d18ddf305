"""The printed values of the paper, for the comparison columns of the reproduction (never used
in a computation; every constant is computed from its closed form).

They are stored data, ``granulargas/data/paper_values.toml`` (shipped with the package, read
through importlib.resources): each value as printed, with the section and the LaTeX label
that locate it, so that the report has them on every installation. :func:`parse_latex` reads
the same entries from the paper's LaTeX source; it is the check of the stored file
(``tests/test_paper_values.py``), run wherever the source is available (:func:`source`), and
is not used at run time.
"""

from __future__ import annotations

import os
import re
import tomllib
from functools import cache
from importlib import resources
from pathlib import Path

#: The stored printed values, a file of the package's data folder.
DATA_FILE = "paper_values.toml"

#: name → regular expression whose first group is the printed number in the LaTeX source
#: (the checker's, :func:`parse_latex`).
PATTERNS = {
    "C1": r"C_1=\s*\\frac\{.*?\}\s*=\s*(-?\d+\.\d+)",
    "C1_conclusion": r"&\$C_1=(-?\d+\.\d+)\$",
    "C3": r"C_3=(-?\d+\.\d+)",
    "C4": r"C_4=(-?\d+\.\d+)",
    "OMEGA0": r"\\omega_0 &\\equiv&.*?=(\d+\.\d+)",
    "OMEGA1": r"\\omega_1 &\\equiv&.*?=(\d+\.\d+)",
    "Q0": r"q_0&=&.*?=(\d+\.\d+)",
    "Q1": r"q_1 &\\equiv&.*?=(\d+\.\d+)",
    "H": r"h \\equiv.*?=(\d+\.\d+)",
    "B_TAIL": r"\$b=\\sqrt\{\\pi/2\}.*?=(\d+\.\d+)",
    "U1_PREFACTOR": r"\(t/\\tau_0\)\^\{-11/6\}=\s*(\d+\.\d+)",
    "D_PREFACTOR_PAPER": r"\\frac\{21\}\{400\}h \\right\)=(\d+\.\d+)",
}

#: The unit of the row k of the tables A_kn, B_kn as the source prints it (stripped from the
#: stored entries).
TABLE_UNITS = {"0": r"\sqrt{2 \pi}", "1": r"\omega_0", "2": r"\omega_1"}


@cache
def _stored() -> dict:
    text = resources.files("granulargas").joinpath("data", DATA_FILE).read_text(encoding="utf-8")
    return tomllib.loads(text)


def records() -> dict[str, dict]:
    """The stored file: ``{"values": name → entry, "tables": name → entry}``, each entry with
    ``printed`` (``entries`` for a table), ``section``, ``label`` (where it has one),
    ``where`` and ``description`` (a fresh copy on every call)."""
    data = _stored()
    return {
        kind: {name: dict(entry) for name, entry in data[kind].items()}
        for kind in ("values", "tables")
    }


def printed_values() -> dict[str, str]:
    """The printed numbers (as printed, strings) by name, from the stored file."""
    return {name: entry["printed"] for name, entry in _stored()["values"].items()}


def printed_tables() -> dict[str, dict[tuple[int, int], str]]:
    """The printed tables ``"A"``, ``"B"``: (k, n) → the entry as printed, without its unit
    (a fraction as ``"a/b"``), from the stored file."""
    return {
        name: {(int(kn[0]), int(kn[1])): v for kn, v in entry["entries"].items()}
        for name, entry in _stored()["tables"].items()
    }


def source() -> Path | None:
    """The paper's LaTeX source, for checks of the stored values: ``$GRANULARGAS_PAPER`` (a
    .tex file or a folder of them) where it is set, else ``../shared/paper/`` beside the
    repository; None where there is none."""
    env = os.environ.get("GRANULARGAS_PAPER")
    if env:
        candidates = [Path(env)]
    else:
        root = Path(__file__).resolve().parents[3]
        candidates = [root.parent / "shared" / "paper", root / "shared" / "paper"]
    for c in candidates:
        if c.is_file():
            return c
        if c.is_dir():
            files = sorted(c.glob("*.tex"))
            if files:
                return files[0]
    return None


_LABEL = re.compile(r"\\label\{([^}]*)\}")
_SECTION = re.compile(r"\\section\{")
_MATH = re.compile(
    r"\\begin\{(equation|multline|eqnarray|align|gather)(\*?)\}(.*?)\\end\{\1\2\}", re.S
)
_TABULAR = re.compile(r"\\begin\{tabular\}.*?\\end\{tabular\}", re.S)
_TABLE_ENTRY = re.compile(
    r"\{\\cal ([AB])\}_\{(\d)(\d)\}\s*&=\s*(.*?)\s*(?=;|\\\\|\\nonumber|\n|$)", re.M
)


def _place(tex: str, pos: int) -> dict:
    """Where ``pos`` is in ``tex``: ``section`` (the number of the ``\\section`` holding it),
    ``label`` and ``where`` as in the stored file."""
    starts = [m.start() for m in _SECTION.finditer(tex, 0, pos)]
    section, start = len(starts), (starts[-1] if starts else 0)
    for m in _MATH.finditer(tex):
        if m.start() <= pos < m.end():
            inside = _LABEL.findall(m.group(0))
            if inside:
                return {"section": section, "label": inside[0], "where": "in"}
    if any(m.start() <= pos < m.end() for m in _TABULAR.finditer(tex)):
        return {"section": section, "where": "table"}
    before = _LABEL.findall(tex, start, pos)
    if before:
        return {"section": section, "label": before[-1], "where": "after"}
    return {"section": section, "where": "text"}


def _table_entry(k: str, latex: str) -> str:
    """A table entry as stored: its row's unit stripped, ``\\frac{a}{b}`` as ``a/b``."""
    s = latex.replace(TABLE_UNITS[k], "") if latex != "0" else latex
    s = re.sub(r"\\frac\{(\d+)\}\{(\d+)\}", r"\1/\2", s).replace(r"\,", "").strip()
    return s + "1" if s in ("", "-") else s


def parse_latex(tex: str) -> dict[str, dict]:
    """The printed values read from the LaTeX source ``tex``, in the shape of :func:`records`
    without the descriptions: ``{"values": name → {printed, section, label, where},
    "tables": name → {entries, section, label, where}}``; a value whose pattern does not
    match is absent. A table entry whose unit is not its row's keeps the unit (and so
    differs from the stored one); a table whose entries lie in different places has
    ``where = "scattered"``. The check of the stored file; not used at run time."""
    values = {}
    for name, pattern in PATTERNS.items():
        m = re.search(pattern, tex, flags=re.DOTALL)
        if m:
            values[name] = {"printed": m.group(1), **_place(tex, m.start(1))}
    entries: dict[str, dict[str, str]] = {}
    places: dict[str, list[dict]] = {}
    for m in _TABLE_ENTRY.finditer(tex):
        name, k, n, latex = m.groups()
        entries.setdefault(name, {})[k + n] = _table_entry(k, latex)
        places.setdefault(name, []).append(_place(tex, m.start()))
    tables = {}
    for name, found in places.items():
        place = found[0] if all(p == found[0] for p in found) else {"where": "scattered"}
        tables[name] = {"entries": entries[name], **place}
    return {"values": values, "tables": tables}
