"""DSMC against the kinetic theory (validation tier: small in CI, GG_FULL=1 for full size).

Tolerances are statistical (standard errors from independent ensemble members) plus, where a
theory is truncated, the bound its truncation implies, derived where it is used. The measured
numbers at full size are in docs/validation.md."""

import math

import numpy as np
import pytest
from tests_support import FULL, z_limit

import granulargas as gg
from granulargas import dsmc
from granulargas.analysis import common, scales
from granulargas.analysis import dsmc as dsmc_analysis
from granulargas.theory import chapman_enskog

pytestmark = pytest.mark.validation

SCALE = scales.DSMC_VALIDATION["full" if FULL else "small"]


#: Relative sensitivity of the cooling rate to a2: constant ε, μ2 ∝ 1 + 3a2/16; viscoelastic
#: (eq. ``genseteq1``), a rate A(1 + (6/25) a2) − B(1 + (119/400) a2) with q = B/A in (0, 1),
#: whose relative a2 sensitivity (6/25 − (119/400) q)/(1 − q) is at most 6/25.
SENSITIVITY = {"constant": 3.0 / 16.0, "viscoelastic": 6.0 / 25.0}


def truncation_bound_u(a2_dsmc, a2_theory, u_theory, kind):
    """Bound on |ln u_dsmc − ln u_theory| from a difference of a2 alone: the cooling rate is
    ∝ (1 + s a2 + O(a2²)) with s = SENSITIVITY[kind], and −ln u accumulates it, so
    Δ ln u ≈ s max|Δa2| |ln u|."""
    return SENSITIVITY[kind] * np.max(np.abs(a2_dsmc - a2_theory)) * np.abs(np.log(u_theory))


@pytest.fixture(scope="module")
def haff_rows():
    n, ens = SCALE["haff"]
    return dsmc_analysis.haff(n=n, ensemble=ens)


@pytest.fixture(scope="module")
def visco_rows():
    n, ens = SCALE["visco"]
    # δ = 0.3 at full size only (CI time): the small runs cover 0.05 … 0.16
    deltas = (0.05, 0.1, 0.16, 0.3) if FULL else (0.05, 0.1, 0.16)
    return dsmc_analysis.viscoelastic(deltas=deltas, n=n, ensemble=ens, t_max=SCALE["t_max"])


@pytest.mark.parametrize("eps", [0.95, 0.9, 0.8, 0.7, 0.6, 0.5])
def test_haff_law_with_the_theory_of_a2(haff_rows, eps):
    r = haff_rows.at(epsilon=eps)
    ds, th = r.dataset, r.theory
    u, err = ds.u.values[1:], ds.u_stderr.values[1:]
    z = z_limit(ds.attrs["ensemble"], u.size)
    bound = truncation_bound_u(ds.a2.values[1:], th.a2[1:], th.u[1:], "constant")
    dev = np.abs(np.log(u / th.u[1:]))
    assert np.all(dev <= z * err / u + bound), np.max(dev - z * err / u - bound)
    # the gas really followed Haff's t^-2 over the run: u fell by more than a decade (at
    # ε = 0.95 80 collisions per particle take u to 0.07, at ε = 0.5 to 1e-9)
    assert u[-1] < 0.1
    # 𝒩(t) = ∫ √u R(a2) dt with R = 1 − a2/16 + …: |Δ𝒩|/𝒩 <= |Δ ln u|/2 + max|Δa2|/16
    n, n_err = ds.collisions_per_particle.values[1:], ds.collisions_per_particle_stderr.values[1:]
    n_th = th.collisions_per_particle[1:]
    da = np.max(np.abs(ds.a2.values[1:] - th.a2[1:]))
    assert np.all(np.abs(n - n_th) <= z * n_err + (0.5 * bound + da / 16) * n_th)


@pytest.mark.parametrize("eps", [0.95, 0.9, 0.8, 0.7, 0.6])
def test_scaling_state_against_the_second_sonine_approximation(haff_rows, eps):
    """a2 and a3 of the scaling state against the Sonine approximation of order 3 (a2, a3 with
    the quadratic terms): within the statistical error plus what the order neglects, the
    shift S_k a4 by the fourth coefficient as the simulation measures it (its error
    included; :func:`granulargas.analysis.dsmc.sonine_check`). No other allowance. The bound is
    first order in a4, so it means something only where the coefficients decrease: ε >= 0.6,
    where the measured |a4| is at most a third of |a3| (asserted at full size below); at
    ε = 0.5 the expansion fails (next test)."""
    r = haff_rows.at(epsilon=eps)
    state = r.sonine["3 quadratic"]
    z = z_limit(r.dataset.attrs["ensemble"], 2 * len(haff_rows))
    for k, name in enumerate(("a2", "a3")):
        check = dsmc_analysis.sonine_check(
            getattr(r, name), state.a[k], state.sensitivity[k], r.a4, z
        )
        assert check["within"], (eps, name, check)


@pytest.mark.skipif(not FULL, reason="needs the full size to resolve a2 to 1e-4")
def test_the_first_sonine_a2_is_rejected_and_the_expansion_fails_at_strong_dissipation(
    haff_rows,
):
    """At full size: the first-Sonine a2 (van Noije & Ernst) is rejected by statistics alone
    at every ε <= 0.9 (at ε = 0.95 it is 8σ off, at the edge of z); the measured coefficients
    decrease, |a4| < |a3|/3, from ε = 0.6 up, which the first-order bound of the previous test
    needs; at ε = 0.5 |a4| is as large as |a3| and neither order 3 nor order 4 gives a3 within
    statistics: the Sonine expansion of the scaling state fails there."""
    z = z_limit(haff_rows.at(epsilon=0.9).dataset.attrs["ensemble"], 2 * len(haff_rows))
    for r in haff_rows:
        if r.epsilon <= 0.9:
            assert abs(r.a2.z(r.a2_first_sonine)) > z, r.epsilon
        if r.epsilon >= 0.6:
            assert abs(r.a4.value) < abs(r.a3.value) / 3, r.epsilon
    r = haff_rows.at(epsilon=0.5)
    assert abs(r.a4.value) > 0.8 * abs(r.a3.value)
    for key in ("3 quadratic", "4 quadratic"):
        assert abs(r.a3.z(r.sonine[key].a3)) > z, key


def test_a2_collapses_onto_one_curve_in_delta_prime(visco_rows):
    """The δ′ scaling in the simulation: where runs of different δ pass the same δ′ = 0.05
    (δ = 0.05 at t ≈ 10 τ_c(0), after the first relaxation; δ = 0.1 and 0.16 late), their a2
    agree with each other within statistics."""
    import itertools

    from granulargas.analysis import sonine as sonine_analysis

    at = {}
    for r in visco_rows:
        m = sonine_analysis.at_delta_prime(r.dataset, r.delta, 0.05)
        if m is not None:
            at[r.delta] = m
    assert len(at) >= 2, at
    z = z_limit(visco_rows.first.dataset.attrs["ensemble"], len(at) ** 2)
    for (d1, m1), (d2, m2) in itertools.combinations(at.items(), 2):
        assert abs(m1.value - m2.value) <= z * math.hypot(m1.stderr, m2.stderr), (d1, d2)


@pytest.mark.parametrize(
    ("rows", "key"), [("haff_rows", {"epsilon": 0.9}), ("visco_rows", {"delta": 0.1})]
)
def test_self_diffusion_against_the_corrected_theory(rows, key, request):
    """Constant ε = 0.9 (from 𝒩 = 20 on) and viscoelastic δ = 0.1 (from t = 100 τ_c(0) on):
    the increase of ⟨Δr²⟩ against 6∫D dt with the Chapman–Enskog D of 4 Sonine terms, the
    cooling term of errata N4 and the cooling state's a2, a3 (order-3 theory), within the
    statistical error plus the change from 3 to 4 terms."""
    r = request.getfixturevalue(rows).at(**key)
    m = r.msd_ratio_ce4
    z = z_limit(r.dataset.attrs["ensemble"], 2)
    assert abs(m.value - 1.0) <= z * m.stderr + r.msd_ce_truncation, m


def test_full_theory_follows_the_simulation(visco_rows):
    for r in visco_rows:
        d, ds, th = r.delta, r.dataset, r.full
        u = ds.u.values[1:]
        z = z_limit(ds.attrs["ensemble"], 2 * u.size * len(visco_rows))
        bound = truncation_bound_u(ds.a2.values[1:], th.a2[1:], th.u[1:], "viscoelastic")
        dev = np.abs(np.log(u / th.u[1:]))
        assert np.all(dev <= z * ds.u_stderr.values[1:] / u + bound), d


def test_second_sonine_theory_follows_a2_and_a3(visco_rows):
    """a2(t) and a3(t) against the full theory of order 3 (exact ε, a2 and a3): within the
    statistical error plus the quasi-static shift S_k(t) a4(t) by the fourth coefficient as
    the simulation measures it, at every time (:func:`dsmc_analysis.series_check`)."""
    for r in visco_rows:
        d, ds = r.delta, r.dataset
        z = z_limit(ds.attrs["ensemble"], 2 * (ds.sizes["t"] - 1) * len(visco_rows))
        for name in ("a2", "a3"):
            check = dsmc_analysis.series_check(ds, r.full3, r.full3_sensitivity, z, name)
            worst = np.max(np.abs(check["difference"]) / check["allowance"])
            assert check["within"], (d, name, worst)


@pytest.mark.skipif(not FULL, reason="needs the full size to tell the orders apart")
def test_order_three_is_closer_to_the_simulated_a2_than_order_two(visco_rows):
    """The bound of the previous test is wide (the Bonferroni z over every time of every run),
    wide enough for order 2 as well; what tells the orders apart is the sum of squared
    deviations over the times, in standard errors: at full size order 3 brings it from 139,
    460, 637, 659 (δ = 0.05, 0.1, 0.16, 0.3; 60 times each) to 81, 114, 69, 57."""
    for r in visco_rows:
        d, ds = r.delta, r.dataset
        err = ds.a2_stderr.values[1:]
        chi2 = {
            o: float(np.sum(((ds.a2.values[1:] - th.a2[1:]) / err) ** 2))
            for o, th in ((2, r.full), (3, r.full3))
        }
        assert chi2[3] < 0.6 * chi2[2], (d, chi2)


def test_the_paper_equations_hold_at_small_delta_and_fail_at_large(visco_rows):
    """model="paper": at δ = 0.05 u follows the simulation as the full theory does (within
    statistics and the a2-difference bound); at δ = 0.16 it does not."""
    for d, expect in ((0.05, True), (0.16, False)):
        r = visco_rows.at(delta=d)
        ds, th = r.dataset, r.paper
        u = ds.u.values[1:]
        z = z_limit(ds.attrs["ensemble"], 2 * u.size)
        bound = truncation_bound_u(ds.a2.values[1:], th.a2[1:], th.u[1:], "viscoelastic")
        within = np.abs(np.log(u / th.u[1:])) <= z * ds.u_stderr.values[1:] / u + bound
        assert bool(np.all(within)) is expect, d


def test_the_paper_positive_a2_maximum_is_not_in_the_simulated_gas(visco_rows):
    """δ = 0.16: the truncated equations (model="paper") predict a positive a2 maximum near
    t = 3.5 τ_c(0); the simulated gas has a2 < 0 there, many standard errors away, as the full
    theory says."""
    r = visco_rows.at(delta=0.16)
    p = r.a2_at_paper_max
    z = z_limit(r.dataset.attrs["ensemble"], 2)
    assert p.paper > 0.003
    assert p.dsmc.value < 0
    assert p.dsmc.z(p.paper) < -z
    # the full theory of order 3, within statistics plus what a4 shifts
    ds = r.dataset
    i = int(np.argmin(np.abs(ds.t.values - p.t)))
    check = dsmc_analysis.series_check(ds, r.full3, r.full3_sensitivity, z, "a2", first=i)
    assert abs(check["difference"][0]) <= check["allowance"][0]


def test_a2_does_not_depend_on_block_size_or_step():
    """The block decomposition and the step length are algorithmic: a2 of the scaling state
    (ε = 0.5, where it is largest) agrees within statistics between one block (the exact Kac
    process), the default, and the largest collisions_per_step/block_size allowed. (Beyond
    the limit it does not: 10 collisions per step in blocks of 64 give a2 7 % low.)"""
    n, ens = (200_000, 8) if FULL else (20_000, 6)
    t = dsmc.log_times(common.haff_time(0.5, 40), 20, t_min=0.1)
    vals = []
    for kw in (
        {"block_size": 1 << 24, "collisions_per_step": 0.5},
        {},
        {"block_size": 512, "collisions_per_step": 2.5},  # the largest ratio allowed
    ):
        ds = dsmc.simulate(n, gg.Constant(0.5), t, seed=21, ensemble=ens, **kw)
        vals.append(dsmc_analysis.scaling_a2(ds, 10))
    z = z_limit(ens, 2)
    for a in vals[1:]:
        assert abs(a.value - vals[0].value) <= z * math.hypot(a.stderr, vals[0].stderr), vals


def test_moments_agree_with_a_recomputation_from_the_velocities():
    sim = dsmc.Simulation(50_000, gg.Constant(0.6), seed=4)
    sim.advance(30.0)
    o = sim.observe()
    v2 = np.sum(sim.velocities() ** 2, axis=1)
    c2 = v2 / (2 * v2.mean() / 3)
    a2 = 4 / 15 * np.mean(c2**2) - 1
    # a3 from ⟨c⁶⟩ = (105/8)(1 + 3 a2 − a3) (Sonine polynomials of order 3, ⟨c²⟩ = 3/2)
    a3 = 1 + 3 * a2 - 8 / 105 * np.mean(c2**3)
    # a4 from ⟨c⁸⟩ = ν08 + a2 ν28 + a3 ν38 + a4 ν48 (the exact ν of the Sonine polynomials)
    nu = [float(gg.sonine.nu_exact(k, 8)) for k in range(5)]
    a4 = (np.mean(c2**4) - nu[0] - a2 * nu[2] - a3 * nu[3]) / nu[4]
    assert o.a2 == pytest.approx(a2, abs=1e-12)
    assert o.a3 == pytest.approx(a3, abs=1e-12)
    assert o.a4 == pytest.approx(a4, abs=1e-11)
    assert o.u == pytest.approx(v2.mean() / 3, rel=1e-12)
    r2 = np.sum(sim.displacements() ** 2, axis=1).mean() / 1.5
    assert o.msd == pytest.approx(r2, rel=1e-12)
    hist, _ = np.histogram(np.sqrt(c2), bins=o.histogram.size, range=(0, 10))
    assert np.array_equal(hist, o.histogram)


def test_self_diffusion_of_the_elastic_gas():
    """Free flights and the lag correction of the positions at collisions: the ballistic start
    ⟨Δr²⟩ = 2t²(1 − t/(3τ_v)) (units D0 τ_c(0)), the diffusive slope, and the intercept −τ_v of
    an exponential velocity autocorrelation with τ_v = τ_E = 1.5 τ_c(0). The slope exceeds the
    first Chapman–Enskog D0 by the higher Sonine terms for hard spheres: 1, 59/58, 1.01869,
    1.01890 (4 terms, :mod:`granulargas.theory.chapman_enskog`), → about 1.01895 (terms 5–8:
    1.0189404 … 1.0189534), which the slope is compared with."""
    n, ens = (100_000, 8) if FULL else (5_000, 16)
    r = dsmc_analysis.self_diffusion_elastic(n=n, ensemble=ens)
    z = z_limit(ens, 3)
    t = 0.01
    assert abs(r.ballistic.value - (1 - t / 4.5)) <= z * r.ballistic.stderr + 1e-4
    # the slope against the Chapman–Enskog D of 4 Sonine terms; the elastic sequence
    # increases with shrinking steps, so the step from 3 to 4 terms (2.1e-4) bounds what is
    # left (terms 5–8 add 5e-5)
    d = r.D_over_D0
    ce = chapman_enskog.convergence(None, max_terms=4)
    assert abs(d.value - ce[3]) <= z * d.stderr + (ce[3] - ce[2])
    # the intercept of the line fitted from t_max/3 on: −τ_v, up to the slope's 2 % correction
    assert abs(r.tau_v.value - 1.5) <= z * r.tau_v.stderr + 0.05 * 1.5
