"""Validation at the API boundary: every public function checks its input here and raises a
``ValueError`` that names the parameter and its allowed range."""

from __future__ import annotations

import math
import numbers

import numpy as np

ALLOWED_ENDS = ("force", "overlap")


def _interval(low, high, low_open=False, high_open=False) -> str:
    return f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"


def array(
    name: str,
    value,
    *,
    min_value: float | None = 0.0,
    max_value: float | None = None,
    ndim: int | None = None,
):
    """``value`` as a float64 array of real numbers (int or float, any shape unless ``ndim``);
    NaN, inf, booleans, strings and values outside [min_value, max_value] are refused."""
    allowed = _interval(
        -math.inf if min_value is None else min_value,
        math.inf if max_value is None else max_value,
    )
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name} must be real numbers in {allowed}, got {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be real numbers in {allowed}") from exc
    if raw.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be real numbers in {allowed}, got dtype {raw.dtype}")
    arr = raw.astype(np.float64)
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if min_value is not None:
        bad |= arr < min_value
    if max_value is not None:
        bad |= arr > max_value
    if np.any(bad):
        first = float(arr[bad].flat[0])
        raise ValueError(f"{name} = {first!r} is out of range; allowed: finite values in {allowed}")
    return arr


def times(name: str, value, t_max: float):
    """``value`` as a non-empty, strictly increasing 1-D float64 array of times in
    [0, ``t_max``] (the output times of the kinetic equations' solvers); else ``ValueError``
    naming it."""
    arr = np.atleast_1d(array(name, value, ndim=None, max_value=t_max))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of times, got shape {arr.shape}")
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    return arr


def scalar(
    name: str,
    value,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float in the interval given; else ``ValueError`` naming it.
    Booleans and strings are refused (they are not numbers here)."""
    allowed = _interval(low, high, low_open, high_open)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number in {allowed}, got {value!r}")
    x = float(value)
    lo_ok = x > low if low_open else x >= low
    hi_ok = x < high if high_open else x <= high
    if not (math.isfinite(x) and lo_ok and hi_ok):
        raise ValueError(f"{name} = {x!r} is out of range; allowed: {allowed}")
    return x


def integer(name: str, value, *, low: int = 0, high: int | None = None) -> int:
    """``value`` as an int in [low, high]; floats with a fractional part are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    n = int(value)
    if n < low or (high is not None and n > high):
        raise ValueError(f"{name} = {n} is out of range; allowed: [{low}, {high}]")
    return n


def finite(name: str, value: float, depends_on: str, *, positive: bool = True) -> float:
    """A derived quantity must be a finite float, > 0 (or >= 0 with ``positive=False``);
    else the inputs it depends on are out of the range double precision represents."""
    ok = math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)
    if not ok:
        kind = "positive" if positive else "non-negative"
        raise ValueError(
            f"{name} = {value!r} is not a finite {kind} number: {depends_on} out of range"
        )
    return value


def choice(name: str, value, allowed: tuple[str, ...]) -> str:
    """``value`` if it is one of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} = {value!r} is not allowed; allowed: {', '.join(allowed)}")
    return value


def shaped_like(result: np.ndarray, original):
    """A float for scalar input, the array otherwise."""
    return float(result) if np.ndim(original) == 0 else result


def output_path(name: str, path, *, overwrite: bool = True):
    """``path`` as a ``pathlib.Path`` to a file that can be written: its folder exists and a
    file can be created in it (:func:`folder_write_error`), it is not a folder itself, and,
    unless ``overwrite``, it does not exist yet. Called before any work starts, so that a run
    never fails at its end on its output."""
    import os
    from pathlib import Path

    p = Path(os.fspath(path))
    folder = p.parent
    if p.is_dir():
        raise ValueError(f"{name} {p} is a folder; give a file name")
    if not folder.is_dir():
        raise ValueError(f"{name} {p}: the folder {folder} does not exist")
    if p.exists() and not overwrite:
        raise ValueError(f"{name} {p} exists; pass --overwrite to replace it")
    reason = folder_write_error(folder)
    if reason is not None:
        raise ValueError(f"{name} {p}: the folder {folder} is not writable ({reason})")
    return p


def folder_write_error(folder) -> str | None:
    """Why no file can be written into ``folder``, or None if one can: a file is created
    there and removed again, as the final (atomic) write will create one. ``os.access``
    cannot tell: it says yes to root on special or read-only filesystems (/sys, /proc, a
    read-only mount), where the write itself fails."""
    import os
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".granulargas-write-check.", dir=folder)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError as exc:  # created but not removable: the rename of a write would fail too
        return f"a file created there cannot be removed: {exc.strerror}"
    return None


def available_memory() -> float | None:
    """Bytes of memory this machine can give a new allocation now: ``MemAvailable`` of
    /proc/meminfo, else the free physical pages; None where neither is known."""
    import os

    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def memory(name: str, n: int, bytes_per_item: float, what: str) -> None:
    """Refuse, before anything is allocated, ``n`` items of ``bytes_per_item`` bytes each
    where they exceed the memory available now (a Rust allocation failure would abort the
    process, and a Jupyter kernel with it; an over-committed one would be killed later)."""
    avail = available_memory()
    need = n * bytes_per_item
    if avail is not None and need > avail:
        most = int(avail // bytes_per_item)
        raise ValueError(
            f"{name} = {n} needs about {need / 1e9:.3g} GB for {what}, more than the "
            f"{avail / 1e9:.3g} GB available on this machine; allowed here: {name} <= {most}"
        )
