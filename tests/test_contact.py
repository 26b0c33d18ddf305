"""Materials and contacts in SI; the dimensional argument; the inverse problem."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import granulargas as gg
from granulargas import contact as C
from granulargas import restitution as R

STEEL_LIKE = dict(young=2e11, poisson=0.29, eta1=2e2, eta2=1e2, density=7.8e3)
RUBBER_LIKE = dict(young=1e7, poisson=0.45, eta1=5e2, eta2=1e3, density=1.1e3)


def test_contact_quantities_from_definitions():
    m = gg.Material(**RUBBER_LIKE)
    c = gg.Contact(m, 0.01, 0.02)
    assert c.R_eff == pytest.approx(0.01 * 0.02 / 0.03)
    m1, m2 = 4 / 3 * math.pi * 1e-6 * 1.1e3, 4 / 3 * math.pi * 8e-6 * 1.1e3
    assert c.m_eff == pytest.approx(m1 * m2 / (m1 + m2))
    assert c.rho == pytest.approx(2 * 1e7 * math.sqrt(c.R_eff) / (3 * (1 - 0.45**2)))
    # κ = (3/2)^{5/2} ρ / m_eff, the relation used in the dimensionless form
    assert c.kappa == pytest.approx(1.5**2.5 * c.rho / c.m_eff, rel=1e-14)
    a = (
        (3 * 1e3 - 5e2) ** 2
        / (3 * (3 * 1e3 + 2 * 5e2))
        * (1 - 0.45**2)
        * (1 - 0.9)
        / (1e7 * 0.45**2)
    )
    assert c.A == pytest.approx(a, rel=1e-14)
    assert gg.Material(1e7, 0.3, 0.0, 0.0, 1e3).A == 0.0
    assert gg.Contact(m, 0.01).radius2 == 0.01


@pytest.mark.parametrize("mat", [STEEL_LIKE, RUBBER_LIKE])
@pytest.mark.parametrize("v", [1e-3, 0.1, 1.0, 30.0])
@pytest.mark.parametrize("end", ["force", "overlap"])
def test_scaling_by_direct_si_integration(mat, v, end):
    # Independent route: scipy integrates m_eff ξ'' = −ρ(ξ^{3/2} + (3/2) A ξ' ξ^{1/2}) in SI,
    # without any rescaling; the core integrates the dimensionless form at β = A κ^{2/5} v^{1/5}.
    con = gg.Contact(gg.Material(**mat), 0.005, 0.003)
    direct = con.hertz_law().epsilon(v, end=end)
    assert direct == pytest.approx(con.epsilon(v, end=end), abs=2e-9)


def test_duration_and_compression_in_si():
    con = gg.Contact(gg.Material(**RUBBER_LIKE), 0.01)
    v = 0.7
    # elastic Hertz: ξ_max = (5 m_eff v² / (4 ρ))^{2/5}
    el = gg.Contact(gg.Material(1e7, 0.45, 0.0, 0.0, 1.1e3), 0.01)
    assert el.max_compression(v) == pytest.approx((5 * el.m_eff * v**2 / (4 * el.rho)) ** 0.4)
    assert 0 < con.max_compression(v) < el.max_compression(v)
    assert 0 < con.duration(v) < el.duration(v) * 1.5


def test_exponents_of_the_dimensional_argument():
    assert C.scaling_exponent(1.5, 1.0, 0.5) == pytest.approx(0.2)
    assert C.scaling_exponent(1.0, 1.0, 0.0) == 0.0
    assert C.scaling_exponent(1.5, 1.0, 0.25) == 0.0


# Exponents of physical contact laws; β >= 1 keeps the damping from arresting the spheres.
laws = st.tuples(st.floats(1.0, 2.5), st.floats(1.0, 2.0), st.floats(0.0, 1.0))


@settings(max_examples=25)
@given(laws, st.floats(0.1, 10.0), st.floats(0.3, 3.0))
def test_epsilon_depends_only_on_the_group(law, v, factor):
    a, b, g = law
    one = C.PowerLawContact(a, b, g, k=1.0, c=0.1, mass=1.0)
    # another law with other k, m and velocity but the same group Π
    k2, m2, v2 = 2.5, 0.4, v * factor
    p = (g - a) / (1 + a)
    c2 = one.dimensionless_group(v) * k2 / ((m2 / k2) ** p * v2**one.exponent)
    two = C.PowerLawContact(a, b, g, k=k2, c=c2, mass=m2)
    assert two.dimensionless_group(v2) == pytest.approx(one.dimensionless_group(v), rel=1e-12)
    assert two.epsilon(v2) == pytest.approx(one.epsilon(v), abs=1e-7)


@pytest.mark.parametrize("law", [(1.0, 1.0, 0.0), (1.5, 1.0, 0.25), (2.0, 1.0, 0.5)])
def test_constant_epsilon_when_exponent_vanishes(law):
    lw = C.PowerLawContact(*law, k=1.0, c=0.3, mass=1.0)
    assert lw.exponent == pytest.approx(0.0, abs=1e-15)
    eps = [lw.epsilon(v) for v in (1e-2, 1.0, 1e2)]
    assert max(eps) - min(eps) < 1e-8
    assert eps[0] < 0.99  # dissipative, yet velocity independent


def test_viscoelastic_epsilon_varies_as_v_to_one_fifth():
    lw = C.PowerLawContact(1.5, 1.0, 0.5, k=1.0, c=0.05, mass=1.0)
    # k = ρ, c = (3/2) ρ A, m = m_eff and κ = (3/2)^{5/2} k/m give β = (c/k)(m/k)^{-2/5} v^{1/5},
    # which is Π: a 32-fold change of v is a 2-fold change of β
    for v in (1.0, 32.0, 1024.0):
        beta = lw.c / lw.k * (lw.mass / lw.k) ** (-0.4) * v**0.2
        assert lw.dimensionless_group(v) == pytest.approx(beta, rel=1e-14)
        assert lw.epsilon(v) == pytest.approx(R.epsilon(beta, end="overlap"), abs=1e-8)


def test_linear_dashpot_closed_form():
    # m ξ'' = −k ξ − c ξ': ε = exp(−π ζ / sqrt(1 − ζ²)), ζ = c / (2 sqrt(k m))
    lw = C.PowerLawContact(1.0, 1.0, 0.0, k=4.0, c=0.8, mass=1.0)
    zeta = 0.8 / (2 * math.sqrt(4.0))
    assert lw.epsilon(3.0) == pytest.approx(
        math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), abs=1e-9
    )


def test_from_contact_reduced_units():
    con = gg.Contact(gg.Material(**RUBBER_LIKE), 0.01)
    t0 = 3e-5  # J
    model = gg.Viscoelastic.from_contact(con, t0)
    m = con.mass1
    assert model.delta == pytest.approx(con.A * con.kappa**0.4 * (t0 / m) ** 0.1)
    # a reduced velocity u corresponds to u (T0/m)^{1/2} m/s
    for u in (0.1, 1.0, 3.0):
        assert model(u) == pytest.approx(con.epsilon(u * math.sqrt(t0 / m)), abs=1e-12)
    with pytest.raises(ValueError, match="radius"):
        gg.Viscoelastic.from_contact(gg.Contact(gg.Material(**RUBBER_LIKE), 0.01, 0.02), t0)


def test_fit_recovers_A_from_noisy_data():
    con = gg.Contact(gg.Material(**RUBBER_LIKE), 0.01)
    rng = np.random.default_rng(7)
    v = np.logspace(-2, 1, 25)
    sigma = 2e-3
    eps = con.epsilon(v) + sigma * rng.standard_normal(v.size)
    fit = con.fit_A(v, eps)
    assert abs(fit.A - con.A) < 4 * fit.stderr
    assert fit.stderr < 0.05 * con.A
    assert fit.rms_residual == pytest.approx(sigma, rel=0.5)
    # one ε at a reference velocity is inverted exactly
    one = con.fit_A([0.5], [con.epsilon(0.5)])
    assert one.A == pytest.approx(con.A, rel=1e-11) and math.isnan(one.stderr)


@pytest.mark.parametrize("end", ["force", "overlap"])
@pytest.mark.parametrize("v", [0.01, 1.0, 20.0])
def test_duration_against_direct_si_integration(end, v):
    con = gg.Contact(gg.Material(**RUBBER_LIKE), 0.01)
    direct = con.hertz_law().collide(v, end=end)
    assert con.duration(v, end=end) == pytest.approx(direct["duration"], rel=1e-8)
    assert con.max_compression(v, end=end) == pytest.approx(direct["max_compression"], rel=1e-8)
