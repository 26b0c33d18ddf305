"""The δ′ scaling of the kinetic equations, and the analyses of issue 17 on synthetic data
with known answers (granulargas.analysis.sonine)."""

import itertools
import math

import numpy as np
import pytest
import xarray as xr
from scipy import integrate
from scipy.integrate import solve_ivp

from granulargas import kinetics, models
from granulargas.analysis import sonine as S
from granulargas.theory import hierarchy, moments
from granulargas.theory import sonine as sonine_theory


@pytest.mark.slow
def test_a2_depends_on_time_only_through_delta_prime():
    """An independent integration with δ′ itself as the variable: da/dδ′ =
    N^{-1}F(a; δ′) / (−δ′ μ2/15) contains no δ; from δ′_0 = 2^{1/10} δ, a = 0 it must give
    the a2, a3 of kinetics.solve read at the same δ′."""
    delta = 0.16
    sol = kinetics.solve(delta, np.geomspace(0.01, 1e4, 30), "full", order=3)
    dp_sol = delta * (2 * sol.u) ** 0.1
    kerns = [moments.sonine_kernel(p, 3) for p in (2, 4, 6)]
    pairs = set().union(*(moments.kernel_pairs(k) for k in kerns))

    def rhs(dp, a):
        model = models.Viscoelastic(dp, method="exact")
        ints = moments.quadrature_integrals(model, pairs, n_nodes=60)
        eq = hierarchy.Equations(3, tuple(moments.sonine_polynomial(k, ints) for k in kerns))
        return eq.rates(a) / (-dp * eq.mu[0](a) / 15.0)

    dp0 = 2**0.1 * delta
    ref = solve_ivp(rhs, (dp0, dp_sol[-1]), [0.0, 0.0], "Radau", t_eval=dp_sol[5:],
                    rtol=1e-9, atol=1e-12)  # fmt: skip
    assert ref.success
    assert ref.y[0] == pytest.approx(sol.a2[5:], abs=2e-7)
    assert ref.y[1] == pytest.approx(sol.a3[5:], abs=2e-7)


def test_late_minimum_is_universal_for_runs_that_start_above_it():
    grid = np.geomspace(0.05, 1e7, 300)
    mins = {}
    for d in (0.16, 0.2, 0.3, 0.05):
        th = kinetics.solve(d, grid, "full", order=3)
        mins[d] = S.late_minimum(grid, th.a2, d, th.u)
    ref = mins[0.3]
    for d in (0.16, 0.2):
        assert mins[d]["a2"] == pytest.approx(ref["a2"], abs=2e-6)
        assert mins[d]["delta_prime"] == pytest.approx(ref["delta_prime"], rel=2e-3)
    # δ = 0.05 starts below it: its minimum is the first relaxation, near δ′_0
    assert mins[0.05]["delta_prime"] > 0.9 * 2**0.1 * 0.05
    assert mins[0.05]["a2"] > ref["a2"]


def _histogram_dataset(a, n_per_snapshot=10**7, snapshots=3, bins=200, c_max=10.0):
    """Expected (not sampled) counts of φ(1 + Σ a_k S_k) in each bin, rounded."""
    edges = np.linspace(0, c_max, bins + 1)

    def f(c):
        x = c * c
        series = 1 + sum(ak * sonine_theory.sonine(k, x) for k, ak in enumerate(a, start=2))
        return 4 * math.pi * x * math.pi**-1.5 * math.exp(-x) * series

    p = np.array([integrate.quad(f, lo, hi)[0] for lo, hi in itertools.pairwise(edges)])
    counts = np.round(p * n_per_snapshot).astype(np.int64)
    hist = np.tile(counts, (snapshots, 1))
    t = np.arange(snapshots, dtype=float)
    coeffs = {f"a{k}": ("t", np.full(snapshots, v)) for k, v in zip((2, 3, 4), a, strict=True)}
    return xr.Dataset(
        {
            "histogram": (("t", "c"), hist),
            "histogram_overflow": ("t", np.full(snapshots, n_per_snapshot - counts.sum())),
            "c_bounds": (("c", "nv"), np.column_stack([edges[:-1], edges[1:]])),
            **coeffs,
        },
        coords={"t": t, "c": 0.5 * (edges[1:] + edges[:-1])},
    )


def test_distribution_ratio_of_a_known_sonine_distribution():
    a = (0.05, -0.02, 0.01)
    ds = _histogram_dataset(a)
    res = S.distribution_ratio(ds, np.ones(3, dtype=bool), theory=a)
    good = res.counts > 1e4  # rounding to integer counts is negligible there
    assert res.ratio[good] == pytest.approx(res.theory[good], rel=1e-4)
    assert res.measured == pytest.approx(res.theory, rel=1e-12)
    # merged bins: every bin holds at least 25 counts, nothing is lost
    assert np.all(res.counts >= 25)
    assert res.counts.sum() == ds.histogram.values.sum()
    assert np.all(np.diff(res.edges) > 0)


def test_msd_asymptotics_recovers_known_amplitudes():
    delta = 0.1
    tau = kinetics.tau0(delta)
    t = np.concatenate([[0.0], np.geomspace(1, 1e6, 60)])
    x = t / tau
    a_true, b_true = 1.02, 3.1
    msd = 36 * tau * a_true * (1 + x) ** (1 / 6) + 6 * tau * delta * b_true * np.log1p(x) - 7.0
    rng = np.random.default_rng(0)
    members = msd[None, :] + rng.normal(scale=1e-9, size=(4, t.size))
    ds = xr.Dataset({"msd_member": (("member", "t"), members)}, coords={"t": t})
    res = S.msd_asymptotics(ds, delta, theory_msd=msd)
    assert res.A_over_36tau0.value == pytest.approx(a_true, rel=1e-9)
    assert res.B_over_6tau0_delta.value == pytest.approx(b_true, rel=1e-8)
    assert res.theory_A == pytest.approx(a_true, rel=1e-12)
    assert res.window[0] >= 5 * tau
    with pytest.raises(ValueError, match="t_from"):
        S.msd_asymptotics(ds, delta, t_from=2e6)


def test_measured_minimum_of_a_known_curve():
    t = np.concatenate([[0.0], np.geomspace(0.1, 1e3, 80)])
    a2 = -0.02 + 0.004 * (np.log(t[1:] / 30.0)) ** 2
    a2 = np.concatenate([[0.0], a2])
    rng = np.random.default_rng(1)
    members = a2[None, :] + rng.normal(scale=2e-4, size=(16, t.size))
    u = np.ones((16, t.size))
    ds = xr.Dataset(
        {"a2_member": (("member", "t"), members), "u_member": (("member", "t"), u)},
        coords={"t": t},
    )
    res = S.measured_minimum(ds, 0.1)
    assert abs(res.a2.value - (-0.02)) < 5 * res.a2.stderr + 1e-4
    assert res.delta_prime.value == pytest.approx(0.1 * 2**0.1)


def test_runs_are_looked_up_by_the_parameter_they_were_made_with():
    """analysis.common.Runs, the collection every analysis returns: ordered, keyed by the exact
    parameter, a missing key named with the keys there are; and a result's JSON form."""
    from types import SimpleNamespace

    from granulargas.analysis.common import Measured, Runs, jsonable

    a, b = SimpleNamespace(delta=0.1), SimpleNamespace(delta=0.05)
    runs = Runs("delta", [a, b])
    assert runs.at(delta=0.1) is a and runs.first is a and list(runs) == [a, b]
    assert len(runs) == 2 and runs.keys() == [0.1, 0.05] and 0.05 in runs
    with pytest.raises(KeyError, match=r"delta = 0\.2; the runs have delta = 0\.1, 0\.05"):
        runs.at(delta=0.2)
    with pytest.raises(TypeError, match="delta="):
        runs.at(epsilon=0.1)
    with pytest.raises(ValueError, match="two runs"):
        Runs("delta", [a, a])
    more = runs + Runs("delta", [SimpleNamespace(delta=0.3)])
    assert more.keys() == [0.1, 0.05, 0.3]
    assert jsonable({"m": Measured(1.0, 0.5, 4), "t": (np.float64(2.0), 3)}) == {
        "m": {"value": 1.0, "stderr": 0.5},
        "t": [2.0, 3],
    }
