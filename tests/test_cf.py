"""CF conventions as a CF checker sees them: a DSMC result, an EDMD result (with the collective
fields) and a sweep over both engines, each written by the command line, and the kinetic
theory's solution as the package writes it, pass ``cfchecker`` (the checker of CF-1.8) with no
error and no warning (the sweep's axis of engine names aside). Reduced quantities have
``units`` "1" and their unit in ``reduced_unit``; the time in tau_c(0) is no CF time axis.

The checker cannot download the CF tables here: it reads the stand-ins in tests/data/cf/
(the results use no standard name, area type or region). It needs the UDUNITS-2 C library
(`make udunits` installs Debian's); without it the test is skipped with that reason."""

from pathlib import Path

import pytest
import xarray as xr

import granulargas as gg
from granulargas import cli, io

TABLES = Path(__file__).parent / "data" / "cf"

#: The sweep: both engines on a grid of delta, n, phi and seed (a few seconds).
SWEEP = """\
engine = ["dsmc", "edmd"]
[grid]
delta = [0.1]
n = [500]
phi = [0.1]
seed = [1, 2]
[times]
t_max = 5.0
points = 4
[edmd]
equilibration = 5.0
"""


def cfchecks():
    """The checker's module; skips the test when cfunits cannot load UDUNITS-2."""
    try:
        from cfchecker import cfchecks
    except FileNotFoundError as exc:  # cfunits raises it when it finds no libudunits2
        pytest.skip(f"the CF checker needs the UDUNITS-2 library ({exc}): `make udunits`")
    return cfchecks


def check(path: Path) -> dict:
    """The checker's messages on ``path`` by category (FATAL, ERROR, WARN, INFO), checked
    against the CF version the file's ``Conventions`` names."""
    cf = cfchecks()
    inst = cf.CFChecker(
        cfStandardNamesXML=str(TABLES / "standard-name-table.xml"),
        cfAreaTypesXML=str(TABLES / "area-type-table.xml"),
        cfRegionNamesXML=str(TABLES / "standardized-region-list.xml"),
        version=cf.CFVersion(),  # auto: the file's own version
        silent=True,
    )
    try:
        inst.checker(str(path))
    except cf.FatalCheckerError:
        pass  # recorded under FATAL
    results = inst.all_results[str(path)]
    out = {c: [] for c in ("FATAL", "ERROR", "WARN", "INFO")}
    for where, messages in [("global", results["global"]), *results["variables"].items()]:
        for category in out:
            out[category] += [f"{where}: {m}" for m in messages[category]]
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """The files, as ``granulargas dsmc``, ``edmd`` and ``sweep`` write them, and the kinetic
    theory's solution as :func:`granulargas.io.write_netcdf` does (the report's data)."""
    cfchecks()  # skips before any run where the checker cannot load
    folder = tmp_path_factory.mktemp("cf")
    run = ["--delta", "0.1", "--t-max", "5", "--n-times", "4", "--ensemble", "2"]
    files = {"dsmc": folder / "dsmc.nc", "edmd": folder / "edmd.nc", "sweep": folder / "sweep.nc"}
    assert cli.main(["dsmc", "--n", "2000", *run, "--out", str(files["dsmc"])]) == 0
    edmd = ["edmd", "--n", "600", "--phi", "0.1", "--structure", *run]
    assert cli.main([*edmd, "--out", str(files["edmd"])]) == 0
    config = folder / "sweep.toml"
    config.write_text(SWEEP)
    sweep = ["sweep", str(config), "--out", str(files["sweep"]), "--scheduler", "serial"]
    assert cli.main([*sweep, "--no-progress"]) == 0
    files["kinetics"] = folder / "kinetics.nc"
    io.write_netcdf(gg.kinetics.solve(0.1, [0.0, 0.1, 1.0, 5.0]).to_dataset(), files["kinetics"])
    return files


@pytest.mark.parametrize("kind", ["dsmc", "edmd", "sweep", "kinetics"])
@pytest.mark.slow
def test_result_passes_the_cf_checker(results, kind):
    path = results[kind]
    found = check(path)
    assert found["FATAL"] == [] and found["ERROR"] == [], "\n".join(found["FATAL"] + found["ERROR"])
    # no warning either (those on bounds with a fill value or units, on a calendar-less time
    # axis), but the sweep's on its axis of engine names: CF wants a coordinate variable of
    # numbers, a label axis is an auxiliary coordinate; xarray's sel(engine=...) needs it
    unexpected = [w for w in found["WARN"] if not w.startswith("engine: (5)")]
    assert unexpected == [], "\n".join(unexpected)
    with xr.open_dataset(path, decode_times=False) as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        # the reduced time is no CF time coordinate, and says its unit in words
        assert "axis" not in ds.t.attrs and ds.t.attrs["units"] == "1"
        assert ds.t.attrs["reduced_unit"] == "tau_c(0)"
        # every variable has a long_name and units, but a bounds variable, which has those of
        # its coordinate (CF 7.1: the checker warns where it has its own)
        bounds = {v.attrs["bounds"] for v in ds.variables.values() if "bounds" in v.attrs}
        assert bounds == (set() if kind == "kinetics" else {"c_bounds"})
        for name, var in ds.variables.items():
            if var.dtype.kind in "fiu" and name not in bounds:
                assert var.attrs.get("long_name") and "units" in var.attrs, name
        if bounds:
            assert "units" not in ds.c_bounds.attrs and ds.c.attrs["units"] == "1"
            assert ds.c.attrs["reduced_unit"] == "v/v0, v0 = (2T/m)^(1/2)"
        # a reduced unit is "1" on disk and says its unit in reduced_unit
        for name, var in ds.variables.items():
            if "reduced_unit" in var.attrs:
                assert var.attrs["units"] == "1", name


def test_checker_reports_what_is_not_cf(tmp_path):
    """The checker itself, on a file with the faults it is there to catch: a convention it
    does not know, a unit UDUNITS cannot read, bounds with a fill value."""
    path = tmp_path / "bad.nc"
    ds = xr.Dataset(
        {"u": ("t", [1.0, 0.5], {"units": "tau_c(0)", "long_name": "u"})},
        coords={
            "t": ("t", [0.0, 1.0], {"units": "1", "long_name": "t", "bounds": "t_bounds"}),
            "t_bounds": (("t", "nv"), [[0.0, 0.5], [0.5, 1.0]], {"units": "1"}),
        },
        attrs={"Conventions": "CF-1.10"},
    )
    ds.to_netcdf(path)
    found = check(path)
    assert any("does not appear to contain CF" in m for m in found["ERROR"])
    assert any("Invalid units: tau_c(0)" in m for m in found["ERROR"])
    assert any("should not have _FillValue" in m for m in found["WARN"])


def test_clustering_run_with_density_slices_passes_the_cf_checker(tmp_path):
    """``clustering.run`` with density slices: the slices' coordinates (time, 𝒯, the bin
    centres in σ) had plain reduced units ("tau_c(0)", "T0/T", "sigma")."""
    import granulargas as gg
    from granulargas import io
    from granulargas.analysis import clustering

    ds = clustering.run(gg.Constant(0.8), 600, 0.2, collisions=3, ensemble=1, seed=1, points=4,
                        slices_at=(1,))  # fmt: skip
    path = tmp_path / "slices.nc"
    io.write_netcdf(ds, path)
    found = check(path)
    assert found["FATAL"] == [] and found["ERROR"] == [], "\n".join(found["ERROR"])
    assert ds.sx.attrs["reduced_unit"] == "sigma" and ds.slice_t.attrs["units"] == "1"
