"""The report's section on the paper's last claim (section 5): clustering is retarded for
viscoelastic particles, and the crossover from the homogeneous cooling state happens at similar
𝒯_c = T0/T where 𝒩_c differs (:func:`section`; the part ``clustering`` of
:func:`granulargas.report.reproduce`).

EDMD of constant ε against the viscoelastic gas of the same mean ε at T0, in boxes the linear
theory (:mod:`granulargas.theory.stability`) calls unstable; the onsets of the shear and
density instabilities with their errors over independent runs, against 𝒩 and 𝒯, against the
linear theory; whether the structures dissolve again; density slices and S(k, t). Sizes:
:data:`granulargas.analysis.scales.CLUSTERING`.

The runs are :class:`granulargas.analysis.clustering.ClusteringRun` s (:func:`runs_of`); the
section's tables (:func:`theory_table`, :func:`onset_table`, :func:`transient_table`) and its
verdict (:func:`verdict_lines`) are built here from them, and its figures composed here from
their panels (:func:`onset_figure`, :func:`structure_factor_figure`, :func:`slices_figure`);
``granulargas validate clustering`` (:mod:`granulargas.report.validation_clustering`) uses the
same.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from granulargas.analysis import clustering, onsets
from granulargas.analysis.clustering import ClusteringRun
from granulargas.analysis.common import Measured, ratio
from granulargas.analysis.scales import CLUSTERING
from granulargas.engines import driver
from granulargas.report import sim
from granulargas.report.context import cache_key, short_params
from granulargas.report.tables import markdown

#: The 𝒩 at which member 0 of each run adds a density slice (and a GSD frame).
SLICES_AT = (25.0, 60.0, 150.0, 350.0)


def _params(cfg, model, eps, seed) -> dict:
    kind = "viscoelastic" if hasattr(model, "delta") else "constant"
    return {
        "engine": "edmd-clustering",
        **model.to_dict(),
        "matched_epsilon": eps,
        "n": cfg["n"],
        "ensemble": cfg["ensemble"],
        "packing_fraction": cfg["packing_fraction"],
        "until": list(cfg["until"][kind]),
        "points": cfg["points"],
        "seed": seed,
        "slices_at": list(SLICES_AT),
    }


#: Systems run at once, one per core (the EDMD engine is serial and releases the GIL while it
#: advances; each run is seeded apart, so the results do not depend on this).
WORKERS = 2


def config(scale: str, part: str = "study") -> dict | None:
    """The sizes of ``part`` at ``scale``: ``"study"`` (the scale's
    :data:`~granulargas.analysis.scales.CLUSTERING` entry) or ``"big"`` (that entry with its
    ``big`` overrides; None where the scale has none)."""
    cfg = dict(CLUSTERING[scale])
    if part == "study":
        return cfg
    if part != "big":
        raise ValueError(f"part must be 'study' or 'big', got {part!r}")
    return None if cfg["big"] is None else cfg | dict(cfg["big"])


class _Job(NamedTuple):
    """One system to run: its index in its config, label, restitution model, matched ε, run
    parameters (the cache's), GSD path, and estimated cost (collisions of all its runs)."""

    index: int
    label: str
    model: object
    epsilon: float
    params: dict
    gsd: Path
    cost: float


def _jobs(ctx, cfg) -> list[_Job]:
    """The systems of ``cfg``."""
    jobs = []
    for k, (label, model, eps) in enumerate(clustering.systems(cfg["epsilons"])):
        visco = hasattr(model, "delta")
        seed = 181 + 2 * cfg["epsilons"].index(eps) + int(visco)
        params = _params(cfg, model, eps, seed)
        gsd = ctx.out / "cache" / f"edmd_clustering-{cache_key('edmd_clustering', params)}.gsd"
        key, value = params["until"]
        t_max = (clustering.time_for_collisions(model, value) if key == "collisions"
                 else clustering.time_for_temperature(model, value))  # fmt: skip
        cost = params["n"] * params["ensemble"] * driver.expected_collisions(model, t_max)
        jobs.append(_Job(k, label, model, eps, params, gsd, cost))
    return jobs


def _compute(job: _Job):
    """One system's run and its wall seconds."""
    params = job.params
    key, value = params["until"]
    t0 = time.monotonic()
    ds = clustering.run(
        job.model, params["n"], params["packing_fraction"], **{key: value},
        ensemble=params["ensemble"], seed=params["seed"], points=params["points"],
        slices_at=SLICES_AT, snapshots=job.gsd, progress=False,
    )  # fmt: skip
    return ds, time.monotonic() - t0


def runs_of(ctx, configs) -> list[list[ClusteringRun]]:
    """The analysed runs (:func:`granulargas.analysis.clustering.analyse`) of each system of
    each of ``configs`` (sizes as :func:`config` gives them), through the report's cache. The
    systems not in the cache run in one pool, :data:`WORKERS` at a time, the costliest first
    (by :func:`granulargas.engines.driver.expected_collisions` × N × ensemble: a longest-first
    schedule, so that the long N = 10⁶ run does not start last); each finished run is stored
    at once, in this thread (the netCDF files are written and read in the main thread only:
    HDF5 is not thread-safe)."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    jobs = [(c, job) for c, cfg in enumerate(configs) for job in _jobs(ctx, cfg)]
    todo = sorted((j for j in jobs if not ctx.cached("edmd_clustering", j[1].params)),
                  key=lambda j: -j[1].cost)  # fmt: skip
    datasets = {}
    if todo:
        for _, job in todo:
            ctx.say(f"edmd_clustering: computing {short_params(job.params)} ({WORKERS} at once)")
        workers = max(1, min(WORKERS, os.cpu_count() or 1, len(todo)))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_compute, job): (c, job) for c, job in todo}
            for future in as_completed(futures):
                c, job = futures[future]
                ds, wall = future.result()
                datasets[c, job.index] = ctx.dataset("edmd_clustering", job.params,
                                                     lambda d=ds: d, wall=wall)  # fmt: skip
    out: list[list[ClusteringRun]] = [[] for _ in configs]
    for c, job in jobs:
        ds = datasets.get((c, job.index))
        if ds is None:
            ds = ctx.dataset("edmd_clustering", job.params, lambda j=job: _compute(j)[0])
        run = clustering.analyse(
            ds, job.model, job.epsilon, label=job.label, index=job.index // 2,
            until=job.params["until"], gsd=job.gsd if job.gsd.exists() else None,
        )  # fmt: skip
        out[c].append(run)
    return out


def runs(ctx, cfg=None, n=None, ensemble=None, epsilons=None) -> list[ClusteringRun]:
    """:func:`runs_of` of one config: the scale's study, or ``cfg``;
    ``n``/``ensemble``/``epsilons`` override its sizes."""
    cfg = dict(config(ctx.scale) if cfg is None else cfg)
    for key, value in (("n", n), ("ensemble", ensemble), ("epsilons", epsilons)):
        if value is not None:
            cfg[key] = value
    return runs_of(ctx, [cfg])[0]


def _geo(x: Measured | None) -> str:
    """A geometric mean e^{⟨ln x⟩} and its factor of error e^{stderr}."""
    if x is None or not math.isfinite(x.value):
        return "—"
    if not math.isfinite(x.stderr):
        return f"{math.exp(x.value):.3g}"
    return f"{math.exp(x.value):.3g} ×/÷ {math.exp(x.stderr):.2f}"


def _m(x: Measured, spec: str = ".3g") -> str:
    if x is None or not math.isfinite(x.value):
        return "—"
    if not math.isfinite(x.stderr):
        return f"{x.value:{spec}}"
    return f"{x.value:{spec}} ± {x.stderr:{spec}}"


def theory_table(rows) -> list[str]:
    """The subsection on the linear theory of the onset: its prose and the table of each
    run's critical box sides at T0, its box against them, and when each mode is stable again
    (:class:`~granulargas.analysis.clustering.ClusteringRun` s ``rows``)."""
    phi = rows[0].packing_fraction
    lines = [
        "### The linear theory of the onset",
        "",
        "The homogeneous cooling state is linearly unstable to transverse flow (the shear "
        "mode: vortices) for wave numbers below k_⊥ and to density (the heat mode: clusters) "
        "below k_∥ (`granulargas.theory.stability`: the Enskog–Navier–Stokes equations with "
        "the transport coefficients of Garzó & Dufty, PRE 59, 5895 (1999); definitions and "
        "checks in `docs/stability.md`). A periodic box of side L is unstable to a mode when "
        "2π/L < k_c, i.e. L > L_c = 2π/k_c. Per collision the rates of constant ε do not "
        "change as the gas cools; for viscoelastic spheres ε → 1 as T falls, L_c grows, and "
        "a box becomes stable again.",
        "",
    ]

    def again(r, mode):
        if r.restabilisation is None:
            return "never (constant ε)"
        x = r.restabilisation[mode]
        if not x.unstable_initially:
            return "stable from the start"
        if not math.isfinite(x.collisions_per_particle):
            return "not before 10³⁰ τ_c(0)"
        return f"{x.collisions_per_particle:.3g} ({x.temperature_time:.3g})"

    header = (f"system (φ = {phi:g})", "L_⊥ at T0 [σ]", "L_∥ at T0 [σ]", "box L [σ]", "L/L_⊥",
              "L/L_∥", "shear stable again at 𝒩 (𝒯)", "heat stable again at 𝒩 (𝒯)")  # fmt: skip
    table = [
        (r.label, f"{r.L_shear:.3g}", f"{r.L_heat:.3g}", f"{r.box_length:.3g}",
         f"{r.box_length / r.L_shear:.2f}", f"{r.box_length / r.L_heat:.2f}",
         again(r, "shear"), again(r, "heat"))
        for r in rows
    ]  # fmt: skip
    return [*lines, *markdown(header, table, blank=True)]


def onset_table(rows) -> list[str]:
    """The table of each run's shear and density onsets, 𝒩_c and 𝒯_c, against the linear
    theory's 𝒩_c."""
    header = ("system", "runs", "shear onset 𝒩_c", "shear onset 𝒯_c", "linear theory 𝒩_c",
              "verdict", "density onset 𝒩_c", "density onset 𝒯_c")  # fmt: skip
    table = []
    for r in rows:
        sh, de = r.shear, r.density
        v = sim.verdict(sh.collisions, r.linear_onset) if sh.crossed >= 2 else "—"
        table.append((r.label, sh.members, f"{_m(sh.collisions)} ({sh.crossed})",
                      _geo(sh.ln_tau_T), f"{r.linear_onset:.3g}", v,
                      f"{_m(de.collisions)} ({de.crossed})", _geo(de.ln_tau_T)))  # fmt: skip
    return markdown(header, table, blank=True)


def transient_table(rows) -> list[str]:
    """The table of each run's clusters: how many runs formed them, their peak, whether they
    fell back for good, and the largest cluster."""
    header = ("system", "runs with clusters (count variance, cells ≈ 4σ, ≥ 2 × initial)",
              "its peak / initial", "𝒩 at the peak …", "… fallen to half its excess: runs", "𝒩",
              "𝒯", "largest cluster: at the peak of the count variance", "at the end")  # fmt: skip
    table = []
    for r in rows:
        tr = r.transient
        ds = r.dataset
        initial = tr.level / 2.0
        peak = Measured(tr.peak.value / initial, tr.peak.stderr / initial, tr.peak.runs)
        t = ds.t.values
        n_peak = float(np.interp(tr.t_peak.value, t, ds.collisions_per_particle.values))
        big = ds.largest_cluster_fraction.values
        big_peak = float(np.interp(tr.t_peak.value, t, big))
        table.append((r.label, f"{tr.formed} of {tr.members}", _m(peak), f"{n_peak:.3g}",
                      tr.fell, _m(tr.collisions_end), _m(tr.tau_T_end), f"{big_peak:.3g}",
                      f"{big[-1]:.3g}"))  # fmt: skip
    return markdown(header, table, blank=True)


#: The most runs per system :func:`runs_to_decide` looks at.
MAX_RUNS = 10_000


def runs_to_decide(z: float, runs: int) -> int | None:
    """The fewest runs per system at which a difference measured at ``z`` standard errors from
    ``runs`` runs would pass the agreement bound (:func:`granulargas.report.sim.agreement_bound`:
    Student's t with runs − 1 degrees of freedom at the 3σ probability), were the difference and the
    run-to-run scatter as measured: the standard errors fall as 1/√runs, so z grows as √runs while
    the bound falls towards 3. None beyond :data:`MAX_RUNS` (z = 0: never)."""
    if not math.isfinite(z) or runs < 2:
        return None
    k = runs
    while k <= MAX_RUNS:
        if abs(z) * math.sqrt(k / runs) > sim.agreement_bound(k):
            return k
        k += 1 if k < 100 else max(1, k // 50)
    return None


def difference(z: float, runs: int) -> str:
    """The verdict on a viscoelastic/constant ratio at ``z`` standard errors from 1 (the
    fewer runs of the two that crossed: ``runs``): later (retarded) or earlier where |z| is
    beyond the agreement bound, else undecided at this size, with the runs per system that
    would decide (:func:`runs_to_decide`). A z within a bound of 19 (3 runs) says nothing
    of a difference, so it is not called "no difference"."""
    bound = sim.agreement_bound(runs)
    if math.isnan(z):
        return f"undecided: no standard error from {runs} runs"
    if abs(z) > bound:
        late = "later (retarded)" if z > 0 else "earlier"
        return f"{late}: z = {z:+.1f}, bound {bound:.1f}"
    k = runs_to_decide(z, runs)
    need = (f"about {k} runs per system would decide it" if k is not None
            else f"more than {MAX_RUNS} runs per system would be needed to decide it")  # fmt: skip
    return f"undecided at {runs} runs: z = {z:+.1f} within the bound {bound:.1f}; {need}"


def verdict_lines(rows) -> list[str]:
    """The verdict: per ε the viscoelastic/constant ratios of the onsets' 𝒩_c and 𝒯_c
    (:func:`difference`) and of the clusters, constant ε against constant ε, and the rule
    (the runs paired by :func:`granulargas.analysis.clustering.pairs`)."""
    lines = ["### Verdict", ""]
    pairs = clustering.pairs(rows)
    for const, visco in pairs:
        for name in ("shear", "density"):
            a, b = getattr(visco, name), getattr(const, name)
            if a.crossed < 2 or b.crossed < 2:
                lines.append(
                    f"* ε = {const.epsilon:g}, {name} onset: too few runs crossed "
                    f"({a.crossed} viscoelastic, {b.crossed} constant) for a ratio."
                )
                continue
            rn = ratio(a.collisions, b.collisions)
            lr = onsets.log_ratio(a, b)
            m = min(a.crossed, b.crossed)
            zn = (rn.value - 1.0) / rn.stderr if rn.stderr > 0 else math.nan
            zt = lr.value / lr.stderr if lr.stderr > 0 else math.nan
            lines.append(
                f"* ε = {const.epsilon:g}, {name} onset: viscoelastic/constant "
                f"𝒩_c ratio {_m(rn)} ({difference(zn, m)}); 𝒯_c ratio {_geo(lr)} "
                f"({difference(zt, m)})."
            )
        tv, tc = visco.transient, const.transient
        # the excess of the count variance over its initial value (level = 2 × initial)
        ev = Measured(tv.peak.value - tv.level / 2.0, tv.peak.stderr, tv.peak.runs)
        ec = Measured(tc.peak.value - tc.level / 2.0, tc.peak.stderr, tc.peak.runs)
        big_v = float(visco.dataset.largest_cluster_fraction.values[-1])
        big_c = float(const.dataset.largest_cluster_fraction.values[-1])
        lines.append(
            f"* ε = {const.epsilon:g}, clusters: the peak excess of the count variance "
            f"(cells ≈ 4σ) of the viscoelastic gas is {_m(ratio(ev, ec))} of the "
            f"constant-ε gas's; the largest cluster at the end holds {big_v:.3g} of the "
            f"particles against {big_c:.3g}. Clusters formed in {tc.formed} of {tc.members} "
            f"constant-ε runs and fell back to half their excess for good (to the end of the "
            f"run) in {tc.fell}; viscoelastic: formed in {tv.formed} of {tv.members}, fell "
            f"back for good in {tv.fell}."
        )
    consts = [c for c, _ in pairs]
    if len(consts) >= 2 and all(c.shear.crossed >= 2 for c in consts):
        a, b = consts[0].shear, consts[1].shear
        lines.append(
            f"* Constant ε = {consts[0].epsilon:g} against {consts[1].epsilon:g} (the "
            f"paper's claim that 𝒯_c is similar where 𝒩_c differs): 𝒩_c ratio "
            f"{_m(ratio(a.collisions, b.collisions))}, 𝒯_c ratio "
            f"{_geo(onsets.log_ratio(a, b))} (shear onset)."
        )
    lines += [
        "",
        "The rule: a ratio differs from 1 where its |z| passes the agreement bound, Student's "
        "t with runs − 1 degrees of freedom at the two-sided probability of 3σ, 0.27 % "
        f"({sim.agreement_bound(3):.1f} for 3 runs, {sim.agreement_bound(8):.1f} for 8, 3 "
        'for many); within it the size is undecided, not "no difference". The runs per '
        "system that would decide are the fewest k at which |z| √(k/runs) (the same "
        "difference and run-to-run scatter, the standard errors falling as 1/√k) passes the "
        "bound of k runs (`granulargas.report.clustering.runs_to_decide`).",
        "",
    ]
    return lines


# -- the figures, composed from the runs' panels -----------------------------------------------


def onset_figure(rows, *, grid_edge: float = 4.0):
    """The onset and the nonlinear stage of ``rows``
    (:class:`~granulargas.analysis.clustering.ClusteringRun` s), 2 × 4 panels
    (:meth:`~granulargas.analysis.clustering.ClusteringRun.plot_onset`): against 𝒩 (top) and
    𝒯 = T0/T (bottom), E_⊥ at the smallest wave number with the linear theory, S(2π/L) over
    Carnahan–Starling's S(0), the kinetic-energy fraction in the flow on cells of about
    ``grid_edge`` σ and the fraction of the particles in the largest cluster; one legend below
    (every panel shows the same systems in the same styles). Returns the Figure."""
    from granulargas.analysis import plotting
    from granulargas.analysis.common import pyplot

    fig, axes = pyplot().subplots(2, 4, figsize=(16, 8.8))
    for r, against in enumerate(("collisions", "tau_T")):
        for c, panel in enumerate(clustering.ONSET_PANELS):
            for run in rows:
                run.plot_onset(panel, axes[r, c], against=against, grid_edge=grid_edge)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), frameon=False,
               fontsize=plotting.LEGEND_FONTSIZE)  # fmt: skip
    return fig


def structure_factor_figure(rows, *, times: int = 4):
    """S(k) at ``times`` times of each of ``rows``, one panel each
    (:meth:`~granulargas.analysis.clustering.ClusteringRun.plot_structure_factor`), titled
    with its system. Returns the Figure."""
    from granulargas.analysis.common import pyplot

    fig, axes = pyplot().subplots(1, len(rows), figsize=(4.5 * len(rows), 4.2), squeeze=False)
    for ax, run in zip(axes[0], rows, strict=True):
        run.plot_structure_factor(ax, times=times)
        ax.set_title(run.label)
    fig.tight_layout()
    return fig


def slices_figure(panels):
    """Density slices side by side: ``panels``
    (:func:`~granulargas.analysis.clustering.slice_panels`) a list of rows, one per system, of
    :class:`~granulargas.analysis.clustering.SlicePanel` s at increasing times
    (:func:`~granulargas.analysis.clustering.plot_slice` each), with one colour bar. Returns
    the Figure."""
    from granulargas.analysis.common import pyplot

    nr, nc = len(panels), max(len(p) for p in panels)
    fig, axes = pyplot().subplots(nr, nc, figsize=(3.3 * nc, 3.4 * nr), squeeze=False)
    image = None
    for r, row in enumerate(panels):
        for c in range(nc):
            ax = axes[r, c]
            if c >= len(row):
                ax.set_xticks([])
                ax.set_yticks([])
                ax.set_axis_off()
                continue
            clustering.plot_slice(row[c], ax)
            if ax.images:
                image = ax.images[-1]
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.8, label="density / mean (slab of L/4)")
    return fig


def _until(until) -> str:
    """A run's end, ``("tau_T", 1e6)`` as "𝒯 = 10⁶", ``("collisions", 400.0)`` as "𝒩 = 400"."""
    key, value = until
    name = "𝒯" if key == "tau_T" else "𝒩"
    e = math.log10(value) if value > 0 else 0.5
    if value >= 1e4 and e == int(e):
        return f"{name} = 10{str(int(e)).translate(str.maketrans('0123456789', '⁰¹²³⁴⁵⁶⁷⁸⁹'))}"
    return f"{name} = {value:g}"


def _unreached(rows, panels) -> str:
    """The sentence on the empty panels of :func:`_slices` (none: "")."""
    sliced = [r for r in rows if "density_slice" in r.dataset]
    short = [r for r, p in zip(sliced, panels, strict=True) if any(q.density is None for q in p)]
    if not short:
        return ""
    which = ", ".join(
        f"{r.label} (run to the time of {_until(r.until)} of the homogeneous gas)"
        if r.until
        else r.label
        for r in short
    )
    return (
        " An empty panel is a time the run of its row did not reach, its end written in it: "
        f"{which} ended first, after fewer collisions than the others."
    )


def _slices(ctx, rows, stem) -> list[str]:
    """The density-slice figure of ``rows`` (member 0 of each) and where their GSD frames lie."""
    lines: list[str] = []
    panels = clustering.slice_panels(rows, SLICES_AT)
    if panels:
        import xarray as xr

        fig = slices_figure(panels)
        data = xr.Dataset(
            {
                f"slice_{k}": (
                    ("slice", f"sx_{k}", f"sy_{k}"),
                    r.dataset.density_slice.values,
                    {"long_name": r.label},
                )
                for k, r in enumerate(rows)
                if "density_slice" in r.dataset
            }
        )
        lines += [
            ctx.figure(fig, stem, data=data),
            "",
            "Density in a slab of thickness L/4 through the box (member 0), at the first "
            "recorded time each run passes the collisions per particle of the titles "
            f"({', '.join(f'{x:g}' for x in SLICES_AT)}).{_unreached(rows, panels)} GSD "
            "frames of the same moments, for OVITO: "
            + ", ".join(
                f"`{r.gsd.relative_to(ctx.out)}` ({r.label})" for r in rows if r.gsd is not None
            )
            + ".",
            "",
        ]
    return lines


def section(ctx) -> list[str]:
    """The section's Markdown lines (runs through the report's cache)."""
    cfg = config(ctx.scale)
    big = config(ctx.scale, "big")
    ctx.say("clustering: EDMD runs")
    rows, *more = runs_of(ctx, [cfg] if big is None else [cfg, big])
    ctx.say("clustering: theory and figures")
    n, ens, phi = cfg["n"], cfg["ensemble"], cfg["packing_fraction"]
    lines = [
        "## The paper's last claim: is clustering retarded for viscoelastic particles?",
        "",
        "Section 5 of the paper argues from ⟨Δr²⟩ in the temperature-based time "
        "𝒯 = T0/T that clustering may be retarded for viscoelastic particles, and that the "
        "crossover from the homogeneous cooling state happens at similar 𝒯_c where 𝒩_c "
        "differs. It does not test it; here EDMD does. Each constant ε is compared with the "
        "viscoelastic gas whose collisions at T0 have the same mean ε "
        "(`granulargas.analysis.clustering.matched_delta`), at the same φ and T0, in "
        f"{ens} independent runs of N = {n} at φ = {phi:g} each (scale `{ctx.scale}`). The "
        "collective fields are observed at every time (`structure=True`, definitions in "
        "`docs/clustering.md`).",
        "",
        "Definitions of the crossover: the **shear onset** is the first time the transverse "
        "flow energy at the smallest wave number, E_⊥(2π/L), reaches "
        f"{onsets.SHEAR_ONSET['factor']:g} times equipartition; the **density onset** the "
        f"first time S(2π/L) reaches {onsets.DENSITY_ONSET['factor']:g} times "
        "Carnahan–Starling's S(0); 𝒩_c and 𝒯_c = T0/T there, per run, then mean ± standard "
        "error over the runs that crossed (their number in brackets); 𝒯_c, which spans "
        "decades, as the geometric mean with its factor of error. (The paper writes "
        "𝒯_c = T(𝒩_c)/T0, the inverse of its own 𝒯: errata E9.) Whether structures "
        "dissolve is read from the count variance on cells of about 4σ: a run formed "
        "clusters when it reaches twice its initial value, and dissolved them when its "
        "excess falls back to half of its peak and stays there to the end of the run.",
        "",
    ]
    lines += theory_table(rows)
    fig = onset_figure(rows)
    lines += [
        "### Onset and growth against 𝒩 and 𝒯",
        "",
        ctx.figure(fig, "clustering_onset"),
        "",
        "Solid: constant ε; dashed: the matched viscoelastic gas; dotted and dash-dotted: the "
        "linear theory's E_⊥(2π/L) with thermal noise (`stability.shear_energy`). Ensemble "
        "means.",
        "",
        *onset_table(rows),
    ]
    fig = structure_factor_figure(rows)
    lines += [
        "### Structures",
        "",
        ctx.figure(fig, "clustering_structure_factor"),
        "",
    ]
    lines += _slices(ctx, rows, "clustering_slices")
    lines += [
        "### Do the structures dissolve again?",
        "",
        *transient_table(rows),
    ]
    lines += verdict_lines(rows)
    if big is not None:
        n_big, ens_big, eps_big = big["n"], big["ensemble"], big["epsilons"]
        big_rows = more[0]
        lines += [
            f"### N = {n_big}",
            "",
            f"{ens_big} run{'s' if ens_big > 1 else ''} of each system at ε = "
            f"{', '.join(f'{e:g}' for e in eps_big)}, the same φ, in a box of "
            f"L = {big_rows[0].box_length:.3g} σ (L/L_∥ = "
            f"{big_rows[0].box_length / big_rows[0].L_heat:.2f} for constant ε).",
            "",
            *onset_table(big_rows),
            *transient_table(big_rows),
            *_slices(ctx, big_rows, "clustering_slices_big"),
        ]
    return lines
