"""A sweep of a granular mixture: a ``[mixture]`` table (fixed, or with a species' mass or
diameter as an axis), run end to end at a tiny size through ``granulargas sweep``, the merged
Dataset with the species and the axis, each member the DSMC run of its mixture bit for bit,
and the refusals of what a mixture's sweep does not take, each naming its key."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import xarray as xr

from granulargas import cli, sweep
from granulargas.engines import dsmc, edmd
from granulargas.mixture import Mixture, from_toml
from granulargas.sweep import grid

SPECIES = [
    {"name": "big", "mass": [2.0, 8.0], "diameter": 1.0, "fraction": 0.5},
    {"name": "small", "mass": 1.0, "diameter": 1.0, "fraction": 0.5},
]
#: A 2x1 sweep of tiny members (~0.1 s each): the big species' mass is the axis.
MIXED = {
    "engine": "dsmc",
    "grid": {"n": [500], "seed": [3]},
    "times": {"t_max": 2.0, "points": 4},
    "mixture": {"restitution": {"kind": "constant", "epsilon": 0.9}, "species": SPECIES},
}

TOML = """
engine = "dsmc"
[grid]
n = [500]
seed = [3]
[times]
t_max = 2.0
points = 4
[mixture]
restitution = {kind = "constant", epsilon = 0.9}
[[mixture.species]]
name = "big"
mass = [2.0, 8.0]              # an axis: mass_big
diameter = 1.0
fraction = 0.5
[[mixture.species]]
name = "small"
mass = 1.0
diameter = 1.0
fraction = 0.5
"""


def test_a_species_mass_is_an_axis_and_each_member_carries_its_mixture():
    cfg = sweep.validate(MIXED)
    assert grid.axes(cfg) == {"engine": ["dsmc"], "mass_big": [2.0, 8.0], "n": [500],
                              "phi": [0.1], "seed": [3]}  # fmt: skip
    members = sweep.members(cfg)
    assert len(members) == 2
    for m, mass in zip(members, (2.0, 8.0), strict=True):
        assert set(m) == {"engine", "n", "phi", "seed", "times", "mixture", "options"}
        point = copy.deepcopy(MIXED["mixture"])
        point["species"][0]["mass"] = mass
        assert Mixture.from_dict(m["mixture"]) == from_toml(point)
        assert grid.coordinates(grid.axes(cfg), m)["mass_big"] == mass
        assert grid.label(m) == (
            f"engine=dsmc, mass_big={mass!r}, diameter_big=1.0, mass_small=1.0, "
            "diameter_small=1.0, n=500, phi=0.1, seed=3"
        )
    assert len({sweep.member_key(m) for m in members}) == 2
    assert "method" not in cfg and "end" not in cfg


def test_a_2x1_sweep_of_a_mixture_end_to_end(tmp_path, capsys):
    path = tmp_path / "mix_sweep.toml"
    path.write_text(TOML)
    out = tmp_path / "mix_sweep.nc"
    argv = ["sweep", str(path), "--scheduler", "serial", "--out", str(out), "--no-progress"]
    assert cli.main(argv) == 0
    assert f"wrote {out}: 2 members" in capsys.readouterr().out
    ds = xr.load_dataset(out)
    assert ds.u_species.dims == ("engine", "mass_big", "n", "phi", "seed", "t", "species")
    assert ds.pair_collisions_per_particle.dims[-1] == "pair"
    assert list(ds.mass_big.values) == [2.0, 8.0]
    assert "mass of species big" in ds.mass_big.attrs["long_name"]
    assert list(ds.species_name.values) == ["big", "small"]
    assert json.loads(ds.attrs["sweep_axes"]) == ["engine", "mass_big", "n", "phi", "seed"]
    times = sweep.times(sweep.load_config(path))
    for mass in (2.0, 8.0):
        point = copy.deepcopy(MIXED["mixture"])
        point["species"][0]["mass"] = mass
        mix = from_toml(point)
        alone = dsmc.simulate(500, None, times, seed=3, mixture=mix, progress=False)
        member = ds.sel(engine="dsmc", mass_big=mass, n=500, phi=0.1, seed=3)
        for k in ("u", "u_species", "a2_species", "histogram_species"):
            np.testing.assert_array_equal(member[k].values, alone[k].values, err_msg=k)
        assert Mixture.from_dict(json.loads(str(member.mixture.values))) == mix
    # the heavier species runs hotter (the constant-α scaling state's order)
    late = ds.u_species.isel(t=-1).squeeze()
    assert late.sel(mass_big=8.0, species=0) > late.sel(mass_big=8.0, species=1)
    # a rerun computes nothing: the parts are kept
    parts = sorted(sweep.parts_folder(out).glob("*.nc"))
    stamps = [p.stat().st_mtime_ns for p in parts]
    assert cli.main(argv) == 0
    assert [p.stat().st_mtime_ns for p in parts] == stamps


def test_a_fixed_mixture_adds_no_axis_and_keeps_its_attribute(tmp_path):
    cfg = copy.deepcopy(MIXED)
    cfg["mixture"]["species"][0]["mass"] = 8.0
    cfg["grid"]["seed"] = [1, 2]
    ds = sweep.run(cfg, tmp_path / "fixed.nc", scheduler="serial", progress=False)
    assert json.loads(ds.attrs["sweep_axes"]) == ["engine", "n", "phi", "seed"]
    assert ds.u_species.sizes == {"engine": 1, "n": 1, "phi": 1, "seed": 2, "t": 5, "species": 2}
    assert Mixture.from_dict(json.loads(ds.attrs["mixture"])) == from_toml(cfg["mixture"])


def test_a_law_file_of_a_pair_is_read_relative_to_the_config(tmp_path):
    (tmp_path / "drops.csv").write_text("v,epsilon\n0.0,1.0\n1.0,0.8\n4.0,0.6\n")
    text = TOML.replace(
        'restitution = {kind = "constant", epsilon = 0.9}',
        'pairs = {big-big = {epsilon = 0.9}, big-small = {kind = "table", file = "drops.csv"}, '
        "small-small = {delta = 0.1}}",
    )
    path = tmp_path / "pairs.toml"
    path.write_text(text)
    m = sweep.members(sweep.load_config(path))[0]
    law = Mixture.from_dict(m["mixture"]).law(0, 1)
    np.testing.assert_array_equal(law.v, [0.0, 1.0, 4.0])


def _changed(**changes):
    """MIXED with changes: key paths as ``a__b`` (``species__0__mass`` reaches into the list);
    None removes the key."""
    cfg = copy.deepcopy(MIXED)
    for path, value in changes.items():
        *head, last = path.split("__")
        d = cfg
        for k in head:
            d = d[int(k)] if isinstance(d, list) else d[k]
        if value is None:
            del d[last]
        else:
            d[last] = value
    return cfg


REFUSED = {
    "fraction axis": (
        _changed(mixture__species__0__fraction=[0.5, 0.6]),
        "mixture.species[0].fraction is a list: only mass and diameter may be axes "
        "of the sweep (the fractions sum to 1 at every point)",
    ),
    "name axis": (
        _changed(mixture__species__1__name=["a", "b"]),
        "mixture.species[1].name is a list",
    ),
    "axis range": (
        _changed(mixture__species__0__mass=[2.0, -8.0]),
        "mixture.species[0].mass[1] = -8.0 is out of range: mass must be a real number > 0",
    ),
    "axis type": (
        _changed(mixture__species__0__diameter=[1.0, "2"]),
        "mixture.species[0].diameter[1] = '2' is out of range",
    ),
    "axis empty": (_changed(mixture__species__0__mass=[]), "mixture.species[0].mass = [] is empty"),
    "axis repeats": (
        _changed(mixture__species__0__mass=[2.0, 2.0]),
        "mixture.species[0].mass = [2.0, 2.0] repeats a value",
    ),
    "a point": (
        _changed(mixture__species__1__fraction=0.4),
        "sweep config: mixture.species[*].fraction: the fractions must sum to 1, got 0.9 "
        "(0.5 + 0.4) (at mass_big = 2.0)",
    ),
    "species key": (
        _changed(mixture__species__1__colour="red"),
        "mixture.species[1].colour is no key of a species",
    ),
    "law": (
        _changed(law={"kind": "constant", "epsilon": 0.9}),
        "law: a [mixture] holds the law of each pair; no [law] table with it",
    ),
    "grid law": (
        _changed(grid__epsilon=[0.9]),
        "grid.epsilon: a [mixture] holds the law of each pair; no law axes with it",
    ),
    "method": (_changed(method="pade"), "method applies to grid.delta"),
    "drive": (
        _changed(drive={"drive": "white-noise", "strength": 1.0}),
        "drive: a driven mixture is not supported yet (free cooling only)",
    ),
    "table": (_changed(mixture=[1]), "mixture must be a table of species"),
    "horizon": (
        _changed(times__t_max=1e12, mixture__restitution={"epsilon": 0.5}),
        "mixture: the pairs big-big, big-small, small-small with times.t_max = "
        "1000000000000.0 (at mass_big = 2.0): times: ",
    ),
}


@pytest.mark.parametrize("cfg, message", REFUSED.values(), ids=REFUSED.keys())
def test_what_a_mixture_sweep_does_not_take_is_refused_naming_its_key(cfg, message):
    with pytest.raises(ValueError) as err:
        sweep.validate(cfg)
    assert message in str(err.value)
    assert str(err.value).startswith("sweep config: ")


def test_edmd_sweeps_a_mixture_too(tmp_path):
    cfg = _changed(engine=["dsmc", "edmd"], grid__phi=[0.1])
    members = sweep.members(sweep.validate(cfg))
    seen = {(m["engine"], Mixture.from_dict(m["mixture"]).species[0].mass) for m in members}
    assert seen == {(e, mass) for e in ("dsmc", "edmd") for mass in (2.0, 8.0)}
    # end to end: an EDMD member is the EDMD run of its mixture, bit for bit
    path = tmp_path / "edmd_sweep.toml"
    path.write_text(TOML.replace('engine = "dsmc"', 'engine = "edmd"').replace(
        "seed = [3]", "seed = [3]\nphi = [0.1]"))  # fmt: skip
    out = tmp_path / "edmd_sweep.nc"
    argv = ["sweep", str(path), "--scheduler", "serial", "--out", str(out), "--no-progress"]
    assert cli.main(argv) == 0
    ds = xr.load_dataset(out)
    point = copy.deepcopy(MIXED["mixture"])
    point["species"][0]["mass"] = 8.0
    times = sweep.times(sweep.load_config(path))
    alone = edmd.simulate(500, 0.1, None, times, seed=3, mixture=from_toml(point),
                          progress=False)  # fmt: skip
    member = ds.sel(engine="edmd", mass_big=8.0, n=500, phi=0.1, seed=3)
    for k in ("u", "u_species", "a2_species"):
        np.testing.assert_array_equal(member[k].values, alone[k].values, err_msg=k)


def test_a_sweep_without_a_mixture_is_what_it_was():
    plain = {"engine": "dsmc", "grid": {"delta": [0.1], "n": [500]}, "times": {"t_max": 1.0}}
    cfg = sweep.validate(plain)
    (m,) = sweep.members(cfg)
    assert "mixture" not in m and m["method"] == "exact" and m["delta"] == 0.1
    assert grid.axes(cfg) == {"engine": ["dsmc"], "delta": [0.1], "n": [500], "phi": [0.1],
                              "seed": [0]}  # fmt: skip
