"""Initial states in DSMC (``initial=``): a Sonine state's a2(0) and its relaxation against
the kinetic theory, free and under white noise towards the steady state; a velocity array
taken as it is; one seed per member whatever the threads; the run's identity, attributes and
resume; the native Maxwellian bit for bit; bad states refused naming ``initial``; the
command line."""

import json
import math

import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas import forcing
from granulargas.engines import driver, dsmc, initial
from granulargas.theory import kinetics


def within_statistics(ds, name, theory, k=4.0):
    """|DSMC − theory| < k standard errors at every time t > 0, the error of each time no
    smaller than the root mean square over the times (8 members estimate it roughly)."""
    err = ds[f"{name}_stderr"].values[1:]
    err = np.maximum(err, math.sqrt(float(np.mean(err**2))))
    z = (ds[name].values[1:] - np.asarray(theory)[1:]) / err
    assert np.all(np.abs(z) < k), f"{name}: z = {np.round(z, 2)}"


def zero_mean_array(n, seed=0):
    """(n, 3) velocities of multiples of 1/64 summing to exactly zero per component (every
    sum and square exact in float64)."""
    v = np.random.default_rng(seed).integers(-128, 129, size=(n, 3)).astype(float)
    v[-1] = -v[:-1].sum(axis=0)
    return v / 64.0


def test_a_sonine_state_starts_at_its_a2_and_relaxes_as_the_kinetic_theory():
    """ε = 0.9 from a2(0) = 0.3: N = 10⁵, 8 members, to t = 8 τ_c(0) (about 1 s)."""
    law, times = gg.Constant(0.9), np.array([0.0, 0.5, 1.0, 2.0, 4.0, 8.0])
    state = initial.Sonine(0.3)
    ds = dsmc.simulate(100_000, law, times, seed=7, ensemble=8, initial=state, progress=False)
    # t = 0: the sampled state, within statistics of its a2 and a3
    assert abs(float(ds.a2[0]) - 0.3) < 4 * float(ds.a2_stderr[0])
    assert abs(float(ds.a3[0])) < 4 * float(ds.a3_stderr[0])
    assert np.all(ds.u_member.values[:, 0] == pytest.approx(1.0, rel=1e-14))
    theory = kinetics.solve(law, times, order=3, a2_0=0.3, a3_0=0.0)
    within_statistics(ds, "a2", theory.a2)
    within_statistics(ds, "a3", theory.coefficient(3))
    within_statistics(ds, "u", theory.u)
    # it has relaxed: a2 is now near its cooling-state value, far from 0.3
    assert float(ds.a2[-1]) < 0.02


def test_under_white_noise_a_sonine_state_relaxes_to_the_steady_state():
    """ε = 0.7, white noise of twice the Maxwellian cooling at u = 1, from a2(0) = 0.3 and
    u = 1 to the steady state u_st = 1.587 (about 5 s). The step is one collision per
    particle: at the default 4 the splitting error of the drive leaves u_st 0.4 % low."""
    law = gg.Constant(0.7)
    drive = forcing.WhiteNoise(2.0 * driver.maxwellian_cooling(law)(1.0))
    times = np.array([0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 24.0])
    ds = dsmc.simulate(100_000, law, times, seed=7, ensemble=8, initial=initial.Sonine(0.3),
                       drive=drive, collisions_per_step=1.0, progress=False)  # fmt: skip
    theory = kinetics.solve(law, times, order=3, a2_0=0.3, drive=drive)
    within_statistics(ds, "a2", theory.a2)
    within_statistics(ds, "u", theory.u)
    steady = kinetics.steady_state(law, drive, order=3, linear=False)
    assert abs(float(ds.u[-1]) - steady.u) < 4 * float(ds.u_stderr[-1])
    assert abs(float(ds.a2[-1]) - steady.a2) < 4 * float(ds.a2_stderr[-1])
    assert float(ds.u[-1]) > 1.5  # heated from u = 1


def test_a_velocity_array_is_the_state_at_t_0_exactly():
    v = zero_mean_array(3000)
    state = initial.Velocities(v)
    sim = dsmc.Simulation(3000, gg.Constant(0.8), seed=2, initial=state)
    assert np.array_equal(sim.velocities(), v)
    assert sim.u == state.temperature == np.einsum("ij,ij->", v, v) / 9000
    ds = dsmc.simulate(3000, gg.Constant(0.8), [0.0, 1.0], seed=2, ensemble=2, initial=state,
                       progress=False)  # fmt: skip
    assert np.all(ds.u_member.values[:, 0] == state.temperature)
    # the members start alike and part by their seeds
    assert ds.a2_member.values[0, 0] == ds.a2_member.values[1, 0]
    assert ds.u_member.values[0, 1] != ds.u_member.values[1, 1]
    # an array of nonzero mean: less its mean; a temperature u rescales it to u
    w = np.random.default_rng(1).normal(0.3, 2.0, (500, 3))
    sim = dsmc.Simulation(500, gg.Constant(0.8), initial=initial.Velocities(w))
    assert np.array_equal(sim.velocities(), w - w.mean(axis=0))
    sim = dsmc.Simulation(500, gg.Constant(0.8), initial=initial.Velocities(w, u=0.25))
    assert sim.u == pytest.approx(0.25, rel=1e-14)


def test_a_hotter_state_runs_on_the_clock_of_t0():
    """u(0) = 2: 𝒩 grows as u^{1/2} t in τ_c(0) of T0 (an elastic gas keeps u), as the
    kinetic theory's solve(u0=2) says."""
    law = gg.Constant(1.0)
    ds = dsmc.simulate(20_000, law, [0.0, 4.0], seed=3, initial=initial.Maxwellian(u=2.0),
                       progress=False)  # fmt: skip
    assert float(ds.u[0]) == pytest.approx(2.0, rel=1e-14)
    assert float(ds.u[-1]) == pytest.approx(2.0, rel=1e-12)
    coll = kinetics.solve(law, [0.0, 4.0], u0=2.0).collisions_per_particle[-1]
    assert coll == pytest.approx(4.0 * math.sqrt(2.0), rel=1e-9)
    assert float(ds.collisions_per_particle[-1]) == pytest.approx(coll, rel=0.02)


def test_one_seed_one_run_whatever_the_threads():
    law, state, times = gg.Viscoelastic(0.1), initial.Sonine(0.2, -0.02, u=1.5), [0.0, 2.0, 6.0]
    runs = [dsmc.simulate(5000, law, times, seed=4, ensemble=3, initial=state, block_size=500,
                          threads=k, progress=False) for k in (1, 2)]  # fmt: skip
    for name in ("u_member", "a2_member", "a3_member", "histogram"):
        assert np.array_equal(runs[0][name].values, runs[1][name].values)
    again = dsmc.simulate(5000, law, times, seed=4, ensemble=3, initial=state, block_size=500,
                          progress=False)  # fmt: skip
    assert np.array_equal(again.u_member.values, runs[0].u_member.values)
    other = dsmc.simulate(5000, law, times, seed=5, ensemble=3, initial=state, block_size=500,
                          progress=False)  # fmt: skip
    assert not np.array_equal(other.a2_member.values[:, 0], runs[0].a2_member.values[:, 0])
    # member m samples with its member seed: a Simulation of that seed starts as it did
    for m in range(3):
        sim = dsmc.Simulation(5000, law, driver.member_seed(4, m), initial=state, block_size=500)
        o = sim.record()
        assert (o.u, o.a2) == (runs[0].u_member.values[m, 0], runs[0].a2_member.values[m, 0])
        assert np.array_equal(sim.velocities(), state.velocities(5000, driver.member_seed(4, m)))


def test_the_native_maxwellian_is_todays_path_bit_for_bit():
    law = gg.Constant(0.8)
    ref = dsmc.Simulation(3000, law, seed=11, block_size=256, collisions_per_step=1.0)
    for state in (None, initial.Maxwellian(), initial.Maxwellian(u=1.0)):
        sim = dsmc.Simulation(3000, law, seed=11, block_size=256, collisions_per_step=1.0,
                              initial=state)  # fmt: skip
        assert np.array_equal(sim.velocities(), ref.velocities())
    ref.advance(15.0)
    assert ref.digest() == 2621712000  # tests/test_golden.py
    times = dsmc.log_times(10.0, 5)
    a = dsmc.simulate(2000, law, times, seed=3, ensemble=2, block_size=256, progress=False)
    b = dsmc.simulate(2000, law, times, seed=3, ensemble=2, block_size=256, progress=False,
                      initial=initial.Maxwellian())  # fmt: skip
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True)
    assert json.loads(a.attrs["initial"]) == {"initial": "maxwellian", "u": 1.0}
    # a Maxwellian of u != 1 is sampled, and differs
    hot = dsmc.simulate(2000, law, times, seed=3, ensemble=2, block_size=256, progress=False,
                        initial=initial.Maxwellian(u=2.0))  # fmt: skip
    assert float(hot.u[0]) == pytest.approx(2.0, rel=1e-14)


def run_key(state, times=(0.0, 1.0)):
    opts = {"checkpoint": None, "resume": False, "checkpoint_every": 60.0}
    req = driver.check_run(gg.Constant(0.8), times, 1, 1, progress=False, observers=(),
                           initial=state, **opts)  # fmt: skip
    return req.key(dsmc.SIMULATE_FORMAT, {}, n_particles=2000)


def test_the_state_is_in_the_attributes_and_the_runs_identity():
    state = initial.Sonine(0.3, u=2.0)
    ds = dsmc.simulate(2000, gg.Constant(0.8), [0.0, 1.0], seed=1, initial=state, progress=False)
    assert json.loads(ds.attrs["initial"]) == state.key()
    assert "initial state" in ds.attrs["determined_by"]
    assert run_key(state)["initial"] == state.key()
    assert run_key(state) != run_key(initial.Sonine(0.3, u=2.5))
    # a run from the native Maxwellian keeps the key it had without initial states
    assert "initial" not in run_key(None) and run_key(None) == run_key(initial.Maxwellian())
    v = zero_mean_array(2000)
    assert (
        run_key(initial.Velocities(v))["initial"]["sha256"] == initial.Velocities(v).key()["sha256"]
    )
    sim = dsmc.Simulation(2000, gg.Constant(0.8), initial=state)
    sim.record()
    assert json.loads(sim.to_dataset().attrs["initial"]) == state.key()


def test_a_resumed_run_continues_from_its_checkpoint_and_refuses_another_state(tmp_path):
    law, times, path = gg.Constant(0.8), [0.0, 1.0, 2.0, 4.0], tmp_path / "run.ckpt"
    state = initial.Sonine(0.25, u=1.5)
    full = dsmc.simulate(3000, law, times, seed=2, ensemble=3, initial=state, progress=False)
    seen = []

    def stop(sim, obs):
        seen.append(obs.t)
        if len(seen) == 6:  # member 1, its second time
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        dsmc.simulate(3000, law, times, seed=2, ensemble=3, initial=state, checkpoint=path,
                      observers=[stop], progress=False)  # fmt: skip
    back = dsmc.simulate(3000, law, times, seed=2, ensemble=3, initial=state, checkpoint=path,
                         resume=True, progress=False)  # fmt: skip
    for name in full.data_vars:
        assert np.array_equal(full[name].values, back[name].values, equal_nan=True)
    sim = dsmc.Simulation.load_checkpoint(path)
    assert sim.initial == state and sim.parameters()["initial"] == state.key()
    with pytest.raises(driver.CheckpointMismatch):
        dsmc.simulate(3000, law, times, seed=2, ensemble=3, initial=initial.Sonine(0.2, u=1.5),
                      checkpoint=path, resume=True, progress=False)  # fmt: skip
    # a velocity array is known to a checkpoint by its digest
    arr = initial.Velocities(zero_mean_array(3000))
    run = dsmc.Simulation(3000, law, seed=1, initial=arr)
    run.advance(1.0)
    run.record()
    run.save_checkpoint(tmp_path / "v.ckpt")
    loaded = dsmc.Simulation.load_checkpoint(tmp_path / "v.ckpt")
    assert loaded.initial.key() == arr.key() and loaded.digest() == run.digest()
    # the final state of a run starts another
    nxt = dsmc.Simulation(3000, law, seed=9, initial=initial.FinalState.of(loaded))
    assert nxt.u == pytest.approx(loaded.u, rel=1e-13)
    assert np.allclose(nxt.velocities(), loaded.velocities(), rtol=0, atol=1e-14)


def test_bad_states_are_refused_naming_initial():
    law = gg.Constant(0.8)
    for bad in ("sonine", {"initial": "sonine", "a2": 0.1}, np.zeros((10, 3)), 0.3):
        with pytest.raises(ValueError, match="initial must be"):
            dsmc.Simulation(10, law, initial=bad)
        with pytest.raises(ValueError, match="initial must be"):
            dsmc.simulate(10, law, [0.0, 1.0], initial=bad, progress=False)
    five = initial.Velocities(zero_mean_array(5))
    with pytest.raises(ValueError, match=r"initial: velocities has 5 rows .* n_particles = 10"):
        dsmc.Simulation(10, law, initial=five)
    with pytest.raises(ValueError, match=r"initial: velocities has 5 rows .* n_particles = 10"):
        dsmc.simulate(10, law, [0.0, 1.0], initial=five, progress=False)
    nan = zero_mean_array(10)
    nan[3, 1] = math.nan
    with pytest.raises(ValueError, match="velocities"):
        initial.Velocities(nan)
    with pytest.raises(ValueError, match="initial and velocities"):
        dsmc.Simulation(10, law, initial=initial.Sonine(0.1), velocities=zero_mean_array(10))
    with pytest.raises(ValueError, match="negative"):
        initial.Sonine(0.9)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--a2", "0.1"], "--a2 needs --initial"),
        (["--initial", "sonine"], "--initial sonine needs --a2"),
        (["--initial", "maxwellian", "--a2", "0.1"], "--a2 does not apply to --initial maxwell"),
        (["--initial", "sonine", "--a2", "0.9"], "negative"),
        (["--initial", "sonine", "--a2", "0.1", "--u0", "-1"], "--u0 = -1.0 is out of range"),
        (["--initial-file", "v.npy", "--initial", "sonine"], "--initial-file is the initial"),
        (["--initial-file", "v.npy", "--a2", "0.1"], "--a2 does not apply to --initial-file"),
        (["--initial-file", "missing.npy"], "--initial-file: missing.npy cannot be read"),
    ],
)
def test_the_command_line_names_a_bad_initial_state(argv, message, tmp_path, monkeypatch):
    from granulargas import cli

    monkeypatch.chdir(tmp_path)
    args = cli.build_parser().parse_args(["dsmc", "--epsilon", "0.9", "--out", "x.nc", *argv])
    with pytest.raises(ValueError, match=message):
        cli.cmd_dsmc(args)
    assert not (tmp_path / "x.nc").exists()


def test_the_command_line_runs_from_a_sonine_state_and_a_file(tmp_path):
    from granulargas import cli

    out = tmp_path / "run.nc"
    base = ["dsmc", "--epsilon", "0.9", "--n", "2000", "--t-max", "2", "--n-times", "2",
            "--no-progress"]  # fmt: skip
    argv = [*base, "--initial", "sonine", "--a2", "0.2", "--a3", "-0.01", "--u0", "2",
            "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    with xr.open_dataset(out) as ds:
        assert json.loads(ds.attrs["initial"]) == initial.Sonine(0.2, -0.01, 2.0).key()
        assert float(ds.u[0]) == pytest.approx(2.0, rel=1e-14)
    v = zero_mean_array(2000)
    np.save(tmp_path / "v.npy", v)
    out2 = tmp_path / "run2.nc"
    assert cli.main([*base, "--initial-file", str(tmp_path / "v.npy"), "--out", str(out2)]) == 0
    with xr.open_dataset(out2) as ds:
        assert json.loads(ds.attrs["initial"]) == initial.Velocities(v).key()
        assert float(ds.u[0]) == initial.Velocities(v).temperature
    bad = tmp_path / "bad.npy"
    np.save(bad, v[:100])
    assert cli.main([*base, "--initial-file", str(bad), "--out", str(tmp_path / "b.nc")]) == 2
