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
theory, self-diffusion), ``sonine`` (the Sonine expansion beyond a2) and ``clustering`` (the
paper's last claim tested by EDMD: the onset of vortices and clusters, constant ε against
viscoelastic spheres) and ``laws`` (restitution laws beyond the paper's: ice in a planetary
ring and a tabulated law, DSMC against the theory) and ``driven`` (white noise: the approach to
the steady state, the Mpemba crossing and the Kovacs hump, DSMC against the theory) and
``mixtures`` (binary granular mixtures: the species temperatures, DSMC against the theory). The
conclusion table of the paper, every entry measured, needs the ``dsmc`` and ``edmd`` parts.

Sizes (``scale=``): ``small`` (seconds; the test suite), ``default`` (at most 10 minutes on
two cores), ``full`` (publication statistics, hours).
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import os
import re
import sys
import time
from pathlib import Path

from granulargas import checks, io
from granulargas.analysis.scales import REPORT
from granulargas.report import (
    clustering,
    conclusion,
    driven,
    dsmc,
    edmd,
    equations,
    kinetics,
    laws,
    mixtures,
    sonine,
)
from granulargas.report.context import Context, jsonable, short_params
from granulargas.report.render import render_html
from granulargas.report.restitution import section_restitution
from granulargas.report.tables import markdown

PARTS = (
    "restitution",
    "kinetics",
    "dsmc",
    "edmd",
    "sonine",
    "clustering",
    "laws",
    "driven",
    "mixtures",
)
#: The report's sizes: :data:`granulargas.analysis.scales.REPORT`.
SCALES = tuple(REPORT)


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


#: An indented block of Markdown after a blank line (rendered as ``<pre><code>``).
_INDENTED = re.compile(r"(?<=\n\n)((?:(?: {4}|\t).*(?:\n|$))+)")


def _display(m) -> str:
    """An indented block of the errata, a displayed formula (a series, an equation) kept in
    its columns, as a ``<div class="display">`` (monospaced, ``white-space: pre``) instead of
    a code block: outside ``<code>``/``<pre>`` its exponents and indices are rendered
    (:func:`granulargas.report.render.math_html`), β^{5/2} as β<sup>5/2</sup> like the prose."""
    block = m.group(1)
    before = m.string[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
    if re.match(r"\s*(?:[*+-]|\d+\.)\s", before) or before[:1] in (" ", "\t"):
        return block  # a list item's next paragraph, not a code block
    tail = block[len(block.rstrip("\n")) :]
    lines = [re.sub(r"^(?: {4}|\t)", "", line) for line in block.rstrip("\n").split("\n")]
    text = html.escape("\n".join(lines), quote=False)
    return f'<div class="display">{text}</div>{tail}'


def section_errata() -> list[str]:
    """The misprints found in the paper (docs/errata.md), one heading level down; its
    indented blocks, displayed formulas, as ``_display``."""
    path = _errata_path()
    if path is None:
        return ["## Errata", "", "docs/errata.md is missing from this installation."]
    text = path.read_text(encoding="utf-8")
    body = re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", text, flags=re.M)
    body = re.sub(r"^## .*\n", "", body, count=1)  # its own title
    body = _INDENTED.sub(_display, body)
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
        header = [
            "run",
            "parameters",
            "seed",
            "cache key",
            "computed / reused",
            "wall when computed [s]",
        ]
        rows = []
        for r in ctx.runs:
            params = {k: v for k, v in r.params.items() if k not in ("times", "seed")}
            rows.append(
                [
                    r.name,
                    short_params(params),
                    r.params.get("seed", "—"),
                    f"`{r.key}`",
                    "reused" if r.reused else "computed",
                    f"{r.wall_seconds:.1f}",
                ]
            )
        lines += markdown(header, rows)
    return lines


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
    only : iterable of {"restitution", "kinetics", "dsmc", "edmd", "sonine", "clustering", "laws",
        "driven", "mixtures"}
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
        lines += [*kinetics.section(ctx), ""]
    if "dsmc" in parts:
        sec, results["dsmc"] = dsmc.section_dsmc(ctx)
        lines += [*sec, ""]
    if "edmd" in parts:
        sec, results["edmd"] = edmd.section_edmd(ctx)
        lines += [*sec, ""]
    if "dsmc" in results and "edmd" in results:
        ctx.say("conclusion table")
        lines += [*conclusion.section_conclusion(ctx, results["dsmc"], results["edmd"]), ""]
    if "sonine" in parts:
        ctx.say("sonine")
        lines += [*sonine.section(ctx), ""]
    if "clustering" in parts:
        ctx.say("clustering")
        lines += [*clustering.section(ctx), ""]
    if "laws" in parts:
        lines += [*laws.section(ctx), ""]
    if "driven" in parts:
        lines += [*driven.section(ctx), ""]
    if "mixtures" in parts:
        lines += [*mixtures.section(ctx), ""]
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
    io.write_text(ctx.out / "provenance.json", json.dumps(jsonable(meta), indent=1))
    # references to the paper's equations by LaTeX label (the errata's `tauva`) as numbers
    text = equations.cite("\n".join(lines) + "\n")
    io.write_text(ctx.out / "report.md", text)
    html = ctx.out / "report.html"
    io.write_text(html, render_html(text, ctx.out))
    ctx.say(f"wrote {html}")
    return html
