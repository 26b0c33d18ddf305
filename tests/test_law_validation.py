"""Validation tier: restitution laws beyond the paper's, DSMC and EDMD against the kinetic
theory (``docs/validation.md``, section 8). Small in CI; GG_FULL=1 runs the sizes of the
document (N = 10⁵, 8 runs, to 𝒩 = 80)."""

import numpy as np
import pytest
from tests_support import FULL

import granulargas as gg
from granulargas import dsmc, kinetics, models
from granulargas.analysis import laws
from granulargas.analysis.common import z_limit

pytestmark = pytest.mark.validation

N, ENSEMBLE, COLLISIONS = (100_000, 8, 80.0) if FULL else (5_000, 8, 20.0)
POWER = gg.PowerLaw(0.1, 0.234)
TABLE = laws.MEASURED_STYLE


@pytest.mark.parametrize(("law", "seed"), [(POWER, 81), (TABLE, 82)], ids=["power", "table"])
def test_dsmc_of_a_law_follows_its_kinetic_theory(law, seed):
    cmp = laws.compare(law, n=N, ensemble=ENSEMBLE, collisions=COLLISIONS, points=24, seed=seed)
    # the gas has cooled substantially: the test compares something
    assert cmp.u[-1] < 0.2
    # the third-order theory is within statistics at every point, u and a2
    assert cmp.agrees(3), cmp.worst(3)
    # and the measurement resolves a2: not a test of zero against zero
    assert np.max(np.abs(cmp.a2)) > 5 * np.max(cmp.a2_stderr)


def test_a_table_sampled_from_the_viscoelastic_law_reproduces_its_theory_and_dsmc():
    visco = gg.Viscoelastic(0.1)
    table = models.from_callable(visco, 1e-6, 30.0, points_per_octave=32)
    assert table.interpolation_error < 1e-6
    t = np.concatenate([[0.0], np.logspace(-2, 5, 71)])
    a, b = kinetics.solve(visco, t, order=3), kinetics.solve(table, t, order=3)
    # the kinetic solutions differ by the table's error, propagated (order 10 × the ε error)
    assert np.max(np.abs(b.u / a.u - 1.0)) < 1e3 * table.interpolation_error + 1e-9
    assert np.max(np.abs(b.a2 - a.a2)) < 1e3 * table.interpolation_error + 1e-9
    # and their DSMC ensembles agree within statistics (independent seeds)
    times = dsmc.log_times(200.0, 12)
    da = dsmc.simulate(N, visco, times, seed=91, ensemble=ENSEMBLE)
    db = dsmc.simulate(N, table, times, seed=92, ensemble=ENSEMBLE)
    for name in ("u", "a2"):
        diff = db[name].values[1:] - da[name].values[1:]
        err = np.hypot(da[f"{name}_stderr"].values[1:], db[f"{name}_stderr"].values[1:])
        assert np.all(np.abs(diff / err) < z_limit(ENSEMBLE, points=2 * diff.size)), name


def test_edmd_of_a_power_law_agrees_with_dsmc_at_low_density():
    n_md, collisions = (20_000, 40.0) if FULL else (2_000, 10.0)
    cmp = laws.engines_agree(POWER, n_edmd=n_md, n_dsmc=4 * n_md, ensemble=ENSEMBLE,
                             packing_fraction=0.01, collisions=collisions, seed=93)  # fmt: skip
    assert cmp.edmd["u"][-1] < 0.5  # the gas has cooled: the comparison compares something
    assert cmp.agrees(), cmp.z
