"""Kinetic theory: the solver, the analytic forms inside their windows, self-diffusion."""

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granulargas import constants as K
from granulargas import diffusion as D
from granulargas import kinetics as KT
from granulargas import moments as M

T = np.concatenate([[0.0], np.logspace(-3, 8, 300)])


@given(st.floats(0.05, 1.0), st.floats(-0.05, 0.05), st.floats(1e-4, 0.3))
def test_temperature_equation_is_the_papers(u, a2, delta):
    # eq. genseteq1 as printed (its coefficients follow from the A table, which agrees)
    tau0 = KT.tau0(delta)
    printed = -(1 / tau0) * u**1.6 * (5 / 3 + 2 / 5 * a2 + 7 / 500 * a2**2) + (
        1 / tau0
    ) * K.Q1 * delta * u**1.7 * (5 / 3 + 119 / 240 * a2 + 1547 / 128000 * a2**2)
    m2, _ = KT._mu_paper(delta * (2 * u) ** 0.1, a2)
    ours = -2 / 3 / math.sqrt(8 * math.pi) * u**1.5 * m2
    assert ours == pytest.approx(printed, rel=1e-12)


def test_solution_object_and_dataset():
    sol = KT.solve(0.1, T[:50])
    assert sol.u[0] == 1.0 and sol.a2[0] == 0.0 and sol.t.shape == sol.u.shape == (50,)
    ds = sol.to_dataset()
    assert set(ds.data_vars) >= {"u", "a2", "collisions_per_particle", "mu2", "mu4"}
    assert ds.attrs["delta"] == 0.1 and ds.attrs["model"] == "paper" and "git_revision" in ds.attrs
    assert np.all(np.diff(sol.u) < 0) and np.all(np.diff(sol.collisions_per_particle) > 0)


def test_the_grid_of_t_0_alone_is_the_initial_state():
    # an empty span once left LSODA looping without end
    cases = (
        {"delta": 0.1, "model": "full"},
        {"delta": 0.1, "model": "full", "order": 3},
        {"model": "constant", "epsilon": 0.8},
        {"delta": 0.1, "model": "paper"},
    )
    for kw in cases:
        sol = KT.solve(t=[0.0], **kw)
        assert sol.u.tolist() == [1.0] and sol.a2.tolist() == [0.0], kw
        assert sol.collisions_per_particle.tolist() == [0.0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(delta=-0.1, t=[0, 1]), "delta"),
        (dict(delta=math.nan, t=[0, 1]), "delta"),
        (dict(delta=0.1, t=[0, 2, 1]), "increasing"),
        (dict(delta=0.1, t=[0, math.nan]), "t"),
        (dict(delta=0.1, t=[-1, 1]), "t"),
        (dict(delta=0.1, t=[]), "t"),
        (dict(delta=0.1, t=[0, 1], model="other"), "model"),
        (dict(t=[0, 1], model="constant"), "epsilon"),
        (dict(t=[0, 1], model="constant", epsilon=1.5), "epsilon"),
        (dict(t=[0, 1]), "delta"),
        (dict(delta=0.1, t=[0, 1], u0=0.0), "u0"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        KT.solve(**kwargs)


@pytest.mark.parametrize("delta", [1e-4, 1e-3, 0.03, 0.3])
@pytest.mark.slow
def test_solution_against_a_different_integrator_to_1e8(delta):
    # LSODA (the solver) against Radau at tighter tolerance, over 0 … 1e8 τ_c(0)
    from scipy.integrate import solve_ivp

    sol = KT.solve(delta, T)

    def rhs(s, y):
        u = math.exp(y[0])
        m2, m4 = KT._mu_paper(delta * (2 * u) ** 0.1, y[1])
        b = math.sqrt(u / (8 * math.pi)) * math.exp(s)
        return [-2 / 3 * b * m2, b * (4 / 3 * m2 * (1 + y[1]) - 4 / 15 * m4)]

    ref = solve_ivp(
        rhs,
        (0, np.log1p(T[-1])),
        [0.0, 0.0],
        method="Radau",
        t_eval=np.log1p(T),
        rtol=1e-13,
        atol=1e-15,
    )
    assert np.max(np.abs(sol.u / np.exp(ref.y[0]) - 1)) < 1e-8
    assert np.max(np.abs(sol.a2 - ref.y[1])) < 1e-9


@pytest.mark.validation
@pytest.mark.parametrize(("delta", "t_max"), [(0.1, 10.0), (0.01, 6.0)])
def test_solution_against_mpmath(delta, t_max):
    # the same equations in t (not ln(1+t)), 30 digits, mpmath's Taylor solver, with the
    # units of the tables recomputed in mpmath from their closed forms
    times = np.array([0.5, 2.0, t_max])
    sol = KT.solve(delta, np.concatenate([[0.0], times]))
    a, b = M.moment_coefficients_exact()
    with mp.workdps(30):
        c1 = (
            mp.gamma(mp.mpf(3) / 5)
            * mp.sqrt(mp.pi)
            / (
                mp.mpf(2) ** (mp.mpf(1) / 5)
                * mp.mpf(5) ** (mp.mpf(2) / 5)
                * mp.gamma(mp.mpf(21) / 10)
            )
        )
        root = mp.sqrt(2 * mp.pi)
        units = [
            root,
            2 * root * mp.mpf(2) ** (mp.mpf(1) / 10) * mp.gamma(mp.mpf(21) / 10) * c1,
            root * mp.mpf(2) ** (mp.mpf(1) / 5) * mp.gamma(mp.mpf(16) / 5) * c1**2,
        ]

        def table(t):
            return {k: mp.mpf(v.numerator) / v.denominator * units[k[0]] for k, v in t.items()}

        ta, tb = table(a), table(b)
        dl = mp.mpf(delta)

        def f(_t, y):
            u, a2 = y
            dp = dl * (2 * u) ** (mp.mpf(1) / 10)
            m2 = sum(ta[(k, n)] * dp**k * a2**n for k in range(3) for n in range(3))
            m4 = sum(tb[(k, n)] * dp**k * a2**n for k in range(3) for n in range(3))
            bb = mp.sqrt(u / (8 * mp.pi))
            return [-2 * bb * u * m2 / 3, bb * (4 * m2 * (1 + a2) / 3 - 4 * m4 / 15)]

        ode = mp.odefun(f, 0, [mp.mpf(1), mp.mpf(0)])
        for i, tt in enumerate(times, start=1):
            u_ref, a_ref = ode(tt)
            assert sol.u[i] == pytest.approx(float(u_ref), rel=1e-9)
            assert sol.a2[i] == pytest.approx(float(a_ref), abs=1e-11)


def test_linear_theory_inside_its_window():
    delta = 1e-3
    sol = KT.solve(delta, T)
    lin = KT.a2_linear(T, delta)
    assert np.max(np.abs(sol.a2 - lin)) < 5 * delta**2
    assert np.max(np.abs(sol.u / KT.u_first_order(T, delta) - 1)) < 5 * delta**2
    assert np.max(np.abs(sol.u / KT.u_zero_order(T, delta) - 1)) > 10 * delta**2  # u1 matters


def test_short_and_long_time_limits_of_the_linear_solution():
    delta = 1e-3
    tau = KT.tau0(delta)
    short = np.array([0.1, 1.0, 5.0, 20.0])  # τ_c(0) ≪ t ≪ τ0 ≈ 1800
    assert np.allclose(KT.a2_linear(short, delta), KT.a2_short_time(short, delta), rtol=2e-2)
    long = tau * np.array([1e4, 1e5, 1e6])
    assert np.allclose(KT.a2_linear(long, delta), KT.a2_long_time(long, delta), rtol=1e-4)
    assert np.allclose(
        KT.u1_long_time(long, delta),
        (KT.u_first_order(long, delta) - KT.u_zero_order(long, delta)) / delta,
        rtol=2e-3,
    )


@pytest.mark.parametrize("delta", [1e-5, 1e-4, 3e-3])
def test_linear_a2_without_overflow_against_mpmath(delta):
    times = np.array([0.3, 10.0, 1e4, 1e9])
    ours = KT.a2_linear(times, delta)
    assert np.all(np.isfinite(ours))
    with mp.workdps(40):
        z0 = 1 / (mp.mpf(K.Q0) * delta)
        for tt, val in zip(times, ours, strict=True):
            z = z0 * (1 + mp.mpf(tt) / KT.tau0(delta)) ** (mp.mpf(1) / 6)
            ref = -mp.mpf(12) / 5 * mp.exp(-z) * (mp.ei(z) - mp.ei(z0))
            assert val == pytest.approx(float(ref), rel=1e-12)


def test_collisions_per_particle():
    delta = 1e-3
    sol = KT.solve(delta, T)
    zero = KT.collisions_zero_order(T, delta)
    # they differ at first order in δ (u1 and the a2 term of the collision frequency)
    assert np.allclose(sol.collisions_per_particle[1:], zero[1:], rtol=2 * delta)
    # d𝒩/dt ∝ t^{-5/6} at t ≫ τ0 (𝒩 ∝ t^{1/6}): measured exponent of the increments
    late = T > 1e2 * KT.tau0(delta)
    rate = np.diff(sol.collisions_per_particle[late]) / np.diff(T[late])
    mid = np.sqrt(T[late][1:] * T[late][:-1])
    slope = np.polyfit(np.log(mid), np.log(rate), 1)[0]
    assert slope == pytest.approx(-5 / 6, abs=0.01)


def test_constant_restitution():
    eps = 0.8
    sol = KT.solve(t=T[T < 1e5], model="constant", epsilon=eps)
    # a2 relaxes to the root of 5 μ2 (1 + a2) = μ4 (with the a2² terms), near van Noije–Ernst
    c2, c4 = M.mu_constant_polynomial(2, eps), M.mu_constant_polynomial(4, eps)
    roots = np.roots(
        np.polynomial.polynomial.polysub(c4, 5 * np.polynomial.polynomial.polymul(c2, [1, 1]))[::-1]
    )
    steady = roots[np.argmin(np.abs(roots - M.haff_a2(eps)))].real
    assert sol.a2[-1] == pytest.approx(steady, abs=1e-9)
    assert steady == pytest.approx(M.haff_a2(eps), abs=2e-4)
    # Haff's law: u ∝ t^{-2}; measured exponent
    late = sol.t > 1e3
    slope = np.polyfit(np.log(sol.t[late]), np.log(sol.u[late]), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.01)
    # and the amplitude with γ0 = (1 − ε²)/6 (1 + 3a2/16 + ...) at the steady a2
    assert sol.u[-1] / KT.haff_u(sol.t[-1:], eps, a2=steady)[0] == pytest.approx(1, rel=2e-3)


def test_full_model_moments_table_is_accurate():
    delta = 0.25
    full = KT._FullMoments(delta, "force", delta * 2**0.1)
    import granulargas as gg

    for dp in (0.0, 1e-3, 0.05, 0.2, delta * 2**0.1):
        m2, m4 = full(dp, 0.03)
        model = gg.Viscoelastic(dp)
        assert m2 == pytest.approx(M.mu(2, 0.03, model), rel=1e-10, abs=1e-13)
        assert m4 == pytest.approx(M.mu(4, 0.03, model), rel=1e-10, abs=1e-13)


def test_full_model_agrees_with_paper_at_small_delta():
    for delta in (1e-3, 1e-2):
        full = KT.solve(delta, T, model="full")
        paper = KT.solve(delta, T)
        # the paper's model is the full one expanded to second order in δ': they differ
        # beyond it (δ'^{5/2} terms of the force end, δ'^3), far below δ² in a2
        assert np.max(np.abs(full.a2 - paper.a2)) < delta**2
        assert np.max(np.abs(full.u / paper.u - 1)) < 0.1 * delta


def test_diffusion_prefactor_is_not_the_printed_one():
    delta = 1e-4
    tau = KT.tau0(delta)
    x = np.array([1e5, 1e6])
    sol = KT.solve(delta, np.concatenate([[0.0], x * tau]))
    d = D.diffusion_coefficient(sol)[1:]
    measured = (d - (1 + x) ** (-5 / 6)) / (delta / (1 + x))
    assert measured == pytest.approx([D.K_D, D.K_D], abs=2e-3)
    assert abs(measured[-1] - K.D_PREFACTOR_PAPER) > 0.1


def test_mean_square_displacement():
    # elastic check of the integration: D = D0, ⟨Δr²⟩ = 6 t
    sol = KT.solve(t=np.array([0.0, 1.0, 1e3]), model="constant", epsilon=1.0)
    assert D.msd(sol) == pytest.approx([0.0, 6.0, 6e3], rel=1e-9)
    # viscoelastic: ⟨Δr²⟩ ∝ t^{1/6} for t ≫ τ0
    delta = 1e-2
    t = np.logspace(5, 8, 7) * KT.tau0(delta) / 1e2
    sol = KT.solve(delta, np.concatenate([[0.0], t]))
    r2 = D.msd(sol)[1:]
    # the increments: d⟨Δr²⟩/dt = 6 D ∝ t^{-5/6}, i.e. ⟨Δr²⟩ ∝ t^{1/6} + const
    rate = np.diff(r2) / np.diff(t)
    slope = np.polyfit(np.log(np.sqrt(t[1:] * t[:-1])), np.log(rate), 1)[0]
    assert slope == pytest.approx(-5 / 6, abs=0.02)
    # constant ε: ⟨Δr²⟩ ∝ log t
    t = np.logspace(3, 7, 5)
    sol = KT.solve(t=np.concatenate([[0.0], t]), model="constant", epsilon=0.9)
    r2 = D.msd(sol)[1:]
    assert np.allclose(
        np.diff(r2) / np.diff(np.log(t)), np.diff(r2)[0] / np.diff(np.log(t))[0], rtol=0.02
    )


@settings(max_examples=20)
@given(st.floats(0.1, 1.0), st.floats(-0.02, 0.02), st.floats(1e-4, 1e-2))
def test_tau_v_first_order_form_against_collision_integral(u, a2, delta):
    import granulargas as gg

    exact = M.tau_v_ratio(a2, gg.Viscoelastic(delta, method="series"), v0=math.sqrt(2 * u))
    first = 1 + 3 / 16 * a2 - 4 * K.Q0 * delta * u**0.1
    # they agree to second order in a2 and δ
    assert exact == pytest.approx(
        first, abs=0.02 * a2**2 + 5 * delta**2 + 5 * abs(a2) * delta + 1e-13
    )


def test_a2_features_on_known_curves():
    t = np.linspace(0.0, 10.0, 2001)
    a2 = np.sin(t)  # maxima at π/2 + 2πk, minima at 3π/2 + 2πk, zeros at kπ
    f = KT.a2_features(t, a2)
    assert [e[2] for e in f.extrema] == ["max", "min", "max"]
    assert [e[0] for e in f.extrema] == pytest.approx(
        [math.pi / 2, 1.5 * math.pi, 2.5 * math.pi], abs=1e-4
    )
    assert f.sign_changes == pytest.approx([math.pi, 2 * math.pi, 3 * math.pi], abs=1e-6)
    assert [s[0] for s in f.stages] == ["fast", "intermediate", "slow"]
    with pytest.raises(ValueError, match="shapes"):
        KT.a2_features(t, a2[:-1])


def test_stages_of_the_paper_equations():
    grid = np.concatenate([[0.0], np.logspace(-2, 8, 1500)])
    # δ = 0.16: positive first maximum within a few collisions, sign change, negative minimum
    f = KT.a2_features(grid, KT.solve(0.16, grid).a2)
    (t1, a1, k1), (t2, a2, k2) = f.extrema
    assert k1 == "max" and a1 > 0 and 1 < t1 < 10
    assert k2 == "min" and a2 < 0 and t2 > 100
    assert len(f.sign_changes) == 1 and t1 < f.sign_changes[0] < t2
    # δ = 0.1: no positive maximum
    f = KT.a2_features(grid, KT.solve(0.1, grid).a2)
    assert [e[2] for e in f.extrema] == ["min"] and not f.sign_changes


def test_comparison_table_exponents():
    from granulargas.report import kinetics as R

    tab = R.comparison_tables()
    assert tab["const_lnT_per_N"] == pytest.approx(tab["const_lnT_per_N_theory_a2"], rel=1e-6)
    assert tab["const_lnT_per_N"] == pytest.approx(tab["const_lnT_per_N_paper_text"], rel=1e-2)
    assert abs(tab["const_lnT_per_N"] - tab["const_lnT_per_N_paper_table"]) > 0.2
    assert tab["visc_T_vs_N_exponent"] == pytest.approx(-10, abs=0.3)
    # the local exponent follows the zero-order form −10 (1 − (1 + t/τ0)^{-1/6}) there
    assert tab["visc_T_vs_N_exponent"] == pytest.approx(tab["visc_T_vs_N_expected_local"], abs=0.15)
    assert tab["visc_r2_vs_N_exponent"] == pytest.approx(1, abs=0.02)
    assert tab["visc_T_vs_TT_exponent"] == pytest.approx(-1, abs=1e-9)
    assert tab["visc_r2_vs_TT_exponent"] == pytest.approx(0.1, abs=0.005)


def test_remaining_closed_forms():
    delta = 1e-4
    tau = KT.tau0(delta)
    x = np.array([1e5, 1e6])
    sol = KT.solve(delta, np.concatenate([[0.0], x * tau]))
    d_num = D.diffusion_coefficient(sol)[1:]
    # D_long_time uses (t/τ0)^{-5/6}; at x = 1e6 the (1+x) difference is below δ/x
    assert D.D_long_time(x * tau, delta) == pytest.approx(d_num, rel=2e-5)
    # constant ε: the paper's Maxwellian ⟨Δr²⟩ ∝ ln(1 + γ0 t), against the solution with a2
    t = np.array([0.0, 10.0, 1e3, 1e5])
    const = KT.solve(t=t, model="constant", epsilon=0.8)
    # they differ by the a2 correction of τ_v and of the cooling rate, −(3/16)·a2 ≈ 0.24 %
    assert D.msd(const)[1:] == pytest.approx(D.msd_constant(t, 0.8)[1:], rel=6e-3)
    assert D.tau_v_constant(0.25, 0.6) == pytest.approx(2 * 1.5 * 0.25**-0.5 / 1.6)
    assert KT.temperature_time(np.array([0.5, 0.1])) == pytest.approx([2.0, 10.0])
    # the two tail forms: same time dependence, coefficients b and b/2 (docs/errata.md N2)
    tt = np.array([10.0, 1e4])
    paper, derived = KT.tail_exponent(tt, 0.01), KT.tail_exponent(tt, 0.01, form="derived")
    assert paper / derived == pytest.approx([2.0, 2.0], rel=1e-12)
    assert paper[0] == pytest.approx(K.B_TAIL / 0.01 * (1 + 10 / KT.tau0(0.01)) ** (1 / 6))
    assert KT.tail_exponent_constant(0.8) == pytest.approx(3 * math.sqrt(math.pi / 2) / 0.36)


def test_full_model_at_vanishing_delta():
    # δ = 0 is elastic: u and a2 stay exactly 1 and 0; tiny δ does not stall the solver
    sol = KT.solve(0.0, T, model="full")
    assert np.all(sol.u == 1.0) and np.all(sol.a2 == 0.0)
    tiny = KT.solve(1e-6, T, model="full")
    paper = KT.solve(1e-6, T)
    assert np.max(np.abs(tiny.u / paper.u - 1)) < 1e-8


def test_diffusion_uses_each_models_tau_v():
    import granulargas as gg

    t = np.array([0.0, 5.0, 50.0])
    full = KT.solve(0.3, t, model="full")
    dp = 0.3 * (2 * full.u) ** 0.1
    ratio = [M.tau_v_ratio(a, gg.Viscoelastic(d), v0=1.0) for d, a in zip(dp, full.a2, strict=True)]
    assert D.diffusion_coefficient(full) == pytest.approx(np.sqrt(full.u) / ratio, rel=1e-9)
    const = KT.solve(t=t, model="constant", epsilon=0.7)
    ratio = [M.tau_v_ratio(a, gg.Constant(0.7)) for a in const.a2]
    assert D.diffusion_coefficient(const) == pytest.approx(np.sqrt(const.u) / ratio, rel=1e-12)


def test_msd_long_time_form():
    delta = 1e-3
    x = np.array([1e4, 1e5, 1e6])
    sol = KT.solve(delta, np.concatenate([[0.0], x * KT.tau0(delta)]))
    num = D.msd(sol)[1:]
    # the asymptotic form misses a constant; its increments must agree
    assert np.diff(num) == pytest.approx(
        np.diff(D.msd_long_time(x * KT.tau0(delta), delta)), rel=1e-4
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: KT.solve(0.1, [0, 1], epsilon=0.8), "epsilon"),
        (lambda: KT.solve(0.1, [0, 1], model="constant", epsilon=0.8), "delta"),
        (lambda: KT.solve(0.7, [0, 1]), "delta"),
        (lambda: KT.u_first_order([0, 1], 0.01, n_grid=2), "n_grid"),
        (lambda: M.mu(2, 0.0, lambda v: np.full_like(v, np.nan)), "finite"),
        (lambda: M.mu(2, 0.0, lambda v: np.ones_like(v), n_nodes=2.5), "n_nodes"),
        (lambda: D.tau_v(np.ones(3), np.ones(2) * 0.1, 0.1), "broadcast"),
        (lambda: KT.a2_features([0, 1, 2], [0.0, 0.1]), "shapes"),
    ],
)
def test_more_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_long_time_a2_against_the_numerical_solution():
    # a2 → −h δ (t/τ0)^{-1/6}: the relative deviation is O(δ) (second order of the theory)
    for delta in (1e-4, 1e-3):
        x = np.array([1e3, 1e4, 1e5])
        t = x * KT.tau0(delta)
        sol = KT.solve(delta, np.concatenate([[0.0], t]))
        assert np.max(np.abs(sol.a2[1:] / KT.a2_long_time(t, delta) - 1)) < 4 * delta
