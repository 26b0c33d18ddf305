"""The restitution laws (granulargas.models): one protocol, one serialised form, each law's
formula checked by a route of its own, and bad parameters named."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import integrate

import granulargas as gg
from granulargas import models

LAWS = [
    gg.Constant(0.8),
    gg.Constant(1.0),
    gg.Viscoelastic(0.1),
    gg.Viscoelastic(0.05, method="series", end="overlap"),
    gg.Viscoelastic(0.3, method="pade"),
    gg.PowerLaw(0.1, 0.234),
    gg.PowerLaw(2.0, 0.0),
    gg.ElasticPlastic(0.5),
    gg.Tabulated([0.0, 0.5, 2.0, 8.0], [1.0, 0.9, 0.7, 0.6]),
    gg.Tabulated([0.1, 1.0], [0.95, 0.8], outside="refuse"),
    models.from_callable(lambda v: 1.0 / (1.0 + 0.1 * v), 1e-2, 10.0),
]


@dataclass(frozen=True)
class Linear(models.RestitutionLaw):
    """A user's own law, registered by its kind."""

    kind = "test_linear"
    slope: float

    def evaluate(self, v):
        return np.maximum(0.1, 1.0 - self.slope * v)

    def params(self):
        return {"slope": self.slope}


@pytest.mark.parametrize("law", [*LAWS, Linear(0.05)], ids=repr)
def test_every_law_comes_back_from_its_one_serialised_form(law):
    d = law.to_dict()
    assert d["restitution"] == law.kind
    back = models.from_dict(d)
    assert back == law and type(back) is type(law)
    # a sweep member also holds other keys: they are not the law's
    assert models.from_dict({**d, "n": 10, "seed": 3}) == law
    v = np.array([0.1, 0.3, 1.0]) if law.outside == "refuse" else np.array([0.0, 0.05, 3.0])
    eps = law(v)
    assert np.all((eps > 0.0) & (eps <= 1.0))


def test_the_short_forms_of_the_report_and_the_sweep():
    assert models.from_dict({"delta": 0.2}) == gg.Viscoelastic(0.2, "exact", "force")
    assert models.from_dict({"epsilon": 0.9, "n": 10, "method": "exact"}) == gg.Constant(0.9)
    d = gg.Viscoelastic(0.05, "series", "overlap").to_dict()
    del d["restitution"]
    assert models.from_dict(d) == gg.Viscoelastic(0.05, "series", "overlap")


def test_a_law_without_its_formula_cannot_be_built():
    class Unfinished(models.RestitutionLaw):
        def params(self):
            return {}

    with pytest.raises(TypeError, match=r"abstract method.*evaluate"):
        Unfinished()


def test_a_users_law_is_registered_and_a_taken_kind_refused():
    assert "test_linear" in models.kinds()
    with pytest.raises(ValueError, match="kind = 'power' is taken"):

        class Other(models.RestitutionLaw):
            kind = "power"


@pytest.mark.parametrize(
    ("d", "message"),
    [
        ({}, "exactly one of 'delta'"),
        ({"delta": 0.1, "epsilon": 0.9}, "exactly one of 'delta'"),
        ({"restitution": "hertz", "delta": 0.1}, "'hertz' is no known law; allowed: .*power"),
        ({"restitution": "constant"}, "'constant' takes epsilon; missing epsilon"),
        ({"restitution": "constant", "delta": 0.1}, "'constant' takes epsilon"),
        ({"restitution": "viscoelastic", "epsilon": 0.9}, "'viscoelastic' takes delta"),
        ({"restitution": "power", "v_c": 0.1}, "missing exponent"),
        ({"epsilon": 1.5}, "epsilon = 1.5 is out of range"),
        ({"delta": 0.1, "method": "table"}, "method"),
        ([0.9], "must be a dict"),
    ],
)
def test_bad_parameter_dicts_name_what_is_wrong(d, message):
    with pytest.raises(ValueError, match=message):
        models.from_dict(d)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: gg.Constant(0.0), r"epsilon = 0.0 is out of range; allowed: \(0.0, 1.0\]"),
        (lambda: gg.Constant(1.01), "epsilon = 1.01"),
        (lambda: gg.PowerLaw(0.1, -0.2), r"exponent = -0.2 is out of range; allowed: \[0.0"),
        (lambda: gg.PowerLaw(0.0, 0.2), "v_c = 0.0 is out of range"),
        (lambda: gg.PowerLaw(float("nan"), 0.2), "v_c = nan"),
        (lambda: gg.ElasticPlastic(-1.0), "v_y = -1.0"),
        (lambda: gg.Tabulated([], []), "at least two points"),
        (lambda: gg.Tabulated([1.0], [0.9]), "at least two points"),
        (lambda: gg.Tabulated([1.0, float("nan")], [0.9, 0.8]), "v = nan"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, float("nan")]), "epsilon = nan"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, 1.2]), r"epsilon = 1.2 at v = 2.0 .*\(0, 1\]"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, 0.0]), r"epsilon = 0.0 at v = 2.0"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, -0.1]), "epsilon = -0.1"),
        (lambda: gg.Tabulated([2.0, 1.0], [0.9, 0.8]), r"strictly increasing: v\[1\] = 1.0"),
        (lambda: gg.Tabulated([1.0, 1.0], [0.9, 0.8]), "strictly increasing"),
        (lambda: gg.Tabulated([-1.0, 1.0], [0.9, 0.8]), "v = -1.0"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, 0.8, 0.7]), "one value per speed"),
        (lambda: gg.Tabulated([1.0, 2.0], [0.9, 0.8], "extrapolate"), "outside"),
        (lambda: models.from_callable(lambda v: 1 / 0, 0.1, 1.0), "raised ZeroDivisionError"),
        (lambda: models.from_callable(lambda v: v * np.nan, 0.1, 1.0), "epsilon = nan at v"),
        (lambda: models.from_callable(lambda v: 1 + v, 0.1, 1.0), r"epsilon = 1.1 at v = 0.1"),
        (lambda: models.from_callable(lambda v: v[:1], 0.1, 1.0), "one ε per speed"),
        (lambda: models.from_callable(0.9), "must be callable"),
        (lambda: models.from_callable(np.exp, 1.0, 0.5), "v_max = 0.5"),
    ],
)
def test_bad_laws_are_refused_when_built_naming_the_parameter(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_the_power_law_and_its_physical_units():
    law = gg.PowerLaw(0.1, 0.234)
    v = np.array([0.0, 0.05, 0.1, 0.2, 10.0])
    assert law(v).tolist() == [1.0, 1.0, 1.0, 2.0**-0.234, 100.0**-0.234]
    assert law.breakpoints == (0.1,) and law.constant_epsilon is None
    assert gg.PowerLaw(0.1, 0.0).constant_epsilon == 1.0
    # ice (v_c = 0.0077 cm/s) for cm-sized grains of 4 g at T0 = m (1 mm/s)²: v_c = 0.077
    grain = 4e-3
    ice = gg.PowerLaw.from_physical(7.7e-5, 0.234, T0=grain * 1e-3**2, mass=grain)
    assert ice.v_c == pytest.approx(0.077, rel=1e-12)


def test_thornton_elastic_plastic_law():
    law = gg.ElasticPlastic(0.5)
    v_y = 0.5
    # continuous at the yield velocity, elastic below
    assert law(np.array([0.0, 0.25, v_y])).tolist() == [1.0, 1.0, 1.0]
    assert law(v_y * (1 + 1e-12)) == pytest.approx(1.0, abs=1e-5)
    # and falling off as v^(-1/4): the local slope of ln ε against ln v tends to −1/4, and the
    # prefactor to (6√3/5)^(1/2) (5/24)^(1/8), the limit of Thornton's formula for x → 0
    v = v_y * np.array([1e6, 2e6])
    eps = law(v)
    assert math.log(eps[1] / eps[0]) / math.log(2.0) == pytest.approx(-0.25, abs=1e-5)
    limit = math.sqrt(6 * math.sqrt(3) / 5) * (5 / 24) ** 0.125 * (v_y / v[0]) ** 0.25
    assert eps[0] == pytest.approx(limit, rel=1e-5)
    # monotone decreasing above v_y
    grid = np.geomspace(v_y, 1e3 * v_y, 500)
    assert np.all(np.diff(law(grid)) <= 0.0)


def test_the_yield_velocity_from_an_energy_balance_of_the_hertz_contact():
    # independent route: compress a Hertz contact of two identical spheres until the peak
    # pressure reaches p_y; the work done (quadrature of the force) equals (1/2) m* v_y²
    p_y, E, nu, rho, R = 2.0e8, 7.0e10, 0.3, 2700.0, 5e-3
    e_star = E / (2 * (1 - nu**2))
    r_star = R / 2
    m_star = (4 / 3) * math.pi * R**3 * rho / 2
    delta_y = r_star * (math.pi * p_y / (2 * e_star)) ** 2
    a = math.sqrt(r_star * delta_y)
    force = (4 / 3) * e_star * math.sqrt(r_star) * delta_y**1.5
    assert 3 * force / (2 * math.pi * a**2) == pytest.approx(p_y, rel=1e-12)  # Hertz p0
    work, _ = integrate.quad(
        lambda d: (4 / 3) * e_star * math.sqrt(r_star) * d**1.5, 0, delta_y, epsabs=0
    )
    v_y = math.sqrt(2 * work / m_star)
    assert gg.ElasticPlastic.yield_velocity(p_y, E, nu, rho) == pytest.approx(v_y, rel=1e-10)
    m = 2 * m_star
    law = gg.ElasticPlastic.from_material(p_y, E, nu, rho, T0=m * 0.01, mass=m)
    assert law.v_y == pytest.approx(v_y / 0.1, rel=1e-10)


def test_the_monotone_cubic_of_a_table():
    v = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 8.0])
    eps = np.array([1.0, 0.99, 0.9, 0.9, 0.7, 0.65])
    law = gg.Tabulated(v, eps)
    assert np.array_equal(law(v), eps)  # through the points
    fine = np.linspace(0, 8, 4001)
    e = law(fine)
    assert np.all(np.diff(e) <= 1e-15)  # monotone where the data are
    flat = (fine >= 1.0) & (fine <= 2.0)
    assert np.all(e[flat] == 0.9)  # no overshoot on a flat stretch
    # outside: held, or refused naming the speed
    assert law(np.array([100.0])).tolist() == [0.65]
    refuse = gg.Tabulated(v[1:], eps[1:], outside="refuse")
    with pytest.raises(ValueError, match=r"v_imp = 9.0 is beyond the table; allowed: \[0, 8.0\]"):
        refuse(np.array([1.0, 9.0]))
    # slower impacts than the first point are held, also by a refusing table
    assert refuse(np.array([0.0, 0.1])).tolist() == [0.99, 0.99]
    assert law.breakpoints == tuple(v[1:]) and law.constant_epsilon is None
    assert gg.Tabulated([1, 2], [0.7, 0.7]).constant_epsilon == 0.7


def test_a_table_from_a_csv_file(tmp_path):
    path = tmp_path / "drop.csv"
    path.write_text("# drop tests\nepsilon,v\n0.95,0.1\n0.8,1.0\n0.7,3.0\n")
    law = gg.Tabulated.from_csv(path)
    assert law.v == (0.1, 1.0, 3.0) and law.epsilon == (0.95, 0.8, 0.7)
    plain = tmp_path / "plain.csv"
    plain.write_text("0.1, 0.95\n1.0, 0.8\n")
    assert gg.Tabulated.from_csv(plain, outside="refuse").outside == "refuse"
    bad = tmp_path / "bad.csv"
    bad.write_text("v,epsilon\n0.1,0.9\n0.2\n")
    with pytest.raises(ValueError, match="two numbers"):
        gg.Tabulated.from_csv(bad)
    with pytest.raises(ValueError, match="no file"):
        gg.Tabulated.from_csv(tmp_path / "none.csv")
    # physical units: m/s over (T0/m)^(1/2)
    phys = gg.Tabulated.from_physical([0.01, 0.1], [0.9, 0.8], T0=4e-4, mass=1.0)
    assert phys.v == pytest.approx((0.5, 5.0), rel=1e-14)


def test_a_function_becomes_a_table_with_its_interpolation_error():
    def f(v):
        return 1.0 / (1.0 + 0.2 * np.sqrt(v))

    law = models.from_callable(f, 1e-3, 1e2, points_per_octave=16)
    probe = np.geomspace(1e-3, 1e2, 7777)
    err = float(np.max(np.abs(law(probe) - f(probe))))
    # the recorded midpoint error is the error's size (within a factor of a few, not 0)
    assert 0.0 < err <= 2.0 * law.interpolation_error
    assert law.interpolation_error < 1e-5
    finer = models.from_callable(f, 1e-3, 1e2, points_per_octave=64)
    assert finer.interpolation_error < law.interpolation_error / 20  # converges (h³)


def test_anything_else_is_refused_by_name():
    with pytest.raises(ValueError, match="restitution must be a restitution law"):
        models.check_law("restitution", 0.9)
