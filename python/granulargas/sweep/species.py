"""A sweep of a granular mixture: the ``[mixture]`` table (the form of
:func:`granulargas.mixture.from_toml`), whose species may each give their ``mass`` or
``diameter`` as a list, an axis of the sweep named ``<key>_<species>`` (``mass_big``, or
``mass_0`` for an unnamed species)::

    [mixture]
    restitution = {kind = "constant", epsilon = 0.9}
    [[mixture.species]]
    name = "big"
    mass = [2.0, 8.0]            # an axis: mass_big
    diameter = 1.0
    fraction = 0.5
    [[mixture.species]]
    name = "small"
    mass = 1.0
    diameter = 1.0
    fraction = 0.5

Here: the axes (:func:`axes`), the mixture of a grid point (:func:`member_mixture`, the dict
of :meth:`granulargas.mixture.Mixture.to_dict` a member carries), a member's coordinates on
the axes from its mixture (:func:`coordinates_of`) and the checks of the table against the
rest of the config (:func:`check`, one message per problem naming its key).
"""

from __future__ import annotations

import copy
import itertools
import math
import numbers
from pathlib import Path

from granulargas import mixture as mixtures

#: The keys of a species that may be a list (an axis of the sweep).
AXIS_KEYS = ("mass", "diameter")


def _species(cfg) -> list:
    """The species' tables of the config's ``[mixture]`` (those that are tables)."""
    raw = cfg.get("mixture", {}).get("species")
    if not isinstance(raw, list):
        return []
    return [s if isinstance(s, dict) else {} for s in raw]


def _label(k: int, table: dict) -> str:
    name = table.get("name")
    return name if isinstance(name, str) else str(k)


def targets(cfg) -> dict[str, tuple[int, str]]:
    """The mixture's axes: name (``mass_big``) → (species index, key), in the config's order
    (species first, then their keys); none without a ``[mixture]`` table."""
    return {
        f"{key}_{_label(k, s)}": (k, key)
        for k, s in enumerate(_species(cfg))
        for key, value in s.items()
        if key in AXIS_KEYS and isinstance(value, list)
    }


def axes(cfg) -> dict[str, list[float]]:
    """The mixture's axes and their values (:func:`targets`' order)."""
    species = _species(cfg)
    return {name: species[k][key] for name, (k, key) in targets(cfg).items()}


def long_names(cfg) -> dict[str, str]:
    """The long name of each of the mixture's axes, for the merged Dataset."""
    species = _species(cfg)
    return {
        name: f"sweep axis {name}: the {key} of species {_label(k, species[k])} "
        f"({'in the unit of the species masses' if key == 'mass' else 'in the unit of length'})"
        for name, (k, key) in targets(cfg).items()
    }


def point_table(cfg, point: dict) -> dict:
    """The ``[mixture]`` table at a grid point (``point``: at least the mixture's axes and
    their values), its lists replaced by the point's values."""
    table = copy.deepcopy(cfg["mixture"])
    for name, (k, key) in targets(cfg).items():
        table["species"][k][key] = point[name]
    return table


def member_mixture(cfg, point: dict) -> dict:
    """The mixture of a grid point as a member carries it: the dict of
    :meth:`granulargas.mixture.Mixture.to_dict` (:func:`granulargas.mixture.from_toml` of
    :func:`point_table`)."""
    return mixtures.from_toml(point_table(cfg, point)).to_dict()


def coordinates_of(mixture: dict) -> dict[str, float]:
    """Every value a species of a member's ``mixture`` (the dict of
    :meth:`~granulargas.mixture.Mixture.to_dict`) has on a possible axis:
    ``{"mass_big": 8.0, "diameter_big": 1.0, ...}``."""
    species = mixture["species"]
    return {f"{key}_{_label(k, s)}": s[key] for k, s in enumerate(species) for key in AXIS_KEYS}


def resolve_files(raw: dict, base: Path) -> None:
    """Make the relative ``file`` of the mixture's law tables (``restitution``, each of
    ``pairs``) absolute, relative to ``base`` (the config file's folder), in place."""
    table = raw.get("mixture")
    if not isinstance(table, dict):
        return
    laws = [table.get("restitution")]
    if isinstance(table.get("pairs"), dict):
        laws += list(table["pairs"].values())
    for law in laws:
        if isinstance(law, dict) and isinstance(law.get("file"), str):
            law["file"] = str(base / law["file"])


def _number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_axes(cfg) -> list[str]:
    """The species' lists: only of :data:`AXIS_KEYS`, each non-empty, distinct, of real
    numbers > 0 (as floats, in place)."""
    problems = []
    for k, s in enumerate(_species(cfg)):
        for key, value in s.items():
            if not isinstance(value, list) or key in AXIS_KEYS:
                continue
            why = " (the fractions sum to 1 at every point)" if key == "fraction" else ""
            problems.append(
                f"mixture.species[{k}].{key} is a list: only {' and '.join(AXIS_KEYS)} may be "
                f"axes of the sweep{why}"
            )
    for k, key in targets(cfg).values():
        values = _species(cfg)[k][key]
        where = f"mixture.species[{k}].{key}"
        if not values:
            problems.append(f"{where} = [] is empty: an axis is a non-empty list of numbers")
            continue
        bad = [
            f"{where}[{i}] = {v!r} is out of range: {key} must be a real number > 0"
            for i, v in enumerate(values)
            if not (_number(v) and math.isfinite(v) and v > 0)
        ]
        if bad:
            problems += bad
            continue
        if len(set(values)) != len(values):
            problems.append(f"{where} = {values!r} repeats a value: an axis has distinct values")
        _species(cfg)[k][key] = [float(v) for v in values]
    return problems


def _check_rest(cfg) -> list[str]:
    """What a mixture's sweep does not take: a law ([law], grid.delta/epsilon, method, end),
    a drive, and EDMD where its engine takes no mixture."""
    problems = []
    if "law" in cfg:
        problems.append("law: a [mixture] holds the law of each pair; no [law] table with it")
    problems += [
        f"grid.{k}: a [mixture] holds the law of each pair; no law axes with it"
        for k in cfg["grid"]
        if k not in ("n", "phi", "seed")
    ]
    problems += [
        f"{k} applies to grid.delta; give it in a viscoelastic pair's law table "
        f'({{delta = 0.1, {k} = "..."}})'
        for k in ("method", "end")
        if k in cfg
    ]
    if "drive" in cfg:
        problems.append("drive: a driven mixture is not supported yet (free cooling only)")
    return problems


def check(cfg, t_max: float) -> list[str]:
    """The problems of the config's ``[mixture]`` table, one message each naming its key:
    its axes (lists of mass or diameter only, each of distinct numbers > 0, as floats in place),
    what a mixture's sweep does not take, and the mixture at
    every grid point (:func:`granulargas.mixture.from_toml`, and every pair law's horizon
    at ``t_max``, :func:`granulargas.engines.driver.check_horizon`)."""
    from granulargas.engines import driver

    if not isinstance(cfg["mixture"], dict):
        return ["mixture must be a table of species and their pairs' laws (docs/mixtures.md)"]
    problems = _check_rest(cfg) + _check_axes(cfg)
    if problems:
        return problems
    grid = axes(cfg)
    for values in itertools.product(*grid.values()):
        point = dict(zip(grid, values, strict=True))
        where = ", ".join(f"{a} = {v!r}" for a, v in point.items())
        at = f" (at {where})" if where else ""
        try:
            mix = mixtures.from_toml(point_table(cfg, point))
        except ValueError as exc:
            problems.append(f"{exc}{at}")
            continue
        labels = [_label(k, s) for k, s in enumerate(_species(cfg))]
        by_law: list = []  # (law, its pairs); a table law is no dict key (its arrays)
        for (i, j), law in mix.laws.items():
            same = next((pairs for other, pairs in by_law if other is law or other == law), None)
            if same is None:
                by_law.append((law, same := []))
            same.append(f"{labels[i]}-{labels[j]}")
        for law, pairs in by_law:
            try:
                driver.check_horizon(law, t_max)
            except ValueError as exc:
                which = f"pair{'s' if len(pairs) > 1 else ''} {', '.join(pairs)}"
                problems.append(f"mixture: the {which} with times.t_max = {t_max!r}{at}: {exc}")
    return list(dict.fromkeys(problems))
