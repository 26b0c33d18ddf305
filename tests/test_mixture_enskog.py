"""The dense mixture: the contact values χ_ij (BMCSL) of :meth:`Mixture.contact_values`
against the Carnahan–Starling g2 of one species and, by the virial route, against the BMCSL
equation of state written independently; the Enskog scaling state of
:func:`granulargas.theory.mixture.temperature_ratios` at a packing fraction against Garzó &
Dufty's closed form with each pair weighted by χ_ij."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granulargas import models
from granulargas.mixture import Mixture, Species
from granulargas.theory import dense
from granulargas.theory import mixture as theory


def binary(m, s, x1=0.5, alpha=0.9):
    return Mixture([Species(m, s, x1), Species(1.0, 1.0, 1.0 - x1)], models.Constant(alpha))


@pytest.mark.parametrize("phi", [0.0, 0.05, 0.2, 0.45])
def test_one_species_is_carnahan_starling(phi):
    chi = Mixture([Species(3.0, 0.7, 1.0)], models.Constant(0.9)).contact_values(phi)
    assert chi.shape == (1, 1)
    assert chi[0, 0] == pytest.approx(dense.g2_carnahan_starling(phi), rel=1e-14)


@settings(max_examples=40, deadline=None)
@given(
    m=st.floats(0.1, 20.0),
    s=st.floats(0.2, 5.0),
    x1=st.floats(0.05, 0.95),
    phi=st.one_of(st.just(0.0), st.floats(1e-6, 0.5)),
)
def test_the_virial_route_gives_the_bmcsl_equation_of_state(m, s, x1, phi):
    # Z = 1 + (2π/3) n Σ x_i x_j σ_ij³ χ_ij against
    # Z = (6/(π n)) [ξ0/(1 − ξ3) + 3 ξ1 ξ2/(1 − ξ3)² + (3 − ξ3) ξ2³/(1 − ξ3)³]
    mix = binary(m, s, x1)
    x, d = mix.fractions, mix.diameters
    n = 6.0 * phi / (math.pi * float(x @ d**3)) if phi > 0 else 1e-300
    chi = mix.contact_values(phi)
    sig = 0.5 * (d[:, None] + d[None, :])
    virial = 1.0 + 2.0 * math.pi / 3.0 * n * float(np.sum(np.outer(x, x) * sig**3 * chi))
    xi = [math.pi / 6.0 * n * float(x @ d**k) for k in range(4)]
    g = 1.0 - xi[3]
    eos = 6.0 / (math.pi * n) * (xi[0] / g + 3.0 * xi[1] * xi[2] / g**2
                                 + (3.0 - xi[3]) * xi[2] ** 3 / g**3)  # fmt: skip
    assert virial == pytest.approx(eos, rel=1e-11)
    np.testing.assert_array_equal(chi, chi.T)


def test_contact_values_refuse_a_packing_fraction_out_of_range():
    mix = binary(2.0, 2.0)
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="packing_fraction"):
            mix.contact_values(bad)


def _enskog_closed_form(mix, phi):
    """Garzó & Dufty's ζ_i with σ_ij² χ_ij, written out here; the scaling state by bisection
    on T1/T2 (ζ_1 = ζ_2)."""
    chi = mix.contact_values(phi)
    m, x = mix.masses, mix.fractions
    a = next(iter(mix.laws.values())).constant_epsilon

    def zeta(u):
        out = np.zeros(2)
        for i in range(2):
            for j in range(2):
                mu_ji = m[j] / (m[i] + m[j])
                s = u[i] / m[i] + u[j] / m[j]
                br = 1.0 - 0.5 * mu_ji * (1.0 + a) * (1.0 + m[i] * u[j] / (m[j] * u[i]))
                out[i] += x[j] * mu_ji * mix.sigma(i, j) ** 2 * chi[i, j] * math.sqrt(s) * (
                    1.0 + a) * br  # fmt: skip
        return out

    def gap(r):  # r = T1/T2
        u = np.array([r, 1.0]) / (x[0] * r + x[1])
        z = zeta(u)
        return z[0] - z[1]

    lo, hi = 0.2, 5.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(lo) * gap(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("m, s, alpha", [(8.0, 2.0, 0.9), (2.0, 1.0, 0.8), (0.5, 3.0, 0.7)])
@pytest.mark.parametrize("phi", [0.0, 0.1, 0.3])
def test_the_enskog_scaling_state_against_the_closed_form(m, s, alpha, phi):
    mix = binary(m, s, 0.4, alpha)
    r = theory.temperature_ratios(mix, packing_fraction=phi)
    assert r[0] / r[1] == pytest.approx(_enskog_closed_form(mix, phi), rel=1e-9)
    assert float(mix.fractions @ r) == pytest.approx(1.0, rel=1e-12)


def test_equal_diameters_make_the_ratio_independent_of_density():
    # every χ_ij is the same: it scales every ζ_i alike
    mix = binary(8.0, 1.0, 0.5, 0.8)
    dilute = theory.temperature_ratios(mix)
    np.testing.assert_allclose(theory.temperature_ratios(mix, packing_fraction=0.3), dilute,
                               rtol=1e-10)  # fmt: skip
    # while unequal ones move it: big-big collisions gain weight, the big species cools more
    mix = binary(8.0, 2.0, 0.5, 0.8)
    r0 = theory.temperature_ratios(mix)
    r3 = theory.temperature_ratios(mix, packing_fraction=0.3)
    assert r3[0] / r3[1] < r0[0] / r0[1] - 0.01


def test_solve_at_a_packing_fraction_reaches_the_enskog_scaling_state():
    mix = binary(8.0, 2.0, 0.5, 0.8)
    sol = theory.solve(mix, [0.0, 400.0], packing_fraction=0.2)
    want = theory.temperature_ratios(mix, packing_fraction=0.2)
    assert sol.ratio(0, 1)[-1] == pytest.approx(want[0] / want[1], rel=1e-5)
