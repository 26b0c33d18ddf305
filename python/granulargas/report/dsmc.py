"""The report's part ``dsmc``: the paper's u(t) and a2(t) with DSMC ensembles on top
(:func:`section_dsmc`), and the figures of the DSMC validation runs that ``granulargas validate
dsmc`` writes (:func:`figure_haff`, :func:`figure_viscoelastic`), composed from the panels of
:mod:`granulargas.analysis.dsmc`'s results.

Layer 5 (report): imports the analysis and the layers below it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from granulargas.analysis import plotting
from granulargas.analysis.common import Runs, pyplot
from granulargas.analysis.scales import REPORT
from granulargas.engines import dsmc as dsmc_engine
from granulargas.report import sim
from granulargas.report.tables import markdown
from granulargas.theory import kinetics

#: The δ of the report's DSMC runs (seeds 11 + index).
DSMC_DELTAS = (0.01, 0.05, 0.1, 0.16)


@dataclass(frozen=True)
class DsmcRun:
    """One δ of :func:`section_dsmc`: the DSMC ensemble and the two order-2 kinetic models on
    its times (τ_c(0))."""

    key: ClassVar[str] = "delta"

    #: the dissipation parameter δ
    delta: float
    #: the DSMC result (variables on ``t``, members)
    dataset: object = field(repr=False)
    #: ``kinetics.solve(δ, t, "paper")`` and ``"full"``
    paper: object = field(repr=False)
    full: object = field(repr=False)


@dataclass(frozen=True)
class DsmcResults:
    """What :func:`section_dsmc` hands to the conclusion table: its runs, keyed by δ, and
    their observation times (τ_c(0), array)."""

    runs: Runs[DsmcRun]
    times: np.ndarray = field(repr=False)


def section_dsmc(ctx) -> tuple[list[str], DsmcResults]:
    """u(t) and a2(t) at δ = 0.01, 0.05, 0.1, 0.16: DSMC ensembles (bands: ± one standard error)
    on the kinetic theory, ``model="paper"`` and ``model="full"``. Returns the Markdown lines
    and the results (datasets, theories) for the conclusion table."""
    import matplotlib.pyplot as plt
    import xarray as xr

    n, ens, t_max = REPORT[ctx.scale]["dsmc"]
    times = dsmc_engine.log_times(t_max, 60, t_min=0.05)
    rows = []
    for k, d in enumerate(DSMC_DELTAS):
        ds = sim.dsmc_run(ctx, {"delta": d}, n, ens, times, seed=11 + k)
        rows.append(
            DsmcRun(
                delta=d,
                dataset=ds,
                paper=kinetics.solve(d, times, "paper"),
                full=kinetics.solve(d, times, "full"),
            )
        )
    runs = Runs("delta", rows)
    fig, axes = plt.subplots(3, 4, figsize=(15, 10.5), sharex=True)
    t = times[1:]
    for col, r in enumerate(runs):
        ds, p, f = r.dataset, r.paper, r.full
        u, ue, a2, a2e = (ds[v].values[1:] for v in ("u", "u_stderr", "a2", "a2_stderr"))
        ax = axes[0, col]
        ax.fill_between(t, u - ue, u + ue, color="k", alpha=0.35, lw=0)
        ax.plot(t, u, "k.", ms=3)
        ax.plot(t, p.u[1:], "C0-")
        ax.plot(t, f.u[1:], "C1--")
        ax.set_yscale("log")
        ax.set_title(f"δ = {r.delta}")
        ax = axes[1, col]
        ref = f.u[1:]
        ax.fill_between(t, (u - ue) / ref, (u + ue) / ref, color="k", alpha=0.35, lw=0)
        ax.plot(t, u / ref, "k.", ms=3)
        ax.plot(t, p.u[1:] / ref, "C0-")
        ax.axhline(1.0, color="C1", ls="--")
        ax = axes[2, col]
        ax.fill_between(t, a2 - a2e, a2 + a2e, color="k", alpha=0.35, lw=0)
        ax.plot(t, a2, "k.", ms=3)
        ax.plot(t, p.a2[1:], "C0-")
        ax.plot(t, f.a2[1:], "C1--")
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
        for ax in axes[:, col]:
            ax.set_xscale("log")
    axes[0, 0].set_ylabel(r"$u = T/T_0$")
    axes[1, 0].set_ylabel(r'$u\ /\ u_{\rm full}$  (model="full")')
    axes[2, 0].set_ylabel(r"$a_2$")
    fig.suptitle(
        f"The paper's u(t) and a2(t) with DSMC on top: N = {n}, {ens} independent runs per δ "
        "(bands: ± one standard error of the mean)"
    )
    from matplotlib.patches import Patch

    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.legend(
        handles=[
            plotting.style_handle("DSMC, mean of the runs", color="k", marker=".", ls="", ms=6),
            Patch(color="k", alpha=0.35, lw=0, label="DSMC ± one standard error"),
            plotting.style_handle('theory, model="paper"', color="C0"),
            plotting.style_handle('theory, model="full"', color="C1", ls="--"),
        ],
        loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=4, frameon=False, fontsize=12,
    )  # fmt: skip
    data = xr.Dataset(
        {
            **{
                f"{v}_{model}": (("delta", "t"), np.stack([getattr(getattr(r, model), v)
                                                          for r in runs]))
                for model in ("paper", "full")
                for v in ("u", "a2")
            },
            **{
                f"dsmc_{v}": (("delta", "t"), np.stack([r.dataset[v].values for r in runs]))
                for v in ("u", "u_stderr", "a2", "a2_stderr", "collisions_per_particle")
            },
        },
        coords={"delta": list(DSMC_DELTAS), "t": times},
        attrs={"n_particles": n, "ensemble": ens, "seeds": "11 + index of delta"},
    )  # fmt: skip
    img = ctx.figure(fig, "dsmc_u_a2", data=data)
    lines = [
        "## The paper's figures with DSMC on top",
        "",
        "Direct Simulation Monte Carlo of the homogeneous cooling state with the exact ε(v_imp) "
        f"(N = {n}, {ens} independent runs per δ). Bands: ± one standard error of the ensemble "
        'mean. `model="paper"`: the paper\'s equations (second order in δ and a2, misprints '
        'corrected); `model="full"`: the same equations with the exact ε, no expansion.',
        "",
        img,
        "",
        "Deviations from t = 1 τ_c(0) on (each run starts from a Maxwellian sampled with N "
        "particles, whose a2 is of the order of its sampling noise, while the theory starts "
        "from a2 = 0 exactly):",
        "",
    ]
    keep = times >= 1.0
    table = []
    for r in runs:
        ds = r.dataset
        cells = [r.delta]
        for model in (r.paper, r.full):
            cells.append(f"{np.max(np.abs(ds.u.values[keep] / model.u[keep] - 1)):.2%}")
        for model in (r.paper, r.full):
            cells.append(f"{np.max(np.abs(ds.a2.values[keep] - model.a2[keep])):.2e}")
        feats = kinetics.a2_features(times, r.full.a2)
        th = feats.extrema[0] if feats.extrema else None
        if th:
            i = int(np.argmin(np.abs(np.log(times[1:] / th[0])))) + 1
            cells.append(f"{th[0]:.3g}, {th[1]:+.4f} ({th[2]})")
            cells.append(
                f"{ds.a2.values[i]:+.4f} ± {ds.a2_stderr.values[i]:.4f} (t = {times[i]:.3g})"
            )
        else:
            cells += ["none", "—"]
        table.append(cells)
    lines += markdown(
        [
            "δ", "max abs(u/u_paper − 1)", "max abs(u/u_full − 1)", "max abs(a2 − a2_paper)",
            "max abs(a2 − a2_full)", "theory (full): first extremum of a2 (t, a2)",
            "DSMC a2 there (± s.e.)",
        ],
        table,
    )  # fmt: skip
    lines += [
        "",
        "docs/validation.md discusses each δ at full size.",
    ]
    for r in runs:
        ctx.write_data(r.dataset, f"dsmc_delta_{r.delta}")
    return lines, DsmcResults(runs=runs, times=times)


# ---------------------------------------------------------------------------------------------
# the figures of the validation runs (granulargas validate dsmc)
# ---------------------------------------------------------------------------------------------


def figure_haff(runs):
    """The constant-ε runs (:class:`granulargas.analysis.dsmc.HaffRun`, one colour each):
    u(t)(1 + t/τ_H)² and a2(𝒩), DSMC against the theory. Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(1, 2, figsize=(11, 4.2))
    for k, r in enumerate(runs):
        r.plot_u(axes[0], color=f"C{k}")
        r.plot_a2(axes[1], color=f"C{k}")
    axes[0].legend()
    axes[0].set_title("DSMC (points) and kinetic theory (lines)")
    axes[1].set_title("a2: theory (line), first Sonine (dotted), second Sonine (dash-dot)")
    fig.tight_layout()
    return fig


def figure_viscoelastic(run):
    """One viscoelastic run (:class:`granulargas.analysis.dsmc.ViscoelasticRun`): u/u_full,
    a2 and a3 against t, DSMC against the models. Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(1, 3, figsize=(15, 4.2))
    run.plot_u(axes[0])
    run.plot_a2(axes[1])
    run.plot_a3(axes[2])
    for ax in axes:
        ax.legend(fontsize=8)
    ds = run.dataset
    fig.suptitle(
        f"δ = {run.delta}: DSMC, N = {ds.attrs['n_particles']}, "
        f"{ds.attrs['ensemble']} runs (error bars: standard errors)"
    )
    fig.tight_layout()
    return fig
