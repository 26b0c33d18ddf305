"""What a run costs, said before it surprises: the wall time of observing many output times,
and the size of an EDMD run's GSD snapshots.

Each test failed before its fix: ``--n-times 100000`` at N = 2·10⁵ ran for hours (11 ms an
observation) with no word, and the README's EDMD example wrote a 511 MB GSD file unannounced,
with no way to thin its frames."""

import logging
import math

import gsd.hoomd
import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas import cli, dsmc, edmd
from granulargas.engines import driver

VISCO = gg.Viscoelastic(0.1)


def test_output_times_that_dominate_a_run_are_announced_with_their_cost(monkeypatch, caplog):
    """The thresholds are lowered so that a run of a second shows what a run of hours does:
    1000 output times of N = 5000 over 𝒩 ≈ 0.5 cost far more than their collisions."""
    monkeypatch.setattr(driver, "OBSERVING_MIN_SECONDS", 0.0)
    monkeypatch.setattr(driver, "OBSERVING_MIN_WARN_SECONDS", 0.0)
    caplog.set_level(logging.WARNING, logger="granulargas")
    dsmc.simulate(5000, VISCO, np.linspace(0.0, 0.5, 1001), seed=1, progress=False)
    said = [r.getMessage() for r in caplog.records if "will dominate" in r.message]
    assert len(said) == 1, said  # once, not at every record
    assert said[0].startswith("DSMC: its output times will dominate this run: each of the ")
    assert "ms (observing" in said[0] and "--n-times" in said[0]
    # a run whose collisions cost more than its few output times says nothing
    caplog.clear()
    dsmc.simulate(50_000, VISCO, dsmc.log_times(3e3, 12), seed=1, progress=False)
    assert not [r for r in caplog.records if "will dominate" in r.message]


def test_the_projection_of_the_cost_of_output_times():
    """The fit and the projection on made-up timings: an advance costs 2 ms plus 0.5 s per
    collision per particle, an observation 3 ms."""
    cost = driver.ObservingCost("DSMC", records_left=1000, collisions_left=100.0)
    for c in (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 4.0):
        cost.interval(0.002 + 0.5 * c, c, 0.003)
    alpha, beta, record = cost.fit()
    assert alpha == pytest.approx(0.002) and beta == pytest.approx(0.5)
    assert record == pytest.approx(0.003)
    # 1000 × 5 ms = 5 s of output times against 0.5 × 100 = 50 s of collisions
    assert not cost.warned
    many = driver.ObservingCost("EDMD", records_left=100_000, collisions_left=100.0)
    for c in (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 2.0):
        many.interval(0.002 + 0.5 * c, c, 0.003)
    assert many.warned  # 500 s of output times against 50 s of collisions
    # equal intervals cannot split the two: all is put on the collisions
    even = driver.ObservingCost("DSMC", records_left=100, collisions_left=1.0)
    for _ in range(8):
        even.interval(0.01, 0.1, 0.001)
    assert even.fit() == pytest.approx((0.0, 0.1, 0.001))


def test_snapshot_size_is_what_the_file_holds(tmp_path):
    """``snapshot_bytes`` against the GSD file written: the frames' arrays are the file but a
    few kB, less the arrays GSD leaves out of a later frame where they equal frame 0's (the
    diameters, 4 bytes a particle, and at most the images, 12)."""
    n = 2000
    path = tmp_path / "s.gsd"
    edmd.simulate(n, 0.1, VISCO, [0.0, 0.5, 1.0, 4.0], seed=2, snapshots=path)
    size = path.stat().st_size
    full = edmd.snapshot_bytes(n)
    assert full + 3 * (full - 16 * n) < size < 4 * full + 4 * 4096
    assert edmd.snapshot_bytes(100_000) == 8_800_000


def test_snapshot_every_thins_the_frames_and_resumes_them(tmp_path, caplog):
    times = dsmc.log_times(2.0, 9)  # 10 output times
    assert list(edmd.snapshot_indices(10, 4)) == [0, 4, 8, 9]
    assert list(edmd.snapshot_indices(10, 1)) == list(range(10))
    assert list(edmd.snapshot_indices(10, 20)) == [0, 9]
    caplog.set_level(logging.INFO, logger="granulargas")
    path = tmp_path / "s.gsd"
    md = edmd.simulate(1000, 0.1, VISCO, times, seed=3, snapshots=path, snapshot_every=4)
    assert f"snapshots {path}: 4 frames of 1000 particles, up to 0.352 MB" in caplog.text
    with gsd.hoomd.open(str(path), "r") as f:
        t = [float(fr.log["granulargas/t"][0]) for fr in f]
    np.testing.assert_allclose(t, times[[0, 4, 8, 9]], rtol=1e-12)
    # the frames are the states of the run: its last frame's velocities give its u
    with gsd.hoomd.open(str(path), "r") as f:
        v = f[len(f) - 1].log["granulargas/velocity"]
    assert np.mean(np.sum(v**2, axis=1)) / 3 == pytest.approx(float(md.u[-1]), rel=1e-12)
    with pytest.raises(ValueError, match="snapshot_every = 0 is out of range"):
        edmd.simulate(1000, 0.1, VISCO, times, snapshots=tmp_path / "x.gsd", snapshot_every=0)


def test_cli_snapshot_every(tmp_path, capsys):
    out, snap = tmp_path / "md.nc", tmp_path / "md.gsd"
    args = ["edmd", "--epsilon", "0.9", "--n", "500", "--t-max", "1", "--n-times", "6"]
    assert cli.main([*args, "--out", str(out), "--snapshots", str(snap), "--snapshot-every",
                     "3"]) == 0  # fmt: skip
    with gsd.hoomd.open(str(snap), "r") as f:
        assert len(f) == 3  # times 0, 3 and the last (6) of the 7
    assert xr.load_dataset(out).sizes["t"] == 7
    with pytest.raises(SystemExit, match="2"):
        cli.main([*args, "--out", str(out), "--snapshot-every", "0", "--overwrite"])
    assert "argument --snapshot-every: expected an integer" in capsys.readouterr().err


def test_the_readme_states_the_size_of_its_edmd_example():
    """The README's EDMD example with snapshots: its frames and their size, recomputed from
    its command line (the default 60 log-spaced times after t = 0)."""
    import re
    import shlex
    from pathlib import Path

    text = (Path(__file__).parents[1] / "README.md").read_text()
    line = re.search(r"granulargas edmd (.*?)#", text.replace("\\\n", " "), re.S).group(1)
    args = cli.build_parser().parse_args(["edmd", *shlex.split(line)])
    times = dsmc.log_times(args.t_max, args.n_times)
    frames = edmd.snapshot_indices(times.size, args.snapshot_every).size
    size = frames * edmd.snapshot_bytes(args.n)
    assert f"# {frames} frames, ≤ {math.ceil(size / 1e6)} MB" in text
    every = times.size * edmd.snapshot_bytes(args.n)
    text = " ".join(text.split())
    assert f"each of the {times.size} output times of the example above would be " in text
    assert f"would be {round(every / 1e6)} MB" in text


def test_a_steady_state_on_an_even_grid_is_not_taken_for_stepping():
    """A driven gas in its steady state, observed on an even time grid: every interval has the
    same collisions but for noise (1 %), so their slope against the wall time says nothing;
    the cost is then all counted as collisions, not as the output times' stepping (which had
    a driven run of 100 even output times warn that its output times cost it everything)."""
    rng = np.random.default_rng(0)
    cost = driver.ObservingCost("DSMC", records_left=100, collisions_left=100.0)
    for _ in range(20):
        c = 1.0 + 0.01 * rng.standard_normal()
        cost.interval(0.2 * (1.0 + 0.01 * rng.standard_normal()), c, 1e-3)
    alpha, beta, _ = cost.fit()
    assert alpha == 0.0 and beta > 0.19
    assert not cost.warned


def test_a_driven_run_is_not_taken_for_its_output_times(caplog, monkeypatch):
    """A driven DSMC run relaxing to its steady state on an even grid: its steps follow the
    drive (their number per interval grows with the interval, not with its collisions), which
    the fit read as the cost of the output times; a driven run is not fitted, so no warning."""
    from granulargas import forcing

    caplog.set_level(logging.WARNING)
    monkeypatch.setattr(driver, "OBSERVING_MIN_SECONDS", 0.0)  # a small run, judged at once
    monkeypatch.setattr(driver, "OBSERVING_MIN_WARN_SECONDS", 0.0)
    t = np.linspace(0.0, 30.0, 301)
    dsmc.simulate(2000, gg.Constant(0.5), t, seed=1, drive=forcing.WhiteNoise(0.25),
                  collisions_per_step=0.25, progress=False)  # fmt: skip
    assert "will dominate" not in caplog.text
