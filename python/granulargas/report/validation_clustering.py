"""``granulargas validate clustering``: EDMD of the inhomogeneous cooling state against the
linear stability theory, and the clustering study, as figures, ``clustering.json``
and ``clustering.md``.

1. The linear theory (:mod:`granulargas.theory.stability`): the critical box sides and their
   limits.
2. EDMD in boxes just below and just above the shear mode's critical side L_⊥ (constant ε:
   the stationary E_⊥(2π/L) of a stable box, the growth rate of an unstable one), and a
   viscoelastic box just above L_⊥(T0), which the cooling gas stabilises again: E_⊥ rises
   and falls, against the linear theory along the kinetic solution.
3. The study of :mod:`granulargas.report.clustering` (constant ε against the matched
   viscoelastic gas), at the scale's size (:data:`granulargas.analysis.scales.CLUSTERING`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from granulargas import checks, io, models
from granulargas.analysis import clustering
from granulargas.analysis.clustering import BoxCheck
from granulargas.analysis.common import pyplot
from granulargas.analysis.scales import CLUSTERING
from granulargas.report import clustering as study
from granulargas.report import sim
from granulargas.report.context import Context
from granulargas.report.stability import critical_table
from granulargas.report.tables import markdown
from granulargas.theory import stability

#: ε of the constant-ε boxes and the mean ε (at T0) of the viscoelastic one.
BOX_EPSILON = 0.9
VISCO_BOX_EPSILON = 0.8
#: The viscoelastic box in units of L_⊥(T0): unstable at first, stable again after ≈ 20
#: collisions per particle at φ = 0.2 (:func:`granulargas.theory.quasistatic.restabilisation`).
VISCO_BOX_FACTOR = 1.1


def box_runs(scale: str) -> list[BoxCheck]:
    """The boxes of section 2 at ``scale`` (:func:`granulargas.analysis.clustering.box_check`,
    each with its ``label`` and ``factor``; the viscoelastic one also with its
    ``restabilisation``)."""
    cfg = CLUSTERING[scale]
    phi = cfg["packing_fraction"]
    factors, ensemble, collisions = cfg["boxes"]
    crit = stability.critical(BOX_EPSILON, phi)
    rows = []
    for k, f in enumerate(factors):
        r = clustering.box_check(
            models.Constant(BOX_EPSILON), phi, f * crit.L_shear, ensemble=ensemble,
            collisions=collisions, seed=301 + k,
        )  # fmt: skip
        rows.append(dataclasses.replace(r, factor=f, label=f"constant ε = {BOX_EPSILON:g}"))
    delta = clustering.matched_delta(VISCO_BOX_EPSILON)
    visco = models.Viscoelastic(delta)
    l0 = stability.unstable_sizes(visco, phi)["shear"]["L"]
    r = clustering.box_check(visco, phi, VISCO_BOX_FACTOR * l0, ensemble=ensemble,
                             collisions=3.0 * collisions, seed=311)  # fmt: skip
    again = stability.restabilisation(delta, phi, r.box_length)["shear"]
    rows.append(dataclasses.replace(r, factor=VISCO_BOX_FACTOR,
                                    label=f"viscoelastic δ = {delta:.4f}",
                                    restabilisation=again))  # fmt: skip
    return rows


def clustering_runs(scale: str, out_dir=None, *, fresh: bool = False) -> dict:
    """Every run of the document: ``boxes`` (:func:`box_runs`), ``study`` and, where the scale
    has them, ``big`` (the :class:`~granulargas.analysis.clustering.ClusteringRun` s of
    :func:`granulargas.report.clustering.runs_of`). Each
    system's Dataset is kept under ``out_dir``/cache as the report keeps its runs
    (content-addressed netCDF, beside the GSD frames) and read back by a rerun with the same
    parameters and code unless ``fresh``: an interrupted full-size validation loses only the
    systems still running."""
    checks.choice("scale", scale, tuple(CLUSTERING))
    if out_dir is None:
        import tempfile

        out_dir = tempfile.mkdtemp(prefix="gg-clustering-")
    out = Path(out_dir)
    ctx = Context(out, scale, fresh=bool(fresh))
    big = study.config(scale, "big")
    t0 = time.monotonic()
    runs = {"boxes": box_runs(scale)}
    rows = study.runs_of(ctx, [study.config(scale)] if big is None else [study.config(scale), big])
    runs["study"] = rows[0]
    if big is not None:
        runs["big"] = rows[1]
    runs["wall_seconds"] = time.monotonic() - t0
    runs["reused"] = sum(r.reused for r in ctx.runs)
    return runs


def run_table(rows) -> list[str]:
    """Each system's run: its end in 𝒩 (mean of the runs) and T0/⟨T⟩ (of their mean T), and the
    wall time of all its runs."""
    header = ("system", "N", "runs", "until (of the homogeneous gas)", "end: 𝒩", "T0/⟨T⟩",
              "wall time")  # fmt: skip
    table = []
    for r in rows:
        ds = r.dataset
        key, value = r.until
        name = "𝒩" if key == "collisions" else "𝒯"
        table.append((r.label, r.n_particles, ds.attrs["ensemble"], f"{name} = {value:g}",
                      f"{float(ds.collisions_per_particle.values[-1]):.4g}",
                      f"{1.0 / float(ds.u.values[-1]):.3g}",
                      f"{float(ds.attrs['wall_seconds']) / 60.0:.1f} min"))  # fmt: skip
    return markdown(header, table, blank=True)


def _box_table(boxes) -> list[str]:
    """The table of section 2: each box's E_⊥ over the last third and its growth rate,
    EDMD against the linear theory."""
    header = ("system", "L/L_⊥(T0)", "N", "runs", "E_⊥ over the last third: EDMD", "theory",
              "verdict", "growth of ln E_⊥ per collision: EDMD", "theory",
              "EDMD/theory")  # fmt: skip
    table = []
    for r in boxes:
        lm = r.late_measured
        slope = r.slope_measured
        if slope is not None:
            ratio = slope.value / r.slope_theory
            lo, hi = r.window_collisions
            s_cells = (f"{slope.value:.4f} ± {slope.stderr:.4f} (𝒩 = {lo:.3g}–{hi:.3g})",
                       f"{r.slope_theory:.4f}",
                       f"{ratio:.3f} ± {slope.stderr / abs(r.slope_theory):.3f}")  # fmt: skip
        else:
            s_cells = ("—", "—", "—")
        table.append((r.label, f"{r.factor:g}", r.n_particles, lm.runs,
                      f"{lm.value:.3g} ± {lm.stderr:.2g}", f"{r.late_theory:.3g}",
                      sim.verdict(lm, r.late_theory), *s_cells))  # fmt: skip
    return markdown(header, table, blank=True)


def boxes_figure(boxes):
    """E_⊥(2π/L) of each box of section 2 against 𝒩, EDMD and the linear theory in one panel
    (:meth:`~granulargas.analysis.clustering.BoxCheck.plot`, colours C0, C1, …), with its
    legend. Returns the Figure."""
    from granulargas.analysis import plotting
    from granulargas.analysis.common import pyplot

    fig, ax = pyplot().subplots(1, 1, figsize=(7.5, 5))
    for k, r in enumerate(boxes):
        r.plot(ax, color=f"C{k}")
    plotting.legend(ax, frameon=True)
    fig.tight_layout()
    return fig


def _markdown(scale, runs, limits) -> str:
    boxes, rows = runs["boxes"], runs["study"]
    prov = io.provenance()
    cfg = CLUSTERING[scale]
    vis = boxes[-1]
    pk = vis.peak()
    again = vis.restabilisation
    lines = [
        "# Validation: clustering in EDMD against the linear theory",
        "",
        f"Scale `{scale}` (`granulargas validate clustering --scale {scale}`), granulargas "
        f"{prov['granulargas_version']}, git {prov['git_revision']}. Sizes: "
        "`granulargas.analysis.scales.CLUSTERING`.",
        "",
        "## 1. The linear theory",
        "",
        critical_table(),
        "",
        f"Limits (computed): elastic spheres have L_⊥ = {limits['elastic_L_shear']} and "
        f"L_∥ = {limits['elastic_L_heat']} (no instability); at ε = 1 − 10⁻⁶ the ratio "
        "k_⊥²/(1 − ε²) over its small-dissipation limit ω/(6ν) (elastic Enskog ν) is "
        f"{limits['small_dissipation_ratio']:.6f}. `docs/stability.md` has the equations and "
        "the tests that check them.",
        "",
        "## 2. EDMD in boxes around the critical size",
        "",
        f"φ = {cfg['packing_fraction']:g}. Constant ε = {BOX_EPSILON:g} in boxes of "
        f"{', '.join(f'{f:g}' for f in cfg['boxes'][0])} L_⊥, and the viscoelastic gas of mean "
        f"ε {VISCO_BOX_EPSILON:g} at T0 in a box of {VISCO_BOX_FACTOR:g} L_⊥(T0). E_⊥(2π/L) is "
        "the transverse flow energy at the smallest wave number over equipartition; the linear "
        "theory is `stability.shear_energy` (thermal noise by fluctuation–dissipation, y(0) = 1).",
        "",
        "![boxes](clustering_boxes.png)",
        "",
        *_box_table(boxes),
        f"The viscoelastic box: the theory has it stable again at 𝒩 = "
        f"{again.collisions_per_particle:.3g} (𝒯 = {again.temperature_time:.3g}); its E_⊥ peaks "
        f"at {pk['theory']:.3g} near 𝒩 = {pk['theory_collisions']:.3g} and falls to "
        f"{pk['last_theory']:.3g} by the end. EDMD: peak {pk['measured']:.3g} ± "
        f"{pk['measured_stderr']:.2g} near 𝒩 = {pk['measured_collisions']:.3g}, last "
        f"{pk['last']:.3g}.",
        "",
        "## 3. The study: constant ε against the matched viscoelastic gas",
        "",
        f"N = {cfg['n']}, {cfg['ensemble']} runs per system, φ = {cfg['packing_fraction']:g}; "
        f"everything in this document ran in {runs['wall_seconds'] / 60.0:.1f} min of wall "
        f"time, the systems {study.WORKERS} at a time ({runs.get('reused', 0)} of them read back "
        "from `cache/`; the wall times below are each system's own, when it was computed).",
        "",
        *run_table(rows),
        *study.theory_table(rows),
        "![onset](clustering_onset.png)",
        "",
        *study.onset_table(rows),
        *study.transient_table(rows),
        *_slices_lines(rows, "clustering_slices"),
        *study.verdict_lines(rows),
    ]
    if runs.get("big"):
        big = runs["big"]
        lines += [
            f"### 3.1 N = {big[0].n_particles}",
            "",
            f"{big[0].shear.members} run(s) per system, box L = {big[0].box_length:.3g} σ.",
            "",
            *run_table(big),
            *study.onset_table(big),
            *study.transient_table(big),
            *_slices_lines(big, "clustering_slices_big"),
        ]
    return "\n".join(lines) + "\n"


def _slices_lines(rows, stem) -> list[str]:
    if not clustering.slice_panels(rows):
        return []
    return [
        f"![density slices]({stem}.png)",
        "",
        "Density in a slab of L/4 through the box (member 0 of each system) at the first "
        "recorded time past each 𝒩 of the titles (an empty panel: a time that run did not "
        "reach, its end written in it); GSD frames of the same moments are in `cache/`, for "
        "OVITO.",
        "",
    ]


def limits() -> dict:
    """The limits quoted in section 1, computed."""
    el = stability.critical(1.0, 0.2)
    eps = 1.0 - 1e-6
    c = stability.critical(eps, 0.2)
    # ω/(6ν) in σ⁻², ν = η_Enskog/(m n): the small-dissipation limit of k_⊥²/(1 − ε²)
    from granulargas.theory import dense

    n = 6.0 * 0.2 / math.pi
    omega = 4.0 * math.sqrt(math.pi) * dense.g2_carnahan_starling(0.2) * n
    nu = dense.enskog_viscosity(0.2) * 5.0 / (16.0 * math.sqrt(math.pi)) / n
    return {
        "elastic_L_shear": el.L_shear,
        "elastic_L_heat": el.L_heat,
        "small_dissipation_ratio": c.k_shear**2 / (1.0 - eps * eps) / (omega / (6.0 * nu)),
    }


def report_clustering(out_dir, scale="small", *, fresh: bool = False):
    """Run everything at ``scale`` (reusing the finished systems under ``out_dir``/cache
    unless ``fresh``) and write ``clustering.md``, ``clustering.json`` and the figures into
    ``out_dir``. Returns the path of ``clustering.md``."""
    checks.choice("scale", scale, tuple(CLUSTERING))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return write_report(out, scale, clustering_runs(scale, out, fresh=fresh))


def write_report(out_dir, scale, runs) -> Path:
    """The figures, ``clustering.json`` and ``clustering.md`` from :func:`clustering_runs`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = {"clustering_boxes": boxes_figure(runs["boxes"]),
               "clustering_onset": study.onset_figure(runs["study"])}  # fmt: skip
    for part, stem in (("study", "clustering_slices"), ("big", "clustering_slices_big")):
        panels = clustering.slice_panels(runs.get(part, []), study.SLICES_AT)
        if panels:
            figures[stem] = study.slices_figure(panels)
    for stem, fig in figures.items():
        fig.savefig(out / f"{stem}.png", dpi=130)
        pyplot().close(fig)
    lim = limits()
    data = {
        "scale": scale,
        "sizes": CLUSTERING[scale],
        "limits": lim,
        "boxes": [_box_json(r) for r in runs["boxes"]],
        "study": [_study_json(r) for r in runs["study"]],
        "big": [_study_json(r) for r in runs.get("big", [])],
        "wall_seconds": runs.get("wall_seconds"),
        **io.provenance(),
    }
    io.write_text(out / "clustering.json", json.dumps(data, indent=1, default=_json))
    path = out / "clustering.md"
    io.write_text(path, _markdown(scale, runs, lim))
    return path


def _box_json(r: BoxCheck) -> dict:
    """What clustering.json keeps of a box (the datasets and the series stay out; the window
    of the slopes and the restabilisation where the box has them)."""
    out = {"n_particles": r.n_particles, "box_length": r.box_length,
           "late_measured": r.late_measured, "late_theory": r.late_theory,
           "slope_measured": r.slope_measured, "slope_theory": r.slope_theory}  # fmt: skip
    if r.window_collisions is not None:
        out["window_collisions"] = r.window_collisions
    out |= {"factor": r.factor, "label": r.label, "mode": "shear"}
    if r.restabilisation is not None:
        out["restabilisation"] = r.restabilisation
    return out | {"peak": r.peak()}


#: What clustering.json keeps of a study run (the datasets stay out).
_STUDY_KEYS = ("label", "epsilon", "viscoelastic", "box_length", "n_particles", "L_shear",
               "L_heat", "linear_onset", "restabilisation", "until")  # fmt: skip


def _restabilised(again) -> dict | None:
    """A run's restabilisation as clustering.json writes it: mode → ``collisions``,
    ``tau_T``, ``unstable_initially`` (None for constant ε)."""
    if again is None:
        return None
    return {m: {"collisions": r.collisions_per_particle, "tau_T": r.temperature_time,
                "unstable_initially": r.unstable_initially}
            for m, r in again.items()}  # fmt: skip


def _study_json(r) -> dict:
    ds = r.dataset
    out = {k: getattr(r, k) for k in _STUDY_KEYS}
    out["restabilisation"] = _restabilised(r.restabilisation)
    out |= {
        "end_collisions": float(ds.collisions_per_particle.values[-1]),
        "end_tau_T": 1.0 / float(ds.u.values[-1]),
        "wall_seconds": float(ds.attrs["wall_seconds"]),
    }
    return out | {k: getattr(r, k).__dict__ for k in ("shear", "density", "transient")}


def _json(x):
    if hasattr(x, "__dict__"):
        return x.__dict__
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return str(x)
