"""The part store of a sweep: each finished member's Dataset in ``OUT.parts/<key>.nc``
(:func:`parts_folder`, :func:`write_part`, :func:`read_part`), the lock that lets one sweep
at a time write to an output (:func:`exclusive`), and the checks of the output before any
work (:func:`check_out`)."""

from __future__ import annotations

import contextlib
import json
import logging
import os
from pathlib import Path

from granulargas import checks, io

from .config import FORMAT
from .grid import members

log = logging.getLogger(__package__)  # the sweep's one logger, granulargas.sweep


def write_part(ds, path: Path, member: dict, key: str) -> None:
    """Write a member's Dataset to ``path`` atomically (:func:`granulargas.io.write_atomic`),
    tagged with its key and parameters."""
    ds = ds.copy()
    ds.attrs.update(
        sweep_format=FORMAT,
        sweep_key=key,
        sweep_member=json.dumps(member, sort_keys=True),
    )
    io.write_netcdf(ds, path)


def read_part(path: Path, key: str):
    """A finished member's Dataset from its part, or None when the part is absent, unreadable
    or of another member (then it is recomputed)."""
    import xarray as xr

    if not path.exists():
        return None
    try:
        ds = xr.load_dataset(path)
    except (OSError, ValueError, RuntimeError) as exc:
        log.warning("sweep part %s is unreadable (%s); recomputing it", path, exc)
        return None
    if ds.attrs.get("sweep_key") != key:
        log.warning("sweep part %s belongs to another member; recomputing it", path)
        return None
    return ds


@contextlib.contextmanager
def exclusive(parts: Path, out: Path):
    """Hold the lock ``OUT.parts/.lock`` for a sweep's whole run: a second sweep to the same
    output would delete the first one's temporary files as stale and compute its members
    again. ``flock`` rather than a lock file's mere existence: the kernel releases it when
    the process ends, however it ends, so that a killed sweep leaves no stale lock behind.
    Where ``fcntl`` does not exist (not POSIX) there is no guard."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - POSIX only
        yield
        return
    lock = parts / ".lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(
                f"out = {out}: another sweep is running to this output (it holds {lock}); "
                "wait for it to finish or choose another out"
            ) from None
        yield
    finally:
        os.close(fd)


def check_out(out: Path, cfg, overwrite: bool) -> None:
    """Refuse, before any work, an output that cannot be written or must not be replaced:
    its folder missing (it is not made silently), not a folder or not writable; ``out`` a
    folder; ``OUT.parts`` not a folder; or ``out`` an existing file that is not a result of
    this sweep (one it may replace), unless ``overwrite``."""
    folder = out.parent
    if not folder.exists():
        raise FileNotFoundError(f"out = {out}: the folder {folder} does not exist; create it first")
    if not folder.is_dir():
        raise NotADirectoryError(f"out = {out}: {folder} is not a folder")
    reason = checks.folder_write_error(folder)
    if reason is not None:
        raise PermissionError(f"out = {out}: the folder {folder} is not writable ({reason})")
    if out.is_dir():
        raise IsADirectoryError(f"out = {out} is a folder; out must name the merged netCDF file")
    parts = parts_folder(out)
    if parts.exists() and not parts.is_dir():
        raise NotADirectoryError(
            f"out = {out}: {parts} exists and is not a folder (it holds the finished members)"
        )
    if out.exists() and not overwrite and not _own_result(out, cfg):
        raise FileExistsError(
            f"out = {out} exists and is not a result of this sweep (nor of one it extends); "
            "it is not overwritten: choose another out, or pass --overwrite "
            "(overwrite=True in Python) to replace it"
        )


def _own_result(out: Path, cfg) -> bool:
    """Whether the file ``out`` is a merged result that this sweep may replace: one of the
    same sweep (a rerun, a resume) or of a sweep whose members are all members of this one
    (a grid extended by more values), so that replacing it loses no member."""
    import xarray as xr

    try:
        with xr.open_dataset(out) as old:  # reads the header only
            attrs = dict(old.attrs)
    except Exception:  # not netCDF at all: not ours
        return False
    if attrs.get("sweep_format") != FORMAT:
        return False
    try:
        before = members(json.loads(attrs["sweep_config"]))
    except (KeyError, TypeError, ValueError):
        return False

    def ids(ms):
        return {json.dumps(m, sort_keys=True) for m in ms}

    return ids(before) <= ids(members(cfg))


def parts_folder(out) -> Path:
    """The folder of finished members' parts next to the output: ``OUT.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def clear_stale(parts: Path) -> None:
    """Delete the temporary files in ``parts`` that a write cut short by a crash or a kill
    left behind (``.*.tmp``); only while holding :func:`exclusive`."""
    for stale in parts.glob(".*.tmp"):
        stale.unlink(missing_ok=True)
