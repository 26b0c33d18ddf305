"""Runs a user can trust: no lost work, no clobbered files, what determines a run (issue 15).

Each test here failed before its fix: periodic checkpoints of runs with short output
intervals, GSD frames after a kill and a resume, outputs overwritten or checked only after the
run, aborts and tracebacks instead of errors, and the statement of what determines a run."""

import os
import shutil

import numpy as np
import pytest
import xarray as xr
from test_dsmc import same_data

import granulargas as gg
from granulargas import cli, dsmc, edmd

VISCO = gg.Viscoelastic(0.1)


# -- 1. periodic checkpoints -------------------------------------------------------------------
@pytest.mark.parametrize("engine", ["dsmc", "edmd"])
def test_short_output_intervals_are_checkpointed(tmp_path, engine):
    """Every output interval here takes far less than the 0.5 s slice of an advance, so each
    advance returns at once: the checkpoint must still be written every ``checkpoint_every``
    seconds (here: after every record), and a crash (no save on the way out, like kill -9)
    loses nothing that the checkpoint held."""
    times = dsmc.log_times(3.0, 12, t_min=0.05)
    ckpt = tmp_path / "run.ckpt"
    seen = []

    def crash(sim, obs):
        seen.append(ckpt.exists())
        if len(seen) == 9:
            raise RuntimeError("crash")  # not KeyboardInterrupt: nothing is saved on the way

    if engine == "dsmc":
        run = lambda **kw: dsmc.simulate(3000, VISCO, times, seed=4, **kw)  # noqa: E731
    else:
        run = lambda **kw: edmd.simulate(800, 0.1, VISCO, times, seed=4, **kw)  # noqa: E731
    ref = run()
    with pytest.raises(RuntimeError, match="crash"):
        run(checkpoint=ckpt, checkpoint_every=0.0, observers=[crash])
    # the observers of record k run before the save after record k: from the second on, a
    # checkpoint of the previous records exists
    assert seen[0] is False and all(seen[1:])
    resumed = run(checkpoint=ckpt, resume=True)
    assert same_data(ref, resumed)


# -- 2. GSD snapshots after a kill and a resume ----------------------------------------------
def test_snapshots_after_a_kill_and_resume_have_each_frame_once(tmp_path):
    """A kill after frames were written but before the next checkpoint (emulated: the
    checkpoint of record 3 put back after a crash at record 7) must not repeat those frames:
    the resumed file equals the uninterrupted one, frame by frame."""
    import gsd.hoomd

    times = dsmc.log_times(3.0, 10, t_min=0.05)
    ref_gsd, gsd_path = tmp_path / "ref.gsd", tmp_path / "run.gsd"
    ckpt, kept = tmp_path / "run.ckpt", tmp_path / "kept.ckpt"
    run = lambda **kw: edmd.simulate(600, 0.1, VISCO, times, seed=5, **kw)  # noqa: E731
    ref = run(snapshots=ref_gsd)
    seen = []

    def crash(sim, obs):
        seen.append(obs.t)
        if len(seen) == 4:
            shutil.copy(ckpt, kept)  # the checkpoint of the first three records
        if len(seen) == 8:
            raise RuntimeError("crash")

    with pytest.raises(RuntimeError, match="crash"):
        run(snapshots=gsd_path, checkpoint=ckpt, checkpoint_every=0.0, observers=[crash])
    shutil.copy(kept, ckpt)
    with gsd.hoomd.open(str(gsd_path), "r") as f:
        assert len(f) == 7  # frames 4-7 are newer than the checkpoint
    resumed = run(snapshots=gsd_path, checkpoint=ckpt, resume=True)
    assert same_data(ref, resumed)
    with gsd.hoomd.open(str(ref_gsd), "r") as a, gsd.hoomd.open(str(gsd_path), "r") as b:
        ta = [float(fr.log["granulargas/t"][0]) for fr in a]
        tb = [float(fr.log["granulargas/t"][0]) for fr in b]
        assert tb == ta == [float(t) for t in times]
        for fa, fb in zip(a, b, strict=True):
            assert np.array_equal(fa.log["granulargas/position"], fb.log["granulargas/position"])
    # a snapshots file that lacks frames the checkpoint relies on is refused, not extended
    shutil.copy(kept, ckpt)
    with gsd.hoomd.open(str(gsd_path), "w"):
        pass
    with pytest.raises(ValueError, match="holds 0 frames"):
        run(snapshots=gsd_path, checkpoint=ckpt, resume=True)


# -- 3, 4. outputs: never replaced unasked, checked before the run ----------------------------
RUN = ["dsmc", "--epsilon", "0.8", "--n", "2000", "--t-max", "2", "--n-times", "3"]


def test_existing_outputs_are_not_replaced_without_overwrite(tmp_path, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("three months of notes")
    assert cli.main([*RUN, "--out", str(precious)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert precious.read_text() == "three months of notes"
    # --resume of a run whose result exists (another seed, no checkpoint) is refused too
    out = tmp_path / "run.nc"
    assert cli.main([*RUN, "--out", str(out)]) == 0
    first = out.read_bytes()
    assert cli.main([*RUN, "--seed", "7", "--resume", "--out", str(out)]) == 2
    assert out.read_bytes() == first
    assert cli.main([*RUN, "--seed", "7", "--overwrite", "--out", str(out)]) == 0
    assert xr.load_dataset(out).attrs["seed"] == 7
    # the snapshots of EDMD likewise
    snap = tmp_path / "precious.gsd"
    snap.write_text("not a trajectory")
    md = ["edmd", "--epsilon", "0.9", "--n", "500", "--t-max", "1", "--n-times", "2"]
    assert cli.main([*md, "--out", str(tmp_path / "md.nc"), "--snapshots", str(snap)]) == 2
    assert "--snapshots" in capsys.readouterr().err
    assert snap.read_text() == "not a trajectory" and not (tmp_path / "md.nc").exists()


def test_resume_says_what_it_found(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run.nc"
    assert cli.main([*RUN, "--resume", "--out", str(out)]) == 0
    assert f"no checkpoint at {out}.ckpt: DSMC starts from t = 0" in capsys.readouterr().err
    # interrupted (Ctrl-C in the third record): a checkpoint and how to go on, no traceback
    out.unlink()
    calls = []
    real = dsmc.Simulation.record

    def record(self):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self)

    monkeypatch.setattr(dsmc.Simulation, "record", record)
    assert cli.main([*RUN, "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert f"checkpoint saved to {out}.ckpt; resume with: granulargas dsmc" in err
    assert err.rstrip().endswith("--resume") and "Traceback" not in err
    monkeypatch.setattr(dsmc.Simulation, "record", real)
    assert cli.main([*RUN, "--out", str(out), "--resume"]) == 0
    assert "resuming DSMC from checkpoint" in capsys.readouterr().err
    assert cli.main([*RUN, "--out", str(tmp_path / "ref.nc")]) == 0
    assert same_data(xr.load_dataset(tmp_path / "ref.nc"), xr.load_dataset(out))


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--out", "{tmp}/missing/run.nc", "the folder {tmp}/missing does not exist"),
        ("--out", "{tmp}", "is a folder"),
        ("--checkpoint", "{tmp}/missing/run.ckpt", "the folder {tmp}/missing does not exist"),
        ("--snapshots", "{tmp}/missing/s.gsd", "the folder {tmp}/missing does not exist"),
        # a folder os.access calls writable for root, where creating a file fails
        ("--out", "/sys/run.nc", "the folder /sys is not writable"),
        ("--snapshots", "/sys/md.gsd", "the folder /sys is not writable"),
        ("--checkpoint", "/sys/run.ckpt", "the folder /sys is not writable"),
    ],
)
def test_output_paths_are_checked_before_the_run(tmp_path, capsys, monkeypatch, flag, value,
                                                  message):  # fmt: skip
    def never(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(edmd, "simulate", never)
    args = ["edmd", "--epsilon", "0.9", "--n", "500", "--out", str(tmp_path / "run.nc")]
    args += [flag, value.format(tmp=tmp_path)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert message.format(tmp=tmp_path) in err and flag in err
    # the Python API checks its own output paths before any work as well
    with pytest.raises(ValueError, match=r"folder .* does not exist"):
        dsmc.simulate(500, VISCO, [0.0, 1e9], checkpoint=tmp_path / "missing" / "c.ckpt")


@pytest.mark.skipif(not os.path.isdir("/sys"), reason="no /sys on this platform")
def test_a_folder_where_no_file_can_be_created_is_refused_before_any_work(tmp_path):
    """The check creates a file, as the write will: os.access says yes to root on /sys."""
    from granulargas import checks

    with pytest.raises(ValueError, match=r"checkpoint /sys/c.ckpt: the folder /sys is not wr"):
        dsmc.simulate(500, VISCO, [0.0, 1e9], checkpoint="/sys/c.ckpt")
    with pytest.raises(ValueError, match=r"snapshots /sys/s.gsd: the folder /sys is not writable"):
        edmd.simulate(500, 0.1, VISCO, [0.0, 1e9], snapshots="/sys/s.gsd")
    # a writable folder passes, and the check leaves nothing behind
    assert checks.output_path("out", tmp_path / "r.nc") == tmp_path / "r.nc"
    assert list(tmp_path.iterdir()) == []


# -- 5. errors, not aborts, hangs or tracebacks -------------------------------------------------
def test_a_state_larger_than_the_memory_is_refused_before_allocating(monkeypatch):
    from granulargas import checks

    monkeypatch.setattr(checks, "available_memory", lambda: 1e9)
    with pytest.raises(ValueError, match=r"n_particles = 100000000 needs about 12 GB .* <= 8"):
        dsmc.Simulation(10**8, VISCO)
    with pytest.raises(ValueError, match=r"n_particles = 100000000 needs about .* for EDMD"):
        edmd.Simulation(10**8, 0.1, VISCO)
    # the estimate covers what a gas holds once built
    assert (
        dsmc.Simulation(5000, VISCO).bytes_per_particle <= gg._core.Dsmc.peak_bytes_per_particle()
    )
    md = edmd.Simulation(5000, 0.1, VISCO)
    assert md.bytes_per_particle <= gg._core.Edmd.peak_bytes_per_particle(5000, 0.1, 0.0, 1.0)


@pytest.mark.parametrize(
    ("model", "t_max", "message"),
    [
        (gg.Constant(1.0), 1e300, r"out of range; allowed: at most 1e\+30"),
        (gg.Constant(1.0), 1e12, r"about 1e\+12 collisions per particle; allowed: at most 1e\+09"),
        (gg.Constant(0.5), 1e20, r"cooled to u ≈ 6.4e-39; allowed: u >= 1e-20.*t <= 7.99e\+10"),
        # the Maxwellian estimate with the exact ε (zero order in δ: 5.75e-32)
        (VISCO, 1e20, r"u ≈ 5.76e-32.*t <= 1.8e\+13"),
    ],
)
def test_a_last_time_no_run_can_reach_is_refused_at_once(model, t_max, message):
    """(An elastic run to 1e300 or a cold one past the rounding floor of u ran on without end:
    the gas stops cooling near u = 1e-32.)"""
    for run in (
        lambda: dsmc.simulate(500, model, [0.0, t_max]),
        lambda: edmd.simulate(500, 0.1, model, [0.0, t_max]),
    ):
        with pytest.raises(ValueError, match=message):
            run()


def test_reachable_horizons_run(tmp_path):
    """Just inside the horizon of a cold gas: the run ends, at the temperature of the kinetic
    theory (Haff's law with a2), not at the rounding floor near 1e-32. The scatter of u over
    seeds at N = 1000 after 𝒩 = 182 is 2 % (seeds 1-3: -1.1, +2.9, +2.2 %): 10 % is 5σ."""
    times = dsmc.log_times(7.99e10, 20)
    ds = dsmc.simulate(1000, gg.Constant(0.5), times, seed=1)
    theory = gg.kinetics.solve(t=times, model="constant", epsilon=0.5).u[-1]
    assert float(ds.u[-1]) == pytest.approx(theory, rel=0.1)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--delta", "0.1", "--n", "1e7"], "--n = 10000000 output times is out of range; "
                                           "allowed: [1, 100000]"),
        (["--n", "1e9"], "--n = 1000000000 output times is out of range"),
        (["--n", "1e9", "--delta", "0.1", "--epsilon", "0.5"], "--n = 1000000000"),
        (["--n", "1e5"], "give --delta (viscoelastic), --epsilon (constant), or --law"),
        (["--epsilon", "0.5", "--model", "full"], "--model applies to --delta"),
    ],
)  # fmt: skip
def test_kinetics_arguments_are_checked_before_any_work(capsys, monkeypatch, args, message):
    """(``--n 1e9`` made the grid and solved before a word: killed by the kernel after 51 s,
    or 56 s before it said to give --delta.)"""
    from granulargas.theory import kinetics

    def never(*args, **kwargs):
        raise AssertionError("the equations were solved")

    monkeypatch.setattr(kinetics, "solve", never)
    assert cli.main(["kinetics", *args]) == 2
    assert message in capsys.readouterr().err


def test_kinetics_at_its_most_output_times_runs(capsys):
    assert cli.main(["kinetics", "--delta", "0.1", "--t-max", "10", "--n", "1e5"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[0].split()[:3] == ["t", "u", "a2"] and len(rows) > 25


def test_kinetics_t_max_beyond_its_range_is_an_error(capsys):
    assert cli.main(["kinetics", "--delta", "0.1", "--t-max", "1e300"]) == 2
    assert "--t-max = 1e+300 is out of range; allowed: (0.01, 1e+30]" in capsys.readouterr().err
    assert cli.main(["kinetics", "--delta", "0.1", "--t-max", "1e30", "--n", "20"]) == 0


# -- 8. what determines a run ----------------------------------------------------------------
def test_edmd_observing_is_passive():
    """EDMD: the observation grid leaves the trajectory unchanged, bit for bit."""
    coarse = edmd.simulate(1500, 0.15, VISCO, [0.0, 5.0, 20.0], seed=8)
    fine = edmd.simulate(1500, 0.15, VISCO, np.linspace(0.0, 20.0, 41), seed=8)
    for k in ("u", "a2", "a3", "msd", "collisions_per_particle", "histogram"):
        assert np.array_equal(coarse[k].values, fine[k].sel(t=coarse.t).values), k
    assert "not the observation times" in coarse.attrs["determined_by"]
    # what the statement names does change the bits
    other = edmd.simulate(1500, 0.15, VISCO, [0.0, 5.0, 20.0], seed=8, cell=2.0)
    assert not np.array_equal(coarse.u.values, other.u.values)


def test_dsmc_is_determined_by_what_its_attribute_says():
    """DSMC: seed, parameters and the observation times fix the run, whatever the threads; a
    step ends on each observation time, so another grid is another trajectory (stated)."""
    grid = dsmc.log_times(20.0, 10)
    a = dsmc.simulate(5000, VISCO, grid, seed=8, threads=1, block_size=512)
    b = dsmc.simulate(5000, VISCO, grid, seed=8, threads=2, block_size=512)
    assert same_data(a, b)
    assert "observation times" in a.attrs["determined_by"]
    assert "not the number of threads" in a.attrs["determined_by"]
    c = dsmc.simulate(5000, VISCO, np.union1d(grid, [5.0]), seed=8, threads=1, block_size=512)
    assert float(c.u.sel(t=grid[-1])) != float(a.u[-1])


# -- netCDF files as CF tools expect them -------------------------------------------------------
@pytest.mark.parametrize("engine", ["dsmc", "edmd"])
def test_results_follow_the_cf_conventions(tmp_path, engine):
    out = tmp_path / "run.nc"
    args = [engine, "--epsilon", "0.9", "--n", "600", "--t-max", "1", "--n-times", "3"]
    assert cli.main([*args, "--ensemble", "2", "--out", str(out)]) == 0
    ds = xr.load_dataset(out)
    assert ds.attrs["Conventions"].startswith("CF-")
    assert engine.upper() in ds.attrs["title"] or "molecular dynamics" in ds.attrs["title"]
    assert ds.attrs["history"].endswith(f"granulargas {' '.join(args)} --ensemble 2 --out {out}")
    bounds = {v.attrs["bounds"] for v in ds.coords.values() if "bounds" in v.attrs}
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert var.attrs.get("long_name"), f"{name} has no long_name"
        # (CF: a bounds variable takes the units of its coordinate; xarray writes none)
        assert "units" in var.attrs or name in bounds, f"{name} has no units"
    # the histogram's bins: centres with their edges as CF bounds
    assert ds.c.attrs["bounds"] == "c_bounds" and ds.c_bounds.dims == ("c", "nv")
    lo, hi = ds.c_bounds.values.T
    assert np.allclose(0.5 * (lo + hi), ds.c.values) and np.array_equal(lo[1:], hi[:-1])
    assert "standard error" in ds.u_stderr.attrs["long_name"]


def test_kinetic_solution_dataset_follows_the_cf_conventions():
    ds = gg.kinetics.solve(0.1, [0.0, 1.0, 10.0]).to_dataset()
    assert ds.attrs["Conventions"].startswith("CF-")
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert var.attrs.get("long_name") and "units" in var.attrs, name


@pytest.mark.slow
def test_ctrl_c_of_a_real_process_says_how_to_resume(tmp_path):
    """SIGINT (Ctrl-C, as the README suggests) while the engine runs: exit 130, one line with
    the checkpoint and the command that resumes it, no traceback; that command finishes."""
    import shlex
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run.nc"
    cmd = [sys.executable, "-m", "granulargas", "dsmc", "--delta", "0.1", "--n", "200000"]
    cmd += ["--t-max", "1e5", "--n-times", "8", "--checkpoint-every", "0", "--out", str(out)]
    # SIGINT as a terminal gives it: a shell without job control starts background commands
    # with SIGINT ignored (CI may), and Python then installs no KeyboardInterrupt for it
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    ckpt = tmp_path / "run.nc.ckpt"
    deadline = time.time() + 60
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be interrupted (machine too fast)")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"granulargas: interrupted; checkpoint saved to {ckpt}; resume with: ")
    again = shlex.split(line.split("resume with: ", 1)[1])
    assert again[0] == "granulargas" and again[-1] == "--resume"
    done = subprocess.run([sys.executable, "-m", *again], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "resuming DSMC from checkpoint" in done.stderr and out.exists() and not ckpt.exists()


def test_ctrl_c_elsewhere_says_what_is_kept(capsys, monkeypatch, tmp_path):
    from granulargas import report, sweep

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "reproduce", interrupt)
    assert cli.main(["reproduce", "--out", str(tmp_path / "rep")]) == 130
    assert f"finished simulations are kept in {tmp_path / 'rep'}/cache" in capsys.readouterr().err
    monkeypatch.setattr(sweep, "load_config", interrupt)
    assert cli.main(["sweep", str(tmp_path / "s.toml")]) == 130
    assert "finished members are kept" in capsys.readouterr().err
    monkeypatch.setattr(gg.kinetics, "solve", interrupt)
    assert cli.main(["kinetics", "--delta", "0.1"]) == 130
    err = capsys.readouterr().err
    assert "interrupted; nothing was saved" in err and "Traceback" not in err
