"""The how-to pages run: every ```python block of README.md and docs/*.md is executed (the
blocks of one page in order, in one namespace, in a scratch folder), and every ```toml block
of a sweep page is a valid sweep config."""

from __future__ import annotations

import itertools
import re
import shutil
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```$", text, re.S | re.M)


WITH_PYTHON = [p for p in PAGES if _blocks(p.read_text(), "python")]


def test_the_how_to_pages_have_code():
    names = {p.name for p in WITH_PYTHON}
    for page in ("README.md", "restitution.md", "kinetics.md", "dsmc.md", "edmd.md",
                 "reproduce.md", "sweep.md"):  # fmt: skip
        assert page in names, page


@pytest.mark.parametrize("page", WITH_PYTHON, ids=lambda p: p.name)
@pytest.mark.slow
def test_python_blocks_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {"__name__": "__docs__"}
    for k, code in enumerate(_blocks(page.read_text(), "python")):
        # dont_inherit: the page's code without this file's ``from __future__ import annotations``
        # (a dataclass defined on a page would otherwise see string annotations of no module)
        block = compile(code, f"{page.name} (python block {k + 1})", "exec", dont_inherit=True)
        exec(block, namespace)


@pytest.mark.parametrize(
    "page", [p for p in PAGES if _blocks(p.read_text(), "toml")], ids=lambda p: p.name
)
def test_toml_blocks_are_valid_sweep_configs(page):
    from granulargas import sweep

    for text in _blocks(page.read_text(), "toml"):
        cfg = sweep.validate(tomllib.loads(text))
        assert len(sweep.members(cfg)) >= 1


# ---------------------------------------------------------------------------------------------
# numbers in the prose: computed here, never copied
# ---------------------------------------------------------------------------------------------

DOCS = ROOT / "docs"
VALIDATION = DOCS / "validation"
STOP_WORDS = {"is", "are", "was", "were", "be", "the", "a", "an", "of", "to", "and", "or", "by",
              "with", "for", "in", "at", "as", "that", "which", "its", "their"}  # fmt: skip


def _flat(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def _section(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return text[i : text.index(end, i + len(start))]


def _num(s: str) -> float:
    return float(s.strip().replace("−", "-").replace("+", ""))


def _f(x: float, digits: int) -> str:
    """x as the docs print it: fixed digits, a sign (+ or the typographic minus)."""
    return f"{x:+.{digits}f}".replace("-", "−")


def _rows(text: str) -> list[list[str]]:
    """The body rows of the Markdown tables in ``text``, split into cells."""
    out = []
    for line in text.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            out.append([c.strip() for c in line.strip().strip("|").split("|")])
    return out


def _mean_se(x) -> tuple[float, float]:
    import numpy as np

    x = np.asarray(x, dtype=float)
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))


def _rerun_script():
    """docs/validation/eps09_rerun.py as a module (its :func:`plateau`)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("eps09_rerun", VALIDATION / "eps09_rerun.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rerun() -> dict:
    """docs/validation/eps09_rerun.json (written by docs/validation/eps09_rerun.py): per case
    the plateau of every run (``plateaus``: {a2, a3, a4}), and the pools of the section 2.2
    table (``new``: the four new seeds, ``all``: those and the table's seed)."""
    import json

    import numpy as np

    script = _rerun_script()
    cases = json.loads((VALIDATION / "eps09_rerun.json").read_text())["cases"]
    for c in cases:
        c["plateaus"] = {k: script.plateau(c, k) for k in ("a2", "a3", "a4")}
    same_size = [c for c in cases if c["times"] == 40 and c["n_particles"] == 500_000]
    pools = {
        "new": {
            k: np.concatenate([c["plateaus"][k] for c in same_size[1:]]) for k in "a2 a3 a4".split()
        },
        "all": {
            k: np.concatenate([c["plateaus"][k] for c in same_size]) for k in "a2 a3 a4".split()
        },
    }
    return {"cases": cases, "same_size": same_size, "plateau": script.plateau, **pools}


def _constant_eps_measured() -> dict:
    """ε → {a2, a3, a4: (value, stderr)}: validation/dsmc.json, with ε = 0.9 from the 40 runs of
    validation.md section 2.2."""
    import json

    table = json.loads((VALIDATION / "dsmc.json").read_text())
    out = {
        h["epsilon"]: {k: (h[k]["value"], h[k]["stderr"]) for k in ("a2", "a3", "a4")}
        for h in table["haff"]
    }
    pooled = _rerun()["all"]
    out[0.9] = {k: _mean_se(v) for k, v in pooled.items()}
    return out


def test_bold_leads_are_complete_sentences():
    """A bold lead-in "**…**:" is a whole phrase followed by its statement (validation.md 7.3
    had "**The clustering is**:")."""
    for page in sorted(DOCS.glob("*.md")):
        text = page.read_text()
        for m in re.finditer(r"\*\*([^*\n]+?)\*\*:", text):
            last = re.findall(r"[\w′]+", m.group(1))[-1].lower()
            assert last not in STOP_WORDS, f"{page.name}: truncated bold lead {m.group(0)[:60]!r}"
            statement = text[m.end() :].split("\n\n")[0]
            assert statement.strip(), f"{page.name}: nothing after {m.group(0)!r}"


def test_validation_section2_prose_agrees_with_its_table():
    """§2: the count of ε, the range of standard errors and the percentages the prose names are
    those of its table, and the table's differences are computed from its sources: (DSMC − first
    Sonine)/σ and (DSMC − first Sonine)/|first Sonine|."""
    from granulargas.theory import moments

    text = (DOCS / "validation.md").read_text()
    sec = _section(text, "## 2. Constant ε", "### 2.1")
    measured = _constant_eps_measured()
    rows = [r for r in _rows(sec) if r[0] not in ("ε",)]
    assert [float(r[0]) for r in rows] == sorted(measured, reverse=True)
    z_quoted, pct_quoted = {}, {}
    for r in rows:
        eps = float(r[0])
        a2, se = measured[eps]["a2"]
        first = float(moments.haff_a2(eps))
        assert r[1].split(" ᵃ")[0] == f"{_f(a2, 5)} ± {se:.5f}", r
        assert r[2] == _f(first, 5), r
        z = (a2 - first) / se
        m = re.fullmatch(r"([−+]?\d+)σ \((.+)\)", r[3])
        assert m, r[3]
        assert _num(m.group(1)) == round(z), (eps, r[3], z)
        z_quoted[eps] = abs(round(z))
        if m.group(2) == "sign differs":
            assert a2 * first < 0
        else:
            pct = 100.0 * (a2 - first) / abs(first)
            assert _num(m.group(2).rstrip(" %")) == round(pct), (eps, r[3], pct)
            pct_quoted[eps] = abs(round(pct))
        a3, se3 = measured[eps]["a3"]
        assert r[5].split(" ᵃ")[0] == f"{_f(a3, 5)} ± {se3:.5f}", r
    prose = _flat(sec[sec.index("* **a2 differs") :])
    words = {4: "four", 5: "five", 6: "six", 7: "seven"}
    assert f"at all {words[len(rows)]} ε" in prose
    lo, hi = min(z_quoted.values()), max(z_quoted.values())
    assert f"the difference is {lo}–{hi} standard errors" in prose
    named = {float(e): int(p) for p, e in re.findall(r"(\d+) % at ε = ([\d.]+)", prose)}
    assert named and all(pct_quoted[e] == p for e, p in named.items()), (named, pct_quoted)
    assert set(named) == set(pct_quoted)


def test_eps09_rerun_is_what_the_docs_quote():
    """Item of the audit of ε = 0.9: the rerun's table (validation.md 2.2), the ε = 0.9 rows of
    2 and 2.1, the σ distances from the theory's orders and errata N5 all come from
    validation/eps09_rerun.json and kinetics.scaling_state."""
    from granulargas.analysis.common import Measured, z_limit
    from granulargas.analysis.dsmc import sonine_check
    from granulargas.theory import kinetics, moments

    text = (DOCS / "validation.md").read_text()
    sec = _section(text, "### 2.2", "## 3.")
    rerun = _rerun()
    rows = [r for r in _rows(sec) if r[0] != "runs"]
    sources = [
        *[c["plateaus"] for c in rerun["same_size"]],
        rerun["new"],
        rerun["all"],
        *[c["plateaus"] for c in rerun["cases"][5:]],
    ]
    assert len(rows) == len(sources) == 9
    import numpy as np

    for r, src in zip(rows, sources, strict=True):
        for cell, k in zip(r[1:4], ("a2", "a3", "a4"), strict=True):
            v, s = _mean_se(src[k])
            assert cell == f"{_f(v, 6)} ± {s:.6f}", (r[0], k, cell, v, s)
        assert r[4] == f"{np.std(src['a2'], ddof=1):.6f}", r
    # the table's seed is the table's run, bit for bit
    import json

    table = json.loads((VALIDATION / "dsmc.json").read_text())
    h09 = next(h for h in table["haff"] if h["epsilon"] == 0.9)
    v, s = _mean_se(rerun["same_size"][0]["plateaus"]["a2"])
    assert (v, s) == pytest.approx((h09["a2"]["value"], h09["a2"]["stderr"]), rel=1e-12)
    assert f"a2 = {_f(v, 9)}…, as in `validation/dsmc.json`" in _flat(sec)

    a = {k: Measured(*_mean_se(x), runs=len(x)) for k, x in rerun["all"].items()}
    theory = {o: kinetics.scaling_state(0.9, o, False) for o in (2, 3, 4, 5)}
    flat = _flat(sec)
    orders = ", ".join(_f(theory[o].a[0], 6) for o in (2, 3, 4, 5))
    assert f"a2 = {orders} for K = 2, 3, 4, 5" in flat

    def z(name, order):
        return (a[name].value - theory[order].a[("a2", "a3").index(name)]) / a[name].stderr

    z_first = (a["a2"].value - float(moments.haff_a2(0.9))) / a["a2"].stderr
    zl = z_limit(len(rerun["all"]["a2"]), 12)
    within = [
        sonine_check(a[n], theory[3].a[k], theory[3].sensitivity[k], a["a4"], zl)
        for k, n in enumerate(("a2", "a3"))
    ]
    ratios = [abs(c["difference"]) / c["allowance"] for c in within]
    assert all(c["within"] for c in within)
    expected = (
        f"the first-Sonine difference is {abs(round(z_first))}σ "
        f"({abs(round(100 * (a['a2'].value / moments.haff_a2(0.9) - 1)))} % of the first-Sonine "
        f"value); order 3 is {abs(z('a2', 3)):.1f}σ off in a2 and {abs(z('a3', 3)):.1f}σ in a3 "
        f"(still within the allowance: {ratios[0]:.2f} and {ratios[1]:.2f} of it, z = {zl:.1f} "
        f"for 40 runs), order 4 {abs(z('a2', 4)):.1f}σ and {abs(z('a3', 4)):.1f}σ, order 5 "
        f"{abs(z('a2', 5)):.1f}σ and {abs(z('a3', 5)):.1f}σ."
    )
    assert expected in flat

    # the ε = 0.9 row of 2.1 and the prose after the table
    sec21 = _section(text, "### 2.1", "### 2.2")
    measured = _constant_eps_measured()
    z4 = {}
    for r in _rows(sec21):
        if r[0] == "ε":
            continue
        eps = float(r[0].split(" ")[0])
        m = measured[eps]
        th = {o: kinetics.scaling_state(eps, o, False) for o in (3, 4, 5)}
        for k, (cell, o3, o4) in enumerate((r[1:4], r[4:7])):
            v, s = m[("a2", "a3")[k]]
            assert cell == f"{_f(v, 5)} ± {s:.5f}", (eps, cell)
            for o, quoted in ((3, o3), (4, o4)):
                zz = (v - th[o].a[k]) / s
                shown = f"{zz:+.1f}σ" if abs(zz) < 9.95 else f"{zz:+.0f}σ"
                want = f"{th[o].a[k]:+.5f} ({shown})".replace("-", "−")
                assert quoted == want, (eps, o, quoted, want)
                if o == 4 and k == 0:
                    z4[eps] = abs(zz)
        v4, s4 = m["a4"]
        assert r[7] == f"{_f(v4, 5)} ± {s4:.5f}", (eps, r[7])
        assert r[8] == f"{th[4].a[2]:+.5f}".replace("-", "−")
        assert r[9] == f"{th[5].a[2]:+.5f}".replace("-", "−")
    kept = [z4[e] for e in z4 if e >= 0.6]
    prose = _flat(sec21)
    assert (
        f"order 4 moves a2 to within {min(kept):.1f}–{max(kept):.1f}σ (from "
        f"{abs(round(z_first))}σ at first order for ε = 0.9)" in prose
    )
    # errata N5
    errata = _flat((DOCS / "errata.md").read_text())
    assert (
        f"against {_f(a['a2'].value, 5)} ± {a['a2'].stderr:.5f}, {abs(round(z_first))}σ; 40 runs"
        in errata
    )


def test_chapman_enskog_four_terms_are_not_called_converged():
    """The elastic D/D_1 of 4 terms is quoted as the 4-term value, not as the limit."""
    from granulargas.theory import chapman_enskog as CE

    d = CE.convergence(None, max_terms=4)
    four = f"{d[2]:.5f}, {d[3]:.5f}"
    validation = _flat((DOCS / "validation.md").read_text())
    kinetics_md = _flat((DOCS / "kinetics.md").read_text())
    assert four in validation and four in kinetics_md
    assert "converged value" not in validation
    assert "→ 1.0189" not in kinetics_md


@pytest.mark.validation
def test_chapman_enskog_limit_is_what_terms_5_to_8_give(monkeypatch):
    """Terms 5–8 of the elastic Chapman–Enskog D/D_1 (the package's Galerkin system with its
    MAX_TERMS raised; about 80 s of exact kernels) are the docs' digits, and the limit they
    bracket (the last term, plus a geometric tail of the steps) is the quoted 1.01895."""
    import json

    from granulargas.theory import chapman_enskog as CE

    monkeypatch.setattr(CE, "MAX_TERMS", 8)
    d = [CE.diffusion(None, k) for k in range(4, 9)]
    quoted = ", ".join(f"{x:.7f}" for x in d[1:])
    for page in ("validation.md", "kinetics.md"):
        assert quoted in _flat((DOCS / page).read_text()), page
    steps = [b - a for a, b in itertools.pairwise(d)]
    assert all(s > 0 for s in steps) and all(b < a / 2 for a, b in itertools.pairwise(steps))
    q = steps[-1] / steps[-2]
    low, high = d[-1], d[-1] + steps[-1] * q / (1.0 - q)
    assert round(low, 5) == round(high, 5)
    limit = f"{low:.5f}"
    validation = _flat((DOCS / "validation.md").read_text())
    assert f"the limit is about {limit}" in validation
    assert f"the limit is about {limit}" in _flat((DOCS / "kinetics.md").read_text())
    sd = json.loads((VALIDATION / "dsmc.json").read_text())["self_diffusion_elastic"]
    z = (sd["D_over_D0"]["value"] - low) / sd["D_over_D0"]["stderr"]
    assert f"The simulation agrees with it ({z:.1f}σ" in validation


def test_universal_late_minimum_threshold():
    """kinetics.md: the δ from which the late a2 minimum of the order-3 full theory is the
    universal one is the one the solver gives (δ = 0.12 is short of it), with its numbers."""
    import numpy as np

    from granulargas.analysis import sonine
    from granulargas.theory import kinetics

    grid = np.geomspace(0.05, 1e7, 400)

    def minimum(delta):
        th = kinetics.solve(delta, grid, "full", order=3)
        return sonine.late_minimum(grid, th.a2, delta, th.u)

    text = _flat((DOCS / "kinetics.md").read_text())
    m = re.search(r"a2 = (−[\d.]+) at δ′ = ([\d.]+) \(order 3\), is reached by (?:every )?δ "
                  r"(?:≳|≥) ([\d.]+)", text)  # fmt: skip
    assert m, "the universal minimum's sentence"
    universal = minimum(0.3)
    digits = len(m.group(1).split(".")[1])
    assert m.group(1) == _f(universal["a2"], digits)
    assert m.group(2) == f"{universal['delta_prime']:.4f}"
    threshold = float(m.group(3))
    at, below = minimum(threshold), minimum(round(threshold - 0.02, 2))
    assert round(at["a2"], digits) == round(universal["a2"], digits), at
    assert round(below["a2"], digits) != round(universal["a2"], digits), below
    for value, dp, delta in re.findall(r"(−0\.0\d+) at δ′ = (0\.\d+) for δ = (0\.\d+)", text):
        got = minimum(float(delta))
        assert value == _f(got["a2"], len(value) - 3), (delta, value, got)
        assert dp == f"{got['delta_prime']:.4f}", (delta, dp, got)
    errata = _flat((DOCS / "errata.md").read_text())
    assert f"every δ ≳ {m.group(3)} is a2" in errata
    low = minimum(0.12)
    assert f"δ = 0.12 reaches only {_f(low['a2'], 6)} at δ′ = {low['delta_prime']:.4f}" in errata


def test_clustering_md_says_which_observable_is_retarded():
    """docs/clustering.md: no bold finding calls the clustering retarded next to one saying the
    onset is not; the delay it does quote (the count variance's peak) is computed from
    validation/clustering.json and .md."""
    import json

    from granulargas.analysis.common import Measured, ratio
    from granulargas.report import sim

    text = (DOCS / "clustering.md").read_text()
    findings = text[text.index("## Findings") :]
    leads = re.findall(r"^\* \*\*(.+?)\*\*", findings, re.M)
    affirm = [s for s in leads if re.search(r"\b(?:is|are) retarded", s)]
    deny = [s for s in leads if "not retarded" in s or "not their onset" in s]
    assert deny and not affirm, (affirm, deny)
    study = json.loads((VALIDATION / "clustering.json").read_text())["study"]
    by = {r["label"]: r for r in study}
    gen = (VALIDATION / "clustering.md").read_text()
    n_peak = {}
    for r in _rows(gen):
        if r[0] in by and re.fullmatch(r"\d+ of \d+", r[1]) and r[0] not in n_peak:
            n_peak[r[0]] = r[3]
    runs = {r["transient"]["members"] for r in study}
    assert len(runs) == 1
    bound = f"{sim.agreement_bound(runs.pop()):.1f}"  # the study's verdicts use this bound
    cells, zs, ns = [], [], []
    for eps in ("0.9", "0.8"):
        const = f"constant ε = {eps}"
        visco = next(
            k for k in by if k.startswith("viscoelastic") and by[k]["epsilon"] == float(eps)
        )
        t = [by[k]["transient"]["t_peak"] for k in (visco, const)]
        r = ratio(*(Measured(x["value"], x["stderr"]) for x in t))
        cells.append(f"{r.value:.1f} ± {r.stderr:.1f}")
        zs.append(f"{(r.value - 1) / r.stderr:.1f}")
        ns.append(f"𝒩 = {n_peak[visco]} against {n_peak[const]} (ε̄ = {eps})" if eps == "0.9"
                  else f"{n_peak[visco]} against {n_peak[const]} (ε̄ = {eps})")  # fmt: skip
    flat = _flat(findings)
    assert f"peaks later, at {ns[0]} and {ns[1]}" in flat
    assert f"{cells[0]} and {cells[1]} times later in t" in flat
    assert f"(z = {zs[0]} and {zs[1]} against {bound})" in flat


def test_eps09_diagnosis_is_what_the_runs_give():
    """The diagnosis of validation.md 2.2 (transient, statistics) from the runs of
    validation/eps09_rerun.json and the order-3 theory on the same times."""
    import numpy as np
    from scipy import stats

    from granulargas.theory import kinetics

    sec = _flat(_section((DOCS / "validation.md").read_text(), "### 2.2", "## 3."))
    rerun = _rerun()
    table, new = rerun["same_size"][0], rerun["same_size"][1:]
    wall = sum(c["wall_seconds"] for c in rerun["cases"]) / 60.0
    assert f"one thread, {wall:.1f} min in all" in sec
    # no start-up transient: the theory at the window's first snapshot, the later windows
    sol = kinetics.solve(t=np.asarray(table["t"]), model="constant", epsilon=0.9, order=3)
    first = int(np.argmax(sol.collisions_per_particle >= table["window"][0]))
    gap = abs(sol.a2[first] - sol.a2[-1])
    mantissa, exponent = f"{gap:.0e}".split("e")
    sup = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
    n_first = np.asarray(table["collisions_per_particle"])[0]
    n_first = n_first[n_first >= table["window"][0]][0]
    assert (
        f"within {mantissa}·10{str(int(exponent)).translate(sup)} of its plateau at "
        f"𝒩 = {n_first:.0f}, the window's first snapshot" in sec
    )
    later = [_mean_se(rerun["plateau"](table, "a2", (lo, None))) for lo in (30, 40)]
    assert (
        f"𝒩 ≥ 30 {_f(later[0][0], 6)} ± {later[0][1]:.6f}, 𝒩 ≥ 40 {_f(later[1][0], 6)} ± "
        f"{later[1][1]:.6f}" in sec
    )
    # statistics
    means = [_mean_se(c["plateaus"]["a2"]) for c in new]
    assert f"scatter by {np.std([m for m, _ in means], ddof=1):.6f} about their mean" in sec
    se = sorted(s for _, s in means)
    assert f"their standard errors ({se[0]:.6f}–{se[-1]:.6f})" in sec
    sd_new = float(np.std(rerun["new"]["a2"], ddof=1))
    se8 = sd_new / np.sqrt(8)
    assert (
        f"Their 32 runs scatter by {sd_new:.6f}, so the standard error of 8 runs is {se8:.6f}"
        in sec
    )
    sd2 = float(np.std(table["plateaus"]["a2"], ddof=1))
    p_var = stats.chi2.cdf(7 * sd2**2 / sd_new**2, 7)
    assert f"({sd2:.6f}, a variance ratio that 7 degrees of freedom give with probability " \
        f"{p_var:.2f})" in sec  # fmt: skip
    audit = _num(re.search(r"the audit's (−0\.\d+) ± ", sec).group(1))
    v2, s2 = _mean_se(table["plateaus"]["a2"])
    refs = (float(np.mean(rerun["new"]["a2"])), audit)
    z8 = sorted(abs(v2 - r) / se8 for r in refs)
    z_own = sorted(abs(v2 - r) / s2 for r in refs)
    p = sorted(2 * stats.norm.sf(z) for z in z8)
    six = sorted(100 * (1 - (1 - x) ** 6) for x in p)
    assert (
        f"is {z8[0]:.1f}–{z8[1]:.1f} standard errors of 8 runs low ({z_own[0]:.1f}–{z_own[1]:.1f}"
        f" of its own): p ≈ {p[0]:.2f}–{p[1]:.2f} for one ε, {six[0]:.0f}–{six[1]:.0f} % that one"
        " of six ε is that far off" in sec
    )
    many = rerun["cases"][5]
    assert many["times"] == 80
    n_many = np.asarray(many["collisions_per_particle"])[0]
    _, s_many = _mean_se(many["plateaus"]["a2"])
    assert (
        f"80 times instead of 40 ({int((n_many >= 20).sum())} snapshots in the window instead of "
        f"{int((np.asarray(table['collisions_per_particle'])[0] >= 20).sum())}) give no smaller "
        f"error ({s_many:.6f})" in sec
    )


def test_the_benchmarks_reference_stays_a_reference():
    """docs/benchmarks.md holds the method, the targets and one current table per engine (at
    most 250 lines); the history of what was tried goes to docs/benchmarks-log.md."""
    lines = (DOCS / "benchmarks.md").read_text().splitlines()
    assert len(lines) <= 250, len(lines)
    assert not [ln for ln in lines if re.search(r"\bissue \d+", ln)]


# ---------------------------------------------------------------------------------------------
# the package's text is for its users: what a thing is, not when or in which issue it happened
# ---------------------------------------------------------------------------------------------

PACKAGE = ROOT / "python" / "granulargas"
_MONTHS = "January|February|March|April|May|June|July|August|September|October|November|December"
#: Marks of a history in comments, docstrings and strings: an issue number ("issue 17",
#: "issues 16 and 17", "#17"; not an HTML entity or a CSS colour like "#222"), an ISO date,
#: a month with a year ("December 2026", "December 18, 2026").
HISTORY = (
    re.compile(r"\bissues? #?\d+", re.IGNORECASE),
    re.compile(r"(?<![&\w])#\d{2}\b"),
    re.compile(r"\b(?:19|20)\d\d-\d\d-\d\d\b"),
    re.compile(rf"\b(?:{_MONTHS})(?: \d{{1,2}},?)? (?:19|20)\d\d\b"),
)


def history_marks(package: Path) -> list[str]:
    """Every line of ``package``'s ``.py`` files (recursively) with a mark of :data:`HISTORY`,
    as ``path:line: text`` with the path relative to the package's parent."""
    hits = []
    for path in sorted(package.rglob("*.py")):
        for no, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if any(p.search(line) for p in HISTORY):
                hits.append(f"{path.relative_to(package.parent)}:{no}: {line.strip()}")
    return hits


def check_no_history(package: Path) -> None:
    """Fail naming every file and line of ``package`` with a mark of :data:`HISTORY`."""
    hits = history_marks(package)
    assert not hits, (
        "issue numbers or dates in the package's text (say what the code is and does, the "
        "history belongs to the commit messages):\n" + "\n".join(hits)
    )


def test_the_package_text_has_no_issue_numbers_or_dates():
    check_no_history(PACKAGE)


def test_the_history_scan_fails_naming_the_file_and_line_of_a_planted_mark(tmp_path):
    copy = tmp_path / "granulargas"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "*.so", "data"))
    check_no_history(copy)
    target = copy / "models.py"
    lines = target.read_text(encoding="utf-8").splitlines()
    planted = [
        "# the tail's rate as fixed in issue 17",
        "# see #42 for the discussion",
        '"""Measured 2026-12-22 on the shared machine."""',
        "# first run in December 2026, rerun December 18, 2026",
    ]
    harmless = [
        "STYLE = 'color:#222'  # a CSS colour",
        "# Brilliantov & Pöschel, Lecture Notes in Physics 564 (2000); v_c of Bridges et al. 1984",
        "TEMPLATE = '%Y-%m-%d'",
    ]
    target.write_text("\n".join([*lines, *planted, *harmless]) + "\n", encoding="utf-8")
    expected = [
        f"granulargas/models.py:{len(lines) + 1 + k}: {text}" for k, text in enumerate(planted)
    ]
    assert history_marks(copy) == expected
    with pytest.raises(AssertionError) as failure:
        check_no_history(copy)
    for hit in expected:
        assert hit in str(failure.value)
