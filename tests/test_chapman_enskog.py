"""Self-diffusion by Chapman–Enskog in successive Sonine approximations
(:mod:`granulargas.theory.chapman_enskog`): each test an independent check of the module."""

import math
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from scipy import special

import granulargas as gg
from granulargas import diffusion as DF
from granulargas import kinetics as KT
from granulargas import moments as M
from granulargas import sonine as S
from granulargas.theory import chapman_enskog as CE
from granulargas.theory import hierarchy

ROOT_2PI = math.sqrt(2.0 * math.pi)


# ---------------------------------------------------------------------------------------------
# elastic hard spheres
# ---------------------------------------------------------------------------------------------


def test_elastic_first_approximation_is_chapman_cowlings_d1():
    assert CE.diffusion() == pytest.approx(1.0, rel=1e-14)
    assert CE.diffusion(1.0, 1) == pytest.approx(1.0, rel=1e-14)
    assert CE.diffusion(gg.Constant(1.0), 1, cooling=False) == pytest.approx(1.0, rel=1e-14)
    # the Maxwellian bath's collision frequency, ∫∫∫ Θ g φ φ de = π ⟨|c12|⟩ = 2√(2π), is M_00
    assert CE.system(None, 1).collision[0, 0] == pytest.approx(2.0 * ROOT_2PI, rel=1e-14)


def test_elastic_sequence_increases_and_converges():
    values = CE.convergence(None)
    steps = np.diff(values)
    print("elastic D/D_1, 1..4 terms:", values)
    assert np.all(steps > 0)  # Rayleigh–Ritz on nested spaces: M symmetric positive definite
    assert steps[1] < steps[0] / 5 and steps[2] < steps[1] / 5
    sys4 = CE.system(None, 4)
    assert np.allclose(sys4.collision, sys4.collision.T, rtol=1e-13, atol=0.0)
    assert np.all(np.linalg.eigvalsh(sys4.collision) > 0)


def test_convergence_tables():
    """The tables of D/D_1 for 1 … 4 terms: at weak dissipation the fourth term changes D ten
    times less than the second; at strong dissipation (ε = 0.5) the sequence increases without
    the cooling term and oscillates with it (module docstring)."""
    rows = {
        "elastic": lambda k, c: CE.diffusion(None, k, cooling=c),
        "eps 0.9, HCS (order 3)": lambda k, c: CE.diffusion_hcs(0.9, k, cooling=c),
        "eps 0.5, HCS (order 3)": lambda k, c: CE.diffusion_hcs(0.5, k, cooling=c),
        "viscoelastic delta' 0.1, Maxwellian": lambda k, c: CE.diffusion(
            gg.Viscoelastic(0.1), k, cooling=c
        ),
    }
    table = {}
    for name, f in rows.items():
        for cooling in (True, False):
            table[name, cooling] = np.array([f(k, cooling) for k in range(1, CE.MAX_TERMS + 1)])
            print(f"{name:38s} cooling={cooling!s:5s}", np.array2string(table[name, cooling]))
    for name in ("elastic", "eps 0.9, HCS (order 3)", "viscoelastic delta' 0.1, Maxwellian"):
        for cooling in (True, False):
            steps = np.abs(np.diff(table[name, cooling]))
            assert (
                steps[2] < steps[0] / 10
            )  # the fourth term changes D 10 times less than the second
    assert np.all(np.diff(table["eps 0.5, HCS (order 3)", False]) > 0)
    signs = np.sign(np.diff(table["eps 0.5, HCS (order 3)", True]))
    assert np.all(signs[1:] == -signs[:-1])  # alternating steps
    # one term: the cooling factor is N4's 2/(1 + ε) (exact for a Maxwellian bath; the HCS
    # bath's a2, a3 shift it by less than 0.2 %)
    one = table["eps 0.9, HCS (order 3)", True][0] / table["eps 0.9, HCS (order 3)", False][0]
    assert one == pytest.approx(2.0 / 1.9, rel=2e-3)


def _sphere_moment(a: int, b: int, c: int) -> Fraction:
    """E[n_x^a n_y^b n_z^c] for n uniform on the unit sphere."""
    if a % 2 or b % 2 or c % 2:
        return Fraction(0)
    df = S.double_factorial
    return Fraction(df(a - 1) * df(b - 1) * df(c - 1), df(a + b + c + 1))


def _exact_elastic_collision(terms: int) -> list[list[Fraction]]:
    """M_kl/(2√(2π)) for elastic hard spheres and a Maxwellian bath, exact, by a route
    independent of the module: centre-of-mass velocity C (variance 1/4 per component) and
    relative velocity c = g ẑ (g chi-distributed with 3 degrees of freedom, the frame turned
    to c); hard-sphere scattering is isotropic, c' = g n with n uniform on the sphere, and the
    total cross section π g: ∫∫∫ Θ g φ φ F de = π E[g F]. With E[g^{2r+1}] = E[g] 2^r (r+1)!
    and π E[g] = 2√(2π), M_kl/(2√(2π)) = −E[g F] / E[g]."""
    gens = sp.symbols("x y z g nx ny nz", real=True)
    x, y, z, g, nx, ny, nz = (sp.Poly(v, *gens, domain="QQ") for v in gens)
    half = sp.Rational(1, 2)
    c1 = (x, y, z + g * half)
    c1s = (x + g * nx * half, y + g * ny * half, z + g * nz * half)
    sq1 = c1[0] ** 2 + c1[1] ** 2 + c1[2] ** 2
    sqs = c1s[0] ** 2 + c1s[1] ** 2 + c1s[2] ** 2
    dot = c1[0] * c1s[0] + c1[1] * c1s[1] + c1[2] * c1s[2]
    t = sp.Symbol("t")

    def lag(k, arg):
        coefficients = sp.Poly(sp.assoc_laguerre(k, sp.Rational(3, 2), t), t).all_coeffs()
        out = arg * 0
        for c in coefficients:  # Horner
            out = out * arg + sp.Poly(c, *gens, domain="QQ")
        return out

    out = [[Fraction(0)] * terms for _ in range(terms)]
    for k in range(terms):
        for ell in range(terms):
            integrand = lag(ell, sq1) * (dot * lag(k, sqs) - sq1 * lag(k, sq1))
            total = Fraction(0)
            for (ex, ey, ez, eg, ea, eb, ec), coef in integrand.terms():
                if ex % 2 or ey % 2 or ez % 2:
                    continue
                sphere = _sphere_moment(ea, eb, ec)
                if sphere == 0:
                    continue
                assert eg % 2 == 0  # g·g^{eg}: odd powers of g only
                r = eg // 2
                value = Fraction(int(coef.p), int(coef.q)) * sphere * 2**r * math.factorial(r + 1)
                for e in (ex, ey, ez):
                    value *= Fraction(S.double_factorial(e - 1), 4 ** (e // 2))
                total += value
            out[k][ell] = -total
    return out


@pytest.mark.slow
def test_elastic_terms_match_an_exact_independent_reduction():
    exact = _exact_elastic_collision(CE.MAX_TERMS)
    as_float = np.array([[float(v) for v in row] for row in exact])
    for terms in range(1, CE.MAX_TERMS + 1):
        ours = CE.system(None, terms).collision / (2.0 * ROOT_2PI)
        assert np.allclose(ours, as_float[:terms, :terms], rtol=1e-13, atol=1e-13)
    # b = (3/2, 0, …) and D/D_1 = (4√(2π)/3) d_0 = (2/3) d̂_0 for M in units of 2√(2π);
    # two terms: D_2/D_1 = M_00 M_11/(M_00 M_11 − M_01 M_10), a rational
    (m00, m01), (m10, m11) = exact[0][:2], exact[1][:2]
    ratio2 = m00 * m11 / (m00 * m11 - m01 * m10)
    print(f"elastic [D]_2/[D]_1 = {ratio2} = {float(ratio2):.10f}")
    assert CE.diffusion(None, 2) == pytest.approx(float(ratio2), rel=1e-14)
    for terms in (3, 4):
        mat = sp.Matrix(
            terms, terms, lambda i, j: sp.Rational(exact[i][j].numerator, exact[i][j].denominator)
        )
        rhs = sp.Matrix([sp.Rational(3, 2)] + [0] * (terms - 1))
        ratio = sp.Rational(2, 3) * mat.solve(rhs)[0]
        print(f"elastic [D]_{terms}/[D]_1 = {ratio} = {float(ratio):.10f}")
        assert CE.diffusion(None, terms) == pytest.approx(float(ratio), rel=1e-13)


# ---------------------------------------------------------------------------------------------
# Monte Carlo of the matrix elements
# ---------------------------------------------------------------------------------------------


#: The importance-sampling Gaussian of :func:`_monte_carlo`, in units of φ's width.
SPREAD = 1.6


def _laguerre(k, x):
    return special.eval_genlaguerre(k, 1.5, x)


def _laguerre_prime(k, x):
    return -special.eval_genlaguerre(k - 1, 2.5, x) if k > 0 else np.zeros_like(x)


def _bath_weight(x, a):
    return 1.0 + sum(ak * special.eval_genlaguerre(k, 0.5, x) for k, ak in enumerate(a, start=2))


def _mean_se(sample):
    return sample.mean(), sample.std() / math.sqrt(sample.size)


def _monte_carlo(eps_of_g, a, terms, n=400_000, seed=7, spread=SPREAD):
    """(M, SE), (t, SE), (b, SE), (ζ*, SE): M_kl, b_k and ζ* = (2/3)μ2 by sampling c1, c2
    and e uniform on the sphere (∫de = 4π), and the cooling term without the integration by
    parts, t_kl = ∫ c L_k·∇·(c 𝒜_l) dc = E_φ[c² L_k (4 L_l + 2c² (L_l′ − L_l))] for
    𝒜_l = φ c L_l (T_kl = (ζ*/2) t_kl).

    The velocities are drawn from a Gaussian ``spread`` times wider than φ and reweighted by
    φ/q (importance sampling): the integrands grow like c^14 (four terms), and drawn from φ
    itself their rare large values make the mean and its standard error unreliable."""
    rng = np.random.default_rng(seed)
    c1, c2 = rng.normal(scale=spread * math.sqrt(0.5), size=(2, n, 3))
    x1 = np.einsum("ij,ij->i", c1, c1)
    x2 = np.einsum("ij,ij->i", c2, c2)
    # φ(c)/q(c) for q the wider Gaussian
    r1, r2 = (spread**3 * np.exp(-x * (1.0 - 1.0 / spread**2)) for x in (x1, x2))
    e = rng.normal(size=(n, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    g = np.maximum(-np.einsum("ij,ij->i", c1 - c2, e), 0.0)  # Θ(−c12·e)|c12·e|
    eps = np.asarray(eps_of_g(g), dtype=float)
    c1s = c1 + (0.5 * (1.0 + eps) * g)[:, None] * e
    xs = np.einsum("ij,ij->i", c1s, c1s)
    dot = np.einsum("ij,ij->i", c1, c1s)
    flux = 4.0 * math.pi * g * r1 * r2 * _bath_weight(x2, a)
    m = np.empty((2, terms, terms))
    t = np.empty((2, terms, terms))
    b = np.empty((2, terms))
    for k in range(terms):
        b[:, k] = _mean_se(r1 * x1 * _laguerre(k, x1) * _bath_weight(x1, a))
        for ell in range(terms):
            lk, ll = _laguerre(k, x1), _laguerre(ell, x1)
            m[:, k, ell] = _mean_se(-flux * ll * (dot * _laguerre(k, xs) - x1 * lk))
            t[:, k, ell] = _mean_se(
                r1 * x1 * lk * (4.0 * ll + 2.0 * x1 * (_laguerre_prime(ell, x1) - ll))
            )
    # μ2 = −(1/2)∫∫∫ Θ g f̃ f̃ Δ(c1² + c2²), Δ(c1² + c2²) = −(1 − ε²) g²/2
    zeta = _mean_se(2.0 / 3.0 * flux * _bath_weight(x1, a) * (1.0 - eps**2) * g**2 / 4.0)
    return m, t, b, zeta


def _assert_within(ours, estimate, se, what):
    ours, estimate, se = np.asarray(ours), np.asarray(estimate), np.asarray(se)
    z = np.abs(ours - estimate) / np.maximum(se, 1e-300)
    assert np.all(z < 4.0), f"{what}: {z.max():.2f} standard errors off\n{ours}\n{estimate}"


@pytest.mark.parametrize(
    ("restitution", "eps_of_g", "a", "v0"),
    [
        (0.8, lambda g: np.full_like(g, 0.8), (0.1, -0.03), 1.0),
        (gg.Viscoelastic(0.2), lambda g: gg.Viscoelastic(0.2)(g * 1.3), (0.05,), 1.3),
        (gg.Viscoelastic(0.1), lambda g: gg.Viscoelastic(0.1)(g), (), 1.0),
    ],
    ids=["constant-0.8-a2-a3", "viscoelastic-0.2-a2", "viscoelastic-0.1-maxwellian"],
)
def test_matrix_elements_by_monte_carlo(restitution, eps_of_g, a, v0):
    terms = 4
    ours = CE.system(restitution, terms, a, v0=v0)
    (m, m_se), (t, t_se), (b, b_se), (zeta, zeta_se) = _monte_carlo(eps_of_g, a, terms)
    _assert_within(ours.collision, m, m_se, "M_kl")
    _assert_within(ours.source, b, b_se, "b_k")
    _assert_within(ours.zeta, zeta, zeta_se, "ζ*")
    # T_kl = (ζ*/2) ∫ c L_k·∇·(c𝒜_l): the integration by parts, with the module's own ζ*
    _assert_within(ours.cooling / (ours.zeta / 2.0), t, t_se, "T_kl/(ζ*/2)")


# ---------------------------------------------------------------------------------------------
# one term: errata N4 and the velocity relaxation time
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [0.3, 0.5, 0.8, 0.9, 0.99])
def test_one_term_reproduces_n4_for_constant_epsilon(eps):
    model = gg.Constant(eps)
    ratio = M.tau_v_ratio(0.0, model)  # τ_E/τ_v
    # ζ τ_E: ζ = (2/3) μ2 nσ² v0 and τ_E^{-1} = (2/3) 2√(2π) nσ² v0
    zeta_tau_e = M.mu_sonine(2, (0.0,), eps) / (2.0 * ROOT_2PI)
    assert zeta_tau_e / ratio == pytest.approx(1.0 - eps, rel=1e-12)  # ζτ_v = 1 − ε (N4)
    n4 = 1.0 / (ratio - zeta_tau_e / 2.0)  # D = (T/m)/(1/τ_v − ζ/2)
    assert CE.diffusion(eps, 1) == pytest.approx(n4, rel=1e-12)
    assert CE.diffusion(model, 1) == pytest.approx(CE.one_term_constant(eps), rel=1e-12)
    # without cooling: τ_v/τ_E, τ_E = (3/2) τ_c at u = 1
    no_cooling = CE.diffusion(eps, 1, cooling=False)
    assert no_cooling == pytest.approx(1.0 / ratio, rel=1e-12)
    assert no_cooling == pytest.approx(DF.tau_v_constant(1.0, eps) / 1.5, rel=1e-12)
    assert no_cooling == pytest.approx(CE.one_term_constant(eps, cooling=False), rel=1e-12)
    # the cooling factor 1/(1 − ζτ_v/2) = 2/(1 + ε)
    assert CE.diffusion(eps, 1) / no_cooling == pytest.approx(1.0 / (1.0 - (1.0 - eps) / 2.0))


@pytest.mark.parametrize(("delta", "v0"), [(0.1, 1.0), (0.3, 0.6)])
def test_one_term_viscoelastic_matches_tau_v_ratio(delta, v0):
    # moments.tau_v_ratio reduces the collision integral by another code path (_reduce)
    model = gg.Viscoelastic(delta)
    ratio = M.tau_v_ratio(0.0, model, v0=v0)
    zeta_tau_e = M.mu_sonine(2, (0.0,), model, v0=v0) / (2.0 * ROOT_2PI)
    assert CE.diffusion(model, 1, v0=v0, cooling=False) == pytest.approx(1.0 / ratio, rel=1e-11)
    assert CE.diffusion(model, 1, v0=v0) == pytest.approx(
        1.0 / (ratio - zeta_tau_e / 2.0), rel=1e-11
    )


def test_hcs_bath_is_the_scaling_state():
    state = hierarchy.scaling_state(0.7, order=3)
    assert CE.diffusion_hcs(0.7, 3) == pytest.approx(CE.diffusion(0.7, 3, state.a), rel=1e-14)
    assert CE.system(0.7, 2, state.a).zeta == pytest.approx(2.0 / 3.0 * state.mu2, rel=1e-12)


def test_diffusion_along_a_kinetic_solution():
    t = np.concatenate([[0.0], np.logspace(-1, 4, 59)])
    sol = KT.solve(0.1, t, model="full", order=3)
    d = CE.diffusion_along(sol, 3)
    assert d.shape == t.shape and d[0] == pytest.approx(
        CE.diffusion(gg.Viscoelastic(0.1), 3, (0.0, 0.0), v0=math.sqrt(2.0))
    )
    for i in (10, 40, 59):
        a = (sol.a2[i], sol.a3[i])
        direct = CE.diffusion(gg.Viscoelastic(0.1), 3, a, v0=math.sqrt(2.0 * sol.u[i]))
        assert d[i] == pytest.approx(direct * math.sqrt(sol.u[i]), rel=1e-12)
    # constant ε: at late times the solution sits in the (quadratic) scaling state
    late = KT.solve(None, [0.0, 200.0], model="constant", epsilon=0.8, order=3)
    d_late = CE.diffusion_along(late, 2)[-1] / math.sqrt(late.u[-1])
    assert d_late == pytest.approx(CE.diffusion_hcs(0.8, 2, order=3, linear=False), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# refusals
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"terms": 0}, "terms"),
        ({"terms": 5}, "terms"),
        ({"terms": 1.5}, "terms"),
        ({"restitution": 0.0}, "restitution"),
        ({"restitution": 1.2}, "restitution"),
        ({"restitution": -0.5}, "restitution"),
        ({"restitution": True}, "restitution"),
        ({"restitution": "elastic"}, "restitution"),
        ({"a": [[0.1, 0.0]]}, "a"),
        ({"a": (float("nan"),)}, "a"),
        ({"a": (0.1,) * 6}, "a"),
        ({"a": "0.1"}, "a"),
        ({"v0": 0.0}, "v0"),
        ({"cooling": 1}, "cooling"),
    ],
)
def test_bad_input_is_refused(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        CE.diffusion(**kwargs)


def test_bad_input_elsewhere_is_refused():
    with pytest.raises(ValueError, match="epsilon"):
        CE.diffusion_hcs(1.5, 2)
    with pytest.raises(ValueError, match="max_terms"):
        CE.convergence(None, max_terms=5)
    with pytest.raises(ValueError, match="solution"):
        CE.diffusion_along("not a solution", 2)
    with pytest.raises(ValueError, match="solution"):
        CE.diffusion_along(KT.solve(0.1, [0.0, 1.0]), 2)
    with pytest.raises(ValueError, match="epsilon"):
        CE.one_term_constant(0.0)
