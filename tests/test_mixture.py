"""granulargas.mixture: species, pair laws (one, per pair, from materials), the reduced units,
bad input named, the dict form; and the contact of two materials."""

from __future__ import annotations

import math

import pytest

from granulargas import models
from granulargas.contact import Contact, Material
from granulargas.mixture import Mixture, Species

GLASS = Material(young=6.3e10, poisson=0.24, eta1=1.0e3, eta2=1.0e3, density=2500.0)
STEEL = Material(young=2.0e11, poisson=0.30, eta1=4.0e3, eta2=2.0e3, density=7800.0)


def binary(law=None, **kw):
    return Mixture([Species(2.0, 1.0, 0.5), Species(1.0, 2.0, 0.5)], law or models.Constant(0.9))


# -- species -----------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
@pytest.mark.parametrize("name", ["mass", "diameter"])
def test_species_refuses_a_bad_mass_or_diameter_naming_it(name, bad):
    kw = {"mass": 1.0, "diameter": 1.0, "fraction": 1.0, name: bad}
    with pytest.raises(ValueError, match=name):
        Species(**kw)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, math.nan])
def test_species_refuses_a_fraction_outside_0_1(bad):
    with pytest.raises(ValueError, match="fraction"):
        Species(1.0, 1.0, bad)


def test_species_refuses_a_material_that_is_not_one():
    with pytest.raises(ValueError, match="material"):
        Species(1.0, 1.0, 1.0, material="glass")


def test_fractions_must_sum_to_one_and_the_error_gives_the_sum():
    with pytest.raises(ValueError, match=r"fraction.*0\.9"):
        Mixture([Species(1, 1, 0.5), Species(1, 1, 0.4)], models.Constant(0.9))


def test_species_must_be_a_nonempty_sequence_of_species():
    with pytest.raises(ValueError, match="species"):
        Mixture([], models.Constant(0.9))
    with pytest.raises(ValueError, match=r"species\[1\]"):
        Mixture([Species(1, 1, 0.5), {"mass": 1}], models.Constant(0.9))


# -- units and pair accessors ----------------------------------------------------------------


def test_masses_are_in_units_of_the_mean_mass():
    mix = binary()
    assert mix.masses.tolist() == pytest.approx([4.0 / 3.0, 2.0 / 3.0], rel=1e-15)
    assert float(mix.fractions @ mix.masses) == pytest.approx(1.0, rel=1e-15)
    assert mix.reduced_mass(0, 1) == pytest.approx(mix.reduced_mass(1, 0)) == pytest.approx(4 / 9)
    assert mix.mass_ratio(0, 1) == pytest.approx(2.0 / 3.0)
    assert mix.mass_ratio(1, 0) == pytest.approx(1.0 / 3.0)
    assert mix.sigma(0, 1) == 1.5 and mix.sigma(1, 1) == 2.0


def test_one_species_is_the_monodisperse_gas_in_its_units():
    mix = Mixture([Species(3.0, 1.0, 1.0)], models.Constant(0.8))
    assert mix.masses.tolist() == [1.0]
    assert mix.reduced_mass(0, 0) == 0.5
    # τ_c(0) = 1/(4 √π n σ² (T0/m)^{1/2}) at n = 0.1
    assert mix.collision_time(0.1) == pytest.approx(1.0 / (4.0 * math.sqrt(math.pi) * 0.1))


def test_collision_time_is_the_total_collision_frequency():
    mix = binary()
    x, m = mix.fractions, mix.masses
    nu = 0.0
    for i in range(2):
        for j in range(2):
            mu = m[i] * m[j] / (m[i] + m[j])
            mean_g = math.sqrt(8.0 / (math.pi * mu))  # ⟨g⟩ of two Maxwellians at T0
            nu += x[i] * 0.2 * x[j] * math.pi * mix.sigma(i, j) ** 2 * mean_g
    assert mix.collision_time(0.2) == pytest.approx(1.0 / nu, rel=1e-14)


def test_unknown_species_index_is_named():
    mix = binary()
    with pytest.raises(ValueError, match=r"i = 2 is no species"):
        mix.law(2, 0)
    with pytest.raises(ValueError, match="j"):
        mix.sigma(0, 5)


# -- pair laws -----------------------------------------------------------------------------------


def test_one_law_serves_every_pair():
    law = models.Constant(0.7)
    mix = binary(law)
    assert mix.pairs == ((0, 0), (0, 1), (1, 1))
    assert all(mix.law(i, j) is law for i in range(2) for j in range(2))
    assert mix.constant


def test_a_pair_mapping_is_symmetric():
    laws = {
        (0, 0): models.Constant(0.9),
        (1, 0): models.Constant(0.8),
        (1, 1): models.Constant(0.7),
    }
    mix = Mixture([Species(1, 1, 0.3), Species(2, 1, 0.7)], laws)
    assert mix.law(0, 1) == mix.law(1, 0) == models.Constant(0.8)
    assert mix.law(1, 1) == models.Constant(0.7)


def test_a_missing_pair_law_is_named():
    with pytest.raises(ValueError, match=r"no law for the pair \(0, 1\)"):
        Mixture(
            [Species(1, 1, 0.5), Species(1, 1, 0.5)],
            {(0, 0): models.Constant(0.9), (1, 1): models.Constant(0.9)},
        )


def test_a_pair_given_twice_with_two_laws_is_refused():
    laws = {
        (0, 0): models.Constant(0.9),
        (0, 1): models.Constant(0.9),
        (1, 0): models.Constant(0.8),
        (1, 1): models.Constant(0.9),
    }
    with pytest.raises(ValueError, match="twice"):
        Mixture([Species(1, 1, 0.5), Species(1, 1, 0.5)], laws)


def test_a_pair_key_with_an_unknown_species_is_named():
    with pytest.raises(ValueError, match="2 is no species"):
        Mixture([Species(1, 1, 1.0)], {(0, 0): models.Constant(0.9), (0, 2): models.Constant(0.9)})


def test_a_law_that_is_not_one_is_refused():
    with pytest.raises(ValueError, match="restitution"):
        Mixture([Species(1, 1, 1.0)], 0.9)


def test_materials_are_needed_for_laws_from_materials():
    with pytest.raises(ValueError, match="material"):
        Mixture([Species(1, 1, 1.0)])
    glass = Species.of_material(GLASS, 1e-3, 1.0)
    with pytest.raises(ValueError, match="T0"):
        Mixture([glass])
    with pytest.raises(ValueError, match="T0 applies only"):
        Mixture([Species(1, 1, 1.0)], models.Constant(0.9), T0=1.0)


# -- laws from materials ----------------------------------------------------------------------


def test_one_material_species_gives_the_monodisperse_viscoelastic_law():
    d, T0 = 2e-3, 1e-9  # diameter [m], T0 [J]
    mix = Mixture([Species.of_material(GLASS, 1.0, 1.0)], T0=T0, length=d)
    mono = models.Viscoelastic.from_contact(Contact(GLASS, d / 2), T0)
    assert mix.law(0, 0).delta == pytest.approx(mono.delta, rel=1e-14)


def test_two_materials_give_each_pair_its_contact():
    d, T0 = 1e-3, 1e-9
    mix = Mixture(
        [Species.of_material(GLASS, 1.0, 0.5), Species.of_material(STEEL, 2.0, 0.5)],
        "materials",
        T0=T0,
        length=d,
    )
    c = mix.contact(0, 1)
    assert c.R_eff == pytest.approx((0.5e-3 * 1e-3) / 1.5e-3)
    m1 = math.pi / 6 * GLASS.density * d**3
    m2 = math.pi / 6 * STEEL.density * (2 * d) ** 3
    assert c.m_eff == pytest.approx(m1 * m2 / (m1 + m2))
    mean = 0.5 * (m1 + m2)
    delta = c.A * c.kappa**0.4 * (T0 / mean) ** 0.1
    assert mix.law(1, 0).delta == pytest.approx(delta, rel=1e-14)
    # the like pairs are the one-material contacts
    assert mix.contact(1, 1).one_material and mix.contact(1, 1).A == STEEL.A


def test_given_masses_must_match_the_materials():
    with pytest.raises(ValueError, match="mass of species 0"):
        Mixture(
            [Species(1.0, 1.0, 0.5, GLASS), Species(1.0, 1.0, 0.5, STEEL)], T0=1e-9, length=1e-3
        )


def test_contact_of_two_materials():
    c = Contact(GLASS, 1e-3, 2e-3, STEEL)
    d1 = (1 - GLASS.poisson**2) / GLASS.young
    d2 = (1 - STEEL.poisson**2) / STEEL.young
    assert c.effective_modulus == pytest.approx(1.0 / (d1 + d2))
    assert c.rho == pytest.approx(4.0 / 3.0 / (d1 + d2) * math.sqrt(c.R_eff))
    assert c.A == pytest.approx((d1 * GLASS.A + d2 * STEEL.A) / (d1 + d2))
    assert c.mass2 == pytest.approx(4 / 3 * math.pi * 8e-9 * STEEL.density)
    # one material, given twice or once: the same numbers, bit for bit
    same, once = Contact(GLASS, 1e-3, 2e-3, GLASS), Contact(GLASS, 1e-3, 2e-3)
    assert (same.rho, same.kappa, same.A) == (once.rho, once.kappa, once.A)
    # the general form reduces to the one-material one
    assert 4.0 / 3.0 * once.effective_modulus * math.sqrt(once.R_eff) == pytest.approx(once.rho)
    assert 1.5**2.5 * once.rho / once.m_eff == pytest.approx(once.kappa)
    with pytest.raises(ValueError, match="material2"):
        models.Viscoelastic.from_contact(Contact(GLASS, 1e-3, 1e-3, STEEL), 1e-9)


# -- dict form --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "mix",
    [
        binary(),
        binary(models.Viscoelastic(0.1)),
        Mixture(
            [Species(1, 1, 0.25, name="small"), Species(8, 2, 0.75, name="large")],
            {
                (0, 0): models.Constant(0.9),
                (0, 1): models.PowerLaw(v_c=0.5, exponent=0.2),
                (1, 1): models.Viscoelastic(0.05),
            },
        ),
        Mixture(
            [Species.of_material(GLASS, 1.0, 0.5), Species.of_material(STEEL, 2.0, 0.5)],
            T0=1e-9,
            length=1e-3,
        ),
    ],
    ids=["one-law", "viscoelastic", "pairs", "materials"],
)
def test_the_dict_form_round_trips(mix):
    back = Mixture.from_dict(mix.to_dict())
    assert back == mix
    assert back.to_dict() == mix.to_dict()
    assert all(back.law(i, j) == mix.law(i, j) for i, j in mix.pairs)


def test_from_dict_names_what_is_wrong():
    with pytest.raises(ValueError, match="colour"):
        Mixture.from_dict({"species": [{"mass": 1, "diameter": 1, "fraction": 1}], "colour": 1})
    with pytest.raises(ValueError, match="colour"):
        Species.from_dict({"mass": 1, "diameter": 1, "fraction": 1, "colour": 1})
    with pytest.raises(ValueError, match="species"):
        Mixture.from_dict({"restitution": {"epsilon": 0.9}})
