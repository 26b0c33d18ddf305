"""Every module stays readable: each Python module of the package (python/granulargas) and each
Rust source file of the crates (crates/*/src) is at most 900 lines; a longer one fails naming
the file and its length."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 900


def too_long(files: list[Path], limit: int = MAX_LINES) -> list[str]:
    """The files of ``files`` longer than ``limit`` lines, as 'path: N lines' (path relative
    to the checkout where it lies in it)."""
    out = []
    for f in files:
        n = len(f.read_text(encoding="utf-8").splitlines())
        if n > limit:
            name = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
            out.append(f"{name}: {n} lines (at most {limit})")
    return out


PYTHON = sorted((ROOT / "python" / "granulargas").rglob("*.py"))
RUST = sorted(ROOT.glob("crates/*/src/**/*.rs"))


@pytest.mark.parametrize("kind, files", [("python", PYTHON), ("rust", RUST)])
def test_every_module_is_at_most_900_lines(kind, files):
    assert len(files) >= 10, f"the {kind} scan found only {len(files)} files"
    long = too_long(files)
    assert not long, "\n".join(long)


def test_a_long_file_is_named_with_its_length(tmp_path):
    ok, bad = tmp_path / "ok.rs", tmp_path / "bad.py"
    ok.write_text("x\n" * MAX_LINES)
    bad.write_text("x\n" * (MAX_LINES + 1))
    assert too_long([ok, bad]) == [f"{bad}: {MAX_LINES + 1} lines (at most {MAX_LINES})"]
