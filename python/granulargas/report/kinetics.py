"""The reproduction of sections 3 and 4 (kinetic theory, self-diffusion): the paper's figures,
its coefficient tables and constants against the computed ones, and its comparison tables
with every exponent measured by a fit. Called by :func:`granulargas.report.reproduce`."""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from granulargas.analysis import plotting
from granulargas.report import equations, paper
from granulargas.report.tables import markdown
from granulargas.theory import asymptotics, constants, diffusion, kinetics, moments

#: Constants compared with the printed values (stored data, read by
#: :func:`granulargas.report.paper.printed_values`): label → attribute of
#: :mod:`~granulargas.theory.constants`.
COMPARED_CONSTANTS = {
    "omega0": "OMEGA0",
    "omega1": "OMEGA1",
    "q0": "Q0",
    "q1": "Q1",
    "h": "H",
    "b": "B_TAIL",
    "(12/25)h + 2q1": "U1_PREFACTOR",
    "4q0 + q1 + (21/400)h": "D_PREFACTOR_PAPER",
}


def _grid(t_max: float, n: int = 600, t_min: float = 1e-3) -> np.ndarray:
    return np.concatenate([[0.0], np.logspace(np.log10(t_min), np.log10(t_max), n)])


def _lin(t_max: float, n: int = 400) -> np.ndarray:
    return np.linspace(0.0, t_max, n)


#: A legend under its axes (no curve hidden), two columns.
_BELOW = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.2), "ncol": 2}


def figures(ctx) -> dict[str, str]:
    """Write the paper's figures of section 3 with ``ctx.figure``
    (:class:`granulargas.report.context.Context`); returns stem → Markdown image reference."""
    import matplotlib.pyplot as plt

    files: dict[str, str] = {}

    # fig:a2 — a2 × 1000 at small δ with the linear theory, two time ranges; −a2 on log axes
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for i, d in enumerate((0.001, 0.005, 0.01, 0.015)):
        for ax, t_max in ((axes[0], 20.0), (axes[1], 3e4)):
            t = _lin(t_max)
            sol = kinetics.solve(d, t)
            plotting.plot_a2(sol, ax=ax, scale=1000, color=f"C{i}")
            ax.plot(t, 1000 * asymptotics.a2_linear(t, d), color=f"C{i}", ls="--", lw=1)
    axes[0].set_title(r"$a_2 \times 1000$, linear theory dashed")
    axes[1].set_title("the same, larger times")
    solid = plotting.style_handle("numerical solution")
    for ax in axes[:2]:
        plotting.legend(ax, solid, plotting.style_handle("linear theory", ls="--", lw=1), **_BELOW)
    for i, d in enumerate((0.03, 0.01, 0.003, 0.001)):
        t = _grid(1e8)
        sol = kinetics.solve(d, t)
        plotting.plot_a2(sol, ax=axes[2], negative=True, color=f"C{i}")
        tl = t[t > kinetics.tau0(d)]
        axes[2].plot(tl, -asymptotics.a2_long_time(tl, d), color=f"C{i}", ls=":", lw=1)
    axes[2].set_title(r"$-a_2$ with $-h\delta(t/\tau_0)^{-1/6}$ dotted")
    plotting.legend(
        axes[2],
        solid,
        plotting.style_handle(r"$h\delta(t/\tau_0)^{-1/6}$", ls=":", lw=1),
        **_BELOW,
    )
    files["fig_a2"] = ctx.figure(fig, "fig_a2")

    # fig:T — u(t) with zero- and first-order theory
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, deltas, t in (
        (axes[0], (0.05, 0.1), _lin(2000.0)),
        (axes[1], (0.15, 0.25), _lin(2000.0)),
        (axes[2], (0.05, 0.1), _grid(1e8)),
    ):
        log = ax is axes[2]
        for i, d in enumerate(deltas):
            sol = kinetics.solve(d, t)
            plotting.plot_u(sol, ax=ax, logx=log, color=f"C{i}")
            tt = t[t > 0] if log else t
            ax.plot(tt, asymptotics.u_zero_order(tt, d), color=f"C{i}", ls=":", lw=1)
            ax.plot(tt, asymptotics.u_first_order(tt, d), color=f"C{i}", ls="--", lw=1)
        plotting.legend(
            ax,
            plotting.style_handle("numerical solution"),
            plotting.style_handle(r"zero order $u_0$", ls=":", lw=1),
            plotting.style_handle(r"first order $u_0 + \delta u_1$", ls="--", lw=1),
            **_BELOW,
        )
    axes[0].set_title("u(t): numerical solution and its expansion in δ")
    files["fig_u"] = ctx.figure(fig, "fig_u")

    # fig:a2time — a2 × 100 for δ = 0.10 … 0.20: the first stage
    fig, ax = plt.subplots(figsize=(6, 4.2))
    t = _lin(25.0, 500)
    for i, d in enumerate(np.round(np.arange(0.10, 0.2001, 0.01), 2)):
        plotting.plot_a2(
            kinetics.solve(float(d), t), ax=ax, scale=100, color=plt.cm.viridis(i / 10)
        )
    ax.set_title(r"$a_2\times 100$, $\delta = 0.10 \ldots 0.20$ (paper's equations)")
    plotting.legend(ax, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    files["fig_a2_large_delta"] = ctx.figure(fig, "fig_a2_large_delta")

    # fig:a2evo — the stages of a2 for δ = 0.16, paper's equations and the full theory
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ranges = (
        (_lin(12.0), False),
        (_lin(400.0), False),
        (_grid(1e4, t_min=0.1), True),
        (_grid(1e8, t_min=1.0), True),
    )
    for ax, (t, log) in zip(axes.flat, ranges, strict=True):
        for model, style in (("paper", {"color": "k"}), ("full", {"color": "C3", "ls": "--"})):
            sol = kinetics.solve(0.16, t, model)
            plotting.plot_a2(sol, ax=ax, logx=log, label=f'model="{model}"', **style)
            if model == "paper":
                feats = kinetics.a2_features(t, sol.a2)
                for te, ae, _ in feats.extrema:
                    if t[0] <= te <= t[-1]:
                        ax.plot([te], [ae], "ko", ms=4)
        ax.axhline(0.0, color="0.7", lw=0.5)
        plotting.legend(ax, plotting.style_handle("extremum (paper)", marker="o", ms=4, ls=""))
    fig.suptitle(r"Stages of $a_2(t)$ for $\delta = 0.16$ (dots: extrema)")
    files["fig_a2_stages"] = ctx.figure(fig, "fig_a2_stages")
    return files


def _fit(x, y) -> float:
    return float(np.polyfit(x, y, 1)[0])


def comparison_tables() -> dict:
    """The paper's tables comparing constant and viscoelastic ε, with exponents measured by
    fits to the solutions (viscoelastic: δ = 0.1 to t = 1e12 τ_c(0); constant: ε = 0.9).

    The viscoelastic power laws hold asymptotically: 𝒩 = 6τ0[(1 + t/τ0)^{1/6} − 1] keeps an
    offset, so the local exponent d ln T/d ln 𝒩 = −10 (1 − (1 + t/τ0)^{-1/6}) reaches −10
    only slowly; the table gives the local exponents fitted over the last decade of t and the
    value this zero-order form predicts there."""
    eps, delta = 0.9, 0.1
    t = np.concatenate([[0.0], np.logspace(-2, 12, 1500)])
    visc = kinetics.solve(delta, t)
    const = kinetics.solve(t=t[t <= 1e7], model="constant", epsilon=eps)
    late_v = visc.t > visc.t[-1] / 10
    late_c = const.t > 1e4
    n_v, n_c = visc.collisions_per_particle, const.collisions_per_particle
    r2_v, r2_c = diffusion.msd(visc), diffusion.msd(const)
    a2_c = float(const.a2[-1])
    gamma0 = (1 - eps**2) / 6
    x_mid = np.sqrt(visc.t[-1] * visc.t[-1] / 10) / kinetics.tau0(delta)
    offset = 1.0 - (1.0 + x_mid) ** (-1.0 / 6.0)
    big_t = 1.0 / visc.u
    return {
        "epsilon": eps,
        "delta": delta,
        "const_lnT_per_N": _fit(n_c[late_c], np.log(const.u[late_c])),
        "const_lnT_per_N_theory_a2": -2
        * gamma0
        * moments.mu_constant(2, eps, a2_c)
        / moments.mu_constant(2, eps, 0.0)
        / moments.frequency_ratio(a2_c),
        "const_lnT_per_N_paper_table": -2 * (1 - eps**2),
        "const_lnT_per_N_paper_text": -2 * gamma0,
        "const_r2_per_N": _fit(n_c[late_c], r2_c[late_c]),
        "const_r2_per_lnTT": _fit(np.log(1.0 / const.u[late_c]), r2_c[late_c]),
        "visc_T_vs_N_exponent": _fit(np.log(n_v[late_v]), np.log(visc.u[late_v])),
        "visc_T_vs_N_expected_local": float(-10.0 * offset),
        "visc_r2_vs_N_exponent": _fit(np.log(n_v[late_v]), np.log(r2_v[late_v])),
        "visc_T_vs_TT_exponent": _fit(np.log(big_t[late_v]), np.log(visc.u[late_v])),
        "visc_r2_vs_TT_exponent": _fit(np.log(big_t[late_v]), np.log(r2_v[late_v])),
    }


def section(ctx) -> list[str]:
    """The Markdown lines of the report's kinetic-theory section (figures written by
    ``ctx.figure``)."""
    img = figures(ctx)
    a_exact, b_exact = moments.moment_coefficients_exact()
    lines = [
        "## Sections 3 and 4: kinetic theory of the homogeneous cooling state",
        "",
        f"u(t) and a2(t) from {equations.ref('genseteq1', 'genseteq2')} of the paper "
        "with the collision-integral moments "
        "computed here (`model=\"paper\"`: second order in δ' and a2, the paper's misprinted "
        'table entries corrected; `model="full"`: exact ε, no expansion). Time in τ_c(0).',
        "",
        img["fig_a2"],
        "",
        img["fig_u"],
        "",
        img["fig_a2_large_delta"],
        "",
        img["fig_a2_stages"],
        "",
        "### Coefficient tables A_kn, B_kn (units: A_0n, B_0n in √(2π); k = 1 in ω0; k = 2 in ω1)",
        "",
    ]
    entries = []
    for name, table in (("A", a_exact), ("B", b_exact)):
        printed = paper.printed_tables()[name]  # as fractions, the subject of the comparison
        for key in sorted(printed):
            mine = table[key]
            theirs = Fraction(printed[key])
            agrees = "yes" if mine == theirs else "**no**"
            entries.append([f"{name}{key[0]}{key[1]}", mine, printed[key], agrees])
    lines += markdown(["entry", "computed", "printed", "agrees"], entries)
    lines += [
        "",
        "### Constants (closed forms)",
        "",
    ]
    printed = paper.printed_values()
    rows = [
        [label, f"{getattr(constants, attr):.7f}", printed[attr]]
        for label, attr in COMPARED_CONSTANTS.items()
    ]
    rows.append(["4q0 + q1 + (171/400)h (our D prefactor)", f"{diffusion.K_D:.7f}", "—"])
    lines += markdown(["constant", "computed", "printed"], rows)

    feats = {}
    grid = np.concatenate([[0.0], np.logspace(-2, 8, 2000)])
    for d in (0.1, 0.15, 0.16, 0.2, 0.3):
        for model in ("paper", "full"):
            f = kinetics.a2_features(grid, kinetics.solve(d, grid, model).a2)
            first = f.extrema[0] if f.extrema else None
            feats[(d, model)] = (first, f.sign_changes)
    lines += [
        "",
        "### The first extremum of a2 (t in τ_c(0))",
        "",
    ]
    rows = []
    for d in (0.1, 0.15, 0.16, 0.2, 0.3):
        cells = [d]
        for model in ("paper", "full"):
            first, changes = feats[(d, model)]
            cells.append(f"{first[0]:.3g}, {first[1]:+.3g} ({first[2]})" if first else "—")
            cells.append(", ".join(f"{c:.3g}" for c in changes) or "none")
        rows.append(cells)
    header = ["δ", "paper: t, a2", "paper: sign change", "full: t, a2", "full: sign change"]
    lines += markdown(header, rows)

    tab = comparison_tables()
    lines += [
        "",
        "### Constant vs viscoelastic ε (exponents measured by fits)",
        "",
        f"Constant ε = {tab['epsilon']} (t ≥ 1e4), viscoelastic δ = {tab['delta']} (the last "
        "decade before t = 1e12 τ_c(0): the power laws in 𝒩 are asymptotic, see the T(𝒩) "
        "cell). The paper's table gives T(𝒩) ∼ e^{−2(1−ε²)𝒩}; its text and Haff's law give "
        "e^{−2γ0𝒩}, γ0 = (1−ε²)/6 (docs/errata.md, E8).",
        "",
    ]
    rows = [
        [
            "T(𝒩)",
            f"d ln T/d𝒩 = {tab['const_lnT_per_N']:.5f} (theory with a2: "
            f"{tab['const_lnT_per_N_theory_a2']:.5f})",
            f"T ∝ 𝒩^{tab['visc_T_vs_N_exponent']:.4f} "
            f"(local; zero-order form there: {tab['visc_T_vs_N_expected_local']:.4f})",
            f"e^{{−2(1−ε²)𝒩}} = slope {tab['const_lnT_per_N_paper_table']:.3f} (text: −2γ0 = "
            f"{tab['const_lnT_per_N_paper_text']:.5f}); 𝒩^{{−10}}",
        ],
        [
            "⟨Δr²⟩(𝒩)",
            f"linear, d⟨Δr²⟩/d𝒩 = {tab['const_r2_per_N']:.4f}",
            f"∝ 𝒩^{tab['visc_r2_vs_N_exponent']:.4f}",
            "∝ 𝒩 ; ∝ 𝒩",
        ],
        [
            "T(𝒯)",
            "1/𝒯 by definition",
            f"∝ 𝒯^{tab['visc_T_vs_TT_exponent']:.4f}",
            "1/𝒯 ; 1/𝒯",
        ],
        [
            "⟨Δr²⟩(𝒯)",
            f"linear in ln 𝒯, slope {tab['const_r2_per_lnTT']:.4f}",
            f"∝ 𝒯^{tab['visc_r2_vs_TT_exponent']:.4f}",
            "log 𝒯 ; 𝒯^{1/10}",
        ],
    ]
    header = ["quantity", "ε = const (fit)", "ε = ε(v_imp) (fit)", "paper"]
    return [*lines, *markdown(header, rows, blank=True)]
