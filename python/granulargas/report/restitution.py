"""The report's section 2: the restitution coefficient of viscoelastic spheres. The series'
coefficients (closed forms against both end conditions of the exact collision and the Padé
approximant, beside the paper's printed values), the table ε(β) by every method
(:func:`restitution_table`) and the figures.

Layer 5 (report): imports the foundation (io), the mechanics, the analysis (plotting) and the
report's context and printed values.
"""

from __future__ import annotations

import csv
import json

import numpy as np

from granulargas import contact, io, restitution
from granulargas.analysis import plotting
from granulargas.report import paper
from granulargas.report.context import Context
from granulargas.report.tables import markdown

TABLE_BETA = (1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)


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
        ("β (−C1)", 2, -c1, "−" + printed["C1"]),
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
    ]
    lines += markdown(
        ["β", "series", "Padé", "exact (force)", "exact (overlap)", "table (force)"],
        (
            [
                f"{r['beta']:g}",
                f"{r['series']:.8f}",
                f"{r['pade']:.8f}",
                f"{r['exact_force']:.10f}",
                f"{r['exact_overlap']:.10f}",
                f"{r['table_force']:.10f}",
            ]
            for r in rows
        ),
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
    ]
    lines += markdown(
        ["term", "closed form", "exact, overlap", "exact, force", "Padé", "paper"],
        (
            [r["term"], *(_fmt(r[k]) for k in ("closed_form", "overlap", "force", "pade", "paper"))]
            for r in coef
        ),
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
    ]
    lines += markdown(
        ["v_imp [m/s]", "β", "ε (exact, force)", "duration [s]"],
        (
            [f"{v:g}", f"{con.beta(v):.5f}", f"{con.epsilon(v):.8f}", f"{con.duration(v):.4e}"]
            for v in (0.01, 0.1, 1.0, 10.0)
        ),
    )
    return lines
