"""The Sonine expansion beyond a2: the moments μ_p with a3, a4, …, the moment hierarchy, the
scaling state of constant ε in each approximation, and the time evolution at order 3."""

import math
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import granulargas as gg
from granulargas import kinetics
from granulargas.theory import hierarchy, moments, sonine
from granulargas.theory.sonine import double_factorial


def brute_force_kernel(p: int, order: int) -> dict:
    """An independent reduction: the five Gaussian variables (C, and the transverse relative
    velocity) expanded together, as the a2-only :func:`moments.kernel` does, with the
    product weight of the Sonine coefficients a2 … a_order (no factorisation)."""
    x, y, z, u, v, g, e = sp.symbols("X Y Z u v g e", real=True)
    a = sp.symbols(f"b2:{order + 1}", real=True)
    gens = (x, y, z, u, v, g, e, *a)
    c1 = (x + u / 2, y + v / 2, z - g / 2)
    c2 = (x - u / 2, y - v / 2, z + g / 2)
    kick = (1 + e) * g / 2
    c1s = (c1[0], c1[1], c1[2] + kick)
    c2s = (c2[0], c2[1], c2[2] - kick)

    def sq(w):
        return sp.Poly(sum(wi**2 for wi in w), *gens, domain="QQ")

    def s(k, w):
        out = sp.Poly(0, *gens, domain="QQ")
        for j, coef in enumerate(sonine.sonine_coefficients(k)):
            out += sq(w) ** j * sp.Rational(coef.numerator, coef.denominator)
        return out

    one = sp.Poly(1, *gens, domain="QQ")
    w1, w2 = one, one
    for k, ak in zip(range(2, order + 1), a, strict=True):
        w1 += sp.Poly(ak, *gens, domain="QQ") * s(k, c1)
        w2 += sp.Poly(ak, *gens, domain="QQ") * s(k, c2)
    q = p // 2
    full = w1 * w2 * (sq(c1s) ** q + sq(c2s) ** q - sq(c1) ** q - sq(c2) ** q)
    out = {}
    for mon, coef in full.terms():
        ex, ey, ez, eu, ev, eg, ee = mon[:7]
        if ex % 2 or ey % 2 or ez % 2 or eu % 2 or ev % 2:
            continue
        value = Fraction(int(coef.p), int(coef.q))
        for power in (ex, ey, ez):  # variance 1/4
            value *= Fraction(double_factorial(power - 1), 4 ** (power // 2))
        for power in (eu, ev):  # variance 1
            value *= double_factorial(power - 1)
        key = (tuple(mon[7:]), ee, eg)
        out[key] = out.get(key, Fraction(0)) - value
    return {k: v for k, v in out.items() if v != 0}


@pytest.mark.parametrize("p", [2, 4, 6, 8])
@pytest.mark.slow
def test_order_two_kernel_is_the_a2_kernel(p):
    expected = {((n,), j, m): v for (n, j, m), v in moments.kernel(p).items()}
    assert moments.sonine_kernel(p, 2) == expected


@pytest.mark.parametrize(("p", "order"), [(2, 3), (4, 3)])
@pytest.mark.slow
def test_kernels_against_the_unfactorised_reduction(p, order):
    assert moments.sonine_kernel(p, order) == brute_force_kernel(p, order)


def test_frequency_kernel_of_order_two_and_elastic_limits():
    expected = {((n,), j, m): v for (n, j, m), v in moments.frequency_kernel().items()}
    assert moments.sonine_frequency_kernel(2) == expected
    # ε = 1 with a Maxwellian: every μ_p vanishes (collisions conserve the Maxwellian)
    for order in (3, 4):
        for p in range(2, 2 * order + 1, 2):
            zero = np.zeros(order - 1)
            assert moments.mu_sonine(p, zero, 1.0) == pytest.approx(0.0, abs=1e-12)
    # elastic μ2 = 0 for any distribution (energy is conserved)
    assert moments.mu_sonine(2, [0.1, -0.05, 0.02], 1.0) == pytest.approx(0.0, abs=1e-13)
    # ... and so is the scaling state at ε = 1
    assert np.allclose(hierarchy.scaling_state(1.0, 4, linear=False).a, 0.0, atol=1e-14)


def test_mu2_linear_terms_are_the_literatures():
    # μ2 = √(2π)(1 − ε²)(1 + 3a2/16 + a3/64 + …) (Brilliantov & Pöschel, EPL 73, 424 (2006))
    kern = moments.sonine_kernel(2, 3)
    eps = 0.7
    poly = moments.sonine_polynomial(
        kern, moments.maxwell_integrals(moments.kernel_pairs(kern), eps)
    )
    unit = math.sqrt(2 * math.pi) * (1 - eps**2)
    grad = poly.gradient([0.0, 0.0]) / unit
    assert grad == pytest.approx([3 / 16, 1 / 64], rel=1e-13)
    assert poly([0.0, 0.0]) == pytest.approx(unit, rel=1e-14)


def test_moments_with_a3_and_a4_against_monte_carlo():
    """Independent route: sample c1, c2 from the Maxwellian, weight by the product of
    1 + a2 S2 + a3 S3 + a4 S4 of both, e uniform on the sphere."""
    rng = np.random.default_rng(7)
    n = 400_000
    c1 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    c2 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    e = rng.normal(size=(n, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    a = [0.08, -0.04, 0.02]
    proj = np.einsum("ij,ij->i", c1 - c2, e)
    g = np.abs(proj)

    def weight(c):
        x = (c**2).sum(1)
        return 1 + sum(ak * sonine.sonine(k, x) for k, ak in zip((2, 3, 4), a, strict=True))

    w = weight(c1) * weight(c2)
    for model, v0 in ((gg.Constant(0.8), 1.0), (gg.Viscoelastic(0.2), 1.3)):
        eps = model(g * v0)
        kick = 0.5 * (1 + eps)[:, None] * proj[:, None] * e
        c1s, c2s = c1 - kick, c2 + kick
        for p in (2, 4, 6, 8):
            dpsi = ((c1s**2).sum(1)) ** (p / 2) + ((c2s**2).sum(1)) ** (p / 2)
            dpsi -= ((c1**2).sum(1)) ** (p / 2) + ((c2**2).sum(1)) ** (p / 2)
            sample = -0.5 * 4 * math.pi * (proj < 0) * g * w * dpsi
            est, err = sample.mean(), sample.std() / math.sqrt(n)
            assert moments.mu_sonine(p, a, model, v0=v0) == pytest.approx(est, abs=4 * err), (
                model,
                p,
            )


def test_collision_frequency_of_order_three():
    # relative collision frequency = ⟨|c12|⟩ of the weighted distribution / Maxwellian's:
    # by Monte Carlo
    rng = np.random.default_rng(3)
    n = 1_000_000
    c1 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    c2 = rng.normal(scale=math.sqrt(0.5), size=(n, 3))
    a = [0.1, -0.06]

    def weight(c):
        x = (c**2).sum(1)
        return 1 + a[0] * sonine.sonine(2, x) + a[1] * sonine.sonine(3, x)

    rel = np.linalg.norm(c1 - c2, axis=1)
    sample = rel * weight(c1) * weight(c2) / rel.mean()
    freq = moments.sonine_frequency_kernel(3)
    poly = moments.sonine_polynomial(freq, moments.maxwell_integrals(moments.kernel_pairs(freq)))
    ratio = poly(a) / poly([0.0, 0.0])
    assert ratio == pytest.approx(sample.mean(), abs=4 * sample.std() / math.sqrt(n))
    # order 2 agrees with the a2-only form
    freq2 = moments.sonine_frequency_kernel(2)
    poly2 = moments.sonine_polynomial(freq2, moments.maxwell_integrals(moments.kernel_pairs(freq2)))
    assert moments.frequency_ratio(0.1) == pytest.approx(poly2([0.1]) / poly2([0.0]), rel=1e-14)


@pytest.mark.parametrize("eps", [0.95, 0.8, 0.5, 0.3])
def test_order_two_linear_scaling_state_is_van_noije_ernst(eps):
    assert kinetics.scaling_state(eps, order=2).a2 == pytest.approx(
        moments.haff_a2(eps), rel=1e-12, abs=1e-15
    )


@pytest.mark.parametrize(("eps", "order"), [(0.9, 3), (0.7, 3), (0.5, 4)])
def test_quadratic_scaling_state_is_where_the_time_evolution_goes(eps, order):
    """Root finding against the late times of an integration of the same equations."""
    state = kinetics.scaling_state(eps, order=order, linear=False)
    t = np.array([0.0, 10.0, 1e3, 1e5])
    sol = kinetics.solve(t=t, model="constant", epsilon=eps, order=order)
    late = [sol.coefficient(k)[-1] for k in range(2, order + 1)]
    assert late == pytest.approx(list(state.a), rel=1e-8, abs=1e-11)
    assert state.variant == "quadratic" and state.order == order
    # the linear variant differs from it by second-order terms only
    lin = kinetics.scaling_state(eps, order=order, linear=True)
    assert abs(lin.a2 - state.a2) < 20 * max(abs(x) for x in state.a) ** 2


def test_sensitivity_to_the_next_coefficient_by_finite_differences():
    eps, order = 0.8, 3
    state = kinetics.scaling_state(eps, order=order, linear=False)
    eq = hierarchy.constant_equations(eps, order, coefficients=order + 1)
    from scipy import optimize

    def fixed_next(h):
        sol = optimize.root(lambda a: eq.residual(np.append(a, h)), np.array(state.a), tol=1e-15)
        return sol.x

    h = 1e-5
    slope = (fixed_next(h) - fixed_next(-h)) / (2 * h)
    assert slope == pytest.approx(state.sensitivity, rel=1e-6)
    assert np.allclose(fixed_next(0.0), state.a, atol=1e-14)
    bound = state.truncation_bound(-0.002)
    assert bound == pytest.approx(np.abs(state.sensitivity) * 0.002)


def test_higher_orders_converge_at_weak_dissipation():
    """ε = 0.95: each order changes a2 less than the one before (a4 ≪ a3 ≪ a2)."""
    a2 = [kinetics.scaling_state(0.95, order=o, linear=False).a2 for o in (2, 3, 4, 5)]
    steps = np.abs(np.diff(a2))
    assert steps[0] > steps[1] > steps[2]
    states = [kinetics.scaling_state(0.95, order=5, linear=False).a[k] for k in range(4)]
    assert abs(states[0]) > abs(states[1]) > abs(states[2]) > abs(states[3])


@pytest.mark.slow
def test_time_evolution_of_order_three_against_another_integrator():
    delta = 0.1
    t = np.geomspace(0.01, 300.0, 8)
    sol = kinetics.solve(delta, t, "full", order=3)
    # an independent integration in t itself by Radau, with μ_p summed from the exact kernels
    # at each step by quadrature (no tabulation)
    kerns = [moments.sonine_kernel(p, 3) for p in (2, 4, 6)]
    pairs = set().union(*(moments.kernel_pairs(k) for k in kerns))
    freq = moments.sonine_frequency_kernel(3)
    fpoly = moments.sonine_polynomial(freq, moments.maxwell_integrals(moments.kernel_pairs(freq)))
    n_mat, nu0 = hierarchy.moment_matrix(3)

    def rhs(_t, y):
        u, a = y[0], y[1:3]
        model = gg.Viscoelastic(delta * (2 * u) ** 0.1, method="exact")
        ints = moments.quadrature_integrals(model, pairs, n_nodes=60)
        mus = [moments.sonine_polynomial(k, ints)(a) for k in kerns]
        b = math.sqrt(u) / math.sqrt(8 * math.pi)
        mom = nu0 + n_mat @ a
        f = np.array([4 / 3 * mus[0] * mom[0] - mus[1], 2 * mus[0] * mom[1] - mus[2]])
        return [
            -2 / 3 * b * u * mus[0],
            *(b * np.linalg.solve(n_mat, f)),
            math.sqrt(u) * fpoly(a) / fpoly([0, 0]),
        ]

    ref = solve_ivp(rhs, (0, t[-1]), [1.0, 0, 0, 0], "Radau", t_eval=t, rtol=1e-9, atol=1e-12)
    assert sol.u == pytest.approx(ref.y[0], rel=1e-7)
    assert sol.a2 == pytest.approx(ref.y[1], abs=1e-8)
    assert sol.a3 == pytest.approx(ref.y[2], abs=1e-8)
    assert sol.collisions_per_particle == pytest.approx(ref.y[3], rel=1e-7)


def test_order_three_solution_object():
    t = np.array([0.0, 1.0, 100.0])
    sol = kinetics.solve(0.1, t, "full", order=3)
    ds = sol.to_dataset()
    assert "a3" in ds and ds.attrs["order"] == 3
    assert np.array_equal(ds.a3.values, sol.a3)
    assert sol.a3[0] == 0.0 and sol.a3[-1] < 0
    with pytest.raises(AttributeError, match="order=4"):
        _ = sol.a4
    two = kinetics.solve(0.1, t, "full")
    with pytest.raises(AttributeError, match="order 2 has no a3"):
        _ = two.a3
    # order 2 is untouched by the new path: the same numbers as before the option existed
    assert two.order == 2 and "a3" not in two.to_dataset()
    # the first-approximation D of an order-3 solution: its a2 enters, close to order 2's
    from granulargas.theory import diffusion

    d3, d2 = diffusion.diffusion_coefficient(sol), diffusion.diffusion_coefficient(two)
    assert d3 == pytest.approx(d2, rel=2e-3) and not np.array_equal(d3, d2)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: kinetics.scaling_state(0.9, order=1), "order"),
        (lambda: kinetics.scaling_state(0.9, order=6), "order"),
        (lambda: kinetics.scaling_state(1.2), "epsilon"),
        (lambda: kinetics.scaling_state(gg.Viscoelastic(0.1)), "no scaling state"),
        (lambda: kinetics.scaling_state(0.9, linear="yes"), "linear"),
        (lambda: kinetics.solve(0.1, [0, 1], "paper", order=3), "order must be 2"),
        (lambda: kinetics.solve(0.1, [0, 1], "full", order=7), "order"),
        (lambda: moments.mu_sonine(4, [0.1] * 6, 0.9), "a must hold"),
        (lambda: moments.sonine_kernel(3, 3), "even"),
        (lambda: moments.sonine_kernel(12, 3), "p"),
        (lambda: moments.mu_sonine(2, [0.1], True), "not a bool"),
        (lambda: hierarchy.scaling_table(orders=()), "orders"),
        (lambda: hierarchy.scaling_table([[0.5]]), "epsilons"),
        (lambda: hierarchy.scaling_table([0.0, 0.5]), "epsilons"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_scaling_table():
    ds = hierarchy.scaling_table([0.9, 0.5], orders=(2, 3))
    assert ds.a2.shape == (2, 2, 2)
    assert np.isnan(ds.a3.sel(order=2)).all() and np.isfinite(ds.a3.sel(order=3)).all()
    assert float(ds.a2.sel(epsilon=0.9, order=2, variant="linear")) == pytest.approx(
        moments.haff_a2(0.9), rel=1e-12
    )
