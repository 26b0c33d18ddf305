"""The reproduction report (issue 6): layout, content-addressed reuse, the conclusion table, the
self-contained HTML, and its rendering in a real browser (headless Chromium)."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from granulargas import io, report
from granulargas.analysis.common import Measured
from granulargas.report import conclusion, context, paper, render, sim


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One small reproduction of every part (about 40 s), each figure audited as it is saved
    (:func:`_legend_problems`): the folder, report.html, and the audit."""
    out = tmp_path_factory.mktemp("reproduction")
    audit = {"stems": [], "problems": []}
    original = context.Context.figure

    def audited(self, fig, stem, data=None):
        audit["stems"].append(stem)
        audit["problems"] += _legend_problems(fig, stem)
        return original(self, fig, stem, data)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(context.Context, "figure", audited)
        html = report.reproduce(out, scale="small", progress=False)
    return out, html, audit


@pytest.fixture(scope="module")
def small(small_run):
    return small_run[:2]


def _images(markdown_text):
    return re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", markdown_text)


@pytest.mark.slow
def test_layout_every_figure_has_png_pdf_and_data(small):
    out, _ = small
    md = (out / "report.md").read_text()
    imgs = _images(md)
    # restitution 2, kinetics 4, dsmc 1, edmd 3 (one viscoelastic δ at small scale), sonine 3,
    # clustering 3, laws 3, driven 3, mixtures 2
    assert len(imgs) == 24 and len(set(imgs)) == 24
    for ref in imgs:
        stem = ref.removeprefix("figures/").removesuffix(".png")
        assert (out / "figures" / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / "figures" / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
        with xr.open_dataset(out / "data" / f"{stem}.nc") as ds:
            assert len(ds.data_vars) > 0, stem
    for name in ("restitution_table.csv", "restitution.json", "provenance.json"):
        assert (out / name).stat().st_size > 100


def test_html_is_self_contained_and_embeds_every_figure(small):
    out, html = small
    text = html.read_text()
    md = (out / "report.md").read_text()
    srcs = re.findall(r'<img[^>]*src="([^"]+)"', text)
    assert len(srcs) == len(_images(md))
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:4] == b"\x89PNG"
    # nothing to fetch: no external script, stylesheet or link to a file
    assert not re.search(r'<(script|link)[^>]*(src|href)="', text)
    assert text.count("<table>") == len(re.findall(r"^\|(?:---\|)+$", md, re.M)) >= 12


def test_figure_data_matches_the_plotted_arrays(small):
    out, _ = small
    with xr.open_dataset(out / "data" / "dsmc_u_a2.nc") as ds:
        with xr.open_dataset(out / "data" / "dsmc_delta_0.1.nc") as run:
            np.testing.assert_array_equal(ds.dsmc_u.sel(delta=0.1).values, run.u.values)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    x = np.linspace(0, 1, 7)
    ax.plot(x, x**2, label="square")
    data = context.figure_data(fig)
    plt.close(fig)
    np.testing.assert_array_equal(data.a0_line0_x.values, x)
    np.testing.assert_array_equal(data.a0_line0_y.values, x**2)
    assert data.a0_line0_y.attrs["label"] == "square"


def test_contents_constants_errata_conclusion_provenance(small):
    out, _ = small
    md = (out / "report.md").read_text()
    for heading in (
        "## Section 2: the restitution coefficient",
        "### Constants (closed forms)",
        "## The paper's figures with DSMC on top",
        "## Event-driven molecular dynamics against DSMC and the theory",
        "## The conclusion table of the paper, measured",
        "## Beyond the paper: the Sonine expansion to higher order",
        "## Beyond the paper: other restitution laws",
        "## Driven gases: steady state and memory effects",
        "## Granular mixtures: species temperatures, theory against DSMC",
        "## Errata: misprints of the paper found by recomputation",
        "## Provenance",
    ):
        assert heading in md, heading
    # the conclusion table: every row of the paper's table has a measured entry and a verdict
    conclusion = md.split("## The conclusion table of the paper, measured")[1].split("## ")[0]
    for claim in ("(1 + t/τ0)^{−5/3}", "a2 = const", "t^{1/6}", "∼ log t"):
        assert claim in conclusion, claim
    rows = [r for r in conclusion.splitlines() if r.startswith("|") and "±" in r]
    assert len(rows) >= 18
    assert all(("**agrees**" in r) or ("**differs**" in r) for r in rows)
    printed = paper.printed_values()["C1_conclusion"]  # stored: with or without the source
    assert f"C1 = {printed}" in conclusion and "1.15345 rounded" in conclusion
    assert "not available" not in conclusion and "not found" not in conclusion
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["git_revision"] == io.git_revision() and prov["scale"] == "small"
    assert {r["name"] for r in prov["runs"]} == {
        "dsmc", "dsmc-ref", "edmd", "dsmc_const", "edmd_clustering", "laws_ice", "laws_table",
        "driven_cold", "driven_hot", "driven_mpemba", "driven_kovacs", "mixture_constant",
        "mixture_viscoelastic", "mixture_edmd",
    }  # fmt: skip
    # the provenance names each law with its parameters
    assert "restitution=power, v_c=0.077" in md and "restitution=table, v=[" in md
    assert all(r["key"] in md for r in prov["runs"])


@pytest.mark.slow
def test_rerun_reuses_finished_results(small, tmp_path):
    out, _ = small
    # a copy of the cache in a new folder: every simulation is found, nothing recomputed
    shutil.copytree(out / "cache", tmp_path / "cache")
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cache").iterdir()}
    report.reproduce(tmp_path, scale="small", only=["dsmc", "edmd"], progress=False)
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["runs"] and all(r["reused"] for r in prov["runs"])
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cache").iterdir()} == before

    # the same numbers as the run that computed them
    def conclusion(path):
        return path.read_text().split("## The conclusion")[1].split("\n## ")[0]

    assert conclusion(tmp_path / "report.md") == conclusion(out / "report.md")


def test_cache_key_is_content_addressed(monkeypatch):
    base = {"n": 1000, "delta": 0.1, "times": np.array([0.0, 1.0])}
    k = context.cache_key("dsmc", base)
    assert k == context.cache_key("dsmc", dict(reversed(list(base.items()))))
    assert k != context.cache_key("edmd", base)
    assert k != context.cache_key("dsmc", {**base, "delta": np.nextafter(0.1, 1.0)})
    assert k != context.cache_key("dsmc", {**base, "times": np.array([0.0, 2.0])})
    monkeypatch.setattr(io, "code_digest", lambda modules: "0" * 16)
    assert k != context.cache_key("dsmc", base)
    k_build = context.cache_key("dsmc", base)
    monkeypatch.setattr(io, "version", lambda: "999.0")
    assert k_build != context.cache_key("dsmc", base)


@pytest.mark.slow
def test_only_restitution_runs_no_simulation(tmp_path):
    html = report.reproduce(tmp_path, scale="small", only=["restitution"], progress=False)
    md = (tmp_path / "report.md").read_text()
    assert "## Section 2" in md and "## The paper's figures with DSMC" not in md
    assert "## The conclusion table" not in md
    assert not any((tmp_path / "cache").iterdir())
    assert html.exists()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"scale": "huge"}, "scale"), ({"only": ["restitution", "md"]}, "only")],
)
def test_bad_arguments_name_the_parameter(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        report.reproduce(tmp_path, progress=False, **kwargs)


def test_verdict_and_member_slopes():
    assert sim.verdict(Measured(1.0, 0.1), 1.25).startswith("**agrees**")
    assert sim.verdict(Measured(1.0, 0.1), 1.35).startswith("**differs**")
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 2.0, 9)
    y = 0.7 * x + rng.normal(0, 0.1, (5, x.size))
    keep = x > 0.3
    got = conclusion.member_slopes(x, y, keep)
    per = [stats.linregress(x[keep], y[m, keep]).slope for m in range(5)]
    assert got.value == pytest.approx(np.mean(per), rel=1e-12)
    assert got.stderr == pytest.approx(np.std(per, ddof=1) / np.sqrt(5), rel=1e-12)
    # per-member abscissae
    xm = np.vstack([x * (1 + 0.1 * m) for m in range(5)])
    got = conclusion.member_slopes(xm, y, keep)
    per = [stats.linregress(xm[m, keep], y[m, keep]).slope for m in range(5)]
    assert got.value == pytest.approx(np.mean(per), rel=1e-12)
    assert conclusion.printed_verdict("1.15396", 1.1534489).startswith("**differs**")
    assert conclusion.printed_verdict("1.15345", 1.1534489) == "**agrees**"


_CHECK_SCRIPT = """<script>
window.addEventListener("load", function () {
  var imgs = Array.from(document.images).map(function (i) {
    return {alt: i.alt, complete: i.complete, width: i.naturalWidth, height: i.naturalHeight};
  });
  var tables = Array.from(document.querySelectorAll("table")).map(function (t) {
    return {rows: t.rows.length, cols: t.rows[0] ? t.rows[0].cells.length : 0};
  });
  var pre = document.createElement("pre");
  pre.id = "gg-check";
  pre.textContent = JSON.stringify({images: imgs, tables: tables, title: document.title});
  document.body.appendChild(pre);
});
</script>"""


def _browser():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.slow
def test_report_renders_in_headless_chromium(small, tmp_path):
    """Every figure decodes in a real browser and every table is present. Needs Debian's
    chromium (``make test`` installs it where it can)."""
    browser = _browser()
    if browser is None:
        pytest.skip("chromium is not installed (apt-get install chromium); browser check skipped")
    out, html = small
    page = tmp_path / "check.html"
    text = html.read_text()
    assert text.count("</body>") == 1
    page.write_text(text.replace("</body>", _CHECK_SCRIPT + "</body>"))
    res = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom",
         "--virtual-time-budget=20000", page.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    m = re.search(r'<pre id="gg-check">(.*?)</pre>', res.stdout, re.S)
    assert m, f"the page did not finish loading: {res.stderr[-2000:]}"
    import html as _html

    got = json.loads(_html.unescape(m.group(1)))
    md = (out / "report.md").read_text()
    alts = [a.removeprefix("figures/").removesuffix(".png") for a in _images(md)]
    assert [i["alt"] for i in got["images"]] == alts
    assert all(i["complete"] and i["width"] > 100 and i["height"] > 100 for i in got["images"])
    n_tables = len(re.findall(r"^\|(?:---\|)+$", md, re.M))
    assert len(got["tables"]) == n_tables and all(t["rows"] >= 2 for t in got["tables"])
    assert "reproduced" in got["title"]


def _devtools(browser, url, expression, timeout=60.0):
    """Load ``url`` in headless Chromium driven over the DevTools protocol on a pipe
    (``--remote-debugging-pipe``: commands on fd 3, answers on fd 4, NUL-terminated JSON), and
    return the value of the JavaScript ``expression`` after the load event and a PNG of the
    viewport as the page is scrolled (``Page.captureScreenshot``). Chromium's own
    ``--screenshot`` switch cannot be used for a deep link: it draws a scrolled page shifted
    down by its scroll offset, so that a target more than one window below the top of any page
    (a bare page of paragraphs too) comes out white, while the page is scrolled right."""
    import os
    import select
    import time

    cmd_r, cmd_w = os.pipe()
    ans_r, ans_w = os.pipe()

    def child_fds():
        a, b = os.dup(cmd_r), os.dup(ans_w)
        os.dup2(a, 3)
        os.dup2(b, 4)

    proc = subprocess.Popen(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--window-size=1200,900",
         "--remote-debugging-pipe", "about:blank"],
        close_fds=False, preexec_fn=child_fds, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    os.close(cmd_r)
    os.close(ans_w)
    deadline = time.monotonic() + timeout
    buf, ids = b"", iter(range(1, 1000))

    def message(pred):
        nonlocal buf
        while True:
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                if pred(msg):
                    return msg
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([ans_r], [], [], left)[0]:
                raise TimeoutError(f"chromium did not answer within {timeout:g} s")
            chunk = os.read(ans_r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            buf += chunk

    def send(method, params=None, session=None):
        i = next(ids)
        msg = {"id": i, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(cmd_w, json.dumps(msg).encode() + b"\0")
        return i

    def call(method, params=None, session=None):
        i = send(method, params, session)
        got = message(lambda m: m.get("id") == i)
        assert "error" not in got, got
        return got["result"]

    try:
        target = call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        call("Page.enable", session=session)
        send("Page.navigate", {"url": url}, session)
        message(lambda m: m.get("method") == "Page.loadEventFired")
        time.sleep(0.5)  # the scroll to the fragment and a frame drawn
        value = call("Runtime.evaluate", {"expression": expression, "returnByValue": True},
                     session)["result"]["value"]  # fmt: skip
        shot = call("Page.captureScreenshot", {"format": "png"}, session)["data"]
        send("Browser.close")
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(cmd_w)
        os.close(ans_r)
    return value, base64.b64decode(shot)


#: What a deep link shows: the scroll, the target's box in the viewport, the element drawn at
#: its top left, and its computed visibility.
_TARGET_SCRIPT = """JSON.stringify((function () {
  var e = document.getElementById(decodeURIComponent(location.hash.slice(1)));
  if (!e) return {found: false};
  var r = e.getBoundingClientRect(), s = getComputedStyle(e);
  var hit = document.elementFromPoint(r.left + 4, Math.max(0, r.top) + 4);
  return {found: true, scrollY: scrollY, top: r.top, height: r.height, innerHeight: innerHeight,
          hit: !!hit && (hit === e || e.contains(hit)), display: s.display,
          visibility: s.visibility, text: e.textContent};
})())"""


@pytest.mark.parametrize("anchor", ["verdict", "the-linear-theory-of-the-onset"])
@pytest.mark.slow
def test_deep_link_into_the_report_shows_its_section(small, anchor):
    """report.html#anchor in headless Chromium: the page is scrolled to the section (its
    heading at the top of the window, drawn there, visible) and the window is not blank. (The
    blank deep link came from Chromium's ``--screenshot`` switch, see :func:`_devtools`; the
    page has no script, no <details>, no tabs and nothing hidden.)"""
    browser = _browser()
    if browser is None:
        pytest.skip("chromium is not installed (apt-get install chromium); browser check skipped")
    _, html = small
    text = html.read_text()
    assert f'id="{anchor}"' in text and f'href="#{anchor}"' in text  # in the contents
    assert "<details" not in text and "<script" not in text and "display:none" not in text
    value, png = _devtools(browser, f"{html.as_uri()}#{anchor}", _TARGET_SCRIPT)
    got = json.loads(value)
    assert got["found"], f"no element with id {anchor!r}"
    assert got["scrollY"] > 2 * got["innerHeight"], got  # a deep link: far below the top
    assert -2 <= got["top"] < 40 and got["height"] > 0 and got["hit"], got
    assert got["display"] != "none" and got["visibility"] == "visible", got
    from io import BytesIO

    from PIL import Image

    gray = np.asarray(Image.open(BytesIO(png)).convert("L"), dtype=float)
    assert gray.shape[0] > 500 and gray.shape[1] > 1000, gray.shape
    ink = (gray < 160).mean()
    assert ink > 0.005, f"the window at #{anchor} is blank ({ink:.2%} of its pixels dark)"
    # the heading's row at the top of the window is drawn (text, not white)
    top = gray[max(0, int(got["top"])) : max(0, int(got["top"])) + int(got["height"]), :600]
    assert (top < 160).mean() > 0.01, "the target heading is not drawn at the top"


def test_deep_link_check_sees_a_hidden_target(tmp_path):
    """The check of :func:`test_deep_link_into_the_report_shows_its_section` on a page whose
    target is hidden (as content shown only by a script or a tab would be): not drawn."""
    browser = _browser()
    if browser is None:
        pytest.skip("chromium is not installed (apt-get install chromium); browser check skipped")
    page = tmp_path / "hidden.html"
    paras = "".join(f"<p>paragraph {i}</p>" for i in range(300))
    page.write_text(f'<!DOCTYPE html><html><body>{paras}<div style="display:none">'
                    f'<h2 id="x">target</h2><p>text</p></div>{paras}</body></html>')  # fmt: skip
    got = json.loads(_devtools(browser, f"{page.as_uri()}#x", _TARGET_SCRIPT)[0])
    assert got["found"] and not got["hit"] and got["height"] == 0 and got["scrollY"] == 0


def test_netcdf_writes_are_atomic_and_keep_any_attribute(tmp_path):
    ds = xr.Dataset({"u": ("t", np.array([1.0, 0.5]))})
    ds.attrs = {"flag": True, "np_flag": np.bool_(False), "nested": {"a": [1, 2.5]}, "n": 3}
    path = tmp_path / "x.nc"
    context.write_netcdf(ds, path)
    with xr.open_dataset(path) as back:
        assert back.attrs["flag"] == 1 and back.attrs["np_flag"] == 0 and back.attrs["n"] == 3
        assert json.loads(back.attrs["nested"]) == {"a": [1, 2.5]}
        np.testing.assert_array_equal(back.u.values, ds.u.values)
    assert [p.name for p in tmp_path.iterdir()] == ["x.nc"]  # no temporary left


def _fake_run(sol, msd, members=3):
    """A dataset whose every run is the kinetic solution ``sol`` (the shape of a simulation's)."""
    rep = lambda x: np.tile(np.asarray(x, float), (members, 1))  # noqa: E731
    ds = xr.Dataset(
        {
            "u_member": (("member", "t"), rep(sol.u)),
            "a2_member": (("member", "t"), rep(sol.a2)),
            "collisions_per_particle_member": (("member", "t"), rep(sol.collisions_per_particle)),
            "msd_member": (("member", "t"), rep(msd)),
            "u": ("t", sol.u),
            "a2": ("t", sol.a2),
            "a2_stderr": ("t", np.full(sol.t.size, 1e-3)),
            "collisions_per_particle": ("t", sol.collisions_per_particle),
        },
        coords={"t": sol.t},
        attrs={"ensemble": members},
    )
    return ds


@pytest.mark.slow
def test_conclusion_measures_the_theory_when_fed_the_theory():
    """Every measured entry of the conclusion table, computed from runs that are the theory
    itself, equals the theory column: the fits, windows, abscissae and signs of measured and
    predicted are the same. And the cooling correction of D is 2/(1+ε) for a Maxwellian."""
    from types import SimpleNamespace

    from granulargas import diffusion, dsmc, kinetics
    from granulargas.analysis import edmd as edmd_analysis
    from granulargas.analysis.common import Runs
    from granulargas.report import dsmc as dsmc_report
    from granulargas.report import edmd as edmd_report

    times = dsmc.log_times(1e3, 60, t_min=0.05)
    rows = []
    for d in dsmc_report.DSMC_DELTAS:
        full = kinetics.solve(d, times, "full")
        fake_run = _fake_run(full, diffusion.msd(full))
        rows.append(dsmc_report.DsmcRun(delta=d, dataset=fake_run, paper=full, full=full))
    eps = 0.9
    t_c = edmd_analysis.haff_grid(eps, 60.0)
    th = kinetics.solve(t=t_c, model="constant", epsilon=eps)
    th_msd = diffusion.msd(th)
    fake = _fake_run(th, th_msd)
    one = Measured(0.2, 0.01, 3)
    # the fields of an EdmdHaffRun and an EdmdViscoelasticRun that the table reads
    haff = SimpleNamespace(
        epsilon=eps, dataset=fake, dsmc=fake, theory=th, theory_msd=th_msd,
        homogeneous=np.ones(t_c.size, bool), scaling_from=20.0,
        a2=Measured(float(th.a2[-1]), 1e-4, 3), a2_dsmc=Measured(float(th.a2[-1]), 1e-4, 3),
        a2_theory=float(th.a2[-1]),
    )  # fmt: skip
    visco = SimpleNamespace(
        delta=0.1, msd_exponent=one, msd_exponent_dsmc=one, msd_exponent_full=0.2
    )
    m = conclusion.conclusion_measurements(
        dsmc_report.DsmcResults(runs=Runs("delta", rows), times=times),
        edmd_report.EdmdResults(visco=Runs("delta", [visco]), haff=haff),
    )
    checked = 0
    for key, entry in m.items():
        if key.endswith("_where") or key.startswith("const_D_ratio"):
            continue
        measured, theory, _ = entry
        if not isinstance(measured, Measured):
            continue
        assert measured.value == pytest.approx(theory, rel=1e-9, abs=1e-12), key
        checked += 1
    assert checked >= 20
    # the D ratio is 1 (runs = theory); its prediction is the cooling correction, 2/(1+ε) for
    # a Maxwellian, here with the theory's a2 ≈ −0.015 (a 2·10⁻⁴ change)
    ratio, correction, _ = m["const_D_ratio_dsmc"]
    assert ratio.value == pytest.approx(1.0, rel=1e-12)
    assert correction == pytest.approx(2.0 / (1.0 + eps), rel=1e-3)
    assert correction != pytest.approx(2.0 / (1.0 + eps), rel=1e-6)


def test_agreement_bound_widens_with_few_runs():
    assert sim.agreement_bound(None) == 3.0
    assert sim.agreement_bound(8) == pytest.approx(4.53, abs=0.01)
    assert sim.agreement_bound(4) == pytest.approx(9.22, abs=0.01)
    assert sim.agreement_bound(10**6) == pytest.approx(3.0, abs=1e-3)
    # 8 runs at z = 4: agrees (t₇), where a normal 3σ rule would say differs
    assert sim.verdict(Measured(1.4, 0.1, 8), 1.0).startswith("**agrees**")
    assert sim.verdict(Measured(1.4, 0.1, None), 1.0).startswith("**differs**")


# ---------------------------------------------------------------------------------------------
# issue 15: a report a reader can follow (equation numbers, rendered mathematics, legends)
# ---------------------------------------------------------------------------------------------


def test_equation_numbers_are_the_papers():
    """The stored numbers are the LaTeX source's equation order (checked where the source is
    available); the report's own references use them."""
    from granulargas.report import equations as eqs

    src = paper.source()
    if src is None:
        pytest.skip("the paper's LaTeX source is not available")
    assert eqs.equation_numbers(src.read_text(errors="replace")) == eqs.EQUATION_NUMBERS
    assert eqs.ref("genseteq1", "genseteq2") == "eqs. (52) and (53)"
    assert eqs.cite("(eqs. `tauva`, `Difviatau`) and eq.\n`Diffinal`; `model`") == (
        "(eqs. (86), (88)) and eq.\n(89); `model`"
    )
    with pytest.raises(ValueError, match="genseteq9"):
        eqs.number("genseteq9")


def test_report_cites_equation_numbers_not_latex_labels(small):
    from granulargas.report import equations as eqs

    out, html = small
    md = (out / "report.md").read_text()
    assert "genseteq" not in md and "eqs. (52) and (53)" in md
    assert not [lab for lab in eqs.EQUATION_NUMBERS if f"`{lab}`" in md]
    assert "(eq. (89)): 21/400 should be 171/400" in md  # errata E7, read from docs/errata.md
    assert "genseteq" not in html.read_text()


def test_math_html_renders_exponents_and_indices_but_not_code():
    got = render.math_html(
        "<p>β = A κ^{2/5} v_imp^{1/5}, 𝒩^-9.9 (x), u/u_full, F ∝ ξ^α, s^-2. "
        "packing_fraction=0.1 <code>β^{5/2} a_b</code></p><pre><code>x^{2}</code></pre>"
    )
    assert got == (
        "<p>β = A κ<sup>2/5</sup> v<sub>imp</sub><sup>1/5</sup>, 𝒩<sup>−9.9</sup> (x), "
        "u/u<sub>full</sub>, F ∝ ξ<sup>α</sup>, s<sup>−2</sup>. packing_fraction=0.1 "
        "<code>β^{5/2} a_b</code></p><pre><code>x^{2}</code></pre>"
    )


def _text_outside_code(html_text):
    body = html_text.split("<body>", 1)[1]
    body = re.sub(r"<(code|pre|style)[^>]*>.*?</\1>", "", body, flags=re.S)
    return re.sub(r"<[^>]+>", "", body)


def test_html_renders_mathematics_and_has_no_stray_links(small):
    _, html = small
    text = html.read_text()
    assert "κ<sup>2/5</sup> v<sub>imp</sub><sup>1/5</sup>" in text
    plain = _text_outside_code(text)
    assert "^{" not in plain and "_{" not in plain and "^-" not in plain
    # the only links are the table of contents' anchors (errata E7 once linked to "t/τ0")
    hrefs = re.findall(r'<a [^>]*href="([^"]*)"', text)
    assert hrefs and all(h.startswith("#") for h in hrefs), [h for h in hrefs if h[:1] != "#"]


#: The report's page is at most this wide (CSS max-width less padding), in CSS pixels.
_PAGE_PX = 1150
#: The smallest legend text legible on the page, in CSS pixels.
_LEGIBLE_PX = 9.0


def _legend_problems(fig, stem):
    """What a reader cannot decode in ``fig``: a drawn line or marker style that no legend of
    its axes or of the figure shows, an error-bar series without a legend entry, and legend
    text smaller than _LEGIBLE_PX on the report's page."""
    from matplotlib.lines import Line2D

    problems = []
    renderer = fig.canvas.get_renderer()
    width_px = fig.get_tightbbox(renderer).width * 150  # saved at 150 dpi, tight
    scale = min(1.0, _PAGE_PX / width_px) * 150 / 72  # points → pixels on the page
    fig_legends = list(fig.legends)
    for ax in fig.axes:
        legends = fig_legends + ([ax.get_legend()] if ax.get_legend() else [])
        texts = {t.get_text() for leg in legends for t in leg.get_texts()}
        styles = {
            (h.get_linestyle(), h.get_marker())
            for leg in legends
            for h in leg.legend_handles
            if isinstance(h, Line2D)
        }
        in_errorbar = {id(a): c for c in ax.containers for a in c.get_children()}
        for line in ax.get_lines():
            if len(line.get_xdata()) == 0 or not line.get_visible():
                continue
            container = in_errorbar.get(id(line))
            if container is not None:
                if container.get_label() not in texts:
                    problems.append(f"{stem}: error bars {container.get_label()!r} unexplained")
            elif (line.get_linestyle(), line.get_marker()) not in styles:
                problems.append(
                    f"{stem}: style ls={line.get_linestyle()!r} marker={line.get_marker()!r} "
                    f"({line.get_label()!r}) is in no legend"
                )
    for leg in fig_legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
        for t in leg.get_texts():
            px = t.get_fontsize() * scale
            if px < _LEGIBLE_PX:
                problems.append(f"{stem}: legend text {t.get_text()!r} is {px:.1f} px")
    return problems


def test_every_style_in_every_figure_is_in_a_legend_and_legible(small_run):
    """Each figure of the report, as it is saved: every line style and marker is explained by
    a legend and legend text is legible on the page."""
    _, _, audit = small_run
    assert len(audit["stems"]) == 24
    assert not audit["problems"], "\n".join(audit["problems"])


def test_the_mixtures_section_holds_its_runs_numbers(small):
    """The mixtures part: one row per constant-α case of the analysis, each with DSMC ± its
    error and both theories, the theories' numbers recomputed here; the viscoelastic binary's
    fade measured from its cached run."""
    import json as _json

    from granulargas.analysis import mixture_validation as mv
    from granulargas.mixture import Mixture
    from granulargas.theory import mixture_sonine

    out, _ = small
    md = (out / "report.md").read_text()
    sec = md.split("## Granular mixtures: species temperatures, theory against DSMC")[1]
    sec = sec.split("\n## ")[0]
    rows = [r for r in sec.splitlines() if r.startswith("| ") and "±" in r and " % " in r]
    assert len(rows) == len(mv.CASES)
    for row, (m, s, a) in zip(rows, mv.CASES, strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[:3] == [f"{m:g}", f"{s:g}", f"{a:g}"]
        st = mixture_sonine.scaling_state(mv.binary(m, s, a))
        assert cells[7] == f"{st.ratio(0, 1):.4f}"
    (visco,) = sorted((out / "cache").glob("mixture_viscoelastic-*.nc"))
    with xr.open_dataset(visco) as ds:
        v = mv.visco_of(ds.load())
    assert Mixture.from_dict(_json.loads(ds.attrs["mixture"])) == mv.viscoelastic_mixture()
    assert f"falls by {v.fade.value:.4f} ± {v.fade.stderr:.4f}" in sec
