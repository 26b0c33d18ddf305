"""Atomic writes (granulargas.io.write_atomic and its netCDF and text forms)."""

import numpy as np
import pytest
import xarray as xr

from granulargas import io


def test_text_and_netcdf_land_whole_with_no_temporary(tmp_path):
    io.write_text(tmp_path / "a.txt", "ε → 1\n")
    assert (tmp_path / "a.txt").read_text(encoding="utf-8") == "ε → 1\n"
    ds = xr.Dataset({"u": ("t", np.array([1.0, 0.25]))}, attrs={"seed": 7})
    io.write_netcdf(ds, tmp_path / "b.nc")
    with xr.open_dataset(tmp_path / "b.nc") as back:
        np.testing.assert_array_equal(back.u.values, ds.u.values)
        assert back.attrs["seed"] == 7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.nc"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "run.nc"
    io.write_text(path, "old")

    def half_then_fail(tmp):
        tmp.write_text("half of the new", encoding="utf-8")
        raise KeyboardInterrupt  # an interruption in the middle of the write

    with pytest.raises(KeyboardInterrupt):
        io.write_atomic(path, half_then_fail)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]


def test_a_rewrite_replaces_the_file(tmp_path):
    path = tmp_path / "x.txt"
    io.write_text(path, "first")
    io.write_text(path, "second")
    assert path.read_text() == "second"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]
