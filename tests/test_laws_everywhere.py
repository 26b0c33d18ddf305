"""Every restitution law through the command line and a sweep's config (the engines and the
theory take them in tests/test_law_engines.py and tests/test_kinetics_laws.py)."""

import numpy as np
import pytest

import granulargas as gg
from granulargas import cli, sweep


def law_of(*argv):
    args = cli.build_parser().parse_args(["dsmc", "--out", "x.nc", *argv])
    return cli._model_from_args(args)


def test_the_command_line_builds_every_law(tmp_path):
    assert law_of("--delta", "0.1") == gg.Viscoelastic(0.1)
    assert law_of("--epsilon", "0.8") == gg.Constant(0.8)
    assert law_of("--delta", "0.1", "--method", "pade") == gg.Viscoelastic(0.1, "pade")
    assert law_of("--law", "power", "--v-c", "0.1", "--exponent", "0.234") == gg.PowerLaw(
        0.1, 0.234
    )
    assert law_of("--law", "elastic_plastic", "--v-y", "0.3") == gg.ElasticPlastic(0.3)
    csv = tmp_path / "eps.csv"
    csv.write_text("v,epsilon\n0.1,0.95\n1,0.8\n")
    assert law_of("--law-file", str(csv), "--outside", "refuse") == gg.Tabulated(
        [0.1, 1.0], [0.95, 0.8], "refuse"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--law", "power", "--v-c", "0.1"], "--law power needs --exponent"),
        (
            ["--law", "power", "--v-c", "0.1", "--exponent", "1", "--delta", "0.1"],
            "--delta does not apply to --law power",
        ),
        (["--law", "power", "--v-c", "0.1", "--exponent", "-1"], "exponent = -1.0"),
        (["--law-file", "eps.csv", "--delta", "0.1"], "--law-file is the law"),
        (["--law-file", "/nonexistent/eps.csv"], "no file"),
        ([], "exactly one of --delta"),
        (["--delta", "0.1", "--epsilon", "0.9"], "exactly one of --delta"),
        (["--epsilon", "0.9", "--method", "pade"], "--method does not apply to --law constant"),
    ],
)
def test_the_command_line_names_what_is_wrong(argv, message):
    with pytest.raises(ValueError, match=message):
        law_of(*argv)


BASE = {"engine": "dsmc", "grid": {"n": [500]}, "times": {"t_max": 5.0, "points": 3}}


def test_a_sweep_grids_a_laws_parameters(tmp_path):
    law = {"kind": "power", "exponent": 0.234}
    cfg = {**BASE, "law": law, "grid": {"v_c": [0.05, 0.1], "n": [500]}}
    ms = sweep.members(cfg)
    laws = [gg.models.from_dict(m) for m in ms]
    assert laws == [gg.PowerLaw(0.05, 0.234), gg.PowerLaw(0.1, 0.234)]
    # the law's axes come after engine, as delta does
    assert list(sweep.grid.axes(sweep.validate(cfg))) == ["engine", "v_c", "n", "phi", "seed"]
    # a table law from a CSV file beside the config
    (tmp_path / "eps.csv").write_text("v,epsilon\n0.1,0.95\n1,0.8\n")
    (tmp_path / "s.toml").write_text(
        'engine = "dsmc"\n[law]\nkind = "table"\nfile = "eps.csv"\n[grid]\nn = [500]\n'
        "[times]\nt_max = 5.0\npoints = 3\n"
    )
    (m,) = sweep.members(tmp_path / "s.toml")
    assert gg.models.from_dict(m) == gg.Tabulated([0.1, 1.0], [0.95, 0.8])
    # the short forms are what they were: same members, same part keys
    old = {**BASE, "grid": {"delta": [0.1], "n": [500]}}
    (m,) = sweep.members(old)
    legacy = {"delta": 0.1, "method": "exact", "end": "force"}
    assert {k: m[k] for k in legacy} == legacy
    assert "restitution" not in m


@pytest.mark.parametrize(
    ("law", "grid", "message"),
    [
        ({"kind": "power"}, {"v_c": [0.1]}, "needs exponent"),
        ({"kind": "hertz"}, {}, "no known law"),
        ({"kind": "power", "exponent": 0.2, "v_y": 1.0}, {"v_c": [0.1]}, "law.v_y is no param"),
        ({"kind": "power", "exponent": 0.2}, {"v_c": [0.1], "delta": [0.1]}, "grid.delta is no"),
        ({"kind": "power", "exponent": 0.2, "v_c": 0.1}, {"v_c": [0.1]}, "give a parameter once"),
        ({"kind": "power", "exponent": -0.2}, {"v_c": [0.1]}, r"grid.v_c\[0\] = 0.1.*exponent"),
        ({"kind": "power", "exponent": 0.2}, {"v_c": [0.1, "x"]}, "real number"),
    ],
)
def test_a_sweeps_law_table_is_checked_naming_the_key(law, grid, message):
    cfg = {**BASE, "law": law, "grid": {**grid, "n": [500]}}
    with pytest.raises(ValueError, match=message):
        sweep.validate(cfg)


# -- end to end: every law through the command line and a sweep -------------------------------


def _cli(*argv):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "granulargas", *argv], capture_output=True,
                          text=True, timeout=600)  # fmt: skip


LAW_ARGS = {
    "constant": ["--epsilon", "0.8"],
    "viscoelastic": ["--delta", "0.1"],
    "power": ["--law", "power", "--v-c", "0.1", "--exponent", "0.234"],
    "elastic_plastic": ["--law", "elastic_plastic", "--v-y", "0.3"],
    "table": ["--law-file", "EPS"],
}


@pytest.mark.parametrize("kind", sorted(LAW_ARGS))
@pytest.mark.slow
def test_every_law_runs_from_the_command_line(kind, tmp_path):
    import json

    import xarray as xr

    csv = tmp_path / "eps.csv"
    csv.write_text("v,epsilon\n0.0,1.0\n0.5,0.9\n2.0,0.7\n8.0,0.6\n")
    args = [str(csv) if a == "EPS" else a for a in LAW_ARGS[kind]]
    for engine in ("dsmc", "edmd"):
        out = tmp_path / f"{engine}.nc"
        extra = ["--phi", "0.05"] if engine == "edmd" else []
        res = _cli(engine, *args, *extra, "--n", "500", "--t-max", "2", "--n-times", "3",
                   "--out", str(out), "--no-progress")  # fmt: skip
        assert res.returncode == 0, res.stderr
        with xr.open_dataset(out) as ds:
            assert ds.attrs["restitution"] == kind  # the result names its law
            assert float(ds.u.values[-1]) < 1.0  # and the law cooled it
    # (--delta alone asks kinetics for the paper's tables; --law viscoelastic for the law)
    law_args = ["--law", kind, *args] if kind == "viscoelastic" else args
    res = _cli("kinetics", *law_args, "--t-max", "10", "--n", "5", "--order", "3", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["attrs"]["restitution"] == kind and data["u"][-1] < 1.0


def test_a_sweep_runs_a_power_law_grid_on_both_engines(tmp_path):
    cfg = {
        "engine": ["dsmc", "edmd"],
        "law": {"kind": "power", "exponent": 0.234},
        "grid": {"v_c": [0.05, 0.2], "n": [500], "phi": [0.05]},
        "times": {"t_max": 2.0, "points": 3},
    }
    ds = sweep.run(cfg, tmp_path / "s.nc", scheduler="serial", progress=False)
    assert ds.u.dims == ("engine", "v_c", "n", "phi", "seed", "t")
    assert ds.attrs["members_finished"] == 4
    u = ds.u.isel(t=-1, n=0, phi=0, seed=0)
    # a smaller v_c dissipates more: the gas is colder, in both engines
    assert np.all(u.sel(v_c=0.05).values < u.sel(v_c=0.2).values)
    assert ds.attrs["restitution"] == "power" and ds.attrs["exponent"] == 0.234


@pytest.mark.parametrize(
    ("law", "grid"),
    [
        ({"kind": "constant"}, {"epsilon": [0.8]}),
        ({"kind": "viscoelastic", "method": "pade"}, {"delta": [0.1]}),
        ({"kind": "power", "v_c": 0.1}, {"exponent": [0.234]}),
        ({"kind": "elastic_plastic"}, {"v_y": [0.3]}),
        ({"kind": "table", "file": "eps.csv", "outside": "hold"}, {}),
    ],
    ids=lambda x: x.get("kind", "") if isinstance(x, dict) else "",
)
def test_every_kind_of_law_runs_in_a_sweep(law, grid, tmp_path):
    (tmp_path / "eps.csv").write_text("v,epsilon\n0.0,1.0\n0.5,0.9\n2.0,0.7\n8.0,0.6\n")
    law = {k: str(tmp_path / v) if k == "file" else v for k, v in law.items()}
    cfg = {"engine": ["dsmc", "edmd"], "law": law, "grid": {**grid, "n": [300], "phi": [0.05]},
           "times": {"t_max": 1.0, "points": 2}}  # fmt: skip
    ds = sweep.run(cfg, tmp_path / "s.nc", scheduler="serial", progress=False)
    assert ds.attrs["members_finished"] == 2 and ds.attrs["restitution"] == law["kind"]
    assert np.all(ds.u.isel(t=-1).values < 1.0)
