"""The how-to pages run: every ```python block of README.md and docs/*.md is executed (the
blocks of one page in order, in one namespace, in a scratch folder), and every ```toml block
of a sweep page is a valid sweep config."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```$", text, re.S | re.M)


WITH_PYTHON = [p for p in PAGES if _blocks(p.read_text(), "python")]


def test_the_how_to_pages_have_code():
    names = {p.name for p in WITH_PYTHON}
    for page in ("README.md", "restitution.md", "kinetics.md", "dsmc.md", "edmd.md",
                 "reproduce.md", "sweep.md"):  # fmt: skip
        assert page in names, page


@pytest.mark.parametrize("page", WITH_PYTHON, ids=lambda p: p.name)
def test_python_blocks_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {"__name__": "__docs__"}
    for k, code in enumerate(_blocks(page.read_text(), "python")):
        exec(compile(code, f"{page.name} (python block {k + 1})", "exec"), namespace)


@pytest.mark.parametrize(
    "page", [p for p in PAGES if _blocks(p.read_text(), "toml")], ids=lambda p: p.name
)
def test_toml_blocks_are_valid_sweep_configs(page):
    from granulargas import sweep

    for text in _blocks(page.read_text(), "toml"):
        cfg = sweep.validate(tomllib.loads(text))
        assert len(sweep.members(cfg)) >= 1
