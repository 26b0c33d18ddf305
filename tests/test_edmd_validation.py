"""EDMD against the equation of state, DSMC and the kinetic theory (validation tier: small in
CI, GG_FULL=1 for full size; the measured numbers are in docs/validation.md, section 6).

Tolerances are statistical — Student-t quantiles over the independent runs with a Bonferroni
correction (``z_limit``) — plus, where the comparison is with an approximation, the accuracy
that approximation is documented to have, named where it is used. Where EDMD and the
molecular-chaos theories disagree beyond statistics, the test asserts the documented
result (sign and size of the disagreement), not agreement."""

import math
import re

import numpy as np
import pytest
import xarray as xr
from tests_support import FULL, z_limit

import granulargas as gg
from granulargas import cli, edmd
from granulargas.analysis import edmd as edmd_analysis
from granulargas.analysis import scales
from granulargas.engines import driver
from granulargas.report import validation_doc
from granulargas.theory import dense

pytestmark = pytest.mark.validation

SCALE_NAME = "full" if FULL else "small"
SCALE = scales.EDMD_VALIDATION[SCALE_NAME]
PHIS = (0.05, 0.1, 0.2, 0.3)


@pytest.fixture(scope="module")
def runs():
    """All runs of ``granulargas validate edmd`` at this scale: (elastic rows, constant-ε rows,
    viscoelastic rows)."""
    return validation_doc.edmd_runs(SCALE_NAME)


@pytest.fixture(scope="module")
def elastic(runs):
    return runs[0]


def test_time_is_in_enskog_collision_times():
    """The time unit, checked from free flights alone: over dt ≪ τ_c(0) a particle that did
    not collide moves by v dt τ_c(0) with τ_c(0)^{-1} = 4√π g2 n σ² (T0/m)^{1/2}, n = 6φ/π,
    g2 Carnahan–Starling's (closed forms here, not the engine's)."""
    n, phi = 3000, 0.2
    sim = edmd.Simulation(n, phi, gg.Constant(1.0), seed=3)
    assert sim.box_length == pytest.approx((n * math.pi / (6 * phi)) ** (1 / 3), rel=1e-12)
    x0, v0 = sim.unwrapped_positions(), sim.velocities()
    dt = 1e-3
    sim.advance(dt)
    free = np.all(sim.velocities() == v0, axis=1)
    assert free.sum() > 0.99 * n
    g2 = (1 - phi / 2) / (1 - phi) ** 3
    tau_c = 1.0 / (4 * math.sqrt(math.pi) * g2 * 6 * phi / math.pi)
    moved = (sim.unwrapped_positions() - x0)[free]
    np.testing.assert_allclose(moved, v0[free] * dt * tau_c, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("phi", PHIS)
def test_elastic_gas_collision_frequency_and_pressure_within_one_percent(elastic, phi):
    """Equilibrium hard spheres: the collision frequency is Enskog's with the true contact
    value g(σ), and Z = 1 + 4φ g(σ); Carnahan–Starling's g2 and Z are accurate to far better
    than 1 % for φ <= 0.3. Asserted: |ratio − 1| < 1 %, and the confidence half-width
    z·stderr below 0.5 %, so that a 1 % deviation could not pass unseen."""
    r = elastic.at(packing_fraction=phi)
    ds = r.dataset
    z = z_limit(ds.attrs["ensemble"], 2 * len(PHIS))
    for key in ("frequency_ratio", "z_ratio"):
        m = getattr(r, key)
        assert z * m.stderr < 0.005, (key, m, z)
        assert abs(m.value - 1.0) < 0.01, (key, m)
    # the engine's interval frequency is the raw collision count: u = 1, so ν/ν_E = Δ𝒩/Δt
    t = ds.t.values
    n = ds.collisions_per_particle_member.values
    f = ds.collision_frequency_member.values
    np.testing.assert_allclose(f[:, 2:], np.diff(n, axis=1)[:, 1:] / np.diff(t)[1:], rtol=1e-9)
    assert np.allclose(ds.u.values, 1.0, atol=1e-9)


def test_elastic_virial_and_collision_count_obey_the_equilibrium_identity(elastic):
    """Z − 1 = (ν/ν_E) 4φ g2: each collision transfers σ|Δp| = σ m g_n, and the collision-
    weighted ⟨g_n⟩ of a Maxwellian is (πT/m)^{1/2}, whatever g(σ) is. This ties the engine's
    virial sum to its collision count; it holds exactly up to statistics."""
    z = z_limit(elastic.at(packing_fraction=PHIS[0]).dataset.attrs["ensemble"], len(PHIS))
    for r in elastic:
        m = r.virial_identity
        assert abs(m.value - 1.0) <= z * m.stderr, (r.packing_fraction, m)


def test_shear_mode_indicator_and_the_homogeneous_regime():
    """transverse_momentum is 1 for velocities independent of positions and measures a shear
    flow; homogeneous_regime ends at the first time an indicator passes its limit."""
    rng = np.random.default_rng(5)
    n, box = 20_000, 30.0
    vals = [
        edmd_analysis.transverse_momentum(rng.uniform(0, box, (n, 3)), rng.normal(size=(n, 3)), box)
        for _ in range(50)
    ]
    # a mean of 6 × 50 exponential variables of mean 1
    assert abs(np.mean(vals) - 1.0) < 5 / math.sqrt(300)
    x = rng.uniform(0, box, (n, 3))
    v = rng.normal(size=(n, 3))
    amp = 0.5
    v[:, 1] += amp * np.sin(2 * np.pi * x[:, 0] / box)
    # |Σ v_y e^{ikx}|² ≈ (N amp/2)² for the pair (x, y); about 1 for each of the other five
    expect = ((n * amp / 2) ** 2 / (n * np.mean(v[:, 1] ** 2)) + 5) / 6
    assert edmd_analysis.transverse_momentum(x, v, box) == pytest.approx(expect, rel=0.15)
    t = np.arange(6.0)
    ds = xr.Dataset(
        {
            "s_k_min": ("t", np.full(6, 0.7)),
            "density_variance": ("t", np.array([0.7, 0.7, 0.7, 0.7, 0.8, 0.7])),
        },
        coords={"t": t},
        attrs={"packing_fraction": 0.05},
    )
    flow = np.ones((2, 6))
    assert edmd_analysis.homogeneous_regime(ds, flow).tolist() == [True] * 4 + [False] * 2
    flow[:, 2] = 11.0
    assert edmd_analysis.homogeneous_regime(ds, flow).tolist() == [True] * 2 + [False] * 4
    ds["s_k_min"].values[1] = 3.1 * dense.s0_carnahan_starling(0.05)
    assert edmd_analysis.homogeneous_regime(ds, flow).tolist() == [True] + [False] * 5


def test_the_first_collisions_cool_as_the_kinetic_theory_says(runs, elastic):
    """The first collision per particle starts from an equilibrium fluid, where molecular chaos
    holds: the energy lost by 𝒩 = 1 is the theory's times the collision frequency the elastic
    gas measures at the same φ (within the errors of both)."""
    f = elastic.at(packing_fraction=0.05).frequency_ratio
    rows = [*runs[1], *runs[2]]
    for r in rows:
        m = r.initial_cooling
        z = z_limit(min(r.ensemble, r.dataset.attrs["ensemble"]), len(rows))
        assert abs(m.value - f.value) <= z * math.hypot(m.stderr, f.stderr), (r.n_particles, m)


def test_shear_mode_against_linear_hydrodynamics(runs):
    """Below L_c the transverse flow at 2π/L settles at the enhancement linear hydrodynamics
    predicts, above it it grows at the predicted rate and the homogeneous regime ends. The
    prediction uses the elastic Enskog viscosity and equilibrium noise (inelastic corrections
    neglected), so ±25 % is asserted (measured at full size: 5 % low for the enhancement, 7 %
    low for the growth rate, an effective ν 2–7 % larger; 16 % low at the small size)."""
    for r in runs[1]:
        m = r.shear_mode
        assert r.clustering_seen is (not m.stable), r.n_particles
        if m.stable:
            got = m.measured_enhancement
            z = z_limit(r.ensemble, 1)
            assert got.value - z * got.stderr > 1.0  # the HCS correlations are there
            assert abs(got.value / m.enhancement - 1.0) < 0.25, (got, m.enhancement)
        else:
            got = m.measured_growth_per_collision
            assert abs(got.value / m.growth_per_collision - 1.0) < 0.25, got


def test_haff_law_holds_in_the_homogeneous_regime(runs):
    """u(t) follows the kinetic theory's constant-ε solution (Haff's law with the a2
    correction) to 2 % (measured: ≤ 1.6 %) for as long as the gas is homogeneous, while u
    falls by more than four decades in a box below L_c; the TC model made a negligible fraction
    of the collisions elastic."""
    for r in runs[1]:
        ds = r.dataset
        assert r.u_rel_max < 0.02, (r.n_particles, r.u_rel_max)
        if r.shear_mode.stable:
            assert r.u_last < 1e-4
        assert r.tc_elastic_fraction < 1e-3
        assert ds.attrs["tc"] > 0


def test_cooling_and_collision_rate_of_the_cooling_state_are_below_enskog(runs):
    """Documented result (velocity correlations of the homogeneous cooling state, which
    molecular chaos neglects): in a box below L_c the cooling per collision −d ln u/d𝒩 and the
    collision frequency at given temperature are both below the theory's, by a fraction of a
    percent (measured −0.27 % and −0.45 %); asserted: significantly below, by less than 1 %."""
    rows = [r for r in runs[1] if r.shear_mode.stable]
    assert rows
    for r in rows:
        z = z_limit(r.ensemble, 2 * len(rows))
        for key, ref in (
            ("cooling_per_collision", r.cooling_per_collision_theory),
            ("collision_frequency", r.collision_frequency_theory),
        ):
            m = getattr(r, key)
            assert ref - 0.01 * ref < m.value < ref - z * m.stderr, (key, m, ref)


def test_a2_of_the_scaling_state_against_dsmc(runs):
    """Documented result: EDMD's a2 of the scaling state is negative and smaller in magnitude
    than DSMC's at the same ε (measured by 9–10 %, 4–8σ at full size); asserted: the same sign at
    z σ, and |Δa2| <= 20 % of |a2_DSMC| plus statistics."""
    for r in runs[1]:
        a, b = r.a2, r.a2_dsmc
        z = z_limit(min(r.ensemble, r.dsmc.attrs["ensemble"]), 2 * len(runs[1]))
        assert a.value + z * a.stderr < 0
        assert abs(a.value - b.value) <= 0.2 * abs(b.value) + z * math.hypot(a.stderr, b.stderr)


def test_viscoelastic_u_and_a2_follow_dsmc_and_the_full_theory(runs):
    """δ = 0.1 (and 0.05 at full size), φ = 0.05: in the homogeneous regime u follows DSMC and
    model="full" to 2 % (measured ≤ 1.3 %; the cooling-state correlations of the constant-ε test
    act here too), and a2 follows DSMC within statistics plus the 20 % of |a2| of the
    constant-ε result."""
    for r in runs[2]:
        ds, ref = r.dataset, r.dsmc
        h = r.homogeneous & (np.arange(ds.sizes["t"]) > 0)
        assert r.u_vs_dsmc_rel_max < 0.02 and r.u_vs_full_rel_max < 0.02, r.delta
        z = z_limit(min(ds.attrs["ensemble"], ref.attrs["ensemble"]), h.sum() * len(runs[2]))
        da = np.abs(ds.a2.values - ref.a2.values)[h]
        err = np.hypot(ds.a2_stderr.values, ref.a2_stderr.values)[h]
        assert np.all(da <= z * err + 0.2 * np.abs(ref.a2.values[h])), r.delta


def test_msd_exponent_against_dsmc_and_the_theory(runs):
    """The local exponent d ln⟨Δr²⟩/d ln t over the last decade of the homogeneous regime,
    fitted per run. DSMC's is the theory's within statistics: the theory's D(t) has the right
    time dependence at the Boltzmann level. EDMD's lies slightly below it (documented result:
    −0.004 ± 0.0005 at full size for δ = 0.1 over t = 10⁴–10⁵, where the correlation excess
    of D fades as the collisions become elastic; asserted within 0.01), and all three are
    still well above the asymptotic 1/6 (the theory's exponent there lies in (1/6, 1/3))."""
    for r in runs[2]:
        m, d, th = r.msd_exponent, r.msd_exponent_dsmc, r.msd_exponent_full
        z = z_limit(min(r.ensemble, r.dsmc.attrs["ensemble"]), 3 * len(runs[2]))
        assert abs(d.value - th) <= z * d.stderr, (r.delta, d, th)
        assert abs(m.value - th) < 0.01, (r.delta, m, th)
        assert m.value - z * m.stderr > 1.0 / 6.0
        assert 1.0 / 6.0 < th < 1.0 / 3.0


def test_msd_magnitude_against_dsmc_and_the_theory(runs):
    """Documented result: ⟨Δr²⟩ grows faster in EDMD than in DSMC at φ = 0.05 (measured at
    full size +5 % for δ = 0.1, +4 % for δ = 0.05, +6 % for ε = 0.9 in the log-t slope), as
    velocity correlations add to the Boltzmann diffusion; DSMC itself exceeds the first-Sonine
    theory by its known few %. Asserted: EDMD/DSMC and DSMC/theory within [1, 1.1] up to
    statistics."""
    for r in runs[2]:
        if r.msd_ratio_dsmc is None:
            continue
        z = z_limit(r.ensemble, 2 * len(runs[2]))
        for key in ("msd_ratio_dsmc", "msd_ratio_dsmc_full"):
            m = getattr(r, key)
            assert 1.0 - z * m.stderr <= m.value <= 1.1 + z * m.stderr, (r.delta, key, m)
    for r in runs[1]:
        z = z_limit(r.ensemble, 2 * len(runs[1]))
        m, d = r.msd_log_slope, r.msd_log_slope_dsmc
        assert 1.0 - z * m.stderr / d.value <= m.value / d.value <= 1.1 + z * m.stderr / d.value


def _half_slopes(msd, t, a, mid, b):
    """dMSD/d ln t from time index a to mid and from mid to b, per row of msd."""
    m = np.atleast_2d(msd)
    s1 = (m[:, mid] - m[:, a]) / math.log(t[mid] / t[a])
    s2 = (m[:, b] - m[:, mid]) / math.log(t[b] / t[mid])
    return s1, s2


def test_constant_epsilon_msd_grows_as_log_t(runs):
    """Constant ε: ⟨Δr²⟩ ∝ ln t at late times (dMSD/d ln t → 12/((1 + ε)γ0) for a
    Maxwellian), not as a power of t. Over the two halves of the late window the slope
    dMSD/d ln t changes as the theory's does on its way to the asymptote, up to less than a
    tenth of the change a power law would give (a power law has dMSD/d ln t ∝ MSD, which
    grows by some 40 % between the halves); and the theory's slope there lies within 10 % of
    its asymptote."""
    for r in runs[1]:
        if not r.shear_mode.stable:
            continue
        ds = r.dataset
        t = ds.t.values
        lo, hi = r.msd_window
        idx = np.flatnonzero((t >= lo) & (t <= hi))
        a, mid, b = idx[0], idx[idx.size // 2], idx[-1]
        s1, s2 = _half_slopes(ds.msd_member.values, t, a, mid, b)
        th1, th2 = _half_slopes(r.theory_msd, t, a, mid, b)
        change = s2.mean() / s1.mean() - th2[0] / th1[0]
        m = ds.msd.values
        power_law = m[mid : b + 1].mean() / m[a : mid + 1].mean() - 1.0
        assert power_law > 0.3
        assert abs(change) < 0.1 * power_law, (change, power_law)
        assert abs(r.msd_log_slope_theory / r.msd_log_slope_asymptotic_paper - 1) < 0.1


def test_validate_edmd_writes_the_report(runs, tmp_path, monkeypatch, capsys):
    """``granulargas validate edmd`` writes the figures, edmd.json and edmd.md (the runs are
    the fixture's, so nothing is simulated twice)."""
    import json

    monkeypatch.setattr(validation_doc, "edmd_runs", lambda scale: runs)
    assert cli.main(["validate", "edmd", "--scale", SCALE_NAME, "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"edmd.json", "edmd.md", "edmd_elastic.png", "edmd_msd.png"} <= names
    assert any(n.startswith("edmd_haff_N") for n in names)
    assert any(n.startswith("edmd_delta_") for n in names)
    data = json.loads((tmp_path / "edmd.json").read_text())
    assert data["scale"] == SCALE_NAME and len(data["elastic"]) == len(PHIS)
    text = (tmp_path / "edmd.md").read_text()
    assert "| 0.3 |" in text
    # every deviation in standard errors has its verdict beside it (it had none)
    deviations = re.findall(r"\(\d+\.\d σ[^|]*", text)
    assert len(deviations) >= 4 * len(runs[2]) + len(runs[1])
    for cell in deviations:
        assert re.fullmatch(
            r"\(\d+\.\d σ (≤ \d+\.\d\): agrees|> \d+\.\d\): significant; "
            r"(within|\*\*fails\*\*) [^|]+) ",
            cell,
        ), cell
    assert "edmd.md" in capsys.readouterr().out


def test_moments_and_msd_agree_with_a_recomputation_from_the_particles():
    sim = edmd.Simulation(3000, 0.1, gg.Constant(0.8), seed=4, tc=1e-5)
    sim.advance(15.0)
    o = sim.observe()
    v = sim.velocities()
    v2 = np.sum(v**2, axis=1)
    c2 = v2 / (2 * v2.mean() / 3)
    a2 = 4 / 15 * np.mean(c2**2) - 1
    a3 = 1 + 3 * a2 - 8 / 105 * np.mean(c2**3)
    assert o.a2 == pytest.approx(a2, abs=1e-12)
    assert o.a3 == pytest.approx(a3, abs=1e-12)
    assert o.u == pytest.approx(v2.mean() / 3, rel=1e-12)
    r0 = edmd.Simulation(3000, 0.1, gg.Constant(0.8), seed=4, tc=1e-5).unwrapped_positions()
    d2 = np.sum((sim.unwrapped_positions() - r0) ** 2, axis=1).mean()
    assert o.msd_sigma2 == pytest.approx(d2, rel=1e-9)
    # msd in units of D0 τ_c(0) = 1.5 (T0/m) τ_c(0)², and (T0/m)^{1/2} τ_c(0) = length_unit σ
    assert o.msd == pytest.approx(d2 / driver.length_unit(0.1) ** 2 / 1.5, rel=1e-9)


def test_elastic_equation_of_state_is_the_virial_series(elastic):
    """The deviations from Carnahan–Starling that remain (+0.07 % to +0.3 % in ν for
    φ = 0.1 … 0.3, many standard errors at full size) are CS's own error: Z agrees with the
    virial series through B10 within statistics plus a bound on the terms left out, and so
    does ν/ν_E = (Z − 1)/(Z_CS − 1) (g(σ) from Z through Z − 1 = 4φ g(σ))."""
    z = z_limit(elastic.at(packing_fraction=PHIS[0]).dataset.attrs["ensemble"], 2 * len(PHIS))
    for r in elastic:
        phi, tail = r.packing_fraction, r.z_virial_tail
        m = r.z_minus_virial
        assert abs(m.value) <= z * m.stderr + tail, (phi, m)
        f = r.frequency_ratio
        bound = z * f.stderr + tail / (r.z_carnahan_starling - 1.0)
        assert abs(f.value - r.frequency_ratio_virial) <= bound, (phi, f)


def test_b4_from_its_closed_form_matches_the_published_value():
    # 0.2869495 (Boltzmann; van Laar; tabulated e.g. by Clisby & McCoy 2006): the closed form
    # (2707π + 438√2 − 4131 arccos(1/3))/(4480π) against the printed decimal
    assert dense.B4_REDUCED == pytest.approx(0.2869495, abs=6e-8)
    assert dense.VIRIAL_REDUCED[1] == 5.0 / 8.0
