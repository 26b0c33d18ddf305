"""DSMC engine: API, determinism, checkpoints, invariants, bad input (fast tier).

The physics against the kinetic theory is in ``test_dsmc_validation.py``."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from tests_support import assert_damaged_checkpoints_refused, kill_and_resume

import granulargas as gg
from granulargas import cli, dsmc
from granulargas.engines import driver
from granulargas.theory import dense

VISCO = gg.Viscoelastic(0.1)


def small(seed=1, n=4000, t_max=20.0, **kw):
    return dsmc.simulate(n, VISCO, dsmc.log_times(t_max, 6), seed=seed, **kw)


def same_data(a: xr.Dataset, b: xr.Dataset) -> bool:
    """Bitwise equality of all variables and of the attributes other than wall time."""
    drop = {"wall_seconds", "history"}  # the run time and the command line (an audit trail)
    if {k: v for k, v in a.attrs.items() if k not in drop} != {
        k: v for k, v in b.attrs.items() if k not in drop
    }:
        return False
    return all(
        np.array_equal(a[k].values, b[k].values, equal_nan=True) for k in a.data_vars
    ) and set(a.data_vars) == set(b.data_vars)


def test_dataset_has_the_documented_variables_and_attributes(tmp_path):
    ds = small(ensemble=3)
    for name in ("u", "a2", "a3", "a4", "collisions_per_particle", "msd", "mean_epsilon"):
        assert ds[name].dims == ("t",)
        assert ds[f"{name}_stderr"].dims == ("t",)
        assert ds[f"{name}_member"].shape == (3, ds.sizes["t"])
    assert ds["histogram"].dims == ("t", "c")
    for key in ("n_particles", "seed", "ensemble", "delta", "method", "granulargas_version"):
        assert key in ds.attrs
    assert ds.attrs["git_revision"] != ""
    assert ds.attrs["n_particles"] == 4000 and ds.attrs["ensemble"] == 3
    assert len(json.loads(ds.attrs["member_seeds"])) == 3
    # standard error of the mean from the members, recomputed here
    m = ds["u_member"].values
    assert np.allclose(ds["u_stderr"].values[1:], m.std(axis=0, ddof=1)[1:] / math.sqrt(3))
    # at t = 0 the state is the normalised Maxwellian: u = 1, no collisions
    assert ds.u.values[0] == pytest.approx(1.0, abs=1e-12)
    assert ds.collisions_per_particle.values[0] == 0.0
    # every particle is counted, in a bin or beyond c_max (none beyond c = 10 here)
    assert (ds.histogram.sum("c") + ds.histogram_overflow == 3 * 4000).all()
    assert ds.histogram_overflow.values[0] == 0
    # f~ integrates to 1 over d^3c
    lo, hi = ds.c_bounds.values.T  # the CF bounds of the bins
    shell = 4 / 3 * np.pi * (hi**3 - lo**3)
    assert (ds.f_tilde.values[-1] * shell).sum() == pytest.approx(1.0, abs=1e-12)
    path = tmp_path / "run.nc"
    ds.to_netcdf(path)
    back = xr.load_dataset(path)
    assert np.array_equal(back.u.values, ds.u.values)
    assert back.attrs["seed"] == ds.attrs["seed"]


def test_same_seed_same_result_for_any_thread_count():
    kw = {"block_size": 256, "collisions_per_step": 1.0}
    a = small(seed=5, threads=1, **kw)
    b = small(seed=5, threads=2, **kw)
    assert same_data(a, b)
    c = small(seed=6, threads=2, **kw)
    assert not np.array_equal(a.u.values, c.u.values)


def test_simulation_checkpoint_mid_advance_is_bit_identical(tmp_path):
    kw = {"block_size": 512, "collisions_per_step": 2.0}
    ref = dsmc.Simulation(5000, VISCO, seed=3, **kw)
    ref.advance(40.0)
    sim = dsmc.Simulation(5000, VISCO, seed=3, **kw)
    assert not sim.advance(40.0, max_seconds=0.0)  # one slice only: stops mid-way
    assert 0 < sim.t < 40.0
    sim.record()
    sim.save_checkpoint(tmp_path / "c.ckpt")
    back = dsmc.Simulation.load_checkpoint(tmp_path / "c.ckpt", threads=1)
    assert back.t == sim.t and back.digest() == sim.digest()
    assert len(back.records) == 1 and back.records[0].u == sim.records[0].u
    back.advance(40.0)
    assert back.digest() == ref.digest()
    assert back.collisions == ref.collisions


def test_simulate_interrupted_and_resumed_is_bit_identical(tmp_path):
    times = dsmc.log_times(30.0, 8)
    kw = dict(seed=9, ensemble=2, block_size=512, collisions_per_step=2.0)
    ref = dsmc.simulate(6000, VISCO, times, **kw)
    ckpt = tmp_path / "run.ckpt"
    seen = []

    def interrupt(sim, obs):
        seen.append(obs.t)
        if len(seen) == 12:  # second member, in the middle of its grid
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        dsmc.simulate(6000, VISCO, times, checkpoint=ckpt, observers=[interrupt], **kw)
    assert ckpt.exists()
    resumed = dsmc.simulate(6000, VISCO, times, checkpoint=ckpt, resume=True, **kw)
    assert same_data(ref, resumed)
    # a different run is refused, not continued
    with pytest.raises(ValueError, match="different run"):
        kw["seed"] = 10
        dsmc.simulate(6000, VISCO, times, checkpoint=ckpt, resume=True, **kw)


@pytest.mark.slow
def test_killed_process_resumes_bit_identical(tmp_path):
    """SIGKILL at an arbitrary moment (no chance to clean up), then --resume."""
    args = ["dsmc", "--delta", "0.1", "--n", "300000", "--t-max", "1e5", "--n-times", "10"]
    ref, out = kill_and_resume(args, tmp_path, settle=0.3)
    assert same_data(ref, out)


def test_bad_checkpoints_are_refused(tmp_path):
    sim = dsmc.Simulation(300, VISCO, seed=1)
    sim.advance(1.0)
    good = tmp_path / "good.ckpt"
    sim.save_checkpoint(good)
    assert_damaged_checkpoints_refused(
        good, dsmc.Simulation.load_checkpoint, b"EDMD\0\0\0\0", tmp_path
    )
    data = good.read_bytes()
    with pytest.raises(OSError):
        dsmc.Simulation.load_checkpoint(tmp_path / "missing.ckpt")
    # a crafted file with a valid CRC: a huge length field, or a zeroed temperature, is
    # refused with ValueError (never a Rust panic, never NaN moments)
    import struct
    import zlib

    body = bytearray(data[:-4])
    n = struct.unpack_from("<Q", body, 32)[0]
    extra_len_at = 32 + 8 * 3 + 8 + (1 + 8 + 1 + 1) + 8 * 4 + 8 * 2 + 8 * 2
    assert struct.unpack_from("<Q", body, extra_len_at)[0] < len(data) and n == 300
    for what, offset, value, match in [
        ("huge", extra_len_at, struct.pack("<Q", 2**64 - 1), "exceeds"),
        ("cold", extra_len_at - 8 * 5, struct.pack("<d", 0.0), "temperature"),
    ]:
        crafted = bytearray(body)
        crafted[offset : offset + 8] = value
        p = tmp_path / f"{what}.ckpt"
        p.write_bytes(bytes(crafted) + struct.pack("<I", zlib.crc32(crafted)))
        with pytest.raises(ValueError, match=match):
            dsmc.Simulation.load_checkpoint(p)
    # a failed write leaves the previous checkpoint intact
    with pytest.raises(OSError):
        sim.save_checkpoint(tmp_path / "no-such-dir" / "x.ckpt")
    assert dsmc.Simulation.load_checkpoint(good).digest() == sim.digest()


def test_momentum_and_energy_balance():
    sim = dsmc.Simulation(20000, gg.Viscoelastic(0.3), seed=2)
    o0 = sim.record()
    sim.advance(500.0)
    o = sim.record()
    assert o.u < 0.1
    assert max(abs(p) for p in o.momentum) < 1e-13
    # energy lost, summed collision by collision as (1 − ε²)(g·e)²/4, equals the drop
    assert o0.energy - o.energy == pytest.approx(o.energy_lost, rel=1e-11)
    assert 0.0 < o.mean_epsilon < 1.0


def test_mean_epsilon_matches_the_collision_weighted_average():
    """At t ≈ 0 (Maxwellian, T = T0) the impact velocity v = g·e of a collision has density
    (v/2) exp(−v²/4): ⟨ε⟩ by quadrature, against the engine's realised mean."""
    from scipy.integrate import quad

    model = gg.Viscoelastic(0.3)
    sim = dsmc.Simulation(400_000, model, seed=7)
    sim.record()
    sim.advance(0.02)
    o = sim.record()
    n_coll = o.collisions_per_particle * 400_000 / 2

    def w(v):
        return 0.5 * v * math.exp(-0.25 * v * v)

    m1 = quad(lambda v: float(model(v)) * w(v), 0, 40)[0]
    m2 = quad(lambda v: float(model(v)) ** 2 * w(v), 0, 40)[0]
    sd = math.sqrt(m2 - m1 * m1) / math.sqrt(n_coll)
    # 5 sd, plus the cooling within t = 0.02 (ε rises by ~ C1 δ (1 − u^{1/10}) < 1e-4)
    assert o.mean_epsilon == pytest.approx(m1, abs=5 * sd + 1e-4)


def test_elastic_gas():
    ds = dsmc.simulate(50_000, gg.Constant(1.0), [0.0, 1.0, 4.0], seed=4)
    assert np.allclose(ds.u.values, 1.0, atol=1e-12)
    # 𝒩 = t for a Maxwellian at T0 (Poisson: sd √(N t/2)·2/N ≈ 0.013 at t = 4)
    assert ds.collisions_per_particle.values[2] == pytest.approx(4.0, abs=0.06)
    # a2 of an N-particle Maxwellian sample with T from the same sample: sd 0.73/√N
    # ((4/15)√7.5, the delta method on (3/5)⟨v⁴⟩/⟨v²⟩² − 1)
    assert abs(ds.a2.values[2]) < 5 * 0.73 / math.sqrt(50_000)
    assert np.allclose(ds.mean_epsilon.values[1:], 1.0)


def test_velocities_given_and_rescaling_keeps_physics():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(3000, 3)) * 2.0 + 1.0
    sim = dsmc.Simulation(3000, gg.Constant(0.5), seed=0, velocities=v)
    assert sim.u == pytest.approx(1.0, abs=1e-12)
    assert np.abs(sim.velocities().mean(axis=0)).max() < 1e-14
    sim.advance(2000.0)  # u drops by ~1e-7: several power-of-two rescalings
    u = sim.u
    assert u < 1e-4  # stored temperature left [1/4, 4] six times or more
    vel = sim.velocities()
    assert np.mean(np.sum(vel**2, axis=1)) / 3.0 == pytest.approx(u, rel=1e-12)
    # without normalisation the velocities are taken as they are, but a bulk flow is refused
    # (the homogeneous state is simulated in its centre-of-mass frame)
    with pytest.raises(ValueError, match="mean velocity"):
        dsmc.Simulation(3000, gg.Constant(0.5), velocities=v, normalise=False)
    w = v - v.mean(axis=0)
    raw = dsmc.Simulation(3000, gg.Constant(0.5), velocities=w, normalise=False)
    assert raw.u == pytest.approx(np.mean(np.sum(w**2, axis=1)) / 3.0, rel=1e-12)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: dsmc.simulate(1, VISCO, [0.0, 1.0]), "n_particles"),
        (lambda: dsmc.simulate(100, gg.Viscoelastic(-0.1), [1.0]), "delta"),
        (lambda: dsmc.simulate(100, gg.Constant(1.2), [1.0]), "epsilon"),
        (lambda: dsmc.simulate(100, gg.Constant(0.0), [1.0]), "epsilon"),
        (lambda: dsmc.simulate(100, VISCO, [0.0, 2.0, 1.0]), "increasing"),
        (lambda: dsmc.simulate(100, VISCO, [0.0, float("nan")]), "times"),
        (lambda: dsmc.simulate(100, VISCO, [-1.0, 1.0]), "times"),
        (lambda: dsmc.simulate(100, VISCO, []), "times"),
        (lambda: dsmc.simulate(100, VISCO, [1.0], ensemble=0), "ensemble"),
        (lambda: dsmc.simulate(100, 0.9, [1.0]), "restitution"),
        (lambda: dsmc.simulate(100, VISCO, [1.0], collisions_per_step=0), "collisions_per_step"),
        (lambda: dsmc.simulate(100, VISCO, [1.0], block_size=8), "block_size"),
        (lambda: dsmc.simulate(100, VISCO, [1.0], packing_fraction=0.5), "packing_fraction"),
        (lambda: dsmc.Simulation(10, VISCO, velocities=np.zeros((9, 3))), "velocities"),
        (lambda: dsmc.Simulation(2, VISCO, velocities=[[0, 0, np.nan], [1, 1, 1]]), "velocities"),
        (lambda: dsmc.Simulation(10, VISCO, seed=-1), "seed"),
        (lambda: dsmc.Simulation(10, VISCO, velocities=np.zeros((10, 3))), "velocities"),
        (lambda: dsmc.Simulation(10, VISCO, velocities=np.full((10, 3), 1e200)), "velocities"),
        (
            lambda: dsmc.simulate(100, VISCO, [1.0], block_size=64, collisions_per_step=1),
            "collisions_per_step",
        ),
    ],
)
def test_bad_input_is_refused_with_the_parameter_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_advance_refuses_going_back():
    sim = dsmc.Simulation(100, VISCO)
    sim.advance(1.0)
    with pytest.raises(ValueError, match="t"):
        sim.advance(0.5)
    with pytest.raises(ValueError, match="max_seconds"):
        sim._engine.advance(2.0, float("nan"))
    for bad in (-1.0, -math.inf, float("nan"), "1"):
        with pytest.raises(ValueError, match=r"max_seconds .*\[0(\.0)?, inf\]"):
            sim.advance(2.0, max_seconds=bad)
    assert sim.t == 1.0


def test_series_beyond_its_range_is_an_error_not_a_wrong_answer():
    # δ = 0.6 puts the fast particles' β beyond 5/(6 C1): the run stops with a clear error
    sim = dsmc.Simulation(20000, gg.Viscoelastic(0.6, method="series"), seed=1)
    with pytest.raises(ValueError, match="beta"):
        sim.advance(5.0)
    # ... and the state is that of the last good step (still usable, not half-updated)
    sim.observe()


def test_progress_bar_only_when_asked_or_on_a_terminal(capsys):
    dsmc.simulate(500, VISCO, [0.0, 1.0], progress=True)
    assert "DSMC 1/1" in capsys.readouterr().err
    dsmc.simulate(500, VISCO, [0.0, 1.0])  # pytest's stderr is no terminal
    assert "DSMC" not in capsys.readouterr().err


def test_cli_dsmc_and_resume_guard(tmp_path, capsys):
    out = tmp_path / "r.nc"
    base = ["dsmc", "--epsilon", "0.8", "--n", "2000", "--t-max", "5", "--n-times", "4"]
    assert cli.main([*base, "--out", str(out)]) == 0
    ds = xr.load_dataset(out)
    assert ds.attrs["restitution"] == "constant" and ds.sizes["t"] == 5
    (tmp_path / "r.nc.ckpt").write_bytes(b"x")
    # refuses to overwrite a checkpoint, even where the result may be replaced
    assert cli.main([*base, "--out", str(out), "--overwrite"]) == 2
    assert "pass --resume to continue it" in capsys.readouterr().err
    # a foreign file is refused
    assert cli.main([*base, "--out", str(out), "--resume", "--overwrite"]) == 2
    assert "checkpoint refused" in capsys.readouterr().err
    assert cli.main(["dsmc", "--n", "10", "--out", str(out)]) == 2  # no model


def test_bench_dsmc_json(capsys):
    assert cli.main(["bench", "dsmc", "--n", "20000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["collisions_per_second"] > 0 and r["bytes_per_particle"] >= 96
    assert 0.1 < r["acceptance"] < 1


def test_units_helpers():
    assert dense.g2_carnahan_starling(0.0) == 1.0
    phi = 0.2
    # n σ³ = 6φ/π; τ_c(0)^{-1} = 4√π g2 σ² n T0^{1/2}: length unit = 1/(4√π g2 σ² n) in σ
    n_sigma3 = 6 * phi / math.pi
    g2 = dense.g2_carnahan_starling(phi)
    assert driver.length_unit(phi) == pytest.approx(1 / (4 * math.sqrt(math.pi) * g2 * n_sigma3))
    t = dsmc.log_times(100, 5, t_min=1)
    assert t[0] == 0 and t[1] == 1 and t[-1] == pytest.approx(100)
