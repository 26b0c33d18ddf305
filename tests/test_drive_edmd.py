"""Driven gases in EDMD (``drive=``): kicks of every particle at a fixed interval, each the
exact Ornstein–Uhlenbeck update over its interval, with every event predicted afresh. The
steady state's convergence as the interval shrinks, against DSMC and the theory at low φ;
momentum, determinism, checkpoints (kill -9 included), attributes, the command line."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from test_drive_engines import maxwellian_steady_u
from tests_support import kill_and_resume

import granulargas as gg
from granulargas import forcing
from granulargas.engines import dsmc, edmd, initial
from granulargas.theory import kinetics

WHITE = forcing.WhiteNoise(0.05)


def steady(sim, t0, t1, batch=25.0):
    """u and a2 averaged over observations 1 τ_c(0) apart in [t0, t1], with their standard
    errors from batches of ``batch`` τ_c(0) (u relaxes in ~ 1/(3ζ/2) ≈ 7 τ_c(0) here)."""
    sim.advance(t0)
    us, a2 = [], []
    for t in np.arange(t0 + 1.0, t1 + 0.5, 1.0):
        sim.advance(float(t))
        o = sim.observe()
        us.append(o.u)
        a2.append(o.a2)
    k = int(batch)
    out = []
    for x in (np.array(us), np.array(a2)):
        b = x[: len(x) // k * k].reshape(-1, k).mean(axis=1)
        out += [float(x.mean()), float(b.std(ddof=1) / math.sqrt(len(b)))]
    return tuple(out)


def test_bad_drive_and_kick_interval_are_refused_naming_them():
    law = gg.Constant(0.9)
    with pytest.raises(ValueError, match="drive must be"):
        edmd.Simulation(500, 0.05, law, drive="white-noise")
    with pytest.raises(ValueError, match="drive must be"):
        edmd.simulate(500, 0.05, law, [0.0, 1.0], drive=0.1, progress=False)
    with pytest.raises(ValueError, match="kick_interval needs a drive"):
        edmd.Simulation(500, 0.05, law, kick_interval=0.1)
    for bad in (0.0, -1.0, math.nan, math.inf, 2e6):
        with pytest.raises(ValueError, match="kick_interval"):
            edmd.Simulation(500, 0.05, law, drive=WHITE, kick_interval=bad)


def test_a_kick_interval_too_long_for_the_drive_is_refused_naming_the_longest_allowed():
    """A fixed interval over which the drive alone changes u by more than
    MAX_DRIVE_PER_KICK: at the initial temperature (ξ0² = 10: u = 1 gains 10 per unit time)
    and at the steady one (a hot start, u0 = 100, of ε = 0.5 under ξ0² = 0.5: u_st ≈ 0.63,
    where the drive's rate ξ0²/u_st is 100 times that at the start); the bound itself passes."""
    law = gg.Constant(0.5)
    strong = forcing.WhiteNoise(10.0)
    bound = edmd.MAX_DRIVE_PER_KICK / 10.0
    edmd.Simulation(500, 0.05, law, drive=strong, kick_interval=bound)
    with pytest.raises(ValueError, match=r"kick_interval = 0.1 is out of range.*0\.05\]"):
        edmd.Simulation(500, 0.05, law, drive=strong, kick_interval=2 * bound)
    mild = forcing.WhiteNoise(0.5)
    u_st = kinetics.steady_state(law, mild, order=2).u
    hot = initial.Maxwellian(100.0)
    longest = edmd.MAX_DRIVE_PER_KICK * u_st / 0.5
    assert 0.5 * 1.1 * longest / 100.0 < edmd.MAX_DRIVE_PER_KICK  # fine at the start
    with pytest.raises(ValueError, match="kick_interval"):
        edmd.Simulation(500, 0.05, law, drive=mild, kick_interval=1.1 * longest, initial=hot)
    with pytest.raises(ValueError, match="kick_interval"):
        edmd.simulate(500, 0.05, law, [0.0, 1.0], drive=strong, kick_interval=1.0,
                      progress=False)  # fmt: skip


def test_no_drive_is_free_cooling_bit_for_bit():
    """drive=None and Free() take the free-cooling path: the bits of a run without the
    argument (the golden digests of test_golden hold those), and no kick."""
    law = gg.Constant(0.8)
    runs = [edmd.Simulation(1000, 0.1, law, seed=4)]
    runs += [edmd.Simulation(1000, 0.1, law, seed=4, drive=d) for d in (None, forcing.Free())]
    for s in runs:
        s.advance(5.0)
    assert len({s.digest() for s in runs}) == 1
    assert runs[0].kicks == 0 and runs[0].next_kick == math.inf
    assert runs[0].parameters()["drive"] == {"drive": "free"}


def test_kicks_keep_the_momentum_and_a_langevin_bath_heats_an_elastic_gas_exactly():
    """ε = 1: collisions keep the energy, so ⟨u⟩(t) = T_b + (1 − T_b) e^{−2γt} at the kicks'
    midpoints for any interval (the kicks compose to the exact process); at γ = 0.5, T_b = 2
    and a coarse fixed interval of 0.1 τ_c(0), observed at midpoints between kicks."""
    drive = forcing.Langevin(0.5, 2.0)
    sim = edmd.Simulation(20000, 0.05, gg.Constant(1.0), seed=5, drive=drive, kick_interval=0.1)
    assert sim.next_kick == pytest.approx(0.05)
    for t in (0.5, 1.0, 2.0, 4.0):
        sim.advance(t)
        want = 2.0 + (1.0 - 2.0) * math.exp(-2 * 0.5 * t)
        # sd of u over 3N components ≈ u (2/(3N))^{1/2} ≈ 0.6 %
        assert sim.u == pytest.approx(want, rel=0.025), (t, sim.u, want)
        assert np.max(np.abs(sim.observe().momentum)) < 1e-12 * math.sqrt(sim.u)
    assert sim.kicks == 40


def test_a_driven_run_is_determined_by_its_seed_and_its_drive():
    law = gg.Viscoelastic(0.1)
    runs = [edmd.Simulation(2000, 0.1, law, seed=8, drive=WHITE) for _ in range(2)]
    for s in runs:
        s.advance(3.0)
        s.advance(6.0)  # observing is passive: the stops are not part of the run
    once = edmd.Simulation(2000, 0.1, law, seed=8, drive=WHITE)
    once.advance(6.0)
    assert runs[0].digest() == runs[1].digest() == once.digest()
    other = edmd.Simulation(2000, 0.1, law, seed=8, drive=forcing.WhiteNoise(0.051))
    other.advance(6.0)
    assert other.digest() != once.digest()


def test_a_driven_checkpoint_resumes_bit_identically_with_its_drive(tmp_path):
    law, drive = gg.Viscoelastic(0.1), forcing.Langevin(0.3, 1.5)
    full = edmd.Simulation(2000, 0.1, law, seed=6, drive=drive)
    full.advance(20.0)
    part = edmd.Simulation(2000, 0.1, law, seed=6, drive=drive)
    part.advance(7.3)
    part.record()
    path = tmp_path / "run.ckpt"
    part.save_checkpoint(path)
    kicks = part.kicks
    del part
    back = edmd.Simulation.load_checkpoint(path)
    assert back.drive == drive and back.parameters()["drive"] == drive.to_dict()
    assert back.kicks == kicks
    back.advance(20.0)
    assert back.digest() == full.digest()
    # a free run's checkpoint holds no drive: its bytes are those of an engine without drives
    free = edmd.Simulation(500, 0.1, law, seed=6)
    free.save_checkpoint(tmp_path / "free.ckpt")
    assert b"drive" not in (tmp_path / "free.ckpt").read_bytes()


@pytest.mark.slow
def test_the_steady_state_converges_as_the_kick_interval_shrinks_and_follows_dsmc():
    """ε = 0.9, ξ0² = 0.05, φ = 0.02 (time in Enskog τ_c(0): the collision rates of EDMD and
    DSMC agree on that axis up to EDMD's velocity correlations, small at low φ). The default
    interval (0.27 τ_c(0) here: a quarter of the mean free time) and 0.28, 0.14, 0.07: the
    steady u and a2 agree within their statistics, with DSMC's and with the theory's
    (kinetics.steady_state, order 2: u = 0.8555, a2 = −0.0118). Measured (N = 10⁴, t = 20 …
    220): u = 0.8543, 0.8565, 0.8597, 0.8562 (± 0.001), a2 = −0.0127, −0.0107, −0.0127, −0.0127
    (± 0.0008); DSMC (N = 4·10⁴) u = 0.8535, a2 = −0.0126."""
    eps, phi = 0.9, 0.02
    law = gg.Constant(eps)
    theory = kinetics.steady_state(law, WHITE, order=2)
    assert theory.u == pytest.approx(maxwellian_steady_u(eps, WHITE), rel=0.01)
    got = {}
    for ki in (None, 0.28, 0.14, 0.07):
        sim = edmd.Simulation(10000, phi, law, seed=2, drive=WHITE, kick_interval=ki)
        got[ki] = steady(sim, 20.0, 220.0)
    ref = dsmc.Simulation(40000, law, seed=2, drive=WHITE)
    u_d, e_d, a2_d, ea_d = steady(ref, 20.0, 220.0)
    fine = got[0.07]
    for ki, (u, e, a2, ea) in got.items():
        assert abs(u - fine[0]) < 4 * math.hypot(e, fine[1]) + 1e-3, (ki, got)
        assert abs(a2 - fine[2]) < 4 * math.hypot(ea, fine[3]) + 1e-3, (ki, got)
        assert abs(u - u_d) < 4 * math.hypot(e, e_d) + 0.005 * u_d, (ki, got, u_d)
        assert abs(a2 - a2_d) < 4 * math.hypot(ea, ea_d) + 0.002, (ki, got, a2_d)
        assert abs(u / theory.u - 1) < 0.01 + 4 * e / u, (ki, got, theory.u)
        assert abs(a2 - theory.a[0]) < 0.003 + 4 * ea, (ki, got, theory.a)


def test_simulate_carries_the_drive_and_its_interval_in_attributes():
    law = gg.Constant(0.8)
    times = [0.0, 1.0, 3.0]
    ds = edmd.simulate(1000, 0.05, law, times, seed=1, drive=WHITE, progress=False)
    assert json.loads(ds.attrs["drive"]) == WHITE.to_dict()
    assert ds.attrs["kick_interval"] == 0.0  # chosen at each kick
    assert "drive" in ds.attrs["determined_by"]
    free = edmd.simulate(1000, 0.05, law, times, seed=1, progress=False)
    assert json.loads(free.attrs["drive"]) == {"drive": "free"}
    assert "kick_interval" not in free.attrs
    assert not np.array_equal(ds.u.values, free.u.values)
    fixed = edmd.simulate(
        1000, 0.05, law, times, seed=1, drive=WHITE, kick_interval=0.1, progress=False
    )
    assert fixed.attrs["kick_interval"] == 0.1


def test_the_command_line_runs_a_driven_edmd_gas(tmp_path):
    from granulargas import cli

    out = tmp_path / "run.nc"
    argv = ["edmd", "--epsilon", "1", "--n", "2000", "--phi", "0.05", "--t-max", "4",
            "--n-times", "3", "--drive", "langevin", "--friction", "0.5",
            "--bath-temperature", "2", "--kick-interval", "0.1", "--out", str(out),
            "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    ds = xr.open_dataset(out)
    assert json.loads(ds.attrs["drive"])["drive"] == "langevin"
    assert ds.attrs["kick_interval"] == 0.1
    assert float(ds.u[-1]) > 1.5


@pytest.mark.slow
def test_a_killed_driven_edmd_run_resumes_bit_identically(tmp_path):
    """SIGKILL at an arbitrary moment, then --resume: a driven run as a free one."""
    from test_dsmc import same_data

    args = ["edmd", "--delta", "0.1", "--n", "50000", "--phi", "0.1", "--t-max", "60",
            "--n-times", "6", "--drive", "white-noise", "--strength", "0.05"]  # fmt: skip
    ref, out = kill_and_resume(args, tmp_path, settle=0.2)
    assert same_data(ref, out)
