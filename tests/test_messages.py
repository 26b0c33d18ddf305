"""Messages a command-line user reads: they name the command line's options, not the Python
API's, and a bad argument is refused by its name before any work.

Each test here failed before its fix: a checkpoint of another run said "pass resume=False" on
the command line, and ``--t-min 10 --t-max 1`` said only "times must be strictly increasing"."""

import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas import cli, dsmc
from granulargas.engines import driver

RUN = ["dsmc", "--epsilon", "0.8", "--n", "2000", "--t-max", "2", "--n-times", "3"]


def test_a_checkpoint_of_another_run_names_the_command_line_options(tmp_path, capsys):
    out = tmp_path / "run.nc"
    ckpt = tmp_path / "run.nc.ckpt"
    # a checkpoint of another run (here: another key), left by an interrupted run
    sim = dsmc.Simulation(2000, gg.Constant(0.8), seed=5)
    run_key = {"engine": "another run"}
    sim.save_checkpoint(ckpt, {"run": run_key, "done": [], "wall_seconds": 0.0})
    assert cli.main([*RUN, "--resume", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"checkpoint {ckpt} belongs to a different run" in err
    assert "--resume continues only the run that wrote it" in err
    assert "another --checkpoint" in err and "resume=False" not in err
    assert not out.exists() and ckpt.exists()
    # without --resume it is not continued, and --overwrite does not replace it either
    for extra in ([], ["--overwrite"]):
        assert cli.main([*RUN, *extra, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "pass --resume to continue it, or remove it (--overwrite replaces" in err
    assert ckpt.exists() and not out.exists()
    # another --checkpoint runs it
    other = tmp_path / "other.ckpt"
    assert cli.main([*RUN, "--resume", "--checkpoint", str(other), "--out", str(out)]) == 0
    assert xr.load_dataset(out).sizes["t"] == 4
    # the Python API keeps its own words
    with pytest.raises(driver.CheckpointMismatch, match="pass resume=False"):
        dsmc.simulate(2000, gg.Constant(0.8), [0.0, 1.0], checkpoint=ckpt, resume=True)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--t-min", "10", "--t-max", "1"],
         "--t-min = 10.0 is out of range; allowed: (0, --t-max = 1.0)"),
        (["--t-min", "1", "--t-max", "1"], "--t-min = 1.0 is out of range"),
        (["--t-min", "0", "--t-max", "1"], "--t-min = 0.0 is out of range"),
        (["--t-min", "nan", "--t-max", "1"], "--t-min = nan is out of range"),
    ],
)  # fmt: skip
def test_a_first_time_beyond_the_last_names_both_options(tmp_path, capsys, monkeypatch, args,
                                                        message):  # fmt: skip
    def never(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(dsmc, "simulate", never)
    base = ["dsmc", "--epsilon", "0.8", "--n", "2000", "--out", str(tmp_path / "r.nc")]
    assert cli.main([*base, *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "strictly increasing" not in err


def test_the_default_first_time_fits_a_short_run(tmp_path):
    """Left out, ``--t-min`` is 0.01, or t_max/10 where that is smaller: a run to t = 0.005
    has log-spaced times (it had 60 equal times, refused as not increasing)."""
    out = tmp_path / "r.nc"
    assert cli.main([*RUN[:-4], "--t-max", "0.005", "--n-times", "4", "--out", str(out)]) == 0
    t = xr.load_dataset(out).t.values
    assert t[0] == 0.0 and np.isclose(t[1], 0.0005) and t[-1] == 0.005
    assert np.all(np.diff(t) > 0)


def test_log_times_ends_at_t_max():
    """One point is t_max itself (it was t_min); several need t_min < t_max."""
    assert list(driver.log_times(5.0, 1, t_min=0.1)) == [0.0, 5.0]
    t = driver.log_times(5.0, 4, t_min=0.1)
    assert t[1] == 0.1 and t[-1] == 5.0 and np.all(np.diff(t) > 0)
    with pytest.raises(ValueError, match=r"t_min = 5\.0 is out of range"):
        driver.log_times(5.0, 4, t_min=5.0)


def test_a_deviation_is_printed_with_its_verdict():
    """``validate edmd`` printed "9.25e-03 (6.1 σ)" with nothing to say whether that passes."""
    from granulargas.report.validation_doc import judged

    assert judged("9.25e-03", 2.5, 3.9, False, "2%") == "9.25e-03 (2.5 σ ≤ 3.9): agrees"
    assert judged("9.25e-03", 6.1, 3.9, True, "2%") == (
        "9.25e-03 (6.1 σ > 3.9): significant; within 2%"
    )
    assert judged("3.1e-02", 6.1, 3.9, False, "2%").endswith("significant; **fails** (2%)")
