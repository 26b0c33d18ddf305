"""The report's section beyond the paper: the Sonine expansion to higher order against DSMC
(:func:`section`; the part ``sonine`` of :func:`granulargas.report.reproduce`).

The scaling state of constant ε in each approximation with the measured a2, a3, a4; the
convergence of the Chapman–Enskog D with the number of Sonine terms; the δ′ collapse of a2(t)
and its universal late minimum; the velocity distribution f̃(c)/φ(c) against the Sonine series;
⟨Δr²⟩ in the window of eq. ``dRasym``. Verdicts as in :mod:`granulargas.report.sim`. The
table of the ⟨Δr²⟩ amplitudes (:func:`msd_amplitude_table`) is built here for the validation
document too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from granulargas.analysis import plotting
from granulargas.analysis import sonine as sonine_analysis
from granulargas.analysis.common import Runs, haff_time
from granulargas.analysis.scales import REPORT, SONINE_REPORT
from granulargas.engines import dsmc
from granulargas.report import sim
from granulargas.report.dsmc import DSMC_DELTAS
from granulargas.report.tables import markdown
from granulargas.theory import chapman_enskog, diffusion, hierarchy, kinetics

#: The largest measured |a4/a3| for which the order-3 check is made: the truncation bound
#: S·a4 is first order in a4 and neglects a5 …, so it needs coefficients that decrease.
MAX_NEXT_RATIO = 0.5

#: The approximations of the scaling-state table and figure: (order, linear).
APPROXIMATIONS = ((2, True), (3, True), (3, False), (4, False), (5, False))


def _label(order: int, linear: bool) -> str:
    names = {2: "first Sonine (a2)", 3: "second Sonine (a2, a3)", 4: "a2 … a4", 5: "a2 … a5"}
    return f"{names[order]}, {'linear' if linear else 'quadratic'}"


@dataclass(frozen=True)
class ViscoRun:
    """A viscoelastic DSMC ensemble of the section with the full theory of orders 2 and 3 on
    its times (τ_c(0))."""

    key: ClassVar[str] = "delta"

    #: the dissipation parameter δ
    delta: float
    #: the DSMC result (variables on ``t``, members)
    dataset: object = field(repr=False)
    #: ``kinetics.solve(δ, t, "full")`` of order 2 and of order 3
    full: object = field(repr=False)
    full3: object = field(repr=False)


def _scaling_runs(ctx) -> Runs[sonine_analysis.ScalingMeasurement]:
    n, ens, collisions = SONINE_REPORT[ctx.scale]["haff"]
    rows = []
    for k, eps in enumerate(SONINE_REPORT[ctx.scale]["epsilons"]):
        t_max = haff_time(eps, collisions)
        times = dsmc.log_times(t_max, 40, t_min=min(0.05, t_max / 10))
        ds = sim.dsmc_run(ctx, {"epsilon": eps}, n, ens, times, seed=101 + k, name="dsmc_const")
        rows.append(
            sonine_analysis.measure_scaling_state(
                ds, eps, collisions / 4, ((2, True), (3, True), (3, False), (4, True), (4, False))
            )
        )
    return Runs("epsilon", rows)


def _scaling_part(ctx, rows) -> list[str]:
    import matplotlib.pyplot as plt
    import xarray as xr

    grid = np.round(np.linspace(0.3, 0.99, SONINE_REPORT[ctx.scale]["grid"]), 4)
    curves = {
        (o, lin): np.array([kinetics.scaling_state(float(e), o, lin).a for e in grid], dtype=object)
        for o, lin in APPROXIMATIONS
        if o <= SONINE_REPORT[ctx.scale]["max_order"]
    }
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    styles = {
        (2, True): {"color": "C0", "ls": ":"},
        (3, True): {"color": "C1", "ls": "--"},
        (3, False): {"color": "C1", "ls": "-"},
        (4, False): {"color": "C2", "ls": "-"},
        (5, False): {"color": "C3", "ls": "-."},
    }
    data = {}
    for k, name in enumerate(("a2", "a3", "a4")):
        ax = axes[k]
        for (o, lin), vals in curves.items():
            if o < k + 2:
                continue
            y = np.array([v[k] for v in vals], dtype=float)
            ax.plot(grid, y, label=_label(o, lin), **styles[(o, lin)])
            data[f"{name}_order{o}_{'linear' if lin else 'quadratic'}"] = ("epsilon", y)
        eps = [r.epsilon for r in rows]
        ax.errorbar(
            eps, [getattr(r, name).value for r in rows],
            yerr=[getattr(r, name).stderr for r in rows],
            fmt="ko", ms=4, capsize=2, label="DSMC ± s.e.",
        )  # fmt: skip
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.set_xlabel("ε")
        ax.set_ylabel(name)
        ax.legend(fontsize=9)
    n, ens, collisions = SONINE_REPORT[ctx.scale]["haff"]
    fig.suptitle(
        f"Scaling state of constant ε: Sonine approximations and DSMC (N = {n}, {ens} runs, "
        f"mean over N(t) ≥ {collisions / 4:g} collisions)"
    )
    fig.tight_layout()
    ds = xr.Dataset(
        {
            **data,
            **{
                f"dsmc_{name}{s}": (
                    "epsilon_dsmc",
                    [getattr(getattr(r, name), "value" if s == "" else "stderr") for r in rows],
                )
                for name in ("a2", "a3", "a4")
                for s in ("", "_stderr")
            },
        },
        coords={"epsilon": grid, "epsilon_dsmc": [r.epsilon for r in rows]},
    )
    img = ctx.figure(fig, "sonine_scaling", data=ds)
    z = sim.agreement_bound(ens)
    table = sonine_analysis.scaling_table(rows, z)
    lines = [
        "### The scaling state of constant ε, order by order",
        "",
        "The Sonine expansion f̃ = φ(1 + a2 S2 + a3 S3 + …) truncated at order K gives K − 1 "
        "moment equations (`granulargas.theory.hierarchy`); their stationary point is the "
        "scaling state, linear in the coefficients or with the quadratic terms of μ_p "
        "(`kinetics.scaling_state(ε, order, linear)`). DSMC: the mean over the snapshots with "
        f"𝒩 ≥ {collisions / 4:g} per run, ± the standard error over {ens} runs.",
        "",
        img,
        "",
    ]
    # the bound is first order in a4: it means something only while the coefficients decrease
    ratio = {r.epsilon: abs(r.a4.value) / abs(r.a3.value) for r in rows}
    cells = []
    for t in table:
        th = t.theory
        verdict = f"{'yes' if t.within else '**no**'} (bound {t.truncation_bound:.1e})"
        if ratio[t.epsilon] > MAX_NEXT_RATIO:
            verdict = f"no bound: abs(a4/a3) = {ratio[t.epsilon]:.2f}"
        cells.append(
            [
                t.epsilon, f"{t.a2:.5f}", f"{th['2 linear'][0]:+.5f}",
                f"{th['3 linear'][0]:+.5f} / {th['3 quadratic'][0]:+.5f}",
                f"{th['4 quadratic'][0]:+.5f}", f"{t.a3:.5f}",
                f"{th['3 linear'][1]:+.5f} / {th['3 quadratic'][1]:+.5f}",
                f"{th['4 quadratic'][1]:+.5f}", f"{t.a4:.5f}", f"{th['4 quadratic'][2]:+.5f}",
                verdict,
            ]
        )  # fmt: skip
    lines += markdown(
        [
            "ε", "a2 DSMC", "a2 first Sonine", "a2 second Sonine, linear / quadratic",
            "a2, a2…a4", "a3 DSMC", "a3 second Sonine, linear / quadratic", "a3, a2…a4",
            "a4 DSMC", "a4, a2…a4", "order 3 within stat. + a4 bound",
        ],
        cells,
    )  # fmt: skip
    z_first = [abs(t.a2.z(t.theory["2 linear"][0])) for t in table]
    within = [t.epsilon for t in table if t.within and ratio[t.epsilon] <= MAX_NEXT_RATIO]
    lines += [
        "",
        f"The first-Sonine a2 is {min(z_first):.1f}–{max(z_first):.1f} standard errors from "
        "the simulated one at these ε (docs/validation.md has the full-size numbers). With a3 "
        "(second Sonine, quadratic) the prediction is within the statistical error plus the "
        "computed shift by the neglected a4 as measured (S_k a4, S_k = ∂a_k/∂a4) at ε = "
        f"{', '.join(f'{e:g}' for e in within) or 'none'}. The measured |a4|/|a3| is "
        + ", ".join(f"{v:.2f} (ε = {e:g})" for e, v in ratio.items())
        + f": above {MAX_NEXT_RATIO:g} the first-order bound in a4 is no bound, and where it "
        "approaches 1 the coefficients stop decreasing and the Sonine expansion of the scaling "
        "state no longer converges (the overpopulated tail below shows why).",
        "",
    ]
    return lines


def _diffusion_part(ctx, visco_rows) -> list[str]:
    """The convergence of the Chapman–Enskog D, and ⟨Δr²⟩ against it."""
    cases = [
        ("elastic", None, ()),
        ("ε = 0.9, cooling state (a2, a3)", 0.9, hierarchy.scaling_state(0.9, 3, False).a),
        ("ε = 0.5, cooling state (a2, a3)", 0.5, hierarchy.scaling_state(0.5, 3, False).a),
    ]
    lines = [
        "### Self-diffusion in successive Sonine approximations",
        "",
        "D/D_1 (D_1: the elastic first approximation at the same temperature, the paper's D) "
        "from the Chapman–Enskog equation of a tagged particle in the cooling gas, with the "
        "cooling term of errata N4 (`granulargas.theory.chapman_enskog`), for 1 … 4 Sonine "
        "terms:",
        "",
    ]
    cells = []
    for name, eps, a in cases:
        for cooling in (True, False):
            if eps is None and not cooling:
                continue
            vals = chapman_enskog.convergence(eps, a=a, max_terms=4, cooling=cooling)
            cells.append([name, "yes" if cooling else "no", *(f"{v:.5f}" for v in vals)])
    lines += markdown(["gas", "cooling term", "1 term", "2 terms", "3 terms", "4 terms"], cells)
    elastic = chapman_enskog.convergence(None, max_terms=4)
    lines += [
        "",
        f"Elastic spheres: 1, 59/58 = {elastic[1]:.5f}, {elastic[2]:.5f}, {elastic[3]:.5f} "
        "(exact rationals; the correction of Chapman & Cowling's first approximation). With "
        "dissipation the cooling term is the larger effect; the higher terms change D by about "
        "a per cent at weak dissipation and by several per cent, in alternating steps, at "
        "ε = 0.5.",
        "",
    ]
    if not visco_rows:
        return lines
    lines += [
        "**⟨Δr²⟩ in the window of eq. `dRasym`.** The increase of the simulated ⟨Δr²⟩ from "
        "t = 5 τ0 on, fitted per run to A Δ(1 + t/τ0)^{1/6} + B Δ ln(1 + t/τ0): the "
        "asymptotic form has A = 36 τ0 and B = 6 τ0 δ K_D. The same fit of the theories' "
        "⟨Δr²⟩ on the same times gives what each predicts for this finite window:",
        "",
        *msd_amplitude_table(visco_rows, SONINE_REPORT[ctx.scale]["msd_grid"]),
    ]
    lines += [
        "",
        "The paper's form predicts A/(36τ0) = 1 and B/(6τ0δ) = K_D; the fit of its own "
        "numerical D (first approximation, no cooling term) on the finite window differs from "
        "the asymptote already. The Chapman–Enskog D with four terms and the cooling term "
        "raises the t^{1/6} amplitude by the higher Sonine terms (the elastic "
        f"{elastic[3]:.4f} above, changed by the dissipation) and the logarithmic term by the "
        "cooling (errata N4); the verdicts compare the simulation with it.",
        "",
    ]
    return lines


def msd_amplitudes(run, n_grid: int):
    """The fit of eq. ``dRasym`` (:func:`granulargas.analysis.sonine.msd_asymptotics`) of a
    viscoelastic run (with ``delta``, ``dataset``, the order-2 and order-3 full theories
    ``full`` and ``full3``), with the same fit of the Chapman–Enskog ⟨Δr²⟩ of 4 Sonine terms
    along ``full3`` and of the paper's D along ``full`` (``n_grid`` points of their
    integrals): (against CE 4 terms, against the paper's D). None where the window holds too
    few times."""
    m4 = chapman_enskog.msd_along(run.full3, 4, n_grid=n_grid)
    m1 = diffusion.msd(run.full, n_grid=n_grid)
    try:
        a = sonine_analysis.msd_asymptotics(run.dataset, run.delta, theory_msd=m4)
        b = sonine_analysis.msd_asymptotics(run.dataset, run.delta, theory_msd=m1)
    except ValueError:
        return None
    return a, b


def msd_amplitude_table(runs, n_grid: int, validation: bool = False) -> list[str]:
    """The table of the ⟨Δr²⟩ amplitudes A/(36τ0) and B/(6τ0δ) (:func:`msd_amplitudes`) of the
    viscoelastic ``runs``, DSMC beside the same fit of the two theories. The report's form:
    with the verdicts against CE 4 terms and K_D, runs whose window ends before 20 τ0 left out;
    ``validation``: the validation document's, with the fit window and without verdicts."""
    if validation:
        header = ["δ", "window", "A/(36τ0) DSMC", "CE 4 terms", "paper's D", "B/(6τ0δ) DSMC",
                  "CE 4 terms", "paper's D"]  # fmt: skip
    else:
        header = ["δ", "A/(36τ0) DSMC", "A/(36τ0) CE, 4 terms", "A/(36τ0) paper's D",
                  "B/(6τ0δ) DSMC", "B/(6τ0δ) CE, 4 terms", "B/(6τ0δ) paper's D",
                  "K_D ours / printed / with cooling"]  # fmt: skip
    cells = []
    for r in runs:
        fits = msd_amplitudes(r, n_grid)
        if fits is None:
            continue
        a, b = fits
        if validation:
            cells.append([
                r.delta, f"{a.window[0]:.3g} – {a.window[1]:.3g}", f"{a.A_over_36tau0:.4f}",
                f"{a.theory_A:.4f}", f"{b.theory_A:.4f}", f"{a.B_over_6tau0_delta:.3f}",
                f"{a.theory_B:.3f}", f"{b.theory_B:.3f}",
            ])  # fmt: skip
            continue
        if a.window[1] < 20 * a.tau0:
            continue
        cells.append([
            r.delta, f"{a.A_over_36tau0:.4f} ({sim.verdict(a.A_over_36tau0, a.theory_A)})",
            f"{a.theory_A:.4f}", f"{b.theory_A:.4f}",
            f"{a.B_over_6tau0_delta:.3f} ({sim.verdict(a.B_over_6tau0_delta, a.theory_B)})",
            f"{a.theory_B:.3f}", f"{b.theory_B:.3f}",
            f"{a.K_D:.3f} / {a.K_D_paper:.3f} / {a.K_D_cooling:.3f}",
        ])  # fmt: skip
    return markdown(header, cells)


def _collapse_part(ctx, visco_rows, times) -> list[str]:
    import matplotlib.pyplot as plt
    import xarray as xr

    fig, ax = plt.subplots(figsize=(8, 5))
    grid = np.geomspace(0.05, 1e8, 400)
    data = {}
    late = []
    for k, r in enumerate(visco_rows):
        d = r.delta
        th = kinetics.solve(d, grid, "full", order=3)
        dp = sonine_analysis.delta_prime(th.u, d)
        (line,) = ax.plot(dp, th.a2, "-", color=f"C{k}", lw=1.2)
        ds = r.dataset
        dps = sonine_analysis.delta_prime(ds.u.values[1:], d)
        ax.errorbar(
            dps, ds.a2.values[1:], yerr=ds.a2_stderr.values[1:], fmt="o", ms=3,
            color=line.get_color(), label=f"δ = {d}: DSMC ± s.e., theory (line)",
        )  # fmt: skip
        data[f"theory_delta_prime_{d}"] = ("t_theory", dp)
        data[f"theory_a2_{d}"] = ("t_theory", th.a2)
        data[f"dsmc_delta_prime_{d}"] = ("t", np.concatenate([[np.nan], dps]))
        data[f"dsmc_a2_{d}"] = ("t", ds.a2.values)
        mins = sonine_analysis.late_minimum(grid, th.a2, d, th.u)
        late.append((d, mins, sonine_analysis.measured_minimum(ds, d)))
    ax.set_xscale("log")
    ax.invert_xaxis()
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.set_xlabel(r"$\delta'(t) = \delta\,(2u)^{1/10}$  (decreasing with time →)")
    ax.set_ylabel("a2")
    ax.legend(
        handles=[
            *ax.get_legend_handles_labels()[0],
            plotting.style_handle("theory, full, order 3", color="0.25", ls="-"),
        ],
        fontsize=9,
    )
    ax.set_title("The δ′ collapse: a2 against δ′ for several δ")
    fig.tight_layout()
    ds_fig = xr.Dataset(data, coords={"t_theory": grid, "t": times})
    img = ctx.figure(fig, "sonine_delta_prime", data=ds_fig)
    lines = [
        "### The δ′ scaling of a2",
        "",
        "The full equations contain time only through δ′(t) = δ (2u)^{1/10}: with δ′ as the "
        "variable, da_k/dδ′ = −15 (N^{-1} F)_k/(δ′ μ2) does not contain δ. Runs of different "
        "δ start at δ′_0 = 2^{1/10} δ with a = 0 and, after a few collisions, fall onto one "
        "curve a2(δ′):",
        "",
        img,
        "",
    ]
    lines += markdown(
        ["δ", "theory: last minimum of a2 (δ′, a2)", "DSMC: minimum (δ′, a2) ± s.e."],
        [
            [d, f"{th['delta_prime']:.4f}, {th['a2']:+.5f}" if th else "none",
             f"{ms.delta_prime:.4f}, {ms.a2:.5f}"]
            for d, th, ms in late
        ],
    )  # fmt: skip
    # the universal point: the last minimum of the run that starts highest; the runs whose
    # start δ′_0 = 2^{1/10} δ lies above it reach it after forgetting their start
    ref = late[-1][1]
    common = (0.05, 0.07)
    lines += [
        "",
        "Where runs of different δ pass the same δ′, their a2 (DSMC, per run interpolated in "
        "ln δ′, ± the standard error) against the order-3 theory there:",
        "",
    ]
    table = []
    for r in visco_rows:
        d = r.delta
        th = kinetics.solve(d, grid, "full", order=3)
        x_th = np.log(sonine_analysis.delta_prime(th.u, d))[::-1]
        cells = [d]
        for x in common:
            m = sonine_analysis.at_delta_prime(r.dataset, d, x)
            if m is None or not x_th[0] <= np.log(x) <= x_th[-1]:
                cells.append("not reached")
                continue
            cells.append(f"{m:.5f}, {np.interp(np.log(x), x_th, th.a2[::-1]):+.5f}")
        table.append(cells)
    lines += markdown(["δ", *(f"a2 at δ′ = {x:g}: DSMC, theory" for x in common)], table)
    universal = [(d, th) for d, th, _ in late if th and ref and 2**0.1 * d > ref["delta_prime"]]
    lines.append("")
    if universal:
        dps = [th["delta_prime"] for _, th in universal]
        a2s = [th["a2"] for _, th in universal]
        lines.append(
            "In the order-3 theory the late minimum is the same for every run that starts above "
            f"it (δ = {', '.join(f'{d:g}' for d, _ in universal)}): a2 = {min(a2s):+.5f} … "
            f"{max(a2s):+.5f} at δ′ = {min(dps):.4f} … {max(dps):.4f}, a point of the universal "
            "curve; a run that starts below it has its minimum at the end of the first "
            "relaxation instead, where δ′ ≈ δ′_0."
        )
    lines.append("")
    return lines


def _distribution_part(ctx, const_rows, visco_rows) -> list[str]:
    import matplotlib.pyplot as plt
    import xarray as xr

    panels = [(f"ε = {r.epsilon}", r.dataset, r.keep, r.sonine["4 quadratic"].a)
              for r in const_rows if r.epsilon in (0.9, 0.5)]  # fmt: skip
    last = list(visco_rows)[-1]
    for r in visco_rows:
        if r.delta == 0.16 or (r is last and len(panels) < 3):
            ds = r.dataset
            i = int(np.argmin(ds.a2.values[1:])) + 1
            keep = np.zeros(ds.sizes["t"], dtype=bool)
            keep[max(1, i - 2) : i + 3] = True
            th = r.full3
            a = (float(th.a2[keep].mean()), float(th.a3[keep].mean()))
            panels.append((f"δ = {r.delta}, t ≈ {ds.t.values[i]:.3g}", ds, keep, a))
            break
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4.2), squeeze=False)
    data = {}
    for k, (title, ds, keep, theory) in enumerate(panels):
        res = sonine_analysis.distribution_ratio(ds, keep, theory=theory)
        res.plot(axes[0, k], title=title)
        for key in ("c", "ratio", "error", "measured", "theory"):
            data[f"panel{k}_{key}"] = (f"bin{k}", getattr(res, key))
    fig.tight_layout()
    img = ctx.figure(fig, "sonine_distribution", data=xr.Dataset(data))
    return [
        "### The velocity distribution against the Sonine series",
        "",
        "f̃(c)/φ(c) from the speed histograms of all runs (bins merged at large c until each "
        "holds 25 particles; the error of a ratio is Poisson's), against 1 + a2 S2 + a3 S3 "
        "+ a4 S4 averaged over the same bins, with the coefficients measured in the same "
        "snapshots and with the theory's (constant ε: a2 … a4, quadratic; viscoelastic: the "
        "order-3 full theory at the same times):",
        "",
        img,
        "",
        "Where the dissipation is weak the series with the measured coefficients follows the "
        "distribution as far as the statistics reach; at strong dissipation (ε = 0.5) the "
        "simulated tail rises above any such series: the overpopulated high-velocity tail "
        "(f̃ ∝ e^{−Ac}) that a polynomial times a Gaussian cannot represent (docs/validation.md "
        "gives the numbers at full size).",
        "",
    ]


def section(ctx) -> list[str]:
    """The section's Markdown lines (runs through the report's cache)."""
    ctx.say("sonine: constant-ε runs")
    const_rows = _scaling_runs(ctx)
    n, ens, t_max = REPORT[ctx.scale]["dsmc"]
    times = dsmc.log_times(t_max, 60, t_min=0.05)
    deltas = [d for d in DSMC_DELTAS if d >= 0.05] + list(SONINE_REPORT[ctx.scale]["extra_deltas"])
    visco = []
    for d in deltas:
        # the seeds of the report's DSMC section (11 + index) for its δ, so its runs are reused
        seed = 11 + DSMC_DELTAS.index(d) if d in DSMC_DELTAS else 11 + round(100 * d)
        ds = sim.dsmc_run(ctx, {"delta": d}, n, ens, times, seed=seed)
        third = kinetics.solve(d, times, "full", order=3)
        visco.append(
            ViscoRun(delta=d, dataset=ds, full=kinetics.solve(d, times, "full"), full3=third)
        )
    visco = Runs("delta", visco)
    ctx.say("sonine: theory and figures")
    lines = [
        "## Beyond the paper: the Sonine expansion to higher order",
        "",
        "The paper truncates the Sonine expansion after a2. Here the expansion is carried to "
        "a3, a4 and a5 (`granulargas.theory.moments.sonine_kernel`, exact rationals), the "
        "cooling state is computed in each approximation, and DSMC decides.",
        "",
    ]
    lines += _scaling_part(ctx, const_rows)
    lines += _collapse_part(ctx, visco, times)
    lines += _distribution_part(ctx, const_rows, visco)
    lines += _diffusion_part(ctx, visco)
    return lines
