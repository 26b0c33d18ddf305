"""The paper's equation numbers as a reader finds them in the printed paper, for the report's
references to equations (the LaTeX source names equations by labels such as ``genseteq1``,
which a reader of the paper cannot look up).

:data:`EQUATION_NUMBERS` is stored data: it was computed once by :func:`equation_numbers` from
the paper's LaTeX source (the class numbers equations consecutively, (1) to (94), through
``equation``, ``multline``, ``eqnarray`` and ``align``; a row with ``\\nonumber`` has no number)
and ``tests/test_report.py`` checks it against the source whenever that is available.
"""

from __future__ import annotations

import re

#: LaTeX label → printed equation number (from :func:`equation_numbers`, see above).
EQUATION_NUMBERS: dict[str, int] = {
    "condition": 4,
    "eldiss": 5,
    "A": 6,
    "1conditionres": 7,
    "Hertzlaw": 8,
    "eps15": 9,
    "epsC1C2": 10,
    "C1C2": 12,
    "directcoll": 14,
    "inversecoll": 15,
    "collint": 16,
    "chi": 20,
    "deraver": 21,
    "deftemp1": 24,
    "deftemp": 25,
    "veldis": 26,
    "Soninexp": 27,
    "Soninortog": 28,
    "Soninfewfirst": 29,
    "genscal": 30,
    "genSoninexp": 31,
    "geneqveldis": 32,
    "dimlcolint": 34,
    "chiscal": 35,
    "deltaprime": 36,
    "mup": 37,
    "dTdt": 38,
    "momeq": 39,
    "nukp": 40,
    "cpdef": 41,
    "eqa2": 42,
    "mupa2": 45,
    "mu2A": 46,
    "A1A6": 47,
    "mu4A": 50,
    "B4B6": 51,
    "genseteq1": 52,
    "genseteq2": 53,
    "tau0": 54,
    "expudel": 58,
    "expadel": 59,
    "a20tsmall": 60,
    "T(t)del1": 61,
    "a21gensolLi": 62,
    "w(t)": 63,
    "a21tsmallsol": 65,
    "a21tlargesol": 67,
    "u1asympsol": 68,
    "veldiscgg1": 69,
    "Jdiff": 70,
    "Dgen": 71,
    "Dgengen": 72,
    "delR": 73,
    "L": 74,
    "Tij": 75,
    "derA": 77,
    "evolA": 78,
    "evolAA": 79,
    "molchaos": 80,
    "AAexp": 81,
    "ALA": 82,
    "vvexp": 83,
    "vTv": 84,
    "tEt": 85,
    "tauva": 86,
    "Difvel": 87,
    "Difviatau": 88,
    "Diffinal": 89,
    "dRasym": 91,
    "ineq": 92,
    "drcons": 94,
}


def number(label: str) -> int:
    """The printed number of the equation labelled ``label`` in the LaTeX source."""
    try:
        return EQUATION_NUMBERS[label]
    except KeyError:
        raise ValueError(f"equation label {label!r} is not in the paper") from None


def ref(*labels: str) -> str:
    """``"eq. (52)"`` or ``"eqs. (52) and (53)"``: a reference a reader can follow."""
    nums = [f"({number(lab)})" for lab in labels]
    if len(nums) == 1:
        return f"eq. {nums[0]}"
    return "eqs. " + ", ".join(nums[:-1]) + " and " + nums[-1]


_LABEL = r"`([^`\s]+)`"
_CITATION = re.compile(
    r"\b(eqs?\.|[Ee]quations?)(\s+)(" + _LABEL + r"(?:(?:,\s*|\s+and\s+)" + _LABEL + r")*)"
)


def cite(text: str) -> str:
    """``text`` with every reference by label (``eq. `tauva```, ``eqs. `a`, `b```) replaced by
    the printed numbers (``eq. (86)``); labels that are not equations of the paper are kept."""

    def one(m: re.Match) -> str:
        return f"({EQUATION_NUMBERS[m.group(1)]})" if m.group(1) in EQUATION_NUMBERS else m.group(0)

    def many(m: re.Match) -> str:
        return m.group(1) + m.group(2) + re.sub(_LABEL, one, m.group(3))

    return _CITATION.sub(many, text)


_ENV = re.compile(
    r"\\begin\{(equation|multline|eqnarray|align|gather)(\*?)\}(.*?)\\end\{\1\2\}", re.S
)


def equation_numbers(tex: str) -> dict[str, int]:
    """Label → number from the LaTeX source: equations numbered consecutively from 1 in the
    order they appear (comments removed); ``equation`` and ``multline`` have one number, each
    row (``\\\\``) of ``eqnarray``, ``align`` and ``gather`` one unless it has ``\\nonumber`` or
    ``\\notag``; starred environments none. A label in an unnumbered row names the
    environment's next numbered row (amsmath keeps it until a number is made)."""
    tex = re.sub(r"(?<!\\)%.*", "", tex)
    out: dict[str, int] = {}
    n = 0
    for m in _ENV.finditer(tex):
        env, star, body = m.groups()
        if star:
            continue
        rows = [body] if env in ("equation", "multline") else re.split(r"\\\\", body)
        pending: list[str] = []
        for row in rows:
            pending += re.findall(r"\\label\{([^}]*)\}", row)
            if env in ("equation", "multline") or not re.search(r"\\(nonumber|notag)\b", row):
                n += 1
                out.update(dict.fromkeys(pending, n))
                pending = []
        out.update(dict.fromkeys(pending, n))  # a label in a trailing unnumbered row
    return out
