"""Initial states (:mod:`granulargas.engines.initial`), each checked by a route other than its
own construction: the Sonine coefficients recovered from the sampled moments, a KS test of
the speeds against the speed distribution's CDF by quadrature, the range of a2 where f ≥ 0
by sympy, and the final states against the engines' own velocities and checkpoints."""

import math
from itertools import pairwise

import numpy as np
import pytest
from scipy import integrate, interpolate, stats

import granulargas as gg
from granulargas.engines import driver, dsmc, edmd, initial
from granulargas.theory import sonine

#: The recovery tests' sample: 20 members of 50 000 particles (N = 10⁶ in all).
MEMBERS, N_MEMBER = 20, 50_000


def _coefficients(v):
    """(a2, a3) of velocities ``v`` measured as the engines do (c in the instantaneous v0)."""
    v0 = math.sqrt(2.0 * np.einsum("ij,ij->", v, v) / (3.0 * len(v)))
    c2 = np.einsum("ij,ij->i", v, v) / v0**2
    a = sonine.coefficients_from_moments(np.array([c2.mean(), (c2**2).mean(), (c2**3).mean()]))
    return a[1], a[2]


def _recovered(state, seed=11):
    """Means and standard errors of a2 and a3 over the members (N = 10⁶)."""
    seeds = [driver.member_seed(seed, m) for m in range(MEMBERS)]
    a = np.array([_coefficients(state.velocities(N_MEMBER, s)) for s in seeds])
    return a.mean(axis=0), a.std(axis=0, ddof=1) / math.sqrt(MEMBERS)


@pytest.mark.slow
@pytest.mark.parametrize("a2, a3", [(0.1, 0.0), (0.3, -0.1), (-0.05, -0.02)])
def test_the_sampled_moments_give_back_a2_and_a3(a2, a3):
    mean, err = _recovered(initial.Sonine(a2, a3))
    z = np.abs(mean - [a2, a3]) / err
    assert np.all(z < 4), (mean, err, z)
    assert np.all(err < 0.01)  # a test that could fail: errors well below the values


@pytest.mark.slow
def test_the_raw_draws_have_the_moments_of_theory_sonine():
    """Without normalising: ⟨c⁴⟩ and ⟨c⁶⟩ at c = |v|/(2u)^{1/2} against
    :func:`~granulargas.theory.sonine.moment`, and ⟨c²⟩ = 3/2 (the temperature is u)."""
    state = initial.Sonine(0.2, -0.05, u=2.5)
    v = state.sample(10**6, initial.generator(3), normalise=False)
    c2 = np.einsum("ij,ij->i", v, v) / (2.0 * 2.5)
    for k, p in ((1, 2), (2, 4), (3, 6)):
        expect = sonine.moment(p, [0.0, 0.2, -0.05])
        z = abs(np.mean(c2**k) - expect) / (np.std(c2**k) / math.sqrt(c2.size))
        assert z < 4, (p, np.mean(c2**k), expect, z)


def _speed_cdf(a2, a3):
    """The CDF of 4πc² φ(c)[1 + a2 S2(c²) + a3 S3(c²)] by quadrature (scipy.integrate.quad
    on a grid, cumulated, then a monotone interpolant)."""

    def density(c):
        x = c * c
        bracket = 1.0 + a2 * sonine.sonine(2, x) + a3 * sonine.sonine(3, x)
        return 4.0 * math.pi * c * c * math.pi**-1.5 * math.exp(-x) * float(bracket)

    grid = np.linspace(0.0, 7.0, 1401)
    pieces = [integrate.quad(density, lo, hi, epsabs=1e-14)[0] for lo, hi in pairwise(grid)]
    cdf = np.concatenate([[0.0], np.cumsum(pieces)])
    assert cdf[-1] == pytest.approx(1.0, abs=1e-10)  # f is normalised (a1 = 0)
    spline = interpolate.PchipInterpolator(grid, cdf)
    return lambda c: np.clip(spline(np.minimum(c, 7.0)), 0.0, 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("a2, a3", [(0.4, 0.0), (0.2, -0.1)])
def test_the_speeds_pass_a_ks_test_against_the_exact_cdf(a2, a3):
    state = initial.Sonine(a2, a3)
    c = state.speeds(200_000, initial.generator(5))
    p = stats.kstest(c, _speed_cdf(a2, a3)).pvalue
    assert p > 1e-3, p
    # the test sees a wrong shape: the same speeds against the Maxwellian's
    assert stats.kstest(c, _speed_cdf(0.0, 0.0)).pvalue < 1e-6
    # and the velocities: |v|/v0 (raw draws) and isotropic directions
    v = state.sample(200_000, initial.generator(6), normalise=False)
    speed = np.linalg.norm(v, axis=1)
    assert stats.kstest(speed / math.sqrt(2.0), _speed_cdf(a2, a3)).pvalue > 1e-3
    assert stats.kstest(v[:, 2] / speed, stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_the_allowed_a2_range_by_sympy():
    """1 + a2 S2(x) >= 0 for every x >= 0, S2 = L_2^{(1/2)} from sympy: a2 < 0 fails at large
    x (S2 grows like x²/2); for a2 > 0 the minimum is at S2's vertex."""
    sp = pytest.importorskip("sympy")
    x, a2 = sp.symbols("x a2", real=True)
    s2 = sp.expand(sp.assoc_laguerre(2, sp.Rational(1, 2), x))
    assert s2 == x**2 / 2 - sp.Rational(5, 2) * x + sp.Rational(15, 8)
    vertex = sp.solve(sp.diff(s2, x), x)
    assert vertex == [sp.Rational(5, 2)] and s2.subs(x, vertex[0]) == sp.Rational(-5, 4)
    assert sp.limit(1 + a2 * s2, x, sp.oo).subs(a2, -sp.Rational(1, 10**9)) == -sp.oo
    upper = sp.solve(sp.Eq(1 + a2 * s2.subs(x, vertex[0]), 0), a2)
    assert upper == [sp.Rational(4, 5)]
    assert initial.allowed_a2() == (0, sp.Rational(4, 5))


@pytest.mark.parametrize("a2, a3", [(0.0, 0.0), (0.8 - 1e-9, 0.0), (0.8, 0.0), (1e-9, 0.0),
                                    (-0.05, -0.02), (0.3, -0.1)])  # fmt: skip
def test_just_inside_is_accepted(a2, a3):
    state = initial.Sonine(a2, a3)
    assert state.clipped_mass == 0.0 and state.effective == (a2, a3)
    assert initial.negative_intervals(a2, a3) == []


@pytest.mark.parametrize(
    "a2, a3, where",
    [
        (0.8 + 1e-9, 0.0, "1.581 < c < 1.581"),  # at S2's vertex, c = (5/2)^{1/2}
        (-1e-9, 0.0, "c > 211.5"),  # where 1 − 10⁻⁹ c⁴/2 turns negative
        (-0.1, 0.0, "c > 2.691"),
        (0.0, 1e-9, "c > "),  # a3 > 0: S3 ~ −x³/6
        (-0.1, -0.05, "2.739 < c < 3.18"),
    ],
)
def test_a_negative_f_is_refused_naming_a2_a3_and_c(a2, a3, where):
    with pytest.raises(ValueError, match="negative") as err:
        initial.Sonine(a2, a3)
    text = str(err.value)
    assert f"a2 = {a2!r}" in text and f"a3 = {a3!r}" in text and where in text, text
    assert "0 <= a2 <= 0.8" in text


@pytest.mark.slow
def test_clipping_states_its_bias_and_samples_it():
    state = initial.Sonine(-0.1, negative="clip")
    assert 1e-4 < state.clipped_mass < 1e-2
    a2, a3 = state.effective
    assert a2 > -0.1 + 0.01  # the stated bias is not small here
    mean, err = _recovered(state, seed=4)
    assert np.all(np.abs(mean - [a2, a3]) / err < 4), (mean, err, state.effective)
    assert abs(mean[0] + 0.1) / err[0] > 8  # and it is the samples' a2, not the asked one


def test_the_same_seed_gives_the_same_velocities_and_members_differ():
    state = initial.Sonine(0.2)
    first = state.velocities(1000, 42)
    np.testing.assert_array_equal(first, state.velocities(1000, 42))
    np.testing.assert_array_equal(first, state.sample(1000, initial.generator(42)))
    other = state.velocities(1000, driver.member_seed(42, 1))
    assert not np.any(first == other)
    np.testing.assert_array_equal(first, state.velocities(1000, driver.member_seed(42, 0)))


@pytest.mark.parametrize("state", [initial.Maxwellian(2.0), initial.Sonine(0.3, -0.1, u=0.5)])
def test_normalised_samples_have_zero_momentum_and_the_exact_temperature(state):
    v = state.velocities(10_000, 7)
    assert v.shape == (10_000, 3) and v.dtype == np.float64
    assert np.all(np.abs(v.sum(axis=0)) < 1e-10)
    assert np.einsum("ij,ij->", v, v) / 30_000 == pytest.approx(state.temperature, rel=1e-14)


def test_the_engines_own_maxwellian_is_not_sampled():
    assert initial.Maxwellian().is_native and initial.as_initial(None) == initial.Maxwellian()
    assert not initial.Maxwellian(1.5).is_native and not initial.Sonine(0.0).is_native
    with pytest.raises(ValueError, match="drawn by the engine itself"):
        initial.Maxwellian().velocities(100, 0)
    with pytest.raises(ValueError, match="initial must be"):
        initial.as_initial("sonine")


def test_velocities_refusals():
    v = np.random.default_rng(0).normal(size=(50, 3))
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="velocities"):
        initial.Velocities(bad)
    for shape in ((50, 2), (150,), (1, 3)):
        with pytest.raises(ValueError, match="velocities"):
            initial.Velocities(np.ones(shape) + np.arange(np.prod(shape)).reshape(shape))
    with pytest.raises(ValueError, match="all be equal"):
        initial.Velocities(np.ones((50, 3)))
    state = initial.Velocities(v)
    with pytest.raises(ValueError, match="n_particles = 49"):
        state.sample(49)
    with pytest.raises(ValueError, match="u ="):
        initial.Velocities(v, u=-1.0)
    # what it gives: the array less its mean, at its own temperature, or rescaled to u
    np.testing.assert_allclose(state.sample(50), v - v.mean(axis=0), rtol=0, atol=1e-15)
    assert state.temperature == pytest.approx(np.var(v, axis=0).sum() / 3, rel=1e-13)
    w = initial.Velocities(v, u=3.0).sample(50)
    assert np.einsum("ij,ij->", w, w) / 150 == pytest.approx(3.0, rel=1e-14)


@pytest.mark.parametrize(
    "state",
    [
        initial.Maxwellian(),
        initial.Maxwellian(0.25),
        initial.Sonine(0.1),
        initial.Sonine(-0.1, 0.0, 2.0, negative="clip"),
        initial.Velocities(np.arange(30.0).reshape(10, 3) ** 1.5, u=2.0),
        initial.FinalState(
            np.arange(30.0).reshape(10, 3) ** 0.5,
            positions=np.arange(30.0).reshape(10, 3) / 10,
            box_length=4.0,
            source={"engine": "EDMD", "t": 3.0},
        ),
    ],
    ids=lambda s: s.kind,
)
def test_dict_round_trip(state):
    import json

    again = initial.from_dict(json.loads(json.dumps(state.to_dict())))
    assert again == state and type(again) is type(state)
    assert again.to_dict() == state.to_dict()
    np.testing.assert_array_equal(
        again.sample(10, initial.generator(1)), state.sample(10, initial.generator(1))
    )
    json.dumps(state.key())


def test_from_dict_refusals():
    with pytest.raises(ValueError, match="initial must be one of"):
        initial.from_dict({"initial": "gaussian"})
    with pytest.raises(ValueError, match="takes"):
        initial.from_dict({"initial": "sonine", "a2": 0.1, "a4": 0.0})
    with pytest.raises(ValueError, match="needs a2"):
        initial.from_dict({"initial": "sonine"})
    with pytest.raises(ValueError, match=r"negative = 'ignore' is not allowed"):
        initial.Sonine(0.1, negative="ignore")
    assert initial.from_dict({}) == initial.Maxwellian()


@pytest.mark.slow
def test_a_dsmc_run_starts_from_a_sampled_state_and_its_final_state(tmp_path):
    """What the engines' wiring will do, with today's engine API: the sampled velocities
    taken with normalise=False (the engine checks their zero momentum) keep u; a final
    state from the Simulation and from its checkpoint are its velocities."""
    state = initial.Sonine(0.3, u=2.0)
    sim = dsmc.Simulation(20_000, gg.Constant(0.9), seed=3,
                          velocities=state.velocities(20_000, 3), normalise=False)  # fmt: skip
    assert sim.u == pytest.approx(2.0, rel=1e-13)
    assert abs(sim.observe().a2 - 0.3) < 0.05
    sim.advance(1.0)
    final = initial.FinalState.of(sim)
    np.testing.assert_array_equal(final.array, sim.velocities())
    assert final.positions is None and final.source["engine"] == "DSMC"
    assert final.temperature == pytest.approx(sim.u, rel=1e-12)
    sim.save_checkpoint(tmp_path / "run.ckpt")
    loaded = initial.FinalState.load(tmp_path / "run.ckpt")
    np.testing.assert_array_equal(loaded.array, final.array)
    assert loaded.source["t"] == sim.t and loaded.source["seed"] == 3
    again = dsmc.Simulation(20_000, gg.Constant(0.9), seed=4,
                            velocities=loaded.velocities(20_000, 4), normalise=False)  # fmt: skip
    assert again.u == pytest.approx(sim.u, rel=1e-12)
    with pytest.raises(ValueError, match="not a granulargas checkpoint"):
        (tmp_path / "junk").write_bytes(b"x" * 64)
        initial.FinalState.load(tmp_path / "junk")


@pytest.mark.slow
def test_an_edmd_final_state_keeps_its_positions(tmp_path):
    sim = edmd.Simulation(500, 0.1, gg.Constant(0.9), seed=2, equilibration=2.0)
    sim.advance(0.5)
    final = initial.FinalState.of(sim)
    np.testing.assert_array_equal(final.positions, sim.positions())
    assert final.box_length == sim.box_length
    sim.save_checkpoint(tmp_path / "e.ckpt")
    loaded = initial.FinalState.load(tmp_path / "e.ckpt")
    np.testing.assert_array_equal(loaded.positions, final.positions)
    np.testing.assert_array_equal(loaded.array, final.array)
    restart = edmd.Simulation(500, 0.1, gg.Constant(0.9), positions=loaded.positions,
                              velocities=loaded.velocities(500, 0), normalise=False)  # fmt: skip
    assert restart.u == pytest.approx(sim.u, rel=1e-12)


@pytest.mark.slow
def test_from_dataset_is_the_sonine_state_of_the_last_time():
    ds = dsmc.simulate(5000, gg.Constant(0.8), [0.0, 2.0], seed=1, ensemble=2)
    state = initial.from_dataset(ds, order=2, negative="clip")
    assert (state.a2, state.a3, state.u) == (float(ds.a2[-1]), 0.0, float(ds.u[-1]))
    one = initial.from_dataset(ds, member=1, order=2, u=1.0, negative="clip")
    assert one.a2 == float(ds.a2_member[1, -1]) and one.u == 1.0
    with pytest.raises(ValueError, match="member"):
        initial.from_dataset(ds, member=2, order=2)
