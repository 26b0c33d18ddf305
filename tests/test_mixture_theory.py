"""granulargas.theory.mixture: the Maxwellian cooling rates of a mixture checked by other
routes (Monte Carlo over velocity pairs, Garzó & Dufty's closed form solved here by brentq,
the monodisperse kinetics, the energy balance), the scaling state, the tracer limit, T_i(t)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from granulargas import models
from granulargas.mixture import Mixture, Species
from granulargas.theory import kinetics, law_integrals, law_moments
from granulargas.theory import mixture as tm

VISCO = {
    (0, 0): models.Viscoelastic(0.1),
    (0, 1): models.Viscoelastic(0.2),
    (1, 1): models.Viscoelastic(0.3),
}

UNLIKE = {(0, 0): models.Constant(0.9), (0, 1): models.Constant(0.6), (1, 1): models.Constant(0.8)}


def uneven(restitution) -> Mixture:
    """Unequal masses (3:1), diameters (1:2) and fractions."""
    return Mixture([Species(3.0, 1.0, 0.3), Species(1.0, 2.0, 0.7)], restitution)


# -- one species: the monodisperse theory ------------------------------------------------------


@pytest.mark.parametrize("law", [models.Constant(0.8), models.Viscoelastic(0.2)], ids=str)
@pytest.mark.parametrize("u", [1.0, 0.3, 1e-3])
def test_one_species_cools_as_the_monodisperse_maxwellian(law, u):
    mix = Mixture([Species(2.5, 0.7, 1.0)], law)
    mu2 = law_moments.maxwell_mu2(law)(u)
    want = 2.0 / 3.0 / math.sqrt(8.0 * math.pi) * math.sqrt(u) * mu2
    assert tm.cooling_rates(mix, [u])[0] == pytest.approx(want, rel=1e-12)


def test_one_species_constant_is_haff_and_the_time_unit_matches():
    mix = Mixture([Species(1.0, 1.0, 1.0)], models.Constant(0.8))
    assert tm.cooling_rates(mix, [1.0])[0] == pytest.approx((1 - 0.64) / 3, rel=1e-14)
    t = np.array([0.0, 1.0, 10.0, 1e3])
    sol = tm.solve(mix, t)
    haff = (1.0 + (1 - 0.64) / 6 * t) ** -2
    assert sol.u_species[:, 0] == pytest.approx(haff, rel=1e-8)


def test_one_species_viscoelastic_follows_the_kinetics_estimate():
    law = models.Viscoelastic(0.2)
    t = np.geomspace(0.1, 1e5, 12)
    sol = tm.solve(Mixture([Species(1.0, 1.0, 1.0)], law), t)
    assert sol.u == pytest.approx(kinetics.estimate(law, t).u, rel=1e-6)


# -- Monte Carlo over velocity pairs --------------------------------------------------------------


def monte_carlo(mix: Mixture, u, i: int, j: int, n: int, rng) -> tuple[float, float]:
    """ζ_ij by sampling: v_i, v_j Maxwellian at u_i/m_i, u_j/m_j, n̂ uniform; the energy change
    of i weighted by the rate Θ(g_n) g_n σ_ij² 4π; (mean, standard error)."""
    m = mix.masses
    vi = rng.normal(0.0, math.sqrt(u[i] / m[i]), (n, 3))
    vj = rng.normal(0.0, math.sqrt(u[j] / m[j]), (n, 3))
    e = rng.normal(size=(n, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    gn = np.einsum("ij,ij->i", vi - vj, e)
    share = m[j] / (m[i] + m[j])
    approach = np.maximum(gn, 0.0)
    eps = mix.law(i, j)(approach)
    change = m[i] * (
        -share * (1 + eps) * approach * np.einsum("ij,ij->i", vi, e)
        + 0.5 * share**2 * (1 + eps) ** 2 * approach**2
    )
    sample = approach * change * 4.0 * math.pi * mix.sigma(i, j) ** 2
    scale = -2.0 / (3.0 * u[i]) * mix.fractions[j] / mix.frequency_factor()
    return scale * sample.mean(), abs(scale) * sample.std() / math.sqrt(n)


@pytest.mark.parametrize(
    "restitution", [models.Constant(0.7), VISCO], ids=["constant", "viscoelastic"]
)
def test_pair_rates_agree_with_monte_carlo(restitution):
    mix = uneven(restitution)
    u = np.array([1.3, 0.7])
    rates = tm.pair_rates(mix, u).total
    rng = np.random.default_rng(12345)
    for i in range(2):
        for j in range(2):
            mean, err = monte_carlo(mix, u, i, j, 1_000_000, rng)
            assert abs(mean - rates[i, j]) < 5.0 * err, (i, j, mean, err, rates[i, j])
            assert err < 0.015 * np.abs(rates).max()  # a test with teeth


# -- Garzó & Dufty's closed form, solved here -----------------------------------------------------


def gd_zeta(m, sigma, x, alpha, T):
    """ζ_i of Garzó & Dufty (1999), constant α_ij, in any units (up to a common factor)."""
    n = len(m)
    out = []
    for i in range(n):
        z = 0.0
        for j in range(n):
            mu_ji = m[j] / (m[i] + m[j])
            s_ij = 0.5 * (sigma[i] + sigma[j])
            a = alpha[i][j]
            z += (
                x[j] * mu_ji * s_ij**2 * math.sqrt(2 * T[i] / m[i] + 2 * T[j] / m[j]) * (1 + a)
                * (1 - 0.5 * mu_ji * (1 + a) * (1 + m[i] * T[j] / (m[j] * T[i])))
            )  # fmt: skip
        out.append(z)
    return out


def gd_ratio(m, sigma, x, alpha) -> float:
    def gap(log_r):
        z1, z2 = gd_zeta(m, sigma, x, alpha, [math.exp(log_r), 1.0])
        return z1 - z2

    return math.exp(brentq(gap, -5.0, 5.0, xtol=1e-15, rtol=1e-15))


CASES = [(mr, sr, a) for mr in (2, 8) for sr in (1, 2) for a in (0.9, 0.8)]


@pytest.mark.parametrize("mass_ratio, size_ratio, alpha", CASES)
def test_scaling_ratio_against_garzo_dufty_by_brentq(mass_ratio, size_ratio, alpha):
    mix = Mixture(
        [Species(mass_ratio, size_ratio, 0.5), Species(1.0, 1.0, 0.5)], models.Constant(alpha)
    )
    r = tm.temperature_ratios(mix)
    assert float(mix.fractions @ r) == pytest.approx(1.0, rel=1e-14)
    want = gd_ratio([mass_ratio, 1.0], [size_ratio, 1.0], [0.5, 0.5], [[alpha] * 2] * 2)
    assert r[0] / r[1] == pytest.approx(want, rel=1e-10)
    z = tm.cooling_rates(mix, r)
    assert z[0] == pytest.approx(z[1], rel=1e-11)


def test_closed_form_is_the_constant_case_of_the_integrals():
    laws = UNLIKE
    mix = uneven(laws)
    u = [1.3, 0.7]
    assert tm.garzo_dufty(mix, u) == pytest.approx(tm.cooling_rates(mix, u), rel=1e-13)
    with pytest.raises(ValueError, match="solve"):
        tm.garzo_dufty(uneven(VISCO), u)


def test_pair_laws_per_pair_against_garzo_dufty():
    laws = UNLIKE
    mix = uneven(laws)
    r = tm.temperature_ratios(mix)
    want = gd_ratio([3.0, 1.0], [1.0, 2.0], [0.3, 0.7], [[0.9, 0.6], [0.6, 0.8]])
    assert r[0] / r[1] == pytest.approx(want, rel=1e-10)


def test_equal_species_with_one_law_have_equal_temperatures():
    mix = Mixture([Species(1.0, 1.0, 0.4), Species(1.0, 1.0, 0.6)], models.Constant(0.7))
    assert tm.temperature_ratios(mix) == pytest.approx([1.0, 1.0], abs=1e-12)


def test_three_species():
    mix = Mixture(
        [Species(1.0, 1.0, 0.2), Species(2.0, 1.2, 0.3), Species(4.0, 1.5, 0.5)],
        models.Constant(0.8),
    )
    r = tm.temperature_ratios(mix)
    z = tm.cooling_rates(mix, r)
    assert np.ptp(z) < 1e-11 * z.mean()
    assert r[0] < r[1] < r[2]  # the heavier, the hotter


def test_kinetics_exposes_temperature_ratios():
    assert kinetics.temperature_ratios is tm.temperature_ratios


def test_a_velocity_dependent_law_has_no_fixed_ratios():
    with pytest.raises(ValueError, match=r"\(0, 0\).*evolve.*solve"):
        tm.temperature_ratios(uneven(VISCO))


# -- the tracer limit ----------------------------------------------------------------------------


@pytest.mark.parametrize("mass_ratio, size_ratio, alpha", [(8, 1, 0.8), (2, 2, 0.9)])
def test_small_fractions_converge_to_the_tracer_limit(mass_ratio, size_ratio, alpha):
    def mix(x1):
        return Mixture(
            [Species(mass_ratio, size_ratio, x1), Species(1.0, 1.0, 1.0 - x1)],
            models.Constant(alpha),
        )

    tracer = tm.tracer_ratios(mix(0.5))
    assert tracer[1] == pytest.approx(1.0, rel=1e-14)  # the host is the mixture
    gaps = []
    for x1 in (1e-2, 1e-4, 1e-6):
        r = tm.temperature_ratios(mix(x1))
        gaps.append(abs(r[0] / r[1] - tracer[0]))
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 1e-5 * tracer[0]
    # and against Garzó & Dufty at x1 = 0
    want = gd_ratio([mass_ratio, 1.0], [size_ratio, 1.0], [0.0, 1.0], [[alpha] * 2] * 2)
    assert tracer[0] == pytest.approx(want, rel=1e-10)


def test_tracer_errors():
    with pytest.raises(ValueError, match="one species"):
        tm.tracer_ratios(Mixture([Species(1, 1, 1.0)], models.Constant(0.9)))
    with pytest.raises(ValueError, match="tracer = 2"):
        tm.tracer_ratios(uneven(models.Constant(0.9)), tracer=2)


# -- energy ------------------------------------------------------------------------------------


def test_elastic_mixture_conserves_energy_and_exchanges_it():
    mix = uneven(models.Constant(1.0))
    u = np.array([1.3, 0.7])
    z = tm.cooling_rates(mix, u)
    assert abs(float(mix.fractions @ (u * z))) < 1e-15
    assert z[0] > 0.0 > z[1]  # the hot species gives, the cold one takes


@pytest.mark.parametrize("restitution", [models.Constant(0.7), VISCO], ids=["const", "visco"])
def test_the_exchange_cancels_and_the_loss_is_the_pairs(restitution):
    mix = uneven(restitution)
    u = np.array([1.3, 0.7])
    x, m = mix.fractions, mix.masses
    rates = tm.pair_rates(mix, u)
    ex = x[:, None] * u[:, None] * rates.exchange
    assert abs(ex[0, 1] + ex[1, 0]) < 1e-15 and ex[0, 0] == ex[1, 1] == 0.0
    # the loss of every collision, μ (1 − ε²) g_n²/2, over the pairs (the quadrature of
    # law_integrals directly, not the tables)
    loss = 0.0
    for i in range(2):
        for j in range(2):
            s = u[i] / m[i] + u[j] / m[j]
            ints = law_integrals.integrals(mix.law(i, j), [(0, 2), (2, 2)], v0=math.sqrt(s))
            mu = m[i] * m[j] / (m[i] + m[j])
            loss += (
                0.5 * x[i] * x[j] * mix.sigma(i, j) ** 2 * math.sqrt(8 * math.pi)
                * 0.5 * mu * s**1.5 * (ints[(0, 2)] - ints[(2, 2)])
            )  # fmt: skip
    total = float(x @ (u * rates.zeta))
    assert total == pytest.approx(2.0 / 3.0 * loss / mix.frequency_factor(), rel=1e-12)


# -- T_i(t) ----------------------------------------------------------------------------------------


def test_constant_laws_relax_to_the_scaling_ratio():
    mix = Mixture([Species(8.0, 1.0, 0.5), Species(1.0, 1.0, 0.5)], models.Constant(0.8))
    sol = tm.solve(mix, [0.0, 1e3, 1e5])
    r = tm.temperature_ratios(mix)
    assert sol.ratio(0, 1)[0] == 1.0
    assert sol.ratio(0, 1)[-1] == pytest.approx(r[0] / r[1], rel=1e-6)


def test_viscoelastic_ratios_evolve():
    mix = uneven(VISCO)
    t = np.geomspace(1e-2, 1e6, 40)
    sol = tm.solve(mix, t)
    ratio = sol.ratio(0, 1)
    assert sol.u_species.shape == (40, 2)
    assert np.all(np.diff(sol.u) < 0)
    assert np.ptp(ratio) > 0.01  # not a fixed ratio
    # the ratio relaxes back towards 1 as the gas cools and the collisions turn elastic
    peak = int(np.argmax(np.abs(ratio - 1.0)))
    assert 0 < peak < t.size - 1 and abs(ratio[-1] - 1.0) < abs(ratio[peak] - 1.0)
    ds = sol.to_dataset()
    assert ds["u_species"].dims == ("t", "species")
    assert Mixture.from_dict(__import__("json").loads(ds.attrs["mixture"])) == mix


def test_unequal_initial_temperatures():
    mix = uneven(models.Constant(1.0))
    sol = tm.solve(mix, [0.0, 100.0], u0=[1.0 / 0.3 - 0.7 / 0.3 * 0.5, 0.5])
    assert sol.u == pytest.approx([1.0, 1.0], rel=1e-9)  # elastic: T conserved
    assert sol.ratio(0, 1)[-1] == pytest.approx(1.0, rel=1e-6)  # and equipartition


def test_bad_input_is_named():
    mix = uneven(models.Constant(0.9))
    with pytest.raises(ValueError, match="T must hold one temperature per species"):
        tm.cooling_rates(mix, [1.0])
    with pytest.raises(ValueError, match="T"):
        tm.cooling_rates(mix, [1.0, -1.0])
    with pytest.raises(ValueError, match="u0"):
        tm.solve(mix, [0.0, 1.0], u0=[2.0, 2.0])
    with pytest.raises(ValueError, match="increasing"):
        tm.solve(mix, [1.0, 0.5])
    with pytest.raises(ValueError, match="mixture"):
        tm.cooling_rates(models.Constant(0.9), [1.0])
    with pytest.raises(ValueError, match="i = 3"):
        tm.solve(mix, [0.0, 1.0]).ratio(3, 0)


def test_the_docs_table_is_the_theory():
    """docs/mixtures.md's table of T1/T2 (x1 = 1/2 and x1 → 0) is what the theory gives."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "mixtures.md").read_text()
    rows = [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.startswith("| ") and line[2].isdigit()
    ]
    assert len(rows) == 4
    for row in rows:
        mr, sr = float(row[0]), float(row[1])
        for k, alpha in enumerate((0.9, 0.8)):
            mix = Mixture([Species(mr, sr, 0.5), Species(1.0, 1.0, 0.5)], models.Constant(alpha))
            r = tm.temperature_ratios(mix)
            assert row[2 + 2 * k] == f"{r[0] / r[1]:.4f}", (row, alpha)
            assert row[3 + 2 * k] == f"{tm.tracer_ratios(mix)[0]:.4f}", (row, alpha)
