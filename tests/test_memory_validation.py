"""Memory effects in DSMC against the kinetic theory (validation tier: small in CI, GG_FULL=1
for the full size of ``docs/validation.md`` section 10), and that section's tables against
``docs/validation/memory.json`` (always).

The Mpemba crossing's error is the bootstrap standard deviation over the runs of each gas
(:func:`granulargas.analysis.memory_dsmc.mpemba_crossing`); the Kovacs hump's is the standard
error across the runs of its mean over a window around the theory's hump time
(:func:`granulargas.analysis.memory_dsmc.kovacs_hump`). The tolerances are the Student-t
quantile of the runs per gas, Bonferroni-corrected over the comparisons of a test
(:func:`granulargas.analysis.common.z_limit`)."""

import json
from pathlib import Path

import numpy as np
import pytest
from tests_support import FULL, z_limit

from granulargas.analysis import memory_validation as mv
from granulargas.report.tables import markdown

SCALE = "full" if FULL else "small"
DOCS = Path(__file__).resolve().parent.parent / "docs"
JSON = DOCS / "validation" / "memory.json"
SECTION = "## 10. Memory effects: the Mpemba crossing and the Kovacs hump, theory against DSMC"
DRIVEN_SECTION = "## Memory effects in DSMC"


@pytest.fixture(scope="module")
def runs():
    return mv.validation(SCALE, threads=1)


def _runs(runs, part):
    return runs.sizes[part][1]


@pytest.mark.validation
def test_the_constant_epsilon_mpemba_crossing_against_the_theory(runs):
    """ε = 0.3, the report's protocol: every bootstrap resample crosses, and the crossing
    agrees with the theory of both orders within the statistics (at the small size the two
    orders, 0.03 τ_c(0) apart, are within one error)."""
    m = runs.mpemba
    assert m.crossed_fraction >= 0.95
    z = z_limit(_runs(runs, "mpemba"), 2)
    for order in (2, 3):
        assert abs(m.z(order)) <= z, (order, m.t_dsmc, m.t_theory(order), m.z(order))


@pytest.mark.validation
def test_the_viscoelastic_and_effective_crossings_against_the_theory(runs):
    """δ = 0.1 at ξ0² = 0.1 and 1, and the constant ε equal to its ε_eff at T_st: each of the
    four DSMC crossings agrees with the theory (orders 2 and 3, which differ here by less
    than 0.3 % of the time) within the statistics."""
    pairs = list(runs.viscoelastic.values())
    z = z_limit(_runs(runs, "viscoelastic"), 2 * 2 * len(pairs))
    for p in pairs:
        for name in ("viscoelastic", "effective"):
            m = getattr(p, name)
            assert m.crossed_fraction >= 0.95, (p.strength, name)
            for order in (2, 3):
                assert abs(m.z(order)) <= z, (p.strength, name, order, m.t_dsmc, m.z(order))


@pytest.mark.validation
def test_the_gap_between_the_crossings_is_the_theory_s(runs):
    """t_cross(ε_eff) − t_cross(viscoelastic) in DSMC against the theory's (order 2 and 3)
    within its error; the theory's gap is positive, 26–30 % of the ε_eff crossing."""
    pairs = list(runs.viscoelastic.values())
    z = z_limit(_runs(runs, "viscoelastic"), 2 * len(pairs))
    for p in pairs:
        for order in (2, 3):
            gap = p.difference_theory(order)
            assert 0.25 < gap / p.effective.t_theory(order) < 0.31, (p.strength, order)
            assert abs(p.z_difference(order)) <= z, (p.strength, order, p.difference, gap)


@pytest.mark.validation
@pytest.mark.skipif(not FULL, reason="needs the full size to resolve the gap from zero")
def test_the_viscoelastic_gas_crosses_earlier_than_its_effective_constant_epsilon(runs):
    """The theory's prediction, in DSMC: at both strengths the viscoelastic gas crosses
    earlier than the constant ε_eff gas, the gap resolved from zero."""
    pairs = list(runs.viscoelastic.values())
    z = z_limit(_runs(runs, "viscoelastic"), len(pairs))
    for p in pairs:
        assert p.z_earlier > z, (p.strength, p.difference, p.difference_stderr)


@pytest.mark.validation
def test_the_kovacs_hump_against_the_theory(runs):
    """ε = 0.3, the report's protocol: the theory's hump is anomalous (T first falls); the
    DSMC's window mean agrees with it within the statistics; the switch to the second drive
    is placed to within the hump's error (the secant search's last residual of ⟨u/u_st2⟩)."""
    k = runs.kovacs
    assert k.theory.kind == "anomalous"
    assert k.window_theory < 0.0
    assert abs(k.z) <= z_limit(_runs(runs, "kovacs"), 1), (k.window_dsmc, k.window_stderr)
    assert abs(k.dataset.attrs["residual"]) < k.window_stderr


@pytest.mark.validation
@pytest.mark.skipif(not FULL, reason="needs the full ensemble to resolve the hump")
def test_the_kovacs_hump_is_resolved_and_anomalous(runs):
    """At full size the DSMC hump is below zero by more than the statistics allow by
    chance: the anomalous Kovacs hump of a constant ε = 0.3 is measured, not only bounded."""
    k = runs.kovacs
    assert k.resolved < -z_limit(_runs(runs, "kovacs"), 1), (k.window_dsmc, k.window_stderr)


def test_the_protocols_are_the_report_s():
    """The constant-ε protocols are those of the report's ``driven`` part."""
    from granulargas.analysis.scales import DRIVEN
    from granulargas.report import driven

    assert all(s["epsilon"] == mv.EPSILON for s in DRIVEN.values())
    assert (mv.HOT, mv.COLD, mv.U_STEADY) == (driven.HOT, driven.COLD, driven.U_STEADY)
    np.testing.assert_array_equal(mv.MPEMBA_TIMES, np.linspace(0.0, driven.T_MPEMBA, 49))
    np.testing.assert_array_equal(mv.KOVACS_TIMES, driven.KOVACS_TIMES)
    ours, theirs = mv.constant_drives(), driven.drives(mv.EPSILON)
    assert ours.keys() == theirs.keys()
    for key, d in ours.items():
        assert (d and d.to_dict()) == (theirs[key] and theirs[key].to_dict()), key


# ---------------------------------------------------------------------------------------------
# the section of docs/validation.md (and the DSMC part of docs/driven.md) against memory.json
# ---------------------------------------------------------------------------------------------


def _s(x: float, fmt: str) -> str:
    return format(x, fmt).replace("-", "−")


def _pm(value: float, err: float, digits: int = 3) -> str:
    return f"{_s(value, f'.{digits}f')} ± {err:.{digits}f}"


def _pct(part: float, whole: float) -> str:
    return f"{100 * part / whole:.0f} %"


def doc_tables(data: dict) -> list[str]:
    """The tables of the section, from the JSON: the constant-ε crossing, the viscoelastic and
    ε_eff crossings, their gap, and the Kovacs hump."""
    m = data["mpemba"]
    rows = [["DSMC", _pm(m["t_dsmc"], m["t_dsmc_stderr"]), "—", f"{m['crossed_fraction']:.2f}"]]
    rows += [[f"theory, order {k}", f"{t['t']:.3f}", _s(t["z"], "+.1f"), "—"]
             for k, t in m["theory"].items()]  # fmt: skip
    lines = markdown(["", "crossing time / τ_c(0)", "z", "bootstrap crossing fraction"], rows,
                     blank=True)  # fmt: skip
    rows = []
    for xi, p in data["viscoelastic"].items():
        for name, label, u in (("viscoelastic", "δ = 0.1", p["u_steady"]),
                               ("effective", f"ε = {p['epsilon_effective']:.4f}",
                                p["u_steady_effective"])):  # fmt: skip
            r = p[name]
            th = r["theory"]
            rows.append([xi, label, f"{u:.4f}", _pm(r["t_dsmc"], r["t_dsmc_stderr"]),
                         f"{th['2']['t']:.3f}", _s(th["2"]["z"], "+.1f"),
                         f"{th['3']['t']:.3f}", _s(th["3"]["z"], "+.1f")])  # fmt: skip
    head = ["ξ0²", "gas", "T_st/T0", "DSMC crossing", "order 2", "z", "order 3", "z"]
    lines += markdown(head, rows, blank=True)
    rows = []
    for xi, p in data["viscoelastic"].items():
        th = p["difference_theory"]
        eff = p["effective"]
        rows.append([xi, _pm(p["difference"], p["difference_stderr"]),
                     _s(p["z_earlier"], "+.1f"),
                     _pct(p["difference"], eff["t_dsmc"]),
                     f"{th['2']['value']:.3f}", _s(th["2"]["z"], "+.1f"),
                     _pct(th["2"]["value"], eff["theory"]["2"]["t"])])  # fmt: skip
    head = ["ξ0²", "DSMC gap", "z from 0", "DSMC gap / t(ε_eff)", "theory gap (order 2)",
            "z", "theory gap / t(ε_eff)"]  # fmt: skip
    lines += markdown(head, rows, blank=True)
    k = data["kovacs"]
    rows = [
        ["t_w / τ_c(0)", f"{k['t_wait_dsmc']:.4f}", f"{k['t_wait_theory']:.4f}", "—"],
        [f"hump mean over [{k['window'][0]:.2f}, {k['window'][1]:.2f}] τ_c(0)",
         f"{_s(k['window_dsmc'], '+.2e')} ± {_s(k['window_stderr'], '.1e')}",
         _s(k["window_theory"], "+.2e"), _s(k["z"], "+.1f")],
        ["hump extremum", f"{_s(k['peak_dsmc'], '+.2e')} ± {_s(k['peak_stderr'], '.1e')} at "
         f"{k['peak_time']:.2f}", f"{_s(k['height_theory'], '+.2e')} at {k['time_theory']:.2f}",
         "—"],
    ]  # fmt: skip
    lines += markdown(["", "DSMC", "theory (order 2)", "z"], rows)
    return lines


def _section(path: Path, title: str) -> str:
    text = path.read_text()
    start = text.index(title)
    end = text.find("\n## ", start + len(title))
    return text[start : None if end < 0 else end]


def test_the_docs_section_shows_the_stored_numbers():
    """docs/validation.md section 10 holds exactly the tables built from memory.json, a
    full-size run, with its sizes; docs/driven.md's DSMC part quotes its gaps and hump."""
    data = json.loads(JSON.read_text())
    assert data["scale"] == "full"
    section = _section(DOCS / "validation.md", SECTION)
    for line in doc_tables(data):
        if line:
            assert line in section, line
    for part in ("mpemba", "viscoelastic", "kovacs"):
        n, ens = data["sizes"][part]
        assert f"{ens} runs × N = {n:,}".replace(",", " ") in section, part
    driven = _section(DOCS / "driven.md", DRIVEN_SECTION)
    k = data["kovacs"]
    quotes = [f"{_s(k['window_dsmc'], '+.2e')} ± {_s(k['window_stderr'], '.1e')}"]
    quotes += [_pm(p["difference"], p["difference_stderr"])
               for p in data["viscoelastic"].values()]  # fmt: skip
    for q in quotes:
        assert q in driven, q
