"""Bad input raises ValueError naming the parameter and the allowed range; no Rust panic
reaches Python."""

import math

import numpy as np
import pytest

import granulargas as gg
from granulargas import _core
from granulargas import restitution as R

GOOD = dict(young=1e7, poisson=0.3, eta1=1.0, eta2=1.0, density=1e3)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("young", 0.0, r"young.*\(0"),
        ("young", -1.0, "young"),
        ("young", math.nan, "young"),
        ("poisson", 0.5, r"poisson.*0\.5"),
        ("poisson", -1.0, r"poisson.*-1"),
        ("poisson", 0.0, "poisson"),
        ("poisson", math.nan, "poisson"),
        ("eta1", -1e-3, "eta1"),
        ("eta2", -1e-3, "eta2"),
        ("eta2", math.inf, "eta2"),
        ("density", 0.0, "density"),
        ("young", "abc", "young"),
    ],
)
def test_material_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        gg.Material(**{**GOOD, field: value})


@pytest.mark.parametrize("r", [0.0, -1.0, math.nan])
def test_radius_validation(r):
    with pytest.raises(ValueError, match="radius1"):
        gg.Contact(gg.Material(**GOOD), r)
    with pytest.raises(ValueError, match="radius2"):
        gg.Contact(gg.Material(**GOOD), 0.01, r)


def test_velocity_and_beta_validation():
    con = gg.Contact(gg.Material(**GOOD), 0.01)
    for bad in (-1.0, math.nan, [0.1, -0.1], [[0.1, math.inf]]):
        with pytest.raises(ValueError, match="v_imp"):
            con.epsilon(bad)
        with pytest.raises(ValueError, match="beta"):
            R.epsilon(bad)
    with pytest.raises(ValueError, match="method"):
        R.epsilon(0.1, method="exakt")
    with pytest.raises(ValueError, match="end"):
        R.epsilon(0.1, end="both")
    with pytest.raises(ValueError, match="beta"):
        R.epsilon("x")


def test_model_validation():
    for bad in (0.0, 1.5, -0.1, math.nan):
        with pytest.raises(ValueError, match=r"epsilon.*\(0"):
            gg.Constant(bad)
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="delta"):
            gg.Viscoelastic(bad)
    with pytest.raises(ValueError, match="method"):
        gg.Viscoelastic(0.1, method="table")
    with pytest.raises(ValueError, match="v_imp"):
        gg.Viscoelastic(0.1)(-1.0)


def test_fit_shapes():
    with pytest.raises(ValueError, match="equal length"):
        R.fit_dissipation([0.1, 0.2], [0.9], kappa=1e8)
    with pytest.raises(ValueError, match="1-D"):
        R.fit_dissipation(np.ones((2, 2)), np.ones((2, 2)) * 0.9, kappa=1e8)
    with pytest.raises(ValueError, match="kappa"):
        R.fit_dissipation([0.1], [0.9], kappa=-1.0)
    with pytest.raises(ValueError, match="epsilon"):
        R.fit_dissipation([0.1], [1.2], kappa=1e8)
    with pytest.raises(ValueError, match="v_imp"):
        R.fit_dissipation([0.0], [0.9], kappa=1e8)


def test_core_refuses_without_panicking():
    # The compiled core validates too: a bad value is a ValueError, not a PanicException.
    cases = [
        lambda: _core.epsilon(np.array([math.nan]), "exact", "force"),
        lambda: _core.epsilon(np.array([-1.0]), "table", "force"),
        lambda: _core.epsilon(np.array([math.inf]), "series", "force"),
        lambda: _core.epsilon(np.array([0.1]), "nope", "force"),
        lambda: _core.epsilon(np.array([0.1]), "exact", "nope"),
        lambda: _core.collision(-1.0, "force"),
        lambda: _core.Law.constant(2.0),
        lambda: _core.Law.viscoelastic(-0.1),
        lambda: _core.Law.viscoelastic(0.1, "other"),
        lambda: _core.model_epsilon(_core.Law.viscoelastic(0.1), np.array([-1.0])),
        lambda: _core.Law.table(lambda v: 1.0 / 0.0),
        lambda: _core.Law.table(lambda v: v * 0.0 + 2.0),
        lambda: _core.Law.table(lambda v: v, [0.5, 0.1]),
        lambda: _core.Law.table(lambda v: 0.5 + 0 * v, (), 0.1, 2.0, "refuse").epsilon(
            np.array([3.0])
        ),
        lambda: _core.bench_restitution("table", 10, "force", -1.0),
        lambda: _core.bench_restitution("other", 10, "force", 1.0),
    ]
    for case in cases:
        with pytest.raises(ValueError):
            case()
    # n = 0 is not an error and must not divide by zero inside the core
    assert _core.bench_restitution("table", 0, "force", 1.0)[0] == 0


@pytest.mark.parametrize("bad", ["1e7", True, None, [1.0], b"1"])
def test_numbers_must_be_numbers(bad):
    with pytest.raises(ValueError, match="young"):
        gg.Material(**{**GOOD, "young": bad})
    with pytest.raises(ValueError, match="radius1"):
        gg.Contact(gg.Material(**GOOD), bad)
    with pytest.raises(ValueError, match="delta"):
        gg.Viscoelastic(bad)


@pytest.mark.parametrize("bad", ["0.1", True, np.array([True]), np.array(["a"]), [0.1, "x"]])
def test_arrays_must_be_real(bad):
    with pytest.raises(ValueError, match="beta"):
        R.epsilon(bad)


def test_checked_values_are_stored_as_floats():
    m = gg.Material(young=10**7, poisson=0.3, eta1=1, eta2=np.float32(1.0), density=1000)
    assert all(type(getattr(m, k)) is float for k in ("young", "eta1", "eta2", "density"))
    c = gg.Contact(m, 1)
    assert type(c.radius1) is float and type(c.radius2) is float
    assert type(gg.Viscoelastic(np.float64(0.1)).delta) is float


def test_beta_range_is_enforced_for_every_method():
    for method in R.METHODS:
        for end in ("force", "overlap"):
            assert 0.0 < R.epsilon(100.0, method if method != "series" else "pade", end) < 1.0
            with pytest.raises(ValueError, match=r"beta.*\[0.*100"):
                R.epsilon(100.5, method, end)
    with pytest.raises(ValueError, match="beta"):
        R.collision(1e6)
    with pytest.raises(ValueError, match="beta"):
        gg.Viscoelastic(100.0, end="overlap")(1e3)
    con = gg.Contact(gg.Material(**GOOD), 0.01)
    with pytest.raises(ValueError, match="beta"):
        con.epsilon(1e300)


def test_series_model_refuses_beyond_its_decreasing_branch():
    m = gg.Viscoelastic(0.5, method="series")
    assert m(1.0) < 1.0
    with pytest.raises(ValueError, match=r"beta.*series"):
        m(10.0)  # β = 0.79 > 5/(6 C1): the series would no longer decrease
    assert R.SERIES_BETA_MAX == pytest.approx(5 / (6 * R.c1()), rel=1e-14)


def test_unrepresentable_derived_quantities():
    with pytest.raises(ValueError, match="A"):
        gg.Material(young=1e7, poisson=1e-200, eta1=1.0, eta2=1.0, density=1.0)
    with pytest.raises(ValueError, match="A"):
        gg.Material(young=1e7, poisson=0.3, eta1=1e300, eta2=1e300, density=1.0)
    with pytest.raises(ValueError, match="radius"):
        gg.Contact(gg.Material(**GOOD), 1e-200)
    with pytest.raises(ValueError, match="radius"):
        gg.Contact(gg.Material(**GOOD), 1e200)
    with pytest.raises(ValueError, match="contact"):
        gg.Viscoelastic.from_contact(object(), 1.0)


def test_coefficient_orders_are_integers():
    for bad in (2.7, "a", -1, True):
        with pytest.raises(ValueError, match="order"):
            R.series_coefficients("overlap", bad)
        with pytest.raises(ValueError, match="order"):
            R.pade_series_coefficients(bad)


def test_power_law_contact_validation():
    from granulargas.contact import PowerLawContact

    law = PowerLawContact(1.5, 1.0, 0.5)
    for rtol in (math.nan, 0.0, 1.0):
        with pytest.raises(ValueError, match="rtol"):
            law.epsilon(1.0, rtol=rtol)
    for v in (1e-300, 1e300, -1.0, 0.0):
        with pytest.raises(ValueError, match="v_imp"):
            law.epsilon(v)
    with pytest.raises(ValueError, match="alpha"):
        PowerLawContact(0.0, 1.0, 0.5)
    overdamped = PowerLawContact(1.0, 1.0, 0.0, k=1.0, c=5.0)  # ζ = 2.5
    with pytest.raises(RuntimeError, match="do not separate"):
        overdamped.epsilon(1.0)
    # with the force end it separates when k ξ + c ξ' = 0
    assert 0.0 < overdamped.epsilon(1.0, end="force") < 0.1


def test_printed_values_are_the_papers():
    from granulargas.report import paper

    values = paper.printed_values()  # stored data (tests/test_paper_values.py: the source's)
    # every value is there, and the closed forms differ from them (docs/errata.md)
    assert all(v is not None for v in values.values()), values
    assert float(values["C1"]) == pytest.approx(R.c1(), rel=1e-5)
    assert float(values["C1_conclusion"]) == pytest.approx(R.c1(), rel=1e-3)
    assert float(values["C1_conclusion"]) != pytest.approx(R.c1(), rel=1e-4)  # E1: 1.15396
