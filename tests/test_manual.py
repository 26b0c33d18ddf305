"""The manual (docs/manual, ``make manual``) builds nitpicky with warnings as errors: every
cross-reference of a docstring resolves to a documented name, every page of docs/ is in it, and
every public module has its page in the API reference. A reference to a name that does not
exist fails the build (checked on a page made for it, in a copy of the configuration)."""

from __future__ import annotations

import importlib
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import granulargas

ROOT = Path(__file__).resolve().parents[1]
MANUAL = ROOT / "docs" / "manual"
API = MANUAL / "api"
REGENERATE = "run .venv/bin/python docs/manual/api_pages.py"


def _build(src: Path, out: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sphinx", "-n", "-W", "--keep-going", "-q", "-b", "html"]
    return subprocess.run([*cmd, str(src), str(out)], capture_output=True, text=True, timeout=900)


def _public_modules() -> list[str]:
    names = ["granulargas"]

    def walk(pkg):
        for m in pkgutil.iter_modules(pkg.__path__):
            if not m.name.startswith("_"):
                names.append(f"{pkg.__name__}.{m.name}")
                if m.ispkg:
                    walk(importlib.import_module(names[-1]))

    walk(granulargas)
    return names


def test_every_public_module_has_an_api_page():
    index = (API / "index.md").read_text()
    listed = set(re.findall(r"^(granulargas[\w.]*)$", index, re.M))
    for name in _public_modules():
        page = API / f"{name}.rst"
        assert page.exists(), f"{name}: no docs/manual/api/{name}.rst ({REGENERATE})"
        assert f".. automodule:: {name}\n" in page.read_text(), name
        assert name in listed, f"{name}: not in docs/manual/api/index.md ({REGENERATE})"
    assert listed == {p.stem for p in API.glob("*.rst")}, REGENERATE


def test_every_page_of_docs_is_in_the_manual():
    guide = MANUAL / "guide"
    for page in (ROOT / "docs").glob("*.md"):
        stub = guide / page.name
        assert stub.exists(), f"docs/{page.name}: no docs/manual/guide/{page.name}"
        assert f"../../{page.name}" in stub.read_text()
    for page in (ROOT / "docs" / "validation").glob("*.md"):
        assert (guide / "validation" / page.name).exists(), page.name
    index = (MANUAL / "index.md").read_text()
    for stub in [*guide.glob("*.md"), *guide.glob("validation/*.md")]:
        assert stub.relative_to(MANUAL).with_suffix("").as_posix() in index, stub.name


@pytest.mark.slow
def test_the_manual_builds_without_a_warning(tmp_path):
    done = _build(MANUAL, tmp_path / "html")
    assert done.returncode == 0, done.stderr[-5000:]
    assert "WARNING" not in done.stderr and "ERROR" not in done.stderr, done.stderr[-5000:]
    html = tmp_path / "html"
    page = (html / "api" / "granulargas.theory.kinetics.html").read_text()
    assert 'id="granulargas.theory.kinetics.solve"' in page
    for name in ("01-material-to-cooling", "02-theory-vs-dsmc", "03-edmd-clustering"):
        assert (html / "tutorials" / f"{name}.html").exists(), name
    assert (html / "guide" / "kinetics.html").exists()


@pytest.mark.slow
def test_a_broken_reference_fails_the_build(tmp_path):
    """The configuration's nitpicky mode and its ignore patterns: a reference to a name of
    the package that does not exist is an error, not ignored as another project's."""
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(MANUAL / "conf.py", src / "conf.py")
    (src / "tutorials").mkdir()
    (src / "index.md").write_text(
        "# Broken\n\n{py:func}`granulargas.theory.kinetics.no_such_function` and\n"
        "{py:class}`granulargas.NoSuchClass`.\n"
    )
    done = _build(src, tmp_path / "html")
    assert done.returncode != 0
    assert "granulargas.theory.kinetics.no_such_function" in done.stderr
    assert "granulargas.NoSuchClass" in done.stderr
