"""Golden trajectories: fixed-seed runs of both engines give the same bits as at 69043dc.

Issue 16 rearranged the package and the Rust core without changing what either engine
computes. These digests (CRC-32 of the engine's particle state, SHA-256 of every variable and
coordinate of a ``simulate`` result) were recorded on x86-64 Linux at commit 69043dc, before
the rearrangement. A change that alters a trajectory on purpose must update them and say why
in its commit message; any other change that breaks one has changed the physics' bits.
"""

import hashlib

import numpy as np
import pytest

import granulargas as gg
from granulargas import dsmc, edmd

MODELS = {
    "visco_table": gg.Viscoelastic(0.1),
    "visco_series": gg.Viscoelastic(0.1, method="series"),
    "const": gg.Constant(0.8),
}

DSMC_STATE = {"visco_table": 2289508873, "visco_series": 1563218011, "const": 2621712000}
DSMC_DATA = {
    "visco_table": "0d8b15087345118a",
    "visco_series": "1a77d827ff10d145",
    "const": "f6f50aa8a74f191d",
}
EDMD_CASES = {
    "visco": (gg.Viscoelastic(0.1), {}),
    "const": (gg.Constant(0.8), {}),
    "tc": (gg.Constant(0.5), {"tc": 1e-3}),
}
EDMD_STATE = {"visco": 4188880407, "const": 3117233561, "tc": 598452260}
EDMD_DATA = {
    "visco": "27e27b46acb49a16",
    "const": "3b9ef1372a0d9714",
    "tc": "86d1d4e488e53bd1",
}


#: Variables added after 69043dc (issue 17: a4 from ⟨c⁸⟩), left out of the digests; the
#: engine's ⟨c⁸⟩ itself was observed before, so what they add is checked in test_dsmc.
ADDED = ("a4", "a4_stderr", "a4_member")


def data_digest(ds) -> str:
    """SHA-256 (16 hex digits) of the values of every variable and coordinate, by name (those
    of :data:`ADDED` left out)."""
    h = hashlib.sha256()
    for group in (ds.data_vars, ds.coords):
        for name in sorted(n for n in group if n not in ADDED):
            h.update(name.encode())
            h.update(np.ascontiguousarray(ds[name].values).tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("name", sorted(MODELS))
def test_dsmc_trajectory_is_unchanged(name):
    model = MODELS[name]
    sim = dsmc.Simulation(3000, model, seed=11, block_size=256, collisions_per_step=1.0)
    sim.advance(15.0)
    assert sim.digest() == DSMC_STATE[name]
    ds = dsmc.simulate(2000, model, dsmc.log_times(10.0, 5), seed=3, ensemble=2, block_size=256)
    assert data_digest(ds) == DSMC_DATA[name]


@pytest.mark.parametrize("name", sorted(EDMD_CASES))
def test_edmd_trajectory_is_unchanged(name):
    model, kw = EDMD_CASES[name]
    sim = edmd.Simulation(1000, 0.1, model, seed=5, **kw)
    sim.advance(3.0)
    assert sim.digest() == EDMD_STATE[name]
    ds = edmd.simulate(800, 0.1, model, dsmc.log_times(2.0, 4), seed=2, ensemble=2, **kw)
    assert data_digest(ds) == EDMD_DATA[name]


def test_the_digest_sees_a_changed_value():
    """The data digest is not blind: one changed bit in one variable changes it."""
    ds = dsmc.simulate(500, gg.Constant(0.9), dsmc.log_times(2.0, 3), seed=1)
    before = data_digest(ds)
    ds["u"].values[-1] = np.nextafter(ds["u"].values[-1], 2.0)
    assert data_digest(ds) != before
