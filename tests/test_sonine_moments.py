"""Sonine machinery and the moments of the collision integral."""

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import integrate, special

import granulargas as gg
from granulargas import constants as K
from granulargas import moments as M
from granulargas import sonine as S


@pytest.mark.parametrize("p", range(6))
def test_sonine_polynomials_are_laguerre_and_orthogonal(p):
    x = np.linspace(0, 7, 9)
    coef = [float(c) for c in S.sonine_coefficients(p)]
    assert np.allclose(
        np.polynomial.polynomial.polyval(x, coef), special.eval_genlaguerre(p, 0.5, x)
    )
    for q in range(6):
        # ∫ φ S_p S_q d³c = (2/√π) ∫ x^{1/2} e^{-x} S_p S_q dx
        val, _ = integrate.quad(
            lambda x, q=q: (
                2
                / math.sqrt(math.pi)
                * math.sqrt(x)
                * math.exp(-x)
                * S.sonine(p, x)
                * S.sonine(q, x)
            ),
            0,
            np.inf,
        )
        if p != q:
            assert abs(val) < 1e-10
        else:
            assert val > 0


def test_paper_values_of_nu_and_moments():
    assert S.nu_exact(2, 2) == 0 and S.nu_exact(2, 4) == Fraction(15, 4)
    assert S.nu(2, 4) == pytest.approx(3.75, rel=1e-14)
    assert S.moment(2, [0.0, 0.3]) == pytest.approx(1.5)
    assert S.moment(4, [0.0, 0.3]) == pytest.approx(15 / 4 * 1.3)
    # ⟨c^p⟩ by quadrature of the distribution itself
    a = [0.0, 0.05, -0.02]

    def f(c):
        return (
            4
            * math.pi
            * c**2
            * math.pi**-1.5
            * math.exp(-c * c)
            * (1 + sum(ak * S.sonine(k, c * c) for k, ak in enumerate(a, start=1)))
        )

    for p in (2, 4, 6, 3):
        val, _ = integrate.quad(lambda c, p=p: c**p * f(c), 0, np.inf)
        assert S.moment(p, a) == pytest.approx(val, rel=1e-10)
    assert np.allclose(S.coefficients_from_moments([S.moment(2 * i, a) for i in (1, 2, 3)]), a)


def test_maxwellian_moments_of_the_collision_integral():
    # constant ε: μ2 = √(2π)(1 − ε²)(1 + 3a2/16 + 9a2²/1024) (van Noije & Ernst)
    for eps in (1.0, 0.9, 0.5):
        for a2 in (0.0, 0.1, -0.2):
            expected = math.sqrt(2 * math.pi) * (1 - eps**2) * (1 + 3 * a2 / 16 + 9 * a2**2 / 1024)
            assert M.mu_constant(2, eps, a2) == pytest.approx(expected, rel=1e-13, abs=1e-15)
    assert M.mu_constant(4, 1.0, 0.0) == pytest.approx(0.0, abs=1e-13)  # elastic Maxwellian


@pytest.mark.parametrize("eps", [0.95, 0.9, 0.8, 0.7, 0.5, 0.3, 0.1])
def test_van_noije_ernst_a2_exactly(eps):
    vne = 16 * (1 - eps) * (1 - 2 * eps**2) / (81 - 17 * eps + 30 * eps**2 * (1 - eps))
    assert M.haff_a2(eps) == pytest.approx(vne, rel=1e-12, abs=1e-15)


def test_moments_against_monte_carlo():
    # Independent route: sample c1, c2 from the Maxwellian, weight by 1 + a2(S2 + S2) + a2² S2S2,
    # e uniform on the sphere, average Θ(−c12·e)|c12·e| Δ(c1^p + c2^p).
    rng = np.random.default_rng(1)
    n = 400_000
    c1 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    c2 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    e = rng.normal(size=(n, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    a2 = 0.15
    model = gg.Viscoelastic(0.2)
    v0 = 1.3
    proj = np.einsum("ij,ij->i", c1 - c2, e)
    g = np.abs(proj)
    eps = model(g * v0)
    kick = 0.5 * (1 + eps)[:, None] * proj[:, None] * e
    c1s, c2s = c1 - kick, c2 + kick
    s2 = lambda x: x**2 / 2 - 2.5 * x + 15 / 8  # noqa: E731
    w = (
        1
        + a2 * (s2((c1**2).sum(1)) + s2((c2**2).sum(1)))
        + a2**2 * s2((c1**2).sum(1)) * s2((c2**2).sum(1))
    )
    for p in (2, 4):
        dpsi = ((c1s**2).sum(1)) ** (p / 2) + ((c2s**2).sum(1)) ** (p / 2)
        dpsi -= ((c1**2).sum(1)) ** (p / 2) + ((c2**2).sum(1)) ** (p / 2)
        sample = -0.5 * 4 * math.pi * (proj < 0) * g * w * dpsi
        est, err = sample.mean(), sample.std() / math.sqrt(n)
        assert M.mu(p, a2, model, v0=v0) == pytest.approx(est, abs=4 * err)


def test_quadrature_of_the_g_integral_is_converged():
    model = gg.Viscoelastic(0.3)
    # the law's composite rule against Gauss–Legendre in g^{1/5} (a plain callable), 400 nodes
    ref = M.mu(4, 0.05, lambda v: model(v), v0=1.0, n_nodes=400)
    assert M.mu(4, 0.05, model, v0=1.0) == pytest.approx(ref, rel=1e-12)
    assert M.mu(4, 0.05, lambda v: model(v), v0=1.0) == pytest.approx(ref, rel=1e-12)
    # and against scipy's adaptive quadrature for one integral
    ints = M.g_integrals(lambda g: model(g), 4)
    val, _ = integrate.quad(
        lambda g: g**3 * math.exp(-g * g / 2) * model(g) ** 2,
        0,
        np.inf,
        epsabs=1e-14,
        epsrel=1e-13,
        limit=200,
    )
    assert ints[(2, 2)] == pytest.approx(val, rel=1e-11)


def test_tables_against_numerical_expansion():
    # Independent of the Γ-ratio algebra: μ_p with the series ε at small δ', fitted in δ'.
    a_tab, b_tab = M.moment_coefficients()
    c1, c2 = K.C1, K.C2
    dps = np.array([-2e-3, -1e-3, 1e-3, 2e-3])
    for a2 in (0.0,):
        for p, tab in ((2, a_tab), (4, b_tab)):
            vals = []
            for dp in dps:
                model = lambda v, dp=dp: 1 - c1 * dp * v**0.2 + c2 * dp**2 * v**0.4  # noqa: E731
                vals.append(M.mu(p, a2, model))
            coef = np.polynomial.polynomial.polyfit(dps, vals, 3)
            assert coef[1] == pytest.approx(tab[(1, 0)], rel=1e-6)
            assert coef[2] == pytest.approx(tab[(2, 0)], rel=1e-4)


def test_tables_that_agree_with_the_paper():
    a, b = M.moment_coefficients_exact()
    assert a == {
        (0, 0): 0,
        (0, 1): 0,
        (0, 2): 0,
        (1, 0): 1,
        (1, 1): Fraction(6, 25),
        (1, 2): Fraction(21, 2500),
        (2, 0): -1,
        (2, 1): Fraction(-119, 400),
        (2, 2): Fraction(-4641, 640000),
    }
    assert b[(0, 1)] == 4 and b[(0, 2)] == Fraction(1, 8)
    assert b[(1, 0)] == Fraction(56, 10) and b[(1, 1)] == Fraction(1806, 250)
    assert b[(2, 0)] == Fraction(-77, 10)


def test_tables_that_are_misprinted():
    _, b = M.moment_coefficients_exact()
    assert b[(1, 2)] == Fraction(-567, 12500)  # printed +567/12500
    assert b[(2, 1)] == Fraction(-476973, 44000)  # printed −149054/13750
    assert b[(2, 1)] != Fraction(-149054, 13750)
    assert b[(2, 1)] == pytest.approx(-149054 / 13750, rel=1e-6)  # a rounded numerator
    assert b[(2, 2)] == Fraction(4459833, 70400000)  # printed −348424/5500000
    assert b[(2, 2)] == pytest.approx(348424 / 5500000, rel=2e-6)


def test_constants_from_closed_forms_and_printed_values():
    # two closed forms of q0 agree; h from the tables with the corrected denominator
    assert K.Q0 == pytest.approx(5**-0.4 * math.sqrt(math.pi) * math.gamma(0.6) / 8, rel=1e-14)
    a, b = M.moment_coefficients()
    assert 2**0.1 * (b[(1, 0)] - 5 * a[(1, 0)]) / (4 * math.sqrt(2 * math.pi)) == pytest.approx(
        K.H, rel=1e-13
    )
    assert a[(1, 0)] == pytest.approx(K.OMEGA0, rel=1e-14)
    assert -a[(2, 0)] == pytest.approx(K.OMEGA1, rel=1e-14)
    assert K.H == pytest.approx(12 / 5 * K.Q0, rel=1e-14)  # the linear solution's prefactor
    assert K.B_TAIL == pytest.approx(5 * math.pi / (2**0.1 * K.OMEGA0), rel=1e-14)
    assert K.B_TAIL == pytest.approx(2 * K.B_TAIL_DERIVED, rel=1e-14)
    # printed decimals: close, but each last digits off (docs/errata.md)
    printed = {
        "OMEGA0": 6.48562,
        "OMEGA1": 9.28569,
        "Q0": 0.173318,
        "Q1": 1.53445,
        "H": 0.415964,
        "B_TAIL": 2.25978,
        "U1_PREFACTOR": 3.26856,
    }
    for name, value in printed.items():
        ours = getattr(K, name)
        assert ours == pytest.approx(value, rel=5e-5), name
        assert ours != pytest.approx(value, rel=1e-6), name


def test_collision_frequency_and_velocity_relaxation():
    assert M.frequency_ratio(0.0) == 1.0
    assert M.frequency_ratio(0.1) == pytest.approx(1 - 0.1 / 16 - 15 / 1024 * 0.01, rel=1e-14)
    assert M.tau_v_ratio(0.0) == pytest.approx(1.0, rel=1e-12)
    assert M.tau_v_ratio(0.0, gg.Constant(0.7)) == pytest.approx(0.85, rel=1e-12)
    assert M.tau_v_ratio(0.1) == pytest.approx(1 + 3 / 16 * 0.1 + 9 / 1024 * 0.01, rel=1e-12)
    # the viscoelastic correction −4 q0 δ u^{1/10} of eq. tauva (δ' = δ (2u)^{1/10}, v0 = √(2u))
    delta, u = 1e-4, 0.7
    r = M.tau_v_ratio(0.0, gg.Viscoelastic(delta, method="series"), v0=math.sqrt(2 * u))
    assert (1 - r) / delta == pytest.approx(4 * K.Q0 * u**0.1, rel=1e-3)


def _mu_by_direct_quadrature(p, dp):
    """μ_p of eq. mupa2 by brute-force quadrature, independent of the sympy reduction:
    Gauss–Hermite in the centre-of-mass velocity C (weight e^{−2C²}) and the transverse
    relative velocity (weight e^{−(u²+v²)/2}), exact for these polynomial integrands, and
    Gauss–Legendre in t = g^{1/5} for the normal one, with the paper's series ε.
    Returns the coefficients of 1, a2, a2² (the Sonine weight is quadratic in a2)."""
    y, w = np.polynomial.hermite.hermgauss(7)
    xc, wc = y / math.sqrt(2), w / math.sqrt(2)  # ∫ f(x) e^{−2x²} dx
    xu, wu = y * math.sqrt(2), w * math.sqrt(2)  # ∫ f(x) e^{−x²/2} dx
    tl, wl = np.polynomial.legendre.leggauss(120)
    tl, wl = 1.0 * (tl + 1.0), 1.0 * wl  # t ∈ [0, 2]
    g = tl**5
    wg = wl * 5 * tl**4 * np.exp(-0.5 * g * g)
    grids = np.meshgrid(xc, xc, xc, xu, xu, g, indexing="ij")
    weights = np.einsum("a,b,c,d,e,f->abcdef", wc, wc, wc, wu, wu, wg)
    cx, cy, cz, u, v, gg_ = grids
    c1 = np.stack([cx + u / 2, cy + v / 2, cz - gg_ / 2])
    c2 = np.stack([cx - u / 2, cy - v / 2, cz + gg_ / 2])
    eps = 1 - K.C1 * dp * gg_**0.2 + K.C2 * dp**2 * gg_**0.4
    kick = (1 + eps) * gg_ / 2
    c1s, c2s = c1.copy(), c2.copy()
    c1s[2] += kick
    c2s[2] -= kick

    def sq(w_):
        return (w_**2).sum(0)

    def s2(x):
        return x**2 / 2 - 2.5 * x + 15 / 8

    q = p // 2
    delta = sq(c1s) ** q + sq(c2s) ** q - sq(c1) ** q - sq(c2) ** q
    base = -0.5 * 4 * math.pi / math.pi**3 * weights * gg_ * delta
    s2a, s2b = s2(sq(c1)), s2(sq(c2))
    return np.array([base.sum(), (base * (s2a + s2b)).sum(), (base * s2a * s2b).sum()])


@pytest.mark.slow
def test_tables_by_direct_quadrature():
    # μ_p is a polynomial of degree 2 in a2 and 8 in δ' (ε^j, j <= 4, of the series ε): eleven
    # δ' values determine every coefficient, misprinted ones included.
    a_tab, b_tab = M.moment_coefficients()
    dps = np.linspace(-0.2, 0.2, 11)
    for p, tab in ((2, a_tab), (4, b_tab)):
        in_a2 = np.array([_mu_by_direct_quadrature(p, dp) for dp in dps]).T
        for n in range(3):
            coef = np.polynomial.polynomial.polyfit(dps, in_a2[n], 8)
            for k in range(3):
                assert coef[k] == pytest.approx(tab[(k, n)], rel=1e-9, abs=1e-11), (p, k, n)
    # the three printed entries that disagree, against this independent computation
    assert b_tab[(1, 2)] == pytest.approx(-567 / 12500 * K.OMEGA0, rel=1e-9)
    assert b_tab[(2, 2)] == pytest.approx(4459833 / 70400000 * K.OMEGA1, rel=1e-9)
