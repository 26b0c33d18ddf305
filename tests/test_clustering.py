"""The observables of the inhomogeneous cooling state (engines.structure) and the analysis of
the crossover (analysis.onsets, analysis.clustering): the engine's collective fields against a
numpy recomputation from the same snapshot (tests/reference_fields.py), equipartition in an
elastic fluid, cluster statistics of configurations whose clusters are known, the crossover of
series whose crossing is known, the matched δ against the mean ε EDMD measures, the pairing
of the compared systems, and the engine kept exact in the clustered
state (no overlaps, no lost collisions)."""

import math
import re

import numpy as np
import pytest
import reference_fields as ref
import xarray as xr

import granulargas as gg
from granulargas import edmd
from granulargas.analysis import clustering as cl
from granulargas.analysis import onsets
from granulargas.engines import structure as st
from granulargas.theory import dense


@pytest.fixture(scope="module")
def clustered():
    """ε = 0.8 at φ = 0.2 in a box of 37 σ, three times the shear mode's critical length:
    vortices, then clusters, within 90 collisions per particle."""
    sim = edmd.Simulation(20_000, 0.2, gg.Constant(0.8), seed=5)
    assert sim.advance(2000.0, max_seconds=120.0)
    return sim


def test_engine_fields_equal_numpy_recomputation_from_a_gsd_snapshot(clustered, tmp_path):
    sim = clustered
    path = tmp_path / "snap.gsd"
    sim.write_snapshot(path, mode="w")
    import gsd.hoomd

    with gsd.hoomd.open(str(path), "r") as f:
        frame = f[0]
    r = np.asarray(frame.log["granulargas/position"], dtype=float).reshape(-1, 3)
    v = np.asarray(frame.log["granulargas/velocity"], dtype=float).reshape(-1, 3)
    # the box of the HOOMD schema is float32 (a 1e-8 error in L is one of 1e-6 in the phases
    # of the far images): L from the logged exact packing fraction
    phi = float(np.ravel(frame.log["granulargas/packing_fraction"])[0])
    L = (math.pi * r.shape[0] / (6.0 * phi)) ** (1.0 / 3.0)
    assert L == pytest.approx(float(frame.configuration.box[0]), rel=1e-7)
    # the unwrapped positions: the fields are periodic, the recomputation must not care
    r_unwrapped = r + sim.images() * L
    grids = [1, 2, 4, 8, 16]
    eng = sim._engine.structure(16, grids)
    sk = ref.structure_factor(r_unwrapped, v, L, 16)
    np.testing.assert_array_equal(eng["n2"], sk["n2"])
    np.testing.assert_array_equal(eng["vectors"], sk["vectors"])
    for k in ("s_k", "e_transverse", "e_longitudinal"):
        # the core's phases are powers of one sin_cos: rounding ~ |n| 1e-16 per particle
        np.testing.assert_allclose(eng[k], sk[k], rtol=1e-10, err_msg=k)
    flow = ref.flow_fields(r, v, L, grids)
    np.testing.assert_array_equal(eng["occupied"], flow["occupied"])
    np.testing.assert_allclose(eng["density_variance"], flow["density_variance"], rtol=1e-12)
    np.testing.assert_allclose(eng["flow_fraction"][1:], flow["flow_fraction"][1:], rtol=1e-10)
    # the state is clustered (else the comparison would test little): a grown shear mode
    assert eng["e_transverse"][0] > 50.0 and eng["s_k"][0] > 5.0 * dense.s0_carnahan_starling(0.2)


def test_shells_are_the_integer_vectors_of_the_ball():
    # r3(s)/2 for s = 1 … 9 (r3: the representations as a sum of three squares)
    sk = ref.structure_factor(np.zeros((1, 3)), np.ones((1, 3)), 10.0, 9)
    np.testing.assert_array_equal(sk["n2"], [1, 2, 3, 4, 5, 6, 8, 9])
    np.testing.assert_array_equal(sk["vectors"], [3, 6, 4, 3, 12, 12, 6, 15])
    # one particle: |ρ_k|² = 1 and S(k) = 1/N = 1 on every shell
    np.testing.assert_allclose(sk["s_k"], 1.0)


def test_elastic_fluid_is_at_equipartition():
    # velocities independent of the positions: E_⊥ = E_∥ = 1 on average, the flow energy at
    # its baseline (occupied cells / N), S(k → 0) at Carnahan–Starling's S(0)
    times = np.linspace(0.0, 40.0, 9)
    spec = st.Structure(n2_max=3, cluster_cutoff=None)
    ds = edmd.simulate(4_000, 0.2, gg.Constant(1.0), times, seed=3, ensemble=2,
                       structure=spec, progress=False)  # fmt: skip
    for name in ("e_transverse", "e_longitudinal"):
        x = ds[f"{name}_member"].values  # (member, t, shell)
        w = ds.shell_vectors.values
        per_time = (x * w).sum(axis=-1) / w.sum()
        # each vector: an exponential-like |j|² of mean 1 (χ² with 4 or 2 degrees of freedom);
        # 13 vectors × 9 times × 2 members, the times correlated: a 5σ bound on the mean
        mean, err = per_time.mean(), per_time.std(ddof=1) / math.sqrt(per_time.size)
        assert abs(mean - 1.0) < 5.0 * err + 0.02, (name, mean, err)
    # the flow energy of M occupied cells is (3T/2)·χ² of 3(M − 1) degrees of freedom: on the
    # grids of 64 and 512 cells a relative scatter of 0.1 and 0.035 per time
    frac = ds.flow_energy_fraction.values / ds.flow_energy_baseline.values
    np.testing.assert_array_equal(ds.cells_per_axis.values, [2, 4, 8])
    assert np.all(np.abs(frac.mean(axis=0)[1:] - 1.0) < 0.08), frac.mean(axis=0)
    s1 = ds.s_k.values[:, 0].mean()
    assert abs(s1 - dense.s0_carnahan_starling(0.2)) < 0.12, s1
    assert "largest_cluster_fraction" not in ds


def test_structure_variables_in_the_dataset_and_a_resume_keeps_them(tmp_path):
    times = np.array([0.0, 2.0, 5.0])
    kw = dict(seed=4, ensemble=2, structure={"n2_max": 2, "grids": [2, 4]}, progress=False)
    ds = edmd.simulate(2_000, 0.1, gg.Constant(0.9), times, **kw)
    assert ds.s_k.dims == ("t", "shell") and ds.s_k_member.dims == ("member", "t", "shell")
    assert ds.flow_energy_fraction.dims == ("t", "grid")
    assert ds.cluster_size_distribution.dims == ("t", "cluster_size")
    np.testing.assert_array_equal(ds.cells_per_axis.values, [2, 4])
    np.testing.assert_allclose(ds.k.values, 2 * np.pi * np.sqrt([1, 2]) / (
        np.pi * 2000 / 0.6) ** (1 / 3))  # fmt: skip
    np.testing.assert_allclose(ds.cluster_size_distribution.values.sum(axis=1), 1.0)
    for v in ("s_k", "e_transverse", "flow_energy_fraction", "mean_cluster_size"):
        assert ds[v].attrs["units"] and ds[v].attrs["long_name"]
    path = tmp_path / "ck.gg"
    again = edmd.simulate(2_000, 0.1, gg.Constant(0.9), times, checkpoint=path, **kw)
    xr.testing.assert_identical(ds.drop_attrs(), again.drop_attrs())
    resumed = edmd.simulate(2_000, 0.1, gg.Constant(0.9), times, checkpoint=path,
                            resume=True, **kw)  # fmt: skip
    xr.testing.assert_identical(ds.drop_attrs(), resumed.drop_attrs())
    # a Simulation's checkpoint keeps its structure options
    sim = edmd.Simulation(2_000, 0.1, gg.Constant(0.9), seed=1, structure=True)
    sim.record()
    sim.save_checkpoint(tmp_path / "sim.gg")
    back = edmd.Simulation.load_checkpoint(tmp_path / "sim.gg")
    assert back.structure == st.Structure() and back.records[0].structure is not None
    # without the option: none of the variables, and the run's bits as before
    plain = edmd.simulate(2_000, 0.1, gg.Constant(0.9), times, seed=4, ensemble=2,
                          progress=False)  # fmt: skip
    assert "s_k" not in plain
    np.testing.assert_array_equal(plain.u_member.values, ds.u_member.values)


def _lattice_block(corner, m, spacing):
    g = np.arange(m) * spacing
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3) + corner


def test_cluster_sizes_of_known_configurations():
    L = 40.0
    spacing = 1.05  # bonded at cutoff 1.1, the diagonal 1.48 is not needed for connectivity
    a = _lattice_block([5.0, 5.0, 5.0], 4, spacing)  # 64
    b = _lattice_block([20.0, 20.0, 20.0], 3, spacing)  # 27
    # a block across the periodic boundary: one cluster of 8, not two halves
    c = np.mod(_lattice_block([L - 1.0, 10.0, 30.0], 2, spacing), L)
    lone = np.array([[12.0, 30.0, 5.0], [30.0, 5.0, 12.0], [30.0, 30.0, 30.0]])
    pair = np.array([[2.0, 35.0, 20.0], [3.08, 35.0, 20.0]])  # 1.08 apart: bonded
    far = np.array([[2.0, 20.0, 35.0], [3.2, 20.0, 35.0]])  # 1.2 apart: two singletons
    r = np.concatenate([a, b, c, lone, pair, far])
    sizes = st.cluster_sizes(r, L, 1.1)
    np.testing.assert_array_equal(sizes, [64, 27, 8, 2, 1, 1, 1, 1, 1])
    stats = st.cluster_statistics(sizes, r.shape[0])
    n = r.shape[0]
    assert stats["largest_cluster_fraction"] == 64 / n
    assert stats["mean_cluster_size"] == pytest.approx((64**2 + 27**2 + 64 + 4 + 5) / n)
    # bins [1, 2), [2, 4), [4, 8), [8, 16), [16, 32), [32, 64), [64, 128)
    dist = stats["cluster_size_distribution"]
    np.testing.assert_allclose(dist[:7] * n, [5, 2, 0, 8, 27, 0, 64])
    assert dist.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="n_particles"):
        st.cluster_statistics(sizes, n + 1)
    with pytest.raises(ValueError, match="cutoff"):
        st.cluster_sizes(r, L, 25.0)


def test_crossover_of_series_with_known_crossings():
    t = np.linspace(0.0, 100.0, 51)
    rates = np.array([0.05, 0.04, 0.06])
    e = np.exp(rates[:, None] * t[None, :])  # e_transverse = e^{λt}: reaches 10 at ln10/λ
    u = (1.0 + t[None, :] / 20.0) ** -2.0 * np.ones((3, 1))
    coll = 20.0 * np.log1p(t / 20.0)[None, :] * np.ones((3, 1))
    n2 = np.array([1, 2])
    ds = xr.Dataset(
        {
            "e_transverse_member": (("member", "t", "shell"), np.stack([e, e * 0.5], -1)),
            "u_member": (("member", "t"), u),
            "collisions_per_particle_member": (("member", "t"), coll),
        },
        coords={"t": t, "n2": ("shell", n2)},
    )
    ds["e_transverse"] = ds.e_transverse_member.mean("member")
    c = onsets.crossover(ds, "e_transverse", 10.0)
    tc = math.log(10.0) / rates
    # e is exponential in t: the log-linear interpolation is exact
    np.testing.assert_allclose(c.per_member["t"], tc, rtol=1e-12)
    np.testing.assert_allclose(c.per_member["tau_T"], (1 + tc / 20.0) ** 2, rtol=2e-3)
    np.testing.assert_allclose(c.per_member["collisions"], 20 * np.log1p(tc / 20), rtol=2e-3)
    assert c.crossed == 3 and c.t.value == pytest.approx(tc.mean())
    assert c.t.stderr == pytest.approx(tc.std(ddof=1) / math.sqrt(3))
    c2 = onsets.crossover(ds, "e_transverse", 10.0, shell=2)
    np.testing.assert_allclose(c2.per_member["t"], math.log(20.0) / rates, rtol=1e-12)
    # relative to a reference level, or to each member's first value (0.5 on shell 2)
    c3 = onsets.crossover(ds, "e_transverse", 5.0, reference=2.0)
    np.testing.assert_allclose(c3.per_member["t"], tc, rtol=1e-12)
    c4 = onsets.crossover(ds, "e_transverse", 10.0, shell=2, reference="initial")
    np.testing.assert_allclose(c4.per_member["t"], tc, rtol=1e-12)
    # 𝒯_c of two ensembles compared on the log scale: shell 2 crosses at ln 20/λ, shell 1 at
    # ln 10/λ, so the ratio of their 𝒯_c = (1 + t/20)² follows member by member
    lr = onsets.log_ratio(c2, c)
    expect = np.log((1 + np.log(20.0) / rates / 20) ** 2 / (1 + tc / 20) ** 2)
    assert lr.value == pytest.approx(expect.mean(), rel=5e-3) and lr.runs == 3
    never = onsets.crossover(ds, "e_transverse", 1e9)
    assert never.crossed == 0 and math.isnan(never.t.value)
    with pytest.raises(ValueError, match="shell"):
        onsets.crossover(ds, "e_transverse", 10.0, shell=3)
    with pytest.raises(ValueError, match="factor"):
        onsets.crossover(ds, "e_transverse", 0.5)
    with pytest.raises(ValueError, match="s_k"):
        onsets.crossover(ds, "s_k", 10.0)


def test_a_dissolution_must_last_to_the_end_of_the_run():
    """The count variance of three members on a 4σ grid, as the clustering runs record it:
    the first falls to half its excess at 𝒩 ≈ 517 and rises again by 𝒩 ≈ 900 (as a
    constant-ε run at N = 2·10⁴ did), which is no dissolution (it was counted as one at 517);
    the second falls, rises, and falls for good at 𝒩 = 1100, where its dissolution is dated;
    the third falls at 𝒩 = 600 and stays down."""
    coll = np.arange(0.0, 1201.0, 100.0)
    coll[5] = 517.0  # the output time where the first member is lowest
    peak, low, again = 5.0, 2.5, 4.0  # initial 1: half the excess of a peak of 5 is 3
    rises_again = [1, 2, 4, peak, 4.5, low, 2.4, 3.6, 3.8, again, 4.0, 3.9, 4.0]
    falls_late = [1, 2, 4, peak, 4.5, low, 2.4, 3.6, 3.8, 3.9, 3.9, 2.0, 1.5]
    falls_for_good = [1, 2, 4, peak, 4.5, 3.5, 2.0, 1.8, 1.6, 1.5, 1.4, 1.3, 1.2]
    x = np.array([rises_again, falls_late, falls_for_good])
    u = np.exp(-coll / 300.0)[None, :] * np.ones((3, 1))
    ds = xr.Dataset(
        {
            "density_variance_grid_member": (("member", "t", "grid"), np.stack([x, 2 * x], -1)),
            "u_member": (("member", "t"), u),
            "collisions_per_particle_member": (("member", "t"), coll[None, :] * np.ones((3, 1))),
        },
        coords={"t": coll / 10.0, "cell_edge": ("grid", [4.0, 8.0])},
    )
    ds["density_variance_grid"] = ds.density_variance_grid_member.mean("member")
    tr = onsets.transient(ds, "density_variance_grid", grid_edge=4.0, level=2.0)
    assert tr.formed == 3 and tr.fell == 2, tr
    # after the running median of three (peak 4.5, so the threshold is 1 + 3.5/2 = 2.75):
    # members 1 and 2 are at 2.5 at 𝒩 = 517 and above 2.75 again from 𝒩 = 700; member 2 falls
    # for good at 𝒩 = 1100 (2.0 between 3.9 and 1.5), member 3 at 𝒩 = 600 (2.0)
    assert tr.collisions_end.value == pytest.approx((1100.0 + 600.0) / 2)
    assert tr.tau_T_end.value == pytest.approx((math.exp(1100 / 300) + math.exp(2)) / 2)
    # a fall at the last output time alone is not a lasting one
    last_only = np.array([[1, 2, 4, peak, 4.5, 4.0, 3.9, 4.0, 3.8, 3.9, 4.0, 3.9, 1.0]] * 3)
    ds2 = ds.copy()
    ds2["density_variance_grid_member"] = (("member", "t", "grid"),
                                           np.stack([last_only, last_only], -1))  # fmt: skip
    assert onsets.transient(ds2, "density_variance_grid", level=2.0).fell == 0


def test_matched_delta_gives_the_mean_epsilon_edmd_measures():
    delta = cl.matched_delta(0.8)
    model = gg.Viscoelastic(delta)
    assert cl.mean_first_epsilon(model) == pytest.approx(0.8, abs=1e-12)
    # EDMD's mean ε over the first 2 τ_c(0) of an equilibrated gas; the gas cools by 12 %
    # meanwhile, so the prediction is taken at the geometric mean of u over the interval
    sim = edmd.Simulation(20_000, 0.1, model, seed=8)
    sim.record()
    sim.advance(2.0)
    obs = sim.record()
    predicted = cl.mean_first_epsilon(model, u=math.sqrt(obs.u))
    # the standard deviation of ε over collisions is below 0.1; ~2·10⁴ collisions
    collisions = obs.collisions_per_particle * 20_000 / 2
    assert abs(obs.mean_epsilon - predicted) < 4 * 0.1 / math.sqrt(collisions), (
        obs.mean_epsilon, predicted)  # fmt: skip
    assert cl.mean_first_epsilon(gg.Constant(0.7)) == 0.7
    with pytest.raises(ValueError, match="epsilon"):
        cl.matched_delta(1.0)


def test_clustered_state_has_no_overlaps_and_no_lost_collisions(clustered):
    sim = clustered
    assert sim.min_distance() >= 1.0 - 1e-9
    assert sim.observe().s_k_min > 5.0 * dense.s0_carnahan_starling(0.2)
    # a fresh engine from the same positions and velocities predicts every event anew: had
    # the running engine lost a collision (a pair it no longer expects to meet), the two
    # would part at once. Over a short stretch they agree to rounding.
    fresh = edmd.Simulation(
        sim.n_particles, sim.packing_fraction, sim.restitution, positions=sim.positions(),
        velocities=sim.velocities(), normalise=False, equilibration=0.0,
    )  # fmt: skip
    t0, c0 = sim.t, sim.collisions
    dt = 20.0
    assert sim.advance(t0 + dt) and fresh.advance(dt)
    assert sim.collisions - c0 == fresh.collisions > 1_000
    L = sim.box_length
    shift = sim.positions() - fresh.positions()
    gap = np.abs(np.mod(shift + 0.5 * L, L) - 0.5 * L)  # the nearest image
    assert gap.max() < 1e-6, gap.max()
    assert sim.min_distance() >= 1.0 - 1e-9


def test_bad_structure_options_are_refused():
    with pytest.raises(ValueError, match="n2_max"):
        st.Structure(n2_max=0)
    with pytest.raises(ValueError, match="grids"):
        st.Structure(grids=(2, 300))
    with pytest.raises(ValueError, match="grids"):
        st.Structure(grids=(2, 2))
    with pytest.raises(ValueError, match="cluster_cutoff"):
        st.Structure(cluster_cutoff=0.5)
    with pytest.raises(ValueError, match="structure"):
        st.Structure.of("yes")
    with pytest.raises(ValueError, match="positions"):
        ref.structure_factor(np.zeros((3, 2)), np.zeros((3, 2)), 5.0)
    assert st.Structure().grids_for(37.4) == (2, 4, 8, 16)


def test_cli_structure_and_the_clustered_benchmark(tmp_path):
    from granulargas import bench, cli

    out = tmp_path / "s.nc"
    argv = ["edmd", "--epsilon", "0.8", "--n", "1500", "--phi", "0.2", "--t-max", "20",
            "--n-times", "4", "--structure", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    ds = xr.load_dataset(out)
    assert ds.s_k.dims == ("t", "shell") and "largest_cluster_fraction" in ds
    # the clustered state of the benchmark is clustered: S(2π/L) far above the fluid's (in
    # this box of 25σ; 500 times in the benchmark's boxes of 10⁵ particles and more)
    r = bench.edmd("constant", n=3000, collisions_per_particle=1.0, state="clustered")
    assert r["state"] == "clustered" and r["s_k_min"] > 5.0 * dense.s0_carnahan_starling(0.1)
    assert r["collisions_per_second"] > 0 and r["bytes_per_particle"] > 0
    with pytest.raises(ValueError, match="state"):
        bench.edmd("constant", n=3000, state="lumpy")


class _Context:
    """A report context without a cache that records what it says."""

    def __init__(self, out, scale="small"):
        self.out, self.scale, self.said = out, scale, []
        (out / "cache").mkdir(parents=True, exist_ok=True)

    def cached(self, name, params):
        return False

    def dataset(self, name, params, compute, wall=None):
        return compute()

    def say(self, text):
        self.said.append(text)


def test_systems_of_several_sizes_run_in_one_pool_costliest_first(tmp_path):
    from granulargas.report import clustering as study

    base = study.config("small") | {"ensemble": 1, "points": 6, "epsilons": (0.8,)}
    short = base | {"n": 600, "until": {"constant": ("tau_T", 30.0),
                                        "viscoelastic": ("collisions", 8.0)}}  # fmt: skip
    long = base | {"n": 1200, "until": {"constant": ("tau_T", 300.0),
                                        "viscoelastic": ("collisions", 12.0)}}  # fmt: skip
    ctx = _Context(tmp_path)
    both = study.runs_of(ctx, [short, long])
    # the order of the computing: the costliest first, by N × 𝒩 of the homogeneous gas (Haff:
    # 𝒩 = τ0 ln √𝒯 with τ0 = 6/(1 − ε²); the zero order: 𝒩 itself)
    said = [(re.search(r"restitution=(\w+)", m)[1], int(re.search(r"\bn=(\d+)", m)[1]))
            for m in ctx.said]  # fmt: skip
    tau0 = 6.0 / (1.0 - 0.8**2)
    cost = {
        (kind, cfg["n"]): cfg["n"] * (tau0 * math.log(math.sqrt(cfg["until"][kind][1]))
                                      if kind == "constant" else cfg["until"][kind][1])
        for cfg in (short, long) for kind in ("constant", "viscoelastic")
    }  # fmt: skip
    assert said == sorted(cost, key=lambda x: -cost[x]), (said, cost)
    # the rows do not depend on what ran beside them, nor in which order
    alone = study.runs(_Context(tmp_path / "b"), long)
    for a, b in zip(both[1], alone, strict=True):
        assert a.label == b.label and a.until == b.until
        assert a.dataset.collisions_per_particle.equals(b.dataset.collisions_per_particle)
        np.testing.assert_array_equal(a.dataset.s_k.values, b.dataset.s_k.values)
    assert [r.n_particles for r in both[0]] == [600, 600]
    # the full scale's runs of 10⁶ are the study's systems with the big sizes
    assert study.config("small", "big") is None
    big = study.config("full", "big")
    assert big["n"] == 1_000_000 and big["packing_fraction"] == study.config("full")[
        "packing_fraction"
    ] and big["until"]["viscoelastic"][0] == "collisions"  # fmt: skip
    with pytest.raises(ValueError, match="part"):
        study.config("small", "huge")


@pytest.mark.slow
def test_the_report_section_with_runs_in_a_larger_box(tmp_path, monkeypatch):
    import json

    from granulargas import report
    from granulargas.analysis.scales import CLUSTERING

    small = CLUSTERING["small"]
    until = {"constant": ("tau_T", 100.0), "viscoelastic": ("collisions", 30.0)}
    big = {"n": 5000, "ensemble": 1, "epsilons": (0.8,), "until": until}
    tiny = {"n": 3000, "ensemble": 2, "points": 10, "big": big}
    monkeypatch.setitem(CLUSTERING, "small", small | tiny)
    report.reproduce(tmp_path, scale="small", only=["clustering"], progress=False)
    md = (tmp_path / "report.md").read_text()
    part = md.split("### N = 5000")[1]
    assert "1 run of each system at ε = 0.8" in part and "![" in part
    assert (tmp_path / "figures" / "clustering_slices_big.png").exists()
    runs = json.loads((tmp_path / "provenance.json").read_text())["runs"]
    # the study's two systems and the two of the larger box, each in the cache once
    assert sorted(r["params"]["n"] for r in runs if r["name"] == "edmd_clustering") == [
        3000, 3000, 5000, 5000
    ]  # fmt: skip


def test_the_error_of_a_ratio_is_the_scatter_of_ratios():
    from granulargas.analysis.common import Measured, ratio, ratio_of_means

    r = ratio(Measured(6.0, 0.3), Measured(3.0, 0.3))
    assert r.value == 2.0 and r.stderr == pytest.approx(2.0 * math.hypot(0.05, 0.1), rel=1e-14)
    # independent sets of 32 members: the stated errors against the scatter of the ratios
    rng = np.random.default_rng(11)
    x = rng.normal(10.0, 1.0, (3000, 32))
    y = rng.normal(5.0, 0.6, (3000, 32))
    got = [ratio_of_means(a, b) for a, b in zip(x, y, strict=True)]
    scatter = np.std([g.value for g in got], ddof=1)
    stated = np.sqrt(np.mean([g.stderr**2 for g in got]))
    # the scatter of 3000 ratios is known to ±1.3 %; the first-order formula's bias is ≈ 0.1 %
    assert stated == pytest.approx(scatter, rel=0.05), (stated, scatter)
    assert np.mean([g.value for g in got]) == pytest.approx(2.0, rel=0.002)


def test_pairs_are_matched_by_key_and_a_lone_system_is_refused():
    """Each constant-ε run is paired with the viscoelastic run of the same ε by its key
    (``index``), whatever the order of the runs; two of a kind, or one without a partner, is
    an error that names the system."""
    from types import SimpleNamespace

    def system(label, index, visco):
        return SimpleNamespace(label=label, index=index, viscoelastic=visco)

    c9, v9 = system("constant ε = 0.9", 0, False), system("viscoelastic 0.9", 0, True)
    c8, v8 = system("constant ε = 0.8", 1, False), system("viscoelastic 0.8", 1, True)
    assert cl.pairs([c9, v9, c8, v8]) == [(c9, v9), (c8, v8)]
    assert cl.pairs([v8, c9, c8, v9]) == [(c8, v8), (c9, v9)]
    with pytest.raises(ValueError, match="no matched partner"):
        cl.pairs([c9, v9, c8])
    with pytest.raises(ValueError, match="two constant-ε runs"):
        cl.pairs([c9, system("constant again", 0, False)])


def test_the_panels_draw_on_the_axes_given_or_a_new_one():
    """:func:`plot_slice` draws one panel and returns its Axes: the one given, or a new
    figure's; a slice not taken is its reason written in the empty panel."""
    import matplotlib.pyplot as plt

    panel = cl.SlicePanel("a slice", np.ones((4, 4)), 20.0)
    ax = cl.plot_slice(panel)
    assert ax.get_title() == "a slice" and ax.images[0].get_extent() == [0, 20.0, 0, 20.0]
    _, axes = plt.subplots(1, 2)
    assert cl.plot_slice(cl.SlicePanel("not taken", None, 20.0, "the run ends"), axes[1]) is axes[1]
    assert not axes[1].images and axes[1].texts[0].get_text() == "the run ends"
    plt.close("all")
