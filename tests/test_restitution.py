"""ε(β): closed forms, series orders, Padé, the fast table, properties."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate

import granulargas as gg
from granulargas import _core
from granulargas import restitution as R

ENDS = ("force", "overlap")


def test_c1_closed_form_against_energy_integral():
    # Independent route: ε = 1 − ΔE to first order, ΔE = 2β ∫ x^{1/2} (1 − (4/5) x^{5/2})^{1/2} dx.
    xmax = 1.25**0.4
    # weight (x − 0)^{1/2} (xmax − x)^{1/2} carries both endpoint singularities
    val, _ = integrate.quad(
        lambda x: (
            2 * math.sqrt((1 - 0.8 * x**2.5) / (xmax - x))
            if x < xmax
            else 2 * math.sqrt(2 * xmax**1.5)
        ),
        0,
        xmax,
        weight="alg",
        wvar=(0.5, 0.5),
        epsabs=1e-14,
        epsrel=1e-14,
    )
    assert val == pytest.approx(R.c1(), rel=1e-10)
    # Rust (libm Γ) and Python (scipy Γ) agree.
    assert _core.c1() == pytest.approx(R.c1(), rel=1e-14)
    assert _core.c2() == pytest.approx(R.c2(), rel=1e-14)


def test_c1_printed_value():
    assert round(R.c1(), 5) == 1.15345  # paper prints 1.15344 (truncated, see errata)


def test_first_coefficients_of_the_exact_solution():
    h = R.series_coefficients("overlap", 4)
    assert h[0] == pytest.approx(1.0, abs=1e-12)
    assert h[1] == pytest.approx(-R.c1(), rel=1e-9)
    assert h[2] == pytest.approx(R.c2(), rel=1e-7)  # C2 = (3/5) C1² confirmed


def test_higher_coefficients_against_pade_and_paper():
    # The Padé approximant (an independent, published fit of the force end) expands to the
    # same coefficients to its printed digits; the paper's C3, C4 do not (docs/errata.md).
    h = R.series_coefficients("overlap", 4)
    p = R.pade_series_coefficients(9)
    assert p[5] == pytest.approx(4 / 15, abs=3e-6)
    assert h[3] == pytest.approx(p[6], abs=3e-6)
    assert h[4] == pytest.approx(p[8], abs=5e-6)
    assert p[7] == pytest.approx(-0.4 * R.c1(), abs=1e-5)
    assert abs(h[3] - (-0.483582)) > 0.03
    assert abs(h[4] - 0.285279) > 0.03


def test_overlap_coefficients_are_stable():
    # Independent of the fit interval: a Chebyshev fit of other degree on [0, 0.1] only.
    h = R.series_coefficients("overlap", 4)
    b = 0.05 * (1 + np.cos(np.pi * (np.arange(13) + 0.5) / 13))
    poly = np.polynomial.Polynomial.fit(b, R.epsilon(b, "exact", "overlap"), 12).convert().coef
    assert poly[3] == pytest.approx(h[3], abs=2e-6)
    assert poly[4] == pytest.approx(h[4], abs=1e-4)


@given(st.floats(1e-3, 0.1))
def test_force_expansion_through_s9(beta):
    # ε_force = Σ_{k≤9} g_k s^k + O(s^10): the structure derived from the tail integral
    g = R.series_coefficients("force", 4)
    assert len(g) == 10
    s = math.sqrt(beta)
    series = sum(gk * s**k for k, gk in enumerate(g))
    assert abs(R.epsilon(beta, "exact", "force") - series) <= 0.5 * beta**5 + 2e-15


H3 = R.series_coefficients("overlap", 3)[3]


@given(st.floats(1e-3, 0.05))
def test_series_minus_exact_vanishes_at_derived_orders(beta):
    series = R.epsilon(beta, "series")
    # overlap end: analytic in β, series − exact = −h3 β³ + O(β⁴), |h4| + |h5| β < 0.5
    d_over = series - R.epsilon(beta, "exact", "overlap")
    assert abs(d_over + H3 * beta**3) <= 0.5 * beta**4 + 1e-15
    # force end: series − exact = −(4/15) β^{5/2} + O(β³), the β³ coefficient being
    # −h3 + (2/5) C1 β^{1/2} − h4 β < 0.7 for β ≤ 0.05
    d_force = series - R.epsilon(beta, "exact", "force")
    assert abs(d_force + 4 / 15 * beta**2.5) <= 0.7 * beta**3 + 1e-15
    # the orders differ: (4/15) β^{5/2} > |h3| β³ for β < 0.26
    assert abs(d_force) > abs(d_over)


@given(st.floats(1e-4, 0.05))
def test_force_overlap_difference_is_tail_integral(beta):
    # ε_force − ε_overlap = (4/15) β^{5/2} ε^{3/2} (1 + O(β^{5/2})): the attractive tail.
    ef = R.epsilon(beta, "exact", "force")
    eo = R.epsilon(beta, "exact", "overlap")
    lead = 4 / 15 * beta**2.5 * ef**1.5
    # the correction is O(β^{5/2}), not O(β): the tail formula holds to that order
    assert abs((ef - eo) - lead) <= 0.15 * beta**2.5 * lead + 1e-15


@given(st.floats(0.0, 16.0), st.sampled_from(["exact", "table", "pade"]), st.sampled_from(ENDS))
def test_epsilon_in_unit_interval(beta, method, end):
    e = R.epsilon(beta, method, end)
    assert 0.0 < e <= 1.0


@given(
    st.floats(0.0, 16.0),
    st.floats(1e-6, 4.0),
    st.sampled_from(["exact", "table", "pade"]),
    st.sampled_from(ENDS),
)
def test_epsilon_decreasing(beta, dbeta, method, end):
    b2 = min(beta + dbeta, 16.0)
    if b2 <= beta:
        return
    assert R.epsilon(b2, method, end) < R.epsilon(beta, method, end)


@given(st.floats(0.0, 0.5))
def test_series_decreasing_on_its_range(beta):
    assert R.epsilon(beta + 1e-3, "series") < R.epsilon(beta, "series")


@given(st.floats(1e-12, 1e-3), st.sampled_from(["exact", "table", "pade", "series"]))
def test_epsilon_tends_to_one(beta, method):
    e = R.epsilon(beta, method)
    assert 0.0 <= 1.0 - e <= 1.001 * R.c1() * beta


def test_elastic_limit_is_exact():
    for end in ENDS:
        assert R.epsilon(0.0, "exact", end) == pytest.approx(1.0, abs=2e-15)
        assert 1.0 - 1e-13 <= R.epsilon(0.0, "table", end) <= 1.0


def test_pade_within_documented_error():
    b = np.concatenate([[0.0], np.logspace(-6, np.log10(16.0), 5001)])
    err = np.abs(R.epsilon(b, "pade") - R.epsilon(b, "exact", "force"))
    for beta_max, bound in R.PADE_ERROR_BOUNDS:
        assert err[b <= beta_max].max() <= bound
    # and the bounds are not loose by more than a factor 3 (they document the accuracy)
    for beta_max, bound in R.PADE_ERROR_BOUNDS:
        assert err[b <= beta_max].max() > bound / 3


@given(st.floats(0.0, 16.0), st.sampled_from(ENDS))
def test_table_within_its_error_bound(beta, end):
    bound = R.table_info(end)["error_bound"]
    assert bound < 1e-9
    assert abs(R.epsilon(beta, "table", end) - R.epsilon(beta, "exact", end)) <= bound


def test_table_beyond_range_uses_integrator():
    assert R.epsilon(40.0, "table") == R.epsilon(40.0, "exact")


def test_vectorised_shapes():
    b = np.linspace(0, 2, 12).reshape(3, 4)
    for method in R.METHODS:
        out = R.epsilon(b, method)
        assert out.shape == (3, 4) and out.dtype == np.float64
        assert out[1, 2] == R.epsilon(b[1, 2], method)
    assert isinstance(R.epsilon(0.1), float)
    assert R.epsilon([0.1, 0.2]).shape == (2,)
    assert R.epsilon(np.array([])).shape == (0,)


def test_collision_record():
    c = R.collision(0.0)
    assert c["max_compression"] == pytest.approx(1.25**0.4, rel=1e-13)
    # elastic duration 2 (5/4)^{2/5} (2/5) B(2/5, 1/2), by quadrature
    val, _ = integrate.quad(lambda x: 2 / math.sqrt(1 - 0.8 * x**2.5), 0, 1.25**0.4, limit=200)
    assert c["duration"] == pytest.approx(val, rel=1e-8)
    assert R.collision(0.5, "force")["duration"] < R.collision(0.5, "overlap")["duration"]


@given(st.floats(0.9, 0.9999999))
def test_beta_from_epsilon_inverts(eps):
    for end in ENDS:
        b = R.beta_from_epsilon(eps, end=end)
        assert R.epsilon(b, end=end) == pytest.approx(eps, abs=1e-13)


def test_models():
    m = gg.Viscoelastic(0.1)
    v = np.array([0.0, 0.5, 2.0, 10.0])
    assert np.allclose(m(v), R.epsilon(0.1 * v**0.2), rtol=0, atol=2e-13)
    assert 1.0 - 1e-13 <= m(0.0) <= 1.0
    assert gg.Viscoelastic(0.1, method="series")(2.0) == R.epsilon(0.1 * 2**0.2, "series")
    assert gg.Viscoelastic(0.1, method="pade")(2.0) == R.epsilon(0.1 * 2**0.2, "pade")
    assert np.all(gg.Constant(0.8)(v) == 0.8)
    assert gg.Constant(0.8).to_dict() == {"restitution": "constant", "epsilon": 0.8}
    assert m.to_dict()["delta"] == 0.1


@given(st.floats(1e-8, 1e-3))
def test_model_tends_to_one_at_small_velocity(v):
    m = gg.Viscoelastic(0.3)
    assert 0.0 <= 1.0 - m(v) <= 1.001 * R.c1() * 0.3 * v**0.2
