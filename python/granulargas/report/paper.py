"""The printed values of the paper, read from its LaTeX source for the comparison columns of
the reproduction (never used in a computation; every constant is computed from its closed
form). The source is looked up in ``$GRANULARGAS_PAPER`` (a .tex file or a folder) or in
``../shared/paper/`` beside the repository; without it the printed columns stay empty."""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

#: name → regular expression whose first group is the printed number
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


def _source() -> Path | None:
    env = os.environ.get("GRANULARGAS_PAPER")
    candidates = [Path(env)] if env else []
    root = Path(__file__).resolve().parents[3]
    candidates += [root.parent / "shared" / "paper", root / "shared" / "paper"]
    for c in candidates:
        if c.is_file():
            return c
        if c.is_dir():
            files = sorted(c.glob("*.tex"))
            if files:
                return files[0]
    return None


@cache
def printed_values() -> dict[str, str | None]:
    """The printed numbers (as printed, strings) by name; None where not found."""
    src = _source()
    text = src.read_text(errors="replace") if src else ""
    out: dict[str, str | None] = {}
    for name, pattern in PATTERNS.items():
        m = re.search(pattern, text, flags=re.DOTALL)
        out[name] = m.group(1) if m else None
    return out
