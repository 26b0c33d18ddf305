"""The kinetic theory of a driven gas (granulargas.theory.driven and kinetics.solve's drive=,
kinetics.steady_state), each result held against an independent route: the drive's terms
derived from the Fokker–Planck operator with sympy, van Noije & Ernst's closed form, Haff's
law, a long-time integration, the elastic bath, and for viscoelastic spheres the dependence on
δ and ξ0 through δ′ alone and the limit of weak driving."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import granulargas as gg
from granulargas import forcing
from granulargas.theory import asymptotics, constants, driven, kinetics

ROOT = Path(__file__).resolve().parents[1]


def van_noije_ernst(eps: float) -> float:
    """a2 of the white-noise steady state in 3D, van Noije & Ernst, Granular Matter 1, 57
    (1998)."""
    return 16 * (1 - eps) * (1 - 2 * eps**2) / (241 - 177 * eps + 30 * eps**2 * (1 - eps))


# ---------------------------------------------------------------------------------------------
# the drive's terms, derived from the Fokker–Planck operator
# ---------------------------------------------------------------------------------------------

V, T, GAMMA, XI2 = sp.symbols("v T gamma xi2", positive=True)
A2, A3 = sp.symbols("a2 a3", real=True)


def _sonine(k, x):
    return sp.assoc_laguerre(k, sp.Rational(1, 2), x)


def _gauss(poly) -> sp.Expr:
    """∫ d³v (2πT)^{-3/2} e^{−v²/(2T)} poly(v), ``poly`` a polynomial in v."""
    total = sp.Integer(0)
    for (n,), c in sp.Poly(sp.expand(poly), V).terms():
        # 4π ∫_0^∞ v^{n+2} e^{−v²/(2T)} dv = 4π (2T)^{(n+3)/2} Γ((n+3)/2)/2
        total += (
            c * 4 * sp.pi * (2 * T) ** sp.Rational(n + 3, 2) * sp.gamma(sp.Rational(n + 3, 2)) / 2
        )
    return sp.simplify(total * (2 * sp.pi * T) ** sp.Rational(-3, 2))


def _shape():
    """P(v) of f = (2πT)^{-3/2} e^{−v²/(2T)} P(v), P = 1 + a2 S2 + a3 S3 at x = v²/(2T)."""
    x = V**2 / (2 * T)
    return sp.expand(1 + A2 * _sonine(2, x) + A3 * _sonine(3, x))


def _fokker_planck(p_of_v) -> sp.Expr:
    """Q(v) of γ∇·(v f) + (ξ0²/2)∇²f = (2πT)^{-3/2} e^{−v²/(2T)} Q(v) for isotropic f of
    shape P(v) (d/dv of e^{−v²/2T} P is e^{−v²/2T} D(P), D(P) = P' − vP/T)."""

    def d(q):
        return sp.diff(q, V) - V * q / T

    div = sp.cancel(d(V**3 * p_of_v) / V**2)
    lap = sp.cancel(d(V**2 * d(p_of_v)) / V**2)
    return sp.expand(GAMMA * div + XI2 / 2 * lap)


def test_the_drive_moment_terms_follow_from_the_fokker_planck_operator():
    p_of_v = _shape()
    q = _fokker_planck(p_of_v)
    assert sp.simplify(_gauss(q)) == 0  # the drive conserves the number of particles
    for p in range(1, 5):
        rate = _gauss(V ** (2 * p) * q)
        moment = _gauss(V ** (2 * p) * p_of_v)
        lower = _gauss(V ** (2 * p - 2) * p_of_v)
        expected = -2 * p * GAMMA * moment + p * (2 * p + 1) * XI2 * lower
        assert sp.simplify(rate - expected) == 0, p
        at = {T: sp.Rational(7, 10), A2: sp.Rational(1, 20), A3: sp.Rational(-1, 50),
              GAMMA: sp.Rational(3, 10), XI2: sp.Rational(2, 5)}  # fmt: skip
        got = driven.moment_rate(p, 0.3, 0.4, float(moment.subs(at)), float(lower.subs(at)))
        assert float(got) == pytest.approx(float(rate.subs(at)), rel=1e-13), p


def test_the_drive_rates_of_u_and_the_sonine_coefficients_follow_from_fokker_planck():
    p_of_v = _shape()
    q = _fokker_planck(p_of_v)
    t_rate = sp.simplify(_gauss(V**2 * q) / 3)  # T = ⟨v²⟩/3 (m = 1)
    assert sp.simplify(t_rate - (XI2 - 2 * GAMMA * T)) == 0
    x = V**2 / (2 * T)
    rates = {}
    for k in (2, 3, 4):
        s_k = sp.expand(_sonine(k, x))
        norm = _gauss(s_k**2)
        assert sp.simplify(_gauss(s_k * p_of_v) / norm - {2: A2, 3: A3, 4: 0}[k]) == 0
        # d a_k/dt = d⟨S_k(v²/2T(t))⟩/dt / norm: the change of f and of T inside S_k
        rate = (_gauss(s_k * q) + t_rate * _gauss(sp.diff(s_k, T) * p_of_v)) / norm
        rates[k] = sp.simplify(rate)
    assert sp.simplify(rates[2] + 2 * XI2 / T * A2) == 0
    assert sp.simplify(rates[3] + 3 * XI2 / T * A3) == 0
    assert rates[4] == 0  # no coefficient beyond the distribution's: no truncation error
    drive = forcing.Langevin(0.3, 0.4 / 0.6)
    u, a = 0.7, np.array([0.05, -0.02])
    at = {T: u, A2: a[0], A3: a[1], GAMMA: drive.friction, XI2: drive.noise}
    got = driven.shape_rates(drive, u, a)
    assert got == pytest.approx([float(rates[2].subs(at)), float(rates[3].subs(at))], rel=1e-14)
    log_rate = float((t_rate / T).subs(at))
    assert driven.log_temperature_rate(drive, u) == pytest.approx(log_rate, rel=1e-14)
    assert drive.heating(u) == pytest.approx(float(t_rate.subs(at)), rel=1e-14)


def test_theory_knows_a_drive_by_its_friction_and_noise_only():
    """No switch on the drive's type in the theory: the forcing's classes and their own
    parameters are never named in its code (strings aside)."""
    banned = {"WhiteNoise", "Langevin", "Free", "strength", "bath_temperature", "friction_rate"}
    for rel in ("python/granulargas/theory/driven.py", "python/granulargas/theory/kinetics.py"):
        tree = ast.parse((ROOT / rel).read_text())
        named = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        named |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        assert not (named & banned), (rel, named & banned)


# ---------------------------------------------------------------------------------------------
# constant ε
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99])
def test_linear_order_2_is_van_noije_ernst(eps):
    for strength in (0.1, 3.0):  # for constant ε the shape does not depend on the strength
        state = kinetics.steady_state(gg.Constant(eps), forcing.WhiteNoise(strength), order=2)
        assert state.variant == "linear" and state.order == 2
        assert state.a2 == pytest.approx(van_noije_ernst(eps), abs=1e-15)
    quad = kinetics.steady_state(eps, forcing.WhiteNoise(0.1), order=2, linear=False)
    # the quadratic terms the linear variant drops are of order a2²
    assert abs(quad.a2 - state.a2) <= 0.05 * state.a2**2


@pytest.mark.parametrize("eps", [0.5, 0.8, 0.95])
def test_steady_temperature_of_constant_eps_is_haffs_cooling_balanced(eps):
    """ξ0² = 2γ0 u^{3/2}, Haff's du/dt = −2γ0 u^{3/2} (γ0 from asymptotics.haff_u, with the
    state's a2), and in the Maxwellian approximation the closed form
    u = [3ξ0²/(1 − ε²)]^{2/3}."""
    strength = 0.2

    def haff_rate(a2):
        # u = (1 + γ0 t)^{-2}: γ0 = (u^{-1/2} − 1)/t at any t
        return (asymptotics.haff_u([2.0], eps, a2=a2)[0] ** -0.5 - 1.0) / 2.0

    closed = (3.0 * strength / (1.0 - eps**2)) ** (2.0 / 3.0)
    maxwell = driven.maxwellian_temperature(gg.Constant(eps), forcing.WhiteNoise(strength))
    assert maxwell == pytest.approx(closed, rel=1e-13)
    assert (strength / (2.0 * haff_rate(0.0))) ** (2.0 / 3.0) == pytest.approx(closed, rel=1e-13)
    for order, linear in ((2, True), (2, False), (3, True), (4, False)):
        state = kinetics.steady_state(eps, forcing.WhiteNoise(strength), order=order, linear=linear)
        if order == 2:
            expected = (strength / (2.0 * haff_rate(state.a2))) ** (2.0 / 3.0)
            assert state.u == pytest.approx(expected, rel=1e-13)
        assert state.cooling_rate * state.u == pytest.approx(strength, rel=1e-14)
        assert abs(state.attrs["energy_balance_residual"]) < 1e-14
        assert state.u == pytest.approx(closed, rel=0.02)  # the a_k's share of the cooling


@pytest.mark.parametrize(
    ("law", "drive", "order"),
    [
        (gg.Constant(0.7), forcing.WhiteNoise(0.1), 2),
        (gg.Constant(0.5), forcing.Langevin(0.5, 2.0), 3),
        (gg.Viscoelastic(0.1), forcing.WhiteNoise(0.1), 2),
        (gg.Viscoelastic(0.2), forcing.Langevin(1.0, 0.5), 3),
    ],
    ids=["white-0.7", "langevin-0.5-K3", "visco-white", "visco-langevin-K3"],
)
def test_a_long_time_solution_converges_to_the_steady_state(law, drive, order):
    state = kinetics.steady_state(law, drive, order=order, linear=False)
    t = np.concatenate([[0.0], np.logspace(-2, 30, 60)])
    for u0, a2_0 in ((1.0, 0.0), (5.0 * state.u, 0.05), (0.1 * state.u, -0.05)):
        a3_0 = 0.01 if order > 2 else 0.0
        sol = kinetics.solve(law, t, order=order, drive=drive, u0=u0, a2_0=a2_0, a3_0=a3_0)
        # the initial state (LSODA's output at t = 0 carries a rounding of its own)
        assert sol.u[0] == pytest.approx(u0, rel=1e-14)
        assert sol.a2[0] == pytest.approx(a2_0, rel=1e-14)
        assert sol.u[-1] == pytest.approx(state.u, rel=1e-9)
        assert sol.a2[-1] == pytest.approx(state.a2, rel=1e-7, abs=1e-12)
        if order > 2:
            assert sol.a3[0] == pytest.approx(a3_0, rel=1e-14)
            assert sol.a3[-1] == pytest.approx(state.a3, rel=1e-7, abs=1e-12)
        # the energy balance along the way: ζu = ξ0² − 2γu at the end
        mu2 = sol.mu2[-1]
        zeta = 2.0 / 3.0 * driven.B0 * math.sqrt(sol.u[-1]) * mu2
        assert zeta * sol.u[-1] == pytest.approx(drive.heating(sol.u[-1]), rel=1e-8, abs=1e-13)
    # the collisions per particle grow at the steady collision frequency
    late = t > 1e20
    slope = np.diff(sol.collisions_per_particle[late]) / np.diff(t[late])
    assert slope == pytest.approx(np.full(slope.size, state.collision_frequency), rel=1e-8)


def test_an_elastic_gas_in_a_bath_takes_the_bath_temperature_exactly():
    for friction, bath in ((0.3, 1.7), (1.0, 1.0), (2.5, 0.2)):
        drive = forcing.Langevin(friction, bath)
        for order, linear in ((2, True), (2, False), (3, True), (4, False)):
            state = kinetics.steady_state(gg.Constant(1.0), drive, order=order, linear=linear)
            assert state.u == drive.noise / (2.0 * drive.friction)
            assert abs(state.u - bath) <= 2 * math.ulp(bath)
            assert state.a == (0.0,) * (order - 1)
            assert state.mu2 == 0.0 and state.cooling_rate == 0.0
    t = np.concatenate([[0.0], np.logspace(-2, 4, 30)])
    sol = kinetics.solve(gg.Constant(1.0), t, order=3, drive=forcing.Langevin(1.0, 2.0),
                         u0=0.5, a2_0=0.1, a3_0=-0.05)  # fmt: skip
    assert sol.u[-1] == pytest.approx(2.0, rel=1e-12)
    assert abs(sol.a2[-1]) < 1e-12 and abs(sol.a3[-1]) < 1e-12
    # an inelastic gas in the same bath stays below the bath's temperature
    assert kinetics.steady_state(0.8, forcing.Langevin(1.0, 2.0)).u < 2.0


# ---------------------------------------------------------------------------------------------
# viscoelastic spheres: T_st and a2 depend on ξ0 through δ′
# ---------------------------------------------------------------------------------------------

STRENGTHS = (0.01, 0.1, 1.0)


def test_viscoelastic_steady_states_at_three_strengths():
    law = gg.Viscoelastic(0.1)
    states = [kinetics.steady_state(law, forcing.WhiteNoise(x)) for x in STRENGTHS]
    for x, s in zip(STRENGTHS, states, strict=True):
        assert abs(s.attrs["energy_balance_residual"]) < 1e-14
        assert s.cooling_rate * s.u == pytest.approx(x, rel=1e-14)
        # the constant ε of the same Maxwellian cooling at T_st gives nearly the same T_st,
        # but not the same a2: ε(v) spreads over the impact speeds, which a2 feels
        like = kinetics.steady_state(s.epsilon_effective, forcing.WhiteNoise(x))
        assert like.u == pytest.approx(s.u, rel=2e-3)
        assert 0.1 < abs(like.a2 / s.a2 - 1.0) < 0.3
    # hotter under a stronger drive, and its collisions less elastic (ε falls with the speed)
    assert states[0].u < states[1].u < states[2].u
    eps = [s.epsilon_effective for s in states]
    assert eps[0] > eps[1] > eps[2]


def test_viscoelastic_temperature_grows_monotonically_with_the_strength():
    law = gg.Viscoelastic(0.1)
    strengths = np.logspace(-8, 2, 11)
    states = [kinetics.steady_state(law, forcing.WhiteNoise(float(x))) for x in strengths]
    u = np.array([s.u for s in states])
    assert np.all(np.diff(u) > 0)
    # between the limits u ∝ ξ0^{2/(3/2 + 1/10)} (ε → 1) and u ∝ ξ0^{4/3} (constant ε):
    # the local exponent d ln u / d ln ξ0² lies in (1/1.6, 2/3)
    slope = np.diff(np.log(u)) / np.diff(np.log(strengths))
    assert np.all((slope > 1 / 1.6) & (slope < 2 / 3))


@pytest.mark.parametrize(("order", "linear"), [(2, True), (2, False), (3, False)])
def test_viscoelastic_steady_shape_depends_on_delta_and_strength_through_delta_prime(order, linear):
    """ε(v) = ε(δ v^{1/5}) with v = g (2u)^{1/2}: the μ_p depend on δ and u only through
    δ′ = δ(2u)^{1/10}, so under white noise the a_k are functions of δ′ alone and
    ξ0² ∝ u^{3/2} at fixed δ′: δ → δ/2 and ξ0² → 2^{15} ξ0² give u → 2^{10} u and the same a."""
    one = kinetics.steady_state(gg.Viscoelastic(0.1), forcing.WhiteNoise(0.1), order, linear)
    two = kinetics.steady_state(
        gg.Viscoelastic(0.05), forcing.WhiteNoise(0.1 * 2.0**15), order, linear
    )
    assert two.u == pytest.approx(2.0**10 * one.u, rel=1e-13)
    assert two.a == pytest.approx(one.a, rel=1e-11, abs=1e-15)


def test_weakly_driven_viscoelastic_gas_is_nearly_elastic():
    """ξ0 → 0: T_st → 0, δ′ → 0 and ε → 1, with the first order of the δ′ expansion:
    μ2 = ω0 δ′ in the energy balance, u = [3 ξ0² √(8π)/(2 ω0 δ 2^{1/10})]^{1/1.6}, and
    5μ2 = μ4 to first order, a2 = −(h/2^{1/10}) δ′ (the first-stage a2 = −hδ of the cooling gas,
    constants.H, at δ′ = 2^{1/10} δ): both approached to O(δ′)."""
    delta = 0.1
    law = gg.Viscoelastic(delta)
    for strength in (1e-40, 1e-60):
        s = kinetics.steady_state(law, forcing.WhiteNoise(strength))
        dp = delta * (2.0 * s.u) ** 0.1
        limit = (1.5 * strength / driven.B0 / (constants.OMEGA0 * delta * 2**0.1)) ** (1 / 1.6)
        assert abs(limit / s.u - 1.0) < 2.0 * dp
        assert abs(s.a2 / dp + constants.H / 2**0.1) < 5.0 * dp
        assert 1.0 - s.epsilon_effective < 2.0 * dp


# ---------------------------------------------------------------------------------------------
# solve's drive= and a3_0=, and bad input
# ---------------------------------------------------------------------------------------------


def test_free_drive_leaves_solve_bit_for_bit_unchanged():
    t = np.concatenate([[0.0], np.logspace(-2, 6, 40)])
    for law, order in ((gg.Viscoelastic(0.1), 2), (gg.Constant(0.8), 3)):
        plain = kinetics.solve(law, t, order=order)
        for extra in ({"drive": None}, {"drive": forcing.Free()}, {"a3_0": 0.0}):
            other = kinetics.solve(law, t, order=order, **extra)
            for name in ("u", "a2", "collisions_per_particle", "mu2", "mu4"):
                assert np.array_equal(getattr(plain, name), getattr(other, name)), name
            assert other.attrs.keys() == plain.attrs.keys() and other.drive is None
    paper = kinetics.solve(0.1, t)
    assert np.array_equal(paper.u, kinetics.solve(0.1, t, drive=forcing.Free()).u)


def test_a_driven_solution_records_its_drive_and_resolves():
    t = np.concatenate([[0.0], np.logspace(-2, 3, 20)])
    drive = forcing.WhiteNoise(0.05)
    sol = kinetics.solve(gg.Viscoelastic(0.1), t, order=3, drive=drive, a3_0=0.02)
    assert sol.drive == drive
    ds = sol.to_dataset()
    assert ds.attrs["drive"] == "white-noise" and ds.attrs["drive_strength"] == 0.05
    assert ds.attrs["noise"] == 0.05 and ds.attrs["a3_0"] == 0.02
    again = kinetics.resolve(sol, t)
    assert np.array_equal(again.u, sol.u) and np.array_equal(again.a3, sol.a3)
    paper = kinetics.solve(0.1, t, drive=drive)
    assert paper.drive == drive and paper.u[-1] > kinetics.solve(0.1, t).u[-1]
    assert np.array_equal(kinetics.resolve(paper, t).u, paper.u)


def test_bad_input_is_refused_naming_the_parameter():
    law = gg.Constant(0.8)
    for drive in (None, forcing.Free(), forcing.WhiteNoise(0.0), forcing.Langevin(0.0, 1.0)):
        with pytest.raises(ValueError, match="drive"):
            kinetics.steady_state(law, drive)
    with pytest.raises(ValueError, match="drive"):
        kinetics.steady_state(law, "white-noise")
    for order in (1, 6, 2.5):
        with pytest.raises(ValueError, match="order"):
            kinetics.steady_state(law, forcing.WhiteNoise(0.1), order=order)
    for linear in ("yes", 1, None):
        with pytest.raises(ValueError, match="linear"):
            kinetics.steady_state(law, forcing.WhiteNoise(0.1), linear=linear)
    for bad in ("x", 1.5, 0.0):
        with pytest.raises(ValueError, match="law"):
            kinetics.steady_state(bad, forcing.WhiteNoise(0.1))
    # collisions that do not cool: no balance with white noise
    with pytest.raises(ValueError, match="no steady state"):
        kinetics.steady_state(1.0, forcing.WhiteNoise(0.1))
    # the forcing refuses negative and NaN parameters itself
    for bad in (-1.0, math.nan):
        with pytest.raises(ValueError, match="strength"):
            forcing.WhiteNoise(bad)
        with pytest.raises(ValueError, match="friction"):
            forcing.Langevin(bad, 1.0)
    t = [0.0, 1.0]
    with pytest.raises(ValueError, match="drive"):
        kinetics.solve(law, t, drive=0.1)
    with pytest.raises(ValueError, match="a3_0"):
        kinetics.solve(law, t, a3_0=0.1)
    with pytest.raises(ValueError, match="a3_0"):
        kinetics.solve(law, t, order=3, a3_0=2.0)


def test_steady_state_result():
    s = kinetics.steady_state(gg.Viscoelastic(0.1), forcing.WhiteNoise(0.1), order=3)
    assert isinstance(s, kinetics.SteadyState)
    assert s.a3 == s.a[1] and s.a4 == 0.0 and s.temperature == s.u
    with pytest.raises(AttributeError):
        _ = s.b2
    d = s.to_dict()
    assert d["drive"] == {"drive": "white-noise", "strength": 0.1}
    assert d["law"] == gg.Viscoelastic(0.1).to_dict()
    assert d["a2"] == s.a2 and d["a3"] == s.a3 and d["variant"] == "linear"
    assert s.collision_frequency == pytest.approx(
        math.sqrt(s.u) * gg.moments.frequency_ratio(s.a2), rel=2e-3
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.u = 2.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------------------
# the numbers of docs/kinetics.md, computed here
# ---------------------------------------------------------------------------------------------


def _docs_tables() -> list[list[list[str]]]:
    text = (ROOT / "docs" / "kinetics.md").read_text()
    sec = text[text.index("## Driven gases") : text.index("## Accuracy")]
    tables, rows = [], []
    for line in sec.splitlines():
        if line.startswith("|"):
            if not line.startswith("|---"):
                rows.append([c.strip().replace("−", "-") for c in line.strip("|").split("|")])
        elif rows:
            tables.append(rows[1:])
            rows = []
    return tables


def test_the_driven_gases_section_of_the_docs_quotes_the_package():
    constant, visco = _docs_tables()
    assert [float(r[0]) for r in constant] == [0.3, 0.5, 0.7, 0.9]
    noise = forcing.WhiteNoise(0.1)
    for r in constant:
        eps = float(r[0])
        lin = kinetics.steady_state(eps, noise)
        quad = kinetics.steady_state(eps, noise, linear=False)
        three = kinetics.steady_state(eps, noise, order=3, linear=False)
        free = kinetics.scaling_state(eps, order=2)
        got = [van_noije_ernst(eps), lin.a2, quad.a2, three.a2, three.a3, free.a2]
        assert r[1:] == [f"{x:+.6f}" for x in got], r
    assert [float(r[0]) for r in visco] == list(STRENGTHS)
    law = gg.Viscoelastic(0.1)
    for r in visco:
        drive = forcing.WhiteNoise(float(r[0]))
        lin = kinetics.steady_state(law, drive)
        three = kinetics.steady_state(law, drive, order=3, linear=False)
        like = kinetics.steady_state(lin.epsilon_effective, drive)
        dp = 0.1 * (2.0 * lin.u) ** 0.1
        assert r[1:4] == [f"{x:.5f}" for x in (lin.u, dp, lin.epsilon_effective)], r
        assert r[4] == f"{lin.a2:+.5f}" and r[5] == f"{three.u:.5f}", r
        assert r[6:] == [f"{x:+.5f}" for x in (three.a2, three.a3, like.a2)], r
