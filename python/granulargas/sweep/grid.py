"""The grid of a sweep: its time grid (:func:`times`), axes (:func:`axes`), members
(:func:`members`, one point of the grid each; :func:`coordinates`), the key naming a member's part
(:func:`member_key`) and a member's label for messages (:func:`label`)."""

from __future__ import annotations

import hashlib
import itertools
import json
import numbers
from pathlib import Path

from granulargas import io

from . import species
from .config import FORMAT, as_config, drive_axes, law_axes, law_fixed, member_drive

#: The sweep's own modules (``sweep/<name>`` for :func:`granulargas.io.code_digest`): their
#: source is part of every member's key, with the simulation modules'.
CODE_MODULES = tuple(f"sweep/{p.stem}" for p in sorted(Path(__file__).parent.glob("*.py")))


def times(config) -> list[float]:
    """The time grid of a (validated) config, τ_c(0): t = 0 and ``points`` log-spaced times
    from t_min to t_max (:func:`granulargas.engines.dsmc.log_times`)."""
    from granulargas.engines import dsmc

    t = as_config(config)["times"]
    return [float(x) for x in dsmc.log_times(t["t_max"], t["points"], t_min=t["t_min"])]


def axes(cfg) -> dict[str, list]:
    """The grid axes of a validated config and their values, in the merged Dataset's dim
    order: engine, the law's axes, the drive's axes (none without a ``[drive]`` table), the
    mixture's (none without a ``[mixture]``, :func:`granulargas.sweep.species.axes`), n,
    phi, seed."""
    g = cfg["grid"]
    return {"engine": cfg["engine"], **{a: g[a] for a in law_axes(cfg)}, **drive_axes(cfg),
            **species.axes(cfg), "n": g["n"], "phi": g["phi"], "seed": g["seed"]}  # fmt: skip


def members(config) -> list[dict]:
    """The members of a sweep (``config``: a dict or a TOML path), in grid order (the last
    axis, seed, fastest). Each is a dict ``{"engine", "delta" or "epsilon", "n", "phi",
    "seed", "method", "end", "times", "options"}`` (times in τ_c(0); options: the engine's
    table of the config), the arguments of
    :func:`granulargas.sweep.runner.compute_member`. With a ``[drive]`` table a member also
    has ``"drive"``: ``{"drive": kind, **params}`` (:meth:`granulargas.forcing.Drive.to_dict`,
    the drive's axes at their values); without one it has no such key, so that a free-cooling
    member and its key are what they were before sweeps had drives. With a ``[mixture]`` a
    member has no law's keys but ``"mixture"``, the dict of
    :meth:`granulargas.mixture.Mixture.to_dict` at the point (the mixture's axes at their
    values, :func:`granulargas.sweep.species.member_mixture`)."""
    cfg = as_config(config)
    grid_axes = axes(cfg)
    forced = {**drive_axes(cfg), **species.axes(cfg)}
    t = times(cfg)
    out = []
    fixed = law_fixed(cfg)
    for values in itertools.product(*grid_axes.values()):
        point = dict(zip(grid_axes, values, strict=True))
        m = {a: v for a, v in point.items() if a not in forced}
        m.update(fixed, times=t)
        drive = member_drive(cfg, point)
        if drive is not None:
            m["drive"] = drive
        if "mixture" in cfg:
            m["mixture"] = species.member_mixture(cfg, point)
        m["options"] = dict(cfg[m["engine"]])
        out.append(m)
    return out


def coordinates(grid_axes, member: dict) -> dict:
    """A member's value on each of ``grid_axes`` (names, as :func:`axes` gives them): its own
    key, for an axis of the drive its drive's parameter, for an axis of the mixture its
    species' value (:func:`granulargas.sweep.species.coordinates_of`)."""
    other = dict(member.get("drive", {}))
    if "mixture" in member:
        other.update(species.coordinates_of(member["mixture"]))
    return {a: member[a] if a in member else other[a] for a in grid_axes}


def member_key(member: dict) -> str:
    """The content hash naming a member's part file: SHA-256 (hex, 32 digits) over the
    member's parameters, time grid and options, the package version and the code that makes
    a member (:func:`granulargas.io.code_digest`: the compiled engines, the wrappers' and the
    sweep's source; a new version or changed code recomputes)."""
    payload = {
        "format": FORMAT,
        "member": member,
        "version": io.version(),
        "code": io.code_digest((*io.SIMULATION_MODULES, *CODE_MODULES)),
    }
    blob = json.dumps(payload, sort_keys=True, allow_nan=False).encode()
    return hashlib.sha256(blob).hexdigest()[:32]


def label(member: dict) -> str:
    """A member as text for messages: ``engine=dsmc, delta=0.1, n=2000, phi=0.1, seed=1``
    (the law's numeric parameters between the engine and n; a drive after them, as
    ``drive=white-noise, strength=0.1``; a mixture's species as ``mass_big=8.0, ...``)."""
    skip = ("engine", "n", "phi", "seed", "times", "options")
    law = ", ".join(f"{k}={v!r}" for k, v in member.items() if k not in skip and is_number(v))
    if "mixture" in member:
        own = species.coordinates_of(member["mixture"]).items()
        law = ", ".join([*([law] if law else []), *(f"{k}={v!r}" for k, v in own)])
    if "drive" in member:
        law += "".join(
            f", {k}={v}" if k == "drive" else f", {k}={v!r}" for k, v in member["drive"].items()
        )
    return (
        f"engine={member['engine']}, {law}, n={member['n']}, "
        f"phi={member['phi']!r}, seed={member['seed']}"
    )


def is_number(v) -> bool:
    """Whether ``v`` is a real or integer number (Python's or numpy's), not a bool."""
    import numpy as np

    return isinstance(v, numbers.Number | np.number) and not isinstance(v, bool | np.bool_)
