"""DSMC of a mixture (``dsmc.Simulation(..., mixture=)``, ``dsmc.simulate(..., mixture=)``):
one species is the monodisperse run bit for bit, the species' assignment, momentum and energy
with unequal masses, the pairs' collision frequencies at T0 against granulargas.mixture's
ν_ij, the scaling state's T1/T2 and a2_i of a constant-α binary against the first Sonine
theory (granulargas.theory.mixture_sonine), T_i(t) of a viscoelastic one against the
Maxwellian theory (granulargas.theory.mixture), kill -9 and resume, and the refusals."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from granulargas import forcing, models
from granulargas.engines import dsmc, species
from granulargas.mixture import Mixture, Species
from granulargas.theory import mixture as theory
from granulargas.theory import mixture_sonine as sonine

ALPHA = models.Constant(0.9)


def binary(mass_ratio, diameter_ratio, law=ALPHA, x1=0.5):
    return Mixture(
        [Species(float(mass_ratio), float(diameter_ratio), x1), Species(1.0, 1.0, 1.0 - x1)], law
    )


def test_one_species_is_the_monodisperse_run_bit_for_bit():
    law = models.Viscoelastic(0.1)
    one = Mixture([Species(3.0, 0.5, 1.0)], law)
    times = [0.0, 0.5, 2.0, 8.0]
    a = dsmc.simulate(6000, law, times, seed=4, progress=False)
    b = dsmc.simulate(6000, None, times, seed=4, mixture=one, progress=False)
    for k in ("u", "a2", "a3", "collisions_per_particle", "msd", "histogram"):
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)
    np.testing.assert_allclose(b.u_species.values[:, 0], a.u.values, rtol=1e-12)
    np.testing.assert_allclose(b.a2_species.values[:, 0], a.a2.values, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(
        b.pair_collisions_per_particle.values[:, 0], a.collisions_per_particle.values
    )
    assert b.attrs["mixture"] and "mixture" not in a.attrs


def test_species_are_assigned_by_the_fractions_evenly_and_deterministically():
    mix = Mixture([Species(1.0, 1.0, 0.3), Species(2.0, 1.0, 0.45), Species(1.0, 2.0, 0.25)], ALPHA)
    for n in (7, 1000, 12345):
        counts = species.species_counts(mix, n)
        assert counts.sum() == n
        assert np.all(np.abs(counts - mix.fractions * n) < 1.0)
        s = species.assign_species(mix, n)
        assert s.dtype == np.uint8 and np.array_equal(np.bincount(s, minlength=3), counts)
        np.testing.assert_array_equal(s, species.assign_species(mix, n))
    # spread evenly: every stretch of 100 particles close to the fractions
    s = species.assign_species(mix, 12345)
    for start in range(0, 12000, 1000):
        got = np.bincount(s[start : start + 100], minlength=3)
        assert np.all(np.abs(got - 100 * mix.fractions) <= 2)
    sim = dsmc.Simulation(12345, None, 1, mixture=mix)
    assert np.array_equal(np.sort(sim._engine.species()), np.sort(s))


def test_initial_state_momentum_and_energy_with_unequal_masses():
    mix = binary(8.0, 2.0, {(0, 0): models.Viscoelastic(0.2), (0, 1): models.Constant(0.8),
                            (1, 1): models.Viscoelastic(0.05)})  # fmt: skip
    sim = dsmc.Simulation(20000, None, 2, mixture=mix)
    o0 = sim.observe()
    assert o0.u == pytest.approx(1.0, rel=1e-12)
    # each species Maxwellian at T0: T_i = T0 within statistics (sd ≈ (2/3/10^4)^{1/2})
    assert np.allclose(o0.u_species, 1.0, atol=0.04)
    assert np.max(np.abs(o0.momentum)) < 1e-12
    sim.advance(20.0)
    o = sim.observe()
    assert np.max(np.abs(o.momentum)) < 1e-12
    assert o0.energy - o.energy == pytest.approx(o.energy_lost, rel=1e-9)
    # the mixture's temperature is Σ x_i T_i
    assert o.u == pytest.approx(float(mix.fractions @ np.array(o.u_species)), rel=1e-12)
    # the energy from the velocities and the masses
    m = mix.masses[np.asarray(sim._engine.species())]
    v = sim.velocities()
    assert 0.5 * np.sum(m * np.sum(v * v, axis=1)) == pytest.approx(o.energy, rel=1e-10)
    assert sum(o.pair_collisions_per_particle) == pytest.approx(o.collisions_per_particle)


@pytest.mark.parametrize("mass_ratio, diameter_ratio", [(2, 1), (8, 2), (1, 3)])
def test_pair_collision_frequencies_at_t0_are_those_of_the_mixture(mass_ratio, diameter_ratio):
    # elastic: the Maxwellians at T0 stay. ν_ij = n x_j σ_ij² (8π T0/μ_ij)^{1/2} over
    # ν0 = n Σ x_i x_j σ_ij² (8π T0/μ_ij)^{1/2}; 2 C_ij/N per unit time = 2 x_i ν_ij/ν0
    # (i != j) or x_i ν_ii/ν0 (i = j)
    mix = binary(mass_ratio, diameter_ratio, models.Constant(1.0), x1=0.3)
    n, t = 40000, 2.0
    sim = dsmc.Simulation(n, None, 5, mixture=mix)
    sim.advance(t)
    got = np.array(sim.observe().pair_collisions_per_particle)
    x, f = mix.fractions, mix.frequency_factor()

    def nu(i, j):
        mu = mix.reduced_mass(i, j)
        return x[j] * mix.sigma(i, j) ** 2 * math.sqrt(8.0 * math.pi / mu) / f

    assert sum(x[i] * nu(i, j) for i in range(2) for j in range(2)) == pytest.approx(1.0)
    want = np.array([x[0] * nu(0, 0), 2.0 * x[0] * nu(0, 1), x[1] * nu(1, 1)]) * t
    counts = want * n / 2.0  # Poisson: sd of 2C/N = (2/N) √C
    np.testing.assert_array_less(np.abs(got - want), 5.0 * 2.0 / n * np.sqrt(counts) + 2e-3 * want)


def scaling_members(mix, n, t_max, ensemble, seed=0, after=None):
    """T1/T2 and the species' a2 of DSMC per member, averaged over t > t_max/3 or, with
    ``after``, over the times past ``after`` collisions per particle (the scaling state: the
    ratios settle within a few collisions per particle, a heavy species' in tens): arrays
    (ensemble,) and (ensemble, 2)."""
    times = np.linspace(0.0, t_max, 31)
    ds = dsmc.simulate(n, None, times, seed=seed, ensemble=ensemble, mixture=mix, progress=False)
    us = ds.u_species_member.values if ensemble > 1 else ds.u_species.values[None]
    a2 = ds.a2_species_member.values if ensemble > 1 else ds.a2_species.values[None]
    if after is None:
        late = times > t_max / 3.0
    else:
        late = ds.collisions_per_particle.values > after
    return (us[:, late, 0] / us[:, late, 1]).mean(axis=1), a2[:, late].mean(axis=1)


def sonine_bound(mix):
    """(T1/T2 of the first Sonine theory, the bound on what it leaves out). The bound: the
    first Sonine correction itself, |T1/T2_Sonine − T1/T2_Maxwell| — the remainder of the
    Sonine expansion (the higher coefficients a3, …, the products of a2) taken to be no larger
    than its first term. Measured (docs/validation.md section 11, N = 4·10^5, 8 members): 5 %
    to 57 % of it at α = 0.9 and m1/m2 = 2, σ1/σ2 = 2 (this test's case), up to 117 % at
    α = 0.8, m1/m2 = 2, σ1/σ2 = 2, so the bound is not a safe one for every mixture; the
    eight cases against both theories are tested in tests/test_mixture_validation.py."""
    maxw = theory.temperature_ratios(mix)
    state = sonine.scaling_state(mix)
    return state.ratio(0, 1), abs(state.ratio(0, 1) - maxw[0] / maxw[1]), state.a2


def test_scaling_state_temperature_ratio_of_a_constant_alpha_binary():
    # m1/m2 = 2, σ1/σ2 = 2, α = 0.9, x1 = 1/2: DSMC (N = 2·10^5) 0.67 % below the Maxwellian
    # theory, 0.22 % below the first Sonine theory, whose correction is 0.45 %
    mix = binary(2.0, 2.0)
    want, bound, _ = sonine_bound(mix)
    got, _ = scaling_members(mix, 20000, 90.0, 2)
    err = max(got.std(ddof=1) / math.sqrt(len(got)), 2e-3)
    assert abs(got.mean() - want) < bound + 4.0 * err, (got, want, bound)


def test_species_temperatures_of_a_viscoelastic_binary_follow_the_theory_early_on():
    # two sizes, different δ per pair: non-equipartition builds up from T_i = T0
    laws = {(0, 0): models.Viscoelastic(0.15), (0, 1): models.Viscoelastic(0.25),
            (1, 1): models.Viscoelastic(0.35)}  # fmt: skip
    mix = binary(4.0, 1.5, laws)
    times = np.array([0.0, 1.0, 2.0, 4.0, 8.0])
    ds = dsmc.simulate(40000, None, times, seed=2, ensemble=2, mixture=mix, progress=False)
    sol = theory.solve(mix, times)
    got, err = ds.u_species.values, ds.u_species_stderr.values
    # within the Maxwellian approximation (a2 stays small early on) and the statistics
    np.testing.assert_array_less(np.abs(got - sol.u_species), 0.01 * sol.u_species + 4 * err)
    # and the ratio moved away from 1 as the theory says
    r_got, r_want = got[-1, 0] / got[-1, 1], sol.u_species[-1, 0] / sol.u_species[-1, 1]
    assert abs(r_want - 1.0) > 0.02 and abs(r_got - r_want) < 0.25 * abs(r_want - 1.0)


RUN = """
import sys
import numpy as np
from granulargas import models
from granulargas.engines import dsmc
from granulargas.mixture import Mixture, Species
mix = Mixture([Species(2.0, 2.0, 0.5), Species(1.0, 1.0, 0.5)], {
    (0, 0): models.Viscoelastic(0.1), (0, 1): models.Constant(0.85),
    (1, 1): models.Viscoelastic(0.2)})
times = np.linspace(0.0, 60.0, 13)
ds = dsmc.simulate(60000, None, times, seed=9, ensemble=4, mixture=mix, progress=False,
                   checkpoint=sys.argv[1], checkpoint_every=0.0, resume=True,
                   threads=1)
"""


@pytest.mark.slow
def test_kill_and_resume_is_bit_identical(tmp_path):
    ckpt = tmp_path / "mix.ckpt"
    script = tmp_path / "run.py"
    script.write_text(RUN)
    ref_ckpt = tmp_path / "ref.ckpt"
    env = dict(os.environ)
    subprocess.run([sys.executable, str(script), str(ref_ckpt)], check=True, env=env)
    proc = subprocess.Popen([sys.executable, str(script), str(ckpt)], env=env)
    deadline = time.time() + 60
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed (machine too fast)")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists()
    ns: dict = {}
    code = RUN.replace("sys.argv[1]", repr(str(ckpt)))
    exec(compile(code, "run", "exec"), ns)  # resumes the killed run
    resumed = ns["ds"]
    code = RUN.replace("sys.argv[1]", repr(str(tmp_path / "fresh.ckpt")))
    exec(compile(code, "run", "exec"), ns)
    fresh = ns["ds"]
    for k in ("u", "a2", "u_species", "a2_species", "histogram_species", "u_species_member",
              "pair_collisions_per_particle"):  # fmt: skip
        np.testing.assert_array_equal(resumed[k].values, fresh[k].values, err_msg=k)


def test_checkpoint_of_a_mixture_resumes_bit_identically(tmp_path):
    mix = binary(2.0, 2.0, models.Viscoelastic(0.2))
    a = dsmc.Simulation(5000, None, 7, mixture=mix)
    a.advance(3.0)
    a.record()
    a.save_checkpoint(tmp_path / "a.ckpt")
    b = dsmc.Simulation.load_checkpoint(tmp_path / "a.ckpt")
    assert b.mixture == mix and b.restitution is None
    for s in (a, b):
        s.advance(10.0)
        s.record()
    assert a.digest() == b.digest()
    assert a.records[-1].u_species == b.records[-1].u_species
    np.testing.assert_array_equal(a.to_dataset().u_species, b.to_dataset().u_species)


def test_refusals():
    mix = binary(2.0, 1.0)
    with pytest.raises(ValueError, match="restitution must be None with a mixture"):
        dsmc.Simulation(100, ALPHA, mixture=mix)
    with pytest.raises(ValueError, match="restitution must be None with a mixture"):
        dsmc.simulate(100, ALPHA, [0.0, 1.0], mixture=mix, progress=False)
    with pytest.raises(ValueError, match="drive"):
        dsmc.Simulation(100, None, mixture=mix, drive=forcing.WhiteNoise(0.1))
    with pytest.raises(ValueError, match="drive"):
        dsmc.simulate(100, None, [0.0, 1.0], mixture=mix, drive=forcing.WhiteNoise(0.1),
                      progress=False)  # fmt: skip
    with pytest.raises(ValueError, match=r"mixture must be a granulargas\.mixture\.Mixture"):
        dsmc.Simulation(100, None, mixture={"species": []})
    with pytest.raises(ValueError, match="initial and velocities"):
        dsmc.Simulation(100, None, mixture=mix, velocities=np.zeros((100, 3)))
    tiny = Mixture([Species(1.0, 1.0, 0.999), Species(1.0, 1.0, 0.001)], ALPHA)
    with pytest.raises(
        ValueError, match=r"n_particles = 100 leaves species 1 .* n_particles >= 500"
    ):
        dsmc.Simulation(100, None, mixture=tiny)
    with pytest.raises(ValueError, match="restitution"):
        dsmc.Simulation(100, None)
