"""EDMD engine: API, determinism, checkpoints, snapshots, invariants, bad input (fast tier).

The physics against the equation of state, DSMC and the kinetic theory is in
``test_edmd_validation.py``; the engine against a brute-force simulation in
``crates/granulargas-core/tests/edmd.rs``."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from test_dsmc import same_data
from tests_support import assert_damaged_checkpoints_refused, kill_and_resume

import granulargas as gg
from granulargas import bench, cli, edmd
from granulargas.engines.dsmc import log_times

VISCO = gg.Viscoelastic(0.1)


def small(seed=1, n=1500, phi=0.1, t_max=20.0, restitution=VISCO, **kw):
    return edmd.simulate(n, phi, restitution, log_times(t_max, 6), seed=seed, **kw)


def test_dataset_has_the_documented_variables_and_attributes(tmp_path):
    ds = small(ensemble=2)
    names = (
        "u", "a2", "a3", "a4", "msd", "collisions_per_particle", "pressure", "compressibility",
        "collision_frequency", "vacf", "density_variance", "s_k_min", "mean_epsilon",
    )  # fmt: skip
    for name in names:
        assert ds[name].dims == ("t",)
        assert ds[f"{name}_member"].shape == (2, ds.sizes["t"])
    for key in ("n_particles", "packing_fraction", "seed", "delta", "granulargas_version"):
        assert key in ds.attrs
    assert ds.attrs["engine"] == "granulargas EDMD" and ds.attrs["git_revision"]
    assert len(json.loads(ds.attrs["member_seeds"])) == 2
    # t = 0: the normalised Maxwellian, the VACF is 1 and the MSD 0
    assert ds.u.values[0] == pytest.approx(1.0, abs=1e-3)
    assert ds.vacf.values[0] == 1.0 and ds.msd.values[0] == 0.0
    assert np.isnan(ds.pressure.values[0])
    assert (ds.histogram.sum("c") + ds.histogram_overflow == 2 * 1500).all()
    ds.to_netcdf(tmp_path / "e.nc")
    assert same_data(ds, xr.load_dataset(tmp_path / "e.nc"))


def test_same_seed_same_bits_other_seed_other_bits():
    a = edmd.Simulation(800, 0.2, VISCO, seed=3)
    b = edmd.Simulation(800, 0.2, VISCO, seed=3)
    c = edmd.Simulation(800, 0.2, VISCO, seed=4)
    for s in (a, b, c):
        s.advance(7.0)
    assert a.digest() == b.digest() != c.digest()


def test_initial_state_is_a_non_overlapping_maxwellian_at_high_density():
    sim = edmd.Simulation(4000, 0.3, gg.Constant(1.0), seed=2)
    assert sim.min_distance() >= 1.0 - 1e-9
    v = sim.velocities()
    assert np.allclose(v.mean(axis=0), 0.0, atol=1e-14)
    assert (v**2).sum() / (3 * 4000) == pytest.approx(1.0, rel=1e-12)

    # the lattice has melted: S(k) at every box wave vector along x is O(1), where the
    # lattice itself (no melt) has Bragg peaks of order N
    def s_max(positions, L):
        k = 2 * np.pi / L * np.arange(1, int(3 * L))
        return (np.abs(np.exp(1j * np.outer(k, positions[:, 0])).sum(axis=1)) ** 2 / 4000).max()

    assert s_max(sim.positions(), sim.box_length) < 50
    crystal = edmd.Simulation(4000, 0.3, gg.Constant(1.0), seed=2, equilibration=0)
    assert s_max(crystal.positions(), crystal.box_length) > 1000
    assert sim.images().dtype == np.int32 and not sim.images().any()


def test_elastic_gas_conserves_energy_and_has_no_overlaps():
    sim = edmd.Simulation(2000, 0.25, gg.Constant(1.0), seed=5)
    e0 = sim.observe().energy
    sim.advance(60.0)
    o = sim.observe()
    assert o.energy == pytest.approx(e0, rel=1e-11)
    assert max(abs(p) for p in o.momentum) < 1e-12
    assert sim.min_distance() >= 1.0 - 1e-9
    # the unwrapped displacement grows diffusively: the images are counted
    d = sim.unwrapped_positions()
    assert np.abs(d).max() > sim.box_length or sim.images().any()


def test_interrupted_simulate_resumes_bit_identical(tmp_path):
    times = log_times(30.0, 8)
    ref = edmd.simulate(1200, 0.15, VISCO, times, seed=9, ensemble=2)
    ckpt = tmp_path / "run.ckpt"
    calls = []

    def interrupt(sim, obs):
        calls.append(obs.t)
        if len(calls) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        edmd.simulate(1200, 0.15, VISCO, times, seed=9, ensemble=2, checkpoint=ckpt,
                      observers=[interrupt])  # fmt: skip
    assert ckpt.exists()
    out = edmd.simulate(1200, 0.15, VISCO, times, seed=9, ensemble=2, checkpoint=ckpt,
                        resume=True)  # fmt: skip
    assert same_data(ref, out)
    with pytest.raises(ValueError, match="different run"):
        edmd.simulate(1200, 0.15, VISCO, times, seed=10, ensemble=2, checkpoint=ckpt,
                      resume=True)  # fmt: skip


def test_checkpoint_round_trip_keeps_records_and_references(tmp_path):
    sim = edmd.Simulation(1000, 0.1, gg.Constant(0.8), seed=1, tc=1e-4)
    for t in (0.0, 3.0, 6.0):
        sim.advance(t)
        sim.record()
    sim.save_checkpoint(tmp_path / "s.ckpt", payload={"x": 1})
    back, payload = edmd.Simulation.load_checkpoint(tmp_path / "s.ckpt", with_payload=True)
    assert payload == {"x": 1} and back.digest() == sim.digest()
    for s in (sim, back):
        s.advance(9.0)
        s.record()
    a, b = sim.records[-1], back.records[-1]
    assert a.vacf == b.vacf and a.pressure == b.pressure and a.t == b.t


def test_bad_checkpoints_are_refused(tmp_path):
    sim = edmd.Simulation(300, 0.1, VISCO, seed=1)
    sim.advance(1.0)
    good = tmp_path / "good.ckpt"
    sim.save_checkpoint(good)
    assert_damaged_checkpoints_refused(
        good, edmd.Simulation.load_checkpoint, b"DSMC\0\0\0\0", tmp_path
    )
    # the Python records: not a JSON object, a missing payload, a malformed last observation
    for extra in (b"[1, 2]", b'{"format": "granulargas.edmd.Simulation/1"}', b"\xff"):
        p = tmp_path / "records.ckpt"
        sim._engine.save(str(p), extra)
        with pytest.raises(ValueError, match="records are unreadable"):
            edmd.Simulation.load_checkpoint(p)
    sim.record()
    sim.save_checkpoint(tmp_path / "ok.ckpt")
    d = json.loads(edmd.Simulation.load_checkpoint(tmp_path / "ok.ckpt")._extra())
    d["last"] = {"t": 0.0}
    sim._engine.save(str(tmp_path / "last.ckpt"), json.dumps(d).encode())
    with pytest.raises(ValueError, match="records are unreadable"):
        edmd.Simulation.load_checkpoint(tmp_path / "last.ckpt")
    dsmc_ckpt = tmp_path / "dsmc.ckpt"
    gg.dsmc.Simulation(300, VISCO, seed=1).save_checkpoint(dsmc_ckpt)
    with pytest.raises(ValueError, match="another engine"):
        edmd.Simulation.load_checkpoint(dsmc_ckpt)


@pytest.mark.slow
def test_killed_process_resumes_bit_identical(tmp_path):
    """SIGKILL at an arbitrary moment (no chance to clean up), then --resume."""
    args = ["edmd", "--delta", "0.1", "--n", "50000", "--phi", "0.1", "--t-max", "300",
            "--n-times", "6"]  # fmt: skip
    ref, out = kill_and_resume(args, tmp_path, settle=0.2)
    assert same_data(ref, out)


def test_gsd_snapshots_round_trip(tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    path = tmp_path / "traj.gsd"
    ds = small(n=600, t_max=5.0, snapshots=path)
    with gsd_hoomd.open(path, "r") as f:
        assert len(f) == ds.sizes["t"]
        last = f[-1]
        L = ds.attrs["n_particles"] * math.pi / (6 * ds.attrs["packing_fraction"])
        assert last.configuration.box[0] == pytest.approx(L ** (1 / 3), rel=1e-6)
        assert np.all(np.abs(last.particles.position) <= 0.5 * last.configuration.box[0] + 1e-4)
        assert last.log["granulargas/t"][0] == pytest.approx(5.0)
    sim = edmd.Simulation(600, 0.1, VISCO, seed=2)
    sim.advance(2.0)
    sim.write_snapshot(path, mode="w")
    # granulargas's own frames restart exactly, from the float64 copies in the log
    back = edmd.Simulation.from_gsd(path, VISCO, normalise=False)
    assert back.packing_fraction == pytest.approx(0.1, rel=1e-12)
    assert np.array_equal(back.positions(), sim.positions())
    assert np.array_equal(back.velocities(), sim.velocities())
    # a foreign frame (float32 HOOMD fields only) is read from those, renormalised
    with gsd_hoomd.open(path, "r") as f:
        frame = f[-1]
    frame.log = {}
    foreign = tmp_path / "foreign.gsd"
    with gsd_hoomd.open(foreign, "w") as f:
        f.append(frame)
    back = edmd.Simulation.from_gsd(foreign, VISCO)
    L = sim.box_length
    d = back.positions() - sim.positions()
    d -= L * np.round(d / L)
    assert 0 < np.abs(d).max() < 1e-5  # float32 in the file
    # normalised to T0: the stored velocities times (T/T0)^{1/2}
    assert np.allclose(back.velocities() * math.sqrt(sim.u), sim.velocities(), rtol=0, atol=1e-6)


def test_tc_model_and_the_viscoelastic_law_keep_a_dissipative_gas_running():
    # strong dissipation at high density: the TC model bounds the collision rate; the
    # viscoelastic gas needs none, because ε -> 1 as the impact velocity -> 0
    for restitution, tc in ((gg.Constant(0.3), 1e-3), (gg.Viscoelastic(0.3), 0.0)):
        sim = edmd.Simulation(1500, 0.25, restitution, seed=4, tc=tc)
        assert sim.advance(200.0, max_seconds=60.0), restitution
        assert sim.min_distance() >= 1.0 - 1e-9
        assert sim.u < 0.05


def test_bad_input_is_refused_with_the_parameter_named():
    cases = [
        (dict(packing_fraction=0.5), "packing_fraction"),
        (dict(packing_fraction=float("nan")), "packing_fraction"),
        (dict(n_particles=1), "n_particles"),
        (dict(n_particles=5, packing_fraction=0.3), "n_particles"),
        (dict(tc=-1.0), "tc"),
        (dict(cell=0.9), "cell"),
        (dict(seed=-1), "seed"),
        (dict(restitution=0.9), "restitution"),
    ]
    base = dict(n_particles=500, packing_fraction=0.1, restitution=VISCO)
    for change, name in cases:
        kw = base | change
        with pytest.raises(ValueError, match=name):
            edmd.Simulation(kw.pop("n_particles"), kw.pop("packing_fraction"),
                            kw.pop("restitution"), **kw)  # fmt: skip
    sim = edmd.Simulation(500, 0.1, VISCO, seed=0)
    r, v = sim.positions(), sim.velocities()
    r[1] = r[0] + [0.3, 0.0, 0.0]
    with pytest.raises(ValueError, match="positions"):
        edmd.Simulation(500, 0.1, VISCO, positions=r, velocities=v)
    with pytest.raises(ValueError, match="shape"):
        edmd.Simulation(500, 0.1, VISCO, positions=r[:10], velocities=v[:10])
    with pytest.raises(ValueError, match="t"):
        sim.advance(-1.0)
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match=r"max_seconds .*\[0(\.0)?, inf\]"):
            sim.advance(1.0, max_seconds=bad)
    assert sim.t == 0.0
    with pytest.raises(ValueError, match="increasing"):
        edmd.simulate(500, 0.1, VISCO, [0.0, 2.0, 1.0])


def test_cli_writes_the_run_and_refuses_a_stale_checkpoint(tmp_path, capsys):
    out = tmp_path / "r.nc"
    argv = ["edmd", "--epsilon", "0.9", "--n", "800", "--phi", "0.1", "--t-max", "5",
            "--n-times", "4", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    ds = xr.load_dataset(out)
    assert ds.attrs["epsilon"] == 0.9 and ds.sizes["t"] == 5
    (tmp_path / "r.nc.ckpt").write_bytes(b"x")
    assert cli.main([*argv, "--overwrite"]) == 2  # the result may go, the checkpoint not
    assert "--resume" in capsys.readouterr().err
    assert cli.main(["edmd", "--n", "800", "--out", str(out)]) == 2


def test_bench_reports_throughput_and_memory():
    r = bench.edmd("viscoelastic", n=3000, collisions_per_particle=2.0)
    assert r["collisions"] >= 3000 and r["collisions_per_second"] > 0
    assert 100 < r["bytes_per_particle"] < 400
    assert 1.0 < r["events_per_collision"] < 10.0
