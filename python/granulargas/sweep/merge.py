"""Merging a sweep's members into one ``xarray.Dataset`` over the grid (:func:`merge`): the
members' variables on the grid axes, and their attributes as attributes of the result where
all share them, else as variables on the grid (:func:`member_attributes`)."""

from __future__ import annotations

import json
import math
import numbers

from granulargas import io

from .config import FORMAT
from .grid import axes as grid_axes
from .grid import coordinates, is_number
from .species import long_names as species_long_names

#: Member attributes that restate the member's coordinate on the grid (``engine`` as the
#: engine's name): the axis holds them.
_RESTATED = {
    "engine": "engine",
    "n_particles": "n",
    "packing_fraction": "phi",
    "seed": "seed",
    "delta": "delta",
    "epsilon": "epsilon",
}
#: A part's bookkeeping (its key and parameters), not a member's result.
_PART_ATTRS = ("sweep_format", "sweep_key", "sweep_member")
#: The long names of the grid axes; all but ``engine`` (text) are pure numbers (units "1").
_AXIS_NAMES = {
    "engine": "sweep axis engine: the engine of the member (dsmc or edmd)",
    "delta": "sweep axis delta: the viscoelastic dissipation parameter delta",
    "epsilon": "sweep axis epsilon: the coefficient of restitution",
    "n": "sweep axis n: the number of particles",
    "phi": "sweep axis phi: the packing fraction",
    "seed": "sweep axis seed: the seed of the member's first ensemble member",
    "strength": "sweep axis strength: the drive's noise xi0^2, the growth of <v_x^2> per unit "
    "time from the noise alone",
    "friction": "sweep axis friction: the Langevin bath's friction gamma",
    "bath_temperature": "sweep axis bath_temperature: the Langevin bath's temperature T_b/T0",
}
#: The reduced units of the axes that are not pure numbers (the drive's parameters).
_AXIS_UNITS = {
    "strength": "(T0/m)/tau_c(0)",
    "friction": "1/tau_c(0)",
    "bath_temperature": "T0",
}
#: Reduced units (:func:`granulargas.io.reduced_units`; "s" is seconds) and names of member
#: attributes that become variables along the grid.
_MEMBER_ATTRS = {
    "g2": ("1", "contact value of the pair correlation g2(sigma), Carnahan-Starling"),
    "length_unit_sigma": ("sigma", "the length unit (T0/m)^(1/2) tau_c(0) in sigma"),
    "z_carnahan_starling": ("1", "compressibility factor Z, Carnahan-Starling"),
    "wall_seconds": ("s", "wall-clock time of the member's run"),
    "collisions_per_step": ("1", "DSMC: mean collisions per particle between regroupings"),
    "block_size": ("1", "DSMC: target particles per block"),
    "tc": ("tau_c(0)", "EDMD: the TC model's time (0: off)"),
    "cell": ("sigma", "EDMD: target cell edge"),
    "equilibration": ("1", "EDMD: elastic collisions per particle that melt the lattice"),
}


def _units(unit: str) -> dict:
    """The CF unit attributes of a member attribute in ``unit``: seconds as they are, a
    reduced unit as :func:`granulargas.io.reduced_units`."""
    return {"units": unit} if unit == "s" else io.reduced_units(unit)


def _restates(name, member, value) -> bool:
    axis = _RESTATED.get(name, name)
    if axis not in member:
        return False
    if name == "engine":
        return isinstance(value, str) and value.lower() == f"granulargas {member['engine']}"
    return _same(value, member[axis])


def _same(a, b) -> bool:
    import numpy as np

    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except (TypeError, ValueError):  # pragma: no cover - attributes are numbers or strings
        return a == b


def member_attributes(axes, member_list, datasets):
    """The attributes of the members' Datasets, so that none is lost in the merge:
    ``(attrs, variables)``. An attribute every finished member has with the same value is an
    attribute of the merge; one that differs between members (g2 and the length unit along
    phi, each run's wall time) or that some members lack (one engine's parameters) is a
    variable on the grid axes, NaN ("" for text) where a member has none or failed. Attributes
    that restate the member's coordinate (``n_particles``, ``seed``, ...) are left to the
    axis."""
    import numpy as np

    done = [(coordinates(axes, m) | m, ds.attrs)
            for m, ds in zip(member_list, datasets, strict=True) if ds is not None]  # fmt: skip
    shape = tuple(len(v) for v in axes.values())
    position = {a: {v: i for i, v in enumerate(values)} for a, values in axes.items()}
    names = dict.fromkeys(k for _, attrs in done for k in attrs if k not in _PART_ATTRS)
    constant, variables = {}, {}
    for name in names:
        present = [(m, attrs[name]) for m, attrs in done if name in attrs]
        if (name in _RESTATED or name in axes) and all(_restates(name, m, v) for m, v in present):
            continue
        first = present[0][1]
        if len(present) == len(done) and all(_same(v, first) for _, v in present):
            constant[name] = first
            continue
        numeric = all(is_number(v) for _, v in present)
        if numeric:
            integral = all(isinstance(v, numbers.Integral) for _, v in present)
            full = len(present) == math.prod(shape)
            arr = np.full(shape, 0 if integral and full else np.nan,
                          dtype=np.int64 if integral and full else np.float64)  # fmt: skip
        else:
            arr = np.full(shape, "", dtype=object)
        for m, v in present:
            if not (numeric or isinstance(v, str)):
                v = json.dumps(np.asarray(v).tolist())
            arr[tuple(position[a][m[a]] for a in axes)] = v
        units, long_name = _MEMBER_ATTRS.get(name, (None, f"the members' attribute {name}"))
        attrs = {"long_name": long_name} | (_units(units) if units else {})
        key = name if name not in axes else f"member_{name}"
        variables[key] = (tuple(axes), arr, attrs)
    return constant, variables


def merge(cfg, member_list, datasets, failures):
    """One Dataset over the grid: each member's Dataset gets its axis coordinates, they are
    concatenated along a ``member`` dim, unstacked into the grid axes (xarray fills NaN where
    a member is missing) and reindexed onto the full grid in the config's order. Variables
    keep their attributes (units, long_name: those all members agree on); the members'
    Dataset attributes go to :func:`member_attributes`."""
    import xarray as xr

    axes = grid_axes(cfg)
    done = [
        ds.expand_dims("member").assign_coords(
            {a: ("member", [v]) for a, v in coordinates(axes, m).items()}
        )
        for m, ds in zip(member_list, datasets, strict=True)
        if ds is not None
    ]
    if done:
        stacked = xr.concat(
            done,
            dim="member",
            data_vars="all",
            coords="different",
            compat="equals",
            join="exact",
            combine_attrs="drop_conflicts",  # the variables' units; Dataset attrs: below
        )
        merged = stacked.set_index(member=list(axes)).unstack("member")
        merged = merged.reindex(axes).transpose(*axes, ...)
    else:
        merged = xr.Dataset(coords=axes)
    # the parts' on-disk encodings (int64 histograms) must not apply to NaN-filled grids
    merged = merged.drop_encoding()
    own_names = {**_AXIS_NAMES, **species_long_names(cfg)}
    for a in axes:
        merged[a].attrs["long_name"] = own_names.get(
            a, f"sweep axis {a}: the restitution law's parameter {a}"
        )
        if a != "engine":
            merged[a].attrs.update(io.reduced_units(_AXIS_UNITS.get(a, "1")))
    constant, variables = member_attributes(axes, member_list, datasets)
    if "drive" in cfg:
        # each member's drive is its coordinates on the drive's axes; the result names the
        # drive's table: its kind, fixed parameters and axes (lists)
        variables.pop("drive", None)
        constant["drive"] = json.dumps(cfg["drive"])
    merged = merged.assign(variables)
    merged.attrs = constant
    merged.attrs.update(
        sweep_format=FORMAT,
        sweep_config=json.dumps(cfg, sort_keys=True),
        sweep_axes=json.dumps(list(axes)),
        members=len(member_list),
        members_finished=len(done),
        members_failed=len(failures),
        failures=json.dumps(failures),
        **io.provenance(),
    )
    return merged
