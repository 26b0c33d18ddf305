"""Driven gases in DSMC against the kinetic theory's steady states, and EDMD at φ = 0.05 against
DSMC (validation tier: small in CI, GG_FULL=1 for the full size of ``docs/validation.md``
"Driven gases: steady states"), and that section's tables against
``docs/validation/driven.json`` and ``docs/validation/driven_edmd.json`` (always).

Every measured number is per member the mean over the steady snapshots, then the mean and
standard error across the members (:mod:`granulargas.analysis.driven`). The tolerances are the
Student-t quantile of the ensemble, Bonferroni-corrected over the comparisons of a test
(:func:`granulargas.analysis.common.z_limit`), plus, for a truncated theory, the first-order
shift by the next Sonine coefficient as measured (:meth:`SteadyRun.check`)."""

import json
import math
from pathlib import Path

import pytest
from tests_support import FULL, z_limit

from granulargas.analysis import driven
from granulargas.report.tables import markdown

SCALE = "full" if FULL else "small"
DOCS = Path(__file__).resolve().parent.parent / "docs"
JSON = DOCS / "validation" / "driven.json"
SECTION = "## 9. Driven gases: steady states"


@pytest.fixture(scope="module")
def runs():
    return driven.validation(SCALE)


def _all(runs):
    return [*runs.white_noise, *runs.viscoelastic]


@pytest.mark.validation
def test_order_three_gives_the_white_noise_steady_state(runs):
    """Constant ε = 0.9, 0.7, 0.5: u_st, a2 and a3 against the Sonine approximation of order 3
    (linear and quadratic), within the statistics plus the shift by the measured a4."""
    z = z_limit(runs.sizes["ensemble"], 3 * 2 * len(runs.white_noise))
    for r in runs.white_noise:
        for key in ("3 linear", "3 quadratic"):
            for name in ("u", "a2", "a3"):
                c = r.check(key, name, z)
                assert c["within"], (r.epsilon, key, name, c)


@pytest.mark.validation
def test_van_noije_ernst_within_its_truncation(runs):
    """Order 2 linear (van Noije & Ernst's a2, equal to theirs to rounding) and quadratic:
    within the statistics plus the shift S2 a3 by the measured a3 at every ε."""
    z = z_limit(runs.sizes["ensemble"], 2 * 2 * len(runs.white_noise))
    for r in runs.white_noise:
        vne = 16 * (1 - r.epsilon) * (1 - 2 * r.epsilon**2)
        vne /= 241 - 177 * r.epsilon + 30 * r.epsilon**2 * (1 - r.epsilon)
        assert r.theory["2 linear"].a2 == pytest.approx(vne, rel=1e-9, abs=1e-12)
        for key in ("2 linear", "2 quadratic"):
            for name in ("u", "a2"):
                c = r.check(key, name, z)
                assert c["within"], (r.epsilon, key, name, c)


@pytest.mark.validation
@pytest.mark.skipif(not FULL, reason="needs the full size to tell the orders apart")
def test_where_the_first_sonine_approximation_leaves_the_statistics(runs):
    """At full size the statistics alone (no truncation allowance) reject order 2 (van Noije
    & Ernst) at ε = 0.7 and 0.5 (measured −7.0σ, −8.5σ; −5.4σ at 0.9, at the edge), while
    order 3's a2 holds at all three (|z| <= 2.6); at ε = 0.5 the measured a4 is more than half
    of a3, so the coefficients no longer decrease and a3 is off order 3's by 9σ (within
    only its truncation allowance): there the expansion begins to fail."""
    z = z_limit(runs.sizes["ensemble"], 3)
    wn = runs.white_noise
    for eps in (0.7, 0.5):
        r = wn.at(epsilon=eps)
        assert abs(r.a2.z(r.theory["2 linear"].a2)) > z, eps
    for r in wn:
        assert abs(r.a2.z(r.theory["3 quadratic"].a2)) <= z, r.epsilon
    r = wn.at(epsilon=0.5)
    assert abs(r.a4.value) > abs(r.a3.value) / 2
    assert abs(r.a3.z(r.theory["3 quadratic"].a3)) > z


@pytest.mark.validation
def test_the_steady_temperature_holds_the_energy_balance(runs):
    """Every run: the collisions' measured cooling rate (the energy the core counts as lost,
    per unit time) equals the drive's mean heating ξ0² and the kinetic theory's cooling ζu at
    the measured u, a2, a3, a4; u_st equals the u of that balance (ratios per member, then
    across members)."""
    z = z_limit(runs.sizes["ensemble"], 3 * len(_all(runs)))
    for r in _all(runs):
        for name, c in r.energy_check(z).items():
            assert c["within"], (r.epsilon, r.strength, name, c)
        # what the balance is about: the drive's heating is the measured cooling to a few 1e-3
        assert abs(r.cooling.value / r.heating.value - 1) < 0.01


@pytest.mark.validation
def test_viscoelastic_steady_states_at_three_strengths(runs):
    """δ = 0.1 under white noise of ξ0² = 0.01, 0.1, 1: u_st, a2 (and a3 at order 3) against
    kinetics.steady_state of orders 2 and 3, within the statistics plus the truncation shift;
    T_st grows as ξ0^{4/3} only roughly, since the effective ε falls as the gas gets hotter."""
    ve = runs.viscoelastic
    z = z_limit(runs.sizes["ensemble"], 7 * len(ve))
    for r in ve:
        for key in ("2 linear", "3 quadratic"):
            for name in ("u", "a2", "a3") if key.startswith("3") else ("u", "a2"):
                c = r.check(key, name, z)
                assert c["within"], (r.strength, key, name, c)
    eff = [r.theory["3 quadratic"].epsilon_effective for r in ve]
    assert eff[0] > eff[1] > eff[2]
    us = [r.u.value for r in ve]
    assert us[0] < us[1] < us[2]


@pytest.mark.validation
@pytest.mark.skipif(not FULL, reason="the step study runs at full size only")
def test_the_dsmc_step_error_of_the_driven_cooling(runs):
    """ε = 0.5: the measured cooling against the theory's at the measured state is within the
    statistics from 1 collision per particle per step down (the stored run, made before the
    drive's step bound was tightened, had +0.18 % (12.5σ) at the default 4: docs/validation.md
    section 9)."""
    z = z_limit(runs.sizes["ensemble"], 2)
    for r in (runs.steps.at(collisions_per_step=1.0), runs.white_noise.at(epsilon=0.5)):
        assert r.energy_check(z)["cooling_over_theory"]["within"], r.collisions_per_step


# ---------------------------------------------------------------------------------------------
# the section of docs/validation.md against docs/validation/driven.json
# ---------------------------------------------------------------------------------------------


def _pm(m: dict, digits: int) -> str:
    return f"{m['value']:+.{digits}f} ± {m['stderr']:.{digits}f}".replace("-", "−")


def _fz(x: float) -> str:
    return f"{x:+.1f}".replace("-", "−")


def doc_tables(data: dict) -> list[str]:
    """The tables of the section, from the JSON: steady u, a2, a3 against orders 2 and 3, the
    energy balance, and the step study."""
    rows = []
    for group, label in (("white_noise", "ε = {}"), ("viscoelastic", "δ = 0.1, ξ0² = {}")):
        for k, r in data[group].items():
            name = label.format(k)
            ch = r["checks"]
            for q, digits in (("u", 5), ("a2", 5), ("a3", 5)):
                cells = [name, q, _pm(r[q], digits)]
                for key in ("2 linear", "3 linear", "3 quadratic"):
                    c = ch[key].get(q)
                    if c is None:
                        cells += ["", ""]
                    else:
                        p = f"{c['predicted']:+.{digits}f}".replace("-", "−")
                        cells += [p, _fz(c["z"])]
                cells.append(_pm(r["a4"], 5) if q == "a2" else "")
                rows.append(cells)
    head = ["run", "", "DSMC", "order 2 lin.", "z", "order 3 lin.", "z", "order 3 quad.", "z",
            "a4 (DSMC)"]  # fmt: skip
    lines = markdown(head, rows, blank=True)
    rows = []
    for group, label in (("white_noise", "ε = {}"), ("viscoelastic", "δ = 0.1, ξ0² = {}")):
        for k, r in data[group].items():
            e = r["energy_checks"]
            rows.append(
                [label.format(k), f"{r['heating']['value']:.6f}", _pm(r["cooling"], 6)]
                + [f"{e[n]['difference']:+.5f} ({_fz(e[n]['z'])})".replace("-", "−")
                   for n in ("cooling_over_heating", "cooling_over_theory", "u_over_balance")]
            )  # fmt: skip
    head = ["run", "heating ξ0²", "cooling (DSMC)", "cooling/heating − 1 (z)",
            "cooling/theory − 1 (z)", "u_st/u_balance − 1 (z)"]  # fmt: skip
    lines += markdown(head, rows, blank=True)
    if data["steps"]:
        steps = dict(data["steps"])
        steps[f"{data['collisions_per_step']:g}"] = data["white_noise"]["0.5"]
        rows = []
        for k in sorted(steps, key=float, reverse=True):
            r = steps[k]
            e = r["energy_checks"]["cooling_over_theory"]
            rows.append([k, _pm(r["u"], 5), _pm(r["a2"], 5),
                         f"{e['difference']:+.5f} ({_fz(e['z'])})".replace("-", "−")])  # fmt: skip
        lines += markdown(["collisions per step", "u_st", "a2", "cooling/theory − 1 (z)"], rows)
    return lines


def test_the_docs_section_shows_the_stored_numbers():
    """docs/validation.md section 9 holds exactly the tables built from driven.json (the
    measured numbers of its full-size run), which is a full-size run."""
    data = json.loads(JSON.read_text())
    assert data["scale"] == "full"
    text = (DOCS / "validation.md").read_text()
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    section = text[start : None if end < 0 else end]
    for line in doc_tables(data):
        if line:
            assert line in section, line
    n = data["sizes"]["n"]
    assert f"N = {n:,}".replace(",", " ") in section


# ---------------------------------------------------------------------------------------------
# EDMD against DSMC (docs/validation.md 9.1, docs/validation/driven_edmd.json)
# ---------------------------------------------------------------------------------------------

EDMD_JSON = DOCS / "validation" / "driven_edmd.json"
EDMD_SECTION = "### 9.1 EDMD against DSMC at φ = 0.05"


@pytest.fixture(scope="module")
def edmd_runs():
    return driven.edmd_against_dsmc(SCALE)


def _bound(case) -> float:
    """φ (1 − ε²), ε the effective ε of the case's steady state (order 3): the order of what
    velocity correlations can change in a steady state (test below)."""
    eps = case.edmd.theory["3 quadratic"].epsilon_effective
    return case.edmd.packing_fraction * (1.0 - eps * eps)


@pytest.mark.validation
def test_edmd_is_heated_by_exactly_the_drives_noise(edmd_runs):
    """EDMD's kicks restore the variance of the noise, so the heating is ξ0² per τ_c(0)
    exactly: the collisions' measured cooling rate (the core's energy_lost over the window)
    equals it within the statistics in every case, and the DSMC of the same sizes holds the
    order-3 theory's u and a2 (within the statistics plus the truncation shift): the
    reference of the comparison below is the kinetic theory's steady state."""
    cases = list(edmd_runs.cases)
    z = z_limit(edmd_runs.sizes["ensemble"], 3 * len(cases))
    for c in cases:
        assert c.edmd.energy_check(z)["cooling_over_heating"]["within"], c.label
        for name in ("u", "a2"):
            assert c.dsmc.check("3 quadratic", name, z)["within"], (c.label, name)


@pytest.mark.validation
def test_edmd_departs_from_molecular_chaos_within_the_order_of_its_correlations(edmd_runs):
    """EDMD is not molecular chaos. On EDMD's time axis (τ_c(0) with Carnahan–Starling's
    g2(σ)) the Enskog theory's steady u and a2 are DSMC's, so what EDMD differs by is the
    velocity correlations that the drive builds up: the noise heats every mode alike, but
    the collisions conserve momentum, so the correlated (collective) motion of neighbours is
    damped by viscosity only, while the relative motion loses (1 − ε²) of its energy in every
    collision. Those correlations vanish at ε = 1 (the stationary state is then an
    equilibrium, without velocity correlations) and as φ → 0 at fixed τ_c(0) (where molecular
    chaos is exact), so their effect on u/u_DSMC and on a2 is of order φ (1 − ε²). Asserted:
    EDMD − DSMC in u (relative) and in a2 is not below zero beyond the statistics and not
    above φ (1 − ε_eff²) beyond them. Measured at full size (docs/validation.md 9.1): u +0.42 %
    (7.9σ), +1.29 % (32σ), +0.33 % (5.7σ) at ε = 0.9, 0.7, δ = 0.1 (φ = 0.05) and +0.46 %
    (11σ) at ε = 0.7, φ = 0.02, about 0.5 φ (1 − ε²) for constant ε; a2 +0.0008 to +0.0030.
    At full size also: EDMD is hotter than DSMC beyond the statistics in every case, and the
    excess at ε = 0.7 falls with φ."""
    cases = list(edmd_runs.cases)
    z = z_limit(edmd_runs.sizes["ensemble"], 2 * len(cases))
    for c in cases:
        for name in ("u", "a2"):
            d = c.difference(name)
            assert -z * d["stderr"] <= d["difference"] <= _bound(c) + z * d["stderr"], (
                c.label, name, d, _bound(c))  # fmt: skip
    if FULL:
        for c in cases:
            assert c.difference("u")["z"] > z, c.label
        hi = edmd_runs.cases.at(label="ε = 0.7").difference("u")
        lo = edmd_runs.cases.at(label="ε = 0.7, φ = 0.02").difference("u")
        gap = hi["difference"] - lo["difference"]
        assert gap > z * math.hypot(hi["stderr"], lo["stderr"]), (hi, lo)


def _dz(d: dict, digits: int, scale: float = 1.0) -> str:
    return f"{d['difference'] * scale:+.{digits}f} ({_fz(d['z'])})".replace("-", "−")


def edmd_doc_tables(data: dict) -> list[str]:
    """The tables of section 9.1, from driven_edmd.json: steady u and a2 of EDMD, DSMC and
    order 3 (quadratic) with the differences; then the collision frequency, EDMD's energy
    balance and its flow energy."""
    rows = []
    for label, c in data["cases"].items():
        e, d, dd = c["edmd"], c["dsmc"], c["edmd_minus_dsmc"]
        th = e["theory"]["3 quadratic"]
        rows.append([label, _pm(e["u"], 5), _pm(d["u"], 5), f"{th['u']:.5f}",
                     _dz(dd["u"], 3, 100.0), _pm(e["a2"], 5), _pm(d["a2"], 5),
                     f"{th['a2']:+.5f}".replace("-", "−"), _dz(dd["a2"], 5)])  # fmt: skip
    head = ["case", "u EDMD", "u DSMC", "u order 3", "EDMD/DSMC − 1, % (z)", "a2 EDMD",
            "a2 DSMC", "a2 order 3", "EDMD − DSMC (z)"]  # fmt: skip
    lines = markdown(head, rows, blank=True)
    rows = []
    for label, c in data["cases"].items():
        e, dd = c["edmd"], c["edmd_minus_dsmc"]
        ec = e["energy_checks"]
        flow = zip(e["cell_edges"], e["flow_energy_excess"], strict=True)
        flow = "; ".join(f"{edge:.1f}σ: {_pm(m, 5)}" for edge, m in flow)
        rows.append([label, _dz(dd["collision_frequency"], 3, 100.0),
                     _dz(ec["cooling_over_heating"], 3, 100.0),
                     _dz(ec["cooling_over_theory"], 3, 100.0), flow])  # fmt: skip
    head = ["case", "collision frequency EDMD/DSMC − 1, % (z)", "EDMD cooling/heating − 1, % (z)",
            "EDMD cooling/theory − 1, % (z)", "EDMD flow energy excess by cell edge"]  # fmt: skip
    lines += markdown(head, rows)
    return lines


def test_the_edmd_section_shows_the_stored_numbers():
    """docs/validation.md section 9.1 holds exactly the tables built from driven_edmd.json,
    which is a full-size run, and names its sizes."""
    data = json.loads(EDMD_JSON.read_text())
    assert data["scale"] == "full"
    text = (DOCS / "validation.md").read_text()
    start = text.index(EDMD_SECTION)
    end = text.find("\n## ", start)
    nxt = text.find("\n### ", start + len(EDMD_SECTION))
    ends = [x for x in (end, nxt) if x >= 0]
    section = text[start : min(ends) if ends else None]
    for line in edmd_doc_tables(data):
        if line:
            assert line in section, line
    n, ens = data["sizes"]["n"], data["sizes"]["ensemble"]
    assert f"N = {n:,}".replace(",", " ") + f" particles × {ens} runs" in section
