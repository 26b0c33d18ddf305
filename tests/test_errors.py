"""Bad input raises ValueError naming the parameter and the allowed range; no Rust panic
reaches Python."""

import math

import granulargas as gg
import numpy as np
import pytest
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
        lambda: _core.model_epsilon("constant", 2.0, np.array([1.0])),
        lambda: _core.model_epsilon("viscoelastic", 0.1, np.array([-1.0])),
        lambda: _core.model_epsilon("other", 0.1, np.array([1.0])),
        lambda: _core.bench_restitution("table", 10, "force", -1.0),
        lambda: _core.bench_restitution("other", 10, "force", 1.0),
    ]
    for case in cases:
        with pytest.raises(ValueError):
            case()
    # n = 0 is not an error and must not divide by zero inside the core
    assert _core.bench_restitution("table", 0, "force", 1.0)[0] == 0
