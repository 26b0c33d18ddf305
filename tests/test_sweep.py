"""granulargas.sweep: config validation, the merged grid, a worker killed mid-run, an
interrupted sweep resumed without recomputation, failed members retried once and recorded,
and a TLS cluster."""

import contextlib
import copy
import functools
import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid

import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas import cli, dsmc, sweep
from granulargas.theory import dense

#: Fast members (~0.05 s each): validation, failures, resume, TLS.
SMALL = {
    "engine": "dsmc",
    "grid": {"delta": [0.05, 0.1], "n": [2000], "seed": [1, 2]},
    "times": {"t_max": 20.0, "points": 12},
}
#: Slow members (~1 s each on one core), so that a kill lands while some run.
SLOW = {
    "engine": "dsmc",
    "grid": {"delta": [0.05, 0.1], "n": [100_000], "seed": [1, 2]},
    "times": {"t_max": 2000.0, "points": 12},
}


def _wait_for_a_part(proc, parts, too_late: str) -> None:
    """Wait (at most 120 s) until the sweep process ``proc`` has written a member's part to
    ``parts``; it must still be running then."""
    deadline = time.time() + 120
    while proc.poll() is None and time.time() < deadline:
        if parts.exists() and any(parts.glob("*.nc")):
            break
        time.sleep(0.02)
    assert proc.poll() is None, too_late


def with_changes(base, **changes):
    """A deep copy of ``base`` with ``changes`` applied; keys 'a.b' reach into tables, a value
    None removes the key."""
    cfg = copy.deepcopy(base)
    for path, value in changes.items():
        *tables, key = path.split("__")
        d = cfg
        for t in tables:
            d = d.setdefault(t, {})
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value
    return cfg


def toml_text(cfg) -> str:
    """A sweep config dict as TOML (flat tables of scalars and lists only)."""

    def value(v):
        return json.dumps(v)  # JSON scalars and lists of them are TOML too

    top = [f"{k} = {value(v)}" for k, v in cfg.items() if not isinstance(v, dict)]
    tables = [
        f"[{k}]\n" + "\n".join(f"{kk} = {value(vv)}" for kk, vv in v.items())
        for k, v in cfg.items()
        if isinstance(v, dict)
    ]
    return "\n".join(top) + "\n" + "\n".join(tables) + "\n"


def data_equal(a: xr.Dataset, b: xr.Dataset) -> None:
    """Exact equality of every data variable and coordinate (NaN equal to NaN), except the
    members' wall times (``wall_seconds``: how long a run took is not part of its result)."""
    a = a.drop_vars("wall_seconds", errors="ignore")
    b = b.drop_vars("wall_seconds", errors="ignore")
    assert set(a.data_vars) == set(b.data_vars)
    xr.testing.assert_equal(a, b)


# -- config validation ---------------------------------------------------------------------

BAD_CONFIGS = [
    (
        with_changes(SMALL, grid__foo=1),
        "sweep config: unknown key grid.foo; allowed in grid: delta, epsilon, n, phi, seed",
    ),
    (with_changes(SMALL, enigne="dsmc"), "unknown key enigne; allowed in the top level: dask"),
    (
        with_changes(SMALL, grid__delta=[0.05, -0.2]),
        "sweep config: grid.delta[1] = -0.2 is out of range: delta must be a real number >= 0",
    ),
    (
        with_changes(SMALL, grid__delta=None, grid__epsilon=[0.9, 1.5]),
        "grid.epsilon[1] = 1.5 is out of range: epsilon must be a real number in (0, 1]",
    ),
    (
        with_changes(SMALL, grid__phi=[0.5]),
        "grid.phi[0] = 0.5 is out of range: phi must be a real number in (0, 0.5)",
    ),
    (
        with_changes(SMALL, grid__n=["2000"]),
        "grid.n[0] = '2000' has the wrong type: n must be an integer in [2, 2^31)",
    ),
    (
        with_changes(SMALL, grid__n=[2000.5]),
        "grid.n[0] = 2000.5 has the wrong type: n must be an integer in [2, 2^31)",
    ),
    (
        with_changes(SMALL, grid__seed=[True]),
        "grid.seed[0] = True has the wrong type: seed must be an integer in [0, 2^63)",
    ),
    (
        with_changes(SMALL, grid__seed=3),
        "grid.seed = 3 has the wrong type: a non-empty list of distinct values; seed must be",
    ),
    (with_changes(SMALL, grid__seed=[1, 1]), "grid.seed = [1, 1] repeats a value"),
    (with_changes(SMALL, grid__delta=[]), "grid.delta is empty"),
    (
        with_changes(SMALL, times__t_max="50"),
        "times.t_max = '50' has the wrong type: t_max must be a real number in (0, 1e12]",
    ),
    (
        with_changes(SMALL, times__points=0),
        "times.points = 0 is out of range: points must be an integer in [1, 100000]",
    ),
    (
        with_changes(SMALL, times__t_min=30.0),
        "times.t_min = 30.0 is out of range: t_min must be in (0, t_max) "
        "(t_min = t_max only with points = 1)",
    ),
    (
        with_changes(SMALL, times__t_min=20.0),
        "times.t_min = 20.0 is out of range: t_min must be in (0, t_max) "
        "(t_min = t_max only with points = 1)",
    ),
    (with_changes(SMALL, times=None), "missing key times (a sweep config table)"),
    (
        with_changes(SMALL, engine="md"),
        "engine = 'md' is out of range: engine must be one of: dsmc, edmd",
    ),
    (
        with_changes(SMALL, engine=["dsmc", "lbm"]),
        "engine[1] = 'lbm' is out of range: engine must be one of: dsmc, edmd",
    ),
    (
        with_changes(SMALL, grid__epsilon=[0.9]),
        "grid must have exactly one of grid.delta (viscoelastic, delta >= 0) or grid.epsilon "
        "(constant restitution, epsilon in (0, 1]), not both",
    ),
    (with_changes(SMALL, grid__delta=None), "grid must have exactly one of grid.delta"),
    (with_changes(SMALL, engine="edmd"), "grid.phi is required for engine edmd"),
    (
        with_changes(SMALL, engine="edmd", grid__phi=[0.3], grid__n=[10, 2000]),
        "grid.n[0] = 10 is out of range for engine edmd at phi = 0.3: n must be >= 162 phi/pi",
    ),
    (
        with_changes(SMALL, dsmc={"block_size": 8}),
        "dsmc.block_size = 8 is out of range: block_size must be an integer in [64, 2^32)",
    ),
    (with_changes(SMALL, edmd={"tc": -1.0}), "edmd.tc = -1.0 is out of range: tc must be"),
    (with_changes(SMALL, dask={"workers": 0}), "dask.workers = 0 is out of range"),
    # a float where an integer is needed (TOML's 2e4 is a float) fails at run time otherwise
    (
        with_changes(SMALL, grid__n=[2e4]),
        "grid.n[0] = 20000.0 has the wrong type: n must be an integer in [2, 2^31) "
        "(20000.0 is a float: write 20000)",
    ),
    (with_changes(SMALL, grid__seed=[1.0]), "grid.seed[0] = 1.0 has the wrong type: seed must"),
    (with_changes(SMALL, times__points=12.0), "times.points = 12.0 has the wrong type: points"),
    (with_changes(SMALL, dsmc={"block_size": 2048.0}), "dsmc.block_size = 2048.0 has the wrong"),
    (with_changes(SMALL, dask={"workers": 2.0}), "dask.workers = 2.0 has the wrong type"),
    # the DSMC engine's limit collisions_per_step <= block_size/200
    (
        with_changes(SMALL, dsmc={"block_size": 512, "collisions_per_step": 4.0}),
        "sweep config: dsmc.collisions_per_step = 4.0 is out of range for dsmc.block_size = 512: "
        "collisions_per_step must be <= block_size/200 = 2.56",
    ),
    (
        with_changes(SMALL, dsmc={"block_size": 64, "collisions_per_step": 1.0}),
        "dsmc.collisions_per_step = 1.0 is out of range for dsmc.block_size = 64",
    ),
    # NaN and infinities name the key, not a JSON encoder's complaint
    (
        with_changes(SMALL, grid__delta=[0.05, float("nan")]),
        "sweep config: grid.delta[1] = nan is out of range: delta must be a real number >= 0 "
        "(not NaN or infinite)",
    ),
    (
        with_changes(SMALL, grid__delta=[float("inf")]),
        "grid.delta[0] = inf is out of range: delta must be a real number >= 0 (not NaN",
    ),
    (
        with_changes(SMALL, times__t_min=float("nan")),
        "times.t_min = nan is out of range: t_min must be a real number in (0, t_max)",
    ),
    (
        with_changes(SMALL, dsmc={"collisions_per_step": float("nan")}),
        "dsmc.collisions_per_step = nan is out of range: collisions_per_step must be",
    ),
    (
        with_changes(SMALL, edmd={"tc": float("inf")}),
        "edmd.tc = inf is out of range: tc must be a real number >= 0 (not NaN or infinite)",
    ),
    # t_max: finite and bounded (1e300 ran forever); the range reads as it is
    (
        with_changes(SMALL, times__t_max=float("inf")),
        "times.t_max = inf is out of range: t_max must be a real number in (0, 1e12] (tau_c(0))",
    ),
    (
        with_changes(SMALL, times__t_max=1e300),
        "times.t_max = 1e+300 is out of range: t_max must be a real number in (0, 1e12]",
    ),
    (
        with_changes(SMALL, times__t_max=float("nan")),
        "times.t_max = nan is out of range: t_max must be a real number in (0, 1e12]",
    ),
    # a last time no member reaches: a gas cooled past the rounding floor of u, too many
    # collisions for a nearly elastic one
    (
        with_changes(SMALL, grid={"epsilon": [0.99, 0.5], "n": [2000]}, times__t_max=1e12),
        "grid.epsilon[1] = 0.5 with times.t_max = 1000000000000.0: times: at the last time "
        "t = 1e+12 the gas would have cooled to u ≈ 6.4e-23; allowed: u >= 1e-20",
    ),
    (
        with_changes(SMALL, grid__delta=[0.0], times__t_max=1e12),
        "grid.delta[0] = 0.0 with times.t_max = 1000000000000.0: times: the last time t = 1e+12 "
        "would take about 1e+12 collisions per particle; allowed: at most 1e+09",
    ),
    # the EDMD engine's own ranges
    (
        with_changes(SMALL, edmd={"cell": 0.5}),
        "edmd.cell = 0.5 is out of range: cell must be a real number in [1, 1e6]",
    ),
    (
        with_changes(SMALL, edmd={"equilibration": 1e7}),
        "edmd.equilibration = 10000000.0 is out of range: equilibration must be a real number "
        "in [0, 1e6]",
    ),
]


@pytest.mark.parametrize(("cfg", "message"), BAD_CONFIGS)
def test_invalid_config_names_key_and_range(cfg, message):
    with pytest.raises(ValueError) as info:
        sweep.validate(cfg)
    assert message in str(info.value)
    assert str(info.value).startswith("sweep config: ")
    assert len(str(info.value).splitlines()) == 1  # one problem, said once


def test_configs_at_the_engines_limits_are_accepted_and_run(tmp_path):
    """What validation lets through the engines accept: collisions_per_step at the block's
    limit, t_max at its maximum (a viscoelastic gas cools, so 1e12 is a short run)."""
    cfg = with_changes(
        SMALL,
        grid__delta=[0.1],
        grid__n=[200],
        grid__seed=[1],
        dsmc={"block_size": 200, "collisions_per_step": 1.0},
        times={"t_max": 1e12, "points": 2},
    )
    sweep.validate(cfg)
    ds = sweep.run(cfg, tmp_path / "limits.nc", scheduler="serial")
    assert ds.attrs["members_finished"] == 1 and np.all(np.isfinite(ds.u.values))


def test_every_problem_reported_at_once():
    cfg = with_changes(SMALL, grid__foo=1, grid__delta=[-1.0], times__points="x")
    with pytest.raises(ValueError) as info:
        sweep.validate(cfg)
    lines = str(info.value).splitlines()
    assert len(lines) == 3
    assert any("grid.foo" in x for x in lines)
    assert any("grid.delta[0] = -1.0" in x for x in lines)
    assert any("times.points = 'x'" in x for x in lines)


def test_cli_refuses_invalid_config_before_any_work(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(toml_text(with_changes(SMALL, grid__delta=[0.05, -0.2])))
    out = tmp_path / "out.nc"
    assert cli.main(["sweep", str(path), "--out", str(out), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert (
        "granulargas: error: sweep config: grid.delta[1] = -0.2 is out of range: "
        "delta must be a real number >= 0" in err
    )
    assert not out.exists() and not sweep.parts_folder(out).exists()
    path.write_text("engine = [dsmc\n")
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "sweep config: missing key engine, grid, times (a sweep config table)"),
        (
            toml_text(SMALL).replace("[2000]", "[2e4]"),
            "grid.n[0] = 20000.0 has the wrong type: n must be an integer",
        ),
        (
            toml_text(SMALL).replace("t_max = 20.0", "t_max = inf"),
            "times.t_max = inf is out of range: t_max must be a real number in (0, 1e12]",
        ),
        (
            toml_text(SMALL).replace("[0.05, 0.1]", "[0.05, nan]"),
            "grid.delta[1] = nan is out of range: delta must be a real number >= 0",
        ),
    ],
)
def test_cli_config_file_problem_said_once(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out.nc"
    assert cli.main(["sweep", str(path), "--out", str(out), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("sweep config:") == 1, err
    assert not out.exists() and not sweep.parts_folder(out).exists()


def test_bad_scheduler_or_workers_refused_before_any_work(tmp_path):
    out = tmp_path / "o.nc"
    with pytest.raises(ValueError, match="scheduler = 'local' is not allowed; allowed: None"):
        sweep.run(SMALL, out, scheduler="local")
    with pytest.raises(ValueError, match=r"n_workers = 0 is out of range; allowed: \[1, 4096\]"):
        sweep.run(SMALL, out, n_workers=0)
    assert not out.exists() and not sweep.parts_folder(out).exists()


def test_load_config_defaults_and_relative_out(tmp_path):
    path = tmp_path / "conf" / "s.toml"
    path.parent.mkdir()
    path.write_text(toml_text(with_changes(SMALL, out="res/s.nc")))
    cfg = sweep.load_config(path)
    assert cfg["out"] == str(tmp_path / "conf" / "res" / "s.nc")
    assert cfg["engine"] == ["dsmc"]
    assert cfg["grid"]["phi"] == [0.1] and cfg["method"] == "exact"
    assert cfg["times"] == {"t_max": 20.0, "points": 12, "t_min": 0.1}
    # a short run: the default first time is t_max/10, so the grid still increases
    short = sweep.validate(with_changes(SMALL, times__t_max=0.05, times__points=5))
    assert short["times"]["t_min"] == 0.005
    assert np.all(np.diff(sweep.times(short)) > 0)


def test_members_grid_order_and_keys():
    ms = sweep.members(with_changes(SMALL, grid__n=[2000, 3000]))
    assert len(ms) == 8
    assert [(m["delta"], m["n"], m["seed"]) for m in ms[:3]] == [
        (0.05, 2000, 1),
        (0.05, 2000, 2),
        (0.05, 3000, 1),
    ]
    assert ms[0]["times"] == list(dsmc.log_times(20.0, 12, t_min=0.1))
    keys = {sweep.member_key(m) for m in ms}
    assert len(keys) == 8
    # the key is a function of the content only
    assert sweep.member_key(ms[0]) == sweep.member_key(copy.deepcopy(ms[0]))
    assert sweep.member_key(ms[0]) != sweep.member_key(ms[0] | {"options": {"block_size": 64}})


# -- running -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def slow_reference(tmp_path_factory):
    """The SLOW sweep run serially: the reference of the distributed and resumed runs."""
    out = tmp_path_factory.mktemp("slow") / "serial.nc"
    sweep.run(SLOW, out, scheduler="serial")
    return xr.load_dataset(out)


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "serial.nc"
    sweep.run(SMALL, out, scheduler="serial")
    return xr.load_dataset(out)


@pytest.fixture
def cluster_client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def test_merged_grid_matches_single_runs(small_reference):
    ds = small_reference
    assert dict(ds.sizes) == {
        "engine": 1,
        "delta": 2,
        "n": 1,
        "phi": 1,
        "seed": 2,
        "t": 13,
        "c": 200,
        "nv": 2,
    }
    assert ds.u.dims == ("engine", "delta", "n", "phi", "seed", "t")
    assert ds.attrs["members"] == 4 and ds.attrs["members_finished"] == 4
    assert json.loads(ds.attrs["failures"]) == []
    assert json.loads(ds.attrs["sweep_config"])["grid"]["delta"] == [0.05, 0.1]
    assert "git_revision" in ds.attrs and "granulargas_version" in ds.attrs
    t = dsmc.log_times(20.0, 12, t_min=0.1)
    one = dsmc.simulate(2000, gg.Viscoelastic(0.1), t, seed=2, progress=False)
    member = ds.sel(engine="dsmc", delta=0.1, n=2000, phi=0.1, seed=2)
    for k in ("u", "a2", "a3", "msd", "collisions_per_particle", "histogram"):
        np.testing.assert_array_equal(member[k].values, one[k].values)


#: Two packing fractions: the members' g2 and length unit differ along the grid.
PHIS = with_changes(SMALL, grid__delta=[0.1], grid__phi=[0.1, 0.2], grid__seed=[1])
GRID = ("engine", "delta", "n", "phi", "seed")
#: Member attributes that restate a member's coordinate on the grid.
RESTATED = {
    "engine": "engine",
    "n_particles": "n",
    "packing_fraction": "phi",
    "seed": "seed",
    "delta": "delta",
}


def test_merged_file_keeps_units_and_member_attributes(tmp_path):
    out = tmp_path / "phis.nc"
    sweep.run(PHIS, out, scheduler="serial")
    ds = xr.load_dataset(out)
    t = sweep.times(sweep.validate(PHIS))
    one = dsmc.simulate(2000, gg.Viscoelastic(0.1), t, seed=1, packing_fraction=0.2, progress=False)
    # every variable and coordinate keeps its attributes (units, reduced_unit, long_name)
    assert ds.u.attrs["reduced_unit"] == "T/T0" and ds.t.attrs["reduced_unit"] == "tau_c(0)"
    assert ds.u.attrs["units"] == ds.t.attrs["units"] == "1"
    for name, var in one.variables.items():
        for k, v in var.attrs.items():
            assert ds[name].attrs.get(k) == v, (name, k)
    # per-member numbers that differ along the grid are variables on it
    for name in ("g2", "length_unit_sigma"):
        assert ds[name].dims == GRID and "units" in ds[name].attrs
        assert float(ds[name].sel(phi=0.2).squeeze()) == one.attrs[name]
    assert float(ds.g2.sel(phi=0.1).squeeze()) == dense.g2_carnahan_starling(0.1)
    assert ds.length_unit_sigma.attrs["reduced_unit"] == "sigma"
    # the axes are numbers (all but engine, whose names are text)
    assert all(ds[a].attrs["units"] == "1" for a in GRID[1:]) and "units" not in ds.engine.attrs
    # numbers every member shares stay attributes
    for name in ("block_size", "collisions_per_step", "ensemble", "restitution", "method"):
        assert ds.attrs[name] == one.attrs[name], name
    # nothing of a member is lost: each of its attributes is in the merged file
    for k, v in one.attrs.items():
        if k in RESTATED:
            assert v in ds[RESTATED[k]].values or k == "engine"
        else:
            assert k in ds.attrs or k in ds.data_vars, k


def _kill_a_busy_worker(client, parts, total, report):
    """Once a member's part exists, SIGKILL a worker process that is running a member;
    ``report`` gets what was finished at that moment and what the worker held."""
    deadline = time.time() + 120
    while time.time() < deadline:
        finished = len(list(parts.glob("*.nc"))) if parts.exists() else 0
        if finished:
            busy = {w: ks for w, ks in client.processing().items() if ks}
            if not busy:
                report["finished"] = finished
                return
            worker, keys = next(iter(busy.items()))
            pid = client.run(os.getpid, workers=[worker])[worker]
            report.update(finished=finished, keys=list(keys), pid=pid)
            os.kill(pid, signal.SIGKILL)
            return
        time.sleep(0.02)


@pytest.mark.slow
def test_worker_killed_mid_run_gives_the_serial_result(cluster_client, slow_reference, tmp_path):
    out = tmp_path / "dist.nc"
    parts = sweep.parts_folder(out)
    report = {}
    killer = threading.Thread(
        target=_kill_a_busy_worker, args=(cluster_client, parts, 4, report), daemon=True
    )
    killer.start()
    ds = sweep.run(SLOW, out, scheduler=cluster_client)
    killer.join(timeout=10)
    # the kill happened while members were still running
    assert "pid" in report, f"no worker was killed mid-run: {report}"
    assert 1 <= report["finished"] < 4
    assert any(k.startswith("sweep-member-") for k in report["keys"])
    assert ds.attrs["members_finished"] == 4 and ds.attrs["members_failed"] == 0
    assert len(list(parts.glob("*.nc"))) == 4
    data_equal(xr.load_dataset(out), slow_reference)
    assert np.all(np.isfinite(ds.u.values))


def _sweep_cli(*args):
    return [sys.executable, "-m", "granulargas", "sweep", *map(str, args)]


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_recomputing(slow_reference, tmp_path):
    conf = tmp_path / "slow.toml"
    conf.write_text(toml_text(SLOW))
    out = tmp_path / "slow.nc"
    parts = sweep.parts_folder(out)
    proc = subprocess.Popen(
        _sweep_cli(conf, "--scheduler", "serial", "--out", out),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for_a_part(proc, parts, "the sweep finished before it could be interrupted")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.nc")}
    assert 1 <= len(before) < 4 and not out.exists()
    done = subprocess.run(
        _sweep_cli(conf, "--scheduler", "serial", "--out", out), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    after = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.nc")}
    assert len(after) == 4
    assert all(after[name] == mtime for name, mtime in before.items())
    assert not list(parts.glob(".*.tmp"))  # a write cut short by the kill is cleaned up
    data_equal(xr.load_dataset(out), slow_reference)


def recording_compute(member, threads, *, log_dir, fail_seed=None):
    """:func:`sweep.compute_member`, leaving one file per call in ``log_dir``; raises for
    members of seed ``fail_seed``. Importable by the workers (tests/ is on their sys.path)."""
    from pathlib import Path

    label = f"{member['delta']}-{member['seed']}"
    (Path(log_dir) / f"{label}@{uuid.uuid4().hex}").touch()
    if member["seed"] == fail_seed:
        raise RuntimeError(f"injected failure of member {label}")
    return sweep.compute_member(member, threads)


def calls(log_dir) -> dict:
    from collections import Counter

    return dict(Counter(p.name.split("@", 1)[0] for p in log_dir.iterdir()))


def check_failed_result(err, ds, out):
    assert [f["member"] for f in err.failures] == [
        "engine=dsmc, delta=0.05, n=2000, phi=0.1, seed=2",
        "engine=dsmc, delta=0.1, n=2000, phi=0.1, seed=2",
    ]
    assert all("RuntimeError: injected failure of member" in f["error"] for f in err.failures)
    assert "2 of 4 sweep members failed after a retry" in str(err)
    saved = xr.load_dataset(out)
    assert saved.attrs["members_failed"] == 2 and saved.attrs["members_finished"] == 2
    assert json.loads(saved.attrs["failures"]) == err.failures
    # nothing dropped: the failed entries are there, NaN
    assert saved.sizes["seed"] == 2 and saved.sizes["delta"] == 2
    assert np.all(np.isnan(saved.u.sel(seed=2).values))
    assert np.all(np.isfinite(saved.u.sel(seed=1).values))
    data_equal(saved, ds)


def test_failed_member_retried_recorded_and_resumed(small_reference, tmp_path):
    logs = tmp_path / "calls"
    logs.mkdir()
    out = tmp_path / "s.nc"
    failing = functools.partial(recording_compute, log_dir=logs, fail_seed=2)
    with pytest.raises(sweep.SweepError) as info:
        sweep.run(SMALL, out, scheduler="serial", compute=failing)
    check_failed_result(info.value, info.value.dataset, out)
    # each failing member tried twice (one retry), the others once
    assert calls(logs) == {"0.05-1": 1, "0.1-1": 1, "0.05-2": 2, "0.1-2": 2}
    parts = sweep.parts_folder(out)
    before = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.nc")}
    assert len(before) == 2
    # the rerun computes only the members without a part
    for p in logs.iterdir():
        p.unlink()
    working = functools.partial(recording_compute, log_dir=logs)
    ds = sweep.run(SMALL, out, scheduler="serial", compute=working)
    assert calls(logs) == {"0.05-2": 1, "0.1-2": 1}
    after = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.nc")}
    assert len(after) == 4 and all(after[k] == v for k, v in before.items())
    assert ds.attrs["members_failed"] == 0 and json.loads(ds.attrs["failures"]) == []
    data_equal(xr.load_dataset(out), small_reference)


@pytest.mark.slow
def test_failed_member_on_dask_retried_once(cluster_client, tmp_path, caplog):
    logs = tmp_path / "calls"
    logs.mkdir()
    out = tmp_path / "d.nc"
    failing = functools.partial(recording_compute, log_dir=logs, fail_seed=2)
    with caplog.at_level("WARNING", logger=sweep.log.name):
        with pytest.raises(sweep.SweepError) as info:
            sweep.run(SMALL, out, scheduler=cluster_client, compute=failing)
    check_failed_result(info.value, info.value.dataset, out)
    # one retry: two attempts of a failing member, on whichever workers
    assert calls(logs) == {"0.05-1": 1, "0.1-1": 1, "0.05-2": 2, "0.1-2": 2}
    # the first failure is reported too, not only the final one
    retried = [r.getMessage() for r in caplog.records if "retrying once" in r.getMessage()]
    assert len(retried) == 2 and all("seed=2" in m for m in retried)


def test_cli_exits_nonzero_when_members_fail(tmp_path, monkeypatch, capsys):
    conf = tmp_path / "s.toml"
    conf.write_text(toml_text(SMALL))

    def broken(member, threads=None):
        if member["delta"] == 0.1:
            raise ValueError("broken engine for the test")
        return original(member, threads)

    original = sweep.compute_member
    monkeypatch.setattr(sweep.runner, "compute_member", broken)
    assert cli.main(["sweep", str(conf), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert "granulargas: error: 2 of 4 sweep members failed after a retry" in err
    assert "member 2 (engine=dsmc, delta=0.1, n=2000, phi=0.1, seed=1): ValueError: broken" in err
    saved = xr.load_dataset(tmp_path / "s.nc")  # the default output: CONFIG with .nc
    assert saved.attrs["members_failed"] == 2


@pytest.mark.slow
def test_tls_cluster(small_reference, tmp_path):
    pytest.importorskip("cryptography")
    from distributed import LocalCluster
    from distributed.security import Security

    sec = Security.temporary()
    files = {}
    for name, attr in (
        ("ca", "tls_ca_file"),
        ("cert", "tls_client_cert"),
        ("key", "tls_client_key"),
    ):
        files[name] = tmp_path / f"{name}.pem"
        files[name].write_text(getattr(sec, attr))
    cluster = LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        protocol="tls://",
        security=sec,
        dashboard_address=None,
    )
    try:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        conf = tmp_path / "s.toml"
        conf.write_text(toml_text(SMALL))
        out = tmp_path / "tls.nc"
        argv = ["sweep", str(conf), "--out", str(out), "--scheduler", address]
        argv += ["--tls-ca-file", str(files["ca"]), "--tls-cert", str(files["cert"])]
        argv += ["--tls-key", str(files["key"])]
        assert cli.main(argv) == 0
        data_equal(xr.load_dataset(out), small_reference)
    finally:
        cluster.close()
    with pytest.raises(ValueError, match=r"tls_ca_file = .*no such file"):
        sweep.security_from_files(tmp_path / "missing.pem", files["cert"], files["key"])


def test_both_engines_and_constant_restitution_on_one_grid(tmp_path):
    cfg = {
        "engine": ["dsmc", "edmd"],
        "grid": {"epsilon": [0.9], "n": [500], "phi": [0.05, 0.1], "seed": [3]},
        "times": {"t_max": 5.0, "points": 4},
        "edmd": {"equilibration": 5.0},
    }
    ds = sweep.run(cfg, tmp_path / "both.nc", scheduler="serial")
    assert ds.u.dims == ("engine", "epsilon", "n", "phi", "seed", "t")
    assert list(ds.engine.values) == ["dsmc", "edmd"]
    assert list(ds.phi.values) == [0.05, 0.1]
    t = dsmc.log_times(5.0, 4, t_min=0.1)
    from granulargas import edmd

    one = edmd.simulate(500, 0.05, gg.Constant(0.9), t, seed=3, progress=False, equilibration=5.0)
    got = ds.sel(engine="edmd", epsilon=0.9, n=500, phi=0.05, seed=3)
    np.testing.assert_array_equal(got.pressure.values, one.pressure.values)
    np.testing.assert_array_equal(got.u.values, one.u.values)
    # a variable only EDMD produces is NaN on the DSMC rows; DSMC's own are finite
    assert np.all(np.isnan(ds.pressure.sel(engine="dsmc").values))
    assert np.all(np.isfinite(ds.u.sel(engine="dsmc").values))
    # units survive the merge of both engines; one engine's parameters are NaN on the other's
    assert ds.pressure.attrs["reduced_unit"] == one.pressure.attrs["reduced_unit"]
    assert ds.msd_sigma2.attrs["reduced_unit"] == "sigma^2"
    for name, engine in (("equilibration", "edmd"), ("block_size", "dsmc")):
        assert ds[name].dims == ("engine", "epsilon", "n", "phi", "seed")
        other = "dsmc" if engine == "edmd" else "edmd"
        assert np.all(np.isfinite(ds[name].sel(engine=engine).values))
        assert np.all(np.isnan(ds[name].sel(engine=other).values))
    assert float(ds.equilibration.sel(engine="edmd").max()) == 5.0


@pytest.mark.slow
def test_cli_help_and_progress_bar(tmp_path, capsys):
    out = subprocess.run(_sweep_cli("--help"), capture_output=True, text=True)
    assert out.returncode == 0 and "--scheduler" in out.stdout and "--tls-ca-file" in out.stdout
    conf = tmp_path / "s.toml"
    conf.write_text(toml_text(with_changes(SMALL, grid__seed=[1])))
    argv = ["sweep", str(conf), "--scheduler", "serial", "--progress"]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert "sweep: 100%" in captured.err and "2/2" in captured.err
    assert f"wrote {tmp_path / 's.nc'}: 2 members" in captured.out


@pytest.mark.slow
def test_second_sweep_to_the_same_output_is_refused(tmp_path):
    """While one sweep runs to an output, another one to it is refused (it would delete the
    first one's temporary files as stale); the lock goes with the process that held it."""
    out = tmp_path / "locked.nc"
    parts = sweep.parts_folder(out)
    parts.mkdir()
    tmp = parts / ".running.nc.tmp"
    tmp.write_bytes(b"a write in progress")
    with sweep.store.exclusive(parts, out):
        with pytest.raises(RuntimeError, match=r"another sweep is running to this output"):
            sweep.run(SMALL, out, scheduler="serial")
        assert tmp.exists() and not any(parts.glob("*.nc")) and not out.exists()
    # a lock held by a process that was killed is no lock
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path; from granulargas import sweep\n"
            "with sweep.store.exclusive(Path(sys.argv[1]), Path(sys.argv[2])):\n"
            "    print('held', flush=True); time.sleep(600)",
            str(parts),
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RuntimeError, match=r"locked\.nc"):
            sweep.run(SMALL, out, scheduler="serial")
    finally:
        holder.kill()
        holder.wait()
    ds = sweep.run(SMALL, out, scheduler="serial")
    assert ds.attrs["members_finished"] == 4 and out.exists() and not tmp.exists()


# -- outputs -------------------------------------------------------------------------------


def must_not_run(member, threads):
    pytest.fail("a member was computed although the sweep should have been refused")


def test_existing_file_not_of_this_sweep_is_not_overwritten(tmp_path, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("a week of notes")
    with pytest.raises(FileExistsError) as info:
        sweep.run(SMALL, precious, scheduler="serial", compute=must_not_run)
    assert str(info.value).startswith(f"out = {precious} exists and is not a result of this sweep")
    assert "--overwrite" in str(info.value) and "overwrite=True" in str(info.value)
    assert precious.read_text() == "a week of notes"
    assert not sweep.parts_folder(precious).exists()
    conf = tmp_path / "s.toml"
    conf.write_text(toml_text(SMALL))
    argv = ["sweep", str(conf), "--scheduler", "serial", "--out", str(precious)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert f"granulargas: error: out = {precious} exists and is not a result" in err
    assert precious.read_text() == "a week of notes"
    # the result of another sweep (another time grid) is not replaced either
    other = tmp_path / "other.nc"
    sweep.run(with_changes(SMALL, times__t_max=10.0), other, scheduler="serial")
    before = other.read_bytes()
    with pytest.raises(FileExistsError, match="is not a result of this sweep"):
        sweep.run(SMALL, other, scheduler="serial", compute=must_not_run)
    assert other.read_bytes() == before
    # unless asked to
    assert cli.main([*argv, "--overwrite"]) == 0
    assert xr.load_dataset(precious).attrs["members_finished"] == 4
    ds = sweep.run(SMALL, other, scheduler="serial", overwrite=True)
    assert json.loads(ds.attrs["sweep_config"])["times"]["t_max"] == 20.0


def test_rerun_and_extended_grid_replace_their_own_result(tmp_path):
    out = tmp_path / "grow.nc"
    one_seed = with_changes(SMALL, grid__seed=[1])
    sweep.run(one_seed, out, scheduler="serial")
    sweep.run(one_seed, out, scheduler="serial")  # a rerun (a resume) replaces its result
    ds = sweep.run(SMALL, out, scheduler="serial")  # so does a grid extended by a seed
    assert ds.sizes["seed"] == 2 and xr.load_dataset(out).sizes["seed"] == 2
    # fewer members would drop finished ones from the file: not without --overwrite
    with pytest.raises(FileExistsError, match="is not a result of this sweep"):
        sweep.run(one_seed, out, scheduler="serial", compute=must_not_run)
    assert xr.load_dataset(out).sizes["seed"] == 2


def test_output_path_checked_before_any_work(tmp_path, capsys):
    missing = tmp_path / "missing" / "o.nc"
    with pytest.raises(FileNotFoundError) as info:
        sweep.run(SMALL, missing, scheduler="serial", compute=must_not_run)
    assert str(info.value) == (
        f"out = {missing}: the folder {missing.parent} does not exist; create it first"
    )
    assert not missing.parent.exists()
    folder = tmp_path / "a-folder"
    folder.mkdir()
    with pytest.raises(IsADirectoryError, match=f"out = {folder} is a folder"):
        sweep.run(SMALL, folder, scheduler="serial", compute=must_not_run)
    if os.path.isdir("/sys"):  # os.access says yes to root there; creating a file fails
        with pytest.raises(PermissionError, match=r"out = /sys/o.nc: the folder /sys is not wr"):
            sweep.run(SMALL, "/sys/o.nc", scheduler="serial", compute=must_not_run)
    blocked = tmp_path / "blocked.nc"
    sweep.parts_folder(blocked).write_text("not a folder")
    with pytest.raises(NotADirectoryError, match=r"blocked\.nc\.parts exists and is not a folder"):
        sweep.run(SMALL, blocked, scheduler="serial", compute=must_not_run)
    # the config's out, relative to the config's folder: the folder is not made silently
    conf = tmp_path / "c.toml"
    conf.write_text(toml_text(with_changes(SMALL, out="results/s.nc")))
    assert cli.main(["sweep", str(conf), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert f"the folder {tmp_path / 'results'} does not exist; create it first" in err
    assert not (tmp_path / "results").exists()


# -- a cluster that goes away, or never has workers ----------------------------------------


@contextlib.contextmanager
def dask_process(kind, *args):
    """``dask scheduler|worker ARGS`` as a process of its own, killed at the end."""
    proc = subprocess.Popen(
        [sys.executable, "-m", f"distributed.cli.dask_{kind}", *map(str, args)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


@contextlib.contextmanager
def dask_scheduler(folder):
    """A scheduler process on localhost: yields (process, address)."""
    file = folder / "scheduler.json"
    args = ("--scheduler-file", file, "--host", "127.0.0.1", "--port", 0, "--no-dashboard")
    with dask_process("scheduler", *args) as proc:
        deadline = time.time() + 60
        while True:
            try:
                address = json.loads(file.read_text())["address"]
                break
            except (OSError, ValueError, KeyError):
                assert proc.poll() is None, "the scheduler did not start"
                assert time.time() < deadline, "the scheduler did not start within 60 s"
                time.sleep(0.05)
        yield proc, address


def dask_worker(address):
    return dask_process("worker", address, "--nthreads", 1, "--no-nanny", "--no-dashboard")


@pytest.mark.slow
def test_lost_scheduler_reported_once_and_resumable(slow_reference, tmp_path):
    conf = tmp_path / "slow.toml"
    conf.write_text(toml_text(SLOW))
    out = tmp_path / "lost.nc"
    parts = sweep.parts_folder(out)
    with dask_scheduler(tmp_path) as (scheduler, address), dask_worker(address):
        proc = subprocess.Popen(
            _sweep_cli(conf, "--scheduler", address, "--out", out),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            _wait_for_a_part(proc, parts, "the sweep finished before its scheduler was killed")
            scheduler.kill()
            _, err = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert proc.returncode == 2, err
    finished = len(list(parts.glob("*.nc")))
    assert 1 <= finished < 4
    # said once, clearly, without a traceback or a "cancelled" per member
    assert err.strip().splitlines() == [
        f"granulargas: error: the Dask scheduler at {address} was lost; {finished} of 4 "
        f"members finished, kept in {parts}; rerun to resume"
    ], err
    assert not out.exists()  # no merged file that looks like failed members
    done = subprocess.run(
        _sweep_cli(conf, "--scheduler", "serial", "--out", out), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    data_equal(xr.load_dataset(out), slow_reference)


@pytest.mark.slow
def test_scheduler_without_workers_warns_naming_it(small_reference, tmp_path):
    conf = tmp_path / "s.toml"
    conf.write_text(toml_text(SMALL))
    out = tmp_path / "waited.nc"
    err_file = tmp_path / "stderr.txt"
    code = (
        "import sys; from granulargas import cli, sweep; sweep.runner.NO_WORKER_TIMEOUT = 0.5; "
        "sys.exit(cli.main(sys.argv[1:]))"
    )
    with dask_scheduler(tmp_path) as (_, address):
        with open(err_file, "w") as err:
            proc = subprocess.Popen(
                [sys.executable, "-c", code, "sweep", conf, "--scheduler", address, "--out", out],
                stdout=subprocess.DEVNULL,
                stderr=err,
            )
        try:
            deadline = time.time() + 60
            while "no Dask worker" not in err_file.read_text():
                assert proc.poll() is None, err_file.read_text()
                assert time.time() < deadline, "no warning within 60 s"
                time.sleep(0.05)
            # the sweep goes on waiting: a worker that connects now runs it
            with dask_worker(address):
                assert proc.wait(timeout=120) == 0, err_file.read_text()
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    text = err_file.read_text()
    assert text.count("no Dask worker") == 1, text
    assert (
        f"sweep: no Dask worker is connected to the scheduler at {address} after 0.5 s; "
        "the members wait for one" in text
    )
    data_equal(xr.load_dataset(out), small_reference)
