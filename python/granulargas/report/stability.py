"""The tables of the linear stability of the homogeneous cooling state
(:mod:`granulargas.theory.stability`), as Markdown: the critical sizes at constant ε
(:func:`critical_table`, in ``docs/stability.md`` and the clustering validation document) and
the initial sizes and returns to stability of viscoelastic gases (:func:`viscoelastic_table`,
the second table of ``docs/stability.md``).

Layer 5 (report): imports the foundation (checks), the mechanics (models), the theory
(stability) and the report's table helper (tables).
"""

from __future__ import annotations

from granulargas import checks, models
from granulargas.report.tables import markdown
from granulargas.theory import stability


def critical_table(epsilons=(0.9, 0.8), packing_fractions=(0.1, 0.2), a2="gd") -> str:
    """A Markdown table of k_⊥, k_∥ [1/σ], L_⊥, L_∥ [σ] and N_⊥, N_∥ for each ε and φ
    (:func:`granulargas.theory.stability.critical`; the table of ``docs/stability.md``)."""
    eps = checks.array("epsilons", epsilons, min_value=0.0, max_value=1.0, ndim=1)
    phis = checks.array("packing_fractions", packing_fractions, max_value=0.5, ndim=1)
    header = ["φ", "ε", "k_⊥ [1/σ]", "k_∥ [1/σ]", "L_⊥ [σ]", "L_∥ [σ]", "N_⊥", "N_∥"]
    rows = []
    for phi in phis:
        for e in eps:
            c = stability.critical(float(e), float(phi), a2=a2)
            rows.append(
                [
                    f"{phi:g}",
                    f"{e:g}",
                    f"{c.k_shear:.4f}",
                    f"{c.k_heat:.4f}",
                    f"{c.L_shear:.2f}",
                    f"{c.L_heat:.2f}",
                    f"{c.N_shear:.4g}",
                    f"{c.N_heat:.4g}",
                ]
            )
    return "\n".join(markdown(header, rows))


def _when(r: stability.Restabilisation) -> str:
    """A restabilisation as a cell: "stable" from the start, or 𝒩 (t [τ_c(0)])."""
    if not r.unstable_initially:
        return "stable"
    return f"{r.collisions_per_particle:.4g} ({r.t:.3g})"


def viscoelastic_table(deltas=(0.05, 0.1, 0.2), packing_fractions=(0.1, 0.2), box_factor=2.0):
    """A Markdown table (the second of ``docs/stability.md``; seconds to compute): for each φ
    and δ the initial L_⊥, N_⊥, L_∥, N_∥ (:func:`granulargas.theory.stability.unstable_sizes`)
    and, for a box of side L = ``box_factor`` · L_∥(0) rounded to σ, when each mode is stable
    again (:func:`granulargas.theory.stability.restabilisation`, 𝒩 and t [τ_c(0)])."""
    ds = checks.array("deltas", deltas, max_value=0.5, ndim=1)
    phis = checks.array("packing_fractions", packing_fractions, max_value=0.5, ndim=1)
    factor = checks.scalar("box_factor", box_factor, low=1.0, low_open=True, high=100.0)
    header = [
        "φ",
        "δ",
        "L_⊥(0) [σ]",
        "N_⊥(0)",
        "L_∥(0) [σ]",
        "N_∥(0)",
        "L [σ]",
        "shear stable again: 𝒩 (t [τ_c(0)])",
        "heat stable again: 𝒩 (t [τ_c(0)])",
    ]
    rows = []
    for phi in phis:
        for d in ds:
            size = stability.unstable_sizes(models.Viscoelastic(float(d)), float(phi))
            box = float(round(factor * size["heat"]["L"]))
            res = stability.restabilisation(float(d), float(phi), box)
            rows.append(
                [
                    f"{phi:g}",
                    f"{d:g}",
                    f"{size['shear']['L']:.2f}",
                    f"{size['shear']['N']:.4g}",
                    f"{size['heat']['L']:.2f}",
                    f"{size['heat']['N']:.4g}",
                    f"{box:g}",
                    _when(res["shear"]),
                    _when(res["heat"]),
                ]
            )
    return "\n".join(markdown(header, rows))


__all__ = ["critical_table", "viscoelastic_table"]
