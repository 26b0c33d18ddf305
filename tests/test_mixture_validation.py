"""Granular mixtures in DSMC against the kinetic theory (validation tier: small in CI,
GG_FULL=1 for the full size of ``docs/validation.md`` section 11), and that section's tables
against ``docs/validation/mixtures.json`` (always).

The errors are standard errors across independent members; the tolerances are the Student-t
quantile of the members, Bonferroni-corrected over the comparisons of a test
(:func:`granulargas.analysis.common.z_limit`)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from tests_support import FULL, z_limit

from granulargas.analysis import mixture_validation as mv
from granulargas.report.tables import markdown

SCALE = "full" if FULL else "small"
DOCS = Path(__file__).resolve().parent.parent / "docs"
JSON = DOCS / "validation" / "mixtures.json"
SECTION = "## 11. Granular mixtures: species temperatures, theory against DSMC"


@pytest.fixture(scope="module")
def runs():
    return mv.validation(SCALE, threads=1)


@pytest.mark.validation
def test_the_sonine_correction_closes_most_of_the_maxwellian_gap(runs):
    """Every constant-α case: DSMC's T1/T2 is closer to the first Sonine correction than to
    the Maxwellian approximation, within the statistics, and where the Maxwellian gap is
    resolved the Sonine one is at most half of it. Equal diameters: the Sonine theory agrees
    with DSMC within the statistics."""
    cases = runs.constant
    z = z_limit(runs.sizes["constant"][1], len(cases))
    for c in cases:
        err = c.ratio.stderr
        assert abs(c.ratio.value - c.sonine) <= abs(c.ratio.value - c.maxwellian) + z * err, c
        if abs(c.z("maxwellian")) > z:
            assert abs(c.gap("sonine")) <= 0.5 * abs(c.gap("maxwellian")) + z * err / c.sonine, c
        if c.diameter_ratio == 1.0:
            assert abs(c.z("sonine")) <= z, c


@pytest.mark.validation
def test_the_maxwellian_approximation_overestimates_the_ratio(runs):
    """Where the Sonine correction moves T1/T2 by more than the statistics resolve, DSMC lies
    below the Maxwellian approximation by more than the statistics allow by chance: the
    species' a2 lower T1/T2, as the theory says."""
    cases = runs.constant
    z = z_limit(runs.sizes["constant"][1], len(cases))
    for c in cases:
        if (c.maxwellian - c.sonine) > 2.0 * z * c.ratio.stderr:
            assert c.z("maxwellian") < -z, c


@pytest.mark.validation
def test_the_species_a2_against_the_sonine_theory(runs):
    """The a2 of each species in DSMC against the first Sonine correction: the sign and the
    size, within 30 % of the theory or the statistics (the first Sonine approximation of a
    monodisperse gas is itself off by 10-20 % at α = 0.8)."""
    cases = runs.constant
    z = z_limit(runs.sizes["constant"][1], 2 * len(cases))
    for c in cases:
        for k in range(2):
            got, want = c.a2[k], c.sonine_a2[k]
            assert abs(got.value - want) <= 0.3 * abs(want) + z * got.stderr, (c, k)


@pytest.mark.validation
def test_viscoelastic_non_equipartition_grows_then_fades(runs):
    """Two sizes of one material: T1/T2 rises from 1 to a peak and then falls as the gas
    cools, resolved beyond the statistics; the theory (Maxwellian and Sonine) peaks within a
    factor of two of the same time, and T1/T2 follows the Sonine theory within the
    statistics and 1 % over the run."""
    v = runs.viscoelastic
    members = runs.sizes["viscoelastic"][1]
    k = v.peak_index
    assert v.ratio[k] > 1.3 and 3.0 < v.t[k] < 100.0, (v.t[k], v.ratio[k])
    assert v.fade.value / v.fade.stderr > z_limit(members, 1), v.fade
    assert 0.5 < v.t[v.theory_peak_index] / v.t[k] < 2.0
    z = z_limit(members, v.t.size - 1)
    late = slice(1, None)
    dev = np.abs(v.ratio[late] - v.sonine[late])
    assert np.all(dev <= 0.01 * v.sonine[late] + z * v.ratio_stderr[late]), dev


def _edmd(runs, phi):
    (case,) = [e for e in runs.edmd if e.packing_fraction == phi]
    return case


@pytest.mark.validation
def test_edmd_in_the_dilute_limit_is_dsmc(runs):
    """The binary m1/m2 = 8, σ1/σ2 = 2, α = 0.9 in EDMD at φ = 0.01: its T1/T2 is DSMC's
    shifted by the Enskog theory's change at that φ, within the statistics, and so are the
    species' a2: the engine's mixture (σ_ij, the masses in the collision rule) is the
    Boltzmann gas's in the dilute limit."""
    e = _edmd(runs, 0.01)
    z = z_limit(runs.sizes["edmd"][1], 3)
    assert abs(e.excess.z(0.0)) <= z, e.excess
    dsmc_case = runs.constant[mv.CASES.index(mv.EDMD_CASE)]
    for k in range(2):
        a, b = e.a2[k], dsmc_case.a2[k]
        assert abs(a.value - b.value) <= z * math.hypot(a.stderr, b.stderr), (k, a, b)


@pytest.mark.validation
@pytest.mark.skipif(not FULL, reason="needs the full size: boxes beyond the shear instability")
def test_edmd_departs_from_enskog_as_the_density_grows(runs):
    """EDMD's T1/T2 rises above the Enskog theory's (which falls with φ) more the denser the
    gas: the excess at φ = 0.2 exceeds that at 0.05, and at φ = 0.2 T1/T2 grows between the
    early and the late window (the box is beyond the shear instability's size: the flow of
    the inhomogeneous cooling state counts in the kinetic temperatures, the heavy species'
    more), while at φ = 0.01 it does not."""
    z = z_limit(runs.sizes["edmd"][1], 3)
    dense, low = _edmd(runs, 0.2), _edmd(runs, 0.05)
    gap = dense.excess.value - low.excess.value
    assert gap > z * math.hypot(dense.excess.stderr, low.excess.stderr), (dense, low)
    assert dense.enskog_shift < low.enskog_shift < 0.0
    assert dense.growth.z(0.0) > z, dense.growth
    assert abs(_edmd(runs, 0.01).growth.z(0.0)) <= z


@pytest.mark.validation
def test_one_species_is_the_monodisperse_run(runs):
    """A mixture of one species: every variable equal bit for bit to the monodisperse run."""
    assert all(runs.one["equal"].values()), runs.one
    assert runs.one["u_species_over_u"] < 1e-12


# ---------------------------------------------------------------------------------------------
# the section of docs/validation.md against mixtures.json
# ---------------------------------------------------------------------------------------------


def _s(x: float, fmt: str) -> str:
    return format(x, fmt).replace("-", "−")


def doc_tables(data: dict) -> list[str]:
    """The tables of the section, from the JSON: the constant-α cases and the viscoelastic
    binary's T1/T2 at some of its times."""
    rows = []
    for c in data["constant"]:
        rows.append([
            f"{c['mass_ratio']:g}", f"{c['diameter_ratio']:g}", f"{c['alpha']:g}",
            f"{c['ratio']:.4f} ± {c['ratio_stderr']:.4f}",
            f"{c['maxwellian']:.4f}", _s(100 * c["gap_maxwellian"], "+.2f") + " %",
            _s(c["z_maxwellian"], "+.1f"),
            f"{c['sonine']:.4f}", _s(100 * c["gap_sonine"], "+.2f") + " %",
            _s(c["z_sonine"], "+.1f"),
            f"{_s(c['a2'][0], '.4f')} ± {c['a2_stderr'][0]:.4f}",
            _s(c["sonine_a2"][0], ".4f"),
            f"{_s(c['a2'][1], '.4f')} ± {c['a2_stderr'][1]:.4f}",
            _s(c["sonine_a2"][1], ".4f"),
        ])  # fmt: skip
    head = ["m1/m2", "σ1/σ2", "α", "DSMC T1/T2", "Maxwellian", "gap", "z", "Sonine", "gap",
            "z", "DSMC a2,1", "Sonine a2,1", "DSMC a2,2", "Sonine a2,2"]  # fmt: skip
    lines = markdown(head, rows, blank=True)
    v = data["viscoelastic"]
    t = np.array(v["t"])
    rows = []
    for k in visco_rows(t):
        rows.append([f"{t[k]:.3g}", f"{v['u'][k]:.3e}",
                     f"{v['ratio'][k]:.4f} ± {v['ratio_stderr'][k]:.4f}",
                     f"{v['theory'][k]:.4f}", _s(v["z"][k], "+.1f"),
                     f"{v['sonine'][k]:.4f}", _s(v["z_sonine"][k], "+.1f")])  # fmt: skip
    head = ["t / τ_c(0)", "DSMC T/T0", "DSMC T1/T2", "Maxwellian", "z", "Sonine", "z"]
    lines += markdown(head, rows, blank=True)
    rows = []
    for e in data["edmd"]:
        rows.append([
            f"{e['packing_fraction']:g}", f"{e['edmd']:.4f} ± {e['edmd_stderr']:.4f}",
            _s(100 * e["enskog_shift"], "+.2f") + " %",
            f"{_s(100 * e['excess'], '+.2f')} ± {100 * e['excess_stderr']:.2f} %",
            f"{e['early']:.4f} ± {e['early_stderr']:.4f}",
            f"{e['late']:.4f} ± {e['late_stderr']:.4f}",
            f"{_s(e['growth'], '+.4f')} ± {e['growth_stderr']:.4f}",
            f"{_s(e['a2'][0], '.4f')} / {_s(e['a2'][1], '.4f')}",
        ])  # fmt: skip
    head = ["φ", "EDMD T1/T2", "Enskog shift", "excess over DSMC + shift", "early (40–60)",
            "late (80–)", "late − early", "EDMD a2,1 / a2,2"]  # fmt: skip
    lines += markdown(head, rows)
    return lines


def visco_rows(t) -> list[int]:
    """The viscoelastic table's times: every fourth output time from the first after 0, and
    the last."""
    rows = list(range(1, len(t), 4))
    return rows if rows[-1] == len(t) - 1 else [*rows, len(t) - 1]


def _section(path: Path, title: str) -> str:
    text = path.read_text()
    start = text.index(title)
    end = text.find("\n## ", start + len(title))
    return text[start : None if end < 0 else end]


def test_the_docs_section_shows_the_stored_numbers():
    """docs/validation.md section 11 holds exactly the tables built from mixtures.json, a
    full-size run, with its sizes and its peak and fade."""
    data = json.loads(JSON.read_text())
    assert data["scale"] == "full"
    section = _section(DOCS / "validation.md", SECTION)
    for line in doc_tables(data):
        if line:
            assert line in section, line
    for part in ("constant", "viscoelastic", "edmd"):
        n, members = data["sizes"][part]
        assert f"{members} members × N = {n:,}".replace(",", " ") in section, part
    v = data["viscoelastic"]
    assert f"{v['fade']:.4f} ± {v['fade_stderr']:.4f}" in section
    p = v["peak"]
    assert f"{p['ratio']:.4f} ± {p['stderr']:.4f}" in section
