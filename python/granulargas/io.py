"""Provenance of results: package version and git revision, attached to every result."""

from __future__ import annotations

import functools
import subprocess
from importlib import metadata
from pathlib import Path


def version() -> str:
    """The installed package version."""
    try:
        return metadata.version("granulargas")
    except metadata.PackageNotFoundError:  # running from a source tree without install
        return "0+unknown"


@functools.cache
def git_revision() -> str:
    """The git revision of the source tree the package was imported from ('unknown' outside a
    checkout); '-dirty' is appended when the tree has uncommitted changes."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("-dirty" if dirty else "")


@functools.cache
def engine_build() -> str:
    """A hash (16 hex digits) of the compiled Rust extension ``granulargas._core``: it changes
    whenever the engines are rebuilt from changed sources, so that cached simulation results
    are keyed by the code that made them, not only by the version number."""
    import hashlib

    from . import _core

    path = Path(_core.__file__)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def provenance() -> dict[str, str]:
    """Attributes every result carries: ``{'granulargas_version', 'git_revision'}``."""
    return {"granulargas_version": version(), "git_revision": git_revision()}
