"""EDMD over long runs (validation tier: small in CI, GG_FULL=1 for full size): no overlaps
and no lost collisions after 10⁸ collisions, deep cooling without underflow, and inelastic
collapse — present for small constant ε without the TC model, absent with it, and absent for
viscoelastic spheres, whose ε → 1 as the impact velocity → 0."""

import math

import numpy as np
import pytest
from tests_support import FULL

import granulargas as gg
from granulargas import edmd
from granulargas.theory import dense

pytestmark = pytest.mark.validation


def test_no_overlaps_and_no_lost_collisions_over_a_long_elastic_run():
    # dense (φ = 0.3: many near-grazing and near-simultaneous events); a lost collision
    # lets two spheres pass through each other: an overlap at one of the frequent checks,
    # an energy error, and a pressure below Carnahan–Starling's
    total = 1e8 if FULL else 2e6
    n = 2000
    sim = edmd.Simulation(n, 0.3, gg.Constant(1.0), seed=21)
    e0 = sim.observe().energy
    checks = 200 if FULL else 40
    # about √u = 1 collision per particle per τ_c(0)
    dt = 2.0 * total / n / checks
    z = []
    sim.record()
    for k in range(1, checks + 1):
        assert sim.advance(k * dt)
        obs = sim.record()
        assert sim.min_distance() >= 1.0 - 1e-9, f"overlap at check {k}"
        z.append(obs.compressibility)
    assert sim.collisions >= 0.9 * total
    assert sim.observe().energy == pytest.approx(e0, rel=1e-9)
    # Z over independent windows: their mean against Carnahan–Starling (within 1 %)
    z = np.array(z)
    mean, err = z.mean(), z.std(ddof=1) / math.sqrt(z.size)
    assert err < 0.003 * mean
    assert abs(mean / dense.carnahan_starling_z(0.3) - 1.0) < 0.01, (mean, err)


def test_viscoelastic_gas_cools_far_without_underflow_collapse_or_overlaps():
    t_max = 1e7 if FULL else 1e5
    sim = edmd.Simulation(1500, 0.3, gg.Viscoelastic(0.3), seed=22)
    for t in np.geomspace(1.0, t_max, 12):
        assert sim.advance(t, max_seconds=120.0)
    obs = sim.observe()
    assert 0.0 < obs.u < 1e-6 and math.isfinite(obs.a2)
    # momentum stays zero to rounding, relative to the thermal speed now
    assert max(abs(p) for p in obs.momentum) < 1e-10 * math.sqrt(obs.u)
    assert sim.min_distance() >= 1.0 - 1e-9
    # no collapse: the collisions per particle stay those of a cooling gas (hundreds),
    # and the events per collision those of a gas (crossings and a few stale events)
    assert sim.collisions_per_particle < 2000
    assert obs.events / sim.collisions < 10


def test_small_constant_epsilon_collapses_without_tc_and_runs_with_it():
    # ε = 0.2 at φ = 0.3 (seed 1): the collisions pile up without bound near t ≈ 86
    # (inelastic collapse, a finite-time singularity: no machine reaches t = 100); the engine
    # stops the run with an error that says so and names the TC model
    plain = edmd.Simulation(1000, 0.3, gg.Constant(0.2), seed=1)
    assert plain.advance(80.0, max_seconds=30.0)
    assert plain.collisions_per_particle < 50
    with pytest.raises(RuntimeError, match=r"^inelastic collapse at t = 85\.\d+ .* tc > 0"):
        plain.advance(100.0, max_seconds=30.0)
    assert plain.t < 90.0 and plain.collisions_per_particle > 100
    tc = edmd.Simulation(1000, 0.3, gg.Constant(0.2), seed=1, tc=1e-3)
    assert tc.advance(1000.0, max_seconds=30.0)
    assert tc.collisions_per_particle < 500
    assert tc.min_distance() >= 1.0 - 1e-9
