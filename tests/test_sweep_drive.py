"""granulargas.sweep with a ``[drive]`` table: a grid of the forcing's parameters run end to
end on DSMC, the table's refusals naming the key, and configs without a drive giving the
members and part keys they gave before."""

import copy
import hashlib
import json

import pytest

import granulargas as gg
from granulargas import dsmc, forcing, io, sweep

#: Free cooling at ε = 0.7: the config every drive below is added to.
BASE = {
    "engine": "dsmc",
    "grid": {"epsilon": [0.7], "n": [1000]},
    "times": {"t_max": 20.0, "points": 6},
}


def driven(**table):
    """BASE with the ``[drive]`` table ``table``."""
    return copy.deepcopy(BASE) | {"drive": table}


def test_a_white_noise_strength_grid_runs_end_to_end(tmp_path):
    cfg = driven(drive="white-noise", strength=[0.1, 1.0])
    ds = sweep.run(cfg, tmp_path / "s.nc", scheduler="serial", progress=False)
    # the drive's axis after the law's, with its reduced unit
    assert list(ds.u.dims) == ["engine", "epsilon", "strength", "n", "phi", "seed", "t"]
    assert list(ds.strength.values) == [0.1, 1.0]
    assert ds.strength.attrs["reduced_unit"] == "(T0/m)/tau_c(0)"
    assert ds.strength.attrs["units"] == "1"
    assert json.loads(ds.attrs["drive"]) == {"drive": "white-noise", "strength": [0.1, 1.0]}
    assert "drive" not in ds.data_vars
    # the steady temperature rises with the strength: the late u of the stronger drive is
    # higher, and each holds (the last two points agree within 20 %)
    u = ds.u.squeeze(["engine", "epsilon", "n", "phi", "seed"])
    late = u.isel(t=-1).values
    assert late[1] > 2.0 * late[0]
    assert abs(u.isel(t=-2).values / late - 1).max() < 0.2
    # a member is the run dsmc.simulate gives with that drive
    one = dsmc.simulate(
        1000, gg.Constant(0.7), sweep.times(cfg), drive=forcing.WhiteNoise(1.0), progress=False
    )
    assert (one.u.values == u.sel(strength=1.0).values).all()


def test_a_fixed_drive_parameter_is_no_axis_and_a_langevin_grid_has_two():
    (m,) = sweep.members(driven(drive="white-noise", strength=0.5))
    assert m["drive"] == {"drive": "white-noise", "strength": 0.5}
    assert list(sweep.grid.axes(sweep.validate(driven(drive="white-noise", strength=0.5)))) == [
        "engine", "epsilon", "n", "phi", "seed"
    ]  # fmt: skip
    cfg = driven(drive="langevin", bath_temperature=[0.5, 2.0], friction=[0.1, 1.0])
    ms = sweep.members(cfg)
    axes = list(sweep.grid.axes(sweep.validate(cfg)))
    assert axes == ["engine", "epsilon", "bath_temperature", "friction", "n", "phi", "seed"]
    # to_dict's order of parameters, whatever the table's
    assert [list(m["drive"]) for m in ms] == [["drive", "friction", "bath_temperature"]] * 4
    assert [forcing.from_dict(m["drive"]) for m in ms[:2]] == [
        forcing.Langevin(0.1, 0.5),
        forcing.Langevin(1.0, 0.5),
    ]
    assert len({sweep.member_key(m) for m in ms}) == 4
    assert "strength" not in ms[0] and "friction" not in ms[0]
    assert "drive=langevin, friction=0.1" in sweep.grid.label(ms[0])


def test_configs_without_a_drive_give_the_members_and_keys_they_gave():
    (m,) = sweep.members(BASE)
    assert sorted(m) == sorted(
        ["engine", "epsilon", "n", "phi", "seed", "method", "end", "times", "options"]
    )
    expected = {"engine": "dsmc", "epsilon": 0.7, "n": 1000, "phi": 0.1, "seed": 0,
                "method": "exact", "end": "force", "times": sweep.times(BASE),
                "options": {}}  # fmt: skip
    assert m == expected
    # the key is the hash of that member alone, as it was before sweeps had drives
    payload = {
        "format": sweep.FORMAT,
        "member": expected,
        "version": io.version(),
        "code": io.code_digest((*io.SIMULATION_MODULES, *sweep.grid.CODE_MODULES)),
    }
    blob = json.dumps(payload, sort_keys=True, allow_nan=False).encode()
    assert sweep.member_key(m) == hashlib.sha256(blob).hexdigest()[:32]
    assert list(sweep.grid.axes(sweep.validate(BASE))) == [
        "engine", "epsilon", "n", "phi", "seed"
    ]  # fmt: skip
    # a drive makes another member, with another key
    (d,) = sweep.members(driven(drive="white-noise", strength=0.1))
    assert d == expected | {"drive": {"drive": "white-noise", "strength": 0.1}}
    assert sweep.member_key(d) != sweep.member_key(m)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            {"drive": "shaker", "strength": 0.1},
            r"drive.drive = 'shaker' is no kind of drive; "
            r"allowed: langevin, white-noise",
        ),
        ({"drive": "free"}, "drive.drive = 'free' is no kind.*leave out the \\[drive\\] table"),
        ({"strength": 0.1}, "missing key drive.drive"),
        ({"drive": "white-noise"}, r"drive.drive = 'white-noise' needs drive.strength"),
        (
            {"drive": "white-noise", "strength": 0.1, "friction": 1.0},
            r"drive.friction is no parameter of drive.drive = 'white-noise'; allowed: strength",
        ),
        ({"drive": "langevin", "friction": 1.0}, "needs drive.bath_temperature"),
        (
            {"drive": "white-noise", "strength": [0.1, -0.2]},
            r"drive.strength\[1\] = -0.2 is out of range: strength = -0.2",
        ),
        ({"drive": "white-noise", "strength": -1.0}, r"drive.strength = -1.0 is out of range"),
        (
            {"drive": "white-noise", "strength": [0.1, float("nan")]},
            r"drive.strength\[1\] = nan is out of range.*not NaN",
        ),
        ({"drive": "white-noise", "strength": float("inf")}, r"drive.strength = inf is out"),
        ({"drive": "white-noise", "strength": "big"}, "drive.strength = 'big' has the wrong type"),
        ({"drive": "white-noise", "strength": [0.1, 0.1]}, r"drive.strength = .* repeats"),
        ({"drive": "white-noise", "strength": []}, "drive.strength is empty"),
        (
            {"drive": "langevin", "friction": [1.0], "bath_temperature": [0.0, 1.0]},
            r"drive.bath_temperature\[0\] = 0.0 is out of range: bath_temperature",
        ),
        ({"drive": 3}, "drive.drive = 3 has the wrong type"),
    ],
)
def test_a_bad_drive_table_is_refused_naming_the_key(table, message):
    with pytest.raises(ValueError, match=message):
        sweep.validate(driven(**table))


def test_a_bad_drive_is_said_once_with_every_other_problem(tmp_path):
    cfg = driven(drive="langevin", friction=[-1.0, 1.0], bath_temperature=[0.0])
    with pytest.raises(ValueError) as err:
        sweep.validate(cfg)
    lines = str(err.value).splitlines()
    assert lines == [
        "sweep config: drive.friction[0] = -1.0 is out of range: friction = -1.0 is out of "
        "range; allowed: [0.0, inf]",
        "sweep config: drive.bath_temperature[0] = 0.0 is out of range: bath_temperature = "
        "0.0 is out of range; allowed: (0.0, inf]",
    ]
    # a TOML file says the same
    (tmp_path / "s.toml").write_text(
        'engine = "dsmc"\n[drive]\ndrive = "white-noise"\nstrength = [0.1, -1.0]\n'
        "[grid]\nepsilon = [0.7]\nn = [1000]\n[times]\nt_max = 5.0\n"
    )
    with pytest.raises(ValueError, match=r"drive.strength\[1\] = -1.0"):
        sweep.load_config(tmp_path / "s.toml")


def test_a_langevin_bath_grid_runs_on_both_engines(tmp_path):
    cfg = {
        "engine": ["dsmc", "edmd"],
        "drive": {"drive": "langevin", "friction": 0.5, "bath_temperature": [0.5, 2.0]},
        "grid": {"epsilon": [0.9], "n": [500], "phi": [0.05]},
        "times": {"t_max": 3.0, "points": 3},
    }
    ds = sweep.run(cfg, tmp_path / "s.nc", scheduler="serial", progress=False)
    assert ds.bath_temperature.attrs["reduced_unit"] == "T0"
    assert json.loads(ds.attrs["drive"])["friction"] == 0.5
    last = ds.u.isel(t=-1).squeeze(["epsilon", "n", "phi", "seed"])
    # each engine's gas heads for its bath: below 1 in the cold one, above in the hot one
    assert (last.sel(bath_temperature=0.5) < 0.8).all()
    assert (last.sel(bath_temperature=2.0) > 1.5).all()
