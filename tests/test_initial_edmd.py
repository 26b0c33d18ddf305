"""EDMD from an initial state (``edmd.Simulation(initial=...)``, ``edmd.simulate(initial=...)``,
``granulargas edmd --initial``): u(0) and a2(0) of a Sonine start; the native Maxwellian bit for
bit; determinism per member seed; a final state's positions and velocities taken over; bad
states refused naming ``initial``; checkpoint and resume bit-identical; the command line."""

import json
import math

import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas.engines import driver, dsmc, edmd, initial

LAW = gg.Constant(0.9)


def a2_sampling_std(state, n):
    """The standard deviation of a2 = (3/5)⟨x²⟩/⟨x⟩² − 1 (x = c², the engines' a2 in the
    instantaneous v0) over n independent draws from the Sonine state, by the delta method
    from the moments ⟨x^k⟩ = Σ_j b_j Γ(3/2 + j + k)/Γ(3/2) of f."""
    b = initial.bracket(state.a2, state.a3)

    def m(k):
        return sum(b[j] * math.gamma(1.5 + j + k) for j in range(4)) / math.gamma(1.5)

    m1, m2 = m(1), m(2)
    d1, d2 = -1.2 * m2 / m1**3, 0.6 / m1**2
    var = d2**2 * (m(4) - m2**2) + d1**2 * (m(2) - m1**2) + 2 * d1 * d2 * (m(3) - m1 * m2)
    return math.sqrt(var / n)


def test_the_sampling_error_of_a2_is_that_of_the_draws():
    state = initial.Sonine(0.3, u=2.0)
    a2 = []
    for seed in range(300):
        x = np.einsum("ij,ij->i", *2 * (state.velocities(2000, seed),))
        a2.append(0.6 * np.mean(x**2) / np.mean(x) ** 2 - 1.0)
    # the formula against 300 samples (the std of a std estimate: 1/sqrt(2 * 300) = 4 %)
    assert np.std(a2, ddof=1) == pytest.approx(a2_sampling_std(state, 2000), rel=0.15)


def test_a_sonine_start_has_its_temperature_and_a2():
    state, n, members = initial.Sonine(a2=0.3, u=2.0), 2000, 16
    ds = edmd.simulate(n, 0.1, LAW, [0.0], seed=1, ensemble=members, initial=state,
                       progress=False)  # fmt: skip
    # a pair the melt left at contact may collide at t = 0 (as in the native start): u(0) = 2
    # but for those collisions
    quiet = ds.collisions_per_particle_member.values[:, 0] == 0
    assert quiet.sum() >= members // 2
    assert np.all(np.abs(ds.u_member.values[quiet, 0] - 2.0) < 1e-14)
    assert float(ds.u[0]) == pytest.approx(2.0, rel=1e-3)
    err = a2_sampling_std(state, n)
    assert abs(float(ds.a2[0]) - 0.3) < 4 * err / math.sqrt(members)
    assert np.all(np.abs(ds.a2_member[:, 0] - 0.3) < 5 * err)
    assert json.loads(ds.attrs["initial"]) == state.key()
    assert "initial state" in ds.attrs["determined_by"]
    # the engine's a2 is that of its velocities; it cools on the clock tau_c(0) of T0
    sim = edmd.Simulation(n, 0.1, LAW, seed=2, initial=state)
    obs = sim.observe()
    x = np.einsum("ij,ij->i", sim.velocities(), sim.velocities())
    assert obs.a2 == pytest.approx(0.6 * np.mean(x**2) / np.mean(x) ** 2 - 1.0, abs=1e-12)
    assert sim.parameters()["initial"] == state.key()
    sim.advance(1.0)
    assert 1.6 < sim.u < 2.0  # hotter than T0: about 2^(1/2) collisions per tau_c(0)
    assert sim.collisions_per_particle == pytest.approx(math.sqrt(2.0), rel=0.15)


def test_the_native_maxwellian_is_the_engines_own_bit_for_bit():
    a = edmd.Simulation(500, 0.1, LAW, seed=5)
    b = edmd.Simulation(500, 0.1, LAW, seed=5, initial=initial.Maxwellian())
    assert a.digest() == b.digest()
    a.advance(2.0)
    b.advance(2.0)
    assert a.digest() == b.digest()
    times = [0.0, 1.0, 2.0]
    x = edmd.simulate(500, 0.1, LAW, times, seed=3, ensemble=2, progress=False)
    y = edmd.simulate(500, 0.1, LAW, times, seed=3, ensemble=2, progress=False,
                      initial=initial.Maxwellian())  # fmt: skip
    for name in x.data_vars:
        assert np.array_equal(x[name].values, y[name].values, equal_nan=True)
    assert json.loads(x.attrs["initial"]) == {"initial": "maxwellian", "u": 1.0}
    # a Maxwellian of u != 1 is sampled
    hot = edmd.Simulation(500, 0.1, LAW, seed=5, initial=initial.Maxwellian(u=2.0))
    assert hot.u == pytest.approx(2.0, rel=1e-14)


def test_one_seed_one_run_and_members_differ():
    state = initial.Sonine(0.2, u=1.5)
    a = edmd.Simulation(500, 0.1, LAW, seed=4, initial=state)
    b = edmd.Simulation(500, 0.1, LAW, seed=4, initial=state)
    assert a.digest() == b.digest()
    assert edmd.Simulation(500, 0.1, LAW, seed=5, initial=state).digest() != a.digest()
    a.advance(1.0)
    b.advance(1.0)
    assert a.digest() == b.digest()
    ds = edmd.simulate(500, 0.1, LAW, [0.0, 1.0], seed=4, ensemble=2, initial=state,
                       progress=False)  # fmt: skip
    assert ds.a2_member.values[0, 0] != ds.a2_member.values[1, 0]
    # member m starts as a Simulation of its member seed does
    m1 = edmd.Simulation(500, 0.1, LAW, seed=driver.member_seed(4, 1), initial=state)
    assert m1.observe().a2 == ds.a2_member.values[1, 0]
    assert json.loads(ds.attrs["member_seeds"])[0] == 4


def test_an_edmd_final_state_continues_from_its_positions_and_velocities():
    sim = edmd.Simulation(500, 0.1, LAW, seed=2, initial=initial.Sonine(0.2))
    sim.advance(3.0)
    state = initial.FinalState.of(sim)
    nxt = edmd.Simulation(500, 0.1, LAW, seed=9, initial=state)
    assert nxt.t == 0.0
    assert np.array_equal(nxt.positions(), sim.positions())
    v = sim.velocities()
    assert np.array_equal(nxt.velocities(), v - v.mean(axis=0))
    assert nxt.u == pytest.approx(sim.u, rel=1e-14)
    # its own positions: no equilibration
    other = edmd.Simulation(500, 0.1, LAW, seed=9, initial=state, equilibration=0.0)
    assert other.digest() == nxt.digest()
    # a box of another length takes the velocities only, on the engine's melted lattice
    looser = edmd.Simulation(500, 0.08, LAW, seed=9, initial=state)
    assert np.array_equal(looser.velocities(), nxt.velocities())
    assert np.array_equal(looser.positions(), edmd.Simulation(500, 0.08, LAW, seed=9).positions())


def test_a_dsmc_final_state_gives_its_velocities():
    run = dsmc.Simulation(500, LAW, seed=1, block_size=64)
    run.advance(2.0)
    sim = edmd.Simulation(500, 0.1, LAW, seed=3, initial=initial.FinalState.of(run))
    v = run.velocities()
    assert np.array_equal(sim.velocities(), v - v.mean(axis=0))
    assert sim.u == pytest.approx(run.u, rel=1e-14)
    # the positions are the engine's own equilibrated ones of the same seed
    assert np.array_equal(sim.positions(), edmd.Simulation(500, 0.1, LAW, seed=3).positions())


def test_bad_initial_states_are_refused_naming_initial():
    with pytest.raises(ValueError, match=r"Sonine initial state a2 = -0\.1"):
        edmd.Simulation(500, 0.1, LAW, initial=initial.Sonine(-0.1))
    with pytest.raises(ValueError, match="initial must be"):
        edmd.Simulation(500, 0.1, LAW, initial=np.zeros((500, 3)))
    sim = edmd.Simulation(500, 0.1, LAW, seed=1)
    pos, vel = sim.positions(), sim.velocities()
    with pytest.raises(ValueError, match="initial and positions/velocities"):
        edmd.Simulation(500, 0.1, LAW, positions=pos, velocities=vel,
                        initial=initial.Sonine(0.1))  # fmt: skip
    with pytest.raises(ValueError, match="initial: velocities has 500 rows"):
        edmd.Simulation(400, 0.1, LAW, initial=initial.Velocities(vel))
    with pytest.raises(ValueError, match="initial: velocities has 500 rows"):
        edmd.simulate(400, 0.1, LAW, [0.0, 1.0], initial=initial.Velocities(vel), progress=False)
    with pytest.raises(ValueError, match="pass initial="):
        edmd.simulate(500, 0.1, LAW, [0.0, 1.0], velocities=vel, progress=False)


def test_a_resumed_run_from_a_sonine_state_is_bit_identical(tmp_path):
    times, path = [0.0, 1.0, 2.0, 3.0], tmp_path / "run.ckpt"
    state = initial.Sonine(0.25, u=1.5)
    kw = {"seed": 2, "ensemble": 2, "initial": state, "progress": False}
    full = edmd.simulate(600, 0.1, LAW, times, **kw)
    seen = []

    def stop(sim, obs):
        seen.append(obs.t)
        if len(seen) == 6:  # member 1, its second time
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        edmd.simulate(600, 0.1, LAW, times, checkpoint=path, observers=[stop], **kw)
    back = edmd.simulate(600, 0.1, LAW, times, checkpoint=path, resume=True, **kw)
    for name in full.data_vars:
        assert np.array_equal(full[name].values, back[name].values, equal_nan=True)
    assert back.attrs["initial"] == full.attrs["initial"]
    sim = edmd.Simulation.load_checkpoint(path)
    assert sim.initial == state and sim.parameters()["initial"] == state.key()
    with pytest.raises(driver.CheckpointMismatch):
        edmd.simulate(600, 0.1, LAW, times, checkpoint=path, resume=True,
                      **{**kw, "initial": initial.Sonine(0.2, u=1.5)})  # fmt: skip
    # a Simulation's checkpoint, and a state its checkpoint knows by a digest only
    run = edmd.Simulation(600, 0.1, LAW, seed=1, initial=initial.Velocities(sim.velocities()))
    run.advance(1.0)
    run.record()
    run.save_checkpoint(tmp_path / "v.ckpt")
    loaded = edmd.Simulation.load_checkpoint(tmp_path / "v.ckpt")
    assert loaded.parameters()["initial"] == run.initial.key()
    assert isinstance(loaded.initial, initial.RecordedInitial)
    run.advance(2.0)
    loaded.advance(2.0)
    assert loaded.digest() == run.digest()


@pytest.mark.slow
def test_a_killed_edmd_run_from_a_sonine_state_resumes_bit_identically(tmp_path):
    """SIGKILL at an arbitrary moment, then --resume: from a Sonine state as from the
    Maxwellian."""
    from test_dsmc import same_data
    from tests_support import kill_and_resume

    args = ["edmd", "--delta", "0.1", "--n", "50000", "--phi", "0.1", "--t-max", "60",
            "--n-times", "6", "--initial", "sonine", "--a2", "0.2", "--u0", "1.5"]  # fmt: skip
    ref, out = kill_and_resume(args, tmp_path, settle=0.2)
    assert same_data(ref, out)
    assert json.loads(out.attrs["initial"]) == initial.Sonine(0.2, u=1.5).key()


def test_the_command_line_runs_edmd_from_a_sonine_state(tmp_path):
    from granulargas import cli

    out = tmp_path / "run.nc"
    argv = ["edmd", "--epsilon", "0.9", "--n", "500", "--phi", "0.1", "--t-max", "1",
            "--n-times", "2", "--no-progress", "--initial", "sonine", "--a2", "0.2",
            "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    with xr.open_dataset(out) as ds:
        assert json.loads(ds.attrs["initial"]) == initial.Sonine(0.2).key()
        assert float(ds.u[0]) == pytest.approx(1.0, rel=1e-14)
    args = cli.build_parser().parse_args(
        ["edmd", "--epsilon", "0.9", "--out", str(tmp_path / "x.nc"), "--a2", "0.2"]
    )
    with pytest.raises(ValueError, match="--a2 needs --initial"):
        cli.cmd_edmd(args)
