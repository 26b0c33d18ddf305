"""The reproduction: every figure and table of the paper, theory against the project's own
simulations, in one report (``make reproduce`` runs :func:`reproduce`).

Layout of the output folder::

    report.html        one self-contained page (figures embedded as data URIs, inline CSS)
    report.md          the same report in Markdown (figures linked from figures/)
    figures/*.png|pdf  every figure
    data/*.nc          the data behind every figure (netCDF), and every simulation dataset
    cache/*.nc         simulation results, content-addressed by parameters and version
    restitution_table.csv, restitution.json, provenance.json

Parts (``only=``): ``restitution`` (section 2), ``kinetics`` (sections 3–4, theory only),
``dsmc`` (the theory's figures with DSMC ensembles on top), ``edmd`` (EDMD against DSMC and the
theory, self-diffusion). The conclusion table of the paper, every entry measured, needs the
``dsmc`` and ``edmd`` parts.

Sizes (``scale=``): ``small`` (seconds; the test suite), ``default`` (at most 10 minutes on
two cores), ``full`` (publication statistics, hours).
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import hashlib
import json
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granulargas import checks, contact, io, restitution
from granulargas.analysis import plotting
from granulargas.report import equations, paper

TABLE_BETA = (1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
PARTS = ("restitution", "kinetics", "dsmc", "edmd")
SCALES = ("small", "default", "full")
#: Bumped when the meaning of a cached result changes without a version change.
CACHE_SCHEMA = 1


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_jsonable(v) for v in x.tolist()]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x  # floats: json writes the shortest repr that round-trips (exact)


def cache_key(kind: str, params: dict) -> str:
    """Content address of a result: sha256 over the kind, the parameters (floats exactly), the
    package version, the code that makes the datasets (:func:`granulargas.io.code_digest`: the
    compiled engines and the wrappers' source, so that changed code does not reuse old
    results) and :data:`CACHE_SCHEMA`."""
    blob = json.dumps(
        {
            "kind": kind,
            "params": _jsonable(params),
            "version": io.version(),
            "code": io.code_digest((*io.SIMULATION_MODULES, "analysis/dsmc")),
            "schema": CACHE_SCHEMA,
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


@dataclass
class Run:
    """One simulation result of the report: what, its parameters, where it lies, whether it
    was reused from the cache, and the wall time it took when it was computed."""

    name: str
    params: dict
    key: str
    reused: bool
    wall_seconds: float


@dataclass
class Context:
    """The state of a reproduction: the folders, the scale, the cache policy, the progress
    display (``progress``: plain lines on stderr, :meth:`say`; the simulations' progress bars
    only where stderr is a terminal, :attr:`bar`), and what has been written so far."""

    out: Path
    scale: str = "default"
    fresh: bool = False
    progress: bool = False
    files: list[str] = field(default_factory=list)
    runs: list[Run] = field(default_factory=list)
    started: float = field(default_factory=time.monotonic)

    def __post_init__(self):
        self.out = Path(self.out)
        for sub in ("figures", "data", "cache"):
            (self.out / sub).mkdir(parents=True, exist_ok=True)

    def say(self, text: str) -> None:
        """One progress line (stderr), with the elapsed time."""
        if self.progress:
            print(f"[{time.monotonic() - self.started:7.1f} s] {text}", file=sys.stderr, flush=True)

    @property
    def bar(self) -> bool | None:
        """The simulations' ``progress`` argument: None (a bar only on a terminal) when
        progress is shown, else False."""
        return None if self.progress else False

    def figure(self, fig, stem: str, data=None) -> str:
        """Save ``fig`` as figures/STEM.png and .pdf and its data as data/STEM.nc (``data``, an
        ``xarray.Dataset``, or else every line drawn in the figure); close it; return the
        Markdown image reference."""
        import matplotlib.pyplot as plt

        for ext in ("png", "pdf"):
            fig.savefig(self.out / "figures" / f"{stem}.{ext}", dpi=150, bbox_inches="tight")
            self.files.append(f"figures/{stem}.{ext}")
        ds = data if data is not None else figure_data(fig)
        self.write_data(ds, stem)
        plt.close(fig)
        return f"![{stem}](figures/{stem}.png)"

    def write_data(self, ds, stem: str) -> None:
        """``ds`` as data/STEM.nc, with the provenance and scale added to its attributes."""
        path = self.out / "data" / f"{stem}.nc"
        ds = ds.copy()
        ds.attrs = {**io.provenance(), "report_scale": self.scale, **ds.attrs}
        _write_netcdf(ds, path)
        self.files.append(f"data/{stem}.nc")

    def dataset(self, name: str, params: dict, compute):
        """The result of ``compute()`` (an ``xarray.Dataset``) for ``params``: read from the
        cache when a finished result with the same key exists (unless ``fresh``), else computed
        and stored atomically. Recorded in :attr:`runs`."""
        import xarray as xr

        key = cache_key(name, params)
        path = self.out / "cache" / f"{name}-{key}.nc"
        if path.exists() and not self.fresh:
            self.say(f"{name}: reusing cache/{path.name}")
            with xr.open_dataset(path) as ds:
                loaded = ds.load()
            self.runs.append(Run(name, params, key, True, float(loaded.attrs.get("wall", 0.0))))
            return loaded
        self.say(f"{name}: running {_short(params)}")
        t0 = time.monotonic()
        ds = compute()
        wall = time.monotonic() - t0
        ds.attrs["wall"] = wall
        _write_netcdf(ds, path)
        self.runs.append(Run(name, params, key, False, wall))
        self.say(f"{name}: done in {wall:.1f} s, stored as cache/{path.name}")
        return ds


def _short(params: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.items() if k != "times")


def _write_netcdf(ds, path: Path) -> None:
    """``ds`` with every attribute made storable (see ``_attr``), written atomically."""
    clean = ds.copy()
    clean.attrs = {k: _attr(v) for k, v in ds.attrs.items()}
    io.write_netcdf(clean, path)


def _attr(v):
    if isinstance(v, (bool, np.bool_)):  # before int: bool is an int, netCDF has no bool
        return int(v)
    if isinstance(v, (str, int, float, np.ndarray, np.number)):
        return v
    return json.dumps(_jsonable(v))


def figure_data(fig):
    """Every line drawn in ``fig`` as an ``xarray.Dataset``: for axes a and line k the
    variables ``a{a}_line{k}_x`` and ``_y`` (own dimension each) with the line's label and the
    axes' labels as attributes."""
    import xarray as xr

    data = {}
    for a, ax in enumerate(fig.axes):
        for k, line in enumerate(ax.get_lines()):
            x = np.asarray(line.get_xdata(), dtype=float)
            y = np.asarray(line.get_ydata(), dtype=float)
            dim = f"a{a}_line{k}"
            attrs = {
                "label": str(line.get_label()),
                "xlabel": ax.get_xlabel(),
                "ylabel": ax.get_ylabel(),
                "title": ax.get_title(),
            }
            data[f"{dim}_x"] = (dim, x, attrs)
            data[f"{dim}_y"] = (dim, y, attrs)
    return xr.Dataset(data, attrs=io.provenance())


# ---------------------------------------------------------------------------------------------
# section 2: the restitution coefficient
# ---------------------------------------------------------------------------------------------


def restitution_table(beta=TABLE_BETA) -> list[dict]:
    """Rows of ε(β) by every method and both ends."""
    b = np.asarray(beta, dtype=float)
    cols = {
        "series": restitution.epsilon(b, "series"),
        "pade": restitution.epsilon(b, "pade"),
        "exact_force": restitution.epsilon(b, "exact", "force"),
        "exact_overlap": restitution.epsilon(b, "exact", "overlap"),
        "table_force": restitution.epsilon(b, "table", "force"),
    }
    return [
        {"beta": float(x), **{k: float(v[i]) for k, v in cols.items()}} for i, x in enumerate(b)
    ]


def coefficient_rows() -> list[dict]:
    """The expansion coefficients from the exact solution next to the Padé and the paper.

    Columns: ``closed_form`` (where one is known), ``overlap`` (fit of the exact ε, powers of
    β), ``force`` (powers of √β), ``pade`` (its expansion), ``paper`` (as printed, a string)."""
    h = restitution.series_coefficients("overlap", 4)
    g = restitution.series_coefficients("force", 4)
    p = restitution.pade_series_coefficients(9)
    c1, c2 = restitution.c1(), restitution.c2()
    printed = paper.printed_values()
    # (label, power of √β, closed form, printed in the paper)
    terms = [
        ("β (−C1)", 2, -c1, printed["C1"] and "−" + printed["C1"]),
        ("β² (C2)", 4, c2, "(3/5) C1²"),
        ("β^{5/2}", 5, 4 / 15, None),
        ("β³ (C3)", 6, None, printed["C3"]),
        ("β^{7/2}", 7, -0.4 * c1, None),
        ("β⁴ (C4)", 8, None, printed["C4"]),
        ("β^{9/2}", 9, 4 / 15 * (1.5 * c2 + 0.375 * c1**2), None),
    ]
    return [
        {
            "term": label,
            "closed_form": closed,
            "overlap": float(h[k // 2]) if k % 2 == 0 else 0.0,
            "force": float(g[k]),
            "pade": float(p[k]),
            "paper": printed,
        }
        for label, k, closed, printed in terms
    ]


def _fmt(x) -> str:
    if x is None:
        return "—"
    return x if isinstance(x, str) else f"{x:.8f}"


def section_restitution(ctx: Context) -> list[str]:
    """Section 2: ε by every method and end condition, the expansion coefficients, the
    dimensional argument, an example material. Returns Markdown lines."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    plotting.plot_restitution(ax=axes[0])
    plotting.plot_restitution_error(ax=axes[1])
    fig.suptitle("Coefficient of normal restitution of viscoelastic spheres")
    img_rest = ctx.figure(fig, "restitution")

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    plotting.plot_scaling(ax=ax)
    ax.set_title("Dimensional argument: ε depends on v only through Π")
    img_scaling = ctx.figure(fig, "scaling")

    rows = restitution_table()
    with open(ctx.out / "restitution_table.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    ctx.files.append("restitution_table.csv")

    coef = coefficient_rows()
    info = {end: restitution.table_info(end) for end in ("force", "overlap")}
    b = np.logspace(-4, np.log10(16.0), 4001)
    pade_err = float(np.max(np.abs(restitution.epsilon(b, "pade") - restitution.epsilon(b))))
    meta = {
        **io.provenance(),
        "c1": restitution.c1(),
        "c2": restitution.c2(),
        "pade_max_abs_error_beta_le_16": pade_err,
        "table_error_bound": {k: v["error_bound"] for k, v in info.items()},
    }
    (ctx.out / "restitution.json").write_text(
        json.dumps({"meta": meta, "table": rows, "coefficients": coef}, indent=2)
    )
    ctx.files.append("restitution.json")

    lines = [
        "## Section 2: the restitution coefficient of viscoelastic spheres",
        "",
        "ε depends on the material and the impact velocity only through "
        "β = A κ^{2/5} v_imp^{1/5}. Exact values integrate the collision "
        "(Taylor-series method, machine precision; validated against mpmath).",
        "",
        img_rest,
        "",
        f"C1 = {restitution.c1():.10f} (closed form), C2 = (3/5) C1² = {restitution.c2():.10f}.",
        f"Largest |Padé − exact(force)| for β ≤ 16: {pade_err:.2e}. "
        f"Fast table error bound: {info['force']['error_bound']:.1e} (force), "
        f"{info['overlap']['error_bound']:.1e} (overlap).",
        "",
        "### ε(β)",
        "",
        "| β | series | Padé | exact (force) | exact (overlap) | table (force) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['beta']:g} | {r['series']:.8f} | {r['pade']:.8f} | {r['exact_force']:.10f} "
            f"| {r['exact_overlap']:.10f} | {r['table_force']:.10f} |"
        )
    lines += [
        "",
        "### Expansion coefficients from the exact solution",
        "",
        "ε = 1 − C1 β + C2 β² + … ; the overlap end is analytic in β (coefficients from a "
        "Chebyshev fit of the exact ε on β ∈ [−0.2, 0.2]); the force end has half-integer "
        "powers from β^{5/2} on, given by the attractive-tail integral "
        "(4/15) β^{5/2} ε^{3/2} and checked against the exact ε to O(β⁵). "
        "See the errata for the paper's C3, C4.",
        "",
        "| term | closed form | exact, overlap | exact, force | Padé | paper |",
        "|---|---|---|---|---|---|",
    ]
    for r in coef:
        lines.append(
            f"| {r['term']} | {_fmt(r['closed_form'])} | {_fmt(r['overlap'])} | "
            f"{_fmt(r['force'])} | {_fmt(r['pade'])} | {_fmt(r['paper'])} |"
        )
    lines += [
        "",
        "### The dimensional argument",
        "",
        "For F_el ∝ ξ^α, F_diss ∝ ξ'^β ξ^γ the restitution coefficient of a direct "
        "integration depends on v only through v^{2(γ−α)/(1+α)+β}; constant for "
        "2(γ−α) + β(1+α) = 0 (spring-dashpot; Hertz with γ = 1/4), v^{1/5} for viscoelastic "
        "Hertz spheres.",
        "",
        img_scaling,
        "",
        "### Example material",
        "",
    ]
    mat = contact.Material(young=1e7, poisson=0.3, eta1=1e3, eta2=1e3, density=1e3)
    con = contact.Contact(mat, 0.01)
    lines += [
        f"Y = 1e7 Pa, ν = 0.3, η1 = η2 = 1e3 Pa s, density 1e3 kg/m³, R = 1 cm: "
        f"A = {con.A:.4e} s, κ = {con.kappa:.4e} m^-1/2 s^-2.",
        "",
        "| v_imp [m/s] | β | ε (exact, force) | duration [s] |",
        "|---|---|---|---|",
    ]
    for v in (0.01, 0.1, 1.0, 10.0):
        lines.append(
            f"| {v:g} | {con.beta(v):.5f} | {con.epsilon(v):.8f} | {con.duration(v):.4e} |"
        )
    return lines


# ---------------------------------------------------------------------------------------------
# errata, provenance, rendering
# ---------------------------------------------------------------------------------------------


def _errata_path():
    """The errata of the paper, ``docs/errata.md``, as shipped inside the package
    (``granulargas/data/errata.md``, a link to it in the source tree, the file itself in a
    wheel or an sdist), read through importlib.resources so that a wheel's report has them
    too; None when missing. (Where git checks the link out as a plain file holding the
    target's path, that path is followed.)"""
    from importlib import resources

    path = resources.files("granulargas").joinpath("data").joinpath("errata.md")
    if not path.is_file():
        return None
    target = path.read_text(encoding="utf-8").strip()
    if "\n" not in target and target.endswith("errata.md"):  # a link checked out as text
        linked = Path(str(path)).parent / target
        return linked if linked.is_file() else None
    return path


def section_errata() -> list[str]:
    """The misprints found in the paper (docs/errata.md), one heading level down."""
    path = _errata_path()
    if path is None:
        return ["## Errata", "", "docs/errata.md is missing from this installation."]
    text = path.read_text(encoding="utf-8")
    body = re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", text, flags=re.M)
    body = re.sub(r"^## .*\n", "", body, count=1)  # its own title
    return ["## Errata: misprints of the paper found by recomputation", "", body.strip()]


def section_provenance(ctx: Context, wall: float) -> list[str]:
    prov = io.provenance()
    lines = [
        "## Provenance",
        "",
        f"granulargas {prov['granulargas_version']}, git {prov['git_revision']}, Python "
        f"{sys.version.split()[0]}, scale `{ctx.scale}`, {os.cpu_count()} cores, wall time "
        f"{wall:.1f} s. Rerun: `granulargas reproduce --scale {ctx.scale}` (finished results "
        "are reused from `cache/` unless `--fresh`).",
        "",
    ]
    if ctx.runs:
        lines += [
            "| run | parameters | seed | cache key | computed / reused | wall when computed [s] |",
            "|---|---|---|---|---|---|",
        ]
        for r in ctx.runs:
            params = {k: v for k, v in r.params.items() if k not in ("times", "seed")}
            lines.append(
                f"| {r.name} | {_short(params)} | {r.params.get('seed', '—')} | `{r.key}` | "
                f"{'reused' if r.reused else 'computed'} | {r.wall_seconds:.1f} |"
            )
    return lines


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:2em auto;
padding:0 1em;line-height:1.45;color:#222}
h1,h2,h3,h4{line-height:1.2}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:1em 0;font-size:.9em}
th,td{border:1px solid #bbb;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f0f0f0}tr:nth-child(even) td{background:#fafafa}
img{max-width:100%;height:auto}code{background:#f4f4f4;padding:0 .2em}
.agrees{color:#176117;font-weight:600}.differs{color:#a11;font-weight:600}
"""


#: The report's plain-text mathematics (``β^{5/2}``, ``𝒩^-9.9``, ``τ_c(0)``, ``A_{kn}``) and
#: its HTML: superscripts and subscripts as ``<sup>``/``<sub>`` (no script, nothing to fetch).
_SUP = re.compile(r"\^(?:\{([^{}]*)\}|([−+-]?[0-9]+(?:\.[0-9]+)?(?:/[0-9]+)?|[^\W\d_]))")
_SUB_BRACED = re.compile(r"_\{([^{}]*)\}")
#: ``x_word`` for a one-letter base (optionally with a digit: ``a2_paper``) not inside a word,
#: so that identifiers such as ``packing_fraction`` stay as they are.
_SUB_WORD = re.compile(r"(?<![\w.])([^\W\d_][0-9]?)_([^\W_]+)")
_VERBATIM = ("code", "pre", "script", "style")


def _minus(text: str) -> str:
    return text.replace("-", "−")


def math_html(html: str) -> str:
    """``html`` with the plain-text exponents and indices of its text rendered as ``<sup>`` and
    ``<sub>``; tags, attributes and ``<code>``/``<pre>`` are left as they are."""
    parts = re.split(r"(<[^>]*>)", html)
    depth = 0
    for i, part in enumerate(parts):
        if part.startswith("<"):
            m = re.match(r"<(/?)(\w+)", part)
            if m and m.group(2).lower() in _VERBATIM:
                depth += -1 if m.group(1) else 1
            continue
        if depth == 0 and part:
            part = _SUP.sub(lambda m: f"<sup>{_minus(m.group(1) or m.group(2))}</sup>", part)
            part = _SUB_BRACED.sub(r"<sub>\1</sub>", part)
            parts[i] = _SUB_WORD.sub(r"\1<sub>\2</sub>", part)
    return "".join(parts)


def render_html(markdown_text: str, out: Path) -> str:
    """The report as one self-contained HTML page: Markdown rendered by Python-Markdown
    (tables, table of contents), exponents and indices as superscripts and subscripts
    (:func:`math_html`), every figure embedded as a data URI."""
    import markdown

    text = markdown_text.replace("<!-- toc -->", "[TOC]")
    html = math_html(markdown.markdown(text, extensions=["tables", "toc", "sane_lists"]))

    def embed(m):
        src = m.group(2)
        path = out / src
        if not path.exists():
            raise FileNotFoundError(f"report figure {src} is missing")
        data = base64.b64encode(path.read_bytes()).decode()
        return f'{m.group(1)}"data:image/png;base64,{data}"'

    html = re.sub(r'(<img[^>]*?src=)"([^"]+\.png)"', embed, html)
    html = html.replace("<strong>agrees</strong>", '<span class="agrees">agrees</span>')
    html = html.replace("<strong>differs</strong>", '<span class="differs">differs</span>')
    title = "granulargas: Brilliantov &amp; Pöschel (2000) reproduced"
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{title}</title><style>{_CSS}</style></head><body>\n{html}\n</body></html>\n"
    )


def reproduce(
    out="reproduction", scale: str = "default", only=None, fresh: bool = False, progress=None
) -> Path:
    """Regenerate the paper into ``out``; returns the path of ``report.html``.

    Parameters
    ----------
    out : path
        Output folder (created).
    scale : {"small", "default", "full"}
        Simulation sizes (see the module docstring).
    only : iterable of {"restitution", "kinetics", "dsmc", "edmd"}, optional
        The parts to produce (default all; the conclusion table needs dsmc and edmd).
    fresh : bool
        Recompute simulations even when the cache holds them.
    progress : bool, optional
        Progress lines on stderr, one per part and simulation with the elapsed time (default
        True: also in a log or CI, where a run of minutes would otherwise be silent); the
        simulations' progress bars appear only where stderr is a terminal. False: silent.
    """
    import matplotlib

    matplotlib.use("Agg")
    from granulargas.report import kinetics as report_kinetics
    from granulargas.report import sim as report_sim

    checks.choice("scale", scale, SCALES)
    parts = tuple(PARTS if only is None else only)
    for p in parts:
        checks.choice("only", p, PARTS)
    if progress is None:
        progress = True
    ctx = Context(Path(out), scale=scale, fresh=bool(fresh), progress=bool(progress))
    generated = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    prov = io.provenance()
    lines = [
        "# Granular gases with impact-velocity dependent restitution coefficient, reproduced",
        "",
        "Brilliantov & Pöschel, Lecture Notes in Physics 564 (2000): every figure and table, "
        "recomputed from closed forms and tested against the project's own DSMC and EDMD. "
        f"Generated {generated} by granulargas {prov['granulargas_version']} "
        f"(git {prov['git_revision']}), scale `{scale}`, parts: {', '.join(parts)}.",
        "",
        "<!-- toc -->",
        "",
    ]
    results = {}
    if "restitution" in parts:
        ctx.say("restitution")
        lines += [*section_restitution(ctx), ""]
    if "kinetics" in parts:
        ctx.say("kinetics")
        lines += [*report_kinetics.section(ctx), ""]
    if "dsmc" in parts:
        sec, results["dsmc"] = report_sim.section_dsmc(ctx)
        lines += [*sec, ""]
    if "edmd" in parts:
        sec, results["edmd"] = report_sim.section_edmd(ctx)
        lines += [*sec, ""]
    if "dsmc" in results and "edmd" in results:
        ctx.say("conclusion table")
        lines += [*report_sim.section_conclusion(ctx, results["dsmc"], results["edmd"]), ""]
    if "restitution" in parts or "kinetics" in parts:
        lines += [*section_errata(), ""]
    wall = time.monotonic() - ctx.started
    lines += section_provenance(ctx, wall)
    meta = {
        "generated": generated,
        **prov,
        "scale": scale,
        "parts": list(parts),
        "wall_seconds": wall,
        "runs": [r.__dict__ for r in ctx.runs],
    }
    io.write_text(ctx.out / "provenance.json", json.dumps(_jsonable(meta), indent=1))
    # references to the paper's equations by LaTeX label (the errata's `tauva`) as numbers
    text = equations.cite("\n".join(lines) + "\n")
    io.write_text(ctx.out / "report.md", text)
    html = ctx.out / "report.html"
    io.write_text(html, render_html(text, ctx.out))
    ctx.say(f"wrote {html}")
    return html
