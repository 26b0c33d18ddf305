"""Every restitution law through both engines: the core's ``Law`` (built-in laws natively, any
other law as the core's table law, built once from the law's values), its refusals, its
checkpoints (a resumed or killed and resumed run of a table law ends bit-identical), and the
law in a result's attributes. (The command line and sweeps: tests/test_laws_everywhere.py.)"""

import math
import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import granulargas as gg
from granulargas import _core, dsmc, edmd, models
from granulargas.engines import driver

POWER = gg.PowerLaw(0.1, 0.234)
LAWS = {
    "constant": gg.Constant(0.8),
    "viscoelastic": gg.Viscoelastic(0.1),
    "power": POWER,
    "tabulated": gg.Tabulated([0.05, 0.3, 1.0, 3.0], [0.98, 0.9, 0.75, 0.6]),
    "elastic_plastic": gg.ElasticPlastic(0.3),
    "callable": models.from_callable(lambda v: 1.0 - 0.2 * v / (1.0 + v)),
}


# -- the core's Law ----------------------------------------------------------------------------


def test_a_table_law_is_built_from_one_call_of_a_vectorised_function():
    calls = []

    def eps(v):
        calls.append((v.dtype, v.ndim, v.size, float(v.min()), float(v.max())))
        return np.minimum(1.0, (v / 0.1) ** -0.234)

    law = _core.Law.table(eps, [0.1], 1e-3, 50.0, "refuse")
    # once, with a 1-D float64 array of every speed the table needs, all inside the range
    assert len(calls) == 1
    dtype, ndim, size, lo, hi = calls[0]
    assert dtype == np.float64 and ndim == 1 and size == 2 + 25 * law.pieces
    assert (lo, hi) == (1e-3, 50.0)
    assert law.kind == "table" and law.outside == "refuse" and law.breakpoints == [0.1]
    assert law.v_range == (1e-3, 50.0)
    assert 0.0 < law.max_error < 1e-12
    # vectorised, any shape, to its bound; above the range refused, naming the speed, below
    # it held (a gas always has slower impacts than any v_min)
    v = np.geomspace(1e-3, 50.0, 600).reshape(20, 30)
    assert law.epsilon(v).shape == (20, 30)
    assert np.max(np.abs(law.epsilon(v) - eps(v.ravel()).reshape(v.shape))) <= law.max_error
    with pytest.raises(ValueError, match=r"v_imp = .* allowed: \[0, 50\]"):
        law.epsilon(np.array([60.0]))
    assert law.epsilon(np.array([5e-4, 0.0])).tolist() == [law.epsilon(np.array([1e-3]))[0]] * 2
    # holding the ends instead
    hold = _core.Law.table(eps, [0.1], 1e-3, 50.0, "hold")
    assert hold.epsilon(np.array([0.0, 1e9])).tolist() == [1.0, eps(np.array([50.0]))[0]]


def test_the_builtin_laws_are_themselves():
    c, v = _core.Law.constant(0.8), _core.Law.viscoelastic(0.1, "pade", "overlap")
    assert (c.kind, c.max_error, c.pieces, c.outside) == ("constant", 0.0, 0, None)
    assert v.kind == "viscoelastic" and v.config() == {
        "kind": "viscoelastic", "param": 0.1, "method": "pade", "end": "overlap"
    }  # fmt: skip
    assert c.epsilon(np.array([0.0, 5.0])).tolist() == [0.8, 0.8]
    # the viscoelastic law's speeds end where β = δ v^{1/5} reaches 100
    assert v.v_range == (0.0, pytest.approx((100 / 0.1) ** 5))
    assert _core.model_epsilon(v, np.array([1.0]))[0] == gg.Viscoelastic(0.1, "pade", "overlap")(
        1.0
    )


@pytest.mark.parametrize(
    ("fn", "message"),
    [
        (lambda v: 1.0 / 0.0, "epsilon_fn raised: ZeroDivisionError"),
        (lambda v: v[:3], r"shape \(3,\) for an array of \d+ speeds"),
        (lambda v: np.stack([v, v]), r"shape \(2, \d+\)"),
        (lambda v: np.full_like(v, np.nan), r"epsilon\(v = .*\) = NaN: a restitution"),
        (lambda v: np.where(v > 2.0, 1.3, 0.9), r"epsilon\(v = .*\) = 1.3: .* \(0, 1\]"),
        (lambda v: np.where(v > 2.0, 0.0, 0.9), r"\) = 0: a restitution coefficient"),
        (lambda v: -v, r"\) = -"),
        (lambda v: "x", "no array of floats"),
        (lambda v: None, r"shape \(\)"),
        (3.0, "must be callable"),
    ],
)
def test_a_bad_law_function_is_a_value_error_naming_the_problem(fn, message):
    with pytest.raises(ValueError, match=message) as info:
        _core.Law.table(fn)
    # the function's own exception is kept as the cause
    if "raised" in message:
        assert isinstance(info.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (([0.5, 0.2],), r"breakpoints = 0.2 .* strictly increasing"),
        (([0.5, 0.5],), r"breakpoints = 0.5"),
        (([-1.0],), "breakpoints = -1"),
        (([math.nan],), "breakpoints = NaN"),
        (((), 0.0), "v_min = 0"),
        (((), 1.0, 0.5), r"v_max = 0.5 .* \(v_min = 1"),
        (((), 1e-3, math.inf), "v_max = inf"),
        (((), 1e-3, 1.0, "clip"), 'outside = "clip" is not allowed'),
    ],
)
def test_bad_breakpoints_ranges_and_outside_are_refused(args, message):
    with pytest.raises(ValueError, match=message):
        _core.Law.table(lambda v: 0.5 + 0.0 * v, *args)


def test_a_law_pickles_whole_and_compares_by_value():
    law = _core.Law.table(lambda v: np.minimum(1.0, (v / 0.1) ** -0.234), [0.1])
    back = pickle.loads(pickle.dumps(law))
    assert back == law and back.pieces == law.pieces and back.max_error == law.max_error
    v = np.geomspace(1e-6, 100.0, 1000)
    assert np.array_equal(back.epsilon(v), law.epsilon(v))
    assert law != _core.Law.table(lambda v: np.minimum(1.0, (v / 0.1) ** -0.2), [0.1])
    for builtin in (_core.Law.constant(0.7), _core.Law.viscoelastic(0.2, "series")):
        assert pickle.loads(pickle.dumps(builtin)) == builtin
    # a law of the protocol pickles with its core law (a sweep's workers get both)
    assert pickle.loads(pickle.dumps(POWER)).core() == POWER.core()
    with pytest.raises(ValueError, match="checkpoint refused"):
        _core.Law._from_bytes(b"\x07" + bytes(10))


# -- every law in both engines ------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(LAWS))
def test_every_law_runs_in_dsmc_and_edmd_and_is_named_in_the_result(name):
    law = LAWS[name]
    times = dsmc.log_times(5.0, 4)
    for ds in (
        dsmc.simulate(2000, law, times, seed=1, block_size=256, collisions_per_step=1.0),
        edmd.simulate(800, 0.1, law, times, seed=1),
    ):
        assert ds.attrs["restitution"] == law.to_dict()["restitution"]
        for key, value in law.params().items():
            stored = ds.attrs[key]
            assert np.array_equal(np.atleast_1d(stored), np.atleast_1d(value)), key
        eps = ds.mean_epsilon.values[1:]
        assert np.all((eps > 0.0) & (eps <= 1.0)), eps
        assert ds.attrs["restitution_max_error"] == law.core().max_error
        # the result's law comes back from its attributes
        assert models.from_dict(dict(ds.attrs)) == law


def test_the_engines_evaluate_the_laws_values():
    # a law elastic at every speed these gases reach: no energy is lost
    slow = gg.PowerLaw(1e3, 0.5)
    ds = dsmc.simulate(3000, slow, dsmc.log_times(5.0, 3), seed=2)
    assert ds.mean_epsilon.values[-1] == pytest.approx(1.0, abs=4 * slow.core().max_error)
    assert ds.u.values[-1] == pytest.approx(1.0, abs=1e-12)
    # a tabulated law of one value: each collision's ε is that value (to the table's bound)
    flat = gg.Tabulated([0.01, 100.0], [0.8, 0.8])
    for sim in (dsmc.Simulation(3000, flat, seed=3), edmd.Simulation(800, 0.1, flat, seed=3)):
        sim.record()  # the mean ε of a record is over the collisions since the one before
        sim.advance(2.0)
        sim.record()
        assert sim.records[-1].mean_epsilon == pytest.approx(0.8, abs=4 * flat.core().max_error)


def test_a_refusing_table_stops_a_run_naming_the_impact_speed():
    # measured on [0.05, 1]: a gas at T0 has impacts beyond 1 (T0/m)^{1/2}
    law = gg.Tabulated([0.05, 0.3, 1.0], [0.98, 0.9, 0.75], "refuse")
    with pytest.raises(ValueError, match=r"v_imp = .* allowed: \[0, 1\]"):
        dsmc.Simulation(2000, law, seed=1).advance(5.0)
    with pytest.raises(ValueError, match=r"v_imp = .* allowed: \[0, 1\]"):
        edmd.Simulation(800, 0.1, law, seed=1).advance(5.0)


def test_inelastic_collapse_is_an_error_that_names_the_tc_model():
    # a tabulated law that holds ε = 0.2 at small speeds collapses at φ = 0.3 (seed 1) like a
    # constant ε = 0.2; the TC model removes the collapse
    law = gg.Tabulated([0.01, 10.0], [0.2, 0.2])
    sim = edmd.Simulation(1000, 0.3, law, seed=1)
    with pytest.raises(RuntimeError, match=r"inelastic collapse .* give tc > 0"):
        sim.advance(1000.0, max_seconds=60.0)
    assert edmd.Simulation(1000, 0.3, law, seed=1, tc=1e-3).advance(1000.0, max_seconds=60.0)


# -- checkpoints ----------------------------------------------------------------------------------


def same_data(a: xr.Dataset, b: xr.Dataset) -> bool:
    """Bitwise equality of every variable and of the attributes other than the wall time (a
    tabulated law's points are arrays among them)."""
    drop = {"wall_seconds", "history"}
    keys = set(a.attrs) - drop
    if keys != set(b.attrs) - drop:
        return False
    if not all(np.array_equal(np.asarray(a.attrs[k]), np.asarray(b.attrs[k])) for k in keys):
        return False
    return set(a.data_vars) == set(b.data_vars) and all(
        np.array_equal(a[k].values, b[k].values, equal_nan=True) for k in a.data_vars
    )


@pytest.mark.parametrize("engine", ["dsmc", "edmd"])
def test_a_table_law_checkpoint_continues_bit_identically(engine, tmp_path):
    law = LAWS["tabulated"]
    make = {
        "dsmc": lambda: dsmc.Simulation(4000, law, seed=3, block_size=512, collisions_per_step=2),
        "edmd": lambda: edmd.Simulation(1000, 0.2, law, seed=3),
    }[engine]
    load = {"dsmc": dsmc.Simulation, "edmd": edmd.Simulation}[engine].load_checkpoint
    ref = make()
    ref.advance(30.0)
    sim = make()
    assert not sim.advance(30.0, max_seconds=0.0) or engine == "edmd"
    sim.record()
    sim.save_checkpoint(tmp_path / "c.ckpt")
    back = load(tmp_path / "c.ckpt")
    # the engine's table comes back whole; the law itself from the records' dict
    assert back._engine.law() == sim._engine.law() == law.core()
    assert back.restitution == law
    back.advance(30.0)
    assert back.digest() == ref.digest() and back.collisions == ref.collisions


def test_simulate_with_a_table_law_resumes_bit_identically_and_refuses_another_law(tmp_path):
    times = dsmc.log_times(20.0, 6)
    kw = dict(seed=9, ensemble=2, block_size=512, collisions_per_step=2.0)
    ref = dsmc.simulate(5000, POWER, times, **kw)
    ckpt = tmp_path / "run.ckpt"
    seen = []

    def interrupt(sim, obs):
        seen.append(obs.t)
        if len(seen) == 9:  # the second member, in the middle of its grid
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        dsmc.simulate(5000, POWER, times, checkpoint=ckpt, observers=[interrupt], **kw)
    with pytest.raises(driver.CheckpointMismatch):
        dsmc.simulate(5000, gg.PowerLaw(0.1, 0.3), times, checkpoint=ckpt, resume=True, **kw)
    resumed = dsmc.simulate(5000, POWER, times, checkpoint=ckpt, resume=True, **kw)
    assert same_data(ref, resumed)


KILLED_RUN = """
import sys
import granulargas as gg
from granulargas import dsmc, edmd
engine, out, ckpt = sys.argv[1:4]
law = gg.Tabulated([0.05, 0.3, 1.0, 3.0], [0.98, 0.9, 0.75, 0.6])
kw = dict(seed=4, checkpoint=ckpt, checkpoint_every=0.0, resume=True)
if engine == "dsmc":
    ds = dsmc.simulate(300_000, law, dsmc.log_times(1e3, 12), **kw)
else:
    ds = edmd.simulate(50_000, 0.1, law, dsmc.log_times(300.0, 12), **kw)
ds.to_netcdf(out)
"""


@pytest.mark.parametrize("engine", ["dsmc", "edmd"])
@pytest.mark.slow
def test_a_killed_table_law_run_resumes_bit_identically(engine, tmp_path):
    """SIGKILL at an arbitrary moment (no chance to clean up), then the same call resumes."""
    script = tmp_path / "run.py"
    script.write_text(KILLED_RUN)
    out, ckpt = tmp_path / "run.nc", tmp_path / "run.ckpt"
    cmd = [sys.executable, str(script), engine, str(out), str(ckpt)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 120
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed (machine too fast)")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not out.exists()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    ref = tmp_path / "ref.nc"
    done = subprocess.run(
        [*cmd[:3], str(ref), str(tmp_path / "ref.ckpt")], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0, done.stderr
    a, b = xr.load_dataset(ref), xr.load_dataset(out)
    # (the three processes read the git revision each: a commit meanwhile changes it)
    a.attrs.pop("git_revision")
    b.attrs.pop("git_revision")
    assert same_data(a, b)


def test_the_benchmarks_time_the_table_law_paths():
    from granulargas import bench

    # the table law of Viscoelastic(0.1) itself: 8 panels per octave of w = v² over
    # v in [2^-30, 2^10], and the one point w = 2^20 that starts a panel
    table = bench.bench_law("table")
    assert table.core().pieces == 8 * 2 * 40 + 1
    v = np.geomspace(1e-6, 500.0, 2000)
    exact = gg.Viscoelastic(0.1)(v)
    assert np.max(np.abs(table.core().epsilon(v) - exact)) <= table.core().max_error
    r = bench.dsmc(n=3000, law="tabulated", collisions_per_particle=0.5, repeat=1)
    assert r["law"] == "tabulated" and r["table_pieces"] > r["table_max_error"] > 0
    r = bench.edmd("viscoelastic_table", n=2000, collisions_per_particle=1.0)
    assert r["table_pieces"] == table.core().pieces and r["collisions_per_second"] > 0
    with pytest.raises(ValueError, match="law"):
        bench.dsmc(n=3000, law="other")
