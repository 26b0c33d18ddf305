"""The report's text (issue 25, item 7), each check on small inputs made here (no simulation):
the indices ⊥ and ∥ as subscripts in prose and table headers, the errata's displayed series
with its exponents rendered, the density-slice figure with a panel for every slice of every
system, and the verdict on the viscoelastic/constant ratios: undecided where the runs are too
few to tell, with the runs that would decide. (The deep link into the rendered page is checked
in a real browser in ``tests/test_report.py``.)"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

from granulargas.analysis import clustering
from granulargas.analysis.common import Measured
from granulargas.report import clustering as study
from granulargas.report import render, reproduction, sim


def _html_body(markdown_text, tmp_path):
    return render.render_html(markdown_text, tmp_path).split("<body>", 1)[1]


def test_perp_and_parallel_indices_are_subscripts():
    got = render.math_html("<p>E_⊥(2π/L) and L_⊥(T0), L_∥ at T0; k_⊥² <code>L_⊥</code></p>")
    assert got == (
        "<p>E<sub>⊥</sub>(2π/L) and L<sub>⊥</sub>(T0), L<sub>∥</sub> at T0; k<sub>⊥</sub>² "
        "<code>L_⊥</code></p>"
    )


def test_clustering_table_headers_and_prose_render_the_indices(tmp_path):
    rows = [
        SimpleNamespace(packing_fraction=0.2, label=lab, L_shear=12.0, L_heat=30.0,
                        box_length=40.0, restabilisation=None)
        for lab in ("constant ε = 0.8", "viscoelastic")
    ]  # fmt: skip
    body = _html_body("\n".join(study.theory_table(rows)), tmp_path)
    heads = re.findall(r"<th>(.*?)</th>", body)
    assert "L<sub>⊥</sub> at T0 [σ]" in heads and "L<sub>∥</sub> at T0 [σ]" in heads
    assert "L/L<sub>⊥</sub>" in heads
    assert "k<sub>⊥</sub>" in body and "_⊥" not in body and "_∥" not in body


def test_the_errata_series_is_a_display_with_rendered_exponents(tmp_path):
    """docs/errata.md writes the force end's series as an indented block (to keep its two
    lines in columns); in the page it was a <pre><code> block that showed β^{5/2} as typed."""
    lines = reproduction.section_errata()
    body = _html_body("\n".join(lines), tmp_path)
    assert "^{" not in body and "_{" not in body, re.findall(r".{30}\^\{.{10}", body)
    displays = re.findall(r'<div class="display">(.*?)</div>', body, re.S)
    assert displays, "the errata's series is not shown as a display"
    series = next(d for d in displays if "ε<sub>force</sub> = 1" in d)
    assert "(4/15) β<sup>5/2</sup> + C3 β³" in series and "β<sup>7/2</sup>" in series
    assert "β<sup>9/2</sup> + O(β⁵)" in series
    # its second line still starts under the first's terms (the columns are kept)
    first, second = series.split("\n")[:2]
    assert second.startswith(" " * 10 + "+ (4/15)") and not first.startswith(" ")
    assert ".display{" in render.render_html("x", tmp_path) and "white-space:pre" in render._CSS


def test_an_indented_list_paragraph_is_not_taken_for_a_display():
    text = "intro\n\n* item\n\n    more of the item\n\ntext\n\n    x^{2}\n"
    got = reproduction._INDENTED.sub(reproduction._display, text)
    assert "    more of the item" in got and '<div class="display">x^{2}</div>' in got


def _sliced(label, collisions, end):
    """An analysed row whose member 0 took density slices at ``collisions`` (NaN: not
    reached) and whose run ended at 𝒩 = ``end``."""
    bins, box = 4, 20.0
    t = np.linspace(0.0, 10.0, 6)
    coll = np.linspace(0.0, end, 6)
    u = 1.0 / (1.0 + t) ** 2
    ds = xr.Dataset(
        {
            "density_slice": (("slice", "sx", "sy"), np.ones((len(collisions), bins, bins))),
            "collisions_per_particle_member": (("member", "t"), np.stack([coll, coll])),
            "u_member": (("member", "t"), np.stack([u, u])),
        },
        coords={
            "t": t,
            "slice_collisions": ("slice", collisions),
            "slice_tau_T": ("slice", [2.0 * c for c in collisions]),
        },
    )
    return SimpleNamespace(label=label, dataset=ds, box_length=box, until=("tau_T", 1e6))


def test_every_system_has_a_panel_for_every_slice():
    """The constant-ε run ends (𝒯 = 10⁶) before 𝒩 = 350, the viscoelastic one after: the
    constant-ε row had 3 panels and the viscoelastic row 4; now both have 4, the empty one
    saying where the run ended."""
    marks = (25.0, 60.0, 150.0, 350.0)
    rows = [
        _sliced("constant ε = 0.8", [25.3, 61.0, 152.0, math.nan], end=187.0),
        _sliced("viscoelastic", [25.1, 60.4, 150.2, 351.0], end=400.0),
    ]
    assert [len(p) for p in clustering.slice_panels(rows)] == [4, 4]  # was [3, 4]
    assert "slice 4" in clustering.slice_panels(rows)[0][3][0]
    panels = clustering.slice_panels(rows, marks)
    assert [len(p) for p in panels] == [4, 4]
    title, data, _, reason = panels[0][3]
    assert data is None and "constant ε = 0.8" in title and "= 350" in title
    # where member 0's run ended: 𝒩 = 187, 𝒯 = 1/u = (1 + 10)²
    assert "not reached" in reason and "= 187" in reason and "= 121" in reason
    assert all(p.density is not None for p in panels[1])
    fig = study.slices_figure(panels)
    ax = fig.axes[3]  # first row, last column
    assert ax.get_visible() and ax.axison
    assert any("not reached" in t.get_text() for t in ax.texts)
    assert "350" in ax.get_title()
    import matplotlib.pyplot as plt

    plt.close(fig)
    # the caption names the system whose panel is empty and where it ends
    sentence = study._unreached(rows, panels)
    assert "constant ε = 0.8 (run to the time of 𝒯 = 10⁶ of the homogeneous gas) ended" in sentence
    assert study._unreached(rows[1:], panels[1:]) == ""
    # a slice that no system reached (𝒩 = 350 at the small scale, where the viscoelastic
    # runs end at 𝒩 = 200) is no column: both rows have the same three
    short = [rows[0], _sliced("viscoelastic", [25.1, 60.4, 150.2, math.nan], end=200.0)]
    panels = clustering.slice_panels(short, marks)
    assert [len(p) for p in panels] == [3, 3]
    assert all(q.density is not None for p in panels for q in p)
    assert study._unreached(short, panels) == ""


def test_undecided_size_gives_the_runs_that_would_decide():
    """z = +3.8 from 3 runs against a bound of 19.2 (Student's t, 2 degrees of freedom) is no
    evidence of "no difference": the size cannot decide. 7 runs per system would, were the
    difference and the scatter as measured (z·√(k/3) against the bound of k runs)."""
    text = study.difference(3.8, 3)
    assert "no significant difference" not in text
    assert text.startswith("undecided at 3 runs") and "bound 19.2" in text
    k = study.runs_to_decide(3.8, 3)
    assert k == 7 and f"about {k} runs per system" in text
    # the rule: the fewest k with |z| √(k/runs) beyond the bound of k runs
    assert 3.8 * math.sqrt(k / 3) > sim.agreement_bound(k)
    assert all(3.8 * math.sqrt(j / 3) <= sim.agreement_bound(j) for j in range(3, k))
    assert study.difference(25.0, 3).startswith("later (retarded): z = +25.0")
    assert study.difference(-5.0, 8).startswith("earlier: z = -5.0")
    assert study.runs_to_decide(0.0, 3) is None and "more than" in study.difference(0.0, 3)
    assert study.difference(math.nan, 3).startswith("undecided")


def _crossover(value, stderr, runs):
    m = Measured(value, stderr, runs)
    return clustering.Crossover(
        variable="e_transverse", factor=10.0, relative=False, t=m, collisions=m, tau_T=m,
        crossed=runs, members=runs, per_member={}, ln_tau_T=Measured(math.log(value), 0.1, runs),
    )  # fmt: skip


def _study_row(eps, label, onset):
    m = Measured(3.0, 0.5, 3)
    transient = clustering.Transient(
        variable="density_variance_grid", fraction=0.5, peak=m, t_peak=m, t_end=m,
        collisions_end=m, tau_T_end=m, fell=1, members=3, formed=3, level=2.0,
    )  # fmt: skip
    ds = xr.Dataset({"largest_cluster_fraction": ("t", [0.01, 0.2])})
    return SimpleNamespace(epsilon=eps, label=label, shear=onset, density=onset,
                           transient=transient, dataset=ds, index=0,
                           viscoelastic=label.startswith("viscoelastic"))  # fmt: skip


def test_verdict_lines_say_the_small_size_cannot_decide():
    rows = [
        _study_row(0.8, "constant ε = 0.8", _crossover(40.0, 0.2, 3)),
        _study_row(0.8, "viscoelastic", _crossover(43.0, 0.2, 3)),
    ]
    lines = study.verdict_lines(rows)
    text = "\n".join(lines)
    assert "no significant difference" not in text
    assert "undecided at 3 runs" in text and "runs per system would decide it" in text
    rule = next(line for line in lines if line.startswith("The rule"))
    assert f"{sim.agreement_bound(3):.1f} for 3 runs" in rule and "√(k/runs)" in rule


@pytest.mark.parametrize("runs", [3, 8])
def test_the_bound_is_students_t_at_the_3_sigma_probability(runs):
    from scipy import stats

    p = math.erfc(3.0 / math.sqrt(2.0))
    assert sim.agreement_bound(runs) == pytest.approx(stats.t.isf(p / 2, runs - 1))
