"""The validation documents: ``granulargas validate dsmc|edmd`` runs the analyses of
:mod:`granulargas.analysis.dsmc` and :mod:`granulargas.analysis.edmd` at a scale and writes
their figures, a JSON of every number and the Markdown tables of ``docs/validation.md``
(:func:`report_dsmc`, :func:`report_edmd`, :func:`write_edmd_report`).

The figures are the report's (:mod:`granulargas.report.dsmc`, :mod:`granulargas.report.edmd`
compose them from the results' panels), the table of the ⟨Δr²⟩ amplitudes is the report's
(:func:`granulargas.report.sonine.msd_amplitude_table`), and the order-3 check of the scaling
state is the report's :func:`granulargas.analysis.sonine.scaling_table`.

Layer 5 (report): imports the analysis and the layers below it.
"""

import numpy as np

from granulargas import checks
from granulargas.analysis import sonine as sonine_analysis
from granulargas.analysis.common import Runs, finish_figure, z_limit
from granulargas.analysis.dsmc import haff, self_diffusion_elastic, series_check, viscoelastic
from granulargas.analysis.edmd import (
    A2_TOLERANCE,
    DENSITY_VARIANCE_MAX,
    FLOW_MAX,
    S_K_MAX,
    U_TOLERANCE,
    edmd_elastic,
    edmd_haff,
    edmd_viscoelastic,
)
from granulargas.analysis.scales import DSMC_VALIDATION, EDMD_VALIDATION
from granulargas.report import dsmc as dsmc_report
from granulargas.report import edmd as edmd_report
from granulargas.report.sonine import msd_amplitude_table
from granulargas.report.tables import markdown
from granulargas.theory import kinetics


def _extremum(e) -> str:
    return f"{e[2]} {e[1]:+.4f} at t = {e[0]:.3g}" if e else "none"


def _or_dash(m, spec) -> str:
    return format(m, spec) if m is not None else "–"


def report_dsmc(out_dir, scale="small"):
    """Run :func:`~granulargas.analysis.dsmc.haff` and
    :func:`~granulargas.analysis.dsmc.viscoelastic` at ``scale`` and write figures, ``dsmc.json``
    and ``dsmc.md`` into ``out_dir``. Returns the path of ``dsmc.md``."""
    import json
    from pathlib import Path

    checks.choice("scale", scale, tuple(DSMC_VALIDATION))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = DSMC_VALIDATION[scale]
    h = haff(n=sc["haff"][0], ensemble=sc["haff"][1])
    finish_figure(dsmc_report.figure_haff(h), out / "dsmc_haff.png")
    sd = self_diffusion_elastic(**({} if scale == "full" else {"n": 5_000, "ensemble": 16}))
    extra = (0.2, 0.3)
    v = viscoelastic(n=sc["visco"][0], ensemble=sc["visco"][1], t_max=sc["t_max"])
    v += viscoelastic(deltas=extra, n=sc["visco"][0], ensemble=sc["visco"][1], t_max=1e4, seed=31)
    for r in v:
        finish_figure(dsmc_report.figure_viscoelastic(r), out / f"dsmc_delta_{r.delta}.png")
    data = {
        "scale": scale,
        "haff": [r.to_dict() for r in h],
        "self_diffusion_elastic": sd.to_dict(),
        "viscoelastic": [r.to_dict() for r in v],
        "attrs": {k: str(x) for k, x in h.first.dataset.attrs.items()},
    }
    (out / "dsmc.json").write_text(json.dumps(data, indent=1, default=str))
    lines = [
        f"Scale `{scale}`: constant ε N = {sc['haff'][0]} × {sc['haff'][1]} runs; viscoelastic "
        f"N = {sc['visco'][0]} × {sc['visco'][1]} runs.",
        "",
    ]
    lines += markdown(
        ["ε", "a2 DSMC (scaling state)", "first Sonine", "z", "theory (2nd-order eqs)",
         "a3 DSMC", "max dev. u/u_th"],
        (
            [r.epsilon, f"{r.a2:.5f}", f"{r.a2_first_sonine:.5f}",
             f"{r.a2.z(r.a2_first_sonine):+.1f}", f"{r.a2_theory_late:.5f}", f"{r.a3:.5f}",
             f"{r.u_ratio_max_dev:.2e} ({r.u_z_max:.1f} σ)"]
            for r in h
        ),
    )  # fmt: skip
    z = z_limit(sc["haff"][1], 2 * len(h))
    lines += [
        "",
        "Beyond the first Sonine approximation: the scaling state against the order-3 "
        "theory (quadratic) and a2 … a4; allowance = z σ + |S| (|a4| + z σ_a4), "
        f"z = {z:.2f}.",
        "",
    ]
    table = sonine_analysis.scaling_table(h, z)
    cells = []
    for r in h:
        c = table.at(epsilon=r.epsilon)
        row = [r.epsilon]
        for k, name in enumerate(("a2", "a3")):
            check = c.order3[name]
            row += [
                f"{getattr(c, name):.5f}",
                f"{c.theory['3 quadratic'][k]:+.5f}",
                f"{abs(check['difference']) / check['allowance']:.2f}",
            ]
        row += [
            f"{c.a4:.5f}",
            ", ".join(f"{x:+.5f}" for x in c.theory["4 quadratic"]),
            _or_dash(r.msd_ratio_ce4, ".4f"),
        ]
        cells.append(row)
    lines += markdown(
        ["ε", "a2 DSMC", "a2 order 3", "Δ/allowance", "a3 DSMC", "a3 order 3", "Δ/allowance",
         "a4 DSMC", "a2, a3, a4 order 4", "⟨Δr²⟩ increase / CE 4 terms"],
        cells,
    )  # fmt: skip
    lines += [
        "",
        "Viscoelastic, against the full theory of order 3: the largest |Δ| over the times, in σ, "
        "and the largest |Δ|/allowance (z σ + |S(t)| (|a4| + z σ_a4)).",
        "",
    ]
    cells = []
    for r in v:
        ds = r.dataset
        zt = z_limit(ds.attrs["ensemble"], 2 * (ds.sizes["t"] - 1) * len(v))
        worst = max(
            float(np.max(np.abs(c["difference"]) / c["allowance"]))
            for c in (
                series_check(ds, r.full3, r.full3_sensitivity, zt, name) for name in ("a2", "a3")
            )
        )
        cells.append([
            r.delta, f"{r.full3_a2_abs_max:.4f}", f"{r.full3_a2_z_max:.1f}",
            f"{r.full3_a3_abs_max:.4f}", f"{r.full3_a3_z_max:.1f}", f"{worst:.2f}",
            _or_dash(r.msd_ratio_ce4, ".4f"),
        ])  # fmt: skip
    lines += markdown(
        ["δ", "max abs Δa2", "in σ", "max abs Δa3", "in σ", "worst Δ/allowance",
         "⟨Δr²⟩ increase (t ≥ 100) / CE 4 terms"],
        cells,
    )  # fmt: skip
    lines += [""]
    lines += markdown(
        ["δ", "model", "max dev. u (rel.)", "in σ", "max dev. a2 (abs.)", "in σ",
         "first a2 extremum (theory)"],
        (
            [r.delta, m, f"{dev.u_rel_max:.2e}", f"{dev.u_z_max:.1f}", f"{dev.a2_abs_max:.4f}",
             f"{dev.a2_z_max:.1f}", _extremum(dev.first_extremum)]
            for r in v
            for m, dev in r.deviations.items()
        ),
    )  # fmt: skip
    lines += [""]
    cells = []
    for r in v:
        p = r.a2_at_paper_max
        if p is not None:
            cells.append([r.delta, f"{p.t:.3g}", f"{p.dsmc:.4f}", f"{p.paper:+.4f}",
                          f"{p.full:+.4f}", _extremum(r.dsmc_first_extremum)])  # fmt: skip
        else:
            cells.append([r.delta, "–", "–", "–", "–", _extremum(r.dsmc_first_extremum)])
    lines += markdown(["δ", "t", "a2 DSMC", "a2 paper", "a2 full", "DSMC first extremum"], cells)
    lines += _beyond_a2_tables(h, v)
    lines += [
        "",
        f"Elastic gas: D/D0 = {sd.D_over_D0:.4f}, τ_v = {sd.tau_v:.3f} τ_c(0) "
        f"(exponential VACF: 1.5), ballistic ⟨Δr²⟩/(2t²) = {sd.ballistic:.4f} at t = 0.01.",
        "",
    ]
    lines += markdown(
        ["δ", "D DSMC / D paper theory (t ≥ 100, from increments of ⟨Δr²⟩)", "/ full theory"],
        (
            [r.delta, f"{r.deviations['paper'].msd_ratio_late:.4f}",
             f"{r.deviations['full'].msd_ratio_late:.4f}"]
            for r in v
            if r.deviations["full"].msd_ratio_late is not None
        ),
    )  # fmt: skip
    path = out / "dsmc.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _beyond_a2_tables(h, v) -> list[str]:
    """The δ′ minimum of a2, the amplitudes of ⟨Δr²⟩ (eq. ``dRasym``) and f̃/φ against the
    Sonine series, from the runs of :func:`~granulargas.analysis.dsmc.haff` and
    :func:`~granulargas.analysis.dsmc.viscoelastic`."""
    lines = [
        "",
        "The minimum of a2 against δ′ = δ(2u)^{1/10} (DSMC: the ensemble mean, jackknife errors; "
        "theory: the last minimum of the full theory of order 2 and 3):",
        "",
    ]
    grid = np.geomspace(0.05, 1e7, 400)
    table = []
    for r in v:
        d = r.delta
        ms = sonine_analysis.measured_minimum(r.dataset, d)
        cells = []
        for order in (3, 2):
            th = kinetics.solve(d, grid, "full", order=order)
            m = sonine_analysis.late_minimum(grid, th.a2, d, th.u)
            cells.append(f"{m['delta_prime']:.4f}, {m['a2']:+.5f}" if m else "none")
            if order == 3:
                x_th = np.log(sonine_analysis.delta_prime(th.u, d))[::-1]
                at_th = float(np.interp(np.log(0.05), x_th, th.a2[::-1]))
        at = sonine_analysis.at_delta_prime(r.dataset, d, 0.05)
        cells.append(f"{at:.5f}, {at_th:+.5f}" if at is not None else "not reached")
        table.append([d, f"{2**0.1 * d:.4f}", f"{ms.delta_prime:.4f}, {ms.a2:.5f}", *cells])
    lines += markdown(
        ["δ", "δ′_0", "DSMC δ′, a2", "order 3 δ′, a2", "order 2 δ′, a2",
         "a2 at δ′ = 0.05: DSMC, order 3"],
        table,
    )  # fmt: skip
    lines += [
        "",
        "⟨Δr²⟩ from t = 5 τ0 on, fitted per run to A Δ(1 + t/τ0)^{1/6} + B Δ ln(1 + t/τ0) "
        "(eq. `dRasym`: A = 36 τ0, B = 6 τ0 δ K_D), and the same fit of the theories' ⟨Δr²⟩:",
        "",
        *msd_amplitude_table(v, 2001, validation=True),
        "",
        "f̃(c)/φ(c) in the scaling state (all snapshots with 𝒩 >= 20 of all runs; bins merged "
        "to >= 25 particles) against 1 + a2 S2 + a3 S3 + a4 S4 with the coefficients measured in "
        "the same snapshots: the largest deviation in Poisson errors below and above c = 2.5, and "
        "the last c with data:",
        "",
    ]
    table = []
    for r in h:
        ds = r.dataset
        keep = ds.collisions_per_particle.values >= 20
        res = sonine_analysis.distribution_ratio(ds, keep)
        dev = np.abs(res.ratio - res.measured) / res.error
        lo, hi = res.c < 2.5, res.c >= 2.5
        last = -2  # the top bin holds the whole remainder up to c_max
        table.append([
            r.epsilon, f"{dev[lo].max():.1f}", f"{dev[hi][:-1].max():.1f}", f"{res.c[last]:.2f}",
            f"{res.ratio[last]:.3f} ± {res.error[last]:.3f}", f"{res.measured[last]:.3f}",
        ])  # fmt: skip
    lines += markdown(
        ["ε", "max abs dev., c < 2.5", "max abs dev., c ≥ 2.5", "last bin (c)",
         "ratio there, DSMC", "series"],
        table,
    )  # fmt: skip
    return lines


def edmd_runs(scale):
    """The runs of ``granulargas validate edmd`` at ``scale``: the elastic runs (keyed by φ),
    the constant-ε runs (keyed by their number of particles) and the viscoelastic runs (keyed
    by δ)."""
    sc = EDMD_VALIDATION[scale]
    n_el, ens_el, c_el = sc["elastic"]
    n_d, ens_d = sc["dsmc"]
    elastic = edmd_elastic(n=n_el, ensemble=ens_el, collisions=c_el)
    haff_rows = [
        edmd_haff(n=n, ensemble=ens, collisions=c, dsmc_n=n_d, dsmc_ensemble=ens_d, seed=61 + k)
        for k, (n, ens, c) in enumerate(sc["haff"])
    ]
    n_v, ens_v, t_v = sc["visco"]
    kw = {"n": n_v, "ensemble": ens_v, "t_max": t_v, "dsmc_n": n_d, "dsmc_ensemble": ens_d}
    visco = [
        edmd_viscoelastic(delta=d, seed=71 + k, **kw) for k, d in enumerate(sc["visco_deltas"])
    ]
    return elastic, Runs("n_particles", haff_rows), Runs("delta", visco)


def _shear_cell(r) -> str:
    m = r.shear_mode
    if m.stable:
        got = m.measured_enhancement
        return f"stable: {got:.2f} (predicted {m.enhancement:.2f})" if got else "stable"
    got = m.measured_growth_per_collision
    g = f"{got:.4f}" if got else "–"
    return f"unstable: grows {g} per collision (predicted {m.growth_per_collision:.4f})"


def judged(deviation: str, z: float, z_max: float, within: bool, criterion: str) -> str:
    """A deviation with its verdict: ``deviation`` (formatted) is ``z`` standard errors from
    the reference; within statistics where ``z <= z_max`` (the Student-t/Bonferroni quantile of
    :func:`~granulargas.analysis.common.z_limit`); else significant, and then ``within`` says
    whether it meets the validation's ``criterion`` (a tolerance beyond statistics) or fails
    it."""
    if z <= z_max:
        return f"{deviation} ({z:.1f} σ ≤ {z_max:.1f}): agrees"
    verdict = f"within {criterion}" if within else f"**fails** ({criterion})"
    return f"{deviation} ({z:.1f} σ > {z_max:.1f}): significant; {verdict}"


def _relative(m, ref: float) -> str:
    return f"{m.value / ref:.4f} ± {m.stderr / ref:.4f}"


def _haff_table(rows) -> list[str]:
    """Constant ε: one column per run (box size)."""
    r0 = rows.first
    table = [
        ("homogeneous until: t, 𝒩", lambda r: f"{r.homogeneous_until.t:.4g}, "
         f"{r.homogeneous_until.collisions_per_particle:.1f}"),
        ("clustering (or vortices) after it", lambda r: "yes" if r.clustering_seen else "no"),
        ("u at the end of the regime", lambda r: f"{r.u_last:.2e}"),
        (f"shear mode at k = 2π/L (L_c = {r0.shear_mode.predicted['L_c']:.1f} σ)", _shear_cell),
        ("(1 − u)/(1 − u_theory) at 𝒩 = 1", lambda r: f"{r.initial_cooling:.4f}"),
        ("u/u_theory at the end of the regime", lambda r: f"{r.u_ratio_last:.4f}"),
        ("max |u/u_theory − 1| in the regime",
         lambda r: judged(f"{r.u_rel_max:.2e}", r.u_z_max, r.u_z_limit,
                          r.u_rel_max < U_TOLERANCE, f"{U_TOLERANCE:.0%}")),
        (f"−d ln u/d𝒩: EDMD / theory ({r0.cooling_per_collision_theory:.5f})",
         lambda r: _relative(r.cooling_per_collision, r.cooling_per_collision_theory)),
        ("collision frequency / Enskog's: EDMD / theory "
         f"R(a2) = {r0.collision_frequency_theory:.4f}",
         lambda r: _relative(r.collision_frequency, r.collision_frequency_theory)),
        (f"a2 (scaling state): EDMD (first Sonine {r0.a2_first_sonine:.5f})",
         lambda r: f"{r.a2:.5f}"),
        ("a2 (scaling state): DSMC, same 𝒩 window", lambda r: f"{r.a2_dsmc:.5f}"),
        ("a3 (scaling state): EDMD / DSMC", lambda r: f"{r.a3:.5f} / {r.a3_dsmc:.5f}"),
        ("dMSD/d ln t: fit window t", lambda r: f"{r.msd_window[0]:.3g}–{r.msd_window[1]:.3g}"),
        ("dMSD/d ln t: EDMD", lambda r: f"{r.msd_log_slope:.1f}"),
        ("dMSD/d ln t: DSMC", lambda r: f"{r.msd_log_slope_dsmc:.1f}"),
        ("dMSD/d ln t: theory (diffusion.msd)", lambda r: f"{r.msd_log_slope_theory:.1f}"),
        ("dMSD/d ln t: Maxwellian (msd_constant); t → ∞: "
         f"{r0.msd_log_slope_asymptotic_paper:.1f}",
         lambda r: f"{r.msd_log_slope_paper:.1f}"),
        ("TC-model elastic fraction (largest)", lambda r: f"{r.tc_elastic_fraction:.1e}"),
    ]  # fmt: skip
    head = [
        f"N = {r.n_particles} × {r.ensemble}, L = {r.shear_mode.predicted['box_length']:.0f} σ"
        for r in rows
    ]
    return markdown(
        [f"ε = {r0.epsilon}, φ = {r0.packing_fraction}", *head],
        ([label, *(f(r) for r in rows)] for label, f in table),
    )


def _edmd_markdown(scale, elastic, haff_rows, visco) -> str:
    sc = EDMD_VALIDATION[scale]
    e0 = elastic.first.dataset.attrs
    vd = visco.first.dataset.attrs
    lines = [
        f"Scale `{scale}`: elastic N = {e0['n_particles']} × {e0['ensemble']} runs per φ, "
        f"{sc['elastic'][2]:g} collisions per particle each; viscoelastic N = "
        f"{vd['n_particles']} × {vd['ensemble']}; DSMC references N = {sc['dsmc'][0]} × "
        f"{sc['dsmc'][1]}. Errors: standard errors over the runs. A largest deviation over "
        "the homogeneous regime is judged: it *agrees* when it is within z σ, z the Student-t "
        "quantile for the runs with a Bonferroni correction for the regime's times "
        "(false-alarm probability 10⁻³ in all); beyond it the deviation is *significant*, and "
        "then it is *within* the validation's tolerance for the velocity correlations that "
        "DSMC and the Boltzmann theory neglect, or *fails* it.",
        "",
    ]
    lines += markdown(
        ["φ", "ν / ν_Enskog(CS g2)", "same from the virial series", "Z", "Z_CS", "Z / Z_CS",
         "Z, virial series to B10 (tail bound)", "(Z − 1)/(4φ g2 ν/ν_E)", "D / D0"],
        (
            [r.packing_fraction, f"{r.frequency_ratio:.5f}", f"{r.frequency_ratio_virial:.5f}",
             f"{r.z:.5f}", f"{r.z_carnahan_starling:.5f}", f"{r.z_ratio:.5f}",
             f"{r.z_virial:.5f} ({r.z_virial_tail:.0e})", f"{r.virial_identity:.5f}",
             f"{r.D_over_D0:.4f}"]
            for r in elastic
        ),
    )  # fmt: skip
    lines += ["", *_haff_table(haff_rows), ""]
    cells = []
    for r in visco:
        hu = r.homogeneous_until
        u_dev, a2_dev = {}, {}
        for ref in ("dsmc", "full"):
            rel, z_max = getattr(r, f"u_vs_{ref}_rel_max"), getattr(r, f"z_limit_{ref}")
            u_dev[ref] = judged(f"{rel:.2e}", getattr(r, f"u_vs_{ref}_z_max"), z_max,
                                rel < U_TOLERANCE, f"{U_TOLERANCE:.0%}")  # fmt: skip
            a2_dev[ref] = judged(
                f"{getattr(r, f'a2_vs_{ref}_abs_max'):.4f}", getattr(r, f"a2_vs_{ref}_z_max"),
                z_max, getattr(r, f"a2_vs_{ref}_within"),
                f"{A2_TOLERANCE:.0%} of |a2| plus statistics",
            )  # fmt: skip
        cells.append([
            r.delta,
            f"{hu.t:.3g}, {hu.collisions_per_particle:.0f}"
            f"{' (clustering after)' if r.clustering_seen else ''}",
            f"{r.initial_cooling:.4f}", f"{r.u_vs_dsmc_last:.4f}", u_dev["dsmc"],
            f"{r.u_vs_full_last:.4f}", u_dev["full"], a2_dev["dsmc"], a2_dev["full"],
            f"{r.collision_frequency_late:.4f}",
        ])  # fmt: skip
    lines += markdown(
        ["δ", "homogeneous until (t, 𝒩)", "(1 − u)/(1 − u_full) at 𝒩 = 1", "u/u_DSMC (end)",
         "max dev. u vs DSMC", "u/u_full (end)", "max dev. u vs full", "max |Δa2| vs DSMC",
         "vs full", "ν/ν_E (last decade)"],
        cells,
    )  # fmt: skip
    lines += [""]
    lines += markdown(
        ["δ", "fit window t", "d ln MSD/d ln t: EDMD", "DSMC", "theory (full)", "t → ∞",
         "ΔMSD (t = 100 to end) EDMD/theory", "EDMD/DSMC", "DSMC/theory"],
        (
            [r.delta, f"{r.msd_window[0]:.3g}–{r.msd_window[1]:.3g}", f"{r.msd_exponent:.4f}",
             f"{r.msd_exponent_dsmc:.4f}", f"{r.msd_exponent_full:.4f}", "1/6",
             *(_or_dash(getattr(r, k), ".4f")
               for k in ("msd_ratio_full", "msd_ratio_dsmc", "msd_ratio_dsmc_full"))]
            for r in visco
        ),
    )  # fmt: skip
    return "\n".join(lines) + "\n"


def report_edmd(out_dir, scale="small"):
    """Run :func:`~granulargas.analysis.edmd.edmd_elastic`,
    :func:`~granulargas.analysis.edmd.edmd_haff` and
    :func:`~granulargas.analysis.edmd.edmd_viscoelastic` at ``scale``
    (:data:`~granulargas.analysis.scales.EDMD_VALIDATION`) and write figures, ``edmd.json`` and
    ``edmd.md`` into ``out_dir``
    (:func:`write_edmd_report`). Returns the path of ``edmd.md``."""
    checks.choice("scale", scale, tuple(EDMD_VALIDATION))
    return write_edmd_report(out_dir, scale, *edmd_runs(scale))


def write_edmd_report(out_dir, scale, elastic, haff_rows, visco):
    """Figures, ``edmd.json`` and ``edmd.md`` from analysed runs (the results of
    :func:`~granulargas.analysis.edmd.analyse_elastic`,
    :func:`~granulargas.analysis.edmd.analyse_haff`,
    :func:`~granulargas.analysis.edmd.analyse_viscoelastic`, as :func:`edmd_runs` keys them)."""
    import json
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    finish_figure(edmd_report.figure_elastic(elastic), out / "edmd_elastic.png")
    for r in haff_rows:
        finish_figure(edmd_report.figure_haff(r), out / f"edmd_haff_N{r.n_particles}.png")
    for r in visco:
        finish_figure(edmd_report.figure_viscoelastic(r), out / f"edmd_delta_{r.delta}.png")
    finish_figure(edmd_report.figure_msd(haff_rows.first, visco), out / "edmd_msd.png")
    data = {
        "scale": scale,
        "sizes": EDMD_VALIDATION.get(scale),
        "elastic": [r.to_dict() for r in elastic],
        "haff": [r.to_dict() for r in haff_rows],
        "viscoelastic": [r.to_dict() for r in visco],
        "thresholds": {
            "flow_max": FLOW_MAX,
            "s_k_max_over_s0": S_K_MAX,
            "density_variance_max_over_initial": DENSITY_VARIANCE_MAX,
        },
        "attrs": {
            "elastic": {k: str(x) for k, x in elastic.first.dataset.attrs.items()},
            "haff": [{k: str(x) for k, x in r.dataset.attrs.items()} for r in haff_rows],
            "viscoelastic": [{k: str(x) for k, x in r.dataset.attrs.items()} for r in visco],
        },
    }
    (out / "edmd.json").write_text(json.dumps(data, indent=1, default=str))
    path = out / "edmd.md"
    path.write_text(_edmd_markdown(scale, elastic, haff_rows, visco))
    return path
