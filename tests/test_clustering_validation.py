"""EDMD of the inhomogeneous cooling state against the linear stability theory (validation tier:
small in CI, GG_FULL=1 for full size; the runs of ``granulargas validate clustering``, whose
full-size numbers are in docs/validation.md, section 7).

Tolerances: Student-t quantiles over the independent runs (``z_limit``) and, where the
comparison is with the linear theory's rates, the accuracy measured for it at full size
(named where used)."""

import math

import numpy as np
import pytest
from tests_support import FULL, z_limit

from granulargas import cli
from granulargas.analysis import clustering
from granulargas.analysis.scales import CLUSTERING
from granulargas.report import validation_clustering

pytestmark = pytest.mark.validation

SCALE_NAME = "full" if FULL else "small"
SCALE = CLUSTERING[SCALE_NAME]

#: The linear theory's growth rate of E_⊥ (first-Sonine Garzó–Dufty coefficients, Navier–Stokes
#: order at q = kℓ ≈ 0.2) against EDMD's: within 30 % (docs/validation.md, section 7).
GROWTH_ACCURACY = 0.3


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cl")


@pytest.fixture(scope="module")
def runs(out_dir):
    return validation_clustering.clustering_runs(SCALE_NAME, out_dir)


def test_a_box_below_the_critical_size_stays_near_the_predicted_level(runs):
    stable = runs["boxes"][0]
    assert stable.factor < 1.0
    m = stable.late_measured
    # the stationary level 1/(1 − (L/L_⊥)²) of the noise-driven stable mode, reached from 1
    assert abs(m.z(stable.late_theory)) < z_limit(m.runs), (m, stable.late_theory)
    assert stable.late_theory < 1.0 / (1.0 - stable.factor**2)


def test_a_box_above_it_grows_at_the_predicted_rate(runs):
    unstable = runs["boxes"][1]
    assert unstable.factor > 1.0
    slope, theory = unstable.slope_measured, unstable.slope_theory
    assert theory > 0 and slope.value > 5.0 * slope.stderr
    assert abs(slope.value / theory - 1.0) < GROWTH_ACCURACY + z_limit(slope.runs) * (
        slope.stderr / theory
    ), (slope, theory)


def test_a_cooling_viscoelastic_box_becomes_stable_again(runs):
    vis = runs["boxes"][2]
    again = vis.restabilisation
    assert again.unstable_initially and math.isfinite(again.collisions_per_particle)
    pk = vis.peak()
    # E_⊥ rises while the box is unstable and falls once L_⊥(t) > L: measured and predicted
    assert pk["theory"] > 3.0 and pk["last_theory"] < 0.5 * pk["theory"]
    assert pk["measured"] > 2.0 and pk["last"] < 0.6 * pk["measured"], pk
    # the measured mean over the last third against the theory's (both near 1.5)
    m = vis.late_measured
    assert abs(m.value - vis.late_theory) < z_limit(m.runs) * m.stderr + 0.15 * m.value


def test_the_study_sees_the_onset_where_the_theory_puts_it(runs):
    for row in runs["study"]:
        sh = row.shear
        assert sh.crossed == sh.members, row.label
        # 𝒩_c = ln(1 + r(F − 1)/c)/r: a growth rate off by GROWTH_ACCURACY shifts it alike,
        # and each run starts from its own random initial E_⊥ (about 0.3–1.3)
        assert abs(sh.collisions.value / row.linear_onset - 1.0) < 0.5, (row.label, sh)
    # each constant-ε run is paired with its matched viscoelastic run by key
    for const, visco in clustering.pairs(runs["study"]):
        assert not const.viscoelastic and visco.viscoelastic and const.index == visco.index
        # constant ε clusters and the clusters stay
        tr = const.transient
        assert tr.formed == tr.members and tr.fell == 0, (const.label, tr)


def test_validate_clustering_writes_the_report(runs, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(validation_clustering, "clustering_runs",
                        lambda scale, out, fresh=False: runs)  # fmt: skip
    assert cli.main(["validate", "clustering", "--scale", SCALE_NAME, "--out", str(tmp_path)]) == 0
    text = (tmp_path / "clustering.md").read_text()
    for needle in ("## 1. The linear theory", "## 2. EDMD in boxes", "## 3. The study",
                   "### Verdict"):  # fmt: skip
        assert needle in text
    assert (tmp_path / "clustering_boxes.png").stat().st_size > 10_000
    # the density slices of member 0 of each system, referenced from the text
    assert (tmp_path / "clustering_slices.png").stat().st_size > 10_000
    assert "](clustering_slices.png)" in text
    assert "clustering.md" in capsys.readouterr().out
    import json

    data = json.loads((tmp_path / "clustering.json").read_text())
    assert data["scale"] == SCALE_NAME and len(data["study"]) == len(runs["study"])
    assert np.isfinite(data["limits"]["small_dissipation_ratio"])


def test_a_rerun_reads_the_finished_systems_back(runs, out_dir):
    def stored():
        return {p.name: p.stat().st_mtime_ns for p in (out_dir / "cache").glob("*.nc")}

    before = stored()
    assert len(before) == len(runs["study"]) + len(runs.get("big", []))
    again = validation_clustering.clustering_runs(SCALE_NAME, out_dir)
    assert stored() == before  # nothing recomputed, nothing rewritten
    assert runs["reused"] == 0 and again["reused"] == len(before)
    for a, b in zip(runs["study"], again["study"], strict=True):
        for name in ("s_k", "e_transverse", "density_variance_grid", "u"):
            np.testing.assert_array_equal(a.dataset[name].values, b.dataset[name].values)
        assert a.shear.collisions.value == b.shear.collisions.value
        assert a.transient.peak.value == b.transient.peak.value
