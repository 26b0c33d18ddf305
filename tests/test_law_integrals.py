"""The g integrals and moments of the collision integral for any restitution law: the
quadrature split at a law's breakpoints, its table along ln u, and the moments built on them,
against the closed forms, the former viscoelastic route, mpmath and scipy."""

import math
from dataclasses import dataclass

import mpmath as mp
import numpy as np
import pytest
from scipy import integrate

from granulargas import kinetics as KT
from granulargas import models
from granulargas.theory import law_integrals as LI
from granulargas.theory import law_moments as LM
from granulargas.theory import moments as M


@dataclass(frozen=True)
class Flat(models.RestitutionLaw):
    """A constant ε that does not say so (no constant_epsilon): the quadrature's route."""

    kind = "test_flat"
    value: float

    def evaluate(self, v):
        return np.full(np.shape(v), self.value)

    def params(self):
        return {"value": self.value}


#: every (j, m) the moments of order 5 and the velocity kernel need
PAIRS = sorted(
    set().union(*(M.kernel_pairs(M.sonine_kernel(2 * k, 5)) for k in range(1, 6)))
    | M.kernel_pairs(M.velocity_kernel())
)


def _closed_excess(eps, pairs):
    return np.array([math.expm1(j * math.log(eps)) * LI.elastic_integral(m) for j, m in pairs])


@pytest.mark.parametrize("eps", [0.3, 0.8, 0.999])
@pytest.mark.parametrize("u", [1.0, 1e-6, 40.0])
def test_quadrature_of_a_constant_law_is_its_closed_form(eps, u):
    ints = LI.Integrals(Flat(eps), PAIRS)
    closed = _closed_excess(eps, ints.pairs)
    live = ints.j > 0
    assert ints.excess(u)[live] == pytest.approx(closed[live], rel=1e-13)
    assert np.all(ints.excess(u)[~live] == 0.0)
    # I = G + ΔI: to 1e-14 of G (where ε^j ≪ 1 the sum cancels G)
    total = M.maxwell_integrals(ints.pairs, eps)
    diff = ints.total(u) - np.array([total[p] for p in ints.pairs])
    assert np.max(np.abs(diff) / ints.elastic) < 1e-14
    # the law that says it is constant takes the closed form itself
    assert LI.Integrals(models.Constant(eps), PAIRS).excess(u)[live] == pytest.approx(
        closed[live], rel=1e-15
    )


def test_moments_of_a_constant_law_against_the_closed_forms():
    for eps in (0.5, 0.9):
        for law in (models.Constant(eps), Flat(eps)):
            mom = LM.LawMoments(law, 2)
            for a2 in (-0.05, 0.0, 0.1):
                m2, m4 = mom.mu2_mu4(0.3, a2)
                assert m2 == pytest.approx(M.mu_constant(2, eps, a2), rel=1e-13)
                assert m4 == pytest.approx(M.mu_constant(4, eps, a2), rel=1e-13)
                ratio = (1 + eps) / 2 * (1 + 3 * a2 / 16 + 9 * a2**2 / 1024)
                assert mom.tau_v_ratio(0.3, a2) == pytest.approx(ratio, rel=1e-13)
        # order 4: every μ_p against the Γ-function integrals of the kernels
        a = [0.02, -0.01, 0.005]
        poly = LM.LawMoments(Flat(eps), 4).polynomials(2.0)
        for k, p in enumerate(poly, start=1):
            assert p(a) == pytest.approx(M.mu_sonine(2 * k, a, eps), rel=1e-12)


def test_an_elastic_gas_has_exactly_zero_cooling():
    for law in (models.Viscoelastic(0.0), models.PowerLaw(1e9, 0.3), Flat(1.0)):
        mom = LM.LawMoments(law, 3)
        assert mom.polynomials(1.0)[0]([0.1, -0.05]) == 0.0
    assert LM.LawMoments(models.PowerLaw(1e9, 0.3), 2).mu2_mu4(1.0, 0.2)[0] == 0.0


@pytest.mark.parametrize("delta", [1e-3, 0.1, 0.4])
def test_viscoelastic_moments_against_the_former_delta_route(delta):
    # KT._FullMoments tabulates in √δ' and integrates in g^{1/5}: another variable and
    # another quadrature
    full = KT._FullMoments(delta, "force", delta * 2**0.1)
    mom = LM.LawMoments(models.Viscoelastic(delta), 2)
    for u in (1.0, 0.2, 1e-4, 1e-12):
        dp = delta * (2 * u) ** 0.1
        for a2 in (-0.03, 0.0, 0.04):
            old, new = full(dp, a2), mom.mu2_mu4(u, a2)
            assert new[0] == pytest.approx(old[0], rel=1e-11)
            assert new[1] == pytest.approx(old[1], rel=1e-11, abs=1e-14)
            assert mom.tau_v_ratio(u, a2) == pytest.approx(full.tau_v_ratio(dp, a2), rel=1e-12)


def _power(v, v_c, exponent):
    return mp.mpf(1) if v <= v_c else (v / v_c) ** (-exponent)


@pytest.mark.parametrize("u", [1.0, 0.02, 8.0])
def test_a_kinked_power_law_integral_against_mpmath(u):
    v_c, exponent = mp.mpf("0.5"), mp.mpf("0.234")
    law = models.PowerLaw(0.5, 0.234)
    pairs = [(1, 2), (2, 2), (4, 8), (3, 12)]
    ours = LI.integrals(law, pairs, math.sqrt(2 * u))
    with mp.workdps(30):
        v0 = mp.sqrt(2 * mp.mpf(u))
        g_c = v_c / v0
        for j, m in pairs:
            ref = mp.quad(
                lambda g, j=j, m=m: (
                    g ** (m + 1) * mp.exp(-g * g / 2) * _power(g * v0, v_c, exponent) ** j
                ),
                [0, g_c, 2 * g_c + 1, 10, 30, mp.inf],
            )
            assert ours[(j, m)] == pytest.approx(float(ref), rel=1e-13), (j, m)
    # the g^{1/5} rule that ignores the kink is far off: the split matters
    plain = M.quadrature_integrals(lambda g: law(g * math.sqrt(2 * u)), pairs, 200)
    assert max(abs(plain[p] / ours[p] - 1) for p in pairs) > 1e-9


def test_an_elastic_plastic_integral_against_scipy():
    law = models.ElasticPlastic(0.3)
    v0 = math.sqrt(2 * 0.1)
    g_y = 0.3 / v0
    ours = LI.integrals(law, [(2, 2)], v0)[(2, 2)]
    ref = sum(
        integrate.quad(
            lambda g: g**3 * math.exp(-g * g / 2) * law(g * v0) ** 2,
            a,
            b,
            epsabs=0,
            epsrel=1e-13,
            limit=200,
        )[0]
        for a, b in ((0, g_y), (g_y, 4 * g_y), (4 * g_y, 40))
    )
    assert ours == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize(
    "law",
    [
        models.Viscoelastic(0.1),
        models.PowerLaw(0.1, 0.234),
        models.PowerLaw(2.0, 1.5),
        models.ElasticPlastic(0.2),
        models.Tabulated([0.0, 0.05, 0.3, 1.0, 3.0], [0.9, 0.85, 0.7, 0.6, 0.5]),
    ],
    ids=["viscoelastic", "ice", "steep-power", "elastic-plastic", "table"],
)
def test_the_table_along_ln_u_against_the_quadrature(law):
    pairs = sorted(M.kernel_pairs(M.sonine_kernel(4, 2)) | M.kernel_pairs(M.sonine_kernel(2, 2)))
    table = LI.ExcessTable(law, pairs)
    rng = np.random.default_rng(7)
    worst = 0.0
    for x in rng.uniform(-40.0, 3.0, 80):
        direct = table.integrals.excess(math.exp(x))
        live = direct != 0.0
        got = table.at_log(x)
        # where the quadrature's reach ends (v_c/v0 near g_max) ΔI is below 1e-25 of G
        assert np.all(np.abs(got[~live]) < 1e-25 * table.integrals.elastic[~live])
        if live.any():
            worst = max(worst, float(np.max(np.abs(got[live] / direct[live] - 1))))
    # relative, also where ΔI is tiny (the power law's e^{−v_c²/(4u)} at small u)
    assert worst < 1e-11
    assert table.error < 1e-11


def test_the_table_reaches_tiny_excess_with_relative_accuracy():
    law = models.PowerLaw(0.1, 0.234)
    table = LI.ExcessTable(law, [(2, 2)])
    u = 1e-4  # g_c = v_c/(2u)^{1/2} ≈ 7: ΔI ≈ e^{−25} of its elastic part
    direct = table.integrals.excess(u)[0]
    assert 0 > direct > -1e-9 * LI.elastic_integral(2)
    assert table(u)[0] == pytest.approx(direct, rel=1e-11)


def test_bad_laws_are_refused():
    with pytest.raises(ValueError, match="restitution"):
        LI.Integrals(lambda v: v, [(1, 2)])
    with pytest.raises(ValueError, match="law"):
        LM.LawMoments(0.8, 2)
    with pytest.raises(ValueError, match="pairs"):
        LI.Integrals(models.Constant(0.5), [(1, 3)])

    @dataclass(frozen=True)
    class Broken(models.RestitutionLaw):
        kind = "test_broken"

        def evaluate(self, v):
            return np.full(np.shape(v), np.nan)

        def params(self):
            return {}

    with pytest.raises(ValueError, match="finite"):
        LI.integrals(Broken(), [(1, 2)])
    with pytest.raises(ValueError, match="order"):
        LM.LawMoments(models.Constant(0.5), 3).mu2_mu4(1.0, 0.0)
