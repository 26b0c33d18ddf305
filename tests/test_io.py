"""Atomic writes (granulargas.io.write_atomic and its netCDF and text forms), and the provenance
and package data of the package as installed from a wheel."""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from test_dsmc import same_data
from tests_support import kill_and_resume

import granulargas
from granulargas import _core, io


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


# ---------------------------------------------------------------------------------------------
# provenance and package data of an installed package (issue 15, item 6)
# ---------------------------------------------------------------------------------------------

_PROBE = """
import json, granulargas
from granulargas import _core, io
from granulargas.report import paper
from granulargas.report import reproduction
errata = reproduction.section_errata()
print(json.dumps({
    "paper_source": str(paper.source()),
    "printed_missing": sorted(k for k, v in paper.printed_values().items() if v is None),
    "printed_C1": paper.printed_values()["C1"],
    "file": granulargas.__file__,
    "git_revision": io.git_revision(),
    "build": _core.BUILD_GIT_REVISION,
    "checkout": str(io.source_checkout()),
    "errata_title": errata[0],
    "errata_body": errata[-1][:2000],
}))
"""


def _git(cwd, *args):
    return subprocess.run(
        ["git", "-c", "user.name=u", "-c", "user.email=u@x", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


def _foreign_repository(path):
    """A user's own git repository with one commit; returns that commit."""
    path.mkdir(parents=True)
    _git(path, "init", "-q")
    (path / "analysis.py").write_text("print('mine')\n")
    _git(path, "add", "analysis.py")
    _git(path, "commit", "-q", "-m", "the user's work")
    return _git(path, "rev-parse", "HEAD")


def _probe(site, cwd):
    """What the package imported from the folder ``site`` reports, run in ``cwd``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GIT_DIR")}
    res = subprocess.run(
        [sys.executable, "-c", _PROBE],
        cwd=cwd,
        env={**env, "PYTHONPATH": str(site)},
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def _check_installed(out, site, user_commit):
    assert Path(out["file"]).resolve().is_relative_to(Path(site).resolve())  # the copy, not ours
    assert out["checkout"] == "None"
    # the revision the extension was built from, not the user's commit
    assert user_commit not in out["git_revision"]
    assert out["git_revision"] == out["build"]
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", out["build"])
    # the report's errata come with the package
    assert out["errata_title"] == "## Errata: misprints of the paper found by recomputation"
    assert "### E1. C1 = 1.15344" in out["errata_body"]
    # and so do the paper's printed values, with no LaTeX source beside the installation
    assert out["paper_source"] == "None"
    assert out["printed_missing"] == [] and out["printed_C1"] == "1.15344"


def test_a_package_inside_a_users_repository_reports_its_own_revision_and_errata(tmp_path):
    """The package as a wheel installs it (its folder with the compiled extension and its data,
    links resolved), inside a user's git repository: git_revision is the one recorded when the
    extension was built, never the user's commit, and the report has the errata."""
    repo = tmp_path / "user-project"
    user_commit = _foreign_repository(repo)
    site = repo / "venv" / "site-packages"
    shutil.copytree(
        Path(granulargas.__file__).parent,
        site / "granulargas",
        ignore=shutil.ignore_patterns("__pycache__"),
    )
    assert not (site / "granulargas" / "data" / "errata.md").is_symlink()
    _check_installed(_probe(site, repo), site, user_commit)


def test_the_build_revision_is_a_commit_of_this_checkout():
    rev = _core.BUILD_GIT_REVISION
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", rev)
    root = io.source_checkout()
    if root is None or rev == "unknown":
        pytest.skip("not imported from a checkout, or the extension was built outside one")
    _git(root, "cat-file", "-e", rev.removesuffix("-dirty") + "^{commit}")


def test_from_the_checkout_the_live_revision_is_used():
    root = io.source_checkout()
    if root is None:
        pytest.skip("the package is not imported from this project's checkout")
    assert root == Path(granulargas.__file__).resolve().parents[2]
    head = _git(root, "rev-parse", "HEAD")
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    assert io.git_revision() == head + ("-dirty" if dirty else "")


def test_the_errata_in_the_package_are_docs_errata_md():
    """One file: the package's data/errata.md is docs/errata.md (a link in the checkout)."""
    from granulargas.report import reproduction

    root = io.source_checkout()
    if root is None:
        pytest.skip("the package is not imported from this project's checkout")
    shipped = Path(granulargas.__file__).parent / "data" / "errata.md"
    assert shipped.resolve() == (root / "docs" / "errata.md").resolve()
    text = (root / "docs" / "errata.md").read_text(encoding="utf-8")
    body = reproduction.section_errata()[-1]  # its headings one level down
    assert body.count("\n#### ") == text.count("\n### ") > 10


def _recorded_cargo_env(root):
    """The PyO3 environment maturin builds with, recorded by the Makefile (.venv/.pyo3-env), so
    that the wheel reuses the extension already built instead of rebuilding PyO3."""
    path = root / ".venv" / ".pyo3-env"
    env = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            key, _, value = line.removeprefix("export ").partition("=")
            env[key] = shlex.split(value)[0] if value else ""
    return env


@pytest.mark.wheel
@pytest.mark.slow
def test_an_installed_wheel_reports_its_own_revision_and_errata(tmp_path):
    """A real wheel (maturin build: seconds when `make` has built the extension at this commit,
    else the extension crate is compiled again), installed into a folder inside a user's git
    repository."""
    root = io.source_checkout()
    maturin = shutil.which("maturin", path=str(Path(sys.executable).parent))
    if root is None or maturin is None:
        pytest.skip("needs this project's checkout and maturin")
    env = {**os.environ, "VIRTUAL_ENV": sys.prefix, **_recorded_cargo_env(root)}
    dist = tmp_path / "dist"
    subprocess.run(
        [maturin, "build", "--release", "--quiet", "-i", sys.executable, "-o", str(dist)],
        cwd=root,
        env=env,
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("granulargas-*.whl")
    with zipfile.ZipFile(wheel) as z:
        assert {"granulargas/data/errata.md", "granulargas/data/paper_values.toml"} <= set(
            z.namelist()
        )
    repo = tmp_path / "user-project"
    user_commit = _foreign_repository(repo)
    site = repo / "site-packages"
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index"]
    subprocess.run([*pip, "--target", str(site), str(wheel)], check=True, capture_output=True)
    out = _probe(site, repo)
    _check_installed(out, site, user_commit)
    # built from this checkout (HEAD, perhaps newer than the extension imported here)
    _git(root, "cat-file", "-e", out["build"].removesuffix("-dirty") + "^{commit}")
    # the README's promises hold for the wheel too: killed (SIGKILL) and resumed, the run ends
    # bit-identical to an uninterrupted one, and carries the wheel's revision
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GIT_DIR")}
    args = ["dsmc", "--delta", "0.1", "--n", "300000", "--t-max", "1e5", "--n-times", "10"]
    ref, resumed = kill_and_resume(
        args, tmp_path, settle=0.3, env={**env, "PYTHONPATH": str(site)}, cwd=repo
    )
    assert same_data(ref, resumed)
    assert resumed.attrs["git_revision"] == out["build"]
