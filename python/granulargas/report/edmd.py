"""The report's part ``edmd``: viscoelastic and constant-ε gases by EDMD against DSMC and the
kinetic theory (:func:`section_edmd`), and the figures of the EDMD runs, composed from the
panels of :mod:`granulargas.analysis.edmd`'s results, that the report and ``granulargas
validate edmd`` both draw (:func:`figure_elastic`, :func:`figure_haff`,
:func:`figure_viscoelastic`, :func:`figure_msd`).

Layer 5 (report): imports the analysis and the layers below it.
"""

from __future__ import annotations

from dataclasses import dataclass

from granulargas import models
from granulargas.analysis import edmd as edmd_analysis
from granulargas.analysis import plotting
from granulargas.analysis.common import Runs, pyplot
from granulargas.analysis.scales import REPORT
from granulargas.engines import dsmc as dsmc_engine
from granulargas.report import sim
from granulargas.report.tables import markdown

#: The packing fraction of the report's EDMD runs, and the ε of its constant-ε run.
EDMD_PHI = 0.05
HAFF_EPSILON = 0.9


@dataclass(frozen=True)
class EdmdResults:
    """What :func:`section_edmd` hands to the conclusion table: the viscoelastic runs keyed
    by δ and the constant-ε run (:mod:`granulargas.analysis.edmd`'s results)."""

    visco: Runs[edmd_analysis.EdmdViscoelasticRun]
    haff: edmd_analysis.EdmdHaffRun


def edmd_run(ctx, model_params: dict, n, ensemble, times, seed, **options):
    """An EDMD ensemble (with the shear-mode indicator,
    :func:`granulargas.analysis.edmd.run_edmd`) at φ = :data:`EDMD_PHI` through the cache."""
    params = sim.run_params("edmd", model_params, n, ensemble, times, seed, EDMD_PHI, **options)
    model = models.from_dict(model_params)

    def compute():
        return edmd_analysis.run_edmd(
            n, EDMD_PHI, model, times, seed, ensemble, progress=ctx.bar, **options
        )

    return ctx.dataset("edmd", params, compute)


def prefixed(prefix: str, ds):
    """``ds`` with every variable and dimension (but t) prefixed, for merging datasets of
    different ensembles into one file."""
    ren = {v: f"{prefix}_{v}" for v in ds.data_vars}
    ren.update({d: f"{prefix}_{d}" for d in ds.dims if d != "t"})
    out = ds.rename(ren)
    out.attrs = {f"{prefix}_{k}": v for k, v in ds.attrs.items() if not isinstance(v, dict)}
    return out


def _run_data(run):
    """The data behind a figure of one EDMD run: EDMD and DSMC (prefixed), the theory's u, a2,
    𝒩 and ⟨Δr²⟩."""
    import xarray as xr

    data = xr.merge(
        [prefixed("edmd", run.dataset), prefixed("dsmc", run.dsmc)],
        compat="override",
        combine_attrs="drop_conflicts",
    )
    sol = run.theory
    data["theory_u"] = ("t", sol.u)
    data["theory_a2"] = ("t", sol.a2)
    data["theory_collisions_per_particle"] = ("t", sol.collisions_per_particle)
    data["theory_msd"] = ("t", run.theory_msd)
    return data


def _suptitle(fig, model: str, run) -> None:
    """The title of an EDMD figure: the model, φ and the sizes of both ensembles."""
    ds, ref = run.dataset, run.dsmc
    fig.suptitle(
        f"{model}, φ = {run.packing_fraction}: EDMD N = "
        f"{ds.attrs['n_particles']} × {ds.attrs['ensemble']}, DSMC N = "
        f"{ref.attrs['n_particles']} × {ref.attrs['ensemble']} (error bars: standard errors)"
    )


def figure_elastic(runs):
    """The elastic runs (:class:`granulargas.analysis.edmd.ElasticRun`) against φ: the
    collision frequency, Z and D, each against its theory. Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(1, 3, figsize=(14, 4))
    for ax, quantity in zip(axes, edmd_analysis.ELASTIC_PANELS, strict=True):
        edmd_analysis.plot_elastic(runs, quantity, ax)
    ds = runs.first.dataset
    fig.suptitle(
        f"Elastic EDMD, N = {ds.attrs['n_particles']}, {ds.attrs['ensemble']} runs per φ "
        "(error bars: standard errors)"
    )
    fig.tight_layout()
    return fig


def figure_haff(run):
    """A constant-ε run (:class:`granulargas.analysis.edmd.EdmdHaffRun`): u/u_theory, a2, the
    clustering indicators and dMSD/d ln t. Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(2, 2, figsize=(12, 8.4))
    run.plot_u(axes[0, 0])
    run.plot_a2(axes[0, 1])
    run.plot_indicators(axes[1, 0])
    run.plot_msd_slope(axes[1, 1])
    _suptitle(fig, f"Constant ε = {run.epsilon}", run)
    fig.tight_layout()
    return fig


def figure_viscoelastic(run):
    """A viscoelastic run (:class:`granulargas.analysis.edmd.EdmdViscoelasticRun`):
    u/u_full, a2 and the local exponent of ⟨Δr²⟩. Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(1, 3, figsize=(14, 4.6))
    run.plot_u(axes[0])
    run.plot_a2(axes[1])
    run.plot_msd_exponent(axes[2])
    _suptitle(fig, f"δ = {run.delta}", run)
    fig.tight_layout()
    return fig


def figure_msd(haff, visco):
    """⟨Δr²⟩: t^{1/6} (the viscoelastic runs ``visco``, log–log) against ln t (the
    constant-ε run ``haff``, linear in ln t). Returns the Figure (laid out)."""
    fig, axes = pyplot().subplots(1, 2, figsize=(12, 4.6))
    ax = axes[0]
    for k, r in enumerate(visco):
        r.plot_msd(ax, color=f"C{k}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
    ax.set_ylabel(r"⟨Δr²⟩ / ($D_0\,\tau_c(0)$)")
    ax.set_title(r"viscoelastic: ⟨Δr²⟩ → $t^{1/6}$")
    plotting.legend(
        ax,
        plotting.style_handle('theory, model="full"'),
        plotting.style_handle("DSMC", ls=":"),
        plotting.style_handle(r"$\propto t^{1/6}$", ls="--", lw=0.8),
        title="colour: δ", title_fontsize=plotting.LEGEND_FONTSIZE,
    )  # fmt: skip
    haff.plot_msd(axes[1])
    axes[1].set_title("constant ε: ⟨Δr²⟩ ∝ ln t")
    fig.tight_layout()
    return fig


def section_edmd(ctx) -> tuple[list[str], EdmdResults]:
    """Viscoelastic and constant-ε gases by EDMD (φ = 0.05) against DSMC and the kinetic
    theory, in the homogeneous regime; ⟨Δr²⟩ ∝ t^{1/6} against ln t."""
    import xarray as xr

    sc = REPORT[ctx.scale]
    n_v, ens_v, t_v, deltas = sc["edmd_visco"]
    n_h, ens_h, coll_h = sc["edmd_haff"]
    n_r, ens_r = sc["ref"]
    visco = []
    for k, d in enumerate(deltas):
        times = dsmc_engine.log_times(t_v, 48, t_min=0.05)
        ds = edmd_run(ctx, {"delta": d}, n_v, ens_v, times, seed=71 + k)
        ref = sim.dsmc_run(
            ctx, {"delta": d}, n_r, ens_r, times, seed=71 + k, phi=EDMD_PHI, name="dsmc-ref"
        )
        visco.append(edmd_analysis.analyse_viscoelastic(ds, ref))
    visco = Runs("delta", visco)
    times = edmd_analysis.haff_grid(HAFF_EPSILON, coll_h)
    ds = edmd_run(ctx, {"epsilon": HAFF_EPSILON}, n_h, ens_h, times, seed=61, tc=1e-5)
    ref = sim.dsmc_run(
        ctx, {"epsilon": HAFF_EPSILON}, n_r, ens_r, times, seed=61, phi=EDMD_PHI,
        name="dsmc-ref",
    )  # fmt: skip
    haff = edmd_analysis.analyse_haff(ds, ref, scaling_from=min(20.0, coll_h / 3))
    img_v = [
        ctx.figure(figure_viscoelastic(r), f"edmd_viscoelastic_delta_{r.delta}", _run_data(r))
        for r in visco
    ]
    img_h = ctx.figure(figure_haff(haff), f"edmd_constant_eps_{HAFF_EPSILON}", _run_data(haff))
    msd_data = xr.Dataset(
        {
            **{
                f"visco_{r.delta}_{k}": ("t_visco", v)
                for r in visco
                for k, v in (
                    ("edmd_msd", r.dataset.msd.values),
                    ("edmd_msd_stderr", r.dataset.msd_stderr.values),
                    ("dsmc_msd", r.dsmc.msd.values),
                    ("theory_msd", r.theory_msd),
                )
            },
            "const_edmd_msd": ("t_const", haff.dataset.msd.values),
            "const_edmd_msd_stderr": ("t_const", haff.dataset.msd_stderr.values),
            "const_dsmc_msd": ("t_const", haff.dsmc.msd.values),
            "const_theory_msd": ("t_const", haff.theory_msd),
        },
        coords={"t_visco": visco.first.dataset.t.values, "t_const": times},
    )
    img_msd = ctx.figure(figure_msd(haff, visco), "edmd_msd", msd_data)
    lines = [
        "## Event-driven molecular dynamics against DSMC and the theory",
        "",
        f"EDMD of hard spheres at φ = {EDMD_PHI} (the real dynamics, with velocity correlations "
        "and clustering) against DSMC (molecular chaos) and the kinetic theory "
        '(`model="full"` or the constant-ε theory). Comparisons use only the homogeneous '
        "regime (clustering indicators below their limits; grey: clustering). Error bars: "
        "standard errors over independent runs.",
        "",
        "### Viscoelastic particles",
        "",
        *[x for im in img_v for x in (im, "")],
    ]
    lines += markdown(
        [
            "δ", "N × runs", "homogeneous until t", "max abs(u/u_DSMC − 1)",
            "max abs(u/u_full − 1)", "max abs(a2 − a2_DSMC)", "MSD exponent: EDMD", "DSMC",
            "theory (same fit)", "window",
        ],
        (
            [
                r.delta, f"{r.n_particles} × {r.ensemble}", f"{r.homogeneous_until.t:.3g}",
                f"{r.u_vs_dsmc_rel_max:.2%}", f"{r.u_vs_full_rel_max:.2%}",
                f"{r.a2_vs_dsmc_abs_max:.2e}", f"{r.msd_exponent:.4f}",
                f"{r.msd_exponent_dsmc:.4f}", f"{r.msd_exponent_full:.4f}",
                f"{r.msd_window[0]:.3g}–{r.msd_window[1]:.3g}",
            ]
            for r in visco
        ),
    )  # fmt: skip
    h = haff
    lines += [
        "",
        f"### Constant ε = {HAFF_EPSILON}",
        "",
        img_h,
        "",
        *markdown(
            ["quantity", "EDMD", "DSMC", "theory"],
            [
                ["a2 (scaling state)", f"{h.a2:.5f}", f"{h.a2_dsmc:.5f}", f"{h.a2_theory:.5f}"],
                ["cooling per collision −d ln u/d𝒩", f"{h.cooling_per_collision:.5f}", "—",
                 f"{h.cooling_per_collision_theory:.5f}"],
                [f"dMSD/d ln t, t = {h.msd_window[0]:.3g}–{h.msd_window[1]:.3g}",
                 f"{h.msd_log_slope:.3f}", f"{h.msd_log_slope_dsmc:.3f}",
                 f"{h.msd_log_slope_theory:.3f}"],
                ["max abs(u/u_theory − 1), homogeneous regime", f"{h.u_rel_max:.2%}", "—", "—"],
            ],
        ),
        "",
        "### Self-diffusion: t^{1/6} against ln t",
        "",
        img_msd,
        "",
        "For viscoelastic particles ⟨Δr²⟩ grows as a power of t whose local exponent falls "
        "towards 1/6 only at t ≈ 1e7–1e8 τ_c(0); for constant ε it grows as ln t (a straight "
        "line on the log-t axis).",
    ]  # fmt: skip
    return lines, EdmdResults(visco=visco, haff=h)
