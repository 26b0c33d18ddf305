"""Linear stability of the HCS (granulargas.theory.stability): each result against an independent
route. Units in the checks written here: σ = m = T = 1 (so n = 6φ/π, η0 = 5/(16√π),
κ0 = 15η0/4, ω = 4√π χ n), rates per collision per particle."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize
from scipy.integrate import solve_ivp

from granulargas import models
from granulargas.report import stability as tables
from granulargas.theory import dense, hierarchy, kinetics, moments
from granulargas.theory import stability as S

ETA0 = 5.0 / (16.0 * math.sqrt(math.pi))
KAPPA0 = 15.0 / 4.0 * ETA0
PHIS = (0.01, 0.1, 0.25, 0.4)


def number_density(phi):
    return 6.0 * phi / math.pi


def omega(phi):
    """Enskog's collision frequency 4√π χ n σ² (T/m)^{1/2} at T = 1."""
    return 4.0 * math.sqrt(math.pi) * dense.g2_carnahan_starling(phi) * number_density(phi)


# ---------------------------------------------------------------------------------------------
# (a) the elastic limit
# ---------------------------------------------------------------------------------------------


def chapman_cowling_conductivity(phi):
    """Enskog's thermal conductivity of elastic spheres, first Sonine approximation, in κ0:
    (1/χ)[(1 + (3/5) y χ)² + (32/(25π)) (y χ)²], y = (2π/3) n σ³ = 4φ (Chapman & Cowling
    16.5; their 0.7575 folds in the second approximation's 1.025 of κ0)."""
    chi = dense.g2_carnahan_starling(phi)
    yc = 4.0 * phi * chi
    return ((1.0 + 0.6 * yc) ** 2 + 32.0 / (25.0 * math.pi) * yc**2) / chi


def chapman_cowling_bulk_viscosity(phi):
    """Enskog's bulk viscosity of elastic spheres, first approximation, in η0:
    (16/(5π)) (yχ)²/χ (Chapman & Cowling's 1.002 (bρ)²χ with their η0 = 1.016 η0_1)."""
    chi = dense.g2_carnahan_starling(phi)
    return 16.0 / (5.0 * math.pi) * (4.0 * phi) ** 2 * chi


@pytest.mark.parametrize("phi", PHIS)
def test_elastic_transport_is_enskogs(phi):
    tr = S.transport(1.0, phi)
    # the same closed forms rearranged: agreement to rounding
    assert tr.eta == pytest.approx(dense.enskog_viscosity(phi), rel=1e-13)
    assert tr.kappa == pytest.approx(chapman_cowling_conductivity(phi), rel=1e-13)
    assert tr.bulk_viscosity == pytest.approx(chapman_cowling_bulk_viscosity(phi), rel=1e-13)
    assert tr.pressure == pytest.approx(dense.carnahan_starling_z(phi), rel=1e-13)
    assert tr.zeta == tr.mu == tr.a2 == tr.cooling_per_collision == 0.0


@pytest.mark.parametrize("phi", PHIS)
def test_elastic_modes_never_grow_and_are_the_hydrodynamics_of_a_fluid(phi):
    k = np.geomspace(1e-4, 3.0, 200)
    m = S.modes(1.0, phi, k)
    n, chi = number_density(phi), dense.g2_carnahan_starling(phi)
    nu = dense.enskog_viscosity(phi) * ETA0 / n
    w = omega(phi)
    np.testing.assert_allclose(m.shear, -nu * k**2 / w, rtol=1e-13)
    assert np.all(m.heat < 0.0) and np.all(m.longitudinal.real <= 1e-15)
    c = S.critical(1.0, phi)
    assert c.k_shear == c.k_heat == 0.0 and c.L_shear == c.L_heat == math.inf
    # long waves: sound and heat conduction of a normal fluid with the Carnahan–Starling
    # equation of state, written from thermodynamics: c_s² = (T/m)[1/S(0) + (2/3) Z²],
    # D_T = κ/(n c_P) = (2κ/(3n)) (1/S(0))/(1/S(0) + 2Z²/3), Γ = [ν_l + (γ − 1) D_T]/2.
    # At kσ = φ/100 (k ℓ ≈ 1e-3, ℓ the mean free path) the relative corrections are
    # O((Γk/c_s)²) ~ 1e-6 for the sound and O((kℓ)²) for the damping and the heat mode.
    cp, z = 1.0 / dense.s0_carnahan_starling(phi), dense.carnahan_starling_z(phi)
    cs = math.sqrt(cp + 2.0 * z * z / 3.0)
    gamma = (cp + 2.0 * z * z / 3.0) / cp
    d_t = 2.0 * chapman_cowling_conductivity(phi) * KAPPA0 / (3.0 * n) / gamma
    nu_l = (4.0 / 3.0 * dense.enskog_viscosity(phi) + chapman_cowling_bulk_viscosity(phi)) * ETA0
    big_gamma = 0.5 * (nu_l / n + (gamma - 1.0) * d_t)
    k0 = phi / 100.0
    m0 = S.modes(1.0, phi, k0)
    assert m0.sound[0].imag * w / k0 == pytest.approx(cs, rel=1e-5)
    assert m0.sound[0].real * w / k0**2 == pytest.approx(-big_gamma, rel=1e-4)
    assert m0.heat * w / k0**2 == pytest.approx(-d_t, rel=1e-4)
    assert chi > 0


# ---------------------------------------------------------------------------------------------
# (b) the dilute limit: Brey, Dufty, Kim & Santos (1998), first Sonine, written with a2
# ---------------------------------------------------------------------------------------------


def bdks(alpha):
    a2 = 16.0 * (1 - alpha) * (1 - 2 * alpha**2) / (81 - 17 * alpha + 30 * alpha**2 * (1 - alpha))
    zeta = 5.0 / 12.0 * (1 - alpha**2) * (1 + 3 * a2 / 16)
    nu_eta = (3 - alpha) * (1 + alpha) * (1 - a2 / 32) / 4
    nu_kappa = (1 + alpha) / 3 * (1 + 33 * (1 - alpha) / 16 + (19 - 3 * alpha) * a2 / 512)
    eta = 1 / (nu_eta - zeta / 2)
    kappa = 2.0 / 3.0 * (1 + 2 * a2) / (nu_kappa - 2 * zeta)
    mu = 2 * zeta / (2 * nu_kappa - 3 * zeta) * (kappa + 2 * a2 / (3 * zeta))
    return {"a2": a2, "zeta": zeta, "eta": eta, "kappa": kappa, "mu": mu}


@pytest.mark.parametrize("alpha", [0.2, 0.5, 0.7, 0.8, 0.9, 0.99])
def test_dilute_limit_is_brey_dufty_kim_santos(alpha):
    ref = bdks(alpha)
    exact = S.transport(alpha, 0.0)  # φ = 0: the same numbers, rearranged (rounding)
    small = S.transport(alpha, 1e-9)  # φ → 0: corrections O(φχ) ~ 1e-9
    for name, value in ref.items():
        assert getattr(exact, name) == pytest.approx(value, rel=1e-12), name
        assert getattr(small, name) == pytest.approx(value, rel=1e-7), name
    assert exact.bulk_viscosity == exact.zeta_u == 0.0 and exact.pressure == 1.0


@pytest.mark.parametrize("eps", [0.3, 0.6, 0.8, 0.95])
def test_gd_a2_is_the_projects_linear_order_two_scaling_state(eps):
    assert S.a2_gd(eps) == pytest.approx(hierarchy.scaling_state(eps, order=2).a2, rel=1e-12)
    quad = hierarchy.scaling_state(models.Constant(eps), order=2, linear=False).a2
    assert S.transport(eps, 0.1, a2="quadratic").a2 == quad


# ---------------------------------------------------------------------------------------------
# (c) small dissipation: Haff's law per collision, k_⊥² ∝ 1 − ε²
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [0.9, 0.8, 0.5])
def test_cooling_per_collision_is_the_kinetic_equations(eps):
    # the constant-ε kinetic equations at their own stationary a2 ("quadratic"): −d ln u/d𝒩
    # is constant; GD's cooling rate (1 + 3a2/16) is linear in a2, μ2 of the truncated
    # distribution has 1 + 3a2/16 + 9a2²/1024: with that restored, agreement to the solver's
    # rtol (1e-12)
    a2 = hierarchy.scaling_state(eps, order=2, linear=False).a2
    sol = kinetics.solve(t=np.linspace(0.0, 50.0, 11), model="constant", epsilon=eps, a2_0=a2)
    slope = -np.diff(np.log(sol.u)) / np.diff(sol.collisions_per_particle)
    tr = S.transport(eps, 0.2, a2="quadratic")
    quadratic = (1 + 3 * a2 / 16 + 9 * a2**2 / 1024) / (1 + 3 * a2 / 16)
    np.testing.assert_allclose(slope, tr.cooling_per_collision * quadratic, rtol=1e-9)
    # leading order: Haff's (1 − ε²)/3 per collision, within the a2 corrections (|a2| < 0.06)
    assert tr.cooling_per_collision == pytest.approx((1 - eps**2) / 3, rel=0.02)


@pytest.mark.parametrize("phi", PHIS)
def test_critical_shear_wave_number_small_dissipation(phi):
    # k_⊥² = ζ/(2ν) → (1 − ε²) ω/(6 ν_E) with Enskog's elastic ν_E (dense.enskog_viscosity);
    # the corrections (a2, η*(ε), ε-dependence of χ-terms) are O(1 − ε) = 1e-6 with O(1)
    # coefficients, so rel 1e-5
    nu_e = dense.enskog_viscosity(phi) * ETA0 / number_density(phi)
    limit = omega(phi) / (6.0 * nu_e)
    eps = 1.0 - 1e-6
    c = S.critical(eps, phi)
    assert c.k_shear**2 / (1 - eps**2) == pytest.approx(limit, rel=1e-5)
    # and the crude dense.shear_mode, which has the elastic η and Haff's rate, agrees there
    crude = dense.shear_mode((1 - eps**2) / 3, phi, 10.0)["k_c"]
    assert c.k_shear == pytest.approx(crude, rel=1e-5)
    # the leading term is linear: the error shrinks tenfold with 1 − ε
    r3 = S.critical(1 - 1e-3, phi).k_shear ** 2 / (1 - (1 - 1e-3) ** 2) - limit
    r4 = S.critical(1 - 1e-4, phi).k_shear ** 2 / (1 - (1 - 1e-4) ** 2) - limit
    assert r3 / r4 == pytest.approx(10.0, rel=0.01)


def test_uniform_temperature_perturbation_decays_as_the_kinetic_equations_say():
    # k = 0, θ ≠ 0: eigenvalue −χ_T ζ = −(cooling per collision)/2. Independent route: two
    # solutions of the kinetic equations with u0 differing by 1e-5; θ(t) = u2/u1 − 1 against
    # the reference gas's 𝒩 (nonlinear corrections O(1e-5))
    eps = 0.8
    a2 = hierarchy.scaling_state(eps, order=2, linear=False).a2
    t = np.linspace(0.0, 60.0, 13)
    s1 = kinetics.solve(t=t, model="constant", epsilon=eps, a2_0=a2)
    s2 = kinetics.solve(t=t, model="constant", epsilon=eps, a2_0=a2, u0=1.0 + 1e-5)
    theta = s2.u / s1.u - 1.0
    rate = np.polyfit(s1.collisions_per_particle, np.log(theta), 1)[0]
    ev = np.linalg.eigvals(S.linear_matrix(eps, 0.1, [0.0, 0.0, 0.0], a2="quadratic"))
    c = S.transport(eps, 0.1, a2="quadratic").cooling_per_collision
    assert rate == pytest.approx(-c / 2, rel=1e-4)
    # the k = 0 spectrum: ζ/2 (three velocity components), 0 (density), −ζ/2 (temperature)
    np.testing.assert_allclose(np.sort(ev.real), [-c / 2, 0, c / 2, c / 2, c / 2], atol=1e-15)


@pytest.mark.parametrize("phi", PHIS)
def test_density_mode_at_zero_k_is_haffs_law_at_another_density(phi):
    # Haff: T ∝ (nχ)^{-2} at late times, so the eigenvalue-0 vector has θ/ρ = −2 ∂ln(nχ)/∂ln n,
    # χ differentiated here by central differences (h = 1e-5: error ~ 1e-10)
    m = S.linear_matrix(0.7, phi, [0.0, 0.0, 0.0])
    w, v = np.linalg.eig(m)
    vec = v[:, np.argmin(np.abs(w))]
    h = 1e-5
    dln = (
        math.log(dense.g2_carnahan_starling(phi + h))
        - math.log(dense.g2_carnahan_starling(phi - h))
    ) / (2 * h)
    assert (vec[1] / vec[0]).real == pytest.approx(-2.0 * (1.0 + phi * dln), rel=1e-8)


# ---------------------------------------------------------------------------------------------
# (d), (e) the 5×5 matrix against the closed forms
# ---------------------------------------------------------------------------------------------


def _match(a, b):
    """Greedy matching of two eigenvalue multisets: the largest distance."""
    b = list(b)
    worst = 0.0
    for x in a:
        j = int(np.argmin([abs(x - y) for y in b]))
        worst = max(worst, abs(x - b.pop(j)))
    return worst


@pytest.mark.parametrize(("eps", "phi"), [(0.9, 0.1), (0.8, 0.2), (0.5, 0.3), (0.95, 0.01)])
def test_full_matrix_eigenvalues_are_the_closed_forms(eps, phi):
    rng = np.random.default_rng(7)
    for _ in range(8):
        kv = rng.normal(size=3)
        kv *= rng.uniform(0.01, 1.0) / np.linalg.norm(kv)
        numeric = np.linalg.eigvals(S.linear_matrix(eps, phi, kv))
        m = S.modes(eps, phi, np.linalg.norm(kv))
        closed = [m.shear, m.shear, *m.longitudinal]
        # eigenvalues of O(0.1–10) from a well-conditioned 5×5: rounding ~1e-14
        assert _match(numeric, closed) < 1e-11
    stacked = S.linear_matrix(eps, phi, rng.normal(size=(4, 2, 3)))
    assert stacked.shape == (4, 2, 5, 5)


@pytest.mark.parametrize(("eps", "phi"), [(0.9, 0.1), (0.8, 0.2), (0.5, 0.3), (0.3, 0.05)])
def test_critical_wave_numbers_are_the_roots_of_the_numeric_eigenvalues(eps, phi):
    rng = np.random.default_rng(3)
    nhat = rng.normal(size=3)
    nhat /= np.linalg.norm(nhat)
    that = np.cross(nhat, [1.0, 0.0, 0.0])
    that /= np.linalg.norm(that)
    basis = np.zeros((5, 3))
    basis[0, 0] = basis[1, 1] = 1.0
    basis[2:, 2] = nhat  # the longitudinal subspace (ρ, θ, n̂·w) of the 5×5 matrix

    def heat(k):
        ev = np.linalg.eigvals(basis.T @ S.linear_matrix(eps, phi, k * nhat) @ basis)
        return max(e.real for e in ev if abs(e.imag) < 1e-12)

    def shear(k):
        t5 = np.concatenate([[0.0, 0.0], that])
        return (t5 @ S.linear_matrix(eps, phi, k * nhat) @ t5).real

    c = S.critical(eps, phi)
    k_heat = optimize.brentq(heat, 0.3 * c.k_heat, 3.0 * c.k_heat, xtol=1e-15)
    k_shear = optimize.brentq(shear, 0.3 * c.k_shear, 3.0 * c.k_shear, xtol=1e-15)
    assert k_heat == pytest.approx(c.k_heat, rel=1e-9)
    assert k_shear == pytest.approx(c.k_shear, rel=1e-9)
    assert c.L_shear == pytest.approx(2 * math.pi / c.k_shear, rel=1e-15)
    assert c.N_heat == pytest.approx(6 * phi * c.L_heat**3 / math.pi, rel=1e-15)
    # the modes change sign there: growth below k_c, decay above
    m = S.modes(eps, phi, [0.9 * c.k_heat, 1.1 * c.k_heat, 0.9 * c.k_shear, 1.1 * c.k_shear])
    assert m.heat[0] > 0 > m.heat[1] and m.shear[2] > 0 > m.shear[3]
    # at k = 0 the heat mode is the shear mode's ζ/2
    m0 = S.modes(eps, phi, 0.0)
    assert m0.heat == pytest.approx(m0.shear, rel=1e-12)


def test_unstable_sizes_for_constant_epsilon():
    sizes = S.unstable_sizes(models.Constant(0.8), 0.2)
    c = S.critical(0.8, 0.2)
    assert sizes["shear"] == {"L": c.L_shear, "N": c.N_shear}
    assert sizes["heat"]["L"] == c.L_heat and c.L_heat > c.L_shear


# ---------------------------------------------------------------------------------------------
# (f) the shear-mode energy with thermal noise
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("box", [12.0, 40.0])  # ε = 0.8, φ = 0.1: L_⊥ ≈ 20.7
def test_shear_energy_closed_form_is_the_ode(box):
    eps, phi = 0.8, 0.1
    k = 2 * math.pi / box
    lam = float(S.modes(eps, phi, k).shear)
    tr = S.transport(eps, phi)
    # noise 2νk²/ω from fluctuation–dissipation, ν = η*η0/(mn), ω with the a2 of the HCS
    w = omega(phi) * moments.frequency_ratio(tr.a2)
    b = 2 * tr.eta * ETA0 / number_density(phi) * k**2 / w
    n = np.array([0.0, 0.5, 5.0, 50.0, 200.0])
    ode = solve_ivp(
        lambda _n, y: [2 * lam * y[0] + b], (0, n[-1]), [1.0], t_eval=n, rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(S.shear_energy(eps, phi, box, n), ode.y[0], rtol=1e-8)
    assert S.shear_energy(eps, phi, box, 0.0) == 1.0
    # onset: y reaches F there (checked on the ODE), inf where the stable box saturates below
    y_inf = b / (-2 * lam) if lam < 0 else math.inf
    for f in (1.2, 3.0, 1e3):
        nf = S.onset(eps, phi, box, factor=f)
        if f >= y_inf:
            assert nf == math.inf
            continue
        at = solve_ivp(lambda _n, y: [2 * lam * y[0] + b], (0, nf), [1.0], rtol=1e-12, atol=1e-14)
        assert at.y[0, -1] == pytest.approx(f, rel=1e-8)
    assert S.onset(1.0, phi, box, factor=1.1) == math.inf  # elastic: y = 1 for ever


def test_shear_energy_along_a_solution_is_the_closed_form_for_constant_epsilon():
    # the integration along a kinetic solution (splines in 𝒩) against the closed form, for a
    # constant-ε solution already in its scaling state: the spline error of r, c (constant
    # here) vanishes, LSODA's rtol is 1e-10
    eps, phi, box = 0.8, 0.1, 40.0
    a2 = hierarchy.scaling_state(eps, order=2, linear=False).a2
    sol = kinetics.solve(t=np.linspace(0, 300, 61), model="constant", epsilon=eps, a2_0=a2)
    n = np.array([1.0, 10.0, 45.0])  # the solution ends at 𝒩 ≈ 49
    closed = S.shear_energy(eps, phi, box, n, a2="quadratic")
    np.testing.assert_allclose(S.shear_energy(sol, phi, box, n), closed, rtol=1e-7)
    f = 20.0
    assert S.onset(sol, phi, box, factor=f) == pytest.approx(
        S.onset(eps, phi, box, factor=f, a2="quadratic"), rel=1e-7
    )


# ---------------------------------------------------------------------------------------------
# (g) viscoelastic particles
# ---------------------------------------------------------------------------------------------

DELTA, PHI = 0.1, 0.1


@pytest.fixture(scope="module")
def visco():
    t = np.concatenate([[0.0], np.logspace(-3, 10, 400)])
    sol = kinetics.solve(DELTA, t, model="full")
    return sol, S.critical_along(sol, PHI)


def test_critical_lengths_grow_as_the_viscoelastic_gas_cools(visco):
    sol, ca = visco
    assert np.all(np.diff(ca.L_shear) > 0) and np.all(np.diff(ca.L_heat) > 0)
    assert np.all(np.diff(ca.epsilon) > 0) and ca.epsilon[-1] < 1.0
    # ε_eff → 1 as δ′ = δ(2u)^{1/10} → 0: L_⊥ ∝ (1 − ε²)^{-1/2} ∝ δ′^{-1/2} ∝ u^{-1/20}
    # at late times (where a2 → 0 and μ2 ∝ δ′); the ratio of two late points within 2 %
    i, j = -80, -1
    assert ca.L_shear[j] / ca.L_shear[i] == pytest.approx(
        (sol.u[j] / sol.u[i]) ** (-1 / 20), rel=0.02
    )
    # the cooling rate per collision against −d ln u/d𝒩 of the solution itself (finite
    # differences on the grid: second order, spacing 0.075 in ln t → 1e-3)
    g = -np.gradient(np.log(sol.u), sol.collisions_per_particle)
    np.testing.assert_allclose(ca.cooling_per_collision[50:-1], g[50:-1], rtol=2e-3)


def test_cooling_exponent_is_the_temperature_derivative_of_mu2(visco):
    _, ca = visco
    # χ_T = 1/2 + (1/10) ∂ln μ2/∂ln δ′ at t = 0 (u = 1, a2 = 0), with μ2 by direct quadrature
    # of the exact ε (moments.mu; not the solver's Chebyshev table), central differences h = 1e-3
    h = 1e-3

    def mu2(d):
        return moments.mu(2, 0.0, models.Viscoelastic(d), v0=math.sqrt(2.0))

    dl = (math.log(mu2(DELTA * math.exp(h))) - math.log(mu2(DELTA * math.exp(-h)))) / (2 * h)
    assert ca.cooling_exponent[0] == pytest.approx(0.5 + dl / 10, rel=1e-6)
    assert 0.55 < ca.cooling_exponent[0] < ca.cooling_exponent[-1] < 0.6
    assert ca.cooling_exponent[-1] == pytest.approx(0.6, abs=1e-3)  # μ2 ∝ δ′ as δ′ → 0
    # the heat mode is more stable than at constant ε = ε_eff (χ_T > 1/2)
    const = S.critical(float(ca.epsilon[0]), PHI, a2=0.0)
    assert ca.k_heat[0] < const.k_heat
    assert ca.k_shear[0] == pytest.approx(const.k_shear, rel=1e-9)


@pytest.mark.parametrize("box", [40.0, 80.0])
def test_restabilisation_time_is_where_critical_along_crosses(visco, box):
    sol, ca = visco
    res = S.restabilisation(DELTA, PHI, box, t_max=1e10)
    for mode, lc in (("shear", ca.L_shear), ("heat", ca.L_heat)):
        r = res[mode]
        assert r.unstable_initially == (box > lc[0])
        if not r.unstable_initially:
            assert (r.t, r.collisions_per_particle, r.temperature_time) == (0.0, 0.0, 1.0)
            continue
        # independent: linear interpolation of ln L_c in ln t on the fixture's grid (400
        # points, not restabilisation's 300 to 1e10, which bisects on splined states)
        j = int(np.flatnonzero(lc >= box)[0])
        x = np.log(sol.t[j - 1 : j + 1])
        t_star = math.exp(np.interp(math.log(box), np.log(lc[j - 1 : j + 1]), x))
        assert r.t == pytest.approx(t_star, rel=2e-3)
        n_star = np.interp(math.log(t_star), x, sol.collisions_per_particle[j - 1 : j + 1])
        assert r.collisions_per_particle == pytest.approx(n_star, rel=2e-3)
        assert r.temperature_time == pytest.approx(
            1.0 / np.exp(np.interp(math.log(t_star), x, np.log(sol.u[j - 1 : j + 1]))), rel=5e-3
        )


def test_shear_energy_peaks_where_the_box_restabilises(visco):
    # two routes: the noise-driven y(𝒩) integrated along the solution turns over where its
    # growth rate r(𝒩) = −b/y < 0 has just crossed zero, i.e. shortly after the restabilisation
    # found by bisection on L_⊥(t) = L (here y ≈ 40 at the peak, so within 10 %)
    sol, _ = visco
    box = 38.0
    n_r = S.restabilisation(DELTA, PHI, box, t_max=1e10)["shear"].collisions_per_particle
    n = np.linspace(0.5 * n_r, 1.5 * n_r, 801)
    peak = n[np.argmax(S.shear_energy(sol, PHI, box, n))]
    assert n_r < peak < 1.1 * n_r
    assert S.onset(sol, PHI, box, factor=10.0) < n_r < S.onset(sol, PHI, 3 * box, factor=1e9)


def test_restabilisation_limits_and_initial_sizes(visco):
    _, ca = visco
    early = S.restabilisation(DELTA, PHI, 1e4, t_max=10.0, n_grid=20)
    assert early["shear"].unstable_initially and early["shear"].t == math.inf
    sizes = S.unstable_sizes(models.Viscoelastic(DELTA), PHI)
    assert sizes["shear"]["L"] == pytest.approx(ca.L_shear[0], rel=1e-12)
    assert sizes["heat"]["N"] == pytest.approx(6 * PHI * ca.L_heat[0] ** 3 / math.pi, rel=1e-12)
    # the other a2 choice (GD's a2(ε_eff)) moves L_c by well under 1 %
    sol = kinetics.solve(DELTA, [0.0, 1e-2, 1e2], model="full")
    gd = S.critical_along(sol, PHI, a2="gd")
    np.testing.assert_allclose(gd.L_shear, S.critical_along(sol, PHI).L_shear, rtol=1e-2)


def test_critical_along_a_constant_epsilon_solution_is_critical():
    sol = kinetics.solve(t=[0.0, 1.0, 100.0], model="constant", epsilon=0.8)
    ca = S.critical_along(sol, 0.2, a2="gd")
    c = S.critical(0.8, 0.2)
    np.testing.assert_allclose(ca.k_shear, c.k_shear, rtol=1e-13)
    np.testing.assert_allclose(ca.L_heat, c.L_heat, rtol=1e-13)


# ---------------------------------------------------------------------------------------------
# (h) bad inputs, and the documented table
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: S.transport(0.0, 0.1), "epsilon"),
        (lambda: S.transport(1.5, 0.1), "epsilon"),
        (lambda: S.transport(math.nan, 0.1), "epsilon"),
        (lambda: S.transport(True, 0.1), "epsilon"),
        (lambda: S.transport(0.8, 0.5), "packing_fraction"),
        (lambda: S.transport(0.8, -0.1), "packing_fraction"),
        (lambda: S.transport(0.8, 0.1, a2="other"), "a2"),
        (lambda: S.transport(models.Viscoelastic(0.1), 0.1), "restitution"),
        (lambda: S.critical(0.8, 0.0), "packing_fraction"),
        (lambda: S.modes(0.8, 0.1, [-1.0]), "k"),
        (lambda: S.modes(0.8, 0.1, "a"), "k"),
        (lambda: S.linear_matrix(0.8, 0.1, [1.0, 2.0]), "k_vector"),
        (lambda: S.shear_energy(0.8, 0.1, 0.0, [1.0]), "box_length"),
        (lambda: S.shear_energy(0.8, 0.1, 10.0, [-1.0]), "collisions"),
        (lambda: S.onset(0.8, 0.1, 10.0, factor=1.0), "factor"),
        (lambda: S.critical_along("x", 0.1), "solution"),
        (lambda: S.critical_along(kinetics.solve(0.1, [0.0, 1.0]), 0.1), "model"),
        (lambda: S.restabilisation(0.0, 0.1, 10.0), "delta"),
        (lambda: S.restabilisation(0.6, 0.1, 10.0), "delta"),
        (lambda: S.restabilisation(0.1, 0.1, -1.0), "box_length"),
        (lambda: S.restabilisation(0.1, 0.1, 10.0, t_max=1e40), "t_max"),
        (lambda: S.restabilisation(0.1, 0.1, 10.0, a2="gdd"), "a2"),
        (lambda: S.a2_gd(0.0), "epsilon"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_an_elastic_law_is_never_unstable():
    # Viscoelastic(0) is ε ≡ 1 (its constant_epsilon): no finite box is unstable
    for law in (models.Viscoelastic(0.0), models.Constant(1.0)):
        sizes = S.unstable_sizes(law, 0.1)
        assert sizes["shear"]["L"] == sizes["heat"]["L"] == math.inf


def test_shear_energy_refuses_collisions_beyond_the_solution():
    sol = kinetics.solve(t=[0.0, 1.0], model="constant", epsilon=0.8)
    with pytest.raises(ValueError, match="collisions"):
        S.shear_energy(sol, 0.1, 10.0, [100.0])


def test_the_documented_table_is_the_computed_one():
    page = (Path(__file__).resolve().parents[1] / "docs" / "stability.md").read_text()
    assert tables.critical_table() in page


@pytest.mark.slow
def test_the_documented_viscoelastic_table_is_the_computed_one():
    page = (Path(__file__).resolve().parents[1] / "docs" / "stability.md").read_text()
    assert tables.viscoelastic_table() in page


def test_the_tables_are_the_numbers_of_the_theory():
    # the report writes the theory's numbers: one row per (φ, ε), cells as documented
    lines = tables.critical_table(epsilons=[0.8], packing_fractions=[0.2]).splitlines()
    assert lines[1] == "|---|---|---|---|---|---|---|---|"
    c = S.critical(0.8, 0.2)
    assert lines[2] == (
        f"| 0.2 | 0.8 | {c.k_shear:.4f} | {c.k_heat:.4f} | {c.L_shear:.2f} | {c.L_heat:.2f} | "
        f"{c.N_shear:.4g} | {c.N_heat:.4g} |"
    )
    with pytest.raises(ValueError, match="packing_fractions"):
        tables.critical_table(packing_fractions=[0.6])


def test_stability_is_the_public_api_of_its_four_modules():
    from granulargas.theory import fluctuations, hydrodynamics, quasistatic, transport

    parts = (transport, hydrodynamics, quasistatic, fluctuations)
    for name in S.__all__:
        homes = [m for m in parts if name in m.__all__]
        assert len(homes) == 1, name
        assert getattr(S, name) is getattr(homes[0], name)
