"""Provenance of results (package version and git revision, attached to every result), the CF
attributes of reduced quantities, and atomic file writes (every file the package writes: run
results, sweep parts, the report)."""

from __future__ import annotations

import functools
import os
import subprocess
from collections.abc import Callable
from importlib import metadata
from pathlib import Path


def version() -> str:
    """The installed package version."""
    try:
        return metadata.version("granulargas")
    except metadata.PackageNotFoundError:  # running from a source tree without install
        return "0+unknown"


def _git(cwd: Path, *args: str) -> str | None:
    """``git args`` in ``cwd``, its stripped output (None when git fails or is missing); read
    only (``GIT_OPTIONAL_LOCKS=0``: no index refresh, no lock taken)."""
    try:
        return subprocess.run(
            ["git", *args],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def source_checkout() -> Path | None:
    """The root of this project's git checkout when the package is imported from it (an
    editable install, ``maturin develop``: ``python/granulargas`` of the checkout is this
    package's folder, next to ``crates/granulargas-py``), else None: an installed wheel, or a
    copy of the package, whatever repository it happens to lie in."""
    here = Path(__file__).resolve().parent
    root = here.parent.parent
    if here.parent.name != "python" or not (
        (root / "crates" / "granulargas-py" / "Cargo.toml").is_file()
        and (root / "pyproject.toml").is_file()
    ):
        return None
    top = _git(root, "rev-parse", "--show-toplevel")
    return root if top is not None and Path(top).resolve() == root else None


def build_git_revision() -> str:
    """The git revision the compiled extension was built from (``_core.BUILD_GIT_REVISION``,
    recorded by ``crates/granulargas-py/build.rs``; 'unknown' when built outside a checkout)."""
    from granulargas import _core

    return getattr(_core, "BUILD_GIT_REVISION", "unknown")


@functools.cache
def git_revision() -> str:
    """The git revision of the package: of the source tree when the package is imported from
    this project's checkout (:func:`source_checkout`; '-dirty' appended when tracked files
    have uncommitted changes), otherwise the one recorded when the extension was built
    (:func:`build_git_revision`). Git is never run in the folder of an installed package,
    which may lie inside a user's own repository."""
    root = source_checkout()
    if root is not None:
        rev = _git(root, "rev-parse", "HEAD")
        dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
        if rev is not None and dirty is not None:
            return rev + ("-dirty" if dirty else "")
    return build_git_revision()


@functools.cache
def engine_build() -> str:
    """A hash (16 hex digits) of the compiled Rust extension ``granulargas._core``: it changes
    whenever the engines are rebuilt from changed sources, so that cached simulation results
    are keyed by the code that made them, not only by the version number."""
    import hashlib

    from granulargas import _core

    path = Path(_core.__file__)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


#: The modules whose code makes a simulation dataset (engine wrappers, models, checks).
SIMULATION_MODULES = (
    "engines/dsmc",
    "engines/edmd",
    "engines/driver",
    "models",
    "restitution",
    "theory/dense",
    "theory/sonine",
    "checks",
)


@functools.cache
def code_digest(modules: tuple[str, ...] = SIMULATION_MODULES) -> str:
    """A hash (16 hex digits) of the compiled engines (:func:`engine_build`) and of the source
    of the package's ``modules``: what a cached simulation result is keyed by besides its
    parameters and the version, so that a changed engine or wrapper recomputes."""
    import hashlib

    h = hashlib.sha256(engine_build().encode())
    here = Path(__file__).resolve().parent
    for name in modules:
        h.update(name.encode())
        h.update((here / f"{name}.py").read_bytes())
    return h.hexdigest()[:16]


def provenance() -> dict[str, str]:
    """Attributes every result carries: ``{'granulargas_version', 'git_revision'}``."""
    return {"granulargas_version": version(), "git_revision": git_revision()}


#: The CF version the results follow (``Conventions``): the newest that cfchecker knows.
CF_CONVENTIONS = "CF-1.8"


def reduced_units(unit: str) -> dict[str, str]:
    """CF attributes of a quantity measured in the reduced unit ``unit`` (``"tau_c(0)"``,
    ``"sigma^2"``, ...): ``units`` is ``"1"`` (UDUNITS knows no tau_c(0) or sigma, and a
    reduced quantity is a number) and ``reduced_unit`` names the unit; a pure number (``unit``
    ``"1"``) has ``units`` only."""
    return {"units": "1"} if unit == "1" else {"units": "1", "reduced_unit": unit}


#: The CF attributes of the time coordinate ``t`` of every result: a reduced time, in τ_c(0)
#: (the mean free time at t = 0), so not a CF time coordinate (no ``axis``, no calendar, no
#: reference date: CF's time units are "<unit> since <date>").
TIME_ATTRS = {**reduced_units("tau_c(0)"), "long_name": "time t in units of tau_c(0)"}


def _cf_encoded(ds):
    """``ds`` with the encodings CF asks for on disk: no ``_FillValue`` on a bounds variable
    (xarray gives every float variable one), and text as character arrays (the checker of
    CF-1.8, cfchecker, fails on a coordinate of variable-length strings)."""
    import numpy as np

    ds = ds.copy(deep=False)
    for var in ds.variables.values():
        bounds = var.attrs.get("bounds")
        if isinstance(bounds, str) and bounds in ds.variables:
            ds.variables[bounds].encoding["_FillValue"] = None
        text = var.dtype.kind == "U" or (
            var.dtype.kind == "O" and all(isinstance(v, str) for v in np.ravel(var.values))
        )
        if text and "dtype" not in var.encoding:
            var.encoding["dtype"] = "S1"
    return ds


def write_atomic(path, write: Callable[[Path], object]) -> None:
    """Write the file ``path`` atomically: ``write(tmp)`` fills a temporary file in the same
    folder, which is flushed to disk and renamed over ``path``, and the folder is flushed
    where the platform allows. A reader, or a rerun after a crash or an interruption, sees
    the old file or the new one, never a partial one; a failed ``write`` leaves no temporary
    behind and ``path`` as it was. (The engines' checkpoints are written the same way in
    Rust.)"""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:  # a folder cannot be opened on some platforms; the rename stands
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_netcdf(ds, path) -> None:
    """The ``xarray.Dataset`` ``ds`` to the netCDF file ``path``, atomically
    (:func:`write_atomic`), with CF's encodings (bounds without a fill value, text as
    characters). A bounds variable is written without ``units``: it has those of its
    coordinate (CF 7.1; xarray leaves them out, and the CF checker warns where they are)."""
    write_atomic(path, _cf_encoded(ds).to_netcdf)


def write_text(path, text: str) -> None:
    """``text`` to ``path`` in UTF-8, atomically (:func:`write_atomic`)."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
