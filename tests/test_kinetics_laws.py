"""The kinetic theory of any restitution law: kinetics.solve(law, t, order=K), its estimate,
and the theory built on its solutions (scaling state, self-diffusion, stability), against the
closed forms of a constant ε, the former viscoelastic route and the limits of the power law."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granulargas import diffusion as D
from granulargas import kinetics as KT
from granulargas import models
from granulargas.theory import chapman_enskog as CE
from granulargas.theory import hierarchy
from granulargas.theory import moments as M
from granulargas.theory import stability as S

T = np.concatenate([[0.0], np.logspace(-3, 8, 200)])


@dataclass(frozen=True)
class Flat(models.RestitutionLaw):
    """A constant ε that does not say so (no constant_epsilon): every step takes the route of
    a law whose ε depends on the speed."""

    kind = "test_flat_kinetics"
    value: float

    def evaluate(self, v):
        return np.full(np.shape(v), self.value)

    def params(self):
        return {"value": self.value}


# ---------------------------------------------------------------------------------------------
# constant ε: Haff's law and the scaling state
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("law", [models.Constant(0.8), Flat(0.8)], ids=["constant", "flat"])
def test_haff_law_from_the_stationary_a2(law):
    # started in the stationary a2 of the order-2 equations (the quadratic scaling state),
    # a2 stays and u = (1 + γ t)^{-2}, γ = μ2(a2)/(6√(2π)), 𝒩 = R(a2) ln(1 + γt)/γ
    state = hierarchy.scaling_state(0.8, order=2, linear=False)
    a2 = state.a2
    sol = KT.solve(law, T[T < 1e6], a2_0=a2)
    assert np.max(np.abs(sol.a2 - a2)) < 1e-12
    gamma = M.mu_constant(2, 0.8, a2) / (6.0 * math.sqrt(2.0 * math.pi))
    assert sol.u == pytest.approx(KT.haff_u(sol.t, 0.8, a2=a2), rel=1e-9)
    coll = M.frequency_ratio(a2) * np.log1p(gamma * sol.t) / gamma
    assert sol.collisions_per_particle == pytest.approx(coll, rel=1e-9, abs=1e-11)


def test_order_three_scaling_state_is_stationary_for_the_quadrature_route():
    state = hierarchy.scaling_state(0.7, order=3, linear=False)
    t = np.array([0.0, 1.0, 30.0, 1e3])
    flat = KT.solve(Flat(0.7), t, order=3, a2_0=state.a2)
    const = KT.solve(models.Constant(0.7), t, order=3, a2_0=state.a2)
    # a3(0) = 0 relaxes to the state's a3; both routes alike
    assert flat.a3[-1] == pytest.approx(state.a3, abs=1e-9)
    assert flat.u == pytest.approx(const.u, rel=1e-11)
    assert flat.a3 == pytest.approx(const.a3, abs=1e-13)


def test_the_scaling_state_of_a_law():
    assert hierarchy.scaling_state(models.Constant(0.8), 3).a == hierarchy.scaling_state(0.8, 3).a
    # ε → 0.9 at low speeds: the gas tends to the scaling state of 0.9
    table = models.Tabulated([0.0, 0.1, 1.0], [0.9, 0.8, 0.6])
    assert hierarchy.scaling_epsilon(table) == 0.9
    assert KT.scaling_state(table, 3).a == hierarchy.scaling_state(0.9, 3).a
    assert KT.scaling_state(table, 3).attrs["law"] == table.to_dict()
    for law in (models.PowerLaw(0.1, 0.234), models.ElasticPlastic(0.2), models.Viscoelastic(0.1)):
        with pytest.raises(ValueError, match="no scaling state"):
            KT.scaling_state(law)
    # a refusing table holds its first value below its first point too: ε(v → 0) = 0.8
    refuse = models.Tabulated([0.1, 1.0], [0.8, 0.6], outside="refuse")
    assert hierarchy.scaling_epsilon(refuse) == 0.8


# ---------------------------------------------------------------------------------------------
# viscoelastic: the generic route against the former one
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("delta", [1e-3, 0.1, 0.3])
def test_viscoelastic_law_against_the_former_delta_route(delta):
    # the order-2 equations integrated with the former δ′ moments (KT._FullMoments) by the
    # same integrator: u and a2 along t to 1e-8
    full = KT._FullMoments(delta, "force", delta * 2**0.1)

    def rhs(s, y):
        u = math.exp(y[0])
        m2, m4 = full(delta * (2 * u) ** 0.1, y[1])
        b = math.sqrt(u / (8 * math.pi)) * math.exp(s)
        return [-2 / 3 * b * m2, b * (4 / 3 * m2 * (1 + y[1]) - 4 / 15 * m4)]

    ref = solve_ivp(rhs, (0, np.log1p(T[-1])), [0.0, 0.0], method="LSODA",
                    t_eval=np.log1p(T), rtol=1e-12, atol=[1e-12, 1e-14])  # fmt: skip
    sol = KT.solve(models.Viscoelastic(delta), T)
    assert np.max(np.abs(sol.u / np.exp(ref.y[0]) - 1)) < 1e-8
    assert np.max(np.abs(sol.a2 - ref.y[1])) < 1e-8 * np.max(np.abs(ref.y[1]))
    # the legacy form is the same law on the same route
    legacy = KT.solve(delta, T, model="full")
    np.testing.assert_array_equal(legacy.u, sol.u)
    np.testing.assert_array_equal(legacy.a2, sol.a2)
    assert sol.attrs["moment_table_error"] < 1e-11


def test_a_solution_records_its_law():
    law = models.PowerLaw(0.3, 0.234)
    sol = KT.solve(law, T[:40], order=3)
    assert sol.law is law and sol.model == "full" and sol.delta is None and sol.epsilon is None
    ds = sol.to_dataset()
    assert ds.attrs["restitution"] == "power" and ds.attrs["v_c"] == 0.3
    assert ds.attrs["exponent"] == 0.234 and ds.attrs["order"] == 3
    table = models.Tabulated([0.0, 1.0], [0.9, 0.7])
    attrs = KT.solve(table, [0.0, 1.0]).to_dataset().attrs
    assert attrs["restitution"] == "table" and list(attrs["v"]) == [0.0, 1.0]
    legacy = KT.solve(0.1, [0.0, 1.0]).to_dataset().attrs
    assert legacy["restitution"] == "viscoelastic" and legacy["model"] == "paper"
    assert KT.solve(t=[0.0, 1.0], model="constant", epsilon=0.8).law == models.Constant(0.8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(law=models.Constant(0.5), t=[0, 1], model="full"), "legacy"),
        (dict(law=models.Constant(0.5), t=[0, 1], epsilon=0.5), "legacy"),
        (dict(law="power", t=[0, 1]), "law"),
        (dict(law=0.1, t=[0, 1], delta=0.1), "delta"),
        (dict(law=models.Constant(0.5), t=[0, 1], order=6), "order"),
    ],
)
def test_bad_requests(kwargs, match):
    with pytest.raises(ValueError, match=match):
        KT.solve(**kwargs)


def test_a_table_that_refuses_the_gas_speeds():
    # the theory needs ε at every speed the Maxwellian weight reaches (v ≈ 20 at u = 1)
    with pytest.raises(ValueError, match="refuses"):
        KT.solve(models.Tabulated([0.1, 1.0], [0.8, 0.6], outside="refuse"), [0.0, 1.0])
    wide = models.Tabulated([0.0, 30.0], [0.8, 0.6], outside="refuse")
    held = models.Tabulated([0.0, 30.0], [0.8, 0.6])
    t = [0.0, 1.0, 10.0]
    assert KT.solve(wide, t).u == pytest.approx(KT.solve(held, t).u, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# the power law
# ---------------------------------------------------------------------------------------------


def test_a_power_law_with_a_huge_v_c_is_elastic():
    sol = KT.solve(models.PowerLaw(1e6, 0.234), T, order=3)
    assert np.all(sol.u == 1.0) and np.all(sol.a2 == 0.0) and np.all(sol.a3 == 0.0)
    assert sol.collisions_per_particle == pytest.approx(T, rel=1e-10, abs=1e-11)


def test_a_power_law_tends_to_the_small_exponent_limit():
    # exponent p → 0 with v_c → 0: 1 − ε² ≈ 2p ln(v/v_c) at every speed, so
    # μ2(u = 1, a2 = 0)/p → √(2π) [ln 2 + 1 − γ_E + 2 ln(√2/v_c)]
    # (∫ g³ e^{−g²/2} ln g dg = (ln 2 + 1 − γ_E)/2, ∫ g³ e^{−g²/2} dg = 2)
    v_c = 1e-8
    limit = math.sqrt(2 * math.pi) * (
        math.log(2) + 1 - np.euler_gamma + 2 * math.log(math.sqrt(2) / v_c)
    )
    for p in (1e-4, 1e-6):
        sol = KT.solve(models.PowerLaw(v_c, p), np.array([0.0, 1e-6]))
        slope = -math.log(sol.u[1]) / 1e-6  # −d ln u/dt = (2/3)(8π)^{-1/2} μ2
        mu2 = slope / (2 / 3 / math.sqrt(8 * math.pi))
        assert mu2 / p == pytest.approx(limit, rel=40 * p * math.log(1 / v_c))
    assert KT.estimate(models.PowerLaw(v_c, 1e-6), [0.0, 1e-6]).u[1] == pytest.approx(
        sol.u[1], rel=1e-12
    )


def test_a_power_law_a2_is_bounded_and_smooth():
    law = models.PowerLaw(0.1, 0.234)
    t = np.concatenate([[0.0], np.logspace(-2, 12, 400)])
    sol = KT.solve(law, t)
    assert np.all(np.diff(sol.u) < 0) and np.all(np.diff(sol.collisions_per_particle) > 0)
    assert np.max(np.abs(sol.a2)) < 0.1
    # smooth in ln t: second differences small against the range of a2
    d2 = np.diff(sol.a2[1:], 2)
    assert np.max(np.abs(d2)) < 0.05 * np.ptp(sol.a2)
    # the impacts slow down below v_c: the gas turns elastic, a2 relaxes towards 0 and the
    # cooling per collision falls
    assert abs(sol.a2[-1]) < 0.1 * np.max(np.abs(sol.a2))
    rate = -np.diff(np.log(sol.u)) / np.diff(sol.collisions_per_particle)
    assert rate[-1] < 0.01 * rate[0]
    # order 3 stays close to order 2
    third = KT.solve(law, t, order=3)
    assert np.max(np.abs(third.a2 - sol.a2)) < 0.2 * np.max(np.abs(sol.a2))
    assert np.max(np.abs(third.a3)) < np.max(np.abs(sol.a2))


def test_a_table_sampled_from_the_viscoelastic_law_reproduces_its_theory():
    visco = models.Viscoelastic(0.1)
    table = models.from_callable(visco, 1e-4, 100.0)
    t = np.concatenate([[0.0], np.logspace(-2, 3, 40)])  # speeds ≫ 1e-4 throughout
    a, b = KT.solve(visco, t), KT.solve(table, t)
    # the table's ε error is of order its interpolation error, and so are u's and a2's
    err = table.interpolation_error
    assert np.max(np.abs(b.u / a.u - 1)) < 100 * err
    assert np.max(np.abs(b.a2 - a.a2)) < 100 * err


# ---------------------------------------------------------------------------------------------
# the estimate for the engines
# ---------------------------------------------------------------------------------------------


def test_estimate_against_haff_and_the_solver():
    t = np.array([0.0, 1.0, 1e3, 1e8])
    for law in (models.Constant(0.8), Flat(0.8)):
        est = KT.estimate(law, t)
        assert est.u == pytest.approx(KT.haff_u(t, 0.8, a2=0.0), rel=1e-7)
        gamma = (1 - 0.8**2) / 6
        assert est.collisions_per_particle == pytest.approx(np.log1p(gamma * t) / gamma, rel=1e-7)
    elastic = KT.estimate(models.Constant(1.0), t)
    assert np.all(elastic.u == 1.0) and np.all(elastic.collisions_per_particle == t)
    # viscoelastic: within the a2 terms of the full solution, and the zero order at small δ
    law = models.Viscoelastic(0.1)
    est, sol = KT.estimate(law, T), KT.solve(law, T)
    assert np.max(np.abs(est.u / sol.u - 1)) < 0.02
    small = KT.estimate(models.Viscoelastic(1e-3), T)
    assert small.u == pytest.approx(KT.u_zero_order(T, 1e-3), rel=5e-3)
    assert small.collisions_per_particle[1:] == pytest.approx(
        KT.collisions_zero_order(T, 1e-3)[1:], rel=5e-3
    )


@pytest.mark.parametrize(
    "law",
    [models.Constant(0.7), models.Viscoelastic(0.2), models.PowerLaw(0.1, 0.234)],
    ids=["constant", "viscoelastic", "power"],
)
def test_cooling_time_is_where_the_estimate_gets_there(law):
    t = KT.cooling_time(law, 1e-3)
    if math.isinf(t):
        assert KT.estimate(law, [KT.T_MAX]).u[0] > 1e-3
    else:
        assert KT.estimate(law, [0.0, t]).u[1] == pytest.approx(1e-3, rel=1e-6)
    assert KT.cooling_time(models.Constant(1.0), 0.5) == math.inf


# ---------------------------------------------------------------------------------------------
# the theory on a law's solution
# ---------------------------------------------------------------------------------------------


def test_diffusion_stability_and_chapman_enskog_of_a_flat_law_are_the_constants():
    t = np.array([0.0, 2.0, 50.0])
    flat, const = KT.solve(Flat(0.8), t), KT.solve(models.Constant(0.8), t)
    assert D.diffusion_coefficient(flat) == pytest.approx(D.diffusion_coefficient(const), rel=1e-12)
    # the speed-dependent stability route (ε_eff from the solution's cooling, χ_T from
    # ∂ ln μ2/∂ ln T) gives the constant's closed form: χ_T = 1/2, ε_eff = ε (exactly at a2 = 0;
    # later GD's cooling, linear in a2, matches the solution's at an ε_eff off by O(a2²))
    a, b = S.critical_along(flat, 0.1), S.critical_along(const, 0.1)
    assert a.epsilon[0] == pytest.approx(0.8, rel=1e-13)
    assert a.epsilon == pytest.approx(0.8, rel=1e-5)
    assert a.cooling_exponent == pytest.approx(0.5, abs=1e-9)
    assert a.L_heat[0] == pytest.approx(b.L_heat[0], rel=1e-9)
    assert a.L_shear[0] == pytest.approx(b.L_shear[0], rel=1e-11)
    assert a.L_heat == pytest.approx(b.L_heat, rel=1e-4)
    third = KT.solve(Flat(0.8), t, order=3)
    assert CE.diffusion_along(third, 3) == pytest.approx(
        CE.diffusion_along(KT.solve(models.Constant(0.8), t, order=3), 3), rel=1e-11
    )


@pytest.mark.slow
def test_the_theory_along_a_power_law_solution():
    law = models.PowerLaw(0.3, 0.234)
    t = np.concatenate([[0.0], np.logspace(-1, 4, 30)])
    sol = KT.solve(law, t)
    d = D.diffusion_coefficient(sol)
    assert np.all(d > 0)
    # at t = 0 (Maxwellian bath) the one-term Chapman–Enskog D without the cooling term is
    # the velocity-relaxation D of the diffusion module: two kernels, one number
    assert CE.diffusion_along(sol, 1, cooling=False)[0] == pytest.approx(d[0], rel=1e-12)
    along = S.critical_along(sol, 0.1)
    assert np.all(np.isfinite(along.L_shear)) and np.all(np.diff(along.L_shear) > 0)
    assert np.all(along.epsilon < 1) and np.all(np.diff(along.epsilon) > 0)
    # as the impacts fall towards v_c the cooling rate drops steeply with T (χ_T = 1/2 +
    # ∂ ln μ2/∂ ln T grows) and that stabilises the heat mode: L_∥ = ∞ once
    # p_T C_ζ < C_p χ_T (module docstring of stability)
    assert np.isfinite(along.L_heat[0]) and along.cooling_exponent[0] < 1.0
    assert np.isinf(along.L_heat[-1]) and along.cooling_exponent[-1] > 1.5
    sizes = S.unstable_sizes(law, 0.1)
    assert sizes["heat"]["L"] == pytest.approx(along.L_heat[0], rel=1e-12)
    sens = KT.truncation_sensitivity(KT.solve(law, t, order=3))
    assert sens.shape == (t.size, 2) and np.all(np.isfinite(sens))
    assert D.msd(sol)[-1] > 0
