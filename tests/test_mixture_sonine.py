"""granulargas.theory.mixture_sonine: the first Sonine correction per species of a mixture's
homogeneous cooling state, each result checked by another route: the linearised collision
moments against a Monte Carlo average of the exact collision change (any law) and against
their closed forms derived here with sympy in other variables (constant ε); the a2 = 0 limit
against the Maxwellian theory; one species against van Noije & Ernst and the monodisperse
moments; equal species split in two; the time evolution against the scaling state."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.stats import norm, qmc

from granulargas import models
from granulargas.mixture import Mixture, Species
from granulargas.theory import kinetics, law_moments, moments
from granulargas.theory import mixture as tm
from granulargas.theory import mixture_sonine as ms

VISCO = {
    (0, 0): models.Viscoelastic(0.1),
    (0, 1): models.Viscoelastic(0.2),
    (1, 1): models.Viscoelastic(0.3),
}
UNLIKE = {(0, 0): models.Constant(0.9), (0, 1): models.Constant(0.6), (1, 1): models.Constant(0.8)}


def uneven(restitution) -> Mixture:
    """Unequal masses (3:1), diameters (1:2) and fractions."""
    return Mixture([Species(3.0, 1.0, 0.3), Species(1.0, 2.0, 0.7)], restitution)


def s2(x):
    return 0.5 * x * x - 2.5 * x + 15.0 / 8.0


# -- the linearised moments: Monte Carlo of the exact collision -----------------------------------


def monte_carlo(law, m_i, m_j, T_i, T_j, log2_n=19, reps=8, seed=7):
    """∫ dn̂ ⟨Θ(g_n) g_n Δψ⟩ for ψ = v_i², v_i⁴ over velocities of the Sonine distributions
    f_M (1 + a S2), by importance weights on Maxwellian draws: E_f[X] = E_M[X (1 + a_i S2(c_i²)
    + a_j S2(c_j²))], so that the coefficient of a_i is E_M[X S2(c_i²)] (the central difference
    of the averages at a = ±0.05, exactly). The draws: randomised quasi-Monte Carlo (scrambled
    Sobol points, ``reps`` independent scramblings of 2^log2_n points for the standard error);
    n̂ = ẑ by isotropy (∫ dn̂ → 4π); a receding pair is reflected, (v_i, v_j) → −(v_i, −v_j)
    approaches with the same weights, each counting half; the collision is the exact rule
    with ε at the drawn g_n. Returns (mean, standard error), each (2, 3) as PairMoments."""
    tau_i, tau_j = T_i / m_i, T_j / m_j
    share = m_j / (m_i + m_j)
    runs = []
    for r in range(reps):
        z = norm.ppf(qmc.Sobol(6, scramble=True, seed=seed + r).random_base2(log2_n))
        vi, vj = z[:, :3] * math.sqrt(tau_i), z[:, 3:] * math.sqrt(tau_j)
        flip = vi[:, 2] < vj[:, 2]
        vi[flip] *= -1.0
        vj[flip] *= -1.0
        gn = vi[:, 2] - vj[:, 2]
        eps = law(np.maximum(gn, 1e-300))
        after = vi.copy()
        after[:, 2] -= share * (1.0 + eps) * gn
        before_2, after_2 = np.sum(vi * vi, axis=1), np.sum(after * after, axis=1)
        flux = 2.0 * math.pi * gn  # 4π × one half
        xs = (flux * (after_2 - before_2), flux * (after_2**2 - before_2**2))
        weights = (1.0, s2(before_2 / (2.0 * tau_i)), s2(np.sum(vj * vj, axis=1) / (2.0 * tau_j)))
        runs.append([[np.mean(x * w) for w in weights] for x in xs])
    runs = np.array(runs)
    return runs.mean(axis=0), runs.std(axis=0, ddof=1) / math.sqrt(reps)


@pytest.mark.parametrize(
    "law, m_i, m_j, T_i, T_j",
    [(models.Constant(0.8), 2.0, 0.7, 1.3, 0.8), (models.Viscoelastic(0.3), 1.5, 0.5, 0.9, 1.4)],
    ids=["constant", "viscoelastic"],
)
def test_linearised_moments_are_the_monte_carlo_average_of_the_exact_collision(
    law, m_i, m_j, T_i, T_j
):
    mean, err = monte_carlo(law, m_i, m_j, T_i, T_j)
    pm = ms.collision_moments(law, m_i, m_j, T_i, T_j)
    got = np.array([pm.energy, pm.fourth])
    # every coefficient resolved (the check can fail): the error below 2 % of each
    assert np.all(np.abs(mean) > 50.0 * err), (mean, err)
    np.testing.assert_array_less(np.abs(got - mean), 5.0 * err)


# -- the linearised moments: closed forms for constant ε, sympy in the centre-of-mass frame --------


@cache
def sympy_moments(m_i, m_j, T_i, T_j, eps):
    """The same moments for constant ε by another route: the velocities as the centre of mass
    V and the relative velocity g (v_i = V + μ_ji g, v_j = V − μ_ij g), the two Maxwellians'
    joint density in (V, g) with its cross term, and sympy's integrals of each monomial (V
    over the line; g_x, g_y over the line, g_z over the approaching half-line). Exact
    rationals in, floats of the exact results out: (2, 3) as :class:`PairMoments`."""
    m_i, m_j, T_i, T_j, eps = map(sp.Rational, (m_i, m_j, T_i, T_j, eps))
    tau_i, tau_j = T_i / m_i, T_j / m_j
    a, b = m_j / (m_i + m_j), m_i / (m_i + m_j)
    # per Cartesian component the joint density is norm · exp(−(A V² + 2B V g + C g²))
    A = 1 / (2 * tau_i) + 1 / (2 * tau_j)
    B = a / (2 * tau_i) - b / (2 * tau_j)
    C = a**2 / (2 * tau_i) + b**2 / (2 * tau_j)
    norm = 1 / (2 * sp.pi * sp.sqrt(tau_i * tau_j))
    lam, g = sp.symbols("lambda g", real=True)

    @cache
    def over_v(p):
        """∫ V^p e^{−A V² − 2B V g} dV / (√(π/A) e^{B² g²/A}): the p-th derivative of the
        generating function ∫ e^{−A V² + (λ − 2B g) V} dV at λ = 0, a polynomial in g."""
        gen = sp.exp((lam - 2 * B * g) ** 2 / (4 * A) - B**2 * g**2 / A)
        return sp.Poly(sp.expand(sp.simplify(sp.diff(gen, lam, p).subs(lam, 0))), g)

    c_g = C - B**2 / A  # g's own exponent, V integrated out

    @cache
    def moment(p, q, half):
        """∫ dV ∫ dg V^p g^q norm e^{−A V² − 2B V g − C g²}, g over the line or (0, ∞)."""
        total = 0
        for (n,), coef in over_v(p).terms():
            k = n + q
            if k % 2 and not half:
                continue
            line = sp.gamma(sp.Rational(k + 1, 2)) / c_g ** sp.Rational(k + 1, 2)
            total += coef * (line / 2 if half else line)
        return sp.sqrt(sp.pi / A) * norm * total

    vx, vy, vz, gx, gy, gz = sym = sp.symbols("Vx Vy Vz gx gy gz", real=True)
    vi = (vx + a * gx, vy + a * gy, vz + a * gz)
    vj = (vx - b * gx, vy - b * gy, vz - b * gz)
    after = (vi[0], vi[1], vi[2] - a * (1 + eps) * gz)  # n̂ = ẑ, g_n = g_z > 0
    sq = lambda w: w[0] ** 2 + w[1] ** 2 + w[2] ** 2  # noqa: E731
    s2x = lambda x: x**2 / 2 - sp.Rational(5, 2) * x + sp.Rational(15, 8)  # noqa: E731
    weights = (1, s2x(sq(vi) / (2 * tau_i)), s2x(sq(vj) / (2 * tau_j)))
    changes = (sq(after) - sq(vi), sq(after) ** 2 - sq(vi) ** 2)
    out = np.zeros((2, 3))
    for r, change in enumerate(changes):
        for col, weight in enumerate(weights):
            total = 0
            for (ex, ey, ez, fx, fy, fz), coef in sp.Poly(4 * sp.pi * gz * change * weight,
                                                          *sym).terms():  # fmt: skip
                total += coef * moment(ex, fx, False) * moment(ey, fy, False) * moment(ez, fz, True)
            out[r, col] = float(sp.N(total, 30))
    return out


@pytest.mark.parametrize(
    "m_i, m_j, T_i, T_j, eps", [("2", "1", "3/2", "1", "4/5"), ("1/3", "5/3", "1/2", "7/4", "1/2")]
)
def test_constant_law_moments_are_their_closed_forms_in_the_centre_of_mass_frame(
    m_i, m_j, T_i, T_j, eps
):
    want = sympy_moments(m_i, m_j, T_i, T_j, eps)
    num = [float(sp.Rational(v)) for v in (m_i, m_j, T_i, T_j, eps)]
    pm = ms.collision_moments(models.Constant(num[4]), *num[:4])
    np.testing.assert_allclose(pm.energy, want[0], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(pm.fourth, want[1], rtol=1e-12, atol=1e-13)
    assert np.all(np.abs(want) > 1e-3)  # none vanishes by construction


# -- a2 → 0: the Maxwellian theory ----------------------------------------------------------------


@pytest.mark.parametrize("restitution", [models.Constant(0.7), UNLIKE, VISCO], ids=str)
@pytest.mark.parametrize("u", [[1.0, 1.0], [1.7, 0.7], [0.02, 0.05]])
def test_zero_a2_is_the_maxwellian_theory(restitution, u):
    mix = uneven(restitution)
    lin = ms.SonineRates(mix, u_max=max(u)).linear(np.array(u))
    want = tm.CoolingRates(mix, u_max=max(u))(u)
    np.testing.assert_allclose(lin.cooling_rates([0.0, 0.0]), want, rtol=1e-12)
    np.testing.assert_allclose(lin.zeta, want, rtol=1e-12)


def test_three_species_zero_a2_is_the_maxwellian_theory():
    mix = Mixture([Species(1.0, 1.0, 0.2), Species(4.0, 1.5, 0.5), Species(0.5, 0.8, 0.3)],
                  models.Viscoelastic(0.15))  # fmt: skip
    u = np.array([0.6, 1.3, 0.9])
    lin = ms.SonineRates(mix, u_max=2.0).linear(u)
    np.testing.assert_allclose(lin.zeta, tm.cooling_rates(mix, u), rtol=1e-12)
    # the a2 of each species enter (not a fake zero): every entry of the matrices is live
    assert np.all(np.abs(lin.zeta_a2) > 1e-4) and np.all(np.abs(lin.q_a2) > 1e-3)


# -- one species: the monodisperse first Sonine approximation -------------------------------------


@pytest.mark.parametrize("alpha", [0.95, 0.9, 0.8, 0.5, 0.2])
def test_one_species_scaling_a2_is_van_noije_ernst(alpha):
    mix = Mixture([Species(2.0, 0.6, 1.0)], models.Constant(alpha))
    state = ms.scaling_state(mix)
    vne = 16 * (1 - alpha) * (1 - 2 * alpha**2) / (81 - 17 * alpha + 30 * alpha**2 * (1 - alpha))
    assert state.a2[0] == pytest.approx(vne, rel=1e-11)
    assert state.a2[0] == pytest.approx(moments.haff_a2(alpha), rel=1e-11)
    assert state.ratios[0] == 1.0
    # ζ at T0 with the a2 correction: (2/3)(8π)^{-1/2} μ2(a2), μ2 linear in a2
    c = moments.mu_constant_polynomial(2, alpha)
    want = 2.0 / 3.0 / math.sqrt(8.0 * math.pi) * (c[0] + c[1] * state.a2[0])
    assert state.cooling_rate == pytest.approx(want, rel=1e-11)


@pytest.mark.parametrize("u", [1.0, 0.1, 1e-4])
def test_one_species_rates_are_the_monodisperse_moments_of_any_law(u):
    law = models.Viscoelastic(0.2)
    mix = Mixture([Species(1.0, 1.0, 1.0)], law)
    lin = ms.SonineRates(mix).linear(np.array([u]))
    c2, c4 = law_moments.LawMoments(law, 2).coefficients(u)[:2]  # μ_p = c0 + c1 a2 + c2 a2²
    b = math.sqrt(u) / math.sqrt(8.0 * math.pi)
    np.testing.assert_allclose([lin.zeta[0], lin.zeta_a2[0, 0]], 2.0 / 3.0 * b * c2[:2], rtol=1e-10)
    np.testing.assert_allclose([lin.q[0], lin.q_a2[0, 0]], -4.0 / 15.0 * b * c4[:2], rtol=1e-10)


def monodisperse_linear(law, t):
    """u(t), a2(t) of one species from the package's monodisperse moments (LawMoments), μ2
    and μ4 cut after their a2-linear terms and the product μ2 a2 too, integrated here."""
    mom = law_moments.LawMoments(law, 2)

    def rhs(tt, y):
        u, a2 = math.exp(y[0]), y[1]
        c2, c4 = mom.coefficients(u)[:2]
        b = math.sqrt(u / (8.0 * math.pi))
        mu2 = c2[0] + c2[1] * a2
        da2 = b * (4.0 / 3.0 * (c2[0] + (c2[0] + c2[1]) * a2) - 4.0 / 15.0 * (c4[0] + c4[1] * a2))
        return [-2.0 / 3.0 * b * mu2, da2]

    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, method="LSODA", rtol=1e-11,
                    atol=1e-14)  # fmt: skip
    return np.exp(sol.y[0]), sol.y[1]


def test_one_species_of_a_viscoelastic_law_follows_the_monodisperse_equations():
    law = models.Viscoelastic(0.25)
    t = np.array([0.0, 0.5, 2.0, 10.0, 50.0, 300.0])
    sol = ms.solve(Mixture([Species(1.0, 1.0, 1.0)], law), t)
    u, a2 = monodisperse_linear(law, t)
    np.testing.assert_allclose(sol.u_species[:, 0], u, rtol=1e-8)
    np.testing.assert_allclose(sol.a2_species[:, 0], a2, rtol=1e-6, atol=1e-10)
    assert np.max(np.abs(a2)) > 0.01
    # and the package's own kinetics (μ2, μ4 quadratic in a2): the same to order a2²
    kin = kinetics.solve(law, t)
    bound = 2.0 * np.max(np.abs(kin.a2)) ** 2
    assert np.max(np.abs(sol.a2_species[:, 0] - kin.a2)) < bound
    np.testing.assert_allclose(sol.u_species[:, 0], kin.u, rtol=bound)


# -- equal species split in two -----------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.9, 0.6])
def test_equal_species_split_in_two_is_the_monodisperse_gas(alpha):
    law = models.Constant(alpha)
    mix = Mixture([Species(1.3, 0.8, 0.35), Species(1.3, 0.8, 0.65)], law)
    state = ms.scaling_state(mix)
    np.testing.assert_allclose(state.ratios, 1.0, rtol=1e-11)
    np.testing.assert_allclose(state.a2, moments.haff_a2(alpha), rtol=1e-10)
    one = ms.scaling_state(Mixture([Species(1.0, 0.8, 1.0)], law))
    assert state.cooling_rate == pytest.approx(one.cooling_rate, rel=1e-11)


def test_equal_species_split_in_two_evolves_as_one_for_a_viscoelastic_law():
    law = models.Viscoelastic(0.2)
    t = np.array([0.0, 1.0, 10.0, 100.0, 1e4])
    two = ms.solve(Mixture([Species(1.0, 1.0, 0.25), Species(1.0, 1.0, 0.75)], law), t)
    one = ms.solve(Mixture([Species(1.0, 1.0, 1.0)], law), t)
    np.testing.assert_allclose(two.u_species, np.repeat(one.u_species, 2, axis=1), rtol=1e-8)
    np.testing.assert_allclose(two.a2_species, np.repeat(one.a2_species, 2, axis=1),
                               rtol=1e-6, atol=1e-10)  # fmt: skip


# -- the scaling state and the time evolution -----------------------------------------------------


@pytest.mark.parametrize("restitution", [models.Constant(0.8), UNLIKE], ids=str)
def test_constant_law_evolution_tends_to_the_scaling_state(restitution):
    mix = uneven(restitution)
    state = ms.scaling_state(mix)
    t = np.array([0.0, 1e3, 1e5])
    sol = ms.solve(mix, t, rtol=1e-11)
    ratio = sol.u_species[-1] / sol.u[-1]
    np.testing.assert_allclose(ratio, state.ratios, rtol=1e-7)
    np.testing.assert_allclose(sol.a2_species[-1], state.a2, rtol=1e-5, atol=1e-9)
    # the scaling state is a state of the rates: ζ_i equal, da2_i/dt = 0
    zeta, da2 = ms.SonineRates(mix).rates(state.ratios, state.a2)
    np.testing.assert_allclose(zeta, state.cooling_rate, rtol=1e-10)
    np.testing.assert_array_less(np.abs(da2), 1e-11)


def test_the_correction_moves_the_ratio_by_far_less_than_the_nonequipartition():
    mix = Mixture([Species(8.0, 2.0, 0.5), Species(1.0, 1.0, 0.5)], models.Constant(0.9))
    maxw = tm.temperature_ratios(mix)
    lin, full = ms.scaling_state(mix), ms.scaling_state(mix, linear=False)
    shift = lin.ratio() - maxw[0] / maxw[1]
    assert -0.15 < shift / (maxw[0] / maxw[1] - 1.0) < 0.0  # downwards, by 7.5 % of T1/T2 − 1
    # keeping ζ_i a2_i: a change of order a2² relative
    a2 = np.max(np.abs(lin.a2))
    assert abs(full.ratio() - lin.ratio()) < 2.0 * a2**2 * lin.ratio()
    np.testing.assert_allclose(full.a2, lin.a2, atol=2.0 * a2**2)
    assert not np.allclose(full.a2, lin.a2, rtol=1e-6, atol=0.0)


def test_wrappers_and_dataset():
    mix = uneven(UNLIKE)
    state = ms.scaling_state(mix)
    np.testing.assert_array_equal(ms.temperature_ratios(mix), state.ratios)
    np.testing.assert_array_equal(ms.sonine_coefficients(mix), state.a2)
    assert float(mix.fractions @ state.ratios) == pytest.approx(1.0, rel=1e-14)
    ds = ms.solve(mix, [0.0, 1.0, 2.0]).to_dataset()
    assert ds.u_species.dims == ("t", "species") and ds.a2_species.shape == (3, 2)
    assert ds.a2_species.values[0].tolist() == [0.0, 0.0]


def test_refusals():
    with pytest.raises(ValueError, match="depends on the impact speed"):
        ms.scaling_state(uneven(VISCO))
    with pytest.raises(ValueError, match="mixture must be"):
        ms.scaling_state(models.Constant(0.5))
    with pytest.raises(ValueError, match="p must be 2 or 4"):
        ms.kernel(6)
    with pytest.raises(ValueError, match="u0"):
        ms.solve(uneven(VISCO), [0.0, 1.0], u0=[2.0, 2.0])
    with pytest.raises(ValueError, match="a2_0"):
        ms.solve(uneven(VISCO), [0.0, 1.0], a2_0=[0.0])
    with pytest.raises(ValueError, match="linear"):
        ms.scaling_state(uneven(UNLIKE), linear="yes")


def test_the_docs_table_is_the_theory():
    """docs/mixtures.md's table of the first Sonine correction: its theory columns (T1/T2
    Maxwellian and Sonine, a2_1 and a2_2 Sonine) are what the theories give."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "mixtures.md").read_text()
    rows = [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.startswith("| α = ")
    ]
    assert len(rows) == 8
    for row in rows:
        alpha, mr, sr = (float(v) for v in row[0].removeprefix("α = ").split(","))
        mix = Mixture([Species(mr, sr, 0.5), Species(1.0, 1.0, 0.5)], models.Constant(alpha))
        maxw = tm.temperature_ratios(mix)
        state = ms.scaling_state(mix)
        assert row[1] == f"{maxw[0] / maxw[1]:.4f}", row
        assert row[2] == f"{state.ratio():.4f}", row
        assert [row[4], row[6]] == [f"{a:.4f}" for a in state.a2], row
