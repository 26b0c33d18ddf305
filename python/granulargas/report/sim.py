"""The simulation parts of the reproduction (:func:`granulargas.report.reproduce`): the
paper's figures with DSMC ensembles on top, EDMD against DSMC and the kinetic theory, and the
paper's conclusion table with every entry measured.

Every measured number is a mean over independent ensemble members with its standard error
(:class:`granulargas.analysis.common.Measured`). A verdict compares it with the
kinetic theory's value of the *same* fit on the *same* times (the theory's local exponent at
finite t, not only its asymptote): **agrees** when |z| is within :func:`agreement_bound`
(3σ, widened by Student's t for the number of runs), **differs** otherwise. The paper's
asymptotic values are shown beside them.
"""

from __future__ import annotations

import math

import numpy as np

from granulargas import models, restitution
from granulargas.analysis import edmd as edmd_analysis
from granulargas.analysis import plotting
from granulargas.analysis.common import Measured, across_members, fit_slopes, member_values
from granulargas.analysis.scales import REPORT
from granulargas.engines import dsmc
from granulargas.report import paper
from granulargas.theory import diffusion, kinetics

DSMC_DELTAS = (0.01, 0.05, 0.1, 0.16)
EDMD_PHI = 0.05
HAFF_EPSILON = 0.9
#: Two-sided probability of a deviation beyond the agreement bound for a normal variable
#: (the 3σ level), kept for any number of runs by Student's t.
P_AGREE = math.erfc(3.0 / math.sqrt(2.0))


def agreement_bound(runs: int | None) -> float:
    """The |z| below which a measurement agrees with a prediction: 3 for a normal mean (runs
    unknown), else the same two-sided probability for Student's t with runs − 1 degrees of
    freedom (a standard error from 8 runs is itself uncertain: 4.5 instead of 3)."""
    from scipy import stats

    if runs is None or runs < 2:
        return 3.0
    return float(stats.t.isf(P_AGREE / 2.0, runs - 1))


def verdict(measured: Measured, predicted: float) -> str:
    """``**agrees**`` when |measured − predicted| is within :func:`agreement_bound` standard
    errors, else ``**differs**``; with z and the bound."""
    z = measured.z(predicted)
    bound = agreement_bound(measured.runs)
    word = "**agrees**" if abs(z) <= bound else "**differs**"
    return f"{word} (z = {z:+.1f}, bound {bound:.1f})"


def _run_params(engine, model_params, n, ensemble, times, seed, phi, **options) -> dict:
    """What a cached run is keyed by (:func:`granulargas.report.context.cache_key`)."""
    return {
        "engine": engine, **model_params, "n": n, "ensemble": ensemble, "times": times,
        "seed": seed, "packing_fraction": phi, **options,
    }  # fmt: skip


def dsmc_run(ctx, model_params: dict, n, ensemble, times, seed, phi=0.1, name="dsmc"):
    """A DSMC ensemble through the cache (``model_params``: ``{"delta": δ}`` or
    ``{"epsilon": ε}``)."""
    params = _run_params("dsmc", model_params, n, ensemble, times, seed, phi)
    model = models.from_dict(model_params)

    def compute():
        return dsmc.simulate(
            n, model, times, seed=seed, ensemble=ensemble, packing_fraction=phi,
            progress=ctx.bar,
        )  # fmt: skip

    return ctx.dataset(name, params, compute)


def _prefixed(prefix: str, ds):
    """``ds`` with every variable and dimension (but t) prefixed, for merging datasets of
    different ensembles into one file."""
    ren = {v: f"{prefix}_{v}" for v in ds.data_vars}
    ren.update({d: f"{prefix}_{d}" for d in ds.dims if d != "t"})
    out = ds.rename(ren)
    out.attrs = {f"{prefix}_{k}": v for k, v in ds.attrs.items() if not isinstance(v, dict)}
    return out


def _theory_vars(sol, prefix: str) -> dict:
    return {
        f"{prefix}_u": ("t", sol.u),
        f"{prefix}_a2": ("t", sol.a2),
        f"{prefix}_collisions_per_particle": ("t", sol.collisions_per_particle),
    }


# ---------------------------------------------------------------------------------------------
# DSMC on the paper's figures
# ---------------------------------------------------------------------------------------------


def section_dsmc(ctx) -> tuple[list[str], dict]:
    """u(t) and a2(t) at δ = 0.01, 0.05, 0.1, 0.16: DSMC ensembles (bands: ± one standard error)
    on the kinetic theory, ``model="paper"`` and ``model="full"``. Returns the Markdown lines
    and the results (datasets, theories) for the conclusion table."""
    import matplotlib.pyplot as plt
    import xarray as xr

    n, ens, t_max = REPORT[ctx.scale]["dsmc"]
    times = dsmc.log_times(t_max, 60, t_min=0.05)
    rows = []
    for k, d in enumerate(DSMC_DELTAS):
        ds = dsmc_run(ctx, {"delta": d}, n, ens, times, seed=11 + k)
        rows.append(
            {
                "delta": d,
                "dataset": ds,
                "paper": kinetics.solve(d, times, "paper"),
                "full": kinetics.solve(d, times, "full"),
            }
        )
    fig, axes = plt.subplots(3, 4, figsize=(15, 10.5), sharex=True)
    t = times[1:]
    for col, r in enumerate(rows):
        ds, p, f = r["dataset"], r["paper"], r["full"]
        u, ue, a2, a2e = (ds[v].values[1:] for v in ("u", "u_stderr", "a2", "a2_stderr"))
        ax = axes[0, col]
        ax.fill_between(t, u - ue, u + ue, color="k", alpha=0.35, lw=0)
        ax.plot(t, u, "k.", ms=3)
        ax.plot(t, p.u[1:], "C0-")
        ax.plot(t, f.u[1:], "C1--")
        ax.set_yscale("log")
        ax.set_title(f"δ = {r['delta']}")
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
                f"{v}_{s}": (("delta", "t"), np.stack([getattr(r[key], v) for r in rows]))
                for key, s in (("paper", "paper"), ("full", "full"))
                for v in ("u", "a2")
            },
            **{
                f"dsmc_{v}": (("delta", "t"), np.stack([r["dataset"][v].values for r in rows]))
                for v in ("u", "u_stderr", "a2", "a2_stderr", "collisions_per_particle")
            },
        },
        coords={"delta": list(DSMC_DELTAS), "t": times},
        attrs={"n_particles": n, "ensemble": ens, "seeds": "11 + index of delta"},
    )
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
        "| δ | max abs(u/u_paper − 1) | max abs(u/u_full − 1) | max abs(a2 − a2_paper) "
        "| max abs(a2 − a2_full) | theory (full): first extremum of a2 (t, a2) "
        "| DSMC a2 there (± s.e.) |",
        "|---|---|---|---|---|---|---|",
    ]
    keep = times >= 1.0
    for r in rows:
        ds = r["dataset"]
        cells = []
        for model in ("paper", "full"):
            cells.append(f"{np.max(np.abs(ds.u.values[keep] / r[model].u[keep] - 1)):.2%}")
        for model in ("paper", "full"):
            cells.append(f"{np.max(np.abs(ds.a2.values[keep] - r[model].a2[keep])):.2e}")
        feats = kinetics.a2_features(times, r["full"].a2)
        th = feats.extrema[0] if feats.extrema else None
        if th:
            i = int(np.argmin(np.abs(np.log(times[1:] / th[0])))) + 1
            cells.append(f"{th[0]:.3g}, {th[1]:+.4f} ({th[2]})")
            cells.append(
                f"{ds.a2.values[i]:+.4f} ± {ds.a2_stderr.values[i]:.4f} (t = {times[i]:.3g})"
            )
        else:
            cells += ["none", "—"]
        lines.append(f"| {r['delta']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "docs/validation.md discusses each δ at full size.",
    ]
    for r in rows:
        ctx.write_data(r["dataset"], f"dsmc_delta_{r['delta']}")
    return lines, {"rows": rows, "times": times}


# ---------------------------------------------------------------------------------------------
# EDMD against DSMC and the theory
# ---------------------------------------------------------------------------------------------


def _edmd_run(ctx, model_params: dict, n, ensemble, times, seed, **options):
    """An EDMD ensemble (with the shear-mode indicator) through the cache."""
    params = _run_params("edmd", model_params, n, ensemble, times, seed, EDMD_PHI, **options)
    model = models.from_dict(model_params)

    def compute():
        return edmd_analysis.run_edmd(
            n, EDMD_PHI, model, times, seed, ensemble, progress=ctx.bar, **options
        )

    return ctx.dataset("edmd", params, compute)


def _figure_from(ctx, plot, stem: str, data, *args) -> str:
    """A figure drawn by one of :mod:`granulargas.analysis.edmd`'s plotting functions, saved by
    the report (PNG, PDF) with ``data`` as its netCDF."""
    return ctx.figure(plot(*args), stem, data)


def _edmd_data(row, theory_msd_name="theory_msd"):
    import xarray as xr

    data = xr.merge(
        [_prefixed("edmd", row["dataset"]), _prefixed("dsmc", row["dsmc"])],
        compat="override",
        combine_attrs="drop_conflicts",
    )
    for k, v in _theory_vars(row["theory"], "theory").items():
        data[k] = v
    data["theory_msd"] = ("t", row[theory_msd_name])
    return data


def section_edmd(ctx) -> tuple[list[str], dict]:
    """Viscoelastic and constant-ε gases by EDMD (φ = 0.05) against DSMC and the kinetic
    theory, in the homogeneous regime; ⟨Δr²⟩ ∝ t^{1/6} against ln t."""
    sc = REPORT[ctx.scale]
    n_v, ens_v, t_v, deltas = sc["edmd_visco"]
    n_h, ens_h, coll_h = sc["edmd_haff"]
    n_r, ens_r = sc["ref"]
    visco = []
    for k, d in enumerate(deltas):
        times = dsmc.log_times(t_v, 48, t_min=0.05)
        ds = _edmd_run(ctx, {"delta": d}, n_v, ens_v, times, seed=71 + k)
        ref = dsmc_run(
            ctx, {"delta": d}, n_r, ens_r, times, seed=71 + k, phi=EDMD_PHI, name="dsmc-ref"
        )
        visco.append(edmd_analysis.analyse_viscoelastic(ds, ref))
    times = edmd_analysis.haff_grid(HAFF_EPSILON, coll_h)
    ds = _edmd_run(ctx, {"epsilon": HAFF_EPSILON}, n_h, ens_h, times, seed=61, tc=1e-5)
    ref = dsmc_run(
        ctx, {"epsilon": HAFF_EPSILON}, n_r, ens_r, times, seed=61, phi=EDMD_PHI,
        name="dsmc-ref",
    )  # fmt: skip
    haff = edmd_analysis.analyse_haff(ds, ref, scaling_from=min(20.0, coll_h / 3))
    img_v = [
        _figure_from(
            ctx,
            edmd_analysis.plot_edmd_viscoelastic,
            f"edmd_viscoelastic_delta_{r['delta']}",
            _edmd_data(r),
            r,
        )
        for r in visco
    ]
    img_h = _figure_from(
        ctx,
        edmd_analysis.plot_edmd_haff,
        f"edmd_constant_eps_{HAFF_EPSILON}",
        _edmd_data(haff),
        haff,
    )
    import xarray as xr

    msd_data = xr.Dataset(
        {
            **{
                f"visco_{r['delta']}_{k}": ("t_visco", v)
                for r in visco
                for k, v in (
                    ("edmd_msd", r["dataset"].msd.values),
                    ("edmd_msd_stderr", r["dataset"].msd_stderr.values),
                    ("dsmc_msd", r["dsmc"].msd.values),
                    ("theory_msd", r["theory_msd"]),
                )
            },
            "const_edmd_msd": ("t_const", haff["dataset"].msd.values),
            "const_edmd_msd_stderr": ("t_const", haff["dataset"].msd_stderr.values),
            "const_dsmc_msd": ("t_const", haff["dsmc"].msd.values),
            "const_theory_msd": ("t_const", haff["theory_msd"]),
        },
        coords={"t_visco": visco[0]["dataset"].t.values, "t_const": times},
    )
    img_msd = _figure_from(ctx, edmd_analysis.plot_edmd_msd, "edmd_msd", msd_data, haff, visco)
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
        "| δ | N × runs | homogeneous until t | max abs(u/u_DSMC − 1) | max abs(u/u_full − 1) "
        "| max abs(a2 − a2_DSMC) | MSD exponent: EDMD | DSMC | theory (same fit) | window |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in visco:
        lines.append(
            f"| {r['delta']} | {r['n_particles']} × {r['ensemble']} | "
            f"{r['homogeneous_until']['t']:.3g} | {r['u_vs_dsmc_rel_max']:.2%} | "
            f"{r['u_vs_full_rel_max']:.2%} | {r['a2_vs_dsmc_abs_max']:.2e} | "
            f"{r['msd_exponent']:.4f} | {r['msd_exponent_dsmc']:.4f} | "
            f"{r['msd_exponent_full']:.4f} | {r['msd_window'][0]:.3g}–{r['msd_window'][1]:.3g} |"
        )
    h = haff
    lines += [
        "",
        f"### Constant ε = {HAFF_EPSILON}",
        "",
        img_h,
        "",
        "| quantity | EDMD | DSMC | theory |",
        "|---|---|---|---|",
        f"| a2 (scaling state) | {h['a2']:.5f} | {h['a2_dsmc']:.5f} | {h['a2_theory']:.5f} |",
        f"| cooling per collision −d ln u/d𝒩 | {h['cooling_per_collision']:.5f} | — | "
        f"{h['cooling_per_collision_theory']:.5f} |",
        f"| dMSD/d ln t, t = {h['msd_window'][0]:.3g}–{h['msd_window'][1]:.3g} | "
        f"{h['msd_log_slope']:.3f} | {h['msd_log_slope_dsmc']:.3f} | "
        f"{h['msd_log_slope_theory']:.3f} |",
        f"| max abs(u/u_theory − 1), homogeneous regime | {h['u_rel_max']:.2%} | — | — |",
        "",
        "### Self-diffusion: t^{1/6} against ln t",
        "",
        img_msd,
        "",
        "For viscoelastic particles ⟨Δr²⟩ grows as a power of t whose local exponent falls "
        "towards 1/6 only at t ≈ 1e7–1e8 τ_c(0); for constant ε it grows as ln t (a straight "
        "line on the log-t axis).",
    ]
    return lines, {"visco": visco, "haff": haff}


# ---------------------------------------------------------------------------------------------
# the conclusion table
# ---------------------------------------------------------------------------------------------


def _member_slopes(x, y, keep) -> Measured:
    """Per member the least-squares slope of y against x over ``keep``; x is shared (1-D) or
    per member (2-D)."""
    y = np.atleast_2d(y)[:, keep]
    x = np.asarray(x)
    if x.ndim == 1:
        return across_members(fit_slopes(x[keep], y))
    x = x[:, keep]
    return across_members([fit_slopes(x[m], y[m])[0] for m in range(y.shape[0])])


def _halves(keep):
    idx = np.flatnonzero(keep)
    mid = idx.size // 2
    first, second = np.zeros_like(keep), np.zeros_like(keep)
    first[idx[: mid + 1]] = True
    second[idx[mid:]] = True
    return first, second


def _linearity(x, y, keep) -> Measured:
    """Per member the slope of y against x over the second half of ``keep`` divided by that
    over the first half (1 for a straight line, whatever its offset)."""
    a, b = _halves(keep)
    y = np.atleast_2d(y)
    x = np.asarray(x)
    xs = x if x.ndim == 2 else np.broadcast_to(x, y.shape)
    per = [
        fit_slopes(xs[m][b], y[m][b])[0] / fit_slopes(xs[m][a], y[m][a])[0]
        for m in range(y.shape[0])
    ]
    return across_members(per)


def _theory_linearity(x, y, keep) -> float:
    a, b = _halves(keep)
    return _theory_slope(x, y, b) / _theory_slope(x, y, a)


def _theory_slope(x, y, keep) -> float:
    return float(fit_slopes(np.asarray(x)[keep], np.asarray(y)[keep])[0])


def conclusion_measurements(dsmc_res: dict, edmd_res: dict) -> dict:
    """See ``_conclusion_measurements``; logs of the t = 0 entries (outside every fit
    window) are silenced."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _conclusion_measurements(dsmc_res, edmd_res)


def _conclusion_measurements(dsmc_res: dict, edmd_res: dict) -> dict:
    """Every entry of the paper's conclusion table (and of its two tables in 𝒩 and 𝒯) that a
    simulation can measure, with the theory's value of the same fit. Returns name →
    (measured, theory, paper's asymptotic value or None)."""
    out = {}
    # restitution law: C1 and C2 from the exact collision (fit of the exact ε at small β)
    g = restitution.series_coefficients("force", 4)
    out["C1"] = (float(-g[2]), restitution.c1(), None)
    out["C2"] = (float(g[4]), 0.6 * restitution.c1() ** 2, None)

    # viscoelastic DSMC at δ = 0.1 over the last decade of its run
    row = next(r for r in dsmc_res["rows"] if r["delta"] == 0.1)
    ds, th = row["dataset"], row["full"]
    t = ds.t.values
    late = (t >= t[-1] / 10) & (t > 0)
    lt = np.log(t)
    u_m = member_values(ds, "u")
    nc_m = member_values(ds, "collisions_per_particle")
    msd_m = member_values(ds, "msd")
    th_msd = diffusion.msd(th)
    out["visco_T_t"] = (
        _member_slopes(lt, np.log(u_m), late), _theory_slope(lt, np.log(th.u), late), -5 / 3,
    )  # fmt: skip
    # the functional forms: u^{-3/5} = 1 + t/τ0 at zero order (straight in t)
    out["visco_T_form"] = (
        _linearity(t, u_m ** (-0.6), late), _theory_linearity(t, th.u ** (-0.6), late), 1.0,
    )  # fmt: skip
    out["visco_T_N"] = (
        _member_slopes(np.log(nc_m), np.log(u_m), late),
        _theory_slope(np.log(th.collisions_per_particle), np.log(th.u), late),
        -10.0,
    )
    out["visco_msd_N"] = (
        _linearity(nc_m, msd_m, late),
        _theory_linearity(th.collisions_per_particle, th_msd, late),
        1.0,
    )
    out["visco_msd_TT"] = (
        _member_slopes(-np.log(u_m), np.log(msd_m), late),
        _theory_slope(-np.log(th.u), np.log(th_msd), late),
        0.1,
    )
    out["visco_msd_t_dsmc"] = (
        _member_slopes(lt, np.log(msd_m), late), _theory_slope(lt, np.log(th_msd), late), 1 / 6,
    )  # fmt: skip
    # a2(t): the first extremum (DSMC) against the theory's, and a2 there
    feats = kinetics.a2_features(t, th.a2)
    ext = feats.extrema[0] if feats.extrema else None
    if ext is not None:
        i = int(np.argmin(np.abs(np.log(t[1:] / ext[0])))) + 1
        out["visco_a2_extremum"] = (
            Measured(float(ds.a2.values[i]), float(ds.a2_stderr.values[i]),
                     int(ds.attrs["ensemble"])),
            float(th.a2[i]), None,
        )  # fmt: skip
        out["visco_a2_extremum_where"] = (float(t[i]), ext[2])
    # small parameter: 1 − u at t ≈ 1 τ_c(0) scales as δ (first order), δ = 0.01 → 0.05
    r1, r5 = (next(r for r in dsmc_res["rows"] if r["delta"] == d) for d in (0.01, 0.05))
    i = int(np.argmin(np.abs(t - 1.0)))
    loss1 = 1 - member_values(r1["dataset"], "u")[:, i]
    loss5 = 1 - member_values(r5["dataset"], "u")[:, i]
    k = min(loss1.size, loss5.size)
    out["delta_scaling"] = (
        across_members(np.log(loss5[:k] / loss1[:k]) / math.log(5.0)),
        math.log((1 - r5["full"].u[i]) / (1 - r1["full"].u[i])) / math.log(5.0),
        1.0,
    )
    # EDMD viscoelastic: the MSD exponent (the real dynamics)
    v = edmd_res["visco"][0]
    out["visco_msd_t_edmd"] = (v["msd_exponent"], v["msd_exponent_full"], 1 / 6)
    out["visco_msd_t_edmd_dsmc"] = (v["msd_exponent_dsmc"], v["msd_exponent_full"], 1 / 6)

    # constant ε (ε = 0.9, φ = 0.05): DSMC and EDMD in the scaling state
    h = edmd_res["haff"]
    eps = h["epsilon"]
    for eng, d in (("dsmc", h["dsmc"]), ("edmd", h["dataset"])):
        tt = d.t.values
        nc = d.collisions_per_particle.values
        scal = (nc >= h["scaling_from"]) & h["homogeneous"] & (tt > 0)
        lt = np.log(tt)
        u_m = member_values(d, "u")
        nc_m = member_values(d, "collisions_per_particle")
        msd_m = member_values(d, "msd")
        th = h["theory"]
        out[f"const_T_t_{eng}"] = (
            _member_slopes(lt, np.log(u_m), scal), _theory_slope(lt, np.log(th.u), scal), -2.0,
        )  # fmt: skip
        # Haff's law: u^{-1/2} = 1 + t/τ0' (straight in t); ⟨Δr²⟩ straight in ln t
        out[f"const_T_form_{eng}"] = (
            _linearity(tt, u_m ** (-0.5), scal), _theory_linearity(tt, th.u ** (-0.5), scal), 1.0,
        )  # fmt: skip
        out[f"const_msd_form_{eng}"] = (
            _linearity(lt, msd_m, scal), _theory_linearity(lt, h["theory_msd"], scal), 1.0,
        )  # fmt: skip
        out[f"const_T_N_{eng}"] = (
            _member_slopes(nc_m, np.log(u_m), scal),
            _theory_slope(th.collisions_per_particle, np.log(th.u), scal),
            -2.0 * (1 - eps**2),
        )
        out[f"const_a2_{eng}"] = (
            h["a2_dsmc"] if eng == "dsmc" else h["a2"], h["a2_theory"], "constant",
        )  # fmt: skip
        out[f"const_a2_drift_{eng}"] = (
            _member_slopes(nc_m, member_values(d, "a2"), scal),
            _theory_slope(th.collisions_per_particle, th.a2, scal),
            0.0,
        )
        out[f"const_msd_lnt_{eng}"] = (
            _member_slopes(lt, msd_m, scal), _theory_slope(lt, h["theory_msd"], scal),
            12.0 / ((1.0 + eps) * (1.0 - eps**2) / 6.0),
        )  # fmt: skip
        out[f"const_msd_N_{eng}"] = (
            _linearity(nc_m, msd_m, scal),
            _theory_linearity(th.collisions_per_particle, h["theory_msd"], scal),
            1.0,
        )
        # the magnitude of D: measured over the theory's, against the cooling correction
        # 1/(1 − ζτ_v/2) of D = (T/m)/(1/τ_v − ζ/2) (Brey et al. 2000), ζ from the measured
        # cooling per collision, τ_v = 3/(1 + ε) collision times (diffusion.tau_v_constant)
        slope = out[f"const_msd_lnt_{eng}"][0]
        ratio = Measured(slope.value / out[f"const_msd_lnt_{eng}"][1],
                         slope.stderr / out[f"const_msd_lnt_{eng}"][1], slope.runs)  # fmt: skip
        zeta_tau_v = -out[f"const_T_N_{eng}"][0].value * float(diffusion.tau_v_constant(1.0, eps))
        out[f"const_D_ratio_{eng}"] = (ratio, 1.0 / (1.0 - zeta_tau_v / 2.0), None)
        out[f"const_msd_lnTT_{eng}"] = (
            _member_slopes(-np.log(u_m), msd_m, scal),
            _theory_slope(-np.log(th.u), h["theory_msd"], scal),
            None,
        )
    return out


def _printed_verdict(printed: str, computed: float) -> str:
    """A printed decimal against the computed value: agrees when it is the computed value
    rounded to the printed digits."""
    digits = len(printed.split(".")[1]) if "." in printed else 0
    ok = round(computed, digits) == float(printed)
    return "**agrees**" if ok else f"**differs**: {computed:.{digits}f} rounded"


def _m(x, spec=".4f") -> str:
    return format(x, spec) if isinstance(x, Measured) else format(float(x), spec)


def section_conclusion(ctx, dsmc_res: dict, edmd_res: dict) -> list[str]:
    """The paper's conclusion table (and its tables in 𝒩 and 𝒯), each entry measured."""
    m = conclusion_measurements(dsmc_res, edmd_res)
    printed = paper.printed_values()
    c1_printed = printed["C1_conclusion"]
    c1_section2 = printed["C1"]
    c1_measured, c1_closed, _ = m["C1"]
    h = edmd_res["haff"]
    rows = []

    def add(group, claim_const, claim_visco, what, key, note=""):
        meas, theory, asym = m[key]
        v = verdict(meas, theory) if isinstance(meas, Measured) else ""
        asym_s = "—" if asym is None else (asym if isinstance(asym, str) else f"{asym:.4g}")
        rows.append(
            f"| {group} | {claim_const} | {claim_visco} | {what} | {_m(meas)} | {_m(theory)} | "
            f"{asym_s} | {v}{note} |"
        )

    lines = [
        "## The conclusion table of the paper, measured",
        "",
        "Each row: the paper's statement for ε = const and for ε = ε(v_imp), what is measured, "
        "the measurement (mean ± standard error over independent runs), the kinetic theory's "
        "value of the same fit on the same times, the paper's asymptotic value, and the "
        "verdict of measured against theory (**agrees**: within the bound, the two-sided 3σ "
        "probability of Student's t for the number of runs). Finite "
        "times: a local exponent is not yet its asymptote; the theory column says what it "
        "should be at these times. Viscoelastic rows: DSMC at δ = 0.1 over the last decade of "
        f"its run (to t = {dsmc_res['times'][-1]:.0e}) unless marked EDMD; constant ε = "
        f"{h['epsilon']} (φ = {h['packing_fraction']}) in its scaling state (𝒩 ≥ "
        f"{h['scaling_from']:g}, homogeneous regime)."
        + (
            " **Scale `small`: a few short runs, for the test suite; the verdicts are "
            "indicative only (use the default or full scale).**"
            if ctx is not None and getattr(ctx, "scale", None) == "small"
            else ""
        ),
        "",
        "| | ε = const (paper) | ε = ε(v_imp) (paper) | measured quantity | measured "
        "| theory, same fit | paper, asymptotic | verdict |",
        "|---|---|---|---|---|---|---|---|",
        f"| restitution | model parameter | ε = 1 − C1 β + C2 β² …, C1 = {c1_printed} "
        f"| C1 from the exact collision (fit, β → 0) | {c1_measured:.7f} | closed form "
        f"{c1_closed:.7f} | {c1_printed} | "
        f"{_printed_verdict(c1_printed, c1_closed)} (section 2 prints {c1_section2}; "
        "errata E1) |",
        f"| | | C2 = (3/5) C1² | C2 from the exact collision | {m['C2'][0]:.7f} | "
        f"{m['C2'][1]:.7f} | (3/5) C1² | "
        f"{'**agrees**' if abs(m['C2'][0] - m['C2'][1]) < 1e-6 else '**differs**'} |",
    ]
    lines += rows
    rows.clear()
    add("small parameter", "1 − ε², state-independent", "δ = A κ^{2/5} T0^{1/10}",
        "d ln(1 − u(t≈1))/d ln δ, δ = 0.01 → 0.05 (DSMC)", "delta_scaling")  # fmt: skip
    add("temperature", "T0 (1 + t/τ0')^{−2}", "", "const: d ln u/d ln t, DSMC", "const_T_t_dsmc")
    add("", "", "", "const: d ln u/d ln t, EDMD", "const_T_t_edmd")
    form = "slope in the second half of the window over the first (1: a straight line)"
    add("", "", "", f"const: u^{{−1/2}} against t, {form}, DSMC", "const_T_form_dsmc")
    add("", "", "", "const: the same, EDMD", "const_T_form_edmd")
    add("", "", "T0 (1 + t/τ0)^{−5/3}", "visco: d ln u/d ln t", "visco_T_t")
    add("", "", "", f"visco: u^{{−3/5}} against t, {form}", "visco_T_form")
    add("velocity distribution", "a2 = const", "", "const: a2, DSMC", "const_a2_dsmc")
    add("", "", "", "const: a2, EDMD (theory: its scaling-state value)", "const_a2_edmd")
    add("", "", "", "const: da2/d𝒩, DSMC", "const_a2_drift_dsmc")
    add("", "", "", "const: da2/d𝒩, EDMD", "const_a2_drift_edmd")
    if "visco_a2_extremum" in m:
        t_e, kind = m["visco_a2_extremum_where"]
        what = f"visco: a2 at the theory's first {kind} (t = {t_e:.3g})"
        add("", "", "a2 = a2(t), complicated", what, "visco_a2_extremum")
    add("self-diffusion", "⟨Δr²⟩ ∼ log t", "", "const: d⟨Δr²⟩/d ln t, DSMC", "const_msd_lnt_dsmc")
    add("", "", "", "const: d⟨Δr²⟩/d ln t, EDMD", "const_msd_lnt_edmd")
    add("", "", "", f"const: ⟨Δr²⟩ against ln t, {form}, DSMC", "const_msd_form_dsmc")
    add("", "", "", "const: the same, EDMD", "const_msd_form_edmd")
    add("", "", "", "const: that slope over the theory's, DSMC; theory column: 1/(1 − ζτ_v/2)",
        "const_D_ratio_dsmc")  # fmt: skip
    add("", "", "", "const: the same, EDMD", "const_D_ratio_edmd")
    add("", "", "⟨Δr²⟩ ∼ t^{1/6}", "visco: d ln⟨Δr²⟩/d ln t, DSMC", "visco_msd_t_dsmc")
    add("", "", "", "visco: d ln⟨Δr²⟩/d ln t, EDMD (its window)", "visco_msd_t_edmd")
    lines += rows
    rows.clear()
    lines += [
        "",
        "The paper's tables in the inherent times 𝒩 (collisions per particle) and "
        "𝒯 = T0/T, measured on the same runs:",
        "",
        "| | ε = const (paper) | ε = ε(v_imp) (paper) | measured quantity | measured "
        "| theory, same fit | paper, asymptotic | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    add("T(𝒩)", "e^{−2(1−ε²)𝒩}", "", "const: d ln u/d𝒩, DSMC", "const_T_N_dsmc",
        " (the table's −2(1−ε²) is errata E8; the text's −2γ0 = "
        f"{-(1 - h['epsilon'] ** 2) / 3:.4f})")  # fmt: skip
    add("", "", "", "const: d ln u/d𝒩, EDMD", "const_T_N_edmd")
    add("", "", "𝒩^{−10}", "visco: d ln u/d ln 𝒩", "visco_T_N")
    lin = "d⟨Δr²⟩/d𝒩, second half of the window over first half"
    add("⟨Δr²⟩(𝒩)", "∼ 𝒩", "", f"const: {lin}, DSMC", "const_msd_N_dsmc")
    add("", "", "", f"const: {lin}, EDMD", "const_msd_N_edmd")
    add("", "", "∼ 𝒩", f"visco: {lin}", "visco_msd_N")
    add("⟨Δr²⟩(𝒯)", "∼ log 𝒯", "", "const: d⟨Δr²⟩/d ln 𝒯, DSMC", "const_msd_lnTT_dsmc")
    add("", "", "", "const: d⟨Δr²⟩/d ln 𝒯, EDMD", "const_msd_lnTT_edmd")
    add("", "", "∼ 𝒯^{1/10}", "visco: d ln⟨Δr²⟩/d ln 𝒯", "visco_msd_TT")
    lines += rows
    eps = h["epsilon"]
    zeta_tau_v = -m["const_T_N_dsmc"][0].value * float(diffusion.tau_v_constant(1.0, eps))
    lines += [
        "",
        "T(𝒯) ∼ 1/𝒯 holds by the definition of 𝒯 and is not a measurement. "
        "The magnitude of ⟨Δr²⟩ exceeds the theory's: its D(t) = T τ_v/m takes the velocity "
        "relaxation time τ_v of a gas at fixed temperature, while the gas cools during one "
        "τ_v. With D = (T/m)/(1/τ_v − ζ/2) for the cooling state (Brey, Ruiz-Montero, Cubero "
        "& García-Rojo, Phys. Fluids 12, 876 (2000)) D is larger by 1/(1 − ζτ_v/2): "
        f"2/(1 + ε) = {2 / (1 + eps):.4f} for a Maxwellian at constant ε (ζτ_v = 1 − ε), "
        f"{1 / (1 - zeta_tau_v / 2):.4f} with the measured cooling rate (ζτ_v = "
        f"{zeta_tau_v:.4f}; rows 'over the theory's' above), and first order in δ for "
        "viscoelastic particles, 4 q0 δ (1 + t/τ0)^{−1/6} (docs/errata.md N4). Nothing is "
        "fitted; what remains beyond it is not explained here. EDMD exceeds DSMC further by "
        "the correlated motion of the real dynamics (docs/validation.md §6). Where a row "
        "**differs**, the difference is a result, reported with its errors. The verdict's "
        "bound is 3σ for a normal mean, widened by Student's t for the number of runs.",
    ]
    return lines
