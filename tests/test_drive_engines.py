"""Driven gases in the engines (``drive=``): DSMC's exact Ornstein–Uhlenbeck kicks between the
collisions (Strang splitting), the steady temperature against the energy balance, the
splitting error as the step shrinks, momentum, determinism, checkpoints, attributes, the
command line (EDMD's kicks: tests/test_drive_edmd.py)."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from tests_support import kill_and_resume

import granulargas as gg
from granulargas import forcing
from granulargas.engines import driver, dsmc


def maxwellian_steady_u(eps: float, drive: forcing.Drive) -> float:
    """The steady u of a constant-ε gas held Maxwellian: the heating ξ0² − 2γu balances
    Haff's cooling (1 − ε²)/3 · u^{3/2} (kinetics.estimate: u̇ = −2γ0 u^{3/2}, γ0 = (1−ε²)/6)."""
    from scipy.optimize import brentq

    c = (1.0 - eps * eps) / 3.0
    return brentq(lambda u: drive.heating(u) - c * u**1.5, 1e-9, 1e9, xtol=1e-14)


def van_noije_ernst_a2(eps: float) -> float:
    """The driven a2 of white noise in 3D (van Noije & Ernst, Granular Matter 1, 57 (1998))."""
    return 16 * (1 - eps) * (1 - 2 * eps**2) / (241 - 177 * eps + 30 * eps**2 * (1 - eps))


def steady(sim, t0, dt, k):
    """u and a2 averaged over k observations dt apart after t0, with the standard error of u
    (from 5-observation batches: the correlation time is a few τ_c)."""
    sim.advance(t0)
    us, a2 = [], []
    for i in range(1, k + 1):
        sim.advance(t0 + i * dt)
        o = sim.observe()
        us.append(o.u)
        a2.append(o.a2)
    us = np.array(us)
    batches = us[: k // 5 * 5].reshape(-1, 5).mean(axis=1)
    return us.mean(), batches.std(ddof=1) / math.sqrt(len(batches)), float(np.mean(a2))


def test_bad_drives_are_refused_naming_the_drive():
    for bad in ("white-noise", 0.1, {"drive": "white-noise", "strength": 0.1}):
        with pytest.raises(ValueError, match=r"drive must be a granulargas\.forcing\.Drive"):
            dsmc.Simulation(100, gg.Constant(0.9), drive=bad)
        with pytest.raises(ValueError, match="drive must be"):
            dsmc.simulate(100, gg.Constant(0.9), [0.0, 1.0], drive=bad, progress=False)
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="strength"):
            forcing.WhiteNoise(bad)


def test_no_drive_is_free_cooling_bit_for_bit():
    """drive=None and Free() take the free-cooling path: the same bits as a run without the
    argument (the golden digests of test_golden hold those)."""
    law = gg.Constant(0.8)
    runs = [dsmc.Simulation(3000, law, seed=4, block_size=1000)]
    runs += [
        dsmc.Simulation(3000, law, seed=4, block_size=1000, drive=d) for d in (None, forcing.Free())
    ]
    for s in runs:
        s.advance(10.0)
    assert len({s.digest() for s in runs}) == 1
    assert runs[0].parameters()["drive"] == {"drive": "free"}


def test_white_noise_holds_the_steady_temperature_of_the_energy_balance():
    """ε = 0.9, ξ0² = 0.05: the Maxwellian balance gives u_st = (3ξ0²/(1 − ε²))^{2/3} = 0.854;
    the a2 correction of the cooling rate, (1 + 3a2/16)^{-2/3}, is +0.15 % here. From a cold
    start and from a hot one the gas reaches it; a2 is van Noije & Ernst's."""
    eps, drive = 0.9, forcing.WhiteNoise(0.05)
    u_st = maxwellian_steady_u(eps, drive)
    assert u_st == pytest.approx((3 * 0.05 / (1 - eps**2)) ** (2 / 3), rel=1e-12)
    a2 = van_noije_ernst_a2(eps)
    u_sonine = u_st * (1 + 3 * a2 / 16) ** (-2 / 3)
    for scale in (0.3, 3.0):  # start colder, then hotter than u_st
        v = np.random.default_rng(1).normal(size=(20000, 3))
        v -= v.mean(axis=0)
        v *= math.sqrt(scale * u_st / np.mean(v**2))
        sim = dsmc.Simulation(20000, gg.Constant(eps), seed=3, drive=drive, velocities=v,
                              normalise=False)  # fmt: skip
        u, err, a2_dsmc = steady(sim, 80.0, 1.0, 150)
        assert abs(u / u_sonine - 1) < 0.004 + 4 * err / u, (scale, u, u_sonine, err)
        assert abs(a2_dsmc - a2) < 0.004, (a2_dsmc, a2)


def test_the_splitting_error_vanishes_as_the_step_shrinks():
    """ε = 0.5, ξ0² = 0.2 (a strong drive: the step is the drive's, (ξ0²/u) dt = cps/16, in 4
    kicks): the steady temperature at 10, 5 and 2.5 collisions per particle per step agrees
    within the statistics and with the energy balance with the a2 correction. Each halving of
    cps halves the step."""
    eps, drive = 0.5, forcing.WhiteNoise(0.2)
    u_sonine = maxwellian_steady_u(eps, drive) * (1 + 3 * van_noije_ernst_a2(eps) / 16) ** (-2 / 3)
    got, steps = {}, {}
    for cps in (10.0, 5.0, 2.5):
        sim = dsmc.Simulation(20000, gg.Constant(eps), seed=2, drive=drive, collisions_per_step=cps)
        got[cps] = steady(sim, 20.0, 1.0, 150)
        steps[cps] = sim.step_length()
    assert steps[5.0] / steps[10.0] == pytest.approx(0.5, rel=0.05)
    assert steps[2.5] / steps[5.0] == pytest.approx(0.5, rel=0.05)
    (u10, e10, _), (u5, e5, _), (u25, e25, _) = got[10.0], got[5.0], got[2.5]
    assert abs(u10 - u25) < 4 * math.hypot(e10, e25), got
    assert abs(u5 - u25) < 4 * math.hypot(e5, e25), got
    for u, e, _ in got.values():
        assert abs(u / u_sonine - 1) < 0.01 + 4 * e / u, (got, u_sonine)


@pytest.mark.slow
def test_the_default_step_holds_the_steady_temperature_of_a_strong_drive():
    """ε = 0.7 under ξ0² = 0.34 (the drive replaces a sixth of the energy per collision): at the
    default step the steady u agrees with the kinetic theory's (order 3, quadratic; a2 ≈ 0
    here) within 0.05 % + 3 standard errors (members independent). With one kick per step it
    was −0.39 % (7 standard errors: the splitting error, which falls as the square of the kick
    interval); with 4 kicks per step it is within the statistics."""
    from granulargas.theory import kinetics

    law, drive = gg.Constant(0.7), forcing.WhiteNoise(0.34)
    u_th = kinetics.steady_state(law, drive, order=3, linear=False).u
    t = np.linspace(0.0, 60.0, 61)
    ds = dsmc.simulate(50_000, law, t, seed=3, ensemble=8, drive=drive, progress=False)
    per = ds.u_member.values[:, 25:].mean(axis=1)  # after 8 relaxation times
    u, err = per.mean(), per.std(ddof=1) / math.sqrt(per.size)
    assert abs(u / u_th - 1) < 5e-4 + 3 * err / u_th, (u, err, u_th)


def test_a_langevin_bath_heats_an_elastic_gas_exactly():
    """ε = 1: collisions keep the energy, so ⟨u⟩(t) = T_b + (1 − T_b) e^{−2γt} exactly for any
    step (the update is the exact Ornstein–Uhlenbeck process, with the variance restored after
    the mean's removal): at γ = 0.5, T_b = 2 and a coarse step."""
    drive = forcing.Langevin(0.5, 2.0)
    sim = dsmc.Simulation(50000, gg.Constant(1.0), seed=5, drive=drive, collisions_per_step=8.0)
    for t in (0.5, 1.0, 2.0, 4.0):
        sim.advance(t)
        want = 2.0 + (1.0 - 2.0) * math.exp(-2 * 0.5 * t)
        # sd of u over 3N components: u (2/(3N))^{1/2} ≈ 0.4 %
        assert sim.u == pytest.approx(want, rel=0.015), (t, sim.u, want)
        assert np.max(np.abs(sim.observe().momentum)) < 1e-12 * math.sqrt(sim.u)


def test_a_driven_run_is_determined_by_its_seed_whatever_the_threads():
    law, drive = gg.Constant(0.7), forcing.Langevin(0.2, 1.5)
    runs = [dsmc.Simulation(6000, law, seed=8, block_size=1000, threads=k, drive=drive)
            for k in (1, 2)]  # fmt: skip
    for s in runs:
        s.advance(15.0)
    assert runs[0].digest() == runs[1].digest()
    other = dsmc.Simulation(6000, law, seed=8, block_size=1000, drive=forcing.Langevin(0.2, 1.6))
    other.advance(15.0)
    assert other.digest() != runs[0].digest()


def test_a_driven_checkpoint_resumes_bit_identically_with_its_drive(tmp_path):
    law, drive = gg.Viscoelastic(0.1), forcing.WhiteNoise(0.03)
    full = dsmc.Simulation(4000, law, seed=6, block_size=1000, drive=drive)
    full.advance(7.3)  # each advance ends a step: the grid of stops is part of the run
    full.advance(20.0)
    part = dsmc.Simulation(4000, law, seed=6, block_size=1000, drive=drive)
    part.advance(7.3)
    part.record()
    path = tmp_path / "run.ckpt"
    part.save_checkpoint(path)
    del part
    back = dsmc.Simulation.load_checkpoint(path)
    assert back.drive == drive and back.parameters()["drive"] == drive.to_dict()
    back.advance(20.0)
    assert back.digest() == full.digest()


def test_simulate_carries_the_drive_in_attributes_and_refuses_another_drives_checkpoint(tmp_path):
    law, drive = gg.Constant(0.8), forcing.WhiteNoise(0.1)
    times = [0.0, 1.0, 5.0]
    ds = dsmc.simulate(2000, law, times, seed=1, drive=drive, progress=False)
    assert json.loads(ds.attrs["drive"]) == {"drive": "white-noise", "strength": 0.1}
    assert "drive" in ds.attrs["determined_by"]
    free = dsmc.simulate(2000, law, times, seed=1, progress=False)
    assert json.loads(free.attrs["drive"]) == {"drive": "free"}
    assert not np.array_equal(ds.u.values, free.u.values)

    # the run's identity (what a resume checks) holds the drive; a free run's has none
    def key(d):
        opts = {"checkpoint": None, "resume": False, "checkpoint_every": 60.0}
        req = driver.check_run(law, times, 1, 1, progress=False, observers=(), drive=d, **opts)
        return req.key(dsmc.SIMULATE_FORMAT, {}, n_particles=2000)

    assert key(drive)["drive"] == drive.to_dict()
    assert key(drive) != key(forcing.WhiteNoise(0.2))
    assert "drive" not in key(None) and key(None) == key(forcing.Free())


def test_the_estimates_of_a_driven_run_hold_its_steady_state():
    """The horizon and the progress bar's total follow the drive: a driven gas does not cool
    below its steady temperature, and 𝒩 grows as t u_st^{1/2}."""
    law, drive = gg.Constant(0.9), forcing.WhiteNoise(0.05)
    u_st = maxwellian_steady_u(0.9, drive)
    assert driver.expected_u(law, 1e4, drive) == pytest.approx(u_st, rel=1e-6)
    assert driver.expected_collisions(law, 1e4, drive) == pytest.approx(1e4 * u_st**0.5, rel=0.01)
    assert driver.expected_u(law, 1e4) < 1e-3  # free cooling
    # a time the free gas cannot reach (u < MIN_U) is one the driven gas can
    t = 1e12
    with pytest.raises(ValueError, match="cooled"):
        driver.check_horizon(gg.Constant(0.1), t)
    driver.check_horizon(gg.Constant(0.1), 1e8, forcing.WhiteNoise(1e-3))
    # viscoelastic, with a bath: u tends to a value below T_b
    u = driver.expected_u(gg.Viscoelastic(0.1), 1e3, forcing.Langevin(0.5, 2.0))
    assert 1.0 < u < 2.0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--strength", "0.1"], "--strength needs --drive"),
        (["--drive", "white-noise"], "--drive white-noise needs --strength"),
        (["--drive", "langevin", "--friction", "1"], "needs --bath-temperature"),
        (
            ["--drive", "white-noise", "--strength", "0.1", "--friction", "1"],
            "--friction does not apply to --drive white-noise",
        ),
        (["--drive", "white-noise", "--strength", "-1"], "strength"),
    ],
)
def test_the_command_line_names_a_bad_drive(argv, message, tmp_path):
    from granulargas import cli

    args = cli.build_parser().parse_args(
        ["dsmc", "--epsilon", "0.9", "--out", str(tmp_path / "x.nc"), *argv]
    )
    with pytest.raises(ValueError, match=message):
        cli._drive_from_args(args)


def test_the_command_line_runs_a_driven_gas(tmp_path):
    from granulargas import cli

    out = tmp_path / "run.nc"
    argv = ["dsmc", "--epsilon", "0.9", "--n", "2000", "--t-max", "20", "--n-times", "3",
            "--drive", "langevin", "--friction", "0.5", "--bath-temperature", "2",
            "--out", str(out), "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    ds = xr.open_dataset(out)
    assert json.loads(ds.attrs["drive"]) == {
        "drive": "langevin",
        "friction": 0.5,
        "bath_temperature": 2.0,
    }
    assert float(ds.u[-1]) > 1.5


@pytest.mark.slow
def test_a_killed_driven_run_resumes_bit_identically(tmp_path):
    """SIGKILL at an arbitrary moment, then --resume: a driven run as a free one."""
    from test_dsmc import same_data

    args = ["dsmc", "--delta", "0.1", "--n", "300000", "--t-max", "300", "--n-times", "10",
            "--drive", "white-noise", "--strength", "0.05"]  # fmt: skip
    ref, out = kill_and_resume(args, tmp_path, settle=0.3)
    assert same_data(ref, out)
