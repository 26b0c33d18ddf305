"""EDMD of a mixture (``edmd.Simulation(..., mixture=)``, ``edmd.simulate(..., mixture=)``):
one species is the monodisperse run bit for bit, the per-species variables of the result,
checkpoints resumed bit for bit, the GSD fields of a mixture, the refusals, and the scaling
state's T1/T2 of a constant-α binary against DSMC's."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granulargas import forcing, models
from granulargas.engines import dsmc, edmd, edmd_species
from granulargas.mixture import Mixture, Species
from granulargas.theory.dense import g2_carnahan_starling

ALPHA = models.Constant(0.9)


def binary(mass_ratio=8.0, diameter_ratio=2.0, law=ALPHA, x1=0.5):
    return Mixture(
        [
            Species(float(mass_ratio), float(diameter_ratio), x1, name="big"),
            Species(1.0, 1.0, 1.0 - x1, name="small"),
        ],
        law,
    )


def test_one_species_is_the_monodisperse_run_bit_for_bit():
    law = models.Viscoelastic(0.1)
    one = Mixture([Species(3.0, 0.5, 1.0)], law)
    times = [0.0, 0.5, 2.0, 8.0]
    a = edmd.simulate(1500, 0.1, law, times, seed=4, progress=False)
    b = edmd.simulate(1500, 0.1, None, times, seed=4, mixture=one, progress=False)
    for k in ("u", "a2", "a3", "collisions_per_particle", "msd", "histogram", "pressure",
              "compressibility", "collision_frequency", "vacf", "density_variance"):  # fmt: skip
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)
    np.testing.assert_allclose(b.u_species.values[:, 0], a.u.values, rtol=1e-12)
    np.testing.assert_allclose(
        b.pair_collisions_per_particle.values[:, 0], a.collisions_per_particle.values
    )
    assert b.attrs["g2"] == a.attrs["g2"] == g2_carnahan_starling(0.1)
    assert math.isclose(b.attrs["length_unit_sigma"], a.attrs["length_unit_sigma"], rel_tol=1e-14)
    assert b.attrs["mixture"] and "mixture" not in a.attrs


def test_enskog_frequency_and_bmcsl_of_the_engine():
    mix = binary()
    sim = edmd.Simulation(1000, 0.1, None, 1, mixture=mix)
    cfg = sim._engine.config()
    assert math.isclose(cfg["omega0"], edmd_species.enskog_frequency(mix, 0.1), rel_tol=1e-13)
    assert math.isclose(cfg["g2"], mix.contact_values(0.1)[0, 0], rel_tol=1e-13)
    one = Mixture([Species(1.0, 1.0, 1.0)], ALPHA)
    assert math.isclose(one.contact_values(0.3)[0, 0], g2_carnahan_starling(0.3), rel_tol=1e-14)
    # the box of φ = (π/6) n Σ x_i σ_i³ in σ_max
    s3 = 0.5 * (1.0 + 1.0 / 8.0)
    assert math.isclose(sim.box_length, (1000 * math.pi * s3 / 0.6) ** (1 / 3), rel_tol=1e-13)


def test_dataset_has_the_per_species_variables():
    mix = binary(law=models.Viscoelastic(0.1))
    ds = edmd.simulate(1200, 0.1, None, [0.0, 1.0, 4.0], seed=2, mixture=mix, progress=False,
                       ensemble=2)  # fmt: skip
    assert ds.u_species.dims == ("t", "species")
    assert ds.u_species_member.dims == ("member", "t", "species")
    assert ds.histogram_species.dims == ("t", "species", "c")
    assert list(ds.species_name.values) == ["big", "small"]
    assert list(ds.pair.values) == ["0-0", "0-1", "1-1"]
    np.testing.assert_allclose(
        ds.pair_collisions_per_particle.values.sum(axis=1), ds.collisions_per_particle.values
    )
    # T = Σ x_i T_i
    np.testing.assert_allclose(ds.u_species.values.mean(axis=1), ds.u.values, rtol=1e-12)
    assert ds.histogram_species.values[0].sum() == 2 * 1200
    assert Mixture.from_dict(json.loads(ds.attrs["mixture"])) == mix
    assert np.all(np.isfinite(ds.pressure.values[1:]))
    sim = edmd.Simulation(1200, 0.1, None, 2, mixture=mix)
    p = sim.parameters()
    assert p["mixture"] == mix.to_dict() and p["law"] == {}


def test_checkpoint_resumes_bit_for_bit(tmp_path):
    mix = binary(law=models.Viscoelastic(0.2))
    a = edmd.Simulation(1000, 0.1, None, 7, mixture=mix)
    a.advance(3.0)
    a.record()
    a.save_checkpoint(tmp_path / "a.ckpt")
    b = edmd.Simulation.load_checkpoint(tmp_path / "a.ckpt")
    assert b.mixture == mix and b.restitution is None
    for s in (a, b):
        s.advance(10.0)
        s.record()
    assert a.digest() == b.digest()
    assert a.records[-1].u_species == b.records[-1].u_species
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.velocities(), b.velocities())
    np.testing.assert_array_equal(a.to_dataset().u_species, b.to_dataset().u_species)
    # simulate: a run resumed from its checkpoint is the uninterrupted one
    times = [0.0, 2.0, 5.0]
    ck = tmp_path / "s.ckpt"
    fresh = edmd.simulate(800, 0.1, None, times, mixture=mix, progress=False)
    edmd.simulate(800, 0.1, None, times, mixture=mix, progress=False, checkpoint=ck)
    resumed = edmd.simulate(800, 0.1, None, times, mixture=mix, progress=False, checkpoint=ck,
                            resume=True)  # fmt: skip
    for k in ("u", "u_species", "a2_species", "histogram_species"):
        np.testing.assert_array_equal(resumed[k].values, fresh[k].values, err_msg=k)


def test_gsd_frame_holds_types_diameters_and_masses(tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    mix = binary()
    sim = edmd.Simulation(600, 0.1, None, 3, mixture=mix)
    sim.advance(1.0)
    path = tmp_path / "mix.gsd"
    sim.write_snapshot(path, mode="w")
    with gsd_hoomd.open(str(path), "r") as f:
        frame = f[0]
    assert frame.particles.N == 600
    assert list(frame.particles.types) == ["big", "small"]
    sp = sim._engine.species()
    np.testing.assert_array_equal(frame.particles.typeid, sp)
    np.testing.assert_array_equal(frame.particles.diameter, np.where(sp == 0, 1.0, 0.5))
    np.testing.assert_allclose(frame.particles.mass, mix.masses[sp], rtol=1e-6)
    assert np.bincount(frame.particles.typeid).tolist() == [300, 300]


def test_refusals():
    mix = binary()
    with pytest.raises(ValueError, match="restitution must be None with a mixture"):
        edmd.Simulation(1000, 0.1, ALPHA, mixture=mix)
    with pytest.raises(ValueError, match="restitution must be None with a mixture"):
        edmd.simulate(1000, 0.1, ALPHA, [0.0, 1.0], mixture=mix, progress=False)
    with pytest.raises(ValueError, match="drive"):
        edmd.Simulation(1000, 0.1, None, mixture=mix, drive=forcing.WhiteNoise(0.1))
    with pytest.raises(ValueError, match="initial, positions and velocities"):
        edmd.Simulation(1000, 0.1, None, mixture=mix, velocities=np.zeros((1000, 3)))
    with pytest.raises(ValueError, match=r"mixture must be a granulargas\.mixture\.Mixture"):
        edmd.Simulation(1000, 0.1, None, mixture={"species": []})
    with pytest.raises(ValueError, match=r"σ_max/σ_min = 5 is out of range .* at most 4"):
        edmd.Simulation(1000, 0.1, None, mixture=binary(diameter_ratio=5.0))
    limit = edmd_species.lattice_limit(mix)
    assert math.isclose(limit, math.pi * math.sqrt(2.0) / 6.0 * 0.5 * (1 + 1 / 8))
    with pytest.raises(ValueError, match=r"packing_fraction = 0\.45 .* below 0\.416"):
        edmd.Simulation(1000, 0.45, None, mixture=mix)
    # the core's own refusal, at a φ the lattice of few particles cannot reach
    with pytest.raises(ValueError, match="packing_fraction"):
        edmd.Simulation(100, 0.41, None, mixture=mix)


def late_ratios(ds, t_from):
    """T1/T2 of each member, averaged over the times after ``t_from``."""
    us = ds.u_species_member.values  # (member, t, species)
    late = ds.t.values > t_from
    return (us[:, late, 0] / us[:, late, 1]).mean(axis=1)


def test_scaling_state_temperature_ratio_against_dsmc():
    # α = 0.9, m1/m2 = 8, σ1/σ2 = 2, x1 = 1/2 at φ = 0.05: T1/T2 of EDMD after the
    # transient against dilute DSMC. Allowance for the finite density: the pairs' BMCSL
    # contact values (1.07 … 1.12 at φ = 0.05) weight their cooling differently from the
    # dilute gas's (measured +0.4 % and −0.7 % on T1/T2 at seeds 5 and 6); 3 % is allowed
    # beside 4 combined standard errors.
    mix = binary()
    times = np.linspace(0.0, 150.0, 31)
    e = late_ratios(edmd.simulate(2000, 0.05, None, times, seed=5, mixture=mix,
                                  progress=False, ensemble=4), 30.0)  # fmt: skip
    d = late_ratios(dsmc.simulate(20000, None, times, seed=5, mixture=mix, progress=False,
                                  ensemble=2), 30.0)  # fmt: skip
    err = math.hypot(
        e.std(ddof=1) / math.sqrt(e.size), max(d.std(ddof=1), 2e-3) / math.sqrt(d.size)
    )
    gap = abs(e.mean() / d.mean() - 1.0)
    assert gap < 0.03 + 4.0 * err / d.mean(), (e, d)
    assert 1.1 < d.mean() < 1.3, d


def test_too_few_particles_for_the_box_name_the_mixture_s_limit():
    # σ1/σ2 = 2 at x1 = 1/2: Σ x_i σ_i³/σ_max³ = 9/16, so the box edge of 3 σ_max needs
    # N >= 162 φ/(π 9/16); at φ = 0.3, 28 particles (15 for one species of σ_max)
    mix = Mixture([Species(8.0, 2.0, 0.5), Species(1.0, 1.0, 0.5)], ALPHA)
    want = math.ceil(162.0 * 0.3 / (math.pi * 9.0 / 16.0))
    with pytest.raises(ValueError, match=f"n_particles = {want - 1} .*>= 162 φ/\\(π Σ x_i σ_i³\\)"):
        edmd.Simulation(want - 1, 0.3, None, 1, mixture=mix)


def test_the_bmcsl_equation_of_state_in_the_attributes():
    # one species: Carnahan–Starling's Z; a binary: the BMCSL closed form in the ξ_k
    from granulargas.theory.dense import carnahan_starling_z

    one = Mixture([Species(1.0, 1.0, 1.0)], ALPHA)
    assert edmd_species.bmcsl_z(one, 0.2) == pytest.approx(carnahan_starling_z(0.2), rel=1e-13)
    mix = Mixture([Species(8.0, 2.0, 0.3), Species(1.0, 1.0, 0.7)], ALPHA)
    phi = 0.15
    s = np.array([1.0, 0.5])
    x = mix.fractions
    n = 6.0 * phi / (math.pi * float(x @ s**3))
    xi = [math.pi / 6.0 * n * float(x @ s**k) for k in range(4)]
    g = 1.0 - xi[3]
    want = (
        6.0
        / (math.pi * n)
        * (xi[0] / g + 3 * xi[1] * xi[2] / g**2 + (3 - xi[3]) * xi[2] ** 3 / g**3)
    )
    assert edmd_species.bmcsl_z(mix, phi) == pytest.approx(want, rel=1e-12)
    ds = edmd.simulate(600, phi, None, [0.0, 0.5], seed=1, mixture=mix, progress=False)
    assert ds.attrs["z_bmcsl"] == pytest.approx(want, rel=1e-12)
